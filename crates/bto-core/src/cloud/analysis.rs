//! Density analysis (paper §4): k-NN distance statistics on a sample of the
//! cloud → suggested step size and safe distance.

use serde::Serialize;

use super::point_cloud::PointCloud;
use crate::kd::KdIndex;

#[derive(Debug, Clone, Serialize)]
pub struct HistogramBin {
    pub lo: f64,
    pub hi: f64,
    pub count: usize,
}

#[derive(Debug, Clone, Serialize)]
pub struct DensityReport {
    pub sample_size: usize,
    pub k: usize,
    /// Mean and standard deviation of the k-th nearest-neighbour distance.
    pub mean: f64,
    pub std: f64,
    pub min: f64,
    pub max: f64,
    pub histogram: Vec<HistogramBin>,
    /// `mean + 3·std + vehicle_radius`.
    pub safe_distance: f64,
    /// `2·(mean + 3·std)`.
    pub step: f64,
    pub vehicle_radius: f64,
}

/// Smallest bound (m) of a bounded k-NN query in the analysis (duplicates
/// give zero distances; a zero bound would never find k neighbours).
const MIN_GUESS: f64 = 1e-3;

/// Analyse ~1 % of the points (at least 2 000 when the cloud has them, at
/// most 100 000), evenly strided so the result needs no RNG. For each, the
/// distance to its k-th nearest neighbour (itself excluded) — the original
/// uses k = 3.
pub fn analyze_density(cloud: &PointCloud, index: &KdIndex, k: usize, vehicle_radius: f64) -> DensityReport {
    let n = cloud.len();
    let k = k.max(1);
    let sample = (n / 100).max(2000.min(n)).clamp(1, 100_000);
    let stride = (n / sample).max(1);
    let samples = n.div_ceil(stride);
    let mut d: Vec<f64> = crate::par::map_ranges(samples, 5_000, |r| {
        // Each query is first bounded at twice the previous sample's
        // distance (neighbouring samples see similar densities; a bounded
        // query skips most of the tree), and repeated unbounded when fewer
        // than k + 1 points lie that close: the distances are exact either way.
        let mut guess = f64::INFINITY;
        r.filter_map(|s| {
            let p = &cloud.points[s * stride];
            let mut near = if guess.is_finite() { index.knn_distances_within(p, k + 1, guess) } else { Vec::new() };
            if near.len() <= k {
                near = index.knn_distances(p, k + 1);
            }
            let d = near.get(k).copied()?;
            guess = (2.0 * d).max(MIN_GUESS);
            Some(d)
        })
        .collect::<Vec<f64>>()
    })
    .concat();
    d.sort_by(f64::total_cmp);
    let m = d.len().max(1) as f64;
    let mean = d.iter().sum::<f64>() / m;
    let std = (d.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / m).sqrt();
    let (min, max) = (d.first().copied().unwrap_or(0.0), d.last().copied().unwrap_or(0.0));
    let bins = 20;
    let hi = (mean + 5.0 * std).min(max).max(min + 1e-9);
    let width = (hi - min) / bins as f64;
    let mut histogram: Vec<HistogramBin> = (0..bins)
        .map(|b| HistogramBin { lo: min + b as f64 * width, hi: min + (b + 1) as f64 * width, count: 0 })
        .collect();
    for &x in &d {
        let b = (((x - min) / width) as usize).min(bins - 1);
        histogram[b].count += 1;
    }
    let base = mean + 3.0 * std;
    DensityReport {
        sample_size: d.len(),
        k,
        mean,
        std,
        min,
        max,
        histogram,
        safe_distance: base + vehicle_radius,
        step: 2.0 * base,
        vehicle_radius,
    }
}
