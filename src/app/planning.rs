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
use bto_core::vehicle::{VehicleKind, ground_plan};
use bto_core::world::GroundGrid;
use bto_core::{Control, Pipeline, PipelineParams, PipelineResult, PlanParams, Point, StopReason, Tree};

use super::SimSystems;
use super::cloud::{CloudState, SceneReady};
use super::scenario::Scenario;

/// Plan the current scenario (cancels a running search first).
#[derive(Message, Debug, Clone, Default)]
pub struct PlanRequest;

/// Stop the running search.
#[derive(Message, Debug, Clone, Default)]
pub struct CancelPlan;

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
    Failed(String),
}

/// Trees as they grow, shared with the planning task.
#[derive(Default, Clone)]
pub struct LiveTrees {
    pub version: u64,
    pub iteration: usize,
    pub start: Tree,
    pub goal: Tree,
}

/// A finished search.
pub struct PlanOutcome {
    pub result: PipelineResult,
    pub scene: Arc<Scene>,
    /// The cloud planned in (its origin maps local → file coordinates).
    pub cloud: Arc<PointCloud>,
    /// A rover's drivable ground (it planned on it).
    pub ground: Option<Arc<GroundGrid>>,
    pub start: Point,
    pub goal: Point,
    pub elapsed: Duration,
}

/// What a planning task returns.
type JobResult = Result<(PipelineResult, Option<Arc<GroundGrid>>), String>;

struct Job {
    task: Task<JobResult>,
    cancel: Arc<AtomicBool>,
    live: Arc<Mutex<LiveTrees>>,
    scene: Arc<Scene>,
    cloud: Arc<PointCloud>,
    start: Point,
    goal: Point,
    started: Instant,
}

#[derive(Resource)]
pub struct PlanState {
    pub status: PlanStatus,
    /// Latest tree snapshot (from the running or last search).
    pub live: LiveTrees,
    pub outcome: Option<Arc<PlanOutcome>>,
    /// Bumped when `outcome` changes.
    pub outcome_version: u64,
    pending: bool,
    auto_planned: bool,
    job: Option<Job>,
    /// Jobs cancelled but not yet finished (dropped when they end).
    draining: Vec<Job>,
}

impl Default for PlanState {
    fn default() -> Self {
        Self {
            status: PlanStatus::Idle,
            live: LiveTrees::default(),
            outcome: None,
            outcome_version: 0,
            pending: false,
            auto_planned: false,
            job: None,
            draining: Vec::new(),
        }
    }
}

impl PlanState {
    pub fn is_running(&self) -> bool {
        self.job.is_some()
    }
}

pub struct PlanningPlugin;

impl Plugin for PlanningPlugin {
    fn build(&self, app: &mut App) {
        app.add_message::<PlanRequest>()
            .add_message::<CancelPlan>()
            .init_resource::<PlanState>()
            .add_systems(Update, (queue_requests, start_job, poll_job).chain().in_set(SimSystems::Plan));
    }
}

fn cancel_running(state: &mut PlanState) {
    if let Some(job) = state.job.take() {
        job.cancel.store(true, Ordering::Relaxed);
        state.draining.push(job);
    }
}

fn queue_requests(
    mut requests: MessageReader<PlanRequest>,
    mut cancels: MessageReader<CancelPlan>,
    mut ready: MessageReader<SceneReady>,
    scenario: Res<Scenario>,
    mut state: ResMut<PlanState>,
) {
    if cancels.read().count() > 0 && state.job.is_some() {
        if let Some(job) = &state.job {
            job.cancel.store(true, Ordering::Relaxed);
        }
        state.status = PlanStatus::Cancelling;
    }
    let scene_ready = ready.read().count() > 0;
    let auto = scene_ready && scenario.plan_on_load && !state.auto_planned;
    if requests.read().count() > 0 || auto {
        state.auto_planned = true;
        cancel_running(&mut state);
        state.pending = true;
        state.status = PlanStatus::Queued;
    }
}

/// Pipeline parameters for a scenario in a scene.
pub fn pipeline_params(scenario: &Scenario, scene: &Scene) -> PipelineParams {
    let p = &scenario.params;
    let step = p.step.unwrap_or(scene.step);
    let planner = scenario.planner.into();
    let mut params = scene.pipeline_params();
    params.planner = planner;
    params.plan = PlanParams {
        max_iters: p.max_iters,
        threshold: p.threshold.unwrap_or(step / 2.0),
        random_prob: p.random_prob,
        ..PlanParams::for_step(step)
    };
    params.upsample_iters = p.upsample_iters;
    params.seed = p.seed;
    p.apply_search_options(&mut params);
    params
}

/// Pipeline parameters for a rover on its ground grid.
pub fn ground_pipeline_params(scenario: &Scenario, scene: &Scene, grid: &GroundGrid) -> PipelineParams {
    let p = &scenario.params;
    let mut params = ground_plan::ground_params(grid, p.step.unwrap_or(scene.step));
    params.planner = scenario.planner.into();
    params.plan.max_iters = p.max_iters;
    params.plan.random_prob = p.random_prob;
    if let Some(t) = p.threshold {
        params.plan.threshold = t;
    }
    params.upsample_iters = p.upsample_iters;
    params.seed = p.seed;
    p.apply_search_options(&mut params);
    params
}

/// Plan a scenario in its scene: in the air, or for a rover on the ground
/// grid (built here). Errors name points in file coordinates. The app, the
/// headless runner and the tests all plan through this.
pub fn plan_scenario(
    scenario: &Scenario,
    scene: &Scene,
    cloud: &PointCloud,
    control: &Control<'_>,
) -> Result<(PipelineResult, Option<Arc<GroundGrid>>), String> {
    let start = cloud.to_local(&scenario.start_point());
    let goal = cloud.to_local(&scenario.goal_point());
    let to_file = |p: &Point| cloud.to_file(p);
    if scenario.vehicle.kind == VehicleKind::Rover {
        let margin = bto_core::vehicle::ROVER_TRACKING_MARGIN + scenario.params.vehicle_radius;
        let grid =
            ground_plan::ground_grid(cloud, scene, &scenario.vehicle.rover, margin).map_err(|e| e.to_string())?;
        let params = ground_pipeline_params(scenario, scene, &grid);
        let r = ground_plan::plan_on_ground(&grid, start, goal, &params, control)
            .map_err(|e| e.map_points(to_file).to_string())?;
        return Ok((r, Some(Arc::new(grid))));
    }
    let params = pipeline_params(scenario, scene);
    Pipeline::run(&scene.world, start, goal, &params, control)
        .map(|r| (r, None))
        .map_err(|e| e.map_points(to_file).to_string())
}

fn start_job(scenario: Res<Scenario>, clouds: Res<CloudState>, mut state: ResMut<PlanState>) {
    if !state.pending {
        return;
    }
    let (Some(scene), Some(cloud)) = (clouds.scene.clone(), clouds.planning.clone()) else {
        return; // stays queued until the scene is ready
    };
    state.pending = false;
    let start = cloud.to_local(&scenario.start_point());
    let goal = cloud.to_local(&scenario.goal_point());
    let task_scenario = scenario.clone();
    let task_cloud = cloud.clone();
    let budget = Duration::from_secs_f64(scenario.params.time_limit);
    let cancel = Arc::new(AtomicBool::new(false));
    let live = Arc::new(Mutex::new(LiveTrees::default()));
    state.live = LiveTrees::default();
    let (task_scene, task_cancel, task_live) = (scene.clone(), cancel.clone(), live.clone());
    let task = AsyncComputeTaskPool::get().spawn(async move {
        let report = |p: &Progress<'_>| {
            if let Ok(mut l) = task_live.lock() {
                l.version += 1;
                l.iteration = p.iteration;
                l.start = p.trees[0].clone();
                l.goal = p.trees[1].clone();
            }
        };
        let control = Control {
            cancel: Some(&task_cancel),
            progress: Some(&report),
            progress_every: 10,
            ..Control::default().with_time_budget(budget)
        };
        plan_scenario(&task_scenario, &task_scene, &task_cloud, &control)
    });
    state.status = PlanStatus::Running;
    state.job = Some(Job { task, cancel, live, scene, cloud, start, goal, started: Instant::now() });
}

fn poll_job(mut state: ResMut<PlanState>) {
    // Finished cancelled jobs are simply dropped.
    state.draining.retain_mut(|j| check_ready(&mut j.task).is_none());
    let Some(job) = state.job.as_mut() else { return };
    let snapshot = job.live.lock().ok().map(|l| (l.version, l.clone()));
    if let Some((version, live)) = snapshot
        && version != state.live.version
    {
        state.live = live;
    }
    let job = state.job.as_mut().expect("checked above");
    let Some(result) = check_ready(&mut job.task) else { return };
    let job = state.job.take().expect("checked above");
    match result {
        Err(e) => {
            warn!("planning refused: {e}");
            state.status = PlanStatus::Failed(e);
            // Nothing older than the refused request stays on screen.
            state.outcome = None;
            state.outcome_version += 1;
            state.live = LiveTrees { version: state.live.version + 1, ..Default::default() };
        }
        Ok((result, ground)) => {
            state.live = LiveTrees {
                version: state.live.version + 1,
                iteration: result.plan.iterations,
                start: result.plan.start_tree.clone(),
                goal: result.plan.goal_tree.clone(),
            };
            state.status = match result.plan.stop {
                StopReason::Found => PlanStatus::Done,
                StopReason::Cancelled => PlanStatus::Cancelled,
                other => PlanStatus::NoPath(other),
            };
            let elapsed = job.started.elapsed();
            match &state.status {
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
            state.outcome = Some(Arc::new(PlanOutcome {
                result,
                scene: job.scene,
                cloud: job.cloud,
                ground,
                start: job.start,
                goal: job.goal,
                elapsed,
            }));
            state.outcome_version += 1;
        }
    }
}
