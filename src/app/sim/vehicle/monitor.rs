//! After each physics step, in order: telemetry (with the clearance to the
//! nearest obstacle: the core's k-d tree and building columns, or, from a
//! rover's footprint, its ground grid's solid cells — the very cells its
//! physics holds as colliders), collisions (rapier contacts with obstacle
//! colliders, or too little clearance), and the end of the run (goal,
//! timeout, a rover that stalled).

use bevy::prelude::*;
use bevy_rapier3d::prelude::*;

use bto_core::Point;
use bto_core::vehicle::VehicleKind;
use bto_core::vehicle::clearance::air_clearance_near;

use super::brain::{QuadBrain, RoverBrain};
use super::clearance::{CLEARANCE_CAP, footprint_shape_distance};
use super::sensing::Perception;
use super::state::{
    Collision, CollisionKind, Flight, Mission, Obstacle, Route, SimEnd, SimState, SimStatus, TelemetrySample,
    VehicleBody,
};
use crate::app::frame::from_bevy_vec;

/// What the vehicle's body is and does this step.
type VehicleQuery<'w, 's> = Query<
    'w,
    's,
    (
        Entity,
        &'static Transform,
        &'static Velocity,
        Option<&'static QuadBrain>,
        Option<&'static RoverBrain>,
        Option<&'static Perception>,
    ),
    With<VehicleBody>,
>;

/// What the monitor keeps between steps, on the vehicle's body (a new run
/// spawns a new body, so it starts afresh); nobody else reads it.
#[derive(Component, Default)]
pub struct MonitorState {
    /// The cloud points near the vehicle, for the clearance...
    near: bto_core::vehicle::clearance::NearPoints,
    /// ... and a rover's solid cells near its footprint, and what the
    /// nearest is (its clearance's).
    near_cells: bto_core::world::NearCells,
    nearest_solid: Option<bto_core::world::Contact>,
    /// The scenario obstacle the clearance was measured to, if it was one.
    nearest_obstacle: Option<usize>,
    /// When a rover last made headway, and where along its path (s, m).
    headway: Option<(f64, f64)>,
}

/// Distance from the vehicle to the scenario's obstacles where they are at
/// `t`, capped: to the nearest one (and which it is), and to the nearest
/// that the map lacks. A rover measures from its footprint across the band
/// of heights that it runs into.
struct ObstacleDistances {
    nearest: Option<(usize, f64)>,
    unknown: f64,
}

fn obstacle_distances(m: &Mission, p: &Point, yaw: f64, t: f64) -> ObstacleDistances {
    let mut out = ObstacleDistances { nearest: None, unknown: CLEARANCE_CAP };
    for (i, o) in m.obstacles.iter().enumerate() {
        let s = o.at(t);
        let d = match m.kind {
            VehicleKind::Rover => footprint_shape_distance(m, &s, p, yaw),
            _ => s.distance(p),
        }
        .min(CLEARANCE_CAP);
        if out.nearest.is_none_or(|(_, n)| d < n) {
            out.nearest = Some((i, d));
        }
        if !o.known {
            out.unknown = out.unknown.min(d);
        }
    }
    out
}

/// The telemetry CSV's column names, each with its unit: positions in the
/// file's coordinates and units (`x_ft`, `z_m`, …; `_file` for a unit
/// without a short name), everything else SI in the local frame's axes
/// (x east, y north, z up).
pub fn telemetry_header(units: &bto_core::cloud::Units) -> Vec<String> {
    use bto_core::cloud::units::LinearUnit;
    let suffix = |u: LinearUnit| match u {
        LinearUnit::Metre => "m",
        LinearUnit::Foot => "ft",
        LinearUnit::UsFoot => "ftus",
        LinearUnit::Other(_) => "file",
    };
    let (h, v) = (suffix(units.horizontal), suffix(units.vertical));
    let mut cols = vec!["t_s".to_string()];
    for prefix in ["", "ref_"] {
        if prefix == "ref_" {
            cols.extend(["vx_m_s", "vy_m_s", "vz_m_s"].map(String::from));
        }
        cols.extend([format!("{prefix}x_{h}"), format!("{prefix}y_{h}"), format!("{prefix}z_{v}")]);
    }
    cols.extend(
        [
            "clearance_m",
            "tracking_error_m",
            "rotor_1_rad_s",
            "rotor_2_rad_s",
            "rotor_3_rad_s",
            "rotor_4_rad_s",
            "steer_rad",
            "engine_force_n",
            "speed_m_s",
            "wind_x_m_s",
            "wind_y_m_s",
            "wind_z_m_s",
            "rays",
            "returns",
            "sensed_voxels",
            "unknown_distance_m",
        ]
        .map(String::from),
    );
    cols
}

/// One telemetry row, as [`telemetry_header`] names its columns
/// (positions in the file's coordinates).
pub fn telemetry_row(frame: &bto_core::cloud::Frame, s: &TelemetrySample) -> [f64; 26] {
    let to_file = |p: &Point| Point::from(frame.to_file([p.x, p.y, p.z]));
    let p = to_file(&s.position);
    let r = to_file(&s.reference);
    let v = s.velocity;
    [
        s.t,
        p.x,
        p.y,
        p.z,
        v.x,
        v.y,
        v.z,
        r.x,
        r.y,
        r.z,
        s.clearance,
        s.tracking_error,
        s.rotors[0],
        s.rotors[1],
        s.rotors[2],
        s.rotors[3],
        s.steer,
        s.engine,
        s.speed,
        s.air.x,
        s.air.y,
        s.air.z,
        s.rays as f64,
        s.returns as f64,
        s.sensed_voxels as f64,
        s.unknown_distance,
    ]
}

/// After each physics step, in order: telemetry, collisions, the end of
/// the run (one system: three would cost a quadrotor step a twentieth of
/// its time in scheduling alone).
pub fn monitor(
    mut sim: ResMut<SimState>,
    mut flight: ResMut<Flight>,
    route: Res<Route>,
    vehicles: VehicleQuery,
    mut watch: Query<&mut MonitorState, With<VehicleBody>>,
    obstacles: Query<&Obstacle>,
    mut contacts: MessageReader<CollisionEvent>,
) {
    // Read every step, so that no contact of an earlier run is seen later.
    let events: Vec<CollisionEvent> = contacts.read().copied().collect();
    if sim.status != SimStatus::Running {
        return;
    }
    let Some(m) = sim.mission.clone() else { return };
    let Ok(mut w) = watch.single_mut() else { return };
    record_telemetry(&mut flight, &route, &mut w, &m, &vehicles);
    detect_collisions(&mut flight, &w, &m, &vehicles, &obstacles, &events);
    let progress = vehicles.single().ok().and_then(|(.., rover, _)| rover).map(|r| r.progress);
    check_end(&mut sim, &mut flight, &route, &mut w, &m, progress);
}

/// A rover that gains less than this along its path...
const STALL_PROGRESS_M: f64 = 0.2;
/// ... in this long, while it is not waiting for a replan, has stalled, s.
pub const STALL_S: f64 = 10.0;

/// Has the rover, at `progress` along its path, stalled? Keeps the last
/// time it made headway in `w.headway`; a wait for a replan is headway.
fn stalled(flight: &Flight, route: &Route, w: &mut MonitorState, progress: f64) -> bool {
    let t = flight.time();
    let waiting = route.course.as_ref().is_some_and(|c| c.current().brake.is_some());
    match w.headway {
        Some((t0, s)) if !waiting && progress < s + STALL_PROGRESS_M => t - t0 >= STALL_S,
        _ => {
            w.headway = Some((t, progress));
            false
        }
    }
}

/// One telemetry sample (position, velocity, the reference, tracking
/// error, clearance, commands) and the run's statistics.
fn record_telemetry(flight: &mut Flight, route: &Route, w: &mut MonitorState, m: &Mission, vehicles: &VehicleQuery) {
    let Ok((_, t, v, quad, rover, perception)) = vehicles.single() else { return };
    flight.steps += 1;
    let time = flight.time();
    let position = from_bevy_vec(t.translation);
    let velocity = from_bevy_vec(v.linear);
    let forward = from_bevy_vec(t.rotation * Vec3::X);
    let yaw = forward.y.atan2(forward.x);
    let (reference, tracking_error, clearance) = match m.kind {
        VehicleKind::Rover => {
            // Cross-track error of the chassis centre, on the ground.
            let (d, q) =
                rover.map_or((0.0, [position.x, position.y]), |r| r.pursuit.distance_to_path([position.x, position.y]));
            let z = m.ground.as_ref().map_or(position.z, |g| g.ground_at(q[0], q[1]));
            // From the footprint to the cells the physics holds as solid.
            let f = m.vehicle.rover.footprint_at([position.x, position.y], yaw);
            let (clearance, what) =
                m.ground.as_ref().map_or((CLEARANCE_CAP, None), |g| w.near_cells.distance(g, &f, CLEARANCE_CAP));
            w.nearest_solid = what;
            (Point::new(q[0], q[1], z), d, clearance)
        }
        _ => {
            let r = route.course.as_ref().map_or_else(|| m.trajectory.sample(time), |c| c.sample(time)).position;
            let clearance = air_clearance_near(&m.scene, &mut w.near, &position, CLEARANCE_CAP);
            (r, (position - r).norm(), clearance)
        }
    };
    let near = obstacle_distances(m, &position, yaw, time);
    let unknown_distance = near.unknown;
    let clearance = near.nearest.map_or(clearance, |(_, d)| clearance.min(d));
    w.nearest_obstacle = near.nearest.filter(|(_, d)| *d <= clearance + 1e-9).map(|(i, _)| i);
    let q = crate::app::frame::from_bevy_quat(t.rotation);
    let sample = TelemetrySample {
        t: time,
        position,
        attitude: [q.i, q.j, q.k, q.w],
        velocity,
        reference,
        tracking_error,
        clearance,
        rotors: quad.map_or([0.0; 4], |q| q.command),
        steer: rover.map_or(0.0, |r| r.steer),
        engine: rover.map_or(0.0, |r| r.engine),
        speed: velocity.norm(),
        air: quad.map_or(Point::zeros(), |q| q.air),
        rays: perception.map_or(0, |p| p.rays),
        returns: perception.map_or(0, |p| p.hits),
        sensed_voxels: perception.map_or(0, |p| p.map.len() as u32),
        unknown_distance,
    };
    let prev = flight.telemetry.last().map(|s| s.position);
    flight.telemetry.push(sample);
    let steps = flight.steps as f64;
    let s = &mut flight.summary;
    if let Some(p) = prev {
        s.distance_m += (position - p).norm();
    } else {
        s.min_clearance_m = f64::INFINITY;
    }
    s.min_clearance_m = s.min_clearance_m.min(clearance);
    s.max_tracking_error_m = s.max_tracking_error_m.max(tracking_error);
    s.sq_error_sum += tracking_error * tracking_error;
    s.rms_tracking_error_m = (s.sq_error_sum / steps).sqrt();
    s.final_distance_to_goal_m = (position - m.goal).norm();
    s.sim_time_s = time;
    if let Some(q) = quad {
        let (lo, hi) = q.command.iter().fold((f64::MAX, f64::MIN), |(a, b), w| (a.min(*w), b.max(*w)));
        s.rotor_min_rad_s = Some(s.rotor_min_rad_s.map_or(lo, |x| x.min(lo)));
        s.rotor_max_rad_s = Some(s.rotor_max_rad_s.map_or(hi, |x| x.max(hi)));
    }
}

/// Collisions this step: rapier contacts of the vehicle with an obstacle
/// collider, or a clearance below the vehicle's size (file coordinates).
fn detect_collisions(
    flight: &mut Flight,
    w: &MonitorState,
    m: &Mission,
    vehicles: &VehicleQuery,
    obstacles: &Query<&Obstacle>,
    events: &[CollisionEvent],
) {
    let Some(last) = flight.telemetry.last().copied() else { return };
    let Ok((me, ..)) = vehicles.single() else { return };
    let touched: Option<Obstacle> = events.iter().find_map(|e| match e {
        CollisionEvent::Started(a, b, _) if *a == me => obstacles.get(*b).ok().copied(),
        CollisionEvent::Started(a, b, _) if *b == me => obstacles.get(*a).ok().copied(),
        _ => None,
    });
    let q = m.cloud.to_file(&last.position);
    let position = [q.x, q.y, q.z];
    if let Some(o) = touched {
        flight.collisions.push(Collision { t: last.t, position, kind: CollisionKind::Contact, with: o.name(m) });
    }
    if m.too_near(last.clearance) {
        // Too near: a scenario obstacle by name when it is the nearest, else
        // what the rover's nearest solid cell is.
        let with = match (w.nearest_obstacle, w.nearest_solid) {
            (Some(i), _) => Obstacle::Scenario(i).name(m),
            (None, Some(k)) => k.name().into(),
            (None, None) => "obstacle".into(),
        };
        flight.collisions.push(Collision { t: last.t, position, kind: CollisionKind::Clearance, with });
    }
    flight.summary.collisions = flight.collisions.len();
}

/// The end of a run: a collision, the goal reached (at rest, after the
/// trajectory's time for flyers), the simulated time limit, or a rover
/// that made no headway for [`STALL_S`].
fn check_end(
    sim: &mut ResMut<SimState>,
    flight: &mut Flight,
    route: &Route,
    w: &mut MonitorState,
    m: &Mission,
    rover_progress: Option<f64>,
) {
    let Some(last) = flight.telemetry.last().copied() else { return };
    let (time, position, velocity) = (last.t, last.position, last.velocity);
    let tol = m.expect.goal_tolerance;
    let at_goal = match m.kind {
        VehicleKind::Rover => (position - m.goal).xy().norm() <= tol && velocity.norm() < 0.1,
        _ => {
            let end = route.course.as_ref().map_or(m.trajectory.duration(), |c| c.end_time());
            time >= end && (position - m.goal).norm() <= tol && velocity.norm() < 0.25
        }
    };
    let end = if !flight.collisions.is_empty() {
        Some(SimEnd::Collision)
    } else if at_goal {
        flight.summary.reached_goal = true;
        flight.summary.time_to_goal_s = Some(time);
        Some(SimEnd::ReachedGoal)
    } else if time >= m.expect.sim_time_limit {
        Some(SimEnd::Timeout)
    } else if rover_progress.is_some_and(|s| stalled(flight, route, w, s)) {
        Some(SimEnd::Stalled)
    } else {
        None
    };
    if let Some(e) = end {
        info!("simulation ended after {time:.2} s: {e:?}");
        sim.status = SimStatus::Finished(e);
    }
}

/// Telemetry as CSV: positions (`x,y,z`, `ref_x,ref_y,ref_z`) in file
/// coordinates and units, velocities, clearance and tracking error in
/// metres (per second), then the vehicle's commands.
pub fn write_telemetry_csv(path: &std::path::Path, sim: &SimState, flight: &Flight) -> Result<(), csv::Error> {
    let frame = sim.mission.as_ref().map_or(bto_core::cloud::Frame::from([0.0; 3]), |m| m.cloud.frame());
    let units = sim.mission.as_ref().map_or(bto_core::cloud::Units::METRES, |m| m.cloud.units);
    let mut w = csv::Writer::from_path(path)?;
    w.write_record(telemetry_header(&units))?;
    for s in &flight.telemetry {
        let row = telemetry_row(&frame, s);
        w.write_record(row.iter().map(|x| format!("{x:.4}")))?;
    }
    w.flush()?;
    Ok(())
}
