//! The runner's edge towards recordings: the app's state after a run as a
//! [`crate::report::recording::Recording`] (plain data), written as MCAP
//! (a Foxglove file or a rosbag2 folder).

use std::path::Path;

use bevy::prelude::*;

use crate::app::sim::planning::PlanState;
use crate::app::sim::vehicle::monitor::{telemetry_header, telemetry_row};
use crate::app::sim::vehicle::sensing::Perception;
use crate::app::sim::vehicle::{SimState, SimStatus};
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
    let sim = world.resource::<SimState>();
    let cloud = &o.cloud;
    let frame = cloud.frame();
    let samples: Vec<Sample> = sim
        .telemetry
        .iter()
        .map(|s| Sample {
            t: s.t,
            position: s.position,
            attitude: s.attitude,
            reference: s.reference,
            row: telemetry_row(&frame, s).to_vec(),
        })
        .collect();
    let columns = telemetry_header(&cloud.units);
    // Each trajectory that took over from the plan's.
    let replans: Vec<Replanned> = sim.course.as_ref().map_or(Vec::new(), |c| {
        c.pieces().iter().skip(1).map(|p| Replanned { t: p.t0, path: p.trajectory.points().to_vec() }).collect()
    });
    let events = events_of(sim, verdict);
    let obstacles = sim.mission.as_ref().map_or(Vec::new(), |m| m.obstacles.to_vec());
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

/// Replans, collisions (with what) and the verdict, in time order.
fn events_of(sim: &SimState, verdict: &RunVerdict) -> Vec<Event> {
    let mut out = Vec::new();
    for (k, e) in sim.replans.iter().enumerate() {
        let text = match (&e.failure, e.path_length) {
            (Some(f), _) => format!("replan {}: the path is blocked {:.1} m ahead; {f}", k + 1, e.conflict_distance),
            (None, Some(l)) => {
                format!(
                    "replan {}: the path is blocked {:.1} m ahead; a new path of {l:.1} m",
                    k + 1,
                    e.conflict_distance
                )
            }
            (None, None) => format!("replan {}: the path is blocked {:.1} m ahead", k + 1, e.conflict_distance),
        };
        out.push(Event { t: e.t, level: Level::Warning, text });
    }
    for c in &sim.collisions {
        let text = format!(
            "collision ({} with {}) at [{:.2}, {:.2}, {:.2}]",
            c.kind,
            c.with_name(),
            c.position[0],
            c.position[1],
            c.position[2]
        );
        out.push(Event { t: c.t, level: Level::Error, text });
    }
    let end = sim.telemetry.last().map_or(0.0, |s| s.t);
    let level = match verdict.outcome {
        Outcome::Pass => Level::Info,
        _ => Level::Error,
    };
    let word = if verdict.passed { "PASS" } else { "FAIL" };
    let ended = matches!(sim.status, SimStatus::Finished(_) | SimStatus::Failed(_));
    let at = if ended { end } else { 0.0 };
    out.push(Event {
        t: at,
        level,
        text: format!("verdict: {word} ({}): {}", verdict.outcome.as_str(), verdict.reason),
    });
    out.sort_by(|a, b| a.t.total_cmp(&b.t));
    out
}
