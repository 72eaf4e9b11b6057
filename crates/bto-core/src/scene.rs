//! From a loaded cloud to a collision world: k-d tree, density analysis,
//! surface model, obstacle mode and planning volume, built once.

use std::time::Instant;

use serde::Serialize;

use crate::cloud::{DensityReport, PointCloud, analyze_density};
use crate::geom::Aabb;
use crate::kd::IndexError;
use crate::world::surface::{CLASS_BUILDING, CLASS_GROUND, SurfaceError, SurfaceModel, SurfaceParams};
use crate::world::{CloudWorld, KdIndex, ObstacleMode};

/// `--obstacles points|solid|auto`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, serde::Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum ObstacleChoice {
    Points,
    Solid,
    #[default]
    Auto,
}

impl ObstacleChoice {
    /// The name the command line and scenarios use.
    pub fn name(self) -> &'static str {
        match self {
            Self::Points => "points",
            Self::Solid => "solid",
            Self::Auto => "auto",
        }
    }
}

impl std::str::FromStr for ObstacleChoice {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "points" => Ok(Self::Points),
            "solid" => Ok(Self::Solid),
            "auto" => Ok(Self::Auto),
            _ => Err(format!("unknown obstacle mode '{s}' (expected points, solid or auto)")),
        }
    }
}

/// Default planning volume above the highest point, metres.
pub const DEFAULT_HEADROOM: f64 = 10.0;
/// Default height above ground that makes a cell of an unclassified cloud a roof.
pub const DEFAULT_HEIGHT_THRESHOLD: f64 = 2.5;

#[derive(Debug, Clone)]
pub struct SceneOptions {
    /// Safe distance; `None` = from the density analysis.
    pub safe: Option<f64>,
    /// Step size; `None` = from the density analysis.
    pub step: Option<f64>,
    /// Added to the safe distance.
    pub vehicle_radius: f64,
    /// Planning volume above the highest point (a drone may fly over roofs).
    pub headroom: f64,
    /// Upper limit of the planning volume in the local frame (e.g. a
    /// street-level flight or a rover); `None`: highest point + headroom.
    pub max_z: Option<f64>,
    pub obstacles: ObstacleChoice,
    /// Surface grid resolution; `None` = half the safe distance.
    pub resolution: Option<f64>,
    /// Unclassified clouds: roof height above ground.
    pub height_threshold: f64,
    /// k of the k-NN density analysis (the original: 3).
    pub k: usize,
}

impl Default for SceneOptions {
    fn default() -> Self {
        Self {
            safe: None,
            step: None,
            vehicle_radius: 0.0,
            headroom: DEFAULT_HEADROOM,
            max_z: None,
            obstacles: ObstacleChoice::Auto,
            resolution: None,
            height_threshold: DEFAULT_HEIGHT_THRESHOLD,
            k: 3,
        }
    }
}

#[derive(Debug, Clone, thiserror::Error)]
pub enum SceneError {
    #[error("{0}")]
    Index(#[from] IndexError),
    #[error("{0}")]
    Surface(#[from] SurfaceError),
    #[error("invalid setting: {0}")]
    BadSetting(String),
}

/// What `auto` picks and why.
#[derive(Debug, Clone, Serialize)]
pub struct AutoDecision {
    pub mode: ObstacleMode,
    pub reason: String,
}

/// Timings of the scene build (ms).
#[derive(Debug, Clone, Default, Serialize)]
pub struct SceneTimings {
    pub kd_tree_ms: f64,
    pub analysis_ms: f64,
    pub surface_ms: f64,
}

pub struct Scene {
    pub world: CloudWorld,
    pub density: DensityReport,
    pub surface: SurfaceModel,
    pub auto: AutoDecision,
    pub step: f64,
    pub safe: f64,
    pub timings: SceneTimings,
    /// Notes a user should read (e.g. conservative solid columns).
    pub notes: Vec<String>,
}

impl Scene {
    /// Pipeline parameters for this scene: its step (threshold half of it)
    /// and spline samples a fifth of its safe distance apart.
    pub fn pipeline_params(&self) -> crate::pipeline::PipelineParams {
        crate::pipeline::PipelineParams {
            plan: crate::plan::PlanParams::for_step(self.step),
            smooth: crate::smooth::SmoothParams::for_safe_distance(self.safe),
            ..Default::default()
        }
    }
}

/// Airborne scans see surfaces from above: when the file is classified
/// (ground/building classes, as ALS deliveries are) or nearly all points lie
/// on their cell's top surface, buildings are hollow shells → solid.
pub fn decide_mode(cloud: &PointCloud, surface: &SurfaceModel) -> AutoDecision {
    let classified = cloud
        .attributes
        .classification
        .as_ref()
        .is_some_and(|c| c.iter().any(|&k| k == CLASS_GROUND || k == CLASS_BUILDING));
    if classified {
        return AutoDecision {
            mode: ObstacleMode::Solid,
            reason: "classified cloud (ground/building classes present), as airborne deliveries are".into(),
        };
    }
    let top = surface.top_surface_fraction(cloud, 1.0);
    if top >= 0.8 {
        AutoDecision {
            mode: ObstacleMode::Solid,
            reason: format!(
                "{:.0} % of the points lie within 1 m of their cell's top surface: looks airborne (roofs, hardly any facades)",
                top * 100.0
            ),
        }
    } else {
        AutoDecision {
            mode: ObstacleMode::Points,
            reason: format!(
                "only {:.0} % of the points lie on their cell's top surface: facades are sampled (terrestrial or mobile scan)",
                top * 100.0
            ),
        }
    }
}

pub fn build_scene(cloud: &PointCloud, opts: &SceneOptions) -> Result<Scene, SceneError> {
    let positive = |what: &str, v: f64| {
        if v.is_finite() && v > 0.0 {
            Ok(v)
        } else {
            Err(SceneError::BadSetting(format!("{what} must be a positive number, got {v}")))
        }
    };
    if !(opts.vehicle_radius.is_finite() && opts.vehicle_radius >= 0.0) {
        return Err(SceneError::BadSetting(format!("vehicle radius must be ≥ 0, got {}", opts.vehicle_radius)));
    }
    if !(opts.headroom.is_finite() && opts.headroom >= 0.0) {
        return Err(SceneError::BadSetting(format!("headroom must be ≥ 0, got {}", opts.headroom)));
    }
    let t = Instant::now();
    let index = KdIndex::build(&cloud.points)?;
    let kd_tree_ms = t.elapsed().as_secs_f64() * 1e3;
    let t = Instant::now();
    let density = analyze_density(cloud, &index, opts.k, opts.vehicle_radius);
    let analysis_ms = t.elapsed().as_secs_f64() * 1e3;
    let safe = match opts.safe {
        Some(s) => positive("safe distance", s)? + opts.vehicle_radius,
        None => density.safe_distance,
    };
    let step = match opts.step {
        Some(s) => positive("step", s)?,
        None => density.step,
    };
    if !(safe > 0.0 && step > 0.0) {
        return Err(SceneError::BadSetting(format!(
            "the density analysis gave a zero safe distance or step (all sampled points coincide?); give --safe and --step (got safe {safe}, step {step})"
        )));
    }
    let t = Instant::now();
    let mut sp = SurfaceParams::for_safe_distance(safe);
    if let Some(r) = opts.resolution {
        sp.resolution = r;
    }
    sp.height_threshold = opts.height_threshold;
    // Keep the grid manageable on huge extents.
    let b = cloud.local_bounds();
    let extent = (b.max[0] - b.min[0]).max(b.max[1] - b.min[1]);
    if opts.resolution.is_none() {
        // At most ~2 M cells: the layer stays a few bytes per point.
        let area = (b.max[0] - b.min[0]).max(1.0) * (b.max[1] - b.min[1]).max(1.0);
        sp.resolution = sp.resolution.max((area / 2.0e6).sqrt()).max(extent / 8192.0);
    }
    let surface = SurfaceModel::build(cloud, &sp)?;
    let surface_ms = t.elapsed().as_secs_f64() * 1e3;
    let auto = decide_mode(cloud, &surface);
    let mode = match opts.obstacles {
        ObstacleChoice::Points => ObstacleMode::Points,
        ObstacleChoice::Solid => ObstacleMode::Solid,
        ObstacleChoice::Auto => auto.mode,
    };
    let mut notes = Vec::new();
    if mode == ObstacleMode::Solid && surface.roof_source == crate::world::surface::RoofSource::HeightAboveGround {
        notes.push(format!(
            "the cloud is not classified: every cell more than {} m above the ground is solid, so trees and bridges are solid too (conservative)",
            opts.height_threshold
        ));
    }
    let mut top = b.max[2] + opts.headroom;
    if let Some(z) = opts.max_z {
        if !z.is_finite() || z <= b.min[2] {
            return Err(SceneError::BadSetting(format!(
                "the maximum altitude must lie above the lowest point of the cloud (local {:.2} m), got local {z}",
                b.min[2]
            )));
        }
        top = top.min(z);
    }
    let bounds = Aabb { min: b.min, max: [b.max[0], b.max[1], top] };
    let world = CloudWorld::new(index, &surface, safe, bounds, mode).keeping_in(local_corridor(cloud));
    Ok(Scene {
        world,
        density,
        surface,
        auto,
        step,
        safe,
        timings: SceneTimings { kd_tree_ms, analysis_ms, surface_ms },
        notes,
    })
}

/// The corridor a cloud was read by, in its local frame (metres).
pub fn local_corridor(cloud: &PointCloud) -> Option<crate::cloud::copc::Corridor> {
    let c = cloud.region?.corridor?;
    let f = cloud.frame();
    let local = |q: [f64; 2]| {
        let l = f.to_local([q[0], q[1], cloud.origin[2]]);
        [l[0], l[1]]
    };
    Some(crate::cloud::copc::Corridor {
        a: local(c.a),
        b: local(c.b),
        radius: c.radius * cloud.units.horizontal.metres(),
    })
}

/// A mission for a cloud that came without one.
#[derive(Debug, Clone)]
pub struct DefaultMission {
    /// Start and goal in the planning (local) frame.
    pub start: crate::geom::Point,
    pub goal: crate::geom::Point,
    /// What was chosen, for the status line.
    pub note: String,
}

/// Start and goal near the two ends of the footprint's diagonal (south-west
/// and north-east corner), `height` above the obstacle surface there (the
/// terrain floor, or a solid roof): each end moves inwards along the
/// diagonal, and up, until it is a valid position of the scene. `None` when
/// no valid pair exists (the whole cloud is solid, for example).
pub fn default_mission(scene: &Scene, height: f64) -> Option<DefaultMission> {
    use crate::geom::Point;
    use crate::world::CollisionWorld;
    let b = scene.world.bounds();
    let (lo, hi) = (Point::new(b.min[0], b.min[1], 0.0), Point::new(b.max[0], b.max[1], 0.0));
    let find = |from: &Point, to: &Point| -> Option<Point> {
        for k in 0..=40 {
            let t = 0.03 + 0.01 * k as f64; // 3 % … 43 % of the way in
            let xy = from + (to - from) * t;
            let top = scene.world.columns().top_at(xy.x, xy.y);
            for h in [height, 2.0 * height, 4.0 * height] {
                let p = Point::new(xy.x, xy.y, (top + h).min(b.max[2] - 0.1 * height));
                if scene.world.why_invalid(&p).is_none() {
                    return Some(p);
                }
            }
        }
        None
    };
    let start = find(&lo, &hi)?;
    let goal = find(&hi, &lo)?;
    let note = format!(
        "default mission: start and goal near the ends of the cloud's diagonal, {height:.1} m or more above the \
         surface, no ceiling; step {:.2} m and safe distance {:.2} m from the density analysis",
        scene.step, scene.safe
    );
    Some(DefaultMission { start, goal, note })
}
