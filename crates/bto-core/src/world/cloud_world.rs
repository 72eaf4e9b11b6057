//! The point-cloud collision world: point obstacles (k-d tree, safe
//! distance) AND the column layer (terrain floor, optionally solid
//! buildings), behind the same [`CollisionWorld`] trait as the 2D grid.

use serde::Serialize;

use super::collision::{CollisionWorld, Invalid};
use super::surface::{ColumnGrid, SurfaceModel};
use crate::cloud::copc::Corridor;
use crate::geom::{Aabb, Point};
use crate::kd::KdIndex;

/// Which obstacle model to plan against.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ObstacleMode {
    /// Points only: a position is free when the nearest point is farther
    /// than the safe distance (plus the terrain floor).
    Points,
    /// Points and solid building columns.
    Solid,
}

impl ObstacleMode {
    pub fn name(self) -> &'static str {
        match self {
            ObstacleMode::Points => "points",
            ObstacleMode::Solid => "solid",
        }
    }
}

/// Sphere tracing stops (and reports a hit) when the clearance falls below
/// this fraction of the safe distance: conservative by at most 0.1 %.
const TRACE_TOLERANCE: f64 = 1e-3;
const MAX_TRACE_STEPS: usize = 200_000;

pub struct CloudWorld {
    index: KdIndex,
    safe: f64,
    tol: f64,
    bounds: Aabb,
    columns: ColumnGrid,
    mode: ObstacleMode,
    /// The loaded corridor (local frame) when the cloud is a corridor of
    /// a larger one: nothing beyond it was read, so nothing beyond is free.
    keep_in: Option<Corridor>,
}

impl CloudWorld {
    /// `bounds` is the planning volume in the local frame.
    pub fn new(index: KdIndex, surface: &SurfaceModel, safe: f64, bounds: Aabb, mode: ObstacleMode) -> Self {
        let columns = ColumnGrid::new(surface, safe, mode == ObstacleMode::Solid);
        Self { index, safe, tol: TRACE_TOLERANCE * safe, bounds, columns, mode, keep_in: None }
    }

    /// The same world, free only inside `corridor` (local frame, metres).
    pub fn keeping_in(mut self, corridor: Option<Corridor>) -> Self {
        self.keep_in = corridor;
        self
    }

    /// The corridor plans must stay in, if the cloud is only a corridor.
    pub fn keep_in(&self) -> Option<&Corridor> {
        self.keep_in.as_ref()
    }

    fn inside(&self, p: &Point) -> bool {
        self.keep_in.as_ref().is_none_or(|c| c.contains([p.x, p.y]))
    }

    /// Where the segment leaves the corridor: `None` when it stays inside
    /// (the corridor is convex: both ends inside suffices), 0 when `a` is
    /// outside, else the last parameter found inside by bisection.
    fn corridor_exit(&self, a: &Point, b: &Point) -> Option<f64> {
        let c = self.keep_in.as_ref()?;
        if !c.contains([a.x, a.y]) {
            return Some(0.0);
        }
        if c.contains([b.x, b.y]) {
            return None;
        }
        let (mut lo, mut hi) = (0.0, 1.0);
        for _ in 0..48 {
            let t = 0.5 * (lo + hi);
            let p = a + (b - a) * t;
            if c.contains([p.x, p.y]) { lo = t } else { hi = t }
        }
        Some(lo)
    }

    pub fn safe_distance(&self) -> f64 {
        self.safe
    }
    pub fn mode(&self) -> ObstacleMode {
        self.mode
    }
    pub fn columns(&self) -> &ColumnGrid {
        &self.columns
    }
    pub fn index(&self) -> &KdIndex {
        &self.index
    }

    /// Distance from `p` to the nearest cloud point, at most `cap`: the
    /// query only looks that far, which in open space is far cheaper than
    /// an unbounded one (for the exact distance, query `index()`).
    pub fn clearance_within(&self, p: &Point, cap: f64) -> f64 {
        self.index.nearest_within(p, cap).map_or(cap, |d| d.min(cap))
    }

    /// True when the nearest point is farther than the safe distance plus
    /// the tracing tolerance (the test of `is_free`), looking no farther.
    fn points_clear(&self, p: &Point) -> bool {
        let limit = self.safe + self.tol;
        self.index.nearest_within(p, limit).is_none_or(|d| d > limit)
    }

    /// Sphere tracing against the points: advance by (nearest distance −
    /// safe distance), which is exact for the point model — no fixed sample
    /// count that could jump over a thin wall.
    ///
    /// Each query is bounded: it looks only as far as certifying the rest
    /// of the segment needs, and at most `reach` beyond the safe distance.
    /// A query that finds nothing within its bound gives the bound as a
    /// lower bound of the clearance, which is all a step needs; the reach
    /// starts at [`TRACE_REACH`] safe distances and doubles while the
    /// queries keep finding nothing (open sky), so long segments still take
    /// few steps. Bounded queries are what makes tracing cheap in open
    /// space: an unbounded one visits every k-d leaf its ball reaches.
    ///
    /// With `check_end`, the end point must also pass `is_free`'s clearance
    /// test (beyond the tolerance band): usually the last ball already
    /// proves it, else one more query decides (reported as a hit at 1).
    fn points_first_hit(&self, a: &Point, b: &Point, check_end: bool) -> Option<f64> {
        let d = b - a;
        let len = d.norm();
        let reach0 = TRACE_REACH * self.safe + 2.0 * self.tol;
        let mut reach = reach0;
        let mut s = 0.0;
        for _ in 0..MAX_TRACE_STEPS {
            let p = if len > 0.0 { a + d * (s / len) } else { *a };
            let rest = len - s;
            // Enough to cover the rest with more than the tolerance to spare.
            let want = rest + 2.0 * self.tol;
            let cap = self.safe + want.min(reach);
            let near = match self.index.nearest_within(&p, cap) {
                Some(near) => {
                    reach = reach0;
                    near
                }
                None => {
                    reach *= 2.0;
                    cap
                }
            };
            let clearance = near - self.safe;
            if clearance <= self.tol {
                return Some(if len > 0.0 { s / len } else { 0.0 });
            }
            if s + clearance >= len {
                // b lies in the free ball around p: nearest(b) ≥ nearest(p) − |b − p|.
                let margin = clearance - rest;
                if !check_end || margin > self.tol || self.points_clear(b) {
                    return None;
                }
                return Some(1.0);
            }
            s += clearance;
        }
        Some(s / len) // pathological grazing: report blocked (conservative)
    }
}

/// How far beyond the safe distance a trace's first query looks, in safe
/// distances (doubled after each query that finds nothing).
const TRACE_REACH: f64 = 2.0;

/// What a carried clearance bound gives up per segment (m): more than the
/// rounding of f32 query points over a local frame of kilometres.
const CARRY_SLACK: f64 = 1e-3;
/// How far beyond the safe distance a carried bound's query looks, in safe
/// distances: spline samples a fifth of the safe distance apart certify
/// about twenty at a time.
const CARRY_REACH: f64 = 4.0;

impl CollisionWorld for CloudWorld {
    fn bounds(&self) -> Aabb {
        self.bounds
    }

    fn dim(&self) -> usize {
        3
    }

    fn is_free(&self, p: &Point) -> bool {
        crate::geom::is_finite(p)
            && self.bounds.contains(p)
            && self.inside(p)
            && self.columns.is_free(p)
            && self.points_clear(p)
    }

    /// A segment is free only if both endpoints are: the tracing tolerance
    /// would otherwise accept an endpoint inside the tolerance band that
    /// `is_free` refuses. (The trace's first step is exactly `is_free(a)`:
    /// bounds, column top and the same clearance test; only `b` needs the
    /// extra check.)
    fn first_hit(&self, a: &Point, b: &Point) -> Option<f64> {
        if !(self.bounds.contains(a) && self.bounds.contains(b)) {
            return Some(0.0);
        }
        if let Some(t) = self.corridor_exit(a, b) {
            // Obstacles before the corridor's edge come first.
            let cut = a + (b - a) * t;
            return Some(if t > 0.0 { self.first_hit(a, &cut).map_or(t, |h| h * t) } else { 0.0 });
        }
        // The walk may only touch b's column at a cell boundary: test it.
        let c = self.columns.first_hit(a, b).or_else(|| (!self.columns.is_free(b)).then_some(1.0));
        // Points are only traced up to the column hit, if any.
        match c {
            Some(0.0) => Some(0.0),
            Some(tc) => {
                let cut = a + (b - a) * tc;
                Some(self.points_first_hit(a, &cut, false).map_or(tc, |tp| tp * tc))
            }
            None => self.points_first_hit(a, b, true),
        }
    }

    /// Consecutive segments share their clearance: the nearest point to
    /// `b` is at least `nearest(a) − |ab|` away, so in open space one query
    /// certifies a run of short segments (the spline samples). A segment
    /// the carried bound cannot certify takes the full test; the answers
    /// are exactly those of `segment_free`, segment by segment.
    fn segments_free(&self, pts: &[Point]) -> Vec<bool> {
        let mut out = Vec::with_capacity(pts.len().saturating_sub(1));
        // A lower bound of the distance from the current point to the cloud.
        let mut bound: Option<f64> = None;
        for w in pts.windows(2) {
            let (a, b) = (&w[0], &w[1]);
            let len = (b - a).norm();
            let cheap = self.bounds.contains(a)
                && self.bounds.contains(b)
                && self.inside(a)
                && self.inside(b)
                && self.columns.first_hit(a, b).is_none()
                && self.columns.is_free(b);
            if cheap {
                // Bounded, as in the trace: a run of samples needs only
                // a few safe distances of certified clearance.
                let near =
                    *bound.get_or_insert_with(|| self.clearance_within(a, (1.0 + CARRY_REACH) * self.safe + len));
                // The trace's first ball (radius near − safe) covers b with
                // room to spare: free, as the full test would find.
                if near - self.safe - len > self.tol {
                    out.push(true);
                    // Less 1 mm: distances are computed from f32 query
                    // points, so the bound must not rely on f64 exactness.
                    bound = Some(near - len - CARRY_SLACK);
                    continue;
                }
            }
            out.push(self.segment_free(a, b));
            bound = None;
        }
        out
    }

    fn why_invalid(&self, p: &Point) -> Option<Invalid> {
        if !crate::geom::is_finite(p) {
            return Some(Invalid::NonFinite);
        }
        if !self.bounds.contains(p) {
            return Some(Invalid::OutsideCloud);
        }
        if let Some(c) = self.keep_in.as_ref().filter(|c| !c.contains([p.x, p.y])) {
            return Some(Invalid::OutsideCorridor { distance: c.distance([p.x, p.y]), radius: c.radius });
        }
        let top = self.columns.top_at(p.x, p.y);
        if p.z < top {
            return Some(if self.columns.solid[self.column_index(p)] {
                Invalid::InsideBuilding { top }
            } else {
                Invalid::BelowTerrain { top }
            });
        }
        if let Some(d) = self.index.nearest_within(p, self.safe + self.tol)
            && d <= self.safe + self.tol
        {
            return Some(Invalid::TooClose { distance: d, safe: self.safe });
        }
        None
    }
}

impl CloudWorld {
    fn column_index(&self, p: &Point) -> usize {
        let g = &self.columns;
        let cx = (((p.x - g.origin[0]) / g.cell).floor().max(0.0) as usize).min(g.nx - 1);
        let cy = (((p.y - g.origin[1]) / g.cell).floor().max(0.0) as usize).min(g.ny - 1);
        cy * g.nx + cx
    }
}
