//! The `foxglove` profile: one MCAP file of protobuf messages with
//! Foxglove's schemas (`foxglove.PointCloud`, `foxglove.SceneUpdate`,
//! `foxglove.FrameTransforms`, ...), the telemetry CSV's columns as JSON.

use std::io::BufWriter;
use std::path::Path;
use std::sync::Arc;

use bto_core::plan::Tree;
use bto_core::world::{Motion, MovingShape, Shape};
use bto_core::{PipelineResult, Point};
use foxglove::messages::{
    Color, CubePrimitive, CylinderPrimitive, FrameTransform, FrameTransforms, LinePrimitive, LocationFix, Log,
    PackedElementField, Point3, PointCloud, Pose, PoseInFrame, Quaternion, SceneEntity, SceneUpdate, SpherePrimitive,
    Timestamp, Vector3, line_primitive, location_fix, log, packed_element_field,
};
use foxglove::{Channel, ChannelBuilder, Context, McapWriter, Schema};

use super::{Event, FieldKind, Level, MAP, Packed, Recording, RecordingError, Replanned, Sample, Scan, nanos};

fn stamp(t: f64) -> Timestamp {
    let ns = nanos(t);
    Timestamp::new((ns / 1_000_000_000) as u32, (ns % 1_000_000_000) as u32)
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

/// Packed points as a `foxglove.PointCloud` in frame `map` at `t`.
fn point_cloud(t: f64, p: Packed) -> PointCloud {
    use packed_element_field::NumericType;
    let fields = p
        .fields
        .iter()
        .map(|(name, offset, kind)| {
            let kind = match kind {
                FieldKind::F32 => NumericType::Float32,
                FieldKind::U16 => NumericType::Uint16,
                FieldKind::U8 => NumericType::Uint8,
            };
            PackedElementField { name: (*name).into(), offset: *offset, r#type: kind as i32 }
        })
        .collect();
    PointCloud {
        timestamp: Some(stamp(t)),
        frame_id: MAP.into(),
        pose: Some(Pose { position: Some(Vector3::default()), orientation: Some(quat(&[0.0, 0.0, 0.0, 1.0])) }),
        point_stride: p.stride,
        fields,
        data: p.data.into(),
    }
}

/// The sensed map after a scan: one entity `sensed` of cubes (replacing
/// the last).
fn sensed_message(t: f64, voxels: &[[f32; 3]], edge: f64) -> SceneUpdate {
    let color = Some(Color { r: 1.0, g: 0.3, b: 0.1, a: 0.7 });
    let cubes = voxels
        .iter()
        .map(|v| CubePrimitive {
            pose: Some(Pose {
                position: Some(Vector3 { x: v[0] as f64, y: v[1] as f64, z: v[2] as f64 }),
                orientation: Some(quat(&[0.0, 0.0, 0.0, 1.0])),
            }),
            size: Some(Vector3 { x: edge, y: edge, z: edge }),
            color,
        })
        .collect();
    let e = SceneEntity {
        timestamp: Some(stamp(t)),
        frame_id: MAP.into(),
        id: "sensed".into(),
        cubes,
        ..Default::default()
    };
    SceneUpdate { deletions: Vec::new(), entities: vec![e] }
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
    use std::fmt::Write;
    let mut out = String::with_capacity(24 * columns.len());
    out.push('{');
    for (k, (c, v)) in columns.iter().zip(row).enumerate() {
        if k > 0 {
            out.push(',');
        }
        // Writing into a String cannot fail.
        let _ = if v.is_finite() { write!(out, "\"{c}\":{v}") } else { write!(out, "\"{c}\":null") };
    }
    out.push('}');
    out.into_bytes()
}

/// Write `r` to the file `path`.
/// Every channel of the profile, on one context (a file's, or the live
/// server's).
pub struct Channels {
    cloud: Channel<PointCloud>,
    plan: Channel<SceneUpdate>,
    tf: Channel<FrameTransforms>,
    pose: Channel<PoseInFrame>,
    reference: Channel<PoseInFrame>,
    telemetry: Arc<foxglove::RawChannel>,
    gnss: Channel<LocationFix>,
    obstacles: Channel<SceneUpdate>,
    events: Channel<Log>,
    lidar: Option<Channel<PointCloud>>,
    sensed: Option<Channel<SceneUpdate>>,
}

impl Channels {
    /// The channels on `ctx`; `/telemetry` with the CSV's `columns`, and
    /// `/lidar` and `/sensed` where the vehicle `scans`.
    pub fn new(ctx: &Arc<Context>, columns: &[String], scans: bool) -> Result<Self, foxglove::FoxgloveError> {
        let scan_channels = scans.then(|| {
            (ChannelBuilder::new("/lidar").context(ctx).build(), ChannelBuilder::new("/sensed").context(ctx).build())
        });
        let (lidar, sensed) = scan_channels.map_or((None, None), |(l, s)| (Some(l), Some(s)));
        Ok(Self {
            cloud: ChannelBuilder::new("/cloud").context(ctx).build(),
            plan: ChannelBuilder::new("/plan").context(ctx).build(),
            tf: ChannelBuilder::new("/tf").context(ctx).build(),
            pose: ChannelBuilder::new("/vehicle/pose").context(ctx).build(),
            reference: ChannelBuilder::new("/reference/pose").context(ctx).build(),
            telemetry: ChannelBuilder::new("/telemetry")
                .context(ctx)
                .message_encoding("json")
                .schema(telemetry_schema(columns))
                .build_raw()?,
            gnss: ChannelBuilder::new("/gnss").context(ctx).build(),
            obstacles: ChannelBuilder::new("/obstacles").context(ctx).build(),
            events: ChannelBuilder::new("/events").context(ctx).build(),
            lidar,
            sensed,
        })
    }

    /// The scene at the start: the cloud (a seeded subset beyond
    /// [`super::CLOUD_POINTS`]: the note says so), the plan, the obstacles.
    pub fn scene(
        &self,
        cloud: &bto_core::cloud::PointCloud,
        seed: u64,
        plan: Option<&PipelineResult>,
        obstacles: &[MovingShape],
    ) -> Option<String> {
        let (points, note) = super::pack_cloud(cloud, seed);
        self.cloud.log_with_time(&point_cloud(0.0, points), 0u64);
        if let Some(p) = plan {
            self.plan.log_with_time(&plan_message(p), 0u64);
        }
        if !obstacles.is_empty() {
            self.obstacles.log_with_time(&obstacles_message(obstacles, 0.0), 0u64);
        }
        note
    }

    /// The `k`-th physics step: `/tf`, the poses, the telemetry row; moving
    /// obstacles and the WGS84 fix (`fix`) at a tenth of the physics rate.
    pub fn step(&self, k: usize, s: &Sample, columns: &[String], moving: &[MovingShape], fix: Option<(f64, f64, f64)>) {
        let at = nanos(s.t);
        let body = Pose { position: Some(v3(&s.position)), orientation: Some(quat(&s.attitude)) };
        self.tf.log_with_time(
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
        self.pose
            .log_with_time(&PoseInFrame { timestamp: Some(stamp(s.t)), frame_id: MAP.into(), pose: Some(body) }, at);
        let ref_pose = Pose { position: Some(v3(&s.reference)), orientation: Some(quat(&[0.0, 0.0, 0.0, 1.0])) };
        self.reference.log_with_time(
            &PoseInFrame { timestamp: Some(stamp(s.t)), frame_id: MAP.into(), pose: Some(ref_pose) },
            at,
        );
        let json = telemetry_json(columns, &s.row);
        self.telemetry.log_with_meta(&json, foxglove::PartialMetadata { log_time: Some(at) });
        if !k.is_multiple_of(24) {
            return;
        }
        if !moving.is_empty() && k > 0 {
            self.obstacles.log_with_time(&obstacles_message(moving, s.t), at);
        }
        if let Some((latitude, longitude, altitude)) = fix {
            let fix = LocationFix {
                timestamp: Some(stamp(s.t)),
                frame_id: MAP.into(),
                latitude,
                longitude,
                altitude,
                position_covariance: vec![0.0; 9],
                position_covariance_type: location_fix::PositionCovarianceType::Unknown as i32,
                ..Default::default()
            };
            self.gnss.log_with_time(&fix, at);
        }
    }

    /// The `i`-th replanned path (0-based), `replan_<i+1>` on `/plan`.
    pub fn replan(&self, i: usize, rp: &Replanned) {
        let id = format!("replan_{}", i + 1);
        let e = line(&id, rp.path.iter().map(p3).collect(), false, [1.0, 0.5, 0.1, 1.0], 3.0);
        self.plan.log_with_time(&SceneUpdate { deletions: Vec::new(), entities: vec![e] }, nanos(rp.t));
    }

    pub fn event(&self, e: &Event) {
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
        self.events.log_with_time(&msg, nanos(e.t));
    }

    /// A scan's returns on `/lidar`, the sensed map (voxels of edge
    /// `voxel`) on `/sensed` where it changed.
    pub fn scan(&self, scan: &Scan, voxel: f64) {
        if let Some(c) = &self.lidar {
            c.log_with_time(&point_cloud(scan.t, super::pack_xyz(&scan.returns)), nanos(scan.t));
        }
        if let (Some(c), Some(v)) = (&self.sensed, &scan.sensed) {
            c.log_with_time(&sensed_message(scan.t, v, voxel), nanos(scan.t));
        }
    }
}

/// Write `r` to the file `path`.
pub fn write(r: &Recording<'_>, path: &Path) -> Result<(), RecordingError> {
    let fail =
        |e: &dyn std::fmt::Display| RecordingError::Write { path: path.display().to_string(), reason: e.to_string() };
    let file = std::fs::File::create(path).map_err(|e| fail(&e))?;
    // A context of its own: channels and sinks of other runs (other jobs)
    // never mix in.
    let ctx: Arc<Context> = Context::new();
    let mcap = McapWriter::new().context(&ctx).create(BufWriter::new(file)).map_err(|e| fail(&e))?;
    mcap.write_metadata("bto_sim", super::metadata(r)).map_err(|e| fail(&e))?;
    let ch = Channels::new(&ctx, r.columns, !r.scans.is_empty()).map_err(|e| fail(&e))?;
    let note = ch.scene(r.cloud, r.seed, r.plan, r.obstacles);
    let mut all_events: Vec<Event> = r.events.to_vec();
    if let Some(note) = note {
        all_events.push(Event { t: 0.0, level: Level::Info, text: note });
    }
    all_events.sort_by(|a, b| a.t.total_cmp(&b.t));
    let mut events = all_events.iter().peekable();
    let mut scans = r.scans.iter().peekable();
    let mut replans = r.replans.iter().enumerate().peekable();
    let moving: &[MovingShape] =
        if r.obstacles.iter().any(|o| !matches!(o.motion, Motion::Still)) { r.obstacles } else { &[] };
    for (k, s) in r.samples.iter().enumerate() {
        while let Some(scan) = scans.next_if(|sc| sc.t <= s.t) {
            ch.scan(scan, r.sensed_voxel);
        }
        while let Some((i, rp)) = replans.next_if(|(_, rp)| rp.t <= s.t) {
            ch.replan(i, rp);
        }
        while let Some(e) = events.next_if(|e| e.t <= s.t) {
            ch.event(e);
        }
        let fix = if k % 24 == 0 { super::wgs84(r, s) } else { None };
        ch.step(k, s, r.columns, moving, fix);
    }
    scans.for_each(|scan| ch.scan(scan, r.sensed_voxel));
    events.for_each(|e| ch.event(e));
    mcap.close().map_err(|e| fail(&e))?;
    Ok(())
}
