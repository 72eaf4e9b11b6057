//! What a run came to, judged against the scenario's `[expect]`: the
//! verdict's vocabulary and its one rule, shared by the app (which decides
//! when a run has ended) and the reports (which store it). Plain Rust.

use serde::{Deserialize, Serialize};

/// pass | fail.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum ExpectOutcome {
    #[default]
    Pass,
    Fail,
}

/// Why a run fails (or must fail).
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq, Hash, Default)]
#[serde(rename_all = "snake_case")]
pub enum FailReason {
    /// Unspecified (written as "").
    #[default]
    #[serde(rename = "")]
    Unspecified,
    NoPath,
    Collision,
    Timeout,
    Clearance,
    /// A rover's start and goal lie in different drivable components.
    Unreachable,
    /// A campaign's success rate fell short (its Wilson lower bound).
    SuccessRate,
    /// The sensor found the way to the goal blocked and no replan got round.
    Blocked,
    /// It replanned fewer or more times than `[expect]` allows.
    Replans,
    /// A rover made no headway along its path, short of the goal.
    Stalled,
}

impl FailReason {
    pub fn as_str(self) -> &'static str {
        match self {
            FailReason::Unspecified => "",
            FailReason::NoPath => "no_path",
            FailReason::Collision => "collision",
            FailReason::Timeout => "timeout",
            FailReason::Clearance => "clearance",
            FailReason::Unreachable => "unreachable",
            FailReason::SuccessRate => "success_rate",
            FailReason::Blocked => "blocked",
            FailReason::Stalled => "stalled",
            FailReason::Replans => "replans",
        }
    }
}

/// The verdict a scenario must reach.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Expect {
    pub outcome: ExpectOutcome,
    /// With `outcome = "fail"`: the reason it must fail for.
    pub reason: FailReason,
    /// m
    pub goal_tolerance: f64,
    /// Simulated seconds.
    pub sim_time_limit: f64,
    /// m, over the whole run.
    pub min_clearance: f64,
    /// A campaign passes only when the 95 % Wilson lower bound of its
    /// success rate reaches this.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub min_success_rate: Option<f64>,
    /// The run must replan at least / at most this many times.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub min_replans: Option<u32>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_replans: Option<u32>,
}

impl Default for Expect {
    fn default() -> Self {
        Self {
            outcome: ExpectOutcome::Pass,
            reason: FailReason::Unspecified,
            goal_tolerance: 1.0,
            sim_time_limit: 120.0,
            min_clearance: 0.0,
            min_success_rate: None,
            min_replans: None,
            max_replans: None,
        }
    }
}

/// What happened.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    Pass,
    Fail,
    /// Bad input: the scenario, its cloud or a parameter cannot be used.
    Error,
}

impl Outcome {
    pub fn as_str(self) -> &'static str {
        match self {
            Outcome::Pass => "pass",
            Outcome::Fail => "fail",
            Outcome::Error => "error",
        }
    }
}

/// A run's verdict.
#[derive(Debug, Clone, PartialEq)]
pub struct RunVerdict {
    pub outcome: Outcome,
    /// It met the scenario's `[expect]`.
    pub passed: bool,
    /// Why it failed (`Unspecified` unless the outcome is `Fail`).
    pub fail_reason: FailReason,
    /// One line: why it failed, what it reached, or the error.
    pub reason: String,
}

impl RunVerdict {
    /// Bad input: never passes.
    pub fn error(reason: String) -> Self {
        Self { outcome: Outcome::Error, passed: false, fail_reason: FailReason::Unspecified, reason }
    }
}

/// How a collision was detected.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CollisionKind {
    /// A rapier contact with an obstacle's collider.
    Contact,
    /// The monitor's clearance fell below the vehicle's size.
    Clearance,
}

impl std::fmt::Display for CollisionKind {
    /// As reports name it (the serde name).
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            CollisionKind::Contact => "contact",
            CollisionKind::Clearance => "clearance",
        })
    }
}

/// Compare what happened (`Ok`: what it reached; `Err`: why it failed)
/// with `[expect]`.
pub fn against_expect(e: &Expect, happened: Result<String, (FailReason, String)>) -> RunVerdict {
    match happened {
        Ok(reached) => {
            let passed = e.outcome == ExpectOutcome::Pass;
            let reason = if passed {
                reached
            } else {
                format!("expected to fail ({}) but it passed: {reached}", e.reason.as_str())
            };
            RunVerdict { outcome: Outcome::Pass, passed, fail_reason: FailReason::Unspecified, reason }
        }
        Err((why, msg)) => {
            let passed = e.outcome == ExpectOutcome::Fail && (e.reason == FailReason::Unspecified || e.reason == why);
            let reason = if e.outcome == ExpectOutcome::Fail && !passed {
                format!("expected to fail with {} but failed with {}: {msg}", e.reason.as_str(), why.as_str())
            } else {
                msg
            };
            RunVerdict { outcome: Outcome::Fail, passed, fail_reason: why, reason }
        }
    }
}
