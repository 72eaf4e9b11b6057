//! `summary.md`: the comparison's tables, one small function each.

use std::fmt::Write as _;

use bto_core::experiments::{MapQuery, RunRecord, Stats};

use super::summary::{Config, SummaryRow, bto_runs};
use crate::cli::BenchArgs;

/// What every table is drawn from.
struct Tables<'a> {
    queries: &'a [&'a MapQuery],
    configs: &'a [Config],
    records: &'a [RunRecord],
    rows: &'a [SummaryRow],
    args: &'a BenchArgs,
}

/// The whole summary: the paper's comparison, the equally post-processed
/// one, success rates, times, every figure, BTO-RRT's stages, the check.
pub fn summary_markdown(
    queries: &[&MapQuery],
    configs: &[Config],
    records: &[RunRecord],
    rows: &[SummaryRow],
    args: &BenchArgs,
    elapsed: f64,
) -> String {
    let t = Tables { queries, configs, records, rows, args };
    let mut s = String::new();
    let _ = writeln!(
        s,
        "## 2D benchmark: {} runs per map and configuration, seeds {}..{}, step 20 px, threshold 10 px ({elapsed:.1} s)\n",
        args.runs,
        args.seed,
        args.seed + args.runs as u64 - 1
    );
    t.cost_table(
        &mut s,
        "### The paper's comparison: median cost (px) — BTO-RRT's up-sampled path (1000 iterations), the \
         baselines' raw paths",
        false,
    );
    t.cost_table(
        &mut s,
        "### Equally post-processed: median cost (px) of every planner's path after the same down-sample and \
         up-sample (1000 iterations)",
        true,
    );
    t.success_table(&mut s);
    t.time_table(&mut s);
    t.all_figures(&mut s);
    if configs.iter().any(|c| c.label == "bto") {
        t.bto_stages(&mut s);
    }
    let checked = records.iter().filter(|r| r.success).count();
    let verified = records.iter().filter(|r| r.verified).count();
    let _ = writeln!(
        s,
        "\nIndependent fine check (0.01 px sampling) of every stage of every successful run: {verified}/{checked} passed."
    );
    s
}

impl Tables<'_> {
    fn row(&self, map: &str, label: &str) -> Option<&SummaryRow> {
        self.rows.iter().find(|r| r.map == map && r.label == label)
    }

    /// A table's head: one column per configuration, then `title`.
    fn header(&self, s: &mut String, title: &str) {
        let _ = write!(s, "| map |");
        for c in self.configs {
            let _ = write!(s, " {} |", c.label);
        }
        let _ = writeln!(s, " {title} |");
        let _ = writeln!(s, "|---|{}---|", "---|".repeat(self.configs.len()));
    }

    /// Median costs per map (the best in bold), raw (`post`: after the same
    /// post-processing), with the reference length.
    fn cost_table(&self, s: &mut String, title: &str, post: bool) {
        let cost = |r: &SummaryRow| if post { r.post_cost.median } else { r.cost.median };
        let _ = writeln!(s, "{title}\n");
        self.header(s, "ref");
        for q in self.queries {
            let _ = write!(s, "| {} |", q.name);
            let best = self
                .configs
                .iter()
                .filter_map(|c| self.row(q.name, &c.label).map(cost))
                .filter(|v| v.is_finite())
                .fold(f64::INFINITY, f64::min);
            for c in self.configs {
                let Some(r) = self.row(q.name, &c.label) else { continue };
                let v = cost(r);
                let text = if v.is_finite() { format!("{v:.1}") } else { "–".into() };
                let text = if v == best { format!("**{text}**") } else { text };
                let _ = write!(s, " {text} |");
            }
            let _ = writeln!(s, " {:.0} |", q.reference_length);
        }
        let _ = writeln!(s);
    }

    fn success_table(&self, s: &mut String) {
        let _ = writeln!(
            s,
            "### Success rate (runs that found a path), and smoothing failures among them\n\n\
             A smoothing failure leaves the run counted as found with its valid up-sampled path.\n"
        );
        self.header(s, "runs");
        for q in self.queries {
            let _ = write!(s, "| {} |", q.name);
            for c in self.configs {
                if let Some(r) = self.row(q.name, &c.label) {
                    let fail = if r.smooth_failures > 0 {
                        format!(" ({} smoothing failed)", r.smooth_failures)
                    } else {
                        String::new()
                    };
                    let _ = write!(s, " {:.0} %{fail} |", r.success_rate * 100.0);
                }
            }
            let _ = writeln!(s, " {} |", self.args.runs);
        }
    }

    fn time_table(&self, s: &mut String) {
        let _ = writeln!(s, "\n### Median time (ms): core search, and the whole pipeline in brackets\n");
        self.header(s, "");
        for q in self.queries {
            let _ = write!(s, "| {} |", q.name);
            for c in self.configs {
                if let Some(r) = self.row(q.name, &c.label) {
                    let _ = write!(s, " {:.2} ({:.2}) |", r.plan_ms.median, r.total_ms.median);
                }
            }
            let _ = writeln!(s, " |");
        }
    }

    fn all_figures(&self, s: &mut String) {
        let _ = writeln!(s, "\n### All figures\n");
        let _ = writeln!(
            s,
            "| map | configuration | success | core ms | pipeline ms | nodes | paper cost mean ± std | paper cost median | post-processed median | ref |"
        );
        let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|");
        for r in self.rows {
            let Some(q) = self.queries.iter().find(|q| q.name == r.map) else { continue };
            let _ = writeln!(
                s,
                "| {} | {} | {:.0} % | {:.2} | {:.2} | {:.0} | {:.1} ± {:.1} | {:.1} | {:.1} | {:.0} |",
                r.map,
                r.label,
                r.success_rate * 100.0,
                r.plan_ms.median,
                r.total_ms.median,
                r.nodes.median,
                r.cost.mean,
                r.cost.std,
                r.cost.median,
                r.post_cost.median,
                q.reference_length
            );
        }
    }

    /// BTO-RRT's path length through its stages, per map (medians).
    fn bto_stages(&self, s: &mut String) {
        let _ = writeln!(
            s,
            "\n### BTO-RRT stages (medians; up 10/100/1000: the paper's uniform pairs from the same down-sampled path)\n"
        );
        let _ = writeln!(
            s,
            "| map | raw | down-sampled | reduction | up 10 | up 100 | up 1000 | smoothed | up-sampled vs ref | max heading jump up-sampled → smoothed |"
        );
        let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|");
        for q in self.queries {
            let rs = bto_runs(self.records, q.name);
            let med = |f: &dyn Fn(&RunRecord) -> Option<f64>| Stats::of(rs.iter().filter_map(|r| f(r))).median;
            let reduction = Stats::of(rs.iter().filter_map(|r| Some(100.0 * (1.0 - r.downsampled? / r.raw?)))).median;
            let up = med(&|r| r.upsampled);
            let _ = writeln!(
                s,
                "| {} | {:.1} | {:.1} | −{:.1} % | {:.1} | {:.1} | {:.1} | {:.1} | {:+.1} % | {:.1}° → {:.2}° |",
                q.name,
                med(&|r| r.raw),
                med(&|r| r.downsampled),
                reduction,
                med(&|r| r.up_iters[0]),
                med(&|r| r.up_iters[1]),
                med(&|r| r.up_iters[2]),
                med(&|r| r.smoothed),
                100.0 * (up / q.reference_length - 1.0),
                med(&|r| r.heading_jump_upsampled),
                med(&|r| r.heading_jump_smoothed),
            );
        }
    }
}
