//! Loading, filtering and scene building shared by `plan` and `analyze`.

use std::path::PathBuf;
use std::time::Instant;

use indicatif::{ProgressBar, ProgressStyle};

use bto_core::cloud::PointCloud;
use bto_core::cloud::copc::{CopcStats, Region};
use bto_core::scene::{Scene, build_scene};

use crate::cli::{CliError, CloudOptions};
use crate::mission::scenario::Scenario;
use crate::mission::settings;

/// Fill the scenario's cloud settings from the flags (their defaults are
/// the scenario's).
pub fn fill_scenario(s: &mut Scenario, opts: &CloudOptions) -> Result<(), CliError> {
    let p = &mut s.params;
    p.safe_distance = opts.safe;
    p.vehicle_radius = opts.vehicle_radius;
    p.headroom = opts.headroom;
    p.max_altitude = opts.max_altitude;
    p.obstacles = opts.obstacles;
    p.solid_resolution = opts.solid_resolution;
    p.height_threshold = opts.height_threshold;
    p.crop = match &opts.crop {
        Some(c) => {
            let v = parse_numbers("crop", c, 6)?;
            if !(v[0] < v[3] && v[1] < v[4] && v[2] < v[5]) {
                return Err(CliError::bad("--crop: the minimum corner must be below the maximum corner"));
            }
            Some([v[0], v[1], v[2], v[3], v[4], v[5]])
        }
        None => None,
    };
    p.voxel = opts.voxel;
    p.drop_classes = opts.drop_class.clone();
    p.outliers = match &opts.outliers {
        Some(o) => {
            let v = parse_numbers("outliers", o, 2)?;
            Some([v[0], v[1]])
        }
        None => None,
    };
    opts.units_override()?;
    s.units = opts.units.clone();
    s.crs = opts.crs.clone();
    Ok(())
}

/// A scenario holding only the flags' cloud settings, no vehicle (`analyze`).
pub fn scenario_of(opts: &CloudOptions) -> Result<Scenario, CliError> {
    let mut s = Scenario::default_delft();
    s.vehicle.kind = bto_core::vehicle::VehicleKind::None;
    s.params = Default::default();
    fill_scenario(&mut s, opts)?;
    s.validate().map_err(CliError::bad)?;
    Ok(s)
}

/// A cloud with its filters applied, and how long loading took.
pub struct Loaded {
    pub cloud: PointCloud,
    pub points_in_file: usize,
    pub load_ms: f64,
    /// What the COPC reads decoded, when a region was read from COPC files.
    pub copc: Option<CopcStats>,
    /// What loading did that the user should know (tiles converted to metres).
    pub notes: Vec<String>,
}

impl Loaded {
    /// One line on what a region read of COPC files decoded.
    pub fn copc_note(&self, region: &Region) -> Option<String> {
        Some(crate::report::copc_note(self.copc.as_ref()?, region))
    }
}

/// `--region`: `None` when absent, `Some(None)` for `all`, else the rectangle.
pub fn parse_region(text: Option<&str>) -> Result<Option<Option<Region>>, CliError> {
    let Some(text) = text else { return Ok(None) };
    if text.trim().eq_ignore_ascii_case("all") {
        return Ok(Some(None));
    }
    let v = parse_numbers("region", text, 4)?;
    let r = Region::new([v[0], v[1]], [v[2], v[3]])
        .map_err(|_| CliError::bad(format!("--region '{text}': expected x0,y0,x1,y1 with x0 < x1 and y0 < y1")))?;
    Ok(Some(Some(r)))
}

/// Parse "a,b,c,…" into exactly `n` finite numbers.
pub fn parse_numbers(flag: &str, text: &str, n: usize) -> Result<Vec<f64>, CliError> {
    let v: Result<Vec<f64>, _> = text.split(',').map(|s| s.trim().parse::<f64>()).collect();
    match v {
        Ok(v) if v.len() == n && v.iter().all(|x| x.is_finite()) => Ok(v),
        _ => Err(CliError::bad(format!("--{flag} '{text}': expected {n} comma-separated finite numbers"))),
    }
}

/// `planning_only` drops the attributes planning does not use (memory).
/// Load one cloud, or several tiles (files, folders, glob patterns) merged
/// into one, in the scenario's units, with its filters applied.
pub fn load(
    paths: &[PathBuf],
    scenario: &Scenario,
    opts: &CloudOptions,
    quiet: bool,
    planning_only: bool,
) -> Result<Loaded, CliError> {
    let region = parse_region(opts.region.as_deref())?.flatten();
    load_in(paths, scenario, quiet, planning_only, region.as_ref())
}

/// [`load`], only the points inside `region` (file coordinates).
pub fn load_in(
    paths: &[PathBuf],
    scenario: &Scenario,
    quiet: bool,
    planning_only: bool,
    region: Option<&Region>,
) -> Result<Loaded, CliError> {
    let t = Instant::now();
    let name = paths.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(" + ");
    let bar = if quiet { ProgressBar::hidden() } else { ProgressBar::new(1000) };
    bar.set_style(ProgressStyle::with_template("loading {msg} {bar:40} {percent}%").expect("valid template"));
    bar.set_message(name.clone());
    let progress = |f: f64| bar.set_position((f * 1000.0) as u64);
    let units = settings::units(scenario).map_err(CliError::bad)?;
    let tiles = bto_core::cloud::load_tiles_in(paths, region, &units, Some(&progress)).map_err(CliError::bad)?;
    let (mut cloud, copc, notes) = (tiles.cloud, tiles.copc, tiles.notes);
    for n in &notes {
        eprintln!("note: {n}");
    }
    if planning_only {
        cloud.keep_planning_attributes_only();
    }
    bar.finish_and_clear();
    let points_in_file = cloud.len();
    let filters = settings::filters(scenario);
    if !filters.is_empty() {
        cloud = filters.apply(&cloud).map_err(|e| match e {
            settings::SettingsError::NothingLeft => CliError::bad(format!("{name}: no points left after filtering")),
            other => CliError::bad(other),
        })?;
    }
    Ok(Loaded { cloud, points_in_file, load_ms: t.elapsed().as_secs_f64() * 1e3, copc, notes })
}

/// The scenario's collision scene on a loaded cloud.
pub fn scene(cloud: &PointCloud, scenario: &Scenario) -> Result<Scene, CliError> {
    build_scene(cloud, &settings::scene_options(scenario, cloud)).map_err(CliError::bad)
}
