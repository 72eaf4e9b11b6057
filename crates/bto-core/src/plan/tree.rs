//! A search tree: nodes with parent links, cost-to-root, and a spatial hash
//! that answers nearest-node and spacing queries without scanning the tree.

use std::collections::HashMap;

use crate::geom::Point;

/// A rooted tree of positions. Node 0 is the root.
///
/// `nodes` and `parents` are public for reading (drawing, tests); nodes are
/// only added through [`Tree::push`], which keeps the spatial index and the
/// costs in step.
#[derive(Debug, Clone, Default)]
pub struct Tree {
    pub nodes: Vec<Point>,
    /// `parents[i]` is the parent of node `i`; `None` for the root.
    pub parents: Vec<Option<usize>>,
    /// Length of the branch from node `i` to the root.
    costs: Vec<f64>,
    index: Option<CellIndex>,
}

impl Tree {
    /// A tree without a spatial index (queries scan every node).
    pub fn new(root: Point) -> Self {
        Self { nodes: vec![root], parents: vec![None], costs: vec![0.0], index: None }
    }

    /// A tree whose queries use a spatial hash with cells of side `cell`
    /// (the planners use the connection threshold). The answers are exactly
    /// those of the linear scan, ties going to the lowest index.
    pub fn with_index(root: Point, cell: f64) -> Self {
        let mut t = Self::new(root);
        if cell.is_finite() && cell > 0.0 {
            let mut index = CellIndex::new(cell);
            index.insert(&root, 0);
            t.index = Some(index);
        }
        t
    }

    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    pub fn push(&mut self, p: Point, parent: usize) -> usize {
        let i = self.nodes.len();
        self.costs.push(self.costs[parent] + (p - self.nodes[parent]).norm());
        self.nodes.push(p);
        self.parents.push(Some(parent));
        if let Some(index) = self.index.as_mut() {
            index.insert(&p, i);
        }
        i
    }

    /// Length of the branch from node `i` to the root.
    pub fn cost(&self, i: usize) -> f64 {
        self.costs[i]
    }

    /// Re-parent node `i` and set its cost (RRT*'s rewiring keeps the costs
    /// of the subtree itself).
    pub(crate) fn rewire(&mut self, i: usize, parent: usize, cost: f64) {
        self.parents[i] = Some(parent);
        self.costs[i] = cost;
    }

    pub(crate) fn set_cost(&mut self, i: usize, cost: f64) {
        self.costs[i] = cost;
    }

    /// Index of the node nearest to `p`; among equally near nodes the lowest
    /// index (the tree is never empty once built).
    pub fn nearest(&self, p: &Point) -> usize {
        match &self.index {
            Some(index) if self.nodes.len() > LINEAR_BELOW => {
                index.nearest(&self.nodes, p).unwrap_or_else(|| linear_nearest(&self.nodes, p))
            }
            _ => linear_nearest(&self.nodes, p),
        }
    }

    /// Is some node strictly closer than `r` to `p`?
    pub fn any_within(&self, p: &Point, r: f64) -> bool {
        match &self.index {
            Some(index) if self.nodes.len() > LINEAR_BELOW => {
                let mut found = false;
                index.for_each_near(p, r, |i| {
                    found = (self.nodes[i] - p).norm() < r;
                    found
                });
                found
            }
            _ => self.nodes.iter().any(|n| (n - p).norm() < r),
        }
    }

    /// Nodes within `r` of `p` (inclusive), in increasing index order.
    pub fn within(&self, p: &Point, r: f64) -> Vec<usize> {
        let r2 = r * r;
        match &self.index {
            Some(index) if self.nodes.len() > LINEAR_BELOW => {
                let mut out = Vec::new();
                index.for_each_near(p, r, |i| {
                    if (self.nodes[i] - p).norm_squared() <= r2 {
                        out.push(i);
                    }
                    false
                });
                out.sort_unstable();
                out
            }
            _ => self.nodes.iter().enumerate().filter(|(_, n)| (*n - p).norm_squared() <= r2).map(|(i, _)| i).collect(),
        }
    }

    /// Node `i`, its parent, …, the root.
    pub fn branch(&self, mut i: usize) -> Vec<Point> {
        let mut out = vec![self.nodes[i]];
        // Bounded by the node count, so a corrupted parent cycle cannot hang.
        for _ in 0..self.nodes.len() {
            match self.parents[i] {
                Some(p) => {
                    out.push(self.nodes[p]);
                    i = p;
                }
                None => break,
            }
        }
        out
    }

    /// Edges as (child, parent) position pairs, for drawing.
    pub fn edges(&self) -> impl Iterator<Item = (Point, Point)> + '_ {
        self.parents.iter().enumerate().filter_map(|(i, p)| p.map(|p| (self.nodes[i], self.nodes[p])))
    }
}

/// The nearest node to one fixed target, kept up to date by looking only
/// at the nodes added since the last query (BTO-RRT asks for the node nearest
/// the goal every iteration). Same answer and tie rule as [`Tree::nearest`].
#[derive(Debug, Clone)]
pub struct NearestCache {
    target: Point,
    best: usize,
    best_d: f64,
    seen: usize,
}

impl NearestCache {
    pub fn new(target: Point) -> Self {
        Self { target, best: 0, best_d: f64::INFINITY, seen: 0 }
    }

    pub fn target(&self) -> &Point {
        &self.target
    }

    /// Nearest node of `tree` to the target.
    pub fn nearest(&mut self, tree: &Tree) -> usize {
        if tree.len() < self.seen {
            *self = Self::new(self.target);
        }
        for (i, n) in tree.nodes.iter().enumerate().skip(self.seen) {
            let d = (n - self.target).norm_squared();
            if d < self.best_d {
                self.best_d = d;
                self.best = i;
            }
        }
        self.seen = tree.len();
        self.best
    }
}

/// Trees this small are scanned: that is faster than hashing.
const LINEAR_BELOW: usize = 1024;

fn linear_nearest(nodes: &[Point], p: &Point) -> usize {
    let mut best = 0;
    let mut best_d = f64::INFINITY;
    for (i, n) in nodes.iter().enumerate() {
        let d = (n - p).norm_squared();
        if d < best_d {
            best_d = d;
            best = i;
        }
    }
    best
}

type Key = [i64; 3];

fn mix(k: Key) -> u64 {
    (k[0] as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
        ^ (k[1] as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F)
        ^ (k[2] as u64).wrapping_mul(0x1656_67B1_9E37_79F9)
}

/// Uniform spatial hash over node indices.
#[derive(Debug, Clone)]
struct CellIndex {
    cell: f64,
    /// Cell key → nodes. Keys are mixed into one `u64`; two cells that mix
    /// to the same value share a list, which only adds candidates (every
    /// candidate's true distance is compared), never loses one.
    cells: HashMap<u64, Vec<u32>, foldhash::fast::FixedState>,
    /// Occupied key range, per axis.
    lo: Key,
    hi: Key,
    count: usize,
}

impl CellIndex {
    fn new(cell: f64) -> Self {
        Self {
            cell,
            cells: HashMap::with_hasher(foldhash::fast::FixedState::with_seed(0)),
            lo: [i64::MAX; 3],
            hi: [i64::MIN; 3],
            count: 0,
        }
    }

    fn key(&self, p: &Point) -> Key {
        // Saturating float→int casts: far-away or non-finite points land in
        // the extreme cells, which stay correct (just slow) for queries.
        [(p.x / self.cell).floor() as i64, (p.y / self.cell).floor() as i64, (p.z / self.cell).floor() as i64]
    }

    fn insert(&mut self, p: &Point, i: usize) {
        let k = self.key(p);
        for (a, &ka) in k.iter().enumerate() {
            self.lo[a] = self.lo[a].min(ka);
            self.hi[a] = self.hi[a].max(ka);
        }
        self.cells.entry(mix(k)).or_default().push(i as u32);
        self.count += 1;
    }

    /// Visit the nodes of every cell that can hold a point within `r` of
    /// `p`; stop early when `visit` returns true.
    fn for_each_near(&self, p: &Point, r: f64, mut visit: impl FnMut(usize) -> bool) {
        let reach = (r / self.cell).ceil().max(0.0) as i64;
        let q = self.key(p);
        let lo: Key = std::array::from_fn(|a| q[a].saturating_sub(reach).max(self.lo[a]));
        let hi: Key = std::array::from_fn(|a| q[a].saturating_add(reach).min(self.hi[a]));
        let cells: i128 = (0..3).map(|a| (hi[a] as i128 - lo[a] as i128 + 1).max(0)).product();
        if cells > self.count as i128 {
            // Sparse tree, large radius: scanning the nodes is cheaper.
            for i in 0..self.count {
                if visit(i) {
                    return;
                }
            }
            return;
        }
        for x in lo[0]..=hi[0] {
            for y in lo[1]..=hi[1] {
                for z in lo[2]..=hi[2] {
                    if let Some(v) = self.cells.get(&mix([x, y, z])) {
                        for &i in v {
                            if visit(i as usize) {
                                return;
                            }
                        }
                    }
                }
            }
        }
    }

    /// Exact nearest node (lowest index on ties) by growing shells of cells
    /// around `p`; `None` when that would visit more cells than there are
    /// nodes (the caller then scans linearly, with the same answer).
    fn nearest(&self, nodes: &[Point], p: &Point) -> Option<usize> {
        let q = self.key(p);
        let mut best = usize::MAX;
        let mut best_d = f64::INFINITY;
        let mut budget = self.count as i128;
        let max_r = (0..3).map(|a| (q[a] as i128 - self.lo[a] as i128).max(self.hi[a] as i128 - q[a] as i128)).max()?;
        // Shells closer than the occupied key range are empty: start at it.
        let mut r: i64 = (0..3)
            .map(|a| (self.lo[a].saturating_sub(q[a])).max(q[a].saturating_sub(self.hi[a])).max(0))
            .max()
            .unwrap_or(0);
        loop {
            // Every node not yet seen lies in a cell at Chebyshev distance
            // ≥ r from q's cell, hence at least (r − 1)·cell from p.
            if best != usize::MAX {
                let bound = (r - 1) as f64 * self.cell;
                if best_d < bound * bound {
                    return Some(best);
                }
            }
            if r as i128 > max_r {
                return (best != usize::MAX).then_some(best);
            }
            let mut visit = |k: Key| {
                budget -= 1;
                if let Some(v) = self.cells.get(&mix(k)) {
                    for &i in v {
                        let i = i as usize;
                        let d = (nodes[i] - p).norm_squared();
                        if d < best_d || (d == best_d && i < best) {
                            best_d = d;
                            best = i;
                        }
                    }
                }
            };
            let lo: Key = std::array::from_fn(|a| q[a].saturating_sub(r).max(self.lo[a]));
            let hi: Key = std::array::from_fn(|a| q[a].saturating_add(r).min(self.hi[a]));
            if (0..3).any(|a| lo[a] > hi[a]) {
                r += 1;
                continue;
            }
            let faces: Vec<i64> = if r == 0 {
                vec![]
            } else {
                [q[2] - r, q[2] + r].into_iter().filter(|z| (lo[2]..=hi[2]).contains(z)).collect()
            };
            for x in lo[0]..=hi[0] {
                if (x - q[0]).abs() == r {
                    // A whole x face of the shell.
                    for y in lo[1]..=hi[1] {
                        for z in lo[2]..=hi[2] {
                            visit([x, y, z]);
                        }
                    }
                    continue;
                }
                // Inside the x slab: the two y faces, then the z faces.
                for y in [q[1] - r, q[1] + r] {
                    if (lo[1]..=hi[1]).contains(&y) {
                        for z in lo[2]..=hi[2] {
                            visit([x, y, z]);
                        }
                    }
                }
                if !faces.is_empty() {
                    for y in (q[1] - r + 1).max(lo[1])..=(q[1] + r - 1).min(hi[1]) {
                        for &z in &faces {
                            visit([x, y, z]);
                        }
                    }
                }
            }
            if budget < 0 {
                return None;
            }
            r += 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// The index must give exactly the linear scan's answers, including the
    /// lowest-index tie rule, for 2D and 3D trees and far-away queries.
    #[test]
    fn index_matches_linear_scan() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for dim in [2, 3] {
            let pt = |rng: &mut ChaCha8Rng, s: f64| {
                let z = if dim == 3 { rng.random::<f64>() * s } else { 0.0 };
                Point::new(rng.random::<f64>() * s, rng.random::<f64>() * s, z)
            };
            let root = pt(&mut rng, 100.0);
            let mut plain = Tree::new(root);
            let mut hashed = Tree::with_index(root, 3.0);
            for k in 0..2000 {
                // Integer positions make exact ties common.
                let p = if k % 3 == 0 { pt(&mut rng, 100.0).map(f64::round) } else { pt(&mut rng, 100.0) };
                let parent = rng.random_range(0..plain.len());
                plain.push(p, parent);
                hashed.push(p, parent);
                let q = if k % 5 == 0 { pt(&mut rng, 400.0) - Point::repeat(150.0) } else { pt(&mut rng, 100.0) };
                let q = if k % 7 == 0 { q.map(f64::round) } else { q };
                assert_eq!(plain.nearest(&q), hashed.nearest(&q), "dim {dim} step {k} query {q:?}");
                let r = rng.random::<f64>() * 8.0;
                assert_eq!(plain.any_within(&q, r), hashed.any_within(&q, r));
                assert_eq!(plain.within(&q, r), hashed.within(&q, r));
            }
            assert_eq!(plain.cost(5), hashed.cost(5));
        }
    }

    #[test]
    fn nearest_cache_follows_the_tree() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let target = Point::new(50.0, 50.0, 0.0);
        let mut t = Tree::new(Point::zeros());
        let mut c = NearestCache::new(target);
        for _ in 0..300 {
            let p = Point::new(rng.random_range(0..100) as f64, rng.random_range(0..100) as f64, 0.0);
            let parent = rng.random_range(0..t.len());
            t.push(p, parent);
            assert_eq!(c.nearest(&t), t.nearest(&target));
        }
    }

    #[test]
    fn duplicate_positions_tie_to_lowest_index() {
        let mut t = Tree::with_index(Point::new(1.0, 1.0, 0.0), 1.0);
        t.push(Point::new(5.0, 5.0, 0.0), 0);
        t.push(Point::new(5.0, 5.0, 0.0), 1);
        t.push(Point::new(3.0, 3.0, 0.0), 0);
        assert_eq!(t.nearest(&Point::new(5.0, 5.0, 0.0)), 1);
        // Equally far from two nodes: the lower index wins.
        assert_eq!(t.nearest(&Point::new(2.0, 2.0, 0.0)), 0);
        assert_eq!(t.nearest(&Point::new(4.0, 4.0, 0.0)), 1);
        assert!((t.cost(2) - 32f64.sqrt()).abs() < 1e-12);
    }
}
