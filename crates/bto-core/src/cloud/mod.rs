//! Point clouds: readers, writers, local frame, filters and density analysis.
//!
//! Coordinates: files store large absolute coordinates (Delft RD New:
//! x ≈ 85 000, y ≈ 447 000 m). A [`PointCloud`] keeps the file's origin in
//! f64 and the points in a local f32 frame (`local = file − origin`), which
//! keeps millimetre precision over tens of kilometres. Z is up (ENU).

pub mod analysis;
pub mod city;
pub mod copc;
pub mod filters;
mod las_io;
mod ply_io;
pub mod tiles;

pub use analysis::{DensityReport, analyze_density};
pub use las_io::{read_las, write_las_points};
pub use ply_io::{read_ply, write_ply_cloud, write_ply_polyline};
pub use tiles::{expand_cloud_paths, load_tiles, load_tiles_in};

use std::path::Path;

use crate::geom::{Aabb, Point};

/// Per-point attributes a user may colour by; present only when the file has them.
#[derive(Debug, Clone, Default)]
pub struct Attributes {
    /// ASPRS classification (2 ground, 6 building, 9 water, 17 bridge, …).
    pub classification: Option<Vec<u8>>,
    pub intensity: Option<Vec<u16>>,
    /// 16-bit RGB (LAS convention; 8-bit PLY colours are scaled by 257).
    pub rgb: Option<Vec<[u16; 3]>>,
    pub return_number: Option<Vec<u8>>,
}

impl Attributes {
    /// Names of the attributes present.
    pub fn names(&self) -> Vec<&'static str> {
        let mut v = Vec::new();
        if self.classification.is_some() {
            v.push("classification");
        }
        if self.intensity.is_some() {
            v.push("intensity");
        }
        if self.rgb.is_some() {
            v.push("rgb");
        }
        if self.return_number.is_some() {
            v.push("return_number");
        }
        v
    }

    /// Keep only the points whose index passes `keep`.
    pub fn retain_indices(&mut self, keep: &[bool]) {
        fn f<T: Copy>(v: &mut Option<Vec<T>>, keep: &[bool]) {
            if let Some(v) = v {
                let mut i = 0;
                v.retain(|_| {
                    i += 1;
                    keep[i - 1]
                });
            }
        }
        f(&mut self.classification, keep);
        f(&mut self.intensity, keep);
        f(&mut self.rgb, keep);
        f(&mut self.return_number, keep);
    }
}

/// A point cloud in a local frame.
#[derive(Debug, Clone)]
pub struct PointCloud {
    /// File coordinates of the local origin.
    pub origin: [f64; 3],
    /// Local coordinates (file − origin), metres.
    pub points: Vec<[f32; 3]>,
    pub attributes: Attributes,
}

#[derive(Debug, thiserror::Error)]
pub enum CloudError {
    #[error("cannot read {path}: {source}")]
    Io {
        path: String,
        #[source]
        source: std::io::Error,
    },
    #[error("{path}: not a valid LAS/LAZ file: {reason}")]
    Las { path: String, reason: String },
    #[error("{path}: not a valid PLY file: {reason}")]
    Ply { path: String, reason: String },
    #[error("{path}: the header claims {claimed} points but the file holds only {found}")]
    Truncated { path: String, claimed: u64, found: u64 },
    #[error("{path}: the cloud is empty (0 points)")]
    Empty { path: String },
    #[error("{path}: no point lies in the region {region} (x0,y0,x1,y1 in the file's coordinates)")]
    EmptyRegion { path: String, region: String },
    #[error("{path}: point {index} has a non-finite coordinate ({x}, {y}, {z})")]
    NonFinite { path: String, index: u64, x: f64, y: f64, z: f64 },
    #[error(
        "{path}: point {index} lies more than 1000 km from the first points (corrupt coordinates or scale?); crop the cloud"
    )]
    Extent { path: String, index: u64 },
    #[error("{path}: unsupported cloud format '.{ext}' (expected .las, .laz or .ply)")]
    Format { path: String, ext: String },
    #[error("cannot write {path}: {reason}")]
    Write { path: String, reason: String },
    #[error("invalid filter: {0}")]
    BadFilter(String),
    #[error("{a} is in {a_crs} but {b} is in {b_crs}: tiles of one scene must share a coordinate system")]
    CrsMismatch { a: String, a_crs: String, b: String, b_crs: String },
}

/// Largest distance from the local origin a point may have (metres): f32
/// keeps ~6 cm there. Larger clouds are corrupt or need cropping.
pub const MAX_LOCAL: f64 = 1.0e6;

/// Progress callback: fraction done in `[0, 1]`.
pub type ProgressFn<'a> = &'a dyn Fn(f64);

impl PointCloud {
    /// Build from file coordinates; the origin is the floor of the minimum
    /// corner (whole metres, so local coordinates stay readable).
    pub fn from_file_coords(
        path: &str,
        xyz: impl Iterator<Item = [f64; 3]>,
        len_hint: usize,
        attributes: Attributes,
    ) -> Result<Self, CloudError> {
        let mut raw: Vec<[f64; 3]> = Vec::with_capacity(len_hint);
        for (i, p) in xyz.enumerate() {
            if !p.iter().all(|v| v.is_finite()) {
                return Err(CloudError::NonFinite { path: path.into(), index: i as u64, x: p[0], y: p[1], z: p[2] });
            }
            raw.push(p);
        }
        Self::from_f64(path, raw, attributes)
    }

    fn from_f64(path: &str, raw: Vec<[f64; 3]>, attributes: Attributes) -> Result<Self, CloudError> {
        if raw.is_empty() {
            return Err(CloudError::Empty { path: path.into() });
        }
        let mut min = [f64::INFINITY; 3];
        for p in &raw {
            for k in 0..3 {
                min[k] = min[k].min(p[k]);
            }
        }
        let origin = min.map(f64::floor);
        if let Some(i) = raw.iter().position(|p| (0..3).any(|k| (p[k] - origin[k]).abs() > MAX_LOCAL)) {
            return Err(CloudError::Extent { path: path.into(), index: i as u64 });
        }
        let points = raw
            .iter()
            .map(|p| [(p[0] - origin[0]) as f32, (p[1] - origin[1]) as f32, (p[2] - origin[2]) as f32])
            .collect();
        Ok(Self { origin, points, attributes })
    }

    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// Drop the attributes planning does not use (keeps classification).
    pub fn keep_planning_attributes_only(&mut self) {
        self.attributes.intensity = None;
        self.attributes.rgb = None;
        self.attributes.return_number = None;
    }

    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// Local bounding box.
    pub fn local_bounds(&self) -> Aabb {
        let mut min = [f64::INFINITY; 3];
        let mut max = [f64::NEG_INFINITY; 3];
        for p in &self.points {
            for k in 0..3 {
                min[k] = min[k].min(p[k] as f64);
                max[k] = max[k].max(p[k] as f64);
            }
        }
        Aabb { min, max }
    }

    /// Bounding box in file coordinates.
    pub fn file_bounds(&self) -> Aabb {
        let b = self.local_bounds();
        Aabb {
            min: [b.min[0] + self.origin[0], b.min[1] + self.origin[1], b.min[2] + self.origin[2]],
            max: [b.max[0] + self.origin[0], b.max[1] + self.origin[1], b.max[2] + self.origin[2]],
        }
    }

    /// File coordinates → local planning frame.
    pub fn to_local(&self, p: &Point) -> Point {
        Point::new(p.x - self.origin[0], p.y - self.origin[1], p.z - self.origin[2])
    }

    /// Local planning frame → file coordinates.
    pub fn to_file(&self, p: &Point) -> Point {
        Point::new(p.x + self.origin[0], p.y + self.origin[1], p.z + self.origin[2])
    }

    /// Load a LAS, LAZ or PLY file (by extension).
    pub fn load(path: &Path, progress: Option<ProgressFn<'_>>) -> Result<Self, CloudError> {
        let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
        match ext.as_str() {
            "las" | "laz" => read_las(path, progress),
            "ply" => read_ply(path),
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
            "las" | "laz" => las_io::read_las_from(std::io::Cursor::new(bytes), name, progress),
            "ply" => ply_io::read_ply_from(&mut std::io::BufReader::new(std::io::Cursor::new(bytes)), name),
            _ => Err(CloudError::Format { path: name.to_string(), ext }),
        }
    }
}
