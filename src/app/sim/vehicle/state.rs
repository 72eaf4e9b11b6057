//! The simulation's state and records: what runs (mission, status), what
//! was spawned, and what was measured (telemetry, collisions, summary).
//! Data only; the systems that fill it are in `control` and `monitor`.

use std::sync::Arc;

use bevy::prelude::*;
use serde::Serialize;

use bto_core::Point;
use bto_core::scene::Scene;
use bto_core::vehicle::{Trajectory, VehicleKind};
use bto_core::world::GroundGrid;

use crate::mission::scenario::{Expect, VehicleConfig};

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
    /// A clearance below this is a collision (rotor tips, half-width).
    pub body_radius: f64,
    /// The scenario's `[wind]` and `[estimation]` (quadrotor)...
    pub wind: Option<bto_core::vehicle::wind::WindParams>,
    pub estimation: Option<bto_core::vehicle::estimation::EstimationParams>,
    /// ... and the seed and stream their draws come from.
    pub draws: (u64, u64),
}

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

/// The simulation's state, telemetry and verdict (read by the UI and the
/// headless runner).
#[derive(Resource, Default)]
pub struct SimState {
    pub status: SimStatus,
    pub mission: Option<Arc<Mission>>,
    /// Physics steps taken.
    pub steps: u64,
    pub telemetry: Vec<TelemetrySample>,
    pub collisions: Vec<Collision>,
    pub summary: SimSummary,
    /// The plan this simulation flies, or the one it was reset on (a new
    /// plan is a different one: it starts a new run).
    pub plan: Option<Arc<crate::app::sim::planning::PlanOutcome>>,
}

impl SimState {
    pub fn time(&self) -> f64 {
        self.steps as f64 / PHYSICS_HZ
    }
    pub fn finished(&self) -> bool {
        matches!(self.status, SimStatus::Finished(_) | SimStatus::Failed(_))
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
}

impl Obstacle {
    pub fn name(self) -> &'static str {
        match self {
            Obstacle::Terrain => "terrain",
            Obstacle::Buildings => "building",
            Obstacle::Points => "cloud points",
        }
    }
}

/// One physics step, local frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TelemetrySample {
    pub t: f64,
    pub position: Point,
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
}

/// A collision: a contact with an obstacle collider, or a clearance below
/// the vehicle's radius.
#[derive(Debug, Clone, PartialEq)]
pub struct Collision {
    pub t: f64,
    /// File coordinates.
    pub position: [f64; 3],
    pub kind: CollisionKind,
    /// What was touched (contacts); `None`: the clearance fell below the
    /// vehicle's size near some obstacle.
    pub with: Option<Obstacle>,
}

impl Collision {
    /// What was hit, as reports name it: terrain, building, cloud points, or obstacle.
    pub fn with_name(&self) -> &'static str {
        self.with.map_or("obstacle", Obstacle::name)
    }
}

/// How a collision was detected.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CollisionKind {
    /// A rapier contact with an obstacle's collider.
    Contact,
    /// The monitor's clearance fell below the vehicle's size.
    Clearance,
}

impl std::fmt::Display for CollisionKind {
    /// As reports name it (the serde name).
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            CollisionKind::Contact => "contact",
            CollisionKind::Clearance => "clearance",
        })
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
