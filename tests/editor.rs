//! The scenario editor's state functions, driven as the panel drives them
//! (messages and resources of the headless app, no pixels).

use bevy::prelude::*;

use bto_core::vehicle::VehicleKind;
use bto_core::{Point, Tree};
use bto_sim::app::sim::cloud::{AutoMission, LoadedCloud, PlanningScene};
use bto_sim::app::sim::editor::{CheckState, EditorRequest, EditorState, invalidation, placement_from_hit};
use bto_sim::app::sim::planning::{FailureKind, PlanRequest, PlanState, PlanStatus, TreeView};
use bto_sim::app::sim::scenario::ActiveScenario;
use bto_sim::mission::scenario::{PlannerChoice, Scenario};

mod common;
use common::*;

#[test]
fn editing_a_field_invalidates_exactly_what_depends_on_it() {
    let a = Scenario::default_delft();
    let edit = |f: &dyn Fn(&mut Scenario)| {
        let mut b = a.clone();
        f(&mut b);
        invalidation(&a, &b)
    };
    let none = edit(&|_| {});
    assert!(!none.scene && !none.plan && !none.cloud);
    // Planning only.
    for f in [
        &(|s: &mut Scenario| s.params.seed = 9) as &dyn Fn(&mut Scenario),
        &|s| s.start[0] += 1.0,
        &|s| s.planner = PlannerChoice::RrtStar,
        &|s| s.params.upsample_iters = 10,
        &|s| s.params.threshold = Some(0.3),
    ] {
        let i = edit(f);
        assert!(i.plan && !i.scene && !i.cloud, "{i:?}");
    }
    // The scene, hence the plan.
    for f in [
        &(|s: &mut Scenario| s.params.safe_distance = Some(1.5)) as &dyn Fn(&mut Scenario),
        &|s| s.params.max_altitude = Some(12.0),
        &|s| s.params.vehicle_radius = 0.3,
        &|s| s.vehicle.kind = VehicleKind::Rover,
    ] {
        let i = edit(f);
        assert!(i.scene && i.plan && !i.cloud, "{i:?}");
    }
    // The simulation only.
    for f in [
        &(|s: &mut Scenario| s.trajectory.max_speed = Some(1.0)) as &dyn Fn(&mut Scenario),
        &|s| s.expect.goal_tolerance = 3.0,
        &|s| s.vehicle.gains.kp_att = 9.0,
    ] {
        let i = edit(f);
        assert!(!i.plan && !i.scene, "{i:?}");
    }
    let i = edit(&|s| s.cloud = "clouds/delft_ahn3_2.laz".into());
    assert!(i.cloud && i.scene && i.plan);
}

/// In the app: a plan, then a seed change: the plan is stale (the panel
/// and the drawing say so); a safe-distance change drops the scene too.
#[test]
fn a_finished_plan_turns_stale_when_its_settings_change() {
    let mut app = app_with(Scenario::default_delft());
    tick_until(&mut app, 4000, |w| w.resource::<PlanState>().outcome.is_some());
    let stale = |app: &App| {
        let o = app.world().resource::<PlanState>().outcome.clone().unwrap();
        invalidation(&o.scenario, app.world().resource::<ActiveScenario>()).plan
    };
    assert!(!stale(&app));
    app.world_mut().resource_mut::<ActiveScenario>().params.seed = 4;
    app.update();
    assert!(stale(&app));
    assert!(app.world().resource::<PlanningScene>().scene.is_some(), "a seed needs no new scene");
    app.world_mut().resource_mut::<ActiveScenario>().params.safe_distance = Some(1.2);
    app.update();
    assert!(app.world().resource::<PlanningScene>().scene.is_none(), "the old scene is not current");
    // Planning again makes it current.
    app.world_mut().write_message(PlanRequest);
    tick_until(&mut app, 4000, |w| {
        w.resource::<PlanState>().outcome.as_ref().is_some_and(|o| o.scenario.params.seed == 4)
    });
    assert!(!stale(&app));
}

/// Save writes paths relative to the scenario file; loading it back (in
/// the app, or from another working directory by the CLI) gives the same
/// scenario. Unsaved changes are tracked.
#[test]
fn save_and_load_round_trip_from_any_working_directory() {
    let mut app = app_with(Scenario { plan_on_load: false, ..Scenario::default_delft() });
    app.update();
    assert!(!app.world().resource::<EditorState>().is_dirty(app.world().resource::<ActiveScenario>()));
    app.world_mut().resource_mut::<ActiveScenario>().params.seed = 11;
    app.world_mut().resource_mut::<ActiveScenario>().params.max_iters = 12_345;
    assert!(app.world().resource::<EditorState>().is_dirty(app.world().resource::<ActiveScenario>()));
    let path = tmp("nested/dir/edited.toml");
    std::fs::create_dir_all(path.parent().unwrap()).unwrap();
    app.world_mut().write_message(EditorRequest::SaveScenario(path.clone()));
    app.update();
    let ed = app.world().resource::<EditorState>();
    assert!(ed.note.as_ref().is_some_and(|n| !n.error), "{:?}", ed.note);
    assert!(!ed.is_dirty(app.world().resource::<ActiveScenario>()));
    let text = std::fs::read_to_string(&path).unwrap();
    assert!(text.contains("cloud = \"../"), "relative cloud path: {text}");
    // Loaded back: equal, with the cloud resolved to the real file.
    let back = Scenario::load(&path).unwrap();
    let mut expect = app.world().resource::<ActiveScenario>().0.clone();
    expect.cloud = std::path::absolute(assets().join("clouds/delft_ahn3_1.laz")).unwrap();
    assert_eq!(back.cloud.canonicalize().unwrap(), expect.cloud.canonicalize().unwrap());
    expect.cloud = back.cloud.clone();
    assert_eq!(back, expect);
    // Saved again elsewhere and reloaded: still the same.
    let again = tmp("other.toml");
    back.save(&again, &assets()).unwrap();
    assert_eq!(Scenario::load(&again).unwrap().params, back.params);
    // Opened through the editor: current, not dirty, and a plan is asked for.
    let mut app2 = app_with(Scenario { plan_on_load: false, ..Scenario::default_delft() });
    app2.update();
    app2.world_mut().write_message(EditorRequest::OpenScenario(path.clone()));
    app2.update();
    assert_eq!(app2.world().resource::<ActiveScenario>().params.max_iters, 12_345);
    assert!(!app2.world().resource::<EditorState>().is_dirty(app2.world().resource::<ActiveScenario>()));
    // A 2D scenario saved by the editor runs from another working directory.
    let map = Scenario::load(&assets().join("scenarios/map1.toml")).unwrap();
    let saved = tmp("map1-saved.toml");
    map.save(&saved, &assets()).unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_bto-sim"))
        .current_dir("/")
        .args(["headless"])
        .arg(&saved)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    // A bad file is an error message, not a crash.
    app2.world_mut().write_message(EditorRequest::OpenScenario(tmp("missing.toml")));
    app2.update();
    let n = app2.world().resource::<EditorState>().note.clone().unwrap();
    assert!(n.error && n.text.contains("missing.toml"), "{n:?}");
}

/// A refused plan says which field is wrong: a start inside a building.
#[test]
fn a_refused_plan_points_at_the_start() {
    let mut app = app_with(Scenario { plan_on_load: false, ..Scenario::default_delft() });
    tick_until(&mut app, 4000, cloud_ready);
    let s = app.world().resource::<PlanningScene>();
    let (scene, cloud) = (s.scene.clone().unwrap(), s.cloud.clone().unwrap());
    let b = scene.world.columns();
    let solid = (0..b.solid.len()).find(|&i| b.solid[i]).unwrap();
    let (cx, cy) = (solid % b.nx, solid / b.nx);
    let local = Point::new(b.origin[0] + (cx as f64 + 0.5) * b.cell, b.origin[1] + (cy as f64 + 0.5) * b.cell, 1.0);
    let file = cloud.to_file(&local);
    app.world_mut().resource_mut::<ActiveScenario>().start = [file.x, file.y, file.z];
    let why = placement(app.world(), [file.x, file.y, file.z]);
    assert!(why.is_some(), "flagged before planning");
    app.world_mut().write_message(PlanRequest);
    tick_until(&mut app, 4000, |w| matches!(w.resource::<PlanState>().status, PlanStatus::Failed(_)));
    let PlanStatus::Failed(f) = &app.world().resource::<PlanState>().status else { unreachable!() };
    assert_eq!(f.kind, FailureKind::Start, "{f:?}");
    assert!(f.message.contains("start"), "{}", f.message);
}

/// Opening another cloud from the panel (or by dropping it) gives it its
/// own plannable mission; a missing file or a wrong type is an error.
#[test]
fn opening_a_different_cloud_gives_a_plannable_default_mission() {
    let mut app = app_with(Scenario::default_delft());
    app.update();
    let field = app.world().resource::<EditorState>().cloud_path.clone();
    assert!(field.ends_with("delft_ahn3_1.laz"), "the cloud field shows the loaded cloud: '{field}'");
    app.world_mut().write_message(EditorRequest::OpenCloud(assets().join("clouds")));
    app.update();
    let n = app.world().resource::<EditorState>().note.clone().unwrap();
    assert!(n.error && n.text.contains("folder"), "{n:?}");
    app.world_mut().write_message(EditorRequest::OpenCloud(assets().join("clouds/nope.laz")));
    app.world_mut().write_message(EditorRequest::OpenCloud(assets().join("scenarios/map1.toml")));
    app.update();
    let n = app.world().resource::<EditorState>().note.clone().unwrap();
    assert!(n.error, "{n:?}");
    app.world_mut().write_message(EditorRequest::OpenCloud(assets().join("clouds/delft_ahn3_2.laz")));
    app.update();
    assert!(app.world().resource::<AutoMission>().pending);
    assert_eq!(app.world().resource::<ActiveScenario>().params.max_altitude, None, "no ceiling");
    tick_until(&mut app, 6000, |w| {
        let p = w.resource::<PlanState>();
        p.outcome.as_ref().is_some_and(|o| o.scenario.cloud.ends_with("delft_ahn3_2.laz"))
    });
    let plan = app.world().resource::<PlanState>();
    assert_eq!(plan.status, PlanStatus::Done);
    let s = app.world().resource::<ActiveScenario>();
    assert!(s.start[0] > 85000.0 && s.goal[0] > 85000.0, "{:?} {:?}", s.start, s.goal);
    let ed = app.world().resource::<EditorState>();
    assert_eq!(ed.recent.first().unwrap().file_name().unwrap(), "delft_ahn3_2.laz");
    // Opening, and the start and goal it placed, are not unsaved edits.
    assert!(!ed.is_dirty(s), "opening a cloud marked the scenario unsaved");
}

/// A click ray becomes a start above the surface for the quadrotor and on
/// the ground for the rover, and that start is usable.
#[test]
fn a_click_on_the_cloud_places_a_usable_start() {
    let mut app = app_with(Scenario { plan_on_load: false, ..Scenario::default_delft() });
    tick_until(&mut app, 4000, cloud_ready);
    let s = app.world().resource::<PlanningScene>();
    let (scene, cloud) = (s.scene.clone().unwrap(), s.cloud.clone().unwrap());
    let start = cloud.to_local(&Scenario::default_delft().start_point());
    // Looking down at the street from 60 m, slightly oblique.
    let eye = Point::new(start.x - 5.0, start.y, 60.0);
    let hit = scene.surface.ray_hit(&eye, &(Point::new(start.x, start.y, 0.0) - eye), 1000.0).unwrap();
    assert!((hit.x - start.x).abs() < 1.0 && (hit.y - start.y).abs() < 0.1, "{hit:?}");
    let quad = placement_from_hit(app.world().resource::<LoadedCloud>(), s, &hit, VehicleKind::Quadrotor, 3.0).unwrap();
    assert!((quad[2] - cloud.to_file(&hit).z - 3.0).abs() < 1e-9);
    assert_eq!(placement(app.world(), quad), None, "{quad:?}");
    let rover = placement_from_hit(app.world().resource::<LoadedCloud>(), s, &hit, VehicleKind::Rover, 3.0).unwrap();
    let ground = scene.surface.ground_at(hit.x, hit.y) + cloud.origin[2];
    assert!((rover[2] - ground).abs() < 1e-9);
}

/// The check button runs the CLI's headless runner on the edited scenario:
/// the same verdict as `bto-sim headless` on the same file.
#[test]
fn the_headless_check_gives_the_cli_verdict() {
    let path = assets().join("scenarios/map2.toml");
    let scenario = Scenario::load(&path).unwrap();
    let mut app = app_with(Scenario { plan_on_load: false, ..scenario });
    app.update();
    app.world_mut().resource_mut::<EditorState>().check_program = Some(env!("CARGO_BIN_EXE_bto-sim").into());
    app.world_mut().write_message(EditorRequest::RunCheck);
    tick_until(&mut app, 20_000, |w| matches!(w.resource::<EditorState>().check, CheckState::Done(_)));
    let CheckState::Done(r) = &app.world().resource::<EditorState>().check else { unreachable!() };
    let json = tmp("check.json");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_bto-sim"))
        .args(["headless"])
        .arg(&path)
        .arg("--report")
        .arg(&json)
        .output()
        .unwrap();
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let cli = &v["scenarios"][0];
    assert_eq!(out.status.code(), Some(if r.passed { 0 } else { 1 }));
    assert_eq!(cli["passed"].as_bool().unwrap(), r.passed);
    assert_eq!(cli["fail_reason"].as_str().unwrap(), r.fail_reason.as_str());
    let lengths = |s: &serde_json::Value| {
        s["planning"]["stages"].as_array().unwrap().iter().map(|x| x["length"].as_f64().unwrap()).collect::<Vec<_>>()
    };
    let mine = serde_json::to_value(r.as_ref()).unwrap();
    assert_eq!(lengths(cli), lengths(&mine));
}

/// A check whose runner cannot be started says so in the panel's note,
/// and the app goes on.
#[test]
fn a_check_that_cannot_run_says_why() {
    let mut app =
        app_with(Scenario { plan_on_load: false, ..Scenario::load(&assets().join("scenarios/map2.toml")).unwrap() });
    app.update();
    let missing = tmp("no-such-program");
    app.world_mut().resource_mut::<EditorState>().check_program = Some(missing.clone());
    app.world_mut().write_message(EditorRequest::RunCheck);
    tick_until(&mut app, 20_000, |w| w.resource::<EditorState>().note.as_ref().is_some_and(|n| n.error));
    let st = app.world().resource::<EditorState>();
    assert!(matches!(st.check, CheckState::Idle));
    let note = &st.note.as_ref().unwrap().text;
    assert!(note.contains("no-such-program"), "{note}");
}

/// The live trees copy only what changed: new nodes, and rewired parents.
#[test]
fn live_trees_copy_only_what_changed() {
    let mut tree = Tree::new(Point::new(0.0, 0.0, 0.0));
    for i in 1..50 {
        tree.push(Point::new(i as f64, 0.0, 0.0), i - 1);
    }
    let mut view = TreeView::default();
    assert_eq!(view.sync(&tree), Some(0));
    assert_eq!(view.sync(&tree), None, "nothing changed");
    tree.push(Point::new(50.0, 1.0, 0.0), 10);
    assert_eq!(view.sync(&tree), Some(50), "only the new node");
    tree.parents[20] = Some(5); // a rewiring
    assert_eq!(view.sync(&tree), Some(20));
    assert_eq!(view.nodes, tree.nodes);
    assert_eq!(view.parents, tree.parents);
    // Another search: copied anew.
    let other = Tree::new(Point::new(9.0, 9.0, 9.0));
    assert_eq!(view.sync(&other), Some(0));
    assert_eq!(view.nodes, other.nodes);
}

/// A plan refused after a flight started takes the flight with it: no
/// vehicle flies a path that is no longer on screen.
#[test]
fn a_refused_replan_stops_the_flight_of_the_old_plan() {
    let mut scenario = Scenario::default_delft();
    scenario.simulate_on_plan = true;
    let mut app = bto_sim::app::build_app(scenario, &assets(), bto_sim::app::AppMode::Headless { steps_per_update: 1 });
    tick_until(&mut app, 6000, |w| w.resource::<bto_sim::app::sim::vehicle::SimState>().mission.is_some());
    // The start moved outside the cloud, then planned: refused.
    app.world_mut().resource_mut::<ActiveScenario>().start = [80_000.0, 447_500.0, 4.5];
    app.world_mut().write_message(PlanRequest);
    tick_until(&mut app, 4000, |w| matches!(w.resource::<PlanState>().status, PlanStatus::Failed(_)));
    app.update();
    app.update();
    let sim = app.world().resource::<bto_sim::app::sim::vehicle::SimState>();
    assert!(sim.mission.is_none(), "the old flight goes on: {:?}", sim.status);
}

/// A 2D map opens in the app like a cloud: drawn as its obstacle pixels,
/// planned on its occupancy grid with the CLI's parameters (same stages as
/// `bto-sim plan` on the map), placements checked against the grid.
#[test]
fn a_2d_map_opens_and_plans_as_the_cli_does() {
    let scenario = Scenario::load(&assets().join("scenarios/map1.toml")).unwrap();
    let mut app = app_with(scenario);
    tick_until(&mut app, 4000, |w| w.resource::<PlanState>().outcome.is_some());
    let plan = app.world().resource::<PlanState>();
    assert_eq!(plan.status, PlanStatus::Done);
    let o = plan.outcome.as_ref().unwrap();
    let args = ["--map", "assets/maps2d/map1.bmp", "--start", "10,10", "--goal", "490,490", "--step", "20"];
    let v = cli_plan(&args, "map1.json");
    let mine: Vec<f64> = o.result.stages.iter().map(|s| s.length).collect();
    assert_same_lengths(&stage_lengths(&v), &mine, "map1");
    let clouds = app.world().resource::<LoadedCloud>();
    let grid = clouds.grid.clone().expect("the map's grid");
    assert!(clouds.cloud.as_ref().unwrap().len() > 1000, "obstacle pixels drawn");
    // A pixel inside an obstacle is flagged; the map's own start is fine.
    let (w, h) = (grid.width(), grid.height());
    let blocked = (0..w * h).find(|&i| grid.cell_blocked((i % w) as i64, (i / w) as i64)).unwrap();
    let inside = [(blocked % w) as f64 + 0.5, (blocked / w) as f64 + 0.5, 0.0];
    assert!(placement(app.world(), inside).is_some());
    assert_eq!(placement(app.world(), [10.0, 10.0, 0.0]), None);
    // No vehicle flies a map.
    assert!(app.world().resource::<bto_sim::app::sim::vehicle::SimState>().mission.is_none());
    // Opened from the editor: the map replaces the cloud, without a vehicle.
    let mut app = app_with(Scenario { plan_on_load: false, ..Scenario::default_delft() });
    app.update();
    app.world_mut().write_message(EditorRequest::OpenCloud(assets().join("maps2d/map3.bmp")));
    tick_until(&mut app, 4000, |w| w.resource::<LoadedCloud>().grid.is_some());
    assert_eq!(app.world().resource::<ActiveScenario>().vehicle.kind, VehicleKind::None);
}

/// The panel's Export writes the last plan's mission with the scenario's
/// coordinate system; without a plan it says what to do.
#[test]
fn the_panel_exports_the_last_plan() {
    let mut app = app_with(Scenario { plan_on_load: false, ..Scenario::default_delft() });
    app.update();
    let file = tmp("panel.plan");
    app.world_mut().write_message(EditorRequest::ExportMission(file.clone()));
    app.update();
    let note = app.world().resource::<EditorState>().note.clone().unwrap();
    assert!(note.error && note.text.contains("plan first"), "{note:?}");
    app.world_mut().write_message(bto_sim::app::sim::planning::PlanRequest);
    tick_until(&mut app, 4000, |w| w.resource::<PlanState>().outcome.is_some());
    app.world_mut().write_message(EditorRequest::ExportMission(file.clone()));
    app.update();
    let note = app.world().resource::<EditorState>().note.clone().unwrap();
    assert!(!note.error, "{note:?}");
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&file).unwrap()).unwrap();
    assert_eq!(v["fileType"], "Plan");
}
