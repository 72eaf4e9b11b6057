//! The egui panel: one small function per section (files, cloud, mission,
//! planner, vehicle, plan, check, plots, layers) over the plain state
//! functions of [`crate::app::sim::editor`]. It reads state, edits the scenario and
//! sends messages; the other plugins do the work (file I/O included).
//! Also here: keyboard shortcuts, dropped files, and placing or dragging
//! start and goal on the cloud with the mouse.

use bevy::ecs::system::SystemParam;
use bevy::prelude::*;
use bevy::window::{FileDragAndDrop, PrimaryWindow};
use bevy_egui::input::egui_wants_any_keyboard_input;
use bevy_egui::{EguiContexts, EguiPlugin, EguiPrimaryContextPass, egui};
use egui_plot::{Bar, BarChart, Legend, Line, Plot, VLine};

use bto_core::scene::ObstacleChoice;
use bto_core::vehicle::VehicleKind;
use bto_core::{CollisionWorld, StageName};

use crate::app::sim::cloud::{AutoMission, CloudStatus, Clouds};
use crate::app::sim::editor::{self, CheckState, EditorRequest, EditorState, PlaceMode};
use crate::app::sim::planning::{CancelPlan, FailureKind, LiveTrees, PlanRequest, PlanState, PlanStatus};
use crate::app::sim::scenario::ActiveScenario;
use crate::app::sim::vehicle::{ResetSimulation, SimState, SimulateRequest};
use crate::app::view::camera::{CameraSet, FrameCloud, PointerCapture};
use crate::app::view::points::ColorMode;
use crate::app::view::viz::{Layers, Marker};
use crate::mission::scenario::{ExpectOutcome, PlannerChoice, Scenario};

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

/// Every action that has a key. The panel's tooltips name them.
#[derive(SystemParam)]
struct Actions<'w> {
    plan: MessageWriter<'w, PlanRequest>,
    cancel: MessageWriter<'w, CancelPlan>,
    simulate: MessageWriter<'w, SimulateRequest>,
    reset: MessageWriter<'w, ResetSimulation>,
    frame: MessageWriter<'w, FrameCloud>,
    editor: MessageWriter<'w, EditorRequest>,
}

fn toggle_pause(time: &mut Time<Virtual>) {
    if time.is_paused() {
        time.unpause();
    } else {
        time.pause();
    }
}

fn shortcuts(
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
fn dropped_files(mut drops: MessageReader<FileDragAndDrop>, mut tx: MessageWriter<EditorRequest>) {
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
fn place_and_drag(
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
        ed.dragging = match (ed.place, shift, alt) {
            (PlaceMode::Off, true, _) => Some(PlaceMode::Start),
            (PlaceMode::Off, _, true) => Some(PlaceMode::Goal),
            (PlaceMode::Off, _, _) => markers.iter().find_map(|(m, tf)| {
                let on_screen = cam.world_to_viewport(cam_tf, tf.translation()).ok()?;
                (on_screen.distance(cursor) < 14.0).then_some(match m {
                    Marker::Start => PlaceMode::Start,
                    Marker::Goal => PlaceMode::Goal,
                })
            }),
            (mode, _, _) => Some(mode),
        };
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
            // Standing on the clicked surface (file units: the height is metres).
            let Some(cloud) = clouds.planning.cloud.as_ref() else { return };
            if let Some(o) = scenario.obstacles.get_mut(i) {
                let half = match o.shape {
                    crate::mission::scenario::ObstacleShape::Box => o.size[2] / 2.0,
                    crate::mission::scenario::ObstacleShape::Cylinder => o.size[1] / 2.0,
                    crate::mission::scenario::ObstacleShape::Sphere => o.size[0],
                };
                let c = cloud.to_file(&bto_core::Point::new(hit.x, hit.y, hit.z + half));
                o.center = [c.x, c.y, c.z];
            }
        }
        PlaceMode::Off => {}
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

const RED: egui::Color32 = egui::Color32::LIGHT_RED;

/// An optional value with an "auto" checkbox: unchecked, the value is the
/// user's; checked, `auto` (shown) is used.
fn auto_value(ui: &mut egui::Ui, label: &str, v: &mut Option<f64>, auto: Option<f64>, hint: &str) {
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

/// Scenario file, cloud file, recent files; dropping a file opens it.
fn files_section(ui: &mut egui::Ui, ed: &mut EditorState, dirty: bool, tx: &mut MessageWriter<EditorRequest>) {
    if dirty {
        ui.label("• unsaved changes");
    }
    ui.horizontal(|ui| {
        ui.label("cloud");
        ui.add(egui::TextEdit::singleline(&mut ed.cloud_path).desired_width(150.0).hint_text("path/to/cloud.laz"));
        if ui
            .button("Open")
            .on_hover_text("open a .las/.laz/.ply cloud or a .bmp/.png map (or drop it on the window)")
            .clicked()
        {
            tx.write(EditorRequest::OpenCloud(ed.cloud_path.clone().into()));
        }
    });
    ui.horizontal(|ui| {
        ui.label("scenario");
        ui.add(egui::TextEdit::singleline(&mut ed.scenario_path).desired_width(120.0));
        if ui.button("Open").on_hover_text("open a scenario (.toml), or drop it on the window").clicked() {
            tx.write(EditorRequest::OpenScenario(ed.scenario_path.clone().into()));
        }
        if ui.button("Save").on_hover_text("save the scenario (Ctrl+S)").clicked() {
            tx.write(EditorRequest::SaveScenario(ed.scenario_path.clone().into()));
        }
    });
    if !ed.recent.is_empty() {
        egui::ComboBox::from_id_salt("recent").selected_text("recent files").width(260.0).show_ui(ui, |ui| {
            for p in ed.recent.clone() {
                if ui.selectable_label(false, p.display().to_string()).clicked() {
                    let toml = p.extension().is_some_and(|e| e.eq_ignore_ascii_case("toml"));
                    tx.write(if toml { EditorRequest::OpenScenario(p) } else { EditorRequest::OpenCloud(p) });
                }
            }
        });
    }
    if let Some(n) = &ed.note {
        if n.error {
            ui.colored_label(RED, &n.text);
        } else {
            ui.label(&n.text);
        }
    }
}

fn cloud_section(
    ui: &mut egui::Ui,
    clouds: &Clouds,
    progress: &crate::app::sim::cloud::LoadProgress,
    layers: &mut Layers,
    auto: &AutoMission,
) {
    ui.label(clouds.loaded.path.as_ref().map_or("—".into(), |p| {
        p.iter()
            .map(|f| f.file_name().map_or_else(|| f.display().to_string(), |n| n.to_string_lossy().into_owned()))
            .collect::<Vec<_>>()
            .join(" + ")
    }));
    match &*clouds.status {
        CloudStatus::Failed(e) => {
            ui.colored_label(RED, e);
        }
        CloudStatus::Loading => {
            // Decoding runs on the asset threads; show how far it got.
            match progress.fraction() {
                Some(f) => ui.add(egui::ProgressBar::new(f).text(format!("decoding {:.0} %", f * 100.0))),
                None => ui.label("reading the file…"),
            };
        }
        CloudStatus::BuildingScene => {
            ui.add(egui::ProgressBar::new(0.0).animate(true).text("building the collision scene"));
        }
        s => {
            ui.label(s.label());
        }
    }
    if let Some(c) = &clouds.loaded.cloud
        && clouds.loaded.grid.is_none()
    {
        ui.label(format!("units: {} · positions in {}, lengths in m", c.units.note(), c.units.symbol())).on_hover_text(
            "from the file's GeoTIFF keys or WKT, or the scenario's `units`; the simulation runs in metres",
        );
    }
    if let Some(c) = &clouds.loaded.cloud {
        ui.horizontal(|ui| {
            ui.label(format!("{} points, colour by", c.len()));
            egui::ComboBox::from_id_salt("color").selected_text(layers.color_mode.label()).show_ui(ui, |ui| {
                for m in ColorMode::ALL {
                    if m.available(c) {
                        ui.selectable_value(&mut layers.color_mode, m, m.label());
                    }
                }
            });
        });
    }
    ui.add(egui::Slider::new(&mut layers.point_size, 1.0..=8.0).text("point size (px)"));
    if let Some(note) = &auto.note {
        ui.label(note);
    }
    if let Some(g) = &clouds.loaded.grid {
        ui.label(format!(
            "2D map {} × {} px, {:.0} % blocked (x = column, y = row from the top)",
            g.width(),
            g.height(),
            g.obstacle_fraction() * 100.0
        ));
    } else if let Some(s) = &clouds.planning.scene {
        ui.label(format!("obstacles: {} · step {:.2} m · safe {:.2} m", s.world.mode().name(), s.step, s.safe));
    }
}

/// Start and goal: typed in file coordinates, or placed with the mouse.
fn mission_section(
    ui: &mut egui::Ui,
    sc: &mut Scenario,
    clouds: &Clouds,
    ed: &mut EditorState,
    failure: Option<(FailureKind, &str)>,
) {
    if !sc.is_map2d() {
        units_choice(ui, sc);
    }
    let unit = position_unit(clouds);
    for (name, p, mode, key, kind) in [
        ("start", &mut sc.start, PlaceMode::Start, "1", FailureKind::Start),
        ("goal", &mut sc.goal, PlaceMode::Goal, "2", FailureKind::Goal),
    ] {
        ui.horizontal(|ui| {
            ui.label(name);
            for v in p.iter_mut() {
                ui.add(egui::DragValue::new(v).speed(0.5).max_decimals(2).suffix(unit.as_str()));
            }
            let on = ed.place == mode;
            if ui
                .selectable_label(on, "place")
                .on_hover_text(format!(
                    "click the cloud to place the {name} ({key}; or {} + click)",
                    if mode == PlaceMode::Start { "Shift" } else { "Alt" }
                ))
                .clicked()
            {
                ed.place = if on { PlaceMode::Off } else { mode };
            }
        });
        // An unusable placement is flagged before any planning.
        let rover_snap = (sc.vehicle.kind == VehicleKind::Rover).then_some(sc.vehicle.rover.length);
        if let Some(why) = crate::app::sim::cloud::placement_problem(&clouds.loaded, &clouds.planning, *p, rover_snap) {
            let colour = if why.is_warning() { egui::Color32::YELLOW } else { RED };
            ui.colored_label(colour, format!("{name} {why}"));
        } else if let Some((k, msg)) = failure
            && k == kind
        {
            ui.colored_label(RED, msg);
        }
    }
    ui.horizontal(|ui| {
        ui.label("placed at");
        ui.add(egui::DragValue::new(&mut ed.place_height).speed(0.1).range(0.0..=200.0).suffix(" m"));
        ui.label(if sc.vehicle.kind == VehicleKind::Rover { "(rover: on the ground)" } else { "above the surface" });
    });
    ui.small(format!("coordinates in the file's system ({}) · drag a marker to move it", unit.trim()));
}

/// The scenario's `units`: what the file states, or the user's choice.
fn units_choice(ui: &mut egui::Ui, sc: &mut Scenario) {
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

/// The suffix of a position typed in file coordinates: " ft", " m", " px".
fn position_unit(clouds: &Clouds) -> String {
    match (&clouds.loaded.grid, &clouds.loaded.cloud) {
        (Some(_), _) => " px".into(),
        (None, Some(c)) => format!(" {}", c.units.horizontal.symbol()),
        (None, None) => String::new(),
    }
}

/// The density analysis behind the auto values, with its histogram.
fn density_plot(ui: &mut egui::Ui, d: &bto_core::cloud::DensityReport) {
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

/// What the collision scene is built from (auto values shown).
fn scene_section(ui: &mut egui::Ui, sc: &mut Scenario, clouds: &Clouds) {
    let scene = clouds.planning.scene.as_deref();
    egui::ComboBox::from_label("obstacles").selected_text(sc.params.obstacles.name()).show_ui(ui, |ui| {
        for o in [ObstacleChoice::Auto, ObstacleChoice::Solid, ObstacleChoice::Points] {
            ui.selectable_value(&mut sc.params.obstacles, o, o.name());
        }
    });
    let p = &mut sc.params;
    let density = scene.map(|s| &s.density);
    let step_hint = "auto: 2·(mean + 3·std) of the 3rd-neighbour distance (density analysis)";
    auto_value(ui, "step", &mut p.step, density.map(|d| d.step), step_hint);
    let safe_hint = "auto: mean + 3·std of the 3rd-neighbour distance; the vehicle's radius and tracking margin are added on top (the scene's safe distance)";
    auto_value(
        ui,
        "safe distance",
        &mut p.safe_distance,
        density.map(|d| d.safe_distance - d.vehicle_radius),
        safe_hint,
    );
    if let Some(d) = density {
        density_plot(ui, d);
    }
    ui.horizontal(|ui| {
        let mut ceiling = p.max_altitude.is_some();
        if ui.checkbox(&mut ceiling, "ceiling").on_hover_text("upper limit of the planning volume (file z)").changed() {
            // The top of the planning volume, in the file's z.
            let top = |s: &bto_core::scene::Scene| {
                let local = bto_core::Point::new(0.0, 0.0, s.world.bounds().max[2]);
                clouds.planning.cloud.as_ref().map_or(local.z, |c| c.to_file(&local).z)
            };
            p.max_altitude = ceiling.then(|| scene.map_or(50.0, top));
        }
        if let Some(z) = p.max_altitude.as_mut() {
            let unit =
                clouds.loaded.cloud.as_ref().map_or(" m".to_string(), |c| format!(" {}", c.units.vertical.symbol()));
            ui.add(egui::DragValue::new(z).speed(0.5).suffix(unit)).on_hover_text("file z");
        }
        ui.label("headroom");
        ui.add(egui::DragValue::new(&mut p.headroom).speed(0.5).range(0.0..=1000.0).suffix(" m"));
    });
    ui.horizontal(|ui| {
        ui.label("extra vehicle radius");
        ui.add(egui::DragValue::new(&mut p.vehicle_radius).speed(0.05).range(0.0..=20.0).suffix(" m"));
    });
}

/// The planner and its search parameters.
fn search_section(ui: &mut egui::Ui, sc: &mut Scenario, clouds: &Clouds) {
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
    let p = &mut sc.params;
    let half_step = p.step.or(clouds.planning.scene.as_ref().map(|s| s.step)).map(|s| s / 2.0);
    auto_value(ui, "threshold", &mut p.threshold, half_step, "tree-connection threshold; auto: half the step");
    ui.horizontal(|ui| {
        ui.label("seed");
        ui.add(egui::DragValue::new(&mut p.seed));
        ui.label("max iters");
        ui.add(egui::DragValue::new(&mut p.max_iters).range(1..=10_000_000));
    });
    ui.horizontal(|ui| {
        ui.label("up-sample iters");
        ui.add(egui::DragValue::new(&mut p.upsample_iters).range(0..=100_000));
        ui.label("budget");
        ui.add(egui::DragValue::new(&mut p.time_limit).speed(0.5).range(0.1..=3600.0).suffix(" s"));
    });
    ui.horizontal(|ui| {
        ui.label("random prob");
        ui.add(egui::DragValue::new(&mut p.random_prob).speed(0.01).range(0.0..=1.0));
    });
    ui.horizontal(|ui| {
        ui.add_enabled(sc.planner == PlannerChoice::Bto, egui::Checkbox::new(&mut p.anytime, "anytime search"))
            .on_hover_text("4 BTO-RRT searches, each continued 100 iterations after its first join; the shortest after down- and up-sampling wins (plan --anytime)");
        ui.checkbox(&mut p.upsample_uniform, "uniform up-sample pairs")
            .on_hover_text("the paper's uniform pairs only (default: uniform and local pairs)");
    });
    let baseline = sc.planner != PlannerChoice::Bto;
    ui.add_enabled(baseline, egui::Checkbox::new(&mut p.optimize_baselines, "optimise baselines too"))
        .on_hover_text("run the three optimisation steps on the baseline's path (plan --optimize)");
}

/// Trajectory limits and the criteria a run must meet.
fn limits_section(ui: &mut egui::Ui, sc: &mut Scenario) {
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

/// Vehicle choice and the simulation: simulate, reset, pause, speed.
/// The run's verdict against the scenario's `[expect]`, once it ended.
fn verdict_line(ui: &mut egui::Ui, verdict: &crate::app::sim::verdict::Verdict) {
    if let Some(v) = &verdict.0 {
        let (word, colour) = if v.passed { ("PASS", egui::Color32::LIGHT_GREEN) } else { ("FAIL", RED) };
        ui.colored_label(colour, format!("verdict: {word} ({}) — {}", v.outcome.as_str(), v.reason));
    }
}

fn vehicle_section(
    ui: &mut egui::Ui,
    sc: &mut Scenario,
    sim: &SimState,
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
    ui.label(sim.status.label());
    if plan_stale && sim.mission.is_some() {
        ui.colored_label(egui::Color32::YELLOW, "this run flies a plan of older settings (stale)");
    }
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
fn plan_section(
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
fn export_section(ui: &mut egui::Ui, sc: &mut Scenario, ed: &mut EditorState, tx: &mut MessageWriter<EditorRequest>) {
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

fn check_section(ui: &mut egui::Ui, ed: &EditorState, tx: &mut MessageWriter<EditorRequest>) {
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

fn plots_section(ui: &mut egui::Ui, plan: &PlanState, sim: &SimState) {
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
    if sim.telemetry.is_empty() {
        return;
    }
    egui::CollapsingHeader::new("plot: speed, tracking error, clearance").default_open(true).show(ui, |ui| {
        let every = (sim.telemetry.len() / 1500).max(1);
        let series = |f: &dyn Fn(&crate::app::sim::vehicle::TelemetrySample) -> f64| -> Vec<[f64; 2]> {
            sim.telemetry.iter().step_by(every).map(|s| [s.t, f(s)]).collect()
        };
        Plot::new("sim").height(140.0).legend(Legend::default()).x_axis_label("t (s)").show(ui, |pu| {
            pu.line(Line::new("speed (m/s)", series(&|s| s.velocity.norm())));
            pu.line(Line::new("tracking error (m)", series(&|s| s.tracking_error)));
            pu.line(Line::new("clearance (m)", series(&|s| s.clearance.min(20.0))));
        });
    });
}

/// The LiDAR, the replanning settings, and the scenario's obstacles
/// (added, placed by clicking the cloud, edited, removed).
fn sensing_section(ui: &mut egui::Ui, sc: &mut Scenario, ed: &mut EditorState, sim: &SimState) {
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
    if !sim.replans.is_empty() {
        ui.label(format!("{} replans this run", sim.replans.len()));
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

fn layers_section(ui: &mut egui::Ui, layers: &mut Layers) {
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
fn ground_section(ui: &mut egui::Ui, planning: &crate::app::sim::cloud::PlanningScene) {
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

#[derive(SystemParam)]
struct PanelState<'w> {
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
    layers: ResMut<'w, Layers>,
    time: ResMut<'w, Time<Virtual>>,
}

/// The panel's copy of the scenario it edits: taken again whenever the
/// scenario changes, and kept while an edit is invalid (shown with its
/// error) instead of being cloned every frame.
#[derive(Default)]
struct Draft(Option<Scenario>);

fn panel(mut contexts: EguiContexts, mut st: PanelState, mut actions: Actions, mut draft: Local<Draft>) -> Result {
    let ctx = contexts.ctx_mut()?;
    if st.scenario.is_changed() || draft.0.is_none() {
        draft.0 = Some(st.scenario.0.clone());
    }
    let sc = draft.0.as_mut().expect("taken above");
    let failure = match &st.plan.status {
        PlanStatus::Failed(f) => Some((f.kind, f.message.clone())),
        _ => None,
    };
    let height = ctx.viewport_rect().height() - 16.0;
    egui::Window::new("BTO-RRT").default_pos([8.0, 8.0]).default_width(340.0).default_height(height).show(ctx, |ui| {
        egui::ScrollArea::vertical().show(ui, |ui| {
            let PanelState { scenario, ed, clouds, auto, progress, plan, stale, trees, sim, verdict, layers, time } =
                &mut st;
            let section = |ui: &mut egui::Ui, title: &str, open: bool, body: &mut dyn FnMut(&mut egui::Ui)| {
                egui::CollapsingHeader::new(egui::RichText::new(title).heading())
                    .default_open(open)
                    .show(ui, |ui| body(ui));
            };
            let dirty = ed.is_dirty(scenario);
            let plan_stale = stale.0;
            section(ui, if dirty { "Files •" } else { "Files" }, true, &mut |ui| {
                files_section(ui, ed, dirty, &mut actions.editor)
            });
            section(ui, "Cloud", true, &mut |ui| cloud_section(ui, clouds, progress, layers, auto));
            // Edit the draft; only a valid scenario replaces the current one.
            let failure = failure.as_ref().map(|(k, m)| (*k, m.as_str()));
            section(ui, "Start and goal", true, &mut |ui| mission_section(ui, sc, clouds, ed, failure));
            section(ui, "Plan", true, &mut |ui| {
                plan_section(ui, plan, trees, sc, plan_stale, &mut actions);
                check_section(ui, ed, &mut actions.editor);
                if !sc.is_map2d() {
                    export_section(ui, sc, ed, &mut actions.editor);
                }
            });
            section(ui, "Vehicle and simulation", true, &mut |ui| {
                vehicle_section(ui, sc, sim, plan_stale, time, &mut actions);
                verdict_line(ui, verdict);
            });
            if sc.vehicle.kind == VehicleKind::Rover {
                section(ui, "Drivable ground", false, &mut |ui| ground_section(ui, &clouds.planning));
            }
            if !sc.is_map2d() {
                let open = sc.sensor.is_some() || !sc.obstacles.is_empty();
                section(ui, "Sensor, obstacles and replanning", open, &mut |ui| sensing_section(ui, sc, ed, sim));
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
            section(ui, "Plots", true, &mut |ui| plots_section(ui, plan, sim));
            section(ui, "Layers", false, &mut |ui| layers_section(ui, layers));
        });
    });
    Ok(())
}
