//! `bto-sim bench`: the paper's 2D evaluation on all eight maps.

mod markdown;
mod run;
mod summary;

pub use markdown::summary_markdown;
pub use run::*;
pub use summary::*;
