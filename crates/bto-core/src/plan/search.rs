//! What every planner shares: the parameters, the control (cancel,
//! budgets, progress), the output, the query check, and the search set-up.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use rand::Rng;
use serde::{Deserialize, Serialize};

use super::tree::Tree;
use crate::geom::Point;
use crate::world::CollisionWorld;

/// Which planner to run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PlannerKind {
    /// Bidirectional target-oriented RRT (the paper's core).
    Bto,
    /// Plain RRT with goal bias.
    Rrt,
    /// Bidirectional RRT: both trees aim at each other's root.
    Birrt,
    /// RRT-Connect (Kuffner & LaValle).
    RrtConnect,
    /// RRT* with choose-parent and rewiring (anytime, fixed iteration count).
    RrtStar,
}

impl PlannerKind {
    pub const ALL: [PlannerKind; 5] =
        [PlannerKind::Bto, PlannerKind::Rrt, PlannerKind::Birrt, PlannerKind::RrtConnect, PlannerKind::RrtStar];

    pub fn name(self) -> &'static str {
        match self {
            PlannerKind::Bto => "bto",
            PlannerKind::Rrt => "rrt",
            PlannerKind::Birrt => "birrt",
            PlannerKind::RrtConnect => "rrt-connect",
            PlannerKind::RrtStar => "rrt-star",
        }
    }

    /// Does this planner grow two trees?
    pub fn bidirectional(self) -> bool {
        matches!(self, PlannerKind::Bto | PlannerKind::Birrt | PlannerKind::RrtConnect)
    }
}

impl std::fmt::Display for PlannerKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for PlannerKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        PlannerKind::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| format!("unknown planner '{s}' (expected one of bto, rrt, birrt, rrt-connect, rrt-star)"))
    }
}

/// Parameters shared by all planners.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct PlanParams {
    /// Maximum edge length (the paper's step size).
    pub step: f64,
    /// Tree-connection threshold; also the minimum distance between nodes of
    /// one tree (BTO-RRT rejects new nodes closer than this to existing ones).
    pub threshold: f64,
    /// Iteration budget (RRT* always runs exactly this many iterations).
    pub max_iters: usize,
    /// BTO-RRT: probability of a random sample even when the straight
    /// extension is free. The paper uses 0 (random only when blocked); the
    /// authors' code used 0.1.
    pub random_prob: f64,
    /// Baselines: probability of sampling the goal (or the other tree's root).
    pub goal_bias: f64,
    /// RRT*: neighbourhood constant γ in `r = min(γ (ln n / n)^(1/d), step)`;
    /// 0 derives Karaman & Frazzoli's γ* from the volume of the bounds.
    pub rrt_star_gamma: f64,
    /// BTO-RRT's anytime mode: iterations to keep searching after the first
    /// join, recording every join and returning the cheapest (0 = stop at
    /// the first join, as the authors' code does).
    #[serde(default)]
    pub anytime_iters: usize,
}

impl PlanParams {
    /// The paper's 2D settings: step 20 px, threshold 10 px.
    pub fn paper_2d() -> Self {
        Self::for_step(20.0)
    }

    /// Defaults for a step size: the connection threshold is half the step.
    pub fn for_step(step: f64) -> Self {
        Self { step, threshold: step / 2.0, ..Self::default() }
    }

    /// Reject parameters that would make the planner loop forever or panic.
    pub fn validate(&self) -> Result<(), PlanError> {
        let bad = |what: &str, v: f64| PlanError::BadParam(format!("{what} must be a positive finite number, got {v}"));
        if !(self.step.is_finite() && self.step > 0.0) {
            return Err(bad("step", self.step));
        }
        if !(self.threshold.is_finite() && self.threshold > 0.0) {
            return Err(bad("threshold", self.threshold));
        }
        if self.max_iters == 0 {
            return Err(PlanError::BadParam("max_iters must be at least 1".into()));
        }
        for (what, v) in [("random_prob", self.random_prob), ("goal_bias", self.goal_bias)] {
            if !(0.0..=1.0).contains(&v) {
                return Err(PlanError::BadParam(format!("{what} must lie in [0, 1], got {v}")));
            }
        }
        if !(self.rrt_star_gamma.is_finite() && self.rrt_star_gamma >= 0.0) {
            return Err(PlanError::BadParam(format!(
                "rrt_star_gamma must be 0 (auto) or a positive finite number, got {}",
                self.rrt_star_gamma
            )));
        }
        Ok(())
    }
}

impl Default for PlanParams {
    fn default() -> Self {
        Self {
            step: 20.0,
            threshold: 10.0,
            max_iters: 20_000,
            random_prob: 0.0,
            goal_bias: 0.05,
            rrt_star_gamma: 0.0,
            anytime_iters: 0,
        }
    }
}

/// A snapshot handed to the progress callback.
pub struct Progress<'a> {
    pub iteration: usize,
    /// The start tree, then (for bidirectional planners) the goal tree.
    pub trees: [&'a Tree; 2],
}

/// Run-time control of a planner: cancel flag, wall-clock budget, progress.
///
/// The budget bounds the search; the pipeline's optimisation steps get the
/// same budget again from the moment the search ends (so a search that ran
/// out of time with a path still has its path optimised). Cancel stops
/// everything.
#[derive(Default, Clone, Copy)]
pub struct Control<'a> {
    pub cancel: Option<&'a AtomicBool>,
    pub deadline: Option<Instant>,
    /// The duration behind `deadline`, when it was set as a budget.
    pub budget: Option<Duration>,
    /// Called every `progress_every` iterations (0 = never).
    pub progress: Option<&'a (dyn Fn(&Progress<'_>) + Sync)>,
    pub progress_every: usize,
}

impl<'a> Control<'a> {
    pub fn with_cancel(mut self, flag: &'a AtomicBool) -> Self {
        self.cancel = Some(flag);
        self
    }
    pub fn with_time_budget(mut self, budget: Duration) -> Self {
        self.deadline = Some(Instant::now() + budget);
        self.budget = Some(budget);
        self
    }

    /// The control for the steps after the search: the same cancel flag, a
    /// fresh copy of the budget (or the same deadline when none was given as
    /// a budget), no progress callback.
    pub fn after_search(&self) -> Control<'a> {
        Control {
            cancel: self.cancel,
            deadline: self.budget.map(|b| Instant::now() + b).or(self.deadline),
            budget: self.budget,
            progress: None,
            progress_every: 0,
        }
    }

    /// The same cancel flag and deadline, without the progress callback.
    pub fn silent(&self) -> Control<'a> {
        Control { progress: None, progress_every: 0, ..*self }
    }

    /// Why the loop must stop now, if it must.
    pub fn should_stop(&self) -> Option<StopReason> {
        if self.cancel.is_some_and(|c| c.load(Ordering::Relaxed)) {
            return Some(StopReason::Cancelled);
        }
        if self.deadline.is_some_and(|d| Instant::now() >= d) {
            return Some(StopReason::TimeBudget);
        }
        None
    }

    pub(crate) fn report(&self, iteration: usize, a: &Tree, b: &Tree) {
        if let Some(cb) = self.progress
            && self.progress_every > 0
            && iteration.is_multiple_of(self.progress_every)
        {
            cb(&Progress { iteration, trees: [a, b] });
        }
    }
}

/// Why a planner stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StopReason {
    Found,
    IterationBudget,
    TimeBudget,
    Cancelled,
}

/// What a planner returns: the path when found, and always the trees.
#[derive(Debug, Clone)]
pub struct PlanOutput {
    pub planner: PlannerKind,
    /// Start … goal, each segment collision free; `None` when not found.
    pub path: Option<Vec<Point>>,
    /// Tree rooted at the start.
    pub start_tree: Tree,
    /// Tree rooted at the goal (empty for single-tree planners).
    pub goal_tree: Tree,
    pub iterations: usize,
    pub stop: StopReason,
}

/// Input errors: the planner refuses to start.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlanError {
    #[error("start {} {reason}", fmt_point(point, *dim))]
    BadStart { point: Point, dim: usize, reason: crate::world::Invalid },
    #[error("goal {} {reason}", fmt_point(point, *dim))]
    BadGoal { point: Point, dim: usize, reason: crate::world::Invalid },
    #[error("invalid planner parameter: {0}")]
    BadParam(String),
}

impl PlanError {
    /// Report the start or goal in another frame (e.g. a cloud's file
    /// coordinates instead of the local planning frame).
    pub fn map_points(self, f: impl Fn(&Point) -> Point) -> Self {
        match self {
            PlanError::BadStart { point, dim, reason } => PlanError::BadStart { point: f(&point), dim, reason },
            PlanError::BadGoal { point, dim, reason } => PlanError::BadGoal { point: f(&point), dim, reason },
            other => other,
        }
    }
}

pub(crate) fn fmt_point(p: &Point, dim: usize) -> String {
    if dim == 2 { format!("({}, {})", p.x, p.y) } else { format!("({}, {}, {})", p.x, p.y, p.z) }
}

/// Check start, goal and parameters before any planner runs.
pub fn validate_query<W: CollisionWorld + ?Sized>(
    world: &W,
    start: &Point,
    goal: &Point,
    params: &PlanParams,
) -> Result<(), PlanError> {
    params.validate()?;
    let diagonal = world.bounds().size().norm();
    if params.step > diagonal {
        return Err(PlanError::BadParam(format!(
            "step {} is larger than the planning volume (its diagonal is {diagonal:.3}); \
             use a step of at most {diagonal:.3}",
            params.step
        )));
    }
    if let Some(reason) = world.why_invalid(start) {
        return Err(PlanError::BadStart { point: *start, dim: world.dim(), reason });
    }
    if let Some(reason) = world.why_invalid(goal) {
        return Err(PlanError::BadGoal { point: *goal, dim: world.dim(), reason });
    }
    if (start - goal).norm() < 1e-9 {
        return Err(PlanError::BadGoal {
            point: *goal,
            dim: world.dim(),
            reason: crate::world::Invalid::CoincidesWithStart,
        });
    }
    Ok(())
}

/// One search, as every planner gets it: the world, the (validated) start
/// and goal, the parameters, the seeded random numbers and the control
/// (cancel, budgets, progress).
pub(crate) struct Search<'a, 'c, W: ?Sized, R: ?Sized> {
    pub world: &'a W,
    pub start: Point,
    pub goal: Point,
    pub params: &'a PlanParams,
    pub rng: &'a mut R,
    pub control: &'a Control<'c>,
}

/// A search tree rooted at `root`, with the spatial hash every planner uses.
pub(crate) fn search_tree(root: Point, params: &PlanParams) -> Tree {
    Tree::with_index(root, index_cell(params))
}

/// One RRT extension: from the node of `tree` nearest `sample`, a step of
/// at most `step` toward it; the new node's index when that segment is
/// free (`None`: no progress, or blocked).
pub(crate) fn extend_once<W: CollisionWorld + ?Sized>(
    world: &W,
    tree: &mut Tree,
    sample: &Point,
    step: f64,
) -> Option<usize> {
    let near = tree.nearest(sample);
    let x_near = tree.nodes[near];
    let x_new = crate::geom::steer(&x_near, sample, step);
    if x_new == x_near || !world.segment_free(&x_near, &x_new) {
        return None;
    }
    Some(tree.push(x_new, near))
}

/// Join a path from the start tree (ending at node `a`) with one from the
/// goal tree (starting at node `b`): start … a, b … goal.
pub(crate) fn join_trees(ta: &Tree, a: usize, tb: &Tree, b: usize) -> Vec<Point> {
    let mut path = ta.branch(a);
    path.reverse(); // root(start) … a
    path.extend(tb.branch(b)); // b … root(goal)
    path
}

/// Cell side of the trees' spatial hash: 16 connection thresholds. Most
/// nearest-node queries are uniform samples far from the tree; small cells
/// make them walk many empty shells. On the street-level Delft search
/// (BENCHMARKS.md) 1× gave 47 k iterations/s, 4× 63 k, 16× 95 k, 32× 70 k,
/// against 39 k for the linear scan. The answers never depend on it.
pub(crate) fn index_cell(params: &PlanParams) -> f64 {
    16.0 * params.threshold.min(params.step)
}

/// A uniform random sample in the world's bounds.
pub(crate) fn random_sample<W: CollisionWorld + ?Sized, R: Rng + ?Sized>(world: &W, rng: &mut R) -> Point {
    world.bounds().sample(rng)
}
