//! The scenario as the app's resource (the model lives in
//! [`crate::mission::scenario`]).

use bevy::prelude::*;

use crate::mission::scenario::Scenario;

/// Inserts the default scenario unless the caller already inserted one.
pub struct ScenarioPlugin;

impl Plugin for ScenarioPlugin {
    fn build(&self, app: &mut App) {
        if !app.world().contains_resource::<Scenario>() {
            app.insert_resource(Scenario::default_delft());
        }
    }
}
