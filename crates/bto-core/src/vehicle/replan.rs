//! Replanning while a vehicle moves: the `[replan]` settings, the course
//! it follows (trajectories that take over from one another, braking
//! along the path while a replan is computed), the check of the path ahead
//! against an updated map, and the start of a replanned trajectory that is
//! continuous in position and velocity with the reference it replaces.

use std::sync::Arc;

use serde::{Deserialize, Serialize};

use super::trajectory::{Reference, Trajectory, TrajectoryError, TrajectoryLimits};
use crate::geom::Point;
use crate::world::CollisionWorld;

/// A scenario's `[replan]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ReplanParams {
    /// After each scan, the path ahead is checked this far: the farther of
    /// `lookahead_s` at the current speed and `lookahead_m`.
    pub lookahead_s: f64,
    pub lookahead_m: f64,
    /// The planner's iteration budget for one replan.
    pub max_iters: usize,
    /// The app's wall-clock cap on one replan, ms (the headless run plans
    /// to the iteration budget only, so that it stays deterministic).
    pub max_ms: f64,
    /// The planning time charged to the simulated clock, s: the new
    /// trajectory takes over this long after the conflict was seen.
    pub latency_s: f64,
    /// While a replan is computed, the vehicle brakes along its path when
    /// the conflict is nearer than this along it, m, and keeps going when
    /// it is farther.
    pub brake_distance_m: f64,
    /// More replans than this (that gave a new path) end the run as
    /// `blocked`.
    pub max_replans: u32,
    /// When a replan finds no way (a rover's goal cut off, or no path in
    /// the budget), the vehicle holds and tries again every second; still
    /// none after this long, s, the run ends as `blocked`. Moving
    /// obstacles pass; a closed street does not.
    pub block_wait_s: f64,
}

impl Default for ReplanParams {
    fn default() -> Self {
        Self {
            lookahead_s: 4.0,
            lookahead_m: 12.0,
            max_iters: 20_000,
            max_ms: 100.0,
            latency_s: 0.2,
            brake_distance_m: 10.0,
            max_replans: 10,
            block_wait_s: 5.0,
        }
    }
}

impl ReplanParams {
    /// The first bad field, named as the scenario writes it.
    pub fn validate(&self) -> Result<(), ReplanError> {
        let e = |key, message: String| Err(ReplanError { key, message });
        for (key, v) in [
            ("lookahead_s", self.lookahead_s),
            ("lookahead_m", self.lookahead_m),
            ("max_ms", self.max_ms),
            ("latency_s", self.latency_s),
            ("brake_distance_m", self.brake_distance_m),
            ("block_wait_s", self.block_wait_s),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return e(key, format!("must be a number ≥ 0, got {v}"));
            }
        }
        if self.lookahead_s <= 0.0 && self.lookahead_m <= 0.0 {
            return e("lookahead_s", "or lookahead_m must be positive".into());
        }
        if self.max_iters == 0 {
            return e("max_iters", "must be at least 1".into());
        }
        Ok(())
    }

    /// How far ahead to check at `speed`, m.
    pub fn lookahead(&self, speed: f64) -> f64 {
        (self.lookahead_s * speed.max(0.0)).max(self.lookahead_m)
    }
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("replan.{key} {message}")]
pub struct ReplanError {
    pub key: &'static str,
    pub message: String,
}

/// Braking along a trajectory from local time `t` (its arc length `s` and
/// speed `v` then) at `decel` until at rest.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Brake {
    pub t: f64,
    pub s: f64,
    pub v: f64,
    pub decel: f64,
}

/// One trajectory of a course, from course time `t0` on.
#[derive(Debug, Clone)]
pub struct Piece {
    pub t0: f64,
    pub trajectory: Arc<Trajectory>,
    pub brake: Option<Brake>,
}

/// What a vehicle follows: its first trajectory, and each one that took
/// over from it.
#[derive(Debug, Clone)]
pub struct Course {
    pieces: Vec<Piece>,
}

impl Course {
    pub fn new(trajectory: Trajectory) -> Self {
        Self { pieces: vec![Piece { t0: 0.0, trajectory: Arc::new(trajectory), brake: None }] }
    }

    pub fn pieces(&self) -> &[Piece] {
        &self.pieces
    }

    /// The trajectory followed now (the last one).
    pub fn current(&self) -> &Piece {
        self.pieces.last().expect("a course has a trajectory")
    }

    /// When the current trajectory arrives (at rest at its end).
    pub fn end_time(&self) -> f64 {
        let p = self.current();
        p.t0 + p.trajectory.duration()
    }

    /// The reference at course time `t`.
    pub fn sample(&self, t: f64) -> Reference {
        let k = self.pieces.partition_point(|p| p.t0 <= t).saturating_sub(1);
        let p = &self.pieces[k];
        let local = t - p.t0;
        match p.brake {
            Some(b) if local >= b.t => {
                let stop = if b.decel > 0.0 { b.v / b.decel } else { 0.0 };
                let dt = (local - b.t).min(stop);
                let s = b.s + b.v * dt - 0.5 * b.decel * dt * dt;
                let speed = (b.v - b.decel * dt).max(0.0);
                let (position, tangent, kappa, yaw) = p.trajectory.at_s(s);
                let accel = if speed > 0.0 { -b.decel } else { 0.0 };
                Reference {
                    t,
                    s,
                    position,
                    velocity: tangent * speed,
                    acceleration: tangent * accel + kappa * speed * speed,
                    yaw,
                    speed,
                    accel,
                }
            }
            _ => {
                let mut r = p.trajectory.sample(local);
                r.t = t;
                r
            }
        }
    }

    /// Brake along the current trajectory from course time `t` (a second
    /// call while braking changes nothing).
    pub fn brake(&mut self, t: f64, decel: f64) {
        let r = self.sample(t);
        let p = self.pieces.last_mut().expect("a course has a trajectory");
        if p.brake.is_none() {
            p.brake = Some(Brake { t: t - p.t0, s: r.s, v: r.speed, decel });
        }
    }

    /// `trajectory` takes over at course time `t`.
    pub fn take_over(&mut self, t: f64, trajectory: Trajectory) {
        self.pieces.push(Piece { t0: t, trajectory: Arc::new(trajectory), brake: None });
    }

    /// The path ahead of the reference at `t`, `distance` metres along it
    /// (to where braking stops, when braking).
    pub fn ahead(&self, t: f64, distance: f64) -> Vec<Point> {
        let r = self.sample(t);
        let p = self.current();
        let distance = match p.brake {
            Some(b) if b.decel > 0.0 => distance.min((b.s + b.v * b.v / (2.0 * b.decel) - r.s).max(0.0)),
            _ => distance,
        };
        p.trajectory.ahead(r.s, distance)
    }
}

/// Where a path first runs into the world's obstacles: the point and its
/// distance along the path.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Conflict {
    pub position: Point,
    pub distance: f64,
}

/// The first conflict of the polyline `path` with `world` (segments of
/// about `spacing` metres are checked).
pub fn find_conflict(world: &dyn CollisionWorld, path: &[Point], spacing: f64) -> Option<Conflict> {
    let mut along = 0.0;
    let mut from = *path.first()?;
    let mut last = from;
    let mut seg = 0.0;
    let check = |a: &Point, b: &Point, along: f64| {
        world.first_hit(a, b).map(|t| {
            let position = a + (b - a) * t;
            Conflict { position, distance: along + (position - a).norm() }
        })
    };
    for p in &path[1..] {
        seg += (p - last).norm();
        last = *p;
        if seg >= spacing {
            if let Some(c) = check(&from, p, along) {
                return Some(c);
            }
            along += (p - from).norm();
            from = *p;
            seg = 0.0;
        }
    }
    if seg > 0.0 { check(&from, &last, along) } else { None }
}

/// Where a replanned path starts, given the reference state it takes over
/// from: the planner's start (ahead along the current velocity by about
/// the distance to stop, so that the new path leaves in the direction the
/// vehicle moves) and the lead-in from the reference to it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReplanStart {
    pub position: Point,
    pub speed: f64,
    /// The planner starts here (= `position` when at rest).
    pub plan_from: Point,
}

impl ReplanStart {
    /// `free`: whether the lead-in segment is clear in the updated map.
    pub fn new(reference: &Reference, limits: &TrajectoryLimits, free: impl Fn(&Point, &Point) -> bool) -> Self {
        let (position, speed) = (reference.position, reference.speed);
        if speed < 0.05 {
            return Self { position, speed: 0.0, plan_from: position };
        }
        let dir = reference.velocity / reference.velocity.norm();
        let mut lead = (speed * speed / (2.0 * limits.max_accel)).max(0.5);
        while lead >= 0.1 {
            let to = position + dir * lead;
            if free(&position, &to) {
                return Self { position, speed, plan_from: to };
            }
            lead /= 2.0;
        }
        Self { position, speed, plan_from: position }
    }

    /// The trajectory over `path` (the planner's, from `plan_from`), led in
    /// from the reference and starting at its speed.
    pub fn trajectory(&self, path: &[Point], limits: TrajectoryLimits) -> Result<Trajectory, TrajectoryError> {
        let mut pts = Vec::with_capacity(path.len() + 1);
        if (self.plan_from - self.position).norm() > 1e-9 {
            pts.push(self.position);
        }
        pts.extend_from_slice(path);
        Trajectory::from_speed(&pts, limits, self.speed)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::Aabb;
    use crate::world::{Shape, ShapeWorld};

    fn straight(len: f64) -> Trajectory {
        Trajectory::new(&[Point::zeros(), Point::new(len, 0.0, 0.0)], TrajectoryLimits::QUADROTOR).unwrap()
    }

    #[test]
    fn the_conflict_check_catches_a_wall_on_the_path() {
        let course = Course::new(straight(60.0));
        let wall = Shape::Box { center: Point::new(30.0, 0.0, 0.0), half: Point::new(0.2, 5.0, 5.0), yaw: 0.0 };
        let world = ShapeWorld::new(vec![wall], 1.0, Aabb::new(Point::repeat(-100.0), Point::repeat(100.0)));
        // 12 m ahead from the start: not yet.
        let near = course.ahead(0.0, 12.0);
        assert!(find_conflict(&world, &near, 0.5).is_none());
        let far = course.ahead(0.0, 40.0);
        let c = find_conflict(&world, &far, 0.5).expect("the wall is on the path");
        assert!((c.position.x - 28.8).abs() < 0.05 && (c.distance - 28.8).abs() < 0.05, "{c:?}");
    }

    #[test]
    fn braking_follows_the_path_to_rest() {
        let mut course = Course::new(straight(60.0));
        let t = 5.0;
        let before = course.sample(t);
        course.brake(t, 2.0);
        let at = course.sample(t);
        assert!((at.position - before.position).norm() < 1e-9 && (at.speed - before.speed).abs() < 1e-9);
        let later = course.sample(t + 10.0);
        assert_eq!(later.speed, 0.0);
        let stop = before.s + before.speed * before.speed / 4.0;
        assert!((later.s - stop).abs() < 1e-6);
        assert!((later.position.y).abs() < 1e-9);
    }

    #[test]
    fn a_replanned_trajectory_is_continuous_in_position_and_velocity() {
        let limits = TrajectoryLimits::QUADROTOR;
        let mut course = Course::new(straight(60.0));
        let t = 4.0;
        let r = course.sample(t);
        assert!(r.speed > 1.0);
        let start = ReplanStart::new(&r, &limits, |_, _| true);
        assert!(start.plan_from.x > r.position.x);
        // A new path that turns left after the lead-in.
        let path = [start.plan_from, start.plan_from + Point::new(5.0, 5.0, 0.0), Point::new(40.0, 20.0, 0.0)];
        let new = start.trajectory(&path, limits).unwrap();
        course.take_over(t, new);
        let eps = 1e-4;
        let (a, b) = (course.sample(t - eps), course.sample(t + eps));
        assert!((a.position - b.position).norm() < 1e-3, "{:?} → {:?}", a.position, b.position);
        assert!((a.velocity - b.velocity).norm() < 1e-2, "{:?} → {:?}", a.velocity, b.velocity);
        let at = course.sample(t);
        assert!((at.position - r.position).norm() < 1e-9 && (at.speed - r.speed).abs() < 1e-9);
        // The heading turns no faster than the limit (within the spread that
        // interpolating between samples adds), across the turn too.
        let mut last = course.sample(t).yaw;
        let mut u = t;
        while u < course.end_time() {
            u += 0.01;
            let y = course.sample(u).yaw;
            assert!(
                (y - last).abs() <= super::super::trajectory::REPLAN_YAW_RATE * 0.01 * 1.5,
                "yaw jumped at {u}: {last} -> {y}"
            );
            last = y;
        }
        // It arrives where the new path ends.
        assert!((course.sample(course.end_time() + 1.0).position - Point::new(40.0, 20.0, 0.0)).norm() < 1e-9);
    }
}
