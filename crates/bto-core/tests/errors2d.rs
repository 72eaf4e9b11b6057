//! Bad input and hopeless queries: clear errors, bounded loops, no panics.

mod common;

use std::sync::atomic::AtomicBool;
use std::time::Duration;

use bto_core::world::{GridError, Invalid};
use bto_core::{Control, GridWorld, Pipeline, PipelineParams, PlanError, PlanParams, PlannerKind, StopReason};
use common::grid::*;

fn params() -> PipelineParams {
    PipelineParams { plan: PlanParams::paper_2d(), ..Default::default() }
}

#[test]
fn start_inside_an_obstacle_is_rejected() {
    let world = ascii_world(&["....", ".##.", "...."], 10);
    let err = Pipeline::run(&world, p2(15.0, 15.0), p2(35.0, 25.0), &params(), &Control::default()).unwrap_err();
    assert!(
        matches!(err, bto_core::PipelineError::Plan(PlanError::BadStart { reason: Invalid::InsideObstacle, .. })),
        "{err}"
    );
}

#[test]
fn goal_outside_the_map_is_rejected() {
    let world = ascii_world(&["....", "...."], 10);
    let err = Pipeline::run(&world, p2(5.0, 5.0), p2(45.0, 5.0), &params(), &Control::default()).unwrap_err();
    assert!(
        matches!(err, bto_core::PipelineError::Plan(PlanError::BadGoal { reason: Invalid::OutsideVolume { .. }, .. })),
        "{err}"
    );
    // The message names the point as the user gave it.
    assert!(err.to_string().contains("goal (45, 5) is outside"), "{err}");
    let err = Pipeline::run(&world, p2(f64::NAN, 5.0), p2(5.0, 5.0), &params(), &Control::default()).unwrap_err();
    assert!(
        matches!(err, bto_core::PipelineError::Plan(PlanError::BadStart { reason: Invalid::NonFinite, .. })),
        "{err}"
    );
}

#[test]
fn bad_parameters_are_rejected() {
    let world = ascii_world(&["....", "...."], 10);
    for (step, threshold) in [(0.0, 1.0), (f64::NAN, 1.0), (5.0, -1.0), (f64::INFINITY, 1.0)] {
        let mut p = params();
        p.plan.step = step;
        p.plan.threshold = threshold;
        let err = Pipeline::run(&world, p2(5.0, 5.0), p2(35.0, 5.0), &p, &Control::default()).unwrap_err();
        assert!(matches!(err, bto_core::PipelineError::Plan(PlanError::BadParam(_))), "{err}");
    }
}

#[test]
fn unreachable_goal_ends_with_no_path_for_every_planner() {
    // A wall from top to bottom: the goal can never be reached.
    let world = ascii_world(&["..#..", "..#..", "..#.."], 20);
    for planner in PlannerKind::ALL {
        let mut p = params();
        p.planner = planner;
        p.plan.max_iters = 3000;
        let r = Pipeline::run(&world, p2(10.0, 30.0), p2(90.0, 30.0), &p, &Control::default()).unwrap();
        assert!(!r.success(), "{planner} found a path through a wall");
        assert_eq!(r.plan.stop, StopReason::IterationBudget);
        assert!(r.stages.is_empty());
        assert!(r.plan.start_tree.len() > 1, "{planner}: the tree never grew");
    }
}

#[test]
fn cancel_flag_and_time_budget_stop_the_search() {
    let world = ascii_world(&["..#..", "..#..", "..#.."], 20);
    let flag = AtomicBool::new(true);
    let mut p = params();
    p.plan.max_iters = usize::MAX;
    let control = Control::default().with_cancel(&flag);
    let r = Pipeline::run(&world, p2(10.0, 30.0), p2(90.0, 30.0), &p, &control).unwrap();
    assert_eq!(r.plan.stop, StopReason::Cancelled);
    let control = Control::default().with_time_budget(Duration::from_millis(50));
    let r = Pipeline::run(&world, p2(10.0, 30.0), p2(90.0, 30.0), &p, &control).unwrap();
    assert_eq!(r.plan.stop, StopReason::TimeBudget);
}

#[test]
fn progress_is_reported_while_searching() {
    let world = ascii_world(&["..#..", "..#..", "..#.."], 20);
    let seen = std::sync::Mutex::new(Vec::new());
    let cb = |p: &bto_core::plan::Progress<'_>| seen.lock().unwrap().push((p.iteration, p.trees[0].len()));
    let control = Control { progress: Some(&cb), progress_every: 100, ..Default::default() };
    let mut p = params();
    p.plan.max_iters = 1000;
    Pipeline::run(&world, p2(10.0, 30.0), p2(90.0, 30.0), &p, &control).unwrap();
    let seen = seen.into_inner().unwrap();
    assert_eq!(seen.len(), 10);
    assert!(seen.windows(2).all(|w| w[0].1 <= w[1].1), "trees only grow");
}

#[test]
fn corrupt_and_missing_map_files_are_errors() {
    let dir = std::env::temp_dir().join(format!("bto-core-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("bad.bmp");
    std::fs::write(&bad, b"BM this is not really a bitmap").unwrap();
    let err = GridWorld::load(&bad).unwrap_err();
    assert!(matches!(err, GridError::Decode { .. }), "{err}");
    // A truncated copy of a real map.
    let real = std::fs::read(maps_dir().join("map1.bmp")).unwrap();
    let cut = dir.join("cut.bmp");
    std::fs::write(&cut, &real[..real.len() / 3]).unwrap();
    assert!(GridWorld::load(&cut).is_err());
    let err = GridWorld::load(&dir.join("missing.bmp")).unwrap_err();
    assert!(matches!(err, GridError::Io { .. }), "{err}");
}

#[test]
fn thin_diagonal_wall_is_never_crossed() {
    // A one-pixel diagonal wall (pixels touching only at corners) with a gap
    // far away: paths must go round through the gap.
    let n = 60;
    let mut cells = vec![false; n * n];
    for i in 0..n - 12 {
        cells[i * n + i] = true; // (x = i, y = i)
    }
    let world = GridWorld::from_cells(n, n, cells).unwrap();
    for seed in 0..5 {
        let mut p = params();
        p.plan.step = 6.0;
        p.plan.threshold = 3.0;
        p.seed = seed;
        let r = Pipeline::run(&world, p2(40.5, 10.5), p2(10.5, 40.5), &p, &Control::default()).unwrap();
        assert!(r.success());
        for s in &r.stages {
            assert!(world.sampled_path_free(&s.points, 0.005), "stage {:?} crosses the diagonal wall", s.name);
            // Crossing through the gap means reaching x, y > 48 somewhere.
            assert!(s.points.iter().any(|q| q.x + q.y > 2.0 * 47.0), "stage {:?} did not use the gap", s.name);
        }
    }
}
