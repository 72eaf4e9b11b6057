//! A run as an MCAP recording for Foxglove (the `foxglove` profile:
//! protobuf messages with Foxglove's schemas): the cloud, the plan's stages
//! and trees, the scenario's obstacles where they are, the vehicle's and the
//! reference's poses, `/tf`, the telemetry
//! CSV's columns as JSON, WGS84 fixes where the cloud has a coordinate
//! system, and the run's events. Plain data in, a file out: the runner
//! turns the app's state into a [`Recording`] at its edge.
//!
//! Frame `map` is the local frame in metres (file coordinates minus the
//! cloud's origin, scaled by its units); the file's metadata record
//! `bto_sim` states the origin, the units and the CRS. Log times are
//! simulated nanoseconds from the run's start, and every choice is seeded,
//! so the same run gives the same bytes.

use std::collections::BTreeMap;
use std::io::BufWriter;
use std::path::Path;
use std::sync::Arc;

use foxglove::messages::{
    Color, CubePrimitive, CylinderPrimitive, FrameTransform, FrameTransforms, LinePrimitive, LocationFix, Log,
    PackedElementField, Point3, PointCloud, Pose, PoseInFrame, Quaternion, SceneEntity, SceneUpdate, SpherePrimitive,
    Timestamp, Vector3, line_primitive, location_fix, log, packed_element_field,
};
use foxglove::{Channel, ChannelBuilder, Context, McapWriter, Schema};
use rand::SeedableRng;

use bto_core::geo::Georef;
use bto_core::plan::Tree;
use bto_core::world::{Motion, MovingShape, Shape};
use bto_core::{PipelineResult, Point};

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
    /// Seeds the cloud's subset.
    pub seed: u64,
}

/// A recording that could not be written.
#[derive(Debug, thiserror::Error)]
pub enum RecordingError {
    #[error("cannot write the recording {path}: {reason}")]
    Write { path: String, reason: String },
}

fn stamp(t: f64) -> Timestamp {
    let ns = nanos(t);
    Timestamp::new((ns / 1_000_000_000) as u32, (ns % 1_000_000_000) as u32)
}

/// Simulated seconds as log-time nanoseconds (negative or NaN: 0).
fn nanos(t: f64) -> u64 {
    if t.is_finite() && t > 0.0 { (t * 1e9).round() as u64 } else { 0 }
}

fn v3(p: &Point) -> Vector3 {
    Vector3 { x: p.x, y: p.y, z: p.z }
}

fn quat(q: &[f64; 4]) -> Quaternion {
    Quaternion { x: q[0], y: q[1], z: q[2], w: q[3] }
}

fn p3(p: &Point) -> Point3 {
    Point3 { x: p.x, y: p.y, z: p.z }
}

const MAP: &str = "map";

/// A line entity of the plan: a strip through `points`, or (`pairs`) a
/// list of segments.
fn line(id: &str, points: Vec<Point3>, pairs: bool, rgba: [f64; 4], thickness: f64) -> SceneEntity {
    let kind = if pairs { line_primitive::Type::LineList } else { line_primitive::Type::LineStrip };
    SceneEntity {
        timestamp: Some(stamp(0.0)),
        frame_id: MAP.into(),
        id: id.into(),
        lines: vec![LinePrimitive {
            r#type: kind as i32,
            pose: Some(Pose { position: Some(Vector3::default()), orientation: Some(quat(&[0.0, 0.0, 0.0, 1.0])) }),
            thickness,
            scale_invariant: true,
            points,
            color: Some(Color { r: rgba[0], g: rgba[1], b: rgba[2], a: rgba[3] }),
            ..Default::default()
        }],
        ..Default::default()
    }
}

/// A tree's edges, child to parent.
fn edges(tree: &Tree) -> Vec<Point3> {
    let mut out = Vec::with_capacity(2 * tree.nodes.len());
    for (i, parent) in tree.parents.iter().enumerate() {
        if let Some(p) = parent {
            out.push(p3(&tree.nodes[i]));
            out.push(p3(&tree.nodes[*p]));
        }
    }
    out
}

/// The scene's points as a `foxglove.PointCloud`: x, y, z (float32), and
/// intensity and classification where the cloud has them. `None` in the
/// note unless a subset was taken.
fn cloud_message(r: &Recording<'_>) -> (PointCloud, Option<String>) {
    use packed_element_field::NumericType;
    let c = r.cloud;
    let n = c.points.len();
    let picked: Vec<usize> = if n > CLOUD_POINTS {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(r.seed);
        let mut v = rand::seq::index::sample(&mut rng, n, CLOUD_POINTS).into_vec();
        v.sort_unstable();
        v
    } else {
        (0..n).collect()
    };
    let intensity = c.attributes.intensity.as_ref().filter(|v| v.len() == n);
    let class = c.attributes.classification.as_ref().filter(|v| v.len() == n);
    // Each field packed after the last: its name, type and size.
    let mut layout =
        vec![("x", NumericType::Float32, 4), ("y", NumericType::Float32, 4), ("z", NumericType::Float32, 4)];
    if intensity.is_some() {
        layout.push(("intensity", NumericType::Uint16, 2));
    }
    if class.is_some() {
        layout.push(("classification", NumericType::Uint8, 1));
    }
    let mut fields = Vec::new();
    let mut stride = 0;
    for (name, kind, size) in layout {
        fields.push(PackedElementField { name: name.into(), offset: stride, r#type: kind as i32 });
        stride += size;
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
    let note = (picked.len() < n)
        .then(|| format!("/cloud holds a seeded uniform subset of {} of the scene's {n} points", picked.len()));
    let msg = PointCloud {
        timestamp: Some(stamp(0.0)),
        frame_id: MAP.into(),
        pose: Some(Pose { position: Some(Vector3::default()), orientation: Some(quat(&[0.0, 0.0, 0.0, 1.0])) }),
        point_stride: stride,
        fields,
        data: data.into(),
    };
    (msg, note)
}

/// The scenario's obstacles where they are at `t`: grey where the map
/// knows them, orange where only the physics and the sensor do.
fn obstacles_message(obstacles: &[MovingShape], t: f64) -> SceneUpdate {
    let entities = obstacles
        .iter()
        .enumerate()
        .map(|(i, o)| {
            let c = if o.known { [0.6, 0.6, 0.62, 0.9] } else { [1.0, 0.55, 0.1, 0.6] };
            let color = Some(Color { r: c[0], g: c[1], b: c[2], a: c[3] });
            let pose = |centre: &Point, yaw: f64| {
                let (s, w) = (yaw / 2.0).sin_cos();
                Some(Pose { position: Some(v3(centre)), orientation: Some(quat(&[0.0, 0.0, s, w])) })
            };
            let mut e = SceneEntity {
                timestamp: Some(stamp(t)),
                frame_id: MAP.into(),
                id: if o.name.is_empty() { format!("obstacle_{}", i + 1) } else { o.name.clone() },
                ..Default::default()
            };
            match o.at(t) {
                Shape::Box { center, half, yaw } => {
                    e.cubes.push(CubePrimitive { pose: pose(&center, yaw), size: Some(v3(&(half * 2.0))), color })
                }
                Shape::Cylinder { center, radius, half_height } => e.cylinders.push(CylinderPrimitive {
                    pose: pose(&center, 0.0),
                    size: Some(Vector3 { x: 2.0 * radius, y: 2.0 * radius, z: 2.0 * half_height }),
                    bottom_scale: 1.0,
                    top_scale: 1.0,
                    color,
                }),
                Shape::Sphere { center, radius } => e.spheres.push(SpherePrimitive {
                    pose: pose(&center, 0.0),
                    size: Some(Vector3 { x: 2.0 * radius, y: 2.0 * radius, z: 2.0 * radius }),
                    color,
                }),
            }
            e
        })
        .collect();
    SceneUpdate { deletions: Vec::new(), entities }
}

/// The plan at the start: its stages and both search trees.
fn plan_message(plan: &PipelineResult) -> SceneUpdate {
    let colour = |name: &str| match name {
        "raw" => [0.9, 0.3, 0.2, 1.0],
        "downsampled" => [0.95, 0.7, 0.1, 1.0],
        "upsampled" => [0.3, 0.8, 0.3, 1.0],
        _ => [0.2, 0.6, 1.0, 1.0],
    };
    let mut entities: Vec<SceneEntity> = plan
        .stages
        .iter()
        .map(|s| {
            let name = s.name.as_str();
            line(name, s.points.iter().map(p3).collect(), false, colour(name), 3.0)
        })
        .collect();
    entities.push(line("start_tree", edges(&plan.plan.start_tree), true, [0.2, 0.9, 0.9, 0.5], 1.0));
    entities.push(line("goal_tree", edges(&plan.plan.goal_tree), true, [0.9, 0.3, 0.9, 0.5], 1.0));
    SceneUpdate { deletions: Vec::new(), entities }
}

/// The JSON schema of `/telemetry`: one number per CSV column, in the
/// CSV's order (written by hand: the keys are plain names).
fn telemetry_schema(columns: &[String]) -> Schema {
    let props: Vec<String> = columns.iter().map(|c| format!("\"{c}\":{{\"type\":[\"number\",\"null\"]}}")).collect();
    let schema =
        format!("{{\"title\":\"bto_sim.Telemetry\",\"type\":\"object\",\"properties\":{{{}}}}}", props.join(","));
    Schema::new("bto_sim.Telemetry", "jsonschema", schema.into_bytes())
}

/// One `/telemetry` message: the CSV's row as a JSON object in its column
/// order (a non-finite value is `null`, as JSON has no NaN).
fn telemetry_json(columns: &[String], row: &[f64]) -> Vec<u8> {
    let mut out = String::from("{");
    for (k, (c, v)) in columns.iter().zip(row).enumerate() {
        if k > 0 {
            out.push(',');
        }
        if v.is_finite() {
            out.push_str(&format!("\"{c}\":{v}"));
        } else {
            out.push_str(&format!("\"{c}\":null"));
        }
    }
    out.push('}');
    out.into_bytes()
}

/// Write `r` to `path` (replacing it).
pub fn write_mcap(r: &Recording<'_>, path: &Path) -> Result<(), RecordingError> {
    let fail =
        |e: &dyn std::fmt::Display| RecordingError::Write { path: path.display().to_string(), reason: e.to_string() };
    let file = std::fs::File::create(path).map_err(|e| fail(&e))?;
    // A context of its own: channels and sinks of other runs (other jobs)
    // never mix in.
    let ctx: Arc<Context> = Context::new();
    let mcap = McapWriter::new().context(&ctx).create(BufWriter::new(file)).map_err(|e| fail(&e))?;
    let mut meta = BTreeMap::new();
    let o = r.cloud.origin;
    meta.insert("scenario".to_string(), r.scenario.clone());
    meta.insert("frame".to_string(), "map: local, metres, x east, y north, z up".to_string());
    meta.insert("origin".to_string(), format!("{}, {}, {}", o[0], o[1], o[2]));
    meta.insert("units".to_string(), r.cloud.units.name());
    meta.insert("crs".to_string(), r.georef.map_or("none".to_string(), |g| g.crs.to_string()));
    mcap.write_metadata("bto_sim", meta).map_err(|e| fail(&e))?;

    let cloud: Channel<PointCloud> = ChannelBuilder::new("/cloud").context(&ctx).build();
    let plan: Channel<SceneUpdate> = ChannelBuilder::new("/plan").context(&ctx).build();
    let tf: Channel<FrameTransforms> = ChannelBuilder::new("/tf").context(&ctx).build();
    let pose: Channel<PoseInFrame> = ChannelBuilder::new("/vehicle/pose").context(&ctx).build();
    let reference: Channel<PoseInFrame> = ChannelBuilder::new("/reference/pose").context(&ctx).build();
    let telemetry = ChannelBuilder::new("/telemetry")
        .context(&ctx)
        .message_encoding("json")
        .schema(telemetry_schema(r.columns))
        .build_raw()
        .map_err(|e| fail(&e))?;
    let gnss: Channel<LocationFix> = ChannelBuilder::new("/gnss").context(&ctx).build();
    let obstacles: Channel<SceneUpdate> = ChannelBuilder::new("/obstacles").context(&ctx).build();
    let events: Channel<Log> = ChannelBuilder::new("/events").context(&ctx).build();

    let (points, note) = cloud_message(r);
    cloud.log_with_time(&points, 0u64);
    let mut all_events: Vec<Event> = r.events.to_vec();
    if let Some(note) = note {
        all_events.push(Event { t: 0.0, level: Level::Info, text: note });
    }
    if let Some(p) = r.plan {
        plan.log_with_time(&plan_message(p), 0u64);
    }
    if !r.obstacles.is_empty() {
        obstacles.log_with_time(&obstacles_message(r.obstacles, 0.0), 0u64);
    }
    let moving = r.obstacles.iter().any(|o| !matches!(o.motion, Motion::Still));
    let mut replans = r.replans.iter().enumerate().peekable();
    all_events.sort_by(|a, b| a.t.total_cmp(&b.t));
    let mut pending_events = all_events.iter().peekable();
    let log_events = |until: f64, pending: &mut std::iter::Peekable<std::slice::Iter<'_, Event>>| {
        while let Some(e) = pending.next_if(|e| e.t <= until) {
            let level = match e.level {
                Level::Info => log::Level::Info,
                Level::Warning => log::Level::Warning,
                Level::Error => log::Level::Error,
            };
            let msg = Log {
                timestamp: Some(stamp(e.t)),
                level: level as i32,
                message: e.text.clone(),
                name: "bto-sim".into(),
                ..Default::default()
            };
            events.log_with_time(&msg, nanos(e.t));
        }
    };
    for (k, s) in r.samples.iter().enumerate() {
        let at = nanos(s.t);
        while let Some((i, rp)) = replans.next_if(|(_, rp)| rp.t <= s.t) {
            let id = format!("replan_{}", i + 1);
            let e = line(&id, rp.path.iter().map(p3).collect(), false, [1.0, 0.5, 0.1, 1.0], 3.0);
            plan.log_with_time(&SceneUpdate { deletions: Vec::new(), entities: vec![e] }, nanos(rp.t));
        }
        log_events(s.t, &mut pending_events);
        let body = Pose { position: Some(v3(&s.position)), orientation: Some(quat(&s.attitude)) };
        tf.log_with_time(
            &FrameTransforms {
                transforms: vec![FrameTransform {
                    timestamp: Some(stamp(s.t)),
                    parent_frame_id: MAP.into(),
                    child_frame_id: "base_link".into(),
                    translation: body.position,
                    rotation: body.orientation,
                }],
            },
            at,
        );
        pose.log_with_time(&PoseInFrame { timestamp: Some(stamp(s.t)), frame_id: MAP.into(), pose: Some(body) }, at);
        let ref_pose = Pose { position: Some(v3(&s.reference)), orientation: Some(quat(&[0.0, 0.0, 0.0, 1.0])) };
        reference.log_with_time(
            &PoseInFrame { timestamp: Some(stamp(s.t)), frame_id: MAP.into(), pose: Some(ref_pose) },
            at,
        );
        let json = telemetry_json(r.columns, &s.row);
        telemetry.log_with_meta(&json, foxglove::PartialMetadata { log_time: Some(at) });
        // Moving obstacles where they are, at a tenth of the physics rate.
        if moving && k % 24 == 0 && k > 0 {
            obstacles.log_with_time(&obstacles_message(r.obstacles, s.t), at);
        }
        // WGS84 fixes at a tenth of the physics rate.
        if let Some(g) = r.georef.filter(|_| k % 24 == 0) {
            let f = r.cloud.to_file(&s.position);
            if let Ok((lat, lon)) = g.to_wgs84(f.x, f.y) {
                let fix = LocationFix {
                    timestamp: Some(stamp(s.t)),
                    frame_id: MAP.into(),
                    latitude: lat,
                    longitude: lon,
                    altitude: f.z * r.cloud.units.vertical.metres(),
                    position_covariance: vec![0.0; 9],
                    position_covariance_type: location_fix::PositionCovarianceType::Unknown as i32,
                    ..Default::default()
                };
                gnss.log_with_time(&fix, at);
            }
        }
    }
    log_events(f64::INFINITY, &mut pending_events);
    mcap.close().map_err(|e| fail(&e))?;
    Ok(())
}
