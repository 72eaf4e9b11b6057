//! Loading, filtering and scene building shared by `plan` and `analyze`.

use std::path::PathBuf;
use std::time::Instant;

use indicatif::{ProgressBar, ProgressStyle};

use bto_core::cloud::copc::{CopcStats, Region};
use bto_core::cloud::{PointCloud, filters};
use bto_core::geom::Aabb;
use bto_core::scene::{Scene, SceneOptions, build_scene};

use crate::cli::{CliError, CloudOptions};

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
        let s = self.copc?;
        Some(format!(
            "COPC: decoded {} of {} points ({:.1} %) in {} of {} octree nodes; {} lie in the region {region}",
            s.points_decoded,
            s.points_total,
            100.0 * s.decoded_fraction(),
            s.nodes_read,
            s.nodes_total,
            s.points_kept
        ))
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
/// into one.
pub fn load(paths: &[PathBuf], opts: &CloudOptions, quiet: bool, planning_only: bool) -> Result<Loaded, CliError> {
    let region = parse_region(opts.region.as_deref())?.flatten();
    load_in(paths, opts, quiet, planning_only, region.as_ref())
}

/// [`load`], only the points inside `region` (file coordinates).
pub fn load_in(
    paths: &[PathBuf],
    opts: &CloudOptions,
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
    let units = opts.units_override()?;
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
    let cloud = apply_filters(cloud, opts)?;
    if cloud.is_empty() {
        return Err(CliError::bad(format!("{name}: no points left after filtering")));
    }
    Ok(Loaded { cloud, points_in_file, load_ms: t.elapsed().as_secs_f64() * 1e3, copc, notes })
}

fn apply_filters(mut cloud: PointCloud, opts: &CloudOptions) -> Result<PointCloud, CliError> {
    if let Some(c) = &opts.crop {
        let v = parse_numbers("crop", c, 6)?;
        let lo = cloud.to_local(&bto_core::Point::new(v[0], v[1], v[2]));
        let hi = cloud.to_local(&bto_core::Point::new(v[3], v[4], v[5]));
        if !(lo.x < hi.x && lo.y < hi.y && lo.z < hi.z) {
            return Err(CliError::bad("--crop: the minimum corner must be below the maximum corner"));
        }
        cloud = filters::crop(&cloud, &Aabb::new(lo, hi));
    }
    if !opts.drop_class.is_empty() {
        cloud = filters::drop_classes(&cloud, &opts.drop_class);
    }
    if let Some(v) = opts.voxel {
        cloud = filters::voxel_downsample(&cloud, v).map_err(CliError::bad)?;
    }
    if let Some(o) = &opts.outliers {
        let v = parse_numbers("outliers", o, 2)?;
        if cloud.is_empty() {
            return Ok(cloud);
        }
        let index = bto_core::world::KdIndex::build(&cloud.points).map_err(CliError::bad)?;
        cloud = filters::remove_outliers(&cloud, &index, v[0] as usize, v[1]).map_err(CliError::bad)?;
    }
    Ok(cloud)
}

pub fn scene_options(cloud: &PointCloud, opts: &CloudOptions, step: Option<f64>) -> SceneOptions {
    SceneOptions {
        max_z: opts.max_altitude.map(|z| cloud.z_to_local(z)),
        safe: opts.safe,
        step,
        vehicle_radius: opts.vehicle_radius,
        headroom: opts.headroom,
        obstacles: opts.obstacles,
        resolution: opts.solid_resolution,
        height_threshold: opts.height_threshold,
        k: 3,
    }
}

pub fn scene(cloud: &PointCloud, opts: &CloudOptions, step: Option<f64>) -> Result<Scene, CliError> {
    build_scene(cloud, &scene_options(cloud, opts, step)).map_err(CliError::bad)
}
