//! The egui panel: status and progress, scenario fields, plan / cancel,
//! layers, and scenario save / load. It only reads state and sends
//! messages or edits the scenario; the other plugins do the work.

use std::path::PathBuf;

use bevy::prelude::*;
use bevy_egui::{EguiContexts, EguiPlugin, EguiPrimaryContextPass, egui};

use bto_core::StageName;
use bto_core::scene::ObstacleChoice;

use super::camera::FrameCloud;
use super::cloud::{CloudState, CloudStatus};
use super::planning::{CancelPlan, PlanRequest, PlanState, PlanStatus};
use super::points::ColorMode;
use super::scenario::{PlannerChoice, Scenario};
use super::vehicle::{ResetSimulation, SimState, SimStatus, SimulateRequest};
use super::viz::Layers;
use bto_core::vehicle::VehicleKind;

#[derive(Resource)]
struct UiState {
    scenario_path: String,
    message: Option<String>,
}

impl Default for UiState {
    fn default() -> Self {
        Self { scenario_path: "scenario.toml".into(), message: None }
    }
}

pub struct UiPlugin;

impl Plugin for UiPlugin {
    fn build(&self, app: &mut App) {
        if !app.is_plugin_added::<EguiPlugin>() {
            app.add_plugins(EguiPlugin::default());
        }
        app.init_resource::<UiState>()
            .add_systems(EguiPrimaryContextPass, panel)
            .add_systems(Update, shortcuts.in_set(super::SimSystems::Input));
    }
}

fn shortcuts(
    keys: Res<ButtonInput<KeyCode>>,
    mut plan: MessageWriter<PlanRequest>,
    mut cancel: MessageWriter<CancelPlan>,
    mut simulate: MessageWriter<SimulateRequest>,
    mut time: ResMut<Time<Virtual>>,
    mut layers: ResMut<Layers>,
) {
    if keys.just_pressed(KeyCode::KeyG) {
        simulate.write(SimulateRequest);
    }
    if keys.just_pressed(KeyCode::Space) {
        if time.is_paused() {
            time.unpause();
        } else {
            time.pause();
        }
    }
    if keys.just_pressed(KeyCode::KeyP) {
        plan.write(PlanRequest);
    }
    if keys.just_pressed(KeyCode::Escape) {
        cancel.write(CancelPlan);
    }
    if keys.just_pressed(KeyCode::KeyT) {
        let on = !(layers.start_tree && layers.goal_tree);
        layers.start_tree = on;
        layers.goal_tree = on;
    }
    if keys.just_pressed(KeyCode::KeyB) {
        layers.solid = !layers.solid;
    }
}

fn planner_label(p: PlannerChoice) -> &'static str {
    match p {
        PlannerChoice::Bto => "BTO-RRT",
        PlannerChoice::Rrt => "RRT",
        PlannerChoice::Birrt => "bidirectional RRT",
        PlannerChoice::RrtConnect => "RRT-Connect",
        PlannerChoice::RrtStar => "RRT*",
    }
}

fn vehicle_label(k: VehicleKind) -> &'static str {
    match k {
        VehicleKind::Quadrotor => "quadrotor (RotorS iris)",
        VehicleKind::Rover => "ground rover",
        VehicleKind::None => "none (plan only)",
    }
}

/// Vehicle choice, simulate / reset / pause / speed, and the run's numbers.
fn vehicle_section(
    ui: &mut egui::Ui,
    sc: &mut Scenario,
    sim: &SimState,
    time: &mut Time<Virtual>,
    sim_tx: &mut MessageWriter<SimulateRequest>,
    reset_tx: &mut MessageWriter<ResetSimulation>,
) {
    ui.heading("Vehicle");
    egui::ComboBox::from_label("vehicle").selected_text(vehicle_label(sc.vehicle.kind)).show_ui(ui, |ui| {
        for k in [VehicleKind::Quadrotor, VehicleKind::Rover, VehicleKind::None] {
            ui.selectable_value(&mut sc.vehicle.kind, k, vehicle_label(k));
        }
    });
    ui.checkbox(&mut sc.simulate_on_plan, "simulate when a plan is ready");
    ui.horizontal(|ui| {
        if ui.button("Simulate (G)").on_hover_text("fly or drive the smoothed path").clicked() {
            sim_tx.write(SimulateRequest);
        }
        if ui.button("Reset").clicked() {
            reset_tx.write(ResetSimulation);
        }
        let label = if time.is_paused() { "Resume (Space)" } else { "Pause (Space)" };
        if ui.button(label).clicked() {
            if time.is_paused() {
                time.unpause();
            } else {
                time.pause();
            }
        }
    });
    ui.horizontal(|ui| {
        ui.label("speed");
        for k in [1.0, 4.0, 16.0] {
            if ui.selectable_label(time.relative_speed() == k, format!("×{k}")).clicked() {
                time.set_relative_speed(k);
            }
        }
    });
    let status = match &sim.status {
        SimStatus::Failed(e) => e.clone(),
        s => format!("{s:?}"),
    };
    ui.label(status);
    if sim.mission.is_some() {
        let s = &sim.summary;
        ui.label(format!(
            "t = {:.1} s · flown {:.1} m · {:.1} m to the goal",
            sim.time(),
            s.distance_m,
            s.final_distance_to_goal_m
        ));
        ui.label(format!(
            "tracking error max {:.2} m (rms {:.2}) · min clearance {:.2} m",
            s.max_tracking_error_m, s.rms_tracking_error_m, s.min_clearance_m
        ));
        if let Some(c) = sim.collisions.first() {
            ui.colored_label(
                egui::Color32::LIGHT_RED,
                format!(
                    "collision ({}) at t = {:.2} s, [{:.1}, {:.1}, {:.1}]",
                    c.kind, c.t, c.position[0], c.position[1], c.position[2]
                ),
            );
        }
    }
}

#[allow(clippy::too_many_arguments)]
fn panel(
    mut contexts: EguiContexts,
    sim: Res<SimState>,
    mut time: ResMut<Time<Virtual>>,
    mut sim_tx: MessageWriter<SimulateRequest>,
    mut reset_tx: MessageWriter<ResetSimulation>,
    root: Option<Res<super::cloud::AssetRoot>>,
    mut scenario: ResMut<Scenario>,
    clouds: Res<CloudState>,
    auto_mission: Res<super::cloud::AutoMission>,
    plan: Res<PlanState>,
    mut layers: ResMut<Layers>,
    mut ui_state: ResMut<UiState>,
    mut plan_tx: MessageWriter<PlanRequest>,
    mut cancel_tx: MessageWriter<CancelPlan>,
    mut frame_tx: MessageWriter<FrameCloud>,
) -> Result {
    let ctx = contexts.ctx_mut()?;
    egui::Window::new("BTO-RRT").default_pos([8.0, 8.0]).default_width(310.0).default_height(680.0).show(ctx, |ui| {
        egui::ScrollArea::vertical().show(ui, |ui| {
            ui.heading("Cloud");
            ui.label(clouds.path.as_ref().map_or("—".into(), |p| {
                p.iter()
                    .map(|f| f.file_name().map_or_else(|| f.display().to_string(), |n| n.to_string_lossy().into_owned()))
                    .collect::<Vec<_>>()
                    .join(" + ")
            }));
            match &clouds.status {
                CloudStatus::Failed(e) => {
                    ui.colored_label(egui::Color32::LIGHT_RED, e);
                }
                CloudStatus::Loading => {
                    // Decoding runs on the asset threads; show how far it got.
                    match super::cloud::LoadProgress::fraction() {
                        Some(f) => ui.add(egui::ProgressBar::new(f).text(format!("decoding {:.0} %", f * 100.0))),
                        None => ui.label("reading the file…"),
                    };
                }
                s => {
                    ui.label(format!("{s:?}"));
                }
            }
            if let Some(c) = &clouds.cloud {
                ui.label(format!("{} points, colour by:", c.len()));
                egui::ComboBox::from_id_salt("color").selected_text(layers.color_mode.label()).show_ui(ui, |ui| {
                    for m in ColorMode::ALL {
                        if m.available(c) {
                            ui.selectable_value(&mut layers.color_mode, m, m.label());
                        }
                    }
                });
            }
            ui.add(egui::Slider::new(&mut layers.point_size, 1.0..=8.0).text("point size (px)"));
            if let Some(note) = &auto_mission.note {
                ui.label(note);
            }
            if let Some(s) = &clouds.scene {
                ui.label(format!("obstacles: {} · step {:.2} m · safe {:.2} m", s.world.mode().name(), s.step, s.safe));
            }

            ui.separator();
            ui.heading("Scenario");
            let mut sc = scenario.clone();
            for (name, p) in [("start", &mut sc.start), ("goal", &mut sc.goal)] {
                ui.horizontal(|ui| {
                    ui.label(name);
                    for v in p.iter_mut() {
                        ui.add(egui::DragValue::new(v).speed(0.5).max_decimals(2));
                    }
                });
                // An unusable placement is flagged before any planning.
                if let Some(why) = super::cloud::placement_problem(&clouds, *p) {
                    ui.colored_label(egui::Color32::LIGHT_RED, format!("{name} {why}"));
                }
            }
            egui::ComboBox::from_label("planner").selected_text(planner_label(sc.planner)).show_ui(ui, |ui| {
                for p in [
                    PlannerChoice::Bto,
                    PlannerChoice::Rrt,
                    PlannerChoice::Birrt,
                    PlannerChoice::RrtConnect,
                    PlannerChoice::RrtStar,
                ] {
                    ui.selectable_value(&mut sc.planner, p, planner_label(p));
                }
            });
            egui::ComboBox::from_label("obstacles").selected_text(format!("{:?}", sc.params.obstacles)).show_ui(
                ui,
                |ui| {
                    for o in [ObstacleChoice::Auto, ObstacleChoice::Solid, ObstacleChoice::Points] {
                        ui.selectable_value(&mut sc.params.obstacles, o, format!("{o:?}"));
                    }
                },
            );
            ui.horizontal(|ui| {
                ui.label("seed");
                ui.add(egui::DragValue::new(&mut sc.params.seed));
                ui.label("up-sample iters");
                ui.add(egui::DragValue::new(&mut sc.params.upsample_iters).range(0..=100_000));
            });
            ui.horizontal(|ui| {
                ui.add_enabled(
                    sc.planner == PlannerChoice::Bto,
                    egui::Checkbox::new(&mut sc.params.anytime, "anytime search"),
                )
                .on_hover_text("4 BTO-RRT searches, each continued 100 iterations after its first join; the shortest after down- and up-sampling wins (plan --anytime)");
                ui.checkbox(&mut sc.params.upsample_uniform, "uniform up-sample pairs")
                    .on_hover_text("the paper's uniform pairs only (default: uniform and local pairs)");
            });
            ui.horizontal(|ui| {
                ui.label("vehicle radius (m)");
                ui.add(egui::DragValue::new(&mut sc.params.vehicle_radius).speed(0.05).range(0.0..=20.0));
            });
            ui.separator();
            vehicle_section(ui, &mut sc, &sim, &mut time, &mut sim_tx, &mut reset_tx);
            if sc != *scenario && sc.validate().is_ok() {
                *scenario = sc;
            }
            ui.horizontal(|ui| {
                if ui.button("Plan (P)").clicked() {
                    plan_tx.write(PlanRequest);
                }
                if ui.add_enabled(plan.is_running(), egui::Button::new("Cancel (Esc)")).clicked() {
                    cancel_tx.write(CancelPlan);
                }
                if ui.button("Frame (F)").clicked() {
                    frame_tx.write(FrameCloud);
                }
            });
            ui.horizontal(|ui| {
                ui.text_edit_singleline(&mut ui_state.scenario_path);
            });
            ui.horizontal(|ui| {
                let path = PathBuf::from(&ui_state.scenario_path);
                if ui.button("Save").clicked() {
                    let root = root.as_ref().map_or(PathBuf::from("assets"), |r| r.0.clone());
                    ui_state.message = Some(match scenario.save(&path, &root) {
                        Ok(()) => format!("saved {}", path.display()),
                        Err(e) => e.to_string(),
                    });
                }
                if ui.button("Load").clicked() {
                    ui_state.message = Some(match Scenario::load(&path) {
                        Ok(s) => {
                            *scenario = s;
                            plan_tx.write(PlanRequest);
                            format!("loaded {}", path.display())
                        }
                        Err(e) => e.to_string(),
                    });
                }
            });
            if let Some(m) = &ui_state.message {
                ui.label(m);
            }

            ui.separator();
            ui.heading("Planning");
            let status = match &plan.status {
                PlanStatus::Failed(e) => e.clone(),
                s => format!("{s:?}"),
            };
            ui.label(status);
            ui.label(format!(
                "iteration {} · trees {} + {} nodes",
                plan.live.iteration,
                plan.live.start.len(),
                plan.live.goal.len()
            ));
            if let Some(o) = &plan.outcome {
                ui.label(format!("finished in {:.0} ms", o.elapsed.as_secs_f64() * 1e3));
                for s in &o.result.stages {
                    ui.label(format!("{:<12} {:>8.1} m  {:>7.1} ms", s.name.as_str(), s.length, s.time_ms));
                }
                if let Some(e) = &o.result.smooth_error {
                    ui.colored_label(egui::Color32::YELLOW, e.to_string());
                }
            }

            ui.separator();
            ui.heading("Layers");
            ui.checkbox(&mut layers.cloud, "cloud");
            ui.horizontal(|ui| {
                ui.checkbox(&mut layers.start_tree, "start tree");
                ui.checkbox(&mut layers.goal_tree, "goal tree (T)");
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
                ui.checkbox(&mut layers.solid, "solid buildings (B)");
            });
            ui.small("mouse: left orbit · right pan · wheel zoom · keys: WASD Q/E +/- R");
        });
    });
    Ok(())
}
