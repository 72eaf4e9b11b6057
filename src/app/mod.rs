//! The Bevy app: a thin layer of plugins over `bto_core`.
//!
//! This file only wires: [`HeadlessPlugins`] (cloud assets, scenario,
//! planning, vehicles, verdict, editor state) runs without a window,
//! renderer, gizmos or egui — the headless mode and the tests use it;
//! [`VisualPlugins`] adds rendering, camera, UI and screenshots on top.
//! The frame's sets are in [`sets`], the ENU ↔ Bevy conversion in [`frame`].

pub mod fixed_loop;
pub mod frame;
pub mod headless;
pub mod live;
pub mod record;
pub mod sets;
pub mod sim;
pub mod view;
pub mod wake;

use bevy::app::PluginGroupBuilder;
use bevy::prelude::*;

/// Everything that works without a window.
pub struct HeadlessPlugins;

impl PluginGroup for HeadlessPlugins {
    fn build(self) -> PluginGroupBuilder {
        PluginGroupBuilder::start::<Self>()
            .add(sets::SetsPlugin)
            .add(sim::cloud::CloudPlugin)
            .add(sim::scenario::ScenarioPlugin)
            .add(sim::planning::PlanningPlugin)
            .add(sim::vehicle::VehiclePlugin)
            .add(sim::verdict::VerdictPlugin)
            .add(sim::editor::EditorPlugin)
    }
}

/// Rendering, camera, egui and screenshots, on top of [`HeadlessPlugins`].
#[derive(Default)]
pub struct VisualPlugins {
    pub view: ViewSettings,
}

/// How the window's views start.
#[derive(Debug, Clone, Default)]
pub struct ViewSettings {
    /// The camera follows the vehicle (C toggles it).
    pub follow: bool,
    /// The solid-building layer is shown.
    pub show_solid: bool,
    /// Take a screenshot or measure frames per second, then exit.
    pub auto_exit: Option<view::screenshot::AutoExit>,
    /// While following: the camera's yaw, pitch (radians) and distance (m).
    pub camera: Option<[f32; 3]>,
}

impl PluginGroup for VisualPlugins {
    fn build(self) -> PluginGroupBuilder {
        let v = self.view;
        PluginGroupBuilder::start::<Self>()
            .add(view::points::PointsPlugin)
            .add(view::viz::VizPlugin { show_solid: v.show_solid })
            .add(view::surroundings::SurroundingsPlugin)
            .add(view::ground_viz::GroundOverlayPlugin)
            .add(view::replay::ReplayPlugin)
            .add(view::vehicle_viz::VehicleVizPlugin { follow: v.follow, view: v.camera })
            .add(view::sensing_viz::SensingVizPlugin)
            .add(view::camera::CameraPlugin)
            .add(view::ui::UiPlugin)
            .add(view::screenshot::ScreenshotPlugin { auto_exit: v.auto_exit })
    }
}

/// Register the asset sources the app needs before `AssetPlugin` is added:
/// the asset folder for relative paths, and `fs://` for clouds anywhere on
/// disk.
pub fn register_asset_sources(app: &mut App, asset_root: &std::path::Path) {
    app.insert_resource(sim::cloud::AssetRoot(asset_root.to_path_buf()));
    app.register_asset_source("fs", bevy::asset::io::AssetSourceBuilder::platform_default("/", None));
}

/// How an app is run.
pub enum AppMode {
    /// A window with rendering, camera, egui and screenshots.
    Window(Box<bevy::window::Window>, ViewSettings),
    /// No window, renderer or GPU: fixed time steps, as fast as the machine
    /// allows (`steps_per_update` physics steps per `App::update`).
    Headless { steps_per_update: u32 },
}

/// The one builder of the app: the GUI, the headless runner and the tests
/// all make their app here, so that they run the same plugins in the same
/// order.
pub fn build_app(scenario: crate::mission::scenario::Scenario, asset_root: &std::path::Path, mode: AppMode) -> App {
    build_app_with(scenario, sim::cloud::AutoMission::default(), asset_root, mode)
}

/// [`build_app`] for a cloud that gets its own mission (`auto.pending`:
/// start and goal are placed once its scene is ready).
pub fn build_app_with(
    scenario: crate::mission::scenario::Scenario,
    auto: sim::cloud::AutoMission,
    asset_root: &std::path::Path,
    mode: AppMode,
) -> App {
    build_app_in(scenario, auto, sim::caches::CloudCaches::default(), asset_root, mode)
}

/// [`build_app_with`] sharing `caches` (the decoded clouds and built
/// scenes) with the other apps its owner makes: the headless runner's.
pub fn build_app_in(
    scenario: crate::mission::scenario::Scenario,
    auto: sim::cloud::AutoMission,
    caches: sim::caches::CloudCaches,
    asset_root: &std::path::Path,
    mode: AppMode,
) -> App {
    let mut app = App::new();
    app.insert_resource(crate::app::sim::scenario::ActiveScenario(scenario));
    app.insert_resource(auto);
    app.insert_resource(caches);
    register_asset_sources(&mut app, asset_root);
    let assets = AssetPlugin { file_path: asset_root.to_string_lossy().into_owned(), ..default() };
    match mode {
        AppMode::Window(window, view) => {
            app.add_plugins(
                DefaultPlugins.set(WindowPlugin { primary_window: Some(*window), ..default() }).set(assets),
            );
            app.add_plugins((HeadlessPlugins, VisualPlugins { view }));
            // The window's replans do not hold up frames: a late one is dropped.
            app.insert_resource(sim::vehicle::replanning::ReplanWait(false));
        }
        AppMode::Headless { steps_per_update } => {
            app.add_plugins((MinimalPlugins, TransformPlugin, assets));
            app.add_plugins(HeadlessPlugins);
            let steps = steps_per_update.max(1);
            app.insert_resource(bevy::time::TimeUpdateStrategy::FixedTimesteps(steps));
            // Virtual time may advance by all of them at once (it is
            // clamped to a quarter of a second by default).
            let frame = std::time::Duration::from_secs_f64(steps as f64 / sim::vehicle::PHYSICS_HZ);
            let mut virt = app.world_mut().resource_mut::<Time<Virtual>>();
            let max = virt.max_delta().max(frame);
            virt.set_max_delta(max);
            fixed_loop::install(&mut app);
            // Every schedule on this thread: a headless run steps small
            // schedules thousands of times a second, where waking worker
            // threads for each costs more than the systems themselves (and
            // `--jobs` runs apps side by side instead). Planning and scene
            // building still run on the task pools.
            let mut schedules = app.world_mut().resource_mut::<bevy::ecs::schedule::Schedules>();
            for (_, schedule) in schedules.iter_mut() {
                schedule.set_executor(bevy::ecs::schedule::SingleThreadedExecutor::new());
            }
        }
    }
    app
}
