// Shared helpers for the cloud tests (included with `mod`).
#![allow(dead_code)]

use std::path::PathBuf;

pub fn assets() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../assets")
}

pub fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("bto-core-cloud-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// A LAS file built byte by byte from the ASPRS specification (independent
/// of the `las` crate's writer). Versions 1.0–1.3 use point format 0 or 2
/// (RGB); 1.4 uses point format 6.
pub struct LasFixture {
    pub minor: u8,
    pub format: u8,
    pub scale: [f64; 3],
    pub offset: [f64; 3],
    /// Integer coordinates as stored, class, intensity, return number.
    pub points: Vec<([i32; 3], u8, u16, u8)>,
    /// Point count written in the header (defaults to the real count).
    pub claimed: Option<u64>,
}

impl LasFixture {
    pub fn new(minor: u8, format: u8, points: Vec<([i32; 3], u8, u16, u8)>) -> Self {
        Self { minor, format, scale: [0.001; 3], offset: [85_000.0, 447_000.0, 0.0], points, claimed: None }
    }

    pub fn coords(&self, i: usize) -> [f64; 3] {
        let p = self.points[i].0;
        [0, 1, 2].map(|k| p[k] as f64 * self.scale[k] + self.offset[k])
    }

    pub fn bytes(&self) -> Vec<u8> {
        let header_size: u16 = match self.minor {
            0..=2 => 227,
            3 => 235,
            _ => 375,
        };
        let record_len: u16 = match self.format {
            0 => 20,
            2 => 26,
            6 => 30,
            f => panic!("fixture format {f}"),
        };
        let n = self.claimed.unwrap_or(self.points.len() as u64);
        let mut b = Vec::new();
        b.extend_from_slice(b"LASF");
        b.extend_from_slice(&0u16.to_le_bytes()); // file source id
        b.extend_from_slice(&(if self.minor >= 4 { 16u16 } else { 0 }).to_le_bytes()); // global encoding (WKT bit for 1.4)
        b.extend_from_slice(&[0u8; 16]); // GUID
        b.push(1);
        b.push(self.minor);
        let mut name = [0u8; 32];
        name[..7].copy_from_slice(b"fixture");
        b.extend_from_slice(&name);
        b.extend_from_slice(&name);
        b.extend_from_slice(&1u16.to_le_bytes());
        b.extend_from_slice(&2024u16.to_le_bytes());
        b.extend_from_slice(&header_size.to_le_bytes());
        b.extend_from_slice(&(header_size as u32).to_le_bytes()); // offset to points (no VLRs)
        b.extend_from_slice(&0u32.to_le_bytes()); // VLR count
        b.push(self.format);
        b.extend_from_slice(&record_len.to_le_bytes());
        let legacy = if self.format >= 6 { 0u32 } else { n as u32 };
        b.extend_from_slice(&legacy.to_le_bytes());
        for _ in 0..5 {
            b.extend_from_slice(&0u32.to_le_bytes());
        }
        for s in self.scale {
            b.extend_from_slice(&s.to_le_bytes());
        }
        for o in self.offset {
            b.extend_from_slice(&o.to_le_bytes());
        }
        let mut min = [f64::INFINITY; 3];
        let mut max = [f64::NEG_INFINITY; 3];
        for i in 0..self.points.len() {
            let c = self.coords(i);
            for k in 0..3 {
                min[k] = min[k].min(c[k]);
                max[k] = max[k].max(c[k]);
            }
        }
        for k in 0..3 {
            b.extend_from_slice(&max[k].to_le_bytes());
            b.extend_from_slice(&min[k].to_le_bytes());
        }
        if self.minor >= 3 {
            b.extend_from_slice(&0u64.to_le_bytes()); // waveform start
        }
        if self.minor >= 4 {
            b.extend_from_slice(&0u64.to_le_bytes()); // EVLR start
            b.extend_from_slice(&0u32.to_le_bytes()); // EVLR count
            b.extend_from_slice(&n.to_le_bytes());
            for _ in 0..15 {
                b.extend_from_slice(&0u64.to_le_bytes());
            }
        }
        assert_eq!(b.len(), header_size as usize);
        for (xyz, class, intensity, ret) in &self.points {
            for v in xyz {
                b.extend_from_slice(&v.to_le_bytes());
            }
            b.extend_from_slice(&intensity.to_le_bytes());
            if self.format == 6 {
                b.push((ret & 0x0f) | (1 << 4)); // return number, 1 return
                b.push(0); // flags
                b.push(*class);
                b.push(0); // user data
                b.extend_from_slice(&0i16.to_le_bytes()); // scan angle
                b.extend_from_slice(&0u16.to_le_bytes()); // point source
                b.extend_from_slice(&0f64.to_le_bytes()); // gps time
            } else {
                b.push((ret & 0x07) | (1 << 3));
                b.push(*class);
                b.push(0); // scan angle rank
                b.push(0); // user data
                b.extend_from_slice(&0u16.to_le_bytes()); // point source
                if self.format == 2 {
                    for c in [1000u16, 2000, 3000] {
                        b.extend_from_slice(&c.to_le_bytes());
                    }
                }
            }
        }
        b
    }
}

/// A few points with a scan line: many points share one y coordinate.
pub fn sample_points() -> Vec<([i32; 3], u8, u16, u8)> {
    let mut v = Vec::new();
    for i in 0..200 {
        v.push(([i * 250, 1_000, 5_000], 2, 100 + i as u16, 1)); // scan line, y constant
    }
    v.push(([-12_345, 67_890, -1_500], 6, 7, 2));
    v.push(([99_999, -5_000, 25_000], 1, 9, 1));
    v
}

/// Re-encode an uncompressed LAS 1.0–1.3 file (formats 0–5, no VLRs, as the
/// fixture writes them) as a point-wise LAZ file, the older LAStools layout:
/// a LASzip VLR whose compressor field is 1 and one arithmetic-coded stream
/// of all points, with no chunk table. The laz crate has no writer for it,
/// so this uses its record compressor directly.
pub fn pointwise_laz(plain: &[u8]) -> Vec<u8> {
    use laz::record::RecordCompressor;
    let u16_at = |i: usize| u16::from_le_bytes([plain[i], plain[i + 1]]);
    let u32_at = |i: usize| u32::from_le_bytes(plain[i..i + 4].try_into().unwrap());
    let offset = u32_at(96) as usize;
    let format = plain[104];
    let record_len = u16_at(105) as usize;
    assert_eq!(u32_at(100), 0, "fixture files have no VLRs");
    let base_len = match format {
        0 => 20,
        1 => 28,
        2 => 26,
        3 => 34,
        f => panic!("format {f}"),
    };
    let items = laz::LazItemRecordBuilder::default_for_point_format_id(format, (record_len - base_len) as u16).unwrap();
    let vlr = laz::LazVlr::from_laz_items(items);
    let mut vlr_data = Vec::new();
    vlr.write_to(&mut vlr_data).unwrap();
    vlr_data[0..2].copy_from_slice(&1u16.to_le_bytes()); // compressor: point-wise
    let mut out = plain[..offset].to_vec();
    out[104] = format | 0x80;
    out[100..104].copy_from_slice(&1u32.to_le_bytes());
    let new_offset = (offset + 54 + vlr_data.len()) as u32;
    out[96..100].copy_from_slice(&new_offset.to_le_bytes());
    out.extend_from_slice(&0u16.to_le_bytes()); // reserved
    let mut user = [0u8; 16];
    user[..laz::LazVlr::USER_ID.len()].copy_from_slice(laz::LazVlr::USER_ID.as_bytes());
    out.extend_from_slice(&user);
    out.extend_from_slice(&laz::LazVlr::RECORD_ID.to_le_bytes());
    out.extend_from_slice(&(vlr_data.len() as u16).to_le_bytes());
    out.extend_from_slice(&[0u8; 32]);
    out.extend_from_slice(&vlr_data);
    let mut stream = std::io::Cursor::new(Vec::new());
    {
        let mut c = laz::record::SequentialPointRecordCompressor::new(&mut stream);
        c.set_fields_from(vlr.items()).unwrap();
        for rec in plain[offset..].chunks_exact(record_len) {
            c.compress_next(rec).unwrap();
        }
        c.done().unwrap();
    }
    out.extend_from_slice(&stream.into_inner());
    out
}
