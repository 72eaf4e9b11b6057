//! Campaigns through `bto-sim headless`: wind, runs, the statistical
//! verdict, determinism across jobs and shards, `report merge`.

mod common;
use common::bin;

use std::path::{Path, PathBuf};

fn dir() -> PathBuf {
    let d = std::env::temp_dir().join(format!("bto-sim-campaigns-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn cloud(name: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/clouds").join(name).display().to_string()
}

/// A scenario file from the default street flight plus `extra` sections.
fn street(name: &str, extra: &str) -> PathBuf {
    let text = format!(
        "cloud = \"{}\"\nstart = [84958.0, 447619.0, 4.5]\ngoal = [84960.0, 447520.0, 4.5]\n\n[params]\nmax_altitude = 8.0\n\n[vehicle]\nkind = \"quadrotor\"\n{extra}",
        cloud("delft_ahn3_1.laz")
    );
    let p = dir().join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn headless(args: &[&str]) -> (Option<i32>, serde_json::Value) {
    let report = dir().join(format!("r-{}.json", args.join("_").replace(['/', '.'], "-")));
    let out = bin().arg("headless").args(args).arg("--report").arg(&report).output().unwrap();
    let text = std::fs::read_to_string(&report)
        .unwrap_or_else(|_| panic!("no report: {}", String::from_utf8_lossy(&out.stderr)));
    (out.status.code(), serde_json::from_str(&text).unwrap())
}

/// The runs' rows without wall times.
fn rows(entry: &serde_json::Value) -> Vec<serde_json::Value> {
    entry["runs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| {
            let mut r = r.clone();
            r.as_object_mut().unwrap().remove("wall_time_s");
            r
        })
        .collect()
}

const WIND: &str = "\n[wind]\nmean = [3.0, 0.0, 0.0]\nturbulence = \"moderate\"\n\n[campaign]\nruns = 3\n\n[expect]\nmin_success_rate = 0.3\n";

#[test]
fn a_campaign_is_the_same_at_any_jobs_and_its_shards_merge_into_it() {
    let s = street("wind.toml", WIND);
    let p = s.to_str().unwrap();
    let (code, one) = headless(&[p, "--jobs", "1", "--runs", "4"]);
    assert_eq!(code, Some(0), "{one}");
    let e = &one["scenarios"][0];
    assert_eq!(e["campaign"]["runs"], 4);
    assert_eq!(e["runs"].as_array().unwrap().len(), 4);
    let low = e["campaign"]["wilson_low"].as_f64().unwrap();
    assert!((low - 0.5101).abs() < 1e-3, "4/4: {low}");
    // Every run draws its own turbulence: the flights differ.
    let errors: Vec<f64> =
        e["runs"].as_array().unwrap().iter().map(|r| r["max_tracking_error_m"].as_f64().unwrap()).collect();
    assert!(errors.windows(2).any(|w| w[0] != w[1]), "{errors:?}");
    let (_, two) = headless(&[p, "--jobs", "2", "--runs", "4"]);
    assert_eq!(rows(e), rows(&two["scenarios"][0]));
    assert_eq!(e["campaign"], two["scenarios"][0]["campaign"]);
    // Shards of (scenario, run) pairs, merged.
    let (_, a) = headless(&[p, "--runs", "4", "--shard", "1/3"]);
    let (_, b) = headless(&[p, "--runs", "4", "--shard", "2/3"]);
    let (_, c) = headless(&[p, "--runs", "4", "--shard", "3/3"]);
    assert_eq!(a["scenarios"][0]["runs"].as_array().unwrap().len(), 2);
    let files: Vec<PathBuf> = [a, b, c]
        .iter()
        .enumerate()
        .map(|(k, r)| {
            let f = dir().join(format!("shard{k}.json"));
            std::fs::write(&f, r.to_string()).unwrap();
            f
        })
        .collect();
    let merged = dir().join("merged.json");
    let out = bin().args(["report", "merge"]).args(&files).arg("--out").arg(&merged).output().unwrap();
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    let m: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&merged).unwrap()).unwrap();
    assert_eq!(m["scenarios"].as_array().unwrap().len(), 1);
    assert_eq!(rows(&m["scenarios"][0]), rows(e));
    assert_eq!(m["scenarios"][0]["campaign"], e["campaign"]);
    assert_eq!(m["scenarios"][0]["reason"], e["reason"]);
}

#[test]
fn still_air_campaign_runs_reproduce_the_single_flight_exactly() {
    let single = street("still.toml", "");
    let campaign = street("still_campaign.toml", "\n[campaign]\nruns = 3\n");
    let (_, s) = headless(&[single.to_str().unwrap()]);
    // One job: runs 2 and 3 fly in the app that flew run 1 (reset, its
    // colliders and plan reused), and still match a fresh app's flight.
    let (code, c) = headless(&[campaign.to_str().unwrap(), "--jobs", "1"]);
    assert_eq!(code, Some(0), "{c}");
    let one = &s["scenarios"][0];
    for r in c["scenarios"][0]["runs"].as_array().unwrap() {
        for k in ["time_to_goal_s", "max_tracking_error_m", "min_clearance_m", "distance_m", "sim_time_s"] {
            assert_eq!(r[k], one[k], "{k}");
        }
    }
    assert_eq!(c["scenarios"][0]["reason"], "3/3 = 100 % of the runs met [expect]");
}

#[test]
fn a_strong_crosswind_in_the_covered_passage_fails_some_runs_and_the_verdict_says_why() {
    let text = format!(
        "cloud = \"{}\"\nstart = [100110.0, 400032.0, 3.0]\ngoal = [100162.0, 400032.0, 3.0]\n\n[params]\nmax_altitude = 5.0\n\n[vehicle]\nkind = \"quadrotor\"\n\n[vehicle.quadrotor]\ndrag = [0.5, 0.5, 0.3]\n\n[wind]\nmean = [0.0, 10.0, 0.0]\nsigma = 6.0\n\n[campaign]\nruns = 8\n\n[expect]\nmin_success_rate = 0.5\n",
        cloud("city_facades.laz")
    );
    let p = dir().join("crosswind.toml");
    std::fs::write(&p, text).unwrap();
    let (code, r) = headless(&[p.to_str().unwrap(), "--jobs", "2"]);
    assert_eq!(code, Some(1), "{r}");
    let e = &r["scenarios"][0];
    assert_eq!(e["passed"], false);
    assert_eq!(e["fail_reason"], "success_rate");
    let passed = e["campaign"]["passed"].as_u64().unwrap();
    assert!(passed > 0 && passed < 8, "some runs, not all: {passed}");
    let why = e["reason"].as_str().unwrap();
    assert!(why.contains("lower bound") && why.contains("< 50 %") && why.contains("collision"), "{why}");
    assert!(e["runs"].as_array().unwrap().iter().any(|r| r["fail_reason"] == "collision"));
}

#[test]
fn vary_draws_each_runs_vehicle_and_the_flights_differ() {
    let plain = street("plain.toml", "\n[campaign]\nruns = 1\n");
    let varied = street(
        "varied.toml",
        "\n[vary]\n\"quadrotor.mass\" = { uniform = [1.3, 1.8] }\n\"quadrotor.drag_scale\" = { normal = [1.0, 0.2] }\n\n[campaign]\nruns = 2\n",
    );
    let (_, p) = headless(&[plain.to_str().unwrap()]);
    let (code, v) = headless(&[varied.to_str().unwrap()]);
    assert_eq!(code, Some(0), "{v}");
    let runs = v["scenarios"][0]["runs"].as_array().unwrap();
    let masses: Vec<f64> = runs.iter().map(|r| r["drawn"]["quadrotor.mass"].as_f64().unwrap()).collect();
    assert!(masses.iter().all(|m| (1.3..1.8).contains(m)) && masses[0] != masses[1], "{masses:?}");
    let nominal = p["scenarios"][0]["runs"][0]["max_tracking_error_m"].as_f64().unwrap();
    for r in runs {
        assert_ne!(r["max_tracking_error_m"].as_f64().unwrap(), nominal, "the physics flies the drawn vehicle");
    }
    // An unknown key is refused with the known ones.
    let bad = street("bad_vary.toml", "\n[vary]\n\"quadrotor.colour\" = { uniform = [1.0, 2.0] }\n");
    let (code, b) = headless(&[bad.to_str().unwrap()]);
    assert_eq!(code, Some(2));
    let why = b["scenarios"][0]["reason"].as_str().unwrap();
    assert!(why.contains("quadrotor.colour") && why.contains("quadrotor.mass"), "{why}");
}

#[test]
fn a_sweep_reports_the_success_rate_per_value_and_draws_its_figure() {
    let text = format!(
        "cloud = \"{}\"\nstart = [100110.0, 400032.0, 3.0]\ngoal = [100162.0, 400032.0, 3.0]\n\n[params]\nmax_altitude = 5.0\n\n[vehicle]\nkind = \"quadrotor\"\n\n[vehicle.quadrotor]\ndrag = [0.5, 0.5, 0.3]\n\n[wind]\nmean = [0.0, 1.0, 0.0]\nsigma = 1.0\n\n[campaign]\nruns = 3\n\n[campaign.sweep]\nparam = \"wind.speed\"\nvalues = [0.0, 30.0]\n",
        cloud("city_facades.laz")
    );
    let p = dir().join("sweep.toml");
    std::fs::write(&p, text).unwrap();
    let plots = dir().join("plots");
    let (_, r) = headless(&[p.to_str().unwrap(), "--jobs", "2", "--plots", plots.to_str().unwrap()]);
    let c = &r["scenarios"][0]["campaign"];
    assert_eq!(c["runs"], 6);
    assert_eq!(c["sweep_param"], "wind.speed");
    let pts = c["sweep"].as_array().unwrap();
    assert_eq!(pts.len(), 2);
    assert_eq!(pts[0]["value"], 0.0);
    assert_eq!(pts[0]["passed"], 3, "calm: every run");
    assert_eq!(pts[1]["passed"], 0, "30 m/s across a 6 m passage: none");
    let png = plots.join("sweep-campaign.png");
    assert!(std::fs::read(&png).unwrap().starts_with(b"\x89PNG"));
}

#[test]
fn replay_refuses_what_it_cannot_replay_before_opening_a_window() {
    let s = street("replay.toml", "\n[campaign]\nruns = 2\n");
    let (_, r) = headless(&[s.to_str().unwrap()]);
    let report = dir().join("replay-report.json");
    std::fs::write(&report, r.to_string()).unwrap();
    let out = bin().args(["gui", "--replay"]).arg(&report).args(["--run", "7"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--run 7"), "{}", String::from_utf8_lossy(&out.stderr));
    let out = bin().args(["gui", "--replay", "no-such-report.json"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let not_json = dir().join("not-a-report.json");
    std::fs::write(&not_json, "{\"scenarios\": 3}").unwrap();
    let out = bin().args(["gui", "--replay"]).arg(&not_json).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("not a bto-sim report"));
    // A campaign whose runs were cut from the report: an error, no panic.
    let mut emptied = r.clone();
    emptied["scenarios"][0]["runs"] = serde_json::json!([]);
    let empty = dir().join("replay-no-runs.json");
    std::fs::write(&empty, emptied.to_string()).unwrap();
    let out = bin().args(["gui", "--replay"]).arg(&empty).output().unwrap();
    assert_eq!(out.status.code(), Some(2), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stderr).contains("no runs"), "{}", String::from_utf8_lossy(&out.stderr));
}
