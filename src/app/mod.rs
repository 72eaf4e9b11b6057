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
pub mod planning;
pub mod points;
pub mod scenario;
pub mod screenshot;
pub mod ui;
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
    }
}

/// Rendering, camera, egui and screenshots, on top of [`HeadlessPlugins`].
pub struct VisualPlugins;

impl PluginGroup for VisualPlugins {
    fn build(self) -> PluginGroupBuilder {
        PluginGroupBuilder::start::<Self>()
            .add(points::PointsPlugin)
            .add(viz::VizPlugin)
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
            (SimSystems::Input, SimSystems::Load, SimSystems::Plan, SimSystems::Present).chain(),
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

/// Local ENU (x east, y north, z up) → Bevy (x right, y up, -z north).
pub fn to_bevy(p: &Point) -> Vec3 {
    Vec3::new(p.x as f32, p.z as f32, -(p.y as f32))
}

/// Bevy → local ENU.
pub fn from_bevy(v: Vec3) -> Point {
    Point::new(v.x as f64, -(v.z as f64), v.y as f64)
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
}
