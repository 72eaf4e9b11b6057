//! Time parameterisation of a smoothed path by arc length.
//!
//! The path is resampled at a fixed arc-length spacing; each sample gets a
//! speed limit `min(max_speed, sqrt(max_lateral_accel / |κ|))`, then a
//! forward pass (accelerate from rest under `max_accel`) and a backward pass
//! (brake to rest at the goal) give the speed profile. Between samples the
//! tangential acceleration is constant, so `s(t)` is exact and every limit
//! holds at every instant, not only at the samples.

use serde::{Deserialize, Serialize};

use crate::geom::Point;

/// Kinematic limits of a trajectory.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrajectoryLimits {
    /// m/s
    pub max_speed: f64,
    /// Tangential acceleration and braking, m/s².
    pub max_accel: f64,
    /// Centripetal acceleration `v²|κ|`, m/s².
    pub max_lateral_accel: f64,
}

impl TrajectoryLimits {
    /// Quadrotor defaults: 3 m/s, 2 m/s², 2 m/s².
    pub const QUADROTOR: Self = Self { max_speed: 3.0, max_accel: 2.0, max_lateral_accel: 2.0 };
    /// Ground-rover defaults: 2 m/s, 1 m/s², 1 m/s².
    pub const ROVER: Self = Self { max_speed: 2.0, max_accel: 1.0, max_lateral_accel: 1.0 };

    pub fn validate(&self) -> Result<(), TrajectoryError> {
        for (what, v) in [
            ("max_speed", self.max_speed),
            ("max_accel", self.max_accel),
            ("max_lateral_accel", self.max_lateral_accel),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(TrajectoryError::BadLimit(format!("trajectory.{what} must be a positive number, got {v}")));
            }
        }
        Ok(())
    }
}

impl Default for TrajectoryLimits {
    fn default() -> Self {
        Self::QUADROTOR
    }
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TrajectoryError {
    #[error("{0}")]
    BadLimit(String),
    #[error("the path has no length (start and goal coincide, or fewer than two points)")]
    Degenerate,
    #[error("the path has a non-finite coordinate")]
    NonFinite,
}

/// Reference state at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reference {
    pub t: f64,
    /// Arc length travelled.
    pub s: f64,
    pub position: Point,
    pub velocity: Point,
    pub acceleration: Point,
    /// Heading of the path in the xy plane (held where the path is vertical
    /// or at rest), radians, continuous (unwrapped).
    pub yaw: f64,
    /// Speed along the path.
    pub speed: f64,
    /// Tangential acceleration.
    pub accel: f64,
}

/// A path with a speed profile.
#[derive(Debug, Clone)]
pub struct Trajectory {
    pub limits: TrajectoryLimits,
    /// Resampled positions.
    points: Vec<Point>,
    /// Arc length at each point.
    s: Vec<f64>,
    /// Speed at each point.
    v: Vec<f64>,
    /// Time at each point.
    t: Vec<f64>,
    /// Unit tangent at each point.
    tangent: Vec<Point>,
    /// Curvature vector d²p/ds² at each point.
    curvature: Vec<Point>,
    yaw: Vec<f64>,
}

/// The fastest a replanned trajectory's heading turns, rad/s.
pub const REPLAN_YAW_RATE: f64 = 1.5;

/// Resampling spacing along the path, metres (the paper samples its splines
/// every 0.1 unit).
pub const RESAMPLE_SPACING: f64 = 0.1;

impl Trajectory {
    /// Time-parameterise `path` (at least two distinct points).
    pub fn new(path: &[Point], limits: TrajectoryLimits) -> Result<Self, TrajectoryError> {
        Self::with_segment_speeds(path, limits, &[])
    }

    /// [`Trajectory::new`] with a speed limit per segment of `path`
    /// (`caps[i]` from point `i` to `i + 1`, below `limits.max_speed`; a
    /// mission's speed changes): empty for none.
    pub fn with_segment_speeds(
        path: &[Point],
        limits: TrajectoryLimits,
        caps: &[f64],
    ) -> Result<Self, TrajectoryError> {
        Self::build(path, limits, caps, 0.0)
    }

    /// [`Trajectory::new`] starting at `speed` along the path's first
    /// direction instead of at rest (a replanned trajectory that takes over
    /// from a moving reference). The profile keeps that speed at the start
    /// even where the limits would ask for less.
    /// Its heading turns at most [`REPLAN_YAW_RATE`]: a replanned path may
    /// turn back where the old one went on, and a heading that flipped at
    /// once would throw a quadrotor off its path while it turns.
    pub fn from_speed(path: &[Point], limits: TrajectoryLimits, speed: f64) -> Result<Self, TrajectoryError> {
        let v0 = if speed.is_finite() { speed.max(0.0) } else { 0.0 };
        let mut t = Self::build(path, limits, &[], v0)?;
        t.limit_yaw_rate(REPLAN_YAW_RATE);
        Ok(t)
    }

    /// The heading follows the path's but turns at most `rate` rad/s.
    fn limit_yaw_rate(&mut self, rate: f64) {
        for i in 1..self.yaw.len() {
            let prev = self.yaw[i - 1];
            // The path's own heading, unwrapped next to the limited one.
            let mut target = self.yaw[i];
            while target - prev > std::f64::consts::PI {
                target -= std::f64::consts::TAU;
            }
            while target - prev < -std::f64::consts::PI {
                target += std::f64::consts::TAU;
            }
            let max = rate * (self.t[i] - self.t[i - 1]);
            self.yaw[i] = prev + (target - prev).clamp(-max, max);
        }
    }

    fn build(path: &[Point], limits: TrajectoryLimits, caps: &[f64], v0: f64) -> Result<Self, TrajectoryError> {
        limits.validate()?;
        if path.iter().any(|p| !crate::geom::is_finite(p)) {
            return Err(TrajectoryError::NonFinite);
        }
        let total = crate::geom::path_length(path);
        if path.len() < 2 || total <= 1e-9 {
            return Err(TrajectoryError::Degenerate);
        }
        let (points, segment) = resample(path, total);
        let n = points.len();
        let s = crate::geom::cumulative_length(&points);
        // Tangent and curvature by central differences on the arc length.
        let mut tangent = Vec::with_capacity(n);
        let mut curvature = Vec::with_capacity(n);
        for i in 0..n {
            let (a, b) = (i.saturating_sub(1), (i + 1).min(n - 1));
            let d = points[b] - points[a];
            tangent.push(if d.norm() > 0.0 { d / d.norm() } else { Point::x() });
            curvature.push(if i > 0 && i + 1 < n {
                menger_curvature(&points[i - 1], &points[i], &points[i + 1])
            } else {
                Point::zeros()
            });
        }
        // Speed limits, then forward and backward passes.
        let mut v: Vec<f64> = curvature
            .iter()
            .map(|k| {
                let k = k.norm();
                if k > 1e-9 { limits.max_speed.min((limits.max_lateral_accel / k).sqrt()) } else { limits.max_speed }
            })
            .collect();
        for (vi, j) in v.iter_mut().zip(&segment) {
            if let Some(c) = caps.get(*j).filter(|c| c.is_finite() && **c > 0.0) {
                *vi = vi.min(*c);
            }
        }
        v[0] = v0;
        v[n - 1] = 0.0;
        for i in 0..n - 1 {
            let ds = s[i + 1] - s[i];
            v[i + 1] = v[i + 1].min((v[i] * v[i] + 2.0 * limits.max_accel * ds).sqrt());
        }
        for i in (0..n - 1).rev() {
            let ds = s[i + 1] - s[i];
            v[i] = v[i].min((v[i + 1] * v[i + 1] + 2.0 * limits.max_accel * ds).sqrt());
        }
        // Continuity with the reference taken over comes first.
        v[0] = v0;
        let mut t = vec![0.0; n];
        for i in 0..n - 1 {
            let ds = s[i + 1] - s[i];
            let vs = v[i] + v[i + 1];
            // n ≥ 3 after resampling, so no segment starts and ends at rest.
            t[i + 1] = t[i] + if vs > 0.0 { 2.0 * ds / vs } else { 0.0 };
        }
        let mut yaw = Vec::with_capacity(n);
        let mut last = tangent.iter().find(|d| d.xy().norm() > 1e-3).map_or(0.0, |d| d.y.atan2(d.x));
        for d in &tangent {
            if d.xy().norm() > 1e-3 {
                let mut y = d.y.atan2(d.x);
                while y - last > std::f64::consts::PI {
                    y -= std::f64::consts::TAU;
                }
                while y - last < -std::f64::consts::PI {
                    y += std::f64::consts::TAU;
                }
                last = y;
            }
            yaw.push(last);
        }
        Ok(Self { limits, points, s, v, t, tangent, curvature, yaw })
    }

    /// Total time from rest to rest.
    pub fn duration(&self) -> f64 {
        *self.t.last().expect("at least three samples")
    }

    pub fn length(&self) -> f64 {
        *self.s.last().expect("at least three samples")
    }

    pub fn start(&self) -> Point {
        self.points[0]
    }

    pub fn end(&self) -> Point {
        *self.points.last().expect("at least three samples")
    }

    /// The resampled path.
    pub fn points(&self) -> &[Point] {
        &self.points
    }

    /// The reference at time `t` (clamped to `[0, duration]`: at rest at the
    /// start before 0, at rest at the goal after the end).
    pub fn sample(&self, t: f64) -> Reference {
        let n = self.points.len();
        let tc = t.clamp(0.0, self.duration());
        let i = match self.t.partition_point(|&ti| ti <= tc) {
            0 => 0,
            k => (k - 1).min(n - 2),
        };
        let ds = self.s[i + 1] - self.s[i];
        let a = if ds > 0.0 { (self.v[i + 1].powi(2) - self.v[i].powi(2)) / (2.0 * ds) } else { 0.0 };
        let tau = (tc - self.t[i]).max(0.0);
        let along = (self.v[i] * tau + 0.5 * a * tau * tau).clamp(0.0, ds);
        let speed = (self.v[i] + a * tau).max(0.0);
        let u = if ds > 0.0 { along / ds } else { 0.0 };
        let lerp = |x: &Point, y: &Point| x + (y - x) * u;
        let position = lerp(&self.points[i], &self.points[i + 1]);
        let tangent = lerp(&self.tangent[i], &self.tangent[i + 1]).normalize();
        let kappa = lerp(&self.curvature[i], &self.curvature[i + 1]);
        let at_rest = t >= self.duration() || t < 0.0 || (t == 0.0 && self.v[0] == 0.0);
        let (speed, a) = if at_rest { (0.0, 0.0) } else { (speed, a) };
        Reference {
            t,
            s: self.s[i] + along,
            position,
            velocity: tangent * speed,
            acceleration: tangent * a + kappa * speed * speed,
            yaw: self.yaw[i] + (self.yaw[i + 1] - self.yaw[i]) * u,
            speed,
            accel: a,
        }
    }

    /// Position, unit tangent, curvature vector and yaw at arc length `s`
    /// (clamped to the path).
    pub fn at_s(&self, s: f64) -> (Point, Point, Point, f64) {
        let sc = s.clamp(0.0, self.length());
        let i = self.s.partition_point(|&si| si <= sc).saturating_sub(1).min(self.s.len() - 2);
        let ds = self.s[i + 1] - self.s[i];
        let u = if ds > 0.0 { ((sc - self.s[i]) / ds).clamp(0.0, 1.0) } else { 0.0 };
        let lerp = |x: &Point, y: &Point| x + (y - x) * u;
        (
            lerp(&self.points[i], &self.points[i + 1]),
            lerp(&self.tangent[i], &self.tangent[i + 1]).normalize(),
            lerp(&self.curvature[i], &self.curvature[i + 1]),
            self.yaw[i] + (self.yaw[i + 1] - self.yaw[i]) * u,
        )
    }

    /// The resampled points from arc length `from` to `from + distance`,
    /// starting with the point at `from`.
    pub fn ahead(&self, from: f64, distance: f64) -> Vec<Point> {
        let end = (from + distance).min(self.length());
        let mut out = vec![self.at_s(from).0];
        let i = self.s.partition_point(|&si| si <= from);
        for k in i..self.s.len() {
            if self.s[k] > end {
                out.push(self.at_s(end).0);
                break;
            }
            out.push(self.points[k]);
        }
        out
    }

    /// The profile's speed at arc length `s` (for controllers that follow
    /// the path by progress rather than by time, like the rover's).
    pub fn speed_at_s(&self, s: f64) -> f64 {
        let sc = s.clamp(0.0, self.length());
        let i = self.s.partition_point(|&si| si <= sc).saturating_sub(1).min(self.s.len() - 2);
        let ds = self.s[i + 1] - self.s[i];
        // v² is linear in s between samples (constant acceleration).
        let u = if ds > 0.0 { (sc - self.s[i]) / ds } else { 0.0 };
        (self.v[i].powi(2) * (1.0 - u) + self.v[i + 1].powi(2) * u).sqrt()
    }

    /// Write `t,s,x,y,z,v,a` every `dt` seconds: positions in the file
    /// coordinates of `frame` (the cloud's local → file conversion, file
    /// units), `s`, `v` and `a` in metres and seconds.
    pub fn write_csv<W: std::io::Write>(
        &self,
        mut w: W,
        dt: f64,
        frame: impl Into<crate::cloud::Frame>,
    ) -> std::io::Result<()> {
        let frame = frame.into();
        writeln!(w, "t,s,x,y,z,v,a")?;
        let dt = if dt.is_finite() && dt > 0.0 { dt } else { 0.1 };
        let steps = (self.duration() / dt).ceil() as usize;
        for k in 0..=steps {
            let r = self.sample((k as f64 * dt).min(self.duration()));
            let p = frame.to_file([r.position.x, r.position.y, r.position.z]);
            writeln!(w, "{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4}", r.t, r.s, p[0], p[1], p[2], r.speed, r.accel)?;
        }
        Ok(())
    }
}

/// Resample at [`RESAMPLE_SPACING`] (at least 10 segments), keeping every
/// point on the original polyline and both endpoints exact.
/// Points every about `RESAMPLE_SPACING` along `path`, and the index of
/// the path segment each lies on.
fn resample(path: &[Point], total: f64) -> (Vec<Point>, Vec<usize>) {
    let segments = ((total / RESAMPLE_SPACING).ceil() as usize).max(10);
    let ds = total / segments as f64;
    let cum = crate::geom::cumulative_length(path);
    let mut out = Vec::with_capacity(segments + 1);
    let mut on = Vec::with_capacity(segments + 1);
    let mut j = 0;
    for k in 0..=segments {
        let s = (k as f64 * ds).min(total);
        while j + 2 < path.len() && cum[j + 1] < s {
            j += 1;
        }
        let len = cum[j + 1] - cum[j];
        let u = if len > 0.0 { ((s - cum[j]) / len).clamp(0.0, 1.0) } else { 0.0 };
        out.push(path[j] + (path[j + 1] - path[j]) * u);
        on.push(j);
    }
    out[segments] = *path.last().expect("checked");
    (out, on)
}

/// Curvature vector of the circle through three points (zero when they are
/// collinear): magnitude 1/R, pointing at the centre.
fn menger_curvature(a: &Point, b: &Point, c: &Point) -> Point {
    let (u, w) = (a - b, c - b);
    let cross = u.cross(&w);
    let den = 2.0 * cross.norm_squared();
    if den < 1e-18 {
        return Point::zeros();
    }
    // Circumcentre relative to b.
    let centre = (w * u.norm_squared() - u * w.norm_squared()).cross(&cross) / den;
    let r2 = centre.norm_squared();
    if r2 < 1e-18 { Point::zeros() } else { centre / r2 }
}

#[cfg(test)]
mod tests {

    #[test]
    fn segment_speed_limits_hold_on_their_segments() {
        let path = [Point::new(0.0, 0.0, 0.0), Point::new(50.0, 0.0, 0.0), Point::new(100.0, 0.0, 0.0)];
        let limits = TrajectoryLimits { max_speed: 5.0, max_accel: 2.0, max_lateral_accel: 2.0 };
        let t = Trajectory::with_segment_speeds(&path, limits, &[1.0, 4.0]).unwrap();
        let (mut first, mut second) = (0.0f64, 0.0f64);
        let mut time = 0.0;
        while time < t.duration() {
            let r = t.sample(time);
            if r.position.x < 50.0 {
                first = first.max(r.speed)
            } else {
                second = second.max(r.speed)
            }
            time += 0.05;
        }
        assert!(first <= 1.0 + 1e-9, "{first}");
        assert!((second - 4.0).abs() < 0.05, "{second}");
        let plain = Trajectory::new(&path, limits).unwrap();
        assert!(plain.duration() < t.duration());
    }

    use super::*;

    fn circle_path(r: f64, turns: f64) -> Vec<Point> {
        (0..=400)
            .map(|i| {
                let a = turns * std::f64::consts::TAU * i as f64 / 400.0;
                Point::new(r * a.cos(), r * a.sin(), 0.0)
            })
            .collect()
    }

    fn check_limits(traj: &Trajectory) {
        let l = traj.limits;
        let dt = 0.005;
        let steps = (traj.duration() / dt).ceil() as usize;
        let mut prev = traj.sample(0.0);
        assert_eq!(prev.speed, 0.0);
        for k in 1..=steps {
            let r = traj.sample(k as f64 * dt);
            assert!(r.speed <= l.max_speed + 1e-9, "speed {} at t {}", r.speed, r.t);
            assert!(r.accel.abs() <= l.max_accel + 1e-9, "accel {} at t {}", r.accel, r.t);
            let lateral = (r.acceleration - r.velocity.normalize() * r.accel).norm();
            if r.speed > 1e-6 {
                // Curvature is interpolated between samples: 2 % slack.
                assert!(lateral <= l.max_lateral_accel * 1.02 + 1e-9, "lateral {lateral} at t {}", r.t);
            }
            // Position advances consistently with the reported speed.
            let moved = (r.position - prev.position).norm();
            assert!(moved <= l.max_speed * dt * 1.01 + 1e-9);
            assert!(r.s >= prev.s - 1e-12);
            prev = r;
        }
        let end = traj.sample(traj.duration() + 1.0);
        assert_eq!(end.speed, 0.0);
        assert!((end.position - traj.end()).norm() < 1e-12);
    }

    #[test]
    fn limits_hold_at_every_sample_on_a_straight_line() {
        let path = vec![Point::new(0.0, 0.0, 0.0), Point::new(30.0, 0.0, 5.0)];
        let traj = Trajectory::new(&path, TrajectoryLimits::QUADROTOR).unwrap();
        check_limits(&traj);
        // Long enough to cruise: accelerate 1.5 s, cruise, brake 1.5 s.
        let cruise = traj.length() - 3.0 * 3.0 / 2.0;
        assert!((traj.duration() - (3.0 + cruise / 3.0)).abs() < 0.05, "{}", traj.duration());
    }

    #[test]
    fn curvature_limits_speed_on_a_tight_circle() {
        let traj = Trajectory::new(&circle_path(2.0, 1.0), TrajectoryLimits::ROVER).unwrap();
        check_limits(&traj);
        // sqrt(a_lat · R) = sqrt(2) m/s < the 2 m/s limit.
        let mid = traj.sample(traj.duration() / 2.0);
        assert!((mid.speed - 2f64.sqrt()).abs() < 0.02, "{}", mid.speed);
        // Centripetal acceleration points at the centre (the 400-gon's
        // chords make the sampled curvature ripple by about 1 %).
        let inward = -mid.position.normalize();
        assert!(mid.acceleration.normalize().dot(&inward) > 0.97, "{mid:?}");
    }

    #[test]
    fn a_zig_zag_path_respects_every_limit() {
        let path: Vec<Point> =
            (0..20).map(|i| Point::new(i as f64 * 2.0, if i % 2 == 0 { 0.0 } else { 1.5 }, 0.0)).collect();
        let smoothed = crate::smooth::NaturalSpline::fit(&path).sample(0.05).0;
        check_limits(&Trajectory::new(&smoothed, TrajectoryLimits::QUADROTOR).unwrap());
    }

    #[test]
    fn yaw_follows_the_heading_and_is_continuous() {
        let traj = Trajectory::new(&circle_path(5.0, 1.5), TrajectoryLimits::QUADROTOR).unwrap();
        let mut prev = traj.sample(0.0).yaw;
        assert!((prev - std::f64::consts::FRAC_PI_2).abs() < 0.05);
        for k in 1..1000 {
            let y = traj.sample(traj.duration() * k as f64 / 1000.0).yaw;
            assert!((y - prev).abs() < 0.1);
            prev = y;
        }
        assert!(prev > 3.0 * std::f64::consts::PI, "unwrapped over 1.5 turns: {prev}");
    }

    #[test]
    fn bad_input_is_an_error() {
        let p = Point::new(1.0, 2.0, 3.0);
        assert_eq!(Trajectory::new(&[p, p], TrajectoryLimits::QUADROTOR).unwrap_err(), TrajectoryError::Degenerate);
        assert_eq!(Trajectory::new(&[p], TrajectoryLimits::QUADROTOR).unwrap_err(), TrajectoryError::Degenerate);
        let nan = Point::new(f64::NAN, 0.0, 0.0);
        assert_eq!(Trajectory::new(&[p, nan], TrajectoryLimits::QUADROTOR).unwrap_err(), TrajectoryError::NonFinite);
        let bad = TrajectoryLimits { max_speed: 0.0, ..TrajectoryLimits::QUADROTOR };
        assert!(
            matches!(Trajectory::new(&[p, p * 2.0], bad), Err(TrajectoryError::BadLimit(m)) if m.contains("max_speed"))
        );
    }

    #[test]
    fn csv_is_in_file_coordinates() {
        let path = vec![Point::new(0.0, 0.0, 0.0), Point::new(3.0, 4.0, 0.0)];
        let traj = Trajectory::new(&path, TrajectoryLimits::ROVER).unwrap();
        let mut out = Vec::new();
        traj.write_csv(&mut out, 0.5, [1000.0, 2000.0, 10.0]).unwrap();
        let text = String::from_utf8(out).unwrap();
        let mut lines = text.lines();
        assert_eq!(lines.next(), Some("t,s,x,y,z,v,a"));
        assert!(lines.next().unwrap().starts_with("0.0000,0.0000,1000.0000,2000.0000,10.0000,0.0000"));
        let last = text.lines().last().unwrap();
        assert!(last.contains(",1003.0000,2004.0000,10.0000,0.0000,"), "{last}");
    }
}
