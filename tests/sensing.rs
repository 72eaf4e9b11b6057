//! The LiDAR, obstacles the scan lacks, and replanning, through `bto-sim
//! headless`: each shipped scenario's verdict, the report's replans, the
//! collision naming the obstacle, a continuous reference, determinism.

mod common;
use common::bin;

use std::path::{Path, PathBuf};

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("bto-sim-sensing-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn scenario(name: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenarios").join(name).display().to_string()
}

/// Runs `files` headless (telemetry into `csv`); the exit code and the
/// report's scenarios.
fn headless(files: &[&str], csv: &Path) -> (Option<i32>, Vec<serde_json::Value>) {
    let report = csv.join("report.json");
    let out = bin().arg("headless").args(files).arg("--report").arg(&report).arg("--csv").arg(csv).output().unwrap();
    let text = std::fs::read_to_string(&report)
        .unwrap_or_else(|_| panic!("no report: {}", String::from_utf8_lossy(&out.stderr)));
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    (out.status.code(), v["scenarios"].as_array().unwrap().clone())
}

fn column(csv: &Path, name: &str) -> Vec<f64> {
    let mut r = csv::Reader::from_path(csv).unwrap();
    let k = r.headers().unwrap().iter().position(|h| h == name).unwrap_or_else(|| panic!("no column {name}"));
    r.records().map(|row| row.unwrap()[k].parse().unwrap()).collect()
}

#[test]
fn without_a_sensor_the_quadrotor_flies_into_the_unknown_wall_and_the_report_names_it() {
    let d = dir("wall");
    let (code, s) = headless(&[&scenario("delft_unknown_wall.toml")], &d);
    assert_eq!(code, Some(0), "{s:?}");
    let s = &s[0];
    assert_eq!(s["outcome"], "fail");
    assert_eq!(s["fail_reason"], "collision");
    assert_eq!(s["collisions"][0]["with"], "wall", "{:?}", s["collisions"]);
    assert!(s["replans"].as_array().is_none_or(|r| r.is_empty()));
    assert!(s["rays_cast"].is_null(), "no sensor, no rays");
}

#[test]
fn with_the_sensor_it_replans_over_the_wall_on_a_continuous_reference() {
    let d = dir("wall-sensed");
    let (code, s) = headless(&[&scenario("delft_unknown_wall_sensed.toml")], &d);
    assert_eq!(code, Some(0), "{s:?}");
    let s = &s[0];
    assert_eq!(s["outcome"], "pass", "{}", s["reason"]);
    assert!(s["collisions"].as_array().unwrap().is_empty());
    let replans = s["replans"].as_array().unwrap();
    assert!(!replans.is_empty());
    let r = &replans[0];
    // Seen ahead, before the wall (the flight meets it at about t = 13.8 s).
    assert!(r["t"].as_f64().unwrap() < 13.0, "{r}");
    assert!(r["conflict_distance_m"].as_f64().unwrap() > 1.0, "{r}");
    assert!(r["path_length_m"].as_f64().unwrap() > 50.0, "{r}");
    assert!(r["applied_at"].as_f64().unwrap() >= r["t"].as_f64().unwrap(), "{r}");
    assert!(s["rays_cast"].as_u64().unwrap() > 1_000_000);
    // The reference never jumps: at most the top speed's step between
    // samples, across the take-over too.
    let csv = d.join("delft_unknown_wall_sensed.csv");
    let (x, y, z) = (column(&csv, "ref_x_m"), column(&csv, "ref_y_m"), column(&csv, "ref_z_m"));
    let dt = 1.0 / 240.0;
    for k in 1..x.len() {
        let step = ((x[k] - x[k - 1]).powi(2) + (y[k] - y[k - 1]).powi(2) + (z[k] - z[k - 1]).powi(2)).sqrt();
        assert!(step < 3.0 * dt * 1.2 + 1e-3, "the reference jumped {step} m at sample {k}");
    }
    // Telemetry: rays and returns each step, the sensed voxels, and the
    // distance to the wall falling as the quadrotor closes in.
    assert!(column(&csv, "rays").iter().all(|r| *r > 0.0));
    assert!(column(&csv, "sensed_voxels").iter().any(|v| *v > 0.0));
    let unknown = column(&csv, "unknown_distance_m");
    assert!(unknown.iter().copied().fold(f64::INFINITY, f64::min) > 0.25);
}

#[test]
fn a_crossing_car_a_crane_and_a_closing_gate_meet_their_verdicts() {
    let d = dir("three");
    let files = ["city_rover_crossing.toml", "delft_crane.toml", "city_rover_gate_closes.toml"].map(scenario);
    let (code, s) = headless(&files.iter().map(String::as_str).collect::<Vec<_>>(), &d);
    assert_eq!(code, Some(0), "{s:?}");
    let by = |stem: &str| s.iter().find(|e| e["scenario"].as_str().unwrap().contains(stem)).unwrap().clone();
    let car = by("city_rover_crossing");
    assert_eq!(car["outcome"], "pass", "{}", car["reason"]);
    assert!(!car["replans"].as_array().unwrap().is_empty());
    let crane = by("delft_crane");
    assert_eq!(crane["outcome"], "pass", "{}", crane["reason"]);
    assert!(!crane["replans"].as_array().unwrap().is_empty());
    let gate = by("city_rover_gate_closes");
    assert_eq!(gate["outcome"], "fail");
    assert_eq!(gate["fail_reason"], "blocked", "{}", gate["reason"]);
    assert!(gate["reason"].as_str().unwrap().contains("cannot be reached"), "{}", gate["reason"]);
    let last = gate["replans"].as_array().unwrap().last().unwrap().clone();
    assert!(last["failure"].is_string(), "{last}");
}

/// The unknown wall flown with a Mid-360-like sensor, range noise and
/// dropouts: twice, the same telemetry to the last digit.
#[test]
fn the_same_seed_gives_the_same_flight_with_the_sensor_on() {
    let text = std::fs::read_to_string(scenario("delft_unknown_wall_sensed.toml")).unwrap();
    let cloud = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/clouds/delft_ahn3_1.laz");
    let text = text
        .replace("\"../clouds/delft_ahn3_1.laz\"", &format!("{:?}", cloud.display().to_string()))
        .replace("kind = \"spinning\"", "kind = \"mid360\"\nrange_noise = 0.05\ndropout = 0.1");
    let (a, b) = (dir("det-a"), dir("det-b"));
    let mut out = Vec::new();
    for d in [&a, &b] {
        let f = d.join("wall_mid360.toml");
        std::fs::write(&f, &text).unwrap();
        let (code, s) = headless(&[f.to_str().unwrap()], d);
        assert_eq!(code, Some(0), "{s:?}");
        assert_eq!(s[0]["outcome"], "pass", "{}", s[0]["reason"]);
        out.push((std::fs::read(d.join("wall_mid360.csv")).unwrap(), s[0]["replans"].clone()));
    }
    assert!(out[0].0 == out[1].0, "the telemetry differs between two runs");
    // Planning times are wall-clock; everything else is the same.
    let strip = |v: &serde_json::Value| {
        let mut v = v.clone();
        for r in v.as_array_mut().unwrap() {
            r.as_object_mut().unwrap().remove("planning_ms");
        }
        v
    };
    assert_eq!(strip(&out[0].1), strip(&out[1].1));
}

#[test]
fn bad_sensing_settings_are_errors_naming_the_key() {
    let d = dir("bad");
    let cases = [
        ("[sensor]\nkind = \"spinning\"\nrange = -5.0\n", "sensor.range"),
        ("[sensor]\nkind = \"lidar9000\"\n", "kind"),
        ("[replan]\nlatency_s = -1.0\n", "replan.latency_s"),
        ("[[obstacles]]\nshape = \"box\"\ncenter = [84958.0, 447600.0, 2.0]\nsize = [1.0, 2.0]\n", "obstacles[1]"),
        (
            "[[obstacles]]\nshape = \"sphere\"\ncenter = [84958.0, 447600.0, 2.0]\nsize = [1.0]\nwaypoints = [[84958.0, 447610.0, 2.0]]\n",
            "waypoints need a speed",
        ),
    ];
    let cloud = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/clouds/delft_ahn3_1.laz");
    for (k, (extra, needle)) in cases.iter().enumerate() {
        let f = d.join(format!("bad{k}.toml"));
        let text = format!(
            "cloud = {:?}\nstart = [84958.0, 447619.0, 4.5]\ngoal = [84960.0, 447520.0, 4.5]\n{extra}",
            cloud.display().to_string()
        );
        std::fs::write(&f, text).unwrap();
        let (code, s) = headless(&[f.to_str().unwrap()], &d);
        assert_eq!(code, Some(2), "{s:?}");
        assert_eq!(s[0]["outcome"], "error");
        let reason = s[0]["reason"].as_str().unwrap();
        assert!(reason.contains(needle), "{needle:?} not in {reason:?}");
    }
}
