//! Several files, one scene: tiles of a national grid given one by one, as
//! a folder, or as a glob pattern, merged into one cloud in one local frame.
//!
//! Tiles may use different scales and offsets (each file's own transforms
//! are applied when it is read). Tiles that *say* they are in different
//! coordinate systems (LAS WKT or GeoTIFF keys) are an error naming both
//! files; a tile without one (PLY, unlabelled LAS) is taken to be in the
//! others' system.

use std::path::{Path, PathBuf};

use super::copc::{CopcStats, Region, is_copc_vlrs, read_copc_in};
use super::crs::{Crs, check_same_crs, crs_of_vlrs, file_vlrs};
use super::las_io::RawVlr;
use super::point_cloud::{Attributes, CloudError, MAX_LOCAL, PointCloud, ProgressFn};
use super::projection::Projection;
use super::units::UnitsOverride;

/// Is `path` a glob pattern rather than a file (it does not exist and has
/// `*`, `?` or `[`)?
pub fn is_pattern(path: &Path) -> bool {
    !path.exists() && path.to_string_lossy().contains(['*', '?', '['])
}

/// The cloud files an input names: the file itself, every LAS/LAZ/PLY file
/// of a folder (sorted), or the files matching a glob pattern (sorted).
/// Naming no file at all is an error.
pub fn expand_cloud_paths(inputs: &[PathBuf]) -> Result<Vec<PathBuf>, CloudError> {
    let is_cloud = |p: &Path| {
        p.extension()
            .and_then(|e| e.to_str())
            .is_some_and(|e| ["las", "laz", "ply"].contains(&e.to_ascii_lowercase().as_str()))
    };
    let mut out = Vec::new();
    for input in inputs {
        let text = input.to_string_lossy();
        if input.is_dir() {
            let rd = std::fs::read_dir(input).map_err(|source| CloudError::Io { path: text.to_string(), source })?;
            let mut files: Vec<PathBuf> = rd.filter_map(|e| e.ok().map(|e| e.path())).filter(|p| is_cloud(p)).collect();
            if files.is_empty() {
                return Err(CloudError::Format {
                    path: text.to_string(),
                    ext: "(a folder without .las, .laz or .ply files)".into(),
                });
            }
            files.sort();
            out.extend(files);
        } else if is_pattern(input) {
            let paths = glob::glob(&text).map_err(|e| CloudError::BadFilter(format!("bad pattern {text}: {e}")))?;
            let mut files: Vec<PathBuf> = paths.filter_map(Result::ok).filter(|p| is_cloud(p)).collect();
            if files.is_empty() {
                return Err(CloudError::Io {
                    path: text.to_string(),
                    source: std::io::Error::new(std::io::ErrorKind::NotFound, "the pattern matches no cloud file"),
                });
            }
            files.sort();
            out.extend(files);
        } else {
            out.push(input.clone());
        }
    }
    out.dedup();
    Ok(out)
}

/// Load every file and merge them; one file loads as itself. `progress`
/// runs over all files together.
pub fn load_tiles(paths: &[PathBuf], progress: Option<ProgressFn<'_>>) -> Result<PointCloud, CloudError> {
    Ok(load_tiles_in(paths, None, &UnitsOverride::default(), progress)?.cloud)
}

/// Tiles loaded as one cloud, and what loading them did.
#[derive(Debug)]
pub struct LoadedTiles {
    pub cloud: PointCloud,
    /// The COPC read statistics summed over the COPC files, if any was one.
    pub copc: Option<CopcStats>,
    /// One line per tile whose units differ from the first tile's (its
    /// points were converted).
    pub notes: Vec<String>,
}

/// [`load_tiles`] keeping only the points inside `region` (file
/// coordinates, file units), every file read in `units` where the user
/// gave them. COPC files decode only the octree nodes that meet the
/// region; other files are read whole and cut.
pub fn load_tiles_in(
    paths: &[PathBuf],
    region: Option<&Region>,
    units: &UnitsOverride,
    progress: Option<ProgressFn<'_>>,
) -> Result<LoadedTiles, CloudError> {
    let files = expand_cloud_paths(paths)?;
    // One look at each file's VLRs: its coordinate system, and whether it is COPC.
    let mut crs: Vec<Option<Crs>> = Vec::with_capacity(files.len());
    let mut copc: Vec<bool> = Vec::with_capacity(files.len());
    // Metres per horizontal unit of each file (the region is in the first's).
    let mut metres: Vec<f64> = Vec::with_capacity(files.len());
    for f in &files {
        let vlrs = file_vlrs(f)?;
        crs.push(vlrs.as_deref().and_then(crs_of_vlrs));
        copc.push(vlrs.as_deref().is_some_and(is_copc_vlrs));
        metres.push(read_units(vlrs.as_deref(), units).horizontal.metres());
    }
    check_same_crs(&files.iter().map(|f| f.display().to_string()).collect::<Vec<_>>(), &crs)?;
    let n = files.len() as f64;
    let mut parts = Vec::with_capacity(files.len());
    let mut stats: Option<CopcStats> = None;
    for (k, f) in files.iter().enumerate() {
        let cb = |x: f64| {
            if let Some(p) = progress {
                p((k as f64 + x) / n);
            }
        };
        // The region in this file's units (the same grid in another unit).
        let scaled = region.map(|r| {
            let s = metres[0] / metres[k];
            r.scaled(s)
        });
        let part = match scaled.as_ref() {
            Some(r) if copc[k] => match read_copc_in(f, Some(r), units, Some(&cb)) {
                Ok((c, s)) => {
                    *stats.get_or_insert_with(CopcStats::default) += s;
                    Some(c)
                }
                Err(CloudError::EmptyRegion { .. }) => None,
                Err(e) => return Err(e),
            },
            Some(r) => crop_to_region(PointCloud::load_in_units(f, units, Some(&cb))?, r),
            None => Some(PointCloud::load_in_units(f, units, Some(&cb))?),
        };
        parts.extend(part);
    }
    if parts.is_empty() {
        let names = files.iter().map(|f| f.display().to_string()).collect::<Vec<_>>().join(" + ");
        let region = region.map_or_else(String::new, |r| r.to_string());
        return Err(CloudError::EmptyRegion { path: names, region });
    }
    if parts.len() == 1 {
        return Ok(LoadedTiles { cloud: parts.pop().expect("one part"), copc: stats, notes: Vec::new() });
    }
    let first = parts[0].units;
    let notes = files
        .iter()
        .zip(&parts)
        .filter(|(_, p)| p.units.scale() != first.scale())
        .map(|(f, p)| {
            format!(
                "{}: in {} ({}), converted to metres beside tiles in {}",
                f.display(),
                p.units.name(),
                p.units.source.describe(),
                first.name()
            )
        })
        .collect();
    Ok(LoadedTiles { cloud: merge(&parts.iter().collect::<Vec<_>>())?, copc: stats, notes })
}

/// The points of `cloud` inside `region` (file coordinates); `None` if there are none.
pub fn crop_to_region(cloud: PointCloud, region: &Region) -> Option<PointCloud> {
    let mut cloud = keep_by_region(cloud, region, true);
    cloud.region = Some(*region);
    (!cloud.points.is_empty()).then_some(cloud)
}

/// The points of `cloud` inside `region` (file coordinates), or with
/// `inside = false` those outside it.
pub fn keep_by_region(mut cloud: PointCloud, region: &Region, inside: bool) -> PointCloud {
    let f = cloud.frame();
    let keep: Vec<bool> = cloud
        .points
        .iter()
        .map(|p| {
            let q = f.to_file(p.map(f64::from));
            region.contains(q[0], q[1]) == inside
        })
        .collect();
    let mut k = keep.iter();
    cloud.points.retain(|_| *k.next().expect("one flag per point"));
    cloud.attributes.retain_indices(&keep);
    cloud
}

/// Merge clouds given in their own local frames into one (a single copy
/// of the points): the common origin is the smallest origin (in metres);
/// attributes that some tile lacks are dropped for all. The merged cloud's
/// file coordinates are the first tile's, in its units and coordinate
/// system; a tile in other units is converted (the same grid in another
/// unit, as State Plane zones are published in metres and in feet).
pub fn merge(parts: &[&PointCloud]) -> Result<PointCloud, CloudError> {
    let Some(first) = parts.first() else {
        return Err(CloudError::Empty { path: "(no files)".into() });
    };
    // Origins in metres along each axis.
    let metric = |p: &PointCloud| [0, 1, 2].map(|k| p.origin[k] * p.units.scale()[k]);
    let mut origin_m = metric(first);
    for p in parts {
        for (o, po) in origin_m.iter_mut().zip(metric(p)) {
            *o = o.min(po);
        }
    }
    let scale = first.units.scale();
    let origin = [0, 1, 2].map(|k| origin_m[k] / scale[k]);
    let projection: Projection =
        parts.iter().find(|p| !p.projection.is_empty()).map(|p| p.projection.clone()).unwrap_or_default();
    let total: usize = parts.iter().map(|p| p.len()).sum();
    let all = |f: &dyn Fn(&Attributes) -> bool| parts.iter().all(|p| f(&p.attributes));
    let keep_class = all(&|a| a.classification.is_some());
    let keep_int = all(&|a| a.intensity.is_some());
    let keep_rgb = all(&|a| a.rgb.is_some());
    let keep_ret = all(&|a| a.return_number.is_some());
    let mut points = Vec::with_capacity(total);
    let mut attributes = Attributes {
        classification: keep_class.then(|| Vec::with_capacity(total)),
        intensity: keep_int.then(|| Vec::with_capacity(total)),
        rgb: keep_rgb.then(|| Vec::with_capacity(total)),
        return_number: keep_ret.then(|| Vec::with_capacity(total)),
    };
    for p in parts {
        let shift = [0, 1, 2].map(|k| metric(p)[k] - origin_m[k]);
        if shift.iter().any(|s| s.abs() > MAX_LOCAL) {
            return Err(CloudError::Extent {
                path: "(tiles more than 1000 km apart)".into(),
                index: points.len() as u64,
            });
        }
        points.extend(p.points.iter().map(|q| [0, 1, 2].map(|k| (f64::from(q[k]) + shift[k]) as f32)));
        let a = &p.attributes;
        if let (Some(v), Some(x)) = (attributes.classification.as_mut(), &a.classification) {
            v.extend_from_slice(x);
        }
        if let (Some(v), Some(x)) = (attributes.intensity.as_mut(), &a.intensity) {
            v.extend_from_slice(x);
        }
        if let (Some(v), Some(x)) = (attributes.rgb.as_mut(), &a.rgb) {
            v.extend_from_slice(x);
        }
        if let (Some(v), Some(x)) = (attributes.return_number.as_mut(), &a.return_number) {
            v.extend_from_slice(x);
        }
    }
    // Tiles read by region were all read by the same one (in the first's units).
    let region = first.region;
    Ok(PointCloud { origin, points, attributes, units: first.units, projection, region })
}

/// The units the first of `files` is read in (what the merged scene's
/// file coordinates are in), `units` applied; PLY files are metres unless
/// overridden.
pub fn units_of_files(files: &[PathBuf], units: &UnitsOverride) -> Result<super::units::Units, CloudError> {
    let vlrs = match files.first() {
        Some(f) => file_vlrs(f)?,
        None => None,
    };
    Ok(read_units(vlrs.as_deref(), units))
}

/// The units a file with these VLRs (none: PLY) is read in.
fn read_units(vlrs: Option<&[RawVlr]>, units: &UnitsOverride) -> super::units::Units {
    vlrs.map_or_else(|| super::units::Units::METRES.overridden(units), |v| super::las_io::file_units(v, units).units)
}
