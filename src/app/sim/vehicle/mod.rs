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
//! `VehicleSet::Sense` (the LiDAR's rays, clearance, contacts, telemetry,
//! the end of the run, replanning on what the sensor found).

pub mod brain;
pub mod clearance;
pub mod colliders;
pub mod control;
pub mod monitor;
pub mod obstacles;
pub mod replanning;
pub mod sensing;
pub mod state;
pub mod sweep;

use bevy::prelude::*;
use bevy_rapier3d::prelude::*;

use crate::app::sets::SimSystems;

pub use monitor::{STALL_S, write_telemetry_csv};
pub use state::*;

#[derive(SystemSet, Debug, Clone, PartialEq, Eq, Hash)]
pub enum VehicleSet {
    /// Controllers turn the reference and the state into forces.
    Control,
    /// Between rapier's backend sync and its step: the rover's wheels.
    Drive,
    /// After rapier's writeback: clearance, contacts, telemetry, verdict.
    Sense,
}

/// The systems that only some missions need: each group runs only while
/// its entities exist (a condition per group, checked once per step, costs
/// less than running its systems to find nothing to do).
#[derive(SystemSet, Debug, Clone, PartialEq, Eq, Hash)]
pub enum Optional {
    /// The rover's steering and wheels.
    Rover,
    /// The LiDAR and replanning.
    Sensor,
    /// Kinematic obstacles.
    Moving,
}

pub struct VehiclePlugin;

impl Plugin for VehiclePlugin {
    fn build(&self, app: &mut App) {
        let dt = 1.0 / PHYSICS_HZ;
        app.insert_resource(Time::<Fixed>::from_hz(PHYSICS_HZ))
            .insert_resource(TimestepMode::Fixed { dt: dt as f32, substeps: 1 })
            .add_plugins(
                RapierPhysicsPlugin::<NoUserData>::default().in_fixed_schedule().with_default_system_setup(false),
            );
        physics_systems(app);
        // bevy_rapier 0.36 inserts these message buffers without registering
        // them, so nothing would ever clear them: register them here.
        app.add_message::<CollisionEvent>().add_message::<ContactForceEvent>();
        app.add_message::<SimulateRequest>()
            .add_message::<ResetSimulation>()
            .init_resource::<SimState>()
            .init_resource::<Flight>()
            .init_resource::<Route>()
            .init_resource::<CampaignRun>()
            .init_resource::<RecordScans>()
            .init_resource::<colliders::StaticWorld>()
            .init_resource::<replanning::ReplanWait>()
            .configure_sets(
                FixedUpdate,
                (
                    VehicleSet::Control.before(PhysicsSet::SyncBackend),
                    VehicleSet::Drive.after(PhysicsSet::SyncBackend).before(PhysicsSet::StepSimulation),
                    VehicleSet::Sense.after(PhysicsSet::Writeback),
                    Optional::Rover.run_if(any_with_component::<brain::RoverBrain>),
                    Optional::Sensor.run_if(any_with_component::<sensing::Perception>),
                    Optional::Moving.run_if(any_with_component::<obstacles::MovingObstacle>),
                ),
            )
            .add_systems(Update, (control::auto_simulate, control::start_or_reset).chain().in_set(SimSystems::Simulate))
            .add_systems(
                FixedUpdate,
                (
                    (
                        control::quad_control,
                        control::rover_steer.in_set(Optional::Rover),
                        obstacles::move_obstacles.in_set(Optional::Moving),
                    )
                        .chain()
                        .in_set(VehicleSet::Control),
                    control::rover_wheels.in_set(VehicleSet::Drive).in_set(Optional::Rover),
                    (
                        sensing::scan.in_set(Optional::Sensor),
                        monitor::monitor,
                        replanning::replan.in_set(Optional::Sensor),
                    )
                        .chain()
                        .in_set(VehicleSet::Sense),
                ),
            );
    }
}

/// bevy_rapier's systems, only those this simulation needs. Its default
/// set-up runs 19 systems and 10 command sync points in every fixed step
/// (character controllers, joints, multiple contexts, collider edits,
/// impulses, mass read-back, colliding-entity lists), which alone cost a
/// quadrotor step about as much as rapier's own step and the controller
/// together. Bodies and colliders are spawned (and despawned) only in
/// `Update`, so they enter rapier once per frame, after `PostUpdate`'s
/// transform propagation; a step then syncs forces and kinematic targets,
/// steps, and writes the poses back. No transforms propagate inside the
/// fixed step (bevy_rapier's default runs both of Bevy's propagation
/// systems there, the parallel one on the task pool, a fifth of an empty
/// step): rapier's poses are the truth for bodies, and moving obstacles
/// set their global transform themselves.
fn physics_systems(app: &mut App) {
    use bevy_rapier3d::plugin::systems as rapier;
    app.add_systems(
        PostUpdate,
        (rapier::init_rigid_bodies, rapier::init_colliders).chain().after(bevy::transform::TransformSystems::Propagate),
    )
    .configure_sets(FixedUpdate, (PhysicsSet::SyncBackend, PhysicsSet::StepSimulation, PhysicsSet::Writeback).chain())
    .add_systems(
        FixedUpdate,
        (
            rapier::apply_rigid_body_user_changes.in_set(PhysicsSet::SyncBackend).in_set(Optional::Moving),
            rapier::step_simulation::<NoUserData>.in_set(PhysicsSet::StepSimulation),
            rapier::writeback_rigid_bodies.in_set(PhysicsSet::Writeback),
        ),
    );
}
