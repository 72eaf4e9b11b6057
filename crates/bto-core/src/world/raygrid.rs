//! A LiDAR's static world as an occupancy grid that rays march through
//! (two-level DDA: blocks of 8³ cells, empty blocks skipped), built from
//! the same terrain, building columns and point voxels as the physics
//! colliders. Casting a ray here costs a fraction of a rapier ray cast
//! against a voxel collider (BENCHMARKS.md); the moving and unknown
//! obstacles stay in rapier.

use crate::geom::Point;

/// What a cell holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum CellKind {
    Empty = 0,
    /// A voxel of the cloud's points.
    Points = 1,
    Ground = 2,
    Building = 3,
}

const B: i32 = 8;
const BLOCK: usize = (B * B * B) as usize;
/// The ground is a shell this thick below the surface, m (rays come from above).
const GROUND_SHELL: f64 = 0.6;

/// The occupancy grid.
#[derive(Debug, Clone)]
pub struct RayGrid {
    /// Lowest corner, m (local frame).
    origin: Point,
    cell: f64,
    /// Size in blocks.
    nb: [i32; 3],
    /// Per block: 0 (empty) or 1 + its index in `data`.
    blocks: Vec<u32>,
    data: Vec<[u8; BLOCK]>,
}

impl RayGrid {
    /// An empty grid over `[min, max]` with cells of `cell` metres, the
    /// origin on a multiple of the cell (so cells line up with voxels of
    /// that size).
    pub fn new(min: Point, max: Point, cell: f64) -> Self {
        let origin = min.map(|v| (v / cell).floor() * cell);
        let n = (max - origin).map(|v| ((v / cell).ceil() as i32).max(1));
        let nb = [(n.x + B - 1) / B, (n.y + B - 1) / B, (n.z + B - 1) / B];
        let total = nb[0] as usize * nb[1] as usize * nb[2] as usize;
        Self { origin, cell, nb, blocks: vec![0; total], data: Vec::new() }
    }

    /// Bytes held (blocks and their index).
    pub fn memory(&self) -> usize {
        self.blocks.len() * 4 + self.data.len() * BLOCK
    }

    fn cell_of(&self, p: &Point) -> [i32; 3] {
        let q = (p - self.origin) / self.cell;
        [q.x.floor() as i32, q.y.floor() as i32, q.z.floor() as i32]
    }

    fn block_index(&self, b: [i32; 3]) -> Option<usize> {
        let inside = (0..3).all(|i| b[i] >= 0 && b[i] < self.nb[i]);
        inside.then(|| (b[2] as usize * self.nb[1] as usize + b[1] as usize) * self.nb[0] as usize + b[0] as usize)
    }

    fn local(c: [i32; 3]) -> usize {
        // B is a power of two: `& (B − 1)` is `rem_euclid(B)`.
        let l = [c[0] & (B - 1), c[1] & (B - 1), c[2] & (B - 1)];
        ((l[2] * B + l[1]) * B + l[0]) as usize
    }

    /// What cell `c` holds (empty outside the grid).
    pub fn kind(&self, c: [i32; 3]) -> CellKind {
        let Some(bi) = self.block_index([c[0].div_euclid(B), c[1].div_euclid(B), c[2].div_euclid(B)]) else {
            return CellKind::Empty;
        };
        match self.blocks[bi] {
            0 => CellKind::Empty,
            k => match self.data[k as usize - 1][Self::local(c)] {
                1 => CellKind::Points,
                2 => CellKind::Ground,
                3 => CellKind::Building,
                _ => CellKind::Empty,
            },
        }
    }

    /// Mark cell `c` (a later kind over an earlier one only if it is not
    /// empty); cells outside the grid are ignored.
    pub fn set(&mut self, c: [i32; 3], kind: CellKind) {
        let Some(bi) = self.block_index([c[0].div_euclid(B), c[1].div_euclid(B), c[2].div_euclid(B)]) else {
            return;
        };
        if self.blocks[bi] == 0 {
            self.data.push([0; BLOCK]);
            self.blocks[bi] = self.data.len() as u32;
        }
        let slot = &mut self.data[self.blocks[bi] as usize - 1][Self::local(c)];
        if *slot == 0 {
            *slot = kind as u8;
        }
    }

    /// Mark the cells whose centres lie in the box `[lo, hi]` (at least
    /// the cell of its centre).
    pub fn fill_box(&mut self, lo: &Point, hi: &Point, kind: CellKind) {
        let a = self.cell_of(&(lo + Point::repeat(self.cell / 2.0)));
        let b = self.cell_of(&(hi - Point::repeat(self.cell / 2.0)));
        let mid = self.cell_of(&((lo + hi) / 2.0));
        for z in a[2].min(mid[2])..=b[2].max(mid[2]) {
            for y in a[1].min(mid[1])..=b[1].max(mid[1]) {
                for x in a[0].min(mid[0])..=b[0].max(mid[0]) {
                    self.set([x, y, z], kind);
                }
            }
        }
    }

    /// The ground as a shell under `ground(x, y)`, sampled every `step`
    /// metres over the grid's footprint.
    pub fn fill_ground(&mut self, ground: impl Fn(f64, f64) -> f64, step: f64) {
        let n = [self.nb[0] * B, self.nb[1] * B];
        let step = step.max(self.cell);
        let (w, h) = (n[0] as f64 * self.cell, n[1] as f64 * self.cell);
        let mut y = self.origin.y + step / 2.0;
        while y < self.origin.y + h {
            let mut x = self.origin.x + step / 2.0;
            while x < self.origin.x + w {
                let g = ground(x, y);
                if g.is_finite() {
                    let half = step / 2.0;
                    self.fill_box(
                        &Point::new(x - half, y - half, g - GROUND_SHELL),
                        &Point::new(x + half, y + half, g),
                        CellKind::Ground,
                    );
                }
                x += step;
            }
            y += step;
        }
    }

    /// The first occupied cell along the ray from `origin` in the unit
    /// direction `dir`, within `max` metres: its distance (where the ray
    /// enters the cell) and kind.
    pub fn cast(&self, origin: &Point, dir: &Point, max: f64) -> Option<(f64, CellKind)> {
        // Clip to the grid.
        let size = Point::new(
            (self.nb[0] * B) as f64 * self.cell,
            (self.nb[1] * B) as f64 * self.cell,
            (self.nb[2] * B) as f64 * self.cell,
        );
        let o = origin - self.origin;
        let (mut t0, mut t1) = (0.0f64, max);
        for i in 0..3 {
            if dir[i].abs() < 1e-12 {
                if o[i] < 0.0 || o[i] > size[i] {
                    return None;
                }
                continue;
            }
            let (mut a, mut b) = (-o[i] / dir[i], (size[i] - o[i]) / dir[i]);
            if a > b {
                std::mem::swap(&mut a, &mut b);
            }
            t0 = t0.max(a);
            t1 = t1.min(b);
        }
        if t0 >= t1 {
            return None;
        }
        self.march(&o, dir, t0, t1)
    }

    /// A two-level DDA from `t0` to `t1` (grid coordinates): block by
    /// block, and cell by cell inside the blocks that hold anything.
    fn march(&self, o: &Point, d: &Point, t0: f64, t1: f64) -> Option<(f64, CellKind)> {
        let cell = self.cell;
        let bsize = cell * B as f64;
        let inv = d.map(|v| if v.abs() < 1e-12 { f64::INFINITY } else { 1.0 / v });
        let sign = |v: f64| {
            if v > 1e-12 {
                1
            } else if v < -1e-12 {
                -1
            } else {
                0
            }
        };
        let step = [sign(d.x), sign(d.y), sign(d.z)];
        // The block where the ray enters the grid.
        let p = o + d * t0;
        let mut b = [0i32; 3];
        let mut t_max = [f64::INFINITY; 3];
        let mut t_delta = [f64::INFINITY; 3];
        for i in 0..3 {
            b[i] = floor_i32(p[i] / bsize).clamp(0, self.nb[i] - 1);
            if step[i] != 0 {
                t_max[i] = ((b[i] + i32::from(step[i] > 0)) as f64 * bsize - o[i]) * inv[i];
                t_delta[i] = bsize * inv[i].abs();
            }
        }
        let mut t = t0;
        loop {
            let i = if t_max[0] <= t_max[1] && t_max[0] <= t_max[2] {
                0
            } else if t_max[1] <= t_max[2] {
                1
            } else {
                2
            };
            let exit = t_max[i].min(t1);
            let bi = (b[2] as usize * self.nb[1] as usize + b[1] as usize) * self.nb[0] as usize + b[0] as usize;
            let k = self.blocks[bi];
            if k != 0
                && let Some(hit) = self.march_block(&self.data[k as usize - 1], b, o, d, &inv, &step, t, exit)
            {
                return Some(hit);
            }
            if t_max[i] >= t1 {
                return None;
            }
            t = t_max[i];
            b[i] += step[i];
            if b[i] < 0 || b[i] >= self.nb[i] {
                return None;
            }
            t_max[i] += t_delta[i];
        }
    }

    /// The cells of block `b` from `t` to `exit`.
    #[allow(clippy::too_many_arguments)]
    fn march_block(
        &self,
        data: &[u8; BLOCK],
        b: [i32; 3],
        o: &Point,
        d: &Point,
        inv: &Point,
        step: &[i32; 3],
        t: f64,
        exit: f64,
    ) -> Option<(f64, CellKind)> {
        let cell = self.cell;
        let p = o + d * t;
        let mut c = [0i32; 3];
        let mut t_max = [f64::INFINITY; 3];
        let mut t_delta = [f64::INFINITY; 3];
        for i in 0..3 {
            let lo = b[i] * B;
            c[i] = floor_i32(p[i] / cell).clamp(lo, lo + B - 1);
            if step[i] != 0 {
                t_max[i] = ((c[i] + i32::from(step[i] > 0)) as f64 * cell - o[i]) * inv[i];
                t_delta[i] = cell * inv[i].abs();
            }
        }
        let mut enter = t;
        loop {
            let v = data[Self::local(c)];
            if v != 0 {
                let kind = match v {
                    1 => CellKind::Points,
                    2 => CellKind::Ground,
                    _ => CellKind::Building,
                };
                return Some((enter, kind));
            }
            let i = if t_max[0] <= t_max[1] && t_max[0] <= t_max[2] {
                0
            } else if t_max[1] <= t_max[2] {
                1
            } else {
                2
            };
            enter = t_max[i];
            if enter >= exit {
                return None;
            }
            c[i] += step[i];
            let lo = b[i] * B;
            if c[i] < lo || c[i] >= lo + B {
                return None;
            }
            t_max[i] += t_delta[i];
        }
    }
}

/// `x.floor() as i32` without a call into libm.
fn floor_i32(x: f64) -> i32 {
    let f = x as i32;
    if (f as f64) > x { f - 1 } else { f }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid() -> RayGrid {
        let mut g = RayGrid::new(Point::new(-50.0, -50.0, -5.0), Point::new(50.0, 50.0, 30.0), 0.25);
        g.fill_ground(|_, _| 0.0, 0.5);
        // A building from x = 10 to 20, y −5…5, 12 m high.
        g.fill_box(&Point::new(10.0, -5.0, 0.0), &Point::new(20.0, 5.0, 12.0), CellKind::Building);
        // A voxel of points at (−10, 0, 3).
        g.fill_box(&Point::new(-10.0, 0.0, 3.0), &Point::new(-9.75, 0.25, 3.25), CellKind::Points);
        g
    }

    #[test]
    fn rays_hit_what_the_grid_holds() {
        let g = grid();
        let o = Point::new(0.0, 0.0, 3.1);
        let (t, k) = g.cast(&o, &Point::x(), 100.0).expect("the building");
        assert_eq!(k, CellKind::Building);
        assert!((t - 10.0).abs() <= 0.25, "{t}");
        let (t, k) = g.cast(&o, &-Point::x(), 100.0).expect("the voxel");
        assert_eq!(k, CellKind::Points);
        assert!((t - 9.75).abs() <= 0.25, "{t}");
        let down = Point::new(1.0, 0.0, -1.0).normalize();
        let (t, k) = g.cast(&o, &down, 100.0).expect("the ground");
        assert_eq!(k, CellKind::Ground);
        assert!((t - 3.1 * 2f64.sqrt()).abs() < 0.5, "{t}");
        // Up into the sky, and past the range.
        assert!(g.cast(&o, &Point::z(), 100.0).is_none());
        assert!(g.cast(&o, &Point::x(), 5.0).is_none());
        // Along y, nothing in the way until the grid ends.
        assert!(g.cast(&o, &Point::y(), 100.0).is_none());
    }

    #[test]
    fn the_cast_agrees_with_marching_in_small_steps() {
        let g = grid();
        let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(3);
        for _ in 0..2000 {
            use rand::Rng;
            let o =
                Point::new(rng.random_range(-30.0..30.0), rng.random_range(-30.0..30.0), rng.random_range(1.0..20.0));
            let d = Point::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0));
            if d.norm() < 1e-3 || g.kind(g.cell_of(&o)) != CellKind::Empty {
                continue;
            }
            let d = d.normalize();
            let fine = (0..8000).map(|k| k as f64 * 0.01).find(|t| g.kind(g.cell_of(&(o + d * *t))) != CellKind::Empty);
            let cast = g.cast(&o, &d, 80.0);
            match (cast, fine) {
                (None, None) => {}
                (Some((t, _)), Some(u)) => assert!((t - u).abs() < 0.02, "cast {t} vs marched {u}"),
                (a, b) => panic!("cast {a:?} vs marched {b:?} from {o:?} along {d:?}"),
            }
        }
    }
}
