//! The part of a cloud to read: a rectangle of file coordinates, or a
//! corridor (a capsule around a segment) inside its bounding rectangle.
//! Plain geometry: the COPC reader decodes the octree nodes that meet a
//! region, and a cloud read by one keeps it, so that the world built from
//! it is free only inside.

/// A region that cannot be: not finite, empty, or a corridor without width.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct RegionError(pub String);

/// The part of a cloud to read, in file coordinates (x, y; all heights):
/// a rectangle, or a corridor (a capsule: every point within `radius` of
/// the segment from `a` to `b`) inside its bounding rectangle.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Region {
    /// The bounding rectangle (the whole region when there is no corridor).
    pub min: [f64; 2],
    pub max: [f64; 2],
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub corridor: Option<Corridor>,
}

/// Every point within `radius` of the segment `a`–`b` (a 2D capsule).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Corridor {
    pub a: [f64; 2],
    pub b: [f64; 2],
    pub radius: f64,
}

impl Corridor {
    /// Distance from `p` to the segment.
    pub fn distance(&self, p: [f64; 2]) -> f64 {
        let (d, t) = seg_closest(self.a, self.b, p);
        let q = [self.a[0] + d[0] * t, self.a[1] + d[1] * t];
        ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt()
    }

    pub fn contains(&self, p: [f64; 2]) -> bool {
        self.distance(p) <= self.radius
    }

    /// Distance from the segment to the rectangle `lo`..`hi` (0 when they
    /// meet). Two disjoint convex polygons are closest at a vertex of one
    /// and an edge of the other: the segment's ends against the rectangle,
    /// the rectangle's corners against the segment.
    pub fn distance_to_rect(&self, lo: [f64; 2], hi: [f64; 2]) -> f64 {
        if clip_segment(self.a, self.b, lo, hi) {
            return 0.0;
        }
        let to_rect = |p: [f64; 2]| {
            let dx = (lo[0] - p[0]).max(0.0).max(p[0] - hi[0]);
            let dy = (lo[1] - p[1]).max(0.0).max(p[1] - hi[1]);
            (dx * dx + dy * dy).sqrt()
        };
        let corners = [lo, [hi[0], lo[1]], hi, [lo[0], hi[1]]];
        corners
            .iter()
            .map(|&c| self.distance(c))
            .chain([to_rect(self.a), to_rect(self.b)])
            .fold(f64::INFINITY, f64::min)
    }
}

/// The direction `b − a` and the parameter in [0, 1] of the point of the
/// segment closest to `p`.
fn seg_closest(a: [f64; 2], b: [f64; 2], p: [f64; 2]) -> ([f64; 2], f64) {
    let d = [b[0] - a[0], b[1] - a[1]];
    let len2 = d[0] * d[0] + d[1] * d[1];
    let t = if len2 > 0.0 { (((p[0] - a[0]) * d[0] + (p[1] - a[1]) * d[1]) / len2).clamp(0.0, 1.0) } else { 0.0 };
    (d, t)
}

/// Does the segment `a`–`b` meet the rectangle (Liang–Barsky clipping)?
fn clip_segment(a: [f64; 2], b: [f64; 2], lo: [f64; 2], hi: [f64; 2]) -> bool {
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for k in 0..2 {
        let d = b[k] - a[k];
        for (p, q) in [(-d, a[k] - lo[k]), (d, hi[k] - a[k])] {
            if p == 0.0 {
                if q < 0.0 {
                    return false;
                }
            } else {
                let r = q / p;
                if p < 0.0 {
                    t0 = t0.max(r);
                } else {
                    t1 = t1.min(r);
                }
            }
        }
    }
    t0 <= t1
}

impl Region {
    /// A checked rectangle: finite, `min < max`.
    pub fn new(min: [f64; 2], max: [f64; 2]) -> Result<Self, RegionError> {
        let ok = min.iter().chain(&max).all(|v| v.is_finite()) && min[0] < max[0] && min[1] < max[1];
        if !ok {
            return Err(RegionError(format!("region {min:?}..{max:?}: expected finite x0 < x1 and y0 < y1")));
        }
        Ok(Self { min, max, corridor: None })
    }

    /// The rectangle around `a` and `b` (file coordinates), grown by
    /// `margin` (file units) on every side.
    pub fn around(a: [f64; 2], b: [f64; 2], margin: f64) -> Self {
        Self {
            min: [a[0].min(b[0]) - margin, a[1].min(b[1]) - margin],
            max: [a[0].max(b[0]) + margin, a[1].max(b[1]) + margin],
            corridor: None,
        }
    }

    /// The corridor of every point within `radius` (file units) of the
    /// segment `a`–`b`: an oriented region, so that a diagonal mission
    /// reads a band along its line rather than the whole rectangle.
    pub fn corridor(a: [f64; 2], b: [f64; 2], radius: f64) -> Result<Self, RegionError> {
        if !(a.iter().chain(&b).all(|v| v.is_finite()) && radius.is_finite() && radius > 0.0) {
            return Err(RegionError(format!(
                "corridor {a:?}-{b:?} radius {radius}: expected finite ends and a positive radius"
            )));
        }
        let mut r = Self::around(a, b, radius);
        r.corridor = Some(Corridor { a, b, radius });
        Ok(r)
    }

    pub fn contains(&self, x: f64, y: f64) -> bool {
        self.min[0] <= x
            && x <= self.max[0]
            && self.min[1] <= y
            && y <= self.max[1]
            && self.corridor.is_none_or(|c| c.contains([x, y]))
    }

    /// The same region with every coordinate multiplied by `s` (the same
    /// grid in another unit).
    pub fn scaled(&self, s: f64) -> Self {
        Self {
            min: self.min.map(|v| v * s),
            max: self.max.map(|v| v * s),
            corridor: self.corridor.map(|c| Corridor {
                a: c.a.map(|v| v * s),
                b: c.b.map(|v| v * s),
                radius: c.radius * s,
            }),
        }
    }

    /// Its area, file units squared.
    pub fn area(&self) -> f64 {
        match self.corridor {
            Some(c) => {
                let l = ((c.b[0] - c.a[0]).powi(2) + (c.b[1] - c.a[1]).powi(2)).sqrt();
                2.0 * c.radius * l + std::f64::consts::PI * c.radius * c.radius
            }
            None => (self.max[0] - self.min[0]) * (self.max[1] - self.min[1]),
        }
    }

    /// Does the region meet the box `lo`..`hi` (x, y)?
    pub fn meets_rect(&self, lo: [f64; 2], hi: [f64; 2]) -> bool {
        let rect = lo[0] <= self.max[0] && hi[0] >= self.min[0] && lo[1] <= self.max[1] && hi[1] >= self.min[1];
        rect && self.corridor.is_none_or(|c| c.distance_to_rect(lo, hi) <= c.radius)
    }
}

impl std::fmt::Display for Region {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.corridor {
            Some(c) => {
                write!(f, "corridor {:.1},{:.1} to {:.1},{:.1} radius {:.1}", c.a[0], c.a[1], c.b[0], c.b[1], c.radius)
            }
            None => write!(f, "{:.1},{:.1},{:.1},{:.1}", self.min[0], self.min[1], self.max[0], self.max[1]),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    impl Region {
        fn meets_rect_of(&self, (lo, hi): ([f64; 2], [f64; 2])) -> bool {
            self.meets_rect(lo, hi)
        }
    }

    #[test]
    fn a_corridor_meets_the_boxes_within_its_radius() {
        let c = Region::corridor([0.0, 0.0], [100.0, 100.0], 10.0).unwrap();
        let cor = c.corridor.unwrap();
        assert!(c.contains(50.0, 50.0) && c.contains(57.0, 43.0) && !c.contains(60.0, 40.0));
        assert!(!c.contains(100.0, 0.0), "the bounding rectangle's corner is outside");
        assert!(c.contains(-7.0, -7.0) && !c.contains(-8.0, -8.0), "round ends");
        let b = |x0: f64, y0: f64, x1: f64, y1: f64| ([x0, y0], [x1, y1]);
        // Crossed by the segment; beside it within and beyond the radius.
        assert!(c.meets_rect_of(b(40.0, 40.0, 45.0, 60.0)));
        assert!(c.meets_rect_of(b(55.0, 30.0, 70.0, 44.0)), "corner (55, 44) is 7.8 from the line");
        assert!(!c.meets_rect_of(b(60.0, 20.0, 80.0, 40.0)), "corner (60, 40) is 14.1 from the line");
        assert!(!c.meets_rect_of(b(90.0, 0.0, 100.0, 10.0)), "in the rectangle, far from the band");
        // Near an end: the distance is to the end point, not the line.
        assert!(c.meets_rect_of(b(105.0, 105.0, 120.0, 120.0)) && !c.meets_rect_of(b(108.0, 108.0, 120.0, 120.0)));
        assert!((cor.distance_to_rect([108.0, 108.0], [120.0, 120.0]) - 8.0 * 2f64.sqrt()).abs() < 1e-9);
        // Brute force on a grid of boxes: meets iff some sampled point of the box is inside.
        for i in 0..24 {
            for j in 0..24 {
                let (x0, y0) = (-20.0 + 6.0 * i as f64, -20.0 + 6.0 * j as f64);
                let near = (0..=40)
                    .flat_map(|u| (0..=40).map(move |v| (u, v)))
                    .any(|(u, v)| cor.contains([x0 + 5.0 * u as f64 / 40.0, y0 + 5.0 * v as f64 / 40.0]));
                let d = cor.distance_to_rect([x0, y0], [x0 + 5.0, y0 + 5.0]);
                // Sampling is 0.125 apart: it may miss a box that grazes.
                assert!(near == (d <= 10.0) || (d - 10.0).abs() < 0.2, "box at {x0},{y0}: d {d}");
            }
        }
        assert!(Region::corridor([0.0, 0.0], [1.0, 1.0], 0.0).is_err());
        assert!(Region::corridor([0.0, f64::NAN], [1.0, 1.0], 1.0).is_err());
        assert!((c.area() - (20.0 * 100.0 * 2f64.sqrt() + std::f64::consts::PI * 100.0)).abs() < 1e-6);
        let s = c.scaled(2.0);
        assert!(s.contains(100.0, 100.0) && !s.contains(120.0, 80.0));
    }
}
