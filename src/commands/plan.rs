//! `bto-sim plan`: one query, one report.

use std::path::Path;
use std::process::ExitCode;

use bto_core::{Control, GridWorld, Point};

use crate::cli::{CliError, PlanArgs, PlanOptions};
use crate::mission::scenario::Scenario;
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

/// The scenario the flags describe: the same model, through the same
/// translation ([`crate::mission::settings`]), as a scenario file.
/// `dim`: 2 for a map's pixels, 3 for a cloud's coordinates.
pub fn scenario_of(args: &PlanArgs, dim: usize) -> Result<Scenario, CliError> {
    let mut s = Scenario::default_delft();
    s.cloud = args.map[0].clone();
    s.tiles = args.map[1..].to_vec();
    s.start = parse_point("start", &args.start, dim)?.into();
    s.goal = parse_point("goal", &args.goal, dim)?.into();
    s.planner = args.opts.planner.into();
    s.vehicle.kind = args.vehicle;
    s.params = Default::default();
    fill_plan(&mut s, &args.opts)?;
    if dim == 3 {
        crate::commands::cloud::fill_scenario(&mut s, &args.cloud_opts)?;
        fill_export(&mut s, &args.mission);
        s.validate().map_err(CliError::bad)?;
    }
    Ok(s)
}

/// Fill the scenario's `[export]` from the mission flags.
pub fn fill_export(s: &mut Scenario, o: &crate::cli::MissionOptions) {
    let e = &mut s.export;
    if let Some(f) = o.firmware {
        e.firmware = f;
    }
    if let Some(a) = o.acceptance {
        e.acceptance = a;
    }
    if let Some(g) = o.at_goal {
        e.at_goal = g;
    }
    if let Some(a) = o.altitude {
        e.altitude = a;
    }
}

/// Fill the scenario's planner settings from the flags.
fn fill_plan(s: &mut Scenario, opts: &PlanOptions) -> Result<(), CliError> {
    let p = &mut s.params;
    p.seed = opts.seed;
    p.step = opts.step;
    p.threshold = opts.threshold;
    p.max_iters = opts.max_iters.unwrap_or(crate::mission::settings::default_max_iters(opts.planner, p.max_iters));
    p.time_limit = match opts.time_limit {
        None => f64::INFINITY,
        Some(t) if t.is_finite() && t > 0.0 => t,
        Some(t) => return Err(CliError::bad(format!("--time-limit must be a positive number of seconds, got {t}"))),
    };
    p.upsample_iters = opts.upsample_iters;
    p.random_prob = opts.random_prob;
    p.goal_bias = opts.goal_bias;
    p.optimize_baselines = opts.optimize;
    p.spline_spacing = opts.spline_spacing;
    p.upsample_uniform = opts.upsample_uniform;
    p.trim_key_points = opts.trim_key_points;
    // Any tuning flag implies --anytime (ScenarioParams::anytime_asked).
    p.anytime = opts.anytime;
    p.anytime_restarts = opts.anytime_restarts;
    p.anytime_iters = opts.anytime_iters;
    p.anytime_best = opts.anytime_best;
    crate::mission::scenario::check_anytime(opts.planner.into(), p).map_err(CliError::bad)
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

/// Check that a recording can be written at `path` (`--mcap`) in
/// `profile`: a file that can be created, or a rosbag2 folder whose parent
/// can take it (an existing one is replaced only when it is a bag).
pub fn check_recording(path: &Path, profile: crate::report::recording::Profile) -> Result<(), CliError> {
    use crate::report::recording::Profile;
    match profile {
        Profile::Foxglove => check_writable("--mcap", path),
        Profile::Ros2 => {
            let at = profile.place_at(path);
            let fail =
                |reason: &str| CliError::Output { path: format!("{} (--mcap)", at.display()), reason: reason.into() };
            if at.exists() && !at.join("metadata.yaml").is_file() {
                return Err(fail("it exists and is not a rosbag2 folder"));
            }
            // The bag is written beside its place first: the parent must take a file.
            let probe =
                at.with_file_name(format!(".{}.probe", at.file_name().map_or("bag".into(), |n| n.to_string_lossy())));
            check_writable("--mcap", &probe)
        }
    }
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

/// The control of a plan: the scenario's time budget.
pub fn control(s: &Scenario) -> Control<'static> {
    let c = Control::default();
    match crate::mission::settings::time_budget(s) {
        Some(b) => c.with_time_budget(b),
        None => c,
    }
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

/// What `plan` is given to plan on, once its options and outputs are
/// checked (a 2D map runs [`run_2d`], a cloud the 3D planning command).
pub fn checked(args: &PlanArgs) -> Result<MapKind, CliError> {
    let kind = maps_kind(&args.map)?;
    if matches!(kind, MapKind::Image) {
        reject_cloud_options(args)?;
    }
    check_outputs(args)?;
    Ok(kind)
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
    flag(args.mission.mission.is_some(), "--mission");
    flag(args.mcap.is_some(), "--mcap");
    flag(args.cloud_opts.crs.is_some(), "--crs");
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

pub fn run_2d(args: &PlanArgs) -> Result<ExitCode, CliError> {
    let scenario = scenario_of(args, 2)?;
    let world = GridWorld::load(&args.map[0]).map_err(CliError::bad)?;
    let (start, goal) = (scenario.start_point(), scenario.goal_point());
    let planned = crate::mission::plan::plan_on_map(&scenario, &world, &control(&scenario))
        .map_err(|e| CliError::bad(e.message))?;
    let (params, result) = (planned.params, planned.result);
    let report = PlanReport::new(&args.map_name(), &start, &goal, &params, &result, &Pixels);
    if let Some(png) = &args.output.plot {
        let title = format!("{} {} seed {}", args.map_name(), params.planner, params.seed);
        crate::plots::draw_paths(png, &world, &result, &title)
            .map_err(|e| CliError::Output { path: png.display().to_string(), reason: e.to_string() })?;
    }
    finish(&report, args.output.json.as_deref())
}
