//! The Bevy app: a thin layer of plugins over `bto_core`.
//!
//! [`HeadlessPlugins`] (cloud assets, scenario, planning) runs without a
//! window, renderer, gizmos or egui — the headless mode and the tests use it.
//! [`VisualPlugins`] adds rendering, camera, UI and screenshots on top.
//!
//! Core data is Z-up ENU in the cloud's local frame; Bevy is Y-up. The
//! conversion happens only here: [`to_bevy`] / [`from_bevy`].

pub mod camera;
pub mod cloud;
pub mod editor;
pub mod headless;
pub mod planning;
pub mod points;
pub mod scenario;
pub mod screenshot;
pub mod ui;
pub mod vehicle;
pub mod vehicle_viz;
pub mod verdict;
pub mod viz;

use bevy::app::PluginGroupBuilder;
use bevy::prelude::*;

use bto_core::Point;

/// The frame's work, in order. Public so later plugins (vehicle, verdict)
/// slot in between.
#[derive(SystemSet, Debug, Clone, PartialEq, Eq, Hash)]
pub enum SimSystems {
    /// Read user input and requests.
    Input,
    /// Cloud loading and scene building.
    Load,
    /// Start, poll and cancel planning tasks.
    Plan,
    /// Start and reset simulations (the physics itself runs in `FixedUpdate`).
    Simulate,
    /// Judge the run against the scenario's `[expect]` (one verdict).
    Verdict,
    /// Turn results into things to draw.
    Present,
}

/// Everything that works without a window.
pub struct HeadlessPlugins;

impl PluginGroup for HeadlessPlugins {
    fn build(self) -> PluginGroupBuilder {
        PluginGroupBuilder::start::<Self>()
            .add(SetsPlugin)
            .add(cloud::CloudPlugin)
            .add(scenario::ScenarioPlugin)
            .add(planning::PlanningPlugin)
            .add(vehicle::VehiclePlugin)
            .add(verdict::VerdictPlugin)
            .add(editor::EditorPlugin)
    }
}

/// Rendering, camera, egui and screenshots, on top of [`HeadlessPlugins`].
pub struct VisualPlugins;

impl PluginGroup for VisualPlugins {
    fn build(self) -> PluginGroupBuilder {
        PluginGroupBuilder::start::<Self>()
            .add(points::PointsPlugin)
            .add(viz::VizPlugin)
            .add(vehicle_viz::VehicleVizPlugin)
            .add(camera::CameraPlugin)
            .add(ui::UiPlugin)
            .add(screenshot::ScreenshotPlugin)
    }
}

struct SetsPlugin;

impl Plugin for SetsPlugin {
    fn build(&self, app: &mut App) {
        app.configure_sets(
            Update,
            (
                SimSystems::Input,
                SimSystems::Load,
                SimSystems::Plan,
                SimSystems::Simulate,
                SimSystems::Verdict,
                SimSystems::Present,
            )
                .chain(),
        );
    }
}

/// Register the asset sources the app needs before `AssetPlugin` is added:
/// the asset folder for relative paths, and `fs://` for clouds anywhere on
/// disk.
pub fn register_asset_sources(app: &mut App, asset_root: &std::path::Path) {
    app.insert_resource(cloud::AssetRoot(asset_root.to_path_buf()));
    app.register_asset_source("fs", bevy::asset::io::AssetSourceBuilder::platform_default("/", None));
}

/// How an app is run.
pub enum AppMode {
    /// A window with rendering, camera, egui and screenshots.
    Window(Box<bevy::window::Window>),
    /// No window, renderer or GPU: fixed time steps, as fast as the machine
    /// allows (`steps_per_update` physics steps per `App::update`).
    Headless { steps_per_update: u32 },
}

/// The one builder of the app: the GUI, the headless runner and the tests
/// all make their app here, so that they run the same plugins in the same
/// order.
pub fn build_app(scenario: crate::mission::scenario::Scenario, asset_root: &std::path::Path, mode: AppMode) -> App {
    let mut app = App::new();
    app.insert_resource(scenario);
    register_asset_sources(&mut app, asset_root);
    let assets = AssetPlugin { file_path: asset_root.to_string_lossy().into_owned(), ..default() };
    match mode {
        AppMode::Window(window) => {
            app.add_plugins(
                DefaultPlugins.set(WindowPlugin { primary_window: Some(*window), ..default() }).set(assets),
            );
            app.add_plugins((HeadlessPlugins, VisualPlugins));
        }
        AppMode::Headless { steps_per_update } => {
            app.add_plugins((MinimalPlugins, TransformPlugin, assets));
            app.add_plugins(HeadlessPlugins);
            app.insert_resource(bevy::time::TimeUpdateStrategy::FixedTimesteps(steps_per_update.max(1)));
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

/// Local ENU (x east, y north, z up) → Bevy (x right, y up, -z north).
pub fn to_bevy(p: &Point) -> Vec3 {
    Vec3::new(p.x as f32, p.z as f32, -(p.y as f32))
}

/// Bevy → local ENU.
pub fn from_bevy(v: Vec3) -> Point {
    Point::new(v.x as f64, -(v.z as f64), v.y as f64)
}

/// A vector (velocity, force, torque) ENU → Bevy; the same map as points.
pub fn to_bevy_vec(v: &nalgebra::Vector3<f64>) -> Vec3 {
    to_bevy(v)
}

/// A vector Bevy → ENU.
pub fn from_bevy_vec(v: Vec3) -> nalgebra::Vector3<f64> {
    from_bevy(v)
}

/// An attitude ENU → Bevy. The frame map is a proper rotation, so the
/// quaternion's vector part maps like any vector. Body axes follow: the
/// core's FLU body (x forward, z up) is Bevy's (x forward, y up).
pub fn to_bevy_quat(q: &nalgebra::UnitQuaternion<f64>) -> Quat {
    let v = to_bevy(&q.imag());
    Quat::from_xyzw(v.x, v.y, v.z, q.w as f32).normalize()
}

/// An attitude Bevy → ENU.
pub fn from_bevy_quat(q: Quat) -> nalgebra::UnitQuaternion<f64> {
    let v = from_bevy(Vec3::new(q.x, q.y, q.z));
    nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q.w as f64, v.x, v.y, v.z))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_conversion_round_trips_and_keeps_up() {
        let p = Point::new(1.0, 2.0, 3.0);
        let v = to_bevy(&p);
        assert_eq!(v, Vec3::new(1.0, 3.0, -2.0));
        assert_eq!(from_bevy(v), p);
        // A proper rotation: east × north = up in both frames.
        let (e, n) = (to_bevy(&Point::x()), to_bevy(&Point::y()));
        assert_eq!(e.cross(n), to_bevy(&Point::z()));
    }

    #[test]
    fn attitudes_map_like_the_vectors_they_rotate() {
        let q = nalgebra::UnitQuaternion::from_euler_angles(0.3, -0.2, 1.1);
        let b = to_bevy_quat(&q);
        for v in [Point::x(), Point::y(), Point::z(), Point::new(0.3, -2.0, 1.0)] {
            let core = q * v;
            let bevy = b * to_bevy(&v);
            assert!((from_bevy(bevy) - core).norm() < 1e-5, "{v:?}");
        }
        let back = from_bevy_quat(b);
        assert!(back.angle_to(&q) < 1e-5);
        // Yaw about ENU z is a turn about Bevy's y.
        let yaw = to_bevy_quat(&nalgebra::UnitQuaternion::from_euler_angles(0.0, 0.0, 0.5));
        assert!((yaw.to_axis_angle().0 - Vec3::Y).length() < 1e-5);
    }
}
