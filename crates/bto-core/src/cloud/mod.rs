//! Point clouds: readers, writers, local frame, filters and density analysis.
//!
//! Coordinates: files store large absolute coordinates (Delft RD New:
//! x ≈ 85 000, y ≈ 447 000 m). A [`PointCloud`] keeps the file's origin in
//! f64 and the points in a local f32 frame (`local = file − origin`), which
//! keeps millimetre precision over tens of kilometres. Z is up (ENU).
//!
//! Units: the local frame is always metres. A file in feet is scaled as it
//! is read (`local = (file − origin) × metres per unit`, see [`units`]);
//! [`PointCloud::to_local`] and [`PointCloud::to_file`] convert both ways,
//! and writers put points back in the file's own units with its
//! coordinate-system records.

pub mod analysis;
pub mod city;
pub mod copc;
pub mod crs;
pub mod filters;
mod las_io;
mod ply_io;
mod point_cloud;
mod projection;
pub mod region;
pub mod tiles;
pub mod units;
pub mod wkt;
pub mod yard;

pub use analysis::{DensityReport, analyze_density};
pub use las_io::{read_las, write_las_points};
pub use ply_io::{read_ply, write_ply_cloud, write_ply_polyline};
pub use point_cloud::{Attributes, CloudError, MAX_LOCAL, PointCloud, ProgressFn};
pub use projection::Projection;
pub(crate) use projection::wkt_epsg_codes;
pub use tiles::{expand_cloud_paths, load_tiles, load_tiles_in};
pub use units::{FileCoords, Frame, LinearUnit, UnitSource, Units, UnitsOverride};

use std::path::Path;

impl PointCloud {
    /// Load a LAS, LAZ or PLY file (by extension), in the units the file states.
    pub fn load(path: &Path, progress: Option<ProgressFn<'_>>) -> Result<Self, CloudError> {
        Self::load_in_units(path, &UnitsOverride::default(), progress)
    }

    /// [`PointCloud::load`] with the user's word on the units.
    pub fn load_in_units(
        path: &Path,
        units: &UnitsOverride,
        progress: Option<ProgressFn<'_>>,
    ) -> Result<Self, CloudError> {
        let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
        match ext.as_str() {
            "las" | "laz" => las_io::read_las_in(path, units, progress),
            "ply" => ply_io::read_ply_in(path, units),
            _ => Err(CloudError::Format { path: path.display().to_string(), ext }),
        }
    }

    /// Decode from bytes; `name` decides the format and names errors.
    pub fn from_bytes(bytes: Vec<u8>, name: &str) -> Result<Self, CloudError> {
        Self::from_bytes_with_progress(bytes, name, None)
    }

    /// [`PointCloud::from_bytes`], reporting the fraction decoded (LAS/LAZ).
    pub fn from_bytes_with_progress(
        bytes: Vec<u8>,
        name: &str,
        progress: Option<ProgressFn<'_>>,
    ) -> Result<Self, CloudError> {
        let ext = Path::new(name).extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
        match ext.as_str() {
            "las" | "laz" => {
                las_io::read_las_from(std::io::Cursor::new(bytes), name, &UnitsOverride::default(), progress)
            }
            "ply" => ply_io::read_ply_from(
                &mut std::io::BufReader::new(std::io::Cursor::new(bytes)),
                name,
                &UnitsOverride::default(),
            ),
            _ => Err(CloudError::Format { path: name.to_string(), ext }),
        }
    }
}
