//! Time the clearance monitor's query along a flown path (positions from a
//! telemetry CSV, file coordinates): `cargo run -p bto-core --example
//! clearance_queries -- CLOUD CSV`.
use bto_core::Point;
use bto_core::cloud::PointCloud;
use bto_core::scene::{SceneOptions, build_scene};
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let cloud = PointCloud::load(std::path::Path::new(&args[1]), None).unwrap();
    let scene =
        build_scene(&cloud, &SceneOptions { vehicle_radius: 0.5, headroom: 10.0, ..Default::default() }).unwrap();
    let text = std::fs::read_to_string(&args[2]).unwrap();
    let pts: Vec<Point> = text
        .lines()
        .skip(1)
        .map(|l| {
            let v: Vec<f64> = l.split(',').take(4).map(|x| x.parse().unwrap()).collect();
            cloud.to_local(&Point::new(v[1], v[2], v[3]))
        })
        .collect();
    let idx = scene.world.index();
    for round in 0..3 {
        let t = Instant::now();
        let mut s = 0.0;
        for p in &pts {
            s += idx.nearest_within(p, 5.0).map_or(5.0, |d| d.min(5.0));
        }
        let a = t.elapsed().as_secs_f64() * 1e6 / pts.len() as f64;
        let t = Instant::now();
        let mut s2 = 0.0;
        for p in &pts {
            s2 += idx.nearest(p).0.min(5.0);
        }
        let b = t.elapsed().as_secs_f64() * 1e6 / pts.len() as f64;
        println!("round {round}: bounded {a:.3} us ({s:.3}), nearest_one {b:.3} us ({s2:.3})");
    }
}
