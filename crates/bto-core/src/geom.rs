//! Small geometry helpers shared by every stage.

use serde::{Deserialize, Serialize};

/// A position in the planning frame. 2D worlds use `z = 0`.
pub type Point = nalgebra::Vector3<f64>;

/// An axis-aligned box. For 2D worlds `min.z == max.z == 0`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Aabb {
    pub min: [f64; 3],
    pub max: [f64; 3],
}

impl Aabb {
    pub fn new(min: Point, max: Point) -> Self {
        Self { min: [min.x, min.y, min.z], max: [max.x, max.y, max.z] }
    }
    pub fn min(&self) -> Point {
        Point::from(self.min)
    }
    pub fn max(&self) -> Point {
        Point::from(self.max)
    }
    pub fn size(&self) -> Point {
        self.max() - self.min()
    }
    /// Inclusive containment test.
    pub fn contains(&self, p: &Point) -> bool {
        (0..3).all(|i| p[i] >= self.min[i] && p[i] <= self.max[i])
    }
    /// Uniform sample inside the box.
    pub fn sample<R: rand::Rng + ?Sized>(&self, rng: &mut R) -> Point {
        let mut p = Point::zeros();
        for i in 0..3 {
            let u: f64 = rng.random();
            p[i] = self.min[i] + u * (self.max[i] - self.min[i]);
        }
        p
    }
}

/// Total Euclidean length of a polyline.
pub fn path_length(path: &[Point]) -> f64 {
    path.windows(2).map(|w| (w[1] - w[0]).norm()).sum()
}

/// Cumulative arc length: `out[0] = 0`, `out[i] = length of path[..=i]`.
pub fn cumulative_length(path: &[Point]) -> Vec<f64> {
    let mut out = Vec::with_capacity(path.len());
    let mut acc = 0.0;
    out.push(0.0);
    for w in path.windows(2) {
        acc += (w[1] - w[0]).norm();
        out.push(acc);
    }
    out
}

/// Move from `from` towards `to` by at most `step`.
pub fn steer(from: &Point, to: &Point, step: f64) -> Point {
    let d = to - from;
    let n = d.norm();
    if n <= step || n == 0.0 { *to } else { from + d * (step / n) }
}

/// Drop consecutive points closer than `eps` to their predecessor
/// (always keeps the first and the last point).
pub fn dedup_path(path: &mut Vec<Point>, eps: f64) {
    if path.len() < 2 {
        return;
    }
    let last = *path.last().expect("len >= 2");
    path.dedup_by(|b, a| (*b - *a).norm() < eps);
    if (path.last().expect("non-empty") - last).norm() > 0.0 {
        // The last kept point was within eps of the true end: snap it.
        if let Some(l) = path.last_mut() {
            *l = last;
        }
    }
    if path.len() >= 2 && (path[path.len() - 1] - path[path.len() - 2]).norm() < eps {
        let n = path.len();
        path.remove(n - 2);
    }
}

/// `x.floor() as i64` without the libm call (the x86-64 baseline has no
/// rounding instruction): same result for every input, NaN → 0, saturating.
#[inline]
pub fn floor_i64(x: f64) -> i64 {
    let t = x as i64;
    if (t as f64) > x { t.saturating_sub(1) } else { t }
}

/// `x.floor() as i32`, the same way (same result for every input, NaN → 0,
/// saturating).
#[inline]
pub fn floor_i32(x: f64) -> i32 {
    let t = x as i32;
    if (t as f64) > x { t.saturating_sub(1) } else { t }
}

/// True when every coordinate is finite.
pub fn is_finite(p: &Point) -> bool {
    p.iter().all(|v| v.is_finite())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dedup_keeps_endpoints_exact() {
        let mut p = vec![
            Point::new(0.0, 0.0, 0.0),
            Point::new(0.0, 0.0, 0.0),
            Point::new(1.0, 0.0, 0.0),
            Point::new(2.0, 0.0, 0.0),
            Point::new(2.0, 1e-12, 0.0),
        ];
        dedup_path(&mut p, 1e-9);
        assert_eq!(p.len(), 3);
        assert_eq!(p[0], Point::new(0.0, 0.0, 0.0));
        assert_eq!(*p.last().unwrap(), Point::new(2.0, 1e-12, 0.0));
    }

    #[test]
    fn floor_matches_std() {
        for x in [0.0, -0.0, 0.5, -0.5, 1.0, -1.0, 2.999, -2.999, 1e300, -1e300, f64::NAN, f64::INFINITY, -7.0] {
            assert_eq!(floor_i64(x), x.floor() as i64, "{x}");
        }
    }

    #[test]
    fn steer_limits_step() {
        let a = Point::new(0.0, 0.0, 0.0);
        let b = Point::new(10.0, 0.0, 0.0);
        assert_eq!(steer(&a, &b, 3.0), Point::new(3.0, 0.0, 0.0));
        assert_eq!(steer(&a, &b, 30.0), b);
    }
}
