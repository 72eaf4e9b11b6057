//! The JSON report of one headless scenario run (`bto-sim headless
//! --report`), as CI scripts and the editor's check read it.

use std::path::Path;
use std::time::Instant;

use serde::{Deserialize, Serialize};

use super::campaign::{RunRow, aggregate};
use crate::mission::scenario::FailReason;
use crate::mission::verdict::{CollisionKind, Outcome, RunVerdict};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StageReport {
    pub name: String,
    pub points: usize,
    pub length: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct PlanningReport {
    pub success: bool,
    pub time_ms: f64,
    pub stages: Vec<StageReport>,
    pub nodes: usize,
    pub iterations: usize,
    /// A rover's ground grid: drivable shares, blocked cells by reason.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ground: Option<super::ground::GroundReport>,
    /// What the user should know (a start or goal moved onto the ground).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub notes: Vec<String>,
}

impl PlanningReport {
    /// The planning numbers of a pipeline result.
    pub fn of(result: &bto_core::PipelineResult) -> Self {
        PlanningReport {
            success: result.success(),
            time_ms: result.total_time_ms,
            stages: result
                .stages
                .iter()
                .map(|s| StageReport { name: s.name.as_str().to_string(), points: s.points.len(), length: s.length })
                .collect(),
            nodes: result.plan.start_tree.len() + result.plan.goal_tree.len(),
            iterations: result.plan.iterations,
            ground: None,
            notes: Vec::new(),
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CollisionReport {
    pub t: f64,
    pub position: [f64; 3],
    /// "contact" (rapier) or "clearance" (the monitor).
    pub kind: CollisionKind,
    /// What it touched: ground, building, obstacle voxel (a rover's),
    /// cloud points (a flyer's), a scenario obstacle by name, or obstacle.
    pub with: String,
}

/// A rover's planning sweep: its chassis along the timed reference, at
/// rest on the terrain, through the physics world (no controller).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepReport {
    pub poses: usize,
    /// Chassis to the nearest obstacle collider, m (capped at 5).
    pub min_clearance_m: f64,
    /// Chassis to the ground, m.
    pub min_ground_gap_m: f64,
    /// Footprint to the nearest solid cell of the ground grid (the
    /// clearance monitor's view), m (capped at 5).
    pub min_footprint_clearance_m: f64,
    /// Each stretch in contact: a planning defect.
    pub contacts: Vec<SweepContactReport>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepContactReport {
    pub t: f64,
    /// File coordinates.
    pub position: [f64; 3],
    pub with: String,
    pub distance_m: f64,
}

/// One scenario's verdict, as the JSON report holds it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScenarioReport {
    pub scenario: String,
    /// Met its `[expect]`.
    pub passed: bool,
    /// What happened: pass, fail or error.
    pub outcome: Outcome,
    /// One line: why it failed, or what it reached.
    pub reason: String,
    /// `no_path`, `collision`, `timeout`, `clearance`, `unreachable`,
    /// `success_rate`, `blocked`, `replans`, `stalled`, or "" when it passed.
    pub fail_reason: FailReason,
    pub expected: String,
    pub reached_goal: bool,
    pub collisions: Vec<CollisionReport>,
    pub min_clearance_m: Option<f64>,
    pub final_distance_to_goal_m: Option<f64>,
    pub max_tracking_error_m: Option<f64>,
    pub rms_tracking_error_m: Option<f64>,
    pub distance_m: Option<f64>,
    pub time_to_goal_s: Option<f64>,
    pub rotor_min_rad_s: Option<f64>,
    pub rotor_max_rad_s: Option<f64>,
    pub sim_time_s: f64,
    pub wall_time_s: f64,
    /// Simulated seconds per wall second of the simulation phase.
    pub real_time_factor: Option<f64>,
    pub seed: u64,
    pub vehicle: String,
    pub planning: PlanningReport,
    pub telemetry_csv: Option<String>,
    /// The run's MCAP recording (`headless --mcap DIR`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mcap: Option<String>,
    /// The exported mission (`headless --mission DIR`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mission_file: Option<String>,
    /// Lengths, distances, speeds in metres; collision positions in the
    /// cloud's file units (absent for 2D maps and runs that loaded no cloud).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub units: Option<super::UnitsReport>,
    /// A campaign (`[campaign]`): the aggregate of its runs...
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub campaign: Option<super::campaign::CampaignReport>,
    /// ... and one row per run.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub runs: Vec<super::campaign::RunRow>,
    /// A campaign run's `[vary]` draws.
    #[serde(default, skip_serializing_if = "std::collections::BTreeMap::is_empty")]
    pub drawn: std::collections::BTreeMap<String, f64>,
    /// Each replan on what the sensor found (`[sensor]`), in order.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub replans: Vec<ReplanReport>,
    /// Rays the sensor cast over the run (absent without `[sensor]`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rays_cast: Option<u64>,
    /// A rover's planning sweep (absent for other vehicles).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub footprint_sweep: Option<SweepReport>,
    /// What was read of a COPC cloud, when only a corridor or a region was
    /// (as `plan --json` has it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub copc_read: Option<super::CopcReadReport>,
}

/// One replan: positions in file coordinates, distances in metres.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReplanReport {
    /// When the conflict was seen, s.
    pub t: f64,
    /// The vehicle then.
    pub position: [f64; 3],
    /// Where the path ahead first ran into what was sensed.
    pub conflict: [f64; 3],
    pub conflict_distance_m: f64,
    /// It braked while the replan was computed (else it kept going).
    pub braked: bool,
    pub iterations: usize,
    pub planning_ms: f64,
    /// The new path's length (absent: none was found).
    pub path_length_m: Option<f64>,
    /// When the new trajectory took over, s.
    pub applied_at: Option<f64>,
    /// Why no new trajectory came of it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub failure: Option<String>,
}

impl ScenarioReport {
    pub fn new(scenario: &Path) -> Self {
        Self {
            scenario: scenario.display().to_string(),
            passed: false,
            outcome: Outcome::Error,
            reason: String::new(),
            fail_reason: FailReason::Unspecified,
            expected: String::new(),
            reached_goal: false,
            collisions: Vec::new(),
            min_clearance_m: None,
            final_distance_to_goal_m: None,
            max_tracking_error_m: None,
            rms_tracking_error_m: None,
            distance_m: None,
            time_to_goal_s: None,
            rotor_min_rad_s: None,
            rotor_max_rad_s: None,
            sim_time_s: 0.0,
            wall_time_s: 0.0,
            real_time_factor: None,
            seed: 0,
            vehicle: String::new(),
            planning: PlanningReport::default(),
            telemetry_csv: None,
            mcap: None,
            mission_file: None,
            units: None,
            campaign: None,
            runs: Vec::new(),
            drawn: Default::default(),
            replans: Vec::new(),
            rays_cast: None,
            footprint_sweep: None,
            copc_read: None,
        }
    }

    /// The verdict's outcome and reason.
    pub fn with_verdict(mut self, v: RunVerdict) -> Self {
        self.outcome = v.outcome;
        self.passed = v.passed;
        self.fail_reason = v.fail_reason;
        self.reason = v.reason;
        self
    }

    pub fn error(mut self, msg: String, t0: Instant) -> Self {
        self.outcome = Outcome::Error;
        self.passed = false;
        self.reason = msg;
        self.wall_time_s = t0.elapsed().as_secs_f64();
        self
    }
}

impl ScenarioReport {
    /// This report as run `run` of a campaign whose wind seed is `seed`.
    pub fn run_row(&self, run: u64, seed: u64) -> RunRow {
        let r = self;
        RunRow {
            run,
            seed,
            plan_seed: r.seed,
            passed: r.passed,
            outcome: r.outcome,
            fail_reason: r.fail_reason,
            reason: r.reason.clone(),
            time_to_goal_s: r.time_to_goal_s,
            max_tracking_error_m: r.max_tracking_error_m,
            min_clearance_m: r.min_clearance_m,
            distance_m: r.distance_m,
            sim_time_s: r.sim_time_s,
            wall_time_s: r.wall_time_s,
            telemetry_csv: None,
            mcap: None,
            drawn: r.drawn.clone(),
            replans: r.rays_cast.map(|_| r.replans.len()),
        }
    }
}

/// A campaign's scenario entry from its runs' reports (in run order; the
/// first one's fields stand for the scenario where one run's must).
pub fn campaign_entry(
    mut rows: Vec<RunRow>,
    first: ScenarioReport,
    min_success_rate: Option<f64>,
    sweep_param: Option<&str>,
) -> ScenarioReport {
    rows.sort_by_key(|r| r.run);
    let (c, ok, reason) = aggregate(&rows, min_success_rate, sweep_param);
    let mut e = first;
    let errors = rows.iter().all(|r| r.outcome == Outcome::Error);
    e.outcome = if errors {
        Outcome::Error
    } else if ok {
        Outcome::Pass
    } else {
        Outcome::Fail
    };
    e.passed = ok && !errors;
    e.fail_reason = if e.passed { FailReason::Unspecified } else { FailReason::SuccessRate };
    e.reason = match rows.first() {
        Some(r) if errors => r.reason.clone(),
        _ => reason,
    };
    e.wall_time_s = rows.iter().map(|r| r.wall_time_s).sum();
    e.sim_time_s = rows.iter().map(|r| r.sim_time_s).sum();
    e.campaign = Some(c);
    // The runs' telemetry is in their rows.
    e.telemetry_csv = None;
    e.mcap = None;
    e.drawn.clear();
    e.runs = rows;
    e
}
