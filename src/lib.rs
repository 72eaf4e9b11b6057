//! `bto-sim`: the command-line front end (and, later, the Bevy app) over the
//! [`bto_core`] planner library.

pub mod cli;
pub mod commands;
pub mod plots;
pub mod report;
