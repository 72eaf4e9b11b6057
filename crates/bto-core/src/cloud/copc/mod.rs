//! COPC (cloud-optimised point cloud, <https://copc.io>): a LAZ 1.4 file
//! whose compressed chunks are the nodes of an octree, with a hierarchy
//! that says where each node's chunk lies, so that a reader decodes only
//! the nodes a region needs.
//!
//! **Reading** uses the `las` crate's own [`las::CopcReader`] (las 0.11
//! reads COPC hierarchies and decodes single nodes). `copc-rs` 0.5 would
//! pull las 0.9 and laz 0.9 in beside our las 0.11 and laz 0.13: two copies
//! of each crate for what las already does. **Writing** is here: neither
//! crate writes COPC, so the octree is built below and each node is written
//! as one variable-size chunk with laz's chunked compressor; the header and
//! VLRs are las's raw types.
//!
//! The octree: a cube around the cloud; every node has a 128³ grid of cells
//! and keeps the first point (in Morton order) of every occupied cell, the
//! rest go to its eight children (the usual COPC level-of-detail layout);
//! a subtree of at most 30 000 points is one leaf, and 14 levels below the
//! root (1 mm cells on a 2 km cube) a node keeps all that is left.

use std::io::BufReader;
use std::path::Path;

use las::CopcReader;
use las::copc::{CopcInfoVlr, Entry};

use super::las_io::{Columns, FileUnits};
use super::point_cloud::{CloudError, PointCloud, ProgressFn};
use super::units::{Frame, UnitsOverride};

mod write;
pub use write::{COLUMN_POINTS, CopcSpec, CopcStream, CopcWriteOptions, CopcWritten, StreamPoint, write_copc};

/// The part of a cloud to read, in file coordinates (x, y; all heights):
/// a rectangle, or a corridor (a capsule: every point within `radius` of
/// the segment from `a` to `b`) inside its bounding rectangle.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Region {
    /// The bounding rectangle (the whole region when there is no corridor).
    pub min: [f64; 2],
    pub max: [f64; 2],
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub corridor: Option<Corridor>,
}

/// Every point within `radius` of the segment `a`–`b` (a 2D capsule).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Corridor {
    pub a: [f64; 2],
    pub b: [f64; 2],
    pub radius: f64,
}

impl Corridor {
    /// Distance from `p` to the segment.
    pub fn distance(&self, p: [f64; 2]) -> f64 {
        let (d, t) = seg_closest(self.a, self.b, p);
        let q = [self.a[0] + d[0] * t, self.a[1] + d[1] * t];
        ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt()
    }

    pub fn contains(&self, p: [f64; 2]) -> bool {
        self.distance(p) <= self.radius
    }

    /// Distance from the segment to the rectangle `lo`..`hi` (0 when they
    /// meet). Two disjoint convex polygons are closest at a vertex of one
    /// and an edge of the other: the segment's ends against the rectangle,
    /// the rectangle's corners against the segment.
    pub fn distance_to_rect(&self, lo: [f64; 2], hi: [f64; 2]) -> f64 {
        if clip_segment(self.a, self.b, lo, hi) {
            return 0.0;
        }
        let to_rect = |p: [f64; 2]| {
            let dx = (lo[0] - p[0]).max(0.0).max(p[0] - hi[0]);
            let dy = (lo[1] - p[1]).max(0.0).max(p[1] - hi[1]);
            (dx * dx + dy * dy).sqrt()
        };
        let corners = [lo, [hi[0], lo[1]], hi, [lo[0], hi[1]]];
        corners
            .iter()
            .map(|&c| self.distance(c))
            .chain([to_rect(self.a), to_rect(self.b)])
            .fold(f64::INFINITY, f64::min)
    }
}

/// The direction `b − a` and the parameter in [0, 1] of the point of the
/// segment closest to `p`.
fn seg_closest(a: [f64; 2], b: [f64; 2], p: [f64; 2]) -> ([f64; 2], f64) {
    let d = [b[0] - a[0], b[1] - a[1]];
    let len2 = d[0] * d[0] + d[1] * d[1];
    let t = if len2 > 0.0 { (((p[0] - a[0]) * d[0] + (p[1] - a[1]) * d[1]) / len2).clamp(0.0, 1.0) } else { 0.0 };
    (d, t)
}

/// Does the segment `a`–`b` meet the rectangle (Liang–Barsky clipping)?
fn clip_segment(a: [f64; 2], b: [f64; 2], lo: [f64; 2], hi: [f64; 2]) -> bool {
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for k in 0..2 {
        let d = b[k] - a[k];
        for (p, q) in [(-d, a[k] - lo[k]), (d, hi[k] - a[k])] {
            if p == 0.0 {
                if q < 0.0 {
                    return false;
                }
            } else {
                let r = q / p;
                if p < 0.0 {
                    t0 = t0.max(r);
                } else {
                    t1 = t1.min(r);
                }
            }
        }
    }
    t0 <= t1
}

impl Region {
    /// A checked rectangle: finite, `min < max`.
    pub fn new(min: [f64; 2], max: [f64; 2]) -> Result<Self, CloudError> {
        let ok = min.iter().chain(&max).all(|v| v.is_finite()) && min[0] < max[0] && min[1] < max[1];
        if !ok {
            return Err(CloudError::BadFilter(format!("region {min:?}..{max:?}: expected finite x0 < x1 and y0 < y1")));
        }
        Ok(Self { min, max, corridor: None })
    }

    /// The rectangle around `a` and `b` (file coordinates), grown by
    /// `margin` (file units) on every side.
    pub fn around(a: [f64; 2], b: [f64; 2], margin: f64) -> Self {
        Self {
            min: [a[0].min(b[0]) - margin, a[1].min(b[1]) - margin],
            max: [a[0].max(b[0]) + margin, a[1].max(b[1]) + margin],
            corridor: None,
        }
    }

    /// The corridor of every point within `radius` (file units) of the
    /// segment `a`–`b`: an oriented region, so that a diagonal mission
    /// reads a band along its line rather than the whole rectangle.
    pub fn corridor(a: [f64; 2], b: [f64; 2], radius: f64) -> Result<Self, CloudError> {
        if !(a.iter().chain(&b).all(|v| v.is_finite()) && radius.is_finite() && radius > 0.0) {
            return Err(CloudError::BadFilter(format!(
                "corridor {a:?}-{b:?} radius {radius}: expected finite ends and a positive radius"
            )));
        }
        let mut r = Self::around(a, b, radius);
        r.corridor = Some(Corridor { a, b, radius });
        Ok(r)
    }

    pub fn contains(&self, x: f64, y: f64) -> bool {
        self.min[0] <= x
            && x <= self.max[0]
            && self.min[1] <= y
            && y <= self.max[1]
            && self.corridor.is_none_or(|c| c.contains([x, y]))
    }

    /// The same region with every coordinate multiplied by `s` (the same
    /// grid in another unit).
    pub fn scaled(&self, s: f64) -> Self {
        Self {
            min: self.min.map(|v| v * s),
            max: self.max.map(|v| v * s),
            corridor: self.corridor.map(|c| Corridor {
                a: c.a.map(|v| v * s),
                b: c.b.map(|v| v * s),
                radius: c.radius * s,
            }),
        }
    }

    /// Its area, file units squared.
    pub fn area(&self) -> f64 {
        match self.corridor {
            Some(c) => {
                let l = ((c.b[0] - c.a[0]).powi(2) + (c.b[1] - c.a[1]).powi(2)).sqrt();
                2.0 * c.radius * l + std::f64::consts::PI * c.radius * c.radius
            }
            None => (self.max[0] - self.min[0]) * (self.max[1] - self.min[1]),
        }
    }

    fn meets(&self, b: &las::Bounds) -> bool {
        let rect = b.min.x <= self.max[0] && b.max.x >= self.min[0] && b.min.y <= self.max[1] && b.max.y >= self.min[1];
        rect && self.corridor.is_none_or(|c| c.distance_to_rect([b.min.x, b.min.y], [b.max.x, b.max.y]) <= c.radius)
    }
}

impl std::fmt::Display for Region {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.corridor {
            Some(c) => {
                write!(f, "corridor {:.1},{:.1} to {:.1},{:.1} radius {:.1}", c.a[0], c.a[1], c.b[0], c.b[1], c.radius)
            }
            None => write!(f, "{:.1},{:.1},{:.1},{:.1}", self.min[0], self.min[1], self.max[0], self.max[1]),
        }
    }
}

/// What a COPC read touched.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct CopcStats {
    /// Octree nodes holding points, and how many of them were decoded.
    pub nodes_total: usize,
    pub nodes_read: usize,
    /// Points in the file, decoded, and kept (inside the region).
    pub points_total: u64,
    pub points_decoded: u64,
    pub points_kept: u64,
}

impl std::ops::AddAssign for CopcStats {
    /// The statistics of several files read together.
    fn add_assign(&mut self, o: Self) {
        self.nodes_total += o.nodes_total;
        self.nodes_read += o.nodes_read;
        self.points_total += o.points_total;
        self.points_decoded += o.points_decoded;
        self.points_kept += o.points_kept;
    }
}

impl CopcStats {
    /// Fraction of the file's points that were decoded.
    pub fn decoded_fraction(&self) -> f64 {
        if self.points_total == 0 { 0.0 } else { self.points_decoded as f64 / self.points_total as f64 }
    }
}

/// Is this a COPC file (a LAS file whose first VLR is the COPC info)?
pub fn is_copc_file(path: &Path) -> Result<bool, CloudError> {
    Ok(super::crs::file_vlrs(path)?.as_deref().is_some_and(is_copc_vlrs))
}

/// Do these VLRs (in file order) make a COPC file?
pub(crate) fn is_copc_vlrs(vlrs: &[super::las_io::RawVlr]) -> bool {
    vlrs.first().is_some_and(|v| v.user == las::copc::USER_ID && v.record_id == CopcInfoVlr::RECORD_ID)
}

/// A LAS/LAZ file's x, y bounds from its header: `[x0, y0, x1, y1]`.
pub fn footprint(path: &Path) -> Result<[f64; 4], CloudError> {
    let name = path.display().to_string();
    let file = std::fs::File::open(path).map_err(|source| CloudError::Io { path: name.clone(), source })?;
    let h = super::las_io::guarded(&name, || {
        las::Header::new(BufReader::new(file))
            .map_err(|e| CloudError::Las { path: name.clone(), reason: e.to_string() })
    })?;
    let b = h.bounds();
    Ok([b.min.x, b.min.y, b.max.x, b.max.y])
}

/// Scale and offset per axis.
pub type Quantization = ([f64; 3], [f64; 3]);

/// The scale and offset a LAS/LAZ file stores coordinates with (`None`
/// for PLY), so that a conversion keeps every coordinate exactly.
pub fn source_quantization(path: &Path) -> Result<Option<Quantization>, CloudError> {
    let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
    if ext != "laz" && ext != "las" {
        return Ok(None);
    }
    let name = path.display().to_string();
    let file = std::fs::File::open(path).map_err(|source| CloudError::Io { path: name.clone(), source })?;
    let header = super::las_io::guarded(&name, || {
        las::Header::new(BufReader::new(file))
            .map_err(|e| CloudError::Las { path: name.clone(), reason: e.to_string() })
    })?;
    let t = header.transforms();
    Ok(Some(([t.x.scale, t.y.scale, t.z.scale], [t.x.offset, t.y.offset, t.z.offset])))
}

/// Write options that keep a LAS/LAZ source's scale and offset, so that
/// converting loses nothing (its WKT travels with the loaded cloud); plus
/// a warning when the source names its system by GeoTIFF keys, which LAS
/// 1.4 point formats 6-10 cannot carry (the output then has none).
pub fn options_for_source(path: &Path) -> Result<(CopcWriteOptions, Option<CopcWarning>), CloudError> {
    let mut opts = CopcWriteOptions::default();
    if let Some((scale, offset)) = source_quantization(path)? {
        opts.scale = scale;
        opts.offset = Some(offset);
        let p = super::las_io::projection_of(&super::crs::file_vlrs(path)?.unwrap_or_default());
        if p.record(super::projection::Projection::WKT).is_none()
            && p.record(super::projection::Projection::GEOTIFF_KEYS).is_some()
        {
            let crs = super::crs::crs_of_projection(&p).map_or_else(|| "GeoTIFF keys".into(), |c| c.0);
            return Ok((opts, Some(CopcWarning::GeotiffKeysDropped { file: path.display().to_string(), crs })));
        }
    }
    Ok((opts, None))
}

/// What a COPC output loses of its source.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum CopcWarning {
    #[error(
        "{file} names its coordinate system ({crs}) by GeoTIFF keys, which COPC (LAS 1.4 point format 6/7) cannot carry: the output has none (a units-only WKT where the units are not metres); assign it with e.g. PDAL's a_srs"
    )]
    GeotiffKeysDropped { file: String, crs: String },
}

/// Read a COPC file: every node, or only the nodes that meet `region`, and
/// of those only the points inside it. The local origin is the one a whole
/// read gives (the header's minimum corner), so a region read is exactly
/// the whole read's points inside the region, in the same order. Nodes are
/// decoded on every core (one reader per thread), in file order.
pub fn read_copc(
    path: &Path,
    region: Option<&Region>,
    progress: Option<ProgressFn<'_>>,
) -> Result<(PointCloud, CopcStats), CloudError> {
    read_copc_in(path, region, &UnitsOverride::default(), progress)
}

/// [`read_copc`] with the user's word on the units (`region` in file
/// coordinates, file units).
pub fn read_copc_in(
    path: &Path,
    region: Option<&Region>,
    units: &UnitsOverride,
    progress: Option<ProgressFn<'_>>,
) -> Result<(PointCloud, CopcStats), CloudError> {
    let name = path.display().to_string();
    let file = {
        let mut f = std::fs::File::open(path).map_err(|source| CloudError::Io { path: name.clone(), source })?;
        super::las_io::file_units(&super::las_io::read_vlrs(&mut f, &name)?, units)
    };
    super::las_io::guarded(&name, || read_copc_guarded(path, &name, Pick::Region(region), file, progress))
}

/// A coarse copy of a whole COPC file for display: the octree's levels
/// from the root down, as deep as keeps the points at or under
/// `max_points` (at least the root). In the same local frame as any other
/// read of the file. Returns the cloud, what was decoded, and the
/// deepest level read.
pub fn read_copc_lod(
    path: &Path,
    max_points: u64,
    units: &UnitsOverride,
    progress: Option<ProgressFn<'_>>,
) -> Result<(PointCloud, CopcStats, u32), CloudError> {
    let name = path.display().to_string();
    let file = {
        let mut f = std::fs::File::open(path).map_err(|source| CloudError::Io { path: name.clone(), source })?;
        super::las_io::file_units(&super::las_io::read_vlrs(&mut f, &name)?, units)
    };
    let reader = open_reader(path, &name)?;
    let mut per_level: Vec<u64> = Vec::new();
    for e in reader.hierarchy_entries().filter(|e| e.point_count > 0) {
        let l = e.key.l.max(0) as usize;
        if per_level.len() <= l {
            per_level.resize(l + 1, 0);
        }
        per_level[l] += e.point_count as u64;
    }
    drop(reader);
    let mut level = 0u32;
    let mut sum = per_level.first().copied().unwrap_or(0);
    while (level as usize + 1) < per_level.len() && sum + per_level[level as usize + 1] <= max_points {
        level += 1;
        sum += per_level[level as usize];
    }
    let (cloud, stats) =
        super::las_io::guarded(&name, || read_copc_guarded(path, &name, Pick::Levels(level), file, progress))?;
    Ok((cloud, stats, level))
}

/// Which nodes a read decodes (and of their points, which it keeps).
#[derive(Clone, Copy)]
enum Pick<'a> {
    /// The nodes that meet the region (all without one), the points inside.
    Region(Option<&'a Region>),
    /// Every node down to this level, every point.
    Levels(u32),
}

fn open_reader(path: &Path, name: &str) -> Result<CopcReader<'static, BufReader<std::fs::File>>, CloudError> {
    let file = std::fs::File::open(path).map_err(|source| CloudError::Io { path: name.to_string(), source })?;
    CopcReader::new(BufReader::with_capacity(1 << 20, file))
        .map_err(|e| CloudError::Las { path: name.to_string(), reason: format!("not a COPC file: {e}") })
}

fn read_copc_guarded(
    path: &Path,
    name: &str,
    pick: Pick<'_>,
    file: FileUnits,
    progress: Option<ProgressFn<'_>>,
) -> Result<(PointCloud, CopcStats), CloudError> {
    let bad = |reason: String| CloudError::Las { path: name.to_string(), reason };
    let scale = file.units.scale();
    let file_len = std::fs::metadata(path).map_err(|source| CloudError::Io { path: name.to_string(), source })?.len();
    let reader = open_reader(path, name)?;
    let header = reader.header().clone();
    let info = header.copc_info_vlr().ok_or_else(|| bad("no COPC info VLR".into()))?;
    let record_len = u64::from(header.point_format().len()).max(1);
    let mut entries: Vec<Entry> = reader.hierarchy_entries().filter(|e| e.point_count > 0).collect();
    drop(reader);
    let mut stats =
        CopcStats { nodes_total: entries.len(), points_total: header.number_of_points(), ..Default::default() };
    for e in &entries {
        // A node's points must fit its compressed bytes (LAZ gains < 1000x).
        let bytes = u64::try_from(e.byte_size.max(0)).unwrap_or(0);
        if e.offset.saturating_add(bytes) > file_len || (e.point_count as u64) * record_len > bytes * 1000 + 1000 {
            return Err(bad(format!(
                "octree node {:?} claims {} points in {} bytes",
                e.key, e.point_count, e.byte_size
            )));
        }
    }
    let region = match pick {
        Pick::Region(r) => r,
        Pick::Levels(_) => None,
    };
    match pick {
        Pick::Region(Some(r)) => entries.retain(|e| r.meets(&e.key.bounds(&info))),
        Pick::Levels(l) => entries.retain(|e| e.key.l as u32 <= l),
        Pick::Region(None) => {}
    }
    entries.sort_by_key(|e| e.offset);
    stats.nodes_read = entries.len();
    let to_decode: u64 = entries.iter().map(|e| e.point_count as u64).sum();

    // The origin a whole read gives: the header's minimum corner (the
    // octree cube's corner if the header's bounds are garbage).
    let hb = header.bounds();
    let mut origin = Frame::origin_for([hb.min.x, hb.min.y, hb.min.z], scale);
    if !origin.iter().all(|v| v.is_finite() && v.abs() < 1e12) {
        let h = info.halfsize;
        origin = Frame::origin_for([info.center_x - h, info.center_y - h, info.center_z - h], scale);
    }
    let frame = Frame { origin, scale };
    let has_rgb = header.point_format().has_color;
    let decoded = std::sync::atomic::AtomicU64::new(0);
    // Contiguous runs of nodes of about equal point counts, one per thread.
    let threads = crate::par::threads_for(to_decode as usize, 100_000);
    let mut runs: Vec<&[Entry]> = Vec::with_capacity(threads);
    let (mut start, mut acc) = (0, 0u64);
    for (i, e) in entries.iter().enumerate() {
        acc += e.point_count as u64;
        if acc * threads as u64 >= to_decode * (runs.len() as u64 + 1) && runs.len() + 1 < threads {
            runs.push(&entries[start..=i]);
            start = i + 1;
        }
    }
    runs.push(&entries[start..]);
    // One thread's share: its points and attributes, and how many it decoded.
    let decode_run = |run: &[Entry]| -> Result<(Columns, u64), CloudError> {
        let mut reader = open_reader(path, name)?;
        let mut part = Columns::new(has_rgb, 0);
        let mut n = 0;
        for e in run {
            let data = reader.read_entry(e).map_err(|e| bad(format!("octree node: {e}")))?;
            let keep: Option<Vec<bool>> =
                region.map(|r| data.x().zip(data.y()).map(|(x, y)| r.contains(x, y)).collect());
            part.append(&data, keep.as_deref(), frame, name)?;
            n += data.len() as u64;
            decoded.fetch_add(data.len() as u64, std::sync::atomic::Ordering::Relaxed);
        }
        Ok((part, n))
    };
    // Workers decode; this thread reports progress until they are done.
    let parts: Vec<Result<(Columns, u64), CloudError>> = std::thread::scope(|s| {
        let handles: Vec<_> = runs.iter().map(|run| s.spawn(|| decode_run(run))).collect();
        while !handles.iter().all(|h| h.is_finished()) {
            if let Some(cb) = progress {
                cb(decoded.load(std::sync::atomic::Ordering::Relaxed) as f64 / to_decode.max(1) as f64);
            }
            std::thread::sleep(std::time::Duration::from_millis(20));
        }
        handles.into_iter().map(|h| h.join().unwrap_or_else(|_| Err(bad("corrupt point data".into())))).collect()
    });
    let mut parts = parts.into_iter().collect::<Result<Vec<_>, CloudError>>()?.into_iter();
    let (mut all, mut n) = parts.next().expect("at least one run");
    for (p, k) in parts {
        all.extend_from(&p);
        n += k;
    }
    if let Some(cb) = progress {
        cb(1.0);
    }
    stats.points_decoded = n;
    stats.points_kept = all.points.len() as u64;
    if all.points.is_empty() {
        return Err(match region {
            Some(r) => CloudError::EmptyRegion { path: name.to_string(), region: r.to_string() },
            None => CloudError::Empty { path: name.to_string() },
        });
    }
    let mut cloud = all.into_cloud(origin, file);
    cloud.region = region.copied();
    Ok((cloud, stats))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_corridor_meets_the_boxes_within_its_radius() {
        let c = Region::corridor([0.0, 0.0], [100.0, 100.0], 10.0).unwrap();
        let cor = c.corridor.unwrap();
        assert!(c.contains(50.0, 50.0) && c.contains(57.0, 43.0) && !c.contains(60.0, 40.0));
        assert!(!c.contains(100.0, 0.0), "the bounding rectangle's corner is outside");
        assert!(c.contains(-7.0, -7.0) && !c.contains(-8.0, -8.0), "round ends");
        let b = |x0: f64, y0: f64, x1: f64, y1: f64| las::Bounds {
            min: las::Vector { x: x0, y: y0, z: 0.0 },
            max: las::Vector { x: x1, y: y1, z: 1.0 },
        };
        // Crossed by the segment; beside it within and beyond the radius.
        assert!(c.meets(&b(40.0, 40.0, 45.0, 60.0)));
        assert!(c.meets(&b(55.0, 30.0, 70.0, 44.0)), "corner (55, 44) is 7.8 from the line");
        assert!(!c.meets(&b(60.0, 20.0, 80.0, 40.0)), "corner (60, 40) is 14.1 from the line");
        assert!(!c.meets(&b(90.0, 0.0, 100.0, 10.0)), "in the rectangle, far from the band");
        // Near an end: the distance is to the end point, not the line.
        assert!(c.meets(&b(105.0, 105.0, 120.0, 120.0)) && !c.meets(&b(108.0, 108.0, 120.0, 120.0)));
        assert!((cor.distance_to_rect([108.0, 108.0], [120.0, 120.0]) - 8.0 * 2f64.sqrt()).abs() < 1e-9);
        // Brute force on a grid of boxes: meets iff some sampled point of the box is inside.
        for i in 0..24 {
            for j in 0..24 {
                let (x0, y0) = (-20.0 + 6.0 * i as f64, -20.0 + 6.0 * j as f64);
                let near = (0..=40)
                    .flat_map(|u| (0..=40).map(move |v| (u, v)))
                    .any(|(u, v)| cor.contains([x0 + 5.0 * u as f64 / 40.0, y0 + 5.0 * v as f64 / 40.0]));
                let d = cor.distance_to_rect([x0, y0], [x0 + 5.0, y0 + 5.0]);
                // Sampling is 0.125 apart: it may miss a box that grazes.
                assert!(near == (d <= 10.0) || (d - 10.0).abs() < 0.2, "box at {x0},{y0}: d {d}");
            }
        }
        assert!(Region::corridor([0.0, 0.0], [1.0, 1.0], 0.0).is_err());
        assert!(Region::corridor([0.0, f64::NAN], [1.0, 1.0], 1.0).is_err());
        assert!((c.area() - (20.0 * 100.0 * 2f64.sqrt() + std::f64::consts::PI * 100.0)).abs() < 1e-6);
        let s = c.scaled(2.0);
        assert!(s.contains(100.0, 100.0) && !s.contains(120.0, 80.0));
    }
}
