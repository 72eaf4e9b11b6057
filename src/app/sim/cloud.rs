//! Point clouds as Bevy assets, and the collision scene built from them.
//!
//! The loader decodes LAS/LAZ/PLY with the core readers on Bevy's asset
//! threads; the k-d tree, density analysis and surface model are then
//! built on the async compute pool. Failures show in the UI and the log
//! with the file name and the reason, never a panic.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU32, Ordering};
use std::sync::{Arc, Mutex};

use bevy::asset::io::Reader;
use bevy::asset::{AssetLoadFailedEvent, AssetLoader, LoadContext};
use bevy::prelude::*;
use bevy::tasks::{AsyncComputeTaskPool, Task, futures::check_ready};

use bto_core::cloud::{CloudError, PointCloud, crs, tiles};
use bto_core::scene::{Scene, build_scene};
use bto_core::world::GridWorld;

use crate::app::sets::SimSystems;
use crate::app::sim::caches::{CloudCaches, GroundResult};
use crate::app::sim::scenario::ActiveScenario;
use crate::app::wake::TaskWake;
use crate::mission::settings::{SceneKey, scene_key};

/// A decoded cloud (its coordinate-system records inside). A 2D map
/// (BMP/PNG) comes as its occupancy grid, with a cloud of its obstacle
/// cells (pixel centres at z = 0, pixel coordinates) to draw.
#[derive(Asset, TypePath, Debug, Clone)]
pub struct CloudAsset(pub Arc<PointCloud>, pub Option<Arc<GridWorld>>);

/// The obstacle cells of a map as points (x = column + 0.5, y = row + 0.5).
pub fn map_cloud(grid: &GridWorld) -> PointCloud {
    let mut pts = Vec::new();
    for cy in 0..grid.height() {
        for cx in 0..grid.width() {
            if grid.cell_blocked(cx as i64, cy as i64) {
                pts.push([cx as f32 + 0.5, cy as f32 + 0.5, 0.0]);
            }
        }
    }
    if pts.is_empty() {
        // An empty map still needs something to frame: its corners.
        let (w, h) = (grid.width() as f32, grid.height() as f32);
        pts = vec![[0.0, 0.0, 0.0], [w, h, 0.0]];
    }
    let n = pts.len();
    let class = Some(vec![bto_core::world::surface::CLASS_BUILDING; n]);
    PointCloud {
        origin: [0.0; 3],
        points: pts,
        attributes: bto_core::cloud::Attributes { classification: class, ..Default::default() },
        units: bto_core::cloud::Units::METRES,
        projection: Default::default(),
    }
}

/// Decodes clouds and maps; reports decoding progress to its app's
/// [`LoadProgress`].
#[derive(TypePath)]
pub struct CloudLoader {
    progress: LoadProgress,
    wake: TaskWake,
    caches: CloudCaches,
}

#[derive(Debug, thiserror::Error)]
pub enum CloudLoadError {
    #[error("cannot read {path}: {source}")]
    Io {
        path: String,
        #[source]
        source: std::io::Error,
    },
    #[error("{0}")]
    Cloud(#[from] CloudError),
    #[error("{0}")]
    Map(#[from] bto_core::world::GridError),
}

/// The file an asset path names, as the user wrote it: `fs://tmp/a.laz`
/// is `/tmp/a.laz`; a path under the asset root stays relative.
pub fn file_name_of(path: &bevy::asset::AssetPath<'_>) -> String {
    let p = path.path().to_string_lossy().into_owned();
    match path.source() {
        bevy::asset::io::AssetSourceId::Name(n) if n.as_ref() == "fs" => format!("/{p}"),
        _ => p,
    }
}

/// One line for a failed load: the file and the reason (the loader's own
/// error, without Bevy's wording or backtrace around it).
pub fn load_failure_message(files: &[PathBuf], error: &bevy::asset::AssetLoadError) -> String {
    if let bevy::asset::AssetLoadError::AssetLoaderError(e) = error
        && let Some(ours) = e.error().downcast_ref::<CloudLoadError>()
    {
        return ours.to_string();
    }
    let names = files.iter().map(|f| f.display().to_string()).collect::<Vec<_>>().join(" + ");
    format!("cannot load {names}: {error}")
}

impl AssetLoader for CloudLoader {
    type Asset = CloudAsset;
    type Settings = ();
    type Error = CloudLoadError;

    async fn load(
        &self,
        reader: &mut dyn Reader,
        _settings: &(),
        load_context: &mut LoadContext<'_>,
    ) -> Result<Self::Asset, Self::Error> {
        let _done = self.wake.on_drop();
        let name = file_name_of(load_context.path());
        let mut bytes = Vec::new();
        reader.read_to_end(&mut bytes).await.map_err(|source| CloudLoadError::Io { path: name.clone(), source })?;
        let lower = name.to_ascii_lowercase();
        if lower.ends_with(".bmp") || lower.ends_with(".png") {
            let grid = GridWorld::from_image_bytes(&bytes, &name)?;
            let cloud = map_cloud(&grid);
            return Ok(CloudAsset(Arc::new(cloud), Some(Arc::new(grid))));
        }
        let key = CloudCaches::key(&name, &bytes);
        if let Some(cloud) = self.caches.decoded(&key) {
            return Ok(CloudAsset(cloud, None));
        }
        let progress = self.progress.start(&name);
        let report = |f: f64| progress.store((f.clamp(0.0, 1.0) * 1000.0) as u32, Ordering::Relaxed);
        let cloud = PointCloud::from_bytes_with_progress(bytes, &name, Some(&report));
        self.progress.finish(&name);
        let cloud = Arc::new(cloud?);
        self.caches.keep_decoded(key, cloud.clone());
        Ok(CloudAsset(cloud, None))
    }

    fn extensions(&self) -> &[&str] {
        &["las", "laz", "ply", "bmp", "png"]
    }
}

/// Decoding progress of the clouds this app is loading, per file, in ‰:
/// shared by the app's loader (on Bevy's asset threads) and the panel.
/// Each app has its own (`headless --jobs` runs several in one process).
#[derive(Resource, Clone, Default)]
pub struct LoadProgress(Arc<Mutex<HashMap<String, Arc<AtomicU32>>>>);

impl LoadProgress {
    fn start(&self, name: &str) -> Arc<AtomicU32> {
        let p = Arc::new(AtomicU32::new(0));
        if let Ok(mut m) = self.0.lock() {
            m.insert(name.to_string(), p.clone());
        }
        p
    }
    fn finish(&self, name: &str) {
        if let Ok(mut m) = self.0.lock() {
            m.remove(name);
        }
    }
    /// Mean fraction decoded over the files still decoding, if any.
    pub fn fraction(&self) -> Option<f32> {
        let m = self.0.lock().ok()?;
        if m.is_empty() {
            return None;
        }
        let sum: u32 = m.values().map(|p| p.load(Ordering::Relaxed)).sum();
        Some(sum as f32 / (1000.0 * m.len() as f32))
    }
}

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
    handles: Vec<Handle<CloudAsset>>,
    /// The settings of the scene built or being built.
    scene_options: Option<SceneKey>,
    /// Changed scene settings waiting to settle, and since when.
    pending: Option<(SceneKey, std::time::Instant)>,
    task: Option<SceneTask>,
    merge: Option<Task<Result<PointCloud, CloudError>>>,
}

/// Builds the scene from the (filtered) cloud.
type SceneTask = Task<Result<(Arc<Scene>, Arc<PointCloud>, GroundResult), SceneBuildError>>;
/// A rover's ground grid built with its scene (`None`: not a rover).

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

/// Sent when a scene is ready to plan in.
#[derive(Message, Debug, Clone)]
pub struct SceneReady;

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
            .add_systems(
                Update,
                (
                    // Only when what it compares changed (not every frame).
                    request_cloud.run_if(resource_changed::<ActiveScenario>.or_eager(resource_changed::<LoadedCloud>)),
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

/// Why a start or goal (file coordinates) cannot be used in the current
/// scene — inside the safe distance, inside a building, below the terrain,
/// outside the cloud or above the ceiling — or `None` when it can (or no
/// scene is ready yet). The panel shows it before any planning. A rover
/// (`rover_snap`: its length) is judged on its ground grid, where a point
/// that near the drivable ground will be moved onto it.
pub fn placement_problem(
    loaded: &LoadedCloud,
    state: &PlanningScene,
    file_point: [f64; 3],
    rover_snap: Option<f64>,
) -> Option<PlacementProblem> {
    use bto_core::CollisionWorld;
    if let Some(grid) = &loaded.grid {
        return grid
            .why_invalid(&bto_core::Point::new(file_point[0], file_point[1], 0.0))
            .map(PlacementProblem::Invalid);
    }
    let (scene, cloud) = (state.scene.as_ref()?, state.cloud.as_ref()?);
    let p = cloud.to_local(&bto_core::Point::from(file_point));
    if let (Some(radius), Some(Ok(g))) = (rover_snap, &state.ground) {
        let why = g.why_invalid(&p)?;
        return Some(match g.nearest_drivable(&p, radius) {
            Some(to) if !why.is_outside() => {
                let distance = (to.xy() - p.xy()).norm();
                let to = cloud.to_file(&to);
                PlacementProblem::WillMove { why, distance, to: [to.x, to.y, to.z] }
            }
            _ => PlacementProblem::Invalid(why),
        });
    }
    let reason = scene.world.why_invalid(&p)?;
    let top = cloud.to_file(&bto_core::Point::new(0.0, 0.0, scene.world.bounds().max[2])).z;
    Some(if reason.is_outside() && file_point[2] > top && p.z > scene.world.bounds().max[2] {
        PlacementProblem::AboveCeiling { top }
    } else {
        PlacementProblem::Invalid(reason)
    })
}

/// Why a placement cannot be used (the messages complete "start …").
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlacementProblem {
    #[error("{0}")]
    Invalid(bto_core::world::Invalid),
    /// Above the top of the planning volume (`top`: file z).
    #[error("is above the ceiling of the planning volume (z {top:.2})")]
    AboveCeiling { top: f64 },
    /// A rover's start or goal a little off the drivable ground: planning
    /// moves it there (file coordinates).
    #[error("{why}: planning moves it {distance:.2} m to the nearest drivable point ({:.2}, {:.2}, {:.2})", to[0], to[1], to[2])]
    WillMove { why: bto_core::world::Invalid, distance: f64, to: [f64; 3] },
}

impl PlacementProblem {
    /// Planning goes ahead (with the point moved).
    pub fn is_warning(&self) -> bool {
        matches!(self, PlacementProblem::WillMove { .. })
    }
}

/// A cloud opened without a mission (`gui --cloud other.laz`): once its
/// scene is ready, start and goal go near the ends of the cloud's diagonal,
/// above the surface, before the first plan.
#[derive(Resource, Default, Debug, Clone)]
pub struct AutoMission {
    pub pending: bool,
    /// What was chosen (shown in the panel).
    pub note: Option<String>,
}

fn apply_default_mission(
    mut auto: ResMut<AutoMission>,
    state: Res<PlanningScene>,
    mut scenario: ResMut<ActiveScenario>,
) {
    if !auto.pending {
        return;
    }
    let (Some(scene), Some(cloud)) = (state.scene.as_ref(), state.cloud.as_ref()) else { return };
    auto.pending = false;
    let Some(m) = bto_core::scene::default_mission(scene, 2.0 + scene.safe) else {
        let msg = "no valid start and goal found along the cloud's diagonal: place them by hand".to_string();
        warn!("{msg}");
        auto.note = Some(msg);
        return;
    };
    let (s, g) = (cloud.to_file(&m.start), cloud.to_file(&m.goal));
    scenario.start = s.into();
    scenario.goal = g.into();
    let note =
        format!("{}: start ({:.1}, {:.1}, {:.1}), goal ({:.1}, {:.1}, {:.1})", m.note, s.x, s.y, s.z, g.x, g.y, g.z);
    info!("{note}");
    auto.note = Some(note);
}

/// Asset path for a cloud file: relative paths under the asset root load
/// from the default source; anything else through the `fs` source (the
/// whole file system, registered by the app).
pub fn asset_path_for(path: &Path, asset_root: &Path) -> String {
    if path.is_relative() && !path.starts_with("..") {
        return path.to_string_lossy().replace('\\', "/");
    }
    let abs = std::path::absolute(path).unwrap_or_else(|_| path.to_path_buf());
    if let Ok(rel) = abs.strip_prefix(std::path::absolute(asset_root).unwrap_or_else(|_| asset_root.to_path_buf())) {
        return rel.to_string_lossy().replace('\\', "/");
    }
    format!("fs://{}", abs.to_string_lossy().trim_start_matches('/'))
}

/// The asset root the app was configured with (for [`asset_path_for`]).
#[derive(Resource, Clone, Debug)]
pub struct AssetRoot(pub PathBuf);

fn request_cloud(
    scenario: Res<ActiveScenario>,
    root: Option<Res<AssetRoot>>,
    mut loaded: ResMut<LoadedCloud>,
    mut planning: ResMut<PlanningScene>,
    mut status: ResMut<CloudStatus>,
    mut jobs: ResMut<CloudJobs>,
    server: Res<AssetServer>,
) {
    let files = scenario.cloud_files();
    // Scenarios are validated before they reach the app.
    let units = crate::mission::settings::units(&scenario).unwrap_or_default();
    if loaded.path.as_ref() == Some(&files) && loaded.units == units {
        return;
    }
    let root = root.map(|r| r.0.clone()).unwrap_or_else(|| PathBuf::from("assets"));
    for f in &files {
        info!("loading cloud {}", f.display());
    }
    *jobs = CloudJobs {
        handles: files.iter().map(|f| server.load::<CloudAsset>(asset_path_for(f, &root))).collect(),
        ..default()
    };
    *loaded = LoadedCloud { path: Some(files), units, cloud: None, grid: None };
    *planning = PlanningScene::default();
    *status = CloudStatus::Loading;
}

/// A load that failed: the reason, once, in the log and the status.
fn failed(status: &mut CloudStatus, msg: String) {
    error!("{msg}");
    *status = CloudStatus::Failed(msg);
}

fn watch_cloud(
    mut loaded: ResMut<LoadedCloud>,
    mut status: ResMut<CloudStatus>,
    mut jobs: ResMut<CloudJobs>,
    wake: Res<TaskWake>,
    assets: Res<Assets<CloudAsset>>,
    mut failures: MessageReader<AssetLoadFailedEvent<CloudAsset>>,
) {
    for f in failures.read() {
        if jobs.handles.iter().any(|h| h.id() == f.id) {
            failed(&mut status, load_failure_message(loaded.path.as_deref().unwrap_or(&[]), &f.error));
            jobs.merge = None;
        }
    }
    if *status != CloudStatus::Loading {
        return;
    }
    if let Some(task) = jobs.merge.as_mut() {
        let Some(result) = check_ready(task) else { return };
        jobs.merge = None;
        match result {
            Ok(cloud) => arrive(&mut loaded, &mut status, Arc::new(cloud), None),
            Err(e) => failed(&mut status, e.to_string()),
        }
        return;
    }
    let parts: Option<Vec<&CloudAsset>> = jobs.handles.iter().map(|h| assets.get(h)).collect();
    let Some(parts) = parts else { return };
    // The scenario's units, where it gives them (the assets hold what the
    // files state).
    let units = loaded.units;
    let in_units = |c: &Arc<PointCloud>| {
        if units.is_empty() { c.clone() } else { Arc::new((**c).clone().with_units(&units)) }
    };
    if let [one] = parts.as_slice() {
        let (cloud, grid) = (in_units(&one.0), one.1.clone());
        arrive(&mut loaded, &mut status, cloud, grid);
        return;
    }
    // Several tiles: check their coordinate systems, merge off the main thread.
    let names: Vec<String> = loaded.path.iter().flatten().map(|p| p.display().to_string()).collect();
    let crs: Vec<Option<crs::Crs>> = parts.iter().map(|a| crs::crs_of_projection(&a.0.projection)).collect();
    if let Err(e) = crs::check_same_crs(&names, &crs) {
        failed(&mut status, e.to_string());
        return;
    }
    let clouds: Vec<Arc<PointCloud>> = parts.iter().map(|a| in_units(&a.0)).collect();
    let done = wake.on_drop();
    jobs.merge = Some(AsyncComputeTaskPool::get().spawn(async move {
        let _done = done;
        tiles::merge(&clouds.iter().map(|c| &**c).collect::<Vec<_>>())
    }));
}

fn arrive(loaded: &mut LoadedCloud, status: &mut CloudStatus, cloud: Arc<PointCloud>, grid: Option<Arc<GridWorld>>) {
    info!("cloud loaded: {} points", cloud.len());
    loaded.cloud = Some(cloud);
    loaded.grid = grid;
    *status = CloudStatus::BuildingScene;
}

/// (Re)build the scene when the cloud arrives or a scene setting changes.
/// A scene setting must hold still this long before the scene is rebuilt
/// (typing or dragging a value rebuilds once, not on every tick).
pub const SCENE_SETTLE: std::time::Duration = std::time::Duration::from_millis(300);

fn request_scene(
    scenario: Res<ActiveScenario>,
    loaded: Res<LoadedCloud>,
    mut planning: ResMut<PlanningScene>,
    mut status: ResMut<CloudStatus>,
    mut jobs: ResMut<CloudJobs>,
    wake: Res<TaskWake>,
    caches: Res<CloudCaches>,
    mut started: MessageWriter<SceneBuildStarted>,
) {
    // Nothing it compares changed and no change waits to settle: the
    // scene key is not rebuilt every frame.
    let waiting = jobs.pending.is_some();
    if !(waiting || scenario.is_changed() || loaded.is_changed() || planning.is_changed() || status.is_changed()) {
        return;
    }
    let Some(cloud) = loaded.cloud.clone() else { return };
    let key = scene_key(&scenario);
    // Built, being built, or failed with these very settings (not retried
    // until they change).
    let failed_here = matches!(*status, CloudStatus::Failed(_));
    let current =
        jobs.scene_options.as_ref() == Some(&key) && (planning.scene.is_some() || jobs.task.is_some() || failed_here);
    if current {
        jobs.pending = None;
        return;
    }
    let now = std::time::Instant::now();
    let first = jobs.scene_options.is_none();
    match &jobs.pending {
        Some((k, since)) if *k == key => {
            if !first && now.duration_since(*since) < SCENE_SETTLE {
                return;
            }
        }
        _ => {
            // The settings changed: nothing built from the old ones stays
            // current (a plan request now waits for the new scene).
            jobs.pending = Some((key.clone(), now));
            jobs.task = None;
            drop_scene(&mut planning, &mut status);
            if !first {
                return;
            }
        }
    }
    jobs.pending = None;
    started.write(SceneBuildStarted);
    let options = key.options(&cloud);
    let filters = key.filters.clone();
    let ground = key.ground.clone();
    jobs.scene_options = Some(key);
    drop_scene(&mut planning, &mut status);
    let done = wake.on_drop();
    let cache_key = (cloud.clone(), jobs.scene_options.clone().expect("set above"));
    let caches = caches.clone();
    jobs.task = Some(AsyncComputeTaskPool::get().spawn(async move {
        let _done = done;
        if let Some(hit) = caches.built(&cache_key) {
            return Ok(hit);
        }
        let planning = if filters.is_empty() { cloud } else { Arc::new(filters.apply(&cloud)?) };
        let scene = Arc::new(build_scene(&planning, &options)?);
        let ground = ground.map(|g| g.build(&scene, &planning).map(Arc::new));
        let built = (scene, planning, ground);
        caches.keep_built(cache_key, built.clone());
        Ok(built)
    }));
}

/// No scene is current (written only if one was, so that change detection
/// sees real changes only).
fn drop_scene(planning: &mut ResMut<PlanningScene>, status: &mut ResMut<CloudStatus>) {
    if planning.scene.is_some() || planning.cloud.is_some() {
        **planning = PlanningScene::default();
    }
    status.set_if_neq(CloudStatus::BuildingScene);
}

fn poll_scene(
    mut jobs: ResMut<CloudJobs>,
    mut planning: ResMut<PlanningScene>,
    mut status: ResMut<CloudStatus>,
    mut ready: MessageWriter<SceneReady>,
) {
    let Some(task) = jobs.task.as_mut() else { return };
    let Some(result) = check_ready(task) else { return };
    jobs.task = None;
    match result {
        Ok((scene, cloud, ground)) => {
            info!(
                "scene ready: {} obstacles, step {:.2} m, safe distance {:.2} m",
                scene.world.mode().name(),
                scene.step,
                scene.safe
            );
            if let Some(Ok(g)) = &ground {
                log_ground(g);
            }
            *planning = PlanningScene { scene: Some(scene), cloud: Some(cloud), ground };
            *status = CloudStatus::Ready;
            ready.write(SceneReady);
        }
        Err(e) => failed(&mut status, format!("cannot build the collision scene: {e}")),
    }
}

fn log_ground(g: &bto_core::world::GroundGrid) {
    info!("{}", crate::report::ground::describe(g));
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn asset_paths_inside_and_outside_the_root() {
        let root = Path::new("/data/assets");
        assert_eq!(asset_path_for(Path::new("clouds/a.laz"), root), "clouds/a.laz");
        assert_eq!(asset_path_for(Path::new("/data/assets/clouds/a.laz"), root), "clouds/a.laz");
        assert_eq!(asset_path_for(Path::new("/tmp/b.ply"), root), "fs://tmp/b.ply");
    }
}
