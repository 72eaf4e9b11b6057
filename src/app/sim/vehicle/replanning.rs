//! Replanning on what the sensor found: after each scan the path ahead
//! (the farther of `lookahead_s` and `lookahead_m`) is checked against the
//! sensed map; on a conflict BTO-RRT plans again, on the prior map plus the
//! known obstacles plus the sensed layer, from the reference state at the
//! moment the new trajectory will take over (`latency_s` later), to the
//! goal. Meanwhile the vehicle keeps going, or brakes along its path when
//! the conflict is nearer than `brake_distance_m`. The headless run waits
//! for the planner at that moment (an iteration budget, no clock: the same
//! flight bit for bit); the app does not wait, and drops a replan that
//! comes later than that as stale (the vehicle brakes and the next scan
//! asks again).

use std::sync::Arc;
use std::time::Instant;

use bevy::prelude::*;
use bevy::tasks::{AsyncComputeTaskPool, Task, block_on, futures::check_ready};

use bto_core::vehicle::VehicleKind;
use bto_core::vehicle::replan::{Conflict, ReplanStart, find_conflict};
use bto_core::vehicle::{Trajectory, ground_plan};
use bto_core::world::{CollisionWorld, SensedMap, ShapeWorld, Union};
use bto_core::{Control, Pipeline, PipelineResult, Point, StageName, StopReason};

use super::brain::RoverBrain;
use super::sensing::Perception;
use super::state::{Flight, Mission, PHYSICS_HZ, ReplanEvent, Route, SimEnd, SimState, SimStatus, VehicleBody};
use crate::app::frame::from_bevy_vec;

/// Whether replans wait for their planner (headless, deterministic) or
/// are dropped when late (the app's window).
#[derive(Resource, Debug, Clone, Copy, PartialEq, Eq)]
pub struct ReplanWait(pub bool);

impl Default for ReplanWait {
    fn default() -> Self {
        Self(true)
    }
}

/// What a replan came to.
pub struct Replanned {
    pub trajectory: Result<Trajectory, Refused>,
    pub iterations: usize,
    pub ms: f64,
}

/// Why a replan gave no trajectory; `blocked`: no path can exist (a
/// rover's goal in another drivable component).
#[derive(Debug, Clone)]
pub struct Refused {
    pub message: String,
    pub blocked: bool,
}

impl Refused {
    /// No path this time (another try may find one).
    fn new(message: String) -> Self {
        Self { message, blocked: false }
    }
}

/// A replan under way.
pub struct Pending {
    /// When the new trajectory takes over (a physics step), s.
    pub apply_at: f64,
    task: Task<Replanned>,
    /// Its entry in `Route::replans`.
    event: usize,
    conflict: Conflict,
}

/// No way was found: the vehicle holds (brakes to rest) and tries again.
#[derive(Debug, Clone, Copy)]
pub struct Holding {
    /// Since when, and the last try, s.
    pub since: f64,
    pub last: f64,
    pub conflict: Conflict,
}

/// The vehicle's replanner (with its sensor).
#[derive(Component, Default)]
pub struct Replanner {
    pub pending: Option<Pending>,
    pub holding: Option<Holding>,
}

/// While holding after a replan found no way, it tries again this often, s.
const RETRY_S: f64 = 1.0;

/// After each step: take over a finished replan, or check the path ahead
/// after a scan and start one; while holding (no way was found), try again
/// every second until `block_wait_s` has passed.
pub fn replan(
    mut sim: ResMut<SimState>,
    flight: Res<Flight>,
    mut route: ResMut<Route>,
    wait: Res<ReplanWait>,
    mut q: Query<(&Transform, &mut Perception, &mut Replanner, Option<&RoverBrain>), With<VehicleBody>>,
) {
    if sim.status != SimStatus::Running {
        return;
    }
    let Some(m) = sim.mission.clone() else { return };
    let Ok((tf, mut perception, mut replanner, rover)) = q.single_mut() else { return };
    let replanner = &mut *replanner;
    let now = flight.time();
    if let Some(p) = &replanner.pending {
        // Nothing changes (the route and the run untouched) until its time.
        if now + 0.5 / PHYSICS_HZ >= p.apply_at {
            collect(&mut sim, &mut route, &m, replanner, wait.0, now);
        }
        return;
    }
    let scanned = std::mem::take(&mut perception.scan_ended);
    let Some(conflict) = conflict_ahead(&route, &m, replanner, &perception, rover, scanned, now) else { return };
    let taken = route.replans.iter().filter(|e| e.applied_at.is_some()).count() as u32;
    if taken >= m.replan.max_replans {
        let msg = format!(
            "the way to the goal stayed blocked after {taken} replans (replan.max_replans): a sensed obstacle {:.1} m ahead",
            conflict.distance
        );
        end_blocked(&mut sim, msg);
        return;
    }
    let position = from_bevy_vec(tf.translation);
    start(&mut route, &m, replanner, &perception, rover, position, conflict, wait.0, now);
}

/// The pending replan, once its time has come: it takes over, or (late,
/// in the window) the vehicle brakes and asks again after the next scan.
fn collect(
    sim: &mut ResMut<SimState>,
    route: &mut Route,
    m: &Mission,
    replanner: &mut Replanner,
    wait: bool,
    now: f64,
) {
    let Some(p) = replanner.pending.as_mut() else { return };
    let done = if wait { Some(block_on(&mut p.task)) } else { check_ready(&mut p.task) };
    let p = replanner.pending.take().expect("checked above");
    let Some(r) = done else {
        if let Some(c) = route.course.as_mut() {
            c.brake(now, m.limits.max_accel);
        }
        let e = &mut route.replans[p.event];
        e.failure = Some("stale: the planner took longer than replan.latency_s".into());
        return;
    };
    take_over(sim, route, m, replanner, p, r, now);
}

/// Where the path ahead first runs into what was sensed (after a scan), or,
/// holding at rest, the conflict it holds for, now and then.
fn conflict_ahead(
    route: &Route,
    m: &Mission,
    replanner: &Replanner,
    perception: &Perception,
    rover: Option<&RoverBrain>,
    scanned: bool,
    now: f64,
) -> Option<Conflict> {
    if let Some(h) = replanner.holding {
        return (now - h.last >= RETRY_S).then_some(h.conflict);
    }
    if !scanned {
        return None;
    }
    // The path ahead, against the sensed layer (the prior map does not
    // change, and the course was planned on it).
    let course = route.course.as_ref()?;
    let distance = m.replan.lookahead(course.sample(now).speed);
    let ahead: Vec<Point> = match rover {
        Some(r) => {
            let z = 0.5 * perception.map.resolution();
            let pts = course.current().trajectory.ahead(r.progress, distance);
            pts.iter().map(|p| Point::new(p.x, p.y, z)).collect()
        }
        None => course.ahead(now, distance),
    };
    find_conflict(&perception.map, &ahead, 0.5)
}

/// Brake if the conflict is near (or it holds at rest), and plan from where
/// the vehicle will be when the replan's latency has passed.
#[allow(clippy::too_many_arguments)]
fn start(
    route: &mut Route,
    m: &Arc<Mission>,
    replanner: &mut Replanner,
    perception: &Perception,
    rover: Option<&RoverBrain>,
    position: Point,
    conflict: Conflict,
    wait: bool,
    now: f64,
) {
    let flat = m.kind == VehicleKind::Rover;
    let braked = replanner.holding.is_some() || conflict.distance < m.replan.brake_distance_m;
    let apply_at = ((now + m.replan.latency_s) * PHYSICS_HZ).ceil() / PHYSICS_HZ;
    let Some(course) = route.course.as_mut() else { return };
    if braked {
        course.brake(now, m.limits.max_accel);
    }
    let predicted = course.sample(apply_at);
    let map = perception.map.clone();
    let k = route.replans.len();
    let task = spawn_replan(m, map, predicted, position, rover.map(|r| r.speed_now), k as u64, !wait, flat);
    route.replans.push(ReplanEvent {
        t: now,
        position,
        conflict: conflict_point(&conflict, flat, m),
        conflict_distance: conflict.distance,
        braked,
        iterations: 0,
        planning_ms: 0.0,
        path_length: None,
        applied_at: None,
        failure: None,
    });
    info!(
        "replan {}: the path is blocked {:.1} m ahead at t = {now:.2} s ({})",
        k + 1,
        conflict.distance,
        if braked { "braking" } else { "keeps going" }
    );
    if let Some(h) = replanner.holding.as_mut() {
        h.last = now;
    }
    replanner.pending = Some(Pending { apply_at, task, event: k, conflict });
}

fn conflict_point(c: &Conflict, flat: bool, m: &Mission) -> Point {
    match (&m.ground, flat) {
        (Some(g), true) => Point::new(c.position.x, c.position.y, g.ground_at(c.position.x, c.position.y)),
        _ => c.position,
    }
}

fn end_blocked(sim: &mut SimState, msg: String) {
    warn!("{msg}");
    sim.blocked = Some(msg);
    sim.status = SimStatus::Finished(SimEnd::Blocked);
}

fn take_over(
    sim: &mut ResMut<SimState>,
    route: &mut Route,
    m: &Mission,
    replanner: &mut Replanner,
    p: Pending,
    r: Replanned,
    now: f64,
) {
    let e = &mut route.replans[p.event];
    e.iterations = r.iterations;
    e.planning_ms = r.ms;
    match r.trajectory {
        Ok(t) => {
            e.path_length = Some(t.length());
            e.applied_at = Some(p.apply_at);
            info!("replan {}: a new path of {:.1} m takes over at t = {:.2} s", p.event + 1, t.length(), p.apply_at);
            replanner.holding = None;
            if let Some(c) = route.course.as_mut() {
                c.take_over(p.apply_at, t);
            }
        }
        Err(refused) => {
            e.failure = Some(refused.message.clone());
            let h = replanner.holding.get_or_insert(Holding { since: now, last: now, conflict: p.conflict });
            if now - h.since >= m.replan.block_wait_s {
                let why = if refused.blocked { "the goal cannot be reached" } else { "no way round was found" };
                let msg = format!("{why} for {:.1} s (replan.block_wait_s): {}", now - h.since, refused.message);
                end_blocked(sim, msg);
                return;
            }
            warn!("replan {} found no way: {} (holding)", p.event + 1, refused.message);
            // Hold: brake to rest along the path; try again in a while.
            if let Some(c) = route.course.as_mut() {
                c.brake(now, m.limits.max_accel);
            }
        }
    }
}

/// Plan again on a copy of the sensed map, off the main thread.
#[allow(clippy::too_many_arguments)]
fn spawn_replan(
    m: &Arc<Mission>,
    map: SensedMap,
    predicted: bto_core::vehicle::Reference,
    position: Point,
    rover_speed: Option<f64>,
    k: u64,
    capped: bool,
    flat: bool,
) -> Task<Replanned> {
    let m = m.clone();
    let params = crate::mission::settings::replan_params(&m.params, &m.replan, k);
    let budget = std::time::Duration::try_from_secs_f64(m.replan.max_ms / 1e3).unwrap_or(std::time::Duration::MAX);
    AsyncComputeTaskPool::get().spawn(async move {
        let t0 = Instant::now();
        let control = if capped { Control::default().with_time_budget(budget) } else { Control::default() };
        let (trajectory, iterations) = if flat {
            let speed = rover_speed.unwrap_or(0.0);
            followed(plan_rover(&m, &map, position, &params, &control), |pts| {
                Trajectory::from_speed(pts, m.limits, speed)
            })
        } else {
            let empty = ShapeWorld::new(Vec::new(), 0.0, m.scene.world.bounds());
            let known = m.known.as_deref().unwrap_or(&empty);
            let world = Union(&m.scene.world, Union(known, &map));
            let start = ReplanStart::new(&predicted, &m.limits, |a, b| world.segment_free(a, b));
            let out = Pipeline::run(&world, start.plan_from, m.goal, &params, &control)
                .map_err(|e| Refused::new(e.map_points(|p| m.cloud.to_file(p)).to_string()));
            followed(out, |pts| start.trajectory(pts, m.limits))
        };
        Replanned { trajectory, iterations, ms: t0.elapsed().as_secs_f64() * 1e3 }
    })
}

/// The trajectory a replan's result gives (`build` times its smoothed
/// path), and its iterations.
fn followed(
    out: Result<PipelineResult, Refused>,
    build: impl FnOnce(&[Point]) -> Result<Trajectory, bto_core::vehicle::TrajectoryError>,
) -> (Result<Trajectory, Refused>, usize) {
    let out = match out {
        Ok(out) => out,
        Err(refused) => return (Err(refused), 0),
    };
    let iterations = out.plan.iterations;
    let trajectory = match (out.plan.stop, out.stage(StageName::Smoothed).or(out.best())) {
        (StopReason::Found, Some(s)) => build(&s.points).map_err(|e| Refused::new(e.to_string())),
        (stop, _) => {
            Err(Refused::new(format!("no path round the sensed obstacles: {stop:?} after {iterations} iterations")))
        }
    };
    (trajectory, iterations)
}

/// A rover's replan: its ground grid with the sensed cells blocked, from
/// where it is now.
fn plan_rover(
    m: &Mission,
    map: &SensedMap,
    position: Point,
    params: &bto_core::PipelineParams,
    control: &Control<'_>,
) -> Result<PipelineResult, Refused> {
    let g = m.ground.as_ref().ok_or_else(|| Refused::new("the rover has no ground grid".into()))?;
    let h = map.resolution() / 2.0;
    let cells: Vec<usize> =
        map.occupied().iter().flat_map(|c| g.cells_in(c.x - h, c.y - h, c.x + h, c.y + h)).collect();
    let grid = g.with_obstacles(cells);
    let start = Point::new(position.x, position.y, grid.ground_at(position.x, position.y));
    let goal = Point::new(m.goal.x, m.goal.y, grid.ground_at(m.goal.x, m.goal.y));
    ground_plan::plan_on_ground(&grid, start, goal, params, control).map_err(|e| {
        let blocked = matches!(e, ground_plan::GroundPlanError::Unreachable { .. });
        Refused { message: e.map_points(|p| m.cloud.to_file(p)).to_string(), blocked }
    })
}
