//! The one collision interface every planner plans in, and why a point
//! is not valid.

use crate::geom::{Aabb, Point};

/// Why a point cannot be a start or goal (the messages complete "start
/// (x, y, z) …").
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Invalid {
    #[error("has a non-finite coordinate")]
    NonFinite,
    #[error(
        "is outside the planning volume [{:.3}, {:.3}] x [{:.3}, {:.3}] x [{:.3}, {:.3}]",
        bounds.min[0], bounds.max[0], bounds.min[1], bounds.max[1], bounds.min[2], bounds.max[2]
    )]
    OutsideVolume { bounds: Aabb },
    /// Outside the cloud's planning volume (its bounds, ceiling included).
    #[error("is outside the cloud's planning volume")]
    OutsideCloud,
    #[error("is inside an obstacle")]
    InsideObstacle,
    /// Outside the corridor of the cloud that was read (a COPC corridor):
    /// nothing is known there.
    #[error(
        "is {distance:.1} m from the mission's line, outside the corridor of the cloud that was read (radius {radius:.1} m); widen it or give a region"
    )]
    OutsideCorridor { distance: f64, radius: f64 },
    /// `top`: the column's top in the local frame, safe distance included.
    #[error("is inside a solid building column (top {top:.2} m in the local frame, safe distance included)")]
    InsideBuilding { top: f64 },
    #[error("is below the terrain floor (ground + safe distance = {top:.2} m in the local frame)")]
    BelowTerrain { top: f64 },
    #[error("is {distance:.2} m from the nearest point, inside the safe distance {safe:.2} m")]
    TooClose { distance: f64, safe: f64 },
    /// A rover's point off its ground grid.
    #[error("is outside the cloud")]
    OffGround,
    #[error("is not drivable: {}", .0.describe())]
    NotDrivable(Blocked),
    /// Within the rover's half-width (and margin) of a blocked cell, and
    /// why that cell is blocked.
    #[error("is within the rover's half-width of {}", .0.map_or("blocked ground", |b| b.describe()))]
    TooNarrow(Option<Blocked>),
    /// A rover's goal on ground steeper than it stops on.
    #[error("lies on a {slope_deg:.1}° slope, steeper than the {limit_deg:.1}° the rover stops on")]
    SteepToStop { slope_deg: f64, limit_deg: f64 },
    #[error("coincides with the start")]
    CoincidesWithStart,
}

impl Invalid {
    /// Outside the volume planned in (rather than blocked inside it).
    pub fn is_outside(&self) -> bool {
        matches!(
            self,
            Invalid::OutsideVolume { .. }
                | Invalid::OutsideCloud
                | Invalid::OffGround
                | Invalid::OutsideCorridor { .. }
        )
    }
}

/// What a planner needs to know about obstacles.
pub trait CollisionWorld: Send + Sync {
    /// The planning volume. Random samples are drawn inside it and every
    /// valid position lies inside it.
    fn bounds(&self) -> Aabb;

    /// 2 for planar worlds (z is always 0), 3 otherwise.
    fn dim(&self) -> usize;

    /// True when `p` is inside the bounds and collision free.
    fn is_free(&self, p: &Point) -> bool;

    /// Where the straight segment `a → b` first becomes blocked, as the
    /// fraction `t ∈ [0, 1]` of the way from `a` to `b`; `None` when the
    /// whole segment is free. Must be exact for the world's obstacle model
    /// (no fixed-count sampling that can jump over a thin wall).
    fn first_hit(&self, a: &Point, b: &Point) -> Option<f64>;

    /// True when every point of the segment `a → b` is free.
    fn segment_free(&self, a: &Point, b: &Point) -> bool {
        self.first_hit(a, b).is_none()
    }

    /// [`CollisionWorld::segment_free`] for each segment of the polyline
    /// `pts`, in order (worlds may share work between neighbours; the
    /// answers are the same).
    fn segments_free(&self, pts: &[Point]) -> Vec<bool> {
        pts.windows(2).map(|w| self.segment_free(&w[0], &w[1])).collect()
    }

    /// Why `p` is not a valid start or goal, or `None` when it is.
    fn why_invalid(&self, p: &Point) -> Option<Invalid> {
        if !crate::geom::is_finite(p) {
            return Some(Invalid::NonFinite);
        }
        if !self.bounds().contains(p) {
            return Some(Invalid::OutsideVolume { bounds: self.bounds() });
        }
        if !self.is_free(p) {
            return Some(Invalid::InsideObstacle);
        }
        None
    }

    /// True when every segment of the polyline is free.
    fn path_free(&self, path: &[Point]) -> bool {
        path.iter().all(|p| self.is_free(p)) && path.windows(2).all(|w| self.segment_free(&w[0], &w[1]))
    }
}

/// Sphere tracing on an exact distance `distance(p)` to a world's solids:
/// advance by (distance − safe) and report the first fraction of `a → b`
/// within 0.1 % of the safe distance (conservative by at most that).
/// Shared by the worlds whose distance is cheap and exact (solids, the
/// sensed voxels); the cloud's k-d tracing bounds its queries instead.
pub(crate) fn sphere_trace(a: &Point, b: &Point, safe: f64, distance: impl Fn(&Point) -> f64) -> Option<f64> {
    const TOLERANCE: f64 = 1e-3;
    const MAX_STEPS: usize = 100_000;
    let len = (b - a).norm();
    let tol = TOLERANCE * safe.max(1e-3);
    let mut s = 0.0;
    for _ in 0..MAX_STEPS {
        let p = if len > 0.0 { a + (b - a) * (s / len) } else { *a };
        let clear = distance(&p) - safe;
        if clear <= tol {
            return Some(if len > 0.0 { s / len } else { 0.0 });
        }
        if s >= len {
            return None;
        }
        s = (s + clear).min(len);
    }
    // Pathological grazing: report blocked (conservative).
    Some(s / len.max(f64::MIN_POSITIVE))
}

/// References and boxes of a world are that world.
macro_rules! forward_collision_world {
    ($($ty:ty),*) => {$(
        impl<W: CollisionWorld + ?Sized> CollisionWorld for $ty {
            fn bounds(&self) -> Aabb {
                (**self).bounds()
            }
            fn dim(&self) -> usize {
                (**self).dim()
            }
            fn is_free(&self, p: &Point) -> bool {
                (**self).is_free(p)
            }
            fn first_hit(&self, a: &Point, b: &Point) -> Option<f64> {
                (**self).first_hit(a, b)
            }
            fn segments_free(&self, pts: &[Point]) -> Vec<bool> {
                (**self).segments_free(pts)
            }
        }
    )*};
}

forward_collision_world!(&W, Box<W>);

/// Why a cell is blocked.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum Blocked {
    Obstacle = 1,
    Building = 2,
    Water = 3,
    NoGround = 4,
    Steep = 5,
    Step = 6,
    Rough = 7,
}

impl Blocked {
    pub const ALL: [Blocked; 7] =
        [Self::Obstacle, Self::Building, Self::Water, Self::NoGround, Self::Steep, Self::Step, Self::Rough];
    pub fn from_code(c: u8) -> Option<Self> {
        Self::ALL.into_iter().find(|b| *b as u8 == c)
    }
    pub fn describe(self) -> &'static str {
        match self {
            Blocked::Obstacle => "an obstacle between the rover's step height and its height",
            Blocked::Building => "a building",
            Blocked::Water => "water",
            Blocked::NoGround => "no ground in the scan (a canal or a gap)",
            Blocked::Steep => "terrain steeper than the rover's slope limit",
            Blocked::Step => "a step (kerb) higher than the rover climbs",
            Blocked::Rough => "ground rougher than the rover's wheels climb",
        }
    }
}
