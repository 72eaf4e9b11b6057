//! A search tree: nodes with parent links.

use crate::geom::Point;

/// A rooted tree of positions. Node 0 is the root.
#[derive(Debug, Clone, Default)]
pub struct Tree {
    pub nodes: Vec<Point>,
    /// `parents[i]` is the parent of node `i`; `None` for the root.
    pub parents: Vec<Option<usize>>,
}

impl Tree {
    pub fn new(root: Point) -> Self {
        Self { nodes: vec![root], parents: vec![None] }
    }

    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    pub fn push(&mut self, p: Point, parent: usize) -> usize {
        self.nodes.push(p);
        self.parents.push(Some(parent));
        self.nodes.len() - 1
    }

    /// Index of the node nearest to `p` (the tree is never empty once built).
    pub fn nearest(&self, p: &Point) -> usize {
        let mut best = 0;
        let mut best_d = f64::INFINITY;
        for (i, n) in self.nodes.iter().enumerate() {
            let d = (n - p).norm_squared();
            if d < best_d {
                best_d = d;
                best = i;
            }
        }
        best
    }

    /// Distance from `p` to the nearest node.
    pub fn nearest_distance(&self, p: &Point) -> f64 {
        (self.nodes[self.nearest(p)] - p).norm()
    }

    /// Nodes within `r` of `p`.
    pub fn within(&self, p: &Point, r: f64) -> Vec<usize> {
        let r2 = r * r;
        self.nodes.iter().enumerate().filter(|(_, n)| (*n - p).norm_squared() <= r2).map(|(i, _)| i).collect()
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
