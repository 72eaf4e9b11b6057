//! Wind for the quadrotor: a mean vector, Dryden turbulence (MIL-F-8785C,
//! low-altitude form) sampled along the vehicle's path, and discrete
//! (1 − cos) gusts. Seeded: the same parameters and seed give the same
//! wind, sample for sample.
//!
//! Dryden, low altitude (h in feet above the terrain, 10 ≤ h ≤ 1000; W20
//! the wind speed at 20 ft):
//! - scale lengths `L_w = h`, `L_u = L_v = h / (0.177 + 0.000823 h)^1.2`;
//! - intensities `σ_w = 0.1 W20`, `σ_u = σ_v = σ_w / (0.177 + 0.000823 h)^0.4`;
//! - u along the mean wind (horizontal), v across it, w vertical.
//!
//! Each component is a first-order Gauss–Markov process with the Dryden
//! scale length as its correlation length along the path: over a step of
//! `dt` at airspeed `V`, `x ← a x + σ √(1 − a²) η` with `a = exp(−V dt / L)`,
//! so its variance is σ² and its autocorrelation `exp(−distance / L)`
//! whatever the step (the longitudinal Dryden spectrum; the lateral and
//! vertical ones are approximated by the same first-order form).

use nalgebra::Vector3;
use rand::SeedableRng;

use crate::stats::standard_normal;
use rand_chacha::ChaCha8Rng;

use serde::{Deserialize, Serialize};

const FT: f64 = 0.3048;
const KNOT: f64 = 0.514_444;

/// MIL-F-8785C's low-altitude intensities: the wind at 20 ft.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Turbulence {
    #[default]
    None,
    /// W20 = 15 knots.
    Light,
    /// W20 = 30 knots.
    Moderate,
    /// W20 = 45 knots.
    Severe,
}

impl Turbulence {
    /// The wind speed at 20 ft (6 m) the intensity stands for, m/s.
    pub fn w20(self) -> f64 {
        KNOT * match self {
            Turbulence::None => 0.0,
            Turbulence::Light => 15.0,
            Turbulence::Moderate => 30.0,
            Turbulence::Severe => 45.0,
        }
    }
}

/// A discrete gust: `amplitude / 2 · (1 − cos(2π (t − start) / duration))`
/// over `[start, start + duration]` — up from zero to the amplitude and
/// back (MIL-F-8785C's 1 − cos shape, in time).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Gust {
    /// When it starts, s of simulated time.
    pub t: f64,
    /// How long it lasts, s.
    pub duration: f64,
    /// Its peak, m/s, file axes (x east, y north, z up).
    pub amplitude: [f64; 3],
}

impl Gust {
    pub fn at(&self, t: f64) -> Vector3<f64> {
        let s = (t - self.t) / self.duration;
        if !(0.0..=1.0).contains(&s) {
            return Vector3::zeros();
        }
        Vector3::from(self.amplitude) * (0.5 * (1.0 - (std::f64::consts::TAU * s).cos()))
    }
}

/// What the wind is made of (a scenario's `[wind]`).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WindParams {
    /// m/s, file axes (x east, y north, z up).
    pub mean: [f64; 3],
    /// Dryden intensities of MIL-F-8785C: none, light, moderate, severe.
    pub turbulence: Turbulence,
    /// Instead of `turbulence`: σ of each component, m/s (scale lengths
    /// stay Dryden's).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sigma: Option<f64>,
    /// Discrete (1 − cos) gusts: `{ t = 12.0, duration = 3.0, amplitude = [0, 6, 0] }`.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub gusts: Vec<Gust>,
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum WindError {
    #[error("wind.{0} must be finite")]
    NotFinite(&'static str),
    #[error("wind.sigma must be ≥ 0, got {0}")]
    Sigma(f64),
    #[error("wind gust {0}: duration must be positive and t ≥ 0")]
    Gust(usize),
}

impl WindParams {
    pub fn validate(&self) -> Result<(), WindError> {
        if !self.mean.iter().all(|v| v.is_finite()) {
            return Err(WindError::NotFinite("mean"));
        }
        if let Some(s) = self.sigma
            && !(s.is_finite() && s >= 0.0)
        {
            return Err(WindError::Sigma(s));
        }
        for (i, g) in self.gusts.iter().enumerate() {
            let ok = g.t.is_finite() && g.t >= 0.0 && g.duration.is_finite() && g.duration > 0.0;
            if !ok || !g.amplitude.iter().all(|v| v.is_finite()) {
                return Err(WindError::Gust(i));
            }
        }
        Ok(())
    }

    pub fn is_calm(&self) -> bool {
        self.mean == [0.0; 3]
            && self.turbulence == Turbulence::None
            && self.sigma.is_none_or(|s| s == 0.0)
            && self.gusts.is_empty()
    }

    /// Dryden's intensities (σ_u, σ_v, σ_w) and scale lengths (L_u, L_v,
    /// L_w), m/s and m, at `height` metres above the terrain.
    pub fn dryden(&self, height: f64) -> ([f64; 3], [f64; 3]) {
        let h = (height / FT).clamp(10.0, 1000.0);
        let k = 0.177 + 0.000823 * h;
        let (lw, luv) = (h * FT, h / k.powf(1.2) * FT);
        let sigma = match self.sigma {
            Some(s) => [s; 3],
            None => {
                let sw = 0.1 * self.turbulence.w20();
                let suv = sw / k.powf(0.4);
                [suv, suv, sw]
            }
        };
        (sigma, [luv, luv, lw])
    }
}

/// The wind along one flight: call [`Wind::step`] once per physics step.
#[derive(Debug, Clone)]
pub struct Wind {
    params: WindParams,
    rng: ChaCha8Rng,
    /// Turbulence in (along, across, vertical) axes.
    state: [f64; 3],
    started: bool,
}

impl Wind {
    /// `seed` and `stream`: run `i` of a campaign draws from stream `i`.
    pub fn new(params: WindParams, seed: u64, stream: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(stream);
        Self { params, rng, state: [0.0; 3], started: false }
    }

    /// The (along, across) unit vectors of the mean wind (x when calm).
    fn axes(&self) -> (Vector3<f64>, Vector3<f64>) {
        let m = Vector3::new(self.params.mean[0], self.params.mean[1], 0.0);
        let along = if m.norm() > 1e-9 { m / m.norm() } else { Vector3::x() };
        (along, Vector3::new(-along.y, along.x, 0.0))
    }

    /// The wind at time `t` (s) for a vehicle `height` m above the terrain
    /// moving at `velocity` (m/s, world), after a step of `dt` s.
    pub fn step(&mut self, t: f64, height: f64, velocity: &Vector3<f64>, dt: f64) -> Vector3<f64> {
        let mean = Vector3::from(self.params.mean);
        let (sigma, length) = self.params.dryden(height);
        if sigma.iter().any(|s| *s > 0.0) {
            // Distance flown through the air (at least 0.5 m/s: a hovering
            // vehicle still sees the air move past).
            let airspeed = (velocity - mean).norm().max(0.5);
            for k in 0..3 {
                let eta = standard_normal(&mut self.rng);
                if !self.started {
                    self.state[k] = sigma[k] * eta; // stationary from the start
                } else {
                    let a = (-airspeed * dt / length[k]).exp();
                    self.state[k] = a * self.state[k] + sigma[k] * (1.0 - a * a).sqrt() * eta;
                }
            }
            self.started = true;
        }
        let (along, across) = self.axes();
        let turbulence = along * self.state[0] + across * self.state[1] + Vector3::z() * self.state[2];
        let gusts: Vector3<f64> = self.params.gusts.iter().map(|g| g.at(t)).sum();
        mean + turbulence + gusts
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn turbulent(sigma: f64) -> WindParams {
        WindParams { mean: [3.0, 0.0, 0.0], sigma: Some(sigma), ..Default::default() }
    }

    #[test]
    fn dryden_turbulence_has_its_variance_and_correlation_length() {
        let p = turbulent(1.2);
        // Low and fast: a path of thousands of scale lengths.
        let (_, length) = p.dryden(5.0);
        let mut w = Wind::new(p, 7, 0);
        let (dt, v) = (1.0 / 240.0, Vector3::new(20.0, 0.0, 0.0));
        let airspeed = (v - Vector3::new(3.0, 0.0, 0.0)).norm();
        let n = 2_000_000;
        let xs: Vec<[f64; 3]> = (0..n)
            .map(|k| {
                let s = w.step(k as f64 * dt, 5.0, &v, dt) - Vector3::new(3.0, 0.0, 0.0);
                [s.x, s.y, s.z]
            })
            .collect();
        for k in 0..3 {
            let var = xs.iter().map(|x| x[k] * x[k]).sum::<f64>() / n as f64;
            assert!((var.sqrt() - 1.2).abs() < 0.04, "axis {k}: σ {}", var.sqrt());
            // Autocorrelation at one scale length of path: e^-1.
            let lag = (length[k] / (airspeed * dt)).round() as usize;
            let r = (0..n - lag).map(|i| xs[i][k] * xs[i + lag][k]).sum::<f64>() / (n - lag) as f64 / var;
            assert!((r - (-1.0f64).exp()).abs() < 0.04, "axis {k}: ρ(L) {r}");
        }
    }

    #[test]
    fn the_dryden_intensities_follow_mil_f_8785c() {
        let p = WindParams { turbulence: Turbulence::Moderate, ..Default::default() };
        // At 1000 ft the low-altitude form meets the medium-altitude one:
        // σ_u = σ_v = σ_w = 0.1 W20, L = 1000 ft.
        let (s, l) = p.dryden(1000.0 * FT);
        let sw = 0.1 * 30.0 * KNOT;
        assert!((s[2] - sw).abs() < 1e-9 && (s[0] - sw).abs() / sw < 0.01, "{s:?}");
        assert!((l[2] - 1000.0 * FT).abs() < 1e-6 && (l[0] - 1000.0 * FT).abs() / l[0] < 0.02, "{l:?}");
        // Near the ground the along-wind component is the stronger one.
        let (s, _) = p.dryden(10.0);
        assert!(s[0] > s[2]);
    }

    #[test]
    fn a_gust_has_its_one_minus_cosine_shape() {
        let g = Gust { t: 10.0, duration: 4.0, amplitude: [0.0, 6.0, 0.0] };
        assert_eq!(g.at(9.9), Vector3::zeros());
        assert_eq!(g.at(14.1), Vector3::zeros());
        assert!((g.at(12.0).y - 6.0).abs() < 1e-12, "peak in the middle");
        assert!((g.at(11.0).y - 3.0).abs() < 1e-12, "half way up at a quarter");
        assert!(g.at(10.5).y < g.at(11.5).y);
    }

    #[test]
    fn calm_air_is_zero_and_the_same_seed_gives_the_same_wind() {
        let mut calm = Wind::new(WindParams::default(), 1, 0);
        assert_eq!(calm.step(1.0, 5.0, &Vector3::zeros(), 0.01), Vector3::zeros());
        let run = |stream| {
            let mut w = Wind::new(turbulent(1.0), 3, stream);
            (0..100).map(|k| w.step(k as f64 * 0.01, 5.0, &Vector3::zeros(), 0.01)).collect::<Vec<_>>()
        };
        assert_eq!(run(0), run(0));
        assert_ne!(run(0), run(1));
    }

    #[test]
    fn drag_opposes_the_velocity_through_the_air() {
        use crate::vehicle::quadrotor::{QuadParams, QuadState, Se3Controller, Se3Gains, world_forces};
        let c = Se3Controller::new(QuadParams::default(), Se3Gains::default());
        let hover = [c.hover_rotor_speed(); 4];
        let s = QuadState { velocity: Vector3::new(2.0, 0.0, 0.0), ..QuadState::at_rest(Vector3::zeros()) };
        let still = world_forces(&c.params, &c.mixer, &s, &hover, &Vector3::zeros()).0;
        assert!(still.x < 0.0, "against the motion in still air");
        // A 5 m/s tailwind: the air overtakes the vehicle, drag pushes it on.
        let tail = world_forces(&c.params, &c.mixer, &s, &hover, &Vector3::new(5.0, 0.0, 0.0)).0;
        assert!(tail.x > 0.0);
        // Hovering in a crosswind: pushed downwind.
        let rest = QuadState::at_rest(Vector3::zeros());
        let cross = world_forces(&c.params, &c.mixer, &rest, &hover, &Vector3::new(0.0, -4.0, 0.0)).0;
        assert!(cross.y < 0.0 && cross.x.abs() < 1e-12);
        // Moving with the air: no drag.
        let with = world_forces(&c.params, &c.mixer, &s, &hover, &s.velocity).0;
        assert!(with.x.abs() < 1e-12);
    }
}
