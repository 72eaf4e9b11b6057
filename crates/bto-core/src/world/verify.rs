//! Independent checks for tests and benchmarks. They share no code with the
//! planners' collision tests (no k-d tree, no sphere tracing, no traversal).

use std::collections::HashMap;

use crate::geom::Point;

/// Exact minimum distance from a set of points to segments, by brute force
/// over a uniform hash grid.
pub struct BruteForceClearance<'a> {
    points: &'a [[f32; 3]],
    cell: f64,
    buckets: HashMap<(i64, i64, i64), Vec<u32>>,
}

impl<'a> BruteForceClearance<'a> {
    pub fn new(points: &'a [[f32; 3]], cell: f64) -> Self {
        let mut buckets: HashMap<(i64, i64, i64), Vec<u32>> = HashMap::new();
        for (i, p) in points.iter().enumerate() {
            let k = (
                (p[0] as f64 / cell).floor() as i64,
                (p[1] as f64 / cell).floor() as i64,
                (p[2] as f64 / cell).floor() as i64,
            );
            buckets.entry(k).or_default().push(i as u32);
        }
        Self { points, cell, buckets }
    }

    /// Smallest distance from any point to the segment, looking only at
    /// points within `radius` of it (returns `radius` when none is closer).
    pub fn segment_clearance(&self, a: &Point, b: &Point, radius: f64) -> f64 {
        let lo = a.inf(b).add_scalar(-radius);
        let hi = a.sup(b).add_scalar(radius);
        let k = |v: f64| (v / self.cell).floor() as i64;
        let mut best = radius;
        let ab = b - a;
        let len2 = ab.norm_squared();
        for x in k(lo.x)..=k(hi.x) {
            for y in k(lo.y)..=k(hi.y) {
                for z in k(lo.z)..=k(hi.z) {
                    let Some(ids) = self.buckets.get(&(x, y, z)) else { continue };
                    for &i in ids {
                        let q = self.points[i as usize];
                        let q = Point::new(q[0] as f64, q[1] as f64, q[2] as f64);
                        let t = if len2 > 0.0 { ((q - a).dot(&ab) / len2).clamp(0.0, 1.0) } else { 0.0 };
                        best = best.min((a + ab * t - q).norm());
                    }
                }
            }
        }
        best
    }

    /// Smallest clearance along a polyline.
    pub fn path_clearance(&self, path: &[Point], radius: f64) -> f64 {
        path.windows(2).map(|w| self.segment_clearance(&w[0], &w[1], radius)).fold(radius, f64::min)
    }
}

/// Roof heights at a fine resolution, straight from the building-class
/// points: a path sample under a roof is inside a building.
pub struct RoofCheck {
    cell: f64,
    roofs: HashMap<(i64, i64), f32>,
}

impl RoofCheck {
    pub fn new(points: &[[f32; 3]], classes: &[u8], building_class: u8, cell: f64) -> Self {
        let mut roofs: HashMap<(i64, i64), f32> = HashMap::new();
        for (p, &c) in points.iter().zip(classes) {
            if c == building_class {
                let k = ((p[0] as f64 / cell).floor() as i64, (p[1] as f64 / cell).floor() as i64);
                let e = roofs.entry(k).or_insert(p[2]);
                *e = e.max(p[2]);
            }
        }
        Self { cell, roofs }
    }

    /// Samples of `path` (every `spacing` m) that lie below a roof.
    pub fn samples_under_roofs(&self, path: &[Point], spacing: f64) -> Vec<Point> {
        let mut bad = Vec::new();
        for w in path.windows(2) {
            let d = w[1] - w[0];
            let n = (d.norm() / spacing).ceil().max(1.0) as usize;
            for k in 0..=n {
                let p = w[0] + d * (k as f64 / n as f64);
                let key = ((p.x / self.cell).floor() as i64, (p.y / self.cell).floor() as i64);
                if self.roofs.get(&key).is_some_and(|&r| p.z < r as f64) {
                    bad.push(p);
                }
            }
        }
        bad
    }
}
