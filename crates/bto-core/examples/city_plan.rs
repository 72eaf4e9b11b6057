//! The `plan` command's path on a large cloud, stage by stage, in the core
//! only (so two versions of the core can be compared without the app):
//! `cargo run --release -p bto-core --example city_plan -- city.las x0,y0,z0 x1,y1,z1`.
use bto_core::cloud::PointCloud;
use bto_core::scene::{SceneOptions, build_scene};
use bto_core::{Control, Pipeline, Point};
use std::time::Instant;

fn point(s: &str) -> Point {
    let v: Vec<f64> = s.split(',').map(|x| x.parse().unwrap()).collect();
    Point::new(v[0], v[1], v[2])
}

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let t0 = Instant::now();
    let mut cloud = PointCloud::load(std::path::Path::new(&a[1]), None).unwrap();
    cloud.keep_planning_attributes_only();
    let load = t0.elapsed().as_secs_f64();
    let t = Instant::now();
    let scene = build_scene(&cloud, &SceneOptions::default()).unwrap();
    let scene_s = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let (s, g) = (cloud.to_local(&point(&a[2])), cloud.to_local(&point(&a[3])));
    let r = Pipeline::run(&scene.world, s, g, &scene.pipeline_params(), &Control::default()).unwrap();
    let plan = t.elapsed().as_secs_f64();
    println!(
        "{} points: load {load:.2} s, scene {scene_s:.2} s (k-d {:.0} ms, analysis {:.0} ms, surface {:.0} ms), plan {plan:.2} s, total {:.2} s",
        cloud.len(),
        scene.timings.kd_tree_ms,
        scene.timings.analysis_ms,
        scene.timings.surface_ms,
        t0.elapsed().as_secs_f64()
    );
    for st in &r.stages {
        println!("  {:?} {} points, {:.1} m, {:.0} ms", st.name, st.points.len(), st.length, st.time_ms);
    }
    if let Some(sm) = &r.smoothed {
        println!("  smoothing passes {}, inserted {}", sm.passes, sm.inserted);
    }
}
