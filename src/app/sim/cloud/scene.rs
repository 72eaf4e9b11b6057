//! The collision scene (and a rover's ground grid), built on the compute
//! pool once its settings settle.

use std::sync::Arc;

use bevy::prelude::*;
use bevy::tasks::{AsyncComputeTaskPool, futures::check_ready};

use bto_core::scene::build_scene;

use super::state::*;
use crate::app::sim::caches::CloudCaches;
use crate::app::sim::scenario::ActiveScenario;
use crate::app::wake::TaskWake;
use crate::mission::settings::{SceneKey, scene_key};

/// (Re)build the scene when the cloud arrives or a scene setting changes.
/// A scene setting must hold still this long before the scene is rebuilt
/// (typing or dragging a value rebuilds once, not on every tick).
pub const SCENE_SETTLE: std::time::Duration = std::time::Duration::from_millis(300);

#[allow(clippy::too_many_arguments)]
pub(super) fn request_scene(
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
    drop_scene(&mut planning, &mut status);
    jobs.task = Some(spawn_build(cloud, key.clone(), caches.clone(), wake.on_drop()));
    jobs.scene_options = Some(key);
}

/// Build the scene of `cloud` with `key`'s settings on the compute pool
/// (or take it from the caches), signalling `done` as it ends.
fn spawn_build(
    cloud: Arc<bto_core::cloud::PointCloud>,
    key: SceneKey,
    caches: CloudCaches,
    done: crate::app::wake::WakeOnDrop,
) -> SceneTask {
    let options = key.options(&cloud);
    let (filters, ground) = (key.filters.clone(), key.ground.clone());
    let cache_key = (cloud.clone(), key);
    AsyncComputeTaskPool::get().spawn(async move {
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
    })
}

/// No scene is current (written only if one was, so that change detection
/// sees real changes only).
pub(super) fn drop_scene(planning: &mut ResMut<PlanningScene>, status: &mut ResMut<CloudStatus>) {
    if planning.scene.is_some() || planning.cloud.is_some() {
        **planning = PlanningScene::default();
    }
    status.set_if_neq(CloudStatus::BuildingScene);
}

pub(super) fn poll_scene(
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

pub(super) fn log_ground(g: &bto_core::world::GroundGrid) {
    info!("{}", crate::report::ground::describe(g));
}
