//! Drivable ground for a rover: a 2D occupancy grid derived from the cloud
//! and its terrain (see [`super::terrain`]), in metres, behind the same
//! [`CollisionWorld`] trait (so BTO-RRT and the three optimisation steps
//! run on it unchanged).
//!
//! A cell is blocked when
//! - it lies under a roof (airborne scans barely see walls),
//! - a return that is not ground stands above the terrain's plane by more
//!   than the rover climbs and less than its height (walls, cars, bollards,
//!   low branches); ground returns never block by themselves,
//! - there is no ground to drive on: water, or a gap in the scan wider than
//!   the maximum gap (canals, the edge of the scan),
//! - one of its edges has a step (a kerb) higher than the rover climbs,
//! - the plane over the rover's footprint is steeper than its slope limit,
//!   or the ground about it rougher (RMS) than the step it climbs.
//!
//! The blocked cells are then widened by the rover's half-width plus a
//! margin, so that the planned centre line leaves room for the chassis, and
//! the free cells are labelled in connected components, so that a goal the
//! rover cannot reach is known before any search.

use super::collision::{CollisionWorld, Invalid};
use super::footprint::{Footprint, SolidCell, nearest};
use super::grid::GridWorld;
use super::surface::SurfaceModel;
use super::terrain::{self, Cells, GroundSource, Role, TerrainParams};
use crate::cloud::PointCloud;
use crate::geom::{Aabb, Point};

pub use super::terrain::CLASS_WATER;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GroundParams {
    /// Cell size, m.
    pub cell: f64,
    /// The highest step the wheels climb: obstacles start this far above
    /// the terrain, and higher kerbs block, m.
    pub step_height: f64,
    /// ... and end at the vehicle's height, m.
    pub vehicle_height: f64,
    pub max_slope_deg: f64,
    /// Widening of the blocked cells: half-width + margin, m.
    pub inflate: f64,
    /// Holes in the scan up to this wide are interpolated, m.
    pub max_gap: f64,
    /// Slope and roughness are judged over a square of this side (the
    /// rover's wheelbase or track, whichever is longer), m.
    pub footprint: f64,
    /// The steepest ground the rover may stop on (a goal), degrees.
    pub stop_slope_deg: f64,
}

/// What a solid cell is to the rover: the cells its physics holds as
/// colliders, its clearance monitor measures to and its sensor sees.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
#[repr(u8)]
pub enum Contact {
    /// Returns that are not ground in the band between the step the rover
    /// climbs and its height: an obstacle voxel column.
    Obstacle = 1,
    /// Under a roof.
    Building = 2,
}

impl Contact {
    pub fn from_code(c: u8) -> Option<Self> {
        [Self::Obstacle, Self::Building].into_iter().find(|k| *k as u8 == c)
    }
    /// As reports name what was touched.
    pub fn name(self) -> &'static str {
        match self {
            Contact::Obstacle => "obstacle voxel",
            Contact::Building => "building",
        }
    }
}

/// What became of one class's returns in the ground grid.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct ClassRoles {
    /// The LAS class (none: the cloud has no classes).
    pub class: Option<u8>,
    /// Ground (or water, or a bridge deck taken as ground) returns.
    pub ground: usize,
    /// Returns that block a cell as obstacles.
    pub obstacle: usize,
    /// Noise (classes 7 and 18), dropped.
    pub dropped: usize,
    /// Neither: below the step the rover climbs, above its height, or
    /// off the grid.
    pub other: usize,
}

pub use super::collision::Blocked;

/// Label the 8-connected components of the free cells (1, 2, …; 0 blocked).
fn label_components(blocked: &[bool], nx: usize, ny: usize) -> Vec<u32> {
    let mut label = vec![0u32; blocked.len()];
    let mut next = 0u32;
    let mut stack = Vec::new();
    for seed in 0..blocked.len() {
        if blocked[seed] || label[seed] != 0 {
            continue;
        }
        next += 1;
        label[seed] = next;
        stack.push(seed);
        while let Some(c) = stack.pop() {
            let (x, y) = ((c % nx) as i64, (c / nx) as i64);
            for (dx, dy) in [(-1, -1), (0, -1), (1, -1), (-1, 0), (1, 0), (-1, 1), (0, 1), (1, 1)] {
                let (u, v) = (x + dx, y + dy);
                if u < 0 || v < 0 || u >= nx as i64 || v >= ny as i64 {
                    continue;
                }
                let k = v as usize * nx + u as usize;
                if !blocked[k] && label[k] == 0 {
                    label[k] = next;
                    stack.push(k);
                }
            }
        }
    }
    label
}

/// Why cells are blocked, for reports.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct GroundStats {
    pub cells: usize,
    pub obstacle: usize,
    pub building: usize,
    pub slope: usize,
    pub water: usize,
    pub no_data: usize,
    /// Kerbs and other steps higher than the rover climbs.
    pub step: usize,
    pub rough: usize,
    pub blocked_after_inflation: usize,
    /// Cells whose ground was interpolated (hidden, or a narrow hole).
    pub filled: usize,
    /// The street area: cells with ground returns, not under a roof...
    pub street_cells: usize,
    /// ... and those of them the planner may use.
    pub street_drivable: usize,
    /// Drivable connected components.
    pub components: usize,
}

impl GroundStats {
    /// The blocked cells (before inflation) of each reason, in
    /// [`Blocked::ALL`]'s order.
    pub fn by_reason(&self) -> [(Blocked, usize); 7] {
        Blocked::ALL.map(|b| {
            let n = match b {
                Blocked::Obstacle => self.obstacle,
                Blocked::Building => self.building,
                Blocked::Water => self.water,
                Blocked::NoGround => self.no_data,
                Blocked::Steep => self.slope,
                Blocked::Step => self.step,
                Blocked::Rough => self.rough,
            };
            (b, n)
        })
    }
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GroundError {
    #[error("invalid ground-grid setting: {0}")]
    BadSetting(String),
    #[error("the ground grid would have {0} cells (more than 50 M): give a coarser cell size or crop the cloud")]
    TooLarge(usize),
}

/// The drivable-ground grid.
#[derive(Debug, Clone)]
pub struct GroundGrid {
    pub origin: [f64; 2],
    pub cell: f64,
    pub nx: usize,
    pub ny: usize,
    /// Ground height at each cell centre (local frame).
    pub ground: Vec<f32>,
    /// Blocked before inflation.
    pub blocked: Vec<bool>,
    /// Why each cell is blocked (see [`Blocked`]), 0 when it is not.
    reason: Vec<u8>,
    /// The largest step at each cell's edges, m.
    step: Vec<f32>,
    /// The step the rover climbs, m.
    climb: f64,
    /// The rover's height, m: returns from the climb height to this high
    /// above the ground block a cell.
    height: f64,
    /// The radius blocked cells are widened by for the planner, m.
    inflate: f64,
    /// The inflated grid the planner uses, in cell units.
    grid: GridWorld,
    /// Connected drivable component of each cell (8-neighbour, on the
    /// inflated grid), 0 for blocked cells.
    component: Vec<u32>,
    /// The ground came from a ground filter (the cloud has no ground class).
    pub ground_filtered: bool,
    /// What each cell is to the physics ([`Contact`] code, 0 none).
    contact: Vec<u8>,
    /// An obstacle cell's column: from the obstacle band's bottom (the
    /// cell's base plus the step the rover climbs) to its highest
    /// obstacle return (local z); NaN elsewhere.
    column: Vec<[f32; 2]>,
    /// The footprint plane's gradient magnitude (tan of the slope).
    slope: Vec<f32>,
    /// The steepest ground a goal may lie on (tan)...
    stop_slope: f64,
    /// ... within this far of it (the footprint square's half diagonal), m.
    stop_radius: f64,
    /// What became of each class's returns (a classified cloud), by class.
    pub classes: Vec<ClassRoles>,
    pub stats: GroundStats,
    /// Per tile of [`TILE`] × [`TILE`] cells: the lowest and highest
    /// ground of its cells and of the row and column past it (all that
    /// [`GroundGrid::ground_at`] reads for a point in the tile).
    tiles: Vec<[f32; 2]>,
}

/// The edge of a tile of [`GroundGrid::ground_bounds_at`], in cells.
const TILE: usize = 8;

/// The lowest and highest ground per tile (see [`GroundGrid::tiles`]).
fn ground_tiles(ground: &[f32], nx: usize, ny: usize) -> Vec<[f32; 2]> {
    let (tx, ty) = (nx.div_ceil(TILE), ny.div_ceil(TILE));
    let mut tiles = vec![[f32::INFINITY, f32::NEG_INFINITY]; tx * ty];
    for j in 0..ty {
        for i in 0..tx {
            let t = &mut tiles[j * tx + i];
            for y in j * TILE..((j + 1) * TILE + 1).min(ny) {
                for x in i * TILE..((i + 1) * TILE + 1).min(nx) {
                    let g = ground[y * nx + x];
                    t[0] = t[0].min(g);
                    t[1] = t[1].max(g);
                }
            }
        }
    }
    tiles
}

impl GroundGrid {
    pub fn build(cloud: &PointCloud, surface: &SurfaceModel, p: &GroundParams) -> Result<Self, GroundError> {
        let pos = |what: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(GroundError::BadSetting(format!("{what} must be positive, got {v}")))
            }
        };
        pos("cell", p.cell)?;
        pos("step height", p.step_height)?;
        pos("vehicle height", p.vehicle_height)?;
        pos("max slope", p.max_slope_deg)?;
        pos("footprint", p.footprint)?;
        pos("stop slope", p.stop_slope_deg)?;
        for (what, v) in [("inflation", p.inflate), ("maximum gap", p.max_gap)] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(GroundError::BadSetting(format!("{what} must be ≥ 0, got {v}")));
            }
        }
        if p.vehicle_height <= p.step_height {
            return Err(GroundError::BadSetting("the vehicle height must exceed the step height".into()));
        }
        let b = cloud.local_bounds();
        let nx = (((b.max[0] - b.min[0]) / p.cell).ceil() as usize).max(1);
        let ny = (((b.max[1] - b.min[1]) / p.cell).ceil() as usize).max(1);
        if nx.saturating_mul(ny) > 50_000_000 {
            return Err(GroundError::TooLarge(nx.saturating_mul(ny)));
        }
        let cells = Cells { origin: [b.min[0], b.min[1]], cell: p.cell, nx, ny };
        let n = nx * ny;
        let (mut roles, filtered) = terrain::roles(cloud, surface);
        let offsets = terrain::resolve_candidates(cloud, surface, &mut roles, &cells, p.step_height);
        let tp = TerrainParams { max_gap: p.max_gap, footprint: p.footprint };
        let t = terrain::estimate(cloud, surface, &roles, &offsets, &cells, &tp);
        // Returns other than ground and water that stand above the terrain
        // by more than the rover climbs and less than its height.
        let mut column = vec![[f32::NAN; 2]; n];
        let mut is_obstacle = vec![false; cloud.points.len()];
        for (i, (q, role)) in cloud.points.iter().zip(&roles).enumerate() {
            if matches!(role, Role::Ground | Role::Water | Role::Noise) {
                continue;
            }
            let (x, y) = (q[0] as f64, q[1] as f64);
            let Some(c) = cells.index(x, y) else { continue };
            let h = q[2] as f64 - t.plane_at(&cells, c, x, y).max(t.ground[c] as f64);
            if h > p.step_height && h < p.vehicle_height {
                is_obstacle[i] = true;
                let base = (t.plane[c].max(t.ground[c]) as f64 + p.step_height) as f32;
                let col = &mut column[c];
                col[0] = base;
                col[1] = if col[1].is_nan() { q[2] } else { col[1].max(q[2]) };
            }
        }
        let obstacle: Vec<bool> = column.iter().map(|c| !c[0].is_nan()).collect();
        let classes = class_roles(cloud, &roles, &is_obstacle, &t.ground, &cells);
        drop(is_obstacle);
        let max_grad = p.max_slope_deg.to_radians().tan() as f32;
        let mut stats = GroundStats { cells: n, filled: t.filled, ..Default::default() };
        let mut blocked = vec![false; n];
        let mut reason = vec![0u8; n];
        let mut street = vec![false; n];
        let mut contact = vec![0u8; n];
        for c in 0..n {
            let (x, y) = cells.centre(c);
            let building = surface.cell_of(x, y).is_some_and(|k| !surface.roof[k].is_nan());
            street[c] = !building && t.source[c] == GroundSource::Returns;
            let [gx, gy] = t.gradient[c];
            let why = if building {
                stats.building += 1;
                Some(Blocked::Building)
            } else if obstacle[c] {
                stats.obstacle += 1;
                Some(Blocked::Obstacle)
            } else if t.source[c] == GroundSource::Water {
                stats.water += 1;
                Some(Blocked::Water)
            } else if t.source[c] == GroundSource::Gap {
                stats.no_data += 1;
                Some(Blocked::NoGround)
            } else if t.step[c] as f64 > p.step_height {
                stats.step += 1;
                Some(Blocked::Step)
            } else if gx.hypot(gy) > max_grad {
                stats.slope += 1;
                Some(Blocked::Steep)
            } else if t.roughness[c] as f64 > p.step_height {
                stats.rough += 1;
                Some(Blocked::Rough)
            } else {
                None
            };
            blocked[c] = why.is_some();
            reason[c] = why.map_or(0, |w| w as u8);
            contact[c] = match why {
                Some(Blocked::Building) => Contact::Building as u8,
                Some(Blocked::Obstacle) => Contact::Obstacle as u8,
                _ => 0,
            };
            if why != Some(Blocked::Obstacle) {
                column[c] = [f32::NAN; 2];
            }
        }
        let slope = t.gradient.iter().map(|[gx, gy]| gx.hypot(*gy)).collect();
        let r = (p.inflate / p.cell).ceil() as i64;
        let inflated = dilate_disc(&blocked, nx, ny, r, p.inflate / p.cell);
        stats.blocked_after_inflation = inflated.iter().filter(|b| **b).count();
        stats.street_cells = street.iter().filter(|s| **s).count();
        stats.street_drivable = (0..n).filter(|&c| street[c] && !inflated[c]).count();
        let component = label_components(&inflated, nx, ny);
        stats.components = component.iter().copied().max().unwrap_or(0) as usize;
        let grid = GridWorld::from_cells(nx, ny, inflated).expect("sizes match and are non-zero");
        Ok(Self {
            origin: cells.origin,
            cell: p.cell,
            nx,
            ny,
            blocked,
            reason,
            step: t.step,
            climb: p.step_height,
            height: p.vehicle_height,
            inflate: p.inflate,
            grid,
            component,
            ground_filtered: filtered,
            contact,
            column,
            slope,
            stop_slope: p.stop_slope_deg.to_radians().tan(),
            stop_radius: p.footprint * std::f64::consts::FRAC_1_SQRT_2,
            classes,
            stats,
            tiles: ground_tiles(&t.ground, nx, ny),
            ground: t.ground,
        })
    }

    /// What cell `c` is to the physics (none: no collider there).
    pub fn contact(&self, c: usize) -> Option<Contact> {
        Contact::from_code(self.contact[c])
    }

    /// What the solid cell at `(x, y)` is (none: not solid, or off the grid).
    pub fn solid_at(&self, x: f64, y: f64) -> Option<Contact> {
        self.cell_at(x, y).and_then(|c| self.contact(c))
    }

    /// An obstacle cell's column `[bottom, top]` (local z): from the base
    /// of its obstacle band to its highest obstacle return.
    pub fn obstacle_column(&self, c: usize) -> Option<[f64; 2]> {
        let [a, b] = self.column[c];
        (!a.is_nan()).then_some([a as f64, (b as f64).max(a as f64 + 0.02)])
    }

    /// Cell `c`'s square: its lower corner.
    pub fn cell_corner(&self, c: usize) -> [f64; 2] {
        [self.origin[0] + (c % self.nx) as f64 * self.cell, self.origin[1] + (c / self.nx) as f64 * self.cell]
    }

    /// The solid cells with a side not shared with another solid cell
    /// (where the solid union's boundary runs) whose square lies within
    /// `r` of `centre`.
    pub(crate) fn solid_boundary_cells(&self, centre: [f64; 2], r: f64) -> Vec<SolidCell> {
        let (fx, fy) = ((centre[0] - self.origin[0]) / self.cell, (centre[1] - self.origin[1]) / self.cell);
        let rc = r / self.cell;
        let (i0, i1) = (((fx - rc).floor() as i64).max(0), ((fx + rc).floor() as i64).min(self.nx as i64 - 1));
        let (j0, j1) = (((fy - rc).floor() as i64).max(0), ((fy + rc).floor() as i64).min(self.ny as i64 - 1));
        let solid = |i: i64, j: i64| {
            i >= 0
                && j >= 0
                && i < self.nx as i64
                && j < self.ny as i64
                && self.contact[j as usize * self.nx + i as usize] != 0
        };
        let mut out = Vec::new();
        for j in j0..=j1 {
            for i in i0..=i1 {
                let k = self.contact[j as usize * self.nx + i as usize];
                if k == 0 || (solid(i - 1, j) && solid(i + 1, j) && solid(i, j - 1) && solid(i, j + 1)) {
                    continue;
                }
                let dx = (i as f64 - fx).max(0.0).max(fx - (i + 1) as f64);
                let dy = (j as f64 - fy).max(0.0).max(fy - (j + 1) as f64);
                if dx.hypot(dy) <= rc {
                    let [x0, y0] = self.cell_corner(j as usize * self.nx + i as usize);
                    let h = self.cell / 2.0;
                    let from_anchor = (x0 + h - centre[0]).hypot(y0 + h - centre[1]);
                    out.push(SolidCell { x0, y0, kind: k, from_anchor });
                }
            }
        }
        out.sort_by(|a, b| a.from_anchor.total_cmp(&b.from_anchor));
        out
    }

    /// Exact distance from the footprint `f` to the nearest solid cell
    /// (at most `cap`) and what it is; [`NearCells`]
    /// answers the same, faster, for a moving footprint.
    pub fn footprint_distance(&self, f: &Footprint, cap: f64) -> (f64, Option<Contact>) {
        if let Some(k) = self.solid_at(f.centre[0], f.centre[1]) {
            return (0.0, Some(k));
        }
        let cells = self.solid_boundary_cells(f.centre, f.radius() + cap);
        let (d, code) = nearest(&cells, self.cell, f, 0.0, cap);
        (d, code.and_then(Contact::from_code))
    }

    /// The steepest footprint plane of the cells within `r` of `(x, y)`
    /// (where a rover standing there, in any heading, has its wheels),
    /// degrees.
    pub fn slope_within(&self, x: f64, y: f64, r: f64) -> f64 {
        let cells = self.cells_in(x - r, y - r, x + r, y + r);
        let tan = cells
            .into_iter()
            .filter(|&c| {
                let [cx, cy] = self.cell_corner(c);
                (cx + self.cell / 2.0 - x).hypot(cy + self.cell / 2.0 - y) <= r
            })
            .map(|c| self.slope[c])
            .fold(0.0f32, f32::max);
        (tan as f64).atan().to_degrees()
    }

    /// The steepest ground a rover may stop on, degrees.
    pub fn stop_slope_deg(&self) -> f64 {
        self.stop_slope.atan().to_degrees()
    }

    /// The band above the ground in which a return blocks a cell: from the
    /// step the rover climbs to its height, m.
    pub fn obstacle_band(&self) -> (f64, f64) {
        (self.climb, self.height)
    }

    /// The cell that `(x, y)` falls in.
    pub fn cell_at(&self, x: f64, y: f64) -> Option<usize> {
        self.cell_index(&Point::new(x, y, 0.0))
    }

    /// The cells whose centres lie in the rectangle `[x0, x1] × [y0, y1]`
    /// (at least the cell of its centre, when it is smaller than a cell).
    pub fn cells_in(&self, x0: f64, y0: f64, x1: f64, y1: f64) -> Vec<usize> {
        let ix = |x: f64| ((x - self.origin[0]) / self.cell - 0.5).ceil() as i64;
        let iy = |y: f64| ((y - self.origin[1]) / self.cell - 0.5).ceil() as i64;
        let (a, b) = (ix(x0).max(0), (ix(x1) - 1).min(self.nx as i64 - 1));
        let (c, d) = (iy(y0).max(0), (iy(y1) - 1).min(self.ny as i64 - 1));
        let mut out = Vec::new();
        for j in c..=d {
            for i in a..=b {
                let (x, y) =
                    (self.origin[0] + (i as f64 + 0.5) * self.cell, self.origin[1] + (j as f64 + 0.5) * self.cell);
                if x <= x1 && y <= y1 {
                    out.push(j as usize * self.nx + i as usize);
                }
            }
        }
        if out.is_empty()
            && let Some(c) = self.cell_at((x0 + x1) / 2.0, (y0 + y1) / 2.0)
        {
            out.push(c);
        }
        out
    }

    /// The cells a solid blocks: it reaches into the band between the step
    /// the rover climbs and its height above the ground at the cell.
    pub fn shape_cells(&self, shape: &super::shapes::Shape) -> Vec<usize> {
        let b = shape.aabb();
        self.cells_in(b.min[0], b.min[1], b.max[0], b.max[1])
            .into_iter()
            .filter(|&c| {
                let (x, y) = (
                    self.origin[0] + ((c % self.nx) as f64 + 0.5) * self.cell,
                    self.origin[1] + ((c / self.nx) as f64 + 0.5) * self.cell,
                );
                let g = self.ground[c] as f64;
                let (lo, hi) = (g + self.climb, g + self.height);
                // The middle of where the solid and the band overlap.
                let z = (b.min[2].max(lo) + b.max[2].min(hi)) / 2.0;
                b.max[2] >= lo && b.min[2] <= hi && shape.distance(&Point::new(x, y, z)) <= self.cell * 0.5
            })
            .collect()
    }

    /// This grid with the cells `cells` blocked as obstacles as well (what a
    /// sensor found, or a scenario's known obstacles), widened and
    /// connected again.
    pub fn with_obstacles(&self, cells: impl IntoIterator<Item = usize>) -> Self {
        let mut g = self.clone();
        let mut added = false;
        for c in cells {
            if c < g.blocked.len() && !g.blocked[c] {
                g.blocked[c] = true;
                g.reason[c] = Blocked::Obstacle as u8;
                g.stats.obstacle += 1;
                added = true;
            }
        }
        if !added {
            return g;
        }
        let r = (g.inflate / g.cell).ceil() as i64;
        let inflated = dilate_disc(&g.blocked, g.nx, g.ny, r, g.inflate / g.cell);
        g.stats.blocked_after_inflation = inflated.iter().filter(|b| **b).count();
        g.component = label_components(&inflated, g.nx, g.ny);
        g.stats.components = g.component.iter().copied().max().unwrap_or(0) as usize;
        g.grid = GridWorld::from_cells(g.nx, g.ny, inflated).expect("sizes match and are non-zero");
        g
    }

    /// The drivable share of the street area (cells with ground returns,
    /// not under a roof).
    pub fn street_drivable_fraction(&self) -> f64 {
        self.stats.street_drivable as f64 / self.stats.street_cells.max(1) as f64
    }

    /// Why each cell is blocked before inflation ([`Blocked`]; `None`
    /// free or blocked only by the rover's width), row by row from the
    /// origin, for drawing.
    pub fn cell_reason(&self, c: usize) -> Option<Blocked> {
        Blocked::from_code(self.reason[c])
    }

    /// The drivable component of cell `c` (0: not drivable).
    pub fn cell_component(&self, c: usize) -> u32 {
        self.component[c]
    }

    fn cell_index(&self, p: &Point) -> Option<usize> {
        let c = self.to_cell(p);
        let inside = c.x >= 0.0 && c.y >= 0.0 && c.x < self.nx as f64 && c.y < self.ny as f64;
        inside.then(|| c.y as usize * self.nx + c.x as usize)
    }

    /// The drivable component a ground position lies in (`None`: blocked or off the grid).
    pub fn component_at(&self, p: &Point) -> Option<u32> {
        self.cell_index(p).map(|i| self.component[i]).filter(|c| *c != 0)
    }

    /// Can the rover get from `a` to `b` at all (the same drivable component)?
    pub fn connected(&self, a: &Point, b: &Point) -> bool {
        matches!((self.component_at(a), self.component_at(b)), (Some(x), Some(y)) if x == y)
    }

    /// The cell centre of `a`'s component nearest to `target` (on the terrain).
    pub fn nearest_reachable(&self, a: &Point, target: &Point) -> Option<Point> {
        let label = self.component_at(a)?;
        let (tx, ty) = ((target.x - self.origin[0]) / self.cell, (target.y - self.origin[1]) / self.cell);
        let best = (0..self.component.len()).filter(|&i| self.component[i] == label).min_by(|&i, &j| {
            let d = |k: usize| ((k % self.nx) as f64 + 0.5 - tx).hypot((k / self.nx) as f64 + 0.5 - ty);
            d(i).total_cmp(&d(j))
        })?;
        let x = self.origin[0] + ((best % self.nx) as f64 + 0.5) * self.cell;
        let y = self.origin[1] + ((best / self.nx) as f64 + 0.5) * self.cell;
        Some(Point::new(x, y, self.ground_at(x, y)))
    }

    /// What separates `a` from `b`: along the crossing that passes the
    /// fewest blocked cells (a 0-1 breadth-first search, free cells cost
    /// nothing), the most common reason its blocked cells are blocked and
    /// over what length — e.g. "no ground (a canal or a gap) along 12 m",
    /// or "a 0.30 m step (the rover climbs 0.09 m)".
    pub fn separation(&self, a: &Point, b: &Point) -> Separation {
        let (Some(from), Some(to)) = (self.cell_index(a), self.cell_index(b)) else {
            return Separation::EdgeOfScan;
        };
        let (nx, ny) = (self.nx as i64, self.ny as i64);
        let mut cost = vec![u32::MAX; self.component.len()];
        let mut parent = vec![usize::MAX; self.component.len()];
        let mut queue = std::collections::VecDeque::from([from]);
        cost[from] = 0;
        while let Some(c) = queue.pop_front() {
            if c == to {
                break;
            }
            let (x, y) = ((c % self.nx) as i64, (c / self.nx) as i64);
            for (dx, dy) in [(-1, 0), (1, 0), (0, -1), (0, 1), (-1, -1), (1, -1), (-1, 1), (1, 1)] {
                let (u, v) = (x + dx, y + dy);
                if u < 0 || v < 0 || u >= nx || v >= ny {
                    continue;
                }
                let k = (v * nx + u) as usize;
                let step = u32::from(self.component[k] == 0);
                if cost[c] + step < cost[k] {
                    cost[k] = cost[c] + step;
                    parent[k] = c;
                    if step == 0 { queue.push_front(k) } else { queue.push_back(k) }
                }
            }
        }
        let mut along = [0usize; 8];
        let mut highest_step = 0.0f32;
        let mut c = to;
        while c != from && c != usize::MAX {
            if self.component[c] == 0 {
                along[usize::from(self.reason[c])] += 1;
                if self.reason[c] == Blocked::Step as u8 {
                    highest_step = highest_step.max(self.step[c]);
                }
            }
            c = parent[c];
        }
        // A blocked cell's own reason first; cells blocked only by the
        // rover's width (0) when nothing else lies on the crossing.
        let real = along.iter().enumerate().skip(1).filter(|(_, c)| **c > 0).max_by_key(|(_, c)| **c);
        let (k, count) = real.unwrap_or((0, &along[0]));
        let length = (*count as f64 * self.cell).max(self.cell);
        match Blocked::from_code(k as u8) {
            Some(Blocked::Step) => Separation::Step { height: f64::from(highest_step), climb: self.climb },
            Some(b) => Separation::Blocked { by: b, length },
            None if *count > 0 => Separation::TooNarrow { length },
            None => Separation::AroundAnEnd,
        }
    }

    fn to_cell(&self, p: &Point) -> Point {
        Point::new((p.x - self.origin[0]) / self.cell, (p.y - self.origin[1]) / self.cell, 0.0)
    }

    /// Where [`GroundGrid::ground_at`] interpolates for `(x, y)`: the
    /// fractional cell, clamped to the grid.
    #[inline]
    fn ground_fraction(&self, x: f64, y: f64) -> (f64, f64) {
        let fx = ((x - self.origin[0]) / self.cell - 0.5).clamp(0.0, (self.nx - 1) as f64);
        let fy = ((y - self.origin[1]) / self.cell - 0.5).clamp(0.0, (self.ny - 1) as f64);
        (fx, fy)
    }

    /// Bounds on [`GroundGrid::ground_at`] at `(x, y)`, lowest and highest,
    /// from a table a 64th of the grid's size (so it stays in the cache
    /// where the heights do not): the heights it interpolates lie in them,
    /// and its result within rounding (far below a micrometre).
    pub fn ground_bounds_at(&self, x: f64, y: f64) -> (f64, f64) {
        let (fx, fy) = self.ground_fraction(x, y);
        let (i, j) = (fx as usize / TILE, fy as usize / TILE);
        let [lo, hi] = self.tiles[j * self.nx.div_ceil(TILE) + i];
        (lo as f64, hi as f64)
    }

    /// Ground height at `(x, y)`, bilinear between cell centres.
    pub fn ground_at(&self, x: f64, y: f64) -> f64 {
        let (fx, fy) = self.ground_fraction(x, y);
        // Both are at least 0: the cast truncates as `floor` would, without
        // its call.
        let (x0, y0) = (fx as usize, fy as usize);
        let (x1, y1) = ((x0 + 1).min(self.nx - 1), (y0 + 1).min(self.ny - 1));
        let (u, v) = (fx - x0 as f64, fy - y0 as f64);
        let g = |x: usize, y: usize| self.ground[y * self.nx + x] as f64;
        (1.0 - v) * ((1.0 - u) * g(x0, y0) + u * g(x1, y0)) + v * ((1.0 - u) * g(x0, y1) + u * g(x1, y1))
    }

    /// A path in the plane lifted onto the terrain.
    pub fn lift(&self, path: &[Point]) -> Vec<Point> {
        path.iter().map(|p| Point::new(p.x, p.y, self.ground_at(p.x, p.y))).collect()
    }

    /// The drivable cell centre nearest to `p` within `max_r` metres.
    pub fn nearest_drivable(&self, p: &Point, max_r: f64) -> Option<Point> {
        self.nearest_drivable_in(p, max_r, None)
    }

    /// The drivable cell centre nearest to `p` within `max_r` metres, in
    /// drivable component `component` when one is given.
    pub fn nearest_drivable_in(&self, p: &Point, max_r: f64, component: Option<u32>) -> Option<Point> {
        self.nearest_where(p, max_r, |k, _| component.is_none_or(|c| self.component[k] == c))
    }

    /// The drivable cell centre nearest to `p` within `max_r` metres where
    /// the rover may stop (see [`Self::why_not_stoppable`]), in drivable
    /// component `component` when one is given.
    pub fn nearest_stop(&self, p: &Point, max_r: f64, component: Option<u32>) -> Option<Point> {
        self.nearest_where(p, max_r, |k, q| {
            component.is_none_or(|c| self.component[k] == c) && self.why_not_stoppable(q).is_none()
        })
    }

    /// Why the rover cannot come to rest at `p`: any ground under its
    /// footprint (in any heading) steeper than it stops on.
    pub fn why_not_stoppable(&self, p: &Point) -> Option<Invalid> {
        let slope_deg = self.slope_within(p.x, p.y, self.stop_radius);
        let limit_deg = self.stop_slope_deg();
        (slope_deg > limit_deg + 1e-9).then_some(Invalid::SteepToStop { slope_deg, limit_deg })
    }

    /// The free cell centre nearest to `p` within `max_r` metres that `ok`
    /// accepts (given its index and centre).
    fn nearest_where(&self, p: &Point, max_r: f64, ok: impl Fn(usize, &Point) -> bool) -> Option<Point> {
        let c = self.to_cell(p);
        let (cx, cy) = (c.x.floor() as i64, c.y.floor() as i64);
        let rings = (max_r / self.cell).ceil() as i64;
        for r in 0..=rings {
            let mut best: Option<(f64, Point)> = None;
            for j in cy - r..=cy + r {
                for i in cx - r..=cx + r {
                    if (i - cx).abs() != r && (j - cy).abs() != r {
                        continue;
                    }
                    if i < 0 || j < 0 || i >= self.nx as i64 || j >= self.ny as i64 {
                        continue;
                    }
                    let q = Point::new(
                        self.origin[0] + (i as f64 + 0.5) * self.cell,
                        self.origin[1] + (j as f64 + 0.5) * self.cell,
                        0.0,
                    );
                    let k = j as usize * self.nx + i as usize;
                    let d = (q - Point::new(p.x, p.y, 0.0)).norm();
                    if best.is_none_or(|(bd, _)| d < bd) && self.is_free(&q) && ok(k, &q) {
                        best = Some((d, q));
                    }
                }
            }
            if let Some((_, q)) = best {
                return Some(Point::new(q.x, q.y, self.ground_at(q.x, q.y)));
            }
        }
        None
    }

    /// Fraction of the cells the planner may use.
    pub fn drivable_fraction(&self) -> f64 {
        1.0 - self.stats.blocked_after_inflation as f64 / self.stats.cells.max(1) as f64
    }

    /// Why a ground position (local frame, z ignored) is not drivable.
    pub fn why_blocked(&self, p: &Point) -> Option<Invalid> {
        let c = self.to_cell(p);
        if c.x < 0.0 || c.y < 0.0 || c.x >= self.nx as f64 || c.y >= self.ny as f64 {
            return Some(Invalid::OffGround);
        }
        let i = c.y as usize * self.nx + c.x as usize;
        if let Some(b) = Blocked::from_code(self.reason[i]) {
            return Some(Invalid::NotDrivable(b));
        }
        if !self.grid.is_free(&c) {
            return Some(Invalid::TooNarrow(self.nearest_reason(c.x, c.y)));
        }
        None
    }

    /// Why the blocked cell nearest to `(cx, cy)` (cell units) within the
    /// widening radius is blocked.
    fn nearest_reason(&self, cx: f64, cy: f64) -> Option<Blocked> {
        let r = (self.inflate / self.cell).ceil() as i64 + 1;
        let (i0, j0) = (cx.floor() as i64, cy.floor() as i64);
        let mut best: Option<(f64, u8)> = None;
        for j in (j0 - r).max(0)..=(j0 + r).min(self.ny as i64 - 1) {
            for i in (i0 - r).max(0)..=(i0 + r).min(self.nx as i64 - 1) {
                let code = self.reason[j as usize * self.nx + i as usize];
                let d = (i as f64 + 0.5 - cx).hypot(j as f64 + 0.5 - cy);
                if code != 0 && best.is_none_or(|(b, _)| d < b) {
                    best = Some((d, code));
                }
            }
        }
        best.and_then(|(_, code)| Blocked::from_code(code))
    }
}

impl CollisionWorld for GroundGrid {
    fn bounds(&self) -> Aabb {
        Aabb {
            min: [self.origin[0], self.origin[1], 0.0],
            max: [self.origin[0] + self.nx as f64 * self.cell, self.origin[1] + self.ny as f64 * self.cell, 0.0],
        }
    }
    fn dim(&self) -> usize {
        2
    }
    fn is_free(&self, p: &Point) -> bool {
        crate::geom::is_finite(p)
            && self.bounds().contains(&Point::new(p.x, p.y, 0.0))
            && self.grid.is_free(&self.to_cell(p))
    }
    fn first_hit(&self, a: &Point, b: &Point) -> Option<f64> {
        self.grid.first_hit(&self.to_cell(a), &self.to_cell(b))
    }
    fn why_invalid(&self, p: &Point) -> Option<Invalid> {
        if !crate::geom::is_finite(p) {
            return Some(Invalid::NonFinite);
        }
        self.why_blocked(p)
    }
}

/// What became of each class's returns: ground, obstacle, dropped or
/// neither (one row, class `None`, for a cloud without classes).
fn class_roles(
    cloud: &PointCloud,
    roles: &[Role],
    is_obstacle: &[bool],
    ground: &[f32],
    cells: &Cells,
) -> Vec<ClassRoles> {
    let class = cloud.attributes.classification.as_deref();
    let mut rows = [ClassRoles::default(); 256];
    for (i, (q, role)) in cloud.points.iter().zip(roles).enumerate() {
        let k = class.map_or(0, |c| c[i]) as usize;
        let row = &mut rows[k];
        let deck_ground = *role == Role::Deck
            && cells.index(q[0] as f64, q[1] as f64).is_some_and(|c| (q[2] - ground[c]).abs() <= terrain::DECK_BAND);
        match role {
            Role::Noise => row.dropped += 1,
            Role::Ground | Role::Water => row.ground += 1,
            _ if deck_ground => row.ground += 1,
            _ if is_obstacle[i] => row.obstacle += 1,
            _ => row.other += 1,
        }
    }
    rows.iter()
        .enumerate()
        .filter(|(_, r)| r.ground + r.obstacle + r.dropped + r.other > 0)
        .map(|(k, r)| ClassRoles { class: class.map(|_| k as u8), ..*r })
        .collect()
}

/// Widen blocked cells by a disc of `radius` cells (cell-to-cell distance
/// measured between the nearest points of the two cells).
fn dilate_disc(v: &[bool], nx: usize, ny: usize, r: i64, radius: f64) -> Vec<bool> {
    let mut offsets = Vec::new();
    for j in -r..=r {
        for i in -r..=r {
            let (dx, dy) = ((i.abs() - 1).max(0) as f64, (j.abs() - 1).max(0) as f64);
            if dx.hypot(dy) < radius {
                offsets.push((i, j));
            }
        }
    }
    let mut out = v.to_vec();
    for y in 0..ny as i64 {
        for x in 0..nx as i64 {
            if !v[y as usize * nx + x as usize] {
                continue;
            }
            for &(i, j) in &offsets {
                let (a, b) = (x + i, y + j);
                if a >= 0 && b >= 0 && a < nx as i64 && b < ny as i64 {
                    out[b as usize * nx + a as usize] = true;
                }
            }
        }
    }
    out
}

/// What separates two points on the ground ([`GroundGrid::separation`]).
#[derive(Debug, Clone, PartialEq)]
pub enum Separation {
    /// One of them lies outside the grid.
    EdgeOfScan,
    /// A step higher than the rover climbs (the highest on the crossing), m.
    Step { height: f64, climb: f64 },
    /// Cells blocked for this reason, over this length of the crossing, m.
    Blocked { by: Blocked, length: f64 },
    /// Ground the rover's width does not fit through, over this length, m.
    TooNarrow { length: f64 },
    /// Blocked ground around one of the two points.
    AroundAnEnd,
}

impl std::fmt::Display for Separation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let along = |f: &mut std::fmt::Formatter<'_>, what: &str, length: f64| {
            if length < 1.0 { write!(f, "{what} along {length:.2} m") } else { write!(f, "{what} along {length:.0} m") }
        };
        match self {
            Separation::EdgeOfScan => f.write_str("the edge of the scan"),
            Separation::Step { height, climb } => write!(f, "a {height:.2} m step (the rover climbs {climb:.2} m)"),
            Separation::Blocked { by, length } => along(f, by.describe(), *length),
            Separation::TooNarrow { length } => along(f, "ground too narrow for the rover", *length),
            Separation::AroundAnEnd => f.write_str("blocked ground around one of them"),
        }
    }
}

/// How far the footprint may move before [`NearCells`] queries the grid
/// again, m.
pub const SKIN: f64 = 0.25;

/// The clearance monitor's view of the solid cells near the rover: every
/// boundary cell (one with a side not shared with another solid cell)
/// whose square lies within the footprint's radius plus the cap plus
/// [`SKIN`] of the last query's centre. While the footprint stays within
/// [`SKIN`] of it, the nearest solid cell within the cap is among them (the
/// union's nearest point lies on a boundary cell, and every point of the
/// footprint is within its radius of the centre), so the answer is exact.
#[derive(Debug, Clone, Default)]
pub struct NearCells {
    anchor: Option<([f64; 2], f64, f64)>,
    /// Sorted by their distance from the anchor.
    cells: Vec<SolidCell>,
    /// Grid queries made (for tests and benchmarks).
    pub queries: usize,
}

impl NearCells {
    /// The distance from `f` to the nearest solid cell of `grid` (at most
    /// `cap`) and what that cell is. `grid` must be the same from call to
    /// call.
    pub fn distance(&mut self, grid: &GroundGrid, f: &Footprint, cap: f64) -> (f64, Option<Contact>) {
        if let Some(k) = grid.solid_at(f.centre[0], f.centre[1]) {
            return (0.0, Some(k));
        }
        let r = f.radius();
        let moved = |a: [f64; 2]| (f.centre[0] - a[0]).hypot(f.centre[1] - a[1]);
        let anchor = match self.anchor {
            Some((a, c, rr)) if c == cap && rr == r && moved(a) < SKIN => a,
            _ => {
                self.cells = grid.solid_boundary_cells(f.centre, r + cap + SKIN);
                self.anchor = Some((f.centre, cap, r));
                self.queries += 1;
                f.centre
            }
        };
        let (d, code) = nearest(&self.cells, grid.cell, f, moved(anchor), cap);
        (d, code.and_then(Contact::from_code))
    }
}

/// A small rover's ground grid of `cloud`, for tests here and elsewhere in
/// the crate.
#[cfg(test)]
pub(crate) fn test_grid(cloud: &PointCloud) -> GroundGrid {
    let surface = SurfaceModel::build(cloud, &super::surface::SurfaceParams::for_safe_distance(1.0)).unwrap();
    let p = GroundParams {
        cell: 0.25,
        step_height: 0.09,
        vehicle_height: 0.6,
        max_slope_deg: 15.0,
        inflate: 0.4,
        max_gap: 3.0,
        footprint: 0.6,
        stop_slope_deg: 10.0,
    };
    GroundGrid::build(cloud, &surface, &p).unwrap()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A flat 40 × 20 m yard with a 1 m wall across x = 20 (gap at y > 14),
    /// a pond (class 9) and a hole without points.
    fn yard() -> PointCloud {
        let mut pts = Vec::new();
        let mut cls = Vec::new();
        for i in 0..160 {
            for j in 0..80 {
                let (x, y) = (i as f64 * 0.25, j as f64 * 0.25);
                let hole = (30.0..34.0).contains(&x) && (2.0..6.0).contains(&y);
                if hole {
                    continue;
                }
                let pond = (5.0..9.0).contains(&x) && (12.0..16.0).contains(&y);
                pts.push(Point::new(x, y, 0.0));
                cls.push(if pond { CLASS_WATER } else { 2 });
            }
        }
        for j in 0..56 {
            for k in 1..5 {
                pts.push(Point::new(20.0, j as f64 * 0.25, k as f64 * 0.25));
                cls.push(1);
            }
        }
        let attributes = crate::cloud::Attributes { classification: Some(cls), ..Default::default() };
        PointCloud::from_file_coords("yard", pts.iter().map(|p| [p.x, p.y, p.z]), pts.len(), attributes).unwrap()
    }

    /// A flat 40 × 20 m yard split by a 1 m wall across x = 20, with or
    /// without a gap at y > 14.
    fn split_yard(gap: bool) -> PointCloud {
        let mut pts = Vec::new();
        for i in 0..160 {
            for j in 0..80 {
                pts.push(Point::new(i as f64 * 0.25, j as f64 * 0.25, 0.0));
            }
        }
        let n_ground = pts.len();
        let wall_to = if gap { 56 } else { 80 };
        for j in 0..wall_to {
            for k in 1..5 {
                pts.push(Point::new(20.0, j as f64 * 0.25, k as f64 * 0.25));
            }
        }
        let cls: Vec<u8> = (0..pts.len()).map(|k| if k < n_ground { 2 } else { 1 }).collect();
        let attributes = crate::cloud::Attributes { classification: Some(cls), ..Default::default() };
        PointCloud::from_file_coords("split", pts.iter().map(|p| [p.x, p.y, p.z]), pts.len(), attributes).unwrap()
    }

    #[test]
    fn components_say_when_the_goal_cannot_be_reached_and_why() {
        for gap in [true, false] {
            let cloud = split_yard(gap);
            let g = grid(&cloud);
            let local = |x: f64, y: f64| cloud.to_local(&Point::new(x, y, 0.0));
            let (a, b) = (local(10.0, 5.0), local(30.0, 5.0));
            assert_eq!(g.connected(&a, &b), gap, "gap {gap}");
            assert!(g.connected(&a, &local(15.0, 15.0)));
            if !gap {
                let why = g.separation(&a, &b);
                assert!(matches!(why, Separation::Blocked { by: Blocked::Obstacle, length } if length > 0.0), "{why}");
                let near = g.nearest_reachable(&a, &b).unwrap();
                assert!(near.x < b.x && (b.x - near.x) > 10.0 && (near.x - local(20.0, 0.0).x).abs() < 1.5, "{near:?}");
                // The planner is not even started.
                let params = crate::vehicle::ground_plan::ground_params(&g, 1.0);
                let t0 = std::time::Instant::now();
                let r = crate::vehicle::ground_plan::plan_on_ground(&g, a, b, &params, &crate::Control::default());
                assert!(
                    matches!(&r, Err(crate::vehicle::ground_plan::GroundPlanError::Unreachable { .. })),
                    "{:?}",
                    r.as_ref().err()
                );
                assert!(t0.elapsed().as_secs_f64() < 5.0);
            }
        }
    }

    /// The tiles' bounds hold the interpolated ground everywhere (inside
    /// the grid, on its edges and beyond, where it is clamped), and are
    /// tight enough to tell: on rolling ground most points' bounds are
    /// within a few centimetres.
    #[test]
    fn ground_bounds_hold_the_ground() {
        use rand::Rng;
        let mut pts = Vec::new();
        for i in 0..150 {
            for j in 0..110 {
                let (x, y) = (i as f64 * 0.25, j as f64 * 0.25);
                pts.push([x, y, 0.8 * (x / 5.0).sin() + 0.5 * (y / 3.0).cos() + 0.05 * x]);
            }
        }
        let cloud =
            PointCloud::from_file_coords("rolling", pts.iter().copied(), pts.len(), Default::default()).unwrap();
        let g = grid(&cloud);
        let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(4);
        let mut tight = 0;
        for _ in 0..20_000 {
            let (x, y) = (rng.random_range(-5.0..45.0), rng.random_range(-5.0..35.0));
            let h = g.ground_at(x, y);
            let (lo, hi) = g.ground_bounds_at(x, y);
            assert!(lo - 1e-9 <= h && h <= hi + 1e-9, "{h} outside {lo}..{hi} at ({x}, {y})");
            tight += usize::from(hi - lo < 0.5);
        }
        assert!(tight > 15_000, "{tight} tight bounds");
    }

    fn grid(cloud: &PointCloud) -> GroundGrid {
        super::test_grid(cloud)
    }

    #[test]
    fn walls_water_and_gaps_block_and_are_inflated() {
        let cloud = yard();
        let g = grid(&cloud);
        let local = |x: f64, y: f64| cloud.to_local(&Point::new(x, y, 0.0));
        assert!(g.is_free(&local(10.0, 5.0)));
        assert!(!g.is_free(&local(20.0, 5.0)), "wall");
        assert!(!g.is_free(&local(20.3, 5.0)), "inflated by the half-width");
        assert!(g.is_free(&local(21.0, 5.0)));
        assert!(!g.is_free(&local(7.0, 14.0)), "water");
        assert!(!g.is_free(&local(32.0, 4.0)), "no ground");
        assert!(g.stats.water > 0 && g.stats.no_data > 0 && g.stats.obstacle > 0);
        // Across the wall is blocked; through the gap is free.
        assert!(!g.segment_free(&local(10.0, 5.0), &local(25.0, 5.0)));
        assert!(g.segment_free(&local(10.0, 17.0), &local(25.0, 17.0)));
        let f =
            crate::world::Footprint { centre: [local(18.0, 5.0).x, local(18.0, 5.0).y], yaw: 0.0, half: [0.4, 0.25] };
        let (d, what) = g.footprint_distance(&f, 5.0);
        assert!((d - 1.6).abs() < 0.3 && what == Some(Contact::Obstacle), "{d} {what:?}");
        assert!(
            matches!(
                g.why_invalid(&local(20.0, 5.0)),
                Some(Invalid::NotDrivable(Blocked::Obstacle) | Invalid::TooNarrow(Some(Blocked::Obstacle)))
            ),
            "{:?}",
            g.why_invalid(&local(20.0, 5.0))
        );
        assert_eq!(g.why_invalid(&local(7.0, 14.0)), Some(Invalid::NotDrivable(Blocked::Water)));
    }

    #[test]
    fn the_planner_drives_around_the_wall_through_the_gap() {
        let cloud = yard();
        let g = grid(&cloud);
        let (a, b) = (cloud.to_local(&Point::new(12.0, 5.0, 0.0)), cloud.to_local(&Point::new(28.0, 5.0, 0.0)));
        let params = crate::PipelineParams {
            plan: crate::PlanParams::for_step(1.0),
            smooth: crate::smooth::SmoothParams { sample_spacing: 0.1, ..Default::default() },
            ..Default::default()
        };
        let r = crate::Pipeline::run(
            &g,
            Point::new(a.x, a.y, 0.0),
            Point::new(b.x, b.y, 0.0),
            &params,
            &crate::Control::default(),
        )
        .unwrap();
        let smooth = r.stage(crate::StageName::Smoothed).expect("smoothed");
        assert!(g.path_free(&smooth.points));
        let top = smooth.points.iter().map(|p| cloud.to_file(p).y).fold(f64::MIN, f64::max);
        assert!(top > 14.0, "went through the gap: {top}");
        let lifted = g.lift(&smooth.points);
        assert!(lifted.iter().all(|p| (cloud.to_file(p).z).abs() < 0.05));
    }
}
