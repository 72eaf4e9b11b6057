//! `bto-sim bench`: running the comparison and writing its files.
//!
//! Writes `runs.csv` (every run), `summary.csv`, `summary.md`, PNG plots and
//! one OMPL benchmark log per map (`ompl/<map>.log`, loadable by
//! `ompl_benchmark_statistics.py` and Planner Arena).

use std::fmt::Write as _;
use std::path::Path;
use std::process::ExitCode;
use std::time::Instant;

use indicatif::{ProgressBar, ProgressStyle};

use bto_core::experiments::{MapQuery, PAPER_MAPS, RunRecord, Stats, UPSAMPLE_ITERS, measure_run, slope_profile};
use bto_core::{GridWorld, PlannerKind, StageName};

use crate::cli::{BenchArgs, CliError};
use crate::plots::{self, Series};

use super::markdown::summary_markdown;
use super::summary::*;

pub fn run(args: &BenchArgs) -> Result<ExitCode, CliError> {
    if args.runs == 0 {
        return Err(CliError::bad("--runs must be at least 1"));
    }
    let planners: Vec<PlannerKind> =
        if args.planners.is_empty() { PlannerKind::ALL.to_vec() } else { args.planners.clone() };
    if args.anytime && !planners.contains(&PlannerKind::Bto) {
        return Err(CliError::bad("--anytime is BTO-RRT's mode: include bto in --planners"));
    }
    let configs = configs(&planners, args.anytime);
    let queries: Vec<&MapQuery> =
        PAPER_MAPS.iter().filter(|q| args.only.is_empty() || args.only.iter().any(|o| o == q.name)).collect();
    if queries.is_empty() {
        return Err(CliError::bad(format!("--only {:?} names none of map1 … map8", args.only)));
    }
    let maps_dir = crate::commands::assets::resolve_asset(&args.maps);
    let mut worlds = Vec::new();
    for q in &queries {
        let path = maps_dir.join(format!("{}.bmp", q.name));
        worlds.push(GridWorld::load(&path).map_err(CliError::bad)?);
    }
    let out = &args.out;
    let mkdir = |p: &Path| {
        std::fs::create_dir_all(p)
            .map_err(|e| CliError::Output { path: p.display().to_string(), reason: e.to_string() })
    };
    mkdir(out)?;
    mkdir(&out.join("ompl"))?;
    mkdir(&out.join("plots"))?;

    let total = (queries.len() * configs.len() * args.runs) as u64;
    let bar = if args.quiet { ProgressBar::hidden() } else { ProgressBar::new(total) };
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} runs  {msg}  [{elapsed_precise} < {eta}]")
            .expect("valid template"),
    );
    let started = Instant::now();
    let mut records: Vec<RunRecord> = Vec::new();
    for (q, world) in queries.iter().zip(&worlds) {
        let verify = |path: &[bto_core::Point]| world.sampled_path_free(path, 0.01);
        for c in &configs {
            bar.set_message(format!("{} {}", q.name, c.label));
            for k in 0..args.runs {
                let seed = args.seed + k as u64;
                let (rec, result) = measure_run(world, q, &c.label, &c.params(seed), &verify);
                if k == 0
                    && let Some(result) = &result
                    && result.success()
                {
                    let file = out.join("plots").join(format!("paths_{}_{}.png", q.name, c.label));
                    let title = format!("{} {} seed {}", q.name, c.label, seed);
                    plots::draw_paths(&file, world, result, &title).map_err(|e| output_err(&file, e))?;
                    if c.label == "bto"
                        && let (Some(up), Some(sm)) =
                            (result.stage(StageName::Upsampled), result.stage(StageName::Smoothed))
                    {
                        let file = out.join("plots").join(format!("slope_{}.png", q.name));
                        let title = format!("{}: dy/dx along the up-sampled vs the smoothed path", q.name);
                        plots::slopes(&file, &title, &slope_profile(&up.points), &slope_profile(&sm.points))
                            .map_err(|e| output_err(&file, e))?;
                    }
                }
                records.push(rec);
                bar.inc(1);
            }
        }
    }
    bar.finish_and_clear();
    let elapsed = started.elapsed().as_secs_f64();

    write_runs_csv(&out.join("runs.csv"), &records)?;
    let summary = summarize(&queries, &configs, &records);
    write_summary_csv(&out.join("summary.csv"), &summary)?;
    let md = summary_markdown(&queries, &configs, &records, &summary, args, elapsed);
    write(&out.join("summary.md"), &md)?;
    for q in &queries {
        let log = ompl_log(q, &configs, &records, args, elapsed);
        write(&out.join("ompl").join(format!("{}.log", q.name)), &log)?;
    }
    draw_summary_plots(out, &queries, &configs, &summary, &records)?;
    let unverified = records.iter().filter(|r| r.success && !r.verified).count();
    println!("{md}");
    println!("wrote {}", out.display());
    if unverified > 0 {
        eprintln!("error: {unverified} successful runs returned a path that failed the independent fine check");
        return Ok(ExitCode::from(1));
    }
    Ok(ExitCode::SUCCESS)
}

fn output_err(path: &Path, e: impl std::fmt::Display) -> CliError {
    CliError::Output { path: path.display().to_string(), reason: e.to_string() }
}

fn write(path: &Path, text: &str) -> Result<(), CliError> {
    std::fs::write(path, text).map_err(|e| output_err(path, e))
}

fn opt(v: Option<f64>) -> String {
    v.map_or(String::new(), |x| format!("{x:.4}"))
}

fn write_runs_csv(path: &Path, records: &[RunRecord]) -> Result<(), CliError> {
    let mut w = csv::Writer::from_path(path).map_err(|e| output_err(path, e))?;
    let header = [
        "map",
        "planner",
        "seed",
        "success",
        "verified",
        "plan_ms",
        "total_ms",
        "nodes",
        "iterations",
        "cost",
        "post_cost",
        "raw",
        "downsampled",
        "upsampled",
        "smoothed",
        "up10",
        "up100",
        "up1000",
        "heading_jump_up_deg",
        "heading_jump_smooth_deg",
        "smooth_error",
    ];
    w.write_record(header).map_err(|e| output_err(path, e))?;
    for r in records {
        let row = vec![
            r.map.clone(),
            r.planner.clone(),
            r.seed.to_string(),
            r.success.to_string(),
            r.verified.to_string(),
            format!("{:.4}", r.plan_ms),
            format!("{:.4}", r.total_ms),
            r.nodes.to_string(),
            r.iterations.to_string(),
            opt(r.cost),
            opt(r.post_cost),
            opt(r.raw),
            opt(r.downsampled),
            opt(r.upsampled),
            opt(r.smoothed),
            opt(r.up_iters[0]),
            opt(r.up_iters[1]),
            opt(r.up_iters[2]),
            opt(r.heading_jump_upsampled),
            opt(r.heading_jump_smoothed),
            r.smooth_error.clone().unwrap_or_default(),
        ];
        w.write_record(&row).map_err(|e| output_err(path, e))?;
    }
    w.flush().map_err(|e| output_err(path, e))
}

fn write_summary_csv(path: &Path, rows: &[SummaryRow]) -> Result<(), CliError> {
    let mut w = csv::Writer::from_path(path).map_err(|e| output_err(path, e))?;
    w.write_record([
        "map",
        "planner",
        "runs",
        "success_rate",
        "plan_ms_mean",
        "plan_ms_std",
        "plan_ms_median",
        "total_ms_mean",
        "total_ms_median",
        "nodes_mean",
        "nodes_std",
        "nodes_median",
        "cost_mean",
        "cost_std",
        "cost_median",
        "post_cost_median",
        "smooth_failures",
    ])
    .map_err(|e| output_err(path, e))?;
    for r in rows {
        let f = |x: f64| format!("{x:.4}");
        w.write_record([
            r.map.clone(),
            r.label.clone(),
            r.runs.to_string(),
            f(r.success_rate),
            f(r.plan_ms.mean),
            f(r.plan_ms.std),
            f(r.plan_ms.median),
            f(r.total_ms.mean),
            f(r.total_ms.median),
            f(r.nodes.mean),
            f(r.nodes.std),
            f(r.nodes.median),
            f(r.cost.mean),
            f(r.cost.std),
            f(r.cost.median),
            f(r.post_cost.median),
            r.smooth_failures.to_string(),
        ])
        .map_err(|e| output_err(path, e))?;
    }
    w.flush().map_err(|e| output_err(path, e))
}

/// One OMPL benchmark log (EBNF in OMPL's docs, "The benchmark logfile format").
pub fn ompl_log(q: &MapQuery, configs: &[Config], records: &[RunRecord], args: &BenchArgs, elapsed: f64) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "BTO-SIM version {}", env!("CARGO_PKG_VERSION"));
    let _ = writeln!(s, "Experiment {}", q.name);
    let host = std::fs::read_to_string("/etc/hostname").map(|h| h.trim().to_string()).unwrap_or_default();
    let _ = writeln!(s, "Running on {}", if host.is_empty() { "unknown" } else { &host });
    let _ = writeln!(s, "Starting at {}", utc_now());
    let _ = writeln!(s, "<<<|");
    let _ = writeln!(
        s,
        "2D grid map {}.bmp, start ({}, {}), goal ({}, {}), step 20, threshold 10",
        q.name, q.start.0, q.start.1, q.goal.0, q.goal.1
    );
    let _ = writeln!(s, "|>>>");
    let _ = writeln!(s, "<<<|");
    let _ = writeln!(s, "bto-sim bench");
    let _ = writeln!(s, "|>>>");
    let _ = writeln!(s, "{} is the random seed", args.seed);
    let _ = writeln!(s, "0 seconds per run");
    let _ = writeln!(s, "0 MB per run");
    let _ = writeln!(s, "{} runs per planner", args.runs);
    let _ = writeln!(s, "{elapsed:.3} seconds spent to collect the data");
    let _ = writeln!(s, "0 enum types");
    let _ = writeln!(s, "{} planners", configs.len());
    let props = [
        "time REAL",
        "solved BOOLEAN",
        "correct solution BOOLEAN",
        "solution length REAL",
        "graph states INTEGER",
        "iterations INTEGER",
        "simplification time REAL",
        "simplified solution length REAL",
        "smoothed solution length REAL",
    ];
    for c in configs {
        let rs: Vec<&RunRecord> = records.iter().filter(|r| r.map == q.name && r.planner == c.label).collect();
        let _ = writeln!(s, "bto_{}", c.label.replace('-', "_"));
        let _ = writeln!(s, "2 common properties");
        let _ = writeln!(s, "step = 20");
        let _ = writeln!(s, "threshold = 10");
        let _ = writeln!(s, "{} properties for each run", props.len());
        for prop in props {
            let _ = writeln!(s, "{prop}");
        }
        let _ = writeln!(s, "{} runs", rs.len());
        for r in rs {
            let o = |v: Option<f64>| v.map_or(String::new(), |x| format!("{x}"));
            let b = |v: bool| if v { "1" } else { "0" };
            let simplify_s = (r.total_ms - r.plan_ms).max(0.0) / 1e3;
            let _ = writeln!(
                s,
                "{}; {}; {}; {}; {}; {}; {}; {}; {}; ",
                r.plan_ms / 1e3,
                b(r.success),
                b(r.verified),
                o(r.raw),
                r.nodes,
                r.iterations,
                if r.upsampled.is_some() { simplify_s.to_string() } else { String::new() },
                o(r.upsampled),
                o(r.smoothed),
            );
        }
        let _ = writeln!(s, ".");
    }
    s
}

fn utc_now() -> String {
    format_utc(std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_secs()) as i64)
}

/// Seconds since 1970 in UTC as `YYYY-MM-DD HH:MM:SS` (civil-from-days).
fn format_utc(secs: i64) -> String {
    let (days, rem) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!("{y:04}-{m:02}-{d:02} {:02}:{:02}:{:02}", rem / 3600, rem % 3600 / 60, rem % 60)
}

fn draw_summary_plots(
    out: &Path,
    queries: &[&MapQuery],
    configs: &[Config],
    rows: &[SummaryRow],
    records: &[RunRecord],
) -> Result<(), CliError> {
    let maps: Vec<String> = queries.iter().map(|q| q.name.to_string()).collect();
    let series = |f: &dyn Fn(&SummaryRow) -> f64| -> Vec<Series> {
        configs
            .iter()
            .map(|c| Series {
                name: c.label.clone(),
                values: maps
                    .iter()
                    .map(|m| rows.iter().find(|r| &r.map == m && r.label == c.label).map_or(f64::NAN, f))
                    .collect(),
            })
            .collect()
    };
    let dir = out.join("plots");
    let f = dir.join("cost.png");
    plots::grouped_bars(&f, "Median path cost", "length (px)", &maps, &series(&|r| r.cost.median), false)
        .map_err(|e| output_err(&f, e))?;
    let f = dir.join("time.png");
    plots::grouped_bars(&f, "Median planning time", "ms (log)", &maps, &series(&|r| r.plan_ms.median), true)
        .map_err(|e| output_err(&f, e))?;
    let f = dir.join("nodes.png");
    plots::grouped_bars(&f, "Median tree nodes", "nodes (log)", &maps, &series(&|r| r.nodes.median), true)
        .map_err(|e| output_err(&f, e))?;
    let f = dir.join("success.png");
    plots::grouped_bars(&f, "Success rate", "%", &maps, &series(&|r| 100.0 * r.success_rate), false)
        .map_err(|e| output_err(&f, e))?;
    let f = dir.join("cost_post.png");
    plots::grouped_bars(
        &f,
        "Median cost after the same down- and up-sample",
        "length (px)",
        &maps,
        &series(&|r| r.post_cost.median),
        false,
    )
    .map_err(|e| output_err(&f, e))?;
    if configs.iter().any(|c| c.label == "bto") {
        let xs: Vec<f64> = UPSAMPLE_ITERS.iter().map(|&i| i as f64).collect();
        let series: Vec<Series> = queries
            .iter()
            .map(|q| {
                let rs = bto_runs(records, q.name);
                Series {
                    name: q.name.to_string(),
                    values: (0..3).map(|k| Stats::of(rs.iter().filter_map(|r| r.up_iters[k])).median).collect(),
                }
            })
            .collect();
        let f = dir.join("upsample_iterations.png");
        plots::lines(&f, "Up-sample cost vs iterations (median)", "iterations", "length (px)", &xs, &series, true)
            .map_err(|e| output_err(&f, e))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::format_utc;

    #[test]
    fn utc_dates() {
        assert_eq!(format_utc(0), "1970-01-01 00:00:00");
        assert_eq!(format_utc(1_797_292_800), "2026-12-15 00:00:00");
        assert_eq!(format_utc(951_782_400 + 3661), "2000-02-29 01:01:01");
    }
}

#[cfg(test)]
mod summary_tests {
    use super::*;

    fn record(label: &str, success: bool, smooth_error: Option<&str>) -> RunRecord {
        RunRecord {
            map: "map1".into(),
            planner: label.into(),
            seed: 0,
            success,
            plan_ms: 1.0,
            total_ms: 2.0,
            nodes: 10,
            iterations: 10,
            cost: success.then_some(700.0),
            post_cost: success.then_some(700.0),
            raw: success.then_some(800.0),
            downsampled: success.then_some(750.0),
            upsampled: success.then_some(700.0),
            smoothed: (success && smooth_error.is_none()).then_some(701.0),
            smooth_error: smooth_error.map(String::from),
            up_iters: [None; 3],
            heading_jump_upsampled: None,
            heading_jump_smoothed: None,
            verified: success,
        }
    }

    /// Runs whose smoothing failed are counted, not dropped; failed searches
    /// lower the success rate.
    #[test]
    fn smoothing_failures_and_success_rates_are_reported() {
        let configs = configs(&[PlannerKind::Bto], false);
        let q = &PAPER_MAPS[0];
        let records = vec![
            record("bto", true, None),
            record("bto", true, Some("smoothing did not converge")),
            record("bto", false, None),
            record("bto", true, None),
        ];
        let rows = summarize(&[q], &configs, &records);
        assert_eq!(rows.len(), 1);
        assert_eq!(rows[0].smooth_failures, 1);
        assert!((rows[0].success_rate - 0.75).abs() < 1e-12);
        let args = BenchArgs {
            maps: "assets/maps2d".into(),
            runs: 4,
            out: "x".into(),
            only: vec![],
            planners: vec![],
            seed: 0,
            anytime: false,
            quiet: true,
        };
        let md = summary_markdown(&[q], &configs, &records, &rows, &args, 1.0);
        assert!(md.contains("| map1 | 75 % (1 smoothing failed) |"), "{md}");
    }
}
