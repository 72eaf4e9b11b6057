//! The terrain under a rover, as a ground surface that follows the terrain
//! and not its noise: from the cloud's ground returns (ground-class points,
//! or, in an unclassified cloud, the points near the surface model's
//! ground), interpolated across narrow holes, with slope, roughness and
//! steps judged over windows of many cells.
//!
//! - **Ground height**: the mean of a cell's ground returns; cells without
//!   any are filled by pull-push interpolation (means over 2×2, 4×4, …
//!   blocks, pushed back down bilinearly), which is smooth and costs two
//!   passes over a pyramid.
//! - **Holes**: a cell whose returns all come from above (a canopy, a roof,
//!   a deck) hides its ground, which is interpolated. A cell without any
//!   return is a gap in the scan: where a disc as wide as the maximum gap
//!   plus the spacing of the ground returns fits into the gaps and water
//!   around it (canals, the edge of the scan), it stays a gap; narrower
//!   holes are interpolated.
//! - **Bridges**: deck returns (classes 17 and 26) within a metre of the
//!   ground around them are ground (a bridge); higher decks are overpasses.
//! - **Slope and roughness**: a least-squares plane over the rover's
//!   footprint (a square window of its wheelbase or track, whichever is
//!   longer); the slope is the plane's gradient, the roughness the RMS of
//!   the heights about it.
//! - **Steps** (kerbs): at each edge between two cells, a fit of two
//!   levels sharing one slope across a window 3 m long and 2.75 m wide;
//!   the step is the jump between the levels. A constant slope gives none;
//!   5 cm of ground noise at one return per cell gives about 2 cm.

use super::surface::{CLASS_BRIDGE, CLASS_BRIDGE_NL, CLASS_GROUND, SurfaceModel};
use crate::cloud::PointCloud;

pub const CLASS_WATER: u8 = 9;
/// LAS 1.4's road-surface class: ground to a rover.
pub const CLASS_ROAD: u8 = 11;
/// Deck returns this close to the ground around them are a bridge, m.
pub(crate) const DECK_BAND: f32 = 1.0;
/// Unclassified clouds: returns this close above (and below) the surface
/// model's ground are ground returns, m.
const UNCLASSIFIED_BAND: [f32; 2] = [-0.5, 0.25];
/// Classified clouds: never-classified, unclassified and overlap returns
/// this close to the ground classes' surface are ground, m. Narrower above
/// than an unclassified cloud's band: the ground class gives the surface
/// to a few centimetres, and the foot of a wall or a fence left
/// unclassified must stay an obstacle.
const CANDIDATE_BAND: [f32; 2] = [-0.5, 0.15];
/// The step fit's window: this far each side of the edge, and this far
/// along it each way, m.
const STEP_ACROSS: f64 = 1.5;
const STEP_ALONG: f64 = 1.25;

/// What a cell's ground is known from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GroundSource {
    /// Ground returns in the cell.
    Returns,
    /// Interpolated: the ground was hidden, or the hole is narrow.
    Filled,
    /// Water returns (more than ground ones).
    Water,
    /// No return and too wide to fill: a real gap in the scan.
    Gap,
}

/// The grid the terrain is estimated on (the ground grid's).
#[derive(Debug, Clone, Copy)]
pub struct Cells {
    pub origin: [f64; 2],
    pub cell: f64,
    pub nx: usize,
    pub ny: usize,
}

impl Cells {
    pub fn index(&self, x: f64, y: f64) -> Option<usize> {
        let cx = ((x - self.origin[0]) / self.cell).floor();
        let cy = ((y - self.origin[1]) / self.cell).floor();
        let inside = cx >= 0.0 && cy >= 0.0 && cx < self.nx as f64 && cy < self.ny as f64;
        inside.then(|| cy as usize * self.nx + cx as usize)
    }
    pub fn centre(&self, c: usize) -> (f64, f64) {
        (
            self.origin[0] + ((c % self.nx) as f64 + 0.5) * self.cell,
            self.origin[1] + ((c / self.nx) as f64 + 0.5) * self.cell,
        )
    }
}

/// What the terrain estimate needs to know.
#[derive(Debug, Clone, Copy)]
pub struct TerrainParams {
    /// Holes without returns up to this wide are interpolated, m.
    pub max_gap: f64,
    /// The side of the square window slope and roughness are judged over, m.
    pub footprint: f64,
}

/// What each point of the cloud is to the rover.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum Role {
    Ground,
    Water,
    /// A bridge deck: ground if it lies near the ground around it.
    Deck,
    /// Anything else: an obstacle where it stands in the rover's band.
    Other,
    /// Noise (classes 7 and 18): dropped, neither ground nor obstacle.
    Noise,
    /// A classified cloud's never-classified, unclassified or overlap
    /// return, not yet judged: [`resolve_candidates`] makes it ground or
    /// other.
    Candidate,
}

/// LAS low-noise and high-noise classes: dropped.
pub const CLASS_LOW_NOISE: u8 = 7;
pub const CLASS_HIGH_NOISE: u8 = 18;
/// LAS ≤ 1.3's overlap class (a second flight line's returns).
pub const CLASS_OVERLAP: u8 = 12;

/// In a classified cloud, the classes whose returns near the ground are
/// ground candidates (never classified, unclassified, overlap): they go
/// through the same ground filter as an unclassified cloud.
fn candidate_class(c: u8) -> bool {
    matches!(c, 0 | 1 | CLASS_OVERLAP)
}

/// Each point's role: by class where the cloud has a ground class, else by
/// its height above the surface model's ground. In a classified cloud,
/// never-classified, unclassified and overlap returns (0, 1, 12) are
/// candidates for [`resolve_candidates`]; noise (7, 18) is dropped in both.
pub fn roles(cloud: &PointCloud, surface: &SurfaceModel) -> (Vec<Role>, bool) {
    let class = cloud.attributes.classification.as_deref();
    let classified = class.is_some_and(|k| k.iter().any(|&c| c == CLASS_GROUND || c == CLASS_ROAD));
    let by_height = |p: &[f32; 3], band: [f32; 2]| {
        let h = p[2] - surface.ground_at(p[0] as f64, p[1] as f64) as f32;
        if (band[0]..=band[1]).contains(&h) { Role::Ground } else { Role::Other }
    };
    let roles = cloud
        .points
        .iter()
        .enumerate()
        .map(|(i, p)| match class.map(|k| k[i]) {
            Some(CLASS_LOW_NOISE | CLASS_HIGH_NOISE) => Role::Noise,
            Some(CLASS_WATER) => Role::Water,
            Some(CLASS_GROUND | CLASS_ROAD) if classified => Role::Ground,
            Some(CLASS_BRIDGE | CLASS_BRIDGE_NL) if classified => Role::Deck,
            Some(c) if classified && !candidate_class(c) => Role::Other,
            _ if classified => Role::Candidate,
            _ => by_height(p, UNCLASSIFIED_BAND),
        })
        .collect();
    (roles, !classified)
}

/// The terrain estimate, per cell.
#[derive(Debug, Clone)]
pub struct Terrain {
    /// Ground height, filled everywhere (local frame).
    pub ground: Vec<f32>,
    pub source: Vec<GroundSource>,
    /// The footprint plane: its height at the cell centre and gradient.
    pub plane: Vec<f32>,
    pub gradient: Vec<[f32; 2]>,
    /// RMS of the ground about the plane, m.
    pub roughness: Vec<f32>,
    /// The largest step at the cell's four edges, m.
    pub step: Vec<f32>,
    /// Cells whose ground was interpolated.
    pub filled: usize,
}

impl Terrain {
    /// The plane's height at `(x, y)` in cell `c`.
    pub fn plane_at(&self, g: &Cells, c: usize, x: f64, y: f64) -> f64 {
        let (cx, cy) = g.centre(c);
        let [gx, gy] = self.gradient[c];
        self.plane[c] as f64 + gx as f64 * (x - cx) + gy as f64 * (y - cy)
    }
}

/// How far the ground candidates of a classified cloud (classes 0, 1 and
/// 12) that became ground lie above its ground classes, class by class: a
/// second flight line's strip commonly sits a few centimetres above the
/// first, and mixing the two would give the ground phantom bumps where one
/// strip has no return. The ground classes define a cell's ground where
/// they have returns; a strip's candidates, less its offset, fill the rest. Each is the median, over the class's ground
/// returns in cells that have ground-class returns too, of the height
/// above that cell's ground-class mean; none below
/// [`MIN_OFFSET_SAMPLES`] such returns.
#[derive(Debug, Clone, Copy, Default)]
pub struct Offsets {
    shift: [Option<f32>; 3],
    /// The cloud's candidates were judged (a classified cloud).
    resolved: bool,
}

const MIN_OFFSET_SAMPLES: usize = 50;

impl Offsets {
    fn slot(class: u8) -> Option<usize> {
        match class {
            0 => Some(0),
            1 => Some(1),
            CLASS_OVERLAP => Some(2),
            _ => None,
        }
    }
    fn of(&self, class: u8) -> Option<f32> {
        Self::slot(class).and_then(|k| self.shift[k])
    }
}

/// Judge a classified cloud's ground candidates with the ground filter:
/// ground when they lie within [`CANDIDATE_BAND`] of the ground classes'
/// surface on `g` (each cell's mean, interpolated where a cell has none)
/// and no higher above it than `climb` (what the rover drives over
/// anyway: a higher one may be an obstacle's foot), other beyond; returns
/// the candidates' offsets.
pub fn resolve_candidates(
    cloud: &PointCloud,
    surface: &SurfaceModel,
    roles: &mut [Role],
    g: &Cells,
    climb: f64,
) -> Offsets {
    let band = [CANDIDATE_BAND[0], CANDIDATE_BAND[1].min(climb as f32)];
    let Some(class) = cloud.attributes.classification.as_deref() else { return Offsets::default() };
    if !roles.contains(&Role::Candidate) {
        return Offsets::default();
    }
    let n = g.nx * g.ny;
    let (mut sum, mut count) = (vec![0.0f64; n], vec![0u32; n]);
    for (q, role) in cloud.points.iter().zip(roles.iter()) {
        if *role == Role::Ground
            && let Some(k) = g.index(q[0] as f64, q[1] as f64)
        {
            sum[k] += q[2] as f64;
            count[k] += 1;
        }
    }
    let mut reference: Vec<f32> =
        sum.iter().zip(&count).map(|(s, &k)| if k > 0 { (s / k as f64) as f32 } else { f32::NAN }).collect();
    pull_push(&mut reference, g.nx, g.ny, |c| {
        let (x, y) = g.centre(c);
        surface.ground_at(x, y) as f32
    });
    let cell = |q: &[f32; 3]| g.index(q[0] as f64, q[1] as f64);
    // Each candidate class's heights above the ground classes, where both
    // have returns and within the filter's band: a second strip lies
    // there as a whole, shifted; the returns of other things spread.
    let mut diffs: [Vec<f32>; 3] = Default::default();
    for (i, (q, role)) in cloud.points.iter().zip(roles.iter()).enumerate() {
        if let (Role::Candidate, Some(slot), Some(k)) = (role, Offsets::slot(class[i]), cell(q))
            && count[k] > 0
        {
            let h = q[2] - reference[k];
            if (CANDIDATE_BAND[0]..=CANDIDATE_BAND[1]).contains(&h) {
                diffs[slot].push(h);
            }
        }
    }
    let mut out = Offsets { resolved: true, ..Default::default() };
    for (slot, d) in diffs.iter_mut().enumerate() {
        out.shift[slot] = strip_offset(d);
    }
    // A candidate is ground when, less its strip's offset, it lies no
    // higher above the ground classes than the rover climbs.
    for (i, (q, role)) in cloud.points.iter().zip(roles.iter_mut()).enumerate() {
        if *role != Role::Candidate {
            continue;
        }
        let ground = cell(q).is_some_and(|k| {
            let h = q[2] - reference[k] - out.of(class[i]).unwrap_or(0.0);
            (band[0]..=band[1]).contains(&h)
        });
        *role = if ground { Role::Ground } else { Role::Other };
    }
    out
}

/// The offset of a strip whose heights above the ground classes are `d`:
/// their median, when they cluster as one shifted surface does (half of
/// them within [`STRIP_SPREAD`] of it); none when they spread (the feet of
/// objects, low growth) or are too few.
fn strip_offset(d: &mut [f32]) -> Option<f32> {
    if d.len() < MIN_OFFSET_SAMPLES {
        return None;
    }
    let q = |d: &mut [f32], at: usize| *d.select_nth_unstable_by(at, f32::total_cmp).1;
    let (lo, mid, hi) = (q(d, d.len() / 4), q(d, d.len() / 2), q(d, 3 * d.len() / 4));
    (hi - lo <= 2.0 * STRIP_SPREAD).then_some(mid)
}

/// A strip's returns lie this close to its median height (the inner half
/// of them), m: a few centimetres of ranging noise.
const STRIP_SPREAD: f32 = 0.02;

/// Estimate the terrain of `cloud` on `g`.
pub fn estimate(
    cloud: &PointCloud,
    surface: &SurfaceModel,
    roles: &[Role],
    offsets: &Offsets,
    g: &Cells,
    p: &TerrainParams,
) -> Terrain {
    let n = g.nx * g.ny;
    let mut sum = vec![0.0f64; n];
    let mut count = vec![0u32; n];
    let mut water = vec![0u32; n];
    let mut any = vec![false; n];
    let cell_of = |q: &[f32; 3]| g.index(q[0] as f64, q[1] as f64);
    let class = cloud.attributes.classification.as_deref();
    let (mut cand_sum, mut cand_count) = (vec![0.0f64; n], vec![0u32; n]);
    for (i, (q, role)) in cloud.points.iter().zip(roles).enumerate() {
        let Some(c) = cell_of(q) else { continue };
        if *role == Role::Noise {
            continue;
        }
        any[c] = true;
        match role {
            Role::Ground => match class.filter(|_| offsets.resolved).map(|k| k[i]).filter(|&k| candidate_class(k)) {
                // A strip's return: its height less the strip's offset. A
                // candidate of a class that forms no strip (the feet of
                // objects, low growth) is ground to the rover but gives
                // no height.
                Some(k) => {
                    if let Some(shift) = offsets.of(k) {
                        cand_sum[c] += (q[2] - shift) as f64;
                        cand_count[c] += 1;
                    }
                }
                None => {
                    sum[c] += q[2] as f64;
                    count[c] += 1;
                }
            },
            Role::Water => water[c] += 1,
            _ => {}
        }
    }
    // The ground classes define a cell's ground; candidates fill the cells
    // that have none (where one strip or class has no return).
    for c in 0..n {
        if count[c] == 0 && cand_count[c] > 0 {
            (sum[c], count[c]) = (cand_sum[c], cand_count[c]);
        }
    }
    drop((cand_sum, cand_count));
    let fallback = |c: usize| {
        let (x, y) = g.centre(c);
        surface.ground_at(x, y) as f32
    };
    let mean = |sum: &[f64], count: &[u32]| -> Vec<f32> {
        sum.iter().zip(count).map(|(s, &k)| if k > 0 { (s / k as f64) as f32 } else { f32::NAN }).collect()
    };
    let mut ground = mean(&sum, &count);
    pull_push(&mut ground, g.nx, g.ny, fallback);
    // Bridge decks near the ground around them are ground.
    let mut decks = false;
    for (q, role) in cloud.points.iter().zip(roles) {
        if *role != Role::Deck {
            continue;
        }
        if let Some(c) = cell_of(q)
            && (q[2] - ground[c]).abs() <= DECK_BAND
        {
            sum[c] += q[2] as f64;
            count[c] += 1;
            decks = true;
        }
    }
    if decks {
        ground = mean(&sum, &count);
        pull_push(&mut ground, g.nx, g.ny, fallback);
    }
    let source = sources(&count, &water, &any, g, p.max_gap);
    let filled = source.iter().filter(|s| **s == GroundSource::Filled).count();
    let (plane, gradient, roughness) = footprint_planes(&ground, g, p.footprint);
    let step = steps(&ground, g);
    Terrain { ground, source, plane, gradient, roughness, step, filled }
}

/// Which cells have ground, which were filled, which are water or gaps.
fn sources(count: &[u32], water: &[u32], any: &[bool], g: &Cells, max_gap: f64) -> Vec<GroundSource> {
    let (nx, ny) = (g.nx, g.ny);
    let mut src: Vec<GroundSource> = (0..count.len())
        .map(|c| {
            if water[c] > count[c] {
                GroundSource::Water
            } else if count[c] > 0 {
                GroundSource::Returns
            } else if any[c] {
                // Returns, all from above: the ground is hidden, not missing.
                GroundSource::Filled
            } else {
                GroundSource::Gap
            }
        })
        .collect();
    // A gap is real where a disc of the maximum gap's width fits in it
    // (with the water around it): the morphological opening of the wet
    // cells. What the disc cannot reach (holes, the stripes between scan
    // lines, the rim of a canal's shadow) is interpolated.
    // The disc's radius counts from the returns around the hole, so half
    // the spacing between returns is added (a sparse scan's returns lie
    // farther from the middle of the same hole).
    let wet = |s: GroundSource| matches!(s, GroundSource::Gap | GroundSource::Water);
    let returns: u64 = count.iter().map(|&k| u64::from(k)).sum();
    let area = (nx * ny) as f64 * g.cell * g.cell;
    let spacing = (area / returns.max(1) as f64).sqrt().min(max_gap);
    let radius = ((max_gap + spacing) / 2.0 / g.cell) as f32;
    let mut d: Vec<f32> = src.iter().map(|s| if wet(*s) { f32::INFINITY } else { 0.0 }).collect();
    chamfer(&mut d, nx, ny);
    let mut to_core: Vec<f32> = d.iter().map(|&v| if v > radius { 0.0 } else { f32::INFINITY }).collect();
    chamfer(&mut to_core, nx, ny);
    for c in 0..src.len() {
        if src[c] == GroundSource::Gap && to_core[c] > radius + 0.5 {
            src[c] = GroundSource::Filled;
        }
    }
    src
}

/// Two-pass chamfer distance transform in place (0 at the sources).
fn chamfer(d: &mut [f32], nx: usize, ny: usize) {
    const DIAG: f32 = std::f32::consts::SQRT_2;
    for y in 0..ny {
        for x in 0..nx {
            let c = y * nx + x;
            let mut v = d[c];
            if x > 0 {
                v = v.min(d[c - 1] + 1.0);
            }
            if y > 0 {
                v = v.min(d[c - nx] + 1.0);
                if x > 0 {
                    v = v.min(d[c - nx - 1] + DIAG);
                }
                if x + 1 < nx {
                    v = v.min(d[c - nx + 1] + DIAG);
                }
            }
            d[c] = v;
        }
    }
    for y in (0..ny).rev() {
        for x in (0..nx).rev() {
            let c = y * nx + x;
            let mut v = d[c];
            if x + 1 < nx {
                v = v.min(d[c + 1] + 1.0);
            }
            if y + 1 < ny {
                v = v.min(d[c + nx] + 1.0);
                if x + 1 < nx {
                    v = v.min(d[c + nx + 1] + DIAG);
                }
                if x > 0 {
                    v = v.min(d[c + nx - 1] + DIAG);
                }
            }
            d[c] = v;
        }
    }
}

/// Fill the NaN cells of `z` by pull-push: each coarser level holds the
/// mean of its children that have data; going back down, an empty cell
/// takes its parent level's value, interpolated bilinearly. Where the whole
/// grid is empty, `fallback` gives the heights.
pub fn pull_push(z: &mut [f32], nx: usize, ny: usize, fallback: impl Fn(usize) -> f32) {
    if z.iter().all(|v| v.is_nan()) {
        for (c, v) in z.iter_mut().enumerate() {
            *v = fallback(c);
        }
        return;
    }
    let mut levels: Vec<(Vec<f32>, usize, usize)> = vec![(z.to_vec(), nx, ny)];
    while let Some((v, w, h)) = levels.last()
        && (*w > 1 || *h > 1)
    {
        let (pw, ph) = (w.div_ceil(2), h.div_ceil(2));
        let mut parent = vec![f32::NAN; pw * ph];
        for py in 0..ph {
            for px in 0..pw {
                let (mut s, mut k) = (0.0f64, 0u32);
                for y in 2 * py..(2 * py + 2).min(*h) {
                    for x in 2 * px..(2 * px + 2).min(*w) {
                        let q = v[y * w + x];
                        if !q.is_nan() {
                            s += q as f64;
                            k += 1;
                        }
                    }
                }
                if k > 0 {
                    parent[py * pw + px] = (s / k as f64) as f32;
                }
            }
        }
        levels.push((parent, pw, ph));
    }
    for l in (0..levels.len() - 1).rev() {
        let (upper, rest) = levels.split_at_mut(l + 1);
        let (child, w, h) = &mut upper[l];
        let (parent, pw, ph) = &rest[0];
        for y in 0..*h {
            for x in 0..*w {
                let c = y * *w + x;
                if child[c].is_nan() {
                    child[c] = bilinear(parent, *pw, *ph, (x as f64 + 0.5) / 2.0 - 0.5, (y as f64 + 0.5) / 2.0 - 0.5);
                }
            }
        }
    }
    z.copy_from_slice(&levels[0].0);
}

/// Bilinear sample of a filled grid at fractional cell coordinates (cell
/// centres at integers), clamped to the grid.
fn bilinear(v: &[f32], w: usize, h: usize, fx: f64, fy: f64) -> f32 {
    let fx = fx.clamp(0.0, (w - 1) as f64);
    let fy = fy.clamp(0.0, (h - 1) as f64);
    let (x0, y0) = (fx.floor() as usize, fy.floor() as usize);
    let (x1, y1) = ((x0 + 1).min(w - 1), (y0 + 1).min(h - 1));
    let (u, t) = (fx - x0 as f64, fy - y0 as f64);
    let g = |x: usize, y: usize| v[y * w + x] as f64;
    ((1.0 - t) * ((1.0 - u) * g(x0, y0) + u * g(x1, y0)) + t * ((1.0 - u) * g(x0, y1) + u * g(x1, y1))) as f32
}

/// Correlate `v` with the separable kernel `kx ⊗ ky` (centred, odd or even
/// lengths with `offset` taps before the centre), edges replicated.
fn separable(v: &[f64], nx: usize, ny: usize, kx: (&[f64], usize), ky: (&[f64], usize)) -> Vec<f64> {
    let clamp = |i: i64, n: usize| i.clamp(0, n as i64 - 1) as usize;
    let mut tmp = vec![0.0; v.len()];
    for y in 0..ny {
        let row = &v[y * nx..(y + 1) * nx];
        for x in 0..nx {
            tmp[y * nx + x] =
                kx.0.iter().enumerate().map(|(k, w)| w * row[clamp(x as i64 + k as i64 - kx.1 as i64, nx)]).sum();
        }
    }
    let mut out = vec![0.0; v.len()];
    for y in 0..ny {
        for x in 0..nx {
            out[y * nx + x] =
                ky.0.iter()
                    .enumerate()
                    .map(|(k, w)| w * tmp[clamp(y as i64 + k as i64 - ky.1 as i64, ny) * nx + x])
                    .sum();
        }
    }
    out
}

/// The least-squares plane over a square window of side `footprint`
/// around every cell: its height at the centre, its gradient, and the RMS
/// of the heights about it.
fn footprint_planes(ground: &[f32], g: &Cells, footprint: f64) -> (Vec<f32>, Vec<[f32; 2]>, Vec<f32>) {
    let (nx, ny) = (g.nx, g.ny);
    let r = ((footprint / 2.0 / g.cell).ceil() as usize).max(1);
    let side = 2 * r + 1;
    let ones = vec![1.0; side];
    let u: Vec<f64> = (0..side).map(|k| k as f64 - r as f64).collect();
    let su2: f64 = u.iter().map(|x| x * x).sum::<f64>() * side as f64;
    let count = (side * side) as f64;
    // Heights about their mean keep the squares well conditioned.
    let base = ground.iter().map(|&v| v as f64).sum::<f64>() / ground.len() as f64;
    let z: Vec<f64> = ground.iter().map(|&v| v as f64 - base).collect();
    let z2: Vec<f64> = z.iter().map(|v| v * v).collect();
    let s0 = separable(&z, nx, ny, (&ones, r), (&ones, r));
    let sx = separable(&z, nx, ny, (&u, r), (&ones, r));
    let sy = separable(&z, nx, ny, (&ones, r), (&u, r));
    let s2 = separable(&z2, nx, ny, (&ones, r), (&ones, r));
    let mut plane = Vec::with_capacity(z.len());
    let mut gradient = Vec::with_capacity(z.len());
    let mut rough = Vec::with_capacity(z.len());
    for c in 0..z.len() {
        let m = s0[c] / count;
        let (bx, by) = (sx[c] / su2, sy[c] / su2);
        let residual = s2[c] - count * m * m - bx * sx[c] - by * sy[c];
        plane.push((m + base) as f32);
        gradient.push([(bx / g.cell) as f32, (by / g.cell) as f32]);
        rough.push((residual.max(0.0) / count).sqrt() as f32);
    }
    (plane, gradient, rough)
}

/// The weights that give the step of a two-level, one-slope fit to the
/// `w` samples each side of a middle one (which gets no weight: the step
/// may lie anywhere in it, and a cell that straddles a kerb holds returns
/// of both levels).
fn step_kernel(w: usize) -> Vec<f64> {
    use nalgebra::{DMatrix, Matrix3};
    let n = 2 * w + 1;
    let x = DMatrix::from_fn(n, 3, |i, j| {
        let u = i as f64 - w as f64;
        match (j, u == 0.0) {
            (_, true) => 0.0,
            (0, _) => 1.0,
            (1, _) => u,
            _ => f64::from(u8::from(u > 0.0)),
        }
    });
    let xtx: Matrix3<f64> = (x.transpose() * &x).fixed_view::<3, 3>(0, 0).into();
    let inv = xtx.try_inverse().expect("the step design has full rank");
    (0..n).map(|i| (0..3).map(|j| inv[(2, j)] * x[(i, j)]).sum()).collect()
}

/// The mean of `v` over the cells from `before` cells before each cell to
/// `after` cells after it, along y (`along_y`) or x, of those on the grid;
/// NaN where fewer than `min` of them are. (Row-major throughout.)
fn mean_along(v: &[f64], nx: usize, ny: usize, (before, after, min): (usize, usize, usize), along_y: bool) -> Vec<f64> {
    let mut out = vec![0.0; v.len()];
    let window = |i: usize, len: usize| (i.saturating_sub(before), (i + after + 1).min(len));
    if along_y {
        let mut prefix = vec![0.0; (ny + 1) * nx];
        for y in 0..ny {
            for x in 0..nx {
                prefix[(y + 1) * nx + x] = prefix[y * nx + x] + v[y * nx + x];
            }
        }
        for y in 0..ny {
            let (lo, hi) = window(y, ny);
            for x in 0..nx {
                out[y * nx + x] = if hi - lo >= min {
                    (prefix[hi * nx + x] - prefix[lo * nx + x]) / (hi - lo) as f64
                } else {
                    f64::NAN
                };
            }
        }
    } else {
        let mut prefix = vec![0.0; nx + 1];
        for y in 0..ny {
            let row = &v[y * nx..(y + 1) * nx];
            for x in 0..nx {
                prefix[x + 1] = prefix[x] + row[x];
            }
            for x in 0..nx {
                let (lo, hi) = window(x, nx);
                out[y * nx + x] = if hi - lo >= min { (prefix[hi] - prefix[lo]) / (hi - lo) as f64 } else { f64::NAN };
            }
        }
    }
    out
}

/// The largest step across each cell, in x or in y, m: the jump between
/// the levels either side of it, averaged along the step over a window
/// centred on the cell or ending at it either way. A cell is judged only
/// where the fit's window across it lies on the grid (along it, the window
/// is cut at the grid's edge).
fn steps(ground: &[f32], g: &Cells) -> Vec<f32> {
    let (nx, ny) = (g.nx, g.ny);
    let w = ((STEP_ACROSS / g.cell).round() as usize).max(2);
    let l = ((STEP_ALONG / g.cell).round() as usize).max(1);
    let k = step_kernel(w);
    let z: Vec<f64> = ground.iter().map(|&v| v as f64).collect();
    let mut step = vec![0.0f32; z.len()];
    let mut keep = |c: usize, s: f64| {
        if !s.is_nan() {
            step[c] = step[c].max(s.abs() as f32);
        }
    };
    // (Near the grid's edge the centred window may be cut to l + 1 cells;
    // the one-sided ones must be whole.)
    for along in [(l, l, l + 1), (2 * l, 0, 2 * l + 1), (0, 2 * l, 2 * l + 1)] {
        // Steps across x: means along y, the kernel along each row.
        let means = mean_along(&z, nx, ny, along, true);
        for y in 0..ny {
            let row = &means[y * nx..(y + 1) * nx];
            for x in w..nx.saturating_sub(w) {
                keep(y * nx + x, k.iter().zip(&row[x - w..=x + w]).map(|(a, b)| a * b).sum());
            }
        }
        // Steps across y: means along x, the kernel down the columns (a
        // row of sums at a time).
        let means = mean_along(&z, nx, ny, along, false);
        let mut acc = vec![0.0; nx];
        for y in w..ny.saturating_sub(w) {
            acc.iter_mut().for_each(|a| *a = 0.0);
            for (t, kt) in k.iter().enumerate() {
                let row = &means[(y + t - w) * nx..(y + t - w + 1) * nx];
                acc.iter_mut().zip(row).for_each(|(a, m)| *a += kt * m);
            }
            for (x, s) in acc.iter().enumerate() {
                keep(y * nx + x, *s);
            }
        }
    }
    step
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pull_push_fills_holes_smoothly_and_keeps_data() {
        // A plane z = 0.1 x with every third cell known.
        let (nx, ny) = (30, 20);
        let mut z: Vec<f32> = (0..nx * ny).map(|c| if c % 3 == 0 { 0.1 * (c % nx) as f32 } else { f32::NAN }).collect();
        pull_push(&mut z, nx, ny, |_| 0.0);
        for (c, got) in z.iter().enumerate() {
            let want = 0.1 * (c % nx) as f32;
            if c % 3 == 0 {
                assert_eq!(*got, want);
            }
            // Interior cells interpolate the plane closely.
            let x = c % nx;
            if (2..nx - 2).contains(&x) {
                assert!((got - want).abs() < 0.15, "cell {c}: {got} vs {want}");
            }
        }
    }

    #[test]
    fn the_step_kernel_measures_steps_and_ignores_slopes() {
        let w = 6;
        let k = step_kernel(w);
        let u = |i: usize| i as f64 - w as f64;
        let slope: f64 = (0..=2 * w).map(|i| k[i] * (3.0 + 0.7 * u(i))).sum();
        // The middle sample may hold anything (both levels).
        let level = |u: f64| {
            if u > 0.0 {
                0.12
            } else if u == 0.0 {
                0.07
            } else {
                0.0
            }
        };
        let step: f64 = (0..=2 * w).map(|i| k[i] * (0.2 * u(i) + level(u(i)))).sum();
        assert!(slope.abs() < 1e-9, "{slope}");
        assert!((step - 0.12).abs() < 1e-9, "{step}");
        assert_eq!(k[w], 0.0);
    }

    #[test]
    fn the_chamfer_distance_grows_away_from_the_sources() {
        let (nx, ny) = (9, 9);
        let mut d = vec![f32::INFINITY; nx * ny];
        d[4 * nx + 4] = 0.0;
        chamfer(&mut d, nx, ny);
        assert_eq!(d[4 * nx + 8], 4.0);
        assert!((d[0] - 4.0 * std::f32::consts::SQRT_2).abs() < 1e-5);
    }
}
