//! Filters users need before planning. Each returns a new cloud and keeps
//! the attributes of the points it keeps.

use super::point_cloud::{CloudError, PointCloud};
use crate::geom::Aabb;
use crate::kd::KdIndex;

fn retain(cloud: &PointCloud, keep: &[bool]) -> PointCloud {
    let points = cloud.points.iter().zip(keep).filter(|(_, k)| **k).map(|(p, _)| *p).collect();
    let mut attributes = cloud.attributes.clone();
    attributes.retain_indices(keep);
    PointCloud::like(cloud, points, attributes)
}

/// Keep the points inside `bounds` (local frame).
pub fn crop(cloud: &PointCloud, bounds: &Aabb) -> PointCloud {
    let keep: Vec<bool> = cloud
        .points
        .iter()
        .map(|p| bounds.contains(&crate::geom::Point::new(p[0] as f64, p[1] as f64, p[2] as f64)))
        .collect();
    retain(cloud, &keep)
}

/// Drop the points of the given classes (e.g. 7 and 18, noise).
pub fn drop_classes(cloud: &PointCloud, classes: &[u8]) -> PointCloud {
    match &cloud.attributes.classification {
        None => cloud.clone(),
        Some(c) => {
            let keep: Vec<bool> = c.iter().map(|k| !classes.contains(k)).collect();
            retain(cloud, &keep)
        }
    }
}

/// Voxel-grid downsample: one point (the first) per `size`-metre voxel.
pub fn voxel_downsample(cloud: &PointCloud, size: f64) -> Result<PointCloud, CloudError> {
    if !(size.is_finite() && size > 0.0) {
        return Err(CloudError::BadFilter(format!("voxel size must be positive, got {size}")));
    }
    let key = |p: &[f32; 3]| {
        let k = |v: f32| ((v as f64 / size).floor() as i64 + (1 << 20)) as u64 & ((1 << 21) - 1);
        (k(p[0]) << 42) | (k(p[1]) << 21) | k(p[2])
    };
    let mut order: Vec<(u64, u32)> = cloud.points.iter().enumerate().map(|(i, p)| (key(p), i as u32)).collect();
    order.sort_unstable();
    let mut keep = vec![false; cloud.len()];
    let mut last = None;
    for (k, i) in order {
        if last != Some(k) {
            keep[i as usize] = true;
            last = Some(k);
        }
    }
    Ok(retain(cloud, &keep))
}

/// Statistical outlier removal: drop points whose mean distance to their
/// `k` nearest neighbours exceeds the global mean by `std_mul` deviations.
pub fn remove_outliers(cloud: &PointCloud, index: &KdIndex, k: usize, std_mul: f64) -> Result<PointCloud, CloudError> {
    if k == 0 || !(std_mul.is_finite() && std_mul > 0.0) {
        return Err(CloudError::BadFilter(format!(
            "outlier removal needs k ≥ 1 and a positive factor, got k = {k}, {std_mul}"
        )));
    }
    let means: Vec<f64> = cloud
        .points
        .iter()
        .map(|p| {
            let d = index.knn_distances(p, k + 1);
            d.iter().skip(1).sum::<f64>() / (d.len().saturating_sub(1)).max(1) as f64
        })
        .collect();
    let n = means.len().max(1) as f64;
    let mu = means.iter().sum::<f64>() / n;
    let sd = (means.iter().map(|m| (m - mu).powi(2)).sum::<f64>() / n).sqrt();
    let keep: Vec<bool> = means.iter().map(|m| *m <= mu + std_mul * sd).collect();
    Ok(retain(cloud, &keep))
}
