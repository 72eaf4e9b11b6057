//! `bto-sim plan` on a point cloud: coordinates in the file's own system.

use std::path::Path;
use std::process::ExitCode;

use bto_core::cloud::PointCloud;
use bto_core::cloud::copc::Region;
use bto_core::vehicle::{VehicleKind, planning_margin};
use bto_core::world::GroundGrid;
use bto_core::{Point, StageName};

use crate::cli::{CliError, PlanArgs};
use crate::commands::{cloud, plan};
use crate::mission::plan as mission_plan;
use crate::mission::scenario::Scenario;
use crate::mission::settings;
use crate::report::{PlanReport, UserFrame};

/// Cloud file coordinates, `[x, y, z]`.
pub struct FileFrame<'a>(pub &'a PointCloud);

impl UserFrame for FileFrame<'_> {
    fn to_user(&self, p: &Point) -> Vec<f64> {
        let q = self.0.to_file(p);
        vec![q.x, q.y, q.z]
    }
}

pub fn run(args: &PlanArgs) -> Result<ExitCode, CliError> {
    let scenario = plan::scenario_of(args, 3)?;
    let regions = regions_to_try(args, &scenario.start_point(), &scenario.goal_point())?;
    let mut widened = None;
    for (k, region) in regions.iter().enumerate() {
        let loaded = cloud::load_in(&args.map, &scenario, args.output.quiet, true, region.as_ref())?;
        if let Some(m) = &args.mission.mission {
            // Refuse an export that cannot be made before planning.
            crate::mission::export::Format::of(m).map_err(CliError::bad)?;
            crate::mission::export::georef(scenario.crs.as_deref(), &loaded.cloud).map_err(CliError::bad)?;
            plan::check_writable("--mission", m)?;
        }
        if let Some(m) = &args.mcap {
            plan::check_recording(m, args.mcap_profile.into())?;
        }
        let (mut report, result, scene, ground) = plan_once(args, &scenario, &loaded.cloud)?;
        if let (Some(r), Some(s)) = (region, loaded.copc) {
            report.notes.extend(loaded.copc_note(r));
            report.copc_read = Some(crate::report::CopcReadReport::of(r, &s));
        }
        report.notes.extend(widened.take());
        report.notes.extend(loaded.notes.iter().cloned());
        if !report.success && k + 1 < regions.len() {
            let (r, next) = (region.expect("a corridor"), regions[k + 1].expect("a corridor"));
            eprintln!("no path inside the corridor {r}; widening it to {next} and planning again");
            widened = Some(crate::report::widened_note(&r, &next));
            continue;
        }
        return finish_outputs(args, &scenario, &loaded.cloud, report, &result, &scene, ground.as_deref());
    }
    unreachable!("at least one region is tried")
}

/// The regions to read, in order: `--region`, else for COPC clouds the
/// corridor around the start-goal line and, if that has no path, one
/// three times as wide; else the whole cloud.
fn regions_to_try(args: &PlanArgs, start: &Point, goal: &Point) -> Result<Vec<Option<Region>>, CliError> {
    if let Some(choice) = cloud::parse_region(args.cloud_opts.region.as_deref())? {
        if args.corridor_margin.is_some() {
            return Err(CliError::bad("--corridor-margin and --region: give one or the other"));
        }
        return Ok(vec![choice]);
    }
    if let Some(m) = args.corridor_margin
        && !(m.is_finite() && m > 0.0)
    {
        return Err(CliError::bad(format!("--corridor-margin must be positive, got {m}")));
    }
    let files = bto_core::cloud::expand_cloud_paths(&args.map).map_err(CliError::bad)?;
    let units = args.cloud_opts.units_override()?;
    let regions = crate::mission::corridor::regions_to_read(&files, &units, start, goal, None, args.corridor_margin)
        .map_err(CliError::bad)?;
    if regions == [None] && args.corridor_margin.is_some() {
        return Err(CliError::bad(
            "--corridor-margin applies to COPC clouds whose footprint holds the start and the goal",
        ));
    }
    Ok(regions)
}

/// One plan on a loaded cloud: the report, the result and the scene.
/// One plan's report, result, scene and (rover) ground grid.
type PlannedOnce = (PlanReport, bto_core::PipelineResult, bto_core::scene::Scene, Option<std::sync::Arc<GroundGrid>>);

fn plan_once(args: &PlanArgs, scenario: &Scenario, c: &PointCloud) -> Result<PlannedOnce, CliError> {
    let scene = cloud::scene(c, scenario)?;
    let start = c.to_local(&scenario.start_point());
    let goal = c.to_local(&scenario.goal_point());
    let control = plan::control(scenario);
    let planned = if scenario.vehicle.kind == VehicleKind::Rover {
        let grid = settings::ground_grid(scenario, &scene, c).map_err(CliError::bad)?;
        eprintln!("{}", crate::report::ground::describe(&grid));
        mission_plan::plan_rover(scenario, &scene, c, std::sync::Arc::new(grid), &control)
    } else {
        mission_plan::plan_scenario(scenario, &scene, c, None, None, &control)
    }
    .map_err(|e| match e.kind {
        mission_plan::FailureKind::Unreachable => CliError::NoPath(e.message),
        _ => CliError::bad(e.message),
    })?;
    let frame = FileFrame(c);
    let [start, goal] = planned.ends.unwrap_or([start, goal]);
    let mut report = PlanReport::new(&args.map_name(), &start, &goal, &planned.params, &planned.result, &frame);
    for n in &planned.notes {
        eprintln!("note: {n}");
    }
    report.notes.extend(planned.notes.iter().cloned());
    report.ground = planned.ground.as_deref().map(crate::report::ground::GroundReport::of);
    if let Some(h) = mission_plan::rover_budget_hint(planned.ground.as_deref(), &planned.result) {
        eprintln!("note: {h}");
        report.notes.push(h);
    }
    report.params.safe_distance = Some(scene.safe);
    report.params.obstacles = Some(scene.world.mode().name().to_string());
    report.units = Some(crate::report::UnitsReport::of(&c.units));
    report.notes.extend(scene.notes.iter().cloned());
    let v = &scenario.vehicle;
    if v.kind != VehicleKind::None {
        report.notes.push(format!(
            "vehicle: {} (safe distance includes {:.2} m for its size and tracking margin)",
            v.kind.name(),
            planning_margin(v.kind, &v.quadrotor, &v.rover)
        ));
    }
    if scenario.params.obstacles == bto_core::scene::ObstacleChoice::Auto {
        report.notes.push(format!("obstacles: auto chose {} ({})", scene.auto.mode.name(), scene.auto.reason));
    }
    Ok((report, planned.result, scene, planned.ground))
}

/// Trajectory, export and plot files, then the summary and exit code.
fn finish_outputs(
    args: &PlanArgs,
    scenario: &Scenario,
    c: &PointCloud,
    mut report: PlanReport,
    result: &bto_core::PipelineResult,
    scene: &bto_core::scene::Scene,
    ground: Option<&GroundGrid>,
) -> Result<ExitCode, CliError> {
    let mut waypoints = Vec::new();
    if let Some(path) = args.mission.mission.as_ref().filter(|_| result.success()) {
        let s = crate::mission::plan::export_plan(scenario, scene, c, result, ground, path).map_err(CliError::bad)?;
        let note = format!(
            "mission: {} waypoints from {} smoothed points over {:.0} m ({:.1} per km) in {}",
            s.waypoints,
            s.smoothed_points,
            s.length_m,
            s.waypoints as f64 / (s.length_m / 1000.0).max(1e-9),
            path.display()
        );
        eprintln!("{note}");
        report.notes.push(note);
        waypoints = s.at;
    }
    if let Some(path) = &args.trajectory_csv {
        write_trajectory(path, args.vehicle, result, c)?;
    }
    if let Some(path) = &args.mcap {
        record_plan(&args.mcap_profile.into(), path, scenario, c, result, &report)?;
    }
    if let Some(path) = &args.export {
        export(path, args.export_stage.as_deref(), result, c)?;
    }
    if let Some(png) = &args.output.plot {
        let title = format!("{} ({}), {}", args.map_name(), scene.world.mode().name(), report.planner);
        let solid = (scene.world.mode() == bto_core::world::ObstacleMode::Solid).then(|| scene.world.columns());
        let drawn = match ground {
            // A rover's plan over its ground grid.
            Some(g) => {
                let start = result.stages.first().and_then(|s| s.points.first()).copied();
                crate::plots::draw_ground(png, g, Some(result), start.as_ref(), &format!("{title}, on the ground grid"))
            }
            None => crate::plots::draw_cloud_top(png, c, solid, Some(result), &waypoints, &title),
        };
        drawn.map_err(|e| CliError::Output { path: png.display().to_string(), reason: e.to_string() })?;
    }
    plan::finish(&report, args.output.json.as_deref())
}

/// The plan as an MCAP recording: the cloud, both trees, every stage, and
/// one `/events` line saying how the search ended.
fn record_plan(
    profile: &crate::report::recording::Profile,
    path: &Path,
    scenario: &Scenario,
    c: &PointCloud,
    result: &bto_core::PipelineResult,
    report: &PlanReport,
) -> Result<(), CliError> {
    use crate::report::recording::{Event, Level, Recording, write_recording};
    let georef = crate::mission::export::georef(scenario.crs.as_deref(), c).ok();
    let text = match result.best() {
        Some(s) if report.success => {
            format!(
                "plan: {} found, {} {:.1} m after {} iterations",
                report.planner,
                s.name.as_str(),
                s.length,
                report.iterations
            )
        }
        _ => {
            format!("plan: {} found no path ({:?} after {} iterations)", report.planner, report.stop, report.iterations)
        }
    };
    let level = if report.success { Level::Info } else { Level::Warning };
    let events = [Event { t: 0.0, level, text }];
    let rec = Recording {
        scenario: scenario.cloud.display().to_string(),
        cloud: c,
        georef: georef.as_ref(),
        plan: Some(result),
        samples: &[],
        columns: &[],
        replans: &[],
        obstacles: &[],
        events: &events,
        scans: &[],
        sensed_voxel: 0.0,
        seed: scenario.params.seed,
    };
    let at = profile.place_at(path);
    write_recording(&rec, &at, *profile)
        .map_err(|e| CliError::Output { path: at.display().to_string(), reason: e.to_string() })
}

/// The smoothed path timed under the vehicle's default limits, as CSV.
fn write_trajectory(
    path: &Path,
    kind: VehicleKind,
    result: &bto_core::PipelineResult,
    c: &PointCloud,
) -> Result<(), CliError> {
    if kind == VehicleKind::None {
        return Err(CliError::bad("--trajectory-csv needs --vehicle quadrotor or rover"));
    }
    let Some(stage) = result.stage(StageName::Smoothed) else {
        return Err(CliError::bad("--trajectory-csv: there is no smoothed path to time"));
    };
    let traj = bto_core::vehicle::Trajectory::new(&stage.points, kind.default_limits()).map_err(CliError::bad)?;
    let out = |e: std::io::Error| CliError::Output { path: path.display().to_string(), reason: e.to_string() };
    let file = std::fs::File::create(path).map_err(out)?;
    traj.write_csv(std::io::BufWriter::new(file), 0.1, c.frame()).map_err(out)
}

/// Write one stage as CSV, PLY polyline or LAS/LAZ points, in file coordinates.
pub fn export(
    path: &Path,
    stage: Option<&str>,
    result: &bto_core::PipelineResult,
    c: &PointCloud,
) -> Result<(), CliError> {
    let stage = match stage {
        None => result.best(),
        Some(name) => {
            let n = StageName::ALL.into_iter().find(|s| s.as_str() == name).ok_or_else(|| {
                CliError::bad(format!("--export-stage '{name}': expected raw, downsampled, upsampled or smoothed"))
            })?;
            result.stage(n)
        }
    };
    let Some(stage) = stage else {
        return Err(CliError::bad("--export: there is no path to export"));
    };
    let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
    let out_err =
        |e: &dyn std::fmt::Display| CliError::Output { path: path.display().to_string(), reason: e.to_string() };
    match ext.as_str() {
        "csv" => {
            let mut w = csv::Writer::from_path(path).map_err(|e| out_err(&e))?;
            w.write_record(["x", "y", "z"]).map_err(|e| out_err(&e))?;
            for p in &stage.points {
                let q = c.to_file(p);
                w.write_record([format!("{:.4}", q.x), format!("{:.4}", q.y), format!("{:.4}", q.z)])
                    .map_err(|e| out_err(&e))?;
            }
            w.flush().map_err(|e| out_err(&e))
        }
        "ply" => bto_core::cloud::write_ply_polyline(path, &stage.points, c).map_err(CliError::bad),
        "las" | "laz" => bto_core::cloud::write_las_points(path, &stage.points, c, None, None).map_err(CliError::bad),
        _ => Err(CliError::bad(format!("--export {}: expected .csv, .ply, .las or .laz", path.display()))),
    }
}
