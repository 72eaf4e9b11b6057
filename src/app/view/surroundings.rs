//! The rest of a cloud read by corridor, for display: once the corridor's
//! scene is ready (so planning starts first), the whole COPC file is read
//! again at a coarse level of detail (the octree's top levels, within
//! [`DISPLAY_POINTS`]) and drawn around the corridor. Nothing plans or
//! flies on it: the world is the corridor's.

use std::path::PathBuf;
use std::sync::Arc;

use bevy::prelude::*;
use bevy::tasks::{AsyncComputeTaskPool, Task, futures::check_ready};

use bto_core::cloud::copc::read_copc_lod;
use bto_core::cloud::{CloudError, PointCloud};

use crate::app::sets::SimSystems;
use crate::app::sim::cloud::{AssetRoot, LoadedCloud, SceneReady, files_on_disk};
use crate::app::wake::TaskWake;

/// At most this many points of the surroundings are read and drawn (about
/// 100 MB of meshes).
pub const DISPLAY_POINTS: u64 = 6_000_000;

/// The surroundings of the corridor now loaded, once read.
#[derive(Resource, Default)]
pub struct Surroundings {
    /// The coarse copy, without the points inside the corridor (the
    /// loaded cloud draws those at full density).
    pub cloud: Option<Arc<PointCloud>>,
    /// The file and corridor it was read for.
    read_for: Option<(PathBuf, bto_core::cloud::copc::Region)>,
    task: Option<Task<Result<(PointCloud, u32), CloudError>>>,
}

pub struct SurroundingsPlugin;

impl Plugin for SurroundingsPlugin {
    fn build(&self, app: &mut App) {
        app.init_resource::<Surroundings>()
            .add_systems(Update, (request_surroundings, poll_surroundings).chain().in_set(SimSystems::Load));
    }
}

/// One COPC file read by corridor, its scene ready: read its surroundings
/// (not again for the same file and corridor). Anything else: none.
fn request_surroundings(
    mut ready: MessageReader<SceneReady>,
    loaded: Res<LoadedCloud>,
    root: Option<Res<AssetRoot>>,
    wake: Res<TaskWake>,
    mut s: ResMut<Surroundings>,
) {
    if ready.read().count() == 0 {
        return;
    }
    let wanted = match (&loaded.read, loaded.path.as_deref()) {
        (Some(read), Some(one @ [_])) if read.stats.is_some() => {
            files_on_disk(one, root.as_deref()).pop().map(|path| (path, read.region))
        }
        _ => None,
    };
    if s.read_for == wanted {
        return;
    }
    *s = Surroundings { read_for: wanted.clone(), ..default() };
    let Some((path, region)) = wanted else { return };
    let units = loaded.units;
    let done = wake.on_drop();
    s.task = Some(AsyncComputeTaskPool::get().spawn(async move {
        let _done = done;
        let (cloud, _, level) = read_copc_lod(&path, DISPLAY_POINTS, &units, None)?;
        Ok((bto_core::cloud::tiles::keep_by_region(cloud, &region, false), level))
    }));
}

fn poll_surroundings(mut s: ResMut<Surroundings>) {
    let Some(task) = s.task.as_mut() else { return };
    let Some(result) = check_ready(task) else { return };
    s.task = None;
    match result {
        Ok((cloud, level)) => {
            info!("surroundings for display: {} points, octree levels 0-{level}", cloud.len());
            s.cloud = Some(Arc::new(cloud));
        }
        // Only the display lacks them: say so, and go on.
        Err(e) => warn!("cannot read the cloud's surroundings for display: {e}"),
    }
}
