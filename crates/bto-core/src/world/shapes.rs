//! Simple solids (boxes, vertical cylinders, spheres) as a collision world:
//! a scenario's `known` obstacles added to the planning map, and the
//! analytic distance the clearance monitor measures to every obstacle.

use super::collision::{CollisionWorld, sphere_trace};
use crate::geom::{Aabb, Point};

/// A solid in the local frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Shape {
    /// `half`: half extents along the box's own axes; `yaw`: rotation
    /// about z, radians.
    Box {
        center: Point,
        half: Point,
        yaw: f64,
    },
    /// Vertical: `half_height` up and down from `center`.
    Cylinder {
        center: Point,
        radius: f64,
        half_height: f64,
    },
    Sphere {
        center: Point,
        radius: f64,
    },
}

impl Shape {
    pub fn center(&self) -> Point {
        match *self {
            Shape::Box { center, .. } | Shape::Cylinder { center, .. } | Shape::Sphere { center, .. } => center,
        }
    }

    /// The same shape moved to `center`.
    pub fn at(&self, c: Point) -> Shape {
        let mut s = *self;
        match &mut s {
            Shape::Box { center, .. } | Shape::Cylinder { center, .. } | Shape::Sphere { center, .. } => *center = c,
        }
        s
    }

    /// Euclidean distance from `p` to the solid (0 inside).
    pub fn distance(&self, p: &Point) -> f64 {
        match *self {
            Shape::Sphere { center, radius } => ((p - center).norm() - radius).max(0.0),
            Shape::Cylinder { center, radius, half_height } => {
                let d = p - center;
                let radial = (d.xy().norm() - radius).max(0.0);
                let vertical = (d.z.abs() - half_height).max(0.0);
                radial.hypot(vertical)
            }
            Shape::Box { center, half, yaw } => {
                let d = p - center;
                let (s, c) = yaw.sin_cos();
                // Into the box's frame (rotate by −yaw).
                let local = Point::new(c * d.x + s * d.y, -s * d.x + c * d.y, d.z);
                let out = Point::new(
                    (local.x.abs() - half.x).max(0.0),
                    (local.y.abs() - half.y).max(0.0),
                    (local.z.abs() - half.z).max(0.0),
                );
                out.norm()
            }
        }
    }

    /// Whether the segment `a → b` may pass within `pad` of the solid: it
    /// meets the solid grown by `pad` (a box by `pad` along each of its
    /// axes, a cylinder by `pad` in radius and height, a sphere in
    /// radius). Never false where the segment comes within `pad`; a
    /// sensor's quick test before an exact ray cast.
    pub fn segment_may_meet(&self, a: &Point, b: &Point, pad: f64) -> bool {
        match *self {
            Shape::Sphere { center, radius } => {
                let d = b - a;
                let len2 = d.norm_squared();
                let t = if len2 > 0.0 { ((center - a).dot(&d) / len2).clamp(0.0, 1.0) } else { 0.0 };
                (a + d * t - center).norm() <= radius + pad
            }
            Shape::Cylinder { center, radius, half_height } => {
                let h = half_height + pad;
                let lo = Point::new(f64::NEG_INFINITY, f64::NEG_INFINITY, center.z - h);
                let hi = Point::new(f64::INFINITY, f64::INFINITY, center.z + h);
                let Some((t0, t1)) = super::sensed::segment_box_range(a, b, &lo, &hi) else { return false };
                // The part within the height, against the axis in plan.
                let (p, q) = ((a + (b - a) * t0).xy(), (a + (b - a) * t1).xy());
                let c = center.xy();
                let d = q - p;
                let len2 = d.norm_squared();
                let t = if len2 > 0.0 { ((c - p).dot(&d) / len2).clamp(0.0, 1.0) } else { 0.0 };
                (p + d * t - c).norm() <= radius + pad
            }
            Shape::Box { center, half, yaw } => {
                let (s, c) = yaw.sin_cos();
                let local = |p: &Point| {
                    let d = p - center;
                    Point::new(c * d.x + s * d.y, -s * d.x + c * d.y, d.z)
                };
                let g = half + Point::repeat(pad);
                super::sensed::segment_meets_box(&local(a), &local(b), &-g, &g)
            }
        }
    }

    /// The solid grown by `pad` as [`Shape::segment_may_meet`] grows it.
    pub fn grown(&self, pad: f64) -> Shape {
        let mut s = *self;
        match &mut s {
            Shape::Box { half, .. } => *half += Point::repeat(pad),
            Shape::Cylinder { radius, half_height, .. } => {
                *radius += pad;
                *half_height += pad;
            }
            Shape::Sphere { radius, .. } => *radius += pad,
        }
        s
    }

    /// An axis-aligned box around the solid.
    pub fn aabb(&self) -> Aabb {
        let (c, e) = match *self {
            Shape::Sphere { center, radius } => (center, Point::repeat(radius)),
            Shape::Cylinder { center, radius, half_height } => (center, Point::new(radius, radius, half_height)),
            Shape::Box { center, half, yaw } => {
                let (s, c) = yaw.sin_cos();
                let ex = (c * half.x).abs() + (s * half.y).abs();
                let ey = (s * half.x).abs() + (c * half.y).abs();
                (center, Point::new(ex, ey, half.z))
            }
        };
        Aabb::new(c - e, c + e)
    }
}

/// How an obstacle moves (local frame; times in seconds of the run).
#[derive(Debug, Clone, PartialEq)]
pub enum Motion {
    Still,
    /// A constant velocity from `start` on.
    Velocity {
        velocity: Point,
        start: f64,
    },
    /// Through `points` (the first is where it stands) at `speed` from
    /// `start` on; `looped`: back to the first point and round again, else
    /// it stops at the last.
    Path {
        points: Vec<Point>,
        speed: f64,
        looped: bool,
        start: f64,
    },
}

impl Motion {
    /// The offset from the obstacle's place at time 0, at time `t`.
    pub fn offset(&self, t: f64) -> Point {
        match self {
            Motion::Still => Point::zeros(),
            Motion::Velocity { velocity, start } => velocity * (t - start).max(0.0),
            Motion::Path { points, speed, looped, start } => {
                let Some(first) = points.first() else { return Point::zeros() };
                // The legs, and with `looped` the one back to the first point
                // (no copy of the points: this runs every physics step).
                let back = looped.then(|| [*points.last().expect("non-empty"), *first]);
                let legs = || points.windows(2).map(|w| (w[0], w[1])).chain(back.map(|[a, b]| (a, b)));
                let total: f64 = legs().map(|(a, b)| (b - a).norm()).sum();
                if total <= 0.0 || *speed <= 0.0 {
                    return Point::zeros();
                }
                let mut d = speed * (t - start).max(0.0);
                d = if *looped { d % total } else { d.min(total) };
                let mut end = *first;
                for (a, b) in legs() {
                    let len = (b - a).norm();
                    if d <= len {
                        let u = if len > 0.0 { d / len } else { 0.0 };
                        return a + (b - a) * u - first;
                    }
                    d -= len;
                    end = b;
                }
                end - first
            }
        }
    }

    /// It moves at all.
    pub fn moves(&self) -> bool {
        !matches!(self, Motion::Still)
    }
}

/// A scenario's obstacle: a solid, how it moves, whether the planning map
/// holds it, and its name.
#[derive(Debug, Clone, PartialEq)]
pub struct MovingShape {
    pub name: String,
    pub shape: Shape,
    pub motion: Motion,
    /// In the planning map as well (else only the physics and the sensor
    /// know it).
    pub known: bool,
}

impl MovingShape {
    /// The solid where it is at time `t`.
    pub fn at(&self, t: f64) -> Shape {
        self.shape.at(self.shape.center() + self.motion.offset(t))
    }
}

/// Solids kept at a safe distance: a position is free when every solid is
/// farther than `safe`.
#[derive(Debug, Clone)]
pub struct ShapeWorld {
    shapes: Vec<Shape>,
    safe: f64,
    bounds: Aabb,
}

impl ShapeWorld {
    /// `bounds`: the planning volume (the world this one is added to).
    pub fn new(shapes: Vec<Shape>, safe: f64, bounds: Aabb) -> Self {
        Self { shapes, safe, bounds }
    }

    pub fn shapes(&self) -> &[Shape] {
        &self.shapes
    }

    /// Distance from `p` to the nearest solid (infinite without any).
    pub fn distance(&self, p: &Point) -> f64 {
        self.shapes.iter().map(|s| s.distance(p)).fold(f64::INFINITY, f64::min)
    }
}

impl CollisionWorld for ShapeWorld {
    fn bounds(&self) -> Aabb {
        self.bounds
    }
    fn dim(&self) -> usize {
        3
    }
    fn is_free(&self, p: &Point) -> bool {
        crate::geom::is_finite(p) && self.bounds.contains(p) && self.distance(p) > self.safe
    }
    /// Sphere tracing on the exact distance: advances by (distance − safe)
    /// and reports a hit once within the tolerance of the safe distance
    /// (conservative by at most 0.1 % of it).
    fn first_hit(&self, a: &Point, b: &Point) -> Option<f64> {
        if !(self.bounds.contains(a) && self.bounds.contains(b)) {
            return Some(0.0);
        }
        sphere_trace(a, b, self.safe, |p| self.distance(p))
    }
}

/// Two worlds in one: free where both are (a prior map and what was added
/// to it: known obstacles, a sensed layer). Bounds and dimension are the
/// first's.
pub struct Union<A, B>(pub A, pub B);

impl<A: CollisionWorld, B: CollisionWorld> CollisionWorld for Union<A, B> {
    fn bounds(&self) -> Aabb {
        self.0.bounds()
    }
    fn dim(&self) -> usize {
        self.0.dim()
    }
    fn is_free(&self, p: &Point) -> bool {
        self.0.is_free(p) && self.1.is_free(p)
    }
    fn first_hit(&self, a: &Point, b: &Point) -> Option<f64> {
        match (self.0.first_hit(a, b), self.1.first_hit(a, b)) {
            (Some(x), Some(y)) => Some(x.min(y)),
            (x, y) => x.or(y),
        }
    }
    fn why_invalid(&self, p: &Point) -> Option<super::Invalid> {
        self.0.why_invalid(p).or_else(|| self.1.why_invalid(p))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn world(shapes: Vec<Shape>) -> ShapeWorld {
        ShapeWorld::new(shapes, 1.0, Aabb::new(Point::repeat(-50.0), Point::repeat(50.0)))
    }

    #[test]
    fn distances_of_each_solid() {
        let b = Shape::Box { center: Point::zeros(), half: Point::new(2.0, 1.0, 3.0), yaw: 0.0 };
        assert!((b.distance(&Point::new(5.0, 0.0, 0.0)) - 3.0).abs() < 1e-12);
        assert_eq!(b.distance(&Point::new(1.0, 0.5, 0.0)), 0.0);
        // Rotated by 90°: the long side now lies along y.
        let r =
            Shape::Box { center: Point::zeros(), half: Point::new(2.0, 1.0, 3.0), yaw: std::f64::consts::FRAC_PI_2 };
        assert!((r.distance(&Point::new(0.0, 5.0, 0.0)) - 3.0).abs() < 1e-9);
        assert!((r.distance(&Point::new(5.0, 0.0, 0.0)) - 4.0).abs() < 1e-9);
        let c = Shape::Cylinder { center: Point::zeros(), radius: 1.0, half_height: 2.0 };
        assert!((c.distance(&Point::new(4.0, 0.0, 6.0)) - 5.0).abs() < 1e-12);
        let s = Shape::Sphere { center: Point::new(1.0, 1.0, 1.0), radius: 1.0 };
        assert!((s.distance(&Point::new(1.0, 1.0, 4.0)) - 2.0).abs() < 1e-12);
        assert!(r.aabb().contains(&Point::new(0.9, 1.9, 2.9)));
    }

    /// The quick segment test against sampling the segment finely: true
    /// wherever a sample comes within the pad, and false where the
    /// segment stays beyond the pad grown by the box corners' √3.
    #[test]
    fn segment_tests_keep_every_near_segment_and_drop_far_ones() {
        use rand::Rng;
        let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(2);
        let shapes = [
            Shape::Box { center: Point::new(1.0, -2.0, 3.0), half: Point::new(6.0, 0.6, 0.75), yaw: 2.2 },
            Shape::Cylinder { center: Point::new(-3.0, 1.0, 2.0), radius: 0.5, half_height: 10.0 },
            Shape::Sphere { center: Point::new(2.0, 4.0, 0.0), radius: 1.5 },
        ];
        let pad = 0.1;
        let (mut near, mut far) = (0, 0);
        for _ in 0..20_000 {
            let a =
                Point::new(rng.random_range(-12.0..12.0), rng.random_range(-12.0..12.0), rng.random_range(-8.0..14.0));
            let b =
                a + Point::new(rng.random_range(-9.0..9.0), rng.random_range(-9.0..9.0), rng.random_range(-6.0..6.0));
            for s in &shapes {
                let closest =
                    (0..=2000).map(|k| s.distance(&(a + (b - a) * (k as f64 / 2000.0)))).fold(f64::MAX, f64::min);
                let may = s.segment_may_meet(&a, &b, pad);
                let g = s.grown(pad).aabb();
                assert!(!may || !super::super::sensed::clearly_apart(&a, &b, &g.min(), &g.max()), "{s:?} grown");
                if closest <= pad {
                    near += 1;
                    assert!(may, "{s:?}: {a:?} → {b:?} comes within {closest}");
                } else if closest > pad * 3f64.sqrt() + 0.02 {
                    far += 1;
                    assert!(!may, "{s:?}: {a:?} → {b:?} stays {closest} away");
                }
            }
        }
        assert!(near > 500 && far > 10_000, "{near} near, {far} far");
    }

    #[test]
    fn motions_follow_their_paths() {
        let v = Motion::Velocity { velocity: Point::new(1.0, 0.0, 0.0), start: 2.0 };
        assert_eq!(v.offset(1.0), Point::zeros());
        assert_eq!(v.offset(5.0), Point::new(3.0, 0.0, 0.0));
        let pts = vec![Point::zeros(), Point::new(4.0, 0.0, 0.0), Point::new(4.0, 3.0, 0.0)];
        let once = Motion::Path { points: pts.clone(), speed: 1.0, looped: false, start: 0.0 };
        assert_eq!(once.offset(5.0), Point::new(4.0, 1.0, 0.0));
        assert_eq!(once.offset(100.0), Point::new(4.0, 3.0, 0.0));
        let round = Motion::Path { points: pts, speed: 1.0, looped: true, start: 0.0 };
        // 4 + 3 + 5 = 12 m round: at 13 s it is 1 m along again.
        assert!((round.offset(13.0) - Point::new(1.0, 0.0, 0.0)).norm() < 1e-12);
    }

    #[test]
    fn a_segment_through_a_wall_is_blocked_at_its_face() {
        let wall = Shape::Box { center: Point::zeros(), half: Point::new(0.2, 10.0, 10.0), yaw: 0.0 };
        let w = world(vec![wall]);
        let (a, b) = (Point::new(-10.0, 0.0, 0.0), Point::new(10.0, 0.0, 0.0));
        let t = w.first_hit(&a, &b).expect("blocked");
        // The face at x = −0.2, minus the safe distance: x = −1.2.
        let x = a.x + (b.x - a.x) * t;
        assert!((x + 1.2).abs() < 0.01, "hit at {x}");
        assert!(w.first_hit(&Point::new(-10.0, 12.0, 0.0), &Point::new(10.0, 12.0, 0.0)).is_none());
        assert!(!w.is_free(&Point::new(-1.1, 0.0, 0.0)));
        assert!(w.is_free(&Point::new(-1.3, 0.0, 0.0)));
        let u = Union(world(vec![]), w);
        assert!(u.first_hit(&a, &b).is_some());
    }
}
