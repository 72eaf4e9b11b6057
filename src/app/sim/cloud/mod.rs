//! Point clouds as Bevy assets, and the collision scene built from them.
//!
//! The loader decodes LAS/LAZ/PLY with the core readers on Bevy's asset
//! threads; the k-d tree, density analysis and surface model are then
//! built on the async compute pool. Failures show in the UI and the log
//! with the file name and the reason, never a panic.

mod load;
mod loader;
mod placement;
mod scene;
mod state;

pub use loader::{
    AssetRoot, CloudAsset, CloudLoadError, CloudLoader, LoadProgress, asset_path_for, file_name_of, file_on_disk,
    files_on_disk, load_failure_message, map_cloud,
};
pub use placement::{AutoMission, PlacementProblem, placement_problem};
pub use scene::SCENE_SETTLE;
pub use state::{
    CloudJobs, CloudStatus, Clouds, LoadedCloud, PlanningScene, RegionRead, SceneBuildError, SceneBuildStarted,
    SceneReady, WidenCorridor,
};

use bevy::prelude::*;

use crate::app::sets::SimSystems;
use crate::app::sim::caches::CloudCaches;
use crate::app::sim::scenario::ActiveScenario;
use crate::app::wake::TaskWake;
use load::{request_cloud, watch_cloud, widen_corridor};
use placement::apply_default_mission;
use scene::{poll_scene, request_scene};

pub struct CloudPlugin;

impl Plugin for CloudPlugin {
    fn build(&self, app: &mut App) {
        let progress = LoadProgress::default();
        let wake = app.world_mut().get_resource_or_init::<TaskWake>().clone();
        let caches = app.world_mut().get_resource_or_init::<CloudCaches>().clone();
        app.init_asset::<CloudAsset>()
            .register_asset_loader(CloudLoader { progress: progress.clone(), wake, caches })
            .insert_resource(progress)
            .init_resource::<CloudStatus>()
            .init_resource::<LoadedCloud>()
            .init_resource::<PlanningScene>()
            .init_resource::<CloudJobs>()
            .init_resource::<AutoMission>()
            .add_message::<SceneBuildStarted>()
            .add_message::<SceneReady>()
            .add_message::<WidenCorridor>()
            .add_systems(
                Update,
                (
                    // Only when what it compares changed (not every frame).
                    request_cloud.run_if(resource_changed::<ActiveScenario>.or_eager(resource_changed::<LoadedCloud>)),
                    widen_corridor,
                    watch_cloud,
                    request_scene,
                    poll_scene,
                    apply_default_mission,
                )
                    .chain()
                    .in_set(SimSystems::Load),
            );
    }
}
