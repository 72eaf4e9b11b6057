//! The scenario's `[[obstacles]]` in rapier: fixed colliders, or kinematic
//! bodies moved along their motion before every physics step. Known or
//! not, they are physical; the planner sees only the known ones (and the
//! rest through the sensor).

use bevy::prelude::*;
use bevy_rapier3d::prelude::*;

use bto_core::world::Shape;

use super::state::{Flight, Mission, Obstacle, PHYSICS_HZ, SimEntity, SimState, SimStatus};
use crate::app::frame::to_bevy;

/// A moving obstacle's body (which of the mission's obstacles it is).
#[derive(Component)]
pub struct MovingObstacle(pub usize);

fn collider(shape: &Shape) -> (Collider, Quat) {
    match *shape {
        Shape::Box { half, yaw, .. } => {
            (Collider::cuboid(half.x as f32, half.z as f32, half.y as f32), Quat::from_rotation_y(yaw as f32))
        }
        Shape::Cylinder { radius, half_height, .. } => {
            (Collider::cylinder(half_height as f32, radius as f32), Quat::IDENTITY)
        }
        Shape::Sphere { radius, .. } => (Collider::ball(radius as f32), Quat::IDENTITY),
    }
}

/// Spawns every obstacle where it stands at time 0.
pub fn spawn_scenario_obstacles(commands: &mut Commands, m: &Mission) {
    for (i, o) in m.obstacles.iter().enumerate() {
        let (c, rot) = collider(&o.shape);
        let at = Transform::from_translation(to_bevy(&o.at(0.0).center())).with_rotation(rot);
        let mut e = commands.spawn((SimEntity, Obstacle::Scenario(i), c, at, Friction::coefficient(0.8)));
        if o.motion.moves() {
            e.insert((RigidBody::KinematicPositionBased, MovingObstacle(i)));
        }
    }
}

/// Before each physics step: every moving obstacle to where it is at the
/// end of the step (rapier moves kinematic bodies there during the step).
/// Its global transform too: the fixed step propagates no transforms
/// (obstacles have no parents), and rapier reads kinematic targets from it.
pub fn move_obstacles(
    sim: Res<SimState>,
    flight: Res<Flight>,
    mut q: Query<(&MovingObstacle, &mut Transform, &mut GlobalTransform)>,
) {
    if sim.status != SimStatus::Running {
        return;
    }
    let Some(m) = &sim.mission else { return };
    let t = flight.time() + 1.0 / PHYSICS_HZ;
    for (o, mut tf, mut global) in &mut q {
        if let Some(ob) = m.obstacles.get(o.0) {
            tf.translation = to_bevy(&ob.at(t).center());
            *global = GlobalTransform::from(*tf);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use bto_core::Point;
    use rand::Rng;

    /// One world: a ray meets an obstacle's rapier collider where the
    /// LiDAR's exact cast on its shape says, and misses both where it
    /// passes clear; rays that graze the surface (within 2 cm) may differ
    /// and are few. (Rapier casts on a cylinder by GJK, whose hit lies
    /// within millimetres of the surface but, for a ray nearly along it,
    /// a centimetre or more along the ray from the exact one.)
    #[test]
    fn rays_meet_the_collider_where_they_meet_the_shape() {
        let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(11);
        let shapes = [
            Shape::Box { center: Point::new(4.0, -2.0, 12.0), half: Point::new(12.0, 0.6, 0.75), yaw: 2.2 },
            Shape::Cylinder { center: Point::new(-3.0, 1.0, 10.0), radius: 0.5, half_height: 10.0 },
            Shape::Sphere { center: Point::new(2.0, 4.0, 3.0), radius: 1.5 },
        ];
        let max = 60.0;
        let (mut hits, mut misses, mut grazing) = (0, 0, 0);
        for s in &shapes {
            let (c, rot) = collider(s);
            let at = to_bevy(&s.center());
            for k in 0..2000 {
                let o = Point::new(
                    rng.random_range(-25.0..25.0),
                    rng.random_range(-25.0..25.0),
                    rng.random_range(0.0..25.0),
                );
                let aim = s.center()
                    + Point::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0));
                let d = if k % 3 == 0 {
                    Point::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0))
                } else {
                    aim - o
                }
                .normalize();
                let ours = s.ray_hit(&o, &d, max);
                let theirs = c.cast_ray(at, rot, to_bevy(&o), to_bevy(&d), max as f32, true);
                // How close the ray comes to the surface (sampled every
                // centimetre; the distance is 1-Lipschitz).
                let closest = (0..=6000).map(|i| s.distance(&(o + d * (i as f64 / 100.0)))).fold(f64::MAX, f64::min);
                match (ours, theirs) {
                    (Some(a), Some(b)) => {
                        hits += 1;
                        // Rapier's point lies on the solid, and where the ray
                        // crosses the surface steeply the distances agree.
                        let on = s.distance(&(o + d * b as f64));
                        assert!(on < 3e-3, "{s:?} {o:?} {d:?}: rapier's hit at {b} is {on} m off (ours {a})");
                        let tolerance = match s {
                            Shape::Box { .. } => 1e-4,
                            Shape::Sphere { .. } => 2e-3,
                            Shape::Cylinder { .. } => 1e-2,
                        };
                        let steep = crosses_steeply(s, &o, &d, a);
                        assert!(!steep || (a - b as f64).abs() < tolerance, "{s:?} {o:?} {d:?}: {a}, rapier's {b}");
                    }
                    (None, None) => misses += 1,
                    (a, b) => {
                        grazing += 1;
                        let through = a.map_or(0.0, |_| 1.0) + b.map_or(0.0, |_| 1.0);
                        assert!(
                            through == 1.0 && closest < 0.02,
                            "{s:?} {o:?} {d:?}: {a:?}, rapier {b:?} ({closest} m)"
                        );
                    }
                }
            }
        }
        assert!(hits > 1500 && misses > 500 && grazing < 30, "{hits} hits, {misses} misses, {grazing} grazing");
    }

    /// Whether the ray crosses the surface at `t` steeply: 5 cm before and
    /// after, it is at least 5 mm outside and inside (0 inside).
    fn crosses_steeply(s: &Shape, o: &Point, d: &Point, t: f64) -> bool {
        t > 0.05 && s.distance(&(o + d * (t - 0.05))) > 5e-3 && s.distance(&(o + d * (t + 0.05))) == 0.0
    }
}
