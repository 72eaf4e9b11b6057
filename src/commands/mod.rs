//! One module per subcommand; each `run` returns the exit code.

pub mod bench;
pub mod plan;
pub mod plan3d;
