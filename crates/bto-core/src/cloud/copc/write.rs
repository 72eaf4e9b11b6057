//! Writing COPC: points are pushed one by one (a whole cloud, or a
//! generator's strips), binned by the octree column they fall in, and each
//! column's subtree is built and compressed on its own, so that memory is
//! bounded by one column and the octree's top levels, never a copy of
//! every point.
//!
//! The octree: a cube around the cloud; every node has a 128³ grid of
//! cells and keeps the first point (in Morton order) of every occupied
//! cell, the rest go to its eight children (the usual COPC level-of-detail
//! layout); a subtree of at most 30 000 points is one leaf, and 14 levels
//! below the root (1 mm cells on a 2 km cube) a node keeps all that is
//! left.
//!
//! Columns: the cube's footprint is cut into 2^B × 2^B columns (B = 0 for
//! clouds of up to 2 M points: one column, kept in memory; else files
//! beside the output, removed when done). A node's cells at every level
//! are smaller than a column (128 cells per node axis ≥ 2^B), so the first
//! point of a cell is found within the cell's column: building each
//! column apart gives exactly the nodes of the whole. Nodes above level B
//! span several columns; their points are gathered from every column and
//! written last. Nodes above level B are never leaves (a column cannot
//! tell a subtree's full size).

use std::collections::BTreeMap;
use std::io::{BufReader, BufWriter, Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

use las::copc::{CopcInfoVlr, VoxelKey};
use las::{Builder, Transform, Vector};

use crate::cloud::point_cloud::{CloudError, PointCloud};

/// Cells per node axis (2⁷).
const GRID_BITS: u32 = 7;
/// Levels below the root.
const MAX_DEPTH: u32 = 14;
/// Morton bits per axis: the cells of the deepest level.
const BITS: u32 = GRID_BITS + MAX_DEPTH;
/// A subtree of at most this many points is one leaf node: every node
/// costs a decoder set-up, which dominates on small nodes.
const LEAF_POINTS: usize = 30_000;
/// A column holds about this many points at most (its records and its
/// sort: ~40 B a point).
pub const COLUMN_POINTS: u64 = 2_000_000;
/// The deepest column level (the cells of a node must stay within one).
const MAX_COLUMN_LEVEL: u32 = 6;

/// How a COPC file is written.
#[derive(Debug, Clone)]
pub struct CopcWriteOptions {
    /// Scale per axis: with an `offset` (a source's own quantisation) in
    /// file units; without, in metres (1 mm by default), converted to the
    /// cloud's units.
    pub scale: [f64; 3],
    /// Offset per axis; the cloud's origin if `None`.
    pub offset: Option<[f64; 3]>,
    /// A WKT coordinate system to store (LAS 1.4 point formats 6–10 carry
    /// coordinate systems as WKT only).
    pub wkt: Option<Vec<u8>>,
    /// See [`CopcSpec::column_points`].
    pub column_points: u64,
}

impl Default for CopcWriteOptions {
    fn default() -> Self {
        Self { scale: [0.001; 3], offset: None, wkt: None, column_points: COLUMN_POINTS }
    }
}

/// What was written.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CopcWritten {
    pub points: u64,
    pub nodes: usize,
    /// Deepest level used (root = 0).
    pub depth: u32,
}

/// What a stream writes: where the points lie and how they are stored.
#[derive(Debug, Clone)]
pub struct CopcSpec {
    /// Every point pushed lies in this box (file coordinates); a point
    /// outside is an error.
    pub min: [f64; 3],
    pub max: [f64; 3],
    /// Scale and offset per axis, file units.
    pub scale: [f64; 3],
    pub offset: [f64; 3],
    /// The coordinate system as WKT, if any.
    pub wkt: Option<Vec<u8>>,
    /// Points carry colours (point format 7, else 6).
    pub rgb: bool,
    /// About how many points will be pushed (chooses the column level).
    pub expected_points: u64,
    /// A column should hold at most about this many points: the memory
    /// bound of writing (about 40 B a point). [`COLUMN_POINTS`] by default.
    pub column_points: u64,
}

impl CopcSpec {
    /// Points in metres at 1 mm (file = `offset` + local), no colours, no
    /// coordinate system.
    pub fn metric(min: [f64; 3], max: [f64; 3], offset: [f64; 3], expected_points: u64) -> Self {
        Self {
            min,
            max,
            scale: [0.001; 3],
            offset,
            wkt: None,
            rgb: false,
            expected_points,
            column_points: COLUMN_POINTS,
        }
    }
}

/// One point to write: file coordinates and attributes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StreamPoint {
    pub xyz: [f64; 3],
    pub intensity: u16,
    pub classification: u8,
    pub return_number: u8,
    pub rgb: [u16; 3],
}

/// A point as the writer keeps it: quantised coordinates and attributes.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Rec {
    q: [i32; 3],
    intensity: u16,
    class: u8,
    ret: u8,
    rgb: [u16; 3],
}

const REC_BYTES: usize = 22;

impl Rec {
    fn write(&self, out: &mut impl Write) -> std::io::Result<()> {
        let mut b = [0u8; REC_BYTES];
        for k in 0..3 {
            b[4 * k..4 * k + 4].copy_from_slice(&self.q[k].to_le_bytes());
        }
        b[12..14].copy_from_slice(&self.intensity.to_le_bytes());
        b[14] = self.class;
        b[15] = self.ret;
        for k in 0..3 {
            b[16 + 2 * k..18 + 2 * k].copy_from_slice(&self.rgb[k].to_le_bytes());
        }
        out.write_all(&b)
    }

    fn read(b: &[u8]) -> Self {
        let i32_at = |o: usize| i32::from_le_bytes(b[o..o + 4].try_into().expect("4 bytes"));
        let u16_at = |o: usize| u16::from_le_bytes(b[o..o + 2].try_into().expect("2 bytes"));
        Rec {
            q: [i32_at(0), i32_at(4), i32_at(8)],
            intensity: u16_at(12),
            class: b[14],
            ret: b[15],
            rgb: [u16_at(16), u16_at(18), u16_at(20)],
        }
    }
}

/// Where the columns' points wait: in memory (one column), or in files.
enum Columns {
    Memory(Vec<Rec>),
    Files { dir: PathBuf, files: Vec<BufWriter<std::fs::File>>, counts: Vec<u64> },
}

/// A COPC file being written: [`push`](Self::push) every point, then
/// [`finish`](Self::finish). Dropped unfinished, it leaves no temporary
/// files (the output is left incomplete: write aside and rename).
pub struct CopcStream {
    path: PathBuf,
    spec: CopcSpec,
    center: [f64; 3],
    halfsize: f64,
    column_level: u32,
    columns: Columns,
    points: u64,
}

impl Drop for CopcStream {
    fn drop(&mut self) {
        if let Columns::Files { dir, files, .. } = &mut self.columns {
            files.clear();
            let _ = std::fs::remove_dir_all(dir);
        }
    }
}

impl CopcStream {
    /// Start writing `path` (its columns wait in a folder beside it).
    pub fn create(path: &Path, spec: CopcSpec) -> Result<Self, CloudError> {
        let name = path.display().to_string();
        let werr = |reason: String| CloudError::Write { path: name.clone(), reason };
        if let Some(a) = spec.scale.iter().find(|s| !(s.is_finite() && **s > 0.0)) {
            return Err(werr(format!("invalid scale {a}")));
        }
        let finite = spec.min.iter().chain(&spec.max).chain(&spec.offset).all(|v| v.is_finite());
        if !finite || (0..3).any(|k| spec.min[k] > spec.max[k]) {
            return Err(werr(format!("invalid bounds {:?}..{:?}", spec.min, spec.max)));
        }
        let center = [0, 1, 2].map(|k| 0.5 * (spec.min[k] + spec.max[k]));
        let extent = (0..3).map(|k| spec.max[k] - spec.min[k]).fold(0.0, f64::max);
        // Half the cube's side, a little more than the box's so that the
        // largest coordinate still falls in a cell.
        let halfsize = 0.5 * extent * (1.0 + 1e-9) + spec.scale.iter().copied().fold(0.0, f64::max);
        let mut column_level = 0;
        while column_level < MAX_COLUMN_LEVEL && spec.expected_points >> (2 * column_level) > spec.column_points {
            column_level += 1;
        }
        let columns = if column_level == 0 {
            Columns::Memory(Vec::with_capacity(spec.expected_points.min(spec.column_points) as usize))
        } else {
            let file = path.file_name().map_or("copc".into(), |f| f.to_string_lossy().into_owned());
            let dir = path.with_file_name(format!(".{file}.columns"));
            let _ = std::fs::remove_dir_all(&dir);
            std::fs::create_dir_all(&dir).map_err(|e| werr(format!("cannot make {}: {e}", dir.display())))?;
            let n = 1usize << (2 * column_level);
            let mut files = Vec::with_capacity(n);
            for c in 0..n {
                let f = std::fs::File::create(dir.join(format!("{c}.bin")))
                    .map_err(|e| werr(format!("cannot write in {}: {e}", dir.display())))?;
                files.push(BufWriter::with_capacity(1 << 16, f));
            }
            Columns::Files { dir, files, counts: vec![0; n] }
        };
        Ok(Self { path: path.to_path_buf(), spec, center, halfsize, column_level, columns, points: 0 })
    }

    fn werr(&self, reason: String) -> CloudError {
        CloudError::Write { path: self.path.display().to_string(), reason }
    }

    /// The deepest-level cell of a quantised point.
    fn cell(&self, q: [i32; 3]) -> [u32; 3] {
        let cells = f64::from(1u32 << BITS);
        [0, 1, 2].map(|k| {
            let x = self.spec.offset[k] + self.spec.scale[k] * f64::from(q[k]);
            let f = (x - (self.center[k] - self.halfsize)) / (2.0 * self.halfsize);
            ((f * cells) as i64).clamp(0, (1i64 << BITS) - 1) as u32
        })
    }

    /// Add one point.
    pub fn push(&mut self, p: &StreamPoint) -> Result<(), CloudError> {
        let inside = (0..3).all(|k| p.xyz[k] >= self.spec.min[k] && p.xyz[k] <= self.spec.max[k]);
        if !inside {
            return Err(
                self.werr(format!("point {:?} outside the bounds {:?}..{:?}", p.xyz, self.spec.min, self.spec.max))
            );
        }
        let mut q = [0i32; 3];
        for (k, qk) in q.iter_mut().enumerate() {
            let v = ((p.xyz[k] - self.spec.offset[k]) / self.spec.scale[k]).round();
            if !(v >= f64::from(i32::MIN) && v <= f64::from(i32::MAX)) {
                return Err(self.werr(format!(
                    "coordinate {} does not fit scale {} and offset {}",
                    p.xyz[k], self.spec.scale[k], self.spec.offset[k]
                )));
            }
            *qk = v as i32;
        }
        let rec =
            Rec { q, intensity: p.intensity, class: p.classification, ret: p.return_number.clamp(1, 15), rgb: p.rgb };
        let column = {
            let c = self.cell(q);
            let shift = BITS - self.column_level;
            ((c[0] >> shift) << self.column_level | (c[1] >> shift)) as usize
        };
        match &mut self.columns {
            Columns::Memory(v) => v.push(rec),
            Columns::Files { files, counts, dir } => {
                rec.write(&mut files[column]).map_err(|e| CloudError::Write {
                    path: dir.display().to_string(),
                    reason: format!("cannot write a column: {e}"),
                })?;
                counts[column] += 1;
            }
        }
        self.points += 1;
        Ok(())
    }

    /// Build the octree column by column, compress every node and write
    /// the header, the chunk table and the hierarchy.
    pub fn finish(mut self) -> Result<CopcWritten, CloudError> {
        let name = self.path.display().to_string();
        let werr = |reason: String| CloudError::Write { path: name.clone(), reason };
        if self.points == 0 {
            return Err(CloudError::Empty { path: name.clone() });
        }
        let io = |e: std::io::Error| CloudError::Write { path: name.clone(), reason: e.to_string() };
        let (spec, center, halfsize) = (self.spec.clone(), self.center, self.halfsize);

        // Header and VLRs: COPC info first (the spec fixes its place), LASzip, WKT.
        let mut format = las::point::Format::new(if spec.rgb { 7 } else { 6 }).map_err(|e| werr(e.to_string()))?;
        format.is_compressed = true;
        let transforms = Vector {
            x: Transform { scale: spec.scale[0], offset: spec.offset[0] },
            y: Transform { scale: spec.scale[1], offset: spec.offset[1] },
            z: Transform { scale: spec.scale[2], offset: spec.offset[2] },
        };
        let laz_vlr = laz::LazVlrBuilder::default()
            .with_point_format(format.to_u8().map_err(|e| werr(e.to_string()))? & 0x3f, 0)
            .map_err(|e| werr(e.to_string()))?
            .with_variable_chunk_size()
            .build();
        let mut laz_bytes = Vec::new();
        laz_vlr.write_to(&mut laz_bytes).map_err(|e| werr(e.to_string()))?;
        let spacing = 2.0 * halfsize / f64::from(1u32 << GRID_BITS);
        // The COPC info payload (160 bytes; las's CopcInfoVlr cannot be
        // built outside the crate): centre, half size, spacing, root
        // hierarchy page offset and size, GPS time range, 11 reserved words.
        let info_bytes = |hier_offset: u64, hier_size: u64| {
            let mut d = Vec::with_capacity(160);
            for v in [center[0], center[1], center[2], halfsize, spacing] {
                d.extend_from_slice(&v.to_le_bytes());
            }
            d.extend_from_slice(&hier_offset.to_le_bytes());
            d.extend_from_slice(&hier_size.to_le_bytes());
            d.extend_from_slice(&[0u8; 16 + 88]);
            d
        };
        let vlrs = |data: Vec<u8>| -> Vec<las::Vlr> {
            let mut v = vec![
                las::Vlr {
                    user_id: las::copc::USER_ID.into(),
                    record_id: CopcInfoVlr::RECORD_ID,
                    description: "COPC info".into(),
                    data,
                },
                las::Vlr {
                    user_id: laz::LazVlr::USER_ID.into(),
                    record_id: laz::LazVlr::RECORD_ID,
                    description: laz::LazVlr::DESCRIPTION.into(),
                    data: laz_bytes.clone(),
                },
            ];
            if let Some(wkt) = &spec.wkt {
                v.push(las::Vlr {
                    user_id: "LASF_Projection".into(),
                    record_id: 2112,
                    description: "WKT".into(),
                    data: wkt.clone(),
                });
            }
            v
        };
        let mut builder = Builder::from((1, 4));
        builder.point_format = format;
        builder.transforms = transforms;
        builder.generating_software = "bto-sim".into();
        builder.has_wkt_crs = true;
        builder.vlrs = vlrs(info_bytes(0, 0));
        let mut header = builder.into_header().map_err(|e| werr(e.to_string()))?;
        let data_start = u64::from(header.clone().into_raw().map_err(|e| werr(e.to_string()))?.offset_to_point_data);

        let file = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(true)
            .open(&self.path)
            .map_err(|e| werr(e.to_string()))?;
        let mut out = BufWriter::with_capacity(1 << 20, file);
        header.write_to(&mut out).map_err(|e| werr(e.to_string()))?;
        let pos = out.stream_position().map_err(io)?;
        if pos != data_start {
            return Err(werr(format!("header and VLRs took {pos} bytes, expected {data_start}")));
        }

        // The nodes as written: key, point count; chunk ends follow.
        let mut written: Vec<(VoxelKey, usize)> = Vec::new();
        let mut chunk_ends: Vec<u64> = Vec::new();
        let point_builder = las::PointDataBuilder::new().with_format(format).with_transforms(transforms);
        let to_point = |r: &Rec| {
            let xyz = [0, 1, 2].map(|k| spec.offset[k] + spec.scale[k] * f64::from(r.q[k]));
            las::Point {
                x: xyz[0],
                y: xyz[1],
                z: xyz[2],
                intensity: r.intensity,
                return_number: r.ret,
                number_of_returns: r.ret,
                classification: las::point::Classification::new(r.class)
                    .unwrap_or(las::point::Classification::Unclassified),
                gps_time: Some(0.0),
                color: spec.rgb.then(|| las::Color::new(r.rgb[0], r.rgb[1], r.rgb[2])),
                ..Default::default()
            }
        };
        // Nodes above the column level, gathered from every column.
        let mut upper: BTreeMap<(i32, i32, i32, i32), Vec<Rec>> = BTreeMap::new();
        let column_level = self.column_level;
        let columns = std::mem::replace(&mut self.columns, Columns::Memory(Vec::new()));
        let n_columns = 1usize << (2 * column_level);
        {
            let mut comp = laz::LasZipCompressor::new(&mut out, laz_vlr.clone()).map_err(|e| werr(e.to_string()))?;
            let mut write_node = |key: VoxelKey, recs: &mut dyn Iterator<Item = &Rec>| -> Result<(), CloudError> {
                if !written.is_empty() {
                    comp.finish_current_chunk().map_err(io)?;
                    chunk_ends.push(comp.get_mut().stream_position().map_err(io)?);
                }
                let data =
                    point_builder.clone().build_from_points(recs.map(to_point)).map_err(|e| werr(e.to_string()))?;
                header.add_point_data(&data);
                comp.compress_many(data.raw_bytes()).map_err(io)?;
                written.push((key, data.len()));
                Ok(())
            };
            let (dir, mut memory) = match columns {
                Columns::Memory(v) => (None, Some(v)),
                Columns::Files { dir, mut files, .. } => {
                    for f in &mut files {
                        f.flush().map_err(io)?;
                    }
                    (Some(dir), None)
                }
            };
            // The columns' folder goes however this ends.
            let _remove = RemoveDir(dir.clone());
            for c in 0..n_columns {
                let recs: Vec<Rec> = match (&dir, memory.take()) {
                    (_, Some(v)) => v,
                    (Some(dir), None) => {
                        let f = dir.join(format!("{c}.bin"));
                        let mut bytes = Vec::new();
                        BufReader::new(std::fs::File::open(&f).map_err(io)?).read_to_end(&mut bytes).map_err(io)?;
                        let _ = std::fs::remove_file(&f);
                        bytes.chunks_exact(REC_BYTES).map(Rec::read).collect()
                    }
                    (None, None) => Vec::new(),
                };
                if recs.is_empty() {
                    continue;
                }
                let mut sorted: Vec<(u64, u32)> =
                    recs.iter().enumerate().map(|(i, r)| (morton(self.cell(r.q)), i as u32)).collect();
                sorted.sort_unstable();
                let mut nodes = Vec::new();
                build_nodes(&mut sorted, 0, column_level, &mut nodes);
                drop(sorted);
                for (key, idx) in nodes {
                    if (key.l as u32) < column_level {
                        upper
                            .entry((key.l, key.x, key.y, key.z))
                            .or_default()
                            .extend(idx.iter().map(|&i| recs[i as usize]));
                    } else {
                        write_node(key, &mut idx.iter().map(|&i| &recs[i as usize]))?;
                    }
                }
            }
            for ((l, x, y, z), recs) in &upper {
                write_node(VoxelKey { l: *l, x: *x, y: *y, z: *z }, &mut recs.iter())?;
            }
            comp.done().map_err(io)?;
        }
        drop(upper);
        let mut file = out.into_inner().map_err(|e| werr(e.to_string()))?;
        // The last chunk ends where the chunk table starts (its offset leads the point data).
        file.seek(SeekFrom::Start(data_start)).map_err(io)?;
        let mut table = [0u8; 8];
        file.read_exact(&mut table).map_err(io)?;
        chunk_ends.push(u64::from_le_bytes(table));

        // The hierarchy: one page, every node.
        let mut page = Vec::with_capacity(32 * written.len());
        let mut start = data_start + 8;
        for ((key, count), end) in written.iter().zip(&chunk_ends) {
            for v in [key.l, key.x, key.y, key.z] {
                page.extend_from_slice(&v.to_le_bytes());
            }
            page.extend_from_slice(&start.to_le_bytes());
            page.extend_from_slice(&i32::try_from(end - start).map_err(|e| werr(e.to_string()))?.to_le_bytes());
            page.extend_from_slice(&i32::try_from(*count).map_err(|e| werr(e.to_string()))?.to_le_bytes());
            start = *end;
        }
        let evlr_start = file.seek(SeekFrom::End(0)).map_err(io)?;
        let evlr = las::Vlr {
            user_id: las::copc::USER_ID.into(),
            record_id: 1000,
            description: "EPT hierarchy".into(),
            data: page,
        };
        let mut w = BufWriter::new(&mut file);
        evlr.clone().into_raw(true).and_then(|v| v.write_to(&mut w)).map_err(|e| werr(e.to_string()))?;
        w.flush().map_err(io)?;
        drop(w);
        let info = info_bytes(evlr_start + 60, evlr.data.len() as u64);

        // Rewrite the header (counts, bounds, EVLR) and the COPC info.
        let mut raw = header.clone().into_raw().map_err(|e| werr(e.to_string()))?;
        raw.evlr = Some(las::raw::header::Evlr { start_of_first_evlr: evlr_start, number_of_evlrs: 1 });
        // LAS 1.4: the legacy 32-bit counts must be zero for point formats
        // 6-10 (the 64-bit ones hold the counts).
        raw.number_of_point_records = 0;
        raw.number_of_points_by_return = [0; 5];
        file.seek(SeekFrom::Start(0)).map_err(io)?;
        let mut w = BufWriter::new(&mut file);
        raw.write_to(&mut w).map_err(|e| werr(e.to_string()))?;
        for v in vlrs(info) {
            v.into_raw(false).and_then(|v| v.write_to(&mut w)).map_err(|e| werr(e.to_string()))?;
        }
        w.flush().map_err(io)?;
        let depth = written.iter().map(|(k, _)| k.l as u32).max().unwrap_or(0);
        Ok(CopcWritten { points: self.points, nodes: written.len(), depth })
    }
}

/// Removes a folder when dropped.
struct RemoveDir(Option<PathBuf>);

impl Drop for RemoveDir {
    fn drop(&mut self) {
        if let Some(d) = &self.0 {
            let _ = std::fs::remove_dir_all(d);
        }
    }
}

/// Write `cloud` as a COPC file (LAS 1.4, point format 6, or 7 with RGB).
pub fn write_copc(path: &Path, cloud: &PointCloud, opts: &CopcWriteOptions) -> Result<CopcWritten, CloudError> {
    let name = path.display().to_string();
    if cloud.is_empty() {
        return Err(CloudError::Empty { path: name });
    }
    let metres = cloud.units.scale();
    let scale = if opts.offset.is_some() { opts.scale } else { [0, 1, 2].map(|k| opts.scale[k] / metres[k]) };
    let bounds = cloud.file_bounds();
    // The coordinate system as WKT (LAS 1.4 point formats 6-10 carry no
    // GeoTIFF keys): the source's, else one stating only the units, so that
    // a cloud in feet is never read back as metres.
    let wkt: Option<Vec<u8>> = opts
        .wkt
        .clone()
        .or_else(|| cloud.projection.record(crate::cloud::projection::Projection::WKT).map(<[u8]>::to_vec))
        .or_else(|| {
            (!cloud.units.is_metres()).then(|| {
                let name =
                    crate::cloud::crs::crs_of_projection(&cloud.projection).map_or_else(|| "unknown".into(), |c| c.0);
                crate::cloud::projection::Projection::from_wkt(&crate::cloud::wkt::local_wkt_for(&cloud.units, &name))
                    .records[0]
                    .1
                    .clone()
            })
        });
    let a = &cloud.attributes;
    let spec = CopcSpec {
        min: bounds.min,
        max: bounds.max,
        scale,
        offset: opts.offset.unwrap_or(cloud.origin),
        wkt,
        rgb: a.rgb.is_some(),
        expected_points: cloud.len() as u64,
        column_points: opts.column_points,
    };
    // The box from f32 local points may miss a coordinate by its rounding.
    let pad = |v: f64| v.abs() * 1e-12 + 1e-9;
    let spec = CopcSpec { min: spec.min.map(|v| v - pad(v)), max: spec.max.map(|v| v + pad(v)), ..spec };
    let mut stream = CopcStream::create(path, spec)?;
    let frame = cloud.frame();
    for (i, p) in cloud.points.iter().enumerate() {
        stream.push(&StreamPoint {
            xyz: frame.to_file(p.map(f64::from)),
            intensity: a.intensity.as_ref().map_or(0, |v| v[i]),
            classification: a.classification.as_ref().map_or(1, |v| v[i]),
            return_number: a.return_number.as_ref().map_or(1, |v| v[i]),
            rgb: a.rgb.as_ref().map_or([0; 3], |c| c[i]),
        })?;
    }
    stream.finish()
}

/// A point's cell at the deepest level, as a Morton code (x bit first).
fn morton(cell: [u32; 3]) -> u64 {
    let mut code = 0u64;
    for b in (0..BITS).rev() {
        for c in cell {
            code = (code << 1) | u64::from((c >> b) & 1);
        }
    }
    code
}

/// The node key at `level` holding the deepest-level Morton `code`.
fn key_at(code: u64, level: u32) -> VoxelKey {
    let prefix = code >> (3 * (BITS - level));
    let mut xyz = [0i32; 3];
    for b in 0..level {
        let bits = prefix >> (3 * b);
        for (k, v) in xyz.iter_mut().enumerate() {
            *v |= (((bits >> (2 - k)) & 1) as i32) << b;
        }
    }
    VoxelKey { l: level as i32, x: xyz[0], y: xyz[1], z: xyz[2] }
}

/// Split `sorted` (Morton codes with point indices, ascending) into octree
/// nodes: this node keeps the first point of each of its 128³ cells, the
/// rest go to the children. Nodes above `split_until` are never leaves.
/// Pushes (key, point indices) in depth-first order.
fn build_nodes(sorted: &mut [(u64, u32)], level: u32, split_until: u32, out: &mut Vec<(VoxelKey, Vec<u32>)>) {
    let Some(&(first, _)) = sorted.first() else { return };
    let key = key_at(first, level);
    if level == MAX_DEPTH || (level > 0 && level >= split_until && sorted.len() <= LEAF_POINTS) {
        out.push((key, sorted.iter().map(|&(_, i)| i).collect()));
        return;
    }
    let cell_shift = 3 * (BITS - level - GRID_BITS);
    let mut mine = Vec::new();
    let mut rest = 0;
    let mut last_cell = None;
    for i in 0..sorted.len() {
        let (code, idx) = sorted[i];
        let cell = code >> cell_shift;
        if last_cell != Some(cell) {
            last_cell = Some(cell);
            mine.push(idx);
        } else {
            sorted[rest] = sorted[i];
            rest += 1;
        }
    }
    out.push((key, mine));
    let rest = &mut sorted[..rest];
    let child_shift = 3 * (BITS - level - 1);
    let mut start = 0;
    while start < rest.len() {
        let child = rest[start].0 >> child_shift;
        let end = start + rest[start..].partition_point(|&(c, _)| c >> child_shift == child);
        build_nodes(&mut rest[start..end], level + 1, split_until, out);
        start = end;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Building each column apart and gathering the nodes above the column
    /// level gives exactly the nodes of the whole built at once.
    #[test]
    fn columns_built_apart_give_the_nodes_of_the_whole() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        // Clustered points (a city's density is uneven), some sharing cells.
        let mut codes: Vec<(u64, u32)> = (0..90_000u32)
            .map(|i| {
                let base: [u32; 3] = if i % 3 != 2 { [1 << 19, 3 << 18, 0] } else { [rng.random(), rng.random(), 0] };
                let c = [0, 1, 2].map(|k| {
                    let spread = if k == 2 {
                        1 << 12
                    } else if i % 3 != 2 {
                        1 << 14
                    } else {
                        1 << 20
                    };
                    (base[k] % (1 << BITS)).wrapping_add(rng.random_range(0..spread)) % (1 << BITS)
                });
                (morton(c), i)
            })
            .collect();
        codes.sort_unstable();
        for column_level in [1u32, 2, 3] {
            let mut whole = Vec::new();
            build_nodes(&mut codes.clone(), 0, column_level, &mut whole);
            let mut by_key: BTreeMap<(i32, i32, i32, i32), Vec<u32>> = BTreeMap::new();
            // Columns: the top `column_level` bits of x and y.
            let column = |code: u64| {
                let k = key_at(code, column_level);
                (k.x, k.y)
            };
            let mut cols: BTreeMap<(i32, i32), Vec<(u64, u32)>> = BTreeMap::new();
            for &c in &codes {
                cols.entry(column(c.0)).or_default().push(c);
            }
            assert!(cols.len() > 1);
            for (_, mut v) in cols {
                let mut nodes = Vec::new();
                build_nodes(&mut v, 0, column_level, &mut nodes);
                for (k, idx) in nodes {
                    by_key.entry((k.l, k.x, k.y, k.z)).or_default().extend(idx);
                }
            }
            let mut expect: BTreeMap<(i32, i32, i32, i32), Vec<u32>> = BTreeMap::new();
            for (k, idx) in whole {
                expect.entry((k.l, k.x, k.y, k.z)).or_default().extend(idx);
            }
            for v in by_key.values_mut().chain(expect.values_mut()) {
                v.sort_unstable();
            }
            assert_eq!(by_key, expect, "column level {column_level}");
            assert!(expect.keys().any(|k| k.0 as u32 > column_level), "deeper nodes exist");
        }
    }

    #[test]
    fn morton_keys_round_trip() {
        let cell = [0b1011u32 << (BITS - 4), 0b0110 << (BITS - 4), 0b1110 << (BITS - 4)];
        let code = morton(cell);
        let k = key_at(code, 4);
        assert_eq!((k.l, k.x, k.y, k.z), (4, 0b1011, 0b0110, 0b1110));
        assert_eq!(key_at(code, 0), VoxelKey::ROOT);
        let k1 = key_at(code, 1);
        assert_eq!((k1.x, k1.y, k1.z), (1, 0, 1));
    }

    #[test]
    fn a_node_keeps_one_point_per_cell_and_passes_the_rest_down() {
        // Three points in one deepest cell region of the root's first cell,
        // one far away: the root keeps two (one per occupied cell).
        let same = morton([0, 0, 0]);
        let far = morton([(1 << BITS) - 1; 3]);
        let mut v = vec![(same, 0), (same + 1, 1), (same + 2, 2), (far, 3)];
        let mut out = Vec::new();
        build_nodes(&mut v, 0, 0, &mut out);
        assert_eq!(out[0].0, VoxelKey::ROOT);
        assert_eq!(out[0].1, vec![0, 3]);
        let total: usize = out.iter().map(|(_, i)| i.len()).sum();
        assert_eq!(total, 4);
        // Every point sits in a node whose cube holds it.
        for (key, idx) in &out {
            for &i in idx {
                let code = [same, same + 1, same + 2, far][i as usize];
                assert_eq!(key_at(code, key.l as u32), *key);
            }
        }
    }
}
