// Shared helpers for the app tests (included with `mod`).
#![allow(dead_code)]

use std::path::PathBuf;
use std::time::Duration;

use bevy::prelude::*;

use bto_sim::app::sim::cloud::{CloudStatus, LoadedCloud, PlacementProblem, PlanningScene};
use bto_sim::app::sim::planning::{PlanState, PlanStatus};
use bto_sim::app::sim::vehicle::{Run, SimState, SimStatus};
use bto_sim::mission::scenario::Scenario;

/// The repository root.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

pub fn assets() -> PathBuf {
    root().join("assets")
}

/// A path named `name` in this test process's own temporary folder.
pub fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("bto-sim-tests-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// A fresh folder named `name` in this test process's temporary folder.
pub fn tmp_dir(name: &str) -> PathBuf {
    let d = tmp(name);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The `bto-sim` binary, run from the repository root.
pub fn bin() -> std::process::Command {
    let mut c = std::process::Command::new(env!("CARGO_BIN_EXE_bto-sim"));
    c.current_dir(env!("CARGO_MANIFEST_DIR"));
    c
}

/// A headless app of `scenario`, plan only (the vehicle tests fly).
pub fn app_with(mut scenario: Scenario) -> App {
    scenario.simulate_on_plan = false;
    bto_sim::app::build_app(scenario, &assets(), bto_sim::app::AppMode::Headless { steps_per_update: 1 })
}

/// Tick until `done` holds; returns the number of frames it took.
pub fn tick_until(app: &mut App, max_frames: usize, done: impl Fn(&World) -> bool) -> usize {
    for frame in 0..max_frames {
        app.update();
        if done(app.world()) {
            return frame + 1;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    panic!("condition not reached in {max_frames} frames");
}

pub fn cloud_ready(w: &World) -> bool {
    let s = w.resource::<CloudStatus>();
    assert!(!matches!(s, CloudStatus::Failed(_)), "{s:?}");
    *s == CloudStatus::Ready
}

/// Why the panel would flag a start or goal at `file_point` (file
/// coordinates), for the scenario's vehicle.
pub fn placement(w: &World, file_point: [f64; 3]) -> Option<PlacementProblem> {
    let sc = w.resource::<bto_sim::app::sim::scenario::ActiveScenario>();
    let rover = (sc.vehicle.kind == bto_core::vehicle::VehicleKind::Rover).then_some(sc.vehicle.rover.length);
    bto_sim::app::sim::cloud::placement_problem(
        w.resource::<LoadedCloud>(),
        w.resource::<PlanningScene>(),
        file_point,
        rover,
    )
}

/// `bto-sim plan <args> --json …` from the crate root; its JSON report.
pub fn cli_plan(args: &[&str], json_name: &str) -> serde_json::Value {
    let json = tmp(json_name);
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_bto-sim"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .arg("plan")
        .args(args)
        .arg("--json")
        .arg(&json)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap()
}

/// The stage lengths of a `plan` JSON report.
pub fn stage_lengths(report: &serde_json::Value) -> Vec<f64> {
    report["stages"].as_array().unwrap().iter().map(|s| s["length"].as_f64().unwrap()).collect()
}

/// Two lists of stage lengths agree to 1e-6.
pub fn assert_same_lengths(cli: &[f64], app: &[f64], what: &str) {
    assert_eq!(cli.len(), app.len(), "{what}: stages {cli:?} vs {app:?}");
    for (c, a) in cli.iter().zip(app) {
        assert!((c - a).abs() < 1e-6, "{what}: {cli:?} vs {app:?}");
    }
}

/// Update until the simulation ends (or `frames` run out); returns the run.
pub fn run_to_end(app: &mut App, frames: usize) -> Run<'_> {
    for _ in 0..frames {
        app.update();
        let w = app.world();
        let plan = w.resource::<PlanState>();
        assert!(!matches!(plan.status, PlanStatus::Failed(_) | PlanStatus::NoPath(_)), "{:?}", plan.status);
        assert!(!matches!(w.resource::<CloudStatus>(), CloudStatus::Failed(_)));
        let sim = w.resource::<SimState>();
        assert!(!matches!(sim.status, SimStatus::Failed(_)), "{:?}", sim.status);
        if sim.finished() {
            return Run::of(app.world());
        }
        if sim.status != SimStatus::Running {
            std::thread::sleep(std::time::Duration::from_millis(2));
        }
    }
    panic!("the simulation did not end in {frames} frames");
}
