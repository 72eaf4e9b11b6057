//! Planning as async tasks: the UI never blocks, trees stream back while
//! the search runs, cancel works mid-search, and a new request cancels the
//! running one.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use bevy::prelude::*;
use bevy::tasks::{AsyncComputeTaskPool, Task, futures::check_ready};

use bto_core::cloud::PointCloud;
use bto_core::plan::Progress;
use bto_core::scene::Scene;
use bto_core::world::GroundGrid;
use bto_core::{Control, PipelineResult, Point, StopReason, Tree};

use crate::app::sets::SimSystems;
use crate::app::sim::cloud::{LoadedCloud, PlanningScene, SceneReady, WidenCorridor};
use crate::app::sim::scenario::ActiveScenario;
use crate::app::wake::TaskWake;
pub use crate::mission::plan::{FailureKind, PlanFailure};
use crate::mission::plan::{Planned, plan_scenario};
use crate::mission::scenario::Scenario;

/// Plan the current scenario (cancels a running search first).
#[derive(Message, Debug, Clone, Default)]
pub struct PlanRequest;

/// Stop the running search.
#[derive(Message, Debug, Clone, Default)]
pub struct CancelPlan;

impl PlanStatus {
    /// What the panel says.
    pub fn label(&self) -> String {
        match self {
            PlanStatus::Idle => "not planned".into(),
            PlanStatus::Queued => "waiting for the scene".into(),
            PlanStatus::Running => "searching".into(),
            PlanStatus::Cancelling => "cancelling".into(),
            PlanStatus::Done => "path found".into(),
            PlanStatus::NoPath(StopReason::IterationBudget) => "no path within the iteration budget".into(),
            PlanStatus::NoPath(StopReason::TimeBudget) => "no path within the time limit".into(),
            PlanStatus::NoPath(s) => format!("no path ({s:?})"),
            PlanStatus::Cancelled => "cancelled".into(),
            PlanStatus::Failed(f) => f.message.clone(),
        }
    }
}

#[derive(Debug, Clone, PartialEq)]
pub enum PlanStatus {
    Idle,
    /// Waiting for the scene.
    Queued,
    Running,
    Cancelling,
    Done,
    NoPath(StopReason),
    Cancelled,
    Failed(PlanFailure),
}

/// A search tree as drawn: positions and parent links only.
#[derive(Default, Clone, Debug, PartialEq)]
pub struct TreeView {
    pub nodes: Vec<Point>,
    pub parents: Vec<Option<usize>>,
}

impl TreeView {
    /// Bring this copy up to `tree` by copying only what changed: the new
    /// nodes, and the parent links that changed (RRT* rewires). Returns the
    /// lowest index that changed (`None`: nothing did).
    pub fn sync(&mut self, tree: &Tree) -> Option<usize> {
        self.sync_parts(&tree.nodes, &tree.parents)
    }

    fn sync_parts(&mut self, nodes: &[Point], parents: &[Option<usize>]) -> Option<usize> {
        // Another tree (a new search, another anytime restart): start over.
        let old = self.nodes.len();
        if old > nodes.len() || (old > 0 && (self.nodes[0] != nodes[0] || self.nodes[old - 1] != nodes[old - 1])) {
            self.nodes.clear();
            self.parents.clear();
            self.fill(nodes, parents);
            return Some(0);
        }
        self.fill(nodes, parents)
    }

    fn fill(&mut self, nodes: &[Point], parents: &[Option<usize>]) -> Option<usize> {
        let old = self.nodes.len();
        let mut first = (nodes.len() > old).then_some(old);
        for (i, (mine, theirs)) in self.parents.iter_mut().zip(parents).enumerate() {
            if mine != theirs {
                *mine = *theirs;
                first = Some(first.map_or(i, |f: usize| f.min(i)));
            }
        }
        self.nodes.extend_from_slice(&nodes[old..]);
        self.parents.extend_from_slice(&parents[old..]);
        first
    }

    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// Edges (child, parent) of the nodes `from..to`.
    pub fn edges(&self, from: usize, to: usize) -> impl Iterator<Item = (Point, Point)> + '_ {
        let to = to.min(self.nodes.len());
        (from.min(to)..to).filter_map(|i| self.parents[i].map(|p| (self.nodes[i], self.nodes[p])))
    }
}

/// The search trees as they grow (from the running or the last search):
/// updated in place with only what changed (see [`TreeView::sync`]), and
/// only when something did, so that its change detection says when to redraw.
#[derive(Resource, Default, Clone, Debug)]
pub struct LiveTrees {
    pub iteration: usize,
    pub start: TreeView,
    pub goal: TreeView,
    /// Lowest node index changed in each tree since the last redraw.
    pub dirty_from: [Option<usize>; 2],
}

impl LiveTrees {
    /// Copy what changed in the trees (start, goal) into this view.
    pub fn sync(&mut self, iteration: usize, start: &Tree, goal: &Tree) {
        let changed = [self.start.sync(start), self.goal.sync(goal)];
        self.mark(iteration, changed);
    }

    /// Copy what changed in another view (the task's) into this one.
    pub fn sync_from(&mut self, other: &LiveTrees) {
        let changed = [
            self.start.sync_parts(&other.start.nodes, &other.start.parents),
            self.goal.sync_parts(&other.goal.nodes, &other.goal.parents),
        ];
        self.mark(other.iteration, changed);
    }

    fn mark(&mut self, iteration: usize, changed: [Option<usize>; 2]) {
        for (d, c) in self.dirty_from.iter_mut().zip(changed) {
            if let Some(c) = c {
                *d = Some(d.map_or(c, |d| d.min(c)));
            }
        }
        self.iteration = iteration;
    }
}

/// The trees the planning task reports into, and whether it has since the
/// app last copied them.
#[derive(Default)]
struct SharedTrees {
    trees: LiveTrees,
    fresh: bool,
}

/// A finished search.
pub struct PlanOutcome {
    /// The scenario as it was when this plan was requested.
    pub scenario: Scenario,
    pub result: PipelineResult,
    pub scene: Arc<Scene>,
    /// The cloud planned in (its origin maps local → file coordinates).
    pub cloud: Arc<PointCloud>,
    /// A rover's drivable ground (it planned on it).
    pub ground: Option<Arc<GroundGrid>>,
    /// A flown mission file's speed per segment of the smoothed stage, m/s.
    pub speeds: Option<Vec<f64>>,
    pub start: Point,
    pub goal: Point,
    /// What the user should know about the plan (a moved start or goal).
    pub notes: Vec<String>,
    /// The parameters it planned with (replans use them too).
    pub params: bto_core::PipelineParams,
    pub elapsed: Duration,
}

/// What a planning task returns.
type JobResult = Result<Planned, PlanFailure>;

struct Job {
    scenario: Scenario,
    task: Task<JobResult>,
    cancel: Arc<AtomicBool>,
    live: Arc<Mutex<SharedTrees>>,
    scene: Arc<Scene>,
    cloud: Arc<PointCloud>,
    start: Point,
    goal: Point,
    started: Instant,
}

/// Where planning is, and the last finished plan: they change together
/// (a search ends with both), and only on a transition.
#[derive(Resource)]
pub struct PlanState {
    pub status: PlanStatus,
    pub outcome: Option<Arc<PlanOutcome>>,
}

impl Default for PlanState {
    fn default() -> Self {
        Self { status: PlanStatus::Idle, outcome: None }
    }
}

impl PlanState {
    /// A search task is running (it may be winding down after a cancel).
    pub fn is_running(&self) -> bool {
        matches!(self.status, PlanStatus::Running | PlanStatus::Cancelling)
    }
}

/// The planning plugin's own bookkeeping: the queued request, the running
/// task and the cancelled ones still winding down.
#[derive(Resource, Default)]
pub struct PlanJobs {
    pending: bool,
    auto_planned: bool,
    job: Option<Job>,
    /// Jobs cancelled but not yet finished (dropped when they end).
    draining: Vec<Job>,
}

pub struct PlanningPlugin;

impl Plugin for PlanningPlugin {
    fn build(&self, app: &mut App) {
        app.add_message::<PlanRequest>()
            .add_message::<CancelPlan>()
            .init_resource::<PlanState>()
            .init_resource::<LiveTrees>()
            .init_resource::<PlanJobs>()
            .add_systems(Update, (queue_requests, start_job, poll_job).chain().in_set(SimSystems::Plan));
    }
}

fn cancel_running(jobs: &mut PlanJobs) {
    if let Some(job) = jobs.job.take() {
        job.cancel.store(true, Ordering::Relaxed);
        jobs.draining.push(job);
    }
}

fn queue_requests(
    mut requests: MessageReader<PlanRequest>,
    mut cancels: MessageReader<CancelPlan>,
    mut ready: MessageReader<SceneReady>,
    scenario: Res<ActiveScenario>,
    mut state: ResMut<PlanState>,
    mut jobs: ResMut<PlanJobs>,
) {
    if cancels.read().count() > 0
        && let Some(job) = &jobs.job
    {
        job.cancel.store(true, Ordering::Relaxed);
        state.status = PlanStatus::Cancelling;
    }
    let scene_ready = ready.read().count() > 0;
    let auto = scene_ready && scenario.plan_on_load && !jobs.auto_planned;
    if requests.read().count() > 0 || auto {
        jobs.auto_planned = true;
        cancel_running(&mut jobs);
        jobs.pending = true;
        state.status = PlanStatus::Queued;
    }
}

fn start_job(
    scenario: Res<ActiveScenario>,
    loaded: Res<LoadedCloud>,
    planning: Res<PlanningScene>,
    mut state: ResMut<PlanState>,
    mut jobs: ResMut<PlanJobs>,
    wake: Res<TaskWake>,
) {
    if !jobs.pending {
        return;
    }
    let (Some(scene), Some(cloud)) = (planning.scene.clone(), planning.cloud.clone()) else {
        return; // stays queued until the scene is ready
    };
    jobs.pending = false;
    let start = cloud.to_local(&scenario.start_point());
    let goal = cloud.to_local(&scenario.goal_point());
    let task_scenario = scenario.clone();
    let task_cloud = cloud.clone();
    let task_grid = loaded.grid.clone();
    let task_ground = planning.ground.as_ref().and_then(|g| g.as_ref().ok().cloned());
    let budget = crate::mission::settings::time_budget(&scenario);
    let cancel = Arc::new(AtomicBool::new(false));
    let live = Arc::new(Mutex::new(SharedTrees::default()));
    let (task_scene, task_cancel, task_live) = (scene.clone(), cancel.clone(), live.clone());
    let done = wake.on_drop();
    let task = AsyncComputeTaskPool::get().spawn(async move {
        let _done = done;
        // Only the new nodes (and rewired links) are copied.
        let report = |p: &Progress<'_>| {
            if let Ok(mut l) = task_live.lock() {
                l.trees.sync(p.iteration, p.trees[0], p.trees[1]);
                l.fresh = true;
            }
        };
        let mut control = Control::default();
        if let Some(b) = budget {
            control = control.with_time_budget(b);
        }
        let control = Control { cancel: Some(&task_cancel), progress: Some(&report), progress_every: 10, ..control };
        plan_scenario(&task_scenario, &task_scene, &task_cloud, task_grid.as_deref(), task_ground, &control)
    });
    state.status = PlanStatus::Running;
    let scenario = scenario.0.clone();
    jobs.job = Some(Job { scenario, task, cancel, live, scene, cloud, start, goal, started: Instant::now() });
}

fn poll_job(
    mut state: ResMut<PlanState>,
    mut jobs: ResMut<PlanJobs>,
    mut trees: ResMut<LiveTrees>,
    loaded: Res<LoadedCloud>,
    mut widen: MessageWriter<WidenCorridor>,
) {
    // Finished cancelled jobs are simply dropped.
    jobs.draining.retain_mut(|j| check_ready(&mut j.task).is_none());
    let Some(job) = jobs.job.as_mut() else { return };
    // Copy what changed since the last frame, and only when something did.
    if let Ok(mut l) = job.live.lock()
        && l.fresh
    {
        l.fresh = false;
        trees.sync_from(&l.trees);
    }
    let Some(result) = check_ready(&mut job.task) else { return };
    let job = jobs.job.take().expect("checked above");
    match result {
        Err(e) => {
            warn!("planning refused: {e}");
            // Nothing older than the refused request stays on screen.
            *state = PlanState { status: PlanStatus::Failed(e), outcome: None };
            let empty = Tree::default();
            trees.sync(0, &empty, &empty);
        }
        Ok(Planned { result, params, ground, speeds, ends, notes }) => {
            for n in &notes {
                info!("{n}");
            }
            let (s, g) = (&result.plan.start_tree, &result.plan.goal_tree);
            trees.sync(result.plan.iterations, s, g);
            let status = match result.plan.stop {
                StopReason::Found => PlanStatus::Done,
                StopReason::Cancelled => PlanStatus::Cancelled,
                other => PlanStatus::NoPath(other),
            };
            // No path inside the corridor read: plan again in the wider
            // one once it is read (the same request, still queued).
            let current = loaded.cloud.is_some() && loaded.read.as_ref().is_some_and(|r| r.wider.is_some());
            if matches!(status, PlanStatus::NoPath(_)) && current {
                widen.write(WidenCorridor);
                jobs.pending = true;
                *state = PlanState { status: PlanStatus::Queued, outcome: None };
                return;
            }
            let elapsed = job.started.elapsed();
            log_finished(&status, &result, elapsed);
            let outcome = Arc::new(PlanOutcome {
                scenario: job.scenario,
                result,
                scene: job.scene,
                cloud: job.cloud,
                ground,
                speeds,
                start: ends.map_or(job.start, |e| e[0]),
                goal: ends.map_or(job.goal, |e| e[1]),
                notes,
                params,
                elapsed,
            });
            *state = PlanState { status, outcome: Some(outcome) };
        }
    }
}

fn log_finished(status: &PlanStatus, result: &PipelineResult, elapsed: Duration) {
    match status {
        PlanStatus::Done => info!(
            "path found in {:.0} ms: {}",
            elapsed.as_secs_f64() * 1e3,
            result
                .stages
                .iter()
                .map(|s| format!("{} {:.1} m", s.name.as_str(), s.length))
                .collect::<Vec<_>>()
                .join(", ")
        ),
        s => warn!("no path: {s:?} after {} iterations", result.plan.iterations),
    }
    if let Some(e) = &result.smooth_error {
        warn!("{e}");
    }
}
