//! The paper's 2D experiments: the eight maps' queries and one measured run.

use std::time::Instant;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use crate::geom::{Point, path_length};
use crate::pipeline::{Pipeline, PipelineParams, StageName};
use crate::plan::{Control, PlannerKind};
use crate::smooth;
use crate::world::CollisionWorld;

/// A benchmark query: map file stem, start and goal in pixels (x = column,
/// y = row from the top).
#[derive(Debug, Clone, Copy)]
pub struct MapQuery {
    pub name: &'static str,
    pub start: (f64, f64),
    pub goal: (f64, f64),
    /// Shortest path length reference (OMPL InformedRRT*, 1 s, median of 20).
    pub reference_length: f64,
}

impl MapQuery {
    pub fn start(&self) -> Point {
        Point::new(self.start.0, self.start.1, 0.0)
    }
    pub fn goal(&self) -> Point {
        Point::new(self.goal.0, self.goal.1, 0.0)
    }
}

/// The paper's Table "Test Dataset Parameters", converted from (row, col).
pub const PAPER_MAPS: [MapQuery; 8] = [
    MapQuery { name: "map1", start: (10.0, 10.0), goal: (490.0, 490.0), reference_length: 715.0 },
    MapQuery { name: "map2", start: (10.0, 10.0), goal: (490.0, 490.0), reference_length: 790.0 },
    MapQuery { name: "map3", start: (330.0, 350.0), goal: (490.0, 490.0), reference_length: 829.0 },
    MapQuery { name: "map4", start: (170.0, 50.0), goal: (340.0, 430.0), reference_length: 593.0 },
    MapQuery { name: "map5", start: (10.0, 245.0), goal: (490.0, 245.0), reference_length: 717.0 },
    MapQuery { name: "map6", start: (10.0, 245.0), goal: (400.0, 245.0), reference_length: 581.0 },
    MapQuery { name: "map7", start: (490.0, 10.0), goal: (10.0, 490.0), reference_length: 679.0 },
    MapQuery { name: "map8", start: (490.0, 10.0), goal: (10.0, 490.0), reference_length: 696.0 },
];

/// Up-sample iteration counts of the paper's figure.
pub const UPSAMPLE_ITERS: [usize; 3] = [10, 100, 1000];

/// Everything measured in one run of one planner on one map.
#[derive(Debug, Clone, Serialize)]
pub struct RunRecord {
    pub map: String,
    pub planner: String,
    pub seed: u64,
    pub success: bool,
    /// Core planner time (ms).
    pub plan_ms: f64,
    /// Whole pipeline time (ms): the core plus the optimisation steps that ran.
    pub total_ms: f64,
    pub nodes: usize,
    pub iterations: usize,
    /// The paper's compared cost: BTO-RRT's up-sampled path, the baselines'
    /// raw path.
    pub cost: Option<f64>,
    /// Every planner's path after the same down-sample and up-sample.
    pub post_cost: Option<f64>,
    pub raw: Option<f64>,
    pub downsampled: Option<f64>,
    pub upsampled: Option<f64>,
    pub smoothed: Option<f64>,
    /// Why smoothing failed, when it did (the run still counts as found).
    pub smooth_error: Option<String>,
    /// Up-sampled length after 10, 100, 1000 iterations (same down-sampled input).
    pub up_iters: [Option<f64>; 3],
    /// Largest heading change between consecutive samples (degrees).
    pub heading_jump_upsampled: Option<f64>,
    pub heading_jump_smoothed: Option<f64>,
    /// Every returned stage passed an independent fine collision check.
    pub verified: bool,
}

/// Largest change of heading between consecutive segments, in degrees.
pub fn max_heading_jump(path: &[Point]) -> f64 {
    let headings: Vec<f64> = path
        .windows(2)
        .filter(|w| (w[1] - w[0]).norm() > 1e-9)
        .map(|w| (w[1].y - w[0].y).atan2(w[1].x - w[0].x))
        .collect();
    headings
        .windows(2)
        .map(|h| {
            let mut d = (h[1] - h[0]).abs();
            if d > std::f64::consts::PI {
                d = 2.0 * std::f64::consts::PI - d;
            }
            d.to_degrees()
        })
        .fold(0.0, f64::max)
}

/// dy/dx sampled along a path: (arc length, slope) per segment.
pub fn slope_profile(path: &[Point]) -> Vec<(f64, f64)> {
    let mut s = 0.0;
    let mut out = Vec::with_capacity(path.len());
    for w in path.windows(2) {
        let d = w[1] - w[0];
        let len = d.norm();
        if len > 1e-9 {
            out.push((s + len / 2.0, d.y / d.x));
        }
        s += len;
    }
    out
}

/// Run one pipeline configuration once, measure it, and verify every stage
/// with `verify` (an independent collision check). `label` names the
/// configuration in the record (for example `bto` or `bto-anytime`); the
/// paper's cost is BTO-RRT's up-sampled path and a baseline's raw path,
/// the post-processed cost is every planner's up-sampled path.
pub fn measure_run(
    world: &dyn CollisionWorld,
    query: &MapQuery,
    label: &str,
    params: &PipelineParams,
    verify: &dyn Fn(&[Point]) -> bool,
) -> (RunRecord, Option<crate::pipeline::PipelineResult>) {
    let planner = params.planner;
    let seed = params.seed;
    let t0 = Instant::now();
    let result = Pipeline::run(world, query.start(), query.goal(), params, &Control::default());
    let total_ms = t0.elapsed().as_secs_f64() * 1e3;
    let mut rec = RunRecord {
        map: query.name.to_string(),
        planner: label.to_string(),
        seed,
        success: false,
        plan_ms: 0.0,
        total_ms,
        nodes: 0,
        iterations: 0,
        cost: None,
        post_cost: None,
        raw: None,
        downsampled: None,
        upsampled: None,
        smoothed: None,
        smooth_error: None,
        up_iters: [None; 3],
        heading_jump_upsampled: None,
        heading_jump_smoothed: None,
        verified: false,
    };
    let Ok(result) = result else {
        return (rec, None);
    };
    rec.success = result.success();
    rec.nodes = result.plan.start_tree.len() + result.plan.goal_tree.len();
    rec.iterations = result.plan.iterations;
    let len = |n: StageName| result.stage(n).map(|s| s.length);
    rec.raw = len(StageName::Raw);
    rec.downsampled = len(StageName::Downsampled);
    rec.upsampled = len(StageName::Upsampled);
    rec.smoothed = len(StageName::Smoothed);
    rec.smooth_error = result.smooth_error.as_ref().map(|e| e.to_string());
    rec.plan_ms = result.stage(StageName::Raw).map_or(total_ms, |s| s.time_ms);
    rec.cost = if planner == PlannerKind::Bto { rec.upsampled } else { rec.raw };
    rec.post_cost = rec.upsampled;
    rec.verified = rec.success && result.stages.iter().all(|s| verify(&s.points));
    if let Some(down) = result.stage(StageName::Downsampled) {
        for (k, &iters) in UPSAMPLE_ITERS.iter().enumerate() {
            let mut rng = ChaCha8Rng::seed_from_u64(seed ^ ((iters as u64) << 32));
            let up_params = smooth::UpsampleParams::uniform(iters);
            let up = smooth::upsample(world, &down.points, &up_params, &mut rng, &Control::default());
            rec.up_iters[k] = Some(path_length(&up));
        }
    }
    rec.heading_jump_upsampled = result.stage(StageName::Upsampled).map(|s| max_heading_jump(&s.points));
    rec.heading_jump_smoothed = result.stage(StageName::Smoothed).map(|s| max_heading_jump(&s.points));
    (rec, Some(result))
}

/// Mean, standard deviation and median of a sample.
#[derive(Debug, Clone, Copy, Default, Serialize)]
pub struct Stats {
    pub n: usize,
    pub mean: f64,
    pub std: f64,
    pub median: f64,
    pub min: f64,
    pub max: f64,
}

impl Stats {
    pub fn of(values: impl IntoIterator<Item = f64>) -> Self {
        let mut v: Vec<f64> = values.into_iter().filter(|x| x.is_finite()).collect();
        if v.is_empty() {
            return Stats { n: 0, mean: f64::NAN, std: f64::NAN, median: f64::NAN, min: f64::NAN, max: f64::NAN };
        }
        v.sort_by(f64::total_cmp);
        let n = v.len();
        let mean = v.iter().sum::<f64>() / n as f64;
        let var = if n > 1 { v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64 } else { 0.0 };
        let median = if n % 2 == 1 { v[n / 2] } else { (v[n / 2 - 1] + v[n / 2]) / 2.0 };
        Stats { n, mean, std: var.sqrt(), median, min: v[0], max: v[n - 1] }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stats_median_even_and_odd() {
        assert_eq!(Stats::of([3.0, 1.0, 2.0]).median, 2.0);
        assert_eq!(Stats::of([4.0, 1.0, 2.0, 3.0]).median, 2.5);
        let s = Stats::of([2.0, 4.0, 4.0, 4.0, 5.0, 5.0, 7.0, 9.0]);
        assert!((s.mean - 5.0).abs() < 1e-12);
        assert!((s.std - 2.138).abs() < 1e-3);
        assert_eq!(Stats::of([f64::NAN]).n, 0);
    }

    #[test]
    fn heading_jump_of_right_angle() {
        let p = [Point::new(0.0, 0.0, 0.0), Point::new(1.0, 0.0, 0.0), Point::new(1.0, 1.0, 0.0)];
        assert!((max_heading_jump(&p) - 90.0).abs() < 1e-9);
    }
}
