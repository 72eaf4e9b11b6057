//! BTO-RRT core (Algorithms 1 and 2 of the paper).
//!
//! `Ta` (rooted at the start) always aims at the goal; `Tb` (rooted at the
//! goal) always aims at the node most recently added to `Ta`. An extension
//! takes its target itself as the sample when the step towards it is usable,
//! and a uniform random sample otherwise (or with probability
//! `random_prob`). The search stops when `Tb` reaches within the connection
//! threshold of its target through a collision-free joining segment.
//!
//! With `anytime_iters > 0` the search goes on for that many iterations
//! after the first join (the paper's "while not found or i < N" loop with
//! `FindMinimumPath`): `Ta` then explores with uniform samples, `Tb` keeps
//! aiming at `Ta`'s newest node, every new node of either tree is tried as a
//! join with the other tree, and the join with the lowest cost-to-roots wins.

use rand::Rng;

use super::search::{PlanOutput, PlanParams, PlannerKind, Search, StopReason, join_trees, random_sample, search_tree};
use super::tree::{NearestCache, Tree};
use crate::geom::{Point, steer};
use crate::world::CollisionWorld;

/// A recorded join: node `a` of `Ta`, node `b` of `Tb`, total cost.
#[derive(Clone, Copy)]
struct Join {
    a: usize,
    b: usize,
    cost: f64,
}

pub(super) fn plan<W: CollisionWorld + ?Sized, R: Rng + ?Sized>(search: Search<'_, '_, W, R>) -> PlanOutput {
    let Search { world, start, goal, params, rng, control } = search;
    let mut ta = search_tree(start, params);
    let mut tb = search_tree(goal, params);
    let mut newest_a = 0;
    let mut stop = StopReason::IterationBudget;
    let mut best: Option<Join> = None;
    let mut first_join_at = None;
    let mut iterations = 0;
    // Nearest nodes to each tree's current target, updated incrementally.
    let mut a_to_goal = NearestCache::new(goal);
    let mut b_to_target = NearestCache::new(start);
    for it in 1..=params.max_iters {
        if let Some(reason) = control.should_stop() {
            stop = reason;
            break;
        }
        if first_join_at.is_some_and(|f| it - f > params.anytime_iters) {
            break;
        }
        iterations = it;
        let exploring = first_join_at.is_some();
        let added_a = if exploring {
            let sample = random_sample(world, rng);
            let near = ta.nearest(&sample);
            try_add(world, &mut ta, near, &sample, params)
        } else {
            extend(world, &mut ta, &mut a_to_goal, params, rng)
        };
        if let Some(i) = added_a {
            newest_a = i;
            if exploring {
                record_join(world, &ta, &tb, Node::A(i), params, &mut best);
            }
        }
        let target = ta.nodes[newest_a];
        if *b_to_target.target() != target {
            b_to_target = NearestCache::new(target);
        }
        // Connection first: when Tb already reaches the target, it must not
        // add an unrelated node before the join.
        let joined = try_join(world, &ta, newest_a, &tb, &mut b_to_target, params, &mut best);
        if !joined || exploring {
            if let Some(j) = extend(world, &mut tb, &mut b_to_target, params, rng)
                && exploring
            {
                record_join(world, &ta, &tb, Node::B(j), params, &mut best);
            }
            if !joined {
                try_join(world, &ta, newest_a, &tb, &mut b_to_target, params, &mut best);
            }
        }
        if best.is_some() && first_join_at.is_none() {
            first_join_at = Some(it);
            control.report(0, &ta, &tb);
            if params.anytime_iters == 0 {
                break;
            }
        }
        control.report(it, &ta, &tb);
    }
    let path = best.map(|j| join_trees(&ta, j.a, &tb, j.b));
    if path.is_some() && stop == StopReason::IterationBudget {
        stop = StopReason::Found;
    }
    PlanOutput { planner: PlannerKind::Bto, path, start_tree: ta, goal_tree: tb, iterations, stop }
}

/// The paper's connection test: the node of `Tb` nearest the target (node
/// `a` of `Ta`) within the threshold, through a checked joining segment.
fn try_join<W: CollisionWorld + ?Sized>(
    world: &W,
    ta: &Tree,
    a: usize,
    tb: &Tree,
    near_target: &mut NearestCache,
    params: &PlanParams,
    best: &mut Option<Join>,
) -> bool {
    let target = ta.nodes[a];
    let j = near_target.nearest(tb);
    let d = (tb.nodes[j] - target).norm();
    if d <= params.threshold && world.segment_free(&tb.nodes[j], &target) {
        let cost = ta.cost(a) + d + tb.cost(j);
        if best.is_none_or(|b| cost < b.cost) {
            *best = Some(Join { a, b: j, cost });
        }
        return true;
    }
    false
}

/// A node of one of the two trees.
#[derive(Clone, Copy)]
enum Node {
    A(usize),
    B(usize),
}

/// Anytime phase: try a new node against every node of the other tree
/// within the threshold, cheapest first, and keep the join when it beats the
/// best one.
fn record_join<W: CollisionWorld + ?Sized>(
    world: &W,
    ta: &Tree,
    tb: &Tree,
    node: Node,
    params: &PlanParams,
    best: &mut Option<Join>,
) {
    let (mine, other, base) = match node {
        Node::B(b) => (tb.nodes[b], ta, tb.cost(b)),
        Node::A(a) => (ta.nodes[a], tb, ta.cost(a)),
    };
    let mut cands: Vec<(f64, usize)> = other
        .within(&mine, params.threshold)
        .into_iter()
        .map(|k| (base + (other.nodes[k] - mine).norm() + other.cost(k), k))
        .collect();
    cands.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
    for (cost, k) in cands {
        if best.is_some_and(|j| cost >= j.cost) {
            return;
        }
        if world.segment_free(&mine, &other.nodes[k]) {
            *best = Some(match node {
                Node::B(b) => Join { a: k, b, cost },
                Node::A(a) => Join { a, b: k, cost },
            });
            return;
        }
    }
}

/// `Extend(T, x)` towards the cache's target: returns the index of the new
/// node, if one was added.
fn extend<W: CollisionWorld + ?Sized, R: Rng + ?Sized>(
    world: &W,
    tree: &mut Tree,
    toward: &mut NearestCache,
    params: &PlanParams,
    rng: &mut R,
) -> Option<usize> {
    let force_random = params.random_prob > 0.0 && rng.random::<f64>() < params.random_prob;
    if !force_random {
        let near = toward.nearest(tree);
        let target = *toward.target();
        if let Some(i) = try_add(world, tree, near, &target, params) {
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
    // The end point first: most rejected extensions end in an obstacle, and
    // one point test is cheaper than tracing the segment to it.
    if !world.is_free(&x_new) || !world.segment_free(&x_near, &x_new) {
        return None;
    }
    if tree.any_within(&x_new, params.threshold) {
        return None;
    }
    Some(tree.push(x_new, near))
}
