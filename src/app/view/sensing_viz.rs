//! What the sensor sees (visual group only): the scenario's obstacles
//! (known ones solid grey, the others translucent orange, optionally
//! hidden until a ray hits them), the LiDAR's live returns coloured by
//! age, each trajectory of the course (the replaced ones faded), and the
//! sensor's field of view.

use bevy::prelude::*;

use bto_core::vehicle::lidar::SensorKind;
use bto_core::world::Shape;

use crate::app::frame::to_bevy;
use crate::app::sets::SimSystems;
use crate::app::sim::vehicle::sensing::{Perception, RETURN_AGE};
use crate::app::sim::vehicle::{Flight, Route, SimState, VehicleBody};
use crate::app::view::viz::Layers;

/// At most this many returns are drawn each frame.
/// At most this many sensed voxels are drawn (the nearest to the vehicle).
const DRAWN_VOXELS: usize = 3000;
const DRAWN_RETURNS: usize = 6_000;

#[derive(Component)]
struct ObstacleView(usize);

pub struct SensingVizPlugin;

impl Plugin for SensingVizPlugin {
    fn build(&self, app: &mut App) {
        app.add_systems(
            Update,
            (spawn_obstacle_views, move_obstacle_views, draw_returns, draw_course, draw_fov)
                .chain()
                .in_set(SimSystems::Present),
        );
    }
}

fn mesh_of(shape: &Shape) -> (Mesh, Quat) {
    match *shape {
        Shape::Box { half, yaw, .. } => (
            Cuboid::new(2.0 * half.x as f32, 2.0 * half.z as f32, 2.0 * half.y as f32).into(),
            Quat::from_rotation_y(yaw as f32),
        ),
        Shape::Cylinder { radius, half_height, .. } => {
            (Cylinder::new(radius as f32, 2.0 * half_height as f32).into(), Quat::IDENTITY)
        }
        Shape::Sphere { radius, .. } => (Sphere::new(radius as f32).mesh().uv(24, 16), Quat::IDENTITY),
    }
}

/// One mesh per obstacle of a new run (removed with the run's entities).
fn spawn_obstacle_views(
    mut commands: Commands,
    sim: Res<SimState>,
    mut meshes: ResMut<Assets<Mesh>>,
    mut materials: ResMut<Assets<StandardMaterial>>,
    old: Query<Entity, With<ObstacleView>>,
    mut shown: Local<Option<usize>>,
) {
    if !sim.is_changed() {
        return;
    }
    let id = sim.mission.as_ref().map(|m| std::sync::Arc::as_ptr(m) as usize);
    if *shown == id {
        return;
    }
    *shown = id;
    for e in &old {
        commands.entity(e).despawn();
    }
    let Some(m) = &sim.mission else { return };
    for (i, o) in m.obstacles.iter().enumerate() {
        let (mesh, rot) = mesh_of(&o.shape);
        let color = if o.known { Color::srgba(0.6, 0.6, 0.62, 0.9) } else { Color::srgba(1.0, 0.55, 0.1, 0.35) };
        let material = StandardMaterial { base_color: color, alpha_mode: AlphaMode::Blend, unlit: true, ..default() };
        commands.spawn((
            ObstacleView(i),
            Mesh3d(meshes.add(mesh)),
            MeshMaterial3d(materials.add(material)),
            Transform::from_translation(to_bevy(&o.at(0.0).center())).with_rotation(rot),
        ));
    }
}

fn move_obstacle_views(
    sim: Res<SimState>,
    flight: Res<Flight>,
    layers: Res<Layers>,
    perception: Query<&Perception, With<VehicleBody>>,
    mut q: Query<(&ObstacleView, &mut Transform, &mut Visibility)>,
) {
    let Some(m) = &sim.mission else { return };
    let seen = perception.single().ok().map(|p| &p.seen);
    for (v, mut tf, mut vis) in &mut q {
        let Some(o) = m.obstacles.get(v.0) else { continue };
        let at = to_bevy(&o.at(flight.time()).center());
        if tf.translation != at {
            tf.translation = at;
        }
        let found = seen.and_then(|s| s.get(v.0)).copied().unwrap_or(false);
        let show = o.known || layers.unknown_obstacles || found;
        let want = if show { Visibility::Inherited } else { Visibility::Hidden };
        if *vis != want {
            *vis = want;
        }
    }
}

/// The last second of returns: fresh ones bright yellow, fading to red.
fn draw_returns(
    flight: Res<Flight>,
    layers: Res<Layers>,
    perception: Query<&Perception, With<VehicleBody>>,
    mut gizmos: Gizmos,
) {
    if !layers.returns {
        return;
    }
    let Ok(p) = perception.single() else { return };
    let now = flight.time() as f32;
    let stride = p.returns.len().div_ceil(DRAWN_RETURNS).max(1);
    for (q, t) in p.returns.iter().step_by(stride) {
        let age = ((now - t) / RETURN_AGE).clamp(0.0, 1.0);
        let c = Color::srgba(1.0, 0.95 - 0.75 * age, 0.2 * (1.0 - age), 1.0 - 0.7 * age);
        let a = to_bevy(q);
        gizmos.line(a, a + Vec3::Y * 0.08, c);
    }
    // The sensed map's voxels: the nearest to the vehicle when there are
    // more than the gizmos should redraw every frame.
    let r = p.map.resolution() as f32;
    let mut voxels: Vec<bto_core::Point> = p.map.occupied_unordered().collect();
    if voxels.len() > DRAWN_VOXELS {
        let at = flight.telemetry.last().map_or(bto_core::Point::zeros(), |s| s.position);
        let d = |c: &bto_core::Point| (c - at).norm_squared();
        voxels.select_nth_unstable_by(DRAWN_VOXELS, |a, b| d(a).total_cmp(&d(b)));
        voxels.truncate(DRAWN_VOXELS);
    }
    for c in &voxels {
        gizmos.cube(Transform::from_translation(to_bevy(c)).with_scale(Vec3::splat(r)), Color::srgb(1.0, 0.2, 0.6));
    }
}

/// Every trajectory of the course: the replaced ones faded, the one
/// followed now bright.
fn draw_course(route: Res<Route>, layers: Res<Layers>, mut gizmos: Gizmos) {
    let Some(c) = &route.course else { return };
    if !layers.replans || c.pieces().len() < 2 {
        return;
    }
    let n = c.pieces().len();
    for (k, piece) in c.pieces().iter().enumerate() {
        let color = if k + 1 == n { Color::srgb(0.1, 1.0, 0.9) } else { Color::srgba(0.7, 0.7, 1.0, 0.35) };
        gizmos.linestrip(piece.trajectory.points().iter().step_by(3).map(to_bevy), color);
    }
}

/// The field of view's rims at 3 m from the sensor.
fn draw_fov(
    sim: Res<SimState>,
    layers: Res<Layers>,
    q: Query<(&Transform, &Perception), With<VehicleBody>>,
    mut gizmos: Gizmos,
) {
    if !layers.fov || sim.mission.is_none() {
        return;
    }
    let Ok((tf, p)) = q.single() else { return };
    let s = p.lidar.params;
    let color = if s.kind == SensorKind::Mid360 { Color::srgb(0.4, 0.9, 1.0) } else { Color::srgb(0.9, 0.9, 0.3) };
    for el in s.vertical_fov_deg {
        let el = el.to_radians() as f32;
        let (r, h) = (3.0 * el.cos(), 3.0 * el.sin());
        let centre = tf.translation + tf.rotation * Vec3::new(0.0, h, 0.0);
        gizmos.circle(
            Isometry3d::new(centre, tf.rotation * Quat::from_rotation_x(std::f32::consts::FRAC_PI_2)),
            r,
            color,
        );
    }
}
