//! Procedural city generator for test fixtures and scale tests.
//!
//! A grid of 40 m blocks with 12 m streets on flat ground (z = 0). Block
//! (1, 1) holds a 60 m tower; block (0, 0) two row houses split by a narrow
//! street; block (2, 0) a covered passage (a tunnel under a bridge deck,
//! class 17) between two long buildings; the other blocks hold buildings of
//! seeded random heights, or parks with trees. Surfaces are sampled on a
//! jittered grid. Facades are sampled only when asked (airborne scans barely
//! see them).

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use super::point_cloud::{Attributes, PointCloud};
use crate::geom::Point;

pub const BLOCK: f64 = 40.0;
pub const STREET: f64 = 12.0;
pub const PITCH: f64 = BLOCK + STREET;

#[derive(Debug, Clone)]
pub struct CityParams {
    /// Extent in x and y (metres); at least 3 blocks (156 m) each way.
    pub size: [f64; 2],
    /// Point spacing on ground and roofs (metres).
    pub spacing: f64,
    /// Point spacing on facades; `None` = hollow buildings (airborne-like).
    pub facade_spacing: Option<f64>,
    /// Width of the narrow street in block (0, 0).
    pub narrow_street: f64,
    /// Width and clear height of the covered passage in block (2, 0).
    pub tunnel_width: f64,
    pub tunnel_height: f64,
    pub tower_height: f64,
    pub seed: u64,
    /// File coordinates of the local origin (large, like a real CRS).
    pub origin: [f64; 3],
    /// Pavements this much higher than the road (kerbs), 0 = none: the
    /// blocks and a pavement of [`PAVEMENT`] around them are raised, the
    /// road is the rest of each street, m.
    pub kerb_height: f64,
    /// Normal noise on the ground's heights (σ), m.
    pub ground_noise: f64,
    /// Block (2, 2) holds a building around a closed courtyard.
    pub courtyard: bool,
}

/// Width of the raised pavement along each block, m.
pub const PAVEMENT: f64 = 2.5;

impl Default for CityParams {
    fn default() -> Self {
        Self {
            size: [3.0 * PITCH + STREET, 3.0 * PITCH + STREET],
            spacing: 0.5,
            facade_spacing: Some(0.5),
            narrow_street: 4.0,
            tunnel_width: 6.0,
            tunnel_height: 6.0,
            tower_height: 60.0,
            seed: 1,
            origin: [100_000.0, 400_000.0, 0.0],
            kerb_height: 0.0,
            ground_noise: 0.0,
            courtyard: false,
        }
    }
}

/// An axis-aligned building (local frame).
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Building {
    pub min: [f64; 2],
    pub max: [f64; 2],
    pub height: f64,
}

/// Where the generator put its features (local frame), for tests and demos.
#[derive(Debug, Clone, Serialize)]
pub struct CityLayout {
    pub buildings: Vec<Building>,
    pub tower: Building,
    /// x range and y range of the narrow street.
    pub narrow_street: ([f64; 2], [f64; 2]),
    /// x range, y range and clear height of the covered passage.
    pub tunnel: ([f64; 2], [f64; 2], f64),
    pub trees: Vec<[f64; 3]>,
    /// The closed courtyard's x and y ranges, when there is one.
    pub courtyard: Option<([f64; 2], [f64; 2])>,
}

struct Sampler {
    rng: ChaCha8Rng,
    xyz: Vec<[f64; 3]>,
    class: Vec<u8>,
}

impl Sampler {
    /// Jittered grid on the rectangle spanned by `o + u·a + v·b`, u, v ∈ [0, 1].
    fn rect(&mut self, o: Point, a: Point, b: Point, spacing: f64, class: u8) {
        let (la, lb) = (a.norm(), b.norm());
        let (na, nb) = ((la / spacing).ceil().max(1.0) as usize, (lb / spacing).ceil().max(1.0) as usize);
        for i in 0..na {
            for j in 0..nb {
                let u = (i as f64 + 0.5 + self.rng.random_range(-0.3..0.3)) / na as f64;
                let v = (j as f64 + 0.5 + self.rng.random_range(-0.3..0.3)) / nb as f64;
                let p = o + a * u + b * v;
                self.xyz.push([p.x, p.y, p.z]);
                self.class.push(class);
            }
        }
    }

    fn roof(&mut self, b: &Building, spacing: f64, class: u8) {
        let o = Point::new(b.min[0], b.min[1], b.height);
        self.rect(
            o,
            Point::new(b.max[0] - b.min[0], 0.0, 0.0),
            Point::new(0.0, b.max[1] - b.min[1], 0.0),
            spacing,
            class,
        );
    }

    fn walls(&mut self, b: &Building, z0: f64, spacing: f64, class: u8) {
        let h = Point::new(0.0, 0.0, b.height - z0);
        let c = [[b.min[0], b.min[1]], [b.max[0], b.min[1]], [b.max[0], b.max[1]], [b.min[0], b.max[1]]];
        for k in 0..4 {
            let (p, q) = (c[k], c[(k + 1) % 4]);
            self.rect(Point::new(p[0], p[1], z0), Point::new(q[0] - p[0], q[1] - p[1], 0.0), h, spacing, class);
        }
    }

    fn tree(&mut self, at: [f64; 2], spacing: f64) -> [f64; 3] {
        let crown = [at[0], at[1], 7.0];
        let r = 3.0;
        let n = (4.0 * std::f64::consts::PI * r * r / (spacing * spacing)) as usize;
        for _ in 0..n {
            // Uniform on the sphere, slightly inside (leaves).
            let z: f64 = self.rng.random_range(-1.0..1.0);
            let t: f64 = self.rng.random_range(0.0..std::f64::consts::TAU);
            let rr = r * self.rng.random_range(0.85..1.0);
            let s = (1.0 - z * z).sqrt();
            self.xyz.push([crown[0] + rr * s * t.cos(), crown[1] + rr * s * t.sin(), crown[2] + rr * z]);
            self.class.push(1);
        }
        let trunk = ((crown[2] - r) / spacing) as usize;
        for k in 0..trunk {
            self.xyz.push([at[0], at[1], k as f64 * spacing]);
            self.class.push(1);
        }
        crown
    }
}

/// Where the generator puts its features (its own frame: x, y from 0,
/// ground at 0), and the random stream after drawing them.
struct Plan {
    size: [f64; 2],
    nbx: usize,
    nby: usize,
    buildings: Vec<Building>,
    decks: Vec<Building>,
    park_blocks: Vec<([f64; 2], [f64; 2])>,
    tower: Building,
    narrow: ([f64; 2], [f64; 2]),
    tunnel: ([f64; 2], [f64; 2], f64),
    courtyard: Option<([f64; 2], [f64; 2])>,
}

fn lay_out(p: &CityParams) -> (Plan, ChaCha8Rng) {
    let nbx = (((p.size[0] - STREET) / PITCH).floor() as usize).max(3);
    let nby = (((p.size[1] - STREET) / PITCH).floor() as usize).max(3);
    let size = [p.size[0].max(nbx as f64 * PITCH + STREET), p.size[1].max(nby as f64 * PITCH + STREET)];
    let mut rng = ChaCha8Rng::seed_from_u64(p.seed);
    let block = |i: usize, j: usize| {
        let x0 = STREET + i as f64 * PITCH;
        let y0 = STREET + j as f64 * PITCH;
        ([x0, y0], [x0 + BLOCK, y0 + BLOCK])
    };
    let mut buildings = Vec::new();
    let mut decks = Vec::new();
    let mut park_blocks = Vec::new();
    let mut courtyard = None;
    // Tower.
    let (lo, hi) = block(1, 1);
    let tower = Building { min: lo, max: hi, height: p.tower_height };
    buildings.push(tower);
    // Narrow street: two row houses split along y at the block's middle.
    let (lo, hi) = block(0, 0);
    let mid = (lo[0] + hi[0]) / 2.0;
    let w = p.narrow_street / 2.0;
    buildings.push(Building { min: lo, max: [mid - w, hi[1]], height: 18.0 });
    buildings.push(Building { min: [mid + w, lo[1]], max: hi, height: 20.0 });
    let narrow = ([mid - w, mid + w], [lo[1], hi[1]]);
    // Covered passage: two long buildings along x, a deck over the gap.
    let (lo, hi) = block(2, 0);
    let mid = (lo[1] + hi[1]) / 2.0;
    let w = p.tunnel_width / 2.0;
    buildings.push(Building { min: lo, max: [hi[0], mid - w], height: 22.0 });
    buildings.push(Building { min: [lo[0], mid + w], max: hi, height: 24.0 });
    decks.push(Building { min: [lo[0], mid - w], max: [hi[0], mid + w], height: p.tunnel_height });
    let tunnel = ([lo[0], hi[0]], [mid - w, mid + w], p.tunnel_height);
    for i in 0..nbx {
        for j in 0..nby {
            if (i, j) == (1, 1) || (i, j) == (0, 0) || (i, j) == (2, 0) {
                continue;
            }
            let (lo, hi) = block(i, j);
            if (i, j) == (2, 2) && p.courtyard {
                // Drawn as any block would be (the others stay the same),
                // then a ring of four wings around a 16 m courtyard.
                if rng.random::<f64>() >= 0.2 {
                    let _: f64 = rng.random_range(8.0..30.0);
                }
                let h = 15.0;
                let (a, b) = ([lo[0] + 2.0, lo[1] + 2.0], [hi[0] - 2.0, hi[1] - 2.0]);
                let (c0, c1) = ([lo[0] + 12.0, lo[1] + 12.0], [hi[0] - 12.0, hi[1] - 12.0]);
                buildings.push(Building { min: a, max: [b[0], c0[1]], height: h });
                buildings.push(Building { min: [a[0], c1[1]], max: b, height: h });
                buildings.push(Building { min: [a[0], c0[1]], max: [c0[0], c1[1]], height: h });
                buildings.push(Building { min: [c1[0], c0[1]], max: [b[0], c1[1]], height: h });
                courtyard = Some(([c0[0], c1[0]], [c0[1], c1[1]]));
            } else if (i, j) == (0, 1) || rng.random::<f64>() < 0.2 {
                park_blocks.push((lo, hi));
            } else {
                let h = rng.random_range(8.0..30.0f64).round();
                buildings.push(Building {
                    min: [lo[0] + 2.0, lo[1] + 2.0],
                    max: [hi[0] - 2.0, hi[1] - 2.0],
                    height: h,
                });
            }
        }
    }
    let plan = Plan { size, nbx, nby, buildings, decks, park_blocks, tower, narrow, tunnel, courtyard };
    (plan, rng)
}

/// Within a block or its pavement (everywhere when there are no kerbs).
fn on_pavement(p: &CityParams, x: f64, y: f64) -> bool {
    let near = |v: f64| {
        let r = (v - STREET).rem_euclid(PITCH);
        !(BLOCK + PAVEMENT..=PITCH - PAVEMENT).contains(&r)
    };
    p.kerb_height > 0.0 && near(x) && near(y)
}

/// Ground heights for the samples of one ground tile: raised on
/// pavements, with noise.
fn lay_ground(p: &CityParams, s: &mut Sampler, start: usize, covered: impl Fn(f64, f64) -> bool) {
    let mut k = start;
    while k < s.xyz.len() {
        let [x, y, _] = s.xyz[k];
        if covered(x, y) {
            s.xyz.swap_remove(k);
            s.class.swap_remove(k);
        } else {
            let noise =
                if p.ground_noise > 0.0 { p.ground_noise * crate::stats::standard_normal(&mut s.rng) } else { 0.0 };
            s.xyz[k][2] = if on_pavement(p, x, y) { p.kerb_height } else { 0.0 } + noise;
            k += 1;
        }
    }
}

/// Side of the ground tiles, m.
const GROUND_TILE: f64 = 4.0;

/// The trees of a park block.
fn park_trees(lo: [f64; 2], hi: [f64; 2]) -> impl Iterator<Item = [f64; 2]> {
    (0..3)
        .flat_map(move |a| (0..3).map(move |b| [lo[0] + 8.0 + a as f64 * 12.0, lo[1] + 8.0 + b as f64 * 12.0]))
        .filter(move |at| (hi[0] - at[0]) > 4.0 && (hi[1] - at[1]) > 4.0)
}

/// Generate the city: the cloud (classified) and where its features are.
pub fn generate(p: &CityParams) -> (PointCloud, CityLayout) {
    let (plan, rng) = lay_out(p);
    let Plan { size, buildings, decks, park_blocks, tower, narrow, tunnel, courtyard, .. } = plan;
    let mut s = Sampler { rng, xyz: Vec::new(), class: Vec::new() };
    // Ground, except under roofs and decks (airborne LiDAR cannot see there).
    let covered = |x: f64, y: f64| {
        buildings.iter().chain(&decks).any(|b| x >= b.min[0] && x < b.max[0] && y >= b.min[1] && y < b.max[1])
    };
    let tile = GROUND_TILE;
    let (ntx, nty) = ((size[0] / tile).ceil() as usize, (size[1] / tile).ceil() as usize);
    for i in 0..ntx {
        for j in 0..nty {
            let (x0, y0) = (i as f64 * tile, j as f64 * tile);
            let (tw, th) = ((size[0] - x0).min(tile), (size[1] - y0).min(tile));
            let start = s.xyz.len();
            s.rect(Point::new(x0, y0, 0.0), Point::new(tw, 0.0, 0.0), Point::new(0.0, th, 0.0), p.spacing, 2);
            // Drop the samples that fall under a roof; raise the pavements.
            lay_ground(p, &mut s, start, covered);
        }
    }
    for b in &buildings {
        s.roof(b, p.spacing, 6);
        if let Some(fs) = p.facade_spacing {
            s.walls(b, 0.0, fs, 6);
        }
    }
    for d in &decks {
        // Deck: top and underside (1 m thick), class 17 (bridge).
        s.roof(&Building { height: d.height + 1.0, ..*d }, p.spacing, 17);
        s.roof(d, p.spacing, 17);
    }
    let mut trees = Vec::new();
    for (lo, hi) in &park_blocks {
        for at in park_trees(*lo, *hi) {
            trees.push(s.tree(at, p.spacing));
        }
    }
    let n = s.xyz.len();
    let attributes = Attributes {
        classification: Some(s.class),
        intensity: Some(vec![1000; n]),
        rgb: None,
        return_number: Some(vec![1; n]),
    };
    let xyz = s.xyz.into_iter().map(|q| [q[0] + p.origin[0], q[1] + p.origin[1], q[2] + p.origin[2]]);
    let cloud = PointCloud::from_file_coords("<generated city>", xyz, n, attributes)
        .expect("the generated city has finite points");
    // Report the layout in the cloud's local frame.
    let shift = [p.origin[0] - cloud.origin[0], p.origin[1] - cloud.origin[1]];
    let mv = |b: &Building| Building {
        min: [b.min[0] + shift[0], b.min[1] + shift[1]],
        max: [b.max[0] + shift[0], b.max[1] + shift[1]],
        height: b.height + p.origin[2] - cloud.origin[2],
    };
    let layout = CityLayout {
        buildings: buildings.iter().map(mv).collect(),
        tower: mv(&tower),
        narrow_street: (
            [narrow.0[0] + shift[0], narrow.0[1] + shift[0]],
            [narrow.1[0] + shift[1], narrow.1[1] + shift[1]],
        ),
        tunnel: (
            [tunnel.0[0] + shift[0], tunnel.0[1] + shift[0]],
            [tunnel.1[0] + shift[1], tunnel.1[1] + shift[1]],
            tunnel.2 + p.origin[2] - cloud.origin[2],
        ),
        trees: trees.iter().map(|t| [t[0] + shift[0], t[1] + shift[1], t[2] + p.origin[2] - cloud.origin[2]]).collect(),
        courtyard: courtyard.map(|(x, y): ([f64; 2], [f64; 2])| {
            ([x[0] + shift[0], x[1] + shift[0]], [y[0] + shift[1], y[1] + shift[1]])
        }),
    };
    (cloud, layout)
}

/// Spacing that yields about `n` points for `params` (ground and roofs dominate).
pub fn spacing_for_points(params: &CityParams, n: usize) -> f64 {
    let area = params.size[0] * params.size[1];
    let facade_factor = if params.facade_spacing.is_some() { 1.6 } else { 1.0 };
    (area * facade_factor / n.max(1) as f64).sqrt()
}

/// The city generated strip by strip (rows of blocks, south to north),
/// each strip handed to `sink` as file coordinates and classes and then
/// dropped: a city of hundreds of millions of points in the memory of one
/// strip. The layout is [`generate`]'s; the sampling differs (each strip
/// draws from its own stream of the seed, so that strips are independent
/// of each other). Returns the layout in the generator's frame (file =
/// `params.origin` + local).
pub fn generate_in_strips<E>(
    p: &CityParams,
    mut sink: impl FnMut(&[[f64; 3]], &[u8]) -> Result<(), E>,
) -> Result<CityLayout, E> {
    let (plan, _) = lay_out(p);
    // Which buildings and decks stand on each block (each on one).
    let block_of = |x: f64, y: f64| -> Option<usize> {
        let (i, j) = (((x - STREET) / PITCH).floor(), ((y - STREET) / PITCH).floor());
        let inside = i >= 0.0 && j >= 0.0 && (i as usize) < plan.nbx && (j as usize) < plan.nby;
        inside.then(|| j as usize * plan.nbx + i as usize)
    };
    let mut on_block: Vec<Vec<Building>> = vec![Vec::new(); plan.nbx * plan.nby];
    for b in plan.buildings.iter().chain(&plan.decks) {
        if let Some(k) = block_of(b.min[0], b.min[1]) {
            on_block[k].push(*b);
        }
    }
    let covered = |x: f64, y: f64| {
        block_of(x, y)
            .is_some_and(|k| on_block[k].iter().any(|b| x >= b.min[0] && x < b.max[0] && y >= b.min[1] && y < b.max[1]))
    };
    let strip_of = |y: f64| ((y / PITCH).floor().max(0.0)) as usize;
    let tiles_per_strip = (PITCH / GROUND_TILE).round() as usize;
    let (ntx, nty) = ((plan.size[0] / GROUND_TILE).ceil() as usize, (plan.size[1] / GROUND_TILE).ceil() as usize);
    let strips = nty.div_ceil(tiles_per_strip).max(plan.nby);
    let mut trees = Vec::new();
    let mut file = Vec::new();
    for k in 0..strips {
        let mut rng = ChaCha8Rng::seed_from_u64(p.seed);
        rng.set_stream(k as u64 + 1);
        let mut s = Sampler { rng, xyz: Vec::new(), class: Vec::new() };
        for j in k * tiles_per_strip..((k + 1) * tiles_per_strip).min(nty) {
            for i in 0..ntx {
                let (x0, y0) = (i as f64 * GROUND_TILE, j as f64 * GROUND_TILE);
                let (tw, th) = ((plan.size[0] - x0).min(GROUND_TILE), (plan.size[1] - y0).min(GROUND_TILE));
                let start = s.xyz.len();
                s.rect(Point::new(x0, y0, 0.0), Point::new(tw, 0.0, 0.0), Point::new(0.0, th, 0.0), p.spacing, 2);
                lay_ground(p, &mut s, start, covered);
            }
        }
        for b in plan.buildings.iter().filter(|b| strip_of(b.min[1]) == k) {
            s.roof(b, p.spacing, 6);
            if let Some(fs) = p.facade_spacing {
                s.walls(b, 0.0, fs, 6);
            }
        }
        for d in plan.decks.iter().filter(|d| strip_of(d.min[1]) == k) {
            s.roof(&Building { height: d.height + 1.0, ..*d }, p.spacing, 17);
            s.roof(d, p.spacing, 17);
        }
        for (lo, hi) in plan.park_blocks.iter().filter(|(lo, _)| strip_of(lo[1]) == k) {
            for at in park_trees(*lo, *hi) {
                trees.push(s.tree(at, p.spacing));
            }
        }
        file.clear();
        file.extend(s.xyz.iter().map(|q| [q[0] + p.origin[0], q[1] + p.origin[1], q[2] + p.origin[2]]));
        sink(&file, &s.class)?;
    }
    Ok(CityLayout {
        buildings: plan.buildings,
        tower: plan.tower,
        narrow_street: plan.narrow,
        tunnel: plan.tunnel,
        trees,
        courtyard: plan.courtyard,
    })
}

/// A box holding every point [`generate_in_strips`] makes for `p` (file
/// coordinates): the footprint, and from below the lowest ground (ten
/// noise deviations) to above the highest roof or crown.
pub fn strip_bounds(p: &CityParams) -> ([f64; 3], [f64; 3]) {
    let (plan, _) = lay_out(p);
    let top = plan
        .buildings
        .iter()
        .map(|b| b.height)
        .chain(plan.decks.iter().map(|d| d.height + 1.0))
        .chain([10.0, p.kerb_height])
        .fold(0.0, f64::max);
    let low = -10.0 * p.ground_noise - 0.01;
    let high = top + 10.0 * p.ground_noise + 0.01;
    let o = p.origin;
    ([o[0], o[1], o[2] + low], [o[0] + plan.size[0], o[1] + plan.size[1], o[2] + high])
}
