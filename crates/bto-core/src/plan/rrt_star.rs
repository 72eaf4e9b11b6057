//! RRT* (Karaman & Frazzoli 2011): choose the cheapest collision-free parent
//! among the neighbours, then rewire neighbours through the new node when
//! that is cheaper *and the new edge is free* (the authors' comparison code
//! had this test inverted). Runs the whole iteration budget (anytime) and
//! returns the cheapest path to the goal found.

use rand::Rng;

use super::search::{PlanOutput, PlannerKind, Search, StopReason, random_sample, search_tree};
use super::tree::Tree;
use crate::geom::steer;
use crate::world::CollisionWorld;

/// Karaman & Frazzoli's γ* for the volume of the bounds.
fn gamma_star<W: CollisionWorld + ?Sized>(world: &W) -> f64 {
    let d = world.dim() as f64;
    let s = world.bounds().size();
    let (volume, unit_ball) = if world.dim() == 2 {
        (s.x * s.y, std::f64::consts::PI)
    } else {
        (s.x * s.y * s.z, 4.0 / 3.0 * std::f64::consts::PI)
    };
    2.0 * (1.0 + 1.0 / d).powf(1.0 / d) * (volume / unit_ball).powf(1.0 / d)
}

pub(super) fn plan<W: CollisionWorld + ?Sized, R: Rng + ?Sized>(search: Search<'_, '_, W, R>) -> PlanOutput {
    let Search { world, start, goal, params, rng, control } = search;
    let gamma = if params.rrt_star_gamma > 0.0 { params.rrt_star_gamma } else { gamma_star(world) };
    let d = world.dim() as f64;
    let mut tree = search_tree(start, params);
    let mut children: Vec<Vec<usize>> = vec![Vec::new()];
    // Nodes that connect to the goal through a free segment.
    let mut goal_links: Vec<usize> = Vec::new();
    if world.segment_free(&start, &goal) {
        goal_links.push(0);
    }
    let empty = Tree::default();
    let mut stop = StopReason::IterationBudget;
    let mut iterations = 0;
    for it in 1..=params.max_iters {
        if let Some(reason) = control.should_stop() {
            stop = reason;
            break;
        }
        iterations = it;
        let sample = if rng.random::<f64>() < params.goal_bias { goal } else { random_sample(world, rng) };
        let nearest = tree.nearest(&sample);
        let x_new = steer(&tree.nodes[nearest], &sample, params.step);
        if x_new == tree.nodes[nearest] || !world.segment_free(&tree.nodes[nearest], &x_new) {
            control.report(it, &tree, &empty);
            continue;
        }
        let n = tree.len() as f64 + 1.0;
        let radius = (gamma * (n.ln() / n).powf(1.0 / d)).min(params.step);
        let near = tree.within(&x_new, radius);
        // Choose parent: the cheapest neighbour whose edge is free. Edges are
        // checked lazily and remembered for the rewiring pass.
        let mut free_edge: Vec<Option<bool>> = near.iter().map(|&m| (m == nearest).then_some(true)).collect();
        let mut order: Vec<usize> = (0..near.len()).collect();
        let via = |m: usize| tree.cost(m) + (tree.nodes[m] - x_new).norm();
        order.sort_by(|&a, &b| via(near[a]).total_cmp(&via(near[b])));
        let mut parent = nearest;
        let mut best = via(nearest);
        for k in order {
            let m = near[k];
            if via(m) >= best {
                break;
            }
            let free = *free_edge[k].get_or_insert_with(|| world.segment_free(&tree.nodes[m], &x_new));
            if free {
                parent = m;
                best = via(m);
                break;
            }
        }
        let i = tree.push(x_new, parent);
        children.push(Vec::new());
        children[parent].push(i);
        // Rewire: through the new node when cheaper and the edge is free.
        for (k, &m) in near.iter().enumerate() {
            if m == parent {
                continue;
            }
            let c = best + (tree.nodes[m] - x_new).norm();
            if c + 1e-12 < tree.cost(m)
                && *free_edge[k].get_or_insert_with(|| world.segment_free(&tree.nodes[m], &x_new))
            {
                if let Some(old) = tree.parents[m] {
                    children[old].retain(|&ch| ch != m);
                }
                let delta = tree.cost(m) - c;
                tree.rewire(m, i, c);
                children[i].push(m);
                // Propagate the improvement to the rest of the subtree.
                let mut stack: Vec<usize> = children[m].clone();
                while let Some(q) = stack.pop() {
                    tree.set_cost(q, tree.cost(q) - delta);
                    stack.extend(children[q].iter().copied());
                }
            }
        }
        if (x_new - goal).norm() <= params.threshold && world.segment_free(&x_new, &goal) {
            goal_links.push(i);
        }
        control.report(it, &tree, &empty);
    }
    let best = goal_links.iter().copied().min_by(|&a, &b| {
        let ca = tree.cost(a) + (tree.nodes[a] - goal).norm();
        let cb = tree.cost(b) + (tree.nodes[b] - goal).norm();
        ca.total_cmp(&cb)
    });
    let path = best.map(|b| {
        let mut p = tree.branch(b);
        p.reverse();
        p.push(goal);
        p
    });
    if path.is_some() && stop == StopReason::IterationBudget {
        stop = StopReason::Found;
    }
    PlanOutput { planner: PlannerKind::RrtStar, path, start_tree: tree, goal_tree: empty, iterations, stop }
}
