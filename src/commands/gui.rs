//! `bto-sim gui` (and no subcommand): the desktop app.

use std::process::ExitCode;
use std::time::Duration;

use bevy::prelude::*;
use bevy::window::WindowResolution;

use crate::app::view::screenshot::AutoExit;
use crate::cli::{CliError, GuiArgs};
use crate::commands::assets::asset_root;
use crate::mission::scenario::Scenario;

fn parse_size(s: &str) -> Result<(u32, u32), CliError> {
    let bad = || CliError::bad(format!("--size '{s}': expected WIDTHxHEIGHT, e.g. 1280x720"));
    let (w, h) = s.split_once('x').ok_or_else(bad)?;
    let (w, h): (u32, u32) = (w.trim().parse().map_err(|_| bad())?, h.trim().parse().map_err(|_| bad())?);
    if !(64..=8192).contains(&w) || !(64..=8192).contains(&h) {
        return Err(bad());
    }
    Ok((w, h))
}

/// Which run of a report `--replay` flies: the first failed scenario (or
/// the first), and in a campaign run `run` (or its first failed one, or its
/// first). Checked against the report alone, before any file is opened.
#[derive(Debug, Clone, PartialEq)]
pub struct ReplayChoice {
    /// The scenario's entry in the report.
    pub entry: usize,
    /// The campaign run (0 for a plain scenario).
    pub run: u64,
    /// What the report recorded of it, and whether it passed.
    pub recorded: String,
    pub passed: bool,
    /// A sweep's runs per value.
    pub per_value: u64,
}

pub fn replay_choice(r: &crate::commands::headless::Report, run: Option<u64>) -> Result<ReplayChoice, CliError> {
    let i = r
        .scenarios
        .iter()
        .position(|e| !e.passed && e.outcome != crate::app::headless::Outcome::Error)
        .or((!r.scenarios.is_empty()).then_some(0))
        .ok_or_else(|| CliError::bad("--replay: the report holds no scenario"))?;
    let entry = &r.scenarios[i];
    let (k, recorded, passed) = match (&entry.campaign, run) {
        (Some(_), Some(k)) => {
            let row = entry.runs.iter().find(|r| r.run == k).ok_or_else(|| {
                CliError::bad(format!("--run {k}: the report's campaign has runs 0..{}", entry.runs.len()))
            })?;
            (k, row.reason.clone(), row.passed)
        }
        (Some(_), None) => {
            let row = entry
                .runs
                .iter()
                .find(|r| !r.passed)
                .or(entry.runs.first())
                .ok_or_else(|| CliError::bad("--replay: the report's campaign has no runs to replay"))?;
            (row.run, row.reason.clone(), row.passed)
        }
        (None, Some(_)) => return Err(CliError::bad("--run: the replayed scenario is not a campaign")),
        (None, None) => (0, entry.reason.clone(), entry.passed),
    };
    let per_value = entry.campaign.as_ref().map_or(1, |c| (c.runs / c.sweep.len().max(1)).max(1)) as u64;
    Ok(ReplayChoice { entry: i, run: k, recorded, passed, per_value })
}

/// What `--replay` flies: the scenario, the campaign run and the label.
fn replay_setup(
    report: &std::path::Path,
    run: Option<u64>,
) -> Result<(Scenario, crate::app::sim::vehicle::CampaignRun, crate::app::view::replay::Replay), CliError> {
    let text =
        std::fs::read_to_string(report).map_err(|e| CliError::bad(format!("--replay {}: {e}", report.display())))?;
    let r: crate::commands::headless::Report = serde_json::from_str(&text)
        .map_err(|e| CliError::bad(format!("--replay {}: not a bto-sim report: {e}", report.display())))?;
    let c = replay_choice(&r, run).map_err(|e| CliError::bad(format!("{} ({})", e, report.display())))?;
    let entry = &r.scenarios[c.entry];
    // The scenario as the report names it, or beside the report.
    let named = std::path::PathBuf::from(&entry.scenario);
    let path = if named.is_file() { named } else { report.parent().unwrap_or(std::path::Path::new(".")).join(&named) };
    let scenario = Scenario::load(&path).map_err(|e| CliError::bad(format!("--replay: {e}")))?;
    let (s, campaign, _) =
        crate::app::headless::campaign_setup(&scenario, c.run, c.per_value).map_err(CliError::bad)?;
    let k = c.run;
    let label = if entry.campaign.is_some() { format!("{}, run {k}", entry.scenario) } else { entry.scenario.clone() };
    let replay =
        crate::app::view::replay::Replay { label, recorded: c.recorded, recorded_passed: c.passed, cursor: None };
    Ok((s, campaign, replay))
}

pub fn run(args: &GuiArgs) -> Result<ExitCode, CliError> {
    let replay = args.replay.as_deref().map(|r| replay_setup(r, args.run)).transpose()?;
    let mut scenario = match (&args.scenario, &replay) {
        (_, Some((s, _, _))) => s.clone(),
        (Some(p), None) => Scenario::load(p).map_err(CliError::bad)?,
        (None, None) => Scenario::default_delft(),
    };
    // Another cloud: its own mission (start and goal from its extent, no
    // ceiling, step and safe distance from its density), as the panel's Open.
    let mut auto = crate::app::sim::cloud::AutoMission::default();
    if let Some(c) = &args.cloud {
        crate::app::sim::editor::open_cloud(&mut scenario, &mut auto, c)
            .map_err(|e| CliError::bad(format!("--cloud: {e}")))?;
    }
    if let Some(u) = &args.units {
        crate::cli::parse_units(Some(u))?;
        scenario.units = Some(u.clone());
        scenario.validate().map_err(CliError::bad)?;
    }
    if let Some(p) = &args.record {
        crate::commands::plan::check_recording(p, args.mcap_profile.into())?;
    }
    let (w, h) = parse_size(&args.size)?;
    if !(args.timeout.is_finite() && args.timeout > 0.0) {
        return Err(CliError::bad("--timeout must be a positive number of seconds"));
    }
    let root = asset_root();
    let window = Window {
        title: "bto-sim: BTO-RRT on point clouds".into(),
        resolution: WindowResolution::new(w, h),
        ..default()
    };
    let auto_exit = (args.screenshot.is_some() || args.fps_frames.is_some()).then(|| AutoExit {
        screenshot: args.screenshot.clone(),
        after_frames: args.after_frames,
        fps_frames: args.fps_frames,
        timeout: Some(Duration::try_from_secs_f64(args.timeout).unwrap_or(Duration::MAX)),
        after_sim_seconds: args.after_sim_seconds,
    });
    let camera = match &args.view {
        None => None,
        Some(v) => {
            let parts: Vec<f32> =
                v.split(',').map(|x| x.trim().parse::<f32>()).collect::<Result<_, _>>().map_err(|_| {
                    CliError::bad(format!("--view: expected YAW,PITCH,DISTANCE (three numbers), got {v:?}"))
                })?;
            match parts[..] {
                [yaw, pitch, distance] if parts.iter().all(|x| x.is_finite()) && distance > 0.0 => {
                    Some([yaw, pitch, distance])
                }
                _ => {
                    return Err(CliError::bad(format!(
                        "--view: expected YAW,PITCH,DISTANCE with a positive distance, got {v:?}"
                    )));
                }
            }
        }
    };
    let view = crate::app::ViewSettings { follow: args.follow, show_solid: args.show_solid, auto_exit, camera };
    let mode = crate::app::AppMode::Window(Box::new(window), view);
    // winit panics without a display: say so instead.
    let no_display = |v: &str| std::env::var_os(v).is_none_or(|x| x.is_empty());
    if cfg!(target_os = "linux") && ["DISPLAY", "WAYLAND_DISPLAY", "WAYLAND_SOCKET"].iter().all(|v| no_display(v)) {
        return Err(CliError::bad(
            "no display: set DISPLAY or WAYLAND_DISPLAY, or run under xvfb-run (bto-sim headless needs none)",
        ));
    }
    let live = args.foxglove.as_deref().map(crate::commands::headless::start_live).transpose()?;
    let mut app = crate::app::build_app_with(scenario, auto, &root, mode);
    if let Some(server) = live {
        app.add_plugins(crate::app::live::LivePlugin { server });
    }
    if let Some(path) = &args.record {
        app.add_plugins(crate::app::record::RecordPlugin { path: path.clone(), profile: args.mcap_profile.into() });
    }
    if let Some((_, campaign, r)) = replay {
        // A replay flies the record again: replans wait for their planner,
        // as they did headless.
        app.insert_resource(campaign)
            .insert_resource(r)
            .insert_resource(crate::app::sim::vehicle::replanning::ReplanWait(true));
    }
    Ok(match app.run() {
        AppExit::Success => ExitCode::SUCCESS,
        AppExit::Error(code) => ExitCode::from(code.get()),
    })
}
