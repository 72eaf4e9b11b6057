//! BTO-RRT's anytime mode, the up-sampling pairs, and the edge-case defects
//! of the planner core, each with a test that fails on the old behaviour.

mod common;

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use bto_core::experiments::{PAPER_MAPS, Stats};
use bto_core::geom::path_length;
use bto_core::smooth::{self, SmoothError, SmoothParams, UpsampleParams};
use bto_core::{
    AnytimeParams, CollisionWorld, Control, Pipeline, PipelineError, PipelineParams, PlanParams, PlannerKind,
    StageName, StopReason,
};
use common::grid::*;

fn params() -> PipelineParams {
    PipelineParams { plan: PlanParams::paper_2d(), ..Default::default() }
}

fn query(name: &str) -> (bto_core::GridWorld, bto_core::Point, bto_core::Point) {
    let q = PAPER_MAPS.iter().find(|q| q.name == name).unwrap();
    (load_map(name), q.start(), q.goal())
}

fn up_len(r: &bto_core::PipelineResult) -> f64 {
    r.stage(StageName::Upsampled).expect("up-sampled").length
}

#[test]
fn anytime_with_one_search_and_no_extra_iterations_is_the_first_join_mode() {
    let (w, s, g) = query("map3");
    for seed in 0..4 {
        let mut a = params();
        a.seed = seed;
        let first = Pipeline::run(&w, s, g, &a, &Control::default()).unwrap();
        a.anytime = Some(AnytimeParams { restarts: 1, extra_iters: 0, upsample_best: 1 });
        let any = Pipeline::run(&w, s, g, &a, &Control::default()).unwrap();
        for name in StageName::ALL {
            assert_eq!(first.stage(name).map(|s| &s.points), any.stage(name).map(|s| &s.points), "{name:?}");
        }
    }
}

#[test]
fn anytime_is_deterministic_and_beats_the_first_join_on_the_maze() {
    let (w, s, g) = query("map3");
    let (mut first, mut any) = (Vec::new(), Vec::new());
    for seed in 0..12 {
        let mut p = params();
        p.seed = seed;
        first.push(up_len(&Pipeline::run(&w, s, g, &p, &Control::default()).unwrap()));
        p.anytime = Some(AnytimeParams::default());
        let a = Pipeline::run(&w, s, g, &p, &Control::default()).unwrap();
        let b = Pipeline::run(&w, s, g, &p, &Control::default()).unwrap();
        assert_eq!(a.best().unwrap().points, b.best().unwrap().points, "same seed, same path");
        assert!(w.path_free(&a.best().unwrap().points));
        any.push(up_len(&a));
    }
    let (f, a) = (Stats::of(first).median, Stats::of(any).median);
    // map3's short corridor (reference 829 px) is found by the anytime mode.
    assert!(a < 0.95 * f, "anytime median {a:.1} vs first join {f:.1}");
    assert!(a < 829.0 * 1.02, "anytime median {a:.1}");
}

#[test]
fn continuing_after_the_first_join_never_returns_a_costlier_join() {
    let (w, s, g) = query("map4");
    for seed in 0..6 {
        let mut p = params();
        p.seed = seed;
        p.optimize = false;
        let first = Pipeline::run(&w, s, g, &p, &Control::default()).unwrap();
        p.plan.anytime_iters = 400;
        let more = Pipeline::run(&w, s, g, &p, &Control::default()).unwrap();
        let (a, b) = (path_length(first.plan.path.as_ref().unwrap()), path_length(more.plan.path.as_ref().unwrap()));
        assert!(b <= a + 1e-9, "seed {seed}: {b} > {a}");
        assert!(more.plan.iterations > first.plan.iterations);
        assert!(w.path_free(more.plan.path.as_ref().unwrap()));
    }
}

#[test]
fn anytime_options_are_checked() {
    let (w, s, g) = query("map1");
    let mut p = params();
    p.anytime = Some(AnytimeParams { restarts: 0, ..Default::default() });
    let e = Pipeline::run(&w, s, g, &p, &Control::default()).unwrap_err();
    assert!(e.to_string().contains("restarts"), "{e}");
    p.anytime = Some(AnytimeParams::default());
    p.planner = PlannerKind::RrtStar;
    let e = Pipeline::run(&w, s, g, &p, &Control::default()).unwrap_err();
    assert!(e.to_string().contains("anytime mode is BTO-RRT's"), "{e}");
}

#[test]
fn local_pairs_shorten_the_maze_path_more_than_uniform_pairs() {
    let (w, s, g) = query("map4");
    let (mut uni, mut loc) = (Vec::new(), Vec::new());
    for seed in 0..12 {
        let mut p = params();
        p.seed = seed;
        p.upsample_local = false;
        uni.push(up_len(&Pipeline::run(&w, s, g, &p, &Control::default()).unwrap()));
        p.upsample_local = true;
        loc.push(up_len(&Pipeline::run(&w, s, g, &p, &Control::default()).unwrap()));
    }
    let (u, l) = (Stats::of(uni).median, Stats::of(loc).median);
    assert!(l < u - 5.0, "local {l:.1} vs uniform {u:.1}");
}

#[test]
fn upsampling_never_keeps_a_zero_gain_replacement() {
    // A straight path with many collinear vertices: every replacement has
    // zero gain, so the path must come back unchanged (old code inserted
    // interpolated vertices).
    let w = ascii_world(&["....", "...."], 25);
    let path: Vec<_> = (0..20).map(|i| p2(5.0 + 4.0 * i as f64, 20.0)).collect();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    for up in [UpsampleParams::uniform(500), UpsampleParams::adaptive(500, 20.0)] {
        let out = smooth::upsample(&w, &path, &up, &mut rng, &Control::default());
        assert_eq!(out, path);
    }
}

// Defect 1: a threshold larger than the step can never add a BTO-RRT node.
#[test]
fn threshold_larger_than_step_is_rejected() {
    let (w, s, g) = query("map1");
    let mut p = params();
    p.plan.step = 20.0;
    p.plan.threshold = 25.0;
    let e = Pipeline::run(&w, s, g, &p, &Control::default()).unwrap_err();
    assert!(e.to_string().contains("threshold 25 is larger than the step 20"), "{e}");
    // The baselines use the threshold only as a goal region: still fine.
    p.planner = PlannerKind::Rrt;
    assert!(Pipeline::run(&w, s, g, &p, &Control::default()).is_ok());
}

// Defect 2: a path found before a time limit or cancel is a found path.
#[test]
fn rrt_star_stopped_by_time_or_cancel_keeps_and_optimises_its_path() {
    let w = ascii_world(&["..........", "...####...", ".........."], 20);
    let (s, g) = (p2(10.0, 10.0), p2(190.0, 50.0));
    let mut p = params();
    p.planner = PlannerKind::RrtStar;
    p.optimize = true;
    p.plan.max_iters = usize::MAX;
    let control = Control::default().with_time_budget(Duration::from_millis(60));
    let r = Pipeline::run(&w, s, g, &p, &control).unwrap();
    assert_eq!(r.plan.stop, StopReason::TimeBudget);
    assert!(r.success());
    assert!(
        r.stage(StageName::Smoothed).is_some(),
        "stages: {:?}",
        r.stages.iter().map(|s| s.name).collect::<Vec<_>>()
    );
    // Cancelled once it has a path: the path is kept and reported.
    let flag = AtomicBool::new(false);
    let cb = |pr: &bto_core::plan::Progress<'_>| {
        if pr.iteration >= 3000 {
            flag.store(true, Ordering::Relaxed);
        }
    };
    let control = Control { cancel: Some(&flag), progress: Some(&cb), progress_every: 1, ..Default::default() };
    let r = Pipeline::run(&w, s, g, &p, &control).unwrap();
    assert_eq!(r.plan.stop, StopReason::Cancelled);
    assert!(r.success() && r.stage(StageName::Raw).is_some());
}

// Defect 5: up-sampling and smoothing honour cancel; their sizes are bounded.
#[test]
fn upsampling_and_smoothing_stop_on_cancel_and_refuse_unbounded_work() {
    let (w, s, g) = query("map1");
    let r = Pipeline::run(&w, s, g, &params(), &Control::default()).unwrap();
    let down = &r.stage(StageName::Downsampled).unwrap().points;
    let flag = AtomicBool::new(true);
    let cancelled = Control::default().with_cancel(&flag);
    let run = |iters: usize, control: &Control<'_>| {
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        smooth::upsample(&w, down, &UpsampleParams::uniform(iters), &mut rng, control)
    };
    // With the flag set, 100 million iterations stop after the first check.
    assert_eq!(run(100_000_000, &cancelled), run(63, &Control::default()));
    let e = smooth::keypoint_smooth(&w, down, &SmoothParams::default(), &cancelled).unwrap_err();
    assert_eq!(e, SmoothError::Stopped);
    let tiny = SmoothParams { sample_spacing: 1e-9, ..Default::default() };
    let e = smooth::keypoint_smooth(&w, down, &tiny, &Control::default()).unwrap_err();
    assert!(matches!(e, SmoothError::BadParam(ref m) if m.contains("too fine")), "{e}");
    let mut p = params();
    p.upsample_iters = 100_000_000;
    let e = Pipeline::run(&w, s, g, &p, &Control::default()).unwrap_err();
    assert!(matches!(e, PipelineError::BadParam(ref m) if m.contains("up-sample iterations")), "{e}");
}

// Defect 6: when Tb already reaches the target, join before adding a node.
#[test]
fn goal_tree_joins_before_adding_an_unrelated_node() {
    let w = ascii_world(&["....", "...."], 25);
    for (sx, gx) in [(10.0, 25.0), (10.0, 35.0)] {
        let r = Pipeline::run(&w, p2(sx, 20.0), p2(gx, 20.0), &params(), &Control::default()).unwrap();
        assert!(r.success());
        assert_eq!(r.plan.goal_tree.len(), 1, "Tb grew a node although its root was within the threshold");
        assert_eq!(r.plan.iterations, 1);
    }
}

// Defect 8: a step larger than the planning volume.
#[test]
fn step_larger_than_the_volume_is_rejected() {
    let (w, s, g) = query("map1");
    let mut p = params();
    p.plan.step = 1e9;
    p.plan.threshold = 5e8;
    let e = Pipeline::run(&w, s, g, &p, &Control::default()).unwrap_err();
    assert!(e.to_string().contains("larger than the planning volume"), "{e}");
    // The whole diagonal is still a valid step.
    p.plan.step = w.bounds().size().norm();
    p.plan.threshold = 10.0;
    assert!(Pipeline::run(&w, s, g, &p, &Control::default()).is_ok());
}
