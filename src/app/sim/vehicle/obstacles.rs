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
