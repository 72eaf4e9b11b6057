//! The `ros2` profile: a rosbag2 folder (`metadata.yaml` and
//! `<name>_0.mcap`) of CDR-encoded ROS 2 messages with `ros2msg` schemas,
//! which `ros2 bag play` replays into ROS 2 and RViz shows:
//!
//! | topic | type |
//! |---|---|
//! | `/cloud` | `sensor_msgs/msg/PointCloud2` (once, latched) |
//! | `/tf` | `tf2_msgs/msg/TFMessage` (`map` → `base_link`, every step) |
//! | `/vehicle/pose`, `/reference/pose` | `geometry_msgs/msg/PoseStamped` |
//! | `/plan/raw` … `/plan/smoothed` | `nav_msgs/msg/Path` (latched) |
//! | `/plan/replanned` | `nav_msgs/msg/Path` (each replan as it takes over) |
//! | `/plan/trees` | `visualization_msgs/msg/MarkerArray` (both trees) |
//! | `/obstacles` | `visualization_msgs/msg/MarkerArray` (10 Hz when moving) |
//! | `/lidar` | `sensor_msgs/msg/PointCloud2` (each scan) |
//! | `/sensed` | `visualization_msgs/msg/MarkerArray` (sensed voxels) |
//! | `/gnss` | `sensor_msgs/msg/NavSatFix` (10 Hz, with a CRS) |
//! | `/events` | `rcl_interfaces/msg/Log` |
//!
//! REP-103: frame `map` x east, y north, z up, metres; `base_link` x
//! forward, y left, z up. Header stamps are simulated time.

use std::collections::BTreeMap;
use std::io::{BufWriter, Seek, Write};
use std::path::Path;

use serde::Serialize;

use bto_core::world::{Motion, MovingShape, Shape};

use super::ros2_msgs::{self as msg, Header, Marker, MarkerArray, PoseStamped, Quaternion, Time, Xyz};
use super::{Event, FieldKind, Level, Recording, RecordingError, nanos};

/// The QoS a topic was "offered" with, as rosbag2 records it (a YAML list
/// in a string): reliable, volatile, or for maps and plans transient local
/// so that a late subscriber (RViz started after `ros2 bag play`) gets
/// them.
fn qos(latched: bool) -> String {
    let forever = "\n    sec: 9223372036\n    nsec: 854775807";
    format!(
        "- history: 3\n  depth: 0\n  reliability: 1\n  durability: {}\n  deadline:{forever}\n  lifespan:{forever}\n  \
         liveliness: 1\n  liveliness_lease_duration:{forever}\n  avoid_ros_namespace_conventions: false",
        if latched { 1 } else { 2 }
    )
}

struct Topic {
    name: String,
    ty: &'static str,
    latched: bool,
    channel: u16,
    count: u64,
}

/// An MCAP file being written as rosbag2 writes one.
struct Bag<W: Write + Seek> {
    mcap: mcap::Writer<W>,
    topics: Vec<Topic>,
    sequence: u32,
    first: Option<u64>,
    last: u64,
}

type Fail = Box<dyn std::error::Error>;

impl<W: Write + Seek> Bag<W> {
    fn topic(&mut self, name: &str, ty: &'static str, latched: bool) -> Result<usize, Fail> {
        let schema = msg::schema(ty).ok_or_else(|| format!("no definition of {ty}"))?;
        let schema_id = self.mcap.add_schema(ty, "ros2msg", schema.as_bytes())?;
        let meta = BTreeMap::from([("offered_qos_profiles".to_string(), qos(latched))]);
        let channel = self.mcap.add_channel(schema_id, name, "cdr", &meta)?;
        self.topics.push(Topic { name: name.into(), ty, latched, channel, count: 0 });
        Ok(self.topics.len() - 1)
    }

    fn put<T: Serialize>(&mut self, topic: usize, t: f64, m: &T) -> Result<(), Fail> {
        let at = nanos(t);
        let data = msg::cdr(m)?;
        let tp = &mut self.topics[topic];
        let header = mcap::records::MessageHeader {
            channel_id: tp.channel,
            sequence: self.sequence,
            log_time: at,
            publish_time: at,
        };
        self.mcap.write_to_known_channel(&header, &data)?;
        tp.count += 1;
        self.sequence += 1;
        self.first = Some(self.first.map_or(at, |f| f.min(at)));
        self.last = self.last.max(at);
        Ok(())
    }

    /// `metadata.yaml` (rosbag2's version 8, as Jazzy writes it) for the
    /// file `file`.
    fn metadata(&self, file: &str) -> String {
        let start = self.first.unwrap_or(0);
        let duration = self.last.saturating_sub(start);
        let total: u64 = self.topics.iter().map(|t| t.count).sum();
        let quote = |s: &str| serde_json::to_string(s).unwrap_or_default();
        let mut y = String::from("rosbag2_bagfile_information:\n  version: 8\n  storage_identifier: mcap\n");
        y += &format!("  duration:\n    nanoseconds: {duration}\n");
        y += &format!("  starting_time:\n    nanoseconds_since_epoch: {start}\n");
        y += &format!("  message_count: {total}\n  topics_with_message_count:\n");
        for t in &self.topics {
            y += &format!(
                "    - topic_metadata:\n        name: {}\n        type: {}\n        serialization_format: cdr\n        \
                 offered_qos_profiles: {}\n        type_description_hash: \"\"\n      message_count: {}\n",
                quote(&t.name),
                t.ty,
                quote(&qos(t.latched)),
                t.count
            );
        }
        y += "  compression_format: \"\"\n  compression_mode: \"\"\n";
        y += &format!("  relative_file_paths:\n    - {}\n", quote(file));
        y += &format!(
            "  files:\n    - path: {}\n      starting_time:\n        nanoseconds_since_epoch: {start}\n      \
             duration:\n        nanoseconds: {duration}\n      message_count: {total}\n",
            quote(file)
        );
        y += "  custom_data: ~\n  ros_distro: jazzy\n";
        y
    }
}

/// Write `r` as the bag folder `dir` (which exists and is empty), its file
/// named after `name`.
pub fn write(r: &Recording<'_>, dir: &Path, name: &str) -> Result<(), RecordingError> {
    let fail =
        |e: &dyn std::fmt::Display| RecordingError::Write { path: dir.display().to_string(), reason: e.to_string() };
    let file = format!("{name}_0.mcap");
    let out = std::fs::File::create(dir.join(&file)).map_err(|e| fail(&e))?;
    let opts = mcap::WriteOptions::new().profile("ros2").library(concat!("bto-sim ", env!("CARGO_PKG_VERSION")));
    let mcap = opts.create(BufWriter::new(out)).map_err(|e| fail(&e))?;
    let mut bag = Bag { mcap, topics: Vec::new(), sequence: 0, first: None, last: 0 };
    record(r, &mut bag).map_err(|e| fail(&*e))?;
    let yaml = bag.metadata(&file);
    bag.mcap.finish().map_err(|e| fail(&e))?;
    drop(bag);
    std::fs::write(dir.join("metadata.yaml"), yaml).map_err(|e| fail(&e))
}

fn record<W: Write + Seek>(r: &Recording<'_>, bag: &mut Bag<W>) -> Result<(), Fail> {
    let meta = mcap::records::Metadata { name: "bto_sim".into(), metadata: super::metadata(r) };
    bag.mcap.write_metadata(&meta)?;
    let cloud = bag.topic("/cloud", "sensor_msgs/msg/PointCloud2", true)?;
    // A plan alone has no flight: no /tf or poses.
    let (tf, pose, reference) = if r.samples.is_empty() {
        (0, 0, 0)
    } else {
        (
            bag.topic("/tf", "tf2_msgs/msg/TFMessage", false)?,
            bag.topic("/vehicle/pose", "geometry_msgs/msg/PoseStamped", false)?,
            bag.topic("/reference/pose", "geometry_msgs/msg/PoseStamped", false)?,
        )
    };
    let events = bag.topic("/events", "rcl_interfaces/msg/Log", false)?;

    let (points, note) = super::pack_cloud(r.cloud, r.seed);
    bag.put(cloud, 0.0, &point_cloud(0.0, points))?;
    if let Some(p) = r.plan {
        for s in &p.stages {
            let k = bag.topic(&format!("/plan/{}", s.name.as_str()), "nav_msgs/msg/Path", true)?;
            bag.put(k, 0.0, &path_message(0.0, &s.points))?;
        }
        let k = bag.topic("/plan/trees", "visualization_msgs/msg/MarkerArray", true)?;
        let trees = [
            ("start_tree", &p.plan.start_tree, [0.2, 0.9, 0.9, 0.5]),
            ("goal_tree", &p.plan.goal_tree, [0.9, 0.3, 0.9, 0.5]),
        ];
        let markers = trees
            .iter()
            .map(|(ns, tree, c)| {
                let mut m = Marker::new(0.0, ns, 0, msg::LINE_LIST);
                m.scale = Xyz { x: 0.05, y: 0.0, z: 0.0 };
                m.color = msg::ColorRgba::of(*c);
                m.points = tree
                    .parents
                    .iter()
                    .enumerate()
                    .filter_map(|(i, parent)| parent.map(|p| [Xyz::from(&tree.nodes[i]), Xyz::from(&tree.nodes[p])]))
                    .flatten()
                    .collect();
                m
            })
            .collect();
        bag.put(k, 0.0, &MarkerArray { markers })?;
    }
    let replanned =
        if r.replans.is_empty() { None } else { Some(bag.topic("/plan/replanned", "nav_msgs/msg/Path", false)?) };
    let obstacles = if r.obstacles.is_empty() {
        None
    } else {
        Some(bag.topic("/obstacles", "visualization_msgs/msg/MarkerArray", false)?)
    };
    let gnss = match r.georef {
        Some(_) if !r.samples.is_empty() => Some(bag.topic("/gnss", "sensor_msgs/msg/NavSatFix", false)?),
        _ => None,
    };
    let (lidar, sensed) = if r.scans.is_empty() {
        (None, None)
    } else {
        (
            Some(bag.topic("/lidar", "sensor_msgs/msg/PointCloud2", false)?),
            Some(bag.topic("/sensed", "visualization_msgs/msg/MarkerArray", false)?),
        )
    };

    if let Some(k) = obstacles {
        bag.put(k, 0.0, &obstacles_message(r.obstacles, 0.0))?;
    }
    let moving = r.obstacles.iter().any(|o| !matches!(o.motion, Motion::Still));
    let mut all_events: Vec<Event> = r.events.to_vec();
    if let Some(note) = note {
        all_events.push(Event { t: 0.0, level: Level::Info, text: note });
    }
    all_events.sort_by(|a, b| a.t.total_cmp(&b.t));
    let mut pending = all_events.iter().peekable();
    let mut replans = r.replans.iter().peekable();
    let mut scans = r.scans.iter().peekable();
    let mut put_events = |bag: &mut Bag<W>, until: f64| -> Result<(), Fail> {
        while let Some(e) = pending.next_if(|e| e.t <= until) {
            bag.put(events, e.t, &log_message(e))?;
        }
        Ok(())
    };
    for (k, s) in r.samples.iter().enumerate() {
        if let Some(channel) = replanned {
            while let Some(rp) = replans.next_if(|rp| rp.t <= s.t) {
                bag.put(channel, rp.t, &path_message(rp.t, &rp.path))?;
            }
        }
        while let Some(scan) = scans.next_if(|sc| sc.t <= s.t) {
            put_scan(bag, lidar, sensed, scan, r.sensed_voxel)?;
        }
        put_events(bag, s.t)?;
        let body = msg::Pose { position: Xyz::from(&s.position), orientation: Quaternion::of(&s.attitude) };
        let stamped = msg::TransformStamped {
            header: Header::map(s.t),
            child_frame_id: "base_link".into(),
            transform: (body.position, body.orientation),
        };
        bag.put(tf, s.t, &msg::TfMessage { transforms: vec![stamped] })?;
        bag.put(pose, s.t, &PoseStamped { header: Header::map(s.t), pose: body })?;
        let ref_pose = msg::Pose { position: Xyz::from(&s.reference), orientation: Quaternion::IDENTITY };
        bag.put(reference, s.t, &PoseStamped { header: Header::map(s.t), pose: ref_pose })?;
        if let Some(channel) = obstacles.filter(|_| moving && k % 24 == 0 && k > 0) {
            bag.put(channel, s.t, &obstacles_message(r.obstacles, s.t))?;
        }
        if let Some(channel) = gnss.filter(|_| k % 24 == 0)
            && let Some((latitude, longitude, altitude)) = super::wgs84(r, s)
        {
            let fix = msg::NavSatFix {
                header: Header::map(s.t),
                status: (0, 1),
                latitude,
                longitude,
                altitude,
                position_covariance: [0.0; 9],
                position_covariance_type: 0,
            };
            bag.put(channel, s.t, &fix)?;
        }
    }
    for scan in scans {
        put_scan(bag, lidar, sensed, scan, r.sensed_voxel)?;
    }
    put_events(bag, f64::INFINITY)
}

fn put_scan<W: Write + Seek>(
    bag: &mut Bag<W>,
    lidar: Option<usize>,
    sensed: Option<usize>,
    scan: &super::Scan,
    voxel: f64,
) -> Result<(), Fail> {
    if let Some(k) = lidar {
        bag.put(k, scan.t, &point_cloud(scan.t, super::pack_xyz(&scan.returns)))?;
    }
    if let (Some(k), Some(voxels)) = (sensed, &scan.sensed) {
        let mut clear = Marker::new(scan.t, "sensed", 0, msg::CUBE_LIST);
        clear.action = msg::DELETEALL;
        let mut cubes = Marker::new(scan.t, "sensed", 0, msg::CUBE_LIST);
        cubes.scale = Xyz { x: voxel, y: voxel, z: voxel };
        cubes.color = msg::ColorRgba::of([1.0, 0.3, 0.1, 0.7]);
        cubes.points = voxels.iter().map(|v| Xyz { x: v[0] as f64, y: v[1] as f64, z: v[2] as f64 }).collect();
        bag.put(k, scan.t, &MarkerArray { markers: vec![clear, cubes] })?;
    }
    Ok(())
}

/// Packed points as a `sensor_msgs/PointCloud2` in frame `map` at `t`
/// (one row).
fn point_cloud(t: f64, p: super::Packed) -> msg::PointCloud2 {
    let fields = p
        .fields
        .iter()
        .map(|(name, offset, kind)| {
            let datatype = match kind {
                FieldKind::F32 => msg::FLOAT32,
                FieldKind::U16 => msg::UINT16,
                FieldKind::U8 => msg::UINT8,
            };
            msg::PointField { name: (*name).into(), offset: *offset, datatype, count: 1 }
        })
        .collect();
    msg::PointCloud2 {
        header: Header::map(t),
        height: 1,
        width: p.points as u32,
        fields,
        is_bigendian: false,
        point_step: p.stride,
        row_step: p.stride * p.points as u32,
        data: p.data,
        is_dense: true,
    }
}

fn path_message(t: f64, points: &[bto_core::Point]) -> msg::Path {
    let poses = points
        .iter()
        .enumerate()
        .map(|(i, p)| {
            // Each pose heads towards the next point (the last as the one before).
            let next = points.get(i + 1).map(|q| q - p).or_else(|| i.checked_sub(1).map(|j| p - points[j]));
            let yaw = next.map_or(0.0, |d| d.y.atan2(d.x));
            PoseStamped {
                header: Header::map(t),
                pose: msg::Pose { position: Xyz::from(p), orientation: Quaternion::yaw(yaw) },
            }
        })
        .collect();
    msg::Path { header: Header::map(t), poses }
}

/// The scenario's obstacles at `t` (grey where the map knows them, orange
/// where only the physics and the sensor do), one marker each, its name
/// the namespace.
fn obstacles_message(obstacles: &[MovingShape], t: f64) -> MarkerArray {
    let markers = obstacles
        .iter()
        .enumerate()
        .map(|(i, o)| {
            let ns = if o.name.is_empty() { format!("obstacle_{}", i + 1) } else { o.name.clone() };
            let c = if o.known { [0.6, 0.6, 0.62, 0.9] } else { [1.0, 0.55, 0.1, 0.6] };
            let (kind, centre, yaw, scale) = match o.at(t) {
                Shape::Box { center, half, yaw } => (msg::CUBE, center, yaw, Xyz::from(&(half * 2.0))),
                Shape::Cylinder { center, radius, half_height } => {
                    (msg::CYLINDER, center, 0.0, Xyz { x: 2.0 * radius, y: 2.0 * radius, z: 2.0 * half_height })
                }
                Shape::Sphere { center, radius } => {
                    (msg::SPHERE, center, 0.0, Xyz { x: 2.0 * radius, y: 2.0 * radius, z: 2.0 * radius })
                }
            };
            let mut m = Marker::new(t, &ns, i as i32, kind);
            m.pose = msg::Pose { position: Xyz::from(&centre), orientation: Quaternion::yaw(yaw) };
            m.scale = scale;
            m.color = msg::ColorRgba::of(c);
            m.text = ns;
            m
        })
        .collect();
    MarkerArray { markers }
}

fn log_message(e: &Event) -> msg::Log {
    let level = match e.level {
        Level::Info => msg::INFO,
        Level::Warning => msg::WARN,
        Level::Error => msg::ERROR,
    };
    msg::Log {
        stamp: Time::at(e.t),
        level,
        name: "bto-sim".into(),
        msg: e.text.clone(),
        file: String::new(),
        function: String::new(),
        line: 0,
    }
}
