//! What to plan: the files, the cloud, start and goal, the scene, the planner.

use bevy::prelude::*;
use bevy_egui::egui;

use bto_core::CollisionWorld;
use bto_core::scene::ObstacleChoice;
use bto_core::vehicle::VehicleKind;

use crate::app::sim::cloud::{AutoMission, CloudStatus, Clouds};
use crate::app::sim::editor::{EditorRequest, EditorState, PlaceMode};
use crate::app::sim::planning::FailureKind;
use crate::app::view::points::ColorMode;
use crate::app::view::viz::Layers;
use crate::mission::scenario::{PlannerChoice, Scenario};

use super::widgets::*;

/// Scenario file, cloud file, recent files; dropping a file opens it.
pub(super) fn files_section(
    ui: &mut egui::Ui,
    ed: &mut EditorState,
    dirty: bool,
    tx: &mut MessageWriter<EditorRequest>,
) {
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

pub(super) fn cloud_section(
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
    if let Some(read) = &clouds.loaded.read {
        // Only part of the file was read: say which, and what it cost.
        let unit = clouds.loaded.cloud.as_ref().map_or_else(|| "m".to_string(), |c| c.units.symbol());
        let what = match (read.region.corridor, read.stats) {
            (Some(c), Some(s)) => format!(
                "read: the corridor within {:.0} {unit} of the start-goal line ({:.1} % of the file decoded)",
                c.radius,
                100.0 * s.decoded_fraction()
            ),
            (Some(c), None) => format!("read: the corridor within {:.0} {unit} of the start-goal line", c.radius),
            (None, _) => format!("read: the region {}", read.region),
        };
        ui.label(what).on_hover_text(
            "planning sees only what was read; the rest of the file is drawn coarser around it, for display",
        );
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
pub(super) fn mission_section(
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

/// What the collision scene is built from (auto values shown).
pub(super) fn scene_section(ui: &mut egui::Ui, sc: &mut Scenario, clouds: &Clouds) {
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
pub(super) fn search_section(ui: &mut egui::Ui, sc: &mut Scenario, clouds: &Clouds) {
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
        // On when asked for by `anytime` or a tuning key; off clears them all.
        let mut asked = p.anytime_asked();
        let r = ui.add_enabled(sc.planner == PlannerChoice::Bto, egui::Checkbox::new(&mut asked, "anytime search"))
            .on_hover_text("4 BTO-RRT searches, each continued 100 iterations after its first join; the shortest after down- and up-sampling wins (plan --anytime)");
        if r.changed() {
            p.anytime = asked;
            if !asked {
                (p.anytime_restarts, p.anytime_iters, p.anytime_best) = (None, None, None);
            }
        }
        ui.checkbox(&mut p.upsample_uniform, "uniform up-sample pairs")
            .on_hover_text("the paper's uniform pairs only (default: uniform and local pairs)");
    });
    let baseline = sc.planner != PlannerChoice::Bto;
    ui.add_enabled(baseline, egui::Checkbox::new(&mut p.optimize_baselines, "optimise baselines too"))
        .on_hover_text("run the three optimisation steps on the baseline's path (plan --optimize)");
}
