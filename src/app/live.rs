//! `--foxglove [HOST:PORT]`: the app's state fed to the live view
//! ([`crate::report::recording::live::LiveServer`]) as it changes — the
//! scene when a plan comes, then each run's poses and telemetry (at 60 Hz
//! of simulated time), replans, collisions, LiDAR returns (10 Hz) and the
//! verdict. The same messages as a `foxglove` recording, from the same
//! builders.

use std::sync::Arc;

use bevy::prelude::*;

use bto_core::world::{Motion, MovingShape};

use crate::app::record::{collision_text, replan_text, sample, verdict_text};
use crate::app::sets::SimSystems;
use crate::app::sim::planning::PlanState;
use crate::app::sim::vehicle::monitor::telemetry_header;
use crate::app::sim::vehicle::sensing::{Perception, sensed_voxels};
use crate::app::sim::vehicle::{Flight, Route, SimState, SimStatus};
use crate::app::sim::verdict::Verdict;
use crate::report::recording::live::LiveServer;
use crate::report::recording::{Event, Level, Replanned, Scan};

/// Every this many physics steps a pose goes out (240 Hz / 4 = 60 Hz).
const STEP_EVERY: usize = 4;
/// LiDAR returns go out at most this often, simulated s.
const SCAN_EVERY_S: f64 = 0.1;

pub struct LivePlugin {
    pub server: Arc<LiveServer>,
}

/// What the live view has been sent of the current scene and run.
#[derive(Resource)]
pub struct LiveFeed {
    pub server: Arc<LiveServer>,
    /// The plan and the run (by their addresses) last sent.
    scene: (usize, usize),
    steps: usize,
    replans: usize,
    replan_events: usize,
    collisions: usize,
    last_scan: f64,
    sensed: usize,
    /// The scene's telemetry columns and coordinate system, made once a
    /// run (not every frame).
    columns: Vec<String>,
    georef: Option<bto_core::geo::Georef>,
}

impl Plugin for LivePlugin {
    fn build(&self, app: &mut App) {
        app.insert_resource(LiveFeed {
            server: self.server.clone(),
            scene: (0, 0),
            steps: 0,
            replans: 0,
            replan_events: 0,
            collisions: 0,
            last_scan: f64::NEG_INFINITY,
            sensed: usize::MAX,
            columns: Vec::new(),
            georef: None,
        })
        .add_systems(Update, feed.in_set(SimSystems::Record));
    }
}

/// Send what changed since the last frame.
fn feed(
    mut live: ResMut<LiveFeed>,
    plan: Res<PlanState>,
    sim: Res<SimState>,
    flight: Res<Flight>,
    route: Res<Route>,
    verdict: Res<Verdict>,
    perception: Query<&Perception>,
) {
    let Some(o) = &plan.outcome else { return };
    let live = &mut *live;
    let cloud = &o.cloud;
    let frame = cloud.frame();
    let obstacles: &[MovingShape] = sim.mission.as_ref().map_or(&[], |m| &m.obstacles[..]);
    let key = (Arc::as_ptr(o) as usize, sim.mission.as_ref().map_or(0, |m| Arc::as_ptr(m) as usize));
    let new_run = key != live.scene || flight.telemetry.len() < live.steps;
    if new_run {
        live.columns = telemetry_header(&cloud.units);
        live.georef = crate::mission::export::georef(o.scenario.crs.as_deref(), cloud).ok();
    }
    let server = live.server.clone();
    let columns = std::mem::take(&mut live.columns);
    server.with(&columns, |ch| {
        if new_run || server.scene_wanted() {
            ch.scene(cloud, o.scenario.params.seed, Some(&o.result), obstacles);
        }
        if new_run {
            live.scene = key;
            (live.steps, live.replans, live.replan_events, live.collisions) = (0, 0, 0, 0);
            (live.last_scan, live.sensed) = (f64::NEG_INFINITY, usize::MAX);
        }
        let moving: &[MovingShape] =
            if obstacles.iter().any(|o| !matches!(o.motion, Motion::Still)) { obstacles } else { &[] };
        let georef = live.georef.as_ref();
        for k in (live.steps.next_multiple_of(STEP_EVERY)..flight.telemetry.len()).step_by(STEP_EVERY) {
            let s = sample(&frame, &flight.telemetry[k]);
            let fix = georef.filter(|_| k % 24 == 0).and_then(|g| {
                let f = cloud.to_file(&s.position);
                g.to_wgs84(f.x, f.y).ok().map(|(lat, lon)| (lat, lon, f.z * cloud.units.vertical.metres()))
            });
            ch.step(k, &s, &columns, moving, fix);
        }
        live.steps = flight.telemetry.len();
        if let Some(c) = &route.course {
            for (i, p) in c.pieces().iter().enumerate().skip(1 + live.replans) {
                ch.replan(i - 1, &Replanned { t: p.t0, path: p.trajectory.points().to_vec() });
            }
            live.replans = c.pieces().len().saturating_sub(1);
        }
        for (k, e) in route.replans.iter().enumerate().skip(live.replan_events) {
            ch.event(&Event { t: e.t, level: Level::Warning, text: replan_text(k, e) });
        }
        live.replan_events = route.replans.len();
        for c in flight.collisions.iter().skip(live.collisions) {
            ch.event(&Event { t: c.t, level: Level::Error, text: collision_text(c) });
        }
        live.collisions = flight.collisions.len();
        if verdict.is_changed()
            && let Some(v) = &verdict.0
        {
            let t = flight.telemetry.last().map_or(0.0, |s| s.t);
            let level = if v.passed { Level::Info } else { Level::Error };
            ch.event(&Event { t, level, text: verdict_text(v) });
        }
        if let (Ok(p), Some(last)) = (perception.single(), flight.telemetry.last())
            && sim.status == SimStatus::Running
            && last.t - live.last_scan >= SCAN_EVERY_S
        {
            let since = live.last_scan as f32;
            let returns =
                p.returns.iter().filter(|(_, t)| *t > since).map(|(e, _)| [e.x as f32, e.y as f32, e.z as f32]);
            let changed = p.map.len() != live.sensed;
            let sensed = sim.mission.as_ref().filter(|_| changed).map(|m| sensed_voxels(m, &p.map));
            ch.scan(&Scan { t: last.t, returns: returns.collect(), sensed }, p.map.resolution());
            live.last_scan = last.t;
            live.sensed = p.map.len();
        }
    });
    live.columns = columns;
    if let Some(last) = flight.telemetry.last() {
        server.time(last.t);
    }
}
