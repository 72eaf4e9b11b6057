//! Bidirectional RRT: two trees, each aiming at the other's root with
//! probability `goal_bias` and at a uniform sample otherwise; they join when
//! a new node comes within the threshold of the other tree.

use rand::Rng;

use super::search::{PlanOutput, PlannerKind, Search, StopReason, extend_once, join_trees, random_sample, search_tree};
use crate::world::CollisionWorld;

pub(super) fn plan<W: CollisionWorld + ?Sized, R: Rng + ?Sized>(search: Search<'_, '_, W, R>) -> PlanOutput {
    let Search { world, start, goal, params, rng, control } = search;
    let mut trees = [search_tree(start, params), search_tree(goal, params)];
    let mut stop = StopReason::IterationBudget;
    let mut path = None;
    let mut iterations = 0;
    'outer: for it in 1..=params.max_iters {
        if let Some(reason) = control.should_stop() {
            stop = reason;
            break;
        }
        iterations = it;
        for side in 0..2 {
            let other_root = trees[1 - side].nodes[0];
            let sample = if rng.random::<f64>() < params.goal_bias { other_root } else { random_sample(world, rng) };
            let Some(i) = extend_once(world, &mut trees[side], &sample, params.step) else { continue };
            let x_new = trees[side].nodes[i];
            let other = &trees[1 - side];
            let j = other.nearest(&x_new);
            if (other.nodes[j] - x_new).norm() <= params.threshold && world.segment_free(&x_new, &other.nodes[j]) {
                path = Some(if side == 0 {
                    join_trees(&trees[0], i, &trees[1], j)
                } else {
                    join_trees(&trees[0], j, &trees[1], i)
                });
                stop = StopReason::Found;
                break 'outer;
            }
        }
        control.report(it, &trees[0], &trees[1]);
    }
    let [start_tree, goal_tree] = trees;
    PlanOutput { planner: PlannerKind::Birrt, path, start_tree, goal_tree, iterations, stop }
}
