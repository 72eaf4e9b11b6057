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
            Shape::Box { center, half, .. } => {
                let local = box_frame(self.turn())(&(p - center));
                let out = Point::new(
                    (local.x.abs() - half.x).max(0.0),
                    (local.y.abs() - half.y).max(0.0),
                    (local.z.abs() - half.z).max(0.0),
                );
                out.norm()
            }
        }
    }

    /// Where the ray from `o` along the unit `d` first meets the solid
    /// within `max` metres: its distance (0 from inside), or none. Exact
    /// (slabs and quadratics): the physics collider of the same shape
    /// answers the same within millimetres (rapier casts on a cylinder by
    /// GJK; tested in the app).
    pub fn ray_hit(&self, o: &Point, d: &Point, max: f64) -> Option<f64> {
        self.ray_hit_turned(o, d, max, self.turn())
    }

    /// A box's yaw as its sine and cosine (0 and 1 for the other shapes):
    /// what [`Shape::ray_hit_turned`] takes, worked out once for many rays.
    pub fn turn(&self) -> (f64, f64) {
        match *self {
            Shape::Box { yaw, .. } => yaw.sin_cos(),
            _ => (0.0, 1.0),
        }
    }

    /// [`Shape::ray_hit`] with the shape's [`Shape::turn`] given.
    pub fn ray_hit_turned(&self, o: &Point, d: &Point, max: f64, (s, c): (f64, f64)) -> Option<f64> {
        let m = o - self.center();
        let (t0, t1) = match *self {
            Shape::Sphere { radius, .. } => {
                let b = m.dot(d);
                let disc = b * b - (m.norm_squared() - radius * radius);
                if disc < 0.0 {
                    return None;
                }
                let s = disc.sqrt();
                (-b - s, -b + s)
            }
            Shape::Cylinder { radius, half_height, .. } => {
                let (mut t0, mut t1) = slab(m.z, d.z, half_height)?;
                let a = d.x * d.x + d.y * d.y;
                let c = m.x * m.x + m.y * m.y - radius * radius;
                if a < 1e-24 {
                    // Along the axis: inside the circle or never.
                    if c > 0.0 {
                        return None;
                    }
                } else {
                    let b = m.x * d.x + m.y * d.y;
                    let disc = b * b - a * c;
                    if disc < 0.0 {
                        return None;
                    }
                    let s = disc.sqrt();
                    t0 = t0.max((-b - s) / a);
                    t1 = t1.min((-b + s) / a);
                }
                (t0, t1)
            }
            Shape::Box { half, .. } => {
                let local = box_frame((s, c));
                let (lo, ld) = (local(&m), local(d));
                let (mut t0, mut t1) = (f64::NEG_INFINITY, f64::INFINITY);
                for i in 0..3 {
                    let (a, b) = slab(lo[i], ld[i], half[i])?;
                    t0 = t0.max(a);
                    t1 = t1.min(b);
                }
                (t0, t1)
            }
        };
        if !(t0 <= t1 && t1 >= 0.0) {
            return None;
        }
        let t = t0.max(0.0);
        (t <= max).then_some(t)
    }

    /// An axis-aligned box around the solid.
    pub fn aabb(&self) -> Aabb {
        let (c, e) = match *self {
            Shape::Sphere { center, radius } => (center, Point::repeat(radius)),
            Shape::Cylinder { center, radius, half_height } => (center, Point::new(radius, radius, half_height)),
            Shape::Box { center, half, .. } => {
                let (s, c) = self.turn();
                let ex = (c * half.x).abs() + (s * half.y).abs();
                let ey = (s * half.x).abs() + (c * half.y).abs();
                (center, Point::new(ex, ey, half.z))
            }
        };
        Aabb::new(c - e, c + e)
    }
}

/// Vectors (from a box's centre) into the frame of a box turned about z
/// by the yaw whose sine and cosine are given: rotated by −yaw.
fn box_frame((s, c): (f64, f64)) -> impl Fn(&Point) -> Point {
    move |v| Point::new(c * v.x + s * v.y, -s * v.x + c * v.y, v.z)
}

/// The part of a line `o + t d` (one coordinate of it) within `[−h, h]`:
/// all of it, none, or from one t to another.
fn slab(o: f64, d: f64, h: f64) -> Option<(f64, f64)> {
    if d.abs() < 1e-12 {
        return (o.abs() <= h).then_some((f64::NEG_INFINITY, f64::INFINITY));
    }
    let (a, b) = ((-h - o) / d, (h - o) / d);
    Some(if a < b { (a, b) } else { (b, a) })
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

    /// A ray's first meeting with each solid against sampling the ray every
    /// centimetre: the hit lies on the solid and no sample before it is
    /// inside; a miss has no sample inside (from within: 0).
    #[test]
    fn rays_meet_each_solid_where_sampling_finds_it() {
        use rand::Rng;
        let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(5);
        let shapes = [
            Shape::Box { center: Point::new(1.0, -2.0, 3.0), half: Point::new(6.0, 0.6, 0.75), yaw: 2.2 },
            Shape::Cylinder { center: Point::new(-3.0, 1.0, 2.0), radius: 0.5, half_height: 10.0 },
            Shape::Sphere { center: Point::new(2.0, 4.0, 0.0), radius: 1.5 },
        ];
        let max = 25.0;
        let (mut hits, mut inside) = (0, 0);
        for k in 0..3000 {
            let o =
                Point::new(rng.random_range(-10.0..10.0), rng.random_range(-10.0..10.0), rng.random_range(-6.0..12.0));
            // Some rays straight up or down, along the cylinder's axis.
            let d = if k % 50 == 0 {
                Point::new(0.0, 0.0, if k % 100 == 0 { 1.0 } else { -1.0 })
            } else {
                Point::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0))
                    .normalize()
            };
            for s in &shapes {
                // Half the rays aimed near the solid.
                let d = if k % 2 == 1 {
                    let j = Point::new(
                        rng.random_range(-2.0..2.0),
                        rng.random_range(-2.0..2.0),
                        rng.random_range(-2.0..2.0),
                    );
                    (s.center() + j - o).normalize()
                } else {
                    d
                };
                let first =
                    (0..=(max * 100.0) as usize).map(|i| i as f64 / 100.0).find(|&t| s.distance(&(o + d * t)) == 0.0);
                match s.ray_hit(&o, &d, max) {
                    Some(t) => {
                        hits += 1;
                        inside += usize::from(t == 0.0);
                        assert!((0.0..=max).contains(&t), "{s:?} {o:?} {d:?}: {t}");
                        assert!(s.distance(&(o + d * t)) < 1e-9, "{s:?} {o:?} {d:?}: {t} is not on it");
                        assert!(first.is_none_or(|f| f >= t - 1e-9), "{s:?} {o:?} {d:?}: {t}, inside at {first:?}");
                    }
                    None => assert!(first.is_none(), "{s:?} {o:?} {d:?}: missed, inside at {first:?}"),
                }
            }
        }
        assert!(hits > 2000 && inside > 10, "{hits} hits, {inside} from inside");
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
