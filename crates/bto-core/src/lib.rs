//! BTO-RRT planner core.
//!
//! A pure library (no Bevy): point clouds and their analysis, collision
//! worlds (2D occupancy grids, 3D point-cloud k-d trees), the BTO-RRT core
//! and its baselines, and the three-step path optimisation (down-sample,
//! up-sample, key-point cubic spline).
//!
//! The pipeline as the folder tree shows it:
//! `cloud` → `world` → `plan` → `smooth` → [`pipeline`].
//!
//! Every random choice comes from an RNG the caller seeds; every long loop
//! honours the caller's [`plan::Control`] (cancel flag, time budget).

pub mod cloud;
pub mod experiments;
pub mod geo;
pub mod geom;
pub mod kd;
pub mod par;
pub mod pipeline;
pub mod plan;
pub mod scene;
pub mod smooth;
pub mod stats;
pub mod vehicle;
pub mod world;

pub use geom::{Aabb, Point};
pub use pipeline::{AnytimeParams, Pipeline, PipelineError, PipelineParams, PipelineResult, Stage, StageName};
pub use plan::{Control, PlanError, PlanOutput, PlanParams, PlannerKind, StopReason, Tree};
pub use world::{CollisionWorld, GridWorld};
