//! `bto-sim gen-city`: a procedural city cloud.

use std::process::ExitCode;

use bto_core::cloud::city::{CityParams, generate, generate_in_strips, spacing_for_points, strip_bounds};
use bto_core::cloud::copc::{CopcSpec, CopcStream, StreamPoint};

use crate::cli::{CliError, GenCityArgs};
use crate::commands::cloud::parse_numbers;

pub fn run(args: &GenCityArgs) -> Result<ExitCode, CliError> {
    let size = parse_numbers("size", &args.size, 2)?;
    if size.iter().any(|s| *s < 168.0) {
        return Err(CliError::bad("--size: the city needs at least 168 x 168 m (3 x 3 blocks)"));
    }
    let mut p = CityParams { size: [size[0], size[1]], seed: args.seed, ..Default::default() };
    p.facade_spacing = None;
    p.narrow_street = args.narrow_street;
    p.tunnel_width = args.tunnel_width;
    for (flag, v) in [("narrow-street", p.narrow_street), ("tunnel-width", p.tunnel_width)] {
        if !(v.is_finite() && v > 0.0 && v < 30.0) {
            return Err(CliError::bad(format!("--{flag} must be between 0 and 30 m, got {v}")));
        }
    }
    for (flag, v) in [("kerb", args.kerb), ("ground-noise", args.ground_noise)] {
        if !(v.is_finite() && (0.0..=1.0).contains(&v)) {
            return Err(CliError::bad(format!("--{flag} must be between 0 and 1 m, got {v}")));
        }
    }
    p.kerb_height = args.kerb;
    p.ground_noise = args.ground_noise;
    p.courtyard = args.courtyard;
    p.spacing = match (args.spacing, args.points) {
        (Some(s), _) => s,
        (None, Some(n)) => spacing_for_points(&p, n),
        (None, None) => 0.5,
    };
    if !(p.spacing.is_finite() && p.spacing >= 0.01) {
        return Err(CliError::bad(format!("--spacing must be at least 0.01 m, got {}", p.spacing)));
    }
    if args.facades {
        p.facade_spacing = Some(p.spacing);
    }
    let kind = crate::commands::convert::output_kind(&args.out, args.copc)?;
    let o = crate::cli::parse_units(args.units.as_deref())?;
    if kind == crate::commands::convert::OutputKind::Copc && o.is_empty() {
        return stream_copc(args, &p);
    }
    let (mut cloud, layout) = generate(&p);
    if !o.is_empty() {
        use bto_core::cloud::{Projection, UnitSource};
        let source = if args.wkt { UnitSource::Wkt } else { UnitSource::GeotiffKey };
        let u = cloud.units.overridden(&o);
        let u = bto_core::cloud::Units { source, ..u };
        let projection = if args.wkt {
            Projection::from_wkt(&bto_core::cloud::wkt::projected_wkt_for(&u, "bto-sim generated city"))
        } else {
            Projection::geotiff_for(&u, None)
        };
        cloud = cloud.expressed_in(u, projection);
    }
    let origin = cloud.origin;
    let what = crate::commands::convert::write_cloud(&args.out, &cloud, kind, &Default::default())?;
    if let Some(path) = &args.layout {
        write_layout(path, origin, &cloud.units, &layout)?;
    }
    println!(
        "wrote {} points to {} ({what}; spacing {:.3} m, {}, origin {:?}, units {})",
        cloud.len(),
        args.out.display(),
        p.spacing,
        if args.facades { "with facades" } else { "hollow buildings" },
        origin,
        cloud.units.name()
    );
    Ok(ExitCode::SUCCESS)
}

/// A city in metres as COPC, generated strip by strip into the COPC
/// stream: memory stays that of one strip, one octree column and the
/// octree's top levels, whatever the size.
fn stream_copc(args: &GenCityArgs, p: &CityParams) -> Result<ExitCode, CliError> {
    let (min, max) = strip_bounds(p);
    let facade = if p.facade_spacing.is_some() { 1.6 } else { 1.0 };
    let expected = ((max[0] - min[0]) * (max[1] - min[1]) * facade / (p.spacing * p.spacing)) as u64;
    let spec = CopcSpec::metric(min, max, p.origin, expected);
    // Written aside and moved into place when complete.
    let file = args.out.file_name().map_or("city".into(), |f| f.to_string_lossy().into_owned());
    let aside = args.out.with_file_name(format!(".{file}.partial"));
    let mut stream = CopcStream::create(&aside, spec).map_err(CliError::bad)?;
    let mut strips = 0;
    let layout = generate_in_strips(p, |xyz, class| {
        strips += 1;
        xyz.iter().zip(class).try_for_each(|(q, c)| {
            stream.push(&StreamPoint { xyz: *q, intensity: 1000, classification: *c, return_number: 1, rgb: [0; 3] })
        })
    });
    let layout = match layout.and_then(|l| stream.finish().map(|w| (l, w))) {
        Ok(done) => done,
        Err(e) => {
            let _ = std::fs::remove_file(&aside);
            return Err(CliError::bad(e));
        }
    };
    let (layout, written) = layout;
    std::fs::rename(&aside, &args.out)
        .map_err(|e| CliError::Output { path: args.out.display().to_string(), reason: e.to_string() })?;
    if let Some(path) = &args.layout {
        write_layout(path, p.origin, &bto_core::cloud::Units::METRES, &layout)?;
    }
    println!(
        "wrote {} points to {} (COPC, {} octree nodes, {} levels, generated in {strips} strips; spacing {:.3} m, {}, origin {:?}, units metre)",
        written.points,
        args.out.display(),
        written.nodes,
        written.depth + 1,
        p.spacing,
        if args.facades { "with facades" } else { "hollow buildings" },
        p.origin,
    );
    Ok(ExitCode::SUCCESS)
}

/// `--layout`: where the features are, and the frame they are given in.
fn write_layout(
    path: &std::path::Path,
    origin: [f64; 3],
    units: &bto_core::cloud::Units,
    layout: &bto_core::cloud::city::CityLayout,
) -> Result<(), CliError> {
    let file_layout = serde_json::json!({
        "origin": origin,
        "units": units,
        "frame": "local metres: file = origin + local / metres per file unit",
        "layout": layout,
    });
    std::fs::write(path, serde_json::to_string_pretty(&file_layout).map_err(|e| CliError::bad(e.to_string()))?)
        .map_err(|e| CliError::Output { path: path.display().to_string(), reason: e.to_string() })
}
