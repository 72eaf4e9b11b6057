//! Coordinate systems as LAS files name them: the projection VLRs (GeoTIFF
//! keys, WKT), an `EPSG:n` name for each file, and the check that tiles of
//! one scene share one.

use std::io::{Read, Seek};
use std::path::Path;

use super::las_io::RawVlr;
use super::point_cloud::CloudError;
use super::projection::Projection;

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

/// The coordinate system a file names, if any: `EPSG:n` from GeoTIFF keys,
/// else the WKT text. PLY files name none.
pub fn crs_of_file(path: &Path) -> Result<Option<Crs>, CloudError> {
    Ok(file_vlrs(path)?.and_then(|v| crs_of_vlrs(&v)))
}

/// The coordinate system named by a cloud's records (as [`crs_of_file`]):
/// `EPSG:n` from GeoTIFF keys, else the WKT text.
pub fn crs_of_projection(p: &Projection) -> Option<Crs> {
    if p.record(Projection::GEOTIFF_KEYS).is_some() {
        let entries = p.geotiff_entries();
        for e in &entries {
            if (e[0] == 3072 || e[0] == 2048) && e[1] == 0 && e[3] != 0 && e[3] != 32767 {
                return Some(Crs(format!("EPSG:{}", e[3])));
            }
        }
        // A user-defined system: its keys, less the units (tiles of one
        // system in different units merge after conversion).
        let named: Vec<String> = entries
            .iter()
            .filter(|e| ![3076, 3077, 4099].contains(&e[0]))
            .map(|e| format!("{}={}", e[0], e[3]))
            .collect();
        return Some(Crs(format!("GeoTIFF keys [{}]", named.join(", "))));
    }
    let text = p.wkt_text()?;
    Some(Crs(wkt_epsg(&text).map_or(text, |c| format!("EPSG:{c}"))))
}

/// See [`crs_of_file`]; `read` is a whole LAS/LAZ file.
pub fn crs_of<R: Read + Seek>(read: &mut R, name: &str) -> Result<Option<Crs>, CloudError> {
    Ok(crs_of_vlrs(&super::las_io::read_vlrs(read, name)?))
}

/// The coordinate system a file's VLRs name.
pub(crate) fn crs_of_vlrs(vlrs: &[RawVlr]) -> Option<Crs> {
    crs_of_projection(&super::las_io::projection_of(vlrs))
}

/// The outermost EPSG code of a WKT 1 or WKT 2 text (its last one).
fn wkt_epsg(wkt: &str) -> Option<u32> {
    super::projection::wkt_epsg_codes(wkt).last().copied()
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
