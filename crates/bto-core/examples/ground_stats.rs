//! The rover's drivable ground on a cloud: the grid's build time, its
//! blocked cells by reason, and the drivable share of the street area
//! (cells holding ground-class returns, not under a roof).
//! `cargo run --release -p bto-core --example ground_stats -- FILE...`
use bto_core::cloud::PointCloud;
use bto_core::scene::{SceneOptions, build_scene};
use bto_core::vehicle::{QuadParams, ROVER_TRACKING_MARGIN, RoverParams, VehicleKind, ground_plan, planning_margin};
use bto_core::{CollisionWorld, Point};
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
        let class = cloud.attributes.classification.as_deref().expect("a classified cloud");
        let mut street = vec![false; g.nx * g.ny];
        for (p, c) in cloud.points.iter().zip(class) {
            let (x, y) = (p[0] as f64, p[1] as f64);
            let (cx, cy) = (((x - g.origin[0]) / g.cell).floor(), ((y - g.origin[1]) / g.cell).floor());
            if *c != 2 || cx < 0.0 || cy < 0.0 || cx >= g.nx as f64 || cy >= g.ny as f64 {
                continue;
            }
            let roofed = scene.surface.cell_of(x, y).is_some_and(|k| !scene.surface.roof[k].is_nan());
            if !roofed {
                street[cy as usize * g.nx + cx as usize] = true;
            }
        }
        let (mut n, mut free) = (0usize, 0usize);
        for (i, s) in street.iter().enumerate() {
            if *s {
                n += 1;
                let q = Point::new(
                    g.origin[0] + ((i % g.nx) as f64 + 0.5) * g.cell,
                    g.origin[1] + ((i / g.nx) as f64 + 0.5) * g.cell,
                    0.0,
                );
                free += usize::from(g.is_free(&q));
            }
        }
        if let Ok(q) = std::env::var("GROUND_AT") {
            // x,y,r: the cells around a file position, by reason.
            let v: Vec<f64> = q.split(',').map(|t| t.parse().unwrap()).collect();
            let p = cloud.to_local(&Point::new(v[0], v[1], 0.0));
            let r = v[2] as i64;
            let (cx, cy) = (((p.x - g.origin[0]) / g.cell) as i64, ((p.y - g.origin[1]) / g.cell) as i64);
            for y in (cy - r..=cy + r).rev() {
                let row: String = (cx - r..=cx + r)
                    .map(|x| {
                        let c = y as usize * g.nx + x as usize;
                        match g.cell_reason(c) {
                            Some(b) => ['o', 'B', 'w', '#', 'S', '/', 'r'][b as usize - 1],
                            None if g.cell_component(c) == 0 => ',',
                            None => '.',
                        }
                    })
                    .collect();
                println!("{row}");
            }
        }
        if let Ok(dir) = std::env::var("GROUND_PNG") {
            let mut img = image::RgbImage::new(g.nx as u32, g.ny as u32);
            for c in 0..g.nx * g.ny {
                let col = match g.cell_reason(c) {
                    Some(b) => [
                        [200, 60, 60],
                        [120, 120, 120],
                        [60, 90, 220],
                        [20, 20, 20],
                        [230, 150, 40],
                        [240, 240, 0],
                        [160, 60, 200],
                    ][b as usize - 1],
                    None if g.cell_component(c) == 0 => [230, 200, 200],
                    None => [100, 200, 100],
                };
                img.put_pixel((c % g.nx) as u32, (g.ny - 1 - c / g.nx) as u32, image::Rgb(col));
            }
            let name = std::path::Path::new(&path).file_stem().unwrap().to_string_lossy().to_string();
            img.save(format!("{dir}/{name}.png")).unwrap();
        }
        println!(
            "{path}: grid {} x {} at {:.2} m in {:.3} s; {:.1} % drivable; street area {} cells, {:.1} % drivable; {:?}",
            g.nx,
            g.ny,
            g.cell,
            secs,
            100.0 * g.drivable_fraction(),
            n,
            100.0 * free as f64 / n.max(1) as f64,
            g.stats
        );
    }
}
