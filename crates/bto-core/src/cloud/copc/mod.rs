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

pub use super::region::{Corridor, Region, RegionError};

mod write;
pub use write::{COLUMN_POINTS, CopcSpec, CopcStream, CopcWriteOptions, CopcWritten, StreamPoint, write_copc};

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

/// A LAS/LAZ file's header.
fn read_header(path: &Path) -> Result<las::Header, CloudError> {
    let name = path.display().to_string();
    let file = std::fs::File::open(path).map_err(|source| CloudError::Io { path: name.clone(), source })?;
    super::las_io::guarded(&name, || {
        las::Header::new(BufReader::new(file))
            .map_err(|e| CloudError::Las { path: name.clone(), reason: e.to_string() })
    })
}

/// A LAS/LAZ file's x, y bounds from its header: `[x0, y0, x1, y1]`.
pub fn footprint(path: &Path) -> Result<[f64; 4], CloudError> {
    let b = read_header(path)?.bounds();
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
    let header = read_header(path)?;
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
        Pick::Region(Some(r)) => entries.retain(|e| {
            let b = e.key.bounds(&info);
            r.meets_rect([b.min.x, b.min.y], [b.max.x, b.max.y])
        }),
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
