//! A LiDAR step's rays cast on a [`RayGrid`] by this thread and a helper
//! thread together. A step is about a thousand rays and a tenth of a
//! millisecond of work: waking a pooled thread that sleeps costs as much
//! (measured: the compute pool gained nothing), so the helper spins a
//! while after each batch and sleeps only when no batch comes. The rays
//! are handed out in chunks that whichever thread is free takes, so a
//! helper that is late (asleep, or its core busy with another job) costs
//! nothing: this thread casts its share too. Every ray's result depends
//! on that ray alone, so the results are the same whoever casts them.
//! The helper first makes the batch's [`Skyline`], which spares the rays
//! that pass above everything their march; chunks cast before it is
//! made march every ray, to the same results.

use std::any::Any;
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, RwLock};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use super::raygrid::{RayGrid, Skyline, with_v3};
use super::sensed::clearly_apart;
use super::shapes::Shape;
use crate::geom::Point;

/// Rays a thread takes at a time.
const CHUNK: usize = 64;
/// Fewer rays than this are cast on this thread alone.
const MIN_SHARED: usize = 2 * CHUNK;
/// Batches cast without a skyline after one that cleared little.
const SKY_REST: u32 = 16;
/// How long the helper waits for the next batch before it sleeps.
const SPIN: Duration = Duration::from_micros(300);

/// Casters with a helper alive in the process: a helper helps only while
/// its caster is the only one (side-by-side jobs already use the other
/// cores).
static ALIVE: AtomicUsize = AtomicUsize::new(0);

/// Work that goes with a batch and that the helper does first, while
/// this thread casts (a sensor's noise draws), handed back with the casts.
pub trait SideJob: Send + 'static {
    fn run(&mut self);
}

impl SideJob for () {
    fn run(&mut self) {}
}

trait AnyJob: Send {
    fn run(&mut self);
    fn into_any(self: Box<Self>) -> Box<dyn Any>;
}

impl<J: SideJob> AnyJob for J {
    fn run(&mut self) {
        SideJob::run(self);
    }
    fn into_any(self: Box<Self>) -> Box<dyn Any> {
        self
    }
}

/// One ray's result: the static world's hit distance, and the nearest of
/// the batch's shapes that the ray meets no farther than that hit (or
/// its range): the distance and which shape ([`Shape::ray_hit`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cast {
    pub hit: Option<f32>,
    pub shape: Option<(f32, usize)>,
}

/// A step's rays, cast by this thread and, where the machine has a core
/// to spare, a helper.
pub struct GridCaster {
    shared: Arc<Shared>,
    helper: Option<JoinHandle<()>>,
    epoch: u32,
    /// Batches left to cast without a skyline.
    sky_rest: u32,
}

impl std::fmt::Debug for GridCaster {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("GridCaster").field("helper", &self.helper.is_some()).finish()
    }
}

struct Shared {
    grid: Arc<RayGrid>,
    batch: RwLock<Batch>,
    /// The batch's number (high 32 bits) and the next chunk to take.
    claim: AtomicU64,
    /// Chunks the helper has cast, in all.
    helped_total: AtomicUsize,
    parked: AtomicBool,
    stop: AtomicBool,
    /// The batch's side job, and whether it is done.
    side: Mutex<Option<Box<dyn AnyJob>>>,
    side_done: AtomicBool,
    /// The batch's skyline (made by the helper first), and whether it is
    /// made: chunks cast before then march every ray, with the same
    /// results.
    sky: RwLock<Skyline>,
    sky_ready: AtomicBool,
    /// The batch's rays that met its skyline, and those it cleared (high
    /// 32 bits).
    sky_count: AtomicU64,
    /// Work for the helper between batches ([`GridCaster::post_idle`]),
    /// and whether it waits to be done.
    idle: Mutex<Option<Box<dyn AnyJob>>>,
    idle_posted: AtomicBool,
}

#[derive(Default)]
struct Batch {
    origin: Point,
    range: f64,
    dirs: Vec<Point>,
    shapes: Vec<Shape>,
    /// The box around each shape (a ray clear of it by comparisons alone
    /// needs no closer test), and its turn ([`Shape::turn`]).
    boxes: Vec<(Point, Point)>,
    turns: Vec<(f64, f64)>,
    /// Per ray: bit 33 for a hit, the hit's f32 bits below; and 0 for no
    /// shape met, else 1 + the shape's index above its distance's f32
    /// bits.
    out: Vec<AtomicU64>,
    met: Vec<AtomicU64>,
    /// Per chunk: cast (its results stored).
    done: Vec<AtomicBool>,
    /// Whether to make a skyline for the batch.
    sky: bool,
}

const HIT: u64 = 1 << 33;

impl GridCaster {
    /// A caster on `grid`, with a helper thread when the machine has more
    /// than one core (`helper = false`: never).
    pub fn new(grid: Arc<RayGrid>, helper: bool) -> Self {
        let shared = Arc::new(Shared {
            grid,
            batch: RwLock::new(Batch::default()),
            claim: AtomicU64::new(0),
            helped_total: AtomicUsize::new(0),
            parked: AtomicBool::new(false),
            stop: AtomicBool::new(false),
            side: Mutex::new(None),
            side_done: AtomicBool::new(false),
            sky: RwLock::new(Skyline::default()),
            sky_ready: AtomicBool::new(false),
            sky_count: AtomicU64::new(0),
            idle: Mutex::new(None),
            idle_posted: AtomicBool::new(false),
        });
        let cores = std::thread::available_parallelism().map_or(1, |c| c.get());
        let helper = (helper && cores > 1)
            .then(|| {
                let s = shared.clone();
                std::thread::Builder::new().name("lidar helper".into()).spawn(move || help(&s)).ok()
            })
            .flatten();
        if helper.is_some() {
            ALIVE.fetch_add(1, Ordering::SeqCst);
        }
        Self { shared, helper, epoch: 0, sky_rest: 0 }
    }

    /// Whether a helper thread runs, and how many chunks of rays it has
    /// cast.
    pub fn helped(&self) -> Option<usize> {
        self.helper.as_ref().map(|_| self.shared.helped_total.load(Ordering::Relaxed))
    }

    /// Hands `job` to the helper to do while it waits for the next batch
    /// (what this thread does between batches needs no help); it comes
    /// back with [`GridCaster::take_idle`], done or not. One at a time: a
    /// job already posted is dropped.
    pub fn post_idle<J: SideJob>(&mut self, job: J) {
        let s = &*self.shared;
        *s.idle.lock().unwrap_or_else(|e| e.into_inner()) = Some(Box::new(job));
        s.idle_posted.store(self.helper.is_some(), Ordering::Release);
    }

    /// The job given to [`GridCaster::post_idle`], done by the helper or
    /// not (waits while the helper is at it).
    pub fn take_idle<J: SideJob>(&mut self) -> Option<J> {
        let s = &*self.shared;
        s.idle_posted.store(false, Ordering::Release);
        let job = s.idle.lock().unwrap_or_else(|e| e.into_inner()).take()?;
        job.into_any().downcast::<J>().ok().map(|j| *j)
    }

    /// Every ray from `origin` along the unit `dirs`, within `range`:
    /// what it hits in the grid, and which of `shapes` it meets first
    /// before that.
    pub fn cast(&mut self, origin: &Point, dirs: &[Point], range: f64, shapes: &[Shape]) -> Vec<Cast> {
        let mut out = Vec::with_capacity(dirs.len());
        self.cast_each(origin, dirs, range, shapes, (), |_, c, _| out.push(c));
        out
    }

    /// The same casts, each handed to `each` on this thread in the rays'
    /// order as soon as it and those before it are cast: this thread
    /// works on the results while the helper casts the rays after them.
    /// `job` is done before the first cast is handed over (by the helper
    /// as it starts, else here), handed to `each` with every cast and
    /// given back.
    pub fn cast_each<J: SideJob>(
        &mut self,
        origin: &Point,
        dirs: &[Point],
        range: f64,
        shapes: &[Shape],
        job: J,
        mut each: impl FnMut(usize, Cast, &J),
    ) -> J {
        let s = &*self.shared;
        let chunks = dirs.len().div_ceil(CHUNK);
        // A skyline that cleared less than a tenth of the rays (a rover's
        // down a street, whose rays meet walls) is left off for a while:
        // making it cost more than the marches it saved. (A ray's result
        // is the same either way.)
        let count = s.sky_count.swap(0, Ordering::Relaxed);
        let (met, cleared) = (count & 0xffff_ffff, count >> 32);
        if met > 0 && cleared * 10 < met {
            self.sky_rest = SKY_REST;
        }
        let sky = self.sky_rest == 0;
        self.sky_rest = self.sky_rest.saturating_sub(1);
        {
            let mut b = s.batch.write().unwrap_or_else(|e| e.into_inner());
            b.origin = *origin;
            b.range = range;
            b.dirs.clear();
            b.dirs.extend_from_slice(dirs);
            b.shapes.clear();
            b.shapes.extend_from_slice(shapes);
            b.boxes.clear();
            b.boxes.extend(shapes.iter().map(|s| {
                let a = s.aabb();
                (a.min(), a.max())
            }));
            b.turns.clear();
            b.turns.extend(shapes.iter().map(Shape::turn));
            b.out.resize_with(dirs.len(), || AtomicU64::new(0));
            b.met.resize_with(dirs.len(), || AtomicU64::new(0));
            b.done.resize_with(chunks, || AtomicBool::new(false));
            for d in &b.done {
                d.store(false, Ordering::Relaxed);
            }
            s.sky_ready.store(false, Ordering::SeqCst);
            b.sky = sky;
        }
        self.epoch = self.epoch.wrapping_add(1);
        let shared_now = self.helper.is_some() && dirs.len() >= MIN_SHARED && ALIVE.load(Ordering::Relaxed) == 1;
        // Only a batch to share is shown to the helper (one that is not
        // leaves it alone, to sleep once its spin is over).
        let job = if shared_now {
            s.side_done.store(false, Ordering::SeqCst);
            *s.side.lock().unwrap_or_else(|e| e.into_inner()) = Some(Box::new(job));
            None
        } else {
            Some(job)
        };
        if shared_now {
            s.claim.store((self.epoch as u64) << 32, Ordering::SeqCst);
            if s.parked.load(Ordering::SeqCst)
                && let Some(h) = &self.helper
            {
                h.thread().unpark();
            }
        }
        let b = s.batch.read().unwrap_or_else(|e| e.into_inner());
        let hand_over = |c: usize, job: &J, each: &mut dyn FnMut(usize, Cast, &J)| {
            let lo = c * CHUNK;
            let hi = (lo + CHUNK).min(dirs.len());
            for (k, (o, m)) in b.out[lo..hi].iter().zip(&b.met[lo..hi]).enumerate() {
                let (v, m) = (o.load(Ordering::Relaxed), m.load(Ordering::Relaxed));
                let hit = (v & HIT != 0).then(|| f32::from_bits(v as u32));
                let shape = (m != 0).then(|| (f32::from_bits(m as u32), (m >> 32) as usize - 1));
                each(lo + k, Cast { hit, shape }, job);
            }
        };
        if let Some(mut job) = job {
            s.make_sky(&b);
            job.run();
            for c in 0..chunks {
                s.run(&b, c);
                hand_over(c, &job, &mut each);
            }
            return job;
        }
        // Hand over every chunk that is cast, in order; while the next is
        // not, cast one that nobody has taken (or wait for the helper's).
        let mut next = 0;
        let mut job: Option<J> = None;
        while next < chunks || job.is_none() {
            if job.is_none() && s.side_done.load(Ordering::Acquire) {
                let taken = s.side.lock().unwrap_or_else(|e| e.into_inner()).take();
                job = taken.and_then(|j| j.into_any().downcast::<J>().ok()).map(|j| *j);
                assert!(job.is_some(), "the side job comes back");
            } else if let Some(j) = job.as_ref().filter(|_| b.done[next].load(Ordering::Acquire)) {
                hand_over(next, j, &mut each);
                next += 1;
            } else if let Some(c) = s.take(self.epoch, chunks) {
                s.run(&b, c);
                b.done[c].store(true, Ordering::Release);
            } else if job.is_none()
                && let Ok(mut g) = s.side.try_lock()
            {
                // Nothing left to cast and the side job not done: do it
                // here unless the helper is at it.
                if !s.side_done.load(Ordering::Acquire)
                    && let Some(j) = g.as_mut()
                {
                    j.run();
                    s.side_done.store(true, Ordering::Release);
                }
            } else {
                // The helper has a chunk (or the side job) in hand. A helper
                // that died with it (a panic) would leave this waiting.
                assert!(!self.helper.as_ref().is_some_and(|h| h.is_finished()), "the LiDAR helper thread stopped");
                std::hint::spin_loop();
            }
        }
        job.expect("taken above")
    }
}

impl Drop for GridCaster {
    fn drop(&mut self) {
        self.shared.stop.store(true, Ordering::SeqCst);
        if let Some(h) = self.helper.take() {
            ALIVE.fetch_sub(1, Ordering::SeqCst);
            h.thread().unpark();
            let _ = h.join();
        }
    }
}

impl Shared {
    /// The next chunk of batch `epoch`, if one is left.
    fn take(&self, epoch: u32, chunks: usize) -> Option<usize> {
        let mut c = self.claim.load(Ordering::Acquire);
        loop {
            let next = (c & 0xffff_ffff) as usize;
            if (c >> 32) as u32 != epoch || next >= chunks {
                return None;
            }
            match self.claim.compare_exchange_weak(c, c + 1, Ordering::AcqRel, Ordering::Acquire) {
                Ok(_) => return Some(next),
                Err(now) => c = now,
            }
        }
    }

    /// The job posted for the time between batches, unless it is taken
    /// back.
    fn do_idle(&self) {
        if let Ok(mut g) = self.idle.try_lock()
            && self.idle_posted.swap(false, Ordering::AcqRel)
            && let Some(j) = g.as_mut()
        {
            j.run();
        }
    }

    /// The batch's skyline, unless it is made (or being made).
    fn make_sky(&self, b: &Batch) {
        if b.sky
            && !self.sky_ready.load(Ordering::Acquire)
            && let Ok(mut sky) = self.sky.try_write()
        {
            self.grid.skyline(&mut sky, &b.origin, b.range, &b.dirs);
            drop(sky);
            self.sky_ready.store(true, Ordering::Release);
        }
    }

    /// Casts chunk `chunk` of the batch and stores its results.
    fn run(&self, b: &Batch, chunk: usize) {
        // The whole loop in the build for AVX2 where the CPU has it: the
        // march, the skyline's test and the shapes' inlined into it.
        with_v3(|| self.run_any(b, chunk));
    }

    #[inline(always)]
    fn run_any(&self, b: &Batch, chunk: usize) {
        let range = b.range;
        let lo = chunk * CHUNK;
        let hi = (lo + CHUNK).min(b.dirs.len());
        let sky = self.sky_ready.load(Ordering::Acquire).then(|| self.sky.read().unwrap_or_else(|e| e.into_inner()));
        let sky = sky.as_deref();
        let mut cleared = 0u64;
        let from = self.grid.rays_from(&b.origin);
        for ((d, out), met) in b.dirs[lo..hi].iter().zip(&b.out[lo..hi]).zip(&b.met[lo..hi]) {
            let hit = if sky.is_some_and(|s| s.clear(d)) {
                cleared += 1;
                None
            } else {
                from.cast_any(d, range).map(|(t, _)| t as f32)
            };
            let reach = hit.unwrap_or(range as f32);
            let end = b.origin + d * reach as f64;
            // The nearest shape within reach (the first of equals).
            let mut first: Option<(f32, usize)> = None;
            for (i, ((s, (lo, hi)), turn)) in b.shapes.iter().zip(&b.boxes).zip(&b.turns).enumerate() {
                if clearly_apart(&b.origin, &end, lo, hi) {
                    continue;
                }
                if let Some(t) = s.ray_hit_turned(&b.origin, d, reach as f64, *turn).map(|t| t as f32)
                    && t <= reach
                    && first.is_none_or(|(f, _)| t < f)
                {
                    first = Some((t, i));
                }
            }
            out.store(hit.map_or(0, |t| HIT | t.to_bits() as u64), Ordering::Relaxed);
            met.store(first.map_or(0, |(t, i)| ((i as u64 + 1) << 32) | t.to_bits() as u64), Ordering::Relaxed);
        }
        if sky.is_some() {
            self.sky_count.fetch_add((cleared << 32) | (hi - lo) as u64, Ordering::Relaxed);
        }
    }
}

/// The helper: waits for a batch (spinning, then asleep), takes chunks
/// until none is left, says how many it finished.
fn help(s: &Shared) {
    let mut seen = 0u32;
    loop {
        let since = Instant::now();
        let mut spins = 0u32;
        let epoch = loop {
            if s.stop.load(Ordering::Acquire) {
                return;
            }
            let e = (s.claim.load(Ordering::Acquire) >> 32) as u32;
            if e != seen {
                break e;
            }
            if s.idle_posted.load(Ordering::Acquire) {
                s.do_idle();
            }
            spins += 1;
            if !spins.is_multiple_of(128) {
                std::hint::spin_loop();
                continue;
            }
            if since.elapsed() < SPIN {
                std::thread::yield_now();
                continue;
            }
            // Asleep until the next batch (or the caster's end) unparks it.
            s.parked.store(true, Ordering::SeqCst);
            let e = (s.claim.load(Ordering::SeqCst) >> 32) as u32;
            if e == seen && !s.stop.load(Ordering::SeqCst) {
                std::thread::park();
            }
            s.parked.store(false, Ordering::SeqCst);
        };
        seen = epoch;
        let b = s.batch.read().unwrap_or_else(|e| e.into_inner());
        // The skyline first (every chunk after it is cast faster), then the
        // side job (this thread hands nothing over before it).
        s.make_sky(&b);
        if let Ok(mut g) = s.side.try_lock()
            && !s.side_done.load(Ordering::Acquire)
            && let Some(j) = g.as_mut()
        {
            j.run();
            s.side_done.store(true, Ordering::Release);
        }
        let chunks = b.dirs.len().div_ceil(CHUNK);
        while let Some(c) = s.take(epoch, chunks) {
            s.run(&b, c);
            s.helped_total.fetch_add(1, Ordering::Relaxed);
            b.done[c].store(true, Ordering::Release);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::raygrid::CellKind;
    use rand::Rng;

    fn world() -> Arc<RayGrid> {
        let mut g = RayGrid::new(Point::new(-60.0, -60.0, -3.0), Point::new(60.0, 60.0, 30.0), 0.5);
        g.fill_ground(|x, y| 0.02 * x + (y / 20.0).sin(), 0.5);
        g.fill_box(&Point::new(10.0, -8.0, 0.0), &Point::new(22.0, 4.0, 15.0), CellKind::Building);
        g.fill_box(&Point::new(-30.0, 20.0, 0.0), &Point::new(-20.0, 35.0, 25.0), CellKind::Building);
        Arc::new(g)
    }

    /// `n` rays all round, or (`wedge`) in a wedge of azimuth, a spinning
    /// LiDAR's step, that gets a skyline.
    fn rays(rng: &mut impl Rng, n: usize, wedge: bool) -> Vec<Point> {
        let mid = rng.random_range(0.0..std::f64::consts::TAU);
        (0..n)
            .map(|_| {
                if wedge {
                    let (a, e) = (mid + rng.random_range(-0.15..0.15), rng.random_range(-0.5..0.8f64));
                    Point::new(a.cos() * e.cos(), a.sin() * e.cos(), e.sin())
                } else {
                    Point::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..0.5))
                        .normalize()
                }
            })
            .collect()
    }

    /// A job that counts its runs.
    struct Count(Arc<AtomicUsize>);

    impl SideJob for Count {
        fn run(&mut self) {
            self.0.fetch_add(1, Ordering::SeqCst);
        }
    }

    /// A job posted for the time between batches is done by the helper
    /// once (and comes back done); without a helper it comes back not
    /// done; a job taken back before the helper got to it is not done
    /// after.
    #[test]
    fn the_helper_does_the_idle_job_once() {
        let runs = Arc::new(AtomicUsize::new(0));
        let mut c = GridCaster::new(world(), true);
        if c.helped().is_some() {
            c.post_idle(Count(runs.clone()));
            let t = Instant::now();
            while runs.load(Ordering::SeqCst) == 0 && t.elapsed() < Duration::from_secs(10) {
                std::thread::yield_now();
            }
            std::thread::sleep(Duration::from_millis(5));
            assert!(c.take_idle::<Count>().is_some());
            assert_eq!(runs.load(Ordering::SeqCst), 1, "done once by the helper");
        }
        let mut alone = GridCaster::new(world(), false);
        let r2 = Arc::new(AtomicUsize::new(0));
        alone.post_idle(Count(r2.clone()));
        std::thread::sleep(Duration::from_millis(5));
        assert!(alone.take_idle::<Count>().is_some());
        assert!(alone.take_idle::<Count>().is_none(), "taken once");
        assert_eq!(r2.load(Ordering::SeqCst), 0);
        // Taken back at once, then a batch: the job is not run after.
        let r3 = Arc::new(AtomicUsize::new(0));
        c.post_idle(Count(r3.clone()));
        let taken = c.take_idle::<Count>();
        assert!(taken.is_some());
        let done_then = r3.load(Ordering::SeqCst);
        let dirs = vec![Point::x(); 300];
        c.cast(&Point::new(0.0, 0.0, 10.0), &dirs, 50.0, &[]);
        std::thread::sleep(Duration::from_millis(5));
        assert_eq!(r3.load(Ordering::SeqCst), done_then);
    }

    /// With and without the helper, in batches of every size, the results
    /// are each ray's own cast and box test, in order; a helper asleep
    /// between far-apart batches is woken (or done without); a dropped
    /// caster's helper ends. (One test: a helper helps only while its
    /// caster is the only one with a helper.)
    #[test]
    fn a_batch_is_every_ray_cast_alone_in_order() {
        let g = world();
        let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(9);
        let shapes = vec![
            Shape::Box { center: Point::new(-3.0, 7.0, 2.0), half: Point::new(2.0, 1.0, 2.0), yaw: 0.7 },
            Shape::Cylinder { center: Point::new(5.0, -5.0, 5.0), radius: 1.0, half_height: 5.0 },
        ];
        let mut helped = GridCaster::new(g.clone(), true);
        let mut alone = GridCaster::new(g.clone(), false);
        assert_eq!(alone.helped(), None);
        let mut met = 0;
        let check = |c: &mut GridCaster, n: usize, rng: &mut rand_chacha::ChaCha8Rng| {
            let o = Point::new(rng.random_range(-40.0..40.0), rng.random_range(-40.0..40.0), 8.0);
            let wedge = rng.random_bool(0.5);
            let dirs = rays(rng, n, wedge);
            let want: Vec<Cast> = dirs
                .iter()
                .map(|d| {
                    let hit = g.cast(&o, d, 80.0).map(|(t, _)| t as f32);
                    let reach = hit.unwrap_or(80.0);
                    let mut shape: Option<(f32, usize)> = None;
                    for (i, s) in shapes.iter().enumerate() {
                        if let Some(t) = s.ray_hit(&o, d, reach as f64).map(|t| t as f32)
                            && t <= reach
                            && shape.is_none_or(|(f, _)| t < f)
                        {
                            shape = Some((t, i));
                        }
                    }
                    Cast { hit, shape }
                })
                .collect();
            let got = c.cast(&o, &dirs, 80.0, &shapes);
            assert_eq!(got.len(), want.len());
            if let Some(k) = (0..n).find(|&k| got[k] != want[k]) {
                panic!("{n} rays: ray {k} along {:?} from {o:?}: {:?}, alone {:?}", dirs[k], got[k], want[k]);
            }
            // A side job (counting its runs) is done once, before any cast is
            // handed over, and comes back.
            struct Runs(u32);
            impl SideJob for Runs {
                fn run(&mut self) {
                    self.0 += 1;
                }
            }
            let mut order = Vec::new();
            let job = c.cast_each(&o, &dirs, 80.0, &shapes, Runs(0), |k, cast, job| {
                assert_eq!(job.0, 1, "the side job is done first");
                order.push((k, cast))
            });
            assert_eq!(job.0, 1, "{n} rays: the side job runs once");
            assert!(order.iter().enumerate().all(|(i, (k, cast))| i == *k && *cast == want[i]), "{n} rays in order");
            want.iter().filter(|c| c.shape.is_some()).count()
        };
        for n in [0, 1, 63, 64, 65, 127, 128, 129, 1365, 3000] {
            for _ in 0..3 {
                met += check(&mut helped, n, &mut rng);
                met += check(&mut alone, n, &mut rng);
            }
        }
        assert!(met > 10, "the test's rays must meet the shapes: {met}");
        for _ in 0..4 {
            std::thread::sleep(SPIN * 3);
            check(&mut helped, 500, &mut rng);
        }
        if helped.helped().is_some() {
            // Over many large batches the helper, spinning or woken, takes some.
            for _ in 0..200 {
                check(&mut helped, 3000, &mut rng);
            }
            assert!(helped.helped() > Some(0), "the helper never cast a ray");
        }
        drop(helped);
    }
}
