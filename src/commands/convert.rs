//! `bto-sim convert`: clouds to COPC, LAS/LAZ or PLY.

use std::path::Path;
use std::process::ExitCode;
use std::time::Instant;

use bto_core::Point;
use bto_core::cloud::copc::{CopcWriteOptions, options_for_source, write_copc};
use bto_core::cloud::{PointCloud, expand_cloud_paths};

use crate::cli::{CliError, ConvertArgs};

/// The kind of file an output name (and `--copc`) asks for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OutputKind {
    Copc,
    Las,
    Ply,
}

pub fn output_kind(out: &Path, copc: bool) -> Result<OutputKind, CliError> {
    let name = out.file_name().and_then(|n| n.to_str()).unwrap_or("").to_ascii_lowercase();
    let ext = out.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
    match ext.as_str() {
        "laz" if copc || name.ends_with(".copc.laz") => Ok(OutputKind::Copc),
        "las" | "laz" if !copc => Ok(OutputKind::Las),
        "las" => Err(CliError::bad(format!("{}: COPC files are compressed: name the output .copc.laz", out.display()))),
        "ply" if !copc => Ok(OutputKind::Ply),
        _ => Err(CliError::bad(format!("{}: expected .las, .laz, .copc.laz or .ply", out.display()))),
    }
}

/// Write `cloud` as `kind`; `opts` for COPC.
pub fn write_cloud(
    out: &Path,
    cloud: &PointCloud,
    kind: OutputKind,
    opts: &CopcWriteOptions,
) -> Result<String, CliError> {
    match kind {
        OutputKind::Copc => {
            let w = write_copc(out, cloud, opts).map_err(CliError::bad)?;
            Ok(format!("COPC, {} octree nodes, {} levels", w.nodes, w.depth + 1))
        }
        OutputKind::Las => {
            let pts: Vec<Point> =
                cloud.points.iter().map(|q| Point::new(q[0] as f64, q[1] as f64, q[2] as f64)).collect();
            let a = &cloud.attributes;
            bto_core::cloud::write_las_points(out, &pts, cloud, a.classification.as_deref(), a.intensity.as_deref())
                .map_err(CliError::bad)?;
            Ok(format!("LAS point format 0 (xyz, classification, intensity), in {}", cloud.units.name()))
        }
        OutputKind::Ply => {
            bto_core::cloud::write_ply_cloud(out, cloud).map_err(CliError::bad)?;
            Ok("PLY".into())
        }
    }
}

pub fn run(args: &ConvertArgs) -> Result<ExitCode, CliError> {
    let (out, inputs) = args.paths.split_last().expect("clap requires two paths");
    let kind = output_kind(out, args.copc)?;
    let files = expand_cloud_paths(inputs).map_err(CliError::bad)?;
    if files.iter().any(|f| f == out) {
        return Err(CliError::bad(format!("{}: the output is also an input", out.display())));
    }
    let t = Instant::now();
    let loaded = bto_core::cloud::load_tiles_in(&files, None, &args.units_override()?, None).map_err(CliError::bad)?;
    for n in &loaded.notes {
        eprintln!("note: {n}");
    }
    let cloud = loaded.cloud;
    // One LAS/LAZ source keeps its exact quantisation and WKT.
    let opts = match files.as_slice() {
        [one] => {
            let (opts, warning) = options_for_source(one).map_err(CliError::bad)?;
            if let Some(w) = warning {
                eprintln!("warning: {w}");
            }
            opts
        }
        _ => CopcWriteOptions::default(),
    };
    let what = write_cloud(out, &cloud, kind, &opts)?;
    println!(
        "wrote {} points from {} file(s) to {} ({what}) in {:.2} s",
        cloud.len(),
        files.len(),
        out.display(),
        t.elapsed().as_secs_f64()
    );
    Ok(ExitCode::SUCCESS)
}
