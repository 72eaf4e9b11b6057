//! A LiDAR's static world as an occupancy grid that rays march through
//! (flat blocks of 8 × 8 × 2 cells; a ray walks the columns of blocks
//! seen from above, and looks into a column only where it passes below
//! the column's highest cell), built from
//! the same terrain, building columns and point voxels as the physics
//! colliders. Casting a ray here costs a fraction of a rapier ray cast
//! against a voxel collider (BENCHMARKS.md); the scenario's obstacles
//! (moving or unknown) are met as their shapes ([`super::Shape::ray_hit`]).
//! A batch of rays from one origin may first get a [`Skyline`]: the rays
//! it clears pass above everything and need no march.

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

/// A block's size in cells along x, y and z (powers of two). Blocks are
/// flat: the ground's shell fills a thin layer of them, and the nearly
/// level rays that fly above it cross empty blocks 8 cells at a time
/// instead of walking every cell of a block that holds a bit of ground.
const BS: [i32; 3] = [8, 8, 2];
const BLOCK: usize = (BS[0] * BS[1] * BS[2]) as usize;
/// The ground is a shell this thick below the surface, m (rays come from above).
const GROUND_SHELL: f64 = 0.6;

/// What the march reads besides the cells, made at the first cast: each
/// column's top, and the occupied blocks' boxes in metres, with which of
/// them are full.
#[derive(Debug, Clone)]
struct Skip {
    /// Per column of blocks (x, y), its top: a ray that stays above it
    /// crosses the column without looking into it.
    columns: Vec<Column>,
    /// Per block in `data`: the box of its occupied cells in metres from
    /// the grid's corner, lowest then highest (`boxes` worked out once).
    bounds: Vec<[f64; 6]>,
    /// Per block in `data`: the kind of every cell in its box where they
    /// are all of one kind (a ray that meets the box hits where it
    /// enters it), else 0.
    full: Vec<u8>,
}

/// A column of blocks seen from above.
#[derive(Debug, Clone, Copy)]
struct Column {
    /// The top of its highest occupied cell in metres from the grid's
    /// corner (`f64::MIN` for none), what a [`Skyline`] is made of.
    height: f64,
    /// Its highest block that holds anything (−1 for none).
    top: i32,
}

/// The occupancy grid.
#[derive(Debug, Clone)]
pub struct RayGrid {
    /// Lowest corner, m (local frame).
    origin: Point,
    cell: f64,
    /// `1 / cell`, and per axis `1 / (cell × block size)`: the march
    /// multiplies where it would divide.
    inv_cell: f64,
    inv_block: [f64; 3],
    /// Size in blocks.
    nb: [i32; 3],
    /// Per block: 0 (empty) or 1 + its index in `data`.
    blocks: Vec<u32>,
    /// A bit per block, set where it holds anything: what a ray checks
    /// first (a city's block index is megabytes, its bits fit in the
    /// cache, and most blocks a ray crosses are empty).
    occupied: Vec<u64>,
    data: Vec<[u8; BLOCK]>,
    /// Per block in `data`: the box of its occupied cells (lowest and
    /// highest cell per axis, within the block): a ray that misses it
    /// crosses the block without a cell march, and one that meets it
    /// starts marching where it enters it.
    boxes: Vec<[[u8; 3]; 2]>,
    /// The empty space around each block and the occupied boxes in
    /// metres, made at the first cast (and again after a `set`).
    skip: std::sync::OnceLock<Skip>,
}

impl RayGrid {
    /// An empty grid over `[min, max]` with cells of `cell` metres, the
    /// origin on a multiple of the cell (so cells line up with voxels of
    /// that size).
    pub fn new(min: Point, max: Point, cell: f64) -> Self {
        let origin = min.map(|v| (v / cell).floor() * cell);
        let n = (max - origin).map(|v| ((v / cell).ceil() as i32).max(1));
        let nb = [(n.x + BS[0] - 1) / BS[0], (n.y + BS[1] - 1) / BS[1], (n.z + BS[2] - 1) / BS[2]];
        let total = nb[0] as usize * nb[1] as usize * nb[2] as usize;
        let inv_block = [1.0 / (cell * BS[0] as f64), 1.0 / (cell * BS[1] as f64), 1.0 / (cell * BS[2] as f64)];
        Self {
            origin,
            cell,
            inv_cell: 1.0 / cell,
            inv_block,
            nb,
            blocks: vec![0; total],
            occupied: vec![0; total.div_ceil(64)],
            data: Vec::new(),
            boxes: Vec::new(),
            skip: std::sync::OnceLock::new(),
        }
    }

    /// Bytes held: the blocks, their index and boxes, and the tables of
    /// empty space the first cast makes ([`Skip`]), counted before they
    /// are made.
    pub fn memory(&self) -> usize {
        use std::mem::size_of;
        let columns = self.nb[0] as usize * self.nb[1] as usize;
        let grid = self.blocks.len() * size_of::<u32>()
            + self.occupied.len() * size_of::<u64>()
            + self.data.len() * (BLOCK + size_of::<[[u8; 3]; 2]>());
        // Per column its top; per occupied block its bounds and whether
        // it is full.
        let skip = columns * size_of::<Column>() + self.data.len() * (size_of::<[f64; 6]>() + 1);
        grid + skip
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
        // Block sizes are powers of two: `& (n − 1)` is `rem_euclid(n)`.
        let l = [c[0] & (BS[0] - 1), c[1] & (BS[1] - 1), c[2] & (BS[2] - 1)];
        ((l[2] * BS[1] + l[1]) * BS[0] + l[0]) as usize
    }

    /// What cell `c` holds (empty outside the grid).
    pub fn kind(&self, c: [i32; 3]) -> CellKind {
        let Some(bi) = self.block_index([c[0].div_euclid(BS[0]), c[1].div_euclid(BS[1]), c[2].div_euclid(BS[2])])
        else {
            return CellKind::Empty;
        };
        match self.blocks[bi] {
            0 => CellKind::Empty,
            k => match self.data[k as usize - 1][Self::local(c)] {
                0 => CellKind::Empty,
                v => Self::kind_of(v),
            },
        }
    }

    /// Mark cell `c` (a later kind over an earlier one only if it is not
    /// empty); cells outside the grid are ignored.
    pub fn set(&mut self, c: [i32; 3], kind: CellKind) {
        let Some(bi) = self.block_index([c[0].div_euclid(BS[0]), c[1].div_euclid(BS[1]), c[2].div_euclid(BS[2])])
        else {
            return;
        };
        if self.blocks[bi] == 0 {
            self.data.push([0; BLOCK]);
            self.boxes.push([[u8::MAX; 3], [0; 3]]);
            self.blocks[bi] = self.data.len() as u32;
            self.occupied[bi / 64] |= 1 << (bi % 64);
        }
        // A cell's change may change its block's box and its column's top:
        // the tables are made again at the next cast.
        self.skip.take();
        let k = self.blocks[bi] as usize - 1;
        let slot = &mut self.data[k][Self::local(c)];
        if *slot == 0 {
            *slot = kind as u8;
        }
        let l = [c[0] & (BS[0] - 1), c[1] & (BS[1] - 1), c[2] & (BS[2] - 1)].map(|v| v as u8);
        let [lo, hi] = &mut self.boxes[k];
        for i in 0..3 {
            lo[i] = lo[i].min(l[i]);
            hi[i] = hi[i].max(l[i]);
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
        let n = [self.nb[0] * BS[0], self.nb[1] * BS[1]];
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

    /// A generated world for tests and benchmarks: 400 m square of
    /// rolling ground (`0.01 x + sin(y / 40)`), 120 buildings 6–45 m high
    /// (none within 25 m of the centre) and 400 trees of 0.5 m voxels,
    /// in cells of 0.5 m; the same for the same seed.
    pub fn generated_city(seed: u64) -> Self {
        use rand::Rng;
        let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(seed);
        let mut g = RayGrid::new(Point::new(-200.0, -200.0, -5.0), Point::new(200.0, 200.0, 60.0), 0.5);
        for _ in 0..120 {
            let c = Point::new(rng.random_range(-190.0..190.0), rng.random_range(-190.0..190.0), 0.0);
            let (w, d, h) = (rng.random_range(8.0..30.0), rng.random_range(8.0..30.0), rng.random_range(6.0..45.0));
            if c.x.abs() < 25.0 && c.y.abs() < 25.0 {
                continue;
            }
            g.fill_box(&Point::new(c.x, c.y, -1.0), &Point::new(c.x + w, c.y + d, h), CellKind::Building);
        }
        for _ in 0..400 {
            let c = Point::new(
                rng.random_range(-190.0..190.0),
                rng.random_range(-190.0..190.0),
                rng.random_range(3.0..8.0),
            );
            for _ in 0..20 {
                let p = c + Point::new(
                    rng.random_range(-2.0..2.0),
                    rng.random_range(-2.0..2.0),
                    rng.random_range(-2.0..2.0),
                );
                g.fill_box(&p, &(p + Point::repeat(0.5)), CellKind::Points);
            }
        }
        g.fill_ground(|x, y| 0.01 * x + (y / 40.0).sin(), 0.5);
        g
    }

    #[inline(always)]
    fn is_occupied(&self, bi: usize) -> bool {
        self.occupied[bi / 64] & (1 << (bi % 64)) != 0
    }

    /// The columns' tops, the occupied boxes' bounds and which of those
    /// boxes are full (see [`Skip`]).
    fn skip(&self) -> &Skip {
        self.skip.get_or_init(|| Skip { columns: self.columns(), bounds: self.bounds(), full: self.full() })
    }

    /// Each column's highest occupied block (−1 for none).
    fn column_tops(&self) -> Vec<i16> {
        let [nx, ny, nz] = self.nb;
        let column = nx as usize * ny as usize;
        let mut top = vec![-1i16; column];
        for z in 0..nz {
            for (c, t) in top.iter_mut().enumerate() {
                if self.is_occupied(z as usize * column + c) {
                    *t = z as i16;
                }
            }
        }
        top
    }

    /// Per column of blocks, its highest occupied block and the top of
    /// that block's highest cell, m.
    fn columns(&self) -> Vec<Column> {
        let top = self.column_tops();
        let column = top.len();
        top.iter()
            .enumerate()
            .map(|(c, &z)| match z {
                -1 => Column { height: f64::MIN, top: -1 },
                z => {
                    let k = z as usize * column + c;
                    let cell = self.boxes[self.blocks[k] as usize - 1][1][2] as usize;
                    let height = (z as usize * BS[2] as usize + cell + 1) as f64 * self.cell;
                    Column { height, top: z as i32 }
                }
            })
            .collect()
    }

    /// The skyline of a batch of rays from `origin` within `range` along
    /// the unit `dirs` ([`Skyline`]): every column of blocks that rays in
    /// the batch's bins of azimuth can reach, as the steepest slope from
    /// the origin to a point no higher than its top, over the azimuths it
    /// spans; the blocks of the origin's column and its neighbours one by
    /// one, each as the box of its occupied cells (those columns' tops may
    /// lie above the origin but beside it). A batch spread over more than
    /// a quarter turn (a Mid-360's) gets none: there the skyline cost more
    /// than the marches it saved (BENCHMARKS.md).
    pub fn skyline(&self, sky: &mut Skyline, origin: &Point, range: f64, dirs: &[Point]) {
        let skip = self.skip();
        let o = origin - self.origin;
        if sky.slope.len() != SKY_BINS {
            sky.slope = vec![f64::INFINITY; SKY_BINS];
        }
        // The bins the last batch marked are "not known" again.
        let (start, len) = std::mem::take(&mut sky.marked);
        for i in 0..len {
            sky.slope[(start + i) % SKY_BINS] = f64::INFINITY;
        }
        if !(o.iter().all(|v| v.is_finite()) && range.is_finite() && range > 0.0) {
            return;
        }
        // The bins the rays fall in (every fourth ray's: a ray in a bin left
        // out is marched), and the shortest run of them round the circle.
        let mut used = [0u64; SKY_BINS / 64];
        for d in dirs.iter().step_by(4) {
            if d.x * d.x + d.y * d.y > 1e-12 {
                let b = sky_bin(pseudo_angle(d.x, d.y));
                used[b / 64] |= 1 << (b % 64);
            }
        }
        let Some((start, len)) = needed_bins(&used).filter(|&(_, len)| len <= SKY_BINS / 4) else { return };
        sky.marked = (start, len);
        for i in 0..len {
            sky.slope[(start + i) % SKY_BINS] = f64::MIN;
        }
        // Where rays in those bins can reach, seen from above: a sector, its
        // box and the two lines that bound it (from the lower edge of the
        // bin before the run to the upper edge of the bin after it).
        let edge = |b: usize| {
            let p = (b % SKY_BINS) as f64 * 4.0 / SKY_BINS as f64;
            let f = p.fract();
            let (x, y) = match p as u32 {
                0 => (1.0 - f, f),
                1 => (-f, 1.0 - f),
                2 => (f - 1.0, -f),
                _ => (f, f - 1.0),
            };
            let n = (x * x + y * y).sqrt();
            (x / n, y / n)
        };
        let (ua, ub) = (edge(start + SKY_BINS - 1), edge(start + len + 1));
        let (mut x0, mut x1, mut y0, mut y1) = (o.x, o.x, o.y, o.y);
        let mut take = |(x, y): (f64, f64)| {
            let (x, y) = (o.x + x * range, o.y + y * range);
            (x0, x1, y0, y1) = (fmin(x0, x), fmax(x1, x), fmin(y0, y), fmax(y1, y));
        };
        take(ua);
        take(ub);
        // An axis inside the sector is where it reaches farthest that way.
        for (q, axis) in [(1.0, 0.0), (0.0, 1.0), (-1.0, 0.0), (0.0, -1.0)].into_iter().enumerate() {
            if (q * SKY_BINS / 4 + 2 * SKY_BINS - start) % SKY_BINS <= len {
                take(axis);
            }
        }
        // Inside: to the left of the first edge, to the right of the second.
        let sides = [(-ua.1, ua.0), (ub.1, -ub.0)];
        let (bx, by) = (self.cell * BS[0] as f64, self.cell * BS[1] as f64);
        let span = |a: f64, b: f64, size: f64, n: i32| {
            let lo = ((a / size).floor() as i64 - 1).clamp(0, n as i64 - 1) as i32;
            let hi = ((b / size).floor() as i64 + 1).clamp(0, n as i64 - 1) as i32;
            lo..=hi
        };
        let nx = self.nb[0];
        let column = nx as usize * self.nb[1] as usize;
        let (ox, oy) = ((o.x / bx).floor(), (o.y / by).floor());
        let bins = (start, len);
        for cy in span(y0, y1, by, self.nb[1]) {
            for cx in span(x0, x1, bx, nx) {
                let c = (cy * nx + cx) as usize;
                let h = skip.columns[c].height;
                if h == f64::MIN {
                    continue;
                }
                // Wholly outside one of the sector's sides.
                let (dx, dy) = ((cx as f64 + 0.5) * bx - o.x, (cy as f64 + 0.5) * by - o.y);
                if sides.iter().any(|(nx, ny)| nx * dx + ny * dy + 0.5 * (bx * nx.abs() + by * ny.abs()) < 0.0) {
                    continue;
                }
                if (cx as f64 - ox).abs() <= 1.0 && (cy as f64 - oy).abs() <= 1.0 {
                    for z in 0..self.nb[2] as usize {
                        if self.is_occupied(z * column + c) {
                            let m = &skip.bounds[self.blocks[z * column + c] as usize - 1];
                            sky_mark(&mut sky.slope, bins, &o, range, [m[0], m[3], m[1], m[4]], m[5]);
                        }
                    }
                } else {
                    let r = [cx as f64 * bx, (cx + 1) as f64 * bx, cy as f64 * by, (cy + 1) as f64 * by];
                    sky_mark(&mut sky.slope, bins, &o, range, r, h);
                }
            }
        }
    }

    /// The kind of a cell's value that is not 0 (cells hold only the
    /// kinds' values, [`RayGrid::set`]).
    #[inline(always)]
    fn kind_of(v: u8) -> CellKind {
        match v {
            1 => CellKind::Points,
            2 => CellKind::Ground,
            _ => CellKind::Building,
        }
    }

    /// Per block in `data`, the one kind of all the cells in its box, or
    /// 0 where they differ or some are empty (see [`Skip::full`]).
    fn full(&self) -> Vec<u8> {
        self.data
            .iter()
            .zip(&self.boxes)
            .map(|(cells, [lo, hi])| {
                let at = |x: u8, y: u8, z: u8| cells[Self::local([x as i32, y as i32, z as i32])];
                let first = at(lo[0], lo[1], lo[2]);
                let uniform =
                    (lo[2]..=hi[2]).all(|z| (lo[1]..=hi[1]).all(|y| (lo[0]..=hi[0]).all(|x| at(x, y, z) == first)));
                if uniform { first } else { 0 }
            })
            .collect()
    }

    fn bounds(&self) -> Vec<[f64; 6]> {
        let mut out = vec![[0.0; 6]; self.data.len()];
        let [nx, ny] = [self.nb[0] as usize, self.nb[1] as usize];
        for (bi, &k) in self.blocks.iter().enumerate() {
            if k == 0 {
                continue;
            }
            let b = [(bi % nx) as i32, ((bi / nx) % ny) as i32, (bi / (nx * ny)) as i32];
            let [lo, hi] = self.boxes[k as usize - 1];
            let m = &mut out[k as usize - 1];
            for i in 0..3 {
                let base = b[i] * BS[i];
                m[i] = (base + lo[i] as i32) as f64 * self.cell;
                m[i + 3] = (base + hi[i] as i32 + 1) as f64 * self.cell;
            }
        }
        out
    }

    /// The first occupied cell along the ray from `origin` in the unit
    /// direction `dir`, within `max` metres: its distance (where the ray
    /// enters the cell) and kind.
    ///
    /// On an x86-64 CPU with AVX2 and BMI (most since 2013) the march is
    /// the same code compiled for those instructions, chosen at run time;
    /// both do the same operations on the same numbers, so they give the
    /// same results (tested).
    pub fn cast(&self, origin: &Point, dir: &Point, max: f64) -> Option<(f64, CellKind)> {
        with_v3(|| self.rays_from(origin).cast_any(dir, max))
    }

    /// Rays from `origin` ([`RaysFrom`]).
    pub fn rays_from(&self, origin: &Point) -> RaysFrom<'_> {
        let o = origin - self.origin;
        let finite = o.iter().all(|v| v.is_finite());
        let inside = finite && (0..3).all(|i| o[i] >= 0.0 && o[i] <= self.size(i));
        RaysFrom {
            grid: self,
            skip: self.skip(),
            o: finite.then_some(o),
            inside: inside.then(|| {
                let (column, faces) = self.start(&o, &o);
                let walls = [0, 1, 2].map(|i| [-o[i], self.size(i) - o[i]]);
                Start { column, faces, walls }
            }),
        }
    }

    /// The grid's size along axis `i`, m.
    #[inline(always)]
    fn size(&self, i: usize) -> f64 {
        (self.nb[i] * BS[i]) as f64 * self.cell
    }

    /// The column a ray from `o` starts in at `p` (kept in the grid), and
    /// how far `o` is from that column's faces (x low, x high, y low,
    /// y high).
    #[inline(always)]
    fn start(&self, o: &Point, p: &Point) -> ([i32; 2], [f64; 4]) {
        let (bx, by) = (self.cell * BS[0] as f64, self.cell * BS[1] as f64);
        // `max` then `min` where `clamp` would also check that its bounds
        // are in order (they are).
        let cx = floor(p.x * self.inv_block[0]).max(0).min(self.nb[0] - 1);
        let cy = floor(p.y * self.inv_block[1]).max(0).min(self.nb[1] - 1);
        let faces =
            [cx as f64 * bx - o.x, (cx + 1) as f64 * bx - o.x, cy as f64 * by - o.y, (cy + 1) as f64 * by - o.y];
        ([cx, cy], faces)
    }

    /// A ray from `o` (from the grid's corner; finite) for any CPU.
    #[inline(always)]
    fn cast_from(&self, skip: &Skip, o: &Point, dir: &Point, max: f64) -> Option<(f64, CellKind)> {
        let inv = dir.map(|v| if v.abs() < 1e-12 { f64::INFINITY } else { 1.0 / v });
        // Clip to the grid.
        let (mut t0, mut t1) = (0.0f64, max);
        for i in 0..3 {
            let size = self.size(i);
            if dir[i].abs() < 1e-12 {
                if o[i] < 0.0 || o[i] > size {
                    return None;
                }
                continue;
            }
            let (a, b) = (-o[i] * inv[i], (size - o[i]) * inv[i]);
            let (a, b) = if a > b { (b, a) } else { (a, b) };
            t0 = fmax(t0, a);
            t1 = fmin(t1, b);
        }
        if t0 >= t1 {
            return None;
        }
        let (column, faces) = self.start(o, &(o + dir * t0));
        self.march(skip, o, dir, &inv, [t0, t1], column, faces)
    }

    /// The march from `t0` to `t1` (grid coordinates): the columns of
    /// blocks the ray crosses seen from above (a DDA in x and y), and in
    /// each column where the ray passes below its top, the blocks it
    /// crosses there from top to bottom or bottom to top as it goes (the
    /// ray's height moves one way), those that hold anything cell by
    /// cell. The first column where it meets a cell holds its first cell,
    /// so the hit is the one a DDA through every cell finds (tested).
    ///
    /// The ray starts in column `[cx, cy]`, `faces` away from that
    /// column's faces (x low, x high, y low, y high, from `o`).
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn march(
        &self,
        skip: &Skip,
        o: &Point,
        d: &Point,
        inv: &Point,
        [t0, t1]: [f64; 2],
        [cx, cy]: [i32; 2],
        faces: [f64; 4],
    ) -> Option<(f64, CellKind)> {
        let sign = |v: f64| i32::from(v > 1e-12) - i32::from(v < -1e-12);
        let step = [sign(d.x), sign(d.y), sign(d.z)];
        let (bx, by) = (self.cell * BS[0] as f64, self.cell * BS[1] as f64);
        let [nx, ny, _] = self.nb;
        // Per axis: the next boundary's t, the t between boundaries, the
        // column index's stride and the columns left before the grid's face.
        let (mut tx, dx, sx, mut lx) = match step[0] {
            0 => (f64::INFINITY, 0.0, 0isize, 0),
            1 => (faces[1] * inv.x, bx * inv.x, 1, nx - 1 - cx),
            _ => (faces[0] * inv.x, -bx * inv.x, -1, cx),
        };
        let (mut ty, dy, sy, mut ly) = match step[1] {
            0 => (f64::INFINITY, 0.0, 0isize, 0),
            1 => (faces[3] * inv.y, by * inv.y, nx as isize, ny - 1 - cy),
            _ => (faces[2] * inv.y, -by * inv.y, -(nx as isize), cy),
        };
        let mut c = (cy * nx + cx) as isize;
        let mut t = t0;
        let mut z_in = o.z + d.z * t;
        loop {
            let out = fmin(fmin(tx, ty), t1);
            let z_out = o.z + d.z * out;
            // SAFETY: `c` starts in the grid's columns and moves only while
            // the counts of columns left say it stays in them.
            let column = unsafe { *skip.columns.get_unchecked(c as usize) };
            // Below the column's top somewhere in it (a margin for rounding).
            if fmin(z_in, z_out) < column.height + 1e-9
                && let Some(hit) = self.column(skip, c as usize, column.top, o, d, inv, &step, [t, out], [z_in, z_out])
            {
                return Some(hit);
            }
            if out >= t1 {
                return None;
            }
            if tx <= ty {
                if lx == 0 {
                    return None;
                }
                t = tx;
                tx += dx;
                c += sx;
                lx -= 1;
            } else {
                if ly == 0 {
                    return None;
                }
                t = ty;
                ty += dy;
                c += sy;
                ly -= 1;
            }
            z_in = z_out;
        }
    }

    /// The first occupied cell in column `c` (highest occupied block
    /// `top`) along the ray from `t` to `out` (heights `z_in` to `z_out`
    /// there): the blocks it crosses in the order it crosses them, those
    /// that hold anything tested against the box of their cells, and
    /// marched cell by cell where it meets a box that is not full.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn column(
        &self,
        skip: &Skip,
        c: usize,
        top: i32,
        o: &Point,
        d: &Point,
        inv: &Point,
        step: &[i32; 3],
        [t, out]: [f64; 2],
        [z_in, z_out]: [f64; 2],
    ) -> Option<(f64, CellKind)> {
        let nz = self.nb[2];
        let columns = self.nb[0] as usize * self.nb[1] as usize;
        let block = |z: f64| floor(z * self.inv_block[2]).max(0).min(nz - 1);
        let (a, b) = (block(z_in), block(z_out));
        // The blocks from `z` to `end` in the order the ray crosses them,
        // none above the top (nothing there). A level ray (its height
        // moves by less than 1e-12 a metre) stays in its block.
        let (mut z, end, stride) = if step[2] > 0 {
            (a, b.min(top), columns as isize)
        } else if step[2] == 0 {
            (a, a, 0)
        } else {
            (a.min(top), b, -(columns as isize))
        };
        // None at all where the ray stays above the top (its lowest height
        // may lie within the margin above it), or where the rounding
        // turned the segment's ends round.
        if (end - z) * step[2] < 0 {
            return None;
        }
        let mut k = (z as usize * columns + c) as isize;
        loop {
            // SAFETY (the reads below): `z` runs between two levels clamped
            // into the grid, so `k` is one of its blocks; an occupied block
            // has a slot in `data`, and the tables (made from `data` after
            // the last change of a cell) have one entry per slot.
            if unsafe { *self.occupied.get_unchecked(k as usize / 64) } & (1 << (k as usize % 64)) != 0 {
                let slot = unsafe { *self.blocks.get_unchecked(k as usize) } as usize - 1;
                // The part of the ray inside the box of the block's occupied cells.
                let m = unsafe { skip.bounds.get_unchecked(slot) };
                let (mut e0, mut e1) = (t, out);
                // Axis by axis, written out (a loop over the axes was not
                // unrolled).
                let mut slab = |lo: f64, hi: f64, o: f64, inv: f64, s: i32| {
                    if s == 0 {
                        // Along the box's face or outside it on this axis.
                        if o < lo || o > hi {
                            e1 = f64::NEG_INFINITY;
                        }
                    } else {
                        let (u, v) = ((lo - o) * inv, (hi - o) * inv);
                        e0 = fmax(e0, fmin(u, v));
                        e1 = fmin(e1, fmax(u, v));
                    }
                };
                slab(m[0], m[3], o.x, inv.x, step[0]);
                slab(m[1], m[4], o.y, inv.y, step[1]);
                slab(m[2], m[5], o.z, inv.z, step[2]);
                if e0 < e1 {
                    let full = unsafe { *skip.full.get_unchecked(slot) };
                    if full != 0 {
                        return Some((e0, Self::kind_of(full)));
                    }
                    let nx = self.nb[0] as usize;
                    let b = [(c % nx) as i32, (c / nx) as i32, z];
                    if let Some(hit) =
                        self.march_block(unsafe { self.data.get_unchecked(slot) }, b, o, d, inv, step, e0, e1)
                    {
                        return Some(hit);
                    }
                }
            }
            if z == end {
                return None;
            }
            z += step[2];
            k += stride;
        }
    }

    /// The cells of block `b` from `t` to `exit`. The axes are unrolled
    /// into scalars (no indexed arrays in the loop) and the cell's index
    /// moves by a stride; a count per axis says when the ray leaves the
    /// block. Visits the same cells in the same order as a textbook DDA.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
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
        // Per axis: the next boundary's t, the t between boundaries, the
        // index stride, and the cells left before the block's face.
        #[inline(always)]
        #[allow(clippy::too_many_arguments)]
        fn axis(
            i: usize,
            b: [i32; 3],
            p: &Point,
            o: &Point,
            inv: &Point,
            step: &[i32; 3],
            cell: f64,
            inv_cell: f64,
        ) -> Axis {
            let lo = b[i] * BS[i];
            let c = floor(p[i] * inv_cell).max(lo).min(lo + BS[i] - 1);
            let stride = [1, BS[0], BS[0] * BS[1]][i] as isize;
            match step[i] {
                0 => (c, f64::INFINITY, f64::INFINITY, 0isize, 0i32),
                s => {
                    let next = ((c + i32::from(s > 0)) as f64 * cell - o[i]) * inv[i];
                    let left = if s > 0 { lo + BS[i] - 1 - c } else { c - lo };
                    (c, next, cell * inv[i].abs(), stride * s as isize, left)
                }
            }
        }
        let (cx, mut tx, dx, sx, mut nx) = axis(0, b, &p, o, inv, step, cell, self.inv_cell);
        let (cy, mut ty, dy, sy, mut ny) = axis(1, b, &p, o, inv, step, cell, self.inv_cell);
        let (cz, mut tz, dz, sz, mut nz) = axis(2, b, &p, o, inv, step, cell, self.inv_cell);
        let mut idx = Self::local([cx, cy, cz]) as isize;
        let mut enter = t;
        loop {
            let v = data[idx as usize];
            if v != 0 {
                return Some((enter, Self::kind_of(v)));
            }
            if tx <= ty && tx <= tz {
                if tx >= exit || nx == 0 {
                    return None;
                }
                enter = tx;
                tx += dx;
                idx += sx;
                nx -= 1;
            } else if ty <= tz {
                if ty >= exit || ny == 0 {
                    return None;
                }
                enter = ty;
                ty += dy;
                idx += sy;
                ny -= 1;
            } else {
                if tz >= exit || nz == 0 {
                    return None;
                }
                enter = tz;
                tz += dz;
                idx += sz;
                nz -= 1;
            }
        }
    }
}

/// Rays from one origin (a LiDAR step's): what they share worked out
/// once ([`RayGrid::rays_from`]), each cast as [`RayGrid::cast`] casts it.
#[derive(Debug, Clone, Copy)]
pub struct RaysFrom<'a> {
    grid: &'a RayGrid,
    skip: &'a Skip,
    /// The origin from the grid's corner, where it is finite (a ray from
    /// an origin that is not meets nothing).
    o: Option<Point>,
    /// Where the origin is in the grid (every ray starts there).
    inside: Option<Start>,
}

/// Where rays start inside the grid: the column, how far the start is
/// from that column's faces (x low, x high, y low, y high) and from the
/// grid's (per axis, low then high).
#[derive(Debug, Clone, Copy)]
struct Start {
    column: [i32; 2],
    faces: [f64; 4],
    walls: [[f64; 2]; 3],
}

impl RaysFrom<'_> {
    /// The first occupied cell along the unit `dir` within `max` metres
    /// ([`RayGrid::cast`]), for any CPU (inlined into [`with_v3`]'s
    /// callers).
    #[inline(always)]
    pub(crate) fn cast_any(&self, dir: &Point, max: f64) -> Option<(f64, CellKind)> {
        // The march compares without the handling of NaN: a ray that is
        // not a ray meets nothing.
        let Some(o) = &self.o else { return None };
        if !(dir.x.is_finite() && dir.y.is_finite() && dir.z.is_finite() && max >= 0.0) {
            return None;
        }
        let g = self.grid;
        let Some(Start { column, faces, walls }) = &self.inside else {
            return g.cast_from(self.skip, o, dir, max);
        };
        // From the origin to where the ray leaves the grid (or its range).
        let inv = dir.map(|v| if v.abs() < 1e-12 { f64::INFINITY } else { 1.0 / v });
        let mut t1 = max;
        for i in 0..3 {
            if dir[i].abs() >= 1e-12 {
                t1 = fmin(t1, walls[i][usize::from(dir[i] > 0.0)] * inv[i]);
            }
        }
        if t1 <= 0.0 {
            return None;
        }
        g.march(self.skip, o, dir, &inv, [0.0, t1], *column, *faces)
    }
}

/// Bins of azimuth in a [`Skyline`].
const SKY_BINS: usize = 1024;

/// What a batch of rays from one origin cannot meet, worked out once for
/// the batch ([`RayGrid::skyline`]): per bin of azimuth around the
/// origin, the steepest slope (rise over horizontal run) from it to a
/// point of an occupied cell within range. A ray steeper than that in
/// its bin passes above everything it could reach: it meets nothing and
/// needs no march. (The march would find nothing either, so a ray's
/// result is the same with a skyline or without: tested.)
#[derive(Debug, Clone, Default)]
pub struct Skyline {
    /// Per bin: the slope, a little steeper (rounding); infinite for the
    /// bins outside the batch's (nothing known).
    slope: Vec<f64>,
    /// The run of bins marked: the first and how many.
    marked: (usize, usize),
}

impl Skyline {
    /// Whether the ray along the unit `d` from the skyline's origin surely
    /// meets nothing (false where that is not known: a ray straight up or
    /// down, a bin outside the batch's, no skyline made).
    #[inline(always)]
    pub fn clear(&self, d: &Point) -> bool {
        let run2 = d.x * d.x + d.y * d.y;
        if !(self.marked.1 > 0 && run2 > 1e-12 && d.z.is_finite()) {
            return false;
        }
        // `d.z / √run2 > k`, without the root and the division.
        let k = self.slope[sky_bin(pseudo_angle(d.x, d.y))];
        let (z2, k2) = (d.z * d.z, k * k * run2);
        if k >= 0.0 { d.z > 0.0 && z2 > k2 } else { d.z >= 0.0 || z2 < k2 }
    }
}

/// An angle's stand-in that grows with it, in [0, 4) from the +x axis
/// counterclockwise, a quarter turn per unit and exact at the axes: one
/// division where `atan2` costs tens of instructions.
#[inline(always)]
fn pseudo_angle(x: f64, y: f64) -> f64 {
    if y >= 0.0 {
        if x >= 0.0 { y / (x + y) } else { 1.0 - x / (y - x) }
    } else if x < 0.0 {
        2.0 - y / (-x - y)
    } else {
        3.0 + x / (x - y)
    }
}

#[inline(always)]
fn sky_bin(p: f64) -> usize {
    ((p * (SKY_BINS / 4) as f64) as usize).min(SKY_BINS - 1)
}

/// What occupied cells within `[x0, x1] × [y0, y1]` no higher than `top`
/// hide from `o`: the steepest slope to one of their points within
/// `range`, marked over their azimuths in the bins `start..start + len`
/// (round the circle).
fn sky_mark(
    sky: &mut [f64],
    (start, len): (usize, usize),
    o: &Point,
    range: f64,
    [ax, zx, ay, zy]: [f64; 4],
    top: f64,
) {
    let (nx, ny) = (fmax(fmax(ax - o.x, o.x - zx), 0.0), fmax(fmax(ay - o.y, o.y - zy), 0.0));
    let near = (nx * nx + ny * ny).sqrt();
    if near > range {
        return;
    }
    let (fx, fy) = (fmax(o.x - ax, zx - o.x), fmax(o.y - ay, zy - o.y));
    let far = fmin((fx * fx + fy * fy).sqrt(), range);
    let rise = top - o.z;
    // Above the origin the nearest point is the steepest, below it the
    // farthest (a little steeper: rounding).
    let slope = if rise > 0.0 { if near > 1e-9 { rise / near } else { f64::INFINITY } } else { rise / far };
    let slope = slope + 1e-9 * (1.0 + slope.abs());
    // The bins from `a` to `b` and one more on each side (rounding; round
    // past the +x axis too), those of them in the batch's run.
    let mut mark = |a: usize, b: usize| {
        let first = (a + 2 * SKY_BINS - 1 - start) % SKY_BINS;
        let end = first + b - a + 3;
        for i in (first..end.min(len)).chain(0..end.saturating_sub(SKY_BINS).min(len)) {
            let s = &mut sky[(start + i) % SKY_BINS];
            *s = fmax(*s, slope);
        }
    };
    if near <= 1e-6 {
        // The origin is over (or at) the box: every azimuth.
        mark(1, SKY_BINS - 2);
        return;
    }
    let corners = [
        pseudo_angle(ax - o.x, ay - o.y),
        pseudo_angle(zx - o.x, ay - o.y),
        pseudo_angle(ax - o.x, zy - o.y),
        pseudo_angle(zx - o.x, zy - o.y),
    ];
    let lo = corners.iter().copied().fold(f64::INFINITY, fmin);
    let hi = corners.iter().copied().fold(f64::NEG_INFINITY, fmax);
    if hi - lo <= 2.0 {
        mark(sky_bin(lo), sky_bin(hi));
    } else {
        // Across the +x axis (a box seen from outside spans less than half
        // a turn): from the corners near 4 round to those near 0.
        let wrap_lo = corners.iter().copied().filter(|&c| c > 2.0).fold(f64::INFINITY, fmin);
        let wrap_hi = corners.iter().copied().filter(|&c| c <= 2.0).fold(f64::NEG_INFINITY, fmax);
        mark(sky_bin(wrap_lo), SKY_BINS - 1);
        mark(0, sky_bin(wrap_hi));
    }
}

/// The shortest run of bins round the circle that holds every bin set in
/// `used`: its first bin and length (none for no bin).
fn needed_bins(used: &[u64; SKY_BINS / 64]) -> Option<(usize, usize)> {
    let set = |b: usize| used[b / 64] & (1 << (b % 64)) != 0;
    let first = (0..SKY_BINS).find(|&b| set(b))?;
    // What is left out is the widest gap between set bins (the one round
    // the circle from the last to the first among them).
    let (mut prev, mut gap, mut after) = (first, 0, first);
    for b in first + 1..SKY_BINS {
        if set(b) {
            if b - prev - 1 > gap {
                (gap, after) = (b - prev - 1, b);
            }
            prev = b;
        }
    }
    if SKY_BINS - 1 - prev + first >= gap {
        return Some((first, prev - first + 1));
    }
    Some((after, SKY_BINS - gap))
}

/// The smaller of two numbers that are not NaN (one instruction, where
/// `f64::min` adds the handling of NaN).
#[inline(always)]
fn fmin(a: f64, b: f64) -> f64 {
    if a < b { a } else { b }
}

/// The larger of two numbers that are not NaN.
#[inline(always)]
fn fmax(a: f64, b: f64) -> f64 {
    if a > b { a } else { b }
}

/// `⌊x⌋` for the march's coordinates, in blocks or cells (|x| < 2³¹):
/// x rounded to the nearest integer by adding 1.5 × 2⁵², read from the
/// sum's low bits, and one less where that rounded up. A few instructions
/// without branches, where a checked `as i32` saturates; outside that
/// range the result is unspecified (the callers clamp it into the grid).
#[inline(always)]
fn floor(x: f64) -> i32 {
    let r = (x + 6_755_399_441_055_744.0).to_bits() as i32;
    r - i32::from(r as f64 > x)
}

/// Whether this CPU has what [`with_v3`] compiles for
/// (asked once).
#[cfg(target_arch = "x86_64")]
/// `f()`, compiled a second time for AVX2 and BMI (most x86-64 CPUs since
/// 2013) and run so where the CPU has them: the march inlined into it does
/// the same operations on the same numbers either way (no fused multiply
/// and add unless asked), so it gives the same results (tested).
#[inline(always)]
pub(crate) fn with_v3<R>(f: impl FnOnce() -> R) -> R {
    #[cfg(target_arch = "x86_64")]
    if has_v3() {
        #[target_feature(enable = "avx,avx2,bmi1,bmi2,lzcnt,popcnt,sse3,ssse3,sse4.1,sse4.2")]
        fn v3<R>(f: impl FnOnce() -> R) -> R {
            f()
        }
        // SAFETY: the CPU has the instructions `v3` is compiled for.
        return unsafe { v3(f) };
    }
    f()
}

fn has_v3() -> bool {
    use std::sync::atomic::{AtomicU8, Ordering};
    static HAS: AtomicU8 = AtomicU8::new(0);
    match HAS.load(Ordering::Relaxed) {
        0 => {
            let has = std::is_x86_feature_detected!("avx2")
                && std::is_x86_feature_detected!("bmi1")
                && std::is_x86_feature_detected!("bmi2")
                && std::is_x86_feature_detected!("lzcnt")
                && std::is_x86_feature_detected!("popcnt")
                && std::is_x86_feature_detected!("sse4.2");
            HAS.store(1 + u8::from(has), Ordering::Relaxed);
            has
        }
        v => v == 2,
    }
}

/// A block's axis for the cell march: the cell, the next boundary's t,
/// the t between boundaries, the index stride, the cells left.
type Axis = (i32, f64, f64, isize, i32);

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

    /// A cell set after a cast, in a block that already held cells, is
    /// met by the next cast (its block's box and column's top are made
    /// again).
    #[test]
    fn a_cell_set_after_a_cast_is_met() {
        let mut g = RayGrid::new(Point::new(-10.0, -10.0, 0.0), Point::new(10.0, 10.0, 10.0), 0.5);
        g.set([1, 2, 0], CellKind::Points);
        // A ray along x a cell above it.
        let (o, d) = (Point::new(-9.9, -8.75, 0.75), Point::x());
        assert_eq!(g.cast(&o, &d, 30.0), None);
        // In the same block as the first cell, on the ray's way.
        g.set([6, 2, 1], CellKind::Ground);
        let (t, kind) = g.cast(&o, &d, 30.0).expect("the new cell");
        assert_eq!(kind, CellKind::Ground);
        assert!((t - 2.9).abs() < 1e-9, "{t}");
    }

    #[test]
    fn the_memory_counts_what_the_march_reads() {
        let g = grid();
        let before = g.memory();
        g.cast(&Point::new(0.0, 0.0, 3.1), &Point::x(), 100.0);
        let s = g.skip();
        let tables = std::mem::size_of_val(&s.columns[..]) + std::mem::size_of_val(&s.bounds[..]) + s.full.len();
        let held = g.blocks.len() * 4
            + g.occupied.len() * 8
            + std::mem::size_of_val(&g.data[..])
            + std::mem::size_of_val(&g.boxes[..]);
        assert_eq!(before, held + tables);
        assert_eq!(g.memory(), before);
    }

    /// The march compiled for AVX2 gives what the march for any CPU gives,
    /// to the bit, on rays in every direction through a generated city.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn both_builds_of_the_march_agree() {
        use rand::Rng;
        if !has_v3() {
            return;
        }
        let g = RayGrid::generated_city(5);
        let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(2);
        let mut hits = 0;
        for _ in 0..20_000 {
            let o = Point::new(
                rng.random_range(-150.0..150.0),
                rng.random_range(-150.0..150.0),
                rng.random_range(1.0..50.0),
            );
            let d = Point::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0));
            let d = d.normalize();
            let any = g.rays_from(&o).cast_any(&d, 120.0);
            // With the instructions, `cast` runs the build for them.
            let v3 = g.cast(&o, &d, 120.0);
            let bits = |c: Option<(f64, CellKind)>| c.map(|(t, k)| (t.to_bits(), k));
            assert_eq!(bits(any), bits(v3), "{o:?} {d:?}");
            // What the rays from one origin share, worked out once, gives
            // what each ray's own start gives.
            assert_eq!(bits(any), bits(g.cast_from(g.skip(), &(o - g.origin), &d, 120.0)), "{o:?} {d:?}");
            hits += usize::from(any.is_some());
        }
        assert!(hits > 5_000, "{hits} hits");
    }

    #[test]
    fn rays_that_are_not_rays_meet_nothing() {
        let g = grid();
        let o = Point::new(0.0, 0.0, 3.1);
        for (o, d, max) in [
            (o, Point::new(f64::NAN, 0.0, -1.0), 100.0),
            (o, Point::new(1.0, f64::INFINITY, 0.0), 100.0),
            (Point::new(f64::NAN, 0.0, 3.0), Point::x(), 100.0),
            (o, Point::x(), f64::NAN),
        ] {
            assert_eq!(g.cast(&o, &d, max), None);
        }
    }

    /// Rays along the axes, straight up and down, level, and from outside
    /// the grid (where the march starts at the grid's face), against
    /// marching in small steps, through a city.
    #[test]
    fn rays_along_the_axes_and_from_outside_agree_with_marching() {
        use rand::Rng;
        let g = RayGrid::generated_city(13);
        let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(14);
        let dirs = [Point::x(), -Point::x(), Point::y(), -Point::y(), Point::z(), -Point::z()];
        let (mut hits, mut outside) = (0, 0);
        for n in 0..4000 {
            let o = if n % 4 == 3 {
                // Outside: beyond a side of the 400 m square, or above it.
                outside += 1;
                match n % 3 {
                    0 => Point::new(-230.0, rng.random_range(-150.0..150.0), rng.random_range(0.5..40.0)),
                    1 => Point::new(rng.random_range(-150.0..150.0), 230.0, rng.random_range(0.5..40.0)),
                    _ => Point::new(rng.random_range(-150.0..150.0), rng.random_range(-150.0..150.0), 90.0),
                }
            } else {
                Point::new(
                    rng.random_range(-190.0..190.0),
                    rng.random_range(-190.0..190.0),
                    rng.random_range(0.5..50.0),
                )
            };
            if g.kind(g.cell_of(&o)) != CellKind::Empty {
                continue;
            }
            let d = if n % 2 == 0 {
                dirs[n / 2 % 6]
            } else {
                // Level, or nearly along an axis.
                let a = rng.random_range(0.0..std::f64::consts::TAU);
                let e = if n % 4 == 1 { 0.0 } else { rng.random_range(-1e-9..1e-9) };
                Point::new(a.cos(), a.sin(), e).normalize()
            };
            let max = 120.0;
            let fine =
                (0..12_000).map(|k| k as f64 * 0.01).find(|t| g.kind(g.cell_of(&(o + d * *t))) != CellKind::Empty);
            let grazes = |t: f64| near_occupied(&g, &(o + d * (t + 1e-6)), 1e-3);
            match (g.cast(&o, &d, max), fine) {
                (None, None) => {}
                (Some((t, _)), Some(u)) if (t - u).abs() < 0.02 => hits += 1,
                (Some((t, _)), Some(u)) if t < u && grazes(t) => hits += 1,
                (Some((t, _)), None) if grazes(t) => hits += 1,
                (a, b) => panic!("cast {a:?} vs marched {b:?} from {o:?} along {d:?}"),
            }
        }
        assert!(hits > 1000 && outside > 500, "{hits} hits, {outside} from outside");
    }

    #[test]
    fn the_march_floor_is_floor() {
        let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(9);
        let mut values = vec![0.0, -0.0, 0.5, -0.5, 1.5, -1.5, 2.5, -2.5, 1e-12, -1e-12, 7.0, -7.0];
        for k in [1.0, 1e3, 1e6, 1e9, 2.0e9] {
            for _ in 0..2000 {
                use rand::Rng;
                values.push(rng.random_range(-k..k));
            }
        }
        for i in -3000..3000 {
            let v = i as f64 / 4.0;
            values.extend([v, v.next_up(), v.next_down()]);
        }
        for x in values {
            assert_eq!(floor(x), x.floor() as i32, "{x}");
        }
        // Outside its range: any number, and no panic.
        for x in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 1e300, -1e300] {
            let _ = floor(x);
        }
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

    /// A city on rolling ground, with trees of voxels: rays from a rover's
    /// and a drone's heights (rays that graze the ground, pass under the
    /// trees and over the roofs) against marching in small steps.
    #[test]
    fn rays_over_a_rolling_city_agree_with_marching() {
        use rand::Rng;
        let g = RayGrid::generated_city(11);
        let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(12);
        let ground = |x: f64, y: f64| 0.01 * x + (y / 40.0).sin();
        let (mut hits, mut n) = (0, 0);
        while n < 3000 {
            let (x, y) = (rng.random_range(-150.0..150.0), rng.random_range(-150.0..150.0));
            let h = if n % 2 == 0 { rng.random_range(0.7..2.0) } else { rng.random_range(8.0..50.0) };
            let o = Point::new(x, y, ground(x, y) + h);
            let d = Point::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-0.5..0.3));
            if d.norm() < 1e-3 || g.kind(g.cell_of(&o)) != CellKind::Empty {
                continue;
            }
            n += 1;
            let d = d.normalize();
            let fine = (0..8000).map(|k| k as f64 * 0.01).find(|t| g.kind(g.cell_of(&(o + d * *t))) != CellKind::Empty);
            // A hit that small steps do not see must be where the ray grazes
            // an occupied cell (an edge or a corner of it).
            let grazes = |t: f64| near_occupied(&g, &(o + d * (t + 1e-6)), 1e-3);
            match (g.cast(&o, &d, 80.0), fine) {
                (None, None) => {}
                (Some((t, _)), Some(u)) if (t - u).abs() < 0.02 => hits += 1,
                (Some((t, _)), Some(u)) if t < u && grazes(t) => hits += 1,
                (Some((t, _)), None) if grazes(t) => hits += 1,
                (a, b) => panic!("cast {a:?} vs marched {b:?} from {o:?} along {d:?}"),
            }
        }
        assert!(hits > 1500, "{hits} hits");
        // Those rays met blocks whose box is full (buildings) and blocks
        // whose box is not (ground on a slope, trees).
        let full = &g.skip().full;
        assert!(full.contains(&(CellKind::Building as u8)) && full.contains(&0));
    }

    /// Whether an occupied cell lies within `tol` of `p`.
    fn near_occupied(g: &RayGrid, p: &Point, tol: f64) -> bool {
        let c = g.cell_of(p);
        (-1..=1).any(|dz| {
            (-1..=1).any(|dy| {
                (-1..=1).any(|dx| {
                    let n = [c[0] + dx, c[1] + dy, c[2] + dz];
                    let lo = g.origin + Point::new(n[0] as f64, n[1] as f64, n[2] as f64) * g.cell;
                    let gap = (0..3).map(|i| (lo[i] - p[i]).max(p[i] - lo[i] - g.cell).max(0.0)).fold(0.0, f64::max);
                    g.kind(n) != CellKind::Empty && gap <= tol
                })
            })
        })
    }

    #[test]
    fn rays_between_sparse_voxels_miss_nothing() {
        // A sparse world: a few boxes of voxels far apart in the air, so
        // rays pass below, above and beside columns' tops; every cast
        // against marching in small steps.
        use rand::Rng;
        let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(5);
        let mut g = RayGrid::new(Point::new(-100.0, -100.0, 0.0), Point::new(100.0, 100.0, 60.0), 0.5);
        for _ in 0..150 {
            let c =
                Point::new(rng.random_range(-90.0..90.0), rng.random_range(-90.0..90.0), rng.random_range(2.0..55.0));
            g.fill_box(&c, &(c + Point::repeat(rng.random_range(0.5..6.0))), CellKind::Points);
        }
        let (mut hits, mut far) = (0, 0);
        for _ in 0..3000 {
            let o =
                Point::new(rng.random_range(-90.0..90.0), rng.random_range(-90.0..90.0), rng.random_range(1.0..59.0));
            let d = Point::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0));
            if d.norm() < 1e-3 || g.kind(g.cell_of(&o)) != CellKind::Empty {
                continue;
            }
            let d = d.normalize();
            let fine =
                (0..12000).map(|k| k as f64 * 0.01).find(|t| g.kind(g.cell_of(&(o + d * *t))) != CellKind::Empty);
            match (g.cast(&o, &d, 120.0), fine) {
                (None, None) => {}
                (Some((t, _)), Some(u)) => {
                    hits += 1;
                    far += usize::from(t > 40.0);
                    assert!((t - u).abs() < 0.02, "cast {t} vs marched {u}");
                }
                (a, b) => panic!("cast {a:?} vs marched {b:?} from {o:?} along {d:?}"),
            }
        }
        assert!(hits > 150, "{hits} hits: the test must cast rays that hit");
        assert!(far > 20, "{far} hits beyond 40 m: and rays that cross many columns first");
    }

    /// Batches of rays from one origin in a wedge of azimuth (a spinning
    /// LiDAR's step): a ray the skyline clears is one the march finds
    /// nothing for, from rovers', drones' and roof-top heights, over a
    /// city and over towers of voxels that stand beside the origin. One
    /// skyline serves every batch in turn; wedges wider than a quarter
    /// turn get none.
    #[test]
    fn a_skyline_clears_only_rays_that_meet_nothing() {
        use rand::Rng;
        let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(31);
        let city = RayGrid::generated_city(21);
        let mut towers = RayGrid::new(Point::new(-60.0, -60.0, 0.0), Point::new(60.0, 60.0, 40.0), 0.5);
        towers.fill_box(&Point::new(-60.0, -60.0, 0.0), &Point::new(60.0, 60.0, 0.5), CellKind::Ground);
        for _ in 0..60 {
            let c = Point::new(rng.random_range(-55.0..55.0), rng.random_range(-55.0..55.0), 0.0);
            let h = rng.random_range(1.0..38.0);
            towers.fill_box(&c, &(c + Point::new(0.5, 0.5, h)), CellKind::Points);
        }
        let mut sky = Skyline::default();
        let (mut cleared, mut missed, mut wide) = (0, 0, 0);
        for batch in 0..400 {
            let g = if batch % 2 == 0 { &city } else { &towers };
            let (x, y) = (rng.random_range(-50.0..50.0), rng.random_range(-50.0..50.0));
            let o = Point::new(x, y, [1.5, 8.0, 25.0, 45.0][batch / 2 % 4] + rng.random_range(0.0..3.0));
            if g.kind(g.cell_of(&o)) != CellKind::Empty {
                continue;
            }
            let (mid, span) = (rng.random_range(0.0..std::f64::consts::TAU), rng.random_range(0.01..2.5));
            let range = rng.random_range(20.0..110.0);
            let dirs: Vec<Point> = (0..300)
                .map(|_| {
                    let (a, e) = (mid + rng.random_range(-0.5..0.5) * span, rng.random_range(-0.6..1.2f64));
                    Point::new(a.cos() * e.cos(), a.sin() * e.cos(), e.sin())
                })
                .collect();
            g.skyline(&mut sky, &o, range, &dirs);
            for d in &dirs {
                let hit = g.cast(&o, d, range);
                if sky.clear(d) {
                    assert_eq!(hit, None, "batch {batch}: cleared a ray that hits, from {o:?} along {d:?}");
                    cleared += 1;
                    // (Its bins come from every fourth ray: a wedge a little
                    // wider than a quarter turn may have them within one.)
                    wide += usize::from(span > 1.9);
                }
                missed += usize::from(hit.is_none());
            }
        }
        // It must clear most of the rays that meet nothing, else it is no use.
        assert!(missed > 20_000 && cleared * 2 > missed, "{cleared} cleared of {missed} that meet nothing");
        assert_eq!(wide, 0, "a wedge wider than a quarter turn gets no skyline");
    }

    #[test]
    fn bins_and_angles() {
        // The angle's stand-in grows with the angle, exact at the axes.
        let mut last = -1.0;
        for k in 0..4000 {
            let a = k as f64 * std::f64::consts::TAU / 4000.0;
            let p = pseudo_angle(a.cos(), a.sin());
            assert!(p > last && p < 4.0, "at {a}: {p} after {last}");
            last = p;
        }
        for (q, (x, y)) in [(1.0, 0.0), (0.0, 1.0), (-1.0, 0.0), (0.0, -1.0)].into_iter().enumerate() {
            assert_eq!(pseudo_angle(x, y), q as f64);
        }
        // The shortest run round the circle that holds the set bins.
        let run = |bins: &[usize]| {
            let mut used = [0u64; SKY_BINS / 64];
            for &b in bins {
                used[b / 64] |= 1 << (b % 64);
            }
            needed_bins(&used)
        };
        assert_eq!(run(&[]), None);
        assert_eq!(run(&[5]), Some((5, 1)));
        assert_eq!(run(&[10, 11, 40]), Some((10, 31)));
        assert_eq!(run(&[0, SKY_BINS - 1]), Some((SKY_BINS - 1, 2)));
        assert_eq!(run(&[3, SKY_BINS - 20, SKY_BINS - 2]), Some((SKY_BINS - 20, 24)));
        assert_eq!(run(&[0, 300, 600, 900]), Some((300, 725)));
    }
}
