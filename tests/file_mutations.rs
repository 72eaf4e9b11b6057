//! A seeded mutation fuzzer over the readers of our own files, run as a
//! normal test, as `crates/bto-core/tests/reader_mutations.rs` is for the
//! clouds: reports (what `report merge` and `gui --replay` do with them),
//! mission files (`.plan`, `.waypoints`: read, written back, turned into a
//! route) and scenarios (read, validated, translated for the core), each
//! mutated thousands of times, must give an error or a value — never a
//! panic.

mod common;

use std::path::Path;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use bto_core::cloud::PointCloud;
use bto_core::geo::{GeoCrs, Georef};
use bto_core::scene::{SceneOptions, build_scene};
use bto_sim::commands::gui::replay_choice;
use bto_sim::commands::headless::{Report, join_campaigns};
use bto_sim::mission::export::{self, Format};
use bto_sim::mission::scenario::Scenario;
use bto_sim::mission::settings::{self, RunKind};
use bto_sim::mission::verdict::Outcome;
use bto_sim::report::scenario::{ScenarioReport, campaign_entry};
use common::{assets, tmp};

/// Tokens that break or stretch a JSON or TOML text.
const TOKENS: [&str; 22] = [
    "[",
    "]",
    "{",
    "}",
    ",",
    "\"",
    ":",
    "=",
    "-",
    "\n",
    "null",
    "true",
    "0",
    "-1",
    "1e308",
    "-1e308",
    "1e999",
    "NaN",
    "inf",
    "18446744073709551616",
    "\"\"",
    "[]",
];

/// One mutation of `text`, kept valid UTF-8.
fn mutate(text: &str, rng: &mut ChaCha8Rng) -> String {
    let chars: Vec<char> = text.chars().collect();
    let n = chars.len().max(1);
    let at = rng.random_range(0..n);
    let span = rng.random_range(1..(n - at).clamp(2, 40));
    let mut out: Vec<char> = chars.clone();
    match rng.random_range(0..6) {
        0 => {
            out.drain(at..(at + span).min(out.len()));
        }
        1 => {
            let copy: Vec<char> = chars[at..(at + span).min(chars.len())].to_vec();
            let to = rng.random_range(0..out.len().max(1));
            out.splice(to..to, copy);
        }
        2 => {
            let t = TOKENS[rng.random_range(0..TOKENS.len())];
            out.splice(at..at, t.chars());
        }
        3 => {
            // A number replaced with an extreme one.
            if let Some(start) = (at..chars.len()).find(|&i| chars[i].is_ascii_digit()) {
                let end =
                    (start..chars.len()).find(|&i| !chars[i].is_ascii_digit() && chars[i] != '.').unwrap_or(start);
                let t = TOKENS[rng.random_range(12..TOKENS.len())];
                out.splice(start..end, t.chars());
            }
        }
        4 => out.truncate(at),
        _ => {
            // A line dropped or doubled.
            let lines: Vec<&str> = text.lines().collect();
            let k = rng.random_range(0..lines.len().max(1));
            let mut l: Vec<String> = lines.iter().map(|s| s.to_string()).collect();
            if rng.random_bool(0.5) && !l.is_empty() {
                l.remove(k.min(l.len() - 1));
            } else if !l.is_empty() {
                let d = l[k.min(l.len() - 1)].clone();
                l.insert(k.min(l.len()), d);
            }
            return l.join("\n");
        }
    }
    out.into_iter().collect()
}

/// `rounds` mutations of each base, through `read` (which returns whether it
/// gave a value): no panic, and both values and errors come out (the
/// mutations bite, and not everything is refused).
fn survive(what: &str, bases: &[String], rounds: usize, seed: u64, read: impl Fn(&str) -> bool) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (mut ok, mut err) = (0, 0);
    for round in 0..rounds {
        let base = &bases[round % bases.len()];
        let mut text = mutate(base, &mut rng);
        if rng.random_bool(0.3) {
            text = mutate(&text, &mut rng);
        }
        match std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| read(&text))) {
            Ok(true) => ok += 1,
            Ok(false) => err += 1,
            Err(_) => {
                let path = tmp(&format!("crash-{what}-{round}.txt"));
                std::fs::write(&path, &text).unwrap();
                panic!("{what}: a reader panicked on mutation {round} (saved to {})", path.display());
            }
        }
    }
    assert!(ok > 0 && err > 0, "{what}: {ok} read, {err} refused — the test is not biting");
}

/// A report with a plain scenario and a campaign of five runs.
fn sample_report() -> String {
    let mut first = ScenarioReport::new(Path::new("assets/scenarios/map1.toml"));
    first.outcome = Outcome::Pass;
    first.passed = true;
    first.sim_time_s = 41.0;
    let rows = (0..5u64)
        .map(|k| {
            let mut r = first.clone();
            r.passed = k % 2 == 0;
            r.outcome = if r.passed { Outcome::Pass } else { Outcome::Fail };
            r.time_to_goal_s = Some(40.0 + k as f64);
            r.max_tracking_error_m = Some(0.1 * k as f64);
            r.run_row(k, 7)
        })
        .collect();
    let entry = campaign_entry(rows, first.clone(), Some(0.5), None);
    serde_json::to_string_pretty(&Report::new(vec![first, entry])).unwrap()
}

#[test]
fn mutated_reports_are_refused_or_read_never_a_panic() {
    let junit = tmp("mutated-junit.xml");
    survive("report", &[sample_report()], 3000, 11, |text| {
        let Ok(r) = serde_json::from_str::<Report>(text) else { return false };
        // What `gui --replay` checks before it opens a window, and what
        // `report merge` does.
        for run in [None, Some(0), Some(3), Some(u64::MAX)] {
            let _ = replay_choice(&r, run);
        }
        let merged = Report::new(join_campaigns(r.scenarios.clone()));
        let _ = serde_json::to_string(&merged);
        let _ = bto_sim::commands::headless::write_junit(&junit, &merged);
        true
    });
}

#[test]
fn mutated_mission_files_are_refused_or_read_never_a_panic() {
    let plan = std::fs::read_to_string(assets().join("missions/delft_street_level.plan")).unwrap();
    let m = export::parse(&plan, Format::Plan).unwrap();
    let wpl = export::to_wpl(&m);
    // A flat scan around the mission's home, in RD New + NAP.
    let xyz =
        (0..100).flat_map(|i| (0..100).map(move |j| [84_860.0 + 2.0 * i as f64, 447_420.0 + 2.0 * j as f64, 0.0]));
    let cloud = PointCloud::from_file_coords("flat", xyz, 10_000, Default::default()).unwrap();
    let scene = build_scene(&cloud, &SceneOptions::default()).unwrap();
    let geo = Georef::new(GeoCrs::parse("EPSG:7415").unwrap()).unwrap();
    let read = |text: &str, format: Format| {
        let Ok(m) = export::parse(text, format) else { return false };
        let _ = export::to_plan(&m);
        let _ = export::to_wpl(&m);
        let _ = export::to_geojson(&m);
        let _ = export::route(&m, &geo, &cloud, &scene);
        true
    };
    survive("plan", std::slice::from_ref(&plan), 2000, 12, |t| read(t, Format::Plan));
    survive("waypoints", &[wpl], 2000, 13, |t| read(t, Format::Wpl));
}

#[test]
fn mutated_scenarios_are_refused_or_read_never_a_panic() {
    let names =
        ["delft_street_level", "city_rover_campaign", "delft_unknown_wall_sensed", "map3_anytime", "delft_crane"];
    let bases: Vec<String> =
        names.iter().map(|n| std::fs::read_to_string(assets().join(format!("scenarios/{n}.toml"))).unwrap()).collect();
    let xyz = (0..40).flat_map(|i| (0..40).map(move |j| [2.0 * i as f64, 2.0 * j as f64, 0.0]));
    let cloud = PointCloud::from_file_coords("flat", xyz, 1600, Default::default()).unwrap();
    let scene = build_scene(&cloud, &SceneOptions::default()).unwrap();
    survive("scenario", &bases, 3000, 14, |text| {
        let Ok(s) = Scenario::parse(text, "mutated.toml") else { return false };
        // Everything the core is given, as a run would translate it.
        let _ = settings::units(&s);
        let _ = settings::filters(&s).apply(&cloud);
        let _ = settings::scene_key(&s).options(&cloud);
        let _ = settings::sensor(&s);
        let _ = settings::time_budget(&s);
        let _ = settings::varied_vehicle(&s, 1, 2);
        let _ = settings::obstacle_shapes(&s, &cloud);
        let kind = if s.is_map2d() { RunKind::Map2d } else { RunKind::Flyer(&scene) };
        let _ = settings::pipeline_params(&s, kind);
        let _ = toml::to_string(&s);
        true
    });
}
