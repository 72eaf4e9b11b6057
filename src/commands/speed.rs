//! `bto-sim speed`: the headless runner's real-time factor per scenario,
//! as a campaign's job flies it — a first run (cloud, scene, plan,
//! colliders, flight), then runs in the same app — and where a step's time
//! goes. Prints a Markdown table (BENCHMARKS.md keeps its figures).

use std::path::Path;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use bevy::prelude::*;
use bevy_rapier3d::prelude::PhysicsSet;

use bto_core::vehicle::VehicleKind;
use bto_core::vehicle::clearance::{NearPoints, air_clearance, air_clearance_near};

use crate::app::headless::{Outcome, RunOptions, Runner};
use crate::app::sim::vehicle::{Flight, PHYSICS_HZ, SimState, SimStatus, VehicleSet};
use crate::cli::{CliError, SpeedArgs};
use crate::mission::scenario::Scenario;

/// Time spent in each part of the fixed steps of running simulations,
/// from marker systems at the vehicle sets' boundaries.
#[derive(Resource, Default, Debug, Clone)]
pub struct StepTimes {
    last: Option<Instant>,
    /// Controllers (and the moving obstacles).
    pub control: Duration,
    /// bevy_rapier's sync, rapier's step, the rover's wheels, writeback.
    pub physics: Duration,
    /// LiDAR, telemetry with the clearance, collisions, end, replanning.
    pub sense: Duration,
    pub steps: u64,
}

fn mark_start(sim: Res<SimState>, mut t: ResMut<StepTimes>) {
    t.last = (sim.status == SimStatus::Running).then(Instant::now);
}

fn lap(t: &mut StepTimes) -> Duration {
    let now = Instant::now();
    let d = t.last.map_or(Duration::ZERO, |l| now - l);
    if t.last.is_some() {
        t.last = Some(now);
    }
    d
}

fn mark_control(mut t: ResMut<StepTimes>) {
    let d = lap(&mut t);
    t.control += d;
}

fn mark_physics(mut t: ResMut<StepTimes>) {
    let d = lap(&mut t);
    t.physics += d;
}

fn mark_sense(mut t: ResMut<StepTimes>) {
    let d = lap(&mut t);
    if t.last.is_some() {
        t.sense += d;
        t.steps += 1;
    }
}

/// Add the markers to an app (they cost a few hundred nanoseconds a step:
/// the instrumented run is measured apart from the timed ones).
pub fn instrument(app: &mut App) {
    app.init_resource::<StepTimes>().add_systems(
        FixedUpdate,
        (
            mark_start.before(VehicleSet::Control),
            mark_control.after(VehicleSet::Control).before(PhysicsSet::SyncBackend),
            mark_physics.after(PhysicsSet::Writeback).before(VehicleSet::Sense),
            mark_sense.after(VehicleSet::Sense),
        ),
    );
}

/// One scenario's figures.
struct Row {
    name: String,
    vehicle: String,
    sim_s: f64,
    first_s: f64,
    plan_ms: f64,
    warm_ms: Vec<f64>,
    per_step_us: f64,
    /// The instrumented run's step (markers included).
    marked_us: f64,
    control_us: f64,
    physics_us: f64,
    sense_us: f64,
    /// The clearance of the flown path: with the kept neighbourhood, and
    /// with a k-d query every step.
    clearance_us: Option<(f64, f64)>,
}

pub fn run(args: &SpeedArgs) -> Result<ExitCode, CliError> {
    if args.runs == 0 {
        return Err(CliError::bad("--runs must be at least 1"));
    }
    let paths = crate::commands::headless::expand(&args.scenarios)?;
    let opts = RunOptions {
        asset_root: crate::commands::assets::asset_root(),
        csv_dir: None,
        mcap: None,
        mcap_profile: Default::default(),
        record_passing_below: None,
        live: None,
        live_speed: 1.0,
        wall_limit: Duration::from_secs(900),
        mission_dir: None,
        caches: Default::default(),
    };
    println!(
        "| scenario | vehicle | simulated s | first run s (× real time) | run in the kept app ms, median (× real time) | µs a step | with markers | control | physics | sensing, monitor | schedules, frame | clearance µs: kept points / k-d every step |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|");
    let mut failed = false;
    for path in &paths {
        match measure(path, &opts, args.runs) {
            Ok(Measured::Row(r)) => println!("{}", line(&r)),
            Ok(Measured::Skipped(why)) => eprintln!("{}: {why}, skipped", path.display()),
            Err(e) => {
                eprintln!("{}: {e}", path.display());
                failed = true;
            }
        }
    }
    Ok(if failed { ExitCode::from(2) } else { ExitCode::SUCCESS })
}

/// What a scenario gave: its figures, or why it has none.
enum Measured {
    Row(Box<Row>),
    Skipped(String),
}

/// Why a scenario could not be measured.
#[derive(Debug, thiserror::Error)]
enum SpeedError {
    #[error(transparent)]
    Scenario(#[from] crate::mission::scenario::ScenarioError),
    /// A run ended in an error (the report's reason).
    #[error("{0}")]
    Run(String),
    #[error("the runs did not keep their app to measure")]
    NoApp,
}

fn measure(path: &Path, opts: &RunOptions, runs: usize) -> Result<Measured, SpeedError> {
    let scenario = Scenario::load(path)?;
    if scenario.is_map2d() || scenario.vehicle.kind == VehicleKind::None {
        return Ok(Measured::Skipped("no vehicle flies it".into()));
    }
    let mut runner = Runner::default();
    let csv = "speed.csv";
    let first = runner.campaign_run(&scenario, path, opts, csv, 0, 1);
    if first.outcome == Outcome::Error {
        return Err(SpeedError::Run(first.reason));
    }
    if first.sim_time_s <= 0.0 {
        return Ok(Measured::Skipped(format!("nothing flew ({})", first.reason)));
    }
    let mut warm_ms = Vec::new();
    let mut steps = 0.0;
    for k in 1..=runs as u64 {
        let r = runner.campaign_run(&scenario, path, opts, csv, k, 1);
        if r.outcome == Outcome::Error {
            return Err(SpeedError::Run(r.reason));
        }
        warm_ms.push(r.wall_time_s * 1e3);
        steps = (r.sim_time_s * PHYSICS_HZ).round();
    }
    let Some(app) = runner.app_mut() else { return Err(SpeedError::NoApp) };
    instrument(app);
    let r = runner.campaign_run(&scenario, path, opts, csv, runs as u64 + 1, 1);
    if r.outcome == Outcome::Error {
        return Err(SpeedError::Run(r.reason));
    }
    let app = runner.app_mut().ok_or(SpeedError::NoApp)?;
    let t = app.world().get_resource::<StepTimes>().cloned().ok_or(SpeedError::NoApp)?;
    let sim = app.world().resource::<SimState>();
    let flight = app.world().resource::<Flight>();
    let n = t.steps.max(1) as f64;
    let us = |d: Duration| d.as_secs_f64() * 1e6 / n;
    let clearance_us = sim.mission.as_ref().filter(|m| m.kind == VehicleKind::Quadrotor).map(|m| {
        let positions: Vec<_> = flight.telemetry.iter().map(|s| s.position).collect();
        let cap = crate::app::sim::vehicle::clearance::CLEARANCE_CAP;
        let mut near = NearPoints::default();
        let t0 = Instant::now();
        let a: f64 = positions.iter().map(|p| air_clearance_near(&m.scene, &mut near, p, cap)).sum();
        let kept = t0.elapsed().as_secs_f64() * 1e6 / positions.len().max(1) as f64;
        let t0 = Instant::now();
        let b: f64 = positions.iter().map(|p| air_clearance(&m.scene, p, cap)).sum();
        let every = t0.elapsed().as_secs_f64() * 1e6 / positions.len().max(1) as f64;
        std::hint::black_box((a, b));
        (kept, every)
    });
    let median = median(&warm_ms);
    Ok(Measured::Row(Box::new(Row {
        name: path.file_stem().map_or_else(|| path.display().to_string(), |s| s.to_string_lossy().into_owned()),
        vehicle: first.vehicle.clone(),
        sim_s: first.sim_time_s,
        first_s: first.wall_time_s,
        plan_ms: first.planning.time_ms,
        per_step_us: median * 1e3 / steps.max(1.0),
        marked_us: r.wall_time_s * 1e6 / n,
        warm_ms,
        control_us: us(t.control),
        physics_us: us(t.physics),
        sense_us: us(t.sense),
        clearance_us,
    })))
}

fn median(v: &[f64]) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    s.get(s.len() / 2).copied().unwrap_or(f64::NAN)
}

fn line(r: &Row) -> String {
    let med = median(&r.warm_ms);
    // What the marked step spent outside the three parts: Bevy's loop and
    // schedules between them, the per-frame schedules, the run's reset.
    let between = (r.marked_us - (r.control_us + r.physics_us + r.sense_us)).max(0.0);
    let clearance = r.clearance_us.map_or("–".into(), |(a, b)| format!("{a:.2} / {b:.2}"));
    format!(
        "| {} | {} | {:.1} | {:.2} ({:.0}×, plan {:.0} ms) | {:.1} ({:.0}×) | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {} |",
        r.name,
        r.vehicle,
        r.sim_s,
        r.first_s,
        r.sim_s / r.first_s,
        r.plan_ms,
        med,
        r.sim_s / (med / 1e3),
        r.per_step_us,
        r.marked_us,
        r.control_us,
        r.physics_us,
        r.sense_us,
        between,
        clearance
    )
}
