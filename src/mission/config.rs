//! The parts of a scenario: its `[[obstacles]]`, `[campaign]`, `[vehicle]`
//! and `[params]` sections as users write them (each field with its
//! default; `Scenario::validate` checks them). Re-exported by
//! [`super::scenario`].

use serde::{Deserialize, Serialize};

use bto_core::PlannerKind;
use bto_core::scene::ObstacleChoice;
use bto_core::vehicle::{QuadParams, RoverParams, Se3Gains, TrajectoryLimits, VehicleKind};

/// An `[[obstacles]]` entry.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObstacleConfig {
    pub shape: ObstacleShape,
    /// File coordinates.
    pub center: [f64; 3],
    /// Metres: a box's extents `[sx, sy, sz]`, a cylinder's `[radius,
    /// height]`, a sphere's `[radius]`.
    pub size: Vec<f64>,
    #[serde(default, skip_serializing_if = "is_zero")]
    pub yaw_deg: f64,
    /// In the planning map as well (default: only in the physics, found by
    /// the sensor).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub known: bool,
    /// Moves at this velocity, m/s (file axes)...
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub velocity: Option<[f64; 3]>,
    /// ... or from `center` through these points (file coordinates) at
    /// `speed` m/s, back to `center` and round again with `loop`.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub waypoints: Vec<[f64; 3]>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub speed: Option<f64>,
    #[serde(default, rename = "loop", skip_serializing_if = "std::ops::Not::not")]
    pub looped: bool,
    /// Simulated seconds before it starts moving.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub start_time_s: f64,
    /// Reported in collisions (default "obstacle N", counted from 1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
}

fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum ObstacleShape {
    #[default]
    Box,
    Cylinder,
    Sphere,
}

impl ObstacleConfig {
    /// The name reports give obstacle `i` (from 0).
    pub fn label(&self, i: usize) -> String {
        self.name.clone().unwrap_or_else(|| format!("obstacle {}", i + 1))
    }

    /// A default box of 2 m at `center` (the panel's "add").
    pub fn box_at(center: [f64; 3]) -> Self {
        Self {
            shape: ObstacleShape::Box,
            center,
            size: vec![2.0, 2.0, 2.0],
            yaw_deg: 0.0,
            known: false,
            velocity: None,
            waypoints: Vec::new(),
            speed: None,
            looped: false,
            start_time_s: 0.0,
            name: None,
        }
    }

    pub(crate) fn validate(&self, i: usize) -> Result<(), SettingError> {
        let bad = |message: String| Err(SettingError::Obstacle { index: i + 1, message });
        let want = match self.shape {
            ObstacleShape::Box => 3,
            ObstacleShape::Cylinder => 2,
            ObstacleShape::Sphere => 1,
        };
        if self.size.len() != want {
            return bad(format!("size takes {want} numbers for a {:?}, got {}", self.shape, self.size.len()));
        }
        if !self.size.iter().all(|v| v.is_finite() && *v > 0.0) {
            return bad("size must be positive".into());
        }
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        if !finite(&self.center) || !self.yaw_deg.is_finite() || !self.start_time_s.is_finite() {
            return bad("center, yaw_deg and start_time_s must be finite".into());
        }
        if self.start_time_s < 0.0 {
            return bad("start_time_s must be ≥ 0".into());
        }
        if self.velocity.is_some_and(|v| !finite(&v)) || !self.waypoints.iter().all(|w| finite(w)) {
            return bad("velocity and waypoints must be finite".into());
        }
        if self.velocity.is_some() && !self.waypoints.is_empty() {
            return bad("give either velocity or waypoints, not both".into());
        }
        match (self.waypoints.is_empty(), self.speed) {
            (false, None) => return bad("waypoints need a speed (m/s)".into()),
            (_, Some(v)) if !(v.is_finite() && v > 0.0) => return bad(format!("speed must be positive, got {v}")),
            (true, Some(_)) => return bad("speed is for waypoints".into()),
            _ => {}
        }
        Ok(())
    }
}

/// The vehicle parameters `[vary]` may draw (`*_scale`: a factor on every
/// component of an array).
pub const VARY_KEYS: [&str; 10] = [
    "quadrotor.mass",
    "quadrotor.k_thrust",
    "quadrotor.motor_tau_up",
    "quadrotor.motor_tau_down",
    "quadrotor.inertia_scale",
    "quadrotor.drag_scale",
    "rover.mass",
    "rover.friction_slip",
    "rover.max_engine_force",
    "rover.suspension_stiffness",
];

/// `[campaign]`.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct CampaignConfig {
    /// Runs (per swept value; `headless --runs N` overrides it).
    pub runs: usize,
    /// Plan again in every run, with seed `params.seed + i` (default: every
    /// run flies the same plan).
    pub replan_each_run: bool,
    /// Vary one parameter over a list of values, `runs` runs each.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sweep: Option<SweepConfig>,
}

impl Default for CampaignConfig {
    fn default() -> Self {
        Self { runs: 20, replan_each_run: false, sweep: None }
    }
}

/// `[campaign.sweep]`: `param` over `values`. Run `k` of each value draws
/// from stream `k` (the same streams at every value: common random
/// numbers, so the curve shows the parameter, not the draws).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SweepConfig {
    /// [`SWEEP_PARAMS`]: the mean wind's speed (its direction kept; east
    /// when calm), the turbulence σ, or every gust's peak.
    pub param: String,
    pub values: Vec<f64>,
}

/// What `[campaign.sweep]` may vary.
pub const SWEEP_PARAMS: [&str; 3] = ["wind.speed", "wind.sigma", "wind.gust_amplitude"];

/// The vehicle and its parameters; every field has a default.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq, Default)]
#[serde(deny_unknown_fields, default)]
pub struct VehicleConfig {
    /// quadrotor | rover | none (plan only).
    pub kind: VehicleKind,
    pub quadrotor: QuadParams,
    pub gains: Se3Gains,
    pub rover: RoverParams,
    pub pursuit: PursuitConfig,
}

/// Rover steering and speed control.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct PursuitConfig {
    /// Pure-pursuit lookahead `Ld = lookahead_gain · v + lookahead_min`.
    pub lookahead_gain: f64,
    pub lookahead_min: f64,
    /// PI speed control: N per m/s, N per m.
    pub speed_kp: f64,
    pub speed_ki: f64,
}

impl Default for PursuitConfig {
    fn default() -> Self {
        Self { lookahead_gain: 0.5, lookahead_min: 1.0, speed_kp: 60.0, speed_ki: 20.0 }
    }
}

/// Trajectory limits; unset fields take the vehicle's defaults
/// (quadrotor 3 m/s, 2 m/s², 2 m/s²; rover 2 m/s, 1 m/s², 1 m/s²).
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Default)]
#[serde(deny_unknown_fields, default)]
pub struct TrajectoryConfig {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_speed: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_accel: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_lateral_accel: Option<f64>,
}

impl TrajectoryConfig {
    pub fn limits(&self, kind: VehicleKind) -> TrajectoryLimits {
        let d = kind.default_limits();
        TrajectoryLimits {
            max_speed: self.max_speed.unwrap_or(d.max_speed),
            max_accel: self.max_accel.unwrap_or(d.max_accel),
            max_lateral_accel: self.max_lateral_accel.unwrap_or(d.max_lateral_accel),
        }
    }
}

/// Planner name as written in a scenario file.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "kebab-case")]
pub enum PlannerChoice {
    #[default]
    Bto,
    Rrt,
    Birrt,
    RrtConnect,
    RrtStar,
}

impl From<PlannerChoice> for PlannerKind {
    fn from(p: PlannerChoice) -> Self {
        match p {
            PlannerChoice::Bto => PlannerKind::Bto,
            PlannerChoice::Rrt => PlannerKind::Rrt,
            PlannerChoice::Birrt => PlannerKind::Birrt,
            PlannerChoice::RrtConnect => PlannerKind::RrtConnect,
            PlannerChoice::RrtStar => PlannerKind::RrtStar,
        }
    }
}

/// The planner's, the scene's and the filters' settings: one field per
/// parameter, turned into core parameters only by `mission::settings`
/// (the command line's flags fill the same fields).
impl From<PlannerKind> for PlannerChoice {
    fn from(p: PlannerKind) -> Self {
        match p {
            PlannerKind::Bto => PlannerChoice::Bto,
            PlannerKind::Rrt => PlannerChoice::Rrt,
            PlannerKind::Birrt => PlannerChoice::Birrt,
            PlannerKind::RrtConnect => PlannerChoice::RrtConnect,
            PlannerKind::RrtStar => PlannerChoice::RrtStar,
        }
    }
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct ScenarioParams {
    pub seed: u64,
    /// `None`: from the density analysis (clouds), 20 px (2D maps).
    pub step: Option<f64>,
    pub safe_distance: Option<f64>,
    pub vehicle_radius: f64,
    pub headroom: f64,
    /// Upper limit of the planning volume in the file's z (street level, rovers).
    pub max_altitude: Option<f64>,
    pub obstacles: ObstacleChoice,
    /// Surface-model cell size in metres; `None`: half the safe distance.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub solid_resolution: Option<f64>,
    /// Unclassified clouds: height above ground that makes a cell a roof (m).
    pub height_threshold: f64,
    pub upsample_iters: usize,
    pub max_iters: usize,
    /// Wall-clock budget of the core planner, seconds (`inf`: none).
    pub time_limit: f64,
    /// Tree-connection threshold; `None`: half the step.
    pub threshold: Option<f64>,
    /// BTO-RRT: probability of a random sample even when unblocked.
    pub random_prob: f64,
    /// The baselines: probability of sampling the goal.
    pub goal_bias: f64,
    /// Spacing of the collision-checked spline samples; `None`: a fifth of
    /// the safe distance (clouds), half a ground cell (rovers), 0.1 px (maps).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub spline_spacing: Option<f64>,
    /// BTO-RRT's anytime mode (several searches, each continued after its
    /// first join; the best wins), with `plan --anytime`'s defaults unless
    /// the three settings below say otherwise.
    pub anytime: bool,
    /// Anytime searches (default 4).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub anytime_restarts: Option<usize>,
    /// Iterations each anytime search continues after its first join (default 100).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub anytime_iters: Option<usize>,
    /// Anytime candidates that are up-sampled (default 2).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub anytime_best: Option<usize>,
    /// Up-sample with the paper's uniform pairs only.
    pub upsample_uniform: bool,
    /// Down-sample the up-sampled path once more before the spline.
    pub trim_key_points: bool,
    /// Run the three optimisation steps for the baselines too (as
    /// `plan --optimize`); BTO-RRT always runs them.
    pub optimize_baselines: bool,
    /// Crop to a box in file coordinates: `[xmin, ymin, zmin, xmax, ymax, zmax]`.
    pub crop: Option<[f64; 6]>,
    /// Voxel-grid downsample to this voxel size (m).
    pub voxel: Option<f64>,
    /// Drop points of these classes before planning (e.g. `[7, 18]` noise).
    pub drop_classes: Vec<u8>,
    /// Statistical outlier removal: `[k, std_factor]` (e.g. `[8, 3]`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub outliers: Option<[f64; 2]>,
}

impl ScenarioParams {
    /// BTO-RRT's anytime mode is asked for: `anytime`, or any of its
    /// tuning keys (as each `--anytime-*` flag implies `--anytime`).
    pub fn anytime_asked(&self) -> bool {
        self.anytime || self.anytime_restarts.is_some() || self.anytime_iters.is_some() || self.anytime_best.is_some()
    }
}

impl Default for ScenarioParams {
    fn default() -> Self {
        Self {
            seed: 0,
            step: None,
            safe_distance: None,
            vehicle_radius: 0.0,
            headroom: bto_core::scene::DEFAULT_HEADROOM,
            max_altitude: None,
            obstacles: ObstacleChoice::Auto,
            solid_resolution: None,
            height_threshold: bto_core::scene::DEFAULT_HEIGHT_THRESHOLD,
            upsample_iters: 1000,
            max_iters: 20_000,
            time_limit: 30.0,
            threshold: None,
            random_prob: 0.0,
            goal_bias: bto_core::PlanParams::default().goal_bias,
            spline_spacing: None,
            anytime: false,
            anytime_restarts: None,
            anytime_iters: None,
            anytime_best: None,
            upsample_uniform: false,
            trim_key_points: false,
            optimize_baselines: false,
            crop: None,
            voxel: None,
            drop_classes: Vec::new(),
            outliers: None,
        }
    }
}

/// A scenario setting that cannot be used; the message names its key.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SettingError {
    #[error("crs: {0}")]
    Crs(bto_core::geo::GeoError),
    #[error("{key} must be positive, got {value}")]
    NotPositive { key: &'static str, value: f64 },
    #[error("{key} must be ≥ 0, got {value}")]
    Negative { key: &'static str, value: f64 },
    #[error("{key} must lie in [{min}, {max}], got {value}")]
    OutOfRange { key: &'static str, min: f64, max: f64, value: f64 },
    #[error("{key} must be a finite number, got {value}")]
    NotFinite { key: &'static str, value: f64 },
    #[error("{0} has a non-finite coordinate")]
    NonFiniteCoordinate(&'static str),
    #[error(
        "the anytime mode is BTO-RRT's; {0} has its own stopping rule (drop params.anytime*, or plan with planner = \"bto\")"
    )]
    AnytimeNotBto(PlannerKind),
    #[error("params.max_iters must be at least 1")]
    NoIterations,
    #[error("params.crop: the minimum corner must lie below the maximum corner")]
    CropCorners,
    #[error("region {0:?}: expected [x0, y0, x1, y1] with x0 < x1 and y0 < y1, all finite")]
    Region([f64; 4]),
    #[error("region and corridor_width both given: a scenario reads a rectangle or a corridor, not both")]
    RegionAndCorridor,
    #[error("params.outliers: expected [k, std_factor] with a whole k ≥ 1 and a positive factor, got [{k}, {factor}]")]
    Outliers { k: f64, factor: f64 },
    #[error("{table}.{error}")]
    Vehicle { table: &'static str, error: bto_core::vehicle::ParamError },
    #[error("{0}")]
    Limits(bto_core::vehicle::TrajectoryError),
    #[error(transparent)]
    Units(bto_core::cloud::units::UnknownUnits),
    #[error("expect.reason is only meaningful with expect.outcome = \"fail\"")]
    ReasonWithoutFail,
    #[error("a 2D map plans only: set vehicle.kind = \"none\"")]
    MapVehicle,
    #[error("a 2D map takes start and goal as [x, y]")]
    MapPoints,
    #[error("tiles: a 2D map cannot have tiles (only point clouds can)")]
    MapTiles,
    #[error("tiles: {0} is not a .las, .laz or .ply file")]
    TileFormat(String),
    #[error("units: a 2D map is in pixels (only point clouds have units)")]
    MapUnits,
    #[error(transparent)]
    Wind(bto_core::vehicle::wind::WindError),
    #[error("campaign.runs must be at least 1")]
    NoRuns,
    #[error(transparent)]
    Estimation(bto_core::vehicle::estimation::EstimationError),
    #[error("vary: unknown parameter \"{0}\" (known: {known})", known = VARY_KEYS.join(", "))]
    VaryKey(String),
    #[error("vary.\"{key}\": {error}")]
    Vary { key: String, error: bto_core::vehicle::vary::DistributionError },
    #[error("campaign.sweep.param: unknown \"{0}\" (known: {known})", known = SWEEP_PARAMS.join(", "))]
    SweepParam(String),
    #[error("campaign.sweep.values: give one or more finite values ≥ 0")]
    SweepValues,
    #[error("obstacles[{index}]: {message}")]
    Obstacle { index: usize, message: String },
    #[error(transparent)]
    Sensor(bto_core::vehicle::lidar::SensorError),
    #[error(transparent)]
    Replan(bto_core::vehicle::replan::ReplanError),
    #[error("expect.min_replans ({min}) is above expect.max_replans ({max})")]
    ReplanBounds { min: u32, max: u32 },
    #[error("a 2D map has no sensor or obstacles (only point clouds are flown)")]
    MapSensing,
}
