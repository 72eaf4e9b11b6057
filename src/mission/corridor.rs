//! Which part of a COPC cloud a mission reads: the scenario's own
//! `region`, else a corridor (a capsule) around the start–goal line, wide
//! enough to plan around what lies on the line and widened once when no
//! path is found inside it. Plain functions: `plan`, the headless runner
//! and the app choose the same corridor.

use std::path::PathBuf;

use bto_core::Point;
use bto_core::cloud::UnitsOverride;
use bto_core::cloud::copc::Region;

/// The corridor's radius: this share of the start–goal distance…
pub const SHARE: f64 = 0.03;
/// …but at least this (m).
pub const FLOOR_M: f64 = 80.0;
/// A corridor without a path is widened by this factor, once.
pub const WIDEN: f64 = 3.0;

/// The default corridor radius (m) for a mission `distance_m` long.
pub fn default_radius(distance_m: f64) -> f64 {
    (SHARE * distance_m).max(FLOOR_M)
}

/// Why no corridor could be chosen.
#[derive(Debug, thiserror::Error)]
pub enum CorridorError {
    #[error("{0}")]
    Cloud(#[from] bto_core::cloud::CloudError),
    #[error("{0}")]
    Region(#[from] bto_core::cloud::region::RegionError),
    #[error("the corridor width must be a positive number of metres, got {0}")]
    Width(f64),
    #[error("corridor_width and region both given: a scenario reads one or the other")]
    Both,
    #[error("region [{x0}, {y0}, {x1}, {y1}]: expected finite x0 < x1 and y0 < y1")]
    Rectangle { x0: f64, y0: f64, x1: f64, y1: f64 },
}

/// What choosing a corridor needs to know of the files (read once, not
/// at every move of a start or goal): the footprint of the COPC files
/// among them (x0, y0, x1, y1 in the first file's units) and the metres
/// in one of the first file's horizontal units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CopcFiles {
    pub footprint: [f64; 4],
    pub metres: f64,
}

/// The facts [`regions_for`] needs, from the files' headers; `None` when
/// no file is COPC.
pub fn copc_files(files: &[PathBuf], units: &UnitsOverride) -> Result<Option<CopcFiles>, CorridorError> {
    let mut footprint: Option<[f64; 4]> = None;
    for f in files {
        if bto_core::cloud::copc::is_copc_file(f)? {
            let b = bto_core::cloud::copc::footprint(f)?;
            footprint = Some(match footprint {
                Some(a) => [a[0].min(b[0]), a[1].min(b[1]), a[2].max(b[2]), a[3].max(b[3])],
                None => b,
            });
        }
    }
    let Some(footprint) = footprint else { return Ok(None) };
    let metres = bto_core::cloud::tiles::units_of_files(files, units)?.horizontal.metres();
    Ok(Some(CopcFiles { footprint, metres }))
}

/// What to read, in the order to try: `region` alone if given; else, when
/// some file is COPC and start and goal lie inside the files' footprint,
/// the corridor of `radius_m` (default [`default_radius`]) and then one
/// [`WIDEN`] times wider; else nothing (the whole cloud). `start` and
/// `goal` are file coordinates; the regions are in the first file's
/// units.
pub fn regions_to_read(
    files: &[PathBuf],
    units: &UnitsOverride,
    start: &Point,
    goal: &Point,
    region: Option<[f64; 4]>,
    radius_m: Option<f64>,
) -> Result<Vec<Option<Region>>, CorridorError> {
    let copc = if region.is_some() { None } else { copc_files(files, units)? };
    regions_for(copc.as_ref(), start, goal, region, radius_m)
}

/// [`regions_to_read`] from the files' facts.
pub fn regions_for(
    copc: Option<&CopcFiles>,
    start: &Point,
    goal: &Point,
    region: Option<[f64; 4]>,
    radius_m: Option<f64>,
) -> Result<Vec<Option<Region>>, CorridorError> {
    if region.is_some() && radius_m.is_some() {
        return Err(CorridorError::Both);
    }
    if let Some([x0, y0, x1, y1]) = region {
        return Ok(vec![Some(Region::new([x0, y0], [x1, y1]).map_err(|_| CorridorError::Rectangle {
            x0,
            y0,
            x1,
            y1,
        })?)]);
    }
    if let Some(r) = radius_m
        && !(r.is_finite() && r > 0.0)
    {
        return Err(CorridorError::Width(2.0 * r));
    }
    let inside = |p: &Point, b: [f64; 4]| b[0] <= p.x && p.x <= b[2] && b[1] <= p.y && p.y <= b[3];
    let Some(copc) = copc.filter(|c| inside(start, c.footprint) && inside(goal, c.footprint)) else {
        // Not COPC, or a mission outside the files (judged on the whole cloud).
        return Ok(vec![None]);
    };
    let per_metre = 1.0 / copc.metres;
    let d = ((goal.x - start.x).powi(2) + (goal.y - start.y).powi(2)).sqrt() / per_metre;
    let r = radius_m.unwrap_or_else(|| default_radius(d)) * per_metre;
    let (a, b) = ([start.x, start.y], [goal.x, goal.y]);
    Ok(vec![Some(Region::corridor(a, b, r)?), Some(Region::corridor(a, b, WIDEN * r)?)])
}
