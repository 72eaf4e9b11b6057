//! Scenarios: which cloud, where from and to, with which parameters.
//! Saved as TOML; coordinates are in the cloud file's own system.

use std::path::{Path, PathBuf};

use bevy::prelude::*;
use serde::{Deserialize, Serialize};

use bto_core::PlannerKind;
use bto_core::scene::ObstacleChoice;

/// A planning scenario as users write it.
#[derive(Resource, Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Cloud file (.las, .laz, .ply): absolute, or relative to the scenario
    /// file (or to the assets folder for the built-in scenario).
    pub cloud: PathBuf,
    /// Start and goal in the cloud's file coordinates.
    pub start: [f64; 3],
    pub goal: [f64; 3],
    #[serde(default)]
    pub planner: PlannerChoice,
    #[serde(default)]
    pub params: ScenarioParams,
    /// Plan as soon as the cloud is ready.
    #[serde(default = "yes")]
    pub plan_on_load: bool,
}

fn yes() -> bool {
    true
}

/// Planner name as written in a scenario file.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "kebab-case")]
pub enum PlannerChoice {
    #[default]
    Bto,
    Rrt,
    Birrt,
    RrtConnect,
    RrtStar,
}

impl From<PlannerChoice> for PlannerKind {
    fn from(p: PlannerChoice) -> Self {
        match p {
            PlannerChoice::Bto => PlannerKind::Bto,
            PlannerChoice::Rrt => PlannerKind::Rrt,
            PlannerChoice::Birrt => PlannerKind::Birrt,
            PlannerChoice::RrtConnect => PlannerKind::RrtConnect,
            PlannerChoice::RrtStar => PlannerKind::RrtStar,
        }
    }
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct ScenarioParams {
    pub seed: u64,
    /// `None`: from the density analysis.
    pub step: Option<f64>,
    pub safe_distance: Option<f64>,
    pub vehicle_radius: f64,
    pub headroom: f64,
    /// Upper limit of the planning volume in the file's z (street level, rovers).
    pub max_altitude: Option<f64>,
    pub obstacles: ObstacleChoice,
    pub upsample_iters: usize,
    pub max_iters: usize,
    /// Wall-clock budget of the core planner, seconds.
    pub time_limit: f64,
}

impl Default for ScenarioParams {
    fn default() -> Self {
        Self {
            seed: 0,
            step: None,
            safe_distance: None,
            vehicle_radius: 0.0,
            headroom: bto_core::scene::DEFAULT_HEADROOM,
            max_altitude: None,
            obstacles: ObstacleChoice::Auto,
            upsample_iters: 1000,
            max_iters: 20_000,
            time_limit: 30.0,
        }
    }
}

#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    #[error("cannot read scenario {path}: {source}")]
    Io {
        path: String,
        #[source]
        source: std::io::Error,
    },
    #[error("invalid scenario {path}: {reason}")]
    Invalid { path: String, reason: String },
    #[error("cannot write scenario {path}: {reason}")]
    Write { path: String, reason: String },
}

impl Scenario {
    /// The built-in scenario: Delft old town, a quadrotor flying at street
    /// level (below 8 m, under the roofs) from the square in the north-east
    /// through a narrow street between row houses, across the canal, to the
    /// south-west.
    pub fn default_delft() -> Self {
        Self {
            cloud: PathBuf::from("clouds/delft_ahn3_1.laz"),
            start: [84958.0, 447619.0, 4.5],
            goal: [84823.0, 447442.0, 4.5],
            planner: PlannerChoice::Bto,
            params: ScenarioParams { max_altitude: Some(8.0), ..ScenarioParams::default() },
            plan_on_load: true,
        }
    }

    pub fn load(path: &Path) -> Result<Self, ScenarioError> {
        let name = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| ScenarioError::Io { path: name.clone(), source })?;
        let mut s: Scenario =
            toml::from_str(&text).map_err(|e| ScenarioError::Invalid { path: name.clone(), reason: e.to_string() })?;
        s.validate().map_err(|reason| ScenarioError::Invalid { path: name.clone(), reason })?;
        if s.cloud.is_relative() {
            let dir = path.parent().unwrap_or(Path::new("."));
            s.cloud = std::path::absolute(dir.join(&s.cloud)).unwrap_or_else(|_| dir.join(&s.cloud));
        }
        Ok(s)
    }

    pub fn save(&self, path: &Path) -> Result<(), ScenarioError> {
        let err = |reason: String| ScenarioError::Write { path: path.display().to_string(), reason };
        let text = toml::to_string_pretty(self).map_err(|e| err(e.to_string()))?;
        std::fs::write(path, text).map_err(|e| err(e.to_string()))
    }

    pub fn validate(&self) -> Result<(), String> {
        for (what, p) in [("start", self.start), ("goal", self.goal)] {
            if !p.iter().all(|v| v.is_finite()) {
                return Err(format!("{what} has a non-finite coordinate"));
            }
        }
        let p = &self.params;
        let pos = |what: &str, v: Option<f64>| match v {
            Some(x) if !(x.is_finite() && x > 0.0) => Err(format!("params.{what} must be positive, got {x}")),
            _ => Ok(()),
        };
        pos("step", p.step)?;
        pos("safe_distance", p.safe_distance)?;
        pos("time_limit", Some(p.time_limit))?;
        if !(p.vehicle_radius.is_finite() && p.vehicle_radius >= 0.0) {
            return Err(format!("params.vehicle_radius must be ≥ 0, got {}", p.vehicle_radius));
        }
        if !(p.headroom.is_finite() && p.headroom >= 0.0) {
            return Err(format!("params.headroom must be ≥ 0, got {}", p.headroom));
        }
        if p.max_iters == 0 {
            return Err("params.max_iters must be at least 1".into());
        }
        Ok(())
    }
}

/// Inserts the default scenario unless the caller already inserted one.
pub struct ScenarioPlugin;

impl Plugin for ScenarioPlugin {
    fn build(&self, app: &mut App) {
        if !app.world().contains_resource::<Scenario>() {
            app.insert_resource(Scenario::default_delft());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trips_through_toml() {
        let s = Scenario::default_delft();
        let text = toml::to_string_pretty(&s).unwrap();
        let back: Scenario = toml::from_str(&text).unwrap();
        assert_eq!(s, back);
    }

    #[test]
    fn shipped_scenarios_load_and_the_default_is_one_of_them() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenarios");
        let street = Scenario::load(&dir.join("delft_street_level.toml")).unwrap();
        assert!(street.cloud.exists(), "{}", street.cloud.display());
        let default = Scenario::default_delft();
        assert_eq!(Scenario { cloud: default.cloud.clone(), ..street }, default);
        let canal = Scenario::load(&dir.join("delft_over_the_canal.toml")).unwrap();
        assert!(canal.cloud.exists());
        assert_eq!(canal.params, ScenarioParams::default());
    }

    #[test]
    fn invalid_scenarios_are_rejected_with_reasons() {
        let bad = "cloud = 'x.laz'\nstart = [0, 0]\ngoal = [1, 1, 1]\n";
        assert!(toml::from_str::<Scenario>(bad).is_err());
        let unknown = "cloud = 'x.laz'\nstart = [0, 0, 0]\ngoal = [1, 1, 1]\ncolour = 3\n";
        assert!(toml::from_str::<Scenario>(unknown).is_err());
        let mut s = Scenario::default_delft();
        s.params.step = Some(-1.0);
        assert!(s.validate().unwrap_err().contains("step"));
        s.params.step = None;
        s.start[0] = f64::NAN;
        assert!(s.validate().unwrap_err().contains("start"));
    }
}
