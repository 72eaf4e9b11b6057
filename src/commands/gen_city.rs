//! `bto-sim gen-city`: a procedural city cloud.

use std::process::ExitCode;

use bto_core::cloud::city::{CityParams, generate, spacing_for_points};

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
    let (mut cloud, layout) = generate(&p);
    let o = crate::cli::parse_units(args.units.as_deref())?;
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
        let file_layout = serde_json::json!({
            "origin": origin,
            "units": cloud.units,
            "frame": "local metres: file = origin + local / metres per file unit",
            "layout": layout,
        });
        std::fs::write(path, serde_json::to_string_pretty(&file_layout).map_err(|e| CliError::bad(e.to_string()))?)
            .map_err(|e| CliError::Output { path: path.display().to_string(), reason: e.to_string() })?;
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
