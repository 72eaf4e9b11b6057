//! What the run shows: plots, layers, the rover's drivable ground.

use bevy::prelude::*;
use bevy_egui::egui;
use egui_plot::{Bar, BarChart, Legend, Line, Plot};

use bto_core::StageName;

use crate::app::sim::editor::{self};
use crate::app::sim::planning::PlanState;
use crate::app::sim::vehicle::Flight;
use crate::app::view::viz::Layers;

use super::widgets::*;

pub(super) fn plots_section(ui: &mut egui::Ui, plan: &PlanState, flight: &Flight) {
    let Some(o) = &plan.outcome else { return };
    egui::CollapsingHeader::new("plot: length per stage").show(ui, |ui| {
        let bars: Vec<Bar> = o
            .result
            .stages
            .iter()
            .enumerate()
            .map(|(k, s)| Bar::new(k as f64, s.length).name(s.name.as_str()).width(0.6))
            .collect();
        Plot::new("lengths")
            .height(110.0)
            .allow_drag(false)
            .allow_zoom(false)
            .allow_scroll(false)
            .y_axis_label("m")
            .show(ui, |pu| {
                pu.bar_chart(BarChart::new("length", bars));
            });
    });
    egui::CollapsingHeader::new("plot: heading, up-sampled vs smoothed").show(ui, |ui| {
        Plot::new("heading")
            .height(130.0)
            .legend(Legend::default())
            .x_axis_label("arc length (m)")
            .y_axis_label("heading (°)")
            .show(ui, |pu| {
                for name in [StageName::Upsampled, StageName::Smoothed] {
                    if let Some(s) = o.result.stage(name) {
                        pu.line(Line::new(name.as_str(), editor::heading_profile(&s.points)));
                    }
                }
            });
    });
    if flight.telemetry.is_empty() {
        return;
    }
    egui::CollapsingHeader::new("plot: speed, tracking error, clearance").default_open(true).show(ui, |ui| {
        let every = (flight.telemetry.len() / 1500).max(1);
        let series = |f: &dyn Fn(&crate::app::sim::vehicle::TelemetrySample) -> f64| -> Vec<[f64; 2]> {
            flight.telemetry.iter().step_by(every).map(|s| [s.t, f(s)]).collect()
        };
        Plot::new("sim").height(140.0).legend(Legend::default()).x_axis_label("t (s)").show(ui, |pu| {
            pu.line(Line::new("speed (m/s)", series(&|s| s.velocity.norm())));
            pu.line(Line::new("tracking error (m)", series(&|s| s.tracking_error)));
            pu.line(Line::new("clearance (m)", series(&|s| s.clearance.min(20.0))));
        });
    });
}

pub(super) fn layers_section(ui: &mut egui::Ui, layers: &mut Layers) {
    ui.checkbox(&mut layers.cloud, "cloud");
    ui.horizontal(|ui| {
        ui.checkbox(&mut layers.start_tree, "start tree");
        ui.checkbox(&mut layers.goal_tree, "goal tree").on_hover_text("T toggles both trees");
    });
    let mut st = layers.stages;
    ui.horizontal(|ui| {
        for (k, s) in StageName::ALL.iter().enumerate() {
            ui.checkbox(&mut st[k], s.as_str());
        }
    });
    layers.stages = st;
    ui.horizontal(|ui| {
        ui.checkbox(&mut layers.markers, "start / goal");
        ui.checkbox(&mut layers.solid, "solid buildings").on_hover_text("B");
        ui.checkbox(&mut layers.ground, "drivable ground")
            .on_hover_text("N: a rover's ground grid, blocked cells by reason, components");
    });
    ui.horizontal(|ui| {
        ui.checkbox(&mut layers.returns, "LiDAR returns");
        ui.checkbox(&mut layers.replans, "replanned paths");
        ui.checkbox(&mut layers.fov, "field of view");
    });
    ui.checkbox(&mut layers.unknown_obstacles, "show unknown obstacles before they are sensed");
    ui.small("mouse: left orbit · right pan · wheel zoom · Shift/Alt + click: place start/goal");
    ui.small(
        "keys: WASD Q/E +/- R F · P plan · Esc cancel · G simulate · Space pause · H check · 1/2 place · B/N layers · Ctrl+S save",
    );
}

/// The rover's ground grid: drivable shares, blocked cells by reason (in
/// the overlay's colours), components.
pub(super) fn ground_section(ui: &mut egui::Ui, planning: &crate::app::sim::cloud::PlanningScene) {
    use crate::plots::ground_colours;
    let g = match &planning.ground {
        None => {
            ui.label("built with the scene…");
            return;
        }
        Some(Err(e)) => {
            ui.colored_label(RED, format!("no ground grid: {e}"));
            return;
        }
        Some(Ok(g)) => g,
    };
    let s = &g.stats;
    ui.label(format!(
        "{:.2} m cells: {:.0} % drivable, {:.0} % of the street area; {} component{}",
        g.cell,
        100.0 * g.drivable_fraction(),
        100.0 * g.street_drivable_fraction(),
        s.components,
        if s.components == 1 { "" } else { "s" }
    ));
    if g.ground_filtered {
        ui.small("no ground class in the cloud: the ground comes from the surface filter");
    }
    egui::Grid::new("ground_reasons").num_columns(2).show(ui, |ui| {
        for (b, n) in s.by_reason() {
            let [r, gr, bl] = ground_colours::blocked(b);
            ui.colored_label(egui::Color32::from_rgb(r, gr, bl), "■");
            ui.label(format!("{} {n} cells", ground_colours::name(b)));
            ui.end_row();
        }
    });
    ui.small(format!("{} cells interpolated (hidden ground, narrow holes) · N toggles the overlay", s.filled));
}
