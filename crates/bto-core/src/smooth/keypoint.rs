//! Key-point cubic-spline smoother with collision-driven key-point insertion.

use serde::{Deserialize, Serialize};

use super::spline::NaturalSpline;
use crate::geom::Point;
use crate::plan::Control;
use crate::world::CollisionWorld;

/// The most spline samples one pass may check; a spacing that needs more
/// for the path's length is refused as bad input.
pub const MAX_SPLINE_SAMPLES: usize = 5_000_000;

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct SmoothParams {
    /// Spacing of the spline samples that are collision checked (the
    /// original: 0.1 unit of arc length). Consecutive samples are joined by
    /// segments that pass the world's exact segment test.
    pub sample_spacing: f64,
    /// Bound on refit passes; hitting it is an error, never a hang.
    pub max_passes: usize,
    /// Bound on the number of key points.
    pub max_key_points: usize,
}

impl SmoothParams {
    /// On clouds: spline samples a fifth of the safe distance apart.
    pub fn for_safe_distance(safe: f64) -> Self {
        Self { sample_spacing: safe / 5.0, ..Self::default() }
    }
}

impl Default for SmoothParams {
    fn default() -> Self {
        Self { sample_spacing: 0.1, max_passes: 64, max_key_points: 200_000 }
    }
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SmoothError {
    #[error("the key-point polyline itself is not collision free; cannot smooth it")]
    PolylineBlocked,
    #[error(
        "smoothing did not converge within {passes} passes ({key_points} key points); the up-sampled path is still valid"
    )]
    NoConvergence { passes: usize, key_points: usize },
    #[error("invalid smoothing parameter: {0}")]
    BadParam(String),
    #[error("smoothing stopped (cancelled or out of time); the up-sampled path is still valid")]
    Stopped,
}

/// The smoothed path: a C2 spline through the key points, and the dense
/// collision-checked samples that a vehicle follows.
#[derive(Debug, Clone)]
pub struct SmoothedPath {
    pub spline: NaturalSpline,
    pub key_points: Vec<Point>,
    pub samples: Vec<Point>,
    /// Refit passes that needed key-point insertion.
    pub passes: usize,
    pub inserted: usize,
}

/// Fit a natural cubic spline through `key_points`; while any part of it
/// collides, insert the midpoint between the two key points that bound the
/// colliding piece (the key point nearest the collision and its
/// predecessor) and refit.
///
/// This terminates because inserted points lie on the collision-free key
/// polyline: once key points are closer than the sample spacing, the checked
/// samples *are* key points. The loop is bounded anyway.
pub fn keypoint_smooth<W: CollisionWorld + ?Sized>(
    world: &W,
    key_points: &[Point],
    params: &SmoothParams,
    control: &Control<'_>,
) -> Result<SmoothedPath, SmoothError> {
    if !(params.sample_spacing.is_finite() && params.sample_spacing > 0.0) {
        return Err(SmoothError::BadParam(format!(
            "sample spacing must be positive and finite, got {}",
            params.sample_spacing
        )));
    }
    let mut keys = key_points.to_vec();
    crate::geom::dedup_path(&mut keys, 1e-9);
    if !world.path_free(&keys) {
        return Err(SmoothError::PolylineBlocked);
    }
    if keys.len() < 2 {
        return Err(SmoothError::BadParam("a path needs two distinct end points".into()));
    }
    // The spline is at most a few times longer than its key polyline.
    let needed = 2.0 * crate::geom::path_length(&keys) / params.sample_spacing + keys.len() as f64;
    if needed > MAX_SPLINE_SAMPLES as f64 {
        return Err(SmoothError::BadParam(format!(
            "spline spacing {} is too fine for a path of length {:.1}: it needs about {needed:.0} samples, \
             the limit is {MAX_SPLINE_SAMPLES}; use a spacing of at least {:.3e}",
            params.sample_spacing,
            crate::geom::path_length(&keys),
            params.sample_spacing * needed / MAX_SPLINE_SAMPLES as f64
        )));
    }
    let mut inserted = 0;
    for pass in 0..=params.max_passes {
        if control.should_stop().is_some() {
            return Err(SmoothError::Stopped);
        }
        let spline = NaturalSpline::fit(&keys);
        let (samples, interval) = spline.sample(params.sample_spacing);
        let mut bad = vec![false; keys.len() - 1];
        let mut any = false;
        for (k, free) in world.segments_free(&samples).into_iter().enumerate() {
            if !free {
                bad[interval[k + 1]] = true;
                any = true;
            }
        }
        if !any {
            return Ok(SmoothedPath { spline, key_points: keys, samples, passes: pass, inserted });
        }
        if pass == params.max_passes || keys.len() >= params.max_key_points {
            return Err(SmoothError::NoConvergence { passes: pass, key_points: keys.len() });
        }
        let mut next = Vec::with_capacity(keys.len() * 2);
        for j in 0..keys.len() - 1 {
            next.push(keys[j]);
            if bad[j] {
                next.push((keys[j] + keys[j + 1]) * 0.5);
                inserted += 1;
            }
        }
        next.push(keys[keys.len() - 1]);
        keys = next;
    }
    unreachable!("the loop returns on its last pass")
}
