//! One verdict: what a run came to, judged against the scenario's
//! `[expect]`. A system in its own set ([`SimSystems::Verdict`]) writes it
//! once the run has ended; the headless runner, the panel and the tests
//! read the [`Verdict`] resource.

use bevy::prelude::*;
use bto_core::vehicle::VehicleKind;

use crate::app::sets::SimSystems;
use crate::app::sim::cloud::CloudStatus;
use crate::app::sim::planning::{PlanState, PlanStatus};
use crate::app::sim::scenario::ActiveScenario;
use crate::app::sim::vehicle::{Flight, Route, Run, SimEnd, SimState, SimStatus};
use crate::mission::scenario::{FailReason, Scenario};
pub use crate::mission::verdict::{Outcome, RunVerdict, against_expect};

/// The current run's verdict; `None` while it is still going (or before
/// anything ran).
#[derive(Resource, Default, Debug, Clone, PartialEq)]
pub struct Verdict(pub Option<RunVerdict>);

/// What the app's state says of the run: `None` while it goes on.
pub fn decide(scenario: &Scenario, cloud: &CloudStatus, plan: &PlanState, run: &Run<'_>) -> Option<RunVerdict> {
    let Run { sim, flight, route } = *run;
    if let CloudStatus::Failed(msg) = cloud {
        return Some(RunVerdict::error(msg.clone()));
    }
    let iterations = plan.outcome.as_ref().map_or(0, |o| o.result.plan.iterations);
    let e = &scenario.expect;
    match &plan.status {
        PlanStatus::Failed(f) if f.kind == crate::mission::plan::FailureKind::Unreachable => {
            return Some(against_expect(e, Err((FailReason::Unreachable, f.message.clone()))));
        }
        PlanStatus::Failed(f) => return Some(RunVerdict::error(f.message.clone())),
        PlanStatus::NoPath(stop) => {
            let mut msg = format!("no path: {stop:?} after {iterations} iterations");
            let hint = plan
                .outcome
                .as_ref()
                .and_then(|o| crate::mission::plan::rover_budget_hint(o.ground.as_deref(), &o.result));
            if let Some(h) = hint {
                msg = format!("{msg} ({h})");
            }
            return Some(against_expect(e, Err((FailReason::NoPath, msg))));
        }
        PlanStatus::Cancelled => {
            return Some(against_expect(e, Err((FailReason::NoPath, "no path: Cancelled".into()))));
        }
        PlanStatus::Done if scenario.vehicle.kind == VehicleKind::None => {
            let best = plan.outcome.as_ref().and_then(|o| o.result.best().map(|s| (s.name, s.length)));
            let reached = best.map_or("path found".into(), |(n, l)| format!("path found: {} {l:.1} m", n.as_str()));
            return Some(against_expect(e, Ok(reached)));
        }
        PlanStatus::Done => {}
        _ => return None,
    }
    let s = &flight.summary;
    let happened = match &sim.status {
        SimStatus::Failed(err) => return Some(RunVerdict::error(err.to_string())),
        SimStatus::Finished(SimEnd::Collision) => {
            let c = flight.collisions.first()?;
            Err((
                FailReason::Collision,
                format!(
                    "collision ({} with {}) at t = {:.2} s at [{:.2}, {:.2}, {:.2}]",
                    c.kind,
                    c.with_name(),
                    c.t,
                    c.position[0],
                    c.position[1],
                    c.position[2]
                ),
            ))
        }
        SimStatus::Finished(SimEnd::Timeout) => Err((
            FailReason::Timeout,
            format!(
                "did not reach the goal within {:.0} s (simulated); {:.2} m from it",
                e.sim_time_limit, s.final_distance_to_goal_m
            ),
        )),
        SimStatus::Finished(SimEnd::Blocked) => Err((
            FailReason::Blocked,
            format!(
                "blocked at t = {:.2} s: {}",
                s.sim_time_s,
                sim.blocked.as_deref().unwrap_or("the sensor found the way blocked")
            ),
        )),
        SimStatus::Finished(SimEnd::Stalled) => Err((
            FailReason::Stalled,
            format!(
                "stalled at t = {:.2} s: no headway along the path for {:.0} s, {:.2} m from the goal",
                s.sim_time_s,
                crate::app::sim::vehicle::STALL_S,
                s.final_distance_to_goal_m
            ),
        )),
        SimStatus::Finished(SimEnd::ReachedGoal) if e.min_replans.is_some_and(|n| (route.replans.len() as u32) < n) => {
            Err((
                FailReason::Replans,
                format!(
                    "reached the goal after {} replans, fewer than expect.min_replans = {}",
                    route.replans.len(),
                    e.min_replans.unwrap_or(0)
                ),
            ))
        }
        SimStatus::Finished(SimEnd::ReachedGoal) if e.max_replans.is_some_and(|n| (route.replans.len() as u32) > n) => {
            Err((
                FailReason::Replans,
                format!(
                    "reached the goal after {} replans, more than expect.max_replans = {}",
                    route.replans.len(),
                    e.max_replans.unwrap_or(0)
                ),
            ))
        }
        SimStatus::Finished(SimEnd::ReachedGoal) if s.min_clearance_m < e.min_clearance => Err((
            FailReason::Clearance,
            format!("clearance fell to {:.2} m, below the required {:.2} m", s.min_clearance_m, e.min_clearance),
        )),
        SimStatus::Finished(SimEnd::ReachedGoal) => Ok(format!(
            "reached the goal in {:.1} s (simulated), {:.2} m from it; min clearance {:.2} m, max tracking error {:.2} m{}",
            s.time_to_goal_s.unwrap_or(s.sim_time_s),
            s.final_distance_to_goal_m,
            s.min_clearance_m,
            s.max_tracking_error_m,
            match route.replans.len() {
                0 => String::new(),
                1 => "; 1 replan".into(),
                n => format!("; {n} replans"),
            }
        )),
        SimStatus::Idle | SimStatus::Running => return None,
    };
    Some(against_expect(e, happened))
}

fn judge_run(
    scenario: Res<ActiveScenario>,
    cloud: Res<CloudStatus>,
    plan: Res<PlanState>,
    sim: Res<SimState>,
    flight: Res<Flight>,
    route: Res<Route>,
    mut verdict: ResMut<Verdict>,
) {
    // The simulation's part of the verdict changes with the run's state (a
    // new run, its end), not with each physics step's record: `SimState`
    // changes only then.
    if !(scenario.is_changed() || cloud.is_changed() || plan.is_changed() || sim.is_changed()) {
        return;
    }
    let v = decide(&scenario, &cloud, &plan, &Run { sim: &sim, flight: &flight, route: &route });
    // Written only when it changes: readers react through change detection.
    if verdict.0 != v {
        verdict.0 = v;
    }
}

pub struct VerdictPlugin;

impl Plugin for VerdictPlugin {
    fn build(&self, app: &mut App) {
        app.init_resource::<Verdict>().add_systems(Update, judge_run.in_set(SimSystems::Verdict));
    }
}
