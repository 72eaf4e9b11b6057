//! LAS 1.0–1.4 and LAZ through the `las` crate.

use std::io::{Read, Seek, SeekFrom};
use std::path::Path;

use las::{Builder, Point as LasPoint, Reader, Transform, Vector, Writer};

use super::point_cloud::{Attributes, CloudError, PointCloud, ProgressFn};
use super::projection::Projection;
use super::units::{FileCoords, Frame, Units, UnitsOverride};
use crate::geom::Point;

const BATCH: u64 = 1 << 20;
const BATCH_BYTES: u64 = 32 << 20;

/// Read a LAS/LAZ file in the units it states.
pub fn read_las(path: &Path, progress: Option<ProgressFn<'_>>) -> Result<PointCloud, CloudError> {
    read_las_in(path, &UnitsOverride::default(), progress)
}

/// [`read_las`] with the user's word on the units.
pub fn read_las_in(
    path: &Path,
    units: &UnitsOverride,
    progress: Option<ProgressFn<'_>>,
) -> Result<PointCloud, CloudError> {
    let name = path.display().to_string();
    let file = std::fs::File::open(path).map_err(|source| CloudError::Io { path: name.clone(), source })?;
    read_las_from(std::io::BufReader::with_capacity(1 << 20, file), &name, units, progress)
}

/// The coordinate-system records among a file's VLRs.
pub(crate) fn projection_of(vlrs: &[RawVlr]) -> Projection {
    let ids = [Projection::GEOTIFF_KEYS, Projection::GEOTIFF_DOUBLES, Projection::GEOTIFF_ASCII, Projection::WKT];
    Projection {
        records: vlrs
            .iter()
            .filter(|v| v.user == "LASF_Projection" && ids.contains(&v.record_id))
            .map(|v| (v.record_id, v.data.clone()))
            .collect(),
    }
}

/// A file's coordinate-system records and the units to read it in.
pub(crate) fn file_units(vlrs: &[RawVlr], units: &UnitsOverride) -> FileUnits {
    let projection = projection_of(vlrs);
    let stated = projection.units().unwrap_or(Units::METRES);
    FileUnits { units: stated.overridden(units), projection }
}

/// The public-header fields that size the point data (LAS 1.0–1.4).
struct HeaderFields {
    minor: u8,
    offset: u64,
    /// Point data format byte, compression bits included.
    format: u8,
    record_len: usize,
    /// The 1.4 64-bit count when set, else the legacy 32-bit one.
    count: u64,
}

impl HeaderFields {
    /// `h` holds at least the first 227 bytes of the file.
    fn parse(h: &[u8]) -> Self {
        let u16_at = |i: usize| u16::from_le_bytes([h[i], h[i + 1]]);
        let u32_at = |i: usize| u32::from_le_bytes([h[i], h[i + 1], h[i + 2], h[i + 3]]);
        let (major, minor) = (h[24], h[25]);
        let mut count = u64::from(u32_at(107));
        if major == 1 && minor >= 4 && h.len() >= 255 {
            let c = u64::from_le_bytes(h[247..255].try_into().expect("8 bytes"));
            if c > 0 {
                count = c;
            }
        }
        Self { minor, offset: u64::from(u32_at(96)), format: h[104], record_len: usize::from(u16_at(105)), count }
    }
}

/// Check the header fields that size everything else before the `las`
/// crate sees them: a corrupt count or record length must give an error,
/// not an overflow or a huge allocation. Returns the bytes after the point
/// data offset: a bound on what an uncompressed file can hold.
fn precheck<R: Read + Seek>(read: &mut R, name: &str) -> Result<u64, CloudError> {
    let bad = |reason: String| CloudError::Las { path: name.to_string(), reason };
    let io = |e: std::io::Error| bad(e.to_string());
    let file_len = read.seek(SeekFrom::End(0)).map_err(io)?;
    read.seek(SeekFrom::Start(0)).map_err(io)?;
    let mut h = vec![0u8; 375.min(file_len as usize)];
    read.read_exact(&mut h).map_err(io)?;
    read.seek(SeekFrom::Start(0)).map_err(io)?;
    if h.len() < 227 || &h[..4] != b"LASF" {
        return Err(bad("no LASF signature or a header shorter than 227 bytes".into()));
    }
    let HeaderFields { offset, format, record_len, count, .. } = HeaderFields::parse(&h);
    let record_len = record_len as u64;
    if record_len == 0 {
        return Err(bad("the point record length is 0".into()));
    }
    let compressed = format & 0xC0 != 0;
    let Some(bytes) = count.checked_mul(record_len).and_then(|b| b.checked_add(offset)) else {
        return Err(bad(format!("the header claims an impossible {count} points")));
    };
    if !compressed && bytes > file_len {
        let found = file_len.saturating_sub(offset) / record_len;
        return Err(CloudError::Truncated { path: name.to_string(), claimed: count, found });
    }
    // LAZ compresses by at most ~50x; more than 1000x is a corrupt count.
    if compressed && count.saturating_mul(record_len) / 1000 > file_len {
        return Err(bad(format!("the header claims {count} points, far more than a {file_len}-byte file can hold")));
    }
    Ok(file_len.saturating_sub(offset))
}

pub(crate) fn read_las_from<R: Read + Seek + Send + Sync + 'static>(
    mut read: R,
    name: &str,
    units: &UnitsOverride,
    progress: Option<ProgressFn<'_>>,
) -> Result<PointCloud, CloudError> {
    let data_bytes = precheck(&mut read, name)?;
    let vlrs = read_vlrs(&mut read, name)?;
    let frame = file_units(&vlrs, units);
    // Point-wise LAZ (older LAStools output) is valid but neither of the
    // laz crate's decompressors takes it: decode it here, sequentially, to
    // an uncompressed copy that takes the usual path.
    if let Some(plain) = guarded(name, || pointwise_to_plain(&mut read, &vlrs, name))? {
        let data_bytes = plain.len() as u64;
        return guarded(name, || read_checked(std::io::Cursor::new(plain), name, data_bytes, frame, progress));
    }
    guarded(name, || read_checked(read, name, data_bytes, frame, progress))
}

/// The units a file is read in, and its coordinate-system records.
pub(crate) struct FileUnits {
    pub units: Units,
    pub projection: Projection,
}

/// The las and laz crates can still panic on corrupt input they do not
/// validate: turn that into an error, without Rust's panic message on
/// stderr (the hook is silenced for this call only, then restored).
pub(crate) fn guarded<T>(name: &str, f: impl FnOnce() -> Result<T, CloudError>) -> Result<T, CloudError> {
    static HOOK: std::sync::Mutex<()> = std::sync::Mutex::new(());
    let _one_at_a_time = HOOK.lock().unwrap_or_else(|e| e.into_inner());
    let previous = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(f));
    std::panic::set_hook(previous);
    match r {
        Ok(r) => r,
        Err(_) => Err(CloudError::Las { path: name.to_string(), reason: "corrupt header or point data".into() }),
    }
}

/// A variable-length record as stored.
pub(crate) struct RawVlr {
    pub user: String,
    pub record_id: u16,
    pub data: Vec<u8>,
}

/// The VLRs after the header (not the LAS 1.4 extended ones), read without
/// the las crate so that files it refuses can still be inspected. Leaves
/// `read` at the start.
pub(crate) fn read_vlrs<R: Read + Seek>(read: &mut R, name: &str) -> Result<Vec<RawVlr>, CloudError> {
    let bad = |reason: String| CloudError::Las { path: name.to_string(), reason };
    let io = |e: std::io::Error| bad(e.to_string());
    read.seek(SeekFrom::Start(0)).map_err(io)?;
    let mut h = [0u8; 104];
    read.read_exact(&mut h).map_err(|_| bad("header shorter than 104 bytes".into()))?;
    if &h[..4] != b"LASF" {
        return Err(bad("no LASF signature".into()));
    }
    let header_size = u64::from(u16::from_le_bytes([h[94], h[95]]));
    let offset = u64::from(u32::from_le_bytes(h[96..100].try_into().expect("4 bytes")));
    let n_vlrs = u32::from_le_bytes(h[100..104].try_into().expect("4 bytes"));
    let mut out = Vec::new();
    let mut pos = header_size;
    for _ in 0..n_vlrs.min(10_000) {
        if pos + 54 > offset {
            break;
        }
        read.seek(SeekFrom::Start(pos)).map_err(io)?;
        let mut vh = [0u8; 54];
        if read.read_exact(&mut vh).is_err() {
            break;
        }
        let user = String::from_utf8_lossy(&vh[2..18]).trim_end_matches('\0').to_string();
        let record_id = u16::from_le_bytes([vh[18], vh[19]]);
        let len = u64::from(u16::from_le_bytes([vh[20], vh[21]]));
        let mut data = vec![0u8; len as usize];
        if read.read_exact(&mut data).is_err() {
            break;
        }
        out.push(RawVlr { user, record_id, data });
        pos += 54 + len;
    }
    read.seek(SeekFrom::Start(0)).map_err(io)?;
    Ok(out)
}

/// The LASzip VLR's compressor field: 1 = point-wise (one arithmetic-coded
/// stream, no chunk table), 2 = point-wise chunked, 3 = layered chunked.
const COMPRESSOR_POINTWISE: u16 = 1;

/// For a point-wise LAZ file: the same file uncompressed, in memory (header
/// and VLRs copied, the compression bits cleared, EVLRs dropped). `None` for
/// every other file.
fn pointwise_to_plain<R: Read + Seek>(
    read: &mut R,
    vlrs: &[RawVlr],
    name: &str,
) -> Result<Option<Vec<u8>>, CloudError> {
    let bad = |reason: String| CloudError::Las { path: name.to_string(), reason };
    let io = |e: std::io::Error| bad(e.to_string());
    read.seek(SeekFrom::Start(0)).map_err(io)?;
    // `precheck` has seen at least 227 header bytes.
    let mut h = Vec::with_capacity(375);
    (&mut *read).take(375).read_to_end(&mut h).map_err(io)?;
    let HeaderFields { minor, offset, format, record_len, count } = HeaderFields::parse(&h);
    if format & 0xC0 == 0 {
        read.seek(SeekFrom::Start(0)).map_err(io)?;
        return Ok(None);
    }
    let laszip = vlrs.iter().find(|v| v.user == laz::LazVlr::USER_ID && v.record_id == laz::LazVlr::RECORD_ID);
    read.seek(SeekFrom::Start(0)).map_err(io)?;
    let Some(RawVlr { data, .. }) = laszip else { return Ok(None) };
    if data.len() < 2 || u16::from_le_bytes([data[0], data[1]]) != COMPRESSOR_POINTWISE {
        return Ok(None);
    }
    let vlr = laz::LazVlr::read_from(&data[..]).map_err(|e| bad(format!("bad LASzip VLR: {e}")))?;
    if vlr.items().iter().any(|i| i.version() > 2) {
        return Err(bad("point-wise LAZ with layered (LAS 1.4) items is not a valid LASzip file".into()));
    }
    let item_len: usize = vlr.items().iter().map(|i| usize::from(i.size())).sum();
    if item_len != record_len {
        return Err(bad(format!("the LASzip items hold {item_len} bytes per point, the header says {record_len}")));
    }
    // Copy header and VLRs, mark the points uncompressed, drop EVLRs.
    let mut out = vec![0u8; offset as usize];
    read.read_exact(&mut out).map_err(io)?;
    out[104] = format & 0x3F;
    if minor >= 4 && out.len() >= 247 {
        out[235..243].fill(0);
        out[243..247].fill(0);
    }
    let plain_bytes = count.checked_mul(record_len as u64).ok_or_else(|| bad("impossible point count".into()))?;
    out.try_reserve(plain_bytes.min(1 << 34) as usize).map_err(|e| bad(e.to_string()))?;
    use laz::record::RecordDecompressor;
    let mut dec = laz::record::SequentialPointRecordDecompressor::new(&mut *read);
    dec.set_fields_from(vlr.items()).map_err(|e| bad(e.to_string()))?;
    let mut buf = vec![0u8; record_len];
    for found in 0..count {
        if dec.decompress_next(&mut buf).is_err() {
            return Err(CloudError::Truncated { path: name.to_string(), claimed: count, found });
        }
        out.extend_from_slice(&buf);
    }
    Ok(Some(out))
}

/// Points (local f32) and attributes as the LAS readers collect them.
pub(crate) struct Columns {
    pub points: Vec<[f32; 3]>,
    pub class: Vec<u8>,
    pub intensity: Vec<u16>,
    pub ret: Vec<u8>,
    pub rgb: Option<Vec<[u16; 3]>>,
    /// Index of the first point collected here among all kept points (for
    /// error messages when several collectors share a file).
    first_index: u64,
}

impl Columns {
    pub(crate) fn new(has_rgb: bool, capacity: usize) -> Self {
        Self {
            points: Vec::with_capacity(capacity),
            class: Vec::with_capacity(capacity),
            intensity: Vec::with_capacity(capacity),
            ret: Vec::with_capacity(capacity),
            rgb: has_rgb.then(|| Vec::with_capacity(capacity)),
            first_index: 0,
        }
    }

    /// Append the points of `data` that `keep` marks (all without it), in
    /// `frame` (metres). Non-finite or far-off coordinates are errors
    /// naming `name` and the point's index among those kept.
    pub(crate) fn append(
        &mut self,
        data: &las::PointData,
        keep: Option<&[bool]>,
        frame: Frame,
        name: &str,
    ) -> Result<(), CloudError> {
        let (origin, scale) = (frame.origin, frame.scale);
        let kept = |i: usize| keep.is_none_or(|k| k[i]);
        // Every LAS point format starts with X, Y, Z as little-endian i32:
        // read the three in one pass over the records (the crate's column
        // iterators take one pass each and are not inlined across crates),
        // scaled exactly as `Transform::direct` does.
        let t = data.transforms();
        let (tx, ty, tz) = (t.x, t.y, t.z);
        for (i, rec) in data.raw_bytes().chunks_exact(data.record_len().max(12)).enumerate() {
            if !kept(i) {
                continue;
            }
            let raw = |o: usize| f64::from(i32::from_le_bytes([rec[o], rec[o + 1], rec[o + 2], rec[o + 3]]));
            let (x, y, z) =
                (tx.scale * raw(0) + tx.offset, ty.scale * raw(4) + ty.offset, tz.scale * raw(8) + tz.offset);
            if !(x.is_finite() && y.is_finite() && z.is_finite()) {
                let index = self.first_index + self.points.len() as u64;
                return Err(CloudError::NonFinite { path: name.to_string(), index, x, y, z });
            }
            let local = [(x - origin[0]) * scale[0], (y - origin[1]) * scale[1], (z - origin[2]) * scale[2]];
            if local.iter().any(|d| d.abs() > super::point_cloud::MAX_LOCAL) {
                return Err(CloudError::Extent {
                    path: name.to_string(),
                    index: self.first_index + self.points.len() as u64,
                });
            }
            self.points.push(local.map(|d| d as f32));
        }
        fn pick<T>(it: impl Iterator<Item = T>, keep: Option<&[bool]>) -> impl Iterator<Item = T> {
            it.enumerate().filter(move |(i, _)| keep.is_none_or(|k| k[*i])).map(|(_, v)| v)
        }
        self.class.extend(pick(data.classification(), keep));
        self.intensity.extend(pick(data.intensity(), keep));
        self.ret.extend(pick(data.return_number(), keep));
        if let (Some(v), Some(c)) = (self.rgb.as_mut(), data.rgb()) {
            v.extend(pick(c, keep).map(|(r, g, b)| [r, g, b]));
        }
        Ok(())
    }

    /// Empty, keeping the capacity.
    fn clear(&mut self) {
        self.points.clear();
        self.class.clear();
        self.intensity.clear();
        self.ret.clear();
        if let Some(v) = self.rgb.as_mut() {
            v.clear();
        }
    }

    /// A copy of another collector's columns after these.
    pub(crate) fn extend_from(&mut self, other: &Columns) {
        self.points.extend_from_slice(&other.points);
        self.class.extend_from_slice(&other.class);
        self.intensity.extend_from_slice(&other.intensity);
        self.ret.extend_from_slice(&other.ret);
        if let (Some(a), Some(b)) = (self.rgb.as_mut(), other.rgb.as_ref()) {
            a.extend_from_slice(b);
        }
    }

    pub(crate) fn into_cloud(self, origin: [f64; 3], file: FileUnits) -> PointCloud {
        let attributes = Attributes {
            classification: Some(self.class),
            intensity: Some(self.intensity),
            rgb: self.rgb,
            return_number: Some(self.ret),
        };
        PointCloud {
            origin,
            points: self.points,
            attributes,
            units: file.units,
            projection: file.projection,
            region: None,
        }
    }
}

/// `data_bytes`: an upper bound of the point data's size in the file.
fn read_checked<R: Read + Seek + Send + Sync + 'static>(
    read: R,
    name: &str,
    data_bytes: u64,
    file: FileUnits,
    progress: Option<ProgressFn<'_>>,
) -> Result<PointCloud, CloudError> {
    let scale = file.units.scale();
    let las_err = |e: las::Error| CloudError::Las { path: name.to_string(), reason: e.to_string() };
    let mut reader = Reader::new(read)
        .map_err(|e| if ends_early(&e) { CloudError::EndsEarly { path: name.to_string() } } else { las_err(e) })?;
    let claimed = reader.header().number_of_points();
    if claimed == 0 {
        return Err(CloudError::Empty { path: name.to_string() });
    }
    let has_rgb = reader.header().point_format().has_color;
    // Read in batches of at most 32 MiB whatever the header says the record
    // length is, so a corrupt header cannot ask for a huge allocation.
    let record_len = u64::from(reader.header().point_format().len()).max(1);
    let batch_points = (BATCH_BYTES / record_len).clamp(1, BATCH);
    // The local origin: the header's minimum corner (whole metres), so
    // points go straight to f32 without an f64 copy of the cloud. A header
    // with garbage bounds falls back to the first point.
    let hb = reader.header().bounds();
    let mut origin = Frame::origin_for([hb.min.x, hb.min.y, hb.min.z], scale);
    let mut origin_set = origin.iter().all(|v| v.is_finite() && v.abs() < 1e12);
    // Never trust the header for allocation: reserve what the file can
    // really hold uncompressed (a compressed file: one batch), and grow
    // as points really arrive.
    let reserve = if reader.header().point_format().is_compressed {
        claimed.min(BATCH)
    } else {
        claimed.min(data_bytes / record_len)
    };
    let mut cols = Columns::new(has_rgb, reserve as usize);
    // Batches are read in order, a group of one per core at a time, and the
    // group is converted to local f32 columns on every core (the conversion
    // costs more than reading, even than parallel LAZ decoding).
    let group_size = crate::par::threads_for(usize::MAX, 1);
    // Record buffers and converted columns, reused from group to group (a
    // fresh 32 MiB buffer per batch costs as much in page faults as the
    // conversion itself).
    let mut buffers: Vec<las::PointData> =
        (0..group_size).map(|_| las::PointDataBuilder::new().for_header(reader.header()).build()).collect();
    let mut parts: Vec<Columns> = (0..group_size).map(|_| Columns::new(has_rgb, 0)).collect();
    let mut read_so_far = 0u64;
    while read_so_far < claimed {
        let mut filled = 0;
        let mut queued = read_so_far;
        // What ends the file early, reported after the points before it.
        let mut stop: Option<CloudError> = None;
        while filled < group_size && queued < claimed {
            let n = (claimed - queued).min(batch_points);
            let got = match reader.fill_points(n, &mut buffers[filled]) {
                Ok(got) => got,
                Err(e) => {
                    stop = Some(if ends_early(&e) {
                        CloudError::Truncated { path: name.to_string(), claimed, found: queued }
                    } else {
                        las_err(e)
                    });
                    break;
                }
            };
            if got > 0 {
                filled += 1;
            }
            queued += got;
            if got < n {
                stop = Some(CloudError::Truncated { path: name.to_string(), claimed, found: queued });
                break;
            }
        }
        let group = &buffers[..filled];
        // A header whose bounds lie far from the data gives no origin: the
        // first point does.
        if cols.points.is_empty()
            && let Some(first) = group.first()
            && let (Some(x), Some(y), Some(z)) = (first.x().next(), first.y().next(), first.z().next())
            && (!origin_set || [x - origin[0], y - origin[1], z - origin[2]].iter().any(|d| d.abs() > 1e5))
            && [x, y, z].iter().all(|v| v.is_finite())
        {
            origin = Frame::origin_for([x, y, z], scale);
            origin_set = true;
        }
        convert_group(&mut cols, group, &mut parts[..filled], Frame { origin, scale }, name)?;
        read_so_far = queued;
        if let Some(cb) = progress {
            cb(read_so_far as f64 / claimed as f64);
        }
        if let Some(e) = stop {
            return Err(e);
        }
    }
    Ok(cols.into_cloud(origin, file))
}

/// Did reading stop at the end of the file (a truncated file)?
fn ends_early(e: &las::Error) -> bool {
    let io = match e {
        las::Error::Io(io) | las::Error::LasZipError(laz::LasZipError::IoError(io)) => Some(io),
        _ => None,
    };
    io.is_some_and(|io| io.kind() == std::io::ErrorKind::UnexpectedEof)
}

/// Append the batches of `group`, in order, converted on one thread each
/// (into `parts`, one per batch, whose capacity is kept); the first error
/// in point order wins.
fn convert_group(
    cols: &mut Columns,
    group: &[las::PointData],
    parts: &mut [Columns],
    frame: Frame,
    name: &str,
) -> Result<(), CloudError> {
    if let [one] = group {
        return cols.append(one, None, frame, name);
    }
    let mut first = cols.first_index + cols.points.len() as u64;
    for (part, batch) in parts.iter_mut().zip(group) {
        part.clear();
        part.first_index = first;
        first += batch.len() as u64;
    }
    let done: Vec<Result<(), CloudError>> = std::thread::scope(|s| {
        let handles: Vec<_> = parts
            .iter_mut()
            .zip(group)
            .map(|(part, batch)| s.spawn(move || part.append(batch, None, frame, name)))
            .collect();
        handles.into_iter().map(|h| h.join().expect("a conversion thread panicked")).collect()
    });
    for (part, r) in parts.iter().zip(done) {
        r?;
        cols.extend_from(part);
    }
    Ok(())
}

/// LAS ≤ 1.3's overlap class.
const OVERLAP_CLASS: u8 = 12;

/// Write points given in the planning frame (metres) as LAS/LAZ (by
/// extension) in the file coordinates and units of `to`, with its
/// coordinate-system records (LAS 1.4 when they are WKT, else 1.2; GeoTIFF
/// keys stating the units when `to` has units other than metres but no
/// records), quantised to a millimetre whatever the unit.
pub fn write_las_points(
    path: &Path,
    points: &[Point],
    to: impl Into<FileCoords>,
    classification: Option<&[u8]>,
    intensity: Option<&[u16]>,
) -> Result<(), CloudError> {
    let name = path.display().to_string();
    let werr = |e: las::Error| CloudError::Write { path: name.clone(), reason: e.to_string() };
    let mut like: FileCoords = to.into();
    if like.projection.is_empty() && !like.units.is_metres() {
        like.projection = Projection::geotiff_for(&like.units, None);
    }
    let wkt = like.projection.record(Projection::WKT).is_some();
    let mut builder = Builder::from((1, if wkt { 4 } else { 2 }));
    builder.point_format = las::point::Format::new(0).map_err(&werr)?;
    let compress = path.extension().and_then(|e| e.to_str()).is_some_and(|e| e.eq_ignore_ascii_case("laz"));
    builder.point_format.is_compressed = compress;
    builder.generating_software = "bto-sim".into();
    builder.has_wkt_crs = wkt;
    let (origin, metres) = (like.origin, like.units.scale());
    let t = |k: usize| Transform { scale: 0.001 / metres[k], offset: origin[k] };
    builder.transforms = Vector { x: t(0), y: t(1), z: t(2) };
    builder.vlrs = projection_vlrs(&like.projection);
    let header = builder.into_header().map_err(&werr)?;
    let mut writer = Writer::from_path(path, header).map_err(&werr)?;
    let frame = like.frame();
    for (i, p) in points.iter().enumerate() {
        let [x, y, z] = frame.to_file([p.x, p.y, p.z]);
        // LAS ≤ 1.3's class 12 ("overlap") is a flag to the las crate,
        // which writes it back as class 12 in point format 0.
        let class = classification.map_or(1, |c| c[i]);
        let is_overlap = class == OVERLAP_CLASS;
        let pt = LasPoint {
            x,
            y,
            z,
            is_overlap,
            classification: las::point::Classification::new(if is_overlap { 1 } else { class }).map_err(&werr)?,
            intensity: intensity.map_or(0, |v| v[i]),
            return_number: 1,
            number_of_returns: 1,
            ..Default::default()
        };
        writer.write_point(pt).map_err(&werr)?;
    }
    writer.close().map_err(&werr)?;
    Ok(())
}

/// The coordinate-system records as las VLRs.
pub(crate) fn projection_vlrs(p: &Projection) -> Vec<las::Vlr> {
    p.records
        .iter()
        .map(|(id, data)| las::Vlr {
            user_id: "LASF_Projection".into(),
            record_id: *id,
            description: match *id {
                Projection::WKT => "OGC WKT",
                Projection::GEOTIFF_KEYS => "GeoKeyDirectoryTag",
                Projection::GEOTIFF_DOUBLES => "GeoDoubleParamsTag",
                _ => "GeoAsciiParamsTag",
            }
            .into(),
            data: data.clone(),
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicUsize, Ordering};

    /// A panic inside the guarded call becomes an error and prints nothing
    /// (our hook is not called); the previous hook is back afterwards.
    #[test]
    fn guarded_panics_are_errors_without_a_panic_message() {
        static CALLS: AtomicUsize = AtomicUsize::new(0);
        let before = std::panic::take_hook();
        std::panic::set_hook(Box::new(|_| {
            CALLS.fetch_add(1, Ordering::SeqCst);
        }));
        let r: Result<(), CloudError> = guarded("x.laz", || panic!("inside the las crate"));
        assert!(matches!(r, Err(CloudError::Las { ref path, .. }) if path == "x.laz"));
        assert_eq!(CALLS.load(Ordering::SeqCst), 0, "the panic message was printed");
        let _ = std::panic::catch_unwind(|| panic!("outside"));
        assert_eq!(CALLS.load(Ordering::SeqCst), 1, "the previous hook was not restored");
        std::panic::set_hook(before);
    }
}
