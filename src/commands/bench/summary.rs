//! What the comparison compares and what it found: the configurations,
//! and one summary row per map and configuration.

use bto_core::experiments::{MapQuery, RunRecord, Stats};
use bto_core::{AnytimeParams, PipelineParams, PlanParams, PlannerKind};

/// Parameters of the comparison: the paper's step 20 px and threshold 10 px
/// for every planner; RRT* capped at
/// [`RRT_STAR_MAX_ITERS`](crate::mission::settings::RRT_STAR_MAX_ITERS)
/// iterations as in the paper.
pub fn bench_params(planner: PlannerKind) -> PlanParams {
    let mut p = PlanParams::paper_2d();
    p.max_iters = crate::mission::settings::default_max_iters(planner, p.max_iters);
    p
}

/// One compared configuration: a planner, and for BTO-RRT its mode.
pub struct Config {
    /// `bto`, `bto-anytime`, `rrt`, …
    pub label: String,
    pub planner: PlannerKind,
    pub anytime: Option<AnytimeParams>,
}

impl Config {
    /// Every configuration optimises its path, so the baselines' raw paths
    /// (the paper's comparison) and their down- and up-sampled paths (the
    /// fair one) come from the same run.
    pub fn params(&self, seed: u64) -> PipelineParams {
        PipelineParams {
            planner: self.planner,
            plan: bench_params(self.planner),
            optimize: true,
            seed,
            anytime: self.anytime,
            ..Default::default()
        }
    }
}

/// The configurations a bench run compares.
pub fn configs(planners: &[PlannerKind], anytime: bool) -> Vec<Config> {
    let mut out = Vec::new();
    for &p in planners {
        out.push(Config { label: p.name().to_string(), planner: p, anytime: None });
        if p == PlannerKind::Bto && anytime {
            out.push(Config { label: "bto-anytime".into(), planner: p, anytime: Some(AnytimeParams::default()) });
        }
    }
    out
}

/// Per map and configuration.
pub struct SummaryRow {
    pub map: String,
    pub label: String,
    pub planner: PlannerKind,
    pub runs: usize,
    pub success_rate: f64,
    /// Runs that found a path but whose smoothing failed (they still count
    /// as found; their up-sampled path is valid).
    pub smooth_failures: usize,
    pub plan_ms: Stats,
    pub total_ms: Stats,
    pub nodes: Stats,
    /// The paper's cost (BTO-RRT up-sampled, baselines raw).
    pub cost: Stats,
    /// Every planner after the same down-sample and up-sample.
    pub post_cost: Stats,
}

pub fn summarize(queries: &[&MapQuery], configs: &[Config], records: &[RunRecord]) -> Vec<SummaryRow> {
    let mut rows = Vec::new();
    for q in queries {
        for c in configs {
            let rs: Vec<&RunRecord> = records.iter().filter(|r| r.map == q.name && r.planner == c.label).collect();
            let ok: Vec<&&RunRecord> = rs.iter().filter(|r| r.success).collect();
            rows.push(SummaryRow {
                map: q.name.to_string(),
                label: c.label.clone(),
                planner: c.planner,
                runs: rs.len(),
                success_rate: ok.len() as f64 / rs.len().max(1) as f64,
                smooth_failures: ok.iter().filter(|r| r.smooth_error.is_some()).count(),
                plan_ms: Stats::of(ok.iter().map(|r| r.plan_ms)),
                total_ms: Stats::of(ok.iter().map(|r| r.total_ms)),
                nodes: Stats::of(ok.iter().map(|r| r.nodes as f64)),
                cost: Stats::of(ok.iter().filter_map(|r| r.cost)),
                post_cost: Stats::of(ok.iter().filter_map(|r| r.post_cost)),
            });
        }
    }
    rows
}

/// BTO-RRT's successful runs on `map`.
pub fn bto_runs<'a>(records: &'a [RunRecord], map: &str) -> Vec<&'a RunRecord> {
    records.iter().filter(|r| r.map == map && r.planner == "bto" && r.success).collect()
}
