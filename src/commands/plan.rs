//! `bto-sim plan`: one query, one report.

use std::path::Path;
use std::process::ExitCode;
use std::time::Duration;

use bto_core::{CollisionWorld, Control, GridWorld, Pipeline, PipelineParams, PipelineResult, PlanParams, Point};

use crate::cli::{CliError, PlanArgs, PlanOptions};
use crate::report::{Pixels, PlanReport};

/// What kind of map a path names.
pub enum MapKind {
    Image,
    Cloud,
}

pub fn map_kind(path: &Path) -> Result<MapKind, CliError> {
    let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
    match ext.as_str() {
        "bmp" | "png" => Ok(MapKind::Image),
        "las" | "laz" | "ply" => Ok(MapKind::Cloud),
        _ => Err(CliError::bad(format!(
            "{}: unsupported map type '.{ext}' (expected .bmp, .png, .las, .laz or .ply)",
            path.display()
        ))),
    }
}

/// Parse "x,y" (2D) or "x,y,z" (3D).
pub fn parse_point(what: &str, text: &str, dim: usize) -> Result<Point, CliError> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    if parts.len() != dim {
        let form = if dim == 2 { "x,y" } else { "x,y,z" };
        return Err(CliError::bad(format!("--{what} '{text}': expected {dim} comma-separated numbers ({form})")));
    }
    let mut v = [0.0; 3];
    for (i, s) in parts.iter().enumerate() {
        let x: f64 = s.parse().map_err(|_| CliError::bad(format!("--{what} '{text}': '{s}' is not a number")))?;
        if !x.is_finite() {
            return Err(CliError::bad(format!("--{what} '{text}': coordinates must be finite")));
        }
        v[i] = x;
    }
    Ok(Point::from(v))
}

/// Pipeline parameters from the command line, with world-specific defaults.
pub fn pipeline_params(
    opts: &PlanOptions,
    default_step: f64,
    default_spacing: f64,
) -> Result<PipelineParams, CliError> {
    let step = opts.step.unwrap_or(default_step);
    let threshold = opts.threshold.unwrap_or(step / 2.0);
    let defaults = PlanParams::default();
    let plan = PlanParams {
        step,
        threshold,
        max_iters: opts.max_iters.unwrap_or(if opts.planner == bto_core::PlannerKind::RrtStar {
            4000
        } else {
            defaults.max_iters
        }),
        random_prob: opts.random_prob,
        goal_bias: opts.goal_bias,
        rrt_star_gamma: 0.0,
        anytime_iters: 0,
    };
    plan.validate().map_err(CliError::bad)?;
    let spacing = opts.spline_spacing.unwrap_or(default_spacing);
    if !(spacing.is_finite() && spacing > 0.0) {
        return Err(CliError::bad(format!("--spline-spacing must be positive, got {spacing}")));
    }
    let params = PipelineParams {
        planner: opts.planner,
        plan,
        optimize: opts.planner == bto_core::PlannerKind::Bto || opts.optimize,
        upsample_iters: opts.upsample_iters,
        upsample_local: !opts.upsample_uniform,
        trim_key_points: opts.trim_key_points,
        smooth: bto_core::smooth::SmoothParams { sample_spacing: spacing, ..Default::default() },
        seed: opts.seed,
        anytime: opts.anytime(),
    };
    Pipeline::validate(&params).map_err(CliError::bad)?;
    Ok(params)
}

/// Refuse an output path that cannot be written, before any work: a missing
/// folder, a folder in its place, no permission. A probe file that did not
/// exist before is removed again.
pub fn check_writable(flag: &str, path: &Path) -> Result<(), CliError> {
    let fail = |reason: String| CliError::Output { path: format!("{} ({flag})", path.display()), reason };
    if path.is_dir() {
        return Err(fail("it is a folder".into()));
    }
    let existed = path.exists();
    std::fs::OpenOptions::new().append(true).create(true).open(path).map_err(|e| fail(e.to_string()))?;
    if !existed {
        let _ = std::fs::remove_file(path);
    }
    Ok(())
}

/// Check every output path of `plan` before planning.
fn check_outputs(args: &PlanArgs) -> Result<(), CliError> {
    let outputs = [
        ("--json", &args.output.json),
        ("--plot", &args.output.plot),
        ("--export", &args.export),
        ("--trajectory-csv", &args.trajectory_csv),
    ];
    for (flag, path) in outputs {
        if let Some(p) = path {
            check_writable(flag, p)?;
        }
    }
    Ok(())
}

pub fn time_budget(opts: &PlanOptions) -> Result<Option<Duration>, CliError> {
    match opts.time_limit {
        None => Ok(None),
        Some(t) if t.is_finite() && t > 0.0 => Ok(Some(Duration::from_secs_f64(t))),
        Some(t) => Err(CliError::bad(format!("--time-limit must be a positive number of seconds, got {t}"))),
    }
}

/// Run the pipeline and translate planner input errors into CLI errors.
pub fn run_pipeline(
    world: &dyn CollisionWorld,
    start: Point,
    goal: Point,
    params: &PipelineParams,
    budget: Option<Duration>,
    to_user: &dyn Fn(&Point) -> Point,
) -> Result<PipelineResult, CliError> {
    let mut control = Control::default();
    if let Some(b) = budget {
        control = control.with_time_budget(b);
    }
    // Errors name the start and goal as the user gave them.
    Pipeline::run(world, start, goal, params, &control).map_err(|e| CliError::bad(e.map_points(to_user)))
}

/// A human-readable summary on stdout, and the exit code.
pub fn finish(report: &PlanReport, json: Option<&Path>) -> Result<ExitCode, CliError> {
    if let Some(path) = json {
        report.write(path)?;
    }
    if report.success {
        println!(
            "path found by {} in {:.1} ms ({} iterations, trees {} + {} nodes)",
            report.planner, report.total_time_ms, report.iterations, report.trees.start.nodes, report.trees.goal.nodes
        );
        for s in &report.stages {
            println!("  {:<12} {:>6} points  length {:>10.3}  {:>8.2} ms", s.name, s.points.len(), s.length, s.time_ms);
        }
        if let Some(e) = &report.smoothing_error {
            eprintln!("warning: {e}");
        }
        for n in &report.notes {
            println!("  note: {n}");
        }
        Ok(ExitCode::SUCCESS)
    } else {
        eprintln!(
            "no path found by {} ({:?} after {} iterations, trees {} + {} nodes)",
            report.planner, report.stop, report.iterations, report.trees.start.nodes, report.trees.goal.nodes
        );
        Ok(ExitCode::from(1))
    }
}

/// What several `--map` values name: one image, or clouds (files, folders,
/// glob patterns).
fn maps_kind(maps: &[std::path::PathBuf]) -> Result<MapKind, CliError> {
    let tiles = |m: &Path| m.is_dir() || bto_core::cloud::tiles::is_pattern(m);
    if let [one] = maps {
        return if tiles(one) { Ok(MapKind::Cloud) } else { map_kind(one) };
    }
    for m in maps {
        if !tiles(m) && matches!(map_kind(m)?, MapKind::Image) {
            return Err(CliError::bad(format!(
                "{}: a 2D map cannot be combined with other maps (only cloud tiles can)",
                m.display()
            )));
        }
    }
    Ok(MapKind::Cloud)
}

pub fn run(args: &PlanArgs) -> Result<ExitCode, CliError> {
    let kind = maps_kind(&args.map)?;
    if matches!(kind, MapKind::Image) {
        reject_cloud_options(args)?;
    }
    check_outputs(args)?;
    match kind {
        MapKind::Image => run_2d(args),
        MapKind::Cloud => crate::commands::plan3d::run(args),
    }
}

/// Options that only mean something on a point cloud: refuse them on a 2D
/// map rather than ignore them silently.
fn reject_cloud_options(args: &PlanArgs) -> Result<(), CliError> {
    let c = &args.cloud_opts;
    let defaults = crate::cli::CloudOptions::default();
    let mut used = Vec::new();
    let mut flag = |on: bool, name: &'static str| {
        if on {
            used.push(name);
        }
    };
    flag(c.safe.is_some(), "--safe");
    flag(c.vehicle_radius != 0.0, "--vehicle-radius");
    flag(c.headroom != bto_core::scene::DEFAULT_HEADROOM, "--headroom");
    flag(c.max_altitude.is_some(), "--max-altitude");
    flag(c.obstacles != defaults.obstacles, "--obstacles");
    flag(c.solid_resolution.is_some(), "--solid-resolution");
    flag(c.height_threshold != bto_core::scene::DEFAULT_HEIGHT_THRESHOLD, "--height-threshold");
    flag(c.crop.is_some(), "--crop");
    flag(c.voxel.is_some(), "--voxel");
    flag(!c.drop_class.is_empty(), "--drop-class");
    flag(c.outliers.is_some(), "--outliers");
    flag(args.export.is_some(), "--export");
    flag(args.export_stage.is_some(), "--export-stage");
    flag(args.vehicle != bto_core::vehicle::VehicleKind::None, "--vehicle");
    flag(args.trajectory_csv.is_some(), "--trajectory-csv");
    if used.is_empty() {
        Ok(())
    } else {
        Err(CliError::bad(format!(
            "{}: only for point clouds, not for the 2D map {}",
            used.join(", "),
            args.map_name()
        )))
    }
}

fn run_2d(args: &PlanArgs) -> Result<ExitCode, CliError> {
    let world = GridWorld::load(&args.map[0]).map_err(CliError::bad)?;
    let start = parse_point("start", &args.start, 2)?;
    let goal = parse_point("goal", &args.goal, 2)?;
    let params = pipeline_params(&args.opts, 20.0, 0.1)?;
    let budget = time_budget(&args.opts)?;
    let result = run_pipeline(&world, start, goal, &params, budget, &|p| *p)?;
    let report = PlanReport::new(&args.map_name(), &start, &goal, &params, &result, &Pixels);
    if let Some(png) = &args.output.plot {
        let title = format!("{} {} seed {}", args.map_name(), params.planner, params.seed);
        crate::plots::draw_paths(png, &world, &result, &title)
            .map_err(|e| CliError::Output { path: png.display().to_string(), reason: e.to_string() })?;
    }
    finish(&report, args.output.json.as_deref())
}
