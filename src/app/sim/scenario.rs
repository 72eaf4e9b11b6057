//! The scenario as the app's resource: the model
//! ([`crate::mission::scenario::Scenario`]) is plain Rust; the app wraps it.

use bevy::prelude::*;

use crate::mission::scenario::Scenario;

/// The scenario the app plans and simulates (the panel edits it in place).
#[derive(Resource, Debug, Clone, PartialEq, Deref, DerefMut)]
pub struct ActiveScenario(pub Scenario);

/// Inserts the default scenario unless the caller already inserted one.
pub struct ScenarioPlugin;

impl Plugin for ScenarioPlugin {
    fn build(&self, app: &mut App) {
        if !app.world().contains_resource::<ActiveScenario>() {
            app.insert_resource(ActiveScenario(Scenario::default_delft()));
        }
    }
}
