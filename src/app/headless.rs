//! One scenario, start to verdict, without a window: plan → trajectory →
//! simulation on the headless plugin group (the same code the desktop app
//! runs), on fixed time steps. 2D maps (planning verdict only) run the
//! core pipeline directly, as `bto-sim plan` does.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use bevy::prelude::*;

use bto_core::vehicle::VehicleKind;
use bto_core::{CollisionWorld, GridWorld};

use crate::app::AppMode;
use crate::app::sim::cloud::{LoadedCloud, PlanningScene};
use crate::app::sim::planning::PlanState;
use crate::app::sim::scenario::ActiveScenario;
use crate::app::sim::vehicle::{CampaignRun, Flight, RecordScans, Run, SimState, SimStatus, write_telemetry_csv};
use crate::app::sim::verdict::{Verdict, against_expect};
use crate::app::wake::TaskWake;
use crate::mission::scenario::{ExpectOutcome, FailReason, Scenario};
use crate::report::scenario::{CollisionReport, PlanningReport, ScenarioReport};

/// Physics steps per `App::update` in headless runs.
pub const STEPS_PER_UPDATE: u32 = 240;

/// The longest the runner waits between frames for a background task.
const IDLE_WAIT: Duration = Duration::from_millis(10);

/// How a scenario's run ended, before comparing with its `[expect]`.
pub use crate::mission::verdict::Outcome;

/// Options of a headless run.
#[derive(Debug, Clone)]
pub struct RunOptions {
    pub asset_root: PathBuf,
    /// Write telemetry into this folder (see [`telemetry_file_names`]).
    pub csv_dir: Option<PathBuf>,
    /// Give up on a scenario after this much wall time.
    pub wall_limit: Duration,
    /// Export each planned mission into this folder (`<stem>.plan`).
    pub mission_dir: Option<PathBuf>,
    /// Record each run as MCAP (see [`McapTarget`]) ...
    pub mcap: Option<McapTarget>,
    /// ... in this profile.
    pub mcap_profile: crate::report::recording::Profile,
    /// Record a run that meets its expectation only if its minimum
    /// clearance is below this (`None`: every run). A campaign keeps the
    /// recordings of its failed runs and of its worst one, so a job skips
    /// the passing runs that are no worse than one it recorded already.
    pub record_passing_below: Option<f64>,
    /// Serve each run live (`--foxglove`), paced to `live_speed` times real
    /// time.
    pub live: Option<std::sync::Arc<crate::report::recording::live::LiveServer>>,
    pub live_speed: f64,
    /// The decoded clouds and built scenes every app of this run shares
    /// (all its jobs: one clone each).
    pub caches: crate::app::sim::caches::CloudCaches,
}

/// Where recordings go.
#[derive(Debug, Clone, PartialEq)]
pub enum McapTarget {
    /// One recording per scenario in this folder, named as its telemetry
    /// CSV (`<stem>.mcap`, or the bag folder `<stem>/`).
    Dir(PathBuf),
    /// This file, or bag folder (one flight).
    File(PathBuf),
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
    match Scenario::load(path) {
        Ok(s) => run_loaded(&s, path, opts, csv_name),
        Err(e) => ScenarioReport::new(path).error(e.to_string(), t0),
    }
}

/// One job's app, kept from one run of a campaign to the next: a run whose
/// plan the previous one already made starts its simulation in that app
/// (a fresh physics world, the same static colliders, the same plan)
/// instead of building an app, a scene and a plan again. The results are
/// those of a fresh app (tested: any `--jobs` gives the same campaign).
#[derive(Default)]
pub struct Runner {
    kept: Option<(PathBuf, App)>,
    /// The lowest minimum clearance of a passing run this job recorded, per
    /// campaign (scenario file).
    recorded: Option<(PathBuf, f64)>,
}

impl Runner {
    /// The app the last run left (to instrument or inspect it).
    pub fn app_mut(&mut self) -> Option<&mut App> {
        self.kept.as_mut().map(|(_, app)| app)
    }

    /// Run `run` of a campaign of `scenario`: its wind, noise and variation
    /// from stream `run` of the scenario's seed (with a sweep, run `run` is
    /// stream `run mod runs` at value `run div runs`); with
    /// `replan_each_run`, planned with seed `params.seed + run`. `runs`: the
    /// runs per value. In this job's app when it flew the same plan last.
    pub fn campaign_run(
        &mut self,
        scenario: &Scenario,
        path: &Path,
        opts: &RunOptions,
        csv_name: &str,
        run: u64,
        runs: u64,
    ) -> ScenarioReport {
        match campaign_setup(scenario, run, runs) {
            Ok((s, campaign, drawn)) => {
                let below = self.recorded.as_ref().filter(|(p, _)| p == path).map_or(f64::INFINITY, |(_, c)| *c);
                let opts = RunOptions { record_passing_below: Some(below), ..opts.clone() };
                let mut r = self.run_with(&s, path, &opts, csv_name, campaign);
                if let (true, Some(_), Some(c)) = (r.passed, &r.mcap, r.min_clearance_m) {
                    self.recorded = Some((path.to_path_buf(), c.min(below)));
                }
                r.drawn = drawn;
                r
            }
            Err(e) => ScenarioReport::new(path).error(e.to_string(), Instant::now()),
        }
    }

    fn run_with(
        &mut self,
        scenario: &Scenario,
        path: &Path,
        opts: &RunOptions,
        csv_name: &str,
        run: CampaignRun,
    ) -> ScenarioReport {
        let t0 = Instant::now();
        let kept = self.kept.take().filter(|(p, _)| p == path);
        let keep = |app| self.kept = Some((path.to_path_buf(), app));
        let Some(mut app) = kept.and_then(|(_, app)| reusable(app, scenario)) else {
            return run_with_app(scenario, path, opts, csv_name, run, keep);
        };
        app.insert_resource(run);
        app.insert_resource(RecordScans(opts.mcap.is_some()));
        if app.world().resource::<ActiveScenario>().0 != *scenario {
            app.insert_resource(ActiveScenario(scenario.clone()));
        }
        app.world_mut().resource_mut::<crate::app::sim::verdict::Verdict>().0 = None;
        app.world_mut().write_message(crate::app::sim::vehicle::SimulateRequest);
        fly(app, scenario, csv_name, report_for(scenario, path), opts, t0, keep)
    }
}

/// `app` when its finished plan is the one `scenario` would make (only
/// the simulation's settings differ: wind, noise, variation, the run).
fn reusable(app: App, scenario: &Scenario) -> Option<App> {
    let plan = app.world().resource::<PlanState>();
    let outcome = plan.outcome.as_ref().filter(|_| plan.status == crate::app::sim::planning::PlanStatus::Done)?;
    let fresh = !crate::app::sim::editor::invalidation(&outcome.scenario, scenario).plan;
    fresh.then_some(app)
}

/// What run `run` of a campaign flies: the scenario at its sweep value
/// (and planner seed), the campaign run for the app (stream, seed, drawn
/// vehicle) and the draws; the app's `gui --replay` sets a run up the same.
pub fn campaign_setup(
    scenario: &Scenario,
    run: u64,
    runs: u64,
) -> Result<(Scenario, CampaignRun, std::collections::BTreeMap<String, f64>), crate::mission::settings::VaryError> {
    let sweep = scenario.campaign.as_ref().and_then(|c| c.sweep.clone());
    let (stream, value) = match &sweep {
        Some(sw) => (run % runs.max(1), sw.values.get((run / runs.max(1)) as usize).copied()),
        None => (run, None),
    };
    let mut s = match (&sweep, value) {
        (Some(sw), Some(v)) => scenario.at_sweep_value(&sw.param, v),
        _ => scenario.clone(),
    };
    let seed = s.params.seed;
    if s.campaign.as_ref().is_some_and(|c| c.replan_each_run) {
        s.params.seed = seed.wrapping_add(stream);
    }
    let mut campaign = CampaignRun { run: stream, seed: Some(seed), vehicle: None };
    let mut drawn = std::collections::BTreeMap::new();
    if !s.vary.is_empty() {
        let (v, d) = crate::mission::settings::varied_vehicle(&s, seed, stream)?;
        campaign.vehicle = Some(v);
        drawn = d;
    }
    if let (Some(sw), Some(v)) = (&sweep, value) {
        drawn.insert(sw.param.clone(), v);
    }
    Ok((s, campaign, drawn))
}

/// [`run_scenario`] for a scenario already in hand (`label`: the name its
/// report carries).
pub fn run_loaded(scenario: &Scenario, path: &Path, opts: &RunOptions, csv_name: &str) -> ScenarioReport {
    run_with_app(scenario, path, opts, csv_name, CampaignRun::default(), drop)
}

/// The report of `scenario` before it runs: what it expects.
fn report_for(scenario: &Scenario, path: &Path) -> ScenarioReport {
    let mut report = ScenarioReport::new(path);
    report.seed = scenario.params.seed;
    report.vehicle = scenario.vehicle.kind.name().to_string();
    report.expected = match scenario.expect.outcome {
        ExpectOutcome::Pass => "pass".into(),
        ExpectOutcome::Fail => format!("fail {}", scenario.expect.reason.as_str()).trim().to_string(),
    };
    report
}

/// Run `scenario` in a new app, then hand the app to `keep` (unless the
/// run ended in an error).
fn run_with_app(
    scenario: &Scenario,
    path: &Path,
    opts: &RunOptions,
    csv_name: &str,
    run: CampaignRun,
    keep: impl FnOnce(App),
) -> ScenarioReport {
    let t0 = Instant::now();
    if let Some(missing) = scenario.cloud_files().into_iter().find(|c| !c.is_file()) {
        let what = if missing.is_dir() { "is a folder, not a cloud file" } else { "no such file" };
        let msg = format!("{}: cloud {}: {what}", path.display(), missing.display());
        return ScenarioReport::new(path).error(msg, t0);
    }
    if let Some(m) = scenario.mission.as_ref().filter(|m| !m.is_file()) {
        return ScenarioReport::new(path)
            .error(format!("{}: mission {}: no such file", path.display(), m.display()), t0);
    }
    let report = report_for(scenario, path);
    if scenario.is_map2d() {
        let mut r = run_map2d(scenario, report, t0);
        r.wall_time_s = t0.elapsed().as_secs_f64();
        return r;
    }
    let mut app = crate::app::build_app_in(
        scenario.clone(),
        Default::default(),
        opts.caches.clone(),
        &opts.asset_root,
        // Live, a frame is a few steps: the view gets poses as they happen.
        AppMode::Headless { steps_per_update: if opts.live.is_some() { 4 } else { STEPS_PER_UPDATE } },
    );
    if let Some(server) = &opts.live {
        app.add_plugins(crate::app::live::LivePlugin { server: server.clone() });
    }
    app.insert_resource(run);
    app.insert_resource(RecordScans(opts.mcap.is_some()));
    fly(app, scenario, csv_name, report, opts, t0, keep)
}

/// [`drive`] `app` to the verdict, time the run from `t0`, and hand the app
/// to `keep` unless the run ended in an error.
fn fly(
    mut app: App,
    scenario: &Scenario,
    csv_name: &str,
    report: ScenarioReport,
    opts: &RunOptions,
    t0: Instant,
    keep: impl FnOnce(App),
) -> ScenarioReport {
    let mut r = drive(&mut app, scenario, csv_name, report, opts, t0);
    r.wall_time_s = t0.elapsed().as_secs_f64();
    if r.outcome != Outcome::Error {
        keep(app);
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
    r.planning = PlanningReport::of(&result);
    let happened = match result.best() {
        Some(best) if world.path_free(&best.points) => {
            r.reached_goal = true;
            Ok(format!("path found: {} {:.1} px", best.name.as_str(), best.length))
        }
        Some(_) => Err((FailReason::Collision, "the planned path collides".to_string())),
        None => Err((
            FailReason::NoPath,
            format!("no path ({:?}) after {} iterations", result.plan.stop, result.plan.iterations),
        )),
    };
    r.with_verdict(against_expect(&scenario.expect, happened))
}

/// Run the app until its [`Verdict`] is written.
fn drive(
    app: &mut App,
    scenario: &Scenario,
    csv_name: &str,
    mut r: ScenarioReport,
    opts: &RunOptions,
    t0: Instant,
) -> ScenarioReport {
    let wake = app.world().resource::<TaskWake>().clone();
    let mut sim_started: Option<Instant> = None;
    let verdict = loop {
        let finished = wake.finished();
        app.update();
        let w = app.world();
        if let Some(v) = &w.resource::<Verdict>().0 {
            break v.clone();
        }
        let running = w.resource::<SimState>().status == SimStatus::Running;
        if running && sim_started.is_none() {
            sim_started = Some(Instant::now());
        }
        if let (Some(started), true) = (sim_started, opts.live.is_some() && running) {
            // Live: no faster than `live_speed` times real time.
            let ahead = w.resource::<Flight>().time() / opts.live_speed - started.elapsed().as_secs_f64();
            if ahead > 0.0 {
                std::thread::sleep(Duration::from_secs_f64(ahead.min(1.0)));
            }
        }
        if t0.elapsed() > opts.wall_limit {
            return r.error(format!("gave up after {:.0} s of wall time", opts.wall_limit.as_secs_f64()), t0);
        }
        if !running {
            // Loading and planning run on the task pools: leave them the
            // CPU until one of them finishes (a task signals just before
            // its result lands, hence the short bound).
            wake.wait_past(finished, IDLE_WAIT);
        }
    };
    if verdict.outcome == Outcome::Error {
        return r.error(verdict.reason, t0);
    }
    let w = app.world();
    let loaded = w.resource::<LoadedCloud>();
    r.units = loaded.cloud.as_ref().map(|c| crate::report::UnitsReport::of(&c.units));
    r.copc_read = loaded.read.as_ref().and_then(|read| read.report());
    let read_notes = loaded.read.as_ref().map(|read| read.notes()).unwrap_or_default();
    if let Some(o) = &w.resource::<PlanState>().outcome {
        r.planning = PlanningReport::of(&o.result);
        r.planning.notes = read_notes.into_iter().chain(o.notes.iter().cloned()).collect();
        if let Some(dir) = opts.mission_dir.as_ref().filter(|_| o.result.success() && scenario.mission.is_none()) {
            let file = dir.join(Path::new(csv_name).with_extension("plan"));
            let ground = o.ground.as_deref();
            if let Err(e) = crate::mission::plan::export_plan(scenario, &o.scene, &o.cloud, &o.result, ground, &file) {
                return r.error(format!("mission export: {e}"), t0);
            }
            r.mission_file = Some(file.display().to_string());
        }
    }
    if let Some(Ok(g)) = &w.resource::<PlanningScene>().ground {
        r.planning.ground = Some(crate::report::ground::GroundReport::of(g));
    }
    let min_clearance = w.resource::<Flight>().summary.min_clearance_m;
    let wanted = !verdict.passed || opts.record_passing_below.is_none_or(|c| min_clearance < c);
    if let Some(target) = opts.mcap.as_ref().filter(|_| wanted) {
        let profile = opts.mcap_profile;
        let file = match target {
            McapTarget::Dir(dir) => {
                let stem = Path::new(csv_name).file_stem().map_or("run".into(), |s| s.to_string_lossy().into_owned());
                profile.place_in(dir, &stem)
            }
            McapTarget::File(f) => profile.place_at(f),
        };
        match crate::app::record::record_run(w, scenario, &verdict, &file, profile) {
            Ok(true) => r.mcap = Some(file.display().to_string()),
            Ok(false) => {}
            Err(e) => return r.error(e.to_string(), t0),
        }
    }
    let run = Run::of(w);
    if scenario.vehicle.kind == VehicleKind::None || run.sim.mission.is_none() {
        r.reached_goal = verdict.outcome == Outcome::Pass;
        return r.with_verdict(verdict);
    }
    fill_flight(&mut r, run);
    r.real_time_factor = sim_started.map(|t| run.flight.summary.sim_time_s / t.elapsed().as_secs_f64().max(1e-9));
    if let Some(dir) = &opts.csv_dir {
        let file = dir.join(csv_name);
        if let Err(e) = write_telemetry_csv(&file, run.sim, run.flight) {
            return r.error(format!("cannot write {}: {e}", file.display()), t0);
        }
        r.telemetry_csv = Some(file.display().to_string());
    }
    r.with_verdict(verdict)
}

/// The flight's numbers from the simulation: where the app's state
/// becomes a report (the report knows nothing of the app).
fn fill_flight(report: &mut ScenarioReport, run: Run<'_>) {
    let Run { sim, flight, route } = run;
    let s = &flight.summary;
    report.reached_goal = s.reached_goal;
    report.collisions = flight
        .collisions
        .iter()
        .map(|c| CollisionReport { t: c.t, position: c.position, kind: c.kind, with: c.with_name().to_string() })
        .collect();
    report.min_clearance_m = Some(s.min_clearance_m);
    report.final_distance_to_goal_m = Some(s.final_distance_to_goal_m);
    report.max_tracking_error_m = Some(s.max_tracking_error_m);
    report.rms_tracking_error_m = Some(s.rms_tracking_error_m);
    report.distance_m = Some(s.distance_m);
    report.time_to_goal_s = s.time_to_goal_s;
    report.rotor_min_rad_s = s.rotor_min_rad_s;
    report.rotor_max_rad_s = s.rotor_max_rad_s;
    report.sim_time_s = s.sim_time_s;
    if let Some(m) = &sim.mission {
        let f = |p: &bto_core::Point| {
            let q = m.cloud.to_file(p);
            [q.x, q.y, q.z]
        };
        report.replans = route
            .replans
            .iter()
            .map(|e| crate::report::scenario::ReplanReport {
                t: e.t,
                position: f(&e.position),
                conflict: f(&e.conflict),
                conflict_distance_m: e.conflict_distance,
                braked: e.braked,
                iterations: e.iterations,
                planning_ms: e.planning_ms,
                path_length_m: e.path_length,
                applied_at: e.applied_at,
                failure: e.failure.clone(),
            })
            .collect();
        if m.sensor.is_some() {
            report.rays_cast = Some(flight.telemetry.iter().map(|t| t.rays as u64).sum());
        }
        report.footprint_sweep = sim.sweep.as_deref().map(|w| crate::report::scenario::SweepReport {
            poses: w.poses,
            min_clearance_m: w.min_clearance_m,
            min_ground_gap_m: w.min_ground_gap_m,
            min_footprint_clearance_m: w.min_footprint_clearance_m,
            contacts: w
                .contacts
                .iter()
                .map(|c| crate::report::scenario::SweepContactReport {
                    t: c.t,
                    position: f(&c.position),
                    with: c.with.clone(),
                    distance_m: c.distance_m,
                })
                .collect(),
        });
    }
}
