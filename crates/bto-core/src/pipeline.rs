//! The whole BTO-RRT pipeline: core planner, then down-sample, up-sample and
//! key-point smoothing, with every stage's path, length and time kept.

use std::time::Instant;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::geom::{Point, path_length};
use crate::plan::{self, Control, PlanError, PlanOutput, PlanParams, PlannerKind};
use crate::smooth::{self, SmoothError, SmoothParams, SmoothedPath, UpsampleParams};
use crate::world::CollisionWorld;

/// Everything that decides a run. The same parameters and seed give the same
/// result, bit for bit (whatever the number of threads).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct PipelineParams {
    pub planner: PlannerKind,
    pub plan: PlanParams,
    /// Run the three optimisation steps after the core planner (BTO-RRT does;
    /// the baselines report their raw path unless asked).
    pub optimize: bool,
    pub upsample_iters: usize,
    /// Up-sampling also draws local pairs (within three steps), adapting to
    /// their acceptance rate; `false` draws only the paper's uniform pairs.
    #[serde(default = "yes")]
    pub upsample_local: bool,
    pub smooth: SmoothParams,
    /// One last down-sample of the up-sampled path before the spline, to
    /// cut key points. Off by default: with fewer, farther key points the
    /// spline swings wider and needs more insertion passes (BENCHMARKS.md).
    #[serde(default)]
    pub trim_key_points: bool,
    pub seed: u64,
    /// BTO-RRT's anytime mode; `None` is the paper's first-join search.
    #[serde(default)]
    pub anytime: Option<AnytimeParams>,
}

fn yes() -> bool {
    true
}

impl Default for PipelineParams {
    fn default() -> Self {
        Self {
            planner: PlannerKind::Bto,
            plan: PlanParams::default(),
            optimize: true,
            upsample_iters: 1000,
            upsample_local: true,
            smooth: SmoothParams::default(),
            trim_key_points: false,
            seed: 0,
            anytime: None,
        }
    }
}

/// BTO-RRT's anytime mode: several searches, each going on after its first
/// join, and only the best candidates optimised. Budgets are counted in
/// iterations and restarts, never in wall-clock time, so the same seed gives
/// the same path.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct AnytimeParams {
    /// Independent searches; restart `r` draws from stream `r` of the seed
    /// (restart 0 is the first-join search's own stream).
    pub restarts: usize,
    /// Iterations each search continues after its first join, keeping the
    /// cheapest join (`FindMinimumPath`).
    pub extra_iters: usize,
    /// How many of the shortest down-sampled candidates are up-sampled.
    pub upsample_best: usize,
}

impl Default for AnytimeParams {
    /// The documented `--anytime` defaults.
    fn default() -> Self {
        Self { restarts: 4, extra_iters: 100, upsample_best: 2 }
    }
}

impl AnytimeParams {
    pub fn validate(&self) -> Result<(), PipelineError> {
        let bad = |m: String| Err(PipelineError::BadParam(m));
        if self.restarts == 0 || self.restarts > 10_000 {
            return bad(format!("anytime restarts must lie in 1..=10000, got {}", self.restarts));
        }
        if self.upsample_best == 0 {
            return bad("anytime upsample_best must be at least 1".into());
        }
        if self.extra_iters > 10_000_000 {
            return bad(format!("anytime extra iterations must be at most 10000000, got {}", self.extra_iters));
        }
        Ok(())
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
    #[error("invalid pipeline parameter: {0}")]
    BadParam(String),
}

impl PipelineError {
    /// See [`PlanError::map_points`].
    pub fn map_points(self, f: impl Fn(&Point) -> Point) -> Self {
        match self {
            PipelineError::Plan(e) => PipelineError::Plan(e.map_points(f)),
            other => other,
        }
    }
}

/// Runs the pipeline. Stateless; a struct so callers can name it.
pub struct Pipeline;

/// One search of the anytime mode, down-sampled.
struct Candidate {
    restart: usize,
    plan: PlanOutput,
    rng: ChaCha8Rng,
    down: Option<Vec<Point>>,
}

impl Pipeline {
    /// Check the parameters that the planners do not see.
    pub fn validate(params: &PipelineParams) -> Result<(), PipelineError> {
        if params.upsample_iters > smooth::MAX_UPSAMPLE_ITERS {
            return Err(PipelineError::BadParam(format!(
                "up-sample iterations {} exceed the limit {}",
                params.upsample_iters,
                smooth::MAX_UPSAMPLE_ITERS
            )));
        }
        if let Some(a) = &params.anytime {
            if params.planner != PlannerKind::Bto {
                return Err(PipelineError::BadParam(format!(
                    "the anytime mode is BTO-RRT's; {} has its own stopping rule",
                    params.planner
                )));
            }
            a.validate()?;
        }
        Ok(())
    }

    /// Not generic over the world on purpose: the planners and smoothers
    /// are instantiated (and optimised) here, in the core, whatever crate
    /// calls this — a generic entry point would be compiled with the
    /// caller's profile (the app's opt-level 1 in development builds made
    /// the same plan 1.5x slower). One virtual call per collision query
    /// costs nothing next to the query.
    pub fn run(
        world: &dyn CollisionWorld,
        start: Point,
        goal: Point,
        params: &PipelineParams,
        control: &Control<'_>,
    ) -> Result<PipelineResult, PipelineError> {
        Self::validate(params)?;
        let t0 = Instant::now();
        let ms = |t: Instant| t.elapsed().as_secs_f64() * 1e3;
        let up_params = if params.upsample_local {
            UpsampleParams::adaptive(params.upsample_iters, params.plan.step)
        } else {
            UpsampleParams::uniform(params.upsample_iters)
        };
        let mut stages = Vec::new();
        let mut smoothed = None;
        let mut smooth_error = None;
        let (out, up) = match &params.anytime {
            None => {
                let mut rng = ChaCha8Rng::seed_from_u64(params.seed);
                let out = plan::plan(params.planner, world, start, goal, &params.plan, &mut rng, control)?;
                let Some(raw) = out.path.clone().filter(|_| params.optimize) else {
                    if let Some(raw) = &out.path {
                        stages.push(stage(StageName::Raw, raw.clone(), ms(t0)));
                    }
                    return Ok(PipelineResult { plan: out, stages, smoothed, smooth_error, total_time_ms: ms(t0) });
                };
                stages.push(stage(StageName::Raw, raw.clone(), ms(t0)));
                let post = control.after_search();
                let t = Instant::now();
                let down = smooth::downsample(world, &raw);
                stages.push(stage(StageName::Downsampled, down, ms(t)));
                let t = Instant::now();
                let up =
                    upsample_and_trim(world, &stages[1].points, &up_params, params.trim_key_points, &mut rng, &post);
                (out, Some((up, ms(t))))
            }
            Some(a) => {
                let cands = Self::anytime_candidates(world, start, goal, params, a, control)?;
                Self::anytime_pick(world, cands, params, a, &up_params, control, &mut stages, t0)
            }
        };
        if let Some((up, up_ms)) = up {
            stages.push(stage(StageName::Upsampled, up, up_ms));
            let post = control.after_search();
            let t = Instant::now();
            match smooth::keypoint_smooth(world, &stages[2].points, &params.smooth, &post) {
                Ok(s) => {
                    stages.push(stage(StageName::Smoothed, s.samples.clone(), ms(t)));
                    smoothed = Some(s);
                }
                Err(e) => smooth_error = Some(e),
            }
        }
        Ok(PipelineResult { plan: out, stages, smoothed, smooth_error, total_time_ms: ms(t0) })
    }

    /// Run every restart (in parallel where there are cores) and down-sample
    /// the paths found. The order of the result is the restart order.
    fn anytime_candidates<W: CollisionWorld + ?Sized>(
        world: &W,
        start: Point,
        goal: Point,
        params: &PipelineParams,
        a: &AnytimeParams,
        control: &Control<'_>,
    ) -> Result<Vec<Candidate>, PipelineError> {
        let mut plan_params = params.plan.clone();
        plan_params.anytime_iters = a.extra_iters;
        let one = |r: usize| -> Result<Candidate, PlanError> {
            let mut rng = ChaCha8Rng::seed_from_u64(params.seed);
            rng.set_stream(r as u64);
            // Only the first search reports progress (the app draws it).
            let ctl = if r == 0 { *control } else { control.silent() };
            let plan = plan::plan(params.planner, world, start, goal, &plan_params, &mut rng, &ctl)?;
            let down = plan.path.as_ref().filter(|_| params.optimize).map(|p| smooth::downsample(world, p));
            Ok(Candidate { restart: r, plan, rng, down })
        };
        let threads = std::thread::available_parallelism().map_or(1, |n| n.get()).min(a.restarts);
        let mut out: Vec<Candidate> = Vec::with_capacity(a.restarts);
        if threads <= 1 {
            for r in 0..a.restarts {
                out.push(one(r)?);
            }
        } else {
            let results: Vec<Vec<Result<Candidate, PlanError>>> = std::thread::scope(|s| {
                let handles: Vec<_> = (0..threads)
                    .map(|t| {
                        let one = &one;
                        s.spawn(move || (t..a.restarts).step_by(threads).map(one).collect::<Vec<_>>())
                    })
                    .collect();
                handles.into_iter().map(|h| h.join().expect("a planner thread panicked")).collect()
            });
            let mut all: Vec<Result<Candidate, PlanError>> = results.into_iter().flatten().collect();
            all.sort_by_key(|c| c.as_ref().map_or(0, |c| c.restart));
            for c in all {
                out.push(c?);
            }
        }
        Ok(out)
    }

    /// Keep the shortest down-sampled candidates, up-sample each, and return
    /// the winner's search output and up-sampled path.
    #[allow(clippy::too_many_arguments)]
    fn anytime_pick<W: CollisionWorld + ?Sized>(
        world: &W,
        mut cands: Vec<Candidate>,
        params: &PipelineParams,
        a: &AnytimeParams,
        up_params: &UpsampleParams,
        control: &Control<'_>,
        stages: &mut Vec<Stage>,
        t0: Instant,
    ) -> (PlanOutput, Option<(Vec<Point>, f64)>) {
        let search_ms = t0.elapsed().as_secs_f64() * 1e3;
        let mut ranked: Vec<usize> = (0..cands.len()).filter(|&k| cands[k].plan.path.is_some()).collect();
        if ranked.is_empty() || !params.optimize {
            // No path (or no optimisation): report the first search, or the
            // first one that found a path.
            let k = ranked.first().copied().unwrap_or(0);
            let c = cands.swap_remove(k);
            if let Some(raw) = &c.plan.path {
                stages.push(stage(StageName::Raw, raw.clone(), search_ms));
            }
            return (c.plan, None);
        }
        let len = |k: usize| cands[k].down.as_deref().map_or(f64::INFINITY, path_length);
        ranked.sort_by(|&x, &y| len(x).total_cmp(&len(y)).then(x.cmp(&y)));
        ranked.truncate(a.upsample_best);
        let post = control.after_search();
        let t = Instant::now();
        let mut ups: Vec<(usize, Vec<Point>)> = Vec::with_capacity(ranked.len());
        std::thread::scope(|s| {
            let handles: Vec<_> = ranked
                .iter()
                .map(|&k| {
                    let down = cands[k].down.clone().expect("ranked candidates have a path");
                    let mut rng = cands[k].rng.clone();
                    let post = &post;
                    let trim = params.trim_key_points;
                    s.spawn(move || (k, upsample_and_trim(world, &down, up_params, trim, &mut rng, post)))
                })
                .collect();
            ups.extend(handles.into_iter().map(|h| h.join().expect("an up-sampling thread panicked")));
        });
        let up_ms = t.elapsed().as_secs_f64() * 1e3;
        let (k, up) = ups
            .into_iter()
            .min_by(|x, y| path_length(&x.1).total_cmp(&path_length(&y.1)).then(x.0.cmp(&y.0)))
            .expect("at least one candidate");
        let c = cands.swap_remove(k);
        stages.push(stage(StageName::Raw, c.plan.path.clone().expect("has a path"), search_ms));
        stages.push(stage(StageName::Downsampled, c.down.expect("has a path"), 0.0));
        (c.plan, Some((up, up_ms)))
    }
}

/// Up-sample, then (with `trim`) down-sample once more so the spline gets
/// fewer key points.
fn upsample_and_trim<W: CollisionWorld + ?Sized>(
    world: &W,
    path: &[Point],
    up: &UpsampleParams,
    trim: bool,
    rng: &mut ChaCha8Rng,
    control: &Control<'_>,
) -> Vec<Point> {
    let p = smooth::upsample(world, path, up, rng, control);
    if trim { smooth::downsample(world, &p) } else { p }
}

fn stage(name: StageName, points: Vec<Point>, time_ms: f64) -> Stage {
    let length = path_length(&points);
    Stage { name, points, length, time_ms }
}
