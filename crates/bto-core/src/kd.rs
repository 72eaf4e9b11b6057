//! The k-d tree over the cloud's points (kiddo's `ImmutableKdTree`).

use std::num::NonZeroUsize;

use kiddo::{ImmutableKdTree, SquaredEuclidean};

use crate::geom::Point;

#[derive(Debug, Clone, thiserror::Error)]
pub enum IndexError {
    #[error("cannot build the k-d tree: the cloud is empty")]
    Empty,
    #[error("cannot build the k-d tree: {0}")]
    Build(String),
}

/// Nearest-neighbour index over local f32 points.
pub struct KdIndex {
    tree: ImmutableKdTree<f32, 3>,
    len: usize,
}

impl KdIndex {
    pub fn build(points: &[[f32; 3]]) -> Result<Self, IndexError> {
        if points.is_empty() {
            return Err(IndexError::Empty);
        }
        let tree = ImmutableKdTree::new_from_slice(points).map_err(|e| IndexError::Build(format!("{e:?}")))?;
        Ok(Self { tree, len: points.len() })
    }

    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    fn q(p: &Point) -> [f32; 3] {
        [p.x as f32, p.y as f32, p.z as f32]
    }

    /// Distance to the nearest point, and that point's index.
    pub fn nearest(&self, p: &Point) -> (f64, usize) {
        let nn = self.tree.query(&Self::q(p)).nearest_one::<SquaredEuclidean<f32>>().execute();
        ((nn.distance as f64).max(0.0).sqrt(), nn.item as usize)
    }

    /// Distance to the nearest point if one lies within `radius`, else
    /// `None` (the nearest point is then farther than `radius`).
    ///
    /// Far cheaper than [`KdIndex::nearest`] in open space: an unbounded
    /// query 10 m above a city visits every leaf its ball reaches (tens of
    /// microseconds on 11 M points), a query bounded at a few safe
    /// distances a handful (about one). The bound is widened by a
    /// millionth before it goes to f32 (see
    /// [`KdIndex::knn_distances_within`]), so `None` means that the
    /// distance `nearest` would report exceeds `radius`.
    pub fn nearest_within(&self, p: &Point, radius: f64) -> Option<f64> {
        self.knn_distances_within(&Self::q(p), 1, radius).first().copied()
    }

    /// Distances to the `k` nearest points within `radius`, ascending (fewer
    /// than `k` when fewer lie that close): the first `k` of
    /// [`KdIndex::knn_distances`] when all `k` are found, at a fraction of
    /// its cost in sparse surroundings.
    pub fn knn_distances_within(&self, p: &[f32; 3], k: usize, radius: f64) -> Vec<f64> {
        let Some(k) = NonZeroUsize::new(k) else {
            return Vec::new();
        };
        let r = radius.max(0.0) * (1.0 + 1e-6) + 1e-9;
        self.tree
            .query(p)
            .nearest_n::<SquaredEuclidean<f32>>(k)
            .within((r * r) as f32)
            .execute()
            .into_iter()
            .map(|n| (n.distance as f64).max(0.0).sqrt())
            .collect()
    }

    /// Every point within `radius` of `p` (in no order), widened as
    /// [`KdIndex::knn_distances_within`] widens its bound: a point the
    /// bounded queries would find is never missed.
    pub fn points_within(&self, p: &Point, radius: f64) -> Vec<[f32; 3]> {
        let r = radius.max(0.0) * (1.0 + 1e-6) + 1e-9;
        self.tree
            .query(&Self::q(p))
            .within::<SquaredEuclidean<f32>>((r * r) as f32)
            .unsorted()
            .with_points()
            .without_distances()
            .execute()
            .into_iter()
            .map(|n| n.point)
            .collect()
    }

    /// Distances to the `k` nearest points, ascending.
    pub fn knn_distances(&self, p: &[f32; 3], k: usize) -> Vec<f64> {
        self.knn_distances_within(p, k, f64::INFINITY)
    }
}
