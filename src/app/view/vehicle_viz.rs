//! What the vehicle looks like (visual group only): a quadrotor with arms
//! and rotors that spin with their speed, a rover whose wheels roll and
//! steer, both at true scale; the trail actually flown or driven; a camera
//! that follows the vehicle (C); rapier's debug render (V).

use bevy::prelude::*;
use bevy_rapier3d::render::{DebugRenderContext, RapierDebugRenderPlugin};

use bto_core::vehicle::VehicleKind;

use crate::app::frame::to_bevy;
use crate::app::sets::SimSystems;
use crate::app::sim::vehicle::brain::{QuadBrain, RoverBrain};
use crate::app::sim::vehicle::{Flight, Mission, SimState, VehicleBody};
use crate::app::view::camera::OrbitCamera;

/// Follow the vehicle with the camera (optionally from a fixed yaw,
/// pitch and distance).
#[derive(Resource, Default)]
pub struct FollowVehicle(pub bool, pub Option<[f32; 3]>);

#[derive(Component)]
struct Rotor {
    index: usize,
    spin: f32,
}

#[derive(Component)]
struct Wheel {
    front: bool,
    radius: f32,
}

#[derive(Component)]
struct Trail;

pub struct VehicleVizPlugin {
    /// Start with the camera following the vehicle.
    pub follow: bool,
    /// ... from this yaw, pitch and distance.
    pub view: Option<[f32; 3]>,
}

impl Plugin for VehicleVizPlugin {
    fn build(&self, app: &mut App) {
        app.add_plugins(RapierDebugRenderPlugin::default().disabled())
            .insert_resource(FollowVehicle(self.follow, self.view))
            .add_systems(Startup, spawn_trail)
            .add_systems(
                Update,
                toggles.run_if(not(bevy_egui::input::egui_wants_any_keyboard_input)).in_set(SimSystems::Input),
            )
            .add_systems(
                Update,
                (dress_vehicle, spin_rotors, roll_wheels, draw_trail, follow).chain().in_set(SimSystems::Present),
            );
    }
}

fn toggles(keys: Res<ButtonInput<KeyCode>>, mut debug: ResMut<DebugRenderContext>, mut follow: ResMut<FollowVehicle>) {
    if keys.just_pressed(KeyCode::KeyV) {
        debug.enabled = !debug.enabled;
    }
    if keys.just_pressed(KeyCode::KeyC) {
        follow.0 = !follow.0;
    }
}

fn spawn_trail(mut commands: Commands, mut gizmos: ResMut<Assets<GizmoAsset>>) {
    commands.spawn((
        Trail,
        Gizmo {
            handle: gizmos.add(GizmoAsset::new()),
            // Thinner than the path stages and not pulled in front of them
            // (their depth bias wins where they overlap): the plan stays
            // visible under the flown trail.
            line_config: GizmoLineConfig { width: 1.5, ..default() },
            depth_bias: 0.0,
        },
        Transform::default(),
    ));
}

/// Give a new vehicle body its meshes (children, so they move with it).
fn dress_vehicle(
    mut commands: Commands,
    sim: Res<SimState>,
    added: Query<Entity, Added<VehicleBody>>,
    mut meshes: ResMut<Assets<Mesh>>,
    mut materials: ResMut<Assets<StandardMaterial>>,
) {
    let Some(m) = &sim.mission else { return };
    for e in &added {
        let look = Look {
            dark: materials.add(StandardMaterial { base_color: Color::srgb(0.15, 0.15, 0.17), ..default() }),
            orange: materials.add(StandardMaterial { base_color: Color::srgb(1.0, 0.55, 0.1), ..default() }),
            rotor: materials.add(StandardMaterial {
                base_color: Color::srgba(0.8, 0.85, 0.9, 0.6),
                alpha_mode: AlphaMode::Blend,
                ..default()
            }),
        };
        match m.kind {
            VehicleKind::Quadrotor => dress_quadrotor(&mut commands, e, &m.vehicle.quadrotor, &mut meshes, &look),
            VehicleKind::Rover => dress_rover(&mut commands, e, &m.vehicle.rover, &mut meshes, &look),
            VehicleKind::None => {}
        }
    }
}

/// The vehicle models' materials.
struct Look {
    dark: Handle<StandardMaterial>,
    orange: Handle<StandardMaterial>,
    rotor: Handle<StandardMaterial>,
}

/// Body, arms, rotor discs and spinning blades, at true scale.
fn dress_quadrotor(
    commands: &mut Commands,
    e: Entity,
    q: &bto_core::vehicle::QuadParams,
    meshes: &mut Assets<Mesh>,
    look: &Look,
) {
    let arm = q.arm_length as f32;
    let body = meshes.add(Cuboid::new(0.18, 0.08, 0.12));
    let arm_mesh = meshes.add(Cuboid::new(2.0 * arm, 0.02, 0.02));
    let prop = meshes.add(Cylinder::new(q.prop_radius as f32, 0.01));
    let blade = meshes.add(Cuboid::new(2.0 * q.prop_radius as f32, 0.012, 0.03));
    commands.entity(e).with_children(|c| {
        c.spawn((Mesh3d(body), MeshMaterial3d(look.orange.clone()), Transform::default()));
        for a in [45f32, 135.0] {
            c.spawn((
                Mesh3d(arm_mesh.clone()),
                MeshMaterial3d(look.dark.clone()),
                Transform::from_rotation(Quat::from_rotation_y(a.to_radians())),
            ));
        }
        // Rotors at 45°, 135°, 225°, 315° from the nose (FLU), in Bevy's
        // body axes (x forward, y up, z right).
        let mixer = bto_core::vehicle::Mixer::new(q);
        for (i, r) in mixer.positions.iter().enumerate() {
            let at = Vec3::new(r.x as f32, 0.05, -(r.y as f32));
            c.spawn((Mesh3d(prop.clone()), MeshMaterial3d(look.rotor.clone()), Transform::from_translation(at)));
            c.spawn((
                Rotor { index: i, spin: mixer.spin[i] as f32 },
                Mesh3d(blade.clone()),
                MeshMaterial3d(look.dark.clone()),
                Transform::from_translation(at + Vec3::Y * 0.01),
            ));
        }
    });
}

/// Chassis and four wheels (the front pair steers), at true scale.
fn dress_rover(
    commands: &mut Commands,
    e: Entity,
    p: &bto_core::vehicle::RoverParams,
    meshes: &mut Assets<Mesh>,
    look: &Look,
) {
    let chassis = meshes.add(Cuboid::new(p.length as f32, p.chassis_height as f32, p.width as f32));
    let r = p.wheel_radius as f32;
    let wheel = meshes.add(Cylinder::new(r, 0.08));
    let (hx, hz) = ((p.wheelbase / 2.0) as f32, (p.width / 2.0) as f32 + 0.05);
    let y = -(p.chassis_height / 2.0 + p.suspension_rest * 0.7) as f32;
    commands.entity(e).with_children(|c| {
        c.spawn((Mesh3d(chassis), MeshMaterial3d(look.orange.clone()), Transform::default()));
        for (x, z, front) in [(hx, -hz, true), (hx, hz, true), (-hx, -hz, false), (-hx, hz, false)] {
            c.spawn((
                Wheel { front, radius: r },
                Mesh3d(wheel.clone()),
                MeshMaterial3d(look.dark.clone()),
                Transform::from_xyz(x, y, z).with_rotation(Quat::from_rotation_x(std::f32::consts::FRAC_PI_2)),
            ));
        }
    });
}

fn spin_rotors(time: Res<Time>, brains: Query<&QuadBrain>, mut rotors: Query<(&Rotor, &mut Transform)>) {
    let Ok(brain) = brains.single() else { return };
    for (r, mut t) in &mut rotors {
        // Real rotor speeds alias at frame rate: show a tenth of them.
        let w = brain.motors.speed[r.index] as f32 * 0.1 * r.spin;
        t.rotate_local_y(w * time.delta_secs());
    }
}

fn roll_wheels(
    time: Res<Time>,
    bodies: Query<(&bevy_rapier3d::prelude::Velocity, &Transform, &RoverBrain), Without<Wheel>>,
    mut wheels: Query<(&Wheel, &mut Transform)>,
    mut angle: Local<f32>,
) {
    let Ok((v, body, brain)) = bodies.single() else { return };
    let forward = body.rotation * Vec3::X;
    let speed = v.linear.dot(forward);
    let mut radius = None;
    for (w, mut t) in &mut wheels {
        // Steering (front wheels), then the axle, then the roll.
        let steer = if w.front { brain.steer as f32 } else { 0.0 };
        t.rotation = Quat::from_rotation_y(steer) * Quat::from_rotation_x(std::f32::consts::FRAC_PI_2);
        t.rotate_local_y(-*angle);
        radius = Some(w.radius);
    }
    if let Some(r) = radius {
        *angle += speed / r * time.delta_secs();
    }
}

fn draw_trail(
    sim: Res<SimState>,
    flight: Res<Flight>,
    trail: Query<&Gizmo, With<Trail>>,
    mut assets: ResMut<Assets<GizmoAsset>>,
    mut drawn: Local<(std::sync::Weak<Mission>, usize)>,
) {
    // The run (its mission) and how much of it is on screen.
    let run = sim.mission.as_ref().map_or_else(std::sync::Weak::new, std::sync::Arc::downgrade);
    if drawn.0.ptr_eq(&run) && drawn.1 == flight.telemetry.len() {
        return;
    }
    *drawn = (run, flight.telemetry.len());
    let Ok(g) = trail.single() else { return };
    let Some(mut a) = assets.get_mut(&g.handle) else { return };
    let mut asset = GizmoAsset::new();
    // Every 8th step (30 Hz) is plenty for a line.
    let pts: Vec<Vec3> = flight.telemetry.iter().step_by(8).map(|s| to_bevy(&s.position)).collect();
    if pts.len() >= 2 {
        asset.linestrip(pts, Color::srgb(1.0, 0.55, 0.1));
    }
    *a = asset;
}

fn follow(follow: Res<FollowVehicle>, body: Query<&Transform, With<VehicleBody>>, mut cams: Query<&mut OrbitCamera>) {
    if !follow.0 {
        return;
    }
    let Ok(t) = body.single() else { return };
    for mut c in &mut cams {
        c.focus = t.translation;
        match follow.1 {
            Some([yaw, pitch, distance]) => {
                (c.yaw, c.pitch, c.distance) = (yaw, pitch, distance);
            }
            None => c.distance = c.distance.min(25.0),
        }
    }
}
