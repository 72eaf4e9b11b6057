//! The headless plugin group with real cloud assets: planning through the
//! same messages the UI sends, cancel mid-search, and load failures.

use std::path::PathBuf;

use bevy::ecs::schedule::{LogLevel, ScheduleBuildSettings, ScheduleLabel};
use bevy::prelude::*;

use bto_core::world::Invalid;
use bto_core::{CollisionWorld, Point, StageName};
use bto_sim::app::sim::cloud::{
    CloudStatus, LoadedCloud, PlacementProblem, PlanningScene, SceneBuildStarted, SceneReady,
};
use bto_sim::app::sim::planning::{CancelPlan, PlanRequest, PlanState, PlanStatus};
use bto_sim::app::sim::scenario::ActiveScenario;
use bto_sim::app::{AppMode, build_app};
use bto_sim::mission::scenario::{Scenario, ScenarioParams};

mod common;
use common::*;

#[test]
fn plan_request_on_the_real_delft_cloud_gives_four_collision_free_stages() {
    let scenario = Scenario { plan_on_load: false, ..Scenario::default_delft() };
    let mut app = app_with(scenario);
    tick_until(&mut app, 4000, cloud_ready);
    app.world_mut().write_message(PlanRequest);
    tick_until(&mut app, 4000, |w| w.resource::<PlanState>().outcome.is_some());
    let plan = app.world().resource::<PlanState>();
    assert_eq!(plan.status, PlanStatus::Done);
    let o = plan.outcome.as_ref().unwrap();
    assert!(o.result.plan.start_tree.len() > 1 && o.result.plan.goal_tree.len() > 1, "both trees grew");
    let names: Vec<StageName> = o.result.stages.iter().map(|s| s.name).collect();
    assert_eq!(names, StageName::ALL);
    let smooth = o.result.stage(StageName::Smoothed).unwrap();
    assert!(o.scene.world.path_free(&smooth.points), "smoothed path collides");
    // Endpoints are the scenario's, in file coordinates.
    let cloud = app.world().resource::<LoadedCloud>().cloud.clone().unwrap();
    let end = cloud.to_file(smooth.points.last().unwrap());
    assert!((end - Point::from(Scenario::default_delft().goal)).norm() < 1e-6);
    // The live trees the UI draws are the final trees.
    let trees = app.world().resource::<bto_sim::app::sim::planning::LiveTrees>();
    assert_eq!(trees.start.len(), o.result.plan.start_tree.len());
}

/// A ground plane and a closed box around the goal: no path exists.
fn enclosed_goal_cloud() -> PathBuf {
    let mut pts = Vec::new();
    for i in 0..120 {
        for j in 0..120 {
            pts.push(Point::new(i as f64 * 0.5, j as f64 * 0.5, 0.0));
        }
    }
    let (c, h, s) = (Point::new(30.0, 30.0, 5.0), 3.0, 0.3);
    let n = (2.0 * h / s) as i32;
    for a in 0..=n {
        for b in 0..=n {
            let (u, v) = (-h + a as f64 * s, -h + b as f64 * s);
            for p in [
                Point::new(-h, u, v),
                Point::new(h, u, v),
                Point::new(u, -h, v),
                Point::new(u, h, v),
                Point::new(u, v, -h),
                Point::new(u, v, h),
            ] {
                pts.push(c + p);
            }
        }
    }
    // One file per call: tests run in parallel.
    static N: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let k = N.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let path = std::env::temp_dir().join(format!("bto-sim-enclosed-{}-{k}.las", std::process::id()));
    bto_core::cloud::write_las_points(&path, &pts, [10_000.0, 20_000.0, 0.0], None, None).unwrap();
    path
}

/// Start outside the box, goal inside: the search runs until stopped.
fn hopeless_scenario() -> Scenario {
    Scenario {
        cloud: enclosed_goal_cloud(),
        start: [10_005.0, 20_005.0, 5.0],
        goal: [10_030.0, 20_030.0, 5.0],
        plan_on_load: true,
        params: ScenarioParams {
            safe_distance: Some(0.6),
            step: Some(1.0),
            obstacles: bto_core::scene::ObstacleChoice::Points,
            max_iters: usize::MAX,
            time_limit: 600.0,
            ..Default::default()
        },
        ..Scenario::default_delft()
    }
}

#[test]
fn cancel_stops_a_hopeless_search_within_a_few_frames() {
    let mut app = app_with(hopeless_scenario());
    tick_until(&mut app, 4000, |w| w.resource::<PlanState>().status == PlanStatus::Running);
    // Let it search for a while, trees streaming back.
    tick_until(&mut app, 4000, |w| w.resource::<bto_sim::app::sim::planning::LiveTrees>().iteration > 200);
    app.world_mut().write_message(CancelPlan);
    let frames = tick_until(&mut app, 200, |w| w.resource::<PlanState>().status == PlanStatus::Cancelled);
    assert!(frames <= 20, "cancel took {frames} frames");
    let o = app.world().resource::<PlanState>().outcome.clone().unwrap();
    assert!(!o.result.success());
    assert!(o.result.plan.start_tree.len() > 10, "the trees of the cancelled search are kept");
}

#[test]
fn a_new_request_replaces_the_running_search() {
    let mut app = app_with(hopeless_scenario());
    tick_until(&mut app, 4000, |w| w.resource::<PlanState>().status == PlanStatus::Running);
    // Move the goal outside the box and ask again: the old search is cancelled.
    app.world_mut().resource_mut::<ActiveScenario>().goal = [10_050.0, 20_050.0, 5.0];
    app.world_mut().write_message(PlanRequest);
    tick_until(&mut app, 4000, |w| w.resource::<PlanState>().status == PlanStatus::Done);
    let o = app.world().resource::<PlanState>().outcome.clone().unwrap();
    assert!(o.result.success());
}

#[test]
fn a_corrupt_cloud_file_fails_with_its_name_and_reason() {
    let path = std::env::temp_dir().join(format!("bto-sim-corrupt-{}.laz", std::process::id()));
    std::fs::write(&path, b"LASF but not really a point cloud").unwrap();
    let scenario = Scenario { cloud: path.clone(), ..Scenario::default_delft() };
    let mut app = app_with(scenario);
    tick_until(&mut app, 2000, |w| matches!(w.resource::<CloudStatus>(), CloudStatus::Failed(_)));
    let CloudStatus::Failed(msg) = app.world().resource::<CloudStatus>() else { unreachable!() };
    assert!(msg.contains("bto-sim-corrupt"), "{msg}");
}

/// `gui --cloud other.laz` on a real tile the built-in mission does not fit:
/// the app picks start and goal from that cloud (no ceiling, density step
/// and safe distance) and the first plan succeeds.
#[test]
fn another_real_cloud_gets_a_plannable_default_mission() {
    let mut scenario = Scenario::default_delft();
    scenario.cloud = assets().join("clouds/delft_ahn3_2.laz");
    scenario.params.max_altitude = None;
    scenario.simulate_on_plan = false;
    let mut app = bto_sim::app::build_app(scenario, &assets(), bto_sim::app::AppMode::Headless { steps_per_update: 1 });
    app.insert_resource(bto_sim::app::sim::cloud::AutoMission { pending: true, note: None });
    tick_until(&mut app, 4000, |w| w.resource::<PlanState>().outcome.is_some());
    let note = app.world().resource::<bto_sim::app::sim::cloud::AutoMission>().note.clone().unwrap();
    assert!(note.contains("default mission") && note.contains("start ("), "{note}");
    let plan = app.world().resource::<PlanState>();
    assert_eq!(plan.status, PlanStatus::Done, "{note}");
    let o = plan.outcome.as_ref().unwrap();
    assert!(o.result.success());
    // The mission lies in the new tile, not the built-in one.
    let s = app.world().resource::<ActiveScenario>();
    assert!(s.start[0] > 85000.0 && s.goal[0] > 85000.0, "{:?} {:?}", s.start, s.goal);
    assert!((s.start_point() - s.goal_point()).norm() > 100.0, "start and goal far apart");
}

/// The same scenario plans the same path in the app as `bto-sim plan` with
/// the equivalent flags: every stage's length and the iteration count agree
/// (for BTO-RRT and for a baseline, which neither optimises by default).
#[test]
fn the_app_and_the_cli_plan_the_same_path_for_the_same_scenario() {
    for planner in ["bto", "rrt-connect"] {
        let mut scenario = Scenario { plan_on_load: true, ..Scenario::default_delft() };
        if planner != "bto" {
            scenario.planner = bto_sim::mission::scenario::PlannerChoice::RrtConnect;
        }
        let mut app = app_with(scenario);
        tick_until(&mut app, 4000, |w| w.resource::<PlanState>().outcome.is_some());
        let plan = app.world().resource::<PlanState>();
        let o = plan.outcome.as_ref().unwrap();
        let args = [
            "--map",
            "assets/clouds/delft_ahn3_1.laz",
            "--start",
            "84958,447619,4.5",
            "--goal",
            "84960,447520,4.5",
            "--max-altitude",
            "8",
            "--headroom",
            "10",
            "--vehicle",
            "quadrotor",
            "--quiet",
            "--planner",
            planner,
        ];
        let v = cli_plan(&args, &format!("same-{planner}.json"));
        assert_eq!(v["iterations"].as_u64().unwrap() as usize, o.result.plan.iterations, "{planner}");
        let app: Vec<f64> = o.result.stages.iter().map(|s| s.length).collect();
        assert_same_lengths(&stage_lengths(&v), &app, planner);
    }
}

/// Dragging the vehicle-radius field changes it every frame: the old scene
/// is dropped at once (never shown as current), and the scene is rebuilt
/// once the value settles, not once per tick.
#[test]
fn a_setting_dragged_over_several_frames_rebuilds_the_scene_once() {
    let mut app = app_with(Scenario { plan_on_load: false, ..Scenario::default_delft() });
    // Count the builds started and the scenes made, from their messages.
    #[derive(Resource, Default)]
    struct Counts {
        started: usize,
        ready: usize,
    }
    fn count(mut c: ResMut<Counts>, mut s: MessageReader<SceneBuildStarted>, mut r: MessageReader<SceneReady>) {
        c.started += s.read().count();
        c.ready += r.read().count();
    }
    app.init_resource::<Counts>().add_systems(Update, count.after(bto_sim::app::sets::SimSystems::Load));
    tick_until(&mut app, 4000, cloud_ready);
    let (builds, before) = (app.world().resource::<Counts>().started, app.world().resource::<Counts>().ready);
    assert_eq!((builds, before), (1, 1), "the first scene");
    for k in 1..=8 {
        app.world_mut().resource_mut::<ActiveScenario>().params.vehicle_radius = 0.01 * k as f64;
        app.update();
        let s = app.world().resource::<PlanningScene>();
        assert!(s.scene.is_none(), "a scene of old settings is still current after tick {k}");
    }
    // A plan asked for now waits for the new scene.
    app.world_mut().write_message(PlanRequest);
    tick_until(&mut app, 4000, |w| w.resource::<PlanState>().outcome.is_some());
    let c = app.world().resource::<Counts>();
    assert_eq!(c.started, builds + 1, "one build started, not one per tick");
    assert_eq!(c.ready, before + 1);
    let o = app.world().resource::<PlanState>().outcome.as_ref().unwrap();
    let scene = app.world().resource::<PlanningScene>().scene.as_ref().unwrap();
    assert!(std::sync::Arc::ptr_eq(&o.scene, scene), "the plan used the new scene");
}

/// The panel flags an unusable start or goal with its reason before any
/// planning: inside a building, outside the cloud, above the ceiling.
#[test]
fn invalid_placements_are_flagged_with_their_reason() {
    let mut app = app_with(Scenario { plan_on_load: false, ..Scenario::default_delft() });
    tick_until(&mut app, 4000, cloud_ready);
    let w = app.world();
    let ok = Scenario::default_delft();
    assert_eq!(placement(w, ok.start), None);
    assert_eq!(placement(w, ok.goal), None);
    let outside = placement(w, [80_000.0, 447_500.0, 4.5]).unwrap();
    assert_eq!(outside, PlacementProblem::Invalid(Invalid::OutsideCloud));
    let above = placement(w, [84_958.0, 447_619.0, 9.0]).unwrap();
    assert!(matches!(above, PlacementProblem::AboveCeiling { top } if (top - 8.0).abs() < 1e-9), "{above:?}");
    // Low inside a roofed block: a solid building column or the safe distance.
    let s = w.resource::<PlanningScene>();
    let scene = s.scene.as_ref().unwrap();
    let cloud = s.cloud.as_ref().unwrap();
    let b = scene.world.columns();
    let solid = (0..b.solid.len()).find(|&i| b.solid[i]).unwrap();
    let (cx, cy) = (solid % b.nx, solid / b.nx);
    let local = Point::new(b.origin[0] + (cx as f64 + 0.5) * b.cell, b.origin[1] + (cy as f64 + 0.5) * b.cell, 1.0);
    let file = cloud.to_file(&local);
    let inside = placement(w, [file.x, file.y, file.z]).unwrap();
    assert!(
        matches!(inside, PlacementProblem::Invalid(Invalid::InsideBuilding { .. } | Invalid::TooClose { .. })),
        "{inside:?}"
    );
}

/// The headless app's schedules (ours, rapier's and Bevy's systems in the
/// update and fixed-update schedules) have no ambiguities: every pair of
/// systems that touch the same data in conflicting ways is ordered.
#[test]
fn the_headless_schedules_have_no_ambiguities() {
    let assets = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets");
    let mut app = build_app(Scenario::default_delft(), &assets, AppMode::Headless { steps_per_update: 1 });
    let settings = ScheduleBuildSettings { ambiguity_detection: LogLevel::Error, ..default() };
    let labels = [
        PreUpdate.intern(),
        Update.intern(),
        PostUpdate.intern(),
        FixedPreUpdate.intern(),
        FixedUpdate.intern(),
        FixedPostUpdate.intern(),
    ];
    for label in labels {
        app.edit_schedule(label, |s| {
            s.set_build_settings(settings.clone());
        });
    }
    // Building a schedule with an ambiguity is an error: the update panics
    // naming the conflicting systems and what they both touch.
    for _ in 0..3 {
        app.update();
    }
}

#[derive(Resource, Default)]
struct Counter(u32);

fn bump(mut c: ResMut<Counter>) {
    c.0 += 1;
}

fn double(mut c: ResMut<Counter>) {
    c.0 *= 2;
}

/// The check can fail: two unordered systems writing one resource (the
/// fixed schedule runs in these updates too).
fn with_ambiguity(label: impl ScheduleLabel + Clone) {
    let assets = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets");
    let mut app = build_app(Scenario::default_delft(), &assets, AppMode::Headless { steps_per_update: 1 });
    app.init_resource::<Counter>().add_systems(label.clone(), (bump, double));
    app.edit_schedule(label, |s| {
        s.set_build_settings(ScheduleBuildSettings { ambiguity_detection: LogLevel::Error, ..default() });
    });
    for _ in 0..3 {
        app.update();
    }
}

#[test]
#[should_panic(expected = "conflicting data access")]
fn an_ambiguity_in_update_is_caught() {
    with_ambiguity(Update);
}

#[test]
#[should_panic(expected = "conflicting data access")]
fn an_ambiguity_in_fixed_update_is_caught() {
    with_ambiguity(FixedUpdate);
}

/// A COPC city in the app: the corridor is read first and planned in; the
/// display then reads the rest of the file at a coarse level of detail,
/// without the corridor's points, in the same frame. Moving the start
/// inside the corridor keeps it; moving it out reads a new one.
#[test]
fn the_app_reads_a_copc_corridor_first_and_the_surroundings_for_display() {
    use bto_core::cloud::city::{CityParams, generate};
    use bto_core::cloud::copc::{CopcWriteOptions, write_copc};
    use bto_sim::app::view::surroundings::{DISPLAY_POINTS, Surroundings, SurroundingsPlugin};
    let p = CityParams { size: [700.0, 700.0], spacing: 0.8, seed: 4, facade_spacing: None, ..Default::default() };
    let (city, _) = generate(&p);
    let path = tmp("app_city.copc.laz");
    write_copc(&path, &city, &CopcWriteOptions { offset: Some(city.origin), ..Default::default() }).unwrap();
    let o = city.origin;
    let scenario = Scenario {
        cloud: path.clone(),
        start: [o[0] + 40.0, o[1] + 40.0, 45.0],
        goal: [o[0] + 640.0, o[1] + 640.0, 45.0],
        plan_on_load: true,
        params: ScenarioParams::default(),
        crs: None,
        ..Scenario::default_delft()
    };
    let caches = bto_sim::app::sim::caches::CloudCaches::default();
    let mut scenario_planned = scenario.clone();
    scenario_planned.simulate_on_plan = false;
    let mode = AppMode::Headless { steps_per_update: 1 };
    let mut app =
        bto_sim::app::build_app_in(scenario_planned.clone(), Default::default(), caches.clone(), &assets(), mode);
    app.add_plugins(SurroundingsPlugin);
    tick_until(&mut app, 20_000, |w| w.resource::<PlanState>().outcome.is_some());
    let w = app.world();
    assert_eq!(w.resource::<PlanState>().status, PlanStatus::Done);
    let loaded = w.resource::<LoadedCloud>();
    let read = loaded.read.clone().expect("read by corridor");
    let corridor = read.region.corridor.unwrap();
    assert_eq!(corridor.radius, 80.0);
    let part = loaded.cloud.clone().unwrap();
    assert!(part.len() < city.len() / 2, "{} of {}", part.len(), city.len());
    assert!(read.stats.unwrap().points_decoded < city.len() as u64);
    let o2 = w.resource::<PlanState>().outcome.clone().unwrap();
    for q in &o2.result.stage(StageName::Smoothed).unwrap().points {
        let f = part.to_file(q);
        assert!(corridor.contains([f.x, f.y]), "the plan leaves the corridor at {f:?}");
    }
    // Another app with the same caches (a campaign's next run) reads the
    // corridor once: the very same cloud, and the same report.
    let mode = AppMode::Headless { steps_per_update: 1 };
    let mut again = bto_sim::app::build_app_in(scenario_planned, Default::default(), caches, &assets(), mode);
    tick_until(&mut again, 20_000, cloud_ready);
    let second = again.world().resource::<LoadedCloud>();
    assert!(std::sync::Arc::ptr_eq(second.cloud.as_ref().unwrap(), &part), "read once");
    assert_eq!(second.read.as_ref().unwrap().stats, read.stats);
    drop(again);
    tick_until(&mut app, 20_000, |w| w.resource::<Surroundings>().cloud.is_some());
    let around = app.world().resource::<Surroundings>().cloud.clone().unwrap();
    assert!(around.len() as u64 <= DISPLAY_POINTS && !around.is_empty());
    assert_eq!(around.origin, part.origin, "one frame for both");
    let f = around.frame();
    assert!(
        around
            .points
            .iter()
            .all(|q| !read.region.contains(f.to_file(q.map(f64::from))[0], f.to_file(q.map(f64::from))[1]))
    );
    let (a, b) = (around.local_bounds(), city.local_bounds());
    assert!(a.max[0] - a.min[0] > 0.9 * (b.max[0] - b.min[0]), "it surrounds: {a:?} in {b:?}");
    // The start moved along the line, inside the corridor: nothing reloads.
    app.world_mut().resource_mut::<ActiveScenario>().start = [o[0] + 100.0, o[1] + 100.0, 45.0];
    app.update();
    assert_eq!(app.world().resource::<LoadedCloud>().read.as_ref().map(|r| r.region), Some(read.region));
    assert_eq!(*app.world().resource::<CloudStatus>(), CloudStatus::Ready);
    // Out of it: a new corridor around the new line.
    app.world_mut().resource_mut::<ActiveScenario>().start = [o[0] + 640.0, o[1] + 40.0, 45.0];
    app.update();
    let now = app.world().resource::<LoadedCloud>().read.clone().unwrap();
    assert_eq!(now.region.corridor.unwrap().a, [o[0] + 640.0, o[1] + 40.0]);
    tick_until(&mut app, 20_000, cloud_ready);
}
