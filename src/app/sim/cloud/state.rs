//! What the cloud plugin holds: its status, the loaded cloud, the scene
//! planned in, its own jobs, and the messages it sends.

use std::path::PathBuf;
use std::sync::Arc;

use bevy::prelude::*;
use bevy::tasks::Task;

use bto_core::cloud::copc::{CopcStats, Region};
use bto_core::cloud::{CloudError, PointCloud};
use bto_core::scene::Scene;
use bto_core::world::GridWorld;

use super::loader::*;
use crate::app::sim::caches::GroundResult;
use crate::mission::settings::SceneKey;

impl CloudStatus {
    /// What the panel says.
    pub fn label(&self) -> String {
        match self {
            CloudStatus::Idle => "no cloud".into(),
            CloudStatus::Loading => "loading".into(),
            CloudStatus::BuildingScene => "building the collision scene".into(),
            CloudStatus::Ready => "ready".into(),
            CloudStatus::Failed(e) => e.clone(),
        }
    }
}

/// Where the cloud and its scene are (changes only on a transition).
#[derive(Resource, Debug, Clone, PartialEq, Default)]
pub enum CloudStatus {
    #[default]
    Idle,
    Loading,
    BuildingScene,
    Ready,
    Failed(String),
}

/// The cloud as loaded, and the files and units it was asked for. Written
/// only when other files are asked for or a cloud arrives: the views redraw
/// on its change detection.
#[derive(Resource, Default)]
pub struct LoadedCloud {
    /// The cloud file and any further tiles.
    pub path: Option<Vec<PathBuf>>,
    /// The scenario's word on the units the cloud was loaded in.
    pub units: bto_core::cloud::UnitsOverride,
    pub cloud: Option<Arc<PointCloud>>,
    /// A 2D map's occupancy grid (the planner's world for maps).
    pub grid: Option<Arc<GridWorld>>,
    /// The part of the files read (a COPC corridor, a scenario's
    /// `region`), what choosing it depended on, and the wider corridor to
    /// read when no path lies inside this one.
    pub read: Option<RegionRead>,
}

/// A cloud read by region.
#[derive(Debug, Clone, PartialEq)]
pub struct RegionRead {
    pub region: Region,
    /// The scenario's `region` and `corridor_width` it was chosen from.
    pub asked: (Option<[f64; 4]>, Option<f64>),
    /// The corridor to read next when no path lies inside this one.
    pub wider: Option<Region>,
    /// What the COPC reads decoded (`None` until the cloud arrives, or for
    /// files that are not COPC).
    pub stats: Option<CopcStats>,
    /// Corridors tried before, without a path (for the report's notes).
    pub widened_from: Vec<Region>,
}

impl RegionRead {
    /// The report's `copc_read`, once the cloud is read.
    pub fn report(&self) -> Option<crate::report::CopcReadReport> {
        Some(crate::report::CopcReadReport::of(&self.region, self.stats.as_ref()?))
    }

    /// What the user should know: what was decoded, and any widening.
    pub fn notes(&self) -> Vec<String> {
        let mut notes: Vec<String> =
            self.widened_from.iter().map(|r| crate::report::widened_note(r, &self.region)).collect();
        notes.extend(self.stats.as_ref().map(|s| crate::report::copc_note(s, &self.region)));
        notes
    }
}

/// The collision scene to plan in. Written only when a scene is dropped
/// (other settings) or a new one is ready.
#[derive(Resource, Default)]
pub struct PlanningScene {
    pub scene: Option<Arc<Scene>>,
    /// The cloud the scene was built from: the loaded cloud after the
    /// scenario's filters (crop, classes, voxel).
    pub cloud: Option<Arc<PointCloud>>,
    /// A rover's drivable ground, built with the scene (or why it could not be).
    pub ground: Option<Result<Arc<bto_core::world::GroundGrid>, bto_core::world::ground::GroundError>>,
}

/// Everything the views and the panel read about the cloud, in one
/// parameter.
#[derive(bevy::ecs::system::SystemParam)]
pub struct Clouds<'w> {
    pub status: Res<'w, CloudStatus>,
    pub loaded: Res<'w, LoadedCloud>,
    pub planning: Res<'w, PlanningScene>,
}

/// The loading and building under way (asset handles and tasks): the
/// cloud plugin's own bookkeeping.
#[derive(Resource, Default)]
pub struct CloudJobs {
    pub(super) handles: Vec<Handle<CloudAsset>>,
    /// The settings of the scene built or being built.
    pub(super) scene_options: Option<SceneKey>,
    /// Changed scene settings waiting to settle, and since when.
    pub(super) pending: Option<(SceneKey, std::time::Instant)>,
    pub(super) task: Option<SceneTask>,
    pub(super) merge: Option<Task<Result<PointCloud, CloudError>>>,
    /// A read by region (files on disk, COPC nodes by corridor).
    pub(super) region_read: Option<Task<Result<RegionLoaded, CloudError>>>,
}

/// What a read by region gives.
pub(super) struct RegionLoaded {
    pub cloud: Arc<PointCloud>,
    pub copc: Option<CopcStats>,
}

/// Builds the scene from the (filtered) cloud.
pub(super) type SceneTask = Task<Result<(Arc<Scene>, Arc<PointCloud>, GroundResult), SceneBuildError>>;
/// Why a collision scene could not be built.
#[derive(Debug, thiserror::Error)]
pub enum SceneBuildError {
    #[error(transparent)]
    Filters(#[from] crate::mission::settings::SettingsError),
    #[error(transparent)]
    Scene(#[from] bto_core::scene::SceneError),
}

/// Sent when a scene build starts (one per settled change of the scene
/// settings).
#[derive(Message, Debug, Clone)]
pub struct SceneBuildStarted;

/// Sent by planning when no path lies inside the corridor read: read the
/// wider one, if there is one.
#[derive(Message, Debug, Clone)]
pub struct WidenCorridor;

/// Sent when a scene is ready to plan in.
#[derive(Message, Debug, Clone)]
pub struct SceneReady;

/// A load that failed: the reason, once, in the log and the status.
pub(super) fn failed(status: &mut CloudStatus, msg: String) {
    error!("{msg}");
    *status = CloudStatus::Failed(msg);
}
