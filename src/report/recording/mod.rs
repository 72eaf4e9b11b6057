//! A run as an MCAP recording, in one of two profiles: `foxglove`
//! (protobuf messages with Foxglove's schemas, one `.mcap` file: see
//! [`foxglove`]) or `ros2` (a rosbag2 folder of CDR-encoded ROS 2 messages:
//! see [`ros2`]). Both hold the cloud, the plan's stages and trees, the
//! scenario's obstacles where they are, the vehicle's pose and `/tf`, WGS84
//! fixes where the cloud has a coordinate system, the LiDAR's scans and
//! the run's events. Plain data in, files out: the runner turns the app's
//! state into a [`Recording`] at its edge.
//!
//! Frame `map` is the local frame in metres (file coordinates minus the
//! cloud's origin, scaled by its units; x east, y north, z up, as REP-103
//! asks); the origin, the units and the CRS are in the file's metadata.
//! Log times and header stamps are simulated time from the run's start,
//! and every choice is seeded, so the same run gives the same bytes.

pub mod foxglove;
pub mod live;
pub mod ros2;
pub mod ros2_msgs;

use std::path::{Path, PathBuf};

use rand::SeedableRng;

use bto_core::geo::Georef;
use bto_core::world::MovingShape;
use bto_core::{PipelineResult, Point};

/// The local frame's name.
pub const MAP: &str = "map";

/// At most this many cloud points go into `/cloud`; a larger scene gives a
/// seeded uniform subset (and says so in `/events`).
pub const CLOUD_POINTS: usize = 5_000_000;

/// One physics step of the vehicle.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    /// Simulated time, s.
    pub t: f64,
    /// Local frame, m.
    pub position: Point,
    /// The body's attitude in the local frame (x east, y north, z up):
    /// `[x, y, z, w]`.
    pub attitude: [f64; 4],
    pub reference: Point,
    /// The telemetry CSV's row (its columns: [`Recording::columns`]).
    pub row: Vec<f64>,
}

/// How much an event matters.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Level {
    Info,
    Warning,
    Error,
}

/// Something that happened: a replan, a collision, the verdict.
#[derive(Debug, Clone, PartialEq)]
pub struct Event {
    pub t: f64,
    pub level: Level,
    pub text: String,
}

/// A replanned path, from when it took over.
#[derive(Debug, Clone, PartialEq)]
pub struct Replanned {
    pub t: f64,
    pub path: Vec<Point>,
}

/// One LiDAR scan as the vehicle saw it.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Scan {
    /// When it ended, simulated s.
    pub t: f64,
    /// Its returns (local frame, m).
    pub returns: Vec<[f32; 3]>,
    /// The sensed map after it, its voxels' centres (local frame); `None`
    /// where it is as after the scan before.
    pub sensed: Option<Vec<[f32; 3]>>,
}

/// Everything a recording holds.
pub struct Recording<'a> {
    /// The scenario's name (the file's metadata).
    pub scenario: String,
    /// The scene's cloud (its origin and units give the frame).
    pub cloud: &'a bto_core::cloud::PointCloud,
    /// The cloud's coordinate system, for `/gnss`.
    pub georef: Option<&'a Georef>,
    /// The plan: stages and trees.
    pub plan: Option<&'a PipelineResult>,
    pub samples: &'a [Sample],
    /// The telemetry CSV's column names.
    pub columns: &'a [String],
    pub replans: &'a [Replanned],
    /// The scenario's obstacles (boxes, cylinders, spheres), where they are
    /// at each time.
    pub obstacles: &'a [MovingShape],
    pub events: &'a [Event],
    /// The LiDAR's scans (none without a sensor).
    pub scans: &'a [Scan],
    /// The sensed map's voxel edge, m.
    pub sensed_voxel: f64,
    /// Seeds the cloud's subset.
    pub seed: u64,
}

/// A recording that could not be written.
#[derive(Debug, thiserror::Error)]
pub enum RecordingError {
    #[error("cannot write the recording {path}: {reason}")]
    Write { path: String, reason: String },
}

/// Which tools a recording is for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Profile {
    /// One `.mcap` file of protobuf messages with Foxglove's schemas.
    #[default]
    Foxglove,
    /// A rosbag2 folder (`metadata.yaml` and `<name>_0.mcap`) of
    /// CDR-encoded ROS 2 messages, for `ros2 bag play` and RViz.
    Ros2,
}

impl Profile {
    /// Where a recording named `stem` goes in the folder `dir`: a file
    /// `<stem>.mcap`, or a bag folder `<stem>/`.
    pub fn place_in(self, dir: &Path, stem: &str) -> PathBuf {
        match self {
            Profile::Foxglove => dir.join(format!("{stem}.mcap")),
            Profile::Ros2 => dir.join(stem),
        }
    }

    /// Where a recording asked for as `path` goes: the file itself, or for
    /// a bag the folder `path` (less a `.mcap` extension), as
    /// `ros2 bag record -o` names it.
    pub fn place_at(self, path: &Path) -> PathBuf {
        match self {
            Profile::Ros2 if path.extension().is_some_and(|e| e.eq_ignore_ascii_case("mcap")) => {
                path.with_extension("")
            }
            _ => path.to_path_buf(),
        }
    }
}

/// Write `r` to `path` in `profile` (replacing what a recording left there
/// before). It is written aside first and moved into place once complete,
/// so that a failure leaves nothing half-written behind.
pub fn write_recording(r: &Recording<'_>, path: &Path, profile: Profile) -> Result<(), RecordingError> {
    let fail =
        |e: &dyn std::fmt::Display| RecordingError::Write { path: path.display().to_string(), reason: e.to_string() };
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).filter(|n| !n.is_empty() && n != "..");
    let Some(name) = name else { return Err(fail(&"it names no file")) };
    let aside = path.with_file_name(format!(".{name}.partial"));
    let result = match profile {
        Profile::Foxglove => foxglove::write(r, &aside),
        Profile::Ros2 => {
            let _ = std::fs::remove_dir_all(&aside);
            std::fs::create_dir(&aside).map_err(|e| fail(&e)).and_then(|()| ros2::write(r, &aside, &name))
        }
    };
    let placed = result.and_then(|()| replace(&aside, path, profile).map_err(|e| fail(&e)));
    if placed.is_err() {
        let _ = match profile {
            Profile::Foxglove => std::fs::remove_file(&aside),
            Profile::Ros2 => std::fs::remove_dir_all(&aside),
        };
    }
    placed
}

/// Move the complete recording `aside` to `path`. A bag folder already at
/// `path` is replaced only when it is a bag (it has a `metadata.yaml`).
fn replace(aside: &Path, path: &Path, profile: Profile) -> std::io::Result<()> {
    if profile == Profile::Ros2 && path.exists() {
        if !path.join("metadata.yaml").is_file() {
            return Err(std::io::Error::other("it exists and is not a rosbag2 folder"));
        }
        std::fs::remove_dir_all(path)?;
    }
    std::fs::rename(aside, path)
}

/// The cloud's points that a recording holds: all of them up to
/// [`CLOUD_POINTS`], a seeded uniform subset (in file order) beyond, and
/// the note that says so.
pub fn cloud_subset(cloud: &bto_core::cloud::PointCloud, seed: u64) -> (Vec<usize>, Option<String>) {
    let n = cloud.points.len();
    if n <= CLOUD_POINTS {
        return ((0..n).collect(), None);
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut v = rand::seq::index::sample(&mut rng, n, CLOUD_POINTS).into_vec();
    v.sort_unstable();
    let note = format!("/cloud holds a seeded uniform subset of {} of the scene's {n} points", v.len());
    (v, Some(note))
}

/// A packed field's type.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FieldKind {
    F32,
    U16,
    U8,
}

/// Points packed as a recording stores them, each field after the last,
/// little-endian.
pub struct Packed {
    /// Name, byte offset in a point, type.
    pub fields: Vec<(&'static str, u32, FieldKind)>,
    /// Bytes a point.
    pub stride: u32,
    pub points: usize,
    pub data: Vec<u8>,
}

/// The scene's points for `/cloud`: x, y, z (float32), and intensity
/// (uint16) and classification (uint8) where the cloud has them; all of
/// them or a seeded subset (with the note that says so: [`cloud_subset`]).
pub fn pack_cloud(c: &bto_core::cloud::PointCloud, seed: u64) -> (Packed, Option<String>) {
    let n = c.points.len();
    let (picked, note) = cloud_subset(c, seed);
    let intensity = c.attributes.intensity.as_ref().filter(|v| v.len() == n);
    let class = c.attributes.classification.as_ref().filter(|v| v.len() == n);
    let mut fields = vec![("x", 0, FieldKind::F32), ("y", 4, FieldKind::F32), ("z", 8, FieldKind::F32)];
    let mut stride = 12;
    if intensity.is_some() {
        fields.push(("intensity", stride, FieldKind::U16));
        stride += 2;
    }
    if class.is_some() {
        fields.push(("classification", stride, FieldKind::U8));
        stride += 1;
    }
    let mut data = Vec::with_capacity(picked.len() * stride as usize);
    for &i in &picked {
        for v in c.points[i] {
            data.extend_from_slice(&v.to_le_bytes());
        }
        if let Some(v) = intensity {
            data.extend_from_slice(&v[i].to_le_bytes());
        }
        if let Some(v) = class {
            data.push(v[i]);
        }
    }
    (Packed { fields, stride, points: picked.len(), data }, note)
}

/// Points as x, y, z (float32).
pub fn pack_xyz(points: &[[f32; 3]]) -> Packed {
    let mut data = Vec::with_capacity(points.len() * 12);
    for p in points {
        for v in p {
            data.extend_from_slice(&v.to_le_bytes());
        }
    }
    let fields = vec![("x", 0, FieldKind::F32), ("y", 4, FieldKind::F32), ("z", 8, FieldKind::F32)];
    Packed { fields, stride: 12, points: points.len(), data }
}

/// Simulated seconds as log-time nanoseconds (negative or NaN: 0).
pub fn nanos(t: f64) -> u64 {
    if t.is_finite() && t > 0.0 { (t * 1e9).round() as u64 } else { 0 }
}

/// The file's `bto_sim` metadata record: the scenario, the frame, the
/// origin, the units and the CRS.
pub fn metadata(r: &Recording<'_>) -> std::collections::BTreeMap<String, String> {
    let o = r.cloud.origin;
    std::collections::BTreeMap::from([
        ("scenario".to_string(), r.scenario.clone()),
        ("frame".to_string(), "map: local, metres, x east, y north, z up".to_string()),
        ("origin".to_string(), format!("{}, {}, {}", o[0], o[1], o[2])),
        ("units".to_string(), r.cloud.units.name()),
        ("crs".to_string(), r.georef.map_or("none".to_string(), |g| g.crs.to_string())),
    ])
}

/// Where sample `s` is in WGS84: latitude, longitude (degrees), height
/// (m); `None` without a coordinate system or outside its domain.
pub fn wgs84(r: &Recording<'_>, s: &Sample) -> Option<(f64, f64, f64)> {
    let g = r.georef?;
    let f = r.cloud.to_file(&s.position);
    let (lat, lon) = g.to_wgs84(f.x, f.y).ok()?;
    Some((lat, lon, f.z * r.cloud.units.vertical.metres()))
}
