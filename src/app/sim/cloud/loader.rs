//! The cloud loader: LAS/LAZ/PLY decoded with the core readers on Bevy's
//! asset threads (a 2D map as its occupancy grid), with its progress and
//! the failures named by file.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU32, Ordering};
use std::sync::{Arc, Mutex};

use bevy::asset::io::Reader;
use bevy::asset::{AssetLoader, LoadContext};
use bevy::prelude::*;

use bto_core::cloud::{CloudError, PointCloud};
use bto_core::world::GridWorld;

use crate::app::sim::caches::CloudCaches;
use crate::app::wake::TaskWake;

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
        region: None,
    }
}

/// Decodes clouds and maps; reports decoding progress to its app's
/// [`LoadProgress`].
#[derive(TypePath)]
pub struct CloudLoader {
    pub(super) progress: LoadProgress,
    pub(super) wake: TaskWake,
    pub(super) caches: CloudCaches,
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
    pub(super) fn start(&self, name: &str) -> Arc<AtomicU32> {
        let p = Arc::new(AtomicU32::new(0));
        if let Ok(mut m) = self.0.lock() {
            m.insert(name.to_string(), p.clone());
        }
        p
    }
    pub(super) fn finish(&self, name: &str) {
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

/// The file on disk an asset path made by [`asset_path_for`] reads.
pub fn file_on_disk(path: &Path, asset_root: &Path) -> PathBuf {
    if path.is_relative() && !path.starts_with("..") { asset_root.join(path) } else { path.to_path_buf() }
}

/// The files on disk of a scenario's cloud files, under the app's asset
/// root (`assets` when it has none).
pub fn files_on_disk(files: &[PathBuf], root: Option<&AssetRoot>) -> Vec<PathBuf> {
    let root = root.map_or_else(|| PathBuf::from("assets"), |r| r.0.clone());
    files.iter().map(|f| file_on_disk(f, &root)).collect()
}

/// The asset root the app was configured with (for [`asset_path_for`]).
#[derive(Resource, Clone, Debug)]
pub struct AssetRoot(pub PathBuf);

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
