//! Vehicles in rapier: a quadrotor or a ground rover follows the smoothed
//! path with the core's controllers, in `FixedUpdate` at 240 Hz, against
//! colliders built from the scene (terrain heightfield, building columns,
//! the cloud's points as voxels along the path). A clearance monitor and
//! rapier's contacts decide collisions; telemetry and a verdict come out.
//!
//! Order inside each fixed step:
//! `VehicleSet::Control` (controllers write forces) → rapier's
//! `PhysicsSet::SyncBackend` → `VehicleSet::Drive` (the rover's ray-cast
//! wheels) → `PhysicsSet::StepSimulation` → `PhysicsSet::Writeback` →
//! `VehicleSet::Sense` (clearance, contacts, telemetry, verdict).

pub mod colliders;
pub mod control;
pub mod monitor;

use std::sync::Arc;

use bevy::prelude::*;
use bevy_rapier3d::prelude::*;

use bto_core::Point;
use bto_core::scene::Scene;
use bto_core::vehicle::{Trajectory, VehicleKind};
use bto_core::world::GroundGrid;

use crate::app::sets::SimSystems;
use crate::mission::scenario::{Expect, VehicleConfig};

pub use monitor::{Collision, SimSummary, TelemetrySample, write_telemetry_csv};

/// Physics rate.
pub const PHYSICS_HZ: f64 = 240.0;

#[derive(SystemSet, Debug, Clone, PartialEq, Eq, Hash)]
pub enum VehicleSet {
    /// Controllers turn the reference and the state into forces.
    Control,
    /// Between rapier's backend sync and its step: the rover's wheels.
    Drive,
    /// After rapier's writeback: clearance, contacts, telemetry, verdict.
    Sense,
}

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
    pub vehicle: VehicleConfig,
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

pub struct VehiclePlugin;

impl Plugin for VehiclePlugin {
    fn build(&self, app: &mut App) {
        let dt = 1.0 / PHYSICS_HZ;
        app.insert_resource(Time::<Fixed>::from_hz(PHYSICS_HZ))
            .insert_resource(TimestepMode::Fixed { dt: dt as f32, substeps: 1 })
            .add_plugins(RapierPhysicsPlugin::<NoUserData>::default().in_fixed_schedule());
        // bevy_rapier 0.36 inserts these message buffers without registering
        // them, so nothing would ever clear them: register them here.
        app.add_message::<CollisionEvent>().add_message::<ContactForceEvent>();
        app.add_message::<SimulateRequest>()
            .add_message::<ResetSimulation>()
            .init_resource::<SimState>()
            .configure_sets(
                FixedUpdate,
                (
                    VehicleSet::Control.before(PhysicsSet::SyncBackend),
                    VehicleSet::Drive.after(PhysicsSet::SyncBackend).before(PhysicsSet::StepSimulation),
                    VehicleSet::Sense.after(PhysicsSet::Writeback),
                ),
            )
            .add_systems(Update, (control::auto_simulate, control::start_or_reset).chain().in_set(SimSystems::Simulate))
            .add_systems(
                FixedUpdate,
                (
                    (control::quad_control, control::rover_steer).in_set(VehicleSet::Control),
                    control::rover_wheels.in_set(VehicleSet::Drive),
                    (monitor::record_telemetry, monitor::detect_collisions, monitor::check_end)
                        .chain()
                        .in_set(VehicleSet::Sense),
                ),
            );
    }
}
