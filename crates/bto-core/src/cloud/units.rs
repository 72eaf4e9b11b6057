//! Linear units of a cloud's coordinate system, and the frame that turns
//! file coordinates into the local planning frame (metres).
//!
//! Many state and county LiDAR deliveries are in international feet
//! (0.3048 m) or US survey feet (1200/3937 m). The unit comes from the
//! file — GeoTIFF keys `ProjLinearUnitsGeoKey` (3076, with the
//! user-defined size in 3077) and `VerticalUnitsGeoKey` (4099, falling back
//! to the horizontal unit), or a WKT's `UNIT` / `LENGTHUNIT`, compound
//! systems included — or from the user (`--units`, scenario `units`), and
//! is taken as metres when nothing says otherwise. Points are scaled to
//! metres as they are read: `local = (file − origin) × metres_per_unit`, so
//! everything from the planner to the physics works in metres, while what a
//! user types or reads back stays in the file's own units.
//!
//! EPSG codes are not looked up: a file that names its system only by code
//! (no unit key, no WKT) is taken as metres, and [`Units::note`] says so.

use std::fmt;

use serde::{Serialize, Serializer};

use super::projection::Projection;

/// A linear unit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LinearUnit {
    Metre,
    /// International foot, 0.3048 m exactly.
    Foot,
    /// US survey foot, 1200/3937 m.
    UsFoot,
    /// Any other length, in metres per unit.
    Other(f64),
}

/// 1200/3937: the US survey foot in metres.
pub const US_FOOT: f64 = 1200.0 / 3937.0;

impl LinearUnit {
    /// Metres per unit.
    pub fn metres(self) -> f64 {
        match self {
            Self::Metre => 1.0,
            Self::Foot => 0.3048,
            Self::UsFoot => US_FOOT,
            Self::Other(m) => m,
        }
    }

    /// The unit of this many metres per unit (metre and both feet
    /// recognised to 1e-9 relative); `None` unless finite and positive.
    pub fn from_metres(m: f64) -> Option<Self> {
        if !(m.is_finite() && m > 0.0) {
            return None;
        }
        let near = |x: f64| ((m - x) / x).abs() < 1e-9;
        Some(if near(1.0) {
            Self::Metre
        } else if near(0.3048) {
            Self::Foot
        } else if near(US_FOOT) {
            Self::UsFoot
        } else {
            Self::Other(m)
        })
    }

    /// EPSG unit-of-measure codes (GeoTIFF keys use them).
    pub fn from_epsg(code: u16) -> Option<Self> {
        match code {
            9001 => Some(Self::Metre),
            9002 => Some(Self::Foot),
            9003 => Some(Self::UsFoot),
            9036 => Some(Self::Other(1000.0)),
            9005 => Some(Self::Other(0.9144)),
            9030 => Some(Self::Other(1852.0)),
            _ => None,
        }
    }

    /// The EPSG code of metre and both feet.
    pub fn epsg(self) -> Option<u16> {
        match self {
            Self::Metre => Some(9001),
            Self::Foot => Some(9002),
            Self::UsFoot => Some(9003),
            Self::Other(_) => None,
        }
    }

    /// `metre`, `foot`, `us-foot` (and their usual spellings).
    pub fn parse(text: &str) -> Option<Self> {
        match text.trim().to_ascii_lowercase().replace(['_', ' '], "-").as_str() {
            "metre" | "meter" | "metres" | "meters" | "m" => Some(Self::Metre),
            "foot" | "feet" | "ft" | "international-foot" | "intl-foot" => Some(Self::Foot),
            "us-foot" | "us-feet" | "us-survey-foot" | "survey-foot" | "ftus" | "us-ft" => Some(Self::UsFoot),
            _ => None,
        }
    }

    /// The name used in reports and WKT.
    pub fn name(self) -> String {
        match self {
            Self::Metre => "metre".into(),
            Self::Foot => "foot".into(),
            Self::UsFoot => "us-foot".into(),
            Self::Other(m) => format!("{m} m"),
        }
    }

    /// A short label for positions in this unit (m, ft, ftUS).
    pub fn symbol(self) -> String {
        match self {
            Self::Metre => "m".into(),
            Self::Foot => "ft".into(),
            Self::UsFoot => "ftUS".into(),
            Self::Other(m) => format!("×{m} m"),
        }
    }
}

impl fmt::Display for LinearUnit {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.name())
    }
}

impl Serialize for LinearUnit {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&self.name())
    }
}

/// Where a cloud's units came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum UnitSource {
    /// GeoTIFF keys 3076 / 3077 / 4099.
    GeotiffKey,
    /// A WKT coordinate system.
    Wkt,
    /// `--units` or the scenario's `units`.
    Option,
    /// The `units` comment bto-sim writes into PLY files.
    PlyComment,
    /// Nothing said: metres.
    None,
}

impl UnitSource {
    /// The name in reports.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::GeotiffKey => "geotiff-key",
            Self::Wkt => "wkt",
            Self::Option => "option",
            Self::PlyComment => "ply-comment",
            Self::None => "none",
        }
    }

    pub fn describe(self) -> &'static str {
        match self {
            Self::GeotiffKey => "GeoTIFF key",
            Self::Wkt => "WKT",
            Self::Option => "option",
            Self::PlyComment => "PLY comment",
            Self::None => "none, taken as metres",
        }
    }
}

/// The horizontal and vertical unit of a cloud, and where they came from.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Units {
    pub horizontal: LinearUnit,
    pub vertical: LinearUnit,
    pub source: UnitSource,
}

impl Default for Units {
    fn default() -> Self {
        Self::METRES
    }
}

impl Units {
    /// Metres, because nothing said otherwise.
    pub const METRES: Units =
        Units { horizontal: LinearUnit::Metre, vertical: LinearUnit::Metre, source: UnitSource::None };

    /// Metres per file unit along x, y, z.
    pub fn scale(&self) -> [f64; 3] {
        let (h, v) = (self.horizontal.metres(), self.vertical.metres());
        [h, h, v]
    }

    pub fn is_metres(&self) -> bool {
        self.horizontal == LinearUnit::Metre && self.vertical == LinearUnit::Metre
    }

    /// "foot", or "foot horizontal, metre vertical".
    pub fn name(&self) -> String {
        if self.horizontal == self.vertical {
            self.horizontal.name()
        } else {
            format!("{} horizontal, {} vertical", self.horizontal, self.vertical)
        }
    }

    /// A label for positions: "ft", or "ft / m" when z differs.
    pub fn symbol(&self) -> String {
        if self.horizontal == self.vertical {
            self.horizontal.symbol()
        } else {
            format!("{} / {}", self.horizontal.symbol(), self.vertical.symbol())
        }
    }

    /// One line for `analyze` and the panel: the unit and its source.
    pub fn note(&self) -> String {
        format!("{} (source: {})", self.name(), self.source.describe())
    }

    /// These units with the parts an override names replaced.
    pub fn overridden(self, o: &UnitsOverride) -> Units {
        if o.horizontal.is_none() && o.vertical.is_none() {
            return self;
        }
        Units {
            horizontal: o.horizontal.unwrap_or(self.horizontal),
            vertical: o.vertical.unwrap_or(self.vertical),
            source: UnitSource::Option,
        }
    }
}

/// What the user says about the units: `--units foot` (both axes) or
/// `--units foot,metre` (horizontal, vertical). Empty: the file decides.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct UnitsOverride {
    pub horizontal: Option<LinearUnit>,
    pub vertical: Option<LinearUnit>,
}

/// A units text that names no unit the tool knows.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("units '{0}': expected metre, foot or us-foot, or horizontal,vertical (e.g. us-foot,metre)")]
pub struct UnknownUnits(pub String);

impl UnitsOverride {
    /// Parse `H` or `H,V` (metre, foot, us-foot).
    pub fn parse(text: &str) -> Result<Self, UnknownUnits> {
        let bad = || UnknownUnits(text.to_string());
        let parts: Vec<&str> = text.split(',').collect();
        let unit = |s: &str| LinearUnit::parse(s).ok_or_else(bad);
        match parts.as_slice() {
            [h] => {
                let u = unit(h)?;
                Ok(Self { horizontal: Some(u), vertical: Some(u) })
            }
            [h, v] => Ok(Self { horizontal: Some(unit(h)?), vertical: Some(unit(v)?) }),
            _ => Err(bad()),
        }
    }

    pub fn is_empty(&self) -> bool {
        self.horizontal.is_none() && self.vertical.is_none()
    }
}

/// File coordinates ↔ the local planning frame in metres:
/// `local = (file − origin) × scale`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    /// File coordinates of the local origin.
    pub origin: [f64; 3],
    /// Metres per file unit along x, y, z.
    pub scale: [f64; 3],
}

impl Frame {
    pub fn new(origin: [f64; 3], units: &Units) -> Self {
        Self { origin, scale: units.scale() }
    }

    /// The origin for a cloud whose smallest file coordinates are `min`:
    /// on a whole metre of each axis, so that the same place written in
    /// metres or in feet gets the same local frame (a value within 1e-6 m
    /// of a whole metre counts as on it: feet times 0.3048 is not exact).
    pub fn origin_for(min: [f64; 3], scale: [f64; 3]) -> [f64; 3] {
        [0, 1, 2].map(|k| {
            let m = min[k] * scale[k];
            let m = if (m - m.round()).abs() < 1e-6 { m.round() } else { m };
            m.floor() / scale[k]
        })
    }

    pub fn to_local(&self, p: [f64; 3]) -> [f64; 3] {
        [0, 1, 2].map(|k| (p[k] - self.origin[k]) * self.scale[k])
    }

    pub fn to_file(&self, p: [f64; 3]) -> [f64; 3] {
        [0, 1, 2].map(|k| p[k] / self.scale[k] + self.origin[k])
    }
}

impl From<[f64; 3]> for Frame {
    /// A frame in metres with this origin.
    fn from(origin: [f64; 3]) -> Self {
        Self { origin, scale: [1.0; 3] }
    }
}

/// Where written points go: a cloud's local frame, units and
/// coordinate-system records.
#[derive(Debug, Clone, Default)]
pub struct FileCoords {
    pub origin: [f64; 3],
    pub units: Units,
    pub projection: Projection,
}

impl FileCoords {
    pub fn frame(&self) -> Frame {
        Frame::new(self.origin, &self.units)
    }
}

impl From<[f64; 3]> for FileCoords {
    /// Metres, no coordinate system, this origin.
    fn from(origin: [f64; 3]) -> Self {
        Self { origin, ..Default::default() }
    }
}

/// The units GeoTIFF keys state (`keys`: the GeoKeyDirectory VLR 34735,
/// `doubles`: the GeoDoubleParams VLR 34736), or `None` if they state none.
pub fn units_of_geotiff(keys: &[u8], doubles: Option<&[u8]>) -> Option<Units> {
    let double_at = |i: usize| -> Option<f64> {
        let d = doubles?;
        let b = d.get(8 * i..8 * i + 8)?;
        Some(f64::from_le_bytes(b.try_into().ok()?))
    };
    let mut linear: Option<u16> = None;
    let mut linear_size: Option<f64> = None;
    let mut vertical: Option<u16> = None;
    for e in super::projection::geotiff_entries(keys) {
        match (e[0], e[1]) {
            (3076, 0) => linear = Some(e[3]),
            (3077, 34736) => linear_size = double_at(usize::from(e[3])),
            (4099, 0) => vertical = Some(e[3]),
            _ => {}
        }
    }
    let unit = |code: u16| -> Option<LinearUnit> {
        if code == 32767 { linear_size.and_then(LinearUnit::from_metres) } else { LinearUnit::from_epsg(code) }
    };
    let horizontal = linear.and_then(unit);
    let vertical = vertical.and_then(unit);
    if horizontal.is_none() && vertical.is_none() {
        return None;
    }
    let h = horizontal.unwrap_or(LinearUnit::Metre);
    Some(Units { horizontal: h, vertical: vertical.unwrap_or(h), source: UnitSource::GeotiffKey })
}

/// GeoTIFF key directory (and double parameters, for a unit other than
/// metre and feet) stating `units` for a projected system whose code is
/// `epsg` (user-defined when `None`).
pub fn geotiff_keys_for(units: &Units, epsg: Option<u16>) -> (Vec<u8>, Option<Vec<u8>>) {
    let mut entries: Vec<[u16; 4]> = vec![[1024, 0, 1, 1]]; // GTModelTypeGeoKey: projected
    entries.push([3072, 0, 1, epsg.unwrap_or(32767)]);
    let mut doubles = Vec::new();
    let mut code = |u: LinearUnit, size_key: Option<u16>| -> (u16, Option<[u16; 4]>) {
        match u.epsg() {
            Some(c) => (c, None),
            None => {
                doubles.push(u.metres());
                (32767, size_key.map(|k| [k, 34736, 1, (doubles.len() - 1) as u16]))
            }
        }
    };
    let (h, h_size) = code(units.horizontal, Some(3077));
    entries.push([3076, 0, 1, h]);
    entries.extend(h_size);
    if units.vertical != units.horizontal {
        // GeoTIFF has no size key for a user-defined vertical unit.
        let (v, _) = code(units.vertical, None);
        entries.push([4099, 0, 1, v]);
    }
    entries.sort_by_key(|e| e[0]);
    let mut w: Vec<u16> = vec![1, 1, 0, entries.len() as u16];
    w.extend(entries.iter().flatten());
    let keys = w.iter().flat_map(|v| v.to_le_bytes()).collect();
    let doubles = (!doubles.is_empty()).then(|| doubles.iter().flat_map(|d| d.to_le_bytes()).collect());
    (keys, doubles)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn geotiff_keys_round_trip_every_unit() {
        for (h, v) in [
            (LinearUnit::Foot, LinearUnit::Foot),
            (LinearUnit::UsFoot, LinearUnit::Metre),
            (LinearUnit::Other(0.2), LinearUnit::Other(0.2)),
            (LinearUnit::Metre, LinearUnit::Metre),
        ] {
            let units = Units { horizontal: h, vertical: v, source: UnitSource::GeotiffKey };
            let (keys, doubles) = geotiff_keys_for(&units, None);
            assert_eq!(units_of_geotiff(&keys, doubles.as_deref()), Some(units), "{h} / {v}");
        }
        // Keys naming only a code state no unit.
        let w: Vec<u8> = [1u16, 1, 0, 1, 3072, 0, 1, 2229].iter().flat_map(|v| v.to_le_bytes()).collect();
        assert_eq!(units_of_geotiff(&w, None), None);
    }

    #[test]
    fn override_and_frame() {
        let o = UnitsOverride::parse("us-foot,metre").unwrap();
        let u = Units::METRES.overridden(&o);
        assert_eq!((u.horizontal, u.vertical, u.source), (LinearUnit::UsFoot, LinearUnit::Metre, UnitSource::Option));
        assert!(UnitsOverride::parse("furlong").is_err());
        let feet = Units { horizontal: LinearUnit::Foot, vertical: LinearUnit::Foot, source: UnitSource::Wkt };
        let min = [1000.0 / 0.3048 + 0.01, 2000.0 / 0.3048, 3.0 / 0.3048];
        let origin = Frame::origin_for(min, feet.scale());
        let f = Frame::new(origin, &feet);
        let local = f.to_local(min);
        assert!(local.iter().all(|v| (0.0..1.0).contains(v)), "{local:?}");
        assert!((origin[0] * 0.3048 - 1000.0).abs() < 1e-9 || (origin[0] * 0.3048 - 999.0).abs() < 1e-9);
        let back = f.to_file(local);
        assert!((0..3).all(|k| (back[k] - min[k]).abs() < 1e-9));
    }
}
