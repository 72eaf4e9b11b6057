//! Scenarios: which cloud, where from and to, with which parameters.
//! Saved as TOML; coordinates are in the cloud file's own system.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

// The model's parts, where users of the model look for them.
pub use super::config::*;
pub use super::verdict::{Expect, ExpectOutcome, FailReason};

use bto_core::vehicle::{TrajectoryLimits, VehicleKind};

/// A scenario as users write it: the mission (cloud, start, goal, planner
/// and its parameters), the vehicle that flies or drives it, its trajectory
/// limits and the verdict it must reach. One format for the app and the
/// headless runner.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Cloud file (.las, .laz, .ply) or 2D map image (.bmp, .png): absolute,
    /// or relative to the scenario file (or to the assets folder for the
    /// built-in scenario).
    pub cloud: PathBuf,
    /// More tiles of the same scene (LAS/LAZ/PLY files, paths as for
    /// `cloud`): merged with `cloud` into one cloud in one local frame;
    /// start and goal may lie in different tiles.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub tiles: Vec<PathBuf>,
    /// The cloud's linear units where the file does not say (or says
    /// wrongly): "metre", "foot", "us-foot", or "horizontal,vertical"
    /// (e.g. "us-foot,metre"). Positions (start, goal, crop, ceiling) are
    /// in the file's units; every length, speed and limit is metres.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub units: Option<String>,
    /// Read only this rectangle of the cloud, `[x0, y0, x1, y1]` in file
    /// coordinates (COPC files decode only the octree nodes that meet it;
    /// other files are read whole and cut).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub region: Option<[f64; 4]>,
    /// COPC clouds without a `region`: the width (m) of the corridor read
    /// around the start–goal line (default: 6 % of the distance, at least
    /// 160 m; tripled and planned again once when no path lies inside).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub corridor_width: Option<f64>,
    /// Start and goal in the cloud's file coordinates; 2D maps take `[x, y]`.
    #[serde(deserialize_with = "point_2_or_3")]
    pub start: [f64; 3],
    #[serde(deserialize_with = "point_2_or_3")]
    pub goal: [f64; 3],
    #[serde(default)]
    pub planner: PlannerChoice,
    #[serde(default)]
    pub params: ScenarioParams,
    /// Plan as soon as the cloud is ready.
    #[serde(default = "yes")]
    pub plan_on_load: bool,
    /// Fly or drive the vehicle as soon as a plan is ready.
    #[serde(default = "yes")]
    pub simulate_on_plan: bool,
    #[serde(default)]
    pub vehicle: VehicleConfig,
    #[serde(default)]
    pub trajectory: TrajectoryConfig,
    #[serde(default)]
    pub expect: Expect,
    /// The cloud's coordinate system, where the file names none (or names
    /// it wrongly): "EPSG:7415" (RD New + NAP), "EPSG:32617", … Needed to
    /// export or fly a mission in latitude and longitude.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub crs: Option<String>,
    /// Fly this mission file (.plan or .waypoints) as an autopilot would,
    /// instead of planning: path relative to the scenario file.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mission: Option<PathBuf>,
    /// How the planned mission is exported (`plan --mission`, `headless
    /// --mission`, the panel's Export).
    #[serde(default, skip_serializing_if = "is_default_export")]
    pub export: crate::mission::export::ExportConfig,
    /// Wind on the quadrotor: a mean, Dryden turbulence, gusts (absent:
    /// still air, exactly as without the section).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wind: Option<bto_core::vehicle::wind::WindParams>,
    /// Run the scenario many times, run `i` drawing its wind from stream
    /// `i` of the seed, and judge the success rate.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub campaign: Option<CampaignConfig>,
    /// What the quadrotor's controller sees instead of the truth: GNSS-like
    /// position and velocity noise, bias and rate, attitude and gyro noise,
    /// latency (absent: the truth).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub estimation: Option<bto_core::vehicle::estimation::EstimationParams>,
    /// Vehicle parameters drawn per campaign run: `"quadrotor.mass" = {
    /// normal = [1.5, 0.05] }`, `"rover.friction_slip" = { uniform = [1.0,
    /// 2.0] }` (keys: [`VARY_KEYS`]). The controller keeps the nominal
    /// values; the physics gets the drawn ones.
    #[serde(default, skip_serializing_if = "std::collections::BTreeMap::is_empty")]
    pub vary: std::collections::BTreeMap<String, bto_core::vehicle::vary::Distribution>,
    /// Solids the scan lacks (or, with `known = true`, that the planning
    /// map gets too): boxes, vertical cylinders, spheres, still or moving.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub obstacles: Vec<ObstacleConfig>,
    /// A LiDAR on the vehicle (absent: the map is trusted and nothing is
    /// sensed).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sensor: Option<bto_core::vehicle::lidar::SensorConfig>,
    /// How the vehicle replans when the sensor finds its path blocked.
    #[serde(default, skip_serializing_if = "is_default_replan")]
    pub replan: bto_core::vehicle::replan::ReplanParams,
}

fn is_default_replan(r: &bto_core::vehicle::replan::ReplanParams) -> bool {
    *r == bto_core::vehicle::replan::ReplanParams::default()
}

impl Scenario {
    /// The scenario at one value of its sweep.
    pub fn at_sweep_value(&self, param: &str, v: f64) -> Scenario {
        let mut s = self.clone();
        let w = s.wind.get_or_insert_with(Default::default);
        match param {
            "wind.speed" => {
                let m = w.mean;
                let h = m[0].hypot(m[1]);
                w.mean = if h > 1e-9 { [m[0] / h * v, m[1] / h * v, m[2]] } else { [v, 0.0, m[2]] };
            }
            "wind.sigma" => w.sigma = Some(v),
            "wind.gust_amplitude" => {
                for g in &mut w.gusts {
                    let a = g.amplitude;
                    let n = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
                    g.amplitude = if n > 1e-9 { a.map(|x| x / n * v) } else { [v, 0.0, 0.0] };
                }
            }
            _ => {}
        }
        s
    }
}

fn is_default_export(e: &crate::mission::export::ExportConfig) -> bool {
    *e == crate::mission::export::ExportConfig::default()
}

fn yes() -> bool {
    true
}

/// `[x, y]` (z = 0) or `[x, y, z]`.
fn point_2_or_3<'de, D: serde::Deserializer<'de>>(d: D) -> Result<[f64; 3], D::Error> {
    let v: Vec<f64> = Vec::deserialize(d)?;
    match v.as_slice() {
        [x, y] => Ok([*x, *y, 0.0]),
        [x, y, z] => Ok([*x, *y, *z]),
        _ => Err(serde::de::Error::invalid_length(v.len(), &"2 or 3 coordinates")),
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
    /// Not TOML, or not a scenario (the toml crate's words, with the line).
    #[error("invalid scenario {path}: {reason}")]
    Invalid { path: String, reason: String },
    #[error("invalid scenario {path}: {error}")]
    Setting { path: String, error: SettingError },
    #[error("cannot write scenario {path}: {reason}")]
    Write { path: String, reason: String },
}

/// The anytime mode (or any of its settings) only with BTO-RRT.
pub fn check_anytime(planner: PlannerChoice, p: &ScenarioParams) -> Result<(), SettingError> {
    if p.anytime_asked() && planner != PlannerChoice::Bto {
        return Err(SettingError::AnytimeNotBto(planner.into()));
    }
    Ok(())
}

impl Scenario {
    /// The built-in scenario: Delft old town, a quadrotor (RotorS iris)
    /// flying at street level (below 8 m, under the roofs) from above the
    /// canal in the north-east down a street between row houses to a
    /// courtyard square in the south.
    pub fn default_delft() -> Self {
        Self {
            cloud: PathBuf::from("clouds/delft_ahn3_1.laz"),
            tiles: Vec::new(),
            units: None,
            region: None,
            corridor_width: None,
            start: [84958.0, 447619.0, 4.5],
            goal: [84960.0, 447520.0, 4.5],
            planner: PlannerChoice::Bto,
            params: ScenarioParams { max_altitude: Some(8.0), ..ScenarioParams::default() },
            plan_on_load: true,
            simulate_on_plan: true,
            vehicle: VehicleConfig::default(),
            trajectory: TrajectoryConfig::default(),
            expect: Expect::default(),
            // The AHN tiles name no system; they are RD New with NAP heights.
            crs: Some("EPSG:7415".into()),
            mission: None,
            export: Default::default(),
            wind: None,
            campaign: None,
            estimation: None,
            vary: Default::default(),
            obstacles: Vec::new(),
            sensor: None,
            replan: Default::default(),
        }
    }

    /// The cloud file and every further tile.
    pub fn cloud_files(&self) -> Vec<PathBuf> {
        std::iter::once(self.cloud.clone()).chain(self.tiles.iter().cloned()).collect()
    }

    /// True when the "cloud" is a 2D map image.
    pub fn is_map2d(&self) -> bool {
        matches!(
            self.cloud.extension().and_then(|e| e.to_str()).map(|e| e.to_ascii_lowercase()).as_deref(),
            Some("bmp" | "png")
        )
    }

    pub fn start_point(&self) -> bto_core::Point {
        bto_core::Point::from(self.start)
    }

    pub fn goal_point(&self) -> bto_core::Point {
        bto_core::Point::from(self.goal)
    }

    /// Trajectory limits for the scenario's vehicle.
    pub fn limits(&self) -> TrajectoryLimits {
        self.trajectory.limits(self.vehicle.kind)
    }

    /// What the planner adds to the safe distance: the scenario's
    /// `vehicle_radius` plus the vehicle's own radius and tracking margin.
    pub fn planning_radius(&self) -> f64 {
        let v = &self.vehicle;
        self.params.vehicle_radius + bto_core::vehicle::planning_margin(v.kind, &v.quadrotor, &v.rover)
    }

    /// Parse a scenario; errors name the key and its line.
    pub fn parse(text: &str, name: &str) -> Result<Self, ScenarioError> {
        let s: Scenario = toml::from_str(text).map_err(|e| {
            let msg = e.message().replace('\n', " ");
            let reason = match e.span() {
                Some(sp) => {
                    let start = sp.start.min(text.len());
                    let line = text[..start].matches('\n').count() + 1;
                    match key_at(text, start) {
                        Some(key) if !msg.contains(&format!("`{}`", key.rsplit('.').next().unwrap_or(&key))) => {
                            format!("line {line}: {key}: {msg}")
                        }
                        _ => format!("line {line}: {msg}"),
                    }
                }
                None => msg,
            };
            ScenarioError::Invalid { path: name.to_string(), reason }
        })?;
        s.validate().map_err(|error| ScenarioError::Setting { path: name.to_string(), error })?;
        Ok(s)
    }

    pub fn load(path: &Path) -> Result<Self, ScenarioError> {
        let name = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| ScenarioError::Io { path: name.clone(), source })?;
        let mut s = Self::parse(&text, &name)?;
        let dir = path.parent().unwrap_or(Path::new("."));
        for p in std::iter::once(&mut s.cloud).chain(s.tiles.iter_mut()).chain(s.mission.iter_mut()) {
            if p.is_relative() {
                *p = std::path::absolute(dir.join(&*p)).unwrap_or_else(|_| dir.join(&*p));
            }
        }
        Ok(s)
    }

    /// Save as TOML. The cloud path is written relative to the scenario
    /// file; a relative cloud path is taken relative to `asset_root` (the
    /// built-in scenario's).
    pub fn save(&self, path: &Path, asset_root: &Path) -> Result<(), ScenarioError> {
        let err = |reason: String| ScenarioError::Write { path: path.display().to_string(), reason };
        let mut out = self.clone();
        let dir = std::path::absolute(path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new(".")))
            .map_err(|e| err(e.to_string()))?;
        for p in std::iter::once(&mut out.cloud).chain(out.tiles.iter_mut()).chain(out.mission.iter_mut()) {
            let abs = if p.is_relative() { asset_root.join(&*p) } else { p.clone() };
            let abs = std::path::absolute(&abs).map_err(|e| err(e.to_string()))?;
            *p = relative_path(&abs, &dir);
        }
        let text = toml::to_string_pretty(&out).map_err(|e| err(e.to_string()))?;
        std::fs::write(path, text).map_err(|e| err(e.to_string()))
    }

    pub fn validate(&self) -> Result<(), SettingError> {
        use SettingError as E;
        if let Some(u) = &self.units {
            bto_core::cloud::UnitsOverride::parse(u).map_err(E::Units)?;
        }
        if self.units.is_some() && self.is_map2d() {
            return Err(E::MapUnits);
        }
        if let Some([x0, y0, x1, y1]) = self.region
            && !([x0, y0, x1, y1].iter().all(|v| v.is_finite()) && x0 < x1 && y0 < y1)
        {
            return Err(E::Region([x0, y0, x1, y1]));
        }
        if let Some(w) = self.corridor_width
            && !(w.is_finite() && w > 0.0)
        {
            return Err(E::NotPositive { key: "corridor_width", value: w });
        }
        if self.region.is_some() && self.corridor_width.is_some() {
            return Err(E::RegionAndCorridor);
        }
        if !self.tiles.is_empty() && self.is_map2d() {
            return Err(E::MapTiles);
        }
        if let Some(c) = &self.crs {
            bto_core::geo::GeoCrs::parse(c).map_err(E::Crs)?;
        }
        let x = &self.export;
        if !(x.acceptance.is_finite() && x.acceptance > 0.0) {
            return Err(E::NotPositive { key: "export.acceptance", value: x.acceptance });
        }
        for (key, value) in [("export.hold_s", x.hold_s), ("export.margin", x.margin)] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(E::Negative { key, value });
            }
        }
        for t in &self.tiles {
            let ext = t.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
            if !["las", "laz", "ply"].contains(&ext.as_str()) {
                return Err(E::TileFormat(t.display().to_string()));
            }
        }
        for (what, p) in [("start", self.start), ("goal", self.goal)] {
            if !p.iter().all(|v| v.is_finite()) {
                return Err(E::NonFiniteCoordinate(what));
            }
        }
        let p = &self.params;
        let pos = |key: &'static str, v: Option<f64>| match v {
            Some(value) if !(value.is_finite() && value > 0.0) => Err(E::NotPositive { key, value }),
            _ => Ok(()),
        };
        let non_negative = |key: &'static str, value: f64| {
            if value.is_finite() && value >= 0.0 { Ok(()) } else { Err(E::Negative { key, value }) }
        };
        let within = |key: &'static str, value: f64, min: f64, max: f64| {
            if (min..=max).contains(&value) { Ok(()) } else { Err(E::OutOfRange { key, min, max, value }) }
        };
        pos("params.step", p.step)?;
        pos("params.safe_distance", p.safe_distance)?;
        if p.time_limit.is_nan() || p.time_limit <= 0.0 {
            return Err(E::NotPositive { key: "params.time_limit", value: p.time_limit });
        }
        pos("params.threshold", p.threshold)?;
        pos("params.voxel", p.voxel)?;
        pos("params.solid_resolution", p.solid_resolution)?;
        pos("params.spline_spacing", p.spline_spacing)?;
        within("params.goal_bias", p.goal_bias, 0.0, 1.0)?;
        within("params.random_prob", p.random_prob, 0.0, 1.0)?;
        if !p.height_threshold.is_finite() {
            return Err(E::NotFinite { key: "params.height_threshold", value: p.height_threshold });
        }
        if let Some([k, f]) = p.outliers
            && !(k >= 1.0 && k.fract() == 0.0 && f.is_finite() && f > 0.0)
        {
            return Err(E::Outliers { k, factor: f });
        }
        non_negative("params.vehicle_radius", p.vehicle_radius)?;
        non_negative("params.headroom", p.headroom)?;
        check_anytime(self.planner, p)?;
        if p.max_iters == 0 {
            return Err(E::NoIterations);
        }
        if let Some(c) = p.crop
            && !(c.iter().all(|v| v.is_finite()) && c[0] < c[3] && c[1] < c[4] && c[2] < c[5])
        {
            return Err(E::CropCorners);
        }
        if let Some(z) = p.max_altitude
            && !z.is_finite()
        {
            return Err(E::NotFinite { key: "params.max_altitude", value: z });
        }
        let v = &self.vehicle;
        v.quadrotor.validate().map_err(|error| E::Vehicle { table: "vehicle.quadrotor", error })?;
        v.rover.validate().map_err(|error| E::Vehicle { table: "vehicle.rover", error })?;
        non_negative("vehicle.pursuit.lookahead_gain", v.pursuit.lookahead_gain)?;
        non_negative("vehicle.pursuit.speed_kp", v.pursuit.speed_kp)?;
        non_negative("vehicle.pursuit.speed_ki", v.pursuit.speed_ki)?;
        pos("vehicle.pursuit.lookahead_min", Some(v.pursuit.lookahead_min))?;
        self.limits().validate().map_err(E::Limits)?;
        let e = &self.expect;
        pos("expect.goal_tolerance", Some(e.goal_tolerance))?;
        pos("expect.sim_time_limit", Some(e.sim_time_limit))?;
        non_negative("expect.min_clearance", e.min_clearance)?;
        if e.outcome == ExpectOutcome::Pass && e.reason != FailReason::Unspecified {
            return Err(E::ReasonWithoutFail);
        }
        if let Some(r) = e.min_success_rate
            && !(0.0..=1.0).contains(&r)
        {
            return Err(E::OutOfRange { key: "expect.min_success_rate", min: 0.0, max: 1.0, value: r });
        }
        if let Some(w) = &self.wind {
            w.validate().map_err(E::Wind)?;
        }
        if let Some(e) = &self.estimation {
            e.validate().map_err(E::Estimation)?;
        }
        for (k, d) in &self.vary {
            if !VARY_KEYS.contains(&k.as_str()) {
                return Err(E::VaryKey(k.clone()));
            }
            d.validate().map_err(|error| E::Vary { key: k.clone(), error })?;
        }
        if let Some(c) = &self.campaign {
            if c.runs == 0 {
                return Err(E::NoRuns);
            }
            if let Some(sw) = &c.sweep {
                if !SWEEP_PARAMS.contains(&sw.param.as_str()) {
                    return Err(E::SweepParam(sw.param.clone()));
                }
                if sw.values.is_empty() || !sw.values.iter().all(|v| v.is_finite() && *v >= 0.0) {
                    return Err(E::SweepValues);
                }
            }
        }
        for (i, o) in self.obstacles.iter().enumerate() {
            o.validate(i)?;
        }
        if let Some(c) = &self.sensor {
            c.resolve().map_err(E::Sensor)?;
        }
        self.replan.validate().map_err(E::Replan)?;
        if let (Some(lo), Some(hi)) = (e.min_replans, e.max_replans)
            && lo > hi
        {
            return Err(E::ReplanBounds { min: lo, max: hi });
        }
        if self.is_map2d() {
            if !self.obstacles.is_empty() || self.sensor.is_some() {
                return Err(E::MapSensing);
            }
            if v.kind != VehicleKind::None {
                return Err(E::MapVehicle);
            }
            if self.start[2] != 0.0 || self.goal[2] != 0.0 {
                return Err(E::MapPoints);
            }
        }
        Ok(())
    }
}

/// The dotted key whose line holds byte `at` (`params.seed`), if that line
/// is a `key = value` line.
fn key_at(text: &str, at: usize) -> Option<String> {
    let line_start = text[..at].rfind('\n').map_or(0, |i| i + 1);
    let line = text[line_start..].lines().next().unwrap_or("");
    let (key, _) = line.split_once('=')?;
    let key = key.trim().trim_matches('"');
    let table = text[..line_start]
        .lines()
        .rev()
        .map(str::trim)
        .find(|l| l.starts_with('[') && l.ends_with(']'))
        .map(|l| l.trim_matches(|c| c == '[' || c == ']').trim().to_string());
    Some(match table {
        Some(t) if !t.is_empty() => format!("{t}.{key}"),
        _ => key.to_string(),
    })
}

/// `path` relative to the directory `base` (both absolute).
pub fn relative_path(path: &Path, base: &Path) -> PathBuf {
    use std::path::Component;
    let p: Vec<Component> = path.components().collect();
    let b: Vec<Component> = base.components().collect();
    if p.first() != b.first() {
        return path.to_path_buf(); // another drive or root: keep absolute
    }
    let common = p.iter().zip(&b).take_while(|(x, y)| x == y).count();
    let mut out = PathBuf::new();
    for _ in common..b.len() {
        out.push("..");
    }
    for c in &p[common..] {
        out.push(c.as_os_str());
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trips_through_toml() {
        let s = Scenario::default_delft();
        let text = toml::to_string_pretty(&s).unwrap();
        let back = Scenario::parse(&text, "x").unwrap();
        assert_eq!(s, back);
    }

    #[test]
    fn obstacles_sensor_and_replan_round_trip_through_toml() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenarios");
        for f in ["city_rover_gate_closes.toml", "delft_crane.toml", "city_rover_crossing.toml"] {
            let s = Scenario::load(&root.join(f)).unwrap();
            assert!(!s.obstacles.is_empty() && s.sensor.is_some(), "{f}");
            let mut s = s;
            s.replan.latency_s = 0.3;
            s.obstacles[0].looped = true;
            let text = toml::to_string_pretty(&s).unwrap();
            assert!(text.contains("[[obstacles]]") && text.contains("loop = true"), "{text}");
            let back = Scenario::parse(&text, "x").unwrap();
            assert_eq!(s, back, "{f}");
        }
    }

    #[test]
    fn saving_writes_the_cloud_relative_to_the_scenario_and_loads_back_from_anywhere() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets");
        let dir = std::env::temp_dir().join(format!("bto-sim-save-{}", std::process::id()));
        std::fs::create_dir_all(dir.join("sub")).unwrap();
        let file = dir.join("sub/mission.toml");
        let s = Scenario::default_delft();
        s.save(&file, &root).unwrap();
        let text = std::fs::read_to_string(&file).unwrap();
        assert!(text.contains("cloud = \"../"), "relative, not absolute:\n{text}");
        let back = Scenario::load(&file).unwrap();
        assert!(back.cloud.exists(), "{}", back.cloud.display());
        assert_eq!(std::fs::canonicalize(&back.cloud).unwrap(), std::fs::canonicalize(root.join(&s.cloud)).unwrap());
        assert_eq!(Scenario { cloud: s.cloud.clone(), ..back }, s);
        std::fs::remove_dir_all(dir).ok();
    }

    #[test]
    fn tiles_save_relative_and_load_back_and_bad_tiles_are_refused() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets");
        let dir = std::env::temp_dir().join(format!("bto-sim-tiles-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("two.toml");
        let s = Scenario { tiles: vec![PathBuf::from("clouds/delft_ahn3_2.laz")], ..Scenario::default_delft() };
        s.save(&file, &root).unwrap();
        let text = std::fs::read_to_string(&file).unwrap();
        assert!(text.contains("tiles = [") && text.contains("delft_ahn3_2.laz"), "{text}");
        let back = Scenario::load(&file).unwrap();
        let files = back.cloud_files();
        assert_eq!(files.len(), 2);
        assert_eq!(std::fs::canonicalize(&files[1]).unwrap(), std::fs::canonicalize(root.join(&s.tiles[0])).unwrap());
        let bad = "cloud = \"a.laz\"\ntiles = [\"b.bmp\"]\nstart = [0.0, 0.0, 0.0]\ngoal = [1.0, 1.0, 1.0]\n";
        let e = Scenario::parse(bad, "bad.toml").unwrap_err().to_string();
        assert!(e.contains("tiles") && e.contains("b.bmp"), "{e}");
        std::fs::remove_dir_all(dir).ok();
    }

    #[test]
    fn relative_paths() {
        assert_eq!(relative_path(Path::new("/a/b/c.laz"), Path::new("/a/d")), PathBuf::from("../b/c.laz"));
        assert_eq!(relative_path(Path::new("/a/b/c.laz"), Path::new("/a/b")), PathBuf::from("c.laz"));
    }

    #[test]
    fn errors_name_the_key_and_its_line() {
        let unknown = "cloud = 'x.laz'\nstart = [0, 0, 0]\ngoal = [1, 1, 1]\ncolour = 3\n";
        let e = Scenario::parse(unknown, "s.toml").unwrap_err().to_string();
        assert!(e.contains("line 4") && e.contains("colour"), "{e}");
        let wrong = "cloud = 'x.laz'\nstart = [0, 0, 0]\ngoal = [1, 1, 1]\n[params]\nseed = 'one'\n";
        let e = Scenario::parse(wrong, "s.toml").unwrap_err().to_string();
        assert!(e.contains("line 5") && e.contains("params.seed"), "{e}");
        assert!(!e.contains('\n'), "one line: {e}");
        let nested = "cloud = 'x.laz'\nstart = [0, 0, 0]\ngoal = [1, 1, 1]\n[vehicle]\nkind = 'boat'\n";
        let e = Scenario::parse(nested, "s.toml").unwrap_err().to_string();
        assert!(e.contains("line 5") && e.contains("boat"), "{e}");
        let short = "cloud = 'x.laz'\nstart = [0]\ngoal = [1, 1, 1]\n";
        assert!(Scenario::parse(short, "s").unwrap_err().to_string().contains("line 2"));
    }

    #[test]
    fn maps_take_two_coordinates_and_plan_only() {
        let ok = "cloud = 'map1.bmp'\nstart = [10, 10]\ngoal = [490, 490]\n[vehicle]\nkind = 'none'\n";
        let s = Scenario::parse(ok, "m").unwrap();
        assert!(s.is_map2d());
        assert_eq!(s.start, [10.0, 10.0, 0.0]);
        let flying = "cloud = 'map1.bmp'\nstart = [10, 10]\ngoal = [490, 490]\n";
        assert!(Scenario::parse(flying, "m").unwrap_err().to_string().contains("vehicle.kind"));
    }

    #[test]
    fn the_vehicle_widens_the_planning_radius() {
        let mut s = Scenario::default_delft();
        s.vehicle.kind = VehicleKind::Quadrotor;
        let quad = s.planning_radius();
        assert!((quad - (0.348 + bto_core::vehicle::QUAD_TRACKING_MARGIN)).abs() < 1e-9);
        s.vehicle.kind = VehicleKind::None;
        assert_eq!(s.planning_radius(), 0.0);
        s.vehicle.kind = VehicleKind::Rover;
        assert_eq!(s.limits(), TrajectoryLimits::ROVER);
    }

    #[test]
    fn invalid_values_are_rejected_with_reasons() {
        let mut s = Scenario::default_delft();
        s.params.step = Some(-1.0);
        assert_eq!(s.validate(), Err(SettingError::NotPositive { key: "params.step", value: -1.0 }));
        s.params.step = None;
        s.start[0] = f64::NAN;
        assert_eq!(s.validate(), Err(SettingError::NonFiniteCoordinate("start")));
        let mut s = Scenario::default_delft();
        s.trajectory.max_speed = Some(0.0);
        assert!(matches!(s.validate(), Err(SettingError::Limits(_))));
        let mut s = Scenario::default_delft();
        s.expect.reason = FailReason::NoPath;
        assert_eq!(s.validate(), Err(SettingError::ReasonWithoutFail));
        let mut s = Scenario::default_delft();
        s.vehicle.quadrotor.mass = 0.0;
        assert!(matches!(s.validate(), Err(SettingError::Vehicle { table: "vehicle.quadrotor", .. })));
        let mut s = Scenario::default_delft();
        s.units = Some("furlong".into());
        assert!(matches!(s.validate(), Err(SettingError::Units(_))));
    }
}
