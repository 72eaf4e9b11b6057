//! Ground rover: dimensions, pure-pursuit steering and a PI speed
//! controller. The wheels, suspension and tyre friction belong to the
//! physics engine; [`BicycleSim`] is a kinematic model for tests.

use serde::{Deserialize, Serialize};

use crate::geom::Point;

/// A small four-wheeled research rover (Clearpath Jackal-sized, with
/// Ackermann steering): 0.8 m × 0.5 m chassis, 0.12 m wheels.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RoverParams {
    /// Chassis length and width, m.
    pub length: f64,
    pub width: f64,
    /// Chassis box height, m.
    pub chassis_height: f64,
    /// Height of the whole vehicle above the ground: obstacles lower than
    /// this block its cell, m.
    pub height: f64,
    /// kg
    pub mass: f64,
    pub wheel_radius: f64,
    /// Front to rear axle, m.
    pub wheelbase: f64,
    /// Largest steering angle, degrees.
    pub max_steer_deg: f64,
    /// Per driven wheel (rear), N.
    pub max_engine_force: f64,
    /// Per wheel, N.
    pub max_brake: f64,
    /// Suspension rest length, m; stiffness (per wheel) and damping.
    pub suspension_rest: f64,
    pub suspension_stiffness: f64,
    pub suspension_damping: f64,
    /// Tyre friction slip (rapier's `friction_slip`).
    pub friction_slip: f64,
    /// Steepest drivable slope, degrees.
    pub max_slope_deg: f64,
    /// Steepest ground the rover stops on (its goal, anywhere under its
    /// footprint), degrees: a goal on steeper ground is moved or refused.
    pub max_stop_slope_deg: f64,
    /// Highest kerb or step the wheels climb, m; absent: three quarters of
    /// the wheel radius ([`RoverParams::climb_height`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub step_height: Option<f64>,
    /// Holes in the scan's ground up to this wide are interpolated and
    /// driven over; wider ones (canals, the edge of the scan) are not, m.
    pub max_gap: f64,
}

/// The share of its wheel radius a rover climbs by default.
pub const CLIMB_PER_WHEEL_RADIUS: f64 = 0.75;

impl Default for RoverParams {
    fn default() -> Self {
        Self {
            length: 0.8,
            width: 0.5,
            chassis_height: 0.25,
            height: 0.6,
            mass: 20.0,
            wheel_radius: 0.12,
            wheelbase: 0.6,
            max_steer_deg: 30.0,
            max_engine_force: 60.0,
            max_brake: 20.0,
            suspension_rest: 0.12,
            suspension_stiffness: 40.0,
            suspension_damping: 4.0,
            friction_slip: 1.5,
            max_slope_deg: 15.0,
            max_stop_slope_deg: 10.0,
            step_height: None,
            max_gap: 4.0,
        }
    }
}

impl RoverParams {
    /// The highest step the wheels climb: `step_height`, or three quarters
    /// of the wheel radius (a wheel driven against a kerb climbs a little
    /// less than its radius), m.
    pub fn climb_height(&self) -> f64 {
        self.step_height.unwrap_or(CLIMB_PER_WHEEL_RADIUS * self.wheel_radius)
    }

    /// The side of the square the ground's slope and roughness are judged
    /// over: the wheelbase or the track, whichever is longer, m.
    pub fn footprint(&self) -> f64 {
        self.wheelbase.max(self.width)
    }

    /// The chassis outline in the ground plane at `centre`, heading `yaw`.
    pub fn footprint_at(&self, centre: [f64; 2], yaw: f64) -> crate::world::Footprint {
        crate::world::Footprint { centre, yaw, half: [self.length / 2.0, self.width / 2.0] }
    }

    pub fn half_width(&self) -> f64 {
        0.5 * self.width
    }

    /// Centre to chassis corner in the ground plane.
    pub fn footprint_radius(&self) -> f64 {
        0.5 * self.length.hypot(self.width)
    }

    pub fn max_steer(&self) -> f64 {
        self.max_steer_deg.to_radians()
    }

    pub fn validate(&self) -> Result<(), super::error::ParamError> {
        use super::error::ParamError;
        for (what, v) in [
            ("length", self.length),
            ("width", self.width),
            ("chassis_height", self.chassis_height),
            ("height", self.height),
            ("mass", self.mass),
            ("wheel_radius", self.wheel_radius),
            ("wheelbase", self.wheelbase),
            ("max_steer_deg", self.max_steer_deg),
            ("max_engine_force", self.max_engine_force),
            ("max_brake", self.max_brake),
            ("suspension_rest", self.suspension_rest),
            ("suspension_stiffness", self.suspension_stiffness),
            ("suspension_damping", self.suspension_damping),
            ("friction_slip", self.friction_slip),
            ("max_slope_deg", self.max_slope_deg),
            ("max_stop_slope_deg", self.max_stop_slope_deg),
            ("step_height", self.climb_height()),
        ] {
            ParamError::positive(what, v)?;
        }
        if !(self.max_gap.is_finite() && self.max_gap >= 0.0) {
            return Err(ParamError::OutOfRange { field: "max_gap", min: 0.0, max: f64::INFINITY, value: self.max_gap });
        }
        if self.max_steer_deg >= 80.0 {
            return Err(ParamError::OutOfRange {
                field: "max_steer_deg",
                min: 0.0,
                max: 80.0,
                value: self.max_steer_deg,
            });
        }
        if self.max_slope_deg >= 60.0 {
            return Err(ParamError::OutOfRange {
                field: "max_slope_deg",
                min: 0.0,
                max: 60.0,
                value: self.max_slope_deg,
            });
        }
        if self.max_stop_slope_deg > self.max_slope_deg {
            return Err(ParamError::OutOfRange {
                field: "max_stop_slope_deg",
                min: 0.0,
                max: self.max_slope_deg,
                value: self.max_stop_slope_deg,
            });
        }
        if self.wheelbase > self.length {
            return Err(ParamError::WheelbaseTooLong { wheelbase: self.wheelbase, length: self.length });
        }
        Ok(())
    }
}

/// Pure pursuit (Coulter 1992) on a polyline in the xy plane, lookahead
/// `Ld = k·v + Ld_min`. It keeps the index of the closest path point and
/// only moves it forward, so a path that doubles back is followed in order.
#[derive(Debug, Clone)]
pub struct PurePursuit {
    path: Vec<[f64; 2]>,
    cum: Vec<f64>,
    /// Lookahead gain, s.
    pub k: f64,
    /// Minimum lookahead, m.
    pub ld_min: f64,
    progress: usize,
}

/// One steering decision.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pursuit {
    /// Front-wheel angle, rad (positive = left), clamped.
    pub steer: f64,
    /// The lookahead point.
    pub target: [f64; 2],
    /// Signed lateral distance to the path (positive = path on the left).
    pub cross_track: f64,
    /// Arc length of the closest path point.
    pub s: f64,
}

impl PurePursuit {
    pub fn new(path: &[Point], k: f64, ld_min: f64) -> Self {
        let path: Vec<[f64; 2]> = path.iter().map(|p| [p.x, p.y]).collect();
        let mut cum = vec![0.0];
        for w in path.windows(2) {
            let l = (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]);
            cum.push(cum.last().expect("non-empty") + l);
        }
        Self { path, cum, k, ld_min, progress: 0 }
    }

    /// Index of the closest path point so far.
    pub fn progress(&self) -> usize {
        self.progress
    }

    /// `rear` is the rear-axle position, `yaw` the heading, `speed` ≥ 0.
    pub fn steer(&mut self, rear: [f64; 2], yaw: f64, speed: f64, wheelbase: f64, max_steer: f64) -> Pursuit {
        let n = self.path.len();
        if n == 0 {
            return Pursuit { steer: 0.0, target: rear, cross_track: 0.0, s: 0.0 };
        }
        let d2 = |p: &[f64; 2]| (p[0] - rear[0]).powi(2) + (p[1] - rear[1]).powi(2);
        // Closest point, searched forward from the last one within a window.
        let window_end = self.cum[self.progress] + 5.0 + 2.0 * self.ld_min;
        let mut best = self.progress;
        let mut i = self.progress;
        while i < n && self.cum[i] <= window_end {
            if d2(&self.path[i]) < d2(&self.path[best]) {
                best = i;
            }
            i += 1;
        }
        self.progress = best;
        let ld = self.k * speed.max(0.0) + self.ld_min;
        // First point at least Ld from the vehicle, beyond the closest one.
        let mut j = best;
        while j + 1 < n && d2(&self.path[j]) < ld * ld {
            j += 1;
        }
        let target = self.path[j];
        let (dx, dy) = (target[0] - rear[0], target[1] - rear[1]);
        let (c, s) = (yaw.cos(), yaw.sin());
        let local_y = -s * dx + c * dy;
        let dist = dx.hypot(dy).max(1e-6);
        // κ = 2 sin α / Ld with sin α = local_y / dist.
        let curvature = 2.0 * local_y / (dist * dist);
        let steer = (wheelbase * curvature).atan().clamp(-max_steer, max_steer);
        let cross_track = self.cross_track(best, rear);
        Pursuit { steer, target, cross_track, s: self.cum[best] }
    }
}

impl PurePursuit {
    /// Distance from `p` to the path near the current progress (within 5 m
    /// of path either side), and the nearest path point.
    pub fn distance_to_path(&self, p: [f64; 2]) -> (f64, [f64; 2]) {
        let n = self.path.len();
        if n == 0 {
            return (0.0, p);
        }
        let s0 = self.cum[self.progress];
        let mut lo = self.progress;
        while lo > 0 && s0 - self.cum[lo] < 5.0 {
            lo -= 1;
        }
        let mut best = (f64::INFINITY, p);
        let mut k = lo;
        while k + 1 < n && self.cum[k] - s0 < 5.0 {
            let (d2, q, _) = project(self.path[k], self.path[k + 1], p);
            if d2 < best.0 {
                best = (d2, q);
            }
            k += 1;
        }
        if n == 1 {
            ((self.path[0][0] - p[0]).hypot(self.path[0][1] - p[1]), self.path[0])
        } else {
            (best.0.sqrt(), best.1)
        }
    }

    /// Signed distance from `p` to the path near point `i` (positive: the
    /// path is to the left of the direction of travel).
    fn cross_track(&self, i: usize, p: [f64; 2]) -> f64 {
        let mut best: Option<(f64, f64)> = None;
        for k in [i.saturating_sub(1), i] {
            if k + 1 < self.path.len() {
                let (d2, _, left) = project(self.path[k], self.path[k + 1], p);
                if best.is_none_or(|(bd, _)| d2 < bd) {
                    // The path lies to the left when p is to the right of a→b.
                    let d = d2.sqrt();
                    best = Some((d2, if left { -d } else { d }));
                }
            }
        }
        best.map_or(0.0, |(_, signed)| signed)
    }
}

/// Squared distance from `p` to the segment `a → b`, the nearest point on
/// it, and whether `p` lies to the left of the segment's direction.
fn project(a: [f64; 2], b: [f64; 2], p: [f64; 2]) -> (f64, [f64; 2], bool) {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let len2 = dx * dx + dy * dy;
    let u = if len2 > 0.0 { (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / len2).clamp(0.0, 1.0) } else { 0.0 };
    let q = [a[0] + u * dx, a[1] + u * dy];
    let left = dx * (p[1] - a[1]) - dy * (p[0] - a[0]) >= 0.0;
    ((q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2), q, left)
}

/// PI speed controller: positive output drives, negative brakes. The
/// integrator stops while the output saturates (anti-windup).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SpeedPi {
    /// Output per m/s of error (N·s/m).
    pub kp: f64,
    /// Output per m of accumulated error (N/m).
    pub ki: f64,
    pub integral: f64,
}

impl SpeedPi {
    pub fn new(kp: f64, ki: f64) -> Self {
        Self { kp, ki, integral: 0.0 }
    }

    /// The output (N), clamped to `[-max_brake, max_drive]`; `feed_forward`
    /// is added before clamping (e.g. mass × reference acceleration).
    pub fn update(
        &mut self,
        target: f64,
        speed: f64,
        feed_forward: f64,
        dt: f64,
        max_drive: f64,
        max_brake: f64,
    ) -> f64 {
        let e = target - speed;
        let raw = self.kp * e + self.ki * (self.integral + e * dt) + feed_forward;
        let out = raw.clamp(-max_brake, max_drive);
        if raw == out {
            self.integral += e * dt;
        }
        out
    }
}

/// Kinematic bicycle model (rear-axle reference) for tests.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BicycleSim {
    pub x: f64,
    pub y: f64,
    pub yaw: f64,
    pub speed: f64,
}

impl BicycleSim {
    pub fn step(&mut self, steer: f64, accel: f64, wheelbase: f64, dt: f64) {
        self.speed = (self.speed + accel * dt).max(0.0);
        self.x += self.speed * self.yaw.cos() * dt;
        self.y += self.speed * self.yaw.sin() * dt;
        self.yaw += self.speed / wheelbase * steer.tan() * dt;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn drive(path: &[Point], mut car: BicycleSim, seconds: f64, speed: f64) -> (BicycleSim, Vec<f64>) {
        let p = RoverParams::default();
        let mut pp = PurePursuit::new(path, 0.5, 0.8);
        let mut pi = SpeedPi::new(2.0, 0.5);
        let dt = 0.01;
        let mut errors = Vec::new();
        for _ in 0..(seconds / dt) as usize {
            let out = pp.steer([car.x, car.y], car.yaw, car.speed, p.wheelbase, p.max_steer());
            assert!(out.steer.abs() <= p.max_steer() + 1e-12);
            let a = pi.update(speed, car.speed, 0.0, dt, 1.0, 1.0);
            car.step(out.steer, a, p.wheelbase, dt);
            errors.push(out.cross_track.abs());
        }
        (car, errors)
    }

    #[test]
    fn pure_pursuit_converges_onto_a_straight_line() {
        let path: Vec<Point> = (0..=400).map(|i| Point::new(i as f64 * 0.1, 0.0, 0.0)).collect();
        // Start 1 m to the side, heading 20° away from the line.
        let car = BicycleSim { x: 0.0, y: 1.0, yaw: 20f64.to_radians(), speed: 0.0 };
        let (car, errors) = drive(&path, car, 15.0, 1.5);
        assert!(errors[0] > 0.9);
        let tail = &errors[errors.len() - 300..];
        assert!(tail.iter().all(|e| *e < 0.02), "last errors {:?}", &tail[..5]);
        assert!(car.yaw.abs() < 0.02, "{}", car.yaw);
        assert!(car.x > 15.0);
    }

    #[test]
    fn pure_pursuit_converges_onto_a_circle() {
        let r = 5.0;
        let path: Vec<Point> = (0..=2000)
            .map(|i| {
                let a = i as f64 / 2000.0 * 2.0 * std::f64::consts::TAU - std::f64::consts::FRAC_PI_2;
                Point::new(r * a.cos(), r * a.sin(), 0.0)
            })
            .collect();
        let car = BicycleSim { x: 0.0, y: -r - 0.5, yaw: 0.0, speed: 0.0 };
        let (car, errors) = drive(&path, car, 25.0, 1.0);
        let radius = car.x.hypot(car.y);
        // Pure pursuit cuts a steady-state corner of about Ld²/(2R).
        let ld: f64 = 0.5 * 1.0 + 0.8;
        let bias = ld * ld / (2.0 * r);
        assert!((radius - r).abs() < bias + 0.02, "radius {radius}");
        assert!(errors[errors.len() - 200..].iter().all(|e| *e < bias + 0.02));
    }

    #[test]
    fn speed_pi_reaches_the_target_without_windup() {
        let mut pi = SpeedPi::new(2.0, 0.5);
        let mut v: f64 = 0.0;
        for _ in 0..3000 {
            let a = pi.update(2.0, v, 0.0, 0.01, 1.0, 1.0);
            v += a * 0.01;
        }
        assert!((v - 2.0).abs() < 0.01, "{v}");
        // Saturated for the first seconds, yet little overshoot.
        let mut pi = SpeedPi::new(2.0, 0.5);
        let mut v: f64 = 0.0;
        let mut peak: f64 = 0.0;
        for _ in 0..3000 {
            v += pi.update(2.0, v, 0.0, 0.01, 0.2, 1.0) * 0.01;
            peak = peak.max(v);
        }
        assert!(peak < 2.1, "overshoot to {peak}");
        assert_eq!(pi.update(0.0, 5.0, 0.0, 0.01, 1.0, 0.5), -0.5);
    }

    #[test]
    fn default_rover_is_valid() {
        let p = RoverParams::default();
        p.validate().unwrap();
        assert_eq!(p.half_width(), 0.25);
        assert!(matches!(
            RoverParams { wheelbase: 2.0, ..p }.validate(),
            Err(crate::vehicle::ParamError::WheelbaseTooLong { .. })
        ));
        assert!(matches!(
            RoverParams { mass: f64::NAN, ..p }.validate(),
            Err(crate::vehicle::ParamError::NotPositive { ref field, .. }) if field == "mass"
        ));
    }
}
