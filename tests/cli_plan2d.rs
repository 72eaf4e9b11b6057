//! The `plan` command's contract, checked from outside: exit codes, JSON.

mod common;
use common::{bin, tmp};

#[test]
fn plan_map3_writes_the_json_contract() {
    let json = tmp("map3.json");
    let out = bin()
        .args(["plan", "--map", "assets/maps2d/map3.bmp", "--start", "330,350", "--goal", "490,490", "--seed", "4"])
        .arg("--json")
        .arg(&json)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(v["success"], true);
    assert_eq!(v["planner"], "bto");
    assert_eq!(v["seed"], 4);
    let stages = v["stages"].as_array().unwrap();
    let names: Vec<&str> = stages.iter().map(|s| s["name"].as_str().unwrap()).collect();
    assert_eq!(names, ["raw", "downsampled", "upsampled", "smoothed"]);
    for s in stages {
        let pts = s["points"].as_array().unwrap();
        assert_eq!(pts[0], serde_json::json!([330.0, 350.0]));
        assert_eq!(pts[pts.len() - 1], serde_json::json!([490.0, 490.0]));
        assert!(s["length"].as_f64().unwrap() > 160.0 * std::f64::consts::SQRT_2);
        assert!(s["time_ms"].as_f64().unwrap() >= 0.0);
    }
    assert!(v["trees"]["start"]["nodes"].as_u64().unwrap() > 1);
    assert!(v["trees"]["goal"]["nodes"].as_u64().unwrap() > 1);
    assert_eq!(v["params"]["step"], 20.0);
    assert_eq!(v["params"]["threshold"], 10.0);
    assert_eq!(v["params"]["upsample_iters"], 1000);
    assert!(v["total_time_ms"].as_f64().unwrap() > 0.0);
}

#[test]
fn every_planner_runs_from_the_command_line() {
    for planner in ["bto", "rrt", "birrt", "rrt-connect", "rrt-star"] {
        let json = tmp(&format!("map7-{planner}.json"));
        let out = bin()
            .args([
                "plan",
                "--map",
                "assets/maps2d/map7.bmp",
                "--start",
                "490,10",
                "--goal",
                "10,490",
                "--planner",
                planner,
            ])
            .arg("--json")
            .arg(&json)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(0), "{planner}: {}", String::from_utf8_lossy(&out.stderr));
        let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
        assert_eq!(v["planner"], planner);
        assert_eq!(v["stages"][0]["name"], "raw");
    }
}

#[test]
fn no_path_within_budget_exits_1() {
    // map5's single tunnel cannot be found in 3 iterations.
    let out = bin()
        .args(["plan", "--map", "assets/maps2d/map5.bmp", "--start", "10,245", "--goal", "490,245", "--max-iters", "3"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("no path found"));
}

#[test]
fn bad_input_exits_2_with_one_line() {
    let cases: &[(&[&str], &str)] = &[
        (&["--map", "assets/maps2d/map1.bmp", "--start", "10,10", "--goal", "900,490"], "outside"),
        (&["--map", "assets/maps2d/map1.bmp", "--start", "10", "--goal", "490,490"], "expected 2"),
        (&["--map", "assets/maps2d/map1.bmp", "--start", "nan,10", "--goal", "490,490"], "finite"),
        (&["--map", "assets/maps2d/map1.bmp", "--start", "abc,10", "--goal", "490,490"], "not a number"),
        (&["--map", "assets/maps2d/nope.bmp", "--start", "10,10", "--goal", "490,490"], "cannot read"),
        (&["--map", "README.md", "--start", "10,10", "--goal", "490,490"], "unsupported map type"),
        (&["--map", "assets/maps2d/map1.bmp", "--start", "10,10", "--goal", "490,490", "--step", "0"], "step"),
        (&["--map", "assets/maps2d/map1.bmp", "--start", "10,10", "--goal", "490,490", "--planner", "astar"], "astar"),
        (
            &["--map", "assets/maps2d/map1.bmp", "--start", "10,10", "--goal", "490,490", "--safe", "3"],
            "only for point clouds",
        ),
    ];
    for (args, needle) in cases {
        let out = bin().arg("plan").args(*args).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: stderr lacks '{needle}': {err}");
    }
    // A start inside an obstacle of map3 (the maze walls).
    let out = bin()
        .args(["plan", "--map", "assets/maps2d/map3.bmp", "--start", "90,115", "--goal", "490,490"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("inside an obstacle"), "{err}");
    assert_eq!(err.trim().lines().count(), 1, "one line: {err}");
}

/// Run from another working directory: the default `assets/maps2d` must
/// still be found.
#[test]
fn bench_writes_csv_markdown_plots_and_ompl_logs() {
    let dir = tmp("bench");
    let out = bin()
        .current_dir(std::env::temp_dir())
        .args(["bench", "--runs", "2", "--only", "map1,map7", "--anytime", "--quiet", "--out"])
        .arg(&dir)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    let runs = std::fs::read_to_string(dir.join("runs.csv")).unwrap();
    assert_eq!(runs.lines().count(), 1 + 2 * 6 * 2, "header + maps x configurations x runs");
    let md = std::fs::read_to_string(dir.join("summary.md")).unwrap();
    assert!(md.contains("| map7 | rrt-star |"));
    assert!(md.contains("| map | bto | bto-anytime | rrt |"), "{md}");
    assert!(md.contains("Equally post-processed") && md.contains("Success rate"), "{md}");
    assert!(md.contains("24/24 passed"), "{md}");
    let log = std::fs::read_to_string(dir.join("ompl/map1.log")).unwrap();
    assert!(log.contains("6 planners") && log.contains("2 runs per planner"));
    assert_eq!(log.matches("\n.\n").count(), 6, "one terminator per configuration");
    assert!(log.contains("bto_bto_anytime"));
    for f in [
        "cost.png",
        "cost_post.png",
        "time.png",
        "nodes.png",
        "upsample_iterations.png",
        "paths_map1_bto.png",
        "paths_map1_bto-anytime.png",
        "slope_map7.png",
    ] {
        let bytes = std::fs::read(dir.join("plots").join(f)).unwrap();
        assert_eq!(&bytes[1..4], b"PNG", "{f}");
    }
}

/// Output paths are checked before any work: an unwritable path is the
/// error even when the query itself is bad (the start below lies in an
/// obstacle, which the planner would report first).
#[test]
fn unwritable_outputs_are_refused_before_planning() {
    let missing = std::env::temp_dir().join("bto-sim-no-such-dir").join("out.x");
    for flag in ["--json", "--plot"] {
        let out = bin()
            .args(["plan", "--map", "assets/maps2d/map3.bmp", "--start", "300,300", "--goal", "490,490", flag])
            .arg(&missing)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{err}");
        assert!(err.contains("cannot write") && err.contains(flag), "{flag}: {err}");
        assert!(!missing.exists());
    }
    // A writable path leaves no probe file behind when the plan then fails.
    let json = tmp("never-written.json");
    let out = bin()
        .args(["plan", "--map", "assets/maps2d/map3.bmp", "--start", "300,300", "--goal", "490,490", "--json"])
        .arg(&json)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(!json.exists());
}

/// `--anytime` and its tuning flags reach the pipeline; bad values are
/// one-line errors.
#[test]
fn anytime_flags_plan_and_bad_values_are_refused() {
    let json = tmp("anytime.json");
    let out = bin()
        .args(["plan", "--map", "assets/maps2d/map3.bmp", "--start", "330,350", "--goal", "490,490", "--anytime"])
        .arg("--json")
        .arg(&json)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(v["params"]["anytime"]["restarts"], 4);
    for (flag, value, msg) in [
        ("--anytime-restarts", "0", "restarts"),
        ("--step", "1e9", "larger than the planning volume"),
        ("--threshold", "25", "threshold 25 is larger than the step 20"),
        ("--upsample-iters", "100000000", "exceed the limit"),
    ] {
        let out = bin()
            .args(["plan", "--map", "assets/maps2d/map1.bmp", "--start", "10,10", "--goal", "490,490", flag, value])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{flag}: {err}");
        assert!(err.contains(msg), "{flag}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{err}");
    }
}
