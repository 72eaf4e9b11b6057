//! One module per subcommand; each `run` returns the exit code.

pub mod analyze;
pub mod bench;
pub mod cloud;
pub mod convert;
pub mod gen_city;
pub mod gui;
pub mod headless;
pub mod plan;
pub mod plan3d;

use std::process::ExitCode;

use clap::Parser;

use crate::cli::{Cli, Command, GuiArgs, ReportCommand};

/// A path as given when it exists; otherwise, for a path under `assets/`
/// (the defaults), the same file under the asset root, so that commands
/// work from any working directory.
pub fn resolve_asset(path: &std::path::Path) -> std::path::PathBuf {
    if path.exists() {
        return path.to_path_buf();
    }
    match path.strip_prefix("assets") {
        Ok(rest) => {
            let p = gui::asset_root().join(rest);
            if p.exists() { p } else { path.to_path_buf() }
        }
        Err(_) => path.to_path_buf(),
    }
}

/// Parse the command line and run the subcommand (the app without one);
/// bad input prints one line and exits 2.
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command.unwrap_or(Command::Gui(GuiArgs {
        after_frames: 10,
        size: "1280x720".into(),
        timeout: 600.0,
        ..Default::default()
    })) {
        Command::Gui(a) => gui::run(&a),
        Command::Plan(a) => plan::run(&a),
        Command::Bench(a) => bench::run(&a),
        Command::Analyze(a) => analyze::run(&a),
        Command::GenCity(a) => gen_city::run(&a),
        Command::Convert(a) => convert::run(&a),
        Command::Headless(a) => headless::run(&a),
        Command::Report { command: ReportCommand::Merge(a) } => headless::merge(&a),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}
