//! The world as rapier sees it, built along the mission's path: the terrain
//! as a heightfield, the building columns (solid mode) as a compound of
//! boxes, and the cloud's points above the ground as voxels. Limited to a
//! corridor around the path so that it stays small on city-sized clouds.

use std::collections::HashSet;
use std::sync::Arc;

use bevy::prelude::*;
use bevy_rapier3d::prelude::*;

use bto_core::vehicle::VehicleKind;
use bto_core::vehicle::lidar::CastMode;
use bto_core::world::ObstacleMode;
use bto_core::world::raygrid::{CellKind, RayGrid};

use super::state::{Mission, Obstacle, SimEntity};
use crate::app::frame::to_bevy;

/// Horizontal half-width of the collider corridor around the path, m.
pub const CORRIDOR: f64 = 12.0;
/// At most this many voxels (the voxel size grows beyond).
const MAX_VOXELS: usize = 400_000;
/// At most this many heightfield vertices.
const MAX_HEIGHTS: usize = 1_500_000;

/// Cells of `CORRIDOR` metres that the path passes through, and their
/// neighbours: a point is in the corridor when its cell is in the set.
struct Corridor(HashSet<(i64, i64)>);

impl Corridor {
    fn new(m: &Mission) -> Self {
        let mut cells = HashSet::new();
        for p in m.trajectory.points() {
            let (cx, cy) = ((p.x / CORRIDOR).floor() as i64, (p.y / CORRIDOR).floor() as i64);
            for dy in -1..=1 {
                for dx in -1..=1 {
                    cells.insert((cx + dx, cy + dy));
                }
            }
        }
        Self(cells)
    }
    fn contains(&self, x: f64, y: f64) -> bool {
        self.0.contains(&((x / CORRIDOR).floor() as i64, (y / CORRIDOR).floor() as i64))
    }
}

/// What the static colliders of a mission depend on: its scene, cloud and
/// ground (the very ones), the vehicle kind and the rover's heights (which
/// voxels it can touch), and the path the corridor follows.
#[derive(Debug, Clone, PartialEq)]
struct ColliderKey {
    scene: usize,
    cloud: usize,
    ground: Option<usize>,
    kind: VehicleKind,
    rover_heights: [u64; 2],
    path: Vec<[u64; 3]>,
}

impl ColliderKey {
    fn of(m: &Mission) -> Self {
        let r = &m.vehicle.rover;
        Self {
            scene: std::sync::Arc::as_ptr(&m.scene) as usize,
            cloud: std::sync::Arc::as_ptr(&m.cloud) as usize,
            ground: m.ground.as_ref().map(|g| std::sync::Arc::as_ptr(g) as usize),
            kind: m.kind,
            rover_heights: [r.climb_height().to_bits(), r.height.to_bits()],
            path: m.trajectory.points().iter().map(|p| [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()]).collect(),
        }
    }
}

/// One static collider as spawned.
#[derive(Clone)]
struct StaticCollider {
    what: Obstacle,
    collider: Collider,
    transform: Transform,
    friction: Option<Friction>,
}

/// The static world of the last mission, kept for the next one with the
/// same key (a campaign's runs, a re-simulation in the window): its
/// colliders (shapes are shared, so a copy costs nothing) and its LiDAR
/// grid. Building them took a quarter of a campaign run's time.
#[derive(Resource, Default)]
pub struct StaticWorld {
    built: Option<Built>,
}

struct Built {
    key: ColliderKey,
    colliders: Vec<StaticCollider>,
    extent: [f64; 4],
    boxes: Vec<[f64; 6]>,
    voxels: (f32, Vec<IVec3>),
    grid: Option<Arc<RayGrid>>,
}

/// Spawns the obstacle colliders (built, or the cache's when the mission
/// has the same key); with a sensor that casts on a grid, returns the same
/// world as a [`RayGrid`].
pub fn spawn_obstacles(commands: &mut Commands, cache: &mut StaticWorld, m: &Mission) -> Option<Arc<RayGrid>> {
    let key = ColliderKey::of(m);
    let built = match cache.built.take() {
        Some(b) if b.key == key => b,
        _ => build(m, key),
    };
    for c in &built.colliders {
        let mut e = commands.spawn((SimEntity, c.what, c.collider.clone(), c.transform));
        if let Some(f) = c.friction {
            e.insert(f);
        }
    }
    let built = cache.built.insert(built);
    m.sensor.filter(|s| s.cast == CastMode::Grid)?;
    let grid = match &built.grid {
        Some(g) => g.clone(),
        None => Arc::new(ray_grid(m, built.extent, &built.boxes, &built.voxels)),
    };
    built.grid = Some(grid.clone());
    Some(grid)
}

fn build(m: &Mission, key: ColliderKey) -> Built {
    let corridor = Corridor::new(m);
    let mut colliders = Vec::new();
    let extent = terrain(&mut colliders, m);
    let boxes = buildings(&mut colliders, m, &corridor);
    let voxels = voxels(&mut colliders, m, &corridor);
    info!("physics world: terrain heightfield, {} building boxes, {} voxels", boxes.len(), voxels.1.len());
    Built { key, colliders, extent, boxes, voxels, grid: None }
}

/// The LiDAR's static world: the heightfield's ground, the building boxes
/// and the voxels, in cells of the voxels' size (at least 0.5 m).
fn ray_grid(m: &Mission, extent: [f64; 4], boxes: &[[f64; 6]], voxels: &(f32, Vec<IVec3>)) -> RayGrid {
    let [x0, y0, x1, y1] = extent;
    let (size, coords) = (voxels.0 as f64, &voxels.1);
    let cell = size.max(0.5);
    let (mut zlo, mut zhi) = (f64::INFINITY, f64::NEG_INFINITY);
    let s = &m.scene.surface;
    for g in &s.ground {
        zlo = zlo.min(*g as f64);
        zhi = zhi.max(*g as f64);
    }
    for b in boxes {
        zhi = zhi.max(b[5]);
    }
    for c in coords {
        zhi = zhi.max((c.y + 1) as f64 * size);
    }
    let mut g =
        RayGrid::new(bto_core::Point::new(x0, y0, zlo - 2.0), bto_core::Point::new(x1, y1, zhi.max(zlo) + 2.0), cell);
    for b in boxes {
        g.fill_box(
            &bto_core::Point::new(b[0], b[2], b[4]),
            &bto_core::Point::new(b[1], b[3], b[5]),
            CellKind::Building,
        );
    }
    // A Bevy voxel (i, j, k) spans x ∈ [i, i+1]·s, up ∈ [j, j+1]·s and
    // north ∈ [−(k+1), −k]·s.
    for c in coords {
        let lo = bto_core::Point::new(c.x as f64 * size, -(c.z + 1) as f64 * size, c.y as f64 * size);
        g.fill_box(&lo, &(lo + bto_core::Point::repeat(size)), CellKind::Points);
    }
    g.fill_ground(|x, y| ground_at(m, x, y), 0.5);
    info!("sensor grid: cells of {cell:.2} m, {:.1} MB", g.memory() as f64 / 1e6);
    g
}

fn ground_at(m: &Mission, x: f64, y: f64) -> f64 {
    match &m.ground {
        Some(g) => g.ground_at(x, y),
        None => m.scene.surface.ground_at(x, y),
    }
}

/// The heightfield over the path's box plus two corridor widths; returns
/// that box `[x0, y0, x1, y1]`.
fn terrain(out: &mut Vec<StaticCollider>, m: &Mission) -> [f64; 4] {
    let s = &m.scene.surface;
    let (mut x0, mut y0, mut x1, mut y1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
    for p in m.trajectory.points() {
        x0 = x0.min(p.x);
        y0 = y0.min(p.y);
        x1 = x1.max(p.x);
        y1 = y1.max(p.y);
    }
    let (gx0, gy0) = (s.origin[0], s.origin[1]);
    let (gx1, gy1) = (gx0 + s.nx as f64 * s.cell, gy0 + s.ny as f64 * s.cell);
    x0 = (x0 - 2.0 * CORRIDOR).max(gx0);
    y0 = (y0 - 2.0 * CORRIDOR).max(gy0);
    x1 = (x1 + 2.0 * CORRIDOR).min(gx1).max(x0 + 1.0);
    y1 = (y1 + 2.0 * CORRIDOR).min(gy1).max(y0 + 1.0);
    let mut d = m.ground.as_ref().map_or(s.cell, |g| g.cell).max(0.1);
    while ((x1 - x0) / d + 1.0) * ((y1 - y0) / d + 1.0) > MAX_HEIGHTS as f64 {
        d *= 1.5;
    }
    let cols = ((x1 - x0) / d).ceil() as usize + 1;
    let rows = ((y1 - y0) / d).ceil() as usize + 1;
    // Column-major, rows along Bevy z (= −north): row 0 is the north edge.
    let mut heights = Vec::with_capacity(rows * cols);
    for j in 0..cols {
        for i in 0..rows {
            let (x, y) = (x0 + j as f64 * d, y1 - i as f64 * d);
            heights.push(ground_at(m, x, y) as f32);
        }
    }
    let (w, h) = ((cols - 1) as f64 * d, (rows - 1) as f64 * d);
    let centre = to_bevy(&bto_core::Point::new(x0 + w / 2.0, y1 - h / 2.0, 0.0));
    out.push(StaticCollider {
        what: Obstacle::Terrain,
        collider: Collider::heightfield(heights, rows, cols, Vec3::new(w as f32, 1.0, h as f32)),
        transform: Transform::from_translation(centre),
        friction: Some(Friction::coefficient(0.9)),
    });
    [x0, y1 - h, x0 + w, y1]
}

/// Roof cells as boxes from the ground to the roof, merged along x where
/// neighbouring roofs differ by less than 0.3 m; returns the boxes
/// `[x0, x1, y0, y1, z0, z1]` (local frame).
fn buildings(out: &mut Vec<StaticCollider>, m: &Mission, corridor: &Corridor) -> Vec<[f64; 6]> {
    let mut boxes = Vec::new();
    if m.scene.world.mode() != ObstacleMode::Solid {
        return boxes;
    }
    let s = &m.scene.surface;
    let mut shapes = Vec::new();
    for cy in 0..s.ny {
        let mut cx = 0;
        while cx < s.nx {
            let c = cy * s.nx + cx;
            let x = s.origin[0] + (cx as f64 + 0.5) * s.cell;
            let y = s.origin[1] + (cy as f64 + 0.5) * s.cell;
            if s.roof[c].is_nan() || !corridor.contains(x, y) {
                cx += 1;
                continue;
            }
            let (mut top, mut bottom) = (s.roof[c], s.ground[c]);
            let mut end = cx + 1;
            while end < s.nx {
                let e = cy * s.nx + end;
                if s.roof[e].is_nan() || (s.roof[e] - s.roof[c]).abs() > 0.3 {
                    break;
                }
                top = top.max(s.roof[e]);
                bottom = bottom.min(s.ground[e]);
                end += 1;
            }
            let (ax, bx) = (s.origin[0] + cx as f64 * s.cell, s.origin[0] + end as f64 * s.cell);
            let (ay, by) = (s.origin[1] + cy as f64 * s.cell, s.origin[1] + (cy + 1) as f64 * s.cell);
            let (zb, zt) = (bottom as f64, top as f64);
            if zt > zb {
                boxes.push([ax, bx, ay, by, zb, zt]);
                let centre = bto_core::Point::new((ax + bx) / 2.0, (ay + by) / 2.0, (zb + zt) / 2.0);
                let half = Vec3::new(((bx - ax) / 2.0) as f32, ((zt - zb) / 2.0) as f32, ((by - ay) / 2.0) as f32);
                shapes.push((to_bevy(&centre), Quat::IDENTITY, Collider::cuboid(half.x, half.y, half.z)));
            }
            cx = end;
        }
    }
    if !shapes.is_empty() {
        out.push(StaticCollider {
            what: Obstacle::Buildings,
            collider: Collider::compound(shapes),
            transform: Transform::default(),
            friction: None,
        });
    }
    boxes
}

/// The cloud's points above the ground (for the rover: above the kerbs it
/// climbs and below a metre over its height; its ground returns never, as
/// in its ground grid) as voxels of about the point spacing; returns their
/// size and cells (Bevy axes).
fn voxels(out: &mut Vec<StaticCollider>, m: &Mission, corridor: &Corridor) -> (f32, Vec<IVec3>) {
    use bto_core::world::terrain::{Role, roles};
    // A rover touches nothing higher than a metre over its own height
    // (roofs and crowns above stay out of its wheels' ray casts).
    let (above, below, ground_returns) = match m.kind {
        VehicleKind::Rover => {
            let r = &m.vehicle.rover;
            (r.climb_height(), r.height + 1.0, Some(roles(&m.cloud, &m.scene.surface).0))
        }
        _ => (0.15, f64::INFINITY, None),
    };
    let pts: Vec<Vec3> = m
        .cloud
        .points
        .iter()
        .enumerate()
        .filter(|(i, p)| {
            let (x, y, z) = (p[0] as f64, p[1] as f64, p[2] as f64);
            let ground = ground_returns.as_ref().is_some_and(|r| matches!(r[*i], Role::Ground | Role::Water));
            let h = z - ground_at(m, x, y);
            !ground && corridor.contains(x, y) && h > above && h < below
        })
        .map(|(_, p)| p)
        .map(|p| to_bevy(&bto_core::Point::new(p[0] as f64, p[1] as f64, p[2] as f64)))
        .collect();
    if pts.is_empty() {
        return (1.0, Vec::new());
    }
    // About the point spacing (a voxel reaches at most √3 sizes from its
    // point); finer for the rover, whose chassis rides 0.2 m above kerbs.
    let max = if m.kind == VehicleKind::Rover { 0.2 } else { 0.5 };
    let mut size = m.scene.density.mean.clamp(0.1, max) as f32;
    loop {
        let cells: HashSet<IVec3> = pts.iter().map(|p| (*p / size).floor().as_ivec3()).collect();
        if cells.len() <= MAX_VOXELS {
            let mut coords: Vec<IVec3> = cells.into_iter().collect();
            coords.sort_by_key(|c| (c.x, c.y, c.z)); // deterministic order
            out.push(StaticCollider {
                what: Obstacle::Points,
                collider: Collider::voxels(Vec3::splat(size), &coords),
                transform: Transform::default(),
                friction: None,
            });
            return (size, coords);
        }
        size *= 1.4;
    }
}
