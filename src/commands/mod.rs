//! One module per subcommand; each `run` returns the exit code.

pub mod analyze;
pub mod assets;
pub mod bench;
pub mod cloud;
pub mod convert;
pub mod gen_city;
pub mod gui;
pub mod headless;
pub mod plan;
pub mod plan3d;
pub mod speed;

use std::process::ExitCode;

use clap::Parser;

use crate::cli::{Cli, Command, GuiArgs, ReportCommand};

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
        Command::Plan(a) => plan::checked(&a).and_then(|kind| match kind {
            plan::MapKind::Image => plan::run_2d(&a),
            plan::MapKind::Cloud => plan3d::run(&a),
        }),
        Command::Bench(a) => bench::run(&a),
        Command::Speed(a) => speed::run(&a),
        Command::Analyze(a) => analyze::run(&a),
        Command::GenCity(a) => gen_city::run(&a),
        Command::Convert(a) => convert::run(&a),
        Command::Headless(a) => headless::run(&a),
        Command::Fly(a) => headless::fly(&a),
        Command::Report { command: ReportCommand::Merge(a) } => headless::merge(&a),
    };
    match result {
        Ok(code) => code,
        Err(crate::cli::CliError::NoPath(e)) => {
            eprintln!("no path: {e}");
            ExitCode::from(1)
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}
