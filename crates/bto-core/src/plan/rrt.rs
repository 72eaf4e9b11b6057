//! Plain RRT with goal bias: the simplest baseline.

use rand::Rng;

use super::search::{PlanOutput, PlannerKind, Search, StopReason, extend_once, random_sample, search_tree};
use super::tree::Tree;
use crate::world::CollisionWorld;

pub(super) fn plan<W: CollisionWorld + ?Sized, R: Rng + ?Sized>(search: Search<'_, '_, W, R>) -> PlanOutput {
    let Search { world, start, goal, params, rng, control } = search;
    let mut tree = search_tree(start, params);
    let empty = Tree::default();
    let mut out = PlanOutput {
        planner: PlannerKind::Rrt,
        path: None,
        start_tree: Tree::default(),
        goal_tree: Tree::default(),
        iterations: 0,
        stop: StopReason::IterationBudget,
    };
    if world.segment_free(&start, &goal) {
        out.path = Some(vec![start, goal]);
        out.stop = StopReason::Found;
    }
    for it in 1..=params.max_iters {
        if out.path.is_some() {
            break;
        }
        if let Some(reason) = control.should_stop() {
            out.stop = reason;
            break;
        }
        out.iterations = it;
        let sample = if rng.random::<f64>() < params.goal_bias { goal } else { random_sample(world, rng) };
        let Some(i) = extend_once(world, &mut tree, &sample, params.step) else { continue };
        let x_new = tree.nodes[i];
        if (x_new - goal).norm() <= params.threshold && world.segment_free(&x_new, &goal) {
            let mut path = tree.branch(i);
            path.reverse();
            path.push(goal);
            out.path = Some(path);
            out.stop = StopReason::Found;
        }
        control.report(it, &tree, &empty);
    }
    out.start_tree = tree;
    out
}
