//! The ROS 2 messages a `ros2` recording holds, as serde structs that
//! serialise to CDR in their `.msg` field order, and their definitions
//! (Jazzy's `common_interfaces`, comments left out) from which each
//! channel's `ros2msg` schema is assembled with its dependencies.

use serde::{Deserialize, Serialize};

/// A `uint8[]` in one write: its length, then its bytes (a `Vec<u8>`
/// would go through serde one byte at a time; `cdr_encoding` writes a byte
/// string without its length).
fn octets<S: serde::Serializer>(v: &[u8], s: S) -> Result<S::Ok, S::Error> {
    use serde::ser::SerializeTuple;
    struct Raw<'a>(&'a [u8]);
    impl Serialize for Raw<'_> {
        fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
            s.serialize_bytes(self.0)
        }
    }
    let n = u32::try_from(v.len()).map_err(|_| serde::ser::Error::custom("a uint8[] over 4 GiB"))?;
    let mut t = s.serialize_tuple(2)?;
    t.serialize_element(&n)?;
    t.serialize_element(&Raw(v))?;
    t.end()
}

/// `builtin_interfaces/msg/Time` (and `Duration`: the same fields).
#[derive(Serialize, Deserialize, Debug, Clone, Copy, Default, PartialEq)]
pub struct Time {
    pub sec: i32,
    pub nanosec: u32,
}

impl Time {
    /// Simulated seconds (negative or NaN: 0).
    pub fn at(t: f64) -> Self {
        let ns = super::nanos(t);
        Self { sec: (ns / 1_000_000_000).min(i32::MAX as u64) as i32, nanosec: (ns % 1_000_000_000) as u32 }
    }
}

#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
pub struct Header {
    pub stamp: Time,
    pub frame_id: String,
}

impl Header {
    pub fn map(t: f64) -> Self {
        Self { stamp: Time::at(t), frame_id: super::MAP.into() }
    }
}

/// `geometry_msgs/msg/Point` and `Vector3` (the same fields).
#[derive(Serialize, Deserialize, Debug, Clone, Copy, Default, PartialEq)]
pub struct Xyz {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}

impl From<&bto_core::Point> for Xyz {
    fn from(p: &bto_core::Point) -> Self {
        Self { x: p.x, y: p.y, z: p.z }
    }
}

#[derive(Serialize, Deserialize, Debug, Clone, Copy, PartialEq)]
pub struct Quaternion {
    pub x: f64,
    pub y: f64,
    pub z: f64,
    pub w: f64,
}

impl Quaternion {
    pub const IDENTITY: Self = Self { x: 0.0, y: 0.0, z: 0.0, w: 1.0 };

    /// `[x, y, z, w]`.
    pub fn of(q: &[f64; 4]) -> Self {
        Self { x: q[0], y: q[1], z: q[2], w: q[3] }
    }

    pub fn yaw(yaw: f64) -> Self {
        let (s, c) = (yaw / 2.0).sin_cos();
        Self { x: 0.0, y: 0.0, z: s, w: c }
    }
}

#[derive(Serialize, Deserialize, Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    pub position: Xyz,
    pub orientation: Quaternion,
}

#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
pub struct PoseStamped {
    pub header: Header,
    pub pose: Pose,
}

#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
pub struct TransformStamped {
    pub header: Header,
    pub child_frame_id: String,
    /// `geometry_msgs/Transform`: translation, rotation.
    pub transform: (Xyz, Quaternion),
}

#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
pub struct TfMessage {
    pub transforms: Vec<TransformStamped>,
}

#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
pub struct Path {
    pub header: Header,
    pub poses: Vec<PoseStamped>,
}

#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
pub struct PointField {
    pub name: String,
    pub offset: u32,
    pub datatype: u8,
    pub count: u32,
}

/// `sensor_msgs/PointField` datatypes.
pub const UINT8: u8 = 2;
pub const UINT16: u8 = 4;
pub const FLOAT32: u8 = 7;

#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
pub struct PointCloud2 {
    pub header: Header,
    pub height: u32,
    pub width: u32,
    pub fields: Vec<PointField>,
    pub is_bigendian: bool,
    pub point_step: u32,
    pub row_step: u32,
    #[serde(serialize_with = "octets")]
    pub data: Vec<u8>,
    pub is_dense: bool,
}

#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
pub struct NavSatFix {
    pub header: Header,
    /// `sensor_msgs/NavSatStatus`: status (0: a fix), service (1: GPS).
    pub status: (i8, u16),
    pub latitude: f64,
    pub longitude: f64,
    pub altitude: f64,
    pub position_covariance: [f64; 9],
    pub position_covariance_type: u8,
}

#[derive(Serialize, Deserialize, Debug, Clone, Copy, Default, PartialEq)]
pub struct ColorRgba {
    pub r: f32,
    pub g: f32,
    pub b: f32,
    pub a: f32,
}

impl ColorRgba {
    pub fn of(c: [f64; 4]) -> Self {
        Self { r: c[0] as f32, g: c[1] as f32, b: c[2] as f32, a: c[3] as f32 }
    }
}

/// `visualization_msgs/Marker` types and actions.
pub const CUBE: i32 = 1;
pub const SPHERE: i32 = 2;
pub const CYLINDER: i32 = 3;
pub const LINE_STRIP: i32 = 4;
pub const LINE_LIST: i32 = 5;
pub const CUBE_LIST: i32 = 6;
pub const ADD: i32 = 0;
pub const DELETEALL: i32 = 3;

#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
pub struct Marker {
    pub header: Header,
    pub ns: String,
    pub id: i32,
    #[serde(rename = "type")]
    pub kind: i32,
    pub action: i32,
    pub pose: Pose,
    pub scale: Xyz,
    pub color: ColorRgba,
    pub lifetime: Time,
    pub frame_locked: bool,
    pub points: Vec<Xyz>,
    pub colors: Vec<ColorRgba>,
    pub texture_resource: String,
    /// `sensor_msgs/CompressedImage`: header, format, data (unused).
    pub texture: (Header, String, Vec<u8>),
    /// `UVCoordinate[]` (unused).
    pub uv_coordinates: Vec<(f32, f32)>,
    pub text: String,
    pub mesh_resource: String,
    /// `MeshFile`: filename, data (unused).
    pub mesh_file: (String, Vec<u8>),
    pub mesh_use_embedded_materials: bool,
}

impl Marker {
    /// A marker of `kind` in frame `map` at `t`, identity pose, unit scale.
    pub fn new(t: f64, ns: &str, id: i32, kind: i32) -> Self {
        Self {
            header: Header::map(t),
            ns: ns.into(),
            id,
            kind,
            action: ADD,
            pose: Pose { position: Xyz::default(), orientation: Quaternion::IDENTITY },
            scale: Xyz { x: 1.0, y: 1.0, z: 1.0 },
            color: ColorRgba { r: 1.0, g: 1.0, b: 1.0, a: 1.0 },
            lifetime: Time::default(),
            frame_locked: false,
            points: Vec::new(),
            colors: Vec::new(),
            texture_resource: String::new(),
            texture: (Header::map(t), String::new(), Vec::new()),
            uv_coordinates: Vec::new(),
            text: String::new(),
            mesh_resource: String::new(),
            mesh_file: (String::new(), Vec::new()),
            mesh_use_embedded_materials: false,
        }
    }
}

#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
pub struct MarkerArray {
    pub markers: Vec<Marker>,
}

/// `rcl_interfaces/msg/Log` (what `/rosout` carries).
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
pub struct Log {
    pub stamp: Time,
    pub level: u8,
    pub name: String,
    pub msg: String,
    pub file: String,
    pub function: String,
    pub line: u32,
}

/// `rcl_interfaces/msg/Log` levels.
pub const INFO: u8 = 20;
pub const WARN: u8 = 30;
pub const ERROR: u8 = 40;

/// Every definition a recording needs: type name, `.msg` text.
const DEFINITIONS: &[(&str, &str)] = &[
    ("builtin_interfaces/msg/Time", "int32 sec\nuint32 nanosec\n"),
    ("builtin_interfaces/msg/Duration", "int32 sec\nuint32 nanosec\n"),
    ("std_msgs/msg/Header", "builtin_interfaces/Time stamp\nstring frame_id\n"),
    ("std_msgs/msg/ColorRGBA", "float32 r\nfloat32 g\nfloat32 b\nfloat32 a\n"),
    ("geometry_msgs/msg/Point", "float64 x\nfloat64 y\nfloat64 z\n"),
    ("geometry_msgs/msg/Vector3", "float64 x\nfloat64 y\nfloat64 z\n"),
    ("geometry_msgs/msg/Quaternion", "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n"),
    ("geometry_msgs/msg/Pose", "Point position\nQuaternion orientation\n"),
    ("geometry_msgs/msg/PoseStamped", "std_msgs/Header header\nPose pose\n"),
    ("geometry_msgs/msg/Transform", "Vector3 translation\nQuaternion rotation\n"),
    ("geometry_msgs/msg/TransformStamped", "std_msgs/Header header\nstring child_frame_id\nTransform transform\n"),
    ("tf2_msgs/msg/TFMessage", "geometry_msgs/TransformStamped[] transforms\n"),
    ("nav_msgs/msg/Path", "std_msgs/Header header\ngeometry_msgs/PoseStamped[] poses\n"),
    (
        "sensor_msgs/msg/PointField",
        "uint8 INT8 = 1\nuint8 UINT8 = 2\nuint8 INT16 = 3\nuint8 UINT16 = 4\nuint8 INT32 = 5\nuint8 UINT32 = 6\n\
         uint8 FLOAT32 = 7\nuint8 FLOAT64 = 8\nstring name\nuint32 offset\nuint8 datatype\nuint32 count\n",
    ),
    (
        "sensor_msgs/msg/PointCloud2",
        "std_msgs/Header header\nuint32 height\nuint32 width\nPointField[] fields\nbool is_bigendian\n\
         uint32 point_step\nuint32 row_step\nuint8[] data\nbool is_dense\n",
    ),
    (
        "sensor_msgs/msg/NavSatStatus",
        "int8 STATUS_UNKNOWN = -2\nint8 STATUS_NO_FIX = -1\nint8 STATUS_FIX = 0\nint8 STATUS_SBAS_FIX = 1\n\
         int8 STATUS_GBAS_FIX = 2\nint8 status\nuint16 SERVICE_GPS = 1\nuint16 SERVICE_GLONASS = 2\n\
         uint16 SERVICE_COMPASS = 4\nuint16 SERVICE_GALILEO = 8\nuint16 service\n",
    ),
    (
        "sensor_msgs/msg/NavSatFix",
        "std_msgs/Header header\nNavSatStatus status\nfloat64 latitude\nfloat64 longitude\nfloat64 altitude\n\
         float64[9] position_covariance\nuint8 COVARIANCE_TYPE_UNKNOWN = 0\nuint8 COVARIANCE_TYPE_APPROXIMATED = 1\n\
         uint8 COVARIANCE_TYPE_DIAGONAL_KNOWN = 2\nuint8 COVARIANCE_TYPE_KNOWN = 3\nuint8 position_covariance_type\n",
    ),
    ("sensor_msgs/msg/CompressedImage", "std_msgs/Header header\nstring format\nuint8[] data\n"),
    ("visualization_msgs/msg/UVCoordinate", "float32 u\nfloat32 v\n"),
    ("visualization_msgs/msg/MeshFile", "string filename\nuint8[] data\n"),
    (
        "visualization_msgs/msg/Marker",
        "int32 ARROW=0\nint32 CUBE=1\nint32 SPHERE=2\nint32 CYLINDER=3\nint32 LINE_STRIP=4\nint32 LINE_LIST=5\n\
         int32 CUBE_LIST=6\nint32 SPHERE_LIST=7\nint32 POINTS=8\nint32 TEXT_VIEW_FACING=9\nint32 MESH_RESOURCE=10\n\
         int32 TRIANGLE_LIST=11\nint32 ADD=0\nint32 MODIFY=0\nint32 DELETE=2\nint32 DELETEALL=3\n\
         std_msgs/Header header\nstring ns\nint32 id\nint32 type\nint32 action\ngeometry_msgs/Pose pose\n\
         geometry_msgs/Vector3 scale\nstd_msgs/ColorRGBA color\nbuiltin_interfaces/Duration lifetime\n\
         bool frame_locked\ngeometry_msgs/Point[] points\nstd_msgs/ColorRGBA[] colors\nstring texture_resource\n\
         sensor_msgs/CompressedImage texture\nUVCoordinate[] uv_coordinates\nstring text\nstring mesh_resource\n\
         MeshFile mesh_file\nbool mesh_use_embedded_materials\n",
    ),
    ("visualization_msgs/msg/MarkerArray", "Marker[] markers\n"),
    (
        "rcl_interfaces/msg/Log",
        "byte DEBUG=10\nbyte INFO=20\nbyte WARN=30\nbyte ERROR=40\nbyte FATAL=50\n\
         builtin_interfaces/Time stamp\nuint8 level\nstring name\nstring msg\nstring file\nstring function\n\
         uint32 line\n",
    ),
];

const PRIMITIVES: &[&str] = &[
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16", "int32", "uint32", "int64",
    "uint64", "string", "wstring",
];

fn definition(name: &str) -> Option<&'static str> {
    DEFINITIONS.iter().find(|(n, _)| *n == name).map(|(_, d)| *d)
}

/// The types a definition's fields name (constants and primitives left
/// out), as full names: `Pose` in `geometry_msgs` is
/// `geometry_msgs/msg/Pose`.
fn field_types(package: &str, text: &str) -> Vec<String> {
    text.lines()
        .filter(|l| !l.contains('='))
        .filter_map(|l| l.split_whitespace().next())
        .map(|t| t.split('[').next().unwrap_or(t))
        .filter(|t| !PRIMITIVES.contains(t) && !t.starts_with("string<"))
        .map(|t| match t.split_once('/') {
            Some((p, n)) => format!("{p}/msg/{n}"),
            None => format!("{package}/msg/{t}"),
        })
        .collect()
}

/// `name`'s `ros2msg` schema: its definition, then each type it depends
/// on (depth first, each once) after a `MSG:` separator, as rosbag2 writes
/// them. `None` for a type this table lacks (or a dependency it lacks).
pub fn schema(name: &str) -> Option<String> {
    let mut out = definition(name)?.to_string();
    let mut seen = vec![name.to_string()];
    let mut stack: Vec<String> = Vec::new();
    let package = |n: &str| n.split('/').next().unwrap_or("").to_string();
    let mut pending = field_types(&package(name), definition(name)?);
    pending.reverse();
    stack.extend(pending);
    while let Some(dep) = stack.pop() {
        if seen.contains(&dep) {
            continue;
        }
        let text = definition(&dep)?;
        out.push_str(&format!("{}\nMSG: {dep}\n{text}", "=".repeat(80)));
        let mut more = field_types(&package(&dep), text);
        more.reverse();
        stack.extend(more);
        seen.push(dep);
    }
    Some(out)
}

/// `msg` as a ROS 2 message's bytes: CDR, little-endian, after its
/// 4-byte encapsulation header.
pub fn cdr<T: Serialize>(msg: &T) -> Result<Vec<u8>, cdr_encoding::Error> {
    let mut out = vec![0x00, 0x01, 0x00, 0x00];
    cdr_encoding::to_writer::<_, byteorder::LittleEndian, _>(&mut out, msg)?;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_schema_resolves_with_its_dependencies_once() {
        for (name, _) in DEFINITIONS {
            let s = schema(name).unwrap_or_else(|| panic!("{name} lacks a dependency"));
            for dep in field_types(name.split('/').next().unwrap(), definition(name).unwrap()) {
                assert_eq!(s.matches(&format!("MSG: {dep}\n")).count(), 1, "{name}: {dep}");
            }
        }
        let tf = schema("tf2_msgs/msg/TFMessage").unwrap();
        assert!(tf.starts_with("geometry_msgs/TransformStamped[] transforms\n"));
        assert!(tf.contains("MSG: builtin_interfaces/msg/Time\n"), "{tf}");
        assert!(schema("nav_msgs/msg/Odometry").is_none());
    }

    #[test]
    fn cdr_aligns_after_the_encapsulation_header() {
        // Header {stamp 1.5 s, "map"}: sec, nanosec, the string's length
        // with its NUL, its bytes; then a float64 aligned to 8.
        let msg = PoseStamped {
            header: Header::map(1.5),
            pose: Pose { position: Xyz { x: 2.0, y: 0.0, z: 0.0 }, orientation: Quaternion::IDENTITY },
        };
        let b = cdr(&msg).unwrap();
        assert_eq!(&b[..4], &[0, 1, 0, 0]);
        assert_eq!(&b[4..8], &1i32.to_le_bytes());
        assert_eq!(&b[8..12], &500_000_000u32.to_le_bytes());
        assert_eq!(&b[12..16], &4u32.to_le_bytes());
        assert_eq!(&b[16..20], b"map\0");
        // 16 bytes of body so far: position.x starts at body offset 16.
        assert_eq!(&b[20..28], &2.0f64.to_le_bytes());
        assert_eq!(b.len(), 4 + 16 + 7 * 8);
    }

    #[test]
    fn a_point_cloud_reads_back_with_its_bytes_counted() {
        let cloud = PointCloud2 {
            header: Header::map(0.0),
            height: 1,
            width: 2,
            fields: vec![PointField { name: "x".into(), offset: 0, datatype: FLOAT32, count: 1 }],
            is_bigendian: false,
            point_step: 4,
            row_step: 8,
            data: vec![1, 2, 3, 4, 5, 6, 7, 8],
            is_dense: true,
        };
        let b = cdr(&cloud).unwrap();
        let (back, _) = cdr_encoding::from_bytes::<PointCloud2, byteorder::LittleEndian>(&b[4..]).unwrap();
        assert_eq!(back, cloud);
    }
}
