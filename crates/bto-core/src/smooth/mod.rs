//! The three-step path optimisation of BTO-RRT.
//!
//! 1. [`downsample`]: greedy vertex reduction.
//! 2. [`upsample`]: iterated random partial shortcuts.
//! 3. [`keypoint_smooth`]: natural cubic spline through the key points with
//!    collision-driven key-point insertion.
//!
//! Every function keeps the endpoints exactly and returns only paths whose
//! every segment passed the world's exact segment check.

mod downsample;
mod keypoint;
mod spline;
mod upsample;

pub use downsample::downsample;
pub use keypoint::{MAX_SPLINE_SAMPLES, SmoothError, SmoothParams, SmoothedPath, keypoint_smooth};
pub use spline::{CubicSpline, NaturalSpline};
pub use upsample::{MAX_UPSAMPLE_ITERS, UpsampleParams, upsample};
