//! A campaign's report: many seeded runs of one scenario, judged by their
//! success rate with a 95 % Wilson interval, and the distributions of the
//! runs' figures. Built from the runs' rows alone, so that shards' partial
//! campaigns merge into the whole (`report merge`).

use serde::{Deserialize, Serialize};

use crate::mission::scenario::FailReason;
use crate::mission::verdict::Outcome;

/// One run of a campaign.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunRow {
    pub run: u64,
    /// The seed its wind was drawn from (stream `run` of it).
    pub seed: u64,
    /// Its planner seed (differs from `seed` with `replan_each_run`).
    pub plan_seed: u64,
    pub passed: bool,
    pub outcome: Outcome,
    pub fail_reason: FailReason,
    pub reason: String,
    pub time_to_goal_s: Option<f64>,
    pub max_tracking_error_m: Option<f64>,
    pub min_clearance_m: Option<f64>,
    pub distance_m: Option<f64>,
    pub sim_time_s: f64,
    pub wall_time_s: f64,
    /// Kept for the failed runs and the worst one only.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub telemetry_csv: Option<String>,
    /// Its MCAP recording (kept as its telemetry is).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mcap: Option<String>,
    /// The `[vary]` parameters drawn for this run.
    #[serde(default, skip_serializing_if = "std::collections::BTreeMap::is_empty")]
    pub drawn: std::collections::BTreeMap<String, f64>,
    /// With `[sensor]`: how often it replanned.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub replans: Option<usize>,
}

/// A distribution's summary.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct Spread {
    pub min: f64,
    pub p5: f64,
    pub median: f64,
    pub p95: f64,
    pub max: f64,
}

impl Spread {
    /// Nearest-rank percentiles of the values present (`None`: none).
    pub fn of(values: impl Iterator<Item = f64>) -> Option<Self> {
        let mut v: Vec<f64> = values.filter(|x| x.is_finite()).collect();
        if v.is_empty() {
            return None;
        }
        v.sort_by(f64::total_cmp);
        let q = |p: f64| v[((p * v.len() as f64).ceil() as usize).clamp(1, v.len()) - 1];
        Some(Spread { min: v[0], p5: q(0.05), median: q(0.5), p95: q(0.95), max: v[v.len() - 1] })
    }
}

/// The aggregate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CampaignReport {
    pub runs: usize,
    pub passed: usize,
    pub success_rate: f64,
    /// The 95 % Wilson score interval of the success rate.
    pub wilson_low: f64,
    pub wilson_high: f64,
    /// `[expect] min_success_rate`: the lower bound must reach it.
    pub min_success_rate: Option<f64>,
    pub time_to_goal_s: Option<Spread>,
    /// The worst is `min`, p5 the 5th percentile.
    pub min_clearance_m: Option<Spread>,
    pub max_tracking_error_m: Option<Spread>,
    pub distance_m: Option<Spread>,
    /// `[campaign.sweep]`: the parameter, and the success rate at each value.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sweep_param: Option<String>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub sweep: Vec<SweepPoint>,
}

/// One value of a sweep.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepPoint {
    pub value: f64,
    pub runs: usize,
    pub passed: usize,
    pub success_rate: f64,
    pub wilson_low: f64,
    pub wilson_high: f64,
    pub min_clearance_m: Option<Spread>,
}

/// The success rate at each value of `param` (its runs' rows carry the
/// value in `drawn`), in the order the values first appear.
pub fn sweep_points(rows: &[RunRow], param: &str) -> Vec<SweepPoint> {
    let mut values: Vec<f64> = Vec::new();
    for r in rows {
        if let Some(v) = r.drawn.get(param)
            && !values.contains(v)
        {
            values.push(*v);
        }
    }
    values
        .into_iter()
        .map(|value| {
            let at: Vec<&RunRow> = rows.iter().filter(|r| r.drawn.get(param) == Some(&value)).collect();
            let passed = at.iter().filter(|r| r.passed).count();
            let (lo, hi) = bto_core::stats::wilson(passed, at.len(), Z95);
            SweepPoint {
                value,
                runs: at.len(),
                passed,
                success_rate: passed as f64 / at.len().max(1) as f64,
                wilson_low: lo,
                wilson_high: hi,
                min_clearance_m: Spread::of(at.iter().filter_map(|r| r.min_clearance_m)),
            }
        })
        .collect()
}

/// z of a two-sided 95 % interval.
const Z95: f64 = 1.959_964;

/// The campaign's aggregate and its verdict (passed, reason) from its rows.
pub fn aggregate(
    rows: &[RunRow],
    min_success_rate: Option<f64>,
    sweep_param: Option<&str>,
) -> (CampaignReport, bool, String) {
    let n = rows.len();
    let passed = rows.iter().filter(|r| r.passed).count();
    let (lo, hi) = bto_core::stats::wilson(passed, n, Z95);
    let rate = passed as f64 / n.max(1) as f64;
    let pct = |x: f64| format!("{:.0} %", 100.0 * x);
    let head = format!("{passed}/{n} = {}", pct(rate));
    let (ok, reason) = match min_success_rate {
        Some(m) if lo >= m => (true, format!("{head}, lower bound {} ≥ {}", pct(lo), pct(m))),
        Some(m) => (false, format!("{head}, lower bound {} < {}", pct(lo), pct(m))),
        None if passed == n => (true, format!("{head} of the runs met [expect]")),
        None => (false, format!("{head} of the runs met [expect] (every run must without expect.min_success_rate)")),
    };
    let failures: Vec<String> =
        rows.iter().filter(|r| !r.passed).take(3).map(|r| format!("run {}: {}", r.run, r.reason)).collect();
    let reason = if failures.is_empty() { reason } else { format!("{reason}; {}", failures.join("; ")) };
    let report = CampaignReport {
        runs: n,
        passed,
        success_rate: rate,
        wilson_low: lo,
        wilson_high: hi,
        min_success_rate,
        time_to_goal_s: Spread::of(rows.iter().filter_map(|r| r.time_to_goal_s)),
        min_clearance_m: Spread::of(rows.iter().filter_map(|r| r.min_clearance_m)),
        max_tracking_error_m: Spread::of(rows.iter().filter_map(|r| r.max_tracking_error_m)),
        distance_m: Spread::of(rows.iter().filter_map(|r| r.distance_m)),
        sweep_param: sweep_param.map(str::to_string),
        sweep: sweep_param.map_or(Vec::new(), |p| sweep_points(rows, p)),
    };
    (report, ok, reason)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rows(passed: usize, n: usize) -> Vec<RunRow> {
        (0..n)
            .map(|i| RunRow {
                run: i as u64,
                seed: 0,
                plan_seed: 0,
                passed: i < passed,
                outcome: if i < passed { Outcome::Pass } else { Outcome::Fail },
                fail_reason: FailReason::Unspecified,
                reason: if i < passed { "ok".into() } else { "collision".into() },
                time_to_goal_s: Some(40.0 + i as f64),
                max_tracking_error_m: Some(0.1 * i as f64),
                min_clearance_m: Some(1.0),
                distance_m: Some(100.0),
                sim_time_s: 40.0,
                wall_time_s: 0.2,
                telemetry_csv: None,
                mcap: None,
                drawn: Default::default(),
                replans: None,
            })
            .collect()
    }

    #[test]
    fn the_verdict_passes_and_fails_at_the_wilson_lower_bound() {
        // 19/20: lower bound 76.4 %.
        let (c, ok, why) = aggregate(&rows(19, 20), Some(0.95), None);
        assert!(!ok && (c.wilson_low - 0.7639).abs() < 1e-3);
        assert!(why.starts_with("19/20 = 95 %, lower bound 76 % < 95 %"), "{why}");
        assert!(why.contains("run 19: collision"), "{why}");
        assert!(aggregate(&rows(19, 20), Some(0.76), None).1);
        assert!(!aggregate(&rows(19, 20), Some(0.77), None).1);
        // 20/20 is not 95 % sure of 95 %, but 200/200 is.
        assert!(!aggregate(&rows(20, 20), Some(0.95), None).1);
        assert!(aggregate(&rows(200, 200), Some(0.95), None).1);
        // Without a rate every run must pass.
        assert!(aggregate(&rows(5, 5), None, None).1 && !aggregate(&rows(4, 5), None, None).1);
        assert_eq!(c.max_tracking_error_m.unwrap().max, 1.9000000000000001);
        assert_eq!(c.time_to_goal_s.unwrap().median, 49.0);
    }
}
