//! The world as rapier sees it, built along the mission's path: the terrain
//! as a heightfield, the building columns (solid mode) as a compound of
//! boxes, and the cloud's points above the ground as voxels. A rover's
//! world is its ground grid's: the heightfield from the grid's ground, and
//! the cells the grid counts as solid as columns (obstacle returns in its
//! band, buildings), so that the planner, the physics, the clearance
//! monitor and the sensor judge the same obstacles. Limited to a corridor
//! around the path so that it stays small on city-sized clouds.

use std::collections::HashSet;
use std::sync::Arc;

use bevy::prelude::*;
use bevy_rapier3d::prelude::*;

use bto_core::vehicle::VehicleKind;
use bto_core::vehicle::lidar::CastMode;
use bto_core::world::raygrid::{CellKind, RayGrid};
use bto_core::world::{Contact, GroundGrid, ObstacleMode};

use super::state::{Mission, Obstacle, SimEntity, Sweep};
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
    /// The solids as the sensor's grid is filled with them.
    solids: Solids,
    grid: Option<Arc<RayGrid>>,
    /// The planning sweep of a rover's plan through these colliders.
    sweep: Option<Arc<Sweep>>,
}

/// The static solids in the local frame, as boxes `[x0, x1, y0, y1, z0,
/// z1]` with what they are, and the cell size the sensor's grid marches.
#[derive(Default)]
struct Solids {
    boxes: Vec<([f64; 6], CellKind)>,
    cell: f64,
}

/// Spawns the obstacle colliders (built, or the cache's when the mission
/// has the same key); with a sensor that casts on a grid, returns the same
/// world as a [`RayGrid`].
pub fn spawn_obstacles(commands: &mut Commands, cache: &mut StaticWorld, m: &Mission) -> Option<Arc<RayGrid>> {
    let built = cache.for_mission(m);
    for c in &built.colliders {
        let mut e = commands.spawn((SimEntity, c.what, c.collider.clone(), c.transform));
        if let Some(f) = c.friction {
            e.insert(f);
        }
    }
    m.sensor.filter(|s| s.cast == CastMode::Grid)?;
    let grid = match &built.grid {
        Some(g) => g.clone(),
        None => Arc::new(ray_grid(m, built.extent, &built.solids)),
    };
    built.grid = Some(grid.clone());
    Some(grid)
}

/// The planning sweep of the mission's plan through its static world
/// (built, or the cache's): a rover's only, none for other vehicles.
pub fn planning_sweep(cache: &mut StaticWorld, m: &Mission) -> Option<Arc<Sweep>> {
    if m.kind != VehicleKind::Rover {
        return None;
    }
    let built = cache.for_mission(m);
    let colliders = &built.colliders;
    let sweep = built.sweep.get_or_insert_with(|| {
        let shapes: Vec<_> = colliders.iter().map(|c| (c.what, &c.collider, &c.transform)).collect();
        Arc::new(super::sweep::sweep(m, &shapes))
    });
    Some(sweep.clone())
}

impl StaticWorld {
    /// The static world of `m`: the kept one when its key matches, else
    /// built (and kept).
    fn for_mission(&mut self, m: &Mission) -> &mut Built {
        let key = ColliderKey::of(m);
        let built = match self.built.take() {
            Some(b) if b.key == key => b,
            _ => build(m, key),
        };
        self.built.insert(built)
    }
}

fn build(m: &Mission, key: ColliderKey) -> Built {
    let corridor = Corridor::new(m);
    let mut colliders = Vec::new();
    let extent = terrain(&mut colliders, m);
    let solids = match (m.kind, &m.ground) {
        (VehicleKind::Rover, Some(g)) => ground_solids(&mut colliders, m, g, &corridor),
        _ => {
            let mut solids = buildings(&mut colliders, m, &corridor);
            voxels(&mut colliders, m, &corridor, &mut solids);
            solids
        }
    };
    info!("physics world: terrain heightfield, {} solid boxes", solids.boxes.len());
    Built { key, colliders, extent, solids, grid: None, sweep: None }
}

/// The LiDAR's static world: the heightfield's ground and the solids, in
/// cells of the solids' size (at least 0.5 m).
fn ray_grid(m: &Mission, extent: [f64; 4], solids: &Solids) -> RayGrid {
    let [x0, y0, x1, y1] = extent;
    let cell = solids.cell.max(0.5);
    let (mut zlo, mut zhi) = (f64::INFINITY, f64::NEG_INFINITY);
    let s = &m.scene.surface;
    for g in &s.ground {
        zlo = zlo.min(*g as f64);
        zhi = zhi.max(*g as f64);
    }
    for (b, _) in &solids.boxes {
        zhi = zhi.max(b[5]);
    }
    let mut g =
        RayGrid::new(bto_core::Point::new(x0, y0, zlo - 2.0), bto_core::Point::new(x1, y1, zhi.max(zlo) + 2.0), cell);
    for (b, kind) in &solids.boxes {
        g.fill_box(&bto_core::Point::new(b[0], b[2], b[4]), &bto_core::Point::new(b[1], b[3], b[5]), *kind);
    }
    g.fill_ground(|x, y| m.ground_at(x, y), 0.5);
    info!("sensor grid: cells of {cell:.2} m, {:.1} MB", g.memory() as f64 / 1e6);
    g
}

/// A rover's solids: its ground grid's solid cells in the corridor, as
/// columns — an obstacle cell from its band's bottom to its highest
/// obstacle return, a building cell from the ground to the roof — merged
/// along x where neighbours agree within 5 cm.
fn ground_solids(out: &mut Vec<StaticCollider>, m: &Mission, g: &GroundGrid, corridor: &Corridor) -> Solids {
    let s = &m.scene.surface;
    let column = |c: usize| -> Option<(Contact, [f64; 2])> {
        match g.contact(c)? {
            Contact::Obstacle => Some((Contact::Obstacle, g.obstacle_column(c)?)),
            Contact::Building => {
                let [x, y] = g.cell_corner(c);
                let k = s.cell_of(x + g.cell / 2.0, y + g.cell / 2.0)?;
                let (ground, roof) = (g.ground[c] as f64, s.roof[k] as f64);
                (roof > ground).then_some((Contact::Building, [ground, roof]))
            }
        }
    };
    let mut solids = Solids { boxes: Vec::new(), cell: g.cell };
    let mut shapes: [Vec<(Vec3, Quat, Collider)>; 2] = [Vec::new(), Vec::new()];
    for cy in 0..g.ny {
        let mut cx = 0;
        while cx < g.nx {
            let c = cy * g.nx + cx;
            let [x, y] = g.cell_corner(c);
            let Some((kind, [mut z0, mut z1])) =
                column(c).filter(|_| corridor.contains(x + g.cell / 2.0, y + g.cell / 2.0))
            else {
                cx += 1;
                continue;
            };
            let mut end = cx + 1;
            while end < g.nx {
                match column(cy * g.nx + end) {
                    Some((k, [a, b])) if k == kind && (a - z0).abs() < 0.05 && (b - z1).abs() < 0.05 => {
                        z0 = z0.min(a);
                        z1 = z1.max(b);
                        end += 1;
                    }
                    _ => break,
                }
            }
            let (ax, bx, ay, by) = (x, x + (end - cx) as f64 * g.cell, y, y + g.cell);
            let cell_kind = if kind == Contact::Building { CellKind::Building } else { CellKind::Points };
            solids.boxes.push(([ax, bx, ay, by, z0, z1], cell_kind));
            let centre = bto_core::Point::new((ax + bx) / 2.0, (ay + by) / 2.0, (z0 + z1) / 2.0);
            let half = Vec3::new(((bx - ax) / 2.0) as f32, ((z1 - z0) / 2.0) as f32, ((by - ay) / 2.0) as f32);
            shapes[usize::from(kind == Contact::Building)].push((
                to_bevy(&centre),
                Quat::IDENTITY,
                Collider::cuboid(half.x, half.y, half.z),
            ));
            cx = end;
        }
    }
    let [obstacles, buildings] = shapes;
    for (what, shapes) in [(Obstacle::Points, obstacles), (Obstacle::Buildings, buildings)] {
        if !shapes.is_empty() {
            out.push(StaticCollider {
                what,
                collider: Collider::compound(shapes),
                transform: Transform::default(),
                friction: None,
            });
        }
    }
    solids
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
    // On a rover's grid, vertices at its cell centres: the heightfield is
    // then the grid's ground exactly (bilinear between the centres).
    if let Some(g) = m.ground.as_ref().filter(|g| g.cell == d) {
        let centre = |v: f64, o: f64| o + (((v - o) / d).floor() + 0.5) * d;
        (x0, y1) = (centre(x0, g.origin[0]), centre(y1, g.origin[1]));
    }
    let cols = ((x1 - x0) / d).ceil() as usize + 1;
    let rows = ((y1 - y0) / d).ceil() as usize + 1;
    // Column-major, rows along Bevy z (= −north): row 0 is the north edge.
    let mut heights = Vec::with_capacity(rows * cols);
    for j in 0..cols {
        for i in 0..rows {
            let (x, y) = (x0 + j as f64 * d, y1 - i as f64 * d);
            heights.push(m.ground_at(x, y) as f32);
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
/// neighbouring roofs differ by less than 0.3 m (solid mode).
fn buildings(out: &mut Vec<StaticCollider>, m: &Mission, corridor: &Corridor) -> Solids {
    let mut boxes = Vec::new();
    if m.scene.world.mode() != ObstacleMode::Solid {
        return Solids { boxes, cell: 0.5 };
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
                boxes.push(([ax, bx, ay, by, zb, zt], CellKind::Building));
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
    Solids { boxes, cell: 0.5 }
}

/// The cloud's points above the ground as voxels of about the point
/// spacing, added to `solids` (a flyer's world; a rover's is its grid's).
fn voxels(out: &mut Vec<StaticCollider>, m: &Mission, corridor: &Corridor, solids: &mut Solids) {
    let pts: Vec<Vec3> = m
        .cloud
        .points
        .iter()
        .filter(|p| {
            let (x, y, z) = (p[0] as f64, p[1] as f64, p[2] as f64);
            corridor.contains(x, y) && z - m.ground_at(x, y) > 0.15
        })
        .map(|p| to_bevy(&bto_core::Point::new(p[0] as f64, p[1] as f64, p[2] as f64)))
        .collect();
    if pts.is_empty() {
        solids.cell = 1.0;
        return;
    }
    // About the point spacing (a voxel reaches at most √3 sizes from its
    // point).
    let mut size = m.scene.density.mean.clamp(0.1, 0.5) as f32;
    loop {
        let cells: HashSet<IVec3> = pts.iter().map(|p| (*p / size).floor().as_ivec3()).collect();
        if cells.len() <= MAX_VOXELS {
            let mut coords: Vec<IVec3> = cells.into_iter().collect();
            coords.sort_by_key(|c| (c.x, c.y, c.z)); // deterministic order
            // A Bevy voxel (i, j, k) spans x ∈ [i, i+1]·s, up ∈ [j, j+1]·s
            // and north ∈ [−(k+1), −k]·s.
            let s = size as f64;
            for c in &coords {
                let (x, y, z) = (c.x as f64 * s, -(c.z + 1) as f64 * s, c.y as f64 * s);
                solids.boxes.push(([x, x + s, y, y + s, z, z + s], CellKind::Points));
            }
            solids.cell = s;
            out.push(StaticCollider {
                what: Obstacle::Points,
                collider: Collider::voxels(Vec3::splat(size), &coords),
                transform: Transform::default(),
                friction: None,
            });
            return;
        }
        size *= 1.4;
    }
}
