//! The app's edge towards recordings: the app's state after a run as a
//! [`crate::report::recording::Recording`] (plain data), written as MCAP
//! (a Foxglove file or a rosbag2 folder) — by the headless runner, or in
//! the window by [`RecordPlugin`] (`gui --record`) each time a run ends.

use std::path::Path;

use bevy::prelude::*;

use crate::app::sets::SimSystems;
use crate::app::sim::planning::PlanState;
use crate::app::sim::scenario::ActiveScenario;
use crate::app::sim::vehicle::monitor::{telemetry_header, telemetry_row};
use crate::app::sim::vehicle::sensing::Perception;
use crate::app::sim::vehicle::{RecordScans, Run, SimState, SimStatus};
use crate::app::sim::verdict::Verdict;
use crate::mission::scenario::Scenario;
use crate::mission::verdict::{Outcome, RunVerdict};
use crate::report::recording::{Event, Level, Profile, Recording, RecordingError, Replanned, Sample, write_recording};

/// Record the run the app just finished (`verdict`) to `path`. A run that
/// planned nothing has nothing to record: `Ok(false)`.
pub fn record_run(
    world: &World,
    scenario: &Scenario,
    verdict: &RunVerdict,
    path: &Path,
    profile: Profile,
) -> Result<bool, RecordingError> {
    let Some(o) = &world.resource::<PlanState>().outcome else { return Ok(false) };
    let run = Run::of(world);
    let cloud = &o.cloud;
    let frame = cloud.frame();
    let samples: Vec<Sample> = run.flight.telemetry.iter().map(|s| sample(&frame, s)).collect();
    let columns = telemetry_header(&cloud.units);
    // Each trajectory that took over from the plan's.
    let replans: Vec<Replanned> = run.route.course.as_ref().map_or(Vec::new(), |c| {
        c.pieces().iter().skip(1).map(|p| Replanned { t: p.t0, path: p.trajectory.points().to_vec() }).collect()
    });
    let events = events_of(run, verdict);
    let obstacles = run.sim.mission.as_ref().map_or(Vec::new(), |m| m.obstacles.to_vec());
    let georef = crate::mission::export::georef(scenario.crs.as_deref(), cloud).ok();
    // The sensor's scans, where it kept them.
    let perception = world.try_query::<&Perception>().and_then(|mut q| q.iter(world).next());
    let scans = perception.and_then(|p| p.log.as_ref()).map_or(&[][..], |l| &l.scans[..]);
    let sensed_voxel = perception.map_or(0.0, |p| p.map.resolution());
    let rec = Recording {
        scenario: scenario.cloud.display().to_string(),
        cloud,
        georef: georef.as_ref(),
        plan: Some(&o.result),
        samples: &samples,
        columns: &columns,
        replans: &replans,
        obstacles: &obstacles,
        events: &events,
        scans,
        sensed_voxel,
        seed: scenario.params.seed,
    };
    write_recording(&rec, path, profile)?;
    Ok(true)
}

/// A telemetry sample as a recording's step.
pub fn sample(frame: &bto_core::cloud::Frame, s: &crate::app::sim::vehicle::TelemetrySample) -> Sample {
    Sample {
        t: s.t,
        position: s.position,
        attitude: s.attitude,
        reference: s.reference,
        row: telemetry_row(frame, s).to_vec(),
    }
}

/// The text of the `k`-th replan (0-based).
pub fn replan_text(k: usize, e: &crate::app::sim::vehicle::ReplanEvent) -> String {
    match (&e.failure, e.path_length) {
        (Some(f), _) => format!("replan {}: the path is blocked {:.1} m ahead; {f}", k + 1, e.conflict_distance),
        (None, Some(l)) => {
            format!("replan {}: the path is blocked {:.1} m ahead; a new path of {l:.1} m", k + 1, e.conflict_distance)
        }
        (None, None) => format!("replan {}: the path is blocked {:.1} m ahead", k + 1, e.conflict_distance),
    }
}

/// The text of a collision.
pub fn collision_text(c: &crate::app::sim::vehicle::Collision) -> String {
    format!(
        "collision ({} with {}) at [{:.2}, {:.2}, {:.2}]",
        c.kind,
        c.with_name(),
        c.position[0],
        c.position[1],
        c.position[2]
    )
}

/// The verdict's `/events` line.
pub fn verdict_text(verdict: &RunVerdict) -> String {
    let word = if verdict.passed { "PASS" } else { "FAIL" };
    format!("verdict: {word} ({}): {}", verdict.outcome.as_str(), verdict.reason)
}

/// Replans, collisions (with what) and the verdict, in time order.
fn events_of(run: Run<'_>, verdict: &RunVerdict) -> Vec<Event> {
    let Run { sim, flight, route } = run;
    let mut out = Vec::new();
    for (k, e) in route.replans.iter().enumerate() {
        out.push(Event { t: e.t, level: Level::Warning, text: replan_text(k, e) });
    }
    for c in &flight.collisions {
        out.push(Event { t: c.t, level: Level::Error, text: collision_text(c) });
    }
    let end = flight.telemetry.last().map_or(0.0, |s| s.t);
    let level = match verdict.outcome {
        Outcome::Pass => Level::Info,
        _ => Level::Error,
    };
    let ended = matches!(sim.status, SimStatus::Finished(_) | SimStatus::Failed(_));
    let at = if ended { end } else { 0.0 };
    out.push(Event { t: at, level, text: verdict_text(verdict) });
    out.sort_by(|a, b| a.t.total_cmp(&b.t));
    out
}

/// `gui --record PATH`: each run the app simulates is recorded when its
/// verdict comes, the first to `PATH`, later ones beside it as
/// `<stem>-2.mcap`, `<stem>-3.mcap`, ... (bag folders `<stem>-2/`, ...).
pub struct RecordPlugin {
    pub path: std::path::PathBuf,
    pub profile: Profile,
}

/// Where the window's runs are recorded, and how many were.
#[derive(Resource, Debug, Clone)]
pub struct RecordTarget {
    pub path: std::path::PathBuf,
    pub profile: Profile,
    pub written: u32,
}

impl RecordTarget {
    /// The `k`-th run's place (1-based).
    pub fn place(&self, k: u32) -> std::path::PathBuf {
        let first = self.profile.place_at(&self.path);
        if k <= 1 {
            return first;
        }
        let stem = first.file_stem().map_or("run".into(), |s| s.to_string_lossy().into_owned());
        let name = match first.extension() {
            Some(e) => format!("{stem}-{k}.{}", e.to_string_lossy()),
            None => format!("{stem}-{k}"),
        };
        first.with_file_name(name)
    }
}

impl Plugin for RecordPlugin {
    fn build(&self, app: &mut App) {
        app.insert_resource(RecordTarget { path: self.path.clone(), profile: self.profile, written: 0 })
            .insert_resource(RecordScans(true))
            .add_systems(Update, record_finished.in_set(SimSystems::Record));
    }
}

/// When a flight's verdict comes, record it (with the world, after this
/// frame's systems).
fn record_finished(verdict: Res<Verdict>, sim: Res<SimState>, mut commands: Commands) {
    if !verdict.is_changed() || sim.mission.is_none() {
        return;
    }
    let Some(v) = verdict.0.clone() else { return };
    commands.queue(move |world: &mut World| {
        let scenario = world.resource::<ActiveScenario>().0.clone();
        let mut target = world.resource::<RecordTarget>().clone();
        let path = target.place(target.written + 1);
        match record_run(world, &scenario, &v, &path, target.profile) {
            Ok(true) => {
                target.written += 1;
                info!("recorded the run to {}", path.display());
                world.insert_resource(target);
            }
            Ok(false) => {}
            Err(e) => warn!("{e}"),
        }
    });
}
