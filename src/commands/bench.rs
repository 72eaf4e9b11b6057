use crate::cli::{BenchArgs, CliError};
use std::process::ExitCode;
pub fn run(_args: &BenchArgs) -> Result<ExitCode, CliError> {
    Err(CliError::bad("bench: not yet"))
}
