//! What a vehicle's sensor found that its prior map lacks: a voxel hash
//! that remembers returns and forgets voxels that later rays pass
//! through (so a moving obstacle leaves no ghost wall behind), as a
//! [`CollisionWorld`] to add to the prior one ([`super::shapes::Union`]).

use std::collections::HashMap;

use super::collision::{CollisionWorld, sphere_trace};
use crate::geom::{Aabb, Point, floor_i32};

type Cell = [i32; 3];
type Map<V> = HashMap<Cell, V, foldhash::fast::FixedState>;
/// A chunk's voxels, a bit each.
type Mask = [u64; (CHUNK * CHUNK * CHUNK / 64) as usize];

/// A return adds this much evidence to its voxel...
const HIT: u8 = 2;
/// ... up to this...
const MAX_EVIDENCE: u8 = 6;
/// ... and each ray that passes through the voxel takes one away; at 0 the
/// voxel is free again.
const PASS: u8 = 1;
/// Voxels per chunk edge: rays skip chunks without an occupied voxel.
const CHUNK: i32 = 8;
/// `is_free` refuses within this fraction of the safe distance beyond it,
/// as the sphere trace does.
const TRACE_TOLERANCE: f64 = 1e-3;

/// The sensed layer: occupied voxel cubes, kept at a safe distance.
#[derive(Debug, Clone)]
pub struct SensedMap {
    res: f64,
    safe: f64,
    bounds: Aabb,
    voxels: Map<u8>,
    /// Per chunk with an occupied voxel: which.
    chunks: Map<ChunkVoxels>,
    /// Cells spanned by every voxel ever occupied (a quick reject; grows
    /// only), and that box widened by a voxel, m.
    span: Option<(Cell, Cell)>,
    span_padded: Option<(Point, Point)>,
    /// A bit per chunk over a box of chunks round the span, set where the
    /// chunk holds a voxel: what a ray asks of every chunk it crosses,
    /// without hashing (none while the box would be too big).
    dense: Option<ChunkBits>,
    /// The occupied chunks one by one while they are few, remade when a
    /// chunk's voxels change (`None`: to be remade).
    few: Option<FewChunks>,
}

/// While at most this many chunks hold a voxel, a ray is tried against
/// each chunk's box ([`FewChunks`]) rather than walked chunk by chunk.
const FEW_CHUNKS: usize = 32;

/// The occupied chunks (at most [`FEW_CHUNKS`]): each one's key, bits and
/// box of voxels in metres, and the box round them all (what a ray is
/// tried against first). Unlike the span, it shrinks as voxels go: the
/// cells a moving obstacle has left need no look.
#[derive(Debug, Clone)]
struct FewChunks {
    chunks: Vec<(Cell, Mask, Point, Point)>,
    min: Point,
    max: Point,
}

/// A chunk's occupied voxels: a bit each, and the box of their cells (a
/// ray clear of that box by comparisons alone passes none of them).
#[derive(Debug, Clone)]
struct ChunkVoxels {
    mask: Mask,
    lo: Cell,
    hi: Cell,
}

impl ChunkVoxels {
    fn new(c: Cell) -> Self {
        Self { mask: Mask::default(), lo: c, hi: c }
    }

    /// The box of its voxels in metres (voxels of edge `res`).
    fn bounds(&self, res: f64) -> (Point, Point) {
        cells_box(&self.lo, &self.hi, res)
    }

    /// The box again from the bits (after a voxel went).
    fn rebox(&mut self, chunk: &Cell) {
        let mut first = true;
        for (w, &word) in self.mask.iter().enumerate() {
            let mut bits = word;
            while bits != 0 {
                let k = w * 64 + bits.trailing_zeros() as usize;
                bits &= bits - 1;
                let n = CHUNK as usize;
                let c: Cell = [
                    chunk[0] * CHUNK + (k % n) as i32,
                    chunk[1] * CHUNK + ((k / n) % n) as i32,
                    chunk[2] * CHUNK + (k / (n * n)) as i32,
                ];
                if first {
                    (self.lo, self.hi, first) = (c, c, false);
                } else {
                    self.lo = std::array::from_fn(|i| self.lo[i].min(c[i]));
                    self.hi = std::array::from_fn(|i| self.hi[i].max(c[i]));
                }
            }
        }
    }
}

/// The box in metres of the cells `lo..=hi` (of edge `res`): lowest and
/// highest corner.
fn cells_box(lo: &Cell, hi: &Cell, res: f64) -> (Point, Point) {
    let corner = |c: [i32; 3]| Point::new(c[0] as f64, c[1] as f64, c[2] as f64) * res;
    (corner(*lo), corner([hi[0] + 1, hi[1] + 1, hi[2] + 1]))
}

/// Chunks whose bits are kept, at most (2 MiB of bits).
const DENSE_CHUNKS: i64 = 1 << 24;

#[derive(Debug, Clone)]
struct ChunkBits {
    lo: Cell,
    n: [i32; 3],
    bits: Vec<u64>,
}

impl ChunkBits {
    /// A box of chunks round `lo..=hi` (chunks), a margin on every side so
    /// that a growing span seldom needs a new one; none when too big.
    fn around(lo: Cell, hi: Cell) -> Option<Self> {
        let margin = |a: i32, b: i32| ((b - a + 1) / 2).max(4);
        let lo2: Cell = std::array::from_fn(|i| lo[i].saturating_sub(margin(lo[i], hi[i])));
        let hi2: Cell = std::array::from_fn(|i| hi[i].saturating_add(margin(lo[i], hi[i])));
        let n: [i32; 3] = std::array::from_fn(|i| hi2[i] - lo2[i] + 1);
        let total = n.iter().map(|&v| v as i64).product::<i64>();
        (total <= DENSE_CHUNKS).then(|| Self { lo: lo2, n, bits: vec![0; (total as usize).div_ceil(64)] })
    }

    fn index(&self, k: &Cell) -> Option<usize> {
        let r: [i32; 3] = std::array::from_fn(|i| k[i].wrapping_sub(self.lo[i]));
        (0..3)
            .all(|i| r[i] >= 0 && r[i] < self.n[i])
            .then(|| (r[2] as usize * self.n[1] as usize + r[1] as usize) * self.n[0] as usize + r[0] as usize)
    }

    fn covers(&self, k: &Cell) -> bool {
        self.index(k).is_some()
    }

    fn get(&self, k: &Cell) -> bool {
        self.index(k).is_some_and(|i| self.bits[i / 64] & (1 << (i % 64)) != 0)
    }

    fn put(&mut self, k: &Cell, on: bool) {
        if let Some(i) = self.index(k) {
            if on {
                self.bits[i / 64] |= 1 << (i % 64);
            } else {
                self.bits[i / 64] &= !(1 << (i % 64));
            }
        }
    }
}

impl SensedMap {
    /// `res`: voxel edge, m; `safe`: the distance kept from occupied
    /// voxels; `bounds`: the planning volume.
    pub fn new(res: f64, safe: f64, bounds: Aabb) -> Self {
        assert!(res.is_finite() && res > 0.0, "voxel size must be positive");
        Self {
            res,
            safe,
            bounds,
            voxels: Map::with_hasher(foldhash::fast::FixedState::with_seed(0)),
            chunks: Map::with_hasher(foldhash::fast::FixedState::with_seed(0)),
            span: None,
            span_padded: None,
            dense: None,
            few: None,
        }
    }

    pub fn resolution(&self) -> f64 {
        self.res
    }
    pub fn safe_distance(&self) -> f64 {
        self.safe
    }
    /// Occupied voxels.
    pub fn len(&self) -> usize {
        self.voxels.len()
    }
    pub fn is_empty(&self) -> bool {
        self.voxels.is_empty()
    }

    fn cell(&self, p: &Point) -> Cell {
        [floor_i32(p.x / self.res), floor_i32(p.y / self.res), floor_i32(p.z / self.res)]
    }

    fn chunk(c: &Cell) -> Cell {
        [c[0].div_euclid(CHUNK), c[1].div_euclid(CHUNK), c[2].div_euclid(CHUNK)]
    }

    /// The voxel's bit in its chunk's mask: the word and the bit.
    fn bit(c: &Cell) -> (usize, u64) {
        let l = |v: i32| v.rem_euclid(CHUNK) as usize;
        let k = (l(c[2]) * CHUNK as usize + l(c[1])) * CHUNK as usize + l(c[0]);
        (k / 64, 1 << (k % 64))
    }

    /// The centres of the occupied voxels, in a fixed order.
    pub fn occupied(&self) -> Vec<Point> {
        let mut cells: Vec<Cell> = self.voxels.keys().copied().collect();
        cells.sort_unstable();
        cells.iter().map(|c| self.centre(c)).collect()
    }

    /// The same centres in no particular order, without sorting (for a
    /// view that draws them every frame).
    pub fn occupied_unordered(&self) -> impl Iterator<Item = Point> + '_ {
        self.voxels.keys().map(|c| self.centre(c))
    }

    fn centre(&self, c: &Cell) -> Point {
        Point::new((c[0] as f64 + 0.5) * self.res, (c[1] as f64 + 0.5) * self.res, (c[2] as f64 + 0.5) * self.res)
    }

    fn add(&mut self, c: Cell) {
        let e = self.voxels.entry(c).or_insert(0);
        let fresh = *e == 0;
        *e = (*e + HIT).min(MAX_EVIDENCE);
        if fresh {
            self.few = None;
            let (w, b) = Self::bit(&c);
            let k = Self::chunk(&c);
            let v = self.chunks.entry(k).or_insert_with(|| ChunkVoxels::new(c));
            v.mask[w] |= b;
            // (A new chunk's box is its first voxel already.)
            v.lo = std::array::from_fn(|i| v.lo[i].min(c[i]));
            v.hi = std::array::from_fn(|i| v.hi[i].max(c[i]));
            self.span = Some(match self.span {
                None => (c, c),
                Some((lo, hi)) => (
                    [lo[0].min(c[0]), lo[1].min(c[1]), lo[2].min(c[2])],
                    [hi[0].max(c[0]), hi[1].max(c[1]), hi[2].max(c[2])],
                ),
            });
            self.span_padded = self.span_box(self.res);
            if !self.dense.as_ref().is_some_and(|d| d.covers(&k)) {
                self.rebuild_dense();
            }
            if let Some(d) = &mut self.dense {
                d.put(&k, true);
            }
        }
    }

    fn pass(&mut self, c: &Cell) {
        let Some(e) = self.voxels.get_mut(c) else { return };
        *e = e.saturating_sub(PASS);
        if *e == 0 {
            self.few = None;
            self.voxels.remove(c);
            let k = Self::chunk(c);
            if let Some(v) = self.chunks.get_mut(&k) {
                let (w, b) = Self::bit(c);
                v.mask[w] &= !b;
                if v.mask.iter().all(|&w| w == 0) {
                    self.chunks.remove(&k);
                    if let Some(d) = &mut self.dense {
                        d.put(&k, false);
                    }
                } else {
                    v.rebox(&k);
                }
            }
        }
    }

    /// The chunks' bits over the span (with every voxel's chunk and the
    /// padded span's), or none where that is too big.
    fn rebuild_dense(&mut self) {
        let Some((lo, hi)) = self.span else {
            self.dense = None;
            return;
        };
        let (lo, hi) = (Self::chunk(&lo), Self::chunk(&hi));
        self.dense = ChunkBits::around([lo[0] - 1, lo[1] - 1, lo[2] - 1], [hi[0] + 1, hi[1] + 1, hi[2] + 1]);
        if let Some(d) = &mut self.dense {
            for k in self.chunks.keys() {
                d.put(k, true);
            }
        }
    }

    /// Whether chunk `k` holds an occupied voxel.
    fn chunk_occupied(&self, k: &Cell) -> bool {
        match &self.dense {
            // The bits cover the span padded by a chunk, and rays are
            // clipped to the span padded by a voxel.
            Some(d) if d.covers(k) => d.get(k),
            _ => self.chunks.contains_key(k),
        }
    }

    /// One ray from `origin` to `end`: every voxel it passes through before
    /// `end` loses evidence; with `hit`, `end` is a return that the prior
    /// map lacks and its voxel gains evidence. A return the prior map
    /// explains passes `hit = false` (it still clears the way to it).
    pub fn integrate(&mut self, origin: &Point, end: &Point, hit: bool) {
        if !self.voxels.is_empty() {
            if self.few.is_none() && self.chunks.len() <= FEW_CHUNKS {
                self.few = Some(self.few_chunks());
            }
            let passed = match &self.few {
                Some(few) => self.passed_few(few, origin, end),
                None => self.passed_walking(origin, end),
            };
            for c in &passed {
                self.pass(c);
            }
        }
        if hit {
            self.add(self.cell(end));
        }
    }

    /// The occupied chunks one by one (see [`FewChunks`]).
    fn few_chunks(&self) -> FewChunks {
        let chunks: Vec<_> = self
            .chunks
            .iter()
            .map(|(k, v)| {
                let (lo, hi) = v.bounds(self.res);
                (*k, v.mask, lo, hi)
            })
            .collect();
        let (mut min, mut max) = (Point::repeat(f64::INFINITY), Point::repeat(f64::NEG_INFINITY));
        for (_, _, lo, hi) in &chunks {
            min = min.inf(lo);
            max = max.sup(hi);
        }
        FewChunks { chunks, min, max }
    }

    /// The occupied voxels that the ray `origin → end` passes through
    /// before `end`'s voxel, in no set order and each once: the ray tried
    /// against every occupied chunk's box and walked cell by cell through
    /// those it meets.
    fn passed_few(&self, few: &FewChunks, origin: &Point, end: &Point) -> Vec<Cell> {
        let mut passed = Vec::new();
        if few.chunks.is_empty() || clearly_apart(origin, end, &few.min, &few.max) {
            return passed;
        }
        // The end's voxel, worked out for the first chunk that the ray
        // meets (most rays in the box meet none).
        let mut last = None;
        for (k, mask, lo, hi) in &few.chunks {
            if clearly_apart(origin, end, lo, hi) {
                continue;
            }
            let Some((s0, s1)) = segment_box_range(origin, end, lo, hi) else { continue };
            let last = *last.get_or_insert_with(|| self.cell(end));
            let (a, b) = (origin + (end - origin) * s0, origin + (end - origin) * s1);
            // Cells of other chunks (just past the box's face, by rounding)
            // are their own chunk's to find.
            traverse(&a, &b, self.res, |c, _, _| {
                if Self::chunk(&c) == *k && c != last {
                    let (w, bit) = Self::bit(&c);
                    if mask[w] & bit != 0 {
                        passed.push(c);
                    }
                }
                true
            });
        }
        if few.chunks.len() > 1 {
            passed.sort_unstable();
            passed.dedup();
        }
        passed
    }

    /// The same voxels, the ray walked chunk by chunk through the span of
    /// every voxel ever occupied (for maps of many chunks), in the ray's
    /// order.
    fn passed_walking(&self, origin: &Point, end: &Point) -> Vec<Cell> {
        let mut passed = Vec::new();
        // Only the part of the ray within a voxel of the cells ever
        // occupied can pass an occupied voxel (most rays are clear of that
        // box by comparisons alone).
        let span = self
            .span_padded
            .filter(|(min, max)| !clearly_apart(origin, end, min, max))
            .and_then(|(min, max)| segment_box_range(origin, end, &min, &max));
        let Some((s0, s1)) = span else { return passed };
        let last = self.cell(end);
        let res = self.res;
        let chunk = res * CHUNK as f64;
        let (from, to) = (origin + (end - origin) * s0, origin + (end - origin) * s1);
        traverse(&from, &to, chunk, |k, t0, t1| {
            if let Some(v) = self.chunk_occupied(&k).then(|| &self.chunks[&k]) {
                let (a, b) = (from + (to - from) * t0, from + (to - from) * t1);
                let (lo, hi) = v.bounds(res);
                if clearly_apart(&a, &b, &lo, &hi) {
                    return true;
                }
                let mask = &v.mask;
                traverse(&a, &b, res, |c, _, _| {
                    // A cell just past the chunk's face (rounding) is
                    // looked up in the map itself.
                    let occupied = if Self::chunk(&c) == k {
                        let (w, bit) = Self::bit(&c);
                        mask[w] & bit != 0
                    } else {
                        self.voxels.contains_key(&c)
                    };
                    if c != last && occupied {
                        passed.push(c);
                    }
                    true
                });
            }
            true
        });
        passed.dedup();
        passed
    }

    /// The box of every cell ever occupied, widened by `pad` metres.
    fn span_box(&self, pad: f64) -> Option<(Point, Point)> {
        let (lo, hi) = self.span?;
        let (min, max) = cells_box(&lo, &hi, self.res);
        Some((min - Point::repeat(pad), max + Point::repeat(pad)))
    }

    /// Distance from `p` to the nearest occupied voxel's cube, looking at
    /// most `cap` metres away (returns `cap` when none is nearer).
    pub fn distance_within(&self, p: &Point, cap: f64) -> f64 {
        if self.voxels.is_empty() {
            return cap;
        }
        let box_distance = |c: &Cell| {
            let d = |i: usize, x: f64| {
                let lo = c[i] as f64 * self.res;
                (lo - x).max(0.0).max(x - (lo + self.res))
            };
            let (dx, dy, dz) = (d(0, p.x), d(1, p.y), d(2, p.z));
            (dx * dx + dy * dy + dz * dz).sqrt()
        };
        let k = (cap / self.res).ceil() as i32 + 1;
        let neighbourhood = (2 * k as usize + 1).pow(3);
        let mut best = cap;
        if neighbourhood > self.voxels.len() {
            for c in self.voxels.keys() {
                best = best.min(box_distance(c));
            }
        } else {
            let o = self.cell(p);
            for z in o[2] - k..=o[2] + k {
                for y in o[1] - k..=o[1] + k {
                    for x in o[0] - k..=o[0] + k {
                        let c = [x, y, z];
                        if self.voxels.contains_key(&c) {
                            best = best.min(box_distance(&c));
                        }
                    }
                }
            }
        }
        best
    }
}

impl CollisionWorld for SensedMap {
    fn bounds(&self) -> Aabb {
        self.bounds
    }
    fn dim(&self) -> usize {
        3
    }
    fn is_free(&self, p: &Point) -> bool {
        let limit = self.safe + TRACE_TOLERANCE * self.safe;
        crate::geom::is_finite(p) && self.distance_within(p, limit + self.res) > limit
    }
    /// Sphere tracing on the distance to the voxel cubes (conservative by
    /// at most 0.1 % of the safe distance), after a quick reject of
    /// segments that pass far from every voxel.
    fn first_hit(&self, a: &Point, b: &Point) -> Option<f64> {
        if self.voxels.is_empty() {
            return None;
        }
        let (min, max) = self.span_box(self.safe + self.res)?;
        if !segment_meets_box(a, b, &min, &max) {
            return None;
        }
        let cap = self.safe + 4.0 * self.res;
        sphere_trace(a, b, self.safe, |p| self.distance_within(p, cap))
    }
}

/// Slab test: the fractions of the segment `a → b` within the box, if it
/// meets it.
pub fn segment_box_range(a: &Point, b: &Point, min: &Point, max: &Point) -> Option<(f64, f64)> {
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for i in 0..3 {
        let d = b[i] - a[i];
        if d.abs() < 1e-15 {
            if a[i] < min[i] || a[i] > max[i] {
                return None;
            }
            continue;
        }
        let (mut u, mut v) = ((min[i] - a[i]) / d, (max[i] - a[i]) / d);
        if u > v {
            std::mem::swap(&mut u, &mut v);
        }
        t0 = t0.max(u);
        t1 = t1.min(v);
        if t0 > t1 {
            return None;
        }
    }
    Some((t0, t1))
}

/// Whether the segment `a → b` lies clear of the box on one axis, by more
/// than rounding: [`segment_box_range`] would find nothing either.
#[inline]
pub fn clearly_apart(a: &Point, b: &Point, min: &Point, max: &Point) -> bool {
    const MARGIN: f64 = 1e-6;
    (0..3).any(|i| a[i].max(b[i]) < min[i] - MARGIN || a[i].min(b[i]) > max[i] + MARGIN)
}

/// Slab test: the segment `a → b` meets the box.
pub fn segment_meets_box(a: &Point, b: &Point, min: &Point, max: &Point) -> bool {
    segment_box_range(a, b, min, max).is_some()
}

/// The cells of edge `size` that the segment `a → b` passes through, in
/// order (Amanatides–Woo), each with the fractions of the segment where it
/// enters and leaves the cell, while `visit` returns true.
pub fn traverse(a: &Point, b: &Point, size: f64, mut visit: impl FnMut(Cell, f64, f64) -> bool) {
    let d = b - a;
    let mut c = [floor_i32(a.x / size), floor_i32(a.y / size), floor_i32(a.z / size)];
    let end = [floor_i32(b.x / size), floor_i32(b.y / size), floor_i32(b.z / size)];
    let mut step = [0i32; 3];
    let mut t_max = [f64::INFINITY; 3];
    let mut t_delta = [f64::INFINITY; 3];
    for i in 0..3 {
        if d[i] > 0.0 {
            step[i] = 1;
            t_max[i] = ((c[i] + 1) as f64 * size - a[i]) / d[i];
            t_delta[i] = size / d[i];
        } else if d[i] < 0.0 {
            step[i] = -1;
            t_max[i] = (c[i] as f64 * size - a[i]) / d[i];
            t_delta[i] = -size / d[i];
        }
    }
    let mut t = 0.0;
    // At most one step per cell boundary crossed, plus the first cell.
    let limit = (0..3).map(|i| (end[i] - c[i]).unsigned_abs() as usize).sum::<usize>() + 1;
    for _ in 0..limit {
        let i = if t_max[0] <= t_max[1] && t_max[0] <= t_max[2] {
            0
        } else if t_max[1] <= t_max[2] {
            1
        } else {
            2
        };
        let leave = t_max[i].min(1.0);
        if !visit(c, t, leave) || c == end || t_max[i] > 1.0 {
            return;
        }
        t = t_max[i];
        c[i] += step[i];
        t_max[i] += t_delta[i];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn map() -> SensedMap {
        SensedMap::new(0.5, 1.0, Aabb::new(Point::repeat(-100.0), Point::repeat(100.0)))
    }

    /// Distance from `p` to the nearest occupied voxel cube, every voxel tried.
    fn brute_distance(m: &SensedMap, p: &Point) -> f64 {
        let half = Point::repeat(m.resolution() / 2.0);
        m.occupied()
            .iter()
            .map(|c| {
                let d = (p - c).abs() - half;
                Point::new(d.x.max(0.0), d.y.max(0.0), d.z.max(0.0)).norm()
            })
            .fold(f64::INFINITY, f64::min)
    }

    /// The chunks' bits say what the chunks' map says, and each chunk's box
    /// is its voxels', as voxels come and go over a span that grows (and
    /// once too wide for bits).
    #[test]
    fn chunk_bits_follow_the_voxels() {
        use rand::Rng;
        let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(8);
        let mut m = map();
        for round in 0..3000 {
            let spread = if round < 2500 { 20.0 } else { 2.0e4 };
            let p = Point::new(
                rng.random_range(-spread..spread),
                rng.random_range(-spread..spread),
                rng.random_range(-10.0..10.0),
            );
            let o = p + Point::new(rng.random_range(-9.0..9.0), rng.random_range(-9.0..9.0), 3.0);
            m.integrate(&o, &p, rng.random_bool(0.6));
            if round % 100 == 0 {
                for _ in 0..200 {
                    let c = m.cell(&Point::new(
                        rng.random_range(-25.0..25.0),
                        rng.random_range(-25.0..25.0),
                        rng.random_range(-12.0..12.0),
                    ));
                    let k = SensedMap::chunk(&c);
                    assert_eq!(m.chunk_occupied(&k), m.chunks.contains_key(&k), "chunk {k:?} at round {round}");
                }
                for (k, v) in &m.chunks {
                    assert!(m.chunk_occupied(k));
                    // Each chunk's box is its voxels' box.
                    let cells: Vec<&Cell> = m.voxels.keys().filter(|c| SensedMap::chunk(c) == *k).collect();
                    let lo: Cell = std::array::from_fn(|i| cells.iter().map(|c| c[i]).min().unwrap());
                    let hi: Cell = std::array::from_fn(|i| cells.iter().map(|c| c[i]).max().unwrap());
                    assert_eq!((v.lo, v.hi), (lo, hi), "chunk {k:?}");
                }
            }
        }
        assert!(m.len() > 100, "{} voxels", m.len());
        assert!(m.dense.is_none(), "the wide span has no bits");
    }

    /// A ray tried against each of a few chunks passes the voxels that
    /// walking it chunk by chunk passes, for rays through, beside and
    /// ending in a few clusters of voxels (one chunk, several, and more
    /// than are tried one by one).
    #[test]
    fn few_chunks_pass_what_the_walk_passes() {
        use rand::Rng;
        let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(3);
        for clusters in [1, 3, 12, 60] {
            let mut m = map();
            let centres: Vec<Point> = (0..clusters)
                .map(|_| {
                    Point::new(
                        rng.random_range(-40.0..40.0),
                        rng.random_range(-40.0..40.0),
                        rng.random_range(-5.0..5.0),
                    )
                })
                .collect();
            for c in &centres {
                for _ in 0..40 {
                    let p = c + Point::new(
                        rng.random_range(-2.0..2.0),
                        rng.random_range(-2.0..2.0),
                        rng.random_range(-1.5..1.5),
                    );
                    m.add(m.cell(&p));
                }
            }
            let few = m.few_chunks();
            assert_eq!(few.chunks.len(), m.chunks.len());
            let mut met = 0;
            for k in 0..4000 {
                let o = Point::new(
                    rng.random_range(-50.0..50.0),
                    rng.random_range(-50.0..50.0),
                    rng.random_range(-8.0..8.0),
                );
                // Half the rays end in a cluster.
                let e = if k % 2 == 0 {
                    centres[k % clusters]
                        + Point::new(
                            rng.random_range(-2.0..2.0),
                            rng.random_range(-2.0..2.0),
                            rng.random_range(-1.0..1.0),
                        )
                } else {
                    Point::new(
                        rng.random_range(-50.0..50.0),
                        rng.random_range(-50.0..50.0),
                        rng.random_range(-8.0..8.0),
                    )
                };
                let mut walked = m.passed_walking(&o, &e);
                walked.sort_unstable();
                walked.dedup();
                let tried = m.passed_few(&few, &o, &e);
                assert_eq!(tried, walked, "clusters {clusters}, ray {k}");
                met += usize::from(!tried.is_empty());
            }
            assert!(met > 200, "{met} rays passed a voxel");
        }
    }

    #[test]
    fn traversal_visits_every_cell_once_in_order() {
        let (a, b) = (Point::new(0.25, 0.25, 0.25), Point::new(3.75, 1.25, 0.25));
        let mut cells = Vec::new();
        traverse(&a, &b, 1.0, |c, t0, t1| {
            assert!(t0 <= t1);
            cells.push(c);
            true
        });
        assert_eq!(cells.first(), Some(&[0, 0, 0]));
        assert_eq!(cells.last(), Some(&[3, 1, 0]));
        // 3 steps in x and 1 in y.
        assert_eq!(cells.len(), 5);
        // Brute force: every cell a fine sampling meets is visited.
        for k in 0..=1000 {
            let p = a + (b - a) * (k as f64 / 1000.0);
            let c = [p.x.floor() as i32, p.y.floor() as i32, p.z.floor() as i32];
            assert!(cells.contains(&c), "{c:?} missed");
        }
    }

    #[test]
    fn hits_mark_and_passing_rays_clear() {
        let mut m = map();
        let o = Point::new(-20.0, 0.1, 0.1);
        let wall = Point::new(5.1, 0.1, 0.1);
        m.integrate(&o, &wall, true);
        assert_eq!(m.len(), 1);
        assert!(!m.is_free(&Point::new(4.5, 0.1, 0.1)));
        assert!(m.is_free(&Point::new(2.0, 0.1, 0.1)));
        // The same return again: still one voxel (more evidence).
        m.integrate(&o, &wall, true);
        assert_eq!(m.len(), 1);
        // The obstacle has gone: rays now reach past it and clear it.
        let beyond = Point::new(30.0, 0.1, 0.1);
        // Two returns gave it evidence for four passing rays.
        for _ in 0..4 {
            assert_eq!(m.len(), 1);
            m.integrate(&o, &beyond, false);
        }
        assert!(m.is_empty(), "a passing ray clears the voxel");
        // A ray that ends in the voxel (its return) never clears it.
        m.integrate(&o, &wall, true);
        for _ in 0..10 {
            m.integrate(&o, &wall, false);
        }
        assert_eq!(m.len(), 1);
    }

    /// The prior (here: a sphere) plus the sensed layer, through the one
    /// trait: free exactly where both are, by brute force.
    #[test]
    fn the_composite_world_agrees_with_brute_force() {
        use crate::world::{Shape, ShapeWorld, Union};
        let mut m = map();
        let o = Point::new(0.0, 0.0, 0.0);
        for k in -4..=4 {
            m.integrate(&o, &Point::new(10.1, k as f64 * 0.5, 2.0), true);
        }
        let ball = Shape::Sphere { center: Point::new(5.0, 3.0, 2.0), radius: 1.0 };
        let prior = ShapeWorld::new(vec![ball], 1.0, m.bounds());
        let both = Union(&prior, &m);
        let voxel_distance = |p: &Point| brute_distance(&m, p);
        let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(2);
        let mut blocked = [0usize; 2];
        for _ in 0..3000 {
            use rand::Rng;
            let p = Point::new(rng.random_range(0.0..14.0), rng.random_range(-6.0..6.0), rng.random_range(0.0..4.0));
            let (dv, ds) = (voxel_distance(&p), ball.distance(&p));
            // Away from the tracing tolerance band around the safe distance.
            if (dv - 1.0).abs() < 2e-3 || (ds - 1.0).abs() < 2e-3 {
                continue;
            }
            let free = dv > 1.0 && ds > 1.0;
            assert_eq!(both.is_free(&p), free, "at {p:?}: voxels {dv}, sphere {ds}");
            blocked[usize::from(dv <= 1.0)] += usize::from(!free);
        }
        assert!(blocked[0] > 0 && blocked[1] > 0, "both worlds block somewhere: {blocked:?}");
        // A segment through the sphere only is blocked by the composite.
        let (a, b) = (Point::new(5.0, 0.0, 2.0), Point::new(5.0, 6.0, 2.0));
        assert!(m.first_hit(&a, &b).is_none());
        assert!(both.first_hit(&a, &b).is_some());
    }

    #[test]
    fn unordered_voxels_are_the_ordered_ones() {
        let mut m = map();
        let o = Point::new(0.0, 0.0, 0.0);
        for k in -4..=4 {
            m.integrate(&o, &Point::new(10.1, k as f64 * 0.5, 2.0 + k as f64 * 0.3), true);
        }
        let key = |p: &Point| [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()];
        let mut free: Vec<_> = m.occupied_unordered().map(|p| key(&p)).collect();
        let mut fixed: Vec<_> = m.occupied().iter().map(key).collect();
        assert!(fixed.len() > 4);
        free.sort_unstable();
        fixed.sort_unstable();
        assert_eq!(free, fixed);
    }

    #[test]
    fn segments_agree_with_brute_force() {
        let mut m = map();
        let o = Point::new(0.0, 0.0, 0.0);
        // A few returns on a wall at x = 10.
        for k in -4..=4 {
            m.integrate(&o, &Point::new(10.1, k as f64 * 0.5, 2.0), true);
        }
        let brute = |p: &Point| brute_distance(&m, p);
        let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(1);
        for _ in 0..300 {
            use rand::Rng;
            let a = Point::new(rng.random_range(0.0..20.0), rng.random_range(-6.0..6.0), rng.random_range(0.0..4.0));
            let b = Point::new(rng.random_range(0.0..20.0), rng.random_range(-6.0..6.0), rng.random_range(0.0..4.0));
            assert_eq!(m.is_free(&a), brute(&a) > 1.0 + 1e-3, "at {a:?}");
            let hit = m.first_hit(&a, &b);
            // Fine sampling along the segment.
            let first = (0..=2000).map(|k| k as f64 / 2000.0).find(|t| brute(&(a + (b - a) * *t)) <= 1.0);
            match (hit, first) {
                (None, None) => {}
                (Some(t), Some(u)) => assert!(t <= u + 1e-3, "hit at {t} after the sampled {u}"),
                (Some(t), None) => {
                    // Within the tracing tolerance of the safe distance.
                    let p = a + (b - a) * t;
                    assert!(brute(&p) <= 1.0 + 2e-3, "spurious hit at {p:?}");
                }
                (None, Some(u)) => panic!("missed a hit at {u}"),
            }
        }
    }
}
