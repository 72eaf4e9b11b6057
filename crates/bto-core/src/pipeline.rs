//! The whole BTO-RRT pipeline: core planner, then down-sample, up-sample and
//! key-point smoothing, with every stage's path, length and time kept.

use std::time::Instant;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::geom::{Point, path_length};
use crate::plan::{self, Control, PlanError, PlanOutput, PlanParams, PlannerKind, StopReason};
use crate::smooth::{self, SmoothError, SmoothParams, SmoothedPath};
use crate::world::CollisionWorld;

/// Everything that decides a run. The same parameters and seed give the same
/// result, bit for bit.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct PipelineParams {
    pub planner: PlannerKind,
    pub plan: PlanParams,
    /// Run the three optimisation steps after the core planner (BTO-RRT does;
    /// the baselines report their raw path unless asked).
    pub optimize: bool,
    pub upsample_iters: usize,
    pub smooth: SmoothParams,
    pub seed: u64,
}

impl Default for PipelineParams {
    fn default() -> Self {
        Self {
            planner: PlannerKind::Bto,
            plan: PlanParams::default(),
            optimize: true,
            upsample_iters: 1000,
            smooth: SmoothParams::default(),
            seed: 0,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StageName {
    Raw,
    Downsampled,
    Upsampled,
    Smoothed,
}

impl StageName {
    pub const ALL: [StageName; 4] = [StageName::Raw, StageName::Downsampled, StageName::Upsampled, StageName::Smoothed];
    pub fn as_str(self) -> &'static str {
        match self {
            StageName::Raw => "raw",
            StageName::Downsampled => "downsampled",
            StageName::Upsampled => "upsampled",
            StageName::Smoothed => "smoothed",
        }
    }
}

/// One stage's output.
#[derive(Debug, Clone)]
pub struct Stage {
    pub name: StageName,
    pub points: Vec<Point>,
    pub length: f64,
    pub time_ms: f64,
}

#[derive(Debug, Clone)]
pub struct PipelineResult {
    pub plan: PlanOutput,
    /// In order raw, downsampled, upsampled, smoothed (as far as they ran).
    pub stages: Vec<Stage>,
    pub smoothed: Option<SmoothedPath>,
    /// Set when smoothing failed; the earlier stages are still valid.
    pub smooth_error: Option<SmoothError>,
    pub total_time_ms: f64,
}

impl PipelineResult {
    pub fn success(&self) -> bool {
        self.plan.path.is_some()
    }
    pub fn stage(&self, name: StageName) -> Option<&Stage> {
        self.stages.iter().find(|s| s.name == name)
    }
    /// The most refined stage that exists.
    pub fn best(&self) -> Option<&Stage> {
        self.stages.last()
    }
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PipelineError {
    #[error(transparent)]
    Plan(#[from] PlanError),
}

impl PipelineError {
    /// See [`PlanError::map_points`].
    pub fn map_points(self, f: impl Fn(&Point) -> Point) -> Self {
        match self {
            PipelineError::Plan(e) => PipelineError::Plan(e.map_points(f)),
        }
    }
}

/// Runs the pipeline. Stateless; a struct so callers can name it.
pub struct Pipeline;

impl Pipeline {
    pub fn run<W: CollisionWorld + ?Sized>(
        world: &W,
        start: Point,
        goal: Point,
        params: &PipelineParams,
        control: &Control<'_>,
    ) -> Result<PipelineResult, PipelineError> {
        let t0 = Instant::now();
        let mut rng = ChaCha8Rng::seed_from_u64(params.seed);
        let out = plan::plan(params.planner, world, start, goal, &params.plan, &mut rng, control)?;
        let mut stages = Vec::new();
        let ms = |t: Instant| t.elapsed().as_secs_f64() * 1e3;
        let mut smoothed = None;
        let mut smooth_error = None;
        if let Some(raw) = &out.path {
            stages.push(stage(StageName::Raw, raw.clone(), ms(t0)));
            if params.optimize && out.stop == StopReason::Found && control.should_stop().is_none() {
                let t = Instant::now();
                let down = smooth::downsample(world, raw);
                stages.push(stage(StageName::Downsampled, down, ms(t)));

                let t = Instant::now();
                let up = smooth::upsample(world, &stages[1].points, params.upsample_iters, &mut rng);
                stages.push(stage(StageName::Upsampled, up, ms(t)));

                if control.should_stop().is_none() {
                    let t = Instant::now();
                    match smooth::keypoint_smooth(world, &stages[2].points, &params.smooth) {
                        Ok(s) => {
                            stages.push(stage(StageName::Smoothed, s.samples.clone(), ms(t)));
                            smoothed = Some(s);
                        }
                        Err(e) => smooth_error = Some(e),
                    }
                }
            }
        }
        Ok(PipelineResult { plan: out, stages, smoothed, smooth_error, total_time_ms: ms(t0) })
    }
}

fn stage(name: StageName, points: Vec<Point>, time_ms: f64) -> Stage {
    let length = path_length(&points);
    Stage { name, points, length, time_ms }
}
