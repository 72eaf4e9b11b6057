//! What a run came to, judged against the scenario's `[expect]`: the
//! verdict's vocabulary and its one rule, shared by the app (which decides
//! when a run has ended) and the reports (which store it). Plain Rust.

use serde::{Deserialize, Serialize};

use crate::mission::scenario::{Expect, ExpectOutcome, FailReason};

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
