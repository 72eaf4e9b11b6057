//! A generated yard as real classified scans have it, for the rover's
//! tests: a sparse ground-class strip under the returns of a second flight
//! line (class 12, "overlap", a few centimetres higher, as overlap strips
//! commonly sit), low grass (class 3) a few centimetres high, parked cars
//! (class 1, sampled on roofs and sides), a little noise (classes 7 and
//! 18), and optionally a bank the ground rises over.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::point_cloud::{Attributes, PointCloud};
use crate::stats::standard_normal;

/// A parked car: centre (x, y), length along x, width along y, height, m.
#[derive(Debug, Clone, Copy)]
pub struct Car {
    pub centre: [f64; 2],
    pub size: [f64; 3],
}

/// A bank across the yard: the ground rises by `grade` (rise over run)
/// from `x0` to `x1` and stays level beyond.
#[derive(Debug, Clone, Copy)]
pub struct Bank {
    pub x0: f64,
    pub x1: f64,
    pub grade: f64,
}

#[derive(Debug, Clone)]
pub struct YardParams {
    /// Extent in x and y, m.
    pub size: [f64; 2],
    /// File coordinates of the local origin (large, like a real CRS).
    pub origin: [f64; 3],
    pub seed: u64,
    /// Returns per m²: the ground strip (class 2), the overlap strip (12).
    pub ground_density: f64,
    pub overlap_density: f64,
    /// The overlap strip lies this much above the ground, m.
    pub overlap_lift: [f64; 2],
    /// Grass (class 3) returns per m² and their highest height, m.
    pub grass_density: f64,
    pub grass_height: f64,
    pub cars: Vec<Car>,
    pub bank: Option<Bank>,
    /// Normal noise on every height (σ), m.
    pub noise: f64,
}

impl Default for YardParams {
    fn default() -> Self {
        Self {
            size: [60.0, 30.0],
            origin: [210_000.0, 480_000.0, 0.0],
            seed: 11,
            ground_density: 1.0,
            overlap_density: 8.0,
            overlap_lift: [0.06, 0.08],
            grass_density: 3.0,
            grass_height: 0.08,
            cars: vec![
                Car { centre: [20.0, 15.0], size: [4.4, 1.8, 1.5] },
                Car { centre: [38.0, 13.0], size: [4.4, 1.8, 1.5] },
            ],
            bank: None,
            noise: 0.01,
        }
    }
}

impl YardParams {
    /// The ground's height at local `(x, y)`.
    pub fn ground(&self, x: f64, _y: f64) -> f64 {
        match self.bank {
            Some(b) => (x.clamp(b.x0, b.x1) - b.x0) * b.grade,
            None => 0.0,
        }
    }
}

/// The yard's cloud (file coordinates `origin` + local).
pub fn generate_yard(p: &YardParams) -> PointCloud {
    let mut rng = ChaCha8Rng::seed_from_u64(p.seed);
    let mut pts: Vec<[f64; 3]> = Vec::new();
    let mut cls: Vec<u8> = Vec::new();
    let [w, h] = p.size;
    let under_car = |x: f64, y: f64| {
        p.cars.iter().any(|c| (x - c.centre[0]).abs() < c.size[0] / 2.0 && (y - c.centre[1]).abs() < c.size[1] / 2.0)
    };
    // Uniform returns over the yard, `density` per m², at `lift(rng)`
    // above the ground; none under the cars (their roofs hide it).
    let mut layer =
        |rng: &mut ChaCha8Rng, density: f64, class: u8, noise: f64, lift: &dyn Fn(&mut ChaCha8Rng) -> f64| {
            let n = (w * h * density).round() as usize;
            for _ in 0..n {
                let (x, y) = (rng.random_range(0.0..w), rng.random_range(0.0..h));
                let z = p.ground(x, y) + lift(rng) + noise * standard_normal(rng);
                if !under_car(x, y) {
                    pts.push([x, y, z]);
                    cls.push(class);
                }
            }
        };
    layer(&mut rng, p.ground_density, 2, p.noise, &|_| 0.0);
    let [a, b] = p.overlap_lift;
    layer(&mut rng, p.overlap_density, 12, p.noise, &|r| r.random_range(a..=b));
    // Grass from the ground to its height (no more: the blades' tips).
    let g = p.grass_height;
    layer(&mut rng, p.grass_density, 3, 0.0, &|r| r.random_range(0.0..=g));
    // Noise: a few low returns under the ground and high ones in the air,
    // and some inside the rover's band (a classifier's noise is not there).
    layer(&mut rng, 0.01, 7, 0.0, &|r| r.random_range(-3.0..0.4));
    layer(&mut rng, 0.01, 18, 0.0, &|r| r.random_range(0.2..40.0));
    for c in &p.cars {
        let [l, wd, ht] = c.size;
        let [cx, cy] = c.centre;
        let base = p.ground(cx, cy);
        // Roof, 8 returns per m².
        for _ in 0..(l * wd * 8.0) as usize {
            let (x, y) = (cx + rng.random_range(-l / 2.0..l / 2.0), cy + rng.random_range(-wd / 2.0..wd / 2.0));
            pts.push([x, y, base + ht + p.noise * standard_normal(&mut rng)]);
            cls.push(1);
        }
        // Sides from the sills (0.3 m) to the roof, 25 per m² (a mobile
        // or oblique scan's; an airborne one sees little of them).
        let perimeter = 2.0 * (l + wd);
        for _ in 0..(perimeter * (ht - 0.3) * 25.0) as usize {
            let s = rng.random_range(0.0..perimeter);
            let (x, y) = if s < l {
                (cx - l / 2.0 + s, cy - wd / 2.0)
            } else if s < l + wd {
                (cx + l / 2.0, cy - wd / 2.0 + (s - l))
            } else if s < 2.0 * l + wd {
                (cx + l / 2.0 - (s - l - wd), cy + wd / 2.0)
            } else {
                (cx - l / 2.0, cy + wd / 2.0 - (s - 2.0 * l - wd))
            };
            pts.push([x, y, base + rng.random_range(0.3..ht)]);
            cls.push(1);
        }
    }
    let o = p.origin;
    let n = pts.len();
    let attributes = Attributes { classification: Some(cls), ..Default::default() };
    PointCloud::from_file_coords(
        "yard",
        pts.into_iter().map(|q| [q[0] + o[0], q[1] + o[1], q[2] + o[2]]),
        n,
        attributes,
    )
    .expect("a generated yard has finite points")
}
