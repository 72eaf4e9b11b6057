//! `gui --screenshot out.png --after-frames N`: render, save, exit — and
//! `gui --fps-frames N`: measure frames per second, print, exit. Both wait
//! until the cloud is loaded and planning has finished (or failed), then
//! count frames, so the image shows what a user sees.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use bevy::prelude::*;
use bevy::render::view::screenshot::{Capturing, Screenshot, save_to_disk};

use crate::app::sim::cloud::{CloudStatus, LoadedCloud};
use crate::app::sim::planning::{PlanState, PlanStatus};

/// What the run should do before exiting on its own.
#[derive(Resource, Debug, Clone, Default)]
pub struct AutoExit {
    pub screenshot: Option<PathBuf>,
    pub after_frames: u32,
    pub fps_frames: Option<u32>,
    /// Give up waiting for the scene after this long.
    pub timeout: Option<Duration>,
    /// Wait until the vehicle has flown this many simulated seconds (or
    /// its run ended) before the screenshot.
    pub after_sim_seconds: Option<f64>,
}

#[derive(Resource, Default)]
struct Progress {
    settled_frames: u32,
    fps_start: Option<Instant>,
    fps_count: u32,
    requested: bool,
    started: Option<Instant>,
}

pub struct ScreenshotPlugin {
    /// Take a screenshot or measure frames per second, then exit.
    pub auto_exit: Option<AutoExit>,
}

impl Plugin for ScreenshotPlugin {
    fn build(&self, app: &mut App) {
        if let Some(a) = &self.auto_exit {
            app.insert_resource(a.clone());
        }
        app.init_resource::<Progress>().add_systems(Last, drive.run_if(resource_exists::<AutoExit>));
    }
}

fn settled(cloud: &CloudStatus, plan: &PlanState) -> bool {
    let cloud_done = matches!(cloud, CloudStatus::Ready | CloudStatus::Failed(_));
    let plan_done = !matches!(plan.status, PlanStatus::Queued | PlanStatus::Running | PlanStatus::Cancelling);
    cloud_done && plan_done
}

/// Where the frame-rate measurement is.
enum Timing {
    NotYet,
    Measuring,
    Done,
}

/// Warm up (mesh uploads of big clouds take frames), then time `n` frames
/// and print the rate.
fn time_frames(p: &mut Progress, n: u32, points: usize) -> Timing {
    if p.settled_frames == 40 {
        p.fps_start = Some(Instant::now());
        p.fps_count = 0;
        return Timing::Measuring;
    }
    let Some(t0) = p.fps_start else { return Timing::NotYet };
    p.fps_count += 1;
    if p.fps_count < n {
        return Timing::Measuring;
    }
    let s = t0.elapsed().as_secs_f64();
    println!("fps: {:.2} over {n} frames ({:.1} ms per frame, {points} points)", n as f64 / s, 1e3 * s / n as f64);
    p.fps_start = None;
    Timing::Done
}

#[allow(clippy::too_many_arguments)]
fn drive(
    mut commands: Commands,
    auto: Res<AutoExit>,
    cloud: Res<CloudStatus>,
    loaded: Res<LoadedCloud>,
    plan: Res<PlanState>,
    mut p: ResMut<Progress>,
    capturing: Query<(), With<Capturing>>,
    sim: Option<Res<crate::app::sim::vehicle::SimState>>,
    flight: Option<Res<crate::app::sim::vehicle::Flight>>,
    mut exit: MessageWriter<AppExit>,
) {
    let started = *p.started.get_or_insert_with(Instant::now);
    let timed_out = auto.timeout.is_some_and(|t| started.elapsed() > t);
    if !settled(&cloud, &plan) && !timed_out {
        return;
    }
    // Optionally wait until the simulation has flown this long.
    if let Some(t) = auto.after_sim_seconds
        && !timed_out
        && sim.as_ref().is_some_and(|s| !s.finished())
        && flight.as_ref().is_some_and(|f| f.time() < t)
    {
        return;
    }
    p.settled_frames += 1;
    if let Some(n) = auto.fps_frames {
        let points = loaded.cloud.as_ref().map_or(0, |c| c.len());
        match time_frames(&mut p, n, points) {
            Timing::Measuring => return,
            Timing::Done if auto.screenshot.is_none() => {
                exit.write(AppExit::Success);
                return;
            }
            Timing::Done | Timing::NotYet => {}
        }
    }
    let Some(path) = &auto.screenshot else { return };
    if !p.requested && p.settled_frames >= auto.after_frames.max(1) {
        p.requested = true;
        info!("saving screenshot to {}", path.display());
        commands.spawn(Screenshot::primary_window()).observe(save_to_disk(path.clone()));
        return;
    }
    if p.requested && capturing.is_empty() && path.exists() {
        if timed_out {
            error!("gave up waiting for the scene; the screenshot shows the state at the time-out");
            exit.write(AppExit::error());
        } else {
            exit.write(AppExit::Success);
        }
    }
}
