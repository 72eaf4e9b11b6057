//! Plan and fly: the vehicle and its limits, the plan, the export, the
//! headless check, the sensor and obstacles.

use bevy::prelude::*;
use bevy_egui::egui;

use bto_core::vehicle::VehicleKind;

use crate::app::sim::editor::{self, CheckState, EditorRequest, EditorState, PlaceMode};
use crate::app::sim::planning::{CancelPlan, LiveTrees, PlanRequest, PlanState, PlanStatus};
use crate::app::sim::vehicle::{ResetSimulation, Route, Run, SimulateRequest};
use crate::app::view::camera::FrameCloud;
use crate::mission::scenario::{ExpectOutcome, Scenario};

use super::actions::*;
use super::widgets::*;

/// Trajectory limits and the criteria a run must meet.
pub(super) fn limits_section(ui: &mut egui::Ui, sc: &mut Scenario) {
    egui::CollapsingHeader::new("trajectory limits and pass criteria").show(ui, |ui| {
        let d = sc.vehicle.kind.default_limits();
        let t = &mut sc.trajectory;
        for (label, v, def) in [
            ("max speed (m/s)", &mut t.max_speed, d.max_speed),
            ("max accel (m/s²)", &mut t.max_accel, d.max_accel),
            ("max lateral accel (m/s²)", &mut t.max_lateral_accel, d.max_lateral_accel),
        ] {
            ui.horizontal(|ui| {
                let mut set = v.is_some();
                if ui.checkbox(&mut set, label).changed() {
                    *v = set.then_some(def);
                }
                match v {
                    Some(x) => ui.add(egui::DragValue::new(x).speed(0.05).range(0.05..=50.0)),
                    None => ui.label(format!("{def} (vehicle default)")),
                };
            });
        }
        let e = &mut sc.expect;
        ui.horizontal(|ui| {
            ui.label("expect");
            ui.selectable_value(&mut e.outcome, ExpectOutcome::Pass, "pass");
            ui.selectable_value(&mut e.outcome, ExpectOutcome::Fail, "fail");
        });
        ui.horizontal(|ui| {
            ui.label("goal tolerance");
            ui.add(egui::DragValue::new(&mut e.goal_tolerance).speed(0.05).range(0.01..=100.0).suffix(" m"));
            ui.label("time limit");
            ui.add(egui::DragValue::new(&mut e.sim_time_limit).speed(1.0).range(1.0..=36_000.0).suffix(" s"));
        });
        ui.horizontal(|ui| {
            ui.label("min clearance");
            ui.add(egui::DragValue::new(&mut e.min_clearance).speed(0.05).range(0.0..=100.0).suffix(" m"));
        });
    });
}

pub(super) fn vehicle_section(
    ui: &mut egui::Ui,
    sc: &mut Scenario,
    run: Run<'_>,
    plan_stale: bool,
    time: &mut Time<Virtual>,
    actions: &mut Actions,
) {
    egui::ComboBox::from_label("vehicle").selected_text(vehicle_label(sc.vehicle.kind)).show_ui(ui, |ui| {
        for k in [VehicleKind::Quadrotor, VehicleKind::Rover, VehicleKind::None] {
            ui.selectable_value(&mut sc.vehicle.kind, k, vehicle_label(k));
        }
    });
    limits_section(ui, sc);
    ui.checkbox(&mut sc.simulate_on_plan, "simulate when a plan is ready");
    ui.horizontal(|ui| {
        if ui.button("Simulate").on_hover_text("fly or drive the smoothed path (G)").clicked() {
            actions.simulate.write(SimulateRequest);
        }
        if ui.button("Reset").on_hover_text("back to the start (Backspace)").clicked() {
            actions.reset.write(ResetSimulation);
        }
        let label = if time.is_paused() { "Resume" } else { "Pause" };
        if ui.button(label).on_hover_text("Space").clicked() {
            toggle_pause(time);
        }
        for k in [1.0, 4.0, 16.0] {
            if ui.selectable_label(time.relative_speed() == k, format!("×{k}")).clicked() {
                time.set_relative_speed(k);
            }
        }
    });
    let Run { sim, flight, .. } = run;
    ui.label(sim.status.label());
    if plan_stale && sim.mission.is_some() {
        ui.colored_label(egui::Color32::YELLOW, "this run flies a plan of older settings (stale)");
    }
    if sim.mission.is_some() {
        let s = &flight.summary;
        ui.label(format!(
            "t = {:.1} s · flown {:.1} m · {:.1} m to the goal",
            flight.time(),
            s.distance_m,
            s.final_distance_to_goal_m
        ));
        ui.label(format!(
            "tracking error max {:.2} m (rms {:.2}) · min clearance {:.2} m",
            s.max_tracking_error_m, s.rms_tracking_error_m, s.min_clearance_m
        ));
        if let Some(c) = flight.collisions.first() {
            ui.colored_label(
                RED,
                format!(
                    "collision ({}) at t = {:.2} s, [{:.1}, {:.1}, {:.1}]",
                    c.kind, c.t, c.position[0], c.position[1], c.position[2]
                ),
            );
        }
    }
}

/// Plan / cancel, progress, and the result of the last plan.
pub(super) fn plan_section(
    ui: &mut egui::Ui,
    plan: &PlanState,
    trees: &LiveTrees,
    sc: &Scenario,
    stale: bool,
    actions: &mut Actions,
) {
    let unit = if sc.is_map2d() { "px" } else { "m" };
    ui.horizontal(|ui| {
        if ui.button("Plan").on_hover_text("plan the scenario (P)").clicked() {
            actions.plan.write(PlanRequest);
        }
        if ui.add_enabled(plan.is_running(), egui::Button::new("Cancel")).on_hover_text("Esc").clicked() {
            actions.cancel.write(CancelPlan);
        }
        if ui.button("Frame").on_hover_text("frame the cloud (F)").clicked() {
            actions.frame.write(FrameCloud);
        }
    });
    if plan.is_running() || plan.status == PlanStatus::Queued {
        let f = trees.iteration as f32 / sc.params.max_iters.max(1) as f32;
        let text = if plan.status == PlanStatus::Queued {
            "waiting for the scene".to_string()
        } else {
            format!("iteration {} of at most {}", trees.iteration, sc.params.max_iters)
        };
        ui.add(egui::ProgressBar::new(f.min(1.0)).text(text));
    }
    match &plan.status {
        PlanStatus::Failed(f) => {
            ui.colored_label(RED, &f.message);
        }
        s => {
            ui.label(s.label());
        }
    }
    ui.label(format!("trees {} + {} nodes", trees.start.len(), trees.goal.len()));
    if let Some(o) = &plan.outcome {
        if stale {
            ui.colored_label(
                egui::Color32::YELLOW,
                "stale: the settings changed since this plan (grey on screen) — P to replan",
            );
        }
        ui.label(format!(
            "finished in {:.0} ms after {} iterations",
            o.elapsed.as_secs_f64() * 1e3,
            o.result.plan.iterations
        ));
        egui::Grid::new("stages").striped(true).show(ui, |ui| {
            for s in &o.result.stages {
                ui.label(s.name.as_str());
                ui.label(format!("{:.1} {unit}", s.length));
                ui.label(format!("{} pts", s.points.len()));
                ui.label(format!("{:.1} ms", s.time_ms));
                ui.end_row();
            }
        });
        if let Some(e) = &o.result.smooth_error {
            ui.colored_label(egui::Color32::YELLOW, e.to_string());
        }
    }
}

/// The headless verdict of the edited scenario, from the CLI's runner.
/// The coordinate system, and the mission export of the last plan.
pub(super) fn export_section(
    ui: &mut egui::Ui,
    sc: &mut Scenario,
    ed: &mut EditorState,
    tx: &mut MessageWriter<EditorRequest>,
) {
    ui.horizontal(|ui| {
        ui.label("crs");
        let mut text = sc.crs.clone().unwrap_or_default();
        let hint = "EPSG:7415";
        if ui
            .add(egui::TextEdit::singleline(&mut text).desired_width(90.0).hint_text(hint))
            .on_hover_text("the cloud's coordinate system where its file names none, e.g. EPSG:7415 (RD New + NAP)")
            .changed()
        {
            sc.crs = (!text.trim().is_empty()).then(|| text.trim().to_string());
        }
        ui.add(egui::TextEdit::singleline(&mut ed.mission_path).desired_width(110.0));
        if ui
            .button("Export")
            .on_hover_text("export the plan's mission: .plan (QGroundControl), .waypoints (ArduPilot) or .geojson")
            .clicked()
        {
            tx.write(EditorRequest::ExportMission(ed.mission_path.clone().into()));
        }
    });
}

pub(super) fn check_section(ui: &mut egui::Ui, ed: &EditorState, tx: &mut MessageWriter<EditorRequest>) {
    ui.horizontal(|ui| {
        let running = matches!(ed.check, CheckState::Running(_));
        if ui
            .add_enabled(!running, egui::Button::new("Run headless check"))
            .on_hover_text("run this scenario to its verdict without a window, as `bto-sim headless` does (H)")
            .clicked()
        {
            tx.write(EditorRequest::RunCheck);
        }
        match &ed.check {
            CheckState::Idle => {}
            CheckState::Running(_) => {
                ui.spinner();
            }
            CheckState::Done(r) => {
                let color = if r.passed { egui::Color32::LIGHT_GREEN } else { RED };
                ui.colored_label(color, if r.passed { "PASS" } else { "FAIL" });
            }
        }
    });
    if let CheckState::Done(r) = &ed.check {
        ui.label(editor::verdict_line(r));
    }
}

/// The LiDAR, the replanning settings, and the scenario's obstacles
/// (added, placed by clicking the cloud, edited, removed).
pub(super) fn sensing_section(ui: &mut egui::Ui, sc: &mut Scenario, ed: &mut EditorState, route: &Route) {
    use crate::mission::scenario::{ObstacleConfig, ObstacleShape};
    use bto_core::vehicle::lidar::{SensorConfig, SensorKind};
    let mut on = sc.sensor.is_some();
    ui.checkbox(&mut on, "LiDAR on the vehicle").on_hover_text("off: the map is trusted and nothing is sensed");
    if on != sc.sensor.is_some() {
        sc.sensor = on.then(SensorConfig::default);
    }
    if let Some(c) = sc.sensor.as_mut() {
        egui::ComboBox::new("sensor kind", "kind").selected_text(c.kind.name()).show_ui(ui, |ui| {
            for k in [SensorKind::Spinning, SensorKind::Mid360] {
                ui.selectable_value(&mut c.kind, k, k.name());
            }
        });
        if let Ok(p) = c.resolve() {
            let mut range = p.range;
            ui.add(egui::Slider::new(&mut range, 5.0..=200.0).text("range, m"));
            if range != p.range {
                c.range = Some(range);
            }
            ui.small(format!(
                "{:.0} rays/s, {}° … {}°, σ {:.0} mm",
                p.points_per_second,
                p.vertical_fov_deg[0],
                p.vertical_fov_deg[1],
                p.range_noise * 1e3
            ));
        }
        let r = &mut sc.replan;
        egui::Grid::new("replan").num_columns(2).show(ui, |ui| {
            ui.label("latency, s");
            ui.add(egui::DragValue::new(&mut r.latency_s).speed(0.01).range(0.0..=5.0));
            ui.end_row();
            ui.label("look ahead, s / m");
            ui.horizontal(|ui| {
                ui.add(egui::DragValue::new(&mut r.lookahead_s).speed(0.1).range(0.0..=30.0));
                ui.add(egui::DragValue::new(&mut r.lookahead_m).speed(0.5).range(0.0..=200.0));
            });
            ui.end_row();
            ui.label("brake within, m");
            ui.add(egui::DragValue::new(&mut r.brake_distance_m).speed(0.5).range(0.0..=100.0));
            ui.end_row();
            ui.label("iterations / ms");
            ui.horizontal(|ui| {
                ui.add(egui::DragValue::new(&mut r.max_iters).speed(100).range(1..=1_000_000));
                ui.add(egui::DragValue::new(&mut r.max_ms).speed(5.0).range(1.0..=10_000.0));
            });
            ui.end_row();
            ui.label("max replans");
            ui.add(egui::DragValue::new(&mut r.max_replans).range(0..=1000));
            ui.end_row();
        });
    }
    if !route.replans.is_empty() {
        ui.label(format!("{} replans this run", route.replans.len()));
    }
    ui.separator();
    let mut remove = None;
    for (i, o) in sc.obstacles.iter_mut().enumerate() {
        ui.horizontal(|ui| {
            ui.label(o.label(i));
            egui::ComboBox::from_id_salt(("shape", i)).selected_text(format!("{:?}", o.shape).to_lowercase()).show_ui(
                ui,
                |ui| {
                    for s in [ObstacleShape::Box, ObstacleShape::Cylinder, ObstacleShape::Sphere] {
                        if ui.selectable_value(&mut o.shape, s, format!("{s:?}").to_lowercase()).changed() {
                            o.size = match s {
                                ObstacleShape::Box => vec![2.0, 2.0, 2.0],
                                ObstacleShape::Cylinder => vec![1.0, 2.0],
                                ObstacleShape::Sphere => vec![1.0],
                            };
                        }
                    }
                },
            );
            ui.checkbox(&mut o.known, "known").on_hover_text("in the planning map too");
            let placing = ed.place == PlaceMode::Obstacle(i);
            if ui.selectable_label(placing, "place").on_hover_text("then click the cloud").clicked() {
                ed.place = if placing { PlaceMode::Off } else { PlaceMode::Obstacle(i) };
            }
            if ui.small_button("remove").clicked() {
                remove = Some(i);
            }
        });
        ui.horizontal(|ui| {
            ui.small("size, m");
            for v in o.size.iter_mut() {
                ui.add(egui::DragValue::new(v).speed(0.1).range(0.05..=500.0));
            }
            ui.small("yaw°");
            ui.add(egui::DragValue::new(&mut o.yaw_deg).speed(1.0));
        });
    }
    if let Some(i) = remove {
        sc.obstacles.remove(i);
        ed.place = PlaceMode::Off;
    }
    if ui.button("Add an obstacle (then click the cloud)").clicked() {
        sc.obstacles.push(ObstacleConfig::box_at(sc.goal));
        ed.place = PlaceMode::Obstacle(sc.obstacles.len() - 1);
    }
}
