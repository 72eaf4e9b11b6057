//! Several files, one scene: tiles of a national grid given one by one, as
//! a folder, or as a glob pattern, merged into one cloud in one local frame.
//!
//! Tiles may use different scales and offsets (each file's own transforms
//! are applied when it is read). Tiles that *say* they are in different
//! coordinate systems (LAS WKT or GeoTIFF keys) are an error naming both
//! files; a tile without one (PLY, unlabelled LAS) is taken to be in the
//! others' system.

use std::io::{Read, Seek};
use std::path::{Path, PathBuf};

use super::copc::{CopcStats, Region, is_copc_vlrs, read_copc_in};
use super::las_io::RawVlr;
use super::units::UnitsOverride;
use super::{Attributes, CloudError, MAX_LOCAL, PointCloud, ProgressFn, Projection};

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
        let stated = vlrs.as_deref().map(super::las_io::projection_of).and_then(|p| p.units());
        metres.push(stated.unwrap_or(super::Units::METRES).overridden(units).horizontal.metres());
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
            Region { min: r.min.map(|v| v * s), max: r.max.map(|v| v * s) }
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
pub fn crop_to_region(mut cloud: PointCloud, region: &Region) -> Option<PointCloud> {
    let f = cloud.frame();
    let keep: Vec<bool> = cloud
        .points
        .iter()
        .map(|p| {
            let q = f.to_file(p.map(f64::from));
            region.contains(q[0], q[1])
        })
        .collect();
    let mut k = keep.iter();
    cloud.points.retain(|_| *k.next().expect("one flag per point"));
    cloud.attributes.retain_indices(&keep);
    (!cloud.points.is_empty()).then_some(cloud)
}

/// A coordinate system as a file names it: `EPSG:n` (GeoTIFF keys or a
/// WKT's outermost code), else the WKT text or the user-defined keys.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Crs(pub String);

impl std::fmt::Display for Crs {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

/// Refuse tiles that name different coordinate systems.
pub fn check_same_crs(names: &[String], crs: &[Option<Crs>]) -> Result<(), CloudError> {
    let mut first: Option<(usize, &Crs)> = None;
    for (k, c) in crs.iter().enumerate() {
        let Some(c) = c else { continue };
        match first {
            None => first = Some((k, c)),
            Some((j, fc)) if fc != c => {
                return Err(CloudError::CrsMismatch {
                    a: names[j].clone(),
                    a_crs: fc.0.clone(),
                    b: names[k].clone(),
                    b_crs: c.0.clone(),
                });
            }
            _ => {}
        }
    }
    Ok(())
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
    Ok(PointCloud { origin, points, attributes, units: first.units, projection })
}

/// The VLRs of a LAS/LAZ file; `None` for formats without (PLY).
pub(crate) fn file_vlrs(path: &Path) -> Result<Option<Vec<RawVlr>>, CloudError> {
    let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
    if ext != "las" && ext != "laz" {
        return Ok(None);
    }
    let name = path.display().to_string();
    let mut f = std::fs::File::open(path).map_err(|source| CloudError::Io { path: name.clone(), source })?;
    super::las_io::read_vlrs(&mut f, &name).map(Some)
}

/// The units the first of `files` is read in (what the merged scene's
/// file coordinates are in), `units` applied; PLY files are metres unless
/// overridden.
pub fn units_of_files(files: &[PathBuf], units: &UnitsOverride) -> Result<super::Units, CloudError> {
    let stated = match files.first() {
        Some(f) => file_vlrs(f)?.map(|v| super::las_io::projection_of(&v)).and_then(|p| p.units()),
        None => None,
    };
    Ok(stated.unwrap_or(super::Units::METRES).overridden(units))
}

/// The coordinate system a file names, if any: `EPSG:n` from GeoTIFF keys,
/// else the WKT text. PLY files name none.
pub fn crs_of_file(path: &Path) -> Result<Option<Crs>, CloudError> {
    Ok(file_vlrs(path)?.and_then(|v| crs_of_vlrs(&v)))
}

/// The coordinate system named by a cloud's records (as [`crs_of_file`]).
pub fn crs_of_projection(p: &Projection) -> Option<Crs> {
    let vlrs: Vec<RawVlr> = p
        .records
        .iter()
        .map(|(id, d)| RawVlr { user: "LASF_Projection".into(), record_id: *id, data: d.clone() })
        .collect();
    crs_of_vlrs(&vlrs)
}

/// See [`crs_of_file`]; `read` is a whole LAS/LAZ file.
pub fn crs_of<R: Read + Seek>(read: &mut R, name: &str) -> Result<Option<Crs>, CloudError> {
    Ok(crs_of_vlrs(&super::las_io::read_vlrs(read, name)?))
}

/// The projection VLR with this record id (34735 GeoTIFF keys, 2112 WKT).
pub(crate) fn projection_vlr(vlrs: &[RawVlr], record_id: u16) -> Option<&RawVlr> {
    vlrs.iter().find(|v| v.user == "LASF_Projection" && v.record_id == record_id)
}

pub(crate) fn crs_of_vlrs(vlrs: &[RawVlr]) -> Option<Crs> {
    if let Some(keys) = projection_vlr(vlrs, 34735) {
        let w: Vec<u16> = keys.data.chunks_exact(2).map(|c| u16::from_le_bytes([c[0], c[1]])).collect();
        // Header (4 values), then (key, location, count, value) per key.
        for e in w.get(4..).unwrap_or(&[]).chunks_exact(4) {
            if (e[0] == 3072 || e[0] == 2048) && e[1] == 0 && e[3] != 0 && e[3] != 32767 {
                return Some(Crs(format!("EPSG:{}", e[3])));
            }
        }
        // A user-defined system: its keys, less the units (tiles of one
        // system in different units merge after conversion).
        let named: Vec<String> = w
            .get(4..)
            .unwrap_or(&[])
            .chunks_exact(4)
            .filter(|e| ![3076, 3077, 4099].contains(&e[0]))
            .map(|e| format!("{}={}", e[0], e[3]))
            .collect();
        return Some(Crs(format!("GeoTIFF keys [{}]", named.join(", "))));
    }
    let wkt = projection_vlr(vlrs, 2112)?;
    let text = String::from_utf8_lossy(&wkt.data).trim_end_matches('\0').trim().to_string();
    (!text.is_empty()).then(|| Crs(wkt_epsg(&text).map_or(text, |c| format!("EPSG:{c}"))))
}

/// The outermost EPSG code of a WKT 1 (`AUTHORITY["EPSG","28992"]`, the
/// last one) or WKT 2 (`ID["EPSG",28992]`) text.
fn wkt_epsg(wkt: &str) -> Option<u32> {
    let after = [r#"AUTHORITY["EPSG",""#, r#"ID["EPSG","#]
        .iter()
        .filter_map(|tag| wkt.rfind(tag).map(|i| (i, &wkt[i + tag.len()..])))
        .max_by_key(|(i, _)| *i)?
        .1;
    let digits: String = after.trim_start_matches('"').chars().take_while(char::is_ascii_digit).collect();
    digits.parse().ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn epsg_codes_from_wkt_1_and_2() {
        let wkt1 =
            r#"PROJCS["Amersfoort / RD New",GEOGCS["Amersfoort",AUTHORITY["EPSG","4289"]],AUTHORITY["EPSG","28992"]]"#;
        assert_eq!(wkt_epsg(wkt1), Some(28992));
        let wkt2 = r#"PROJCRS["ETRS89 / UTM zone 32N",BASEGEOGCRS["ETRS89",ID["EPSG",4258]],ID["EPSG",25832]]"#;
        assert_eq!(wkt_epsg(wkt2), Some(25832));
        assert_eq!(wkt_epsg("LOCAL_CS[\"site grid\"]"), None);
    }

    #[test]
    fn user_defined_keys_differing_only_in_units_are_one_system() {
        use crate::cloud::units::{LinearUnit, UnitSource, Units};
        let vlr = |u: LinearUnit, epsg: Option<u16>| {
            let keys = crate::cloud::units::geotiff_keys_for(
                &Units { horizontal: u, vertical: u, source: UnitSource::GeotiffKey },
                epsg,
            )
            .0;
            vec![RawVlr { user: "LASF_Projection".into(), record_id: 34735, data: keys }]
        };
        let (m, ft) = (crs_of_vlrs(&vlr(LinearUnit::Metre, None)), crs_of_vlrs(&vlr(LinearUnit::Foot, None)));
        assert_eq!(m, ft);
        assert_eq!(crs_of_vlrs(&vlr(LinearUnit::Foot, Some(2229))), Some(Crs("EPSG:2229".into())));
    }

    #[test]
    fn different_systems_are_an_error_naming_both_files() {
        let names = vec!["a.laz".to_string(), "b.ply".to_string(), "c.laz".to_string()];
        let same = [Some(Crs("EPSG:28992".into())), None, Some(Crs("EPSG:28992".into()))];
        assert!(check_same_crs(&names, &same).is_ok());
        let diff = [Some(Crs("EPSG:28992".into())), None, Some(Crs("EPSG:25832".into()))];
        let e = check_same_crs(&names, &diff).unwrap_err().to_string();
        assert!(e.contains("a.laz") && e.contains("c.laz") && e.contains("EPSG:25832"), "{e}");
    }
}
