//! Orbit / pan / zoom camera that frames the cloud when it loads.
//!
//! Mouse: left-drag orbits, right- or middle-drag pans, wheel zooms.
//! Keys: arrows or WASD pan, Q/E orbit, PageUp/PageDown or +/- zoom,
//! F frames the cloud, R resets the view. Ignored while the pointer or the
//! keyboard focus is on the egui panel.

use bevy::input::mouse::{AccumulatedMouseMotion, AccumulatedMouseScroll};
use bevy::prelude::*;
use bevy_egui::input::{egui_wants_any_keyboard_input, egui_wants_any_pointer_input};

use crate::app::frame::to_bevy;
use crate::app::sets::SimSystems;
use crate::app::sim::cloud::LoadedCloud;

#[derive(Component, Debug, Clone, Copy)]
pub struct OrbitCamera {
    pub focus: Vec3,
    pub yaw: f32,
    pub pitch: f32,
    pub distance: f32,
}

impl Default for OrbitCamera {
    fn default() -> Self {
        Self { focus: Vec3::ZERO, yaw: 0.6, pitch: 0.9, distance: 300.0 }
    }
}

impl OrbitCamera {
    pub fn transform(&self) -> Transform {
        let dir = Vec3::new(self.yaw.sin() * self.pitch.cos(), self.pitch.sin(), self.yaw.cos() * self.pitch.cos());
        Transform::from_translation(self.focus + dir * self.distance).looking_at(self.focus, Vec3::Y)
    }

    /// Look at a box (Bevy coordinates) so it fills the view.
    pub fn frame(&mut self, min: Vec3, max: Vec3) {
        self.focus = (min + max) / 2.0;
        self.distance = ((max - min).length() * 0.9).max(5.0);
        self.yaw = 0.6;
        self.pitch = 0.9;
    }
}

/// Set while another tool holds the pointer (the panel placing or dragging
/// a marker): the camera does not orbit.
#[derive(Resource, Default, PartialEq)]
pub struct PointerCapture(pub bool);

/// The camera's systems, for others to order against.
#[derive(SystemSet, Debug, Clone, PartialEq, Eq, Hash)]
pub enum CameraSet {
    /// Mouse and keyboard orbit, pan and zoom (reads the input).
    Orbit,
}

/// Frame the cloud (F key, or when a new cloud arrives).
#[derive(Message, Debug, Clone, Default)]
pub struct FrameCloud;

pub struct CameraPlugin;

impl Plugin for CameraPlugin {
    fn build(&self, app: &mut App) {
        app.add_message::<FrameCloud>()
            .init_resource::<PointerCapture>()
            .add_systems(Startup, spawn_camera)
            .add_systems(
                Update,
                (
                    (mouse_orbit, keyboard_orbit)
                        .run_if(not(egui_wants_any_pointer_input))
                        .run_if(not(egui_wants_any_keyboard_input))
                        .in_set(SimSystems::Input)
                        .in_set(CameraSet::Orbit),
                    (frame_on_load, apply_orbit).chain().in_set(SimSystems::Present),
                ),
            );
    }
}

fn spawn_camera(mut commands: Commands) {
    let orbit = OrbitCamera::default();
    // City extents reach kilometres: a far plane at 100 km.
    let projection = Projection::Perspective(PerspectiveProjection { far: 100_000.0, ..default() });
    // No MSAA: point sprites gain nothing from it and it quadruples the
    // fragment work (painful on software renderers).
    commands.spawn((Camera3d::default(), projection, Msaa::Off, orbit, orbit.transform()));
    commands.insert_resource(ClearColor(Color::srgb(0.08, 0.09, 0.11)));
}

pub(crate) fn mouse_orbit(
    buttons: Res<ButtonInput<MouseButton>>,
    motion: Res<AccumulatedMouseMotion>,
    scroll: Res<AccumulatedMouseScroll>,
    capture: Option<Res<PointerCapture>>,
    mut cams: Query<&mut OrbitCamera>,
) {
    // A click that places or drags a marker does not move the camera.
    if capture.is_some_and(|c| c.0) {
        return;
    }
    for mut cam in &mut cams {
        let d = motion.delta;
        if buttons.pressed(MouseButton::Left) {
            cam.yaw -= d.x * 0.005;
            cam.pitch = (cam.pitch + d.y * 0.005).clamp(-1.5, 1.5);
        }
        if buttons.pressed(MouseButton::Right) || buttons.pressed(MouseButton::Middle) {
            let t = cam.transform();
            let k = cam.distance * 0.0015;
            let pan = -t.right() * d.x * k + t.up() * d.y * k;
            cam.focus += pan;
        }
        if scroll.delta.y != 0.0 {
            cam.distance = (cam.distance * (1.0 - scroll.delta.y * 0.1)).clamp(1.0, 20_000.0);
        }
    }
}

fn keyboard_orbit(
    keys: Res<ButtonInput<KeyCode>>,
    time: Res<Time>,
    mut cams: Query<&mut OrbitCamera>,
    mut frame: MessageWriter<FrameCloud>,
) {
    let dt = time.delta_secs();
    for mut cam in &mut cams {
        let t = cam.transform();
        let fwd = Vec3::new(t.forward().x, 0.0, t.forward().z).normalize_or_zero();
        let right = Vec3::new(t.right().x, 0.0, t.right().z).normalize_or_zero();
        let speed = cam.distance * 0.8 * dt;
        let mut pan = Vec3::ZERO;
        if keys.any_pressed([KeyCode::ArrowUp, KeyCode::KeyW]) {
            pan += fwd;
        }
        if keys.any_pressed([KeyCode::ArrowDown, KeyCode::KeyS]) {
            pan -= fwd;
        }
        if keys.any_pressed([KeyCode::ArrowRight, KeyCode::KeyD]) {
            pan += right;
        }
        if keys.any_pressed([KeyCode::ArrowLeft, KeyCode::KeyA]) {
            pan -= right;
        }
        cam.focus += pan * speed;
        if keys.pressed(KeyCode::KeyQ) {
            cam.yaw += dt;
        }
        if keys.pressed(KeyCode::KeyE) {
            cam.yaw -= dt;
        }
        if keys.any_pressed([KeyCode::PageUp, KeyCode::Equal, KeyCode::NumpadAdd]) {
            cam.distance = (cam.distance * (1.0 - dt)).max(1.0);
        }
        if keys.any_pressed([KeyCode::PageDown, KeyCode::Minus, KeyCode::NumpadSubtract]) {
            cam.distance = (cam.distance * (1.0 + dt)).min(20_000.0);
        }
        if keys.just_pressed(KeyCode::KeyR) {
            *cam = OrbitCamera { focus: cam.focus, ..OrbitCamera::default() };
        }
    }
    if keys.just_pressed(KeyCode::KeyF) {
        frame.write(FrameCloud);
    }
}

/// Frame the cloud when one arrives, and when asked (F).
fn frame_on_load(loaded: Res<LoadedCloud>, mut requests: MessageReader<FrameCloud>, mut cams: Query<&mut OrbitCamera>) {
    let asked = requests.read().count() > 0;
    if !(asked || loaded.is_changed()) {
        return;
    }
    let Some(cloud) = loaded.cloud.as_ref() else { return };
    let b = cloud.local_bounds();
    let (a, c) = (to_bevy(&b.min()), to_bevy(&b.max()));
    for mut cam in &mut cams {
        cam.frame(a.min(c), a.max(c));
        // The panel sits on the left: move the cloud into the free area.
        let right = cam.transform().right();
        let shift = right * (-cam.distance * 0.15);
        cam.focus += shift;
    }
}

fn apply_orbit(mut cams: Query<(&OrbitCamera, &mut Transform), Changed<OrbitCamera>>) {
    for (cam, mut t) in &mut cams {
        *t = cam.transform();
    }
}
