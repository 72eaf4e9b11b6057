//! Write the generated yard of `bto_core::cloud::yard` as LAS/LAZ: the
//! ground mostly as overlap returns (class 12) 6–8 cm above a sparse
//! class-2 strip, grass (class 3), two parked cars, a little noise.
//!
//! `cargo run -p bto-core --example gen_yard -- OUT.laz [--bank GRADE]`
//! (`--bank 0.25`: the ground rises at 25 % from x = 40 m to 46 m, and
//! the cars stay away).

use bto_core::Point;
use bto_core::cloud::yard::{Bank, YardParams, generate_yard};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let Some(out) = args.first() else {
        eprintln!("usage: gen_yard OUT.las|OUT.laz [--bank GRADE]");
        std::process::exit(2);
    };
    let mut p = YardParams::default();
    if let Some(k) = args.iter().position(|a| a == "--bank") {
        let Some(grade) = args.get(k + 1).and_then(|g| g.parse::<f64>().ok()).filter(|g| g.is_finite()) else {
            eprintln!("--bank needs a grade (rise over run, e.g. 0.25)");
            std::process::exit(2);
        };
        p.bank = Some(Bank { x0: 40.0, x1: 46.0, grade });
        p.cars.clear();
    }
    let cloud = generate_yard(&p);
    let pts: Vec<Point> = cloud.points.iter().map(|q| Point::new(q[0] as f64, q[1] as f64, q[2] as f64)).collect();
    if let Err(e) = bto_core::cloud::write_las_points(
        std::path::Path::new(out),
        &pts,
        cloud.origin,
        cloud.attributes.classification.as_deref(),
        None,
    ) {
        eprintln!("{e}");
        std::process::exit(1);
    }
    println!("{out}: {} points", pts.len());
}
