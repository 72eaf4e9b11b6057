//! Vehicles that fly or drive a smoothed path, without a physics engine:
//! trajectory timing, the quadrotor model, SE(3) controller and rotor
//! mixer, the rover's pure pursuit and speed control, and the clearance
//! monitor. The app's physics layer calls these every step.

pub mod clearance;
pub mod ground_plan;
pub mod quadrotor;
pub mod rover;
pub mod trajectory;

use serde::{Deserialize, Serialize};

pub use clearance::air_clearance;

/// A vehicle parameter out of range (`field`: the parameter's name in its
/// struct; callers say where the struct came from).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ParamError {
    #[error("{field} must be positive, got {value}")]
    NotPositive { field: String, value: f64 },
    #[error("{field} must be ≥ 0, got {value}")]
    Negative { field: String, value: f64 },
    #[error("{field} must lie in [{min}, {max}), got {value}")]
    OutOfRange { field: &'static str, min: f64, max: f64, value: f64 },
    #[error("the rotors cannot lift this vehicle: hover needs {:.0} % of full thrust (at most 90 %)", hover * 100.0)]
    CannotHover { hover: f64 },
    #[error("wheelbase ({wheelbase}) cannot exceed length ({length})")]
    WheelbaseTooLong { wheelbase: f64, length: f64 },
}

impl ParamError {
    /// Positive and finite, or an error naming `field`.
    pub fn positive(field: impl Into<String>, value: f64) -> Result<(), ParamError> {
        if value.is_finite() && value > 0.0 {
            Ok(())
        } else {
            Err(ParamError::NotPositive { field: field.into(), value })
        }
    }

    /// At least 0 and finite, or an error naming `field`.
    pub fn non_negative(field: impl Into<String>, value: f64) -> Result<(), ParamError> {
        if value.is_finite() && value >= 0.0 {
            Ok(())
        } else {
            Err(ParamError::Negative { field: field.into(), value })
        }
    }
}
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
