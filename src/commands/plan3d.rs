use crate::cli::{CliError, PlanArgs};
use std::process::ExitCode;
pub fn run(args: &PlanArgs) -> Result<ExitCode, CliError> {
    Err(CliError::bad(format!("{}: point clouds are not supported yet", args.map.display())))
}
