//! Vehicles that fly or drive a smoothed path, without a physics engine:
//! trajectory timing, the quadrotor model, SE(3) controller and rotor
//! mixer, the rover's pure pursuit and speed control, and the clearance
//! monitor. The app's physics layer calls these every step.

pub mod clearance;
mod error;
pub mod estimation;
pub mod ground_plan;
pub mod lidar;
pub mod perception;
pub mod quadrotor;
pub mod replan;
pub mod rover;
pub mod trajectory;
pub mod vary;
pub mod waypoints;
pub mod wind;

use serde::{Deserialize, Serialize};

pub use clearance::air_clearance;
pub use error::ParamError;

pub use quadrotor::{Mixer, Motors, QuadParams, QuadSim, QuadState, Se3Controller, Se3Gains, Wrench};
pub use rover::{BicycleSim, PurePursuit, RoverParams, SpeedPi};
pub use trajectory::{Reference, Trajectory, TrajectoryError, TrajectoryLimits};

/// Which vehicle a scenario simulates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum VehicleKind {
    #[default]
    Quadrotor,
    Rover,
    /// Plan only.
    None,
}

impl VehicleKind {
    pub fn name(self) -> &'static str {
        match self {
            VehicleKind::Quadrotor => "quadrotor",
            VehicleKind::Rover => "rover",
            VehicleKind::None => "none",
        }
    }

    pub fn default_limits(self) -> TrajectoryLimits {
        match self {
            VehicleKind::Rover => TrajectoryLimits::ROVER,
            _ => TrajectoryLimits::QUADROTOR,
        }
    }
}

/// Extra clearance the planner keeps for the quadrotor's tracking error, m:
/// the SE(3) controller stays within 0.15 m of the reference on the
/// shipped scenarios (BENCHMARKS.md), so 0.25 m leaves headroom.
pub const QUAD_TRACKING_MARGIN: f64 = 0.25;
/// Extra clearance for the rover's tracking error (pure pursuit cuts
/// corners by about Ld²/2R), m.
pub const ROVER_TRACKING_MARGIN: f64 = 0.2;

/// What the planner adds to the safe distance for a vehicle: its radius
/// (rotor tips, or the rover's half-width) plus the tracking margin.
pub fn planning_margin(kind: VehicleKind, quad: &QuadParams, rover: &RoverParams) -> f64 {
    match kind {
        VehicleKind::Quadrotor => quad.radius() + QUAD_TRACKING_MARGIN,
        VehicleKind::Rover => rover.half_width() + ROVER_TRACKING_MARGIN,
        VehicleKind::None => 0.0,
    }
}
