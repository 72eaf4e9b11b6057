//! A rover's footprint against the cells its ground grid counts as solid
//! (obstacle returns in its band, buildings): the exact distance from the
//! chassis rectangle, at its position and heading, to the nearest such
//! cell. The clearance monitor and the planning sweep measure with it, so
//! that they judge the same obstacles as the physics (whose obstacle
//! colliders are those very cells).

/// A rectangle in the ground plane: centre, heading and half extents
/// (along and across the heading), m.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Footprint {
    pub centre: [f64; 2],
    pub yaw: f64,
    pub half: [f64; 2],
}

impl Footprint {
    /// The centre-to-corner distance.
    pub fn radius(&self) -> f64 {
        self.half[0].hypot(self.half[1])
    }

    /// The corners, counter-clockwise.
    fn corners(&self) -> [[f64; 2]; 4] {
        let (s, c) = self.yaw.sin_cos();
        let [hx, hy] = self.half;
        let at = |u: f64, v: f64| [self.centre[0] + c * u - s * v, self.centre[1] + s * u + c * v];
        [at(hx, hy), at(-hx, hy), at(-hx, -hy), at(hx, -hy)]
    }

    /// Exact distance to the axis-aligned square `[x0, x0 + side] × [y0,
    /// y0 + side]` (0 when they overlap).
    pub fn distance_to_square(&self, x0: f64, y0: f64, side: f64) -> f64 {
        let square = [[x0, y0], [x0 + side, y0], [x0 + side, y0 + side], [x0, y0 + side]];
        let rect = self.corners();
        if overlap(&rect, &square) {
            return 0.0;
        }
        let mut best = f64::INFINITY;
        for (a, b) in [(&rect, &square), (&square, &rect)] {
            for p in a {
                for k in 0..4 {
                    best = best.min(point_segment2(*p, b[k], b[(k + 1) % 4]));
                }
            }
        }
        best.sqrt()
    }
}

/// Separating-axis test of two convex quadrilaterals.
fn overlap(a: &[[f64; 2]; 4], b: &[[f64; 2]; 4]) -> bool {
    for poly in [a, b] {
        for k in 0..4 {
            let (p, q) = (poly[k], poly[(k + 1) % 4]);
            let n = [q[1] - p[1], p[0] - q[0]];
            let proj = |v: &[[f64; 2]; 4]| {
                v.iter()
                    .map(|c| c[0] * n[0] + c[1] * n[1])
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), d| (lo.min(d), hi.max(d)))
            };
            let ((a0, a1), (b0, b1)) = (proj(a), proj(b));
            if a1 < b0 || b1 < a0 {
                return false;
            }
        }
    }
    true
}

/// Squared distance from `p` to the segment `a → b`.
fn point_segment2(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let len2 = dx * dx + dy * dy;
    let t = if len2 > 0.0 { (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / len2).clamp(0.0, 1.0) } else { 0.0 };
    (p[0] - a[0] - t * dx).powi(2) + (p[1] - a[1] - t * dy).powi(2)
}

/// A solid cell as the footprint queries see it: its square's corner,
/// what it is (a contact code of the grid's), and its centre's
/// distance from the point the cells were gathered around.
#[derive(Debug, Clone, Copy)]
pub(crate) struct SolidCell {
    pub x0: f64,
    pub y0: f64,
    pub kind: u8,
    pub from_anchor: f64,
}

/// The nearest of `cells` (squares of side `side`, sorted by their
/// distance from an anchor `moved` from `f`'s centre) to `f`, at most
/// `cap`, and its code.
pub(crate) fn nearest(cells: &[SolidCell], side: f64, f: &Footprint, moved: f64, cap: f64) -> (f64, Option<u8>) {
    let (r, half) = (f.radius(), side / 2.0);
    // Every point of a cell's square lies within this of its centre.
    let reach = half * std::f64::consts::SQRT_2;
    let (sn, cs) = f.yaw.sin_cos();
    let [hx, hy] = f.half;
    let (mut best, mut kind) = (cap, None);
    for c in cells {
        // No farther cell can be nearer: they are sorted.
        if c.from_anchor - moved - r - reach >= best {
            break;
        }
        // The footprint's distance to the square's centre, less the
        // square's reach, bounds its distance to the square from below.
        let (dx, dy) = (c.x0 + half - f.centre[0], c.y0 + half - f.centre[1]);
        let (u, v) = (cs * dx + sn * dy, cs * dy - sn * dx);
        let (ex, ey) = ((u.abs() - hx).max(0.0), (v.abs() - hy).max(0.0));
        let bound = best + reach;
        if ex * ex + ey * ey >= bound * bound {
            continue;
        }
        let exact = f.distance_to_square(c.x0, c.y0, side);
        if exact < best {
            best = exact;
            kind = Some(c.kind);
        }
    }
    (best.min(cap), kind)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rectangle_to_square_distances() {
        let f = Footprint { centre: [0.0, 0.0], yaw: 0.0, half: [0.4, 0.25] };
        // Straight ahead, beside, overlapping, diagonal.
        assert!((f.distance_to_square(1.0, -0.1, 0.25) - 0.6).abs() < 1e-12);
        assert!((f.distance_to_square(-0.1, 0.5, 0.25) - 0.25).abs() < 1e-12);
        assert_eq!(f.distance_to_square(0.3, 0.2, 0.25), 0.0);
        let d = f.distance_to_square(1.4, 1.25, 0.25);
        assert!((d - 1.0f64.hypot(1.0)).abs() < 1e-12, "{d}");
        // Turned by 90°, the long side faces y.
        let g = Footprint { yaw: std::f64::consts::FRAC_PI_2, ..f };
        assert!((g.distance_to_square(-0.1, 1.0, 0.25) - 0.6).abs() < 1e-9);
        // Turned by 45°: the rear-left side faces the square's corner
        // (-0.75, 1): its distance to the line of that side.
        let h = Footprint { yaw: std::f64::consts::FRAC_PI_4, ..f };
        let r = 0.5f64.sqrt();
        let front_left = [(0.4 - 0.25) * r, (0.4 + 0.25) * r];
        let expected = ((-0.75 - front_left[0]) - (1.0 - front_left[1])).abs() * r;
        let d = h.distance_to_square(-1.0, 1.0, 0.25);
        assert!((d - expected).abs() < 1e-9, "{d} vs {expected}");
    }
}
