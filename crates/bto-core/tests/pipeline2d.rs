//! The BTO-RRT pipeline on the paper's eight maps: every stage checked
//! independently of the planner's own collision test.

mod common;

use bto_core::experiments::PAPER_MAPS;
use bto_core::geom::path_length;
use bto_core::{Control, Pipeline, PipelineParams, PlanParams, PlannerKind, StageName, StopReason};
use common::grid::*;

fn params(seed: u64) -> PipelineParams {
    PipelineParams { plan: PlanParams::paper_2d(), seed, ..Default::default() }
}

#[test]
fn all_eight_maps_solved_with_every_stage_collision_free() {
    for q in PAPER_MAPS {
        let world = load_map(q.name);
        for seed in 0..4 {
            let r = Pipeline::run(&world, q.start(), q.goal(), &params(seed), &Control::default()).unwrap();
            assert!(r.success(), "{} seed {seed}: no path ({:?})", q.name, r.plan.stop);
            assert_eq!(r.plan.stop, StopReason::Found);
            let names: Vec<StageName> = r.stages.iter().map(|s| s.name).collect();
            assert_eq!(names, StageName::ALL, "{} seed {seed}: {:?}", q.name, r.smooth_error);
            for s in &r.stages {
                assert_eq!(s.points[0], q.start(), "{} {:?}: start moved", q.name, s.name);
                assert_eq!(*s.points.last().unwrap(), q.goal(), "{} {:?}: goal moved", q.name, s.name);
                assert!(
                    world.sampled_path_free(&s.points, 0.01),
                    "{} seed {seed}: stage {:?} collides under the fine check",
                    q.name,
                    s.name
                );
                assert!((s.length - path_length(&s.points)).abs() < 1e-9);
            }
            let len = |n| r.stage(n).unwrap().length;
            assert!(len(StageName::Downsampled) <= len(StageName::Raw) + 1e-9, "{}: down-sample lengthened", q.name);
            assert!(
                len(StageName::Upsampled) <= len(StageName::Downsampled) + 1e-9,
                "{}: up-sample lengthened",
                q.name
            );
            // The trees really are trees rooted at start and goal.
            assert_eq!(r.plan.start_tree.nodes[0], q.start());
            assert_eq!(r.plan.goal_tree.nodes[0], q.goal());
            for (a, b) in r.plan.start_tree.edges().chain(r.plan.goal_tree.edges()) {
                assert!(world.sampled_path_free(&[a, b], 0.05), "{}: tree edge collides", q.name);
            }
        }
    }
}

#[test]
fn up_sampled_length_close_to_the_shortest_on_open_maps() {
    // Median of 9 seeds within 3 % of OMPL InformedRRT*'s lengths on the
    // maps where BTO-RRT's greedy search finds the shortest corridor.
    for name in ["map1", "map2", "map6", "map7", "map8"] {
        let q = PAPER_MAPS.iter().find(|q| q.name == name).unwrap();
        let world = load_map(name);
        let mut lens: Vec<f64> = (0..9)
            .map(|seed| {
                let r = Pipeline::run(&world, q.start(), q.goal(), &params(seed), &Control::default()).unwrap();
                r.stage(StageName::Upsampled).unwrap().length
            })
            .collect();
        lens.sort_by(f64::total_cmp);
        let median = lens[4];
        assert!(
            median <= q.reference_length * 1.03,
            "{name}: median up-sampled {median:.1} vs reference {}",
            q.reference_length
        );
        assert!(median >= q.reference_length * 0.98, "{name}: shorter than the optimum? {median:.1}");
    }
}

#[test]
fn more_upsample_iterations_never_longer_on_average() {
    let q = &PAPER_MAPS[3]; // map4: the regular maze
    let world = load_map(q.name);
    let mut totals = [0.0; 3];
    for seed in 0..6 {
        for (k, iters) in [10usize, 100, 1000].into_iter().enumerate() {
            let mut p = params(seed);
            p.upsample_iters = iters;
            let r = Pipeline::run(&world, q.start(), q.goal(), &p, &Control::default()).unwrap();
            totals[k] += r.stage(StageName::Upsampled).unwrap().length;
        }
    }
    assert!(totals[0] >= totals[1] && totals[1] > totals[2], "{totals:?}");
}

#[test]
fn smoothed_path_is_c2_and_passes_through_its_key_points() {
    let q = &PAPER_MAPS[0];
    let world = load_map(q.name);
    let r = Pipeline::run(&world, q.start(), q.goal(), &params(3), &Control::default()).unwrap();
    let sm = r.smoothed.as_ref().expect("smoothed");
    let sp = &sm.spline;
    // Through every key point (at its knot parameter).
    for (k, s) in sm.key_points.iter().zip(&sp.knots) {
        assert!((sp.eval(*s) - k).norm() < 1e-9);
    }
    // Every up-sampled vertex is a key point.
    for v in &r.stage(StageName::Upsampled).unwrap().points {
        assert!(sm.key_points.iter().any(|k| (k - v).norm() < 1e-12), "vertex {v:?} is not a key point");
    }
    // Finite differences across each interior knot: first and second
    // derivatives continuous (C2), third may jump.
    // One-sided differences strictly left and right of the knot.
    let h = 1e-4;
    for &s in &sp.knots[1..sp.knots.len() - 1] {
        let f = |s: f64| sp.eval(s);
        let l1 = (f(s) - f(s - h)) / h;
        let r1 = (f(s + h) - f(s)) / h;
        let l2 = (f(s) - 2.0 * f(s - h) + f(s - 2.0 * h)) / (h * h);
        let r2 = (f(s + 2.0 * h) - 2.0 * f(s + h) + f(s)) / (h * h);
        assert!((l1 - r1).norm() < 1e-3, "first derivative jumps at s = {s}: {l1} vs {r1}");
        let scale = l2.norm().max(r2.norm());
        assert!((l2 - r2).norm() < 2e-3 + 0.02 * scale, "second derivative jumps at s = {s}: {l2} vs {r2}");
        // The analytic derivatives agree with the finite differences.
        let [_, a1, a2] = sp.eval_all(s);
        assert!((a1 - (l1 + r1) / 2.0).norm() < 1e-3);
        assert!((a2 - (l2 + r2) / 2.0).norm() < 2e-3 + 0.02 * scale);
    }
    // Natural ends.
    assert!(sp.eval_all(0.0)[2].norm() < 1e-9);
    assert!(sp.eval_all(sp.length_param())[2].norm() < 1e-9);
    // No jumps in heading along the smoothed samples (unlike the polyline).
    let jump_up = bto_core::experiments::max_heading_jump(&r.stage(StageName::Upsampled).unwrap().points);
    let jump_sm = bto_core::experiments::max_heading_jump(&sm.samples);
    assert!(jump_sm < 5.0 && jump_sm < jump_up, "smoothed {jump_sm}° vs up-sampled {jump_up}°");
}

#[test]
fn same_seed_same_path_other_seed_other_path() {
    let q = &PAPER_MAPS[2];
    let world = load_map(q.name);
    let run = |seed| Pipeline::run(&world, q.start(), q.goal(), &params(seed), &Control::default()).unwrap();
    let (a, b, c) = (run(7), run(7), run(8));
    for (sa, sb) in a.stages.iter().zip(&b.stages) {
        assert_eq!(sa.points, sb.points, "stage {:?} differs for the same seed", sa.name);
    }
    assert_eq!(a.plan.start_tree.nodes, b.plan.start_tree.nodes);
    assert_ne!(a.stages[0].points, c.stages[0].points, "different seeds gave the same raw path");
}

#[test]
fn baselines_solve_and_stay_collision_free() {
    for name in ["map1", "map5", "map7"] {
        let q = PAPER_MAPS.iter().find(|q| q.name == name).unwrap();
        let world = load_map(name);
        for planner in [PlannerKind::Rrt, PlannerKind::Birrt, PlannerKind::RrtConnect, PlannerKind::RrtStar] {
            let mut p = params(1);
            p.planner = planner;
            p.optimize = false;
            if planner == PlannerKind::RrtStar {
                p.plan.max_iters = 4000;
            }
            let r = Pipeline::run(&world, q.start(), q.goal(), &p, &Control::default()).unwrap();
            assert!(r.success(), "{planner} failed on {name}");
            assert_eq!(r.stages.len(), 1, "baselines report the raw stage only");
            let raw = &r.stages[0].points;
            assert_eq!(raw[0], q.start());
            assert_eq!(*raw.last().unwrap(), q.goal());
            assert!(world.sampled_path_free(raw, 0.01), "{planner} on {name}: raw path collides");
            assert_eq!(r.plan.goal_tree.is_empty(), !planner.bidirectional());
        }
    }
}

#[test]
fn rrt_star_rewiring_shortens_paths_compared_to_rrt() {
    // Same samples budget on the open scatter map: RRT* must beat plain RRT.
    let q = &PAPER_MAPS[6];
    let world = load_map(q.name);
    let mut rrt = 0.0;
    let mut star = 0.0;
    for seed in 0..4 {
        for (planner, acc) in [(PlannerKind::Rrt, &mut rrt), (PlannerKind::RrtStar, &mut star)] {
            let mut p = params(seed);
            p.planner = planner;
            p.optimize = false;
            p.plan.max_iters = 4000;
            let r = Pipeline::run(&world, q.start(), q.goal(), &p, &Control::default()).unwrap();
            *acc += r.stages[0].length;
        }
    }
    assert!(star < 0.92 * rrt, "RRT* {star:.0} vs RRT {rrt:.0}");
}
