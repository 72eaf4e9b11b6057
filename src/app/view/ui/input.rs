//! Keyboard shortcuts, dropped files, and placing or dragging start and
//! goal on the cloud with the mouse.

use bevy::prelude::*;
use bevy::window::{FileDragAndDrop, PrimaryWindow};

use crate::app::sim::cloud::Clouds;
use crate::app::sim::editor::{self, EditorRequest, EditorState, PlaceMode};
use crate::app::sim::planning::{CancelPlan, PlanRequest};
use crate::app::sim::scenario::ActiveScenario;
use crate::app::sim::vehicle::{ResetSimulation, SimulateRequest};
use crate::app::view::camera::PointerCapture;
use crate::app::view::viz::{Layers, Marker};

use super::actions::*;

pub(super) fn shortcuts(
    keys: Res<ButtonInput<KeyCode>>,
    mut actions: Actions,
    mut time: ResMut<Time<Virtual>>,
    mut layers: ResMut<Layers>,
    mut ed: ResMut<EditorState>,
) {
    let ctrl = keys.any_pressed([KeyCode::ControlLeft, KeyCode::ControlRight]);
    if ctrl && keys.just_pressed(KeyCode::KeyS) {
        let path = ed.scenario_path.clone().into();
        actions.editor.write(EditorRequest::SaveScenario(path));
        return;
    }
    if ctrl {
        return;
    }
    if keys.just_pressed(KeyCode::KeyP) {
        actions.plan.write(PlanRequest);
    }
    if keys.just_pressed(KeyCode::Escape) {
        actions.cancel.write(CancelPlan);
        ed.place = PlaceMode::Off;
    }
    if keys.just_pressed(KeyCode::KeyG) {
        actions.simulate.write(SimulateRequest);
    }
    if keys.just_pressed(KeyCode::Backspace) {
        actions.reset.write(ResetSimulation);
    }
    if keys.just_pressed(KeyCode::Space) {
        toggle_pause(&mut time);
    }
    if keys.just_pressed(KeyCode::KeyH) {
        actions.editor.write(EditorRequest::RunCheck);
    }
    if keys.just_pressed(KeyCode::Digit1) {
        ed.place = if ed.place == PlaceMode::Start { PlaceMode::Off } else { PlaceMode::Start };
    }
    if keys.just_pressed(KeyCode::Digit2) {
        ed.place = if ed.place == PlaceMode::Goal { PlaceMode::Off } else { PlaceMode::Goal };
    }
    if keys.just_pressed(KeyCode::KeyT) {
        let on = !(layers.start_tree && layers.goal_tree);
        layers.start_tree = on;
        layers.goal_tree = on;
    }
    if keys.just_pressed(KeyCode::KeyB) {
        layers.solid = !layers.solid;
    }
    if keys.just_pressed(KeyCode::KeyN) {
        layers.ground = !layers.ground;
    }
}

/// A file dropped on the window: a scenario (.toml) or a cloud / map.
pub(super) fn dropped_files(mut drops: MessageReader<FileDragAndDrop>, mut tx: MessageWriter<EditorRequest>) {
    for d in drops.read() {
        if let FileDragAndDrop::DroppedFile { path_buf, .. } = d {
            let toml = path_buf.extension().is_some_and(|e| e.eq_ignore_ascii_case("toml"));
            tx.write(if toml {
                EditorRequest::OpenScenario(path_buf.clone())
            } else {
                EditorRequest::OpenCloud(path_buf.clone())
            });
        }
    }
}

/// Place start or goal where the cursor meets the cloud's surface: in a
/// place mode (buttons, keys 1 / 2), with Shift (start) or Alt (goal)
/// held, or by dragging a marker. Plain drags still orbit the camera.
#[allow(clippy::too_many_arguments)]
pub(super) fn place_and_drag(
    buttons: Res<ButtonInput<MouseButton>>,
    keys: Res<ButtonInput<KeyCode>>,
    window: Query<&Window, With<PrimaryWindow>>,
    camera: Query<(&Camera, &GlobalTransform)>,
    markers: Query<(&Marker, &GlobalTransform)>,
    clouds: Clouds,
    mut ed: ResMut<EditorState>,
    mut scenario: ResMut<ActiveScenario>,
    mut capture: ResMut<PointerCapture>,
    mut plan: MessageWriter<PlanRequest>,
    egui_pointer: Option<Res<bevy_egui::input::EguiWantsInput>>,
) {
    let over_panel = egui_pointer.as_ref().is_some_and(|w| w.wants_any_pointer_input());
    if !buttons.pressed(MouseButton::Left) {
        if ed.dragging.take().is_some() {
            // Released: plan from the new placement, like a navigation goal.
            ed.place = PlaceMode::Off;
            plan.write(PlanRequest);
        }
        capture.set_if_neq(PointerCapture(false));
        return;
    }
    let (Ok(window), Ok((cam, cam_tf))) = (window.single(), camera.single()) else { return };
    let Some(cursor) = window.cursor_position() else { return };
    if buttons.just_pressed(MouseButton::Left) && !over_panel {
        let shift = keys.any_pressed([KeyCode::ShiftLeft, KeyCode::ShiftRight]);
        let alt = keys.any_pressed([KeyCode::AltLeft, KeyCode::AltRight]);
        let under_cursor = || {
            markers.iter().find_map(|(m, tf)| {
                let on_screen = cam.world_to_viewport(cam_tf, tf.translation()).ok()?;
                (on_screen.distance(cursor) < 14.0).then_some(match m {
                    Marker::Start => PlaceMode::Start,
                    Marker::Goal => PlaceMode::Goal,
                })
            })
        };
        ed.dragging = grabbed(ed.place, shift, alt, under_cursor);
    }
    let Some(which) = ed.dragging else { return };
    capture.set_if_neq(PointerCapture(true));
    let Some(scene) = clouds.planning.scene.as_ref() else { return };
    let Ok(ray) = cam.viewport_to_world(cam_tf, cursor) else { return };
    let origin = crate::app::frame::from_bevy(ray.origin);
    let dir = crate::app::frame::from_bevy_vec(ray.direction.as_vec3());
    let Some(hit) = scene.surface.ray_hit(&origin, &dir, 100_000.0) else { return };
    let Some(p) =
        editor::placement_from_hit(&clouds.loaded, &clouds.planning, &hit, scenario.vehicle.kind, ed.place_height)
    else {
        return;
    };
    match which {
        PlaceMode::Start => scenario.start = p,
        PlaceMode::Goal => scenario.goal = p,
        PlaceMode::Obstacle(i) => {
            let (Some(cloud), Some(o)) = (clouds.planning.cloud.as_ref(), scenario.obstacles.get_mut(i)) else {
                return;
            };
            stand_on(o, cloud, &hit);
        }
        PlaceMode::Off => {}
    }
}

/// What a press grabs: with shift the start, with alt the goal, in a
/// placing mode what it places, else the marker under the cursor.
fn grabbed(
    place: PlaceMode,
    shift: bool,
    alt: bool,
    under_cursor: impl FnOnce() -> Option<PlaceMode>,
) -> Option<PlaceMode> {
    match (place, shift, alt) {
        (PlaceMode::Off, true, _) => Some(PlaceMode::Start),
        (PlaceMode::Off, _, true) => Some(PlaceMode::Goal),
        (PlaceMode::Off, _, _) => under_cursor(),
        (mode, _, _) => Some(mode),
    }
}

/// An obstacle standing on the clicked surface (file units; its size is
/// metres).
fn stand_on(
    o: &mut crate::mission::scenario::ObstacleConfig,
    cloud: &bto_core::cloud::PointCloud,
    hit: &bto_core::Point,
) {
    let half = match o.shape {
        crate::mission::scenario::ObstacleShape::Box => o.size[2] / 2.0,
        crate::mission::scenario::ObstacleShape::Cylinder => o.size[1] / 2.0,
        crate::mission::scenario::ObstacleShape::Sphere => o.size[0],
    };
    let c = cloud.to_file(&bto_core::Point::new(hit.x, hit.y, hit.z + half));
    o.center = [c.x, c.y, c.z];
}
