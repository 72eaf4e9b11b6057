//! `bto-sim analyze`: what is in a cloud and which parameters it suggests.

use std::process::ExitCode;

use serde::Serialize;

use bto_core::cloud::DensityReport;
use bto_core::scene::{AutoDecision, SceneTimings};

use crate::cli::{AnalyzeArgs, CliError};
use crate::commands::cloud;

#[derive(Serialize)]
struct Bounds {
    min: [f64; 3],
    max: [f64; 3],
}

#[derive(Serialize)]
struct Suggested {
    step: f64,
    safe_distance: f64,
}

#[derive(Serialize)]
struct Obstacles {
    auto: AutoDecision,
    solid_area_fraction: f64,
    roof_source: bto_core::world::surface::RoofSource,
    surface_resolution: f64,
}

#[derive(Serialize)]
struct AnalyzeReport {
    file: String,
    points: usize,
    points_in_file: usize,
    origin: [f64; 3],
    /// Lengths (extent, density, suggestions) in metres; origin and bounds
    /// in the file's units.
    units: crate::report::UnitsReport,
    /// Bounds in file coordinates (file units).
    bounds: Bounds,
    /// Size of the bounding box in metres.
    extent_m: [f64; 3],
    attributes: Vec<&'static str>,
    classes: Vec<(u8, usize)>,
    density: DensityReport,
    suggested: Suggested,
    obstacles: Obstacles,
    load_ms: f64,
    timings: SceneTimings,
    /// The rover's drivable ground (`--vehicle rover`).
    #[serde(skip_serializing_if = "Option::is_none")]
    ground: Option<crate::report::ground::GroundReport>,
    notes: Vec<String>,
}

/// A file that names its coordinate system without stating a unit: its
/// code is not looked up, so say that metres were assumed.
fn unit_note(c: &bto_core::cloud::PointCloud) -> Option<String> {
    if c.units.source != bto_core::cloud::UnitSource::None {
        return None;
    }
    let crs = bto_core::cloud::crs::crs_of_projection(&c.projection)?;
    Some(format!(
        "the file names {crs} but states no linear unit; taken as metres (EPSG codes are not looked up): pass --units foot or --units us-foot if it is in feet"
    ))
}

pub fn run(args: &AnalyzeArgs) -> Result<ExitCode, CliError> {
    let mut scenario = cloud::scenario_of(&args.cloud_opts)?;
    scenario.vehicle.kind = args.vehicle;
    let loaded = cloud::load(std::slice::from_ref(&args.cloud), &scenario, &args.cloud_opts, args.output.quiet, false)?;
    let c = &loaded.cloud;
    let scene = cloud::scene(c, &scenario)?;
    let b = c.file_bounds();
    let lb = c.local_bounds();
    let size = [0, 1, 2].map(|k| lb.max[k] - lb.min[k]);
    let mut classes = Vec::new();
    if let Some(cl) = &c.attributes.classification {
        let mut counts = [0usize; 256];
        for &k in cl {
            counts[k as usize] += 1;
        }
        classes = (0..=255u8).filter(|&k| counts[k as usize] > 0).map(|k| (k, counts[k as usize])).collect();
    }
    // The solid layer the scene already has, or (points mode) the one auto/solid would use.
    let solid = match scene.world.mode() {
        bto_core::world::ObstacleMode::Solid => scene.world.columns().clone(),
        bto_core::world::ObstacleMode::Points => bto_core::world::ColumnGrid::new(&scene.surface, scene.safe, true),
    };
    let ground = match args.vehicle {
        bto_core::vehicle::VehicleKind::Rover => {
            let t = std::time::Instant::now();
            let g = crate::mission::settings::ground_grid(&scenario, &scene, c).map_err(CliError::bad)?;
            Some((g, t.elapsed().as_secs_f64() * 1e3))
        }
        _ => None,
    };
    let report = AnalyzeReport {
        file: args.cloud.display().to_string(),
        points: c.len(),
        points_in_file: loaded.points_in_file,
        origin: c.origin,
        units: crate::report::UnitsReport::of(&c.units),
        bounds: Bounds { min: b.min, max: b.max },
        extent_m: size,
        attributes: c.attributes.names(),
        classes,
        suggested: Suggested { step: scene.density.step, safe_distance: scene.density.safe_distance },
        density: scene.density.clone(),
        obstacles: Obstacles {
            auto: scene.auto.clone(),
            solid_area_fraction: solid.solid_fraction(),
            roof_source: scene.surface.roof_source,
            surface_resolution: scene.surface.cell,
        },
        load_ms: loaded.load_ms,
        timings: scene.timings.clone(),
        ground: ground.as_ref().map(|(g, _)| crate::report::ground::GroundReport::of(g)),
        notes: loaded.notes.iter().chain(&scene.notes).cloned().chain(unit_note(c)).collect(),
    };
    println!("{}", report.file);
    println!("  points        {} ({} in the file)", report.points, report.points_in_file);
    println!("  units         {}", c.units.note());
    println!(
        "  bounds        [{:.3}, {:.3}, {:.3}] .. [{:.3}, {:.3}, {:.3}] {}",
        b.min[0],
        b.min[1],
        b.min[2],
        b.max[0],
        b.max[1],
        b.max[2],
        c.units.symbol()
    );
    println!("  extent        {:.1} x {:.1} x {:.1} m", size[0], size[1], size[2]);
    println!("  attributes    {}", report.attributes.join(", "));
    if !report.classes.is_empty() {
        let cl: Vec<String> = report.classes.iter().map(|(k, n)| format!("{k}: {n}")).collect();
        println!("  classes       {}", cl.join(", "));
    }
    let d = &report.density;
    println!(
        "  density       k = {} nearest-neighbour distance {:.3} ± {:.3} m (sample of {})",
        d.k, d.mean, d.std, d.sample_size
    );
    println!("  suggested     step {:.3} m, safe distance {:.3} m", d.step, d.safe_distance);
    println!("  obstacles     auto → {} ({})", report.obstacles.auto.mode.name(), report.obstacles.auto.reason);
    println!(
        "  solid area    {:.1} % of the cells at {:.2} m",
        100.0 * report.obstacles.solid_area_fraction,
        scene.surface.cell
    );
    println!(
        "  time          load {:.0} ms, k-d tree {:.0} ms, analysis {:.0} ms, surface {:.0} ms",
        report.load_ms, report.timings.kd_tree_ms, report.timings.analysis_ms, report.timings.surface_ms
    );
    if let Some((g, ms)) = &ground {
        println!("  rover         {} (built in {ms:.0} ms)", crate::report::ground::describe(g));
        println!("  returns by class, as the rover's ground model took them:");
        for line in crate::report::ground::class_lines(g) {
            println!("    {line}");
        }
    }
    for n in &report.notes {
        println!("  note: {n}");
    }
    if let Some(png) = &args.output.plot {
        let drawn = match &ground {
            Some((g, _)) => {
                let title = format!("{}: the rover's drivable ground ({:.2} m cells)", report.file, g.cell);
                crate::plots::draw_ground(png, g, None, None, &title)
            }
            None => crate::plots::draw_cloud_top(png, c, Some(&solid), None, &[], &report.file),
        };
        drawn.map_err(|e| CliError::Output { path: png.display().to_string(), reason: e.to_string() })?;
    }
    if let Some(path) = &args.output.json {
        let text = serde_json::to_string_pretty(&report).map_err(|e| CliError::bad(e.to_string()))?;
        std::fs::write(path, text)
            .map_err(|e| CliError::Output { path: path.display().to_string(), reason: e.to_string() })?;
    }
    Ok(ExitCode::SUCCESS)
}
