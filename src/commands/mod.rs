//! One module per subcommand; each `run` returns the exit code.

pub mod analyze;
pub mod bench;
pub mod cloud;
pub mod gen_city;
pub mod gui;
pub mod headless;
pub mod plan;
pub mod plan3d;
