//! `bto-sim`: the command line and the Bevy app over the [`bto_core`]
//! planner library.

pub mod app;
pub mod cli;
pub mod commands;
pub mod mission;
pub mod plots;
pub mod report;
