//! The vehicles' controller state: a component on the vehicle's body that
//! the controllers (`control`) update every physics step and the monitor
//! and the replanner read.

use bevy::prelude::*;
use bevy_rapier3d::rapier::control::DynamicRayCastVehicleController;

use bto_core::vehicle::{Motors, PurePursuit, Se3Controller, SpeedPi};

/// The quadrotor's controller state.
#[derive(Component)]
pub struct QuadBrain {
    pub controller: Se3Controller,
    pub motors: Motors,
    /// Last commanded rotor speeds (telemetry).
    pub command: [f64; 4],
    /// The wind along this flight (none: still air).
    pub wind: Option<bto_core::vehicle::wind::Wind>,
    /// The air's velocity at the last step, world frame (telemetry).
    pub air: nalgebra::Vector3<f64>,
    /// What the controller sees (none: the truth).
    pub estimator: Option<bto_core::vehicle::estimation::Estimator>,
    /// The vehicle's true parameters and mixer (the controller has its
    /// nominal ones).
    pub actual: bto_core::vehicle::QuadParams,
    pub actual_mixer: bto_core::vehicle::Mixer,
}

/// The rover's controllers; the ray-cast vehicle is created on the first
/// step, once rapier has given the chassis a handle.
#[derive(Component)]
pub struct RoverBrain {
    pub pursuit: PurePursuit,
    pub speed: SpeedPi,
    pub vehicle: Option<DynamicRayCastVehicleController>,
    pub steer: f64,
    /// Per driven wheel, N (negative: brake).
    pub engine: f64,
    pub brake: f64,
    /// Progress along the followed path, m, and speed, m/s (last step).
    pub progress: f64,
    pub speed_now: f64,
    /// How many trajectories of the course the pursuit has followed (a
    /// replan adds one: the pursuit takes the new path).
    pub piece: usize,
}
