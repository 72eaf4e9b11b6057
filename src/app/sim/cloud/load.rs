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
use crate::app::sim::caches::CloudCaches;
use crate::app::sim::scenario::ActiveScenario;
use crate::app::wake::TaskWake;
use crate::mission::corridor;
use bto_core::cloud::copc::Region;

/// Ask for the scenario's cloud: the whole files as assets, or, for COPC
/// files (or a scenario's `region`), only the part the mission needs, read
/// from disk on the compute pool. A cloud already loaded (or loading) that
/// still holds the start and goal is kept.
pub(super) fn request_cloud(
    scenario: Res<ActiveScenario>,
    root: Option<Res<AssetRoot>>,
    server: Res<AssetServer>,
    mut facts: Local<Option<FileFacts>>,
    mut l: Loads,
) {
    let files = scenario.cloud_files();
    // Scenarios are validated before they reach the app.
    let units = crate::mission::settings::units(&scenario).unwrap_or_default();
    let on_disk = files_on_disk(&files, root.as_deref());
    let asked = (scenario.region, scenario.corridor_width);
    let (start, goal) = (scenario.start_point(), scenario.goal_point());
    let regions = if scenario.is_map2d() {
        vec![None]
    } else {
        // The files' headers are read once for these files and units, not
        // at every move of the start or goal. A file that cannot be looked
        // at is loaded as an asset, which says why.
        if facts.as_ref().is_none_or(|f| f.files != on_disk || f.units != units) {
            let copc = corridor::copc_files(&on_disk, &units).ok().flatten();
            *facts = Some(FileFacts { files: on_disk.clone(), units, copc });
        }
        let copc = facts.as_ref().and_then(|f| f.copc.as_ref());
        corridor::regions_for(copc, &start, &goal, asked.0, asked.1.map(|w| w / 2.0)).unwrap_or_else(|_| vec![None])
    };
    let same_files = l.loaded.path.as_ref() == Some(&files) && l.loaded.units == units;
    if same_files {
        let holds = |r: &Region| r.contains(start.x, start.y) && r.contains(goal.x, goal.y);
        match (&l.loaded.read, &regions[0]) {
            (None, None) => return,
            (Some(r), Some(_)) if r.asked == asked && holds(&r.region) => return,
            _ => {}
        }
    }
    if let Some(region) = regions[0] {
        let read =
            RegionRead { region, asked, wider: regions.get(1).copied().flatten(), stats: None, widened_from: vec![] };
        spawn_region_read(files, on_disk, units, read, &mut l);
        return;
    }
    for f in &files {
        info!("loading cloud {}", f.display());
    }
    let root = root.map_or_else(|| PathBuf::from("assets"), |r| r.0.clone());
    *l.jobs = CloudJobs {
        handles: files.iter().map(|f| server.load::<CloudAsset>(asset_path_for(f, &root))).collect(),
        ..default()
    };
    *l.loaded = LoadedCloud { path: Some(files), units, cloud: None, grid: None, read: None };
    *l.planning = PlanningScene::default();
    *l.status = CloudStatus::Loading;
}

/// What the cloud's files say about reading them by corridor.
pub(super) struct FileFacts {
    files: Vec<PathBuf>,
    units: bto_core::cloud::UnitsOverride,
    copc: Option<corridor::CopcFiles>,
}

/// What starting a load writes, and the progress and wake it reports to.
#[derive(bevy::ecs::system::SystemParam)]
pub(super) struct Loads<'w> {
    caches: Res<'w, CloudCaches>,
    loaded: ResMut<'w, LoadedCloud>,
    planning: ResMut<'w, PlanningScene>,
    status: ResMut<'w, CloudStatus>,
    jobs: ResMut<'w, CloudJobs>,
    progress: Res<'w, LoadProgress>,
    wake: Res<'w, TaskWake>,
}

/// Read `read.region` of the files on the compute pool.
fn spawn_region_read(
    files: Vec<PathBuf>,
    on_disk: Vec<PathBuf>,
    units: bto_core::cloud::UnitsOverride,
    read: RegionRead,
    l: &mut Loads<'_>,
) {
    let name = files.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(" + ");
    info!("loading {} of cloud {name}", read.region);
    let (progress, done, region) = (l.progress.clone(), l.wake.on_drop(), read.region);
    let (task_units, caches) = (units, l.caches.clone());
    let task = AsyncComputeTaskPool::get().spawn(async move {
        let _done = done;
        // A campaign's runs (and a suite's scenarios) on one corridor read it once.
        let key = CloudCaches::region_key(&on_disk, &region, &task_units);
        if let Some((cloud, copc)) = caches.region_read(&key) {
            return Ok(RegionLoaded { cloud, copc });
        }
        let fraction = progress.start(&name);
        let report = |f: f64| fraction.store((f.clamp(0.0, 1.0) * 1000.0) as u32, std::sync::atomic::Ordering::Relaxed);
        let r = tiles::load_tiles_in(&on_disk, Some(&region), &task_units, Some(&report));
        progress.finish(&name);
        let t = r?;
        for n in &t.notes {
            info!("{n}");
        }
        let loaded = RegionLoaded { cloud: Arc::new(t.cloud), copc: t.copc };
        caches.keep_region_read(key, (loaded.cloud.clone(), loaded.copc));
        Ok(loaded)
    });
    *l.jobs = CloudJobs { region_read: Some(task), ..default() };
    *l.loaded = LoadedCloud { path: Some(files), units, cloud: None, grid: None, read: Some(read) };
    *l.planning = PlanningScene::default();
    *l.status = CloudStatus::Loading;
}

/// No path inside the corridor: read the wider one (the planner plans again
/// when its scene is ready).
pub(super) fn widen_corridor(
    mut asks: MessageReader<WidenCorridor>,
    scenario: Res<ActiveScenario>,
    root: Option<Res<AssetRoot>>,
    mut l: Loads,
) {
    if asks.read().count() == 0 {
        return;
    }
    let Some(read) = l.loaded.read.clone() else { return };
    let Some(wider) = read.wider else { return };
    let files = scenario.cloud_files();
    let on_disk = files_on_disk(&files, root.as_deref());
    let mut widened_from = read.widened_from.clone();
    widened_from.push(read.region);
    info!("no path inside the corridor {}: widening it to {wider}", read.region);
    let next = RegionRead { region: wider, wider: None, stats: None, widened_from, ..read };
    let units = l.loaded.units;
    spawn_region_read(files, on_disk, units, next, &mut l);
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
    if let Some(task) = jobs.region_read.as_mut() {
        let Some(result) = check_ready(task) else { return };
        jobs.region_read = None;
        match result {
            Ok(t) => {
                if let Some(r) = loaded.read.as_mut() {
                    r.stats = t.copc;
                }
                if let Some(r) = loaded.read.as_ref() {
                    r.notes().iter().for_each(|n| info!("{n}"));
                }
                arrive(&mut loaded, &mut status, t.cloud, None);
            }
            Err(e) => failed(&mut status, e.to_string()),
        }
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
