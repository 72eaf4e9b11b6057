//! The egui panel: one small function per section (files, cloud, mission,
//! planner, vehicle, plan, check, plots, layers) over the plain state
//! functions of [`crate::app::sim::editor`]. It reads state, edits the scenario and
//! sends messages; the other plugins do the work (file I/O included).
//! Also here: keyboard shortcuts, dropped files, and placing or dragging
//! start and goal on the cloud with the mouse.

mod actions;
mod flight;
mod input;
mod panel;
mod readouts;
mod setup;
mod widgets;

use bevy::prelude::*;
use bevy_egui::input::egui_wants_any_keyboard_input;
use bevy_egui::{EguiPlugin, EguiPrimaryContextPass};

use crate::app::sim::editor::EditorState;
use crate::app::view::camera::CameraSet;

use input::{dropped_files, place_and_drag, shortcuts};
use panel::panel;

pub struct UiPlugin;

impl Plugin for UiPlugin {
    fn build(&self, app: &mut App) {
        if !app.is_plugin_added::<EguiPlugin>() {
            app.add_plugins(EguiPlugin::default());
        }
        // The desktop app remembers recent files between sessions.
        app.insert_resource(EditorState::for_user()).add_systems(EguiPrimaryContextPass, panel).add_systems(
            Update,
            (
                shortcuts.run_if(not(egui_wants_any_keyboard_input)),
                dropped_files,
                place_and_drag.before(CameraSet::Orbit),
            )
                .in_set(crate::app::sets::SimSystems::Input),
        );
    }
}
