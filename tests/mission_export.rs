//! Mission export and flying mission files: `plan --mission`, `headless
//! --mission DIR`, `bto-sim fly`, and scenarios with `mission = …`.

mod common;
use common::{bin, tmp};

use std::path::{Path, PathBuf};
use std::process::Output;

const DELFT: [&str; 10] = [
    "plan",
    "--map",
    "assets/clouds/delft_ahn3_1.laz",
    "--start",
    "84958,447619,4.5",
    "--goal",
    "84960,447520,4.5",
    "--max-altitude",
    "8",
    "--quiet",
];

fn export(file: &Path, extra: &[&str]) -> Output {
    bin()
        .args(DELFT)
        .args(["--vehicle", "quadrotor", "--crs", "EPSG:7415", "--mission"])
        .arg(file)
        .args(extra)
        .output()
        .unwrap()
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn fly(plan: &Path, report: &Path) -> (Option<i32>, serde_json::Value) {
    let out = bin()
        .args(["fly"])
        .arg(plan)
        .args(["--cloud", "assets/clouds/delft_ahn3_1.laz", "--crs", "EPSG:7415", "--report"])
        .arg(report)
        .output()
        .unwrap();
    (out.status.code(), json(report)["scenarios"][0].clone())
}

/// The default Delft mission exported: QGroundControl's structure, relative
/// altitudes from home, and the same mission in WPL 110 and GeoJSON.
#[test]
fn the_default_mission_exports_in_every_format() {
    let plan = tmp("delft.plan");
    let out = export(&plan, &[]);
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    let v = json(&plan);
    assert_eq!(v["fileType"], "Plan");
    let m = &v["mission"];
    assert_eq!(
        (m["version"].as_u64(), m["firmwareType"].as_u64(), m["vehicleType"].as_u64()),
        (Some(2), Some(12), Some(2))
    );
    let items = m["items"].as_array().unwrap();
    let cmds: Vec<u64> = items.iter().map(|i| i["command"].as_u64().unwrap()).collect();
    assert_eq!((cmds[0], cmds[1], *cmds.last().unwrap()), (22, 178, 21), "takeoff, speed, …, land: {cmds:?}");
    let wps: Vec<&serde_json::Value> = items.iter().filter(|i| i["command"] == 16).collect();
    assert!(wps.len() >= 2 && wps.len() < 100, "{} waypoints", wps.len());
    for (k, it) in items.iter().enumerate() {
        assert_eq!(it["doJumpId"].as_u64(), Some(k as u64 + 1));
        assert_eq!(it["params"].as_array().unwrap().len(), 7);
        let f = it["frame"].as_u64().unwrap();
        assert!(f == 3 || f == 2, "relative altitudes only (or no position): frame {f}");
    }
    // Home altitude + relative altitude = the file z of the item: the first
    // waypoint is the start, 4.5 m in NAP.
    let home = m["plannedHomePosition"].as_array().unwrap();
    let alt = wps[0]["params"][6].as_f64().unwrap() + home[2].as_f64().unwrap();
    assert!((alt - 4.5).abs() < 1e-3, "{alt}");
    // Delft: latitude 52.0, longitude 4.36 (not swapped).
    assert!((home[0].as_f64().unwrap() - 52.01).abs() < 0.01 && (home[1].as_f64().unwrap() - 4.36).abs() < 0.01);
    let fence = &v["geoFence"]["polygons"][0];
    assert_eq!(fence["inclusion"], true);
    assert_eq!(fence["polygon"].as_array().unwrap().len(), 4);

    let wpl = tmp("delft.waypoints");
    assert_eq!(export(&wpl, &["--firmware", "ardupilot", "--at-goal", "rtl"]).status.code(), Some(0));
    let text = std::fs::read_to_string(&wpl).unwrap();
    let rows: Vec<&str> = text.lines().collect();
    assert_eq!(rows[0], "QGC WPL 110");
    assert!(rows[1].starts_with("0\t1\t0\t16\t"), "home first: {}", rows[1]);
    assert!(rows[1..].iter().all(|r| r.split('\t').count() == 12));
    assert!(rows.last().unwrap().split('\t').nth(3) == Some("20"), "return to launch at the goal");

    let geo = tmp("delft.geojson");
    assert_eq!(export(&geo, &[]).status.code(), Some(0));
    let g = json(&geo);
    assert_eq!(g["type"], "FeatureCollection");
    let first = &g["features"][0]["geometry"]["coordinates"][0];
    assert!((first[0].as_f64().unwrap() - 4.36).abs() < 0.01, "GeoJSON is longitude first: {first}");
}

/// Fly the export as an autopilot would: it passes; two waypoints across a
/// building fail with a collision, its time and place.
#[test]
fn the_export_flies_and_a_mission_across_a_building_does_not() {
    let plan = tmp("fly.plan");
    assert_eq!(export(&plan, &[]).status.code(), Some(0));
    let (code, r) = fly(&plan, &tmp("fly.json"));
    assert_eq!(code, Some(0), "{r}");
    assert_eq!(r["outcome"], "pass", "{r}");
    assert!(r["collisions"].as_array().unwrap().is_empty());

    // A speed change half-way (1 m/s from there on) is flown: slower.
    let mut slow = json(&plan);
    let mut items = slow["mission"]["items"].as_array().unwrap().clone();
    let mut change = items[1].clone();
    assert_eq!(change["command"], 178);
    change["params"][1] = serde_json::json!(1.0);
    items.insert(items.len() / 2, change);
    slow["mission"]["items"] = serde_json::Value::Array(items);
    let slow_file = tmp("slow.plan");
    std::fs::write(&slow_file, serde_json::to_string(&slow).unwrap()).unwrap();
    let (code, s) = fly(&slow_file, &tmp("slow.json"));
    assert_eq!(code, Some(0), "{s}");
    let (fast_t, slow_t) = (r["time_to_goal_s"].as_f64().unwrap(), s["time_to_goal_s"].as_f64().unwrap());
    assert!(slow_t > fast_t + 10.0, "{fast_t} s, then {slow_t} s with the speed change");

    let mut v = json(&plan);
    let items = v["mission"]["items"].as_array().unwrap().clone();
    let wps: Vec<serde_json::Value> = items.iter().filter(|i| i["command"] == 16).cloned().collect();
    let straight = vec![
        items[0].clone(),
        items[1].clone(),
        wps[0].clone(),
        wps.last().unwrap().clone(),
        items.last().unwrap().clone(),
    ];
    v["mission"]["items"] = serde_json::Value::Array(straight);
    let bad = tmp("across.plan");
    std::fs::write(&bad, serde_json::to_string(&v).unwrap()).unwrap();
    let (code, r) = fly(&bad, &tmp("across.json"));
    assert_eq!(code, Some(1), "{r}");
    assert_eq!(r["fail_reason"], "collision", "{r}");
    let c = &r["collisions"][0];
    assert!(c["t"].as_f64().unwrap() > 0.0 && c["position"].as_array().unwrap().len() == 3, "{c}");
}

/// A cloud that names no coordinate system, without --crs: refused before
/// planning, with exit 2 and a message naming --crs.
#[test]
fn an_export_without_a_coordinate_system_is_refused() {
    let out = bin().args(DELFT).args(["--vehicle", "quadrotor", "--mission"]).arg(tmp("none.plan")).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--crs"), "{err}");
    assert!(!tmp("none.plan").exists());
    // A bad --crs is bad input too.
    let out = bin().args(DELFT).args(["--crs", "RD New"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
}

/// `headless --mission DIR` writes one mission per planned scenario, and
/// the scenario key `mission` flies one.
#[test]
fn headless_exports_missions_and_flies_them() {
    let dir = tmp("missions");
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let out = bin()
        .args(["headless"])
        .arg(root.join("assets/scenarios/delft_street_level.toml"))
        .arg("--mission")
        .arg(&dir)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    let plan = dir.join("delft_street_level.plan");
    assert!(plan.is_file());
    let scenario = tmp("fly-it.toml");
    std::fs::write(
        &scenario,
        format!(
            "cloud = {:?}\nstart = [84958.0, 447619.0, 4.5]\ngoal = [84960.0, 447520.0, 4.5]\ncrs = \"EPSG:7415\"\nmission = {:?}\n[vehicle]\nkind = \"quadrotor\"\n",
            root.join("assets/clouds/delft_ahn3_1.laz"),
            plan
        ),
    )
    .unwrap();
    let report = tmp("fly-it.json");
    let out = bin().args(["headless"]).arg(&scenario).arg("--report").arg(&report).output().unwrap();
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(json(&report)["scenarios"][0]["outcome"], "pass");
}
