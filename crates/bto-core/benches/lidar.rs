//! LiDAR benchmarks (divan): `cargo bench -p bto-core --bench lidar`.
//!
//! The ray grid's march on a generated city (`RayGrid::generated_city`:
//! rolling ground, buildings, trees of voxels) for the rays of an OS1-32's
//! whole revolution (1 024 columns × 32 beams) from a rover's height (1 m)
//! and a drone's (12 m): on this thread alone, and in steps of 1 365 rays
//! (one 240 Hz physics step) by the caster, this thread and its helper.

use std::sync::{Arc, OnceLock};

use bto_core::Point;
use bto_core::world::caster::GridCaster;
use bto_core::world::raygrid::RayGrid;
use divan::Bencher;
use divan::counter::ItemsCount;

fn main() {
    divan::main();
}

fn city() -> &'static Arc<RayGrid> {
    static CITY: OnceLock<Arc<RayGrid>> = OnceLock::new();
    CITY.get_or_init(|| {
        let g = RayGrid::generated_city(11);
        // The first cast builds the empty-space tables.
        g.cast(&Point::new(0.0, 0.0, 10.0), &Point::x(), 1.0);
        Arc::new(g)
    })
}

/// One revolution's unit directions, column by column.
fn revolution() -> Vec<Point> {
    let mut out = Vec::with_capacity(1024 * 32);
    for j in 0..1024 {
        let (sa, ca) = (std::f64::consts::TAU * j as f64 / 1024.0).sin_cos();
        for i in 0..32 {
            let (se, ce) = (-22.5f64 + 45.0 * i as f64 / 31.0).to_radians().sin_cos();
            out.push(Point::new(ce * ca, ce * sa, se));
        }
    }
    out
}

fn origin(height: f64) -> Point {
    Point::new(3.0, 3.0, 0.03 + (3.0f64 / 40.0).sin() + height)
}

#[divan::bench(args = [1.0, 12.0], sample_count = 20)]
fn march_one_thread(bencher: Bencher, height: f64) {
    let (g, dirs, o) = (city(), revolution(), origin(height));
    bencher.counter(ItemsCount::new(dirs.len())).bench(|| {
        for d in &dirs {
            divan::black_box(g.cast(&o, d, 100.0));
        }
    });
}

#[divan::bench(args = [1.0, 12.0], sample_count = 20)]
fn caster_steps_two_threads(bencher: Bencher, height: f64) {
    let (dirs, o) = (revolution(), origin(height));
    let mut caster = GridCaster::new(city().clone(), true);
    bencher.counter(ItemsCount::new(dirs.len())).bench_local(|| {
        for step in dirs.chunks(1365) {
            divan::black_box(caster.cast(&o, step, 100.0, &[]));
        }
    });
}
