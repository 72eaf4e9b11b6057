//! `analyze`, `gen-city` and `plan` on clouds, checked from outside.

mod common;
use common::{bin, tmp};

use std::path::PathBuf;
use std::process::Output;

fn run(args: &[&str]) -> Output {
    bin().args(args).output().unwrap()
}

fn ok(out: &Output) {
    assert_eq!(out.status.code(), Some(0), "stderr: {}", String::from_utf8_lossy(&out.stderr));
}

fn json(path: &PathBuf) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

#[test]
fn analyze_reports_the_contract() {
    let j = tmp("analyze.json");
    let out = run(&["analyze", "assets/clouds/delft_ahn3_2.laz", "--quiet", "--json", j.to_str().unwrap()]);
    ok(&out);
    let v = json(&j);
    assert_eq!(v["points"], 208_432);
    let min = v["bounds"]["min"].as_array().unwrap();
    let max = v["bounds"]["max"].as_array().unwrap();
    assert!(min[0].as_f64().unwrap() > 84_999.0 && max[1].as_f64().unwrap() > 447_600.0, "file coordinates");
    let size: Vec<f64> = (0..3).map(|k| max[k].as_f64().unwrap() - min[k].as_f64().unwrap()).collect();
    assert!((size[0] - 72.3).abs() < 0.1 && (size[1] - 228.5).abs() < 0.1 && (size[2] - 26.9).abs() < 0.1, "{size:?}");
    assert!(v["attributes"].as_array().unwrap().iter().any(|a| a == "classification"));
    let (mean, std) = (v["density"]["mean"].as_f64().unwrap(), v["density"]["std"].as_f64().unwrap());
    let safe = v["suggested"]["safe_distance"].as_f64().unwrap();
    let step = v["suggested"]["step"].as_f64().unwrap();
    assert!((safe - (mean + 3.0 * std)).abs() < 1e-9 && (step - 2.0 * safe).abs() < 1e-9);
    assert_eq!(v["obstacles"]["auto"]["mode"], "solid");
    let frac = v["obstacles"]["solid_area_fraction"].as_f64().unwrap();
    assert!(frac > 0.05 && frac < 0.9, "{frac}");
}

fn city(name: &str, extra: &[&str]) -> (PathBuf, serde_json::Value) {
    let out_path = tmp(name);
    let layout = tmp(&format!("{name}.json"));
    let mut args = vec!["gen-city", "--out", out_path.to_str().unwrap(), "--layout", layout.to_str().unwrap()];
    args.extend_from_slice(extra);
    ok(&run(&args));
    (out_path, json(&layout))
}

/// The generated tower, in file coordinates, and a query across it 15 m up.
struct Tower {
    origin: [f64; 2],
    x: [f64; 2],
    y: [f64; 2],
    start: String,
    goal: String,
}

fn tower(layout: &serde_json::Value) -> Tower {
    let o = &layout["origin"];
    let origin = [o[0].as_f64().unwrap(), o[1].as_f64().unwrap()];
    let t = &layout["layout"]["tower"];
    let f = |a: &str, k: usize| t[a][k].as_f64().unwrap();
    let (x, y) = ([f("min", 0), f("max", 0)], [f("min", 1), f("max", 1)]);
    let ym = origin[1] + (y[0] + y[1]) / 2.0;
    let start = format!("{},{ym},15", origin[0] + x[0] - 6.0);
    let goal = format!("{},{ym},15", origin[0] + x[1] + 6.0);
    Tower { origin, x, y, start, goal }
}

fn plan(map: &std::path::Path, t: &Tower, extra: &[&str]) -> Output {
    let mut args = vec!["plan", "--map", map.to_str().unwrap(), "--start", &t.start, "--goal", &t.goal, "--quiet"];
    args.extend_from_slice(extra);
    run(&args)
}

#[test]
fn gen_city_writes_readable_las_laz_and_ply() {
    for ext in ["las", "laz", "ply"] {
        let (path, _) = city(&format!("c.{ext}"), &["--spacing", "1.0"]);
        let j = tmp(&format!("c-{ext}.json"));
        ok(&run(&["analyze", path.to_str().unwrap(), "--quiet", "--json", j.to_str().unwrap()]));
        let v = json(&j);
        assert!(v["points"].as_u64().unwrap() > 20_000, "{ext}");
        assert!(v["bounds"]["min"][0].as_f64().unwrap() >= 100_000.0, "{ext}: big coordinates kept");
    }
}

#[test]
fn plan_on_a_cloud_in_file_coordinates_with_exports() {
    let (path, layout) = city("plan.laz", &["--facades"]);
    let t = tower(&layout);
    let j = tmp("plan.json");
    let csv = tmp("path.csv");
    ok(&plan(&path, &t, &["--json", j.to_str().unwrap(), "--export", csv.to_str().unwrap()]));
    let v = json(&j);
    assert_eq!(v["success"], true);
    let stages = v["stages"].as_array().unwrap();
    assert_eq!(stages.len(), 4);
    let first = stages[0]["points"][0].as_array().unwrap();
    assert!((first[0].as_f64().unwrap() - (t.origin[0] + t.x[0] - 6.0)).abs() < 1e-6, "points in file coordinates");
    assert_eq!(first.len(), 3);
    assert!(v["params"]["safe_distance"].as_f64().unwrap() > 0.0);
    assert_eq!(v["params"]["obstacles"], "solid");
    let text = std::fs::read_to_string(&csv).unwrap();
    assert_eq!(text.lines().next(), Some("x,y,z"));
    assert_eq!(text.lines().count(), 1 + stages[3]["points"].as_array().unwrap().len());
    // PLY and LAS exports of a chosen stage.
    for ext in ["ply", "las"] {
        let f = tmp(&format!("up.{ext}"));
        ok(&plan(&path, &t, &["--export", f.to_str().unwrap(), "--export-stage", "upsampled"]));
        let j = tmp(&format!("up-{ext}.json"));
        ok(&run(&["analyze", f.to_str().unwrap(), "--quiet", "--json", j.to_str().unwrap(), "--safe", "1"]));
        let n = json(&j)["points"].as_u64().unwrap() as usize;
        assert_eq!(n, stages[2]["points"].as_array().unwrap().len(), "{ext}");
    }
}

#[test]
fn bad_cloud_input_exits_2_with_a_message() {
    let (path, layout) = city("bad.laz", &["--spacing", "1.0"]);
    let p = path.to_str().unwrap();
    let o = [tower(&layout).origin[0], tower(&layout).origin[1]];
    let t = &layout["layout"]["tower"];
    let roof = format!(
        "{},{},{}",
        o[0] + t["min"][0].as_f64().unwrap() + 20.0,
        o[1] + t["min"][1].as_f64().unwrap() + 20.0,
        60.2
    );
    let inside = format!(
        "{},{},{}",
        o[0] + t["min"][0].as_f64().unwrap() + 20.0,
        o[1] + t["min"][1].as_f64().unwrap() + 20.0,
        20.0
    );
    let fine = format!("{},{},{}", o[0] + 6.0, o[1] + 6.0, 10.0);
    let outside = format!("{},{},{}", o[0] - 500.0, o[1], 10.0);
    let corrupt = tmp("corrupt.laz");
    std::fs::write(&corrupt, b"LASF\x01\x02 definitely not a cloud").unwrap();
    let empty = tmp("empty.ply");
    std::fs::write(
        &empty,
        b"ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\nproperty float y\nproperty float z\nend_header\n",
    )
    .unwrap();
    let nan = tmp("nan.ply");
    // Binary PLY can hold a NaN coordinate.
    let mut bytes = b"ply\nformat binary_little_endian 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\nend_header\n".to_vec();
    for v in [1.0f32, 2.0, 3.0, f32::NAN, 1.0, 1.0] {
        bytes.extend_from_slice(&v.to_le_bytes());
    }
    std::fs::write(&nan, bytes).unwrap();
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["plan", "--map", p, "--start", &roof, "--goal", &fine], "safe distance"),
        (vec!["plan", "--map", p, "--start", &fine, "--goal", &inside], "solid building"),
        (vec!["plan", "--map", p, "--start", &fine, "--goal", &outside], "outside"),
        (vec!["plan", "--map", p, "--start", "1,2", "--goal", &fine], "expected 3"),
        (vec!["plan", "--map", p, "--start", &fine, "--goal", &outside, "--solid-resolution", "0"], "resolution"),
        (vec!["plan", "--map", p, "--start", &fine, "--goal", &outside, "--height-threshold", "nan"], "threshold"),
        (vec!["plan", "--map", corrupt.to_str().unwrap(), "--start", &fine, "--goal", &fine], "corrupt.laz"),
        (vec!["analyze", empty.to_str().unwrap()], "empty"),
        (vec!["analyze", nan.to_str().unwrap()], "non-finite"),
        (vec!["analyze", "assets/clouds/missing.laz"], "missing.laz"),
        (vec!["analyze", p, "--voxel", "-1"], "voxel"),
        (vec!["gen-city", "--out", "/tmp/x.xyz"], "expected .las"),
        (vec!["gen-city", "--out", "/tmp/x.las", "--copc"], "copc.laz"),
        (vec!["convert", p, "/tmp/x.xyz"], "expected .las"),
        (vec!["convert", "assets/clouds/missing.laz", "/tmp/x.copc.laz"], "missing.laz"),
        (vec!["convert", p, p], "also an input"),
        (vec!["analyze", p, "--region", "1,2,3"], "region"),
        (vec!["analyze", p, "--region", "5,0,1,1"], "x0 < x1"),
        (vec!["analyze", p, "--region", "0,0,1,1"], "no point lies in the region"),
        (
            vec!["plan", "--map", p, "--start", &fine, "--goal", &fine, "--corridor-margin", "10"],
            "applies to COPC clouds",
        ),
    ];
    for (args, needle) in cases {
        let mut args = args.clone();
        args.push("--quiet");
        if args[0] == "gen-city" || args[0] == "convert" {
            args.pop();
        }
        let out = run(&args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: stderr lacks '{needle}': {err}");
    }
}

#[test]
fn obstacle_modes_from_the_command_line() {
    // Hollow towers: points mode flies through, solid goes around or over.
    let (path, layout) = city("hollow.laz", &[]);
    let t = tower(&layout);
    let mut through = Vec::new();
    for mode in ["points", "solid"] {
        let j = tmp(&format!("{mode}.json"));
        ok(&plan(&path, &t, &["--obstacles", mode, "--json", j.to_str().unwrap()]));
        let v = json(&j);
        assert_eq!(v["params"]["obstacles"], mode);
        let inside = v["stages"][0]["points"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|p| {
                let (x, y, z) = (
                    p[0].as_f64().unwrap() - t.origin[0],
                    p[1].as_f64().unwrap() - t.origin[1],
                    p[2].as_f64().unwrap(),
                );
                x > t.x[0] && x < t.x[1] && y > t.y[0] && y < t.y[1] && z < 60.0
            })
            .count();
        through.push(inside);
    }
    assert!(through[0] > 0, "points mode should pass through the hollow tower");
    assert_eq!(through[1], 0, "solid mode must not");
}

/// Two adjacent Delft tiles as separate files (repeated --map, or a quoted
/// glob): one scene, a path from a point in one to a point in the other,
/// reported in the files' coordinates.
#[test]
fn plan_across_two_tiles_given_as_files_or_a_pattern() {
    let out_json = tmp("tiles.json");
    let (start, goal) = ("84930,447520,32", "85050,447520,32");
    let map1 = "assets/clouds/delft_ahn3_1.laz";
    let map2 = "assets/clouds/delft_ahn3_2.laz";
    let out = run(&[
        "plan",
        "--map",
        map1,
        "--map",
        map2,
        "--start",
        start,
        "--goal",
        goal,
        "--quiet",
        "--json",
        out_json.to_str().unwrap(),
    ]);
    ok(&out);
    let v = json(&out_json);
    assert_eq!(v["success"], true);
    let stages = v["stages"].as_array().unwrap();
    let last = stages.last().unwrap()["points"].as_array().unwrap();
    assert_eq!(last[0], serde_json::json!([84930.0, 447520.0, 32.0]));
    assert_eq!(last[last.len() - 1], serde_json::json!([85050.0, 447520.0, 32.0]));
    let out = run(&["plan", "--map", "assets/clouds/delft_ahn3_*.laz", "--start", start, "--goal", goal, "--quiet"]);
    ok(&out);
    // One tile alone does not reach the goal: a clear error, exit 2.
    let out = run(&["plan", "--map", map1, "--start", start, "--goal", goal, "--quiet"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("outside the cloud's planning volume"));
}

/// `convert` writes COPC that reads back as the source did; `analyze`
/// reads a region of it.
#[test]
fn convert_to_copc_and_back() {
    let (src, _) = city("conv.laz", &["--spacing", "1.0"]);
    let copc = tmp("conv.copc.laz");
    ok(&run(&["convert", src.to_str().unwrap(), copc.to_str().unwrap()]));
    let a = bto_core::cloud::PointCloud::load(&src, None).unwrap();
    let b = bto_core::cloud::PointCloud::load(&copc, None).unwrap();
    assert!(bto_core::cloud::copc::is_copc_file(&copc).unwrap());
    assert_eq!(a.origin, b.origin);
    let key = |c: &bto_core::cloud::PointCloud| {
        let mut v: Vec<_> = (0..c.len())
            .map(|i| (c.points[i].map(f32::to_bits), c.attributes.classification.as_ref().unwrap()[i]))
            .collect();
        v.sort_unstable();
        v
    };
    assert_eq!(key(&a), key(&b));
    // Back to plain LAZ, and a region of the COPC file analysed.
    let back = tmp("conv_back.laz");
    ok(&run(&["convert", copc.to_str().unwrap(), back.to_str().unwrap()]));
    assert_eq!(key(&bto_core::cloud::PointCloud::load(&back, None).unwrap()), key(&a));
    let j = tmp("conv_region.json");
    let o = a.origin;
    let region = format!("{},{},{},{}", o[0] + 10.0, o[1] + 10.0, o[0] + 60.0, o[1] + 50.0);
    ok(&run(&["analyze", copc.to_str().unwrap(), "--region", &region, "--quiet", "--json", j.to_str().unwrap()]));
    let n = json(&j)["points"].as_u64().unwrap();
    assert!(n > 1000 && (n as usize) < a.len() / 4, "{n} of {}", a.len());
}

/// A plan on a large generated COPC city decodes only the corridor's
/// octree nodes (under 25 % of the points), says how many, and widens the
/// corridor once when it holds no path.
#[test]
fn plan_on_a_large_copc_city_reads_only_the_corridor() {
    let (path, layout) = city("big.copc.laz", &["--size", "1000,1000", "--spacing", "1.2"]);
    let t = tower(&layout);
    let j = tmp("big.json");
    ok(&plan(&path, &t, &["--json", j.to_str().unwrap()]));
    let v = json(&j);
    assert_eq!(v["success"], true);
    let r = &v["copc_read"];
    let (total, decoded) = (r["points_total"].as_u64().unwrap(), r["points_decoded"].as_u64().unwrap());
    assert!(total > 600_000, "a large city: {total}");
    assert!((decoded as f64) < 0.25 * total as f64, "decoded {decoded} of {total}");
    assert!(r["points_in_region"].as_u64().unwrap() <= decoded);
    // An oriented corridor around the line, and the plan inside it.
    let c = &r["corridor"];
    let radius = c["radius"].as_f64().unwrap();
    assert_eq!(radius, 80.0, "the default floor for a short mission: {c}");
    let (a, b) = (c["from"].as_array().unwrap(), c["to"].as_array().unwrap());
    let (a, b) = ([a[0].as_f64().unwrap(), a[1].as_f64().unwrap()], [b[0].as_f64().unwrap(), b[1].as_f64().unwrap()]);
    let corridor = bto_core::cloud::copc::Corridor { a, b, radius };
    for stage in v["stages"].as_array().unwrap() {
        for p in stage["points"].as_array().unwrap() {
            let q = [p[0].as_f64().unwrap(), p[1].as_f64().unwrap()];
            assert!(corridor.contains(q), "{} leaves the corridor at {q:?}", stage["name"]);
        }
    }
    assert!(v["notes"].as_array().unwrap().iter().any(|n| n.as_str().unwrap().contains(&format!("of {total} points"))));
    // A corridor too narrow to pass the tower under a 40 m ceiling: the
    // plan widens it once and succeeds.
    let j = tmp("big_widened.json");
    ok(&plan(&path, &t, &["--corridor-margin", "15", "--max-altitude", "40", "--json", j.to_str().unwrap()]));
    let v = json(&j);
    assert_eq!(v["success"], true);
    assert!(v["notes"].as_array().unwrap().iter().any(|n| n.as_str().unwrap().contains("widened")), "{}", v["notes"]);
    // The whole cloud on request.
    let j = tmp("big_all.json");
    ok(&plan(&path, &t, &["--region", "all", "--json", j.to_str().unwrap()]));
    assert!(json(&j).get("copc_read").is_none());
}

/// The layout's origin and units from `gen-city --layout`: file coordinates
/// of a local point (metres).
fn to_file(layout: &serde_json::Value, local: [f64; 3]) -> [f64; 3] {
    let o = &layout["origin"];
    let u = &layout["units"];
    let metres = |name: &serde_json::Value| match name.as_str().unwrap() {
        "metre" => 1.0,
        "foot" => 0.3048,
        "us-foot" => 1200.0 / 3937.0,
        other => panic!("unit {other}"),
    };
    let s = [metres(&u["horizontal"]), metres(&u["horizontal"]), metres(&u["vertical"])];
    [0, 1, 2].map(|k| o[k].as_f64().unwrap() + local[k] / s[k])
}

fn csv_point(p: [f64; 3]) -> String {
    format!("{},{},{}", p[0], p[1], p[2])
}

fn stage_lengths(v: &serde_json::Value) -> Vec<f64> {
    v["stages"].as_array().unwrap().iter().map(|s| s["length"].as_f64().unwrap()).collect()
}

/// The same generated city written in metres, in feet (GeoTIFF keys), in
/// feet (LAS 1.4 WKT) and in US survey feet, and a feet file that states no
/// unit read with `--units foot`: the same plan in metres, and positions in
/// each file's own units.
#[test]
fn a_city_in_feet_plans_like_the_city_in_metres() {
    let variants: [(&str, &[&str], f64, &str); 4] = [
        ("u_m.laz", &[], 1.0, "none"),
        ("u_ft.laz", &["--units", "foot"], 0.3048, "geotiff-key"),
        ("u_ftw.las", &["--units", "foot", "--wkt"], 0.3048, "wkt"),
        ("u_usft.laz", &["--units", "us-foot"], 1200.0 / 3937.0, "geotiff-key"),
    ];
    let mut reference: Option<(Vec<f64>, u64)> = None;
    for (name, extra, metres, source) in variants {
        let mut args = vec!["--spacing", "1.0", "--facades"];
        args.extend_from_slice(extra);
        let (path, layout) = city(name, &args);
        let t = &layout["layout"]["tower"];
        let f = |a: &str, k: usize| t[a][k].as_f64().unwrap();
        let ym = (f("min", 1) + f("max", 1)) / 2.0;
        let start = to_file(&layout, [f("min", 0) - 6.0, ym, 15.0]);
        let goal = to_file(&layout, [f("max", 0) + 6.0, ym, 15.0]);
        let j = tmp(&format!("{name}.plan.json"));
        let traj = tmp(&format!("{name}.traj.csv"));
        let p = path.to_str().unwrap();
        let (s, g) = (csv_point(start), csv_point(goal));
        let out = run(&[
            "plan",
            "--map",
            p,
            "--start",
            &s,
            "--goal",
            &g,
            "--quiet",
            "--vehicle",
            "quadrotor",
            "--json",
            j.to_str().unwrap(),
            "--trajectory-csv",
            traj.to_str().unwrap(),
        ]);
        ok(&out);
        let v = json(&j);
        assert_eq!(v["success"], true, "{name}");
        assert_eq!(v["units"]["lengths"], "metre", "{name}");
        assert_eq!(v["units"]["positions"]["source"], source, "{name}");
        // Positions in the file's units: the first raw point is the start.
        let first = v["stages"][0]["points"][0].as_array().unwrap();
        assert!((first[0].as_f64().unwrap() - start[0]).abs() < 1e-6, "{name}: positions in file units");
        // The trajectory's positions too, and its speeds in m/s.
        let text = std::fs::read_to_string(&traj).unwrap();
        let row: Vec<f64> = text.lines().nth(1).unwrap().split(',').map(|x| x.parse().unwrap()).collect();
        assert!((row[2] - start[0]).abs() < 1e-3 && (row[4] - start[2]).abs() < 1e-3, "{name}: {row:?}");
        let max_v =
            text.lines().skip(1).map(|l| l.split(',').nth(5).unwrap().parse::<f64>().unwrap()).fold(0.0, f64::max);
        assert!(max_v > 1.0 && max_v < 10.0, "{name}: speeds in m/s, max {max_v}");
        // Lengths, safe distance and step are metres: the same plan.
        let lengths = stage_lengths(&v);
        let iters = v["iterations"].as_u64().unwrap();
        match &reference {
            None => reference = Some((lengths, iters)),
            Some((l, i)) => {
                assert_eq!(iters, *i, "{name}: iterations");
                for (a, b) in lengths.iter().zip(l) {
                    assert!(((a - b) / b).abs() < 1e-6, "{name}: {lengths:?} vs {l:?}");
                }
            }
        }
        // analyze names the unit and its source, extent and density in metres.
        let aj = tmp(&format!("{name}.analyze.json"));
        let out = run(&["analyze", p, "--quiet", "--json", aj.to_str().unwrap()]);
        ok(&out);
        let text = String::from_utf8_lossy(&out.stdout).to_string();
        let a = json(&aj);
        let want = if metres == 1.0 {
            "none, taken as metres".to_string()
        } else {
            source.replace("geotiff-key", "GeoTIFF key").replace("wkt", "WKT")
        };
        assert!(text.contains("units ") && text.contains(&want), "{name}: {text}");
        let extent = a["extent_m"][0].as_f64().unwrap();
        let file_extent = a["bounds"]["max"][0].as_f64().unwrap() - a["bounds"]["min"][0].as_f64().unwrap();
        assert!((file_extent * metres - extent).abs() < 1e-3, "{name}: {file_extent} {extent}");
        assert!(extent > 160.0 && extent < 175.0, "{name}: extent in metres {extent}");
    }
}

/// A feet file whose coordinate system is lost reads as metres (and says
/// so); `--units foot` makes it the keyed file again; bad units exit 2.
#[test]
fn units_option_supplies_what_the_file_lacks() {
    let (keyed, layout) = city("lack_ft.las", &["--spacing", "1.0", "--units", "foot"]);
    let mut bytes = std::fs::read(&keyed).unwrap();
    let tag = b"LASF_Projection";
    let at = (0..bytes.len() - tag.len()).find(|&i| &bytes[i..i + tag.len()] == tag).expect("a projection VLR");
    bytes[at + 5] = b'X';
    let bare = tmp("lack_bare.las");
    std::fs::write(&bare, bytes).unwrap();
    let t = &layout["layout"]["tower"];
    let f = |a: &str, k: usize| t[a][k].as_f64().unwrap();
    let ym = (f("min", 1) + f("max", 1)) / 2.0;
    let (s, g) = (
        csv_point(to_file(&layout, [f("min", 0) - 6.0, ym, 15.0])),
        csv_point(to_file(&layout, [f("max", 0) + 6.0, ym, 15.0])),
    );
    let out = run(&["analyze", bare.to_str().unwrap(), "--quiet"]);
    ok(&out);
    let text = String::from_utf8_lossy(&out.stdout).to_string();
    assert!(text.contains("none, taken as metres"), "{text}");
    let plan_json = |file: &PathBuf, extra: &[&str], name: &str| {
        let j = tmp(name);
        let mut args = vec!["plan", "--map", file.to_str().unwrap(), "--start", &s, "--goal", &g, "--quiet"];
        args.extend_from_slice(&["--json", j.to_str().unwrap()]);
        args.extend_from_slice(extra);
        ok(&run(&args));
        json(&j)
    };
    let a = plan_json(&keyed, &[], "lack_a.json");
    let b = plan_json(&bare, &["--units", "foot"], "lack_b.json");
    assert_eq!(b["units"]["positions"]["source"], "option");
    assert_eq!(stage_lengths(&a), stage_lengths(&b), "the same plan, exactly");
    let out = run(&["analyze", bare.to_str().unwrap(), "--quiet", "--units", "furlong"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("us-foot"));
}

#[test]
fn the_rovers_ground_from_the_command_line_analyze_plot_snap_and_unreachable() {
    // A generated city with kerbs, noise and a closed courtyard.
    let (laz, layout) = city("kerbs.laz", &["--kerb", "0.12", "--ground-noise", "0.02", "--courtyard"]);
    let origin = layout["origin"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect::<Vec<_>>();
    let court = &layout["layout"]["courtyard"];
    let cx = (court[0][0].as_f64().unwrap() + court[0][1].as_f64().unwrap()) / 2.0 + origin[0];
    let cy = (court[1][0].as_f64().unwrap() + court[1][1].as_f64().unwrap()) / 2.0 + origin[1];
    let (j, png) = (tmp("ground.json"), tmp("ground.png"));
    let out = run(&[
        "analyze",
        laz.to_str().unwrap(),
        "--vehicle",
        "rover",
        "--quiet",
        "--json",
        j.to_str().unwrap(),
        "--plot",
        png.to_str().unwrap(),
    ]);
    ok(&out);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("steps (kerbs)") && text.contains("drivable"), "{text}");
    let g = &json(&j)["ground"];
    assert!(g["blocked"]["step"].as_u64().unwrap() > 1000, "{g}");
    assert!(g["blocked"]["building"].as_u64().unwrap() > 0);
    assert!(g["components"].as_u64().unwrap() > 1, "the kerbs split road from pavements");
    let f = g["street_drivable_fraction"].as_f64().unwrap();
    assert!(f > 0.5 && f < 1.0, "{f}");
    let bytes = std::fs::read(&png).unwrap();
    assert_eq!(&bytes[1..4], b"PNG");
    let width = u32::from_be_bytes(bytes[16..20].try_into().unwrap());
    assert!(width > 500, "{width}");
    // Road (x 58, a street's middle) to the courtyard: unreachable, exit 1.
    let start = format!("{},{},0", origin[0] + 58.0, origin[1] + 20.0);
    let goal = format!("{cx},{cy},0.12");
    let out = run(&[
        "plan",
        "--map",
        laz.to_str().unwrap(),
        "--start",
        &start,
        "--goal",
        &goal,
        "--vehicle",
        "rover",
        "--quiet",
    ]);
    assert_eq!(out.status.code(), Some(1), "{}", String::from_utf8_lossy(&out.stderr));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("cannot be reached") && err.contains("building"), "{err}");
    // A goal on the kerb's edge of the road (within the rover's length of
    // the drivable road) moves onto it, and the report says so.
    let j = tmp("snap.json");
    let edge = format!("{},{},0", origin[0] + 55.0, origin[1] + 30.0);
    let out = run(&[
        "plan",
        "--map",
        laz.to_str().unwrap(),
        "--start",
        &start,
        "--goal",
        &edge,
        "--vehicle",
        "rover",
        "--quiet",
        "--json",
        j.to_str().unwrap(),
    ]);
    ok(&out);
    let v = json(&j);
    let notes: Vec<&str> = v["notes"].as_array().unwrap().iter().filter_map(|n| n.as_str()).collect();
    assert!(notes.iter().any(|n| n.starts_with("the rover's goal") && n.contains("moved")), "{notes:?}");
    let gx = v["goal"][0].as_f64().unwrap();
    assert!(gx > origin[0] + 55.0, "moved into the road: {gx}");
}

/// A scenario on a COPC city in the headless runner reads the corridor
/// as `plan` does (its report has the same `copc_read`), flies inside it,
/// and a corridor that holds no path is widened and planned again.
#[test]
fn a_headless_scenario_on_copc_reads_the_corridor_and_widens_it() {
    let (path, layout) = city("headless.copc.laz", &["--size", "800,800", "--spacing", "1.2"]);
    let t = tower(&layout);
    let ym = (t.y[0] + t.y[1]) / 2.0 + t.origin[1];
    let (x0, x1) = (t.origin[0] + t.x[0] - 6.0, t.origin[0] + t.x[1] + 6.0);
    let dir = common::tmp_dir("headless_copc");
    let scenario = |name: &str, extra: &str| {
        let text = format!(
            "cloud = '{}'\nstart = [{x0}, {ym}, 15]\ngoal = [{x1}, {ym}, 15]\n{extra}[params]\nmax_altitude = 40\nmax_iters = 20000\n[vehicle]\nkind = 'quadrotor'\n",
            path.display()
        );
        let p = dir.join(format!("{name}.toml"));
        std::fs::write(&p, text).unwrap();
        let rep = p.with_extension("json");
        let csv = dir.join(format!("csv_{name}"));
        let out = bin().arg("headless").arg(&p).arg("--report").arg(&rep).arg("--csv").arg(&csv).output().unwrap();
        assert_eq!(out.status.code(), Some(0), "{name}: {}", String::from_utf8_lossy(&out.stderr));
        json(&rep)["scenarios"][0].clone()
    };
    // Default corridor: the floor radius around a short mission.
    let s = scenario("default", "");
    let r = &s["copc_read"];
    let (total, decoded) = (r["points_total"].as_u64().unwrap(), r["points_decoded"].as_u64().unwrap());
    assert!((decoded as f64) < 0.3 * total as f64, "decoded {decoded} of {total}");
    assert_eq!(r["corridor"]["radius"].as_f64().unwrap(), 80.0);
    assert!(r["points_in_region"].as_u64().unwrap() <= decoded && r["nodes_read"].as_u64() < r["nodes_total"].as_u64());
    let corridor = |r: &serde_json::Value| {
        let c = &r["corridor"];
        let p = |k: &str| [c[k][0].as_f64().unwrap(), c[k][1].as_f64().unwrap()];
        bto_core::cloud::copc::Corridor { a: p("from"), b: p("to"), radius: c["radius"].as_f64().unwrap() }
    };
    assert_eq!(corridor(r).a, [x0, ym]);
    // Too narrow to pass the tower under the 40 m ceiling: widened once
    // (three times as wide), and the flight stays inside the wider one.
    let s = scenario("narrow", "corridor_width = 30\n");
    let r = &s["copc_read"];
    let wide = corridor(r);
    assert_eq!(wide.radius, 45.0, "{r}");
    let notes = s["planning"]["notes"].as_array().unwrap();
    assert!(notes.iter().any(|n| n.as_str().unwrap().contains("widened")), "{notes:?}");
    assert_eq!(s["reached_goal"], true);
    let telemetry = std::fs::read_to_string(s["telemetry_csv"].as_str().unwrap()).unwrap();
    let mut off_line: f64 = 0.0;
    for row in telemetry.lines().skip(1) {
        let v: Vec<f64> = row.split(',').take(3).map(|x| x.parse().unwrap()).collect();
        assert!(wide.contains([v[1], v[2]]), "the flight leaves the corridor at {v:?}");
        off_line = off_line.max(wide.distance([v[1], v[2]]));
    }
    assert!(off_line > 15.0, "it went around the tower, beyond the first corridor: {off_line:.1} m");
    // A region and a corridor width together are refused.
    let p = dir.join("both.toml");
    std::fs::write(
        &p,
        format!("cloud = '{}'\nstart = [{x0}, {ym}, 15]\ngoal = [{x1}, {ym}, 15]\nregion = [0, 0, 1, 1]\ncorridor_width = 40\n", path.display()),
    )
    .unwrap();
    let out = bin().arg("headless").arg(&p).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("corridor_width"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}
