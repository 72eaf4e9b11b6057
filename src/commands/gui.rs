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

pub fn run(args: &GuiArgs) -> Result<ExitCode, CliError> {
    let mut scenario = match &args.scenario {
        Some(p) => Scenario::load(p).map_err(CliError::bad)?,
        None => Scenario::default_delft(),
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
        timeout: Some(Duration::from_secs_f64(args.timeout)),
        after_sim_seconds: args.after_sim_seconds,
    });
    let view = crate::app::ViewSettings { follow: args.follow, show_solid: args.show_solid, auto_exit };
    let mode = crate::app::AppMode::Window(Box::new(window), view);
    let mut app = crate::app::build_app_with(scenario, auto, &root, mode);
    Ok(match app.run() {
        AppExit::Success => ExitCode::SUCCESS,
        AppExit::Error(code) => ExitCode::from(code.get()),
    })
}
