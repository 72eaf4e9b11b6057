//! What apps that run one after another may share: the clouds decoded and
//! the scenes built last. A campaign's runs (each a fresh app) and a
//! suite's scenarios on the same tile decode and build them once. The
//! headless runner owns one [`CloudCaches`] and hands it to every app it
//! makes (its jobs share it); an app made alone gets its own. The same
//! bytes decode to the same cloud and building is deterministic, so a hit
//! changes nothing but the time.

use std::sync::{Arc, Mutex};

use bevy::prelude::*;

use bto_core::cloud::PointCloud;
use bto_core::scene::Scene;
use bto_core::world::GroundGrid;
use bto_core::world::ground::GroundError;

use crate::mission::settings::SceneKey;

/// How many decoded clouds are kept, and at most how many points in all (a
/// city's scans leave memory once the runs move on).
const DECODED_KEPT: usize = 4;
const DECODED_POINTS: usize = 20_000_000;
/// How many scenes are kept, and from clouds of at most how many points.
const SCENES_KEPT: usize = 2;
const SCENE_CACHE_POINTS: usize = 20_000_000;

/// A decoded file: its name, length and a hash of its bytes.
pub type DecodedKey = (String, usize, u64);
/// A scene: the very cloud it was built from (held, so that it stays the
/// same) and its settings.
pub type SceneCacheKey = (Arc<PointCloud>, SceneKey);
/// A rover's ground grid, if the scene has one.
pub type GroundResult = Option<Result<Arc<GroundGrid>, GroundError>>;
/// What a scene build gives: the scene, the (filtered) cloud it plans on,
/// the ground grid.
pub type BuiltScene = (Arc<Scene>, Arc<PointCloud>, GroundResult);

/// Entries kept in order of use, the last used last.
type Kept<K, V> = Arc<Mutex<Vec<(K, V)>>>;

/// A cloud read by region, and what its COPC reads decoded.
pub type RegionCloud = (Arc<PointCloud>, Option<bto_core::cloud::copc::CopcStats>);

/// The shared caches (cheap to clone: one allocation behind).
#[derive(Resource, Clone, Default)]
pub struct CloudCaches {
    decoded: Kept<DecodedKey, Arc<PointCloud>>,
    /// Clouds read by region from files on disk (COPC corridors).
    regions: Kept<DecodedKey, RegionCloud>,
    built: Kept<SceneCacheKey, BuiltScene>,
}

impl std::fmt::Debug for CloudCaches {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let decoded = self.decoded.lock().map_or(0, |v| v.len());
        let built = self.built.lock().map_or(0, |v| v.len());
        f.debug_struct("CloudCaches").field("decoded", &decoded).field("built", &built).finish()
    }
}

impl CloudCaches {
    pub fn key(name: &str, bytes: &[u8]) -> DecodedKey {
        use std::hash::{Hash, Hasher};
        let mut h = std::collections::hash_map::DefaultHasher::new();
        bytes.hash(&mut h);
        (name.to_string(), bytes.len(), h.finish())
    }

    /// A decoded cloud, moved to the back (the last to go).
    pub fn decoded(&self, key: &DecodedKey) -> Option<Arc<PointCloud>> {
        take(&self.decoded, key)
    }

    pub fn keep_decoded(&self, key: DecodedKey, cloud: Arc<PointCloud>) {
        keep(&self.decoded, key, cloud, |c| c.len());
    }

    /// The key of a region read: the files (names, lengths and times
    /// changed), the region and the units asked for.
    pub fn region_key(
        files: &[std::path::PathBuf],
        region: &impl std::fmt::Debug,
        units: &impl std::fmt::Debug,
    ) -> DecodedKey {
        use std::hash::{Hash, Hasher};
        let mut h = std::collections::hash_map::DefaultHasher::new();
        let mut len = 0usize;
        for f in files {
            let m = std::fs::metadata(f).ok();
            len += m.as_ref().map_or(0, |m| m.len() as usize);
            m.and_then(|m| m.modified().ok()).hash(&mut h);
        }
        format!("{region:?} {units:?}").hash(&mut h);
        let names = files.iter().map(|f| f.display().to_string()).collect::<Vec<_>>().join(" + ");
        (names, len, h.finish())
    }

    /// A cloud read by region, moved to the back.
    pub fn region_read(&self, key: &DecodedKey) -> Option<RegionCloud> {
        take(&self.regions, key)
    }

    pub fn keep_region_read(&self, key: DecodedKey, read: RegionCloud) {
        keep(&self.regions, key, read, |r| r.0.len());
    }

    fn same(a: &SceneCacheKey, b: &SceneCacheKey) -> bool {
        Arc::ptr_eq(&a.0, &b.0) && a.1 == b.1
    }

    pub fn built(&self, key: &SceneCacheKey) -> Option<BuiltScene> {
        let kept = self.built.lock().ok()?;
        kept.iter().find(|(k, _)| Self::same(k, key)).map(|(_, b)| b.clone())
    }

    pub fn keep_built(&self, key: SceneCacheKey, built: BuiltScene) {
        if key.0.len() > SCENE_CACHE_POINTS {
            return;
        }
        let Ok(mut kept) = self.built.lock() else { return };
        kept.retain(|(k, _)| !Self::same(k, &key));
        while kept.len() >= SCENES_KEPT {
            kept.remove(0);
        }
        kept.push((key, built));
    }
}

/// The entry for `key`, moved to the back (the last to go).
fn take<K: PartialEq, V: Clone>(kept: &Kept<K, V>, key: &K) -> Option<V> {
    let mut kept = kept.lock().ok()?;
    let i = kept.iter().position(|(k, _)| k == key)?;
    let hit = kept.remove(i);
    let v = hit.1.clone();
    kept.push(hit);
    Some(v)
}

/// Keep `v` under `key`, dropping the oldest entries beyond
/// [`DECODED_KEPT`] entries or [`DECODED_POINTS`] points in all (`points`
/// counts an entry's).
fn keep<K: PartialEq, V>(kept: &Kept<K, V>, key: K, v: V, points: impl Fn(&V) -> usize) {
    let Ok(mut kept) = kept.lock() else { return };
    kept.retain(|(k, _)| *k != key);
    if points(&v) > DECODED_POINTS {
        return;
    }
    while kept.len() >= DECODED_KEPT || kept.iter().map(|(_, c)| points(c)).sum::<usize>() + points(&v) > DECODED_POINTS
    {
        kept.remove(0);
    }
    kept.push((key, v));
}
