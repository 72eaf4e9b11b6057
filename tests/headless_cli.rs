//! `bto-sim headless`: every shipped scenario meets its verdict through the
//! same code path as the CLI; malformed scenarios exit 2 and name the
//! problem; parallel jobs and shards do not change the results.

mod common;
use common::{bin, root, tmp_dir};

use std::path::{Path, PathBuf};

fn shipped() -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(root().join("assets/scenarios"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    v.sort();
    v
}

fn report(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// The report without wall-clock figures.
fn without_wall_times(mut v: serde_json::Value) -> serde_json::Value {
    for s in v["scenarios"].as_array_mut().unwrap() {
        let o = s.as_object_mut().unwrap();
        o.remove("wall_time_s");
        o.remove("real_time_factor");
        o.remove("telemetry_csv");
        o["planning"].as_object_mut().unwrap().remove("time_ms");
        // A replan's planning time is wall-clock too (its iterations are not).
        if let Some(replans) = o.get_mut("replans").and_then(|r| r.as_array_mut()) {
            for r in replans {
                r.as_object_mut().unwrap().remove("planning_ms");
            }
        }
        if let Some(runs) = o.get_mut("runs").and_then(|r| r.as_array_mut()) {
            for r in runs {
                let r = r.as_object_mut().unwrap();
                r.remove("wall_time_s");
                r.remove("telemetry_csv");
            }
        }
    }
    v
}

#[test]
fn every_shipped_scenario_meets_its_verdict_and_jobs_do_not_change_results() {
    let dir = tmp_dir("suite");
    let (r1, r2, junit) = (dir.join("r1.json"), dir.join("r2.json"), dir.join("junit.xml"));
    let out = bin()
        .arg("headless")
        .args(shipped())
        .args(["--jobs", "2", "--report"])
        .arg(&r2)
        .arg("--junit")
        .arg(&junit)
        .arg("--csv")
        .arg(dir.join("csv"))
        .current_dir(std::env::temp_dir())
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{stderr}");
    let rep = report(&r2);
    let n = shipped().len();
    assert_eq!(rep["passed"], n, "{stderr}");
    assert_eq!(rep["failed"], 0);
    assert_eq!(rep["errors"], 0);
    let scen = rep["scenarios"].as_array().unwrap();
    let by_name = |part: &str| scen.iter().find(|s| s["scenario"].as_str().unwrap().contains(part)).unwrap();
    // The enclosed goal fails for the stated reason, which is a pass.
    let enclosed = by_name("enclosed");
    assert_eq!(enclosed["outcome"], "fail");
    assert_eq!(enclosed["fail_reason"], "no_path");
    // Vehicles reached their goals, with telemetry written.
    for s in scen.iter().filter(|s| s["vehicle"] != "none" && s["expected"] == "pass") {
        assert_eq!(s["reached_goal"], true, "{s}");
        assert!(s["collisions"].as_array().unwrap().is_empty(), "{s}");
        // A campaign keeps the telemetry of its worst run (and failed ones).
        let csv = match s["runs"].as_array() {
            Some(runs) => {
                let kept: Vec<&str> = runs.iter().filter_map(|r| r["telemetry_csv"].as_str()).collect();
                let on_disk: Vec<&&str> = kept.iter().filter(|f| std::path::Path::new(f).is_file()).collect();
                // Only the worst run's, and the rows name no removed file.
                assert_eq!((kept.len(), on_disk.len()), (1, 1), "the worst run's only: {kept:?}");
                on_disk[0].to_string()
            }
            None => s["telemetry_csv"].as_str().unwrap().to_string(),
        };
        let text = std::fs::read_to_string(&csv).unwrap();
        assert!(text.starts_with("t_s,x_m,y_m,z_m,vx_m_s,vy_m_s,vz_m_s,ref_x_m,ref_y_m,ref_z_m,clearance_m"), "{csv}");
    }
    for k in 1..=8 {
        let m = by_name(&format!("map{k}"));
        assert_eq!(m["planning"]["success"], true, "{m}");
    }
    // One JUnit test case per scenario.
    let xml = std::fs::read_to_string(&junit).unwrap();
    assert_eq!(xml.matches("<testcase").count(), n);
    assert!(!xml.contains("<failure") && !xml.contains("<error"));
    // The same suite on one job: the same numbers.
    let out = bin()
        .arg("headless")
        .args(shipped())
        .arg("--report")
        .arg(&r1)
        .arg("--csv")
        .arg(dir.join("csv1"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0));
    assert_eq!(without_wall_times(report(&r1)), without_wall_times(rep));
}

#[test]
fn shards_partition_the_suite_and_merge_back() {
    let dir = tmp_dir("shards");
    let maps: Vec<PathBuf> = shipped().into_iter().filter(|p| p.to_string_lossy().contains("map")).collect();
    let mut names = Vec::new();
    let mut files = Vec::new();
    for k in 1..=3 {
        let f = dir.join(format!("shard{k}.json"));
        let out = bin()
            .arg("headless")
            .args(&maps)
            .args(["--shard", &format!("{k}/3"), "--report"])
            .arg(&f)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
        for s in report(&f)["scenarios"].as_array().unwrap() {
            names.push(s["scenario"].as_str().unwrap().to_string());
        }
        files.push(f);
    }
    let mut all: Vec<String> = maps.iter().map(|p| p.display().to_string()).collect();
    all.sort();
    let mut got = names.clone();
    got.sort();
    assert_eq!(got, all, "every scenario exactly once");
    let merged = dir.join("all.json");
    let out = bin()
        .args(["report", "merge"])
        .args(&files)
        .arg("--out")
        .arg(&merged)
        .arg("--junit")
        .arg(dir.join("all.xml"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0));
    assert_eq!(report(&merged)["passed"], maps.len());
    let bad = bin().args(["headless", "--shard", "4/3"]).args(&maps).output().unwrap();
    assert_eq!(bad.status.code(), Some(2));
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn run_one(p: &Path) -> (i32, String, serde_json::Value) {
    let rep = p.with_extension("json");
    let out = bin().arg("headless").arg(p).arg("--report").arg(&rep).output().unwrap();
    (out.status.code().unwrap(), String::from_utf8_lossy(&out.stderr).into_owned(), report(&rep))
}

#[test]
fn malformed_scenarios_exit_2_and_name_the_problem() {
    let dir = tmp_dir("bad");
    let cloud = root().join("assets/clouds/delft_ahn3_1.laz");
    let c = cloud.display();
    let cases = [
        ("missing.toml", "cloud = 'nowhere.laz'\nstart = [0, 0, 0]\ngoal = [1, 1, 1]\n".to_string(), "no such file"),
        ("unknown.toml", format!("cloud = '{c}'\nstart = [0, 0, 0]\ngoal = [1, 1, 1]\nspeed = 3\n"), "line 4"),
        ("type.toml", format!("cloud = '{c}'\nstart = [0, 0, 0]\ngoal = [1, 1, 1]\n[params]\nseed = 'x'\n"), "line 5"),
        (
            "in_building.toml",
            // Under the roof of a row house (AHN3 class 6, roof at 12 m).
            format!(
                "cloud = '{c}'\nstart = [84914.0, 447499.0, 4.5]\ngoal = [84960.0, 447520.0, 4.5]\n[params]\nmax_altitude = 8.0\n"
            ),
            "solid building",
        ),
        (
            "outside.toml",
            format!("cloud = '{c}'\nstart = [0.0, 0.0, 5.0]\ngoal = [84823.0, 447442.0, 4.5]\n"),
            "outside",
        ),
    ];
    for (name, text, needle) in cases {
        let p = write(&dir, name, &text);
        let (code, stderr, rep) = run_one(&p);
        assert_eq!(code, 2, "{name}: {stderr}");
        assert!(stderr.contains(needle), "{name}: {stderr}");
        assert_eq!(rep["errors"], 1);
        assert!(rep["scenarios"][0]["reason"].as_str().unwrap().contains(needle));
    }
}

#[test]
fn a_missed_expectation_exits_1() {
    let dir = tmp_dir("missed");
    let map = root().join("assets/maps2d/map1.bmp");
    // map1 is solvable: expecting no_path is a miss.
    let p = write(
        &dir,
        "expect_fail.toml",
        &format!(
            "cloud = '{}'\nstart = [10, 10]\ngoal = [490, 490]\n[vehicle]\nkind = 'none'\n[expect]\noutcome = 'fail'\nreason = 'no_path'\n",
            map.display()
        ),
    );
    let (code, stderr, rep) = run_one(&p);
    assert_eq!(code, 1, "{stderr}");
    assert_eq!(rep["failed"], 1);
    assert!(stderr.contains("FAIL"), "{stderr}");
}

/// A quadrotor through the city's covered passage, the city written in
/// metres and in feet: the same flight (time, tracking error, clearance in
/// metres), telemetry positions in each file's units; a bare feet file with
/// the scenario's `units = "foot"` flies it too.
#[test]
fn the_same_city_in_feet_flies_like_the_city_in_metres() {
    let dir = tmp_dir("units");
    let mut summaries = Vec::new();
    for (name, extra, metres, bare) in [
        ("m", vec![], 1.0, false),
        ("ft", vec!["--units", "foot"], 0.3048, false),
        ("bare", vec!["--units", "foot"], 0.3048, true),
    ] {
        let cloud = dir.join(format!("city_{name}.las"));
        let out = bin()
            .args(["gen-city", "--facades", "--spacing", "1.0", "--out"])
            .arg(&cloud)
            .args(&extra)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
        if bare {
            // The coordinate-system record renamed: nothing states the unit.
            let mut bytes = std::fs::read(&cloud).unwrap();
            let tag = b"LASF_Projection";
            let at = (0..bytes.len() - tag.len()).find(|&i| &bytes[i..i + tag.len()] == tag).unwrap();
            bytes[at + 5] = b'X';
            std::fs::write(&cloud, bytes).unwrap();
        }
        // city_tunnel.toml's mission: through the passage at 3 m, ceiling 5 m.
        let f = |v: f64, o: f64| o / metres + v / metres;
        let (x0, x1, y, z, ceiling) =
            (f(110.0, 100_000.0), f(162.0, 100_000.0), f(32.0, 400_000.0), 3.0 / metres, 5.0 / metres);
        let text = format!(
            "cloud = '{}'\n{}start = [{x0}, {y}, {z}]\ngoal = [{x1}, {y}, {z}]\n[params]\nmax_altitude = {ceiling}\n[vehicle]\nkind = 'quadrotor'\n",
            cloud.display(),
            if bare { "units = 'foot'\n" } else { "" }
        );
        let p = write(&dir, &format!("tunnel_{name}.toml"), &text);
        let rep = p.with_extension("json");
        let csv = dir.join(format!("csv_{name}"));
        let out = bin().arg("headless").arg(&p).arg("--report").arg(&rep).arg("--csv").arg(&csv).output().unwrap();
        assert_eq!(out.status.code(), Some(0), "{name}: {}", String::from_utf8_lossy(&out.stderr));
        let s = report(&rep)["scenarios"][0].clone();
        assert_eq!(s["units"]["lengths"], "metre");
        let source = if bare {
            "option"
        } else if metres == 1.0 {
            "none"
        } else {
            "geotiff-key"
        };
        assert_eq!(s["units"]["positions"]["source"], source, "{name}");
        let telemetry = std::fs::read_to_string(s["telemetry_csv"].as_str().unwrap()).unwrap();
        // The header names each column's unit: positions the file's.
        let header: Vec<&str> = telemetry.lines().next().unwrap().split(',').collect();
        let unit = if metres == 1.0 { "m" } else { "ft" };
        assert_eq!(header[..4], ["t_s", &format!("x_{unit}"), &format!("y_{unit}"), &format!("z_{unit}")], "{name}");
        assert!(header.contains(&"vx_m_s") && header.contains(&"clearance_m"), "{header:?}");
        let row: Vec<f64> = telemetry.lines().nth(1).unwrap().split(',').map(|x| x.parse().unwrap()).collect();
        assert!(
            (row[1] - x0).abs() < 0.5 / metres && (row[3] - z).abs() < 0.5 / metres,
            "{name}: {row:?} in file units"
        );
        summaries.push(s);
    }
    // The keyed feet file flies the metric flight.
    for key in ["time_to_goal_s", "max_tracking_error_m", "min_clearance_m", "distance_m"] {
        let (a, b) = (summaries[0][key].as_f64().unwrap(), summaries[1][key].as_f64().unwrap());
        assert!((a - b).abs() <= 1e-3 * a.abs().max(1.0), "{key}: {a} (metres) vs {b} (feet)");
    }
    let lengths = |s: &serde_json::Value| -> Vec<f64> {
        s["planning"]["stages"].as_array().unwrap().iter().map(|x| x["length"].as_f64().unwrap()).collect()
    };
    for (a, b) in lengths(&summaries[0]).iter().zip(lengths(&summaries[1])) {
        assert!(((a - b) / a).abs() < 1e-6, "stage lengths {a} vs {b}");
    }
    // Every run took an iris's time over the 52 m passage, not a 0.35-foot toy's.
    for s in &summaries {
        let t = s["time_to_goal_s"].as_f64().unwrap();
        assert!(t < 60.0 && s["distance_m"].as_f64().unwrap() < 80.0, "{t} s");
    }
}

#[test]
fn speed_measures_a_flight_in_a_kept_app_and_skips_what_flies_nothing() {
    let tunnel = root().join("assets/scenarios/city_tunnel.toml");
    let map = root().join("assets/scenarios/map1.toml");
    let out = bin().arg("speed").arg(&tunnel).arg(&map).args(["--runs", "2"]).output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{stdout}\n{stderr}");
    let row = stdout.lines().find(|l| l.starts_with("| city_tunnel |")).unwrap_or_else(|| panic!("{stdout}"));
    let cells: Vec<&str> = row.trim_matches('|').split('|').map(str::trim).collect();
    assert_eq!(cells.len(), 12, "{row}");
    assert_eq!(cells[1], "quadrotor");
    let num = |s: &str| s.split_whitespace().next().unwrap().parse::<f64>().unwrap_or_else(|_| panic!("{s} in {row}"));
    // The flight's own length, and positive times in every part.
    assert!((num(cells[2]) - 18.8).abs() < 0.5, "{row}");
    for c in &cells[3..11] {
        assert!(num(c) > 0.0, "{c} in {row}");
    }
    // The breakdown is of the instrumented step.
    let parts: f64 = cells[7..11].iter().map(|c| num(c)).sum();
    assert!((parts - num(cells[6])).abs() < 0.02, "{row}");
    assert!(stderr.contains("map1.toml: no vehicle flies it, skipped"), "{stderr}");
    // A file that is not a scenario: exit 2, named.
    let bad = tmp_dir("speed").join("bad.toml");
    std::fs::write(&bad, "cloud = ").unwrap();
    let out = bin().arg("speed").arg(&bad).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("bad.toml"));
}

#[test]
fn the_window_without_a_display_is_a_clear_error_not_a_panic() {
    let out = bin()
        .arg("gui")
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .env_remove("WAYLAND_SOCKET")
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("no display") && err.contains("xvfb-run"), "{err}");
}
