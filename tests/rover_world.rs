//! One world for the rover: the physics, the clearance monitor and the
//! planner judge the same ground and obstacles. Generated yards (overlap
//! strips over sparse ground, grass, parked cars, a bank) are driven end to
//! end; the planning sweep finds no contact on them nor on any shipped
//! rover scenario; a deliberate obstacle on the path is still a collision,
//! named.

mod common;

use std::path::PathBuf;

use bevy::prelude::*;

use bto_core::Point;
use bto_core::cloud::yard::{Bank, YardParams, generate_yard};
use bto_core::vehicle::VehicleKind;
use bto_sim::app::sim::planning::{PlanState, PlanStatus};
use bto_sim::app::sim::vehicle::{CollisionKind, Run, SimEnd, SimState, SimStatus};
use bto_sim::app::{AppMode, build_app};
use bto_sim::mission::scenario::Scenario;

/// The yard as a classified LAS file, and its parameters.
fn yard_file(name: &str, p: &YardParams) -> PathBuf {
    let cloud = generate_yard(p);
    let path = common::tmp(&format!("{name}.las"));
    let pts: Vec<Point> = cloud.points.iter().map(|q| Point::new(q[0] as f64, q[1] as f64, q[2] as f64)).collect();
    bto_core::cloud::write_las_points(&path, &pts, cloud.origin, cloud.attributes.classification.as_deref(), None)
        .unwrap();
    path
}

/// A rover scenario on `cloud` from local yard `(x, y)` to `(x, y)`.
fn rover_scenario(cloud: PathBuf, p: &YardParams, from: [f64; 2], to: [f64; 2]) -> Scenario {
    let o = p.origin;
    let file = |q: [f64; 2]| [q[0] + o[0], q[1] + o[1], p.ground(q[0], q[1]) + o[2]];
    let mut s = Scenario { cloud, start: file(from), goal: file(to), ..Scenario::default_delft() };
    s.crs = None;
    s.vehicle.kind = VehicleKind::Rover;
    s.params.max_altitude = None;
    s.expect.sim_time_limit = 120.0;
    s
}

fn app(scenario: Scenario) -> App {
    build_app(scenario, &common::assets(), AppMode::Headless { steps_per_update: 240 })
}

/// Update until the simulation starts (the sweep is made then).
fn run_to_start(app: &mut App) -> Run<'_> {
    for _ in 0..40_000 {
        app.update();
        let w = app.world();
        let plan = w.resource::<PlanState>();
        assert!(!matches!(plan.status, PlanStatus::Failed(_) | PlanStatus::NoPath(_)), "{:?}", plan.status);
        if w.resource::<SimState>().status != SimStatus::Idle {
            return Run::of(app.world());
        }
        std::thread::sleep(std::time::Duration::from_millis(2));
    }
    panic!("the simulation did not start");
}

/// The sweep of a rover plan: made, and clean (the chassis rides above
/// the ground, in contact with nothing).
fn assert_clean_sweep(run: Run<'_>, what: &str) {
    let w = run.sim.sweep.as_ref().unwrap_or_else(|| panic!("{what}: no sweep"));
    assert!(w.poses > 10, "{what}: {w:?}");
    assert!(w.contacts.is_empty(), "{what}: {:?}", w.contacts);
    // The heightfield is measured (a ride height of about 0.18 m).
    assert!(w.min_ground_gap_m > 0.03 && w.min_ground_gap_m < 0.3, "{what}: {w:?}");
    assert!(w.min_footprint_clearance_m > 0.0 && w.min_clearance_m > 0.0, "{what}: {w:?}");
}

/// The run reached the goal (its summary and collisions otherwise).
fn assert_reached(run: Run<'_>) {
    let end = SimStatus::Finished(SimEnd::ReachedGoal);
    assert_eq!(run.sim.status, end, "{:?} {:?}", run.flight.summary, run.flight.collisions);
}

#[test]
fn a_yard_of_overlap_returns_grass_and_parked_cars_is_driven_without_contact() {
    let p = YardParams::default();
    let mut a = app(rover_scenario(yard_file("yard", &p), &p, [4.0, 15.0], [56.0, 15.0]));
    let run = common::run_to_end(&mut a, 40_000);
    assert_reached(run);
    assert!(run.flight.collisions.is_empty(), "{:?}", run.flight.collisions);
    assert_clean_sweep(run, "yard");
    // It went round the cars, and the monitor measured to them.
    let s = &run.flight.summary;
    assert!(s.min_clearance_m > 0.0 && s.min_clearance_m < 1.5, "{s:?}");
    let m = run.sim.mission.as_ref().unwrap();
    let cars = &p.cars;
    let passed = run.flight.telemetry.iter().all(|t| {
        let q = m.cloud.to_file(&t.position);
        let (x, y) = (q.x - p.origin[0], q.y - p.origin[1]);
        cars.iter().all(|c| (x - c.centre[0]).abs() > c.size[0] / 2.0 || (y - c.centre[1]).abs() > c.size[1] / 2.0)
    });
    assert!(passed, "the rover's centre never entered a car");
}

#[test]
fn a_goal_at_the_foot_of_a_25_percent_bank_is_moved_off_it_and_reached() {
    let p = YardParams { cars: Vec::new(), bank: Some(Bank { x0: 40.0, x1: 46.0, grade: 0.25 }), ..Default::default() };
    let mut a = app(rover_scenario(yard_file("bank", &p), &p, [10.0, 15.0], [40.1, 15.0]));
    let run = common::run_to_end(&mut a, 40_000);
    assert_reached(run);
    let plan = a.world().resource::<PlanState>();
    let notes = &plan.outcome.as_ref().unwrap().notes;
    assert!(notes.iter().any(|n| n.contains("goal") && n.contains("moved")), "{notes:?}");
    let run = Run::of(a.world());
    let m = run.sim.mission.as_ref().unwrap();
    let g = m.ground.as_ref().unwrap();
    assert!(g.why_not_stoppable(&m.goal).is_none(), "it stops on ground it can stop on");
    assert!(run.flight.collisions.is_empty());
    assert_clean_sweep(run, "bank");
}

#[test]
fn a_crate_the_scan_lacks_on_the_path_is_a_collision_by_its_name() {
    let p = YardParams { cars: Vec::new(), ..Default::default() };
    let mut s = rover_scenario(yard_file("crate", &p), &p, [4.0, 15.0], [40.0, 15.0]);
    let o = p.origin;
    let toml = format!(
        "name = \"crate\"\nshape = \"box\"\ncenter = [{}, {}, 0.4]\nsize = [1.0, 2.0, 0.8]\nknown = false\n",
        20.0 + o[0],
        15.0 + o[1]
    );
    s.obstacles = vec![toml::from_str(&toml).unwrap()];
    let mut a = app(s);
    let run = common::run_to_end(&mut a, 40_000);
    assert_eq!(run.sim.status, SimStatus::Finished(SimEnd::Collision), "{:?}", run.flight.summary);
    let c = &run.flight.collisions[0];
    assert_eq!(c.with_name(), "crate", "{c:?}");
    let x = c.position[0] - o[0];
    assert!((x - 19.1).abs() < 0.8, "at the crate's face: {c:?}");
}

#[test]
fn a_commanded_drive_through_a_parked_car_is_a_collision_with_an_obstacle_voxel() {
    use bto_sim::app::sim::planning::PlanOutcome;
    use std::sync::Arc;
    let p = YardParams {
        cars: vec![bto_core::cloud::yard::Car { centre: [20.0, 15.0], size: [4.4, 1.8, 1.5] }],
        ..Default::default()
    };
    let mut a = app(rover_scenario(yard_file("car", &p), &p, [4.0, 10.0], [56.0, 10.0]));
    // Plan round nothing, then drive the straight line through the car.
    run_to_start(&mut a);
    let (outcome, grid) = {
        let plan = a.world().resource::<PlanState>();
        let o = plan.outcome.clone().unwrap();
        let g = o.ground.clone().unwrap();
        (o, g)
    };
    let local = |x: f64, y: f64| {
        let q = outcome.cloud.to_local(&Point::new(x + p.origin[0], y + p.origin[1], 0.0));
        Point::new(q.x, q.y, grid.ground_at(q.x, q.y))
    };
    let line: Vec<Point> = (0..=300).map(|i| local(4.0 + 52.0 * i as f64 / 300.0, 15.0)).collect();
    let mut result = outcome.result.clone();
    for st in &mut result.stages {
        st.points = line.clone();
        st.length = 52.0;
    }
    let forced = PlanOutcome {
        scenario: outcome.scenario.clone(),
        result,
        scene: outcome.scene.clone(),
        cloud: outcome.cloud.clone(),
        ground: outcome.ground.clone(),
        speeds: None,
        start: line[0],
        goal: line[300],
        notes: Vec::new(),
        params: outcome.params.clone(),
        elapsed: outcome.elapsed,
    };
    {
        let mut plan = a.world_mut().resource_mut::<PlanState>();
        plan.outcome = Some(Arc::new(forced));
        plan.status = PlanStatus::Done;
    }
    a.world_mut().write_message(bto_sim::app::sim::vehicle::SimulateRequest);
    let run = common::run_to_end(&mut a, 40_000);
    assert_eq!(run.sim.status, SimStatus::Finished(SimEnd::Collision), "{:?}", run.flight.summary);
    let c = &run.flight.collisions[0];
    assert_eq!(c.with_name(), "obstacle voxel", "{c:?}");
    assert!(matches!(c.kind, CollisionKind::Clearance | CollisionKind::Contact));
    let x = c.position[0] - p.origin[0];
    assert!((x - (20.0 - 2.2 - 0.4)).abs() < 0.6, "at the car's rear: {c:?}");
    // The sweep saw it coming: a planning defect, named.
    let w = run.sim.sweep.as_ref().unwrap();
    assert!(w.contacts.iter().any(|k| k.with == "obstacle voxel"), "{w:?}");
}

#[test]
fn the_sweep_finds_no_contact_on_any_shipped_rover_scenario() {
    let dir = common::assets().join("scenarios");
    let mut checked = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_none_or(|e| e != "toml") {
            continue;
        }
        let s = Scenario::load(&path).unwrap();
        if s.vehicle.kind != VehicleKind::Rover || s.expect.outcome != bto_sim::mission::scenario::ExpectOutcome::Pass {
            continue;
        }
        let mut a = app(s);
        let run = run_to_start(&mut a);
        assert_clean_sweep(run, &path.display().to_string());
        checked += 1;
    }
    assert!(checked >= 4, "{checked} rover scenarios");
}

#[test]
fn a_rover_too_weak_to_move_ends_stalled_not_as_a_timeout_or_collision() {
    use bto_sim::app::sim::verdict::Verdict;
    use bto_sim::mission::scenario::FailReason;
    let p = YardParams { cars: Vec::new(), ..Default::default() };
    let mut s = rover_scenario(yard_file("weak", &p), &p, [4.0, 15.0], [30.0, 15.0]);
    // 0.01 N a driven wheel: 1 mm/s² for a 20 kg rover.
    s.vehicle.rover.max_engine_force = 0.01;
    let mut a = app(s);
    let run = common::run_to_end(&mut a, 40_000);
    assert_eq!(run.sim.status, SimStatus::Finished(SimEnd::Stalled), "{:?}", run.flight.summary);
    assert!(run.flight.collisions.is_empty());
    let t = run.flight.summary.sim_time_s;
    assert!((bto_sim::app::sim::vehicle::STALL_S..bto_sim::app::sim::vehicle::STALL_S + 1.0).contains(&t), "{t}");
    let v = a.world().resource::<Verdict>().0.clone().expect("a verdict");
    assert_eq!(v.fail_reason, FailReason::Stalled, "{v:?}");
    assert!(v.reason.starts_with("stalled"), "{}", v.reason);
}
