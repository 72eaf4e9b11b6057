//! LAS 1.0–1.4 and LAZ through the `las` crate.

use std::io::{Read, Seek};
use std::path::Path;

use las::{Builder, Point as LasPoint, Reader, Transform, Vector, Writer};

use super::{Attributes, CloudError, PointCloud, ProgressFn};
use crate::geom::Point;

const BATCH: u64 = 1 << 20;

pub fn read_las(path: &Path, progress: Option<ProgressFn<'_>>) -> Result<PointCloud, CloudError> {
    let name = path.display().to_string();
    let file = std::fs::File::open(path).map_err(|source| CloudError::Io { path: name.clone(), source })?;
    read_las_from(std::io::BufReader::new(file), &name, progress)
}

pub(crate) fn read_las_from<R: Read + Seek + Send + Sync + 'static>(
    read: R,
    name: &str,
    progress: Option<ProgressFn<'_>>,
) -> Result<PointCloud, CloudError> {
    let las_err = |e: las::Error| CloudError::Las { path: name.to_string(), reason: e.to_string() };
    let mut reader = Reader::new(read).map_err(las_err)?;
    let claimed = reader.header().number_of_points();
    if claimed == 0 {
        return Err(CloudError::Empty { path: name.to_string() });
    }
    let has_rgb = reader.header().point_format().has_color;
    // The local origin: the header's minimum corner (whole metres), so
    // points go straight to f32 without an f64 copy of the cloud. A header
    // with garbage bounds falls back to the first point.
    let hb = reader.header().bounds();
    let mut origin = [hb.min.x, hb.min.y, hb.min.z].map(f64::floor);
    let mut origin_set = origin.iter().all(|v| v.is_finite() && v.abs() < 1e12);
    // Never trust the header for allocation: grow as points really arrive.
    let hint = claimed.min(BATCH * 8) as usize;
    let mut points: Vec<[f32; 3]> = Vec::with_capacity(hint);
    let mut class = Vec::with_capacity(hint);
    let mut intensity = Vec::with_capacity(hint);
    let mut ret = Vec::with_capacity(hint);
    let mut rgb = if has_rgb { Some(Vec::with_capacity(hint)) } else { None };
    let mut read_so_far = 0u64;
    while read_so_far < claimed {
        let n = (claimed - read_so_far).min(BATCH);
        let batch = match reader.read_points(n) {
            Ok(b) => b,
            Err(e) => {
                let msg = e.to_string();
                if msg.contains("failed to fill whole buffer")
                    || msg.contains("UnexpectedEof")
                    || msg.contains("end of file")
                {
                    return Err(CloudError::Truncated { path: name.to_string(), claimed, found: read_so_far });
                }
                return Err(las_err(e));
            }
        };
        if batch.is_empty() {
            return Err(CloudError::Truncated { path: name.to_string(), claimed, found: read_so_far });
        }
        for ((x, y), z) in batch.x().zip(batch.y()).zip(batch.z()) {
            if !(x.is_finite() && y.is_finite() && z.is_finite()) {
                return Err(CloudError::NonFinite { path: name.to_string(), index: points.len() as u64, x, y, z });
            }
            if !origin_set {
                origin = [x, y, z].map(f64::floor);
                origin_set = true;
            }
            points.push([(x - origin[0]) as f32, (y - origin[1]) as f32, (z - origin[2]) as f32]);
        }
        class.extend(batch.classification());
        intensity.extend(batch.intensity());
        ret.extend(batch.return_number());
        if let (Some(v), Some(c)) = (rgb.as_mut(), batch.rgb()) {
            v.extend(c.map(|(r, g, b)| [r, g, b]));
        }
        read_so_far += batch.len() as u64;
        if let Some(cb) = progress {
            cb(read_so_far as f64 / claimed as f64);
        }
        if (batch.len() as u64) < n {
            return Err(CloudError::Truncated { path: name.to_string(), claimed, found: read_so_far });
        }
    }
    let attributes =
        Attributes { classification: Some(class), intensity: Some(intensity), rgb, return_number: Some(ret) };
    Ok(PointCloud { origin, points, attributes })
}

/// Write points given in the planning frame as LAS/LAZ (by extension) in
/// the file's coordinates (`origin` added), millimetre scale.
pub fn write_las_points(
    path: &Path,
    points: &[Point],
    origin: [f64; 3],
    classification: Option<&[u8]>,
    intensity: Option<&[u16]>,
) -> Result<(), CloudError> {
    let name = path.display().to_string();
    let werr = |e: las::Error| CloudError::Write { path: name.clone(), reason: e.to_string() };
    let mut builder = Builder::from((1, 2));
    builder.point_format = las::point::Format::new(0).map_err(&werr)?;
    let compress = path.extension().and_then(|e| e.to_str()).is_some_and(|e| e.eq_ignore_ascii_case("laz"));
    builder.point_format.is_compressed = compress;
    builder.generating_software = "bto-sim".into();
    let t = |o: f64| Transform { scale: 0.001, offset: o };
    builder.transforms = Vector { x: t(origin[0]), y: t(origin[1]), z: t(origin[2]) };
    let header = builder.into_header().map_err(&werr)?;
    let mut writer = Writer::from_path(path, header).map_err(&werr)?;
    for (i, p) in points.iter().enumerate() {
        let pt = LasPoint {
            x: p.x + origin[0],
            y: p.y + origin[1],
            z: p.z + origin[2],
            classification: las::point::Classification::new(classification.map_or(1, |c| c[i])).map_err(&werr)?,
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
