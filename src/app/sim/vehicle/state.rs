//! The simulation's state and records: what runs (mission, status), what
//! was spawned, and what was measured (telemetry, collisions, summary).
//! Data only; the systems that fill it are in `control` and `monitor`.

use std::sync::Arc;

use bevy::prelude::*;
use serde::Serialize;

use bto_core::Point;
use bto_core::scene::Scene;
use bto_core::vehicle::{Trajectory, VehicleKind};
use bto_core::world::{Contact, GroundGrid};

use crate::mission::scenario::{Expect, VehicleConfig};
pub use crate::mission::verdict::CollisionKind;

/// Physics rate.
pub const PHYSICS_HZ: f64 = 240.0;

/// Fly or drive the current plan (restarts a running simulation).
#[derive(Message, Debug, Clone, Default)]
pub struct SimulateRequest;

/// Remove the vehicle and its colliders.
#[derive(Message, Debug, Clone, Default)]
pub struct ResetSimulation;

/// Why a simulation ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SimEnd {
    ReachedGoal,
    Collision,
    Timeout,
    /// The sensor found the way blocked and no replan got round it.
    Blocked,
    /// A rover made no headway along its path for a while (not waiting for
    /// a replan): it cannot drive on, short of the goal.
    Stalled,
}

impl SimStatus {
    /// What the panel says.
    pub fn label(&self) -> String {
        match self {
            SimStatus::Idle => "not started".into(),
            SimStatus::Running => "running".into(),
            SimStatus::Finished(SimEnd::ReachedGoal) => "reached the goal".into(),
            SimStatus::Finished(SimEnd::Collision) => "ended in a collision".into(),
            SimStatus::Finished(SimEnd::Timeout) => "timed out before the goal".into(),
            SimStatus::Finished(SimEnd::Blocked) => "blocked: no way round what the sensor found".into(),
            SimStatus::Finished(SimEnd::Stalled) => "stalled: no headway along the path".into(),
            SimStatus::Failed(e) => e.to_string(),
        }
    }
}

#[derive(Debug, Clone, PartialEq, Default)]
pub enum SimStatus {
    #[default]
    Idle,
    Running,
    Finished(SimEnd),
    /// The plan could not be turned into a trajectory or a vehicle.
    Failed(MissionError),
}

/// Why a plan cannot be flown or driven.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MissionError {
    #[error("2D maps are planned, not flown: the vehicles fly point clouds")]
    Map2d,
    #[error("the scenario has no vehicle (vehicle.kind = \"none\")")]
    NoVehicle,
    #[error("no finished plan")]
    NoPlan,
    #[error("the plan has no smoothed path to follow")]
    NoSmoothedPath,
    #[error("{0}")]
    Trajectory(#[from] bto_core::vehicle::TrajectoryError),
    #[error(transparent)]
    Setting(crate::mission::scenario::SettingError),
}

/// What a simulation flies or drives, in the cloud's local frame.
pub struct Mission {
    pub kind: VehicleKind,
    /// The vehicle the physics simulates (as `[vary]` drew it)...
    pub vehicle: VehicleConfig,
    /// ... and the one its controller assumes (the scenario's).
    pub nominal: VehicleConfig,
    pub trajectory: Trajectory,
    pub scene: Arc<Scene>,
    /// The rover's drivable ground.
    pub ground: Option<Arc<GroundGrid>>,
    /// The cloud planned in (its origin maps local → file coordinates).
    pub cloud: Arc<bto_core::cloud::PointCloud>,
    pub goal: Point,
    pub expect: Expect,
    /// A clearance below this is a collision (rotor tips); a rover's
    /// clearance is its footprint's, and only contact (0) is one.
    pub body_radius: f64,
    /// The scenario's `[wind]` and `[estimation]` (quadrotor)...
    pub wind: Option<bto_core::vehicle::wind::WindParams>,
    pub estimation: Option<bto_core::vehicle::estimation::EstimationParams>,
    /// ... and the seed and stream their draws come from.
    pub draws: (u64, u64),
    /// The scenario's obstacles (local frame), known or not.
    pub obstacles: Arc<Vec<bto_core::world::MovingShape>>,
    /// The LiDAR (none: the map is trusted).
    pub sensor: Option<bto_core::vehicle::lidar::SensorParams>,
    pub replan: bto_core::vehicle::replan::ReplanParams,
    /// What a replan runs with: the plan's parameters and trajectory limits.
    pub params: bto_core::PipelineParams,
    pub limits: bto_core::vehicle::TrajectoryLimits,
    /// The known obstacles as a world (planned around from the start).
    pub known: Option<Arc<bto_core::world::ShapeWorld>>,
}

/// One replan: when and where the conflict was seen and what came of it
/// (local frame; reports convert).
#[derive(Debug, Clone, PartialEq)]
pub struct ReplanEvent {
    /// When the conflict was seen, s.
    pub t: f64,
    /// The vehicle's position then.
    pub position: Point,
    pub conflict: Point,
    /// Along the path, m.
    pub conflict_distance: f64,
    /// It braked while waiting (else it kept going).
    pub braked: bool,
    pub iterations: usize,
    pub planning_ms: f64,
    /// The new path's length, m (none: no path was found).
    pub path_length: Option<f64>,
    /// When the new trajectory took over, s.
    pub applied_at: Option<f64>,
    /// Why no new trajectory came of it.
    pub failure: Option<String>,
}

/// Whether runs are being recorded: the sensor then keeps every scan
/// (`sensing::ScanLog`) for the recording's `/lidar` and `/sensed`.
#[derive(Resource, Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct RecordScans(pub bool);

/// Which run of a campaign this app simulates: its wind draws from stream
/// `run` of `seed` (the scenario's seed). A single run is run 0.
#[derive(Resource, Debug, Clone, Default, PartialEq)]
pub struct CampaignRun {
    pub run: u64,
    pub seed: Option<u64>,
    /// The vehicle as `[vary]` drew it (the physics'; the controller keeps
    /// the scenario's nominal one).
    pub vehicle: Option<crate::mission::scenario::VehicleConfig>,
}

/// The run: what it flies and how it stands. Changes when a run starts,
/// ends or is reset (so its change detection means something): the
/// per-step record is [`Flight`], the course and the replans [`Route`].
#[derive(Resource, Default)]
pub struct SimState {
    pub status: SimStatus,
    pub mission: Option<Arc<Mission>>,
    /// The plan this simulation flies, or the one it was reset on (a new
    /// plan is a different one: it starts a new run).
    pub plan: Option<Arc<crate::app::sim::planning::PlanOutcome>>,
    /// Why the run ended blocked.
    pub blocked: Option<String>,
    /// The planning sweep of a rover's plan through the physics world.
    pub sweep: Option<Arc<Sweep>>,
}

impl SimState {
    pub fn finished(&self) -> bool {
        matches!(self.status, SimStatus::Finished(_) | SimStatus::Failed(_))
    }
}

/// What the run has flown: written every physics step (by the monitor).
#[derive(Resource, Default)]
pub struct Flight {
    /// Physics steps taken.
    pub steps: u64,
    pub telemetry: Vec<TelemetrySample>,
    pub collisions: Vec<Collision>,
    pub summary: SimSummary,
}

impl Flight {
    /// Simulated time, s.
    pub fn time(&self) -> f64 {
        self.steps as f64 / PHYSICS_HZ
    }
}

/// What the vehicle follows (the plan's trajectory, then each replan's)
/// and every replan asked for: written only when a replan is asked for,
/// answered or takes over.
#[derive(Resource, Default)]
pub struct Route {
    pub course: Option<bto_core::vehicle::replan::Course>,
    pub replans: Vec<ReplanEvent>,
}

/// A run as its readers see it (the verdict, the report, a recording):
/// its state, its record, its route.
#[derive(Clone, Copy)]
pub struct Run<'a> {
    pub sim: &'a SimState,
    pub flight: &'a Flight,
    pub route: &'a Route,
}

impl<'a> Run<'a> {
    pub fn of(world: &'a World) -> Self {
        Self { sim: world.resource(), flight: world.resource(), route: world.resource() }
    }
}

/// Everything a simulation spawned (despawned on reset).
#[derive(Component)]
pub struct SimEntity;

/// The simulated vehicle's body.
#[derive(Component)]
pub struct VehicleBody;

/// An obstacle collider (contact with it is a collision), and what it is.
#[derive(Component, Debug, Clone, Copy, PartialEq, Eq)]
pub enum Obstacle {
    Terrain,
    Buildings,
    /// The cloud's points as voxels.
    Points,
    /// The scenario's obstacle `i` (`[[obstacles]]`, from 0).
    Scenario(usize),
}

impl Mission {
    /// The ground's height at `(x, y)`: a rover's grid's, else the
    /// scene's surface model's.
    pub fn ground_at(&self, x: f64, y: f64) -> f64 {
        match &self.ground {
            Some(g) => g.ground_at(x, y),
            None => self.scene.surface.ground_at(x, y),
        }
    }

    /// Is a clearance of `d` a collision?
    pub fn too_near(&self, d: f64) -> bool {
        match self.kind {
            VehicleKind::Rover => d <= 0.0,
            _ => d < self.body_radius,
        }
    }
}

impl Obstacle {
    /// As reports name it (a scenario obstacle by its name in `m`).
    pub fn name(self, m: &Mission) -> String {
        match self {
            Obstacle::Terrain => "ground".into(),
            Obstacle::Buildings => Contact::Building.name().into(),
            Obstacle::Points => match m.kind {
                VehicleKind::Rover => Contact::Obstacle.name().into(),
                _ => "cloud points".into(),
            },
            Obstacle::Scenario(i) => {
                m.obstacles.get(i).map_or_else(|| format!("obstacle {}", i + 1), |o| o.name.clone())
            }
        }
    }
}

/// One physics step, local frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TelemetrySample {
    pub t: f64,
    pub position: Point,
    /// The body's attitude, local frame (x east, y north, z up): `[x, y, z, w]`.
    pub attitude: [f64; 4],
    pub velocity: Point,
    pub reference: Point,
    pub tracking_error: f64,
    pub clearance: f64,
    /// Quadrotor: commanded rotor speeds, rad/s.
    pub rotors: [f64; 4],
    /// Rover: steering angle (rad), engine force per driven wheel (N), speed (m/s).
    pub steer: f64,
    pub engine: f64,
    pub speed: f64,
    /// The air's velocity at the vehicle (wind), world frame, m/s.
    pub air: Point,
    /// The sensor this step: rays cast, returns, and the sensed map's
    /// occupied voxels.
    pub rays: u32,
    pub returns: u32,
    pub sensed_voxels: u32,
    /// Distance to the nearest obstacle the map lacks, m (capped).
    pub unknown_distance: f64,
}

/// A collision: a contact with an obstacle collider, or a clearance below
/// the vehicle's radius.
#[derive(Debug, Clone, PartialEq)]
pub struct Collision {
    pub t: f64,
    /// File coordinates.
    pub position: [f64; 3],
    pub kind: CollisionKind,
    /// What was touched (contacts) or came too near: terrain, building,
    /// cloud points, a scenario obstacle's name, or "obstacle" (the
    /// clearance fell below the vehicle's size near some obstacle).
    pub with: String,
}

impl Collision {
    pub fn with_name(&self) -> &str {
        &self.with
    }
}

/// The run in numbers.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct SimSummary {
    pub reached_goal: bool,
    pub time_to_goal_s: Option<f64>,
    pub collisions: usize,
    pub min_clearance_m: f64,
    pub max_tracking_error_m: f64,
    pub rms_tracking_error_m: f64,
    pub distance_m: f64,
    pub final_distance_to_goal_m: f64,
    pub sim_time_s: f64,
    /// Quadrotor: the lowest and highest commanded rotor speed, rad/s.
    pub rotor_min_rad_s: Option<f64>,
    pub rotor_max_rad_s: Option<f64>,
    #[serde(skip)]
    pub(super) sq_error_sum: f64,
}

/// A pose of the sweep that touches something.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepContact {
    /// The reference's time, s.
    pub t: f64,
    /// The chassis centre (local frame; reports convert).
    pub position: Point,
    /// What it touches or comes too near: ground, obstacle voxel,
    /// building, or a known scenario obstacle by name.
    pub with: String,
    /// The chassis' distance to it, m (0: in contact).
    pub distance_m: f64,
}

/// What the sweep found.
#[derive(Debug, Clone, PartialEq)]
pub struct Sweep {
    /// Poses checked.
    pub poses: usize,
    /// The smallest distance from the chassis to an obstacle (not the
    /// ground), capped at 5 m.
    pub min_clearance_m: f64,
    /// The smallest gap between the chassis and the ground (capped at
    /// 0.5 m).
    pub min_ground_gap_m: f64,
    /// The clearance monitor's view: the smallest distance from the
    /// footprint to the ground grid's solid cells, capped at 5 m.
    pub min_footprint_clearance_m: f64,
    /// Each stretch of poses in contact or too near, by its first pose.
    pub contacts: Vec<SweepContact>,
}
