//! BTO-RRT core (Algorithms 1 and 2 of the paper).
//!
//! `Ta` (rooted at the start) always aims at the goal; `Tb` (rooted at the
//! goal) always aims at the node most recently added to `Ta`. An extension
//! takes its target itself as the sample when the step towards it is usable,
//! and a uniform random sample otherwise (or with probability
//! `random_prob`). The search stops when `Tb` reaches within the connection
//! threshold of its target through a collision-free joining segment.

use rand::Rng;

use super::{Control, PlanOutput, PlanParams, PlannerKind, StopReason, Tree, join_trees, random_sample};
use crate::geom::{Point, steer};
use crate::world::CollisionWorld;

pub(super) fn plan<W: CollisionWorld + ?Sized, R: Rng + ?Sized>(
    world: &W,
    start: Point,
    goal: Point,
    params: &PlanParams,
    rng: &mut R,
    control: &Control<'_>,
) -> PlanOutput {
    let mut ta = Tree::new(start);
    let mut tb = Tree::new(goal);
    let mut newest_a = 0;
    let mut stop = StopReason::IterationBudget;
    let mut path = None;
    let mut iterations = 0;
    for it in 1..=params.max_iters {
        if let Some(reason) = control.should_stop() {
            stop = reason;
            break;
        }
        iterations = it;
        if let Some(i) = extend(world, &mut ta, &goal, params, rng) {
            newest_a = i;
        }
        let target = ta.nodes[newest_a];
        extend(world, &mut tb, &target, params, rng);
        // Connection: the node of Tb nearest the target (its new node when it
        // was added) within the threshold, through a checked joining segment.
        let j = tb.nearest(&target);
        if (tb.nodes[j] - target).norm() <= params.threshold && world.segment_free(&tb.nodes[j], &target) {
            path = Some(join_trees(&ta, newest_a, &tb, j));
            stop = StopReason::Found;
            control.report(0, &ta, &tb);
            break;
        }
        control.report(it, &ta, &tb);
    }
    PlanOutput { planner: PlannerKind::Bto, path, start_tree: ta, goal_tree: tb, iterations, stop }
}

/// `Extend(T, x)`: returns the index of the new node, if one was added.
fn extend<W: CollisionWorld + ?Sized, R: Rng + ?Sized>(
    world: &W,
    tree: &mut Tree,
    target: &Point,
    params: &PlanParams,
    rng: &mut R,
) -> Option<usize> {
    let force_random = params.random_prob > 0.0 && rng.random::<f64>() < params.random_prob;
    if !force_random {
        let near = tree.nearest(target);
        if let Some(i) = try_add(world, tree, near, target, params) {
            return Some(i);
        }
    }
    // Blocked (or the step would land on an existing node): random sample.
    let sample = random_sample(world, rng);
    let near = tree.nearest(&sample);
    try_add(world, tree, near, &sample, params)
}

/// Steer from node `near` towards `sample`; add the new node when the edge is
/// free and it keeps the threshold distance from every node of the tree.
pub(super) fn try_add<W: CollisionWorld + ?Sized>(
    world: &W,
    tree: &mut Tree,
    near: usize,
    sample: &Point,
    params: &PlanParams,
) -> Option<usize> {
    let x_near = tree.nodes[near];
    let x_new = steer(&x_near, sample, params.step);
    if (x_new - x_near).norm() < params.threshold {
        // Too close to its own parent (hence to the tree).
        return None;
    }
    if !world.segment_free(&x_near, &x_new) {
        return None;
    }
    if tree.nearest_distance(&x_new) < params.threshold {
        return None;
    }
    Some(tree.push(x_new, near))
}
