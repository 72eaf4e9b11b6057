//! RRT-Connect (Kuffner & LaValle 2000): extend one tree towards a random
//! sample, then greedily connect the other tree to the new node; swap.

use rand::Rng;

use super::search::{PlanOutput, PlannerKind, Search, StopReason, join_trees, random_sample, search_tree};
use super::tree::Tree;
use crate::geom::{Point, steer};
use crate::world::CollisionWorld;

enum Step {
    Trapped,
    Advanced(usize),
    Reached(usize),
}

fn extend<W: CollisionWorld + ?Sized>(world: &W, tree: &mut Tree, target: &Point, step: f64) -> Step {
    let near = tree.nearest(target);
    let x_near = tree.nodes[near];
    let x_new = steer(&x_near, target, step);
    if x_new == x_near {
        return Step::Reached(near);
    }
    if !world.segment_free(&x_near, &x_new) {
        return Step::Trapped;
    }
    let i = tree.push(x_new, near);
    if x_new == *target { Step::Reached(i) } else { Step::Advanced(i) }
}

pub(super) fn plan<W: CollisionWorld + ?Sized, R: Rng + ?Sized>(search: Search<'_, '_, W, R>) -> PlanOutput {
    let Search { world, start, goal, params, rng, control } = search;
    let mut trees = [search_tree(start, params), search_tree(goal, params)];
    let mut stop = StopReason::IterationBudget;
    let mut path = None;
    let mut iterations = 0;
    // Bound on greedy connect steps: the longest straight line in the bounds.
    let max_connect = (world.bounds().size().norm() / params.step).ceil() as usize + 2;
    let mut a = 0; // which tree extends randomly this iteration
    for it in 1..=params.max_iters {
        if let Some(reason) = control.should_stop() {
            stop = reason;
            break;
        }
        iterations = it;
        let sample = random_sample(world, rng);
        if let Step::Advanced(i) | Step::Reached(i) = extend(world, &mut trees[a], &sample, params.step) {
            let q_new = trees[a].nodes[i];
            let b = 1 - a;
            for _ in 0..max_connect {
                match extend(world, &mut trees[b], &q_new, params.step) {
                    Step::Advanced(_) => continue,
                    Step::Trapped => break,
                    Step::Reached(j) => {
                        path = Some(if a == 0 {
                            join_trees(&trees[0], i, &trees[1], j)
                        } else {
                            join_trees(&trees[0], j, &trees[1], i)
                        });
                        break;
                    }
                }
            }
            if path.is_some() {
                stop = StopReason::Found;
                break;
            }
        }
        control.report(it, &trees[0], &trees[1]);
        a = 1 - a;
    }
    let [start_tree, goal_tree] = trees;
    PlanOutput { planner: PlannerKind::RrtConnect, path, start_tree, goal_tree, iterations, stop }
}
