//! A file's coordinate-system records, as read (kept for the files written).

/// The coordinate-system records of a LAS/LAZ file (`LASF_Projection`
/// VLRs), carried to the files written from it.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Projection {
    /// (record id, data): 34735 GeoTIFF keys, 34736 doubles, 34737 ASCII
    /// parameters, 2112 WKT.
    pub records: Vec<(u16, Vec<u8>)>,
}

impl Projection {
    pub const GEOTIFF_KEYS: u16 = 34735;
    pub const GEOTIFF_DOUBLES: u16 = 34736;
    pub const GEOTIFF_ASCII: u16 = 34737;
    pub const WKT: u16 = 2112;

    pub fn record(&self, id: u16) -> Option<&[u8]> {
        self.records.iter().find(|(k, _)| *k == id).map(|(_, d)| d.as_slice())
    }

    pub fn is_empty(&self) -> bool {
        self.records.is_empty()
    }

    /// A WKT coordinate system.
    pub fn from_wkt(text: &str) -> Self {
        let mut data = text.as_bytes().to_vec();
        data.push(0);
        Self { records: vec![(Self::WKT, data)] }
    }

    /// The GeoTIFF key directory's entries, `[key, location, count,
    /// value]` each (after its 4-value header); empty without keys.
    pub fn geotiff_entries(&self) -> Vec<[u16; 4]> {
        self.record(Self::GEOTIFF_KEYS).map(geotiff_entries).unwrap_or_default()
    }

    /// The WKT text, if any.
    pub fn wkt_text(&self) -> Option<String> {
        let d = self.record(Self::WKT)?;
        let t = String::from_utf8_lossy(d).trim_end_matches('\0').trim().to_string();
        (!t.is_empty()).then_some(t)
    }
}

/// A GeoTIFF key directory's entries: `[key, location, count, value]`
/// each, after the directory's 4-value header.
pub fn geotiff_entries(keys: &[u8]) -> Vec<[u16; 4]> {
    let w: Vec<u16> = keys.chunks_exact(2).map(|c| u16::from_le_bytes([c[0], c[1]])).collect();
    w.get(4..).unwrap_or(&[]).chunks_exact(4).map(|e| [e[0], e[1], e[2], e[3]]).collect()
}

/// Every EPSG code a WKT 1 (`AUTHORITY["EPSG","28992"]`) or WKT 2
/// (`ID["EPSG",28992]`) text names, in the order they stand (the last is
/// the outermost system's).
pub fn wkt_epsg_codes(wkt: &str) -> Vec<u32> {
    let mut at: Vec<(usize, u32)> = [r#"AUTHORITY["EPSG",""#, r#"ID["EPSG","#]
        .iter()
        .flat_map(|tag| wkt.match_indices(tag).map(move |(i, _)| i + tag.len()))
        .filter_map(|i| {
            let d: String = wkt[i..].trim_start_matches('"').chars().take_while(char::is_ascii_digit).collect();
            d.parse().ok().map(|c| (i, c))
        })
        .collect();
    at.sort_unstable();
    at.into_iter().map(|(_, c)| c).collect()
}
