//! A LiDAR's scan pattern: which rays fire when, in the sensor's frame,
//! and what noise and dropouts do to their ranges. The app casts the rays
//! (rapier, against every collider) at the pose of the physics step they
//! fire in, so a moving vehicle's scan is distorted as a real one is.
//!
//! Two kinds:
//! - `spinning`: a multi-beam head (defaults: Ouster OS1-32, 32 beams
//!   evenly over ±22.5°, 1 024 columns, 10 Hz, 100 m, σ 3 cm). Column `j`
//!   fires all beams at time `j / (rate · columns)`.
//! - `mid360`: a Livox Mid-360-like non-repetitive pattern (200 000
//!   points/s over 360° × −7…52°, 40 m, σ 2 cm, frames of 0.1 s). Ray `k`
//!   fires at `k / rate` in the direction of the `k`-th point of a
//!   two-dimensional low-discrepancy sequence (R2) over azimuth and the
//!   sine of elevation: the coverage fills in as the sensor integrates,
//!   the way a rosette does, and never repeats.

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::geom::Point;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum SensorKind {
    #[default]
    Spinning,
    Mid360,
}

impl SensorKind {
    pub fn name(self) -> &'static str {
        match self {
            SensorKind::Spinning => "spinning",
            SensorKind::Mid360 => "mid360",
        }
    }
}

/// How the static world (terrain, buildings, the cloud's voxels) is cast
/// against; the scenario's obstacles are always rapier's.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum CastMode {
    /// An occupancy grid of the same colliders, marched (fast).
    #[default]
    Grid,
    /// rapier's ray casts against every collider (exact, slow on voxels).
    Rapier,
}

/// A scenario's `[sensor]`: the kind, and any field that differs from the
/// kind's defaults.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct SensorConfig {
    pub kind: SensorKind,
    /// Beams (spinning).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub channels: Option<u32>,
    /// Lowest and highest elevation, degrees.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub vertical_fov_deg: Option<[f64; 2]>,
    /// Columns per revolution (spinning): the horizontal resolution.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub columns: Option<u32>,
    /// Revolutions per second (spinning) or frames per second (mid360): a
    /// scan, after which the path ahead is checked.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rate_hz: Option<f64>,
    /// Rays per second (mid360; spinning: channels × columns × rate).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub points_per_second: Option<f64>,
    /// Metres.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub range: Option<f64>,
    /// Returns nearer than this are not seen, m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub min_range: Option<f64>,
    /// Range noise σ, m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub range_noise: Option<f64>,
    /// Share of returns lost, 0…1.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dropout: Option<f64>,
    /// Mounting offset in the body frame (forward, left, up), m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub offset: Option<[f64; 3]>,
    /// `grid` (default) or `rapier`: see [`CastMode`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cast: Option<CastMode>,
}

/// A sensor with every field resolved.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SensorParams {
    pub kind: SensorKind,
    pub channels: u32,
    pub vertical_fov_deg: [f64; 2],
    pub columns: u32,
    pub rate_hz: f64,
    pub points_per_second: f64,
    pub range: f64,
    pub min_range: f64,
    pub range_noise: f64,
    pub dropout: f64,
    pub offset: [f64; 3],
    pub cast: CastMode,
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("sensor.{key}: {message}")]
pub struct SensorError {
    pub key: &'static str,
    pub message: String,
}

impl SensorConfig {
    /// The kind's defaults with this configuration's fields over them.
    pub fn resolve(&self) -> Result<SensorParams, SensorError> {
        let mut p = match self.kind {
            SensorKind::Spinning => SensorParams {
                kind: SensorKind::Spinning,
                channels: 32,
                vertical_fov_deg: [-22.5, 22.5],
                columns: 1024,
                rate_hz: 10.0,
                points_per_second: 0.0,
                range: 100.0,
                min_range: 0.3,
                range_noise: 0.03,
                dropout: 0.0,
                offset: [0.0, 0.0, 0.1],
                cast: CastMode::Grid,
            },
            SensorKind::Mid360 => SensorParams {
                kind: SensorKind::Mid360,
                channels: 1,
                vertical_fov_deg: [-7.0, 52.0],
                columns: 0,
                rate_hz: 10.0,
                points_per_second: 200_000.0,
                range: 40.0,
                min_range: 0.1,
                range_noise: 0.02,
                dropout: 0.0,
                offset: [0.0, 0.0, 0.1],
                cast: CastMode::Grid,
            },
        };
        let e = |key, message: String| Err(SensorError { key, message });
        if let Some(c) = self.channels {
            if c == 0 || c > 512 {
                return e("channels", format!("must be 1…512, got {c}"));
            }
            p.channels = c;
        }
        if let Some([lo, hi]) = self.vertical_fov_deg {
            if !(lo.is_finite() && hi.is_finite() && lo <= hi && lo >= -90.0 && hi <= 90.0) {
                return e("vertical_fov_deg", format!("must be [lowest, highest] within −90…90°, got [{lo}, {hi}]"));
            }
            p.vertical_fov_deg = [lo, hi];
        }
        if let Some(c) = self.columns {
            if c == 0 || c > 8192 {
                return e("columns", format!("must be 1…8192, got {c}"));
            }
            p.columns = c;
        }
        for (key, v, slot) in [
            ("rate_hz", self.rate_hz, &mut p.rate_hz),
            ("points_per_second", self.points_per_second, &mut p.points_per_second),
            ("range", self.range, &mut p.range),
        ] {
            if let Some(v) = v {
                if !(v.is_finite() && v > 0.0) {
                    return e(key, format!("must be positive, got {v}"));
                }
                *slot = v;
            }
        }
        for (key, v, slot) in
            [("min_range", self.min_range, &mut p.min_range), ("range_noise", self.range_noise, &mut p.range_noise)]
        {
            if let Some(v) = v {
                if !(v.is_finite() && v >= 0.0) {
                    return e(key, format!("must be ≥ 0, got {v}"));
                }
                *slot = v;
            }
        }
        if let Some(d) = self.dropout {
            if !(0.0..1.0).contains(&d) {
                return e("dropout", format!("must be in [0, 1), got {d}"));
            }
            p.dropout = d;
        }
        if let Some(o) = self.offset {
            if o.iter().any(|x| !x.is_finite()) {
                return e("offset", "must be finite".into());
            }
            p.offset = o;
        }
        if let Some(c) = self.cast {
            p.cast = c;
        }
        if p.min_range >= p.range {
            return e("min_range", format!("must be below the range {} m", p.range));
        }
        if p.kind == SensorKind::Spinning {
            p.points_per_second = p.channels as f64 * p.columns as f64 * p.rate_hz;
        }
        if p.points_per_second > 5.0e6 {
            return e("points_per_second", format!("{} rays/s is more than 5 000 000", p.points_per_second));
        }
        Ok(p)
    }
}

impl SensorParams {
    /// The elevation of beam `i` of a spinning head, radians.
    pub fn beam_elevation(&self, i: u32) -> f64 {
        let [lo, hi] = self.vertical_fov_deg;
        let f = if self.channels > 1 { i as f64 / (self.channels - 1) as f64 } else { 0.5 };
        (lo + (hi - lo) * f).to_radians()
    }
}

/// One ray in the sensor's frame (x forward, y left, z up).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ray {
    /// When it fires, s.
    pub t: f64,
    /// Unit direction.
    pub direction: Point,
}

/// 1/g and 1/g² for the plastic number g (Roberts' R2 sequence).
const R2: [f64; 2] = [0.754_877_666_246_692_8, 0.569_840_290_998_053_3];

/// How many rays a Mid-360 has fired before `t`.
fn mid360_end(p: &SensorParams, t: f64) -> u64 {
    (t * p.points_per_second).ceil().max(0.0) as u64
}

/// The sines of a Mid-360's lowest and highest elevation (what
/// [`mid360_ray`] spreads its rays between).
fn mid360_sines(p: &SensorParams) -> (f64, f64) {
    let [lo, hi] = p.vertical_fov_deg;
    (lo.to_radians().sin(), hi.to_radians().sin())
}

/// A Mid-360's ray `k` (a function of `k` alone: made ahead or now, it is
/// the same ray), given [`mid360_sines`].
fn mid360_ray(p: &SensorParams, (s0, s1): (f64, f64), k: u64) -> Ray {
    // x − trunc(x) for these x (at least 0.5, below 2⁶⁴), without the call.
    let fract = |x: f64| x - (x as u64) as f64;
    let u = fract(0.5 + k as f64 * R2[0]);
    let v = fract(0.5 + k as f64 * R2[1]);
    // Uniform in the sine of the elevation: equal area per ray.
    let se = s0 + (s1 - s0) * v;
    let ce = (1.0 - se * se).max(0.0).sqrt();
    let (sa, ca) = (std::f64::consts::TAU * u).sin_cos();
    Ray { t: k as f64 / p.points_per_second, direction: Point::new(ce * ca, ce * sa, se) }
}

/// A firing sensor: its pattern and its seeded noise.
#[derive(Debug, Clone)]
pub struct Lidar {
    pub params: SensorParams,
    /// Rays (mid360) or columns (spinning) fired so far.
    fired: u64,
    rng: ChaCha8Rng,
    /// Spinning: each beam's and each column's (sin, cos).
    beams: Vec<(f64, f64)>,
    columns: Vec<(f64, f64)>,
    /// Mid-360: rays made ahead of their firing, from ray `ahead_from` on
    /// (see [`Lidar::start_draws_ahead`]).
    ahead: Vec<Ray>,
    ahead_from: u64,
    /// Draws made ahead of their rays ([`Lidar::lend_draws`]): the next
    /// rays take them first.
    spare: std::collections::VecDeque<Draw>,
    /// Whether the random state is lent out.
    lent: bool,
}

impl Lidar {
    pub fn new(params: SensorParams, seed: u64, stream: u64) -> Self {
        let mut rng = <ChaCha8Rng as rand::SeedableRng>::seed_from_u64(seed ^ 0x6c69_6461_725f_7365);
        rng.set_stream(stream);
        Self {
            params,
            fired: 0,
            rng,
            beams: Vec::new(),
            columns: Vec::new(),
            ahead: Vec::new(),
            ahead_from: 0,
            spare: Default::default(),
            lent: false,
        }
    }

    /// The scan (revolution or frame) that time `t` falls in.
    pub fn scan_index(&self, t: f64) -> u64 {
        (t * self.params.rate_hz).floor().max(0.0) as u64
    }

    /// Appends every ray that fires before `t` and has not fired yet.
    pub fn fire_until(&mut self, t: f64, out: &mut Vec<Ray>) {
        let p = self.params;
        match p.kind {
            SensorKind::Spinning => {
                let per_s = p.rate_hz * p.columns as f64;
                let end = (t * per_s).ceil().max(0.0) as u64;
                if self.beams.is_empty() {
                    self.beams = (0..p.channels).map(|i| p.beam_elevation(i).sin_cos()).collect();
                    self.columns = (0..p.columns)
                        .map(|j| (std::f64::consts::TAU * j as f64 / p.columns as f64).sin_cos())
                        .collect();
                }
                for j in self.fired..end {
                    let (sa, ca) = self.columns[(j % p.columns as u64) as usize];
                    let tj = j as f64 / per_s;
                    for &(se, ce) in &self.beams {
                        out.push(Ray { t: tj, direction: Point::new(ce * ca, ce * sa, se) });
                    }
                }
                self.fired = self.fired.max(end);
            }
            SensorKind::Mid360 => {
                let end = mid360_end(&p, t);
                // The rays made ahead (by the last batch's side job) that
                // fire now, then any others.
                let ahead = self.ahead_from..self.ahead_from + self.ahead.len() as u64;
                let sines = mid360_sines(&p);
                for k in self.fired..end {
                    out.push(if ahead.contains(&k) {
                        self.ahead[(k - ahead.start) as usize]
                    } else {
                        mid360_ray(&p, sines, k)
                    });
                }
                self.fired = self.fired.max(end);
            }
        }
    }

    /// One ray's draws, in the order `measure` makes them (those made
    /// ahead first).
    fn draw(&mut self) -> Draw {
        assert!(!self.lent, "the LiDAR's lent draws come back before it draws");
        if let Some(d) = self.spare.pop_front() {
            return d;
        }
        draw(&self.params, &mut self.rng)
    }

    /// What the sensor reports for a true range: `None` when the return is
    /// lost (dropout) or out of range, else the range with its noise.
    /// Call once per ray, in firing order (the draws are seeded).
    pub fn measure(&mut self, true_range: Option<f64>) -> Option<f64> {
        let d = self.draw();
        self.params.apply(d, true_range)
    }

    /// The draws of the next `n` rays, to be made elsewhere (another
    /// thread, while the rays are cast): the sensor's random state goes
    /// with them and comes back with [`Lidar::end_draws`].
    pub fn start_draws(&mut self, n: usize) -> Draws {
        assert!(!self.lent, "the LiDAR's lent draws come back before it draws");
        let mut out: Vec<Draw> = std::mem::take(&mut self.spare).into();
        out.reserve(n.saturating_sub(out.len()));
        Draws {
            params: self.params,
            rng: self.rng.clone(),
            n,
            out,
            ahead: 0..0,
            // The allocation of the last rays made ahead, kept.
            rays: {
                let mut v = std::mem::take(&mut self.ahead);
                v.clear();
                v
            },
        }
    }

    /// The same draws, and with them the rays a Mid-360 fires before
    /// `next` (the next step's time), made where the draws are: the next
    /// [`Lidar::fire_until`] takes them instead of making them (the same
    /// rays either way). A spinning head's rays come from tables and need
    /// no making.
    pub fn start_draws_ahead(&mut self, n: usize, next: f64) -> Draws {
        let mut d = self.start_draws(n);
        if self.params.kind == SensorKind::Mid360 {
            d.ahead = self.fired..mid360_end(&self.params, next).max(self.fired);
        }
        d
    }

    /// The state after the draws (made now if they were not): the sensor
    /// goes on as if it had measured those rays one by one.
    pub fn end_draws(&mut self, mut d: Draws) -> Vec<Draw> {
        d.make();
        self.rng = d.rng;
        self.ahead_from = d.ahead.start;
        self.ahead = d.rays;
        self.spare = d.out.split_off(d.n).into();
        d.out
    }

    /// The draws of the `k` rays after those already made, to be made
    /// elsewhere before they are wanted (by the caster's helper between
    /// two steps): the sensor's random state goes with them, and the
    /// sensor draws nothing until [`Lidar::take_back`] brings them (made
    /// or not). They are the same draws as if made one by one.
    pub fn lend_draws(&mut self, k: usize) -> Draws {
        assert!(!self.lent, "the LiDAR's draws are lent once at a time");
        self.lent = true;
        let out: Vec<Draw> = std::mem::take(&mut self.spare).into();
        Draws { params: self.params, rng: self.rng.clone(), n: out.len() + k, out, ahead: 0..0, rays: Vec::new() }
    }

    /// The lent draws back: those made are the next rays'.
    pub fn take_back(&mut self, d: Draws) {
        assert!(self.lent, "only lent draws come back");
        self.lent = false;
        self.rng = d.rng;
        self.spare = d.out.into();
    }
}

/// One ray's draws: whether its return is lost, and its range noise, m.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Draw {
    pub dropped: bool,
    pub noise: f64,
}

/// A batch of rays' draws with the sensor's random state (see
/// [`Lidar::start_draws`]).
#[derive(Debug, Clone)]
pub struct Draws {
    params: SensorParams,
    rng: ChaCha8Rng,
    n: usize,
    pub out: Vec<Draw>,
    /// The rays to make ahead (Mid-360), and those made.
    ahead: std::ops::Range<u64>,
    rays: Vec<Ray>,
}

impl Draws {
    /// Make the draws and the rays ahead (once).
    pub fn make(&mut self) {
        while self.out.len() < self.n {
            let d = draw(&self.params, &mut self.rng);
            self.out.push(d);
        }
        if self.rays.is_empty() {
            let sines = mid360_sines(&self.params);
            self.rays.extend(self.ahead.clone().map(|k| mid360_ray(&self.params, sines, k)));
        }
    }
}

/// The draws are a ray batch's side job: the caster's helper makes them
/// while the rays are cast.
impl crate::world::caster::SideJob for Draws {
    fn run(&mut self) {
        self.make();
    }
}

impl SensorParams {
    /// The report for a true range with a ray's draws (see [`Lidar::measure`]).
    pub fn apply(&self, d: Draw, true_range: Option<f64>) -> Option<f64> {
        let r = true_range?;
        if d.dropped || r < self.min_range || r > self.range {
            return None;
        }
        Some((r + d.noise).max(self.min_range))
    }
}

/// A ray's draws: the dropout's (only with a dropout), then the noise's
/// standard normal (only with noise), by the ziggurat method (a third of
/// the time of Box–Muller's logarithm, root and sine per pair of rays).
fn draw(p: &SensorParams, rng: &mut ChaCha8Rng) -> Draw {
    let dropped = p.dropout > 0.0 && rng.random::<f64>() < p.dropout;
    let noise =
        if p.range_noise > 0.0 { p.range_noise * rng.sample::<f64, _>(rand_distr::StandardNormal) } else { 0.0 };
    Draw { dropped, noise }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Draws made in a batch, applied ray by ray, and the sensor after
    /// them, are those of measuring one by one (with dropout and noise).
    #[test]
    fn batched_draws_are_the_measures_one_by_one() {
        let cfg = SensorConfig { dropout: Some(0.1), ..Default::default() };
        let p = cfg.resolve().unwrap();
        let (mut a, mut b) = (Lidar::new(p, 4, 2), Lidar::new(p, 4, 2));
        for n in [1, 7, 1365, 2, 0, 333] {
            let one: Vec<_> = (0..n).map(|k| a.measure(Some(5.0 + k as f64 * 0.01))).collect();
            let d = b.start_draws(n);
            let draws = b.end_draws(d);
            let batch: Vec<_> =
                draws.iter().enumerate().map(|(k, d)| p.apply(*d, Some(5.0 + k as f64 * 0.01))).collect();
            assert_eq!(one, batch, "{n} rays");
        }
        assert_eq!(a.measure(Some(3.0)), b.measure(Some(3.0)), "and the sensors go on alike");
        assert!(a.measure(None).is_none());
    }

    /// Draws lent ahead (made, not made, or more or fewer than the next
    /// step takes) leave the stream as measuring one by one makes it.
    #[test]
    fn lent_draws_are_the_measures_one_by_one() {
        let cfg = SensorConfig { dropout: Some(0.2), ..Default::default() };
        let p = cfg.resolve().unwrap();
        let (mut a, mut b) = (Lidar::new(p, 9, 1), Lidar::new(p, 9, 1));
        for (step, (n, lend, made)) in
            [(10, 10, true), (12, 4, true), (3, 20, false), (5, 20, true), (0, 7, true), (40, 1, false), (1, 0, true)]
                .into_iter()
                .enumerate()
        {
            let one: Vec<_> = (0..n).map(|k| a.measure(Some(5.0 + k as f64))).collect();
            let d = b.start_draws(n);
            let draws = b.end_draws(d);
            let batch: Vec<_> = draws.iter().enumerate().map(|(k, d)| p.apply(*d, Some(5.0 + k as f64))).collect();
            assert_eq!(one, batch, "step {step}");
            let mut later = b.lend_draws(lend);
            if made {
                crate::world::caster::SideJob::run(&mut later);
            }
            b.take_back(later);
        }
        // One by one after a lending, too, those made ahead first.
        assert_eq!(a.measure(Some(3.0)), b.measure(Some(3.0)));
        assert_eq!(a.measure(Some(4.0)), b.measure(Some(4.0)));
        let mut later = b.lend_draws(3);
        crate::world::caster::SideJob::run(&mut later);
        b.take_back(later);
        for k in 0..5 {
            assert_eq!(a.measure(Some(k as f64)), b.measure(Some(k as f64)), "ray {k} after a lending of 3");
        }
    }

    #[test]
    #[should_panic(expected = "lent draws come back")]
    fn a_sensor_whose_draws_are_lent_does_not_draw() {
        let mut l = Lidar::new(spinning(), 1, 0);
        let _lent = l.lend_draws(4);
        l.measure(Some(1.0));
    }

    fn spinning() -> SensorParams {
        SensorConfig::default().resolve().unwrap()
    }

    #[test]
    fn spinning_defaults_are_an_os1_32() {
        let p = spinning();
        assert_eq!((p.channels, p.columns, p.rate_hz, p.range), (32, 1024, 10.0, 100.0));
        assert!((p.points_per_second - 327_680.0).abs() < 1e-9);
        let mut l = Lidar::new(p, 1, 0);
        let mut rays = Vec::new();
        l.fire_until(0.1, &mut rays);
        // One revolution: every column, every beam.
        assert_eq!(rays.len(), 32 * 1024);
        // Beam angles: evenly from −22.5° to 22.5°.
        let el: Vec<f64> = rays[..32].iter().map(|r| r.direction.z.asin().to_degrees()).collect();
        assert!((el[0] + 22.5).abs() < 1e-9 && (el[31] - 22.5).abs() < 1e-9);
        for w in el.windows(2) {
            assert!((w[1] - w[0] - 45.0 / 31.0).abs() < 1e-9);
        }
        // Columns every 360/1024°, firing in order.
        let az = |r: &Ray| r.direction.y.atan2(r.direction.x).rem_euclid(std::f64::consts::TAU).to_degrees();
        assert!((az(&rays[32]) - 360.0 / 1024.0).abs() < 1e-9);
        assert!(rays.windows(2).all(|w| w[0].t <= w[1].t));
        // The next slice continues where this one stopped.
        let mut more = Vec::new();
        l.fire_until(0.1 + 1.0 / 10240.0, &mut more);
        assert_eq!(more.len(), 32);
        assert!((az(&more[0])).abs() < 1e-9);
    }

    /// Rays made ahead by the draws' side job, for a next step that comes
    /// when foretold, later or earlier, are the rays fired without it, and
    /// the draws are the same.
    #[test]
    fn rays_made_ahead_are_the_rays_fired() {
        for kind in [SensorKind::Mid360, SensorKind::Spinning] {
            let p = SensorConfig { kind, dropout: Some(0.1), ..Default::default() }.resolve().unwrap();
            let (mut plain, mut ahead) = (Lidar::new(p, 3, 1), Lidar::new(p, 3, 1));
            let (mut a, mut b) = (Vec::new(), Vec::new());
            let mut t = 0.0;
            for step in 0..60 {
                // Mostly 1/240 s; some steps longer or shorter than foretold.
                let dt = match step % 7 {
                    3 => 2.5 / 240.0,
                    5 => 0.4 / 240.0,
                    _ => 1.0 / 240.0,
                };
                t += dt;
                a.clear();
                b.clear();
                plain.fire_until(t, &mut a);
                ahead.fire_until(t, &mut b);
                assert_eq!(a, b, "{kind:?} step {step}");
                let d = plain.start_draws(a.len());
                let da = plain.end_draws(d);
                let d = ahead.start_draws_ahead(b.len(), t + 1.0 / 240.0);
                let db = ahead.end_draws(d);
                assert_eq!(da, db);
                // A Mid-360 has its next step's rays made (a spinning head none).
                assert_eq!(ahead.ahead.is_empty(), kind == SensorKind::Spinning, "{kind:?} step {step}");
            }
            assert!(!a.is_empty());
        }
    }

    #[test]
    fn mid360_rays_stay_in_the_field_of_view_and_cover_it() {
        let p = SensorConfig { kind: SensorKind::Mid360, ..Default::default() }.resolve().unwrap();
        let mut l = Lidar::new(p, 1, 0);
        let mut rays = Vec::new();
        l.fire_until(0.1, &mut rays);
        assert_eq!(rays.len(), 20_000);
        let mut bins = [0usize; 36];
        for r in &rays {
            let el = r.direction.z.asin().to_degrees();
            assert!((-7.0 - 1e-9..=52.0 + 1e-9).contains(&el), "elevation {el}");
            assert!((r.direction.norm() - 1.0).abs() < 1e-12);
            let az = r.direction.y.atan2(r.direction.x).rem_euclid(std::f64::consts::TAU);
            bins[(az / std::f64::consts::TAU * 36.0) as usize % 36] += 1;
        }
        // Every 10° of azimuth gets its share within 5 %.
        for b in bins {
            assert!((b as f64 - 20_000.0 / 36.0).abs() < 0.05 * 20_000.0 / 36.0, "{bins:?}");
        }
        // Non-repetitive: the next frame fires other directions.
        let mut next = Vec::new();
        l.fire_until(0.2, &mut next);
        assert!(next[0].direction != rays[0].direction);
    }

    #[test]
    fn noise_and_dropout_have_their_statistics() {
        let cfg = SensorConfig { dropout: Some(0.1), range_noise: Some(0.05), ..Default::default() };
        let mut l = Lidar::new(cfg.resolve().unwrap(), 7, 3);
        let n = 200_000;
        let got: Vec<f64> = (0..n).filter_map(|_| l.measure(Some(20.0))).collect();
        let lost = 1.0 - got.len() as f64 / n as f64;
        assert!((lost - 0.1).abs() < 0.005, "dropout {lost}");
        let mean = got.iter().sum::<f64>() / got.len() as f64;
        let sd = (got.iter().map(|r| (r - mean).powi(2)).sum::<f64>() / got.len() as f64).sqrt();
        assert!((mean - 20.0).abs() < 0.001, "mean {mean}");
        assert!((sd - 0.05).abs() < 0.001, "σ {sd}");
        // A normal's shape: the shares within one, two and three σ.
        for (k, share) in [(1.0, 0.6827), (2.0, 0.9545), (3.0, 0.9973)] {
            let within = got.iter().filter(|r| (*r - 20.0).abs() < k * 0.05).count() as f64 / got.len() as f64;
            assert!((within - share).abs() < 0.004, "{within} within {k} σ");
        }
        // Range limits.
        assert_eq!(l.measure(Some(150.0)), None);
        assert_eq!(l.measure(Some(0.1)), None);
        assert_eq!(l.measure(None), None);
    }

    #[test]
    fn bad_fields_are_named() {
        let e = SensorConfig { range: Some(-1.0), ..Default::default() }.resolve().unwrap_err();
        assert_eq!(e.key, "range");
        let e = SensorConfig { vertical_fov_deg: Some([10.0, -10.0]), ..Default::default() }.resolve().unwrap_err();
        assert_eq!(e.key, "vertical_fov_deg");
    }
}
