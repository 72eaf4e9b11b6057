//! `bto-sim headless`: scenario files in, a verdict out (exit code, JSON
//! report, JUnit), with parallel jobs and deterministic shards; and
//! `bto-sim report merge` for the shards' reports.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Duration;

use indicatif::{ProgressBar, ProgressStyle};
use serde::{Deserialize, Serialize};

use crate::app::headless::{Outcome, RunOptions, Runner, run_scenario, telemetry_file_names};
use crate::cli::{CliError, HeadlessArgs, MergeArgs};
use crate::mission::scenario::{Scenario, ScenarioError};
use crate::report::scenario::ScenarioReport;
use crate::report::scenario::campaign_entry;

/// The JSON report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Report {
    pub passed: usize,
    pub failed: usize,
    pub errors: usize,
    pub scenarios: Vec<ScenarioReport>,
}

impl Report {
    pub fn new(scenarios: Vec<ScenarioReport>) -> Self {
        let errors = scenarios.iter().filter(|s| s.outcome == Outcome::Error).count();
        let passed = scenarios.iter().filter(|s| s.passed).count();
        let failed = scenarios.len() - passed - errors;
        Self { passed, failed, errors, scenarios }
    }

    /// 0: every scenario met its expectation; 1: some missed it; 2: bad input.
    pub fn exit_code(&self) -> ExitCode {
        if self.errors > 0 {
            ExitCode::from(2)
        } else if self.failed > 0 {
            ExitCode::from(1)
        } else {
            ExitCode::SUCCESS
        }
    }
}

/// `K/N` → the K-th of N slices (1-based): scenario `i` belongs to slice
/// `i mod N + 1`, in the order given.
pub fn parse_shard(s: &str) -> Result<(usize, usize), CliError> {
    let bad = || CliError::bad(format!("--shard '{s}': expected K/N with 1 ≤ K ≤ N, e.g. 2/4"));
    let (k, n) = s.split_once('/').ok_or_else(bad)?;
    let (k, n): (usize, usize) = (k.trim().parse().map_err(|_| bad())?, n.trim().parse().map_err(|_| bad())?);
    if n == 0 || k == 0 || k > n {
        return Err(bad());
    }
    Ok((k, n))
}

pub fn shard<T: Clone>(items: &[T], k: usize, n: usize) -> Vec<T> {
    items.iter().enumerate().filter(|(i, _)| i % n == k - 1).map(|(_, x)| x.clone()).collect()
}

/// Scenario files: files as given, folders expanded to their `*.toml`
/// (sorted, so every shard sees the same list).
pub fn expand(inputs: &[PathBuf]) -> Result<Vec<PathBuf>, CliError> {
    let mut out = Vec::new();
    for p in inputs {
        if p.is_dir() {
            let mut v: Vec<PathBuf> = std::fs::read_dir(p)
                .map_err(|e| CliError::bad(format!("{}: {e}", p.display())))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|f| f.extension().is_some_and(|x| x == "toml"))
                .collect();
            v.sort();
            out.extend(v);
        } else {
            out.push(p.clone());
        }
    }
    if out.is_empty() {
        return Err(CliError::bad("no scenario files given"));
    }
    Ok(out)
}

/// One unit of work: a scenario file, and which run of its campaign.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Work {
    pub path: usize,
    /// `None`: a scenario without a campaign (or that cannot be read).
    pub run: Option<u64>,
}

/// The (scenario, run) pairs of `paths`, in order: a campaign's runs
/// (`runs` overrides its count), one item for every other scenario.
pub fn work_items(scenarios: &[Result<Scenario, ScenarioError>], runs: Option<usize>) -> Vec<Work> {
    // (With a sweep: `runs` runs at every value.)
    let mut out = Vec::new();
    for (path, s) in scenarios.iter().enumerate() {
        match s.as_ref().ok().and_then(|s| s.campaign.as_ref()) {
            Some(c) => {
                let values = c.sweep.as_ref().map_or(1, |sw| sw.values.len());
                let n = (runs.unwrap_or(c.runs) * values) as u64;
                out.extend((0..n).map(|r| Work { path, run: Some(r) }));
            }
            None => out.push(Work { path, run: None }),
        }
    }
    out
}

/// A campaign's runs per swept value (`--runs` overrides).
fn runs_per_value(s: &Scenario, runs: Option<usize>) -> usize {
    runs.or(s.campaign.as_ref().map(|c| c.runs)).unwrap_or(1)
}

/// Run the work items on `jobs` threads, each in its own app; the reports
/// come back in input order whatever the number of jobs, a campaign's runs
/// joined into one entry.
pub fn run_all(
    paths: &[PathBuf],
    work: &[Work],
    scenarios: &[Result<Scenario, ScenarioError>],
    opts: &RunOptions,
    jobs: usize,
    bar: &ProgressBar,
    runs: Option<usize>,
) -> Vec<ScenarioReport> {
    let next = AtomicUsize::new(0);
    let names = telemetry_file_names(paths);
    let slots: Mutex<Vec<Option<ScenarioReport>>> = Mutex::new(vec![None; work.len()]);
    std::thread::scope(|s| {
        for _ in 0..jobs.clamp(1, work.len().max(1)) {
            s.spawn(|| {
                // The job's app, reused from run to run of a campaign.
                let mut runner = Runner::default();
                loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    let Some(w) = work.get(i) else { break };
                    let path = &paths[w.path];
                    let r = match (w.run, &scenarios[w.path]) {
                        (Some(run), Ok(sc)) => {
                            let csv = names[w.path].replace(".csv", &format!("-run{run}.csv"));
                            let per_value = runs_per_value(sc, runs) as u64;
                            let r = runner.campaign_run(sc, path, opts, &csv, run, per_value);
                            bar.suspend(|| eprintln!("  run {run}: {}", summary_line(&r)));
                            r
                        }
                        _ => {
                            let r = run_scenario(path, opts, &names[w.path]);
                            bar.suspend(|| eprintln!("{}", summary_line(&r)));
                            r
                        }
                    };
                    bar.inc(1);
                    slots.lock().expect("no panics while holding it")[i] = Some(r);
                }
            });
        }
    });
    let done: Vec<ScenarioReport> =
        slots.into_inner().expect("threads joined").into_iter().map(|r| r.expect("every slot filled")).collect();
    let mut out: Vec<ScenarioReport> = Vec::new();
    let mut k = 0;
    while k < work.len() {
        let w = work[k];
        let Some(_) = w.run else {
            out.push(done[k].clone());
            k += 1;
            continue;
        };
        let end = (k..work.len()).find(|&j| work[j].path != w.path).unwrap_or(work.len());
        let sc = scenarios[w.path].as_ref().expect("campaigns come from scenarios that were read");
        let rows = (k..end)
            .map(|j| {
                let mut row = done[j].run_row(work[j].run.expect("a campaign run"), sc.params.seed);
                row.telemetry_csv = done[j].telemetry_csv.clone();
                row.mcap = done[j].mcap.clone();
                row
            })
            .collect();
        let sweep = sc.campaign.as_ref().and_then(|c| c.sweep.as_ref()).map(|s| s.param.as_str());
        let mut entry = campaign_entry(rows, done[k].clone(), sc.expect.min_success_rate, sweep);
        keep_telemetry_of_worst_and_failed(&mut entry);
        bar.suspend(|| eprintln!("{}", summary_line(&entry)));
        out.push(entry);
        k = end;
    }
    out
}

/// A campaign keeps telemetry and recordings of its failed runs and its
/// worst one (lowest clearance) only: the other runs' files are removed,
/// and their rows name none.
fn keep_telemetry_of_worst_and_failed(entry: &mut ScenarioReport) {
    let worst = entry
        .runs
        .iter()
        .filter(|r| r.min_clearance_m.is_some())
        .min_by(|a, b| a.min_clearance_m.partial_cmp(&b.min_clearance_m).unwrap_or(std::cmp::Ordering::Equal))
        .map(|r| r.run);
    for r in entry.runs.iter_mut().filter(|r| r.passed && Some(r.run) != worst) {
        for f in r.telemetry_csv.take().into_iter().chain(r.mcap.take()) {
            // A recording is a file or a rosbag2 folder.
            let f = Path::new(&f);
            let _ = if f.is_dir() { std::fs::remove_dir_all(f) } else { std::fs::remove_file(f) };
        }
    }
}

/// The one line per scenario on stderr.
pub fn summary_line(r: &ScenarioReport) -> String {
    let tag = match (r.outcome, r.passed) {
        (Outcome::Error, _) => "ERROR",
        (_, true) => "PASS ",
        (_, false) => "FAIL ",
    };
    format!("{tag} {}: {}", r.scenario, r.reason)
}

fn write_json(path: &Path, report: &Report) -> Result<(), CliError> {
    let text = serde_json::to_string_pretty(report).map_err(|e| CliError::bad(e.to_string()))?;
    std::fs::write(path, text + "\n")
        .map_err(|e| CliError::Output { path: path.display().to_string(), reason: e.to_string() })
}

/// JUnit XML: one test case per scenario.
pub fn write_junit(path: &Path, report: &Report) -> Result<(), CliError> {
    use quick_junit::{NonSuccessKind, Report as JReport, TestCase, TestCaseStatus, TestSuite};
    let mut suite = TestSuite::new("bto-sim headless");
    for s in &report.scenarios {
        let status = match (s.outcome, s.passed) {
            (_, true) => TestCaseStatus::success(),
            (Outcome::Error, _) => {
                let mut st = TestCaseStatus::non_success(NonSuccessKind::Error);
                st.set_message(s.reason.clone());
                st.set_type("bad_input");
                st
            }
            _ => {
                let mut st = TestCaseStatus::non_success(NonSuccessKind::Failure);
                st.set_message(s.reason.clone());
                st.set_type(if s.fail_reason == crate::mission::scenario::FailReason::Unspecified {
                    "unexpected_pass".to_string()
                } else {
                    s.fail_reason.as_str().to_string()
                });
                st
            }
        };
        let mut case = TestCase::new(s.scenario.clone(), status);
        case.set_classname(format!("bto-sim.{}", s.vehicle));
        case.set_time(Duration::try_from_secs_f64(s.wall_time_s.max(0.0)).unwrap_or_default());
        let mut out = format!(
            "expected: {}\nvehicle: {}\nseed: {}\nreached_goal: {}\nsim_time_s: {:.2}\n",
            s.expected, s.vehicle, s.seed, s.reached_goal, s.sim_time_s
        );
        if let Some(c) = &s.campaign {
            // The aggregate as properties, the failed runs in the output.
            for (k, v) in [
                ("runs", c.runs.to_string()),
                ("passed", c.passed.to_string()),
                ("success_rate", format!("{:.4}", c.success_rate)),
                ("wilson_low", format!("{:.4}", c.wilson_low)),
                ("wilson_high", format!("{:.4}", c.wilson_high)),
            ] {
                case.add_property((k.to_string(), v));
            }
            if let Some(m) = c.min_success_rate {
                case.add_property(("min_success_rate".to_string(), format!("{m}")));
            }
            for r in s.runs.iter().filter(|r| !r.passed) {
                out.push_str(&format!("failed run {} (seed {}, stream {}): {}\n", r.run, r.seed, r.run, r.reason));
            }
        }
        case.set_system_out(out);
        suite.add_test_case(case);
    }
    let mut j = JReport::new("bto-sim");
    j.add_test_suite(suite);
    let xml = j.to_string().map_err(|e| CliError::bad(e.to_string()))?;
    std::fs::write(path, xml).map_err(|e| CliError::Output { path: path.display().to_string(), reason: e.to_string() })
}

/// Fail on an unwritable output before any work.
fn check_writable(path: &Path) -> Result<(), CliError> {
    let dir = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    if !dir.is_dir() {
        return Err(CliError::Output { path: path.display().to_string(), reason: "its folder does not exist".into() });
    }
    Ok(())
}

/// Start the live view on `address`, and say where it is.
pub fn start_live(address: &str) -> Result<std::sync::Arc<crate::report::recording::live::LiveServer>, CliError> {
    let server = crate::report::recording::live::LiveServer::start(address).map_err(CliError::bad)?;
    eprintln!("live view: ws://{address} (Foxglove: Open connection)");
    Ok(server)
}

pub fn run(args: &HeadlessArgs) -> Result<ExitCode, CliError> {
    let paths = expand(&args.scenarios)?;
    if args.runs == Some(0) {
        return Err(CliError::bad("--runs must be at least 1"));
    }
    let scenarios: Vec<Result<Scenario, ScenarioError>> = paths.iter().map(|p| Scenario::load(p)).collect();
    let mut work = work_items(&scenarios, args.runs);
    if let Some(s) = &args.shard {
        let (k, n) = parse_shard(s)?;
        work = shard(&work, k, n);
    }
    for p in args.report.iter().chain(&args.junit) {
        check_writable(p)?;
    }
    for (flag, dir) in [("--csv", &args.csv), ("--mission", &args.mission), ("--mcap", &args.mcap)] {
        let Some(dir) = dir else { continue };
        std::fs::create_dir_all(dir)
            .map_err(|e| CliError::Output { path: format!("{} ({flag})", dir.display()), reason: e.to_string() })?;
        // A folder that exists but takes no file fails now, not after the runs.
        crate::commands::plan::check_writable(flag, &dir.join(".bto-sim-probe"))?;
    }
    if !(args.wall_limit.is_finite() && args.wall_limit > 0.0) {
        return Err(CliError::bad("--wall-limit must be a positive number of seconds"));
    }
    if !(args.foxglove_speed.is_finite() && args.foxglove_speed > 0.0) {
        return Err(CliError::bad("--foxglove-speed must be a positive number"));
    }
    let live = args.foxglove.as_deref().map(start_live).transpose()?;
    let opts = RunOptions {
        asset_root: crate::commands::assets::asset_root(),
        csv_dir: args.csv.clone(),
        mcap: args.mcap.clone().map(crate::app::headless::McapTarget::Dir),
        mcap_profile: args.mcap_profile.into(),
        record_passing_below: None,
        live,
        live_speed: args.foxglove_speed,
        wall_limit: Duration::try_from_secs_f64(args.wall_limit).unwrap_or(Duration::MAX),
        mission_dir: args.mission.clone(),
        caches: Default::default(),
    };
    let bar = ProgressBar::new(work.len() as u64);
    bar.set_style(ProgressStyle::with_template("{bar:40} {pos}/{len} runs {elapsed}").expect("valid template"));
    let reports = run_all(&paths, &work, &scenarios, &opts, args.jobs.max(1), &bar, args.runs);
    bar.finish_and_clear();
    if opts.live.is_some() {
        // Leave the live view's clients a moment to get the last messages
        // (the verdict) before the server stops.
        std::thread::sleep(Duration::from_millis(500));
    }
    if let Some(dir) = &args.plots {
        std::fs::create_dir_all(dir)
            .map_err(|e| CliError::Output { path: dir.display().to_string(), reason: e.to_string() })?;
        for e in &reports {
            let Some(c) = &e.campaign else { continue };
            let stem =
                Path::new(&e.scenario).file_stem().map_or("campaign".into(), |s| s.to_string_lossy().into_owned());
            let file = dir.join(format!("{stem}-campaign.png"));
            let clearances: Vec<f64> = e.runs.iter().filter_map(|r| r.min_clearance_m).collect();
            crate::plots::campaign_plot(&file, &e.scenario, c, &clearances)
                .map_err(|err| CliError::Output { path: file.display().to_string(), reason: err.to_string() })?;
            eprintln!("campaign figure: {}", file.display());
        }
    }
    let report = Report::new(reports);
    eprintln!("{} passed, {} failed, {} errors", report.passed, report.failed, report.errors);
    if let Some(p) = &args.report {
        write_json(p, &report)?;
    }
    if let Some(p) = &args.junit {
        write_junit(p, &report)?;
    }
    Ok(report.exit_code())
}

/// `bto-sim fly`: a mission file over a cloud, as one headless scenario.
pub fn fly(args: &crate::cli::FlyArgs) -> Result<ExitCode, CliError> {
    let mission = crate::mission::export::read(&args.mission).map_err(CliError::bad)?;
    let mut s = Scenario::default_delft();
    s.cloud = std::path::absolute(&args.cloud[0]).unwrap_or_else(|_| args.cloud[0].clone());
    s.tiles = args.cloud[1..].iter().map(|t| std::path::absolute(t).unwrap_or_else(|_| t.clone())).collect();
    s.crs = args.crs.clone();
    s.mission = Some(args.mission.clone());
    s.vehicle.kind = args.vehicle.unwrap_or(mission.vehicle);
    s.params = Default::default();
    s.validate().map_err(CliError::bad)?;
    if let Some(dir) = &args.csv {
        std::fs::create_dir_all(dir)
            .map_err(|e| CliError::Output { path: dir.display().to_string(), reason: e.to_string() })?;
    }
    if let Some(p) = &args.report {
        check_writable(p)?;
    }
    if let Some(p) = &args.mcap {
        crate::commands::plan::check_recording(p, args.mcap_profile.into())?;
    }
    let opts = RunOptions {
        asset_root: crate::commands::assets::asset_root(),
        csv_dir: args.csv.clone(),
        mcap: args.mcap.clone().map(crate::app::headless::McapTarget::File),
        mcap_profile: args.mcap_profile.into(),
        record_passing_below: None,
        live: None,
        live_speed: 1.0,
        wall_limit: Duration::from_secs(900),
        mission_dir: None,
        caches: Default::default(),
    };
    let csv = args.mission.file_stem().map_or("flight".into(), |s| format!("{}.csv", s.to_string_lossy()));
    let r = crate::app::headless::run_loaded(&s, &args.mission, &opts, &csv);
    eprintln!("{}", summary_line(&r));
    let report = Report::new(vec![r]);
    if let Some(p) = &args.report {
        write_json(p, &report)?;
    }
    Ok(report.exit_code())
}

/// Shards' partial campaigns of the same scenario joined into one entry
/// (its rows together, the aggregate and verdict computed again); other
/// entries as they are, in the order first seen.
pub fn join_campaigns(entries: Vec<ScenarioReport>) -> Vec<ScenarioReport> {
    let mut out: Vec<ScenarioReport> = Vec::new();
    for e in entries {
        let Some(c) = &e.campaign else {
            out.push(e);
            continue;
        };
        let (min_rate, sweep) = (c.min_success_rate, c.sweep_param.clone());
        match out.iter_mut().find(|o| o.campaign.is_some() && o.scenario == e.scenario) {
            Some(o) => {
                let mut rows = std::mem::take(&mut o.runs);
                rows.extend(e.runs.iter().cloned());
                *o = campaign_entry(rows, o.clone(), min_rate, sweep.as_deref());
            }
            None => out.push(e),
        }
    }
    out
}

/// `bto-sim report merge`.
pub fn merge(args: &MergeArgs) -> Result<ExitCode, CliError> {
    let mut all = Vec::new();
    for p in &args.reports {
        let text =
            std::fs::read_to_string(p).map_err(|e| CliError::bad(format!("cannot read {}: {e}", p.display())))?;
        let r: Report = serde_json::from_str(&text)
            .map_err(|e| CliError::bad(format!("{} is not a bto-sim report: {e}", p.display())))?;
        all.extend(r.scenarios);
    }
    let report = Report::new(join_campaigns(all));
    match &args.out {
        Some(p) => write_json(p, &report)?,
        None => println!("{}", serde_json::to_string_pretty(&report).map_err(|e| CliError::bad(e.to_string()))?),
    }
    if let Some(p) = &args.junit {
        write_junit(p, &report)?;
    }
    eprintln!("{} passed, {} failed, {} errors", report.passed, report.failed, report.errors);
    Ok(report.exit_code())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_are_deterministic_slices() {
        let v: Vec<usize> = (0..10).collect();
        let all: Vec<usize> = (1..=3).flat_map(|k| shard(&v, k, 3)).collect();
        let mut sorted = all.clone();
        sorted.sort();
        assert_eq!(sorted, v);
        assert_eq!(shard(&v, 2, 3), vec![1, 4, 7]);
        assert!(parse_shard("0/3").is_err() && parse_shard("4/3").is_err() && parse_shard("x").is_err());
        assert_eq!(parse_shard("2/3").unwrap(), (2, 3));
    }

    #[test]
    fn telemetry_names_never_collide() {
        let p = |s: &str| PathBuf::from(s);
        let names = telemetry_file_names(&[p("a/x.toml"), p("b/x.toml"), p("c/y.toml")]);
        assert_eq!(names, vec!["x-1.csv", "x-2.csv", "y.csv"]);
    }
}
