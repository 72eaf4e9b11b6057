//! One scenario, start to verdict, without a window: plan → trajectory →
//! simulation on the headless plugin group (the same code the desktop app
//! runs), on fixed time steps. 2D maps (planning verdict only) run the
//! core pipeline directly, as `bto-sim plan` does.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use bevy::prelude::*;
use serde::{Deserialize, Serialize};

use bto_core::vehicle::VehicleKind;
use bto_core::{CollisionWorld, GridWorld, PipelineResult};

use super::cloud::{CloudState, CloudStatus};
use super::planning::{PlanState, PlanStatus};
use super::vehicle::{Collision, SimEnd, SimState, SimStatus, write_telemetry_csv};
use super::{AppMode, build_app};
use crate::mission::scenario::{ExpectOutcome, FailReason, Scenario};

/// Physics steps per `App::update` in headless runs.
pub const STEPS_PER_UPDATE: u32 = 48;

/// How a scenario's run ended, before comparing with its `[expect]`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    Pass,
    Fail,
    /// Bad input: the scenario, its cloud or a parameter cannot be used.
    Error,
}

impl Outcome {
    pub fn as_str(self) -> &'static str {
        match self {
            Outcome::Pass => "pass",
            Outcome::Fail => "fail",
            Outcome::Error => "error",
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StageReport {
    pub name: String,
    pub points: usize,
    pub length: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct PlanningReport {
    pub success: bool,
    pub time_ms: f64,
    pub stages: Vec<StageReport>,
    pub nodes: usize,
    pub iterations: usize,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CollisionReport {
    pub t: f64,
    pub position: [f64; 3],
    /// "contact" (rapier) or "clearance" (the monitor).
    pub kind: crate::app::vehicle::monitor::CollisionKind,
    /// terrain, building, cloud points, or obstacle.
    pub with: String,
}

/// One scenario's verdict, as the JSON report holds it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScenarioReport {
    pub scenario: String,
    /// Met its `[expect]`.
    pub passed: bool,
    /// What happened: pass, fail or error.
    pub outcome: Outcome,
    /// One line: why it failed, or what it reached.
    pub reason: String,
    /// `no_path`, `collision`, `timeout`, `clearance`, or "" when it passed.
    pub fail_reason: FailReason,
    pub expected: String,
    pub reached_goal: bool,
    pub collisions: Vec<CollisionReport>,
    pub min_clearance_m: Option<f64>,
    pub final_distance_to_goal_m: Option<f64>,
    pub max_tracking_error_m: Option<f64>,
    pub rms_tracking_error_m: Option<f64>,
    pub distance_m: Option<f64>,
    pub time_to_goal_s: Option<f64>,
    pub rotor_min_rad_s: Option<f64>,
    pub rotor_max_rad_s: Option<f64>,
    pub sim_time_s: f64,
    pub wall_time_s: f64,
    /// Simulated seconds per wall second of the simulation phase.
    pub real_time_factor: Option<f64>,
    pub seed: u64,
    pub vehicle: String,
    pub planning: PlanningReport,
    pub telemetry_csv: Option<String>,
    /// Lengths, distances, speeds in metres; collision positions in the
    /// cloud's file units (absent for 2D maps and runs that loaded no cloud).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub units: Option<crate::report::UnitsReport>,
}

impl ScenarioReport {
    fn new(scenario: &Path) -> Self {
        Self {
            scenario: scenario.display().to_string(),
            passed: false,
            outcome: Outcome::Error,
            reason: String::new(),
            fail_reason: FailReason::Unspecified,
            expected: String::new(),
            reached_goal: false,
            collisions: Vec::new(),
            min_clearance_m: None,
            final_distance_to_goal_m: None,
            max_tracking_error_m: None,
            rms_tracking_error_m: None,
            distance_m: None,
            time_to_goal_s: None,
            rotor_min_rad_s: None,
            rotor_max_rad_s: None,
            sim_time_s: 0.0,
            wall_time_s: 0.0,
            real_time_factor: None,
            seed: 0,
            vehicle: String::new(),
            planning: PlanningReport::default(),
            telemetry_csv: None,
            units: None,
        }
    }

    fn error(mut self, msg: String, t0: Instant) -> Self {
        self.outcome = Outcome::Error;
        self.passed = false;
        self.reason = msg;
        self.wall_time_s = t0.elapsed().as_secs_f64();
        self
    }
}

/// Options of a headless run.
#[derive(Debug, Clone)]
pub struct RunOptions {
    pub asset_root: PathBuf,
    /// Write telemetry into this folder (see [`telemetry_file_names`]).
    pub csv_dir: Option<PathBuf>,
    /// Give up on a scenario after this much wall time.
    pub wall_limit: Duration,
}

/// Telemetry file names for a list of scenarios: `<stem>.csv`, or
/// `<stem>-<k>.csv` (k its 1-based place in the list) where two scenarios
/// share a stem, so that no run overwrites another's.
pub fn telemetry_file_names(paths: &[PathBuf]) -> Vec<String> {
    let stem = |p: &PathBuf| p.file_stem().map_or("scenario".into(), |s| s.to_string_lossy().into_owned());
    paths
        .iter()
        .enumerate()
        .map(|(k, p)| {
            let s = stem(p);
            if paths.iter().filter(|q| stem(q) == s).count() > 1 {
                format!("{s}-{}.csv", k + 1)
            } else {
                format!("{s}.csv")
            }
        })
        .collect()
}

/// Run one scenario file to its verdict (telemetry, with a `csv_dir`, to
/// `csv_name` in it). Never panics on bad input: errors come back as an
/// `Error` outcome with the reason.
pub fn run_scenario(path: &Path, opts: &RunOptions, csv_name: &str) -> ScenarioReport {
    let t0 = Instant::now();
    let report = ScenarioReport::new(path);
    let scenario = match Scenario::load(path) {
        Ok(s) => s,
        Err(e) => return report.error(e.to_string(), t0),
    };
    if let Some(missing) = scenario.cloud_files().into_iter().find(|c| !c.is_file()) {
        let what = if missing.is_dir() { "is a folder, not a cloud file" } else { "no such file" };
        return report.error(format!("{}: cloud {}: {what}", path.display(), missing.display()), t0);
    }
    let mut report = report;
    report.seed = scenario.params.seed;
    report.vehicle = scenario.vehicle.kind.name().to_string();
    report.expected = match scenario.expect.outcome {
        ExpectOutcome::Pass => "pass".into(),
        ExpectOutcome::Fail => format!("fail {}", scenario.expect.reason.as_str()).trim().to_string(),
    };
    let mut r = if scenario.is_map2d() {
        run_map2d(&scenario, report, t0)
    } else {
        run_app(&scenario, csv_name, report, opts, t0)
    };
    r.wall_time_s = t0.elapsed().as_secs_f64();
    r
}

fn planning_report(result: &PipelineResult) -> PlanningReport {
    PlanningReport {
        success: result.success(),
        time_ms: result.total_time_ms,
        stages: result
            .stages
            .iter()
            .map(|s| StageReport { name: s.name.as_str().to_string(), points: s.points.len(), length: s.length })
            .collect(),
        nodes: result.plan.start_tree.len() + result.plan.goal_tree.len(),
        iterations: result.plan.iterations,
    }
}

/// Compare what happened with the scenario's `[expect]`.
fn judge(scenario: &Scenario, mut r: ScenarioReport, failure: Option<(FailReason, String)>) -> ScenarioReport {
    let e = &scenario.expect;
    match failure {
        None => {
            r.outcome = Outcome::Pass;
            r.passed = e.outcome == ExpectOutcome::Pass;
            if !r.passed {
                r.reason = format!("expected to fail ({}) but it passed: {}", e.reason.as_str(), r.reason);
            }
        }
        Some((why, msg)) => {
            r.outcome = Outcome::Fail;
            r.fail_reason = why;
            r.passed = e.outcome == ExpectOutcome::Fail && (e.reason == FailReason::Unspecified || e.reason == why);
            r.reason = if e.outcome == ExpectOutcome::Fail && !r.passed {
                format!("expected to fail with {} but failed with {}: {msg}", e.reason.as_str(), why.as_str())
            } else {
                msg
            };
        }
    }
    r
}

fn run_map2d(scenario: &Scenario, mut r: ScenarioReport, t0: Instant) -> ScenarioReport {
    let world = match GridWorld::load(&scenario.cloud) {
        Ok(w) => w,
        Err(e) => return r.error(e.to_string(), t0),
    };
    let mut control = bto_core::Control::default();
    if let Some(b) = crate::mission::settings::time_budget(scenario) {
        control = control.with_time_budget(b);
    }
    let result = match crate::mission::plan::plan_on_map(scenario, &world, &control) {
        Ok(res) => res.result,
        Err(e) => return r.error(e.message, t0),
    };
    r.planning = planning_report(&result);
    let failure = match result.best() {
        Some(best) if world.path_free(&best.points) => {
            r.reason = format!("path found: {} {:.1} px", best.name.as_str(), best.length);
            r.reached_goal = true;
            None
        }
        Some(_) => Some((FailReason::Collision, "the planned path collides".to_string())),
        None => Some((
            FailReason::NoPath,
            format!("no path ({:?}) after {} iterations", result.plan.stop, result.plan.iterations),
        )),
    };
    judge(scenario, r, failure)
}

fn run_app(
    scenario: &Scenario,
    csv_name: &str,
    mut r: ScenarioReport,
    opts: &RunOptions,
    t0: Instant,
) -> ScenarioReport {
    let mut app =
        build_app(scenario.clone(), &opts.asset_root, AppMode::Headless { steps_per_update: STEPS_PER_UPDATE });
    let mut sim_started: Option<Instant> = None;
    loop {
        app.update();
        let w = app.world();
        if let CloudStatus::Failed(msg) = &w.resource::<CloudState>().status {
            return r.error(msg.clone(), t0);
        }
        let plan = w.resource::<PlanState>();
        match &plan.status {
            PlanStatus::Failed(f) => return r.error(f.message.clone(), t0),
            PlanStatus::NoPath(_) | PlanStatus::Cancelled => break,
            PlanStatus::Done if scenario.vehicle.kind == VehicleKind::None => break,
            _ => {}
        }
        let sim = w.resource::<SimState>();
        if let SimStatus::Failed(e) = &sim.status {
            return r.error(e.to_string(), t0);
        }
        if sim.status == SimStatus::Running && sim_started.is_none() {
            sim_started = Some(Instant::now());
        }
        if sim.finished() {
            break;
        }
        if t0.elapsed() > opts.wall_limit {
            return r.error(format!("gave up after {:.0} s of wall time", opts.wall_limit.as_secs_f64()), t0);
        }
        if sim.status != SimStatus::Running {
            // Planning runs on the task pool: leave it the CPU.
            std::thread::sleep(Duration::from_millis(2));
        }
    }
    let w = app.world();
    r.units = w.resource::<CloudState>().cloud.as_ref().map(|c| crate::report::UnitsReport::of(&c.units));
    let plan = w.resource::<PlanState>();
    if let Some(o) = &plan.outcome {
        r.planning = planning_report(&o.result);
    }
    if plan.status != PlanStatus::Done {
        let msg = match &plan.status {
            PlanStatus::NoPath(stop) => format!(
                "no path: {stop:?} after {} iterations",
                plan.outcome.as_ref().map_or(0, |o| o.result.plan.iterations)
            ),
            other => format!("no path: {other:?}"),
        };
        return judge(scenario, r, Some((FailReason::NoPath, msg)));
    }
    if scenario.vehicle.kind == VehicleKind::None {
        let best = plan.outcome.as_ref().and_then(|o| o.result.best().map(|s| (s.name, s.length)));
        r.reason = best.map_or("path found".into(), |(n, l)| format!("path found: {} {l:.1} m", n.as_str()));
        r.reached_goal = true;
        return judge(scenario, r, None);
    }
    let sim = w.resource::<SimState>();
    let s = &sim.summary;
    r.reached_goal = s.reached_goal;
    r.collisions = sim.collisions.iter().map(collision_report).collect();
    r.min_clearance_m = Some(s.min_clearance_m);
    r.final_distance_to_goal_m = Some(s.final_distance_to_goal_m);
    r.max_tracking_error_m = Some(s.max_tracking_error_m);
    r.rms_tracking_error_m = Some(s.rms_tracking_error_m);
    r.distance_m = Some(s.distance_m);
    r.time_to_goal_s = s.time_to_goal_s;
    r.rotor_min_rad_s = s.rotor_min_rad_s;
    r.rotor_max_rad_s = s.rotor_max_rad_s;
    r.sim_time_s = s.sim_time_s;
    r.real_time_factor = sim_started.map(|t| s.sim_time_s / t.elapsed().as_secs_f64().max(1e-9));
    if let Some(dir) = &opts.csv_dir {
        let file = dir.join(csv_name);
        if let Err(e) = write_telemetry_csv(&file, sim) {
            return r.error(format!("cannot write {}: {e}", file.display()), t0);
        }
        r.telemetry_csv = Some(file.display().to_string());
    }
    let min_clear = scenario.expect.min_clearance;
    let failure = match sim.status {
        SimStatus::Finished(SimEnd::Collision) => {
            let c = &sim.collisions[0];
            Some((
                FailReason::Collision,
                format!(
                    "collision ({} with {}) at t = {:.2} s at [{:.2}, {:.2}, {:.2}]",
                    c.kind,
                    c.with_name(),
                    c.t,
                    c.position[0],
                    c.position[1],
                    c.position[2]
                ),
            ))
        }
        SimStatus::Finished(SimEnd::Timeout) => Some((
            FailReason::Timeout,
            format!(
                "did not reach the goal within {:.0} s (simulated); {:.2} m from it",
                scenario.expect.sim_time_limit, s.final_distance_to_goal_m
            ),
        )),
        SimStatus::Finished(SimEnd::ReachedGoal) if s.min_clearance_m < min_clear => Some((
            FailReason::Clearance,
            format!("clearance fell to {:.2} m, below the required {min_clear:.2} m", s.min_clearance_m),
        )),
        SimStatus::Finished(SimEnd::ReachedGoal) => {
            r.reason = format!(
                "reached the goal in {:.1} s (simulated), {:.2} m from it; min clearance {:.2} m, max tracking error {:.2} m",
                s.time_to_goal_s.unwrap_or(s.sim_time_s),
                s.final_distance_to_goal_m,
                s.min_clearance_m,
                s.max_tracking_error_m
            );
            None
        }
        _ => return r.error("the simulation did not finish".into(), t0),
    };
    judge(scenario, r, failure)
}

fn collision_report(c: &Collision) -> CollisionReport {
    CollisionReport { t: c.t, position: c.position, kind: c.kind, with: c.with_name().to_string() }
}
