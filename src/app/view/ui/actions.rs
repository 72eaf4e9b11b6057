//! Every action that has a key, as messages (the panel's buttons send the same).

use bevy::ecs::system::SystemParam;
use bevy::prelude::*;

use crate::app::sim::editor::EditorRequest;
use crate::app::sim::planning::{CancelPlan, PlanRequest};
use crate::app::sim::vehicle::{ResetSimulation, SimulateRequest};
use crate::app::view::camera::FrameCloud;

/// Every action that has a key. The panel's tooltips name them.
#[derive(SystemParam)]
pub(super) struct Actions<'w> {
    pub(super) plan: MessageWriter<'w, PlanRequest>,
    pub(super) cancel: MessageWriter<'w, CancelPlan>,
    pub(super) simulate: MessageWriter<'w, SimulateRequest>,
    pub(super) reset: MessageWriter<'w, ResetSimulation>,
    pub(super) frame: MessageWriter<'w, FrameCloud>,
    pub(super) editor: MessageWriter<'w, EditorRequest>,
}

pub(super) fn toggle_pause(time: &mut Time<Virtual>) {
    if time.is_paused() {
        time.unpause();
    } else {
        time.pause();
    }
}
