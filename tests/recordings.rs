//! MCAP recordings (`headless --mcap DIR`, `fly --mcap FILE`): written for
//! every run an app simulated, named as its telemetry is, the same bytes
//! for the same run at any `--jobs`. (`.ci/check_mcap.py` reads them with
//! the MCAP project's own Python reader and decodes every message.)

mod common;

use std::path::Path;

use common::{bin, root, tmp_dir};

const MAGIC: &[u8] = b"\x89MCAP0\r\n";

fn report(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

#[test]
fn headless_records_each_run_with_the_same_bytes_at_any_jobs() {
    let scenarios = ["delft_street_level", "map1"].map(|s| root().join(format!("assets/scenarios/{s}.toml")));
    let mut recorded = Vec::new();
    for jobs in ["1", "2"] {
        let dir = tmp_dir(&format!("mcap-jobs{jobs}"));
        let rep = dir.join("report.json");
        let out = bin()
            .arg("headless")
            .args(&scenarios)
            .args(["--jobs", jobs, "--mcap"])
            .arg(&dir)
            .arg("--report")
            .arg(&rep)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
        let r = report(&rep);
        let s = &r["scenarios"];
        let file = s[0]["mcap"].as_str().expect("the flight was recorded");
        assert_eq!(Path::new(file), dir.join("delft_street_level.mcap"));
        // A 2D map is planned without an app: nothing to record.
        assert!(s[1].get("mcap").is_none(), "{}", s[1]);
        let bytes = std::fs::read(file).unwrap();
        assert!(bytes.starts_with(MAGIC) && bytes.ends_with(MAGIC), "an MCAP file, closed");
        recorded.push(bytes);
    }
    assert!(recorded[0] == recorded[1], "the same run gave different bytes with --jobs 2");
}

/// `bto-sim fly` of the shipped street-level mission, recorded to `mcap`.
fn fly(mcap: &Path) -> std::process::Output {
    bin()
        .arg("fly")
        .arg(root().join("assets/missions/delft_street_level.plan"))
        .arg("--cloud")
        .arg(root().join("assets/clouds/delft_ahn3_1.laz"))
        .args(["--crs", "EPSG:7415", "--mcap"])
        .arg(mcap)
        .output()
        .unwrap()
}

#[test]
fn fly_records_the_mission_flight_to_the_file_named() {
    let dir = tmp_dir("mcap-fly");
    let file = dir.join("flight.mcap");
    let out = fly(&file);
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    let bytes = std::fs::read(&file).unwrap();
    assert!(bytes.starts_with(MAGIC) && bytes.len() > 1_000_000, "{} bytes", bytes.len());
    // A folder in its place is refused before anything flies.
    let out = fly(&dir);
    assert_eq!(out.status.code(), Some(2), "{}", String::from_utf8_lossy(&out.stderr));
}

#[test]
fn plan_records_the_cloud_the_trees_and_the_stages_and_a_map_is_refused() {
    let dir = tmp_dir("mcap-plan");
    let plan = |file: &Path| {
        bin()
            .args(["plan", "--map"])
            .arg(root().join("assets/clouds/delft_ahn3_1.laz"))
            .args(["--start", "84960,447522,15", "--goal", "84872,447451,15", "--quiet", "--mcap"])
            .arg(file)
            .output()
            .unwrap()
    };
    let (a, b) = (dir.join("a.mcap"), dir.join("b.mcap"));
    for f in [&a, &b] {
        let out = plan(f);
        assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    }
    let bytes = std::fs::read(&a).unwrap();
    assert!(bytes.starts_with(MAGIC) && bytes.ends_with(MAGIC));
    assert!(bytes == std::fs::read(&b).unwrap(), "the same plan gave different bytes");
    for topic in ["/cloud", "/plan", "/events"] {
        assert!(bytes.windows(topic.len()).any(|w| w == topic.as_bytes()), "no {topic}");
    }
    let out = bin()
        .args(["plan", "--map"])
        .arg(root().join("assets/maps2d/map1.bmp"))
        .args(["--start", "10,10", "--goal", "100,100", "--mcap"])
        .arg(dir.join("map.mcap"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
}
