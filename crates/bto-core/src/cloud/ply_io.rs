//! PLY (ascii, binary little- and big-endian) through `ply-rs-bw`.
//!
//! Vertices need `x`, `y`, `z` (any numeric type). Colours (`red`, `green`,
//! `blue`), `intensity`/`scalar_intensity` and `classification`/
//! `scalar_classification` are kept; every other property is ignored.

use std::io::{BufRead, Write};
use std::path::Path;

use ply_rs_bw::parser::{Parser, Reader};
use ply_rs_bw::ply::{
    Addable, DefaultElement, ElementDef, Encoding, Ply, Property, PropertyAccess, PropertyAccessResult, PropertyDef,
    PropertyType, ScalarType,
};
use ply_rs_bw::writer::Writer;

use super::point_cloud::{Attributes, CloudError, PointCloud};
use super::units::{FileCoords, Frame, Units, UnitsOverride};
use crate::geom::Point;

/// One vertex as read; which fields were present is tracked per field.
#[derive(Debug, Clone, Copy)]
struct Vertex {
    xyz: [f64; 3],
    seen: u8, // bit 0..2: x, y, z
    rgb: [u16; 3],
    has_rgb: bool,
    intensity: Option<u16>,
    class: Option<u8>,
}

fn as_f64(p: &Property) -> Option<f64> {
    Some(match *p {
        Property::Char(v) => v as f64,
        Property::UChar(v) => v as f64,
        Property::Short(v) => v as f64,
        Property::UShort(v) => v as f64,
        Property::Int(v) => v as f64,
        Property::UInt(v) => v as f64,
        Property::Float(v) => v as f64,
        Property::Double(v) => v,
        _ => return None,
    })
}

impl PropertyAccess for Vertex {
    fn new() -> Self {
        Vertex { xyz: [0.0; 3], seen: 0, rgb: [0; 3], has_rgb: false, intensity: None, class: None }
    }

    fn set_property(&mut self, key: &str, property: Property) -> PropertyAccessResult {
        let Some(v) = as_f64(&property) else {
            return PropertyAccessResult::Ignored;
        };
        let colour = |v: f64, p: &Property| -> u16 {
            match p {
                Property::UChar(_) | Property::Char(_) => (v.clamp(0.0, 255.0) as u16) * 257,
                Property::Float(_) | Property::Double(_) if v <= 1.0 => (v.clamp(0.0, 1.0) * 65535.0) as u16,
                _ => v.clamp(0.0, 65535.0) as u16,
            }
        };
        match key {
            "x" => {
                self.xyz[0] = v;
                self.seen |= 1;
            }
            "y" => {
                self.xyz[1] = v;
                self.seen |= 2;
            }
            "z" => {
                self.xyz[2] = v;
                self.seen |= 4;
            }
            "red" | "r" => {
                self.rgb[0] = colour(v, &property);
                self.has_rgb = true;
            }
            "green" | "g" => self.rgb[1] = colour(v, &property),
            "blue" | "b" => self.rgb[2] = colour(v, &property),
            "intensity" | "scalar_intensity" | "scalar_Intensity" => {
                self.intensity = Some(v.clamp(0.0, 65535.0) as u16)
            }
            "classification" | "scalar_classification" | "scalar_Classification" => {
                self.class = Some(v.clamp(0.0, 255.0) as u8)
            }
            _ => return PropertyAccessResult::Ignored,
        }
        PropertyAccessResult::Set
    }
}

/// Read a PLY file: metres, unless a `units` comment (as bto-sim writes)
/// says otherwise.
pub fn read_ply(path: &Path) -> Result<PointCloud, CloudError> {
    read_ply_in(path, &UnitsOverride::default())
}

/// [`read_ply`] with the user's word on the units.
pub fn read_ply_in(path: &Path, units: &UnitsOverride) -> Result<PointCloud, CloudError> {
    let name = path.display().to_string();
    let file = std::fs::File::open(path).map_err(|source| CloudError::Io { path: name.clone(), source })?;
    read_ply_from(&mut std::io::BufReader::new(file), &name, units)
}

pub(crate) fn read_ply_from<R: BufRead>(read: R, name: &str, units: &UnitsOverride) -> Result<PointCloud, CloudError> {
    let err = |reason: String| CloudError::Ply { path: name.to_string(), reason };
    let mut reader = Reader::new(read);
    let vparser = Parser::<Vertex>::new();
    let header = vparser.read_header(&mut reader).map_err(|e| err(e.to_string()))?;
    let mut vertices: Option<Vec<Vertex>> = None;
    for element in header.elements.values() {
        if element.name == "vertex" {
            let required = ["x", "y", "z"];
            for r in required {
                if !element.properties.contains_key(r) {
                    return Err(err(format!("the vertex element has no '{r}' property")));
                }
            }
            let v = vparser
                .read_payload_for_element(&mut reader, element, &header)
                .map_err(|e| err(format!("vertex data: {e} (does the header's vertex count match the data?)")))?;
            vertices = Some(v);
        } else {
            // Faces, edges, …: read past them (required for the vertex data
            // that may follow), keep nothing.
            let other = Parser::<DefaultElement>::new();
            other
                .read_payload_for_element(&mut reader, element, &header)
                .map_err(|e| err(format!("element '{}': {e}", element.name)))?;
        }
    }
    let vertices = vertices.ok_or_else(|| err("no 'vertex' element".into()))?;
    if vertices.is_empty() {
        return Err(CloudError::Empty { path: name.to_string() });
    }
    if let Some((i, _)) = vertices.iter().enumerate().find(|(_, v)| v.seen != 7) {
        return Err(err(format!("vertex {i} lacks a coordinate")));
    }
    let attributes = Attributes {
        classification: vertices
            .iter()
            .all(|v| v.class.is_some())
            .then(|| vertices.iter().map(|v| v.class.unwrap_or(0)).collect()),
        intensity: vertices
            .iter()
            .all(|v| v.intensity.is_some())
            .then(|| vertices.iter().map(|v| v.intensity.unwrap_or(0)).collect()),
        rgb: vertices.iter().all(|v| v.has_rgb).then(|| vertices.iter().map(|v| v.rgb).collect()),
        return_number: None,
    };
    let len = vertices.len();
    let units = units_of_comments(&header.comments).unwrap_or(Units::METRES).overridden(units);
    PointCloud::from_file_coords_in(name, vertices.iter().map(|v| v.xyz), len, attributes, units)
}

/// The comment bto-sim writes to state a PLY file's units (PLY has no
/// coordinate system): `units <horizontal>,<vertical>`.
const UNITS_COMMENT: &str = "units ";

fn units_of_comments(comments: &[String]) -> Option<Units> {
    let text = comments.iter().find_map(|c| c.trim().strip_prefix(UNITS_COMMENT))?;
    let o = UnitsOverride::parse(text).ok()?;
    Some(Units { horizontal: o.horizontal?, vertical: o.vertical?, source: super::units::UnitSource::PlyComment })
}

/// The comment stating `units` (none for metres, PLY's usual reading).
fn units_comment(units: &Units) -> Option<String> {
    (!units.is_metres()).then(|| format!("{UNITS_COMMENT}{},{}", units.horizontal.name(), units.vertical.name()))
}

fn scalar(name: &str, t: ScalarType) -> PropertyDef {
    PropertyDef::new(name.to_string(), PropertyType::Scalar(t))
}

fn write_default_ply(path: &Path, ply: &mut Ply<DefaultElement>) -> Result<(), CloudError> {
    let name = path.display().to_string();
    let werr = |e: std::io::Error| CloudError::Write { path: name.clone(), reason: e.to_string() };
    let file = std::fs::File::create(path).map_err(&werr)?;
    let mut out = std::io::BufWriter::new(file);
    Writer::new().write_ply(&mut out, ply).map_err(&werr)?;
    out.flush().map_err(&werr)
}

fn vertex_def(with_class: bool) -> ElementDef {
    let mut v = ElementDef::new("vertex".to_string());
    for k in ["x", "y", "z"] {
        v.properties.add(scalar(k, ScalarType::Double));
    }
    if with_class {
        v.properties.add(scalar("classification", ScalarType::UChar));
    }
    v
}

/// A vertex at local point `p` (metres), written in file coordinates.
fn vertex(p: &Point, frame: &Frame) -> DefaultElement {
    let [x, y, z] = frame.to_file([p.x, p.y, p.z]);
    let mut e = DefaultElement::new();
    e.insert("x".to_string(), Property::Double(x));
    e.insert("y".to_string(), Property::Double(y));
    e.insert("z".to_string(), Property::Double(z));
    e
}

/// A polyline as PLY: vertices (file coordinates and units of `to`,
/// double) and `edge` elements joining consecutive vertices (CloudCompare
/// and MeshLab read it).
pub fn write_ply_polyline(path: &Path, points: &[Point], to: impl Into<FileCoords>) -> Result<(), CloudError> {
    let like: FileCoords = to.into();
    let mut ply = Ply::<DefaultElement>::new();
    ply.header.encoding = Encoding::Ascii;
    ply.header.comments.push("bto-sim path".to_string());
    ply.header.comments.extend(units_comment(&like.units));
    let frame = like.frame();
    ply.header.elements.add(vertex_def(false));
    let mut edge = ElementDef::new("edge".to_string());
    edge.properties.add(scalar("vertex1", ScalarType::Int));
    edge.properties.add(scalar("vertex2", ScalarType::Int));
    ply.header.elements.add(edge);
    ply.payload.insert("vertex".to_string(), points.iter().map(|p| vertex(p, &frame)).collect());
    let edges = (1..points.len())
        .map(|i| {
            let mut e = DefaultElement::new();
            e.insert("vertex1".to_string(), Property::Int(i as i32 - 1));
            e.insert("vertex2".to_string(), Property::Int(i as i32));
            e
        })
        .collect();
    ply.payload.insert("edge".to_string(), edges);
    write_default_ply(path, &mut ply)
}

/// A point cloud as binary little-endian PLY, in file coordinates.
pub fn write_ply_cloud(path: &Path, cloud: &PointCloud) -> Result<(), CloudError> {
    let mut ply = Ply::<DefaultElement>::new();
    ply.header.encoding = Encoding::BinaryLittleEndian;
    ply.header.comments.extend(units_comment(&cloud.units));
    let frame = cloud.frame();
    let class = cloud.attributes.classification.as_ref();
    ply.header.elements.add(vertex_def(class.is_some()));
    let verts = cloud
        .points
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let mut e = vertex(&Point::new(p[0] as f64, p[1] as f64, p[2] as f64), &frame);
            if let Some(c) = class {
                e.insert("classification".to_string(), Property::UChar(c[i]));
            }
            e
        })
        .collect();
    ply.payload.insert("vertex".to_string(), verts);
    write_default_ply(path, &mut ply)
}
