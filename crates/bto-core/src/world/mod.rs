//! Collision worlds: one trait for every kind of obstacle model.
//!
//! Planners and all three optimisation steps only talk to [`CollisionWorld`],
//! so they run unchanged on a 2D occupancy grid, a 3D point cloud, or a
//! point cloud with solid building columns.

pub mod caster;
mod cloud_world;
mod collision;
pub mod footprint;
mod grid;
pub mod ground;
pub mod raygrid;
pub mod sensed;
pub mod shapes;
pub mod surface;
pub mod terrain;
pub mod traverse;
pub mod verify;

/// The k-d index is a spatial utility below the pipeline (the cloud's
/// density analysis and filters use it too).
pub use crate::kd::KdIndex;
pub use cloud_world::{CloudWorld, ObstacleMode};
pub use collision::{Blocked, CollisionWorld, Invalid};
pub use footprint::Footprint;
pub use grid::{GridError, GridWorld};
pub use ground::{Contact, GroundGrid, GroundParams, NearCells};
pub use sensed::SensedMap;
pub use shapes::{Motion, MovingShape, Shape, ShapeWorld, Union};
pub use surface::{ColumnGrid, SurfaceModel, SurfaceParams};
