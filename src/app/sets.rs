//! The frame's sets, in order (every plugin puts its `Update` systems in one).

use bevy::prelude::*;

/// The frame's work, in order. Public so later plugins (vehicle, verdict)
/// slot in between.
#[derive(SystemSet, Debug, Clone, PartialEq, Eq, Hash)]
pub enum SimSystems {
    /// Read user input and requests.
    Input,
    /// Cloud loading and scene building.
    Load,
    /// Start, poll and cancel planning tasks.
    Plan,
    /// Start and reset simulations (the physics itself runs in `FixedUpdate`).
    Simulate,
    /// Judge the run against the scenario's `[expect]` (one verdict).
    Verdict,
    /// Record a finished run (`gui --record`).
    Record,
    /// Turn results into things to draw.
    Present,
}

/// Orders the sets.
pub struct SetsPlugin;

impl Plugin for SetsPlugin {
    fn build(&self, app: &mut App) {
        app.configure_sets(
            Update,
            (
                SimSystems::Input,
                SimSystems::Load,
                SimSystems::Plan,
                SimSystems::Simulate,
                SimSystems::Verdict,
                SimSystems::Record,
                SimSystems::Present,
            )
                .chain(),
        );
    }
}
