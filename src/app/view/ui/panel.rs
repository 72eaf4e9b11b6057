//! The panel: one window of collapsible sections over the state, editing
//! a draft of the scenario that replaces it only when valid.

use bevy::ecs::system::SystemParam;
use bevy::prelude::*;
use bevy_egui::{EguiContexts, egui};

use bto_core::vehicle::VehicleKind;

use crate::app::sim::cloud::{AutoMission, Clouds};
use crate::app::sim::editor::{self, EditorState};
use crate::app::sim::planning::{LiveTrees, PlanState, PlanStatus};
use crate::app::sim::scenario::ActiveScenario;
use crate::app::sim::vehicle::{Flight, Route, Run, SimState};
use crate::app::view::viz::Layers;
use crate::mission::scenario::Scenario;

use super::actions::*;
use super::flight::*;
use super::readouts::*;
use super::setup::*;
use super::widgets::*;

#[derive(SystemParam)]
pub(super) struct PanelState<'w> {
    scenario: ResMut<'w, ActiveScenario>,
    ed: ResMut<'w, EditorState>,
    clouds: Clouds<'w>,
    auto: Res<'w, AutoMission>,
    progress: Res<'w, crate::app::sim::cloud::LoadProgress>,
    plan: Res<'w, PlanState>,
    stale: Res<'w, editor::StalePlan>,
    trees: Res<'w, LiveTrees>,
    verdict: Res<'w, crate::app::sim::verdict::Verdict>,
    sim: Res<'w, SimState>,
    flight: Res<'w, Flight>,
    route: Res<'w, Route>,
    layers: ResMut<'w, Layers>,
    time: ResMut<'w, Time<Virtual>>,
}

/// The panel's copy of the scenario it edits: taken again whenever the
/// scenario changes, and kept while an edit is invalid (shown with its
/// error) instead of being cloned every frame.
#[derive(Default)]
pub(super) struct Draft(Option<Scenario>);

pub(super) fn panel(
    mut contexts: EguiContexts,
    mut st: PanelState,
    mut actions: Actions,
    mut draft: Local<Draft>,
) -> Result {
    let ctx = contexts.ctx_mut()?;
    if st.scenario.is_changed() || draft.0.is_none() {
        draft.0 = Some(st.scenario.0.clone());
    }
    let sc = draft.0.as_mut().expect("taken above");
    let height = ctx.viewport_rect().height() - 16.0;
    egui::Window::new("BTO-RRT").default_pos([8.0, 8.0]).default_width(340.0).default_height(height).show(ctx, |ui| {
        egui::ScrollArea::vertical().show(ui, |ui| sections(ui, &mut st, sc, &mut actions));
    });
    Ok(())
}

/// One collapsible section.
fn section(ui: &mut egui::Ui, title: &str, open: bool, body: &mut dyn FnMut(&mut egui::Ui)) {
    egui::CollapsingHeader::new(egui::RichText::new(title).heading()).default_open(open).show(ui, |ui| body(ui));
}

/// Every section in order, over the draft `sc`; a valid draft that differs
/// replaces the scenario, an invalid one shows its error.
fn sections(ui: &mut egui::Ui, st: &mut PanelState, sc: &mut Scenario, actions: &mut Actions) {
    let PanelState {
        scenario,
        ed,
        clouds,
        auto,
        progress,
        plan,
        stale,
        trees,
        sim,
        flight,
        route,
        verdict,
        layers,
        time,
    } = st;
    let run = Run { sim, flight, route };
    let dirty = ed.is_dirty(scenario);
    let plan_stale = stale.0;
    section(ui, if dirty { "Files •" } else { "Files" }, true, &mut |ui| {
        files_section(ui, ed, dirty, &mut actions.editor)
    });
    section(ui, "Cloud", true, &mut |ui| cloud_section(ui, clouds, progress, layers, auto));
    let failure = match &plan.status {
        PlanStatus::Failed(f) => Some((f.kind, f.message.as_str())),
        _ => None,
    };
    section(ui, "Start and goal", true, &mut |ui| mission_section(ui, sc, clouds, ed, failure));
    section(ui, "Plan", true, &mut |ui| {
        plan_section(ui, plan, trees, sc, plan_stale, actions);
        check_section(ui, ed, &mut actions.editor);
        if !sc.is_map2d() {
            export_section(ui, sc, ed, &mut actions.editor);
        }
    });
    section(ui, "Vehicle and simulation", true, &mut |ui| {
        vehicle_section(ui, sc, run, plan_stale, time, actions);
        verdict_line(ui, verdict);
    });
    if sc.vehicle.kind == VehicleKind::Rover {
        section(ui, "Drivable ground", false, &mut |ui| ground_section(ui, &clouds.planning));
    }
    if !sc.is_map2d() {
        let open = sc.sensor.is_some() || !sc.obstacles.is_empty();
        section(ui, "Sensor, obstacles and replanning", open, &mut |ui| sensing_section(ui, sc, ed, run.route));
    }
    section(ui, "Planner", false, &mut |ui| search_section(ui, sc, clouds));
    section(ui, "Scene", false, &mut |ui| scene_section(ui, sc, clouds));
    if *sc != ***scenario {
        match sc.validate() {
            Ok(()) => ***scenario = sc.clone(),
            Err(e) => {
                ui.colored_label(RED, e.to_string());
            }
        }
    }
    section(ui, "Plots", true, &mut |ui| plots_section(ui, plan, run.flight));
    section(ui, "Layers", false, &mut |ui| layers_section(ui, layers));
}
