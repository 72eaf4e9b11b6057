//! Small pieces the panel's sections share: labels, colours, an
//! auto-or-set value, the verdict line, units.

use bevy::prelude::*;
use bevy_egui::egui;
use egui_plot::{Bar, BarChart, Plot, VLine};

use bto_core::vehicle::VehicleKind;

use crate::app::sim::cloud::Clouds;
use crate::mission::scenario::{PlannerChoice, Scenario};

pub(super) fn planner_label(p: PlannerChoice) -> &'static str {
    match p {
        PlannerChoice::Bto => "BTO-RRT",
        PlannerChoice::Rrt => "RRT",
        PlannerChoice::Birrt => "bidirectional RRT",
        PlannerChoice::RrtConnect => "RRT-Connect",
        PlannerChoice::RrtStar => "RRT*",
    }
}

pub(super) fn vehicle_label(k: VehicleKind) -> &'static str {
    match k {
        VehicleKind::Quadrotor => "quadrotor (RotorS iris)",
        VehicleKind::Rover => "ground rover",
        VehicleKind::None => "none (plan only)",
    }
}

pub(super) const RED: egui::Color32 = egui::Color32::LIGHT_RED;

/// An optional value with an "auto" checkbox: unchecked, the value is the
/// user's; checked, `auto` (shown) is used.
pub(super) fn auto_value(ui: &mut egui::Ui, label: &str, v: &mut Option<f64>, auto: Option<f64>, hint: &str) {
    ui.horizontal(|ui| {
        let mut is_auto = v.is_none();
        if ui.checkbox(&mut is_auto, format!("{label} auto")).on_hover_text(hint).changed() {
            *v = if is_auto { None } else { Some(auto.unwrap_or(1.0)) };
        }
        match v {
            Some(x) => {
                ui.add(egui::DragValue::new(x).speed(0.05).range(0.001..=1000.0).suffix(" m"));
            }
            None => {
                ui.label(auto.map_or("(after the analysis)".into(), |a| format!("{a:.2} m")));
            }
        }
    });
}

/// Vehicle choice and the simulation: simulate, reset, pause, speed.
/// The run's verdict against the scenario's `[expect]`, once it ended.
pub(super) fn verdict_line(ui: &mut egui::Ui, verdict: &crate::app::sim::verdict::Verdict) {
    if let Some(v) = &verdict.0 {
        let (word, colour) = if v.passed { ("PASS", egui::Color32::LIGHT_GREEN) } else { ("FAIL", RED) };
        ui.colored_label(colour, format!("verdict: {word} ({}) — {}", v.outcome.as_str(), v.reason));
    }
}

/// The suffix of a position typed in file coordinates: " ft", " m", " px".
pub(super) fn position_unit(clouds: &Clouds) -> String {
    match (&clouds.loaded.grid, &clouds.loaded.cloud) {
        (Some(_), _) => " px".into(),
        (None, Some(c)) => format!(" {}", c.units.horizontal.symbol()),
        (None, None) => String::new(),
    }
}

/// The scenario's `units`: what the file states, or the user's choice.
pub(super) fn units_choice(ui: &mut egui::Ui, sc: &mut Scenario) {
    const CHOICES: [(Option<&str>, &str); 4] = [
        (None, "as the file states"),
        (Some("metre"), "metre"),
        (Some("foot"), "foot"),
        (Some("us-foot"), "US survey foot"),
    ];
    let current = CHOICES
        .iter()
        .find(|(v, _)| v.map(str::to_string) == sc.units)
        .map_or_else(|| sc.units.clone().unwrap_or_default(), |(_, l)| l.to_string());
    ui.horizontal(|ui| {
        ui.label("units");
        egui::ComboBox::from_id_salt("units")
            .selected_text(current)
            .show_ui(ui, |ui| {
                for (v, label) in CHOICES {
                    ui.selectable_value(&mut sc.units, v.map(str::to_string), label);
                }
            })
            .response
            .on_hover_text(
                "the cloud's linear unit where the file does not say (or says wrongly); the simulation runs in metres",
            );
    });
}

/// The density analysis behind the auto values, with its histogram.
pub(super) fn density_plot(ui: &mut egui::Ui, d: &bto_core::cloud::DensityReport) {
    egui::CollapsingHeader::new("density analysis").show(ui, |ui| {
        ui.label(format!("{} samples, k = {}: mean {:.3} m, std {:.3} m", d.sample_size, d.k, d.mean, d.std));
        let bars: Vec<Bar> =
            d.histogram.iter().map(|b| Bar::new((b.lo + b.hi) / 2.0, b.count as f64).width(b.hi - b.lo)).collect();
        Plot::new("density")
            .height(110.0)
            .allow_drag(false)
            .allow_zoom(false)
            .allow_scroll(false)
            .x_axis_label("k-NN distance (m)")
            .show(ui, |pu| {
                pu.bar_chart(BarChart::new("samples", bars));
                pu.vline(VLine::new("mean + 3 std", d.mean + 3.0 * d.std));
            });
    });
}
