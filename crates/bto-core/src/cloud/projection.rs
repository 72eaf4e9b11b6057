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

    /// The WKT text, if any.
    pub fn wkt_text(&self) -> Option<String> {
        let d = self.record(Self::WKT)?;
        let t = String::from_utf8_lossy(d).trim_end_matches('\0').trim().to_string();
        (!t.is_empty()).then_some(t)
    }
}
