//! Iterations per second of BTO-RRT's search on the street-level Delft
//! mission (the shipped `delft_street_level` scenario: iris margins, 8 m
//! ceiling). `cargo run --release -p bto-core --example delft_iters`;
//! `-- alley` runs the harder mission the street-level scene had before the
//! vehicles (down the 2–3 m alley to 84823, 447442, no vehicle margin).
use bto_core::cloud::PointCloud;
use bto_core::scene::{SceneOptions, build_scene};
use bto_core::vehicle::{QuadParams, RoverParams, VehicleKind, planning_margin};
use bto_core::{Control, Pipeline, Point};
use std::time::Instant;

fn main() {
    let root = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../assets/clouds/delft_ahn3_1.laz");
    let cloud = PointCloud::load(&root, None).unwrap();
    let alley = std::env::args().nth(1).as_deref() == Some("alley");
    let margin = if alley {
        0.0
    } else {
        planning_margin(VehicleKind::Quadrotor, &QuadParams::default(), &RoverParams::default())
    };
    let max_z = cloud.to_local(&Point::new(0.0, 0.0, 8.0)).z;
    let opts = SceneOptions { vehicle_radius: margin, max_z: Some(max_z), headroom: 10.0, ..Default::default() };
    let scene = build_scene(&cloud, &opts).unwrap();
    let start = cloud.to_local(&Point::new(84958.0, 447619.0, 4.5));
    let goal = if alley { Point::new(84823.0, 447442.0, 4.5) } else { Point::new(84960.0, 447520.0, 4.5) };
    let goal = cloud.to_local(&goal);
    let (mut iters, mut secs, mut nodes) = (0usize, 0.0f64, 0usize);
    for seed in 0..5 {
        let mut p = scene.pipeline_params();
        p.optimize = false;
        p.seed = seed;
        let t = Instant::now();
        let r = Pipeline::run(&scene.world, start, goal, &p, &Control::default()).unwrap();
        let dt = t.elapsed().as_secs_f64();
        let n = r.plan.start_tree.len() + r.plan.goal_tree.len();
        println!(
            "seed {seed}: found {} in {} iterations, {n} nodes, {:.1} ms",
            r.success(),
            r.plan.iterations,
            dt * 1e3
        );
        iters += r.plan.iterations;
        secs += dt;
        nodes += n;
    }
    println!("total: {iters} iterations, {nodes} nodes, {:.2} s, {:.0} iterations/s", secs, iters as f64 / secs);
}
