//! Loading: the scenario's files requested as assets, tiles merged, the
//! cloud handed on.

use std::path::PathBuf;
use std::sync::Arc;

use bevy::asset::AssetLoadFailedEvent;
use bevy::prelude::*;
use bevy::tasks::{AsyncComputeTaskPool, futures::check_ready};

use bto_core::cloud::{PointCloud, crs, tiles};
use bto_core::world::GridWorld;

use super::loader::*;
use super::state::*;
use crate::app::sim::scenario::ActiveScenario;
use crate::app::wake::TaskWake;

pub(super) fn request_cloud(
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

pub(super) fn watch_cloud(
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

pub(super) fn arrive(
    loaded: &mut LoadedCloud,
    status: &mut CloudStatus,
    cloud: Arc<PointCloud>,
    grid: Option<Arc<GridWorld>>,
) {
    info!("cloud loaded: {} points", cloud.len());
    loaded.cloud = Some(cloud);
    loaded.grid = grid;
    *status = CloudStatus::BuildingScene;
}
