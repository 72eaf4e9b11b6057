//! Vehicles in the headless app (no renderer): plan, then fly or drive the
//! smoothed path in rapier, and check what the monitor saw.

mod common;

use std::path::PathBuf;
use std::sync::Arc;

use bevy::prelude::*;
use bevy_rapier3d::prelude::CollisionEvent;

use bto_core::cloud::city::{CityParams, generate};
use bto_core::plan::{PlanOutput, StopReason, Tree};
use bto_core::vehicle::{QuadParams, VehicleKind};
use bto_core::{PipelineResult, PlannerKind, Point, Stage, StageName};
use bto_sim::app::sim::cloud::{CloudStatus, PlanningScene};
use bto_sim::app::sim::planning::{PlanOutcome, PlanState, PlanStatus};
use bto_sim::app::sim::vehicle::{Run, SimEnd, SimStatus, SimulateRequest};
use bto_sim::app::sim::verdict::{Outcome, Verdict};
use bto_sim::app::{AppMode, build_app};
use bto_sim::mission::scenario::{FailReason, Scenario};
use common::{assets, run_to_end};

fn app(scenario: Scenario) -> App {
    build_app(scenario, &assets(), AppMode::Headless { steps_per_update: 16 })
}

/// Goal within 1 m, no collision, tracking error under `max_error`, rotor
/// commands inside their limits.
fn assert_clean_run(run: Run<'_>, max_error: f64) {
    let s = &run.flight.summary;
    assert_eq!(
        run.sim.status,
        SimStatus::Finished(SimEnd::ReachedGoal),
        "{s:?} collisions {:?}",
        run.flight.collisions
    );
    assert!(run.flight.collisions.is_empty(), "{:?}", run.flight.collisions);
    assert!(s.final_distance_to_goal_m < 1.0, "{s:?}");
    assert!(s.max_tracking_error_m < max_error, "max tracking error {} m", s.max_tracking_error_m);
    let q = QuadParams::default();
    if let (Some(lo), Some(hi)) = (s.rotor_min_rad_s, s.rotor_max_rad_s) {
        assert!(lo >= q.rotor_min && hi <= q.rotor_max, "rotor commands {lo}..{hi}");
    }
    assert!(s.min_clearance_m > 0.0);
    assert_eq!(run.flight.telemetry.len() as u64, run.flight.steps);
}

fn city_file(facades: bool) -> (PathBuf, bto_core::cloud::PointCloud, bto_core::cloud::city::CityLayout) {
    let p = CityParams { facade_spacing: facades.then_some(0.5), ..Default::default() };
    let (cloud, layout) = generate(&p);
    static N: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let k = N.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let path = std::env::temp_dir().join(format!("bto-run-vehicle-city-{}-{k}.las", std::process::id()));
    let pts: Vec<Point> = cloud.points.iter().map(|q| Point::new(q[0] as f64, q[1] as f64, q[2] as f64)).collect();
    bto_core::cloud::write_las_points(&path, &pts, cloud.origin, cloud.attributes.classification.as_deref(), None)
        .unwrap();
    (path, cloud, layout)
}

#[test]
fn quadrotor_flies_a_planned_path_across_a_generated_city() {
    let (path, cloud, layout) = city_file(false);
    // Street corner to street corner, across the tower block, at 20 m.
    let t = layout.tower;
    let a = cloud.to_file(&Point::new(t.min[0] - 6.0, t.min[1] - 6.0, 20.0));
    let b = cloud.to_file(&Point::new(t.max[0] + 6.0, t.max[1] + 6.0, 20.0));
    let mut s = Scenario { cloud: path, start: a.into(), goal: b.into(), ..Scenario::default_delft() };
    s.params.max_altitude = None;
    let mut app = app(s);
    let run = run_to_end(&mut app, 20_000);
    assert_clean_run(run, 0.3);
    // It went around or over the tower, never through it.
    let tower = |p: &Point| p.x > t.min[0] && p.x < t.max[0] && p.y > t.min[1] && p.y < t.max[1] && p.z < t.height;
    assert!(!run.flight.telemetry.iter().any(|s| tower(&s.position)));
}

#[test]
fn quadrotor_flies_the_default_street_level_delft_path() {
    let mut app = app(Scenario::default_delft());
    let run = run_to_end(&mut app, 20_000);
    assert_clean_run(run, 0.3);
    // Under the 8 m ceiling all the way.
    let ceiling = 8.0 - run.sim.mission.as_ref().unwrap().cloud.origin[2];
    assert!(run.flight.telemetry.iter().all(|s| s.position.z < ceiling + 0.3));
    // rapier's collision messages are cleared every frame, not kept.
    let messages = app.world().resource::<Messages<CollisionEvent>>();
    assert!(messages.len() < 100, "{} collision messages retained", messages.len());
    // The one verdict, as the headless runner reads it.
    let v = app.world().resource::<Verdict>().0.clone().expect("a verdict once the run ended");
    assert_eq!((v.outcome, v.passed, v.fail_reason), (Outcome::Pass, true, FailReason::Unspecified), "{v:?}");
}

#[test]
fn rover_drives_a_planned_street_path_on_a_delft_tile() {
    let mut s = Scenario::default_delft();
    s.vehicle.kind = VehicleKind::Rover;
    s.params.max_altitude = None;
    // Along the street from the square in the north-east, on the ground.
    s.start = [84964.4, 447598.9, 0.5];
    s.goal = [84960.0, 447520.0, -0.3];
    // The goal lies on the roundabout between kerbs: the route goes round
    // its island (as in the shipped delft_rover_street scenario).
    s.params.max_iters = 100_000;
    let mut app = app(s);
    let run = run_to_end(&mut app, 20_000);
    let st = &run.flight.summary;
    assert_eq!(run.sim.status, SimStatus::Finished(SimEnd::ReachedGoal), "{st:?} {:?}", run.flight.collisions);
    assert!(st.final_distance_to_goal_m < 1.5, "{st:?}"); // centre height above the ground point
    assert!(st.max_tracking_error_m < 0.5, "{st:?}");
    assert!(run.flight.collisions.is_empty());
    let kind = run.sim.mission.as_ref().unwrap().kind;
    assert_eq!(kind, VehicleKind::Rover);
}

/// A straight line through the tower at 20 m, as if planned.
#[test]
fn a_commanded_path_through_a_building_is_a_collision_at_the_facade() {
    let (path, cloud, layout) = city_file(false);
    let t = layout.tower;
    let y = (t.min[1] + t.max[1]) / 2.0;
    let a = Point::new(t.min[0] - 15.0, y, 20.0);
    let b = Point::new(t.max[0] + 15.0, y, 20.0);
    let mut s = Scenario {
        cloud: path,
        start: cloud.to_file(&a).into(),
        goal: cloud.to_file(&b).into(),
        ..Scenario::default_delft()
    };
    s.plan_on_load = false;
    s.params.max_altitude = None;
    let mut app = app(s);
    for _ in 0..4000 {
        app.update();
        if *app.world().resource::<CloudStatus>() == CloudStatus::Ready {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(2));
    }
    let clouds = app.world().resource::<PlanningScene>();
    let (scene, planning) = (clouds.scene.clone().unwrap(), clouds.cloud.clone().unwrap());
    let line: Vec<Point> = (0..=200).map(|i| a + (b - a) * (i as f64 / 200.0)).collect();
    let stage = |name| Stage { name, points: line.clone(), length: (b - a).norm(), time_ms: 0.0 };
    let result = PipelineResult {
        plan: PlanOutput {
            planner: PlannerKind::Bto,
            path: Some(line.clone()),
            start_tree: Tree::new(a),
            goal_tree: Tree::new(b),
            iterations: 0,
            stop: StopReason::Found,
        },
        stages: StageName::ALL.into_iter().map(stage).collect(),
        smoothed: None,
        smooth_error: None,
        total_time_ms: 0.0,
    };
    let app_scenario = app.world().resource::<bto_sim::app::sim::scenario::ActiveScenario>().0.clone();
    {
        let mut plan = app.world_mut().resource_mut::<PlanState>();
        let scenario = app_scenario.clone();
        plan.outcome = Some(Arc::new(PlanOutcome {
            scenario,
            result,
            scene,
            cloud: planning,
            ground: None,
            speeds: None,
            start: a,
            goal: b,
            notes: Vec::new(),
            params: Default::default(),
            elapsed: Default::default(),
        }));
        plan.status = PlanStatus::Done;
    }
    app.world_mut().write_message(SimulateRequest);
    let run = run_to_end(&mut app, 20_000);
    assert_eq!(run.sim.status, SimStatus::Finished(SimEnd::Collision));
    let c = &run.flight.collisions[0];
    let at = cloud.to_local(&Point::from(c.position));
    // At the west facade: within the rotor radius plus a margin of it.
    assert!((at.x - t.min[0]).abs() < 1.0, "collision at x = {} (facade at {})", at.x, t.min[0]);
    assert!((at.y - y).abs() < 0.5 && (at.z - 20.0).abs() < 0.5, "{at:?}");
    let v = app.world().resource::<Verdict>().0.clone().expect("a verdict once the run ended");
    assert_eq!((v.outcome, v.passed, v.fail_reason), (Outcome::Fail, false, FailReason::Collision), "{v:?}");
}

#[test]
fn the_run_state_changes_with_the_run_not_with_every_step() {
    use bto_sim::app::sim::vehicle::{Flight, SimState};
    let mut app = app(Scenario::load(&common::root().join("assets/scenarios/delft_street_level.toml")).unwrap());
    common::tick_until(&mut app, 20_000, |w| w.resource::<SimState>().status == SimStatus::Running);
    let state = app.world().resource_ref::<SimState>().last_changed();
    let flight = app.world().resource_ref::<Flight>().last_changed();
    for _ in 0..20 {
        app.update();
    }
    assert_eq!(app.world().resource::<SimState>().status, SimStatus::Running, "still flying");
    // Every step wrote the flight's record; the run's state stayed as it was.
    assert_eq!(app.world().resource_ref::<SimState>().last_changed(), state);
    assert_ne!(app.world().resource_ref::<Flight>().last_changed(), flight);
    run_to_end(&mut app, 20_000);
    assert_ne!(app.world().resource_ref::<SimState>().last_changed(), state, "the end is a change");
}
