//! What a user says, and what the core needs: the scenario model and the
//! one translation from it to the core's parameters, shared by the command
//! line (whose flags fill the same model) and the app. No Bevy systems here.

pub mod config;
pub mod corridor;
pub mod export;
pub mod plan;
pub mod scenario;
pub mod settings;
pub mod verdict;
