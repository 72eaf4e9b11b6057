//! The units a file's coordinate-system records state, and records that
//! state them: a small WKT 1 / WKT 2 reader (`UNIT`, `LENGTHUNIT`,
//! compound systems), the WKT written for generated clouds, and
//! [`Projection`]'s units (GeoTIFF keys first, then the WKT).

use super::projection::Projection;
use super::units::{LinearUnit, UnitSource, Units, geotiff_keys_for, units_of_geotiff};

/// A WKT node: `KEYWORD[arg, …]`; strings and numbers are leaves.
#[derive(Debug, Clone, PartialEq)]
#[allow(dead_code)] // texts and bare words are parsed only to be skipped
enum Wkt {
    Node(String, Vec<Wkt>),
    Text(String),
    Number(f64),
    Word(String),
}

/// A small WKT 1 / WKT 2 parser (brackets `[]` or `()`); `None` if the
/// text is not WKT.
fn parse_wkt(text: &str) -> Option<Wkt> {
    let chars: Vec<char> = text.chars().collect();
    let mut i = 0;
    let node = parse_item(&chars, &mut i, 0)?;
    matches!(node, Wkt::Node(..)).then_some(node)
}

fn skip_ws(c: &[char], i: &mut usize) {
    while *i < c.len() && c[*i].is_whitespace() {
        *i += 1;
    }
}

fn parse_item(c: &[char], i: &mut usize, depth: usize) -> Option<Wkt> {
    if depth > 64 {
        return None;
    }
    skip_ws(c, i);
    let ch = *c.get(*i)?;
    if ch == '"' {
        let mut s = String::new();
        *i += 1;
        loop {
            let ch = *c.get(*i)?;
            *i += 1;
            if ch == '"' {
                // A doubled quote is a quote inside the text.
                if c.get(*i) == Some(&'"') {
                    s.push('"');
                    *i += 1;
                    continue;
                }
                return Some(Wkt::Text(s));
            }
            s.push(ch);
        }
    }
    let start = *i;
    while *i < c.len() && !matches!(c[*i], '[' | ']' | '(' | ')' | ',' | '"') && !c[*i].is_whitespace() {
        *i += 1;
    }
    let word: String = c[start..*i].iter().collect();
    if word.is_empty() {
        return None;
    }
    skip_ws(c, i);
    if matches!(c.get(*i), Some('[') | Some('(')) {
        *i += 1;
        let mut args = Vec::new();
        loop {
            skip_ws(c, i);
            if matches!(c.get(*i), Some(']') | Some(')')) {
                *i += 1;
                break;
            }
            args.push(parse_item(c, i, depth + 1)?);
            skip_ws(c, i);
            match c.get(*i) {
                Some(',') => *i += 1,
                Some(']') | Some(')') => {
                    *i += 1;
                    break;
                }
                _ => return None,
            }
        }
        return Some(Wkt::Node(word.to_ascii_uppercase(), args));
    }
    Some(word.parse::<f64>().map_or(Wkt::Word(word), Wkt::Number))
}

const HORIZONTAL: &[&str] = &["PROJCS", "PROJCRS", "PROJECTEDCRS", "LOCAL_CS", "ENGCRS", "ENGINEERINGCRS"];
const VERTICAL: &[&str] = &["VERT_CS", "VERTCRS", "VERTICALCRS"];
const COMPOUND: &[&str] = &["COMPD_CS", "COMPOUNDCRS"];

/// The length unit a coordinate system states for its own axes: a direct
/// `UNIT`/`LENGTHUNIT` child, else one inside its `CS`/`AXIS` children.
/// Nested systems (a WKT 2 base geographic system, its ellipsoid's
/// `LENGTHUNIT`, a WKT 1 `GEOGCS`) are not looked into.
fn own_length_unit(node: &Wkt) -> Option<LinearUnit> {
    let Wkt::Node(_, args) = node else { return None };
    let unit_of = |n: &Wkt| -> Option<LinearUnit> {
        if let Wkt::Node(k, a) = n
            && (k == "UNIT" || k == "LENGTHUNIT")
            && let Some(Wkt::Number(m)) = a.get(1)
        {
            return LinearUnit::from_metres(*m);
        }
        None
    };
    if let Some(u) = args.iter().find_map(unit_of) {
        return Some(u);
    }
    args.iter().find_map(|a| match a {
        Wkt::Node(k, inner) if k == "AXIS" || k == "CS" => inner.iter().find_map(unit_of),
        _ => None,
    })
}

/// The units a WKT coordinate system states, or `None` if it states no
/// length unit (or is not WKT).
pub fn units_of_wkt(text: &str) -> Option<Units> {
    let root = parse_wkt(text)?;
    let Wkt::Node(key, args) = &root else { return None };
    let (horizontal, vertical) = if COMPOUND.contains(&key.as_str()) {
        let find = |kinds: &[&str]| {
            args.iter().find(|a| matches!(a, Wkt::Node(k, _) if kinds.contains(&k.as_str()))).and_then(own_length_unit)
        };
        (find(HORIZONTAL), find(VERTICAL))
    } else if HORIZONTAL.contains(&key.as_str()) {
        (own_length_unit(&root), None)
    } else if VERTICAL.contains(&key.as_str()) {
        (None, own_length_unit(&root))
    } else {
        (None, None)
    };
    if horizontal.is_none() && vertical.is_none() {
        return None;
    }
    let h = horizontal.unwrap_or(LinearUnit::Metre);
    Some(Units { horizontal: h, vertical: vertical.unwrap_or(h), source: UnitSource::Wkt })
}

/// A WKT 1 text that carries only units (a local system): for outputs
/// that must state their units but cannot carry the source's GeoTIFF keys.
pub fn local_wkt_for(units: &Units, name: &str) -> String {
    let unit = |u: LinearUnit| format!("UNIT[\"{}\",{}]", u.name(), u.metres());
    let name = name.replace('"', "'");
    format!(
        "COMPD_CS[\"{name}\",LOCAL_CS[\"{name} (units only)\",LOCAL_DATUM[\"unknown\",32767],{},AXIS[\"X\",EAST],AXIS[\"Y\",NORTH]],VERT_CS[\"unknown\",VERT_DATUM[\"unknown\",2005],{},AXIS[\"Up\",UP]]]",
        unit(units.horizontal),
        unit(units.vertical)
    )
}

/// A WKT 1 compound system — a Lambert conformal conic projection and a
/// vertical system, in `units` — for generated clouds that state their
/// units the way US county deliveries do.
pub fn projected_wkt_for(units: &Units, name: &str) -> String {
    let unit = |u: LinearUnit| format!("UNIT[\"{}\",{}]", u.name(), u.metres());
    let name = name.replace('"', "'");
    format!(
        concat!(
            "COMPD_CS[\"{name} + height\",PROJCS[\"{name}\",GEOGCS[\"NAD83\",DATUM[\"North_American_Datum_1983\",",
            "SPHEROID[\"GRS 1980\",6378137,298.257222101]],PRIMEM[\"Greenwich\",0],UNIT[\"degree\",0.0174532925199433]],",
            "PROJECTION[\"Lambert_Conformal_Conic_2SP\"],PARAMETER[\"standard_parallel_1\",41.7],",
            "PARAMETER[\"standard_parallel_2\",40.4333333333333],PARAMETER[\"latitude_of_origin\",39.6666666666667],",
            "PARAMETER[\"central_meridian\",-82.5],PARAMETER[\"false_easting\",600000],PARAMETER[\"false_northing\",0],",
            "{},AXIS[\"X\",EAST],AXIS[\"Y\",NORTH]],VERT_CS[\"NAVD88 height\",VERT_DATUM[\"North American Vertical Datum 1988\",2005],",
            "{},AXIS[\"Up\",UP]]]"
        ),
        unit(units.horizontal),
        unit(units.vertical),
        name = name
    )
}

impl Projection {
    /// GeoTIFF keys stating `units` (and the EPSG code of the projected
    /// system, if known).
    pub fn geotiff_for(units: &Units, epsg: Option<u16>) -> Self {
        let (keys, doubles) = geotiff_keys_for(units, epsg);
        let mut records = vec![(Self::GEOTIFF_KEYS, keys)];
        records.extend(doubles.map(|d| (Self::GEOTIFF_DOUBLES, d)));
        Self { records }
    }

    /// The units these records state: GeoTIFF keys first (as the
    /// coordinate-system check reads them), else the WKT.
    pub fn units(&self) -> Option<Units> {
        if let Some(keys) = self.record(Self::GEOTIFF_KEYS)
            && let Some(u) = units_of_geotiff(keys, self.record(Self::GEOTIFF_DOUBLES))
        {
            return Some(u);
        }
        units_of_wkt(&self.wkt_text()?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn units_from_wkt_1_projected_and_compound() {
        let ft = r#"PROJCS["NAD83 / Ohio North (ft)",GEOGCS["NAD83",DATUM["North_American_Datum_1983",SPHEROID["GRS 1980",6378137,298.257222101]],PRIMEM["Greenwich",0],UNIT["degree",0.0174532925199433]],PROJECTION["Lambert_Conformal_Conic_2SP"],UNIT["foot",0.3048,AUTHORITY["EPSG","9002"]],AXIS["X",EAST],AXIS["Y",NORTH]]"#;
        let u = units_of_wkt(ft).unwrap();
        assert_eq!((u.horizontal, u.vertical, u.source), (LinearUnit::Foot, LinearUnit::Foot, UnitSource::Wkt));
        let compound = format!(
            r#"COMPD_CS["x + NAVD88 height (ftUS)",{},VERT_CS["NAVD88 height (ftUS)",VERT_DATUM["North American Vertical Datum 1988",2005],UNIT["US survey foot",0.304800609601219]]]"#,
            ft.replace(r#"UNIT["foot",0.3048,AUTHORITY["EPSG","9002"]]"#, r#"UNIT["metre",1]"#)
        );
        let u = units_of_wkt(&compound).unwrap();
        assert_eq!((u.horizontal, u.vertical), (LinearUnit::Metre, LinearUnit::UsFoot));
    }

    #[test]
    fn units_from_wkt_2_skip_the_ellipsoid() {
        let wkt2 = r#"PROJCRS["NAD83(2011) / Texas Central (ftUS)",BASEGEOGCRS["NAD83(2011)",DATUM["NAD83 (National Spatial Reference System 2011)",ELLIPSOID["GRS 1980",6378137,298.257222101,LENGTHUNIT["metre",1]]],ANGLEUNIT["degree",0.0174532925199433]],CONVERSION["SPCS83 Texas Central zone (US survey foot)",METHOD["Lambert Conic Conformal (2SP)"]],CS[Cartesian,2],AXIS["easting (X)",east,ORDER[1],LENGTHUNIT["US survey foot",0.304800609601219]],AXIS["northing (Y)",north,ORDER[2],LENGTHUNIT["US survey foot",0.304800609601219]],ID["EPSG",6588]]"#;
        let u = units_of_wkt(wkt2).unwrap();
        assert_eq!((u.horizontal, u.vertical), (LinearUnit::UsFoot, LinearUnit::UsFoot));
        assert!(units_of_wkt("not wkt at all").is_none());
        assert!(units_of_wkt(r#"GEOGCS["WGS 84",UNIT["degree",0.0174532925199433]]"#).is_none());
    }

    #[test]
    fn written_wkt_states_its_units() {
        let u = Units { horizontal: LinearUnit::UsFoot, vertical: LinearUnit::Metre, source: UnitSource::Wkt };
        assert_eq!(units_of_wkt(&projected_wkt_for(&u, "city")), Some(u));
        assert_eq!(units_of_wkt(&local_wkt_for(&u, "EPSG:2229")), Some(u));
    }
}
