//! The rover's drivable ground on a cloud: the grid's build time, its
//! blocked cells by reason, and the drivable share of the street area
//! (cells holding ground returns, not under a roof). The figures in
//! BENCHMARKS.md; `bto-sim analyze FILE --vehicle rover --plot` draws it.
//! `cargo run -p bto-core --example ground_stats -- FILE...`
use bto_core::cloud::PointCloud;
use bto_core::scene::{SceneOptions, build_scene};
use bto_core::vehicle::{QuadParams, ROVER_TRACKING_MARGIN, RoverParams, VehicleKind, ground_plan, planning_margin};
use std::time::Instant;

fn main() {
    for path in std::env::args().skip(1) {
        let cloud = PointCloud::load(std::path::Path::new(&path), None).unwrap();
        let rover = RoverParams::default();
        let margin = planning_margin(VehicleKind::Rover, &QuadParams::default(), &rover);
        let opts = SceneOptions { vehicle_radius: margin, ..Default::default() };
        let scene = build_scene(&cloud, &opts).unwrap();
        let t = Instant::now();
        let g = ground_plan::ground_grid(&cloud, &scene, &rover, ROVER_TRACKING_MARGIN).unwrap();
        let secs = t.elapsed().as_secs_f64();
        println!(
            "{path}: grid {} x {} at {:.2} m in {:.3} s; {:.1} % drivable; street area {} cells, {:.1} % drivable; {:?}",
            g.nx,
            g.ny,
            g.cell,
            secs,
            100.0 * g.drivable_fraction(),
            g.stats.street_cells,
            100.0 * g.street_drivable_fraction(),
            g.stats
        );
    }
}
