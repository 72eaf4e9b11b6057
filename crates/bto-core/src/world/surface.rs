//! 2.5D surface model of a cloud and the solid-column obstacle layer.
//!
//! Airborne LiDAR samples roofs densely, facades barely and interiors never,
//! so the point model alone lets a path fly through a building under its
//! roof. The surface model recovers, per grid cell, the ground height (DTM)
//! and the top surface (DSM); cells whose top is a roof become solid columns
//! from the ground up to the roof plus the safe distance. The same grid also
//! carries the terrain floor: no path goes below ground + safe distance.

use serde::Serialize;

use crate::cloud::PointCloud;
use crate::geom::Point;

/// ASPRS classes used here.
pub const CLASS_GROUND: u8 = 2;
pub const CLASS_BUILDING: u8 = 6;
pub const CLASS_BRIDGE: u8 = 17;
/// AHN's bridge-deck code (the Dutch extension seen in the Delft files).
pub const CLASS_BRIDGE_NL: u8 = 26;

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SurfaceError {
    #[error("invalid surface-model setting: {0}")]
    BadSetting(String),
}

/// How roofs are found.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum RoofSource {
    /// Building class 6 of a classified file.
    Classification,
    /// Height above ground over a threshold (trees and bridges become solid
    /// too: conservative).
    HeightAboveGround,
}

#[derive(Debug, Clone)]
pub struct SurfaceParams {
    /// Cell size in metres.
    pub resolution: f64,
    /// Unclassified clouds: cells higher than this above the ground are roofs.
    pub height_threshold: f64,
    /// Unclassified clouds: the ground filter's window (largest building
    /// footprint half-width it removes), metres.
    pub ground_window: f64,
}

impl SurfaceParams {
    pub fn for_safe_distance(safe: f64) -> Self {
        Self { resolution: (safe / 2.0).max(0.1), height_threshold: 2.5, ground_window: 40.0 }
    }

    pub fn validate(&self) -> Result<(), SurfaceError> {
        let ok = |v: f64| v.is_finite() && v > 0.0;
        if !ok(self.resolution) {
            return Err(SurfaceError::BadSetting(format!(
                "resolution must be a positive number of metres, got {}",
                self.resolution
            )));
        }
        if !ok(self.height_threshold) {
            return Err(SurfaceError::BadSetting(format!(
                "height threshold must be a positive number of metres, got {}",
                self.height_threshold
            )));
        }
        if !ok(self.ground_window) {
            return Err(SurfaceError::BadSetting(format!(
                "ground window must be positive, got {}",
                self.ground_window
            )));
        }
        Ok(())
    }
}

/// The per-cell surface model, in the cloud's local frame.
#[derive(Debug, Clone)]
pub struct SurfaceModel {
    pub origin: [f64; 2],
    pub cell: f64,
    pub nx: usize,
    pub ny: usize,
    /// Ground height (DTM), filled everywhere.
    pub ground: Vec<f32>,
    /// Highest point (DSM); NaN where a cell holds no point.
    pub top: Vec<f32>,
    /// Roof height where the cell is a roof, NaN elsewhere.
    pub roof: Vec<f32>,
    pub roof_source: RoofSource,
}

fn robust_ground_from_min(minz: &[f32], nx: usize, ny: usize, r: usize, dh: f32) -> Vec<f32> {
    // Morphological opening (erosion then dilation) of the per-cell minimum:
    // removes anything narrower than the window (buildings, trees); cells
    // close to the opened surface keep their own minimum (slope-preserving).
    let eroded = window_filter(minz, nx, ny, r, f32::min);
    let opened = window_filter(&eroded, nx, ny, r, f32::max);
    minz.iter()
        .zip(&opened)
        .map(|(&m, &o)| {
            if m.is_nan() {
                o
            } else if m - o <= dh {
                m
            } else {
                o
            }
        })
        .collect()
}

/// Separable square-window filter ignoring NaN (NaN where the window is empty).
fn window_filter(v: &[f32], nx: usize, ny: usize, r: usize, op: fn(f32, f32) -> f32) -> Vec<f32> {
    let pass = |src: &[f32], along_x: bool| -> Vec<f32> {
        let mut out = vec![f32::NAN; src.len()];
        let (n_outer, n_inner) = if along_x { (ny, nx) } else { (nx, ny) };
        let idx = |o: usize, i: usize| if along_x { o * nx + i } else { i * nx + o };
        for o in 0..n_outer {
            for i in 0..n_inner {
                let lo = i.saturating_sub(r);
                let hi = (i + r).min(n_inner - 1);
                let mut acc = f32::NAN;
                for k in lo..=hi {
                    let x = src[idx(o, k)];
                    if !x.is_nan() {
                        acc = if acc.is_nan() { x } else { op(acc, x) };
                    }
                }
                out[idx(o, i)] = acc;
            }
        }
        out
    };
    pass(&pass(v, true), false)
}

/// Fill NaN cells from their nearest filled neighbours (breadth-first).
fn fill_holes(v: &mut [f32], nx: usize, ny: usize) {
    let mut queue: std::collections::VecDeque<usize> = (0..v.len()).filter(|&i| !v[i].is_nan()).collect();
    if queue.is_empty() {
        v.iter_mut().for_each(|x| *x = 0.0);
        return;
    }
    while let Some(i) = queue.pop_front() {
        let (x, y) = (i % nx, i / nx);
        let mut push = |j: usize| {
            if v[j].is_nan() {
                v[j] = v[i];
                queue.push_back(j);
            }
        };
        if x > 0 {
            push(i - 1);
        }
        if x + 1 < nx {
            push(i + 1);
        }
        if y > 0 {
            push(i - nx);
        }
        if y + 1 < ny {
            push(i + nx);
        }
    }
}

impl SurfaceModel {
    /// Build from a cloud. Noise should be filtered out first.
    pub fn build(cloud: &PointCloud, params: &SurfaceParams) -> Result<Self, SurfaceError> {
        params.validate()?;
        let b = cloud.local_bounds();
        let cell = params.resolution;
        let nx = (((b.max[0] - b.min[0]) / cell).floor() as usize + 1).max(1);
        let ny = (((b.max[1] - b.min[1]) / cell).floor() as usize + 1).max(1);
        if nx.saturating_mul(ny) > 200_000_000 {
            return Err(SurfaceError::BadSetting(format!(
                "resolution {cell} m gives a {nx} x {ny} grid; use a coarser resolution"
            )));
        }
        let origin = [b.min[0], b.min[1]];
        let n = nx * ny;
        let class = cloud.attributes.classification.as_deref();
        let classified = class.is_some_and(|c| c.iter().any(|&k| k == CLASS_GROUND || k == CLASS_BUILDING));
        // Points lie inside the bounds, so the offsets are ≥ 0 and a
        // truncating cast is the floor (`f64::floor` is a libm call on
        // baseline x86-64); the cast saturates, the `min` clamps the edge.
        let (ox, oy) = (origin[0], origin[1]);
        let idx = |p: &[f32; 3]| {
            let cx = (((p[0] as f64 - ox) / cell) as usize).min(nx - 1);
            let cy = (((p[1] as f64 - oy) / cell) as usize).min(ny - 1);
            cy * nx + cx
        };
        let upd = |slot: &mut f32, z: f32, op: fn(f32, f32) -> f32| {
            *slot = if slot.is_nan() { z } else { op(*slot, z) };
        };
        // One 16-byte record per cell (top, lowest, lowest ground, highest
        // building point): one cache miss per point instead of four.
        // Serial on purpose: per-thread layers cost 16 bytes per cell and
        // thread (32 MB per thread at 2 M cells), which broke the 40 bytes
        // per point budget on 10 M-point clouds for 0.1-0.2 s.
        const TOP: usize = 0;
        const MIN: usize = 1;
        const GROUND: usize = 2;
        const ROOF: usize = 3;
        let mut cells = vec![[f32::NAN; 4]; n];
        for (i, p) in cloud.points.iter().enumerate() {
            let c = &mut cells[idx(p)];
            upd(&mut c[TOP], p[2], f32::max);
            upd(&mut c[MIN], p[2], f32::min);
            if let Some(cl) = class {
                if cl[i] == CLASS_GROUND {
                    upd(&mut c[GROUND], p[2], f32::min);
                }
                if classified && cl[i] == CLASS_BUILDING {
                    upd(&mut c[ROOF], p[2], f32::max);
                }
            }
        }
        let column = |k: usize| cells.iter().map(|c| c[k]).collect::<Vec<f32>>();
        let (top, minz, ground_min, mut roof) = (column(TOP), column(MIN), column(GROUND), column(ROOF));
        drop(cells);
        let has_ground_class = ground_min.iter().filter(|g| !g.is_nan()).count() * 100 >= n.max(1);
        let mut ground = if has_ground_class {
            ground_min
        } else {
            let r = ((params.ground_window / 2.0) / cell).ceil() as usize;
            robust_ground_from_min(&minz, nx, ny, r.max(1), (0.5 + 0.3 * cell) as f32)
        };
        fill_holes(&mut ground, nx, ny);
        let roof_source = if classified {
            RoofSource::Classification
        } else {
            for c in 0..n {
                if !top[c].is_nan() && (top[c] - ground[c]) as f64 > params.height_threshold {
                    roof[c] = top[c];
                }
            }
            RoofSource::HeightAboveGround
        };
        Ok(Self { origin, cell, nx, ny, ground, top, roof, roof_source })
    }

    /// The height a ray meets at `(x, y)`: the highest point of the cell,
    /// or the ground where the cell holds no point.
    pub fn surface_at(&self, x: f64, y: f64) -> Option<f64> {
        let c = self.cell_of(x, y)?;
        let t = self.top[c];
        Some(if t.is_nan() { self.ground[c] as f64 } else { t as f64 })
    }

    /// Where a ray (local frame) first meets the surface (highest points,
    /// ground elsewhere), marching a quarter cell at a time up to
    /// `max_dist`; `None` if it leaves the grid without meeting it. A click
    /// on the cloud becomes the surface point under the cursor.
    pub fn ray_hit(&self, origin: &Point, dir: &Point, max_dist: f64) -> Option<Point> {
        let n = dir.norm();
        if !(n > 0.0 && n.is_finite() && max_dist.is_finite()) {
            return None;
        }
        let d = dir / n;
        let step = self.cell / 4.0;
        let mut t = 0.0;
        let mut prev: Option<(f64, f64)> = None; // (t, height above surface)
        let mut entered = false;
        while t <= max_dist {
            let p = origin + d * t;
            match self.surface_at(p.x, p.y) {
                Some(h) => {
                    entered = true;
                    let above = p.z - h;
                    if above <= 0.0 {
                        // Between the last sample above and this one below.
                        let t_hit = match prev {
                            Some((t0, a0)) if a0 > 0.0 => t0 + (t - t0) * a0 / (a0 - above),
                            _ => t,
                        };
                        let q = origin + d * t_hit;
                        return Some(Point::new(q.x, q.y, self.surface_at(q.x, q.y).unwrap_or(h)));
                    }
                    prev = Some((t, above));
                }
                None if entered => return None,
                None => prev = None,
            }
            t += step;
        }
        None
    }

    pub fn cell_of(&self, x: f64, y: f64) -> Option<usize> {
        let cx = ((x - self.origin[0]) / self.cell).floor();
        let cy = ((y - self.origin[1]) / self.cell).floor();
        if cx < 0.0 || cy < 0.0 || cx >= self.nx as f64 || cy >= self.ny as f64 {
            return None;
        }
        Some(cy as usize * self.nx + cx as usize)
    }

    /// Ground height at `(x, y)` (nearest cell, clamped to the grid).
    pub fn ground_at(&self, x: f64, y: f64) -> f64 {
        let cx = (((x - self.origin[0]) / self.cell).floor().max(0.0) as usize).min(self.nx - 1);
        let cy = (((y - self.origin[1]) / self.cell).floor().max(0.0) as usize).min(self.ny - 1);
        self.ground[cy * self.nx + cx] as f64
    }

    /// Fraction of cells that are roofs.
    pub fn roof_fraction(&self) -> f64 {
        self.roof.iter().filter(|r| !r.is_nan()).count() as f64 / self.roof.len() as f64
    }

    /// Fraction of the points that lie within `band` metres of their cell's
    /// top: near 1 for airborne scans (roofs and ground, no facades).
    pub fn top_surface_fraction(&self, cloud: &PointCloud, band: f32) -> f64 {
        let near: usize = crate::par::map_ranges(cloud.len(), 1 << 20, |r| {
            cloud.points[r]
                .iter()
                .filter(|p| self.cell_of(p[0] as f64, p[1] as f64).is_some_and(|c| self.top[c] - p[2] <= band))
                .count()
        })
        .into_iter()
        .sum();
        near as f64 / cloud.len().max(1) as f64
    }
}

/// Column tops: a position `(x, y, z)` is blocked when `z < top(cell)`.
/// Every cell carries at least the terrain floor (ground + safe distance);
/// solid cells carry roof + safe distance, dilated horizontally by the safe
/// distance so that facades keep their clearance too.
#[derive(Debug, Clone)]
pub struct ColumnGrid {
    pub origin: [f64; 2],
    pub cell: f64,
    pub nx: usize,
    pub ny: usize,
    pub tops: Vec<f32>,
    /// Cells whose top comes from a solid roof (for drawing).
    pub solid: Vec<bool>,
}

impl ColumnGrid {
    /// `solid = false`: terrain floor only (point obstacle mode).
    pub fn new(model: &SurfaceModel, safe: f64, solid: bool) -> Self {
        let (nx, ny) = (model.nx, model.ny);
        let mut tops: Vec<f32> = model.ground.iter().map(|g| g + safe as f32).collect();
        let mut is_solid = vec![false; nx * ny];
        if solid {
            let r = (safe / model.cell).ceil() as usize;
            let dilated = window_filter(&model.roof, nx, ny, r, f32::max);
            for c in 0..nx * ny {
                if !dilated[c].is_nan() {
                    let t = dilated[c] + safe as f32;
                    if t > tops[c] {
                        tops[c] = t;
                        is_solid[c] = true;
                    }
                }
            }
        }
        Self { origin: model.origin, cell: model.cell, nx, ny, tops, solid: is_solid }
    }

    fn top(&self, cx: i64, cy: i64) -> f32 {
        let cx = cx.clamp(0, self.nx as i64 - 1) as usize;
        let cy = cy.clamp(0, self.ny as i64 - 1) as usize;
        self.tops[cy * self.nx + cx]
    }

    pub fn top_at(&self, x: f64, y: f64) -> f64 {
        self.top(((x - self.origin[0]) / self.cell).floor() as i64, ((y - self.origin[1]) / self.cell).floor() as i64)
            as f64
    }

    pub fn is_free(&self, p: &Point) -> bool {
        p.z >= self.top_at(p.x, p.y)
    }

    /// Exact: walks every cell the segment's footprint crosses and compares
    /// the segment's lowest height inside the cell with the column top.
    pub fn first_hit(&self, a: &Point, b: &Point) -> Option<f64> {
        let to_cell = |p: &Point| [(p.x - self.origin[0]) / self.cell, (p.y - self.origin[1]) / self.cell];
        let dz = b.z - a.z;
        super::traverse::traverse(to_cell(a), to_cell(b), |cx, cy, t0, t1| {
            let top = self.top(cx, cy) as f64;
            let z0 = a.z + dz * t0;
            let z1 = a.z + dz * t1;
            if z0 < top {
                Some(t0)
            } else if z1 < top {
                Some(t0 + (t1 - t0) * (z0 - top) / (z0 - z1))
            } else {
                None
            }
        })
    }

    /// Fraction of the area that is solid.
    pub fn solid_fraction(&self) -> f64 {
        self.solid.iter().filter(|s| **s).count() as f64 / self.solid.len().max(1) as f64
    }

    /// The solid layer as a triangle mesh of extruded cell footprints (local
    /// frame, Z up): positions and triangle indices. Only the outer faces
    /// between a solid cell and a lower neighbour are emitted.
    pub fn solid_mesh(&self) -> (Vec<[f32; 3]>, Vec<u32>) {
        let mut pos = Vec::new();
        let mut idx = Vec::new();
        let c = self.cell as f32;
        let (ox, oy) = (self.origin[0] as f32, self.origin[1] as f32);
        let mut quad = |p: [[f32; 3]; 4]| {
            let base = pos.len() as u32;
            pos.extend_from_slice(&p);
            idx.extend_from_slice(&[base, base + 1, base + 2, base, base + 2, base + 3]);
        };
        for cy in 0..self.ny {
            for cx in 0..self.nx {
                let i = cy * self.nx + cx;
                if !self.solid[i] {
                    continue;
                }
                let top = self.tops[i];
                let (x0, y0) = (ox + cx as f32 * c, oy + cy as f32 * c);
                let (x1, y1) = (x0 + c, y0 + c);
                quad([[x0, y0, top], [x1, y0, top], [x1, y1, top], [x0, y1, top]]);
                let neighbours = [
                    (cx as i64 - 1, cy as i64),
                    (cx as i64 + 1, cy as i64),
                    (cx as i64, cy as i64 - 1),
                    (cx as i64, cy as i64 + 1),
                ];
                for (k, (nx_, ny_)) in neighbours.into_iter().enumerate() {
                    let inside = nx_ >= 0 && ny_ >= 0 && (nx_ as usize) < self.nx && (ny_ as usize) < self.ny;
                    let low = if inside { self.tops[ny_ as usize * self.nx + nx_ as usize] } else { f32::NEG_INFINITY };
                    if low >= top {
                        continue;
                    }
                    let bottom = if inside { low } else { top - 1.0 };
                    let face = match k {
                        0 => [[x0, y1, bottom], [x0, y0, bottom], [x0, y0, top], [x0, y1, top]],
                        1 => [[x1, y0, bottom], [x1, y1, bottom], [x1, y1, top], [x1, y0, top]],
                        2 => [[x0, y0, bottom], [x1, y0, bottom], [x1, y0, top], [x0, y0, top]],
                        _ => [[x1, y1, bottom], [x0, y1, bottom], [x0, y1, top], [x1, y1, top]],
                    };
                    quad(face);
                }
            }
        }
        (pos, idx)
    }
}
