//! Where a start or goal can go in the scene, and the default mission a
//! cloud opened alone gets.

use bevy::prelude::*;

use super::state::*;
use crate::app::sim::scenario::ActiveScenario;

/// Why a start or goal (file coordinates) cannot be used in the current
/// scene — inside the safe distance, inside a building, below the terrain,
/// outside the cloud or above the ceiling — or `None` when it can (or no
/// scene is ready yet). The panel shows it before any planning. A rover
/// (`rover_snap`: its length) is judged on its ground grid, where a point
/// that near the drivable ground will be moved onto it.
pub fn placement_problem(
    loaded: &LoadedCloud,
    state: &PlanningScene,
    file_point: [f64; 3],
    rover_snap: Option<f64>,
) -> Option<PlacementProblem> {
    use bto_core::CollisionWorld;
    if let Some(grid) = &loaded.grid {
        return grid
            .why_invalid(&bto_core::Point::new(file_point[0], file_point[1], 0.0))
            .map(PlacementProblem::Invalid);
    }
    let (scene, cloud) = (state.scene.as_ref()?, state.cloud.as_ref()?);
    let p = cloud.to_local(&bto_core::Point::from(file_point));
    if let (Some(radius), Some(Ok(g))) = (rover_snap, &state.ground) {
        let why = g.why_invalid(&p)?;
        return Some(match g.nearest_drivable(&p, radius) {
            Some(to) if !why.is_outside() => {
                let distance = (to.xy() - p.xy()).norm();
                let to = cloud.to_file(&to);
                PlacementProblem::WillMove { why, distance, to: [to.x, to.y, to.z] }
            }
            _ => PlacementProblem::Invalid(why),
        });
    }
    let reason = scene.world.why_invalid(&p)?;
    let top = cloud.to_file(&bto_core::Point::new(0.0, 0.0, scene.world.bounds().max[2])).z;
    Some(if reason.is_outside() && file_point[2] > top && p.z > scene.world.bounds().max[2] {
        PlacementProblem::AboveCeiling { top }
    } else {
        PlacementProblem::Invalid(reason)
    })
}

/// Why a placement cannot be used (the messages complete "start …").
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlacementProblem {
    #[error("{0}")]
    Invalid(bto_core::world::Invalid),
    /// Above the top of the planning volume (`top`: file z).
    #[error("is above the ceiling of the planning volume (z {top:.2})")]
    AboveCeiling { top: f64 },
    /// A rover's start or goal a little off the drivable ground: planning
    /// moves it there (file coordinates).
    #[error("{why}: planning moves it {distance:.2} m to the nearest drivable point ({:.2}, {:.2}, {:.2})", to[0], to[1], to[2])]
    WillMove { why: bto_core::world::Invalid, distance: f64, to: [f64; 3] },
}

impl PlacementProblem {
    /// Planning goes ahead (with the point moved).
    pub fn is_warning(&self) -> bool {
        matches!(self, PlacementProblem::WillMove { .. })
    }
}

/// A cloud opened without a mission (`gui --cloud other.laz`): once its
/// scene is ready, start and goal go near the ends of the cloud's diagonal,
/// above the surface, before the first plan.
#[derive(Resource, Default, Debug, Clone)]
pub struct AutoMission {
    pub pending: bool,
    /// What was chosen (shown in the panel).
    pub note: Option<String>,
}

pub(super) fn apply_default_mission(
    mut auto: ResMut<AutoMission>,
    state: Res<PlanningScene>,
    mut scenario: ResMut<ActiveScenario>,
) {
    if !auto.pending {
        return;
    }
    let (Some(scene), Some(cloud)) = (state.scene.as_ref(), state.cloud.as_ref()) else { return };
    auto.pending = false;
    let Some(m) = bto_core::scene::default_mission(scene, 2.0 + scene.safe) else {
        let msg = "no valid start and goal found along the cloud's diagonal: place them by hand".to_string();
        warn!("{msg}");
        auto.note = Some(msg);
        return;
    };
    let (s, g) = (cloud.to_file(&m.start), cloud.to_file(&m.goal));
    scenario.start = s.into();
    scenario.goal = g.into();
    let note =
        format!("{}: start ({:.1}, {:.1}, {:.1}), goal ({:.1}, {:.1}, {:.1})", m.note, s.x, s.y, s.z, g.x, g.y, g.z);
    info!("{note}");
    auto.note = Some(note);
}
