//! `gui --replay report.json [--run K]`: a recorded run seen again. The
//! run is flown anew — the same scenario, seed, stream, wind, noise and
//! drawn vehicle, so the same flight bit for bit — and a timeline window
//! scrubs its telemetry: a cursor marker on the path, the wind at the
//! vehicle as an arrow, the collisions as red markers, pause and speed.

use bevy::prelude::*;
use bevy_egui::{EguiContexts, EguiPrimaryContextPass, egui};

use crate::app::frame::to_bevy;
use crate::app::sets::SimSystems;
use crate::app::sim::vehicle::{Flight, SimState};

/// The run being replayed: what the report said of it.
#[derive(Resource, Debug, Clone)]
pub struct Replay {
    /// "scenario, run K".
    pub label: String,
    /// The recorded verdict line.
    pub recorded: String,
    /// The recorded outcome passed.
    pub recorded_passed: bool,
    /// Seconds of the flight the cursor shows; `None`: follow the live end.
    pub cursor: Option<f64>,
}

pub struct ReplayPlugin;

impl Plugin for ReplayPlugin {
    fn build(&self, app: &mut App) {
        app.add_systems(EguiPrimaryContextPass, timeline.run_if(resource_exists::<Replay>))
            .add_systems(Update, draw_cursor.run_if(resource_exists::<Replay>).in_set(SimSystems::Present));
    }
}

/// The telemetry sample at `t` (the last one at or before it).
fn sample_at(flight: &Flight, t: f64) -> Option<&crate::app::sim::vehicle::TelemetrySample> {
    let k = flight.telemetry.partition_point(|s| s.t <= t);
    flight.telemetry.get(k.saturating_sub(1))
}

fn timeline(
    mut contexts: EguiContexts,
    mut replay: ResMut<Replay>,
    sim: Res<SimState>,
    flight: Res<Flight>,
    verdict: Res<crate::app::sim::verdict::Verdict>,
    mut time: ResMut<Time<Virtual>>,
) -> Result {
    let ctx = contexts.ctx_mut()?;
    let end = flight.telemetry.last().map_or(0.0, |s| s.t);
    egui::Window::new("Replay").anchor(egui::Align2::RIGHT_TOP, [-8.0, 8.0]).default_width(380.0).show(ctx, |ui| {
        ui.label(egui::RichText::new(&replay.label).strong());
        let colour = if replay.recorded_passed { egui::Color32::LIGHT_GREEN } else { egui::Color32::from_rgb(255, 120, 110) };
        ui.colored_label(colour, format!("recorded: {}", replay.recorded));
        ui.label(sim.status.label());
        if let Some(v) = &verdict.0 {
            if v.reason == replay.recorded {
                ui.colored_label(egui::Color32::LIGHT_GREEN, "the replay reproduces the record");
            } else {
                ui.colored_label(egui::Color32::YELLOW, format!("the replay differs from the record: {}", v.reason));
            }
        }
        let mut t = replay.cursor.unwrap_or(end);
        ui.horizontal(|ui| {
            let slider = egui::Slider::new(&mut t, 0.0..=end.max(1e-3)).suffix(" s").text("t");
            if ui.add(slider).changed() {
                replay.cursor = Some(t);
            }
            if ui.button("live").on_hover_text("follow the flight's end").clicked() {
                replay.cursor = None;
            }
        });
        ui.horizontal(|ui| {
            let label = if time.is_paused() { "Play" } else { "Pause" };
            if ui.button(label).clicked() {
                if time.is_paused() {
                    time.unpause();
                } else {
                    time.pause();
                }
            }
            for k in [1.0, 4.0, 16.0] {
                if ui.selectable_label(time.relative_speed() == k, format!("×{k}")).clicked() {
                    time.set_relative_speed(k);
                }
            }
        });
        if let Some(s) = sample_at(&flight, t) {
            ui.label(format!(
                "t {:.2} s · speed {:.1} m/s · tracking error {:.2} m · clearance {:.2} m · wind ({:.1}, {:.1}, {:.1}) m/s",
                s.t, s.speed, s.tracking_error, s.clearance, s.air.x, s.air.y, s.air.z
            ));
        }
        for c in &flight.collisions {
            if ui.link(format!("collision at t = {:.2} s with {}", c.t, c.with_name())).clicked() {
                replay.cursor = Some(c.t);
            }
        }
    });
    Ok(())
}

/// The cursor's position, the wind there, and every collision.
fn draw_cursor(replay: Res<Replay>, sim: Res<SimState>, flight: Res<Flight>, mut gizmos: Gizmos) {
    let end = flight.telemetry.last().map_or(0.0, |s| s.t);
    if let Some(s) = sample_at(&flight, replay.cursor.unwrap_or(end)) {
        let at = to_bevy(&s.position);
        gizmos.sphere(Isometry3d::from_translation(at), 0.6, Color::srgb(0.2, 1.0, 1.0));
        // The wind: 1 m of arrow per m/s.
        let wind = to_bevy(&s.air);
        if wind.length() > 0.05 {
            gizmos.arrow(at, at + wind, Color::srgb(0.6, 0.8, 1.0));
        }
    }
    if let Some(m) = &sim.mission {
        for c in &flight.collisions {
            let p = m.cloud.to_local(&bto_core::Point::from(c.position));
            gizmos.sphere(Isometry3d::from_translation(to_bevy(&p)), 0.8, Color::srgb(1.0, 0.1, 0.1));
        }
    }
}
