//! The point cloud in its local frame, its attributes and its errors.

use crate::geom::{Aabb, Point};

use super::projection::Projection;
use super::units::{FileCoords, Frame, Units, UnitsOverride};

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
    /// Local coordinates ((file − origin) × metres per unit): metres.
    pub points: Vec<[f32; 3]>,
    pub attributes: Attributes,
    /// The file's linear units (what `to_file` returns positions in).
    pub units: Units,
    /// The file's coordinate-system records (kept when writing).
    pub projection: Projection,
    /// The part of its source this cloud holds (file coordinates), when
    /// it was read by region (a COPC corridor): the world built from it
    /// keeps plans inside, for nothing beyond was loaded. `None`: all of it.
    pub region: Option<super::region::Region>,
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
    #[error("{path}: the file ends before its header, tables or points do (a truncated copy or download?)")]
    EndsEarly { path: String },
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
    /// Build from file coordinates in metres; the origin is the floor of
    /// the minimum corner (whole metres, so local coordinates stay readable).
    pub fn from_file_coords(
        path: &str,
        xyz: impl Iterator<Item = [f64; 3]>,
        len_hint: usize,
        attributes: Attributes,
    ) -> Result<Self, CloudError> {
        Self::from_file_coords_in(path, xyz, len_hint, attributes, Units::METRES)
    }

    /// [`PointCloud::from_file_coords`] for coordinates in `units`.
    pub fn from_file_coords_in(
        path: &str,
        xyz: impl Iterator<Item = [f64; 3]>,
        len_hint: usize,
        attributes: Attributes,
        units: Units,
    ) -> Result<Self, CloudError> {
        let mut raw: Vec<[f64; 3]> = Vec::with_capacity(len_hint);
        for (i, p) in xyz.enumerate() {
            if !p.iter().all(|v| v.is_finite()) {
                return Err(CloudError::NonFinite { path: path.into(), index: i as u64, x: p[0], y: p[1], z: p[2] });
            }
            raw.push(p);
        }
        Self::from_f64(path, raw, attributes, units)
    }

    fn from_f64(path: &str, raw: Vec<[f64; 3]>, attributes: Attributes, units: Units) -> Result<Self, CloudError> {
        if raw.is_empty() {
            return Err(CloudError::Empty { path: path.into() });
        }
        let mut min = [f64::INFINITY; 3];
        for p in &raw {
            for k in 0..3 {
                min[k] = min[k].min(p[k]);
            }
        }
        let frame = Frame { origin: Frame::origin_for(min, units.scale()), scale: units.scale() };
        let local = |p: &[f64; 3]| frame.to_local(*p);
        if let Some(i) = raw.iter().position(|p| local(p).iter().any(|d| d.abs() > MAX_LOCAL)) {
            return Err(CloudError::Extent { path: path.into(), index: i as u64 });
        }
        let points = raw.iter().map(|p| local(p).map(|d| d as f32)).collect();
        Ok(Self { origin: frame.origin, points, attributes, units, projection: Projection::default(), region: None })
    }

    /// A cloud in the frame of `like` (origin, units, coordinate system)
    /// holding these local points and attributes.
    pub fn like(like: &PointCloud, points: Vec<[f32; 3]>, attributes: Attributes) -> Self {
        Self {
            origin: like.origin,
            points,
            attributes,
            units: like.units,
            projection: like.projection.clone(),
            region: like.region,
        }
    }

    /// The file-to-local conversion.
    pub fn frame(&self) -> Frame {
        Frame::new(self.origin, &self.units)
    }

    /// The same cloud with `o`'s units in place of the file's (the points
    /// rescaled in f64 from their local coordinates; a reader given the
    /// override directly is exact to the file's coordinates).
    pub fn with_units(mut self, o: &UnitsOverride) -> Self {
        let units = self.units.overridden(o);
        if units.scale() == self.units.scale() {
            self.units = units;
            return self;
        }
        let old = self.frame();
        let min = self.file_bounds().min;
        let new = Frame { origin: Frame::origin_for(min, units.scale()), scale: units.scale() };
        for p in &mut self.points {
            let file = old.to_file(p.map(f64::from));
            *p = new.to_local(file).map(|d| d as f32);
        }
        self.origin = new.origin;
        self.units = units;
        self
    }

    /// The same points (metres) expressed in other file units and
    /// coordinate-system records: the origin is converted, the local
    /// points stay (e.g. a generated city written in feet).
    pub fn expressed_in(mut self, units: Units, projection: Projection) -> Self {
        let (old, new) = (self.units.scale(), units.scale());
        self.origin = [0, 1, 2].map(|k| self.origin[k] * old[k] / new[k]);
        self.region = self.region.map(|r| r.scaled(old[0] / new[0]));
        self.units = units;
        self.projection = projection;
        self
    }

    /// The local z (metres) of a file z (file units).
    pub fn z_to_local(&self, z: f64) -> f64 {
        (z - self.origin[2]) * self.units.vertical.metres()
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

    /// Bounding box in file coordinates (file units).
    pub fn file_bounds(&self) -> Aabb {
        let b = self.local_bounds();
        let f = self.frame();
        Aabb { min: f.to_file(b.min), max: f.to_file(b.max) }
    }

    /// File coordinates (file units) → local planning frame (metres).
    pub fn to_local(&self, p: &Point) -> Point {
        Point::from(self.frame().to_local([p.x, p.y, p.z]))
    }

    /// Local planning frame (metres) → file coordinates (file units).
    pub fn to_file(&self, p: &Point) -> Point {
        Point::from(self.frame().to_file([p.x, p.y, p.z]))
    }
}

impl From<&PointCloud> for FileCoords {
    fn from(c: &PointCloud) -> Self {
        Self { origin: c.origin, units: c.units, projection: c.projection.clone() }
    }
}
