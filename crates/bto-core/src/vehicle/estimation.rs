//! What the controller sees instead of the truth: a GNSS-like position and
//! velocity (white noise of σ, a random-walk bias, held between updates at
//! the receiver's rate), attitude and rate noise, and a latency. Seeded:
//! run `i` of a campaign draws from its own stream.
//!
//! The controller reads [`Estimator::estimate`], never the true state
//! (noise a controller never reads changes nothing — RotorPy issue 6).

use std::collections::VecDeque;

use nalgebra::{UnitQuaternion, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::quadrotor::QuadState;

/// The estimator's imperfections (all zero: the truth, at once).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EstimationParams {
    /// White noise on each position axis, m.
    pub position_sigma: f64,
    /// White noise on each velocity axis, m/s.
    pub velocity_sigma: f64,
    /// Random-walk bias of the position: σ growth per √s, m/√s.
    pub bias_walk: f64,
    /// GNSS updates per second (position and velocity held between).
    pub rate_hz: f64,
    /// Attitude noise about each axis, degrees.
    pub attitude_sigma_deg: f64,
    /// Gyro noise on each body rate, rad/s.
    pub rate_sigma: f64,
    /// The estimate is this old, s.
    pub latency: f64,
}

impl Default for EstimationParams {
    fn default() -> Self {
        Self {
            position_sigma: 0.0,
            velocity_sigma: 0.0,
            bias_walk: 0.0,
            rate_hz: 10.0,
            attitude_sigma_deg: 0.0,
            rate_sigma: 0.0,
            latency: 0.0,
        }
    }
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("estimation.{field} must be {what}, got {value}")]
pub struct EstimationError {
    pub field: &'static str,
    pub what: &'static str,
    pub value: f64,
}

impl EstimationParams {
    pub fn validate(&self) -> Result<(), EstimationError> {
        for (field, value) in [
            ("position_sigma", self.position_sigma),
            ("velocity_sigma", self.velocity_sigma),
            ("bias_walk", self.bias_walk),
            ("attitude_sigma_deg", self.attitude_sigma_deg),
            ("rate_sigma", self.rate_sigma),
            ("latency", self.latency),
        ] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(EstimationError { field, what: "≥ 0", value });
            }
        }
        if !(self.rate_hz.is_finite() && self.rate_hz > 0.0) {
            return Err(EstimationError { field: "rate_hz", what: "positive", value: self.rate_hz });
        }
        Ok(())
    }
}

/// The estimate along one flight: call [`Estimator::estimate`] once per step.
#[derive(Debug, Clone)]
pub struct Estimator {
    p: EstimationParams,
    rng: ChaCha8Rng,
    /// True states of the last `latency` seconds.
    delayed: VecDeque<QuadState>,
    bias: Vector3<f64>,
    /// The last GNSS fix (position, velocity) and when the next one is due.
    fix: Option<(Vector3<f64>, Vector3<f64>)>,
    next_fix: f64,
}

impl Estimator {
    pub fn new(p: EstimationParams, seed: u64, stream: u64) -> Self {
        // Its own streams, apart from the wind's (same seed and run).
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x6573_7469_6d61_7465);
        rng.set_stream(stream);
        Self { p, rng, delayed: VecDeque::new(), bias: Vector3::zeros(), fix: None, next_fix: 0.0 }
    }

    fn normal3(&mut self, sigma: f64) -> Vector3<f64> {
        let mut n = || crate::stats::standard_normal(&mut self.rng);
        Vector3::new(n(), n(), n()) * sigma
    }

    /// The state the controller sees at time `t`, given the true one.
    pub fn estimate(&mut self, truth: &QuadState, t: f64, dt: f64) -> QuadState {
        self.delayed.push_back(*truth);
        let keep = (self.p.latency / dt).round() as usize + 1;
        while self.delayed.len() > keep {
            self.delayed.pop_front();
        }
        let seen = *self.delayed.front().expect("just pushed");
        let step = self.normal3(self.p.bias_walk * dt.sqrt());
        self.bias += step;
        if self.fix.is_none() || t + 1e-12 >= self.next_fix {
            let pos = seen.position + self.bias + self.normal3(self.p.position_sigma);
            let vel = seen.velocity + self.normal3(self.p.velocity_sigma);
            self.fix = Some((pos, vel));
            self.next_fix = t + 1.0 / self.p.rate_hz;
        }
        let (position, velocity) = self.fix.expect("set above");
        let tilt = self.normal3(self.p.attitude_sigma_deg.to_radians());
        QuadState {
            position,
            velocity,
            attitude: seen.attitude * UnitQuaternion::from_scaled_axis(tilt),
            body_rates: seen.body_rates + self.normal3(self.p.rate_sigma),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vehicle::quadrotor::{QuadParams, QuadSim, Se3Controller, Se3Gains, world_forces};
    use crate::vehicle::trajectory::Reference;

    fn noisy(position_sigma: f64) -> EstimationParams {
        EstimationParams { position_sigma, velocity_sigma: position_sigma / 2.0, rate_hz: 1e9, ..Default::default() }
    }

    #[test]
    fn the_estimators_noise_has_its_sigma_and_a_perfect_one_is_the_truth() {
        let truth = QuadState::at_rest(Vector3::new(1.0, 2.0, 3.0));
        let mut e = Estimator::new(noisy(0.3), 5, 0);
        let n = 100_000;
        let errs: Vec<Vector3<f64>> =
            (0..n).map(|k| e.estimate(&truth, k as f64 * 0.01, 0.01).position - truth.position).collect();
        for axis in 0..3 {
            let var = errs.iter().map(|v| v[axis] * v[axis]).sum::<f64>() / n as f64;
            assert!((var.sqrt() - 0.3).abs() < 0.005, "axis {axis}: {}", var.sqrt());
        }
        let mut perfect = Estimator::new(EstimationParams::default(), 5, 0);
        assert_eq!(perfect.estimate(&truth, 0.0, 0.01), truth);
    }

    #[test]
    fn fixes_are_held_between_updates_and_latency_delays_them() {
        let p = EstimationParams { position_sigma: 0.1, rate_hz: 5.0, ..Default::default() };
        let mut e = Estimator::new(p, 1, 0);
        let truth = QuadState::at_rest(Vector3::zeros());
        let a: Vec<Vector3<f64>> = (0..40).map(|k| e.estimate(&truth, k as f64 * 0.01, 0.01).position).collect();
        assert!(a[..20].iter().all(|v| *v == a[0]) && a[20] != a[0], "a fix every 0.2 s");
        let mut late = Estimator::new(EstimationParams { latency: 0.1, rate_hz: 1e9, ..Default::default() }, 1, 0);
        let seen: Vec<f64> = (0..30)
            .map(|k| {
                late.estimate(&QuadState::at_rest(Vector3::new(k as f64, 0.0, 0.0)), k as f64 * 0.01, 0.01).position.x
            })
            .collect();
        assert_eq!(seen[25], 15.0, "10 steps old");
    }

    /// Hover at the origin for 10 s, the controller reading the estimate:
    /// the RMS distance from the origin.
    fn hover_error(p: EstimationParams) -> f64 {
        let c = Se3Controller::new(QuadParams::default(), Se3Gains::default());
        let mut sim = QuadSim::new(c, QuadState::at_rest(Vector3::zeros()));
        let mut e = Estimator::new(p, 9, 0);
        let r = Reference {
            t: 0.0,
            s: 0.0,
            position: Vector3::zeros(),
            velocity: Vector3::zeros(),
            acceleration: Vector3::zeros(),
            yaw: 0.0,
            speed: 0.0,
            accel: 0.0,
        };
        let dt = 1.0 / 240.0;
        let mut sum = 0.0;
        let steps = 2400;
        for k in 0..steps {
            let seen = e.estimate(&sim.state, k as f64 * dt, dt);
            let cmd = sim.controller.update(&seen, &r);
            let params = sim.controller.params;
            sim.motors.step(&cmd.rotor_speeds, &params, dt);
            let (f, tau) =
                world_forces(&params, &sim.controller.mixer, &sim.state, &sim.motors.speed, &Vector3::zeros());
            let s = &mut sim.state;
            s.velocity += (f / params.mass - Vector3::new(0.0, 0.0, crate::vehicle::quadrotor::GRAVITY)) * dt;
            s.position += s.velocity * dt;
            let j = params.inertia_matrix();
            let tb = s.attitude.inverse() * tau;
            s.body_rates += j.try_inverse().unwrap() * (tb - s.body_rates.cross(&(j * s.body_rates))) * dt;
            s.attitude *= UnitQuaternion::from_scaled_axis(s.body_rates * dt);
            sum += s.position.norm_squared();
        }
        (sum / steps as f64).sqrt()
    }

    #[test]
    fn the_controller_reads_the_estimate_tracking_error_grows_with_noise() {
        let e0 = hover_error(EstimationParams::default());
        let e1 = hover_error(noisy(0.05));
        let e2 = hover_error(noisy(0.3));
        assert!(e0 < 1e-6, "the truth: {e0}");
        assert!(e1 > 1e-3 && e2 > 1.3 * e1, "{e0} {e1} {e2}");
    }
}
