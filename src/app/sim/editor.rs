//! The scenario editor's state and the plain functions behind the panel:
//! what a change invalidates, opening clouds and scenarios, saving,
//! recent files, placing start and goal from a click, the headless check,
//! and the profiles the panel plots. The panel only calls these and sends
//! [`EditorRequest`]s; file I/O runs in [`handle_requests`], not in the UI
//! system.

use std::path::{Path, PathBuf};

use bevy::prelude::*;

use bto_core::Point;
use bto_core::vehicle::VehicleKind;

use crate::app::sets::SimSystems;
use crate::app::sim::cloud::{AssetRoot, AutoMission, LoadedCloud, PlanningScene};
use crate::app::sim::planning::PlanState;
use crate::app::sim::scenario::ActiveScenario;
use crate::mission::scenario::Scenario;
use crate::report::scenario::ScenarioReport;

/// What a settings change makes out of date.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Invalidation {
    /// Another cloud (or set of tiles): everything, in another frame.
    pub cloud: bool,
    /// The collision scene (safe distance, step, obstacles, ceiling, filters…).
    pub scene: bool,
    /// The plan (start, goal, planner and its parameters, vehicle kind…).
    pub plan: bool,
}

/// What changing `old` into `new` invalidates: the scene, then the plan
/// (a plan depends on its scene). Trajectory limits, controller gains and
/// the pass criteria only affect the simulation.
pub fn invalidation(old: &Scenario, new: &Scenario) -> Invalidation {
    let cloud = old.cloud_files() != new.cloud_files();
    let scene = cloud || crate::mission::settings::scene_settings_differ(old, new);
    let planning_part = |s: &Scenario| {
        let mut s = s.clone();
        s.expect = Default::default();
        s.trajectory = Default::default();
        s.plan_on_load = true;
        s.simulate_on_plan = true;
        // The quadrotor's body only enters through the planning radius
        // (part of the scene); gains and pursuit only steer the vehicle.
        s.vehicle.quadrotor = Default::default();
        s.vehicle.gains = Default::default();
        s.vehicle.pursuit = Default::default();
        // The planner sees known obstacles only; the sensor and replanning
        // act during the simulation.
        s.obstacles.retain(|o| o.known);
        s.sensor = None;
        s.replan = Default::default();
        // Wind, estimation noise, vehicle variation and the campaign act
        // during the simulation only (the nominal vehicle plans).
        s.wind = None;
        s.estimation = None;
        s.vary.clear();
        s.campaign = None;
        s
    };
    Invalidation { cloud, scene, plan: scene || planning_part(old) != planning_part(new) }
}

/// Clicks place the start, the goal or an obstacle (or nothing: the
/// camera orbits).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PlaceMode {
    #[default]
    Off,
    Start,
    Goal,
    /// `[[obstacles]]` entry `i` (from 0): its base on the clicked surface.
    Obstacle(usize),
}

/// A message line: information or an error.
#[derive(Debug, Clone, PartialEq)]
pub struct Note {
    pub error: bool,
    pub text: String,
}

/// The headless check of the edited scenario.
#[derive(Default)]
pub enum CheckState {
    #[default]
    Idle,
    Running(std::thread::JoinHandle<Result<ScenarioReport, EditorError>>),
    Done(Box<ScenarioReport>),
}

#[derive(Resource)]
pub struct EditorState {
    /// The scenario file field.
    pub scenario_path: String,
    /// The cloud / map file field.
    pub cloud_path: String,
    /// The scenario as last opened or saved: anything else is unsaved.
    pub saved: Option<Scenario>,
    /// Recently opened clouds and scenarios, newest first.
    pub recent: Vec<PathBuf>,
    /// Where `recent` is kept between sessions (none in tests).
    pub recent_store: Option<PathBuf>,
    pub note: Option<Note>,
    pub place: PlaceMode,
    /// Height above the picked surface for flying vehicles, m.
    pub place_height: f64,
    /// The marker being dragged.
    pub dragging: Option<PlaceMode>,
    pub check: CheckState,
    /// The program the check runs as `<program> headless`: this executable
    /// (`bto-sim`) unless set otherwise.
    pub check_program: Option<PathBuf>,
    /// The mission export field.
    pub mission_path: String,
    /// A cloud was opened and its own start and goal are still to come:
    /// once they are placed, that scenario counts as the saved one.
    pub rebase_after_auto: bool,
}

impl Default for EditorState {
    fn default() -> Self {
        Self {
            scenario_path: "scenario.toml".into(),
            cloud_path: String::new(),
            saved: None,
            recent: Vec::new(),
            recent_store: None,
            note: None,
            place: PlaceMode::Off,
            place_height: 5.0,
            dragging: None,
            check: CheckState::Idle,
            check_program: None,
            mission_path: "mission.plan".into(),
            rebase_after_auto: false,
        }
    }
}

impl EditorState {
    /// With the recent-files list of this user (`~/.config/bto-sim/recent.txt`).
    pub fn for_user() -> Self {
        let store = recent_store_path();
        let recent = store.as_deref().map(load_recent).unwrap_or_default();
        Self { recent, recent_store: store, ..Self::default() }
    }

    /// Does the edited scenario differ from the one last opened or saved?
    pub fn is_dirty(&self, scenario: &Scenario) -> bool {
        self.saved.as_ref() != Some(scenario)
    }

    fn remember(&mut self, path: &Path) {
        push_recent(&mut self.recent, path);
        if let Some(store) = &self.recent_store
            && let Err(e) = save_recent(store, &self.recent)
        {
            warn!("cannot save the recent files to {}: {e}", store.display());
        }
    }

    fn ok(&mut self, text: String) {
        info!("{text}");
        self.note = Some(Note { error: false, text });
    }

    fn err(&mut self, text: String) {
        warn!("{text}");
        self.note = Some(Note { error: true, text });
    }
}

/// Requests from the panel, the keyboard or a dropped file.
#[derive(Message, Debug, Clone, PartialEq)]
pub enum EditorRequest {
    OpenCloud(PathBuf),
    OpenScenario(PathBuf),
    SaveScenario(PathBuf),
    /// Run the edited scenario headless, as `bto-sim headless` would.
    RunCheck,
    /// Export the last plan's mission (.plan, .waypoints, .geojson).
    ExportMission(PathBuf),
}

pub struct EditorPlugin;

impl Plugin for EditorPlugin {
    fn build(&self, app: &mut App) {
        app.add_message::<EditorRequest>()
            .init_resource::<EditorState>()
            .add_systems(Startup, remember_initial_scenario)
            .add_systems(Update, (handle_requests, poll_check).chain().in_set(SimSystems::Input))
            .init_resource::<StalePlan>()
            .add_systems(Update, rebase_after_auto_mission.in_set(SimSystems::Plan))
            .add_systems(Update, judge_staleness.in_set(SimSystems::Verdict));
    }
}

/// The plan on screen was made from other settings than the scenario's
/// now (drawn grey, flagged in the panel). Written only when it changes.
#[derive(Resource, Default, Debug, Clone, Copy, PartialEq, Eq)]
pub struct StalePlan(pub bool);

fn judge_staleness(plan: Res<PlanState>, scenario: Res<ActiveScenario>, mut stale: ResMut<StalePlan>) {
    if !(plan.is_changed() || scenario.is_changed()) {
        return;
    }
    let now = plan.outcome.as_ref().is_some_and(|o| invalidation(&o.scenario, &scenario).plan);
    stale.set_if_neq(StalePlan(now));
}

/// The scenario the app started with counts as saved (with the start and
/// goal a cloud opened on the command line gets); the cloud field shows
/// its cloud.
fn remember_initial_scenario(
    mut state: ResMut<EditorState>,
    scenario: Res<ActiveScenario>,
    auto: Option<Res<AutoMission>>,
) {
    if state.saved.is_none() {
        state.saved = Some(scenario.0.clone());
        state.rebase_after_auto = auto.is_some_and(|a| a.pending);
    }
    if state.cloud_path.is_empty() {
        state.cloud_path = scenario.cloud.display().to_string();
    }
}

/// An opened cloud's own start and goal are part of opening it, not an
/// edit: once placed, that scenario is the saved one.
fn rebase_after_auto_mission(mut state: ResMut<EditorState>, scenario: Res<ActiveScenario>, auto: Res<AutoMission>) {
    if state.rebase_after_auto && !auto.pending {
        state.rebase_after_auto = false;
        state.saved = Some(scenario.0.clone());
    }
}

/// Put `path` first in `recent` (once), keeping at most ten.
pub fn push_recent(recent: &mut Vec<PathBuf>, path: &Path) {
    let p = std::path::absolute(path).unwrap_or_else(|_| path.to_path_buf());
    recent.retain(|q| *q != p);
    recent.insert(0, p);
    recent.truncate(10);
}

pub fn recent_store_path() -> Option<PathBuf> {
    let base = std::env::var_os("XDG_CONFIG_HOME")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".config")))?;
    Some(base.join("bto-sim").join("recent.txt"))
}

/// One path per line; a missing or unreadable file is an empty list.
pub fn load_recent(path: &Path) -> Vec<PathBuf> {
    std::fs::read_to_string(path)
        .map(|t| t.lines().filter(|l| !l.trim().is_empty()).map(PathBuf::from).take(10).collect())
        .unwrap_or_default()
}

pub fn save_recent(path: &Path, recent: &[PathBuf]) -> std::io::Result<()> {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir)?;
    }
    let text: String = recent.iter().map(|p| format!("{}\n", p.display())).collect();
    std::fs::write(path, text)
}

fn is_cloud_or_map(path: &Path) -> bool {
    let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
    ["las", "laz", "ply", "bmp", "png"].contains(&ext.as_str())
}

/// Point the scenario at another cloud (or 2D map). A cloud gets its own
/// mission once its scene is ready (start and goal at the ends of its
/// diagonal, no ceiling, the density analysis' step and safe distance).
pub fn open_cloud(scenario: &mut Scenario, auto: &mut AutoMission, path: &Path) -> Result<String, EditorError> {
    if path.is_dir() {
        return Err(EditorError::Folder(path.display().to_string()));
    }
    if !is_cloud_or_map(path) {
        return Err(EditorError::NotACloud(path.display().to_string()));
    }
    if !path.is_file() {
        return Err(EditorError::Missing(path.display().to_string()));
    }
    scenario.cloud = std::path::absolute(path).unwrap_or_else(|_| path.to_path_buf());
    scenario.tiles.clear();
    // Another file states its own units and coordinate system.
    scenario.units = None;
    scenario.crs = None;
    let p = &mut scenario.params;
    p.max_altitude = None;
    p.step = None;
    p.safe_distance = None;
    p.threshold = None;
    p.crop = None;
    if scenario.is_map2d() {
        // Maps are planned, not flown; start and goal are the user's to place.
        scenario.vehicle.kind = VehicleKind::None;
        scenario.start[2] = 0.0;
        scenario.goal[2] = 0.0;
        return Ok(format!("opened the map {}: place start and goal (pixels, y = row from the top)", path.display()));
    }
    auto.pending = true;
    auto.note = None;
    Ok(format!("opened {}: start and goal follow once its scene is ready", path.display()))
}

/// Where a click on the surface puts a start or goal (file coordinates):
/// `height` above the picked point for flying vehicles, on the terrain for
/// the rover, the pixel itself on a 2D map. `None` before a scene is ready.
pub fn placement_from_hit(
    loaded: &LoadedCloud,
    planning: &PlanningScene,
    hit: &Point,
    kind: VehicleKind,
    height: f64,
) -> Option<[f64; 3]> {
    if loaded.grid.is_some() {
        return Some([hit.x, hit.y, 0.0]);
    }
    let (scene, cloud) = (planning.scene.as_ref()?, planning.cloud.as_ref()?);
    let local = if kind == VehicleKind::Rover {
        Point::new(hit.x, hit.y, scene.surface.ground_at(hit.x, hit.y))
    } else {
        Point::new(hit.x, hit.y, hit.z + height)
    };
    Some(cloud.to_file(&local).into())
}

/// Export the last finished plan's mission with the scenario's `crs` and
/// `[export]` settings as they are now.
fn export_mission(planned: &PlanState, scenario: &Scenario, path: &Path) -> Result<String, EditorError> {
    let o = planned.outcome.as_ref().filter(|o| o.result.success()).ok_or(EditorError::NothingToExport)?;
    if scenario.is_map2d() {
        return Err(EditorError::MapExport);
    }
    let mut sc = o.scenario.clone();
    sc.crs = scenario.crs.clone();
    sc.export = scenario.export;
    let s = crate::mission::plan::export_plan(&sc, &o.scene, &o.cloud, &o.result, o.ground.as_deref(), path)?;
    Ok(format!(
        "exported {} waypoints ({} smoothed points, {:.0} m) to {}",
        s.waypoints,
        s.smoothed_points,
        s.length_m,
        path.display()
    ))
}

/// Start the headless check of `scenario`: the scenario is written to a
/// temporary file and run by `<program> headless` in its own process (a
/// thread waits for it), so the verdict is the CLI's, and a check that
/// fails badly cannot take the app down.
pub fn start_check(
    scenario: &Scenario,
    asset_root: &Path,
    program: Option<&Path>,
) -> Result<std::thread::JoinHandle<Result<ScenarioReport, EditorError>>, EditorError> {
    let io = |e: std::io::Error| EditorError::CheckIo(e.to_string());
    static CHECKS: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let k = CHECKS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let dir = std::env::temp_dir().join(format!("bto-sim-check-{}-{k}", std::process::id()));
    std::fs::create_dir_all(&dir).map_err(io)?;
    let (path, report) = (dir.join("edited-scenario.toml"), dir.join("check-report.json"));
    scenario.save(&path, asset_root)?;
    let program = match program {
        Some(p) => p.to_path_buf(),
        None => std::env::current_exe().map_err(io)?,
    };
    let root = asset_root.to_path_buf();
    std::thread::Builder::new()
        .name("headless-check".into())
        .spawn(move || {
            let _ = std::fs::remove_file(&report);
            let out = std::process::Command::new(&program)
                .arg("headless")
                .arg(&path)
                .arg("--report")
                .arg(&report)
                .env("BTO_SIM_ASSETS", &root)
                .output()
                .map_err(|e| EditorError::CheckIo(format!("{}: {e}", program.display())))?;
            read_check_report(&report, &String::from_utf8_lossy(&out.stderr))
        })
        .map_err(io)
}

/// The one scenario of a check's report; without a report, the last line
/// the runner printed.
fn read_check_report(path: &Path, stderr: &str) -> Result<ScenarioReport, EditorError> {
    #[derive(serde::Deserialize)]
    struct Report {
        scenarios: Vec<ScenarioReport>,
    }
    let last = || stderr.lines().rev().find(|l| !l.trim().is_empty()).unwrap_or("no output").to_string();
    let text = std::fs::read_to_string(path).map_err(|_| EditorError::CheckIo(last()))?;
    let report: Report = serde_json::from_str(&text).map_err(|e| EditorError::CheckIo(e.to_string()))?;
    report.scenarios.into_iter().next().ok_or_else(|| EditorError::CheckIo(last()))
}

/// What the editor could not do.
#[derive(Debug, thiserror::Error)]
pub enum EditorError {
    #[error("{0}: is a folder; open a .las, .laz, .ply cloud or a .bmp, .png map in it")]
    Folder(String),
    #[error("{0}: expected a .las, .laz, .ply cloud or a .bmp, .png map")]
    NotACloud(String),
    #[error("{0}: no such file")]
    Missing(String),
    #[error("cannot run the check: {0}")]
    CheckIo(String),
    #[error(transparent)]
    Scenario(#[from] crate::mission::scenario::ScenarioError),
    #[error("no finished plan to export: plan first")]
    NothingToExport,
    #[error("2D maps have no geographic coordinates to export")]
    MapExport,
    #[error(transparent)]
    Export(#[from] crate::mission::export::ExportError),
}

/// One line for a check's verdict.
pub fn verdict_line(r: &ScenarioReport) -> String {
    let word = if r.passed { "PASS" } else { "FAIL" };
    format!("{word} ({}, expected {}): {}", r.outcome.as_str(), r.expected, r.reason)
}

#[allow(clippy::too_many_arguments)]
fn handle_requests(
    mut requests: MessageReader<EditorRequest>,
    mut state: ResMut<EditorState>,
    mut scenario: ResMut<ActiveScenario>,
    mut auto: ResMut<AutoMission>,
    root: Option<Res<AssetRoot>>,
    mut plan: MessageWriter<crate::app::sim::planning::PlanRequest>,
    planned: Res<PlanState>,
) {
    let root = root.map_or_else(|| PathBuf::from("assets"), |r| r.0.clone());
    for r in requests.read() {
        match r {
            EditorRequest::OpenCloud(path) => opened_cloud(&mut state, &mut scenario, &mut auto, path),
            EditorRequest::OpenScenario(path) => match Scenario::load(path) {
                Ok(s) => {
                    opened_scenario(&mut state, &mut scenario, s, path);
                    plan.write(crate::app::sim::planning::PlanRequest);
                }
                Err(e) => state.err(e.to_string()),
            },
            EditorRequest::SaveScenario(path) => match scenario.save(path, &root) {
                Ok(()) => {
                    state.saved = Some(scenario.0.clone());
                    state.scenario_path = path.display().to_string();
                    state.remember(path);
                    state.ok(format!("saved {}", path.display()));
                }
                Err(e) => state.err(e.to_string()),
            },
            EditorRequest::ExportMission(path) => match export_mission(&planned, &scenario, path) {
                Ok(msg) => state.ok(msg),
                Err(e) => state.err(e.to_string()),
            },
            EditorRequest::RunCheck => {
                if matches!(state.check, CheckState::Running(_)) {
                    continue;
                }
                match start_check(&scenario, &root, state.check_program.as_deref()) {
                    Ok(h) => state.check = CheckState::Running(h),
                    Err(e) => state.err(e.to_string()),
                }
            }
        }
    }
}

/// A cloud opened alone: its scenario (and, once placed, its own start and
/// goal) counts as saved, since opening is not an edit.
fn opened_cloud(
    state: &mut EditorState,
    scenario: &mut ResMut<ActiveScenario>,
    auto: &mut ResMut<AutoMission>,
    path: &Path,
) {
    // Written only when it opens (a failure changes nothing).
    let mut sc = (**scenario).clone();
    let mut a = (**auto).clone();
    match open_cloud(&mut sc, &mut a, path) {
        Ok(msg) => {
            state.saved = Some(sc.0.clone());
            state.rebase_after_auto = a.pending;
            **scenario = sc;
            **auto = a;
            state.cloud_path = path.display().to_string();
            state.remember(path);
            state.ok(msg);
        }
        Err(e) => state.err(e.to_string()),
    }
}

fn opened_scenario(state: &mut EditorState, scenario: &mut ActiveScenario, s: Scenario, path: &Path) {
    state.cloud_path = s.cloud.display().to_string();
    scenario.0 = s.clone();
    state.saved = Some(s);
    state.scenario_path = path.display().to_string();
    state.remember(path);
    state.ok(format!("opened {}", path.display()));
}

fn poll_check(mut state: ResMut<EditorState>) {
    if !matches!(&state.check, CheckState::Running(h) if h.is_finished()) {
        return;
    }
    let CheckState::Running(h) = std::mem::take(&mut state.check) else { return };
    match h.join() {
        Ok(Ok(r)) => {
            info!("headless check: {}", verdict_line(&r));
            state.check = CheckState::Done(Box::new(r));
        }
        Ok(Err(e)) => state.err(e.to_string()),
        Err(_) => state.err("the headless check crashed".into()),
    }
}

/// Heading (degrees, x axis = 0, counter-clockwise) against arc length,
/// one value per segment: for plotting how straight a path is.
pub fn heading_profile(points: &[Point]) -> Vec<[f64; 2]> {
    let mut s = 0.0;
    let mut out = Vec::with_capacity(points.len().saturating_sub(1));
    let mut last: Option<f64> = None;
    for w in points.windows(2) {
        let d = w[1] - w[0];
        let len = d.norm();
        if len > 1e-9 {
            let mut h = d.y.atan2(d.x).to_degrees();
            // Unwrap so that a turn through ±180° stays continuous.
            if let Some(l) = last {
                while h - l > 180.0 {
                    h -= 360.0;
                }
                while h - l < -180.0 {
                    h += 360.0;
                }
            }
            last = Some(h);
            out.push([s + len / 2.0, h]);
        }
        s += len;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn heading_of_a_square_turns_by_quarters() {
        let p = [
            Point::new(0.0, 0.0, 0.0),
            Point::new(2.0, 0.0, 0.0),
            Point::new(2.0, 2.0, 0.0),
            Point::new(0.0, 2.0, 0.0),
            Point::new(0.0, 0.0, 0.0),
        ];
        let h = heading_profile(&p);
        assert_eq!(h.len(), 4);
        assert_eq!(h.iter().map(|v| v[0]).collect::<Vec<_>>(), vec![1.0, 3.0, 5.0, 7.0]);
        assert_eq!(h.iter().map(|v| v[1].round()).collect::<Vec<_>>(), vec![0.0, 90.0, 180.0, 270.0]);
    }

    #[test]
    fn wind_noise_variation_and_campaigns_leave_the_plan_valid() {
        let old = Scenario::default_delft();
        let mut new = old.clone();
        new.wind = Some(Default::default());
        new.estimation = Some(Default::default());
        new.campaign = Some(Default::default());
        new.vary.insert("quadrotor.mass".into(), bto_core::vehicle::vary::Distribution::Uniform([1.0, 2.0]));
        let inv = invalidation(&old, &new);
        assert!(!inv.scene && !inv.plan);
        // Another planner seed is another plan.
        new.params.seed += 1;
        assert!(invalidation(&old, &new).plan);
    }

    #[test]
    fn recent_files_are_unique_newest_first_and_capped() {
        let mut r = Vec::new();
        for i in 0..12 {
            push_recent(&mut r, Path::new(&format!("/tmp/f{i}.laz")));
        }
        push_recent(&mut r, Path::new("/tmp/f5.laz"));
        assert_eq!(r.len(), 10);
        assert_eq!(r[0], PathBuf::from("/tmp/f5.laz"));
        assert_eq!(r.iter().filter(|p| p.as_path() == Path::new("/tmp/f5.laz")).count(), 1);
        let store = std::env::temp_dir().join(format!("bto-recent-{}/recent.txt", std::process::id()));
        save_recent(&store, &r).unwrap();
        assert_eq!(load_recent(&store), r);
        assert!(load_recent(Path::new("/nonexistent/recent.txt")).is_empty());
    }
}
