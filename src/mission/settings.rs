//! The one translation from what a user says (a [`Scenario`], which the
//! command line's flags fill too) to what the core needs: the cloud's units
//! and filters, the scene options, and the pipeline parameters of each kind
//! of run (a 2D map, a flyer in a cloud, a rover on its ground).
//!
//! Adding a parameter (docs/architecture.md): one field in
//! [`ScenarioParams`](super::scenario::ScenarioParams) with its default and
//! validation, its use in one function here, and, for the command line, a
//! flag that fills the field in `commands/plan.rs::scenario_of`.

use bto_core::cloud::{CloudError, PointCloud, UnitsOverride, filters};
use bto_core::geom::Aabb;
use bto_core::scene::{Scene, SceneOptions};
use bto_core::smooth::SmoothParams;
use bto_core::vehicle::{RoverParams, VehicleKind, ground_plan};
use bto_core::world::GroundGrid;
use bto_core::{AnytimeParams, PipelineParams, PlanParams, PlannerKind, Point};

use bto_core::vehicle::estimation::EstimationParams;
use bto_core::vehicle::replan::ReplanParams;
use bto_core::vehicle::wind::WindParams;

use super::scenario::{Scenario, ScenarioParams, SettingError};

/// The step on 2D maps unless the scenario sets one (the paper's 20 px).
pub const MAP2D_STEP: f64 = 20.0;

/// RRT*'s iteration budget on the command line and in the 2D comparison
/// unless one is given (the paper's: RRT* runs all its iterations, so it
/// gets a smaller budget than the searches that stop at their first path).
pub const RRT_STAR_MAX_ITERS: usize = 4000;

/// The iteration budget of `planner` when the user gives none (the
/// command line's; a scenario's `params.max_iters` has its own default).
pub fn default_max_iters(planner: PlannerKind, otherwise: usize) -> usize {
    if planner == PlannerKind::RrtStar { RRT_STAR_MAX_ITERS } else { otherwise }
}

/// BTO-RRT's anytime settings the scenario asks for (`anytime`, or any of
/// its tuning keys; `None`: the paper's first-join mode). Another planner never gets them: `validate` refuses a
/// scenario that asks for both.
pub fn anytime(p: &ScenarioParams, planner: PlannerKind) -> Option<AnytimeParams> {
    let d = AnytimeParams::default();
    (planner == PlannerKind::Bto && p.anytime_asked()).then(|| AnytimeParams {
        restarts: p.anytime_restarts.unwrap_or(d.restarts),
        extra_iters: p.anytime_iters.unwrap_or(d.extra_iters),
        upsample_best: p.anytime_best.unwrap_or(d.upsample_best),
    })
}

/// A replan's pipeline: the mission's parameters with the replan's
/// iteration budget, no anytime search (a replan wants its first path),
/// and a seed of its own for the `k`-th replan.
pub fn replan_params(mission: &PipelineParams, replan: &ReplanParams, k: u64) -> PipelineParams {
    let mut params = mission.clone();
    params.plan.max_iters = replan.max_iters;
    params.anytime = None;
    params.seed = mission.seed.wrapping_add(0x9e37_79b9 * (k + 1));
    params
}

/// The wind a vehicle meets: a quadrotor's (the rover's model has no
/// aerodynamics, so it drives in still air).
pub fn wind(s: &Scenario) -> Option<WindParams> {
    s.wind.clone().filter(|_| s.vehicle.kind == VehicleKind::Quadrotor)
}

/// What the controller sees instead of the truth: a quadrotor's state
/// estimate (a rover's controller sees the truth).
pub fn estimation(s: &Scenario) -> Option<EstimationParams> {
    s.estimation.filter(|_| s.vehicle.kind == VehicleKind::Quadrotor)
}

/// What a run plans in.
#[derive(Clone, Copy)]
pub enum RunKind<'a> {
    /// A 2D map's occupancy grid (pixels).
    Map2d,
    /// A flyer (or no vehicle) in a cloud's scene.
    Flyer(&'a Scene),
    /// A rover on the drivable ground of a cloud's scene.
    Rover(&'a Scene, &'a GroundGrid),
}

/// Settings the core cannot use.
#[derive(Debug, thiserror::Error)]
pub enum SettingsError {
    #[error("{what} must be positive, got {value}")]
    NotPositive { what: &'static str, value: f64 },
    #[error(transparent)]
    Units(#[from] bto_core::cloud::units::UnknownUnits),
    #[error("invalid filter: crop: the minimum corner must be below the maximum corner")]
    Crop,
    #[error("invalid filter: {0}")]
    Filter(#[from] CloudError),
    #[error("invalid filter: {0}")]
    Index(#[from] bto_core::kd::IndexError),
    #[error("no points left after the filters (crop, drop_classes, voxel, outliers)")]
    NothingLeft,
}

/// The scenario's word on the cloud's units (empty: the file decides).
pub fn units(s: &Scenario) -> Result<UnitsOverride, SettingsError> {
    match &s.units {
        None => Ok(UnitsOverride::default()),
        Some(t) => Ok(UnitsOverride::parse(t)?),
    }
}

/// The cloud filters, in the order they are applied: crop, drop classes,
/// voxel grid, outliers.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Filters {
    /// File coordinates: `[xmin, ymin, zmin, xmax, ymax, zmax]`.
    pub crop: Option<[f64; 6]>,
    pub drop_classes: Vec<u8>,
    pub voxel: Option<f64>,
    /// `[k, std_factor]`.
    pub outliers: Option<[f64; 2]>,
}

/// The scenario's filters.
pub fn filters(s: &Scenario) -> Filters {
    let p = &s.params;
    Filters { crop: p.crop, drop_classes: p.drop_classes.clone(), voxel: p.voxel, outliers: p.outliers }
}

impl Filters {
    pub fn is_empty(&self) -> bool {
        *self == Filters::default()
    }

    /// The filtered cloud; one with no point left is an error.
    pub fn apply(&self, cloud: &PointCloud) -> Result<PointCloud, SettingsError> {
        let mut c = match self.crop {
            Some(b) => {
                let lo = cloud.to_local(&Point::new(b[0], b[1], b[2]));
                let hi = cloud.to_local(&Point::new(b[3], b[4], b[5]));
                if !(lo.x < hi.x && lo.y < hi.y && lo.z < hi.z) {
                    return Err(SettingsError::Crop);
                }
                filters::crop(cloud, &Aabb::new(lo, hi))
            }
            None => cloud.clone(),
        };
        if !self.drop_classes.is_empty() {
            c = filters::drop_classes(&c, &self.drop_classes);
        }
        if let Some(v) = self.voxel {
            c = filters::voxel_downsample(&c, v)?;
        }
        if let Some([k, f]) = self.outliers
            && !c.is_empty()
        {
            let index = bto_core::world::KdIndex::build(&c.points)?;
            c = filters::remove_outliers(&c, &index, k as usize, f)?;
        }
        if c.is_empty() {
            return Err(SettingsError::NothingLeft);
        }
        Ok(c)
    }
}

/// Everything a collision scene is built from: two scenarios with equal
/// keys share a scene.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneKey {
    pub safe: Option<f64>,
    pub step: Option<f64>,
    /// The scenario's radius plus the vehicle's size and tracking margin.
    pub vehicle_radius: f64,
    pub headroom: f64,
    /// File z; a rover drives on the ground: none.
    pub ceiling: Option<f64>,
    pub obstacles: bto_core::scene::ObstacleChoice,
    pub resolution: Option<f64>,
    pub height_threshold: f64,
    pub filters: Filters,
    /// A rover's ground grid is built with the scene.
    pub ground: Option<GroundKey>,
}

/// What a rover's ground grid is built from: the rover's dimensions and
/// limits that shape it, and the margin its blocked cells are widened by.
#[derive(Debug, Clone, PartialEq)]
pub struct GroundKey {
    rover: RoverParams,
    margin: f64,
}

impl GroundKey {
    pub fn of(s: &Scenario) -> Option<Self> {
        let r = &s.vehicle.rover;
        (s.vehicle.kind == VehicleKind::Rover).then(|| GroundKey {
            rover: RoverParams {
                width: r.width,
                height: r.height,
                wheel_radius: r.wheel_radius,
                wheelbase: r.wheelbase,
                max_slope_deg: r.max_slope_deg,
                max_stop_slope_deg: r.max_stop_slope_deg,
                step_height: r.step_height,
                max_gap: r.max_gap,
                ..RoverParams::default()
            },
            margin: bto_core::vehicle::ROVER_TRACKING_MARGIN + s.params.vehicle_radius,
        })
    }

    pub fn build(&self, scene: &Scene, cloud: &PointCloud) -> Result<GroundGrid, bto_core::world::ground::GroundError> {
        ground_plan::ground_grid(cloud, scene, &self.rover, self.margin)
    }
}

/// What the scenario's scene is built from.
pub fn scene_key(s: &Scenario) -> SceneKey {
    let p = &s.params;
    SceneKey {
        safe: p.safe_distance,
        step: p.step,
        vehicle_radius: s.planning_radius(),
        headroom: p.headroom,
        ceiling: if s.vehicle.kind == VehicleKind::Rover { None } else { p.max_altitude },
        obstacles: p.obstacles,
        resolution: p.solid_resolution,
        height_threshold: p.height_threshold,
        filters: filters(s),
        ground: GroundKey::of(s),
    }
}

impl SceneKey {
    /// The scene options on `cloud` (the ceiling in its local frame).
    pub fn options(&self, cloud: &PointCloud) -> SceneOptions {
        SceneOptions {
            safe: self.safe,
            step: self.step,
            vehicle_radius: self.vehicle_radius,
            headroom: self.headroom,
            max_z: self.ceiling.map(|z| cloud.z_to_local(z)),
            obstacles: self.obstacles,
            resolution: self.resolution,
            height_threshold: self.height_threshold,
            ..SceneOptions::default()
        }
    }
}

/// The collision scene's options for the scenario on `cloud`.
pub fn scene_options(s: &Scenario, cloud: &PointCloud) -> SceneOptions {
    scene_key(s).options(cloud)
}

/// Do two scenarios need different scenes?
pub fn scene_settings_differ(a: &Scenario, b: &Scenario) -> bool {
    scene_key(a) != scene_key(b)
}

/// The rover's ground grid in a scene (its tracking margin and the
/// scenario's vehicle radius keep it off obstacles).
pub fn ground_grid(
    s: &Scenario,
    scene: &Scene,
    cloud: &PointCloud,
) -> Result<GroundGrid, bto_core::world::ground::GroundError> {
    match GroundKey::of(s) {
        Some(key) => key.build(scene, cloud),
        None => ground_plan::ground_grid(cloud, scene, &s.vehicle.rover, bto_core::vehicle::ROVER_TRACKING_MARGIN),
    }
}

/// Run `stream`'s vehicle: the scenario's, with each `[vary]` parameter
/// drawn (truncated to positive values), and what was drawn.
pub fn varied_vehicle(
    s: &Scenario,
    seed: u64,
    stream: u64,
) -> Result<(super::scenario::VehicleConfig, std::collections::BTreeMap<String, f64>), VaryError> {
    let mut v = s.vehicle.clone();
    let mut drawn = std::collections::BTreeMap::new();
    let mut rng = bto_core::vehicle::vary::rng(seed, stream);
    for (key, d) in &s.vary {
        let x = d.draw_positive(&mut rng).ok_or_else(|| VaryError::NoPositiveDraw(key.clone()))?;
        let (q, r) = (&mut v.quadrotor, &mut v.rover);
        match key.as_str() {
            "quadrotor.mass" => q.mass = x,
            "quadrotor.k_thrust" => q.k_thrust = x,
            "quadrotor.motor_tau_up" => q.motor_tau_up = x,
            "quadrotor.motor_tau_down" => q.motor_tau_down = x,
            "quadrotor.inertia_scale" => q.inertia = q.inertia.map(|j| j * x),
            "quadrotor.drag_scale" => q.drag = q.drag.map(|c| c * x),
            "rover.mass" => r.mass = x,
            "rover.friction_slip" => r.friction_slip = x,
            "rover.max_engine_force" => r.max_engine_force = x,
            "rover.suspension_stiffness" => r.suspension_stiffness = x,
            other => return Err(VaryError::Unknown(other.to_string())),
        }
        drawn.insert(key.clone(), x);
    }
    v.quadrotor.validate().map_err(|error| VaryError::Drawn { table: "vehicle.quadrotor", error })?;
    v.rover.validate().map_err(|error| VaryError::Drawn { table: "vehicle.rover", error })?;
    Ok((v, drawn))
}

/// A run's `[vary]` draw that cannot be flown.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum VaryError {
    #[error("vary.\"{0}\": no positive draw in 100 tries")]
    NoPositiveDraw(String),
    #[error("vary: unknown parameter \"{0}\"")]
    Unknown(String),
    #[error("vary: the drawn {table}.{error}")]
    Drawn { table: &'static str, error: bto_core::vehicle::ParamError },
}

/// The wall-clock budget of the core planner (`None`: unlimited).
pub fn time_budget(s: &Scenario) -> Option<std::time::Duration> {
    let t = s.params.time_limit;
    // A budget too long for a Duration is no budget.
    (t.is_finite() && t > 0.0).then(|| std::time::Duration::try_from_secs_f64(t).ok()).flatten()
}

/// The pipeline parameters of the scenario for a kind of run. The core
/// validates them when it runs.
pub fn pipeline_params(s: &Scenario, kind: RunKind<'_>) -> Result<PipelineParams, SettingsError> {
    let p = &s.params;
    let (step, default_spacing) = match kind {
        RunKind::Map2d => (p.step.unwrap_or(MAP2D_STEP), SmoothParams::default().sample_spacing),
        RunKind::Flyer(scene) => (p.step.unwrap_or(scene.step), scene.pipeline_params().smooth.sample_spacing),
        RunKind::Rover(scene, grid) => {
            let d = ground_plan::ground_params(grid, p.step.unwrap_or(scene.step));
            (d.plan.step, d.smooth.sample_spacing)
        }
    };
    let spacing = p.spline_spacing.unwrap_or(default_spacing);
    if !(spacing.is_finite() && spacing > 0.0) {
        return Err(SettingsError::NotPositive { what: "the spline spacing", value: spacing });
    }
    let planner: PlannerKind = s.planner.into();
    let plan = PlanParams {
        step,
        threshold: p.threshold.unwrap_or(step / 2.0),
        max_iters: p.max_iters,
        random_prob: p.random_prob,
        goal_bias: p.goal_bias,
        ..PlanParams::for_step(step)
    };
    let anytime = anytime(p, planner);
    Ok(PipelineParams {
        planner,
        plan,
        optimize: planner == PlannerKind::Bto || p.optimize_baselines,
        upsample_iters: p.upsample_iters,
        upsample_local: !p.upsample_uniform,
        smooth: SmoothParams { sample_spacing: spacing, ..SmoothParams::default() },
        trim_key_points: p.trim_key_points,
        seed: p.seed,
        anytime,
    })
}

/// The scenario's `[[obstacles]]` in the cloud's local frame (sizes and
/// speeds are metres already; positions convert from file coordinates).
pub fn obstacle_shapes(s: &Scenario, cloud: &PointCloud) -> Vec<bto_core::world::MovingShape> {
    use super::scenario::ObstacleShape;
    use bto_core::world::{Motion, MovingShape, Shape};
    let local = |p: &[f64; 3]| cloud.to_local(&Point::new(p[0], p[1], p[2]));
    s.obstacles
        .iter()
        .enumerate()
        .map(|(i, o)| {
            let center = local(&o.center);
            let z = &o.size;
            let shape = match o.shape {
                ObstacleShape::Box => Shape::Box {
                    center,
                    half: Point::new(z[0] / 2.0, z[1] / 2.0, z[2] / 2.0),
                    yaw: o.yaw_deg.to_radians(),
                },
                ObstacleShape::Cylinder => Shape::Cylinder { center, radius: z[0], half_height: z[1] / 2.0 },
                ObstacleShape::Sphere => Shape::Sphere { center, radius: z[0] },
            };
            let motion = match (&o.velocity, o.waypoints.is_empty()) {
                (Some(v), _) => Motion::Velocity { velocity: Point::new(v[0], v[1], v[2]), start: o.start_time_s },
                (None, false) => Motion::Path {
                    points: std::iter::once(center).chain(o.waypoints.iter().map(local)).collect(),
                    speed: o.speed.unwrap_or(1.0),
                    looped: o.looped,
                    start: o.start_time_s,
                },
                (None, true) => Motion::Still,
            };
            MovingShape { name: o.label(i), shape, motion, known: o.known }
        })
        .collect()
}

/// The scenario's `[sensor]` with every field resolved (none: no sensor).
pub fn sensor(s: &Scenario) -> Result<Option<bto_core::vehicle::lidar::SensorParams>, SettingError> {
    s.sensor.as_ref().map(|c| c.resolve().map_err(SettingError::Sensor)).transpose()
}

/// The known obstacles (where they stand at time 0) as a collision world
/// at the scene's safe distance, to add to its world; none without any.
pub fn known_obstacles(s: &Scenario, scene: &Scene, cloud: &PointCloud) -> Option<bto_core::world::ShapeWorld> {
    let shapes: Vec<_> = obstacle_shapes(s, cloud).into_iter().filter(|o| o.known).map(|o| o.at(0.0)).collect();
    (!shapes.is_empty()).then(|| {
        bto_core::world::ShapeWorld::new(
            shapes,
            scene.world.safe_distance(),
            bto_core::CollisionWorld::bounds(&scene.world),
        )
    })
}

/// A rover's ground grid with the known obstacles blocked as well.
pub fn ground_with_known(s: &Scenario, grid: &GroundGrid, cloud: &PointCloud) -> Option<GroundGrid> {
    let cells: Vec<usize> =
        obstacle_shapes(s, cloud).iter().filter(|o| o.known).flat_map(|o| grid.shape_cells(&o.at(0.0))).collect();
    (!cells.is_empty()).then(|| grid.with_obstacles(cells))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mission::scenario::PlannerChoice;

    fn map2d() -> Scenario {
        let mut s = Scenario::default_delft();
        s.cloud = "maps2d/map1.bmp".into();
        s.vehicle.kind = VehicleKind::None;
        s.params.max_altitude = None;
        (s.start, s.goal) = ([10.0, 10.0, 0.0], [100.0, 100.0, 0.0]);
        s
    }

    #[test]
    fn the_anytime_mode_reaches_bto_rrt_only_and_validate_refuses_it_for_others() {
        let mut s = map2d();
        s.params.anytime = true;
        s.params.anytime_iters = Some(7);
        let p = pipeline_params(&s, RunKind::Map2d).unwrap();
        let a = p.anytime.expect("BTO-RRT gets its anytime settings");
        assert_eq!((a.extra_iters, a.restarts), (7, AnytimeParams::default().restarts));
        s.planner = PlannerChoice::RrtStar;
        assert_eq!(pipeline_params(&s, RunKind::Map2d).unwrap().anytime, None);
        assert!(matches!(s.validate(), Err(SettingError::AnytimeNotBto(PlannerKind::RrtStar))));
        s.params.anytime = false;
        assert!(matches!(s.validate(), Err(SettingError::AnytimeNotBto(_))), "a tuning key alone asks for it too");
        s.params.anytime_iters = None;
        assert!(s.validate().is_ok(), "{:?}", s.validate());
    }

    #[test]
    fn rrt_star_has_its_smaller_default_budget_and_the_others_keep_theirs() {
        assert_eq!(default_max_iters(PlannerKind::RrtStar, 20_000), RRT_STAR_MAX_ITERS);
        for k in [PlannerKind::Bto, PlannerKind::Rrt, PlannerKind::Birrt, PlannerKind::RrtConnect] {
            assert_eq!(default_max_iters(k, 123), 123);
        }
    }

    #[test]
    fn a_map_plans_with_the_papers_step_and_half_of_it_as_threshold() {
        let mut s = map2d();
        s.params.step = None;
        s.params.threshold = None;
        let p = pipeline_params(&s, RunKind::Map2d).unwrap();
        assert_eq!((p.plan.step, p.plan.threshold), (MAP2D_STEP, MAP2D_STEP / 2.0));
        assert_eq!(p.seed, s.params.seed);
        assert!(p.optimize, "BTO-RRT always optimises");
        s.planner = PlannerChoice::Rrt;
        assert!(!pipeline_params(&s, RunKind::Map2d).unwrap().optimize);
        s.params.spline_spacing = Some(-1.0);
        assert!(matches!(pipeline_params(&s, RunKind::Map2d), Err(SettingsError::NotPositive { .. })));
    }

    #[test]
    fn each_replan_has_its_own_seed_the_replan_budget_and_no_anytime_search() {
        let mut s = map2d();
        s.params.anytime = true;
        let mission = pipeline_params(&s, RunKind::Map2d).unwrap();
        let replan = ReplanParams { max_iters: 321, ..ReplanParams::default() };
        let (a, b) = (replan_params(&mission, &replan, 0), replan_params(&mission, &replan, 1));
        assert_eq!((a.plan.max_iters, a.anytime), (321, None));
        assert!(a.seed != mission.seed && a.seed != b.seed);
        assert_eq!(replan_params(&mission, &replan, 1).seed, b.seed, "deterministic");
        assert_eq!(a.plan.step, mission.plan.step);
    }

    #[test]
    fn only_a_quadrotor_meets_the_wind_and_sees_an_estimate() {
        let mut s = Scenario::default_delft();
        s.wind = Some(WindParams::default());
        s.estimation = Some(EstimationParams::default());
        s.vehicle.kind = VehicleKind::Quadrotor;
        assert!(wind(&s).is_some() && estimation(&s).is_some());
        s.vehicle.kind = VehicleKind::Rover;
        assert!(wind(&s).is_none() && estimation(&s).is_none());
    }

    #[test]
    fn a_crop_upside_down_and_units_that_do_not_exist_are_refused() {
        let mut s = Scenario::default_delft();
        s.units = Some("furlongs".into());
        assert!(matches!(units(&s), Err(SettingsError::Units(_))));
        s.units = None;
        assert_eq!(units(&s).unwrap(), UnitsOverride::default());
        let xyz = [[0.0, 0.0, 0.0], [1.0, 1.0, 1.0]].into_iter();
        let cloud = PointCloud::from_file_coords("two", xyz, 2, Default::default()).unwrap();
        s.params.crop = Some([1.0, 1.0, 1.0, 0.0, 0.0, 0.0]);
        assert!(matches!(filters(&s).apply(&cloud), Err(SettingsError::Crop)));
        s.params.crop = Some([5.0, 5.0, 5.0, 6.0, 6.0, 6.0]);
        assert!(matches!(filters(&s).apply(&cloud), Err(SettingsError::NothingLeft)));
    }
}
