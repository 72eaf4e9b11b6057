//! Planning a scenario: on a 2D map's grid, in a cloud's scene in the air,
//! or for a rover on its drivable ground. The command line, the app, the
//! headless runner and the tests all plan through [`plan_scenario`].

use std::sync::Arc;

use bto_core::cloud::PointCloud;
use bto_core::scene::Scene;
use bto_core::vehicle::{VehicleKind, ground_plan};
use bto_core::world::GroundGrid;
use bto_core::{Control, GridWorld, Pipeline, PipelineResult, Point};

use super::export;
use super::scenario::Scenario;
use super::settings::{self, RunKind};

/// Which part of the scenario a refused plan points at, so the panel can
/// show the error at that field.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FailureKind {
    /// The start: inside an obstacle or the safe distance, outside the
    /// cloud, above the ceiling, off the ground (rover).
    Start,
    Goal,
    /// A parameter (step, threshold, iterations…).
    Setting,
    /// The vehicle's ground grid could not be built.
    Ground,
    /// The mission file to fly cannot be read or placed in the cloud.
    Mission,
    /// Start and goal lie in different drivable components (a rover): no
    /// path can exist.
    Unreachable,
}

/// A plan that was refused before or while searching.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanFailure {
    pub kind: FailureKind,
    pub message: String,
}

impl std::fmt::Display for PlanFailure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.message)
    }
}

impl PlanFailure {
    fn setting(e: &settings::SettingsError) -> Self {
        Self { kind: FailureKind::Setting, message: e.to_string() }
    }

    fn kind_of_pipeline(e: &bto_core::PipelineError) -> FailureKind {
        use bto_core::{PipelineError, PlanError};
        match e {
            PipelineError::Plan(PlanError::BadStart { .. }) => FailureKind::Start,
            PipelineError::Plan(PlanError::BadGoal { .. }) => FailureKind::Goal,
            _ => FailureKind::Setting,
        }
    }

    fn kind_of_ground(e: &ground_plan::GroundPlanError) -> FailureKind {
        use ground_plan::GroundPlanError as G;
        match e {
            G::OffGround { which, .. } | G::NotDrivable { which, .. } => match which {
                ground_plan::End::Start => FailureKind::Start,
                ground_plan::End::Goal => FailureKind::Goal,
            },
            G::Grid(_) => FailureKind::Ground,
            G::Unreachable { .. } => FailureKind::Unreachable,
            G::Plan(p) => Self::kind_of_pipeline(p),
        }
    }
}

/// Plan a 2D map's scenario on its grid (pixels).
pub fn plan_on_map(scenario: &Scenario, grid: &GridWorld, control: &Control<'_>) -> Result<Planned, PlanFailure> {
    let params = settings::pipeline_params(scenario, RunKind::Map2d).map_err(|e| PlanFailure::setting(&e))?;
    let result = Pipeline::run(grid, scenario.start_point(), scenario.goal_point(), &params, control)
        .map_err(|e| PlanFailure { kind: PlanFailure::kind_of_pipeline(&e), message: e.to_string() })?;
    Ok(Planned::new(result, params))
}

/// What planning a scenario gave: the result, the parameters it ran with,
/// and a rover's ground grid (it planned on it).
pub struct Planned {
    pub result: PipelineResult,
    pub params: bto_core::PipelineParams,
    pub ground: Option<Arc<GroundGrid>>,
    /// A mission file's speed per segment of the smoothed stage, m/s
    /// (flown instead of the trajectory's; NaN: the trajectory's).
    pub speeds: Option<Vec<f64>>,
    /// Start and goal as planned (local frame), when they differ from the
    /// scenario's: a rover's moved onto the drivable ground.
    pub ends: Option<[Point; 2]>,
    /// What the user should know (a moved start or goal), in file coordinates.
    pub notes: Vec<String>,
}

impl Planned {
    fn new(result: PipelineResult, params: bto_core::PipelineParams) -> Self {
        Planned { result, params, ground: None, speeds: None, ends: None, notes: Vec::new() }
    }
}

/// Plan a scenario: on a 2D map's grid when `grid` is given, else in its
/// scene in the air, or for a rover on its ground grid (`ground`, built
/// with the scene, or built here). Errors name points in file coordinates.
pub fn plan_scenario(
    scenario: &Scenario,
    scene: &Scene,
    cloud: &PointCloud,
    grid: Option<&GridWorld>,
    ground: Option<Arc<GroundGrid>>,
    control: &Control<'_>,
) -> Result<Planned, PlanFailure> {
    if let Some(grid) = grid {
        return plan_on_map(scenario, grid, control);
    }
    if let Some(file) = &scenario.mission {
        return fly_mission(scenario, file, scene, cloud);
    }
    if scenario.vehicle.kind == VehicleKind::Rover {
        let grid = match ground {
            Some(g) => g,
            None => Arc::new(
                settings::ground_grid(scenario, scene, cloud)
                    .map_err(|e| PlanFailure { kind: FailureKind::Ground, message: e.to_string() })?,
            ),
        };
        return plan_rover(scenario, scene, cloud, grid, control);
    }
    let start = cloud.to_local(&scenario.start_point());
    let goal = cloud.to_local(&scenario.goal_point());
    let to_file = |p: &Point| cloud.to_file(p);
    let params = settings::pipeline_params(scenario, RunKind::Flyer(scene)).map_err(|e| PlanFailure::setting(&e))?;
    let known = settings::known_obstacles(scenario, scene, cloud);
    let result = match &known {
        Some(k) => Pipeline::run(&bto_core::world::Union(&scene.world, k), start, goal, &params, control),
        None => Pipeline::run(&scene.world, start, goal, &params, control),
    }
    .map_err(|e| PlanFailure { kind: PlanFailure::kind_of_pipeline(&e), message: e.map_points(to_file).to_string() })?;
    Ok(Planned::new(result, params))
}

/// Why a rover's search that ran out of iterations should be given more:
/// start and goal lie in one drivable component, so a path exists.
pub fn rover_budget_hint(ground: Option<&GroundGrid>, result: &PipelineResult) -> Option<String> {
    let (g, raw) = (ground?, result.plan.start_tree.nodes.first()?);
    let goal = result.plan.goal_tree.nodes.first()?;
    (result.plan.stop == bto_core::StopReason::IterationBudget && g.connected(raw, goal)).then(|| {
        format!(
            "start and goal lie in one drivable component, so a path exists, but {} iterations did not find it (the route winds): raise params.max_iters (--max-iters)",
            result.plan.iterations
        )
    })
}

/// A rover's plan on a ground grid already built (from
/// [`settings::ground_grid`]).
pub fn plan_rover(
    scenario: &Scenario,
    scene: &Scene,
    cloud: &PointCloud,
    grid: Arc<GroundGrid>,
    control: &Control<'_>,
) -> Result<Planned, PlanFailure> {
    let grid = settings::ground_with_known(scenario, &grid, cloud).map_or(grid, Arc::new);
    let start = cloud.to_local(&scenario.start_point());
    let goal = cloud.to_local(&scenario.goal_point());
    let params =
        settings::pipeline_params(scenario, RunKind::Rover(scene, &grid)).map_err(|e| PlanFailure::setting(&e))?;
    let to_file = |p: &Point| cloud.to_file(p);
    let refused = |e: ground_plan::GroundPlanError| PlanFailure {
        kind: PlanFailure::kind_of_ground(&e),
        message: e.map_points(to_file).to_string(),
    };
    let ([start, goal], snaps) =
        ground_plan::place_on_ground(&grid, start, goal, scenario.vehicle.rover.length).map_err(refused)?;
    let result = ground_plan::plan_on_ground(&grid, start, goal, &params, control).map_err(refused)?;
    let notes = snaps.iter().map(|s| s.describe(to_file)).collect();
    let ends = (!snaps.is_empty()).then_some([start, goal]);
    Ok(Planned { ground: Some(grid), ends, notes, ..Planned::new(result, params) })
}

/// A mission file flown as an autopilot flies it: the route (takeoff,
/// straight legs cut within each waypoint's acceptance radius, landing) is
/// the "smoothed" stage the vehicle follows, the waypoints the raw one.
fn fly_mission(
    scenario: &Scenario,
    file: &std::path::Path,
    scene: &Scene,
    cloud: &PointCloud,
) -> Result<Planned, PlanFailure> {
    use bto_core::{PlanOutput, PlannerKind, Stage, StageName, StopReason, Tree};
    let fail = |message: String| PlanFailure { kind: FailureKind::Mission, message };
    let m = export::read(file).map_err(|e| fail(e.to_string()))?;
    let geo = export::georef(scenario.crs.as_deref(), cloud).map_err(|e| fail(e.to_string()))?;
    let r = export::route(&m, &geo, cloud, scene).map_err(|e| fail(format!("{}: {e}", file.display())))?;
    let flown = bto_core::vehicle::waypoints::flown_route(&r.points, &r.acceptance);
    let stage = |name, points: Vec<Point>| {
        let length = points.windows(2).map(|w| (w[1] - w[0]).norm()).sum();
        Stage { name, points, length, time_ms: 0.0 }
    };
    let (start, goal) = (flown[0], *flown.last().expect("a route has two points"));
    let raw = std::iter::once(start).chain(r.waypoints.iter().copied()).chain(std::iter::once(goal)).collect();
    let result = PipelineResult {
        plan: PlanOutput {
            planner: PlannerKind::Bto,
            path: Some(flown.clone()),
            start_tree: Tree::new(start),
            goal_tree: Tree::new(goal),
            iterations: 0,
            stop: StopReason::Found,
        },
        stages: vec![stage(StageName::Raw, raw), stage(StageName::Smoothed, flown)],
        smoothed: None,
        smooth_error: None,
        total_time_ms: 0.0,
    };
    let params = settings::pipeline_params(scenario, RunKind::Flyer(scene)).map_err(|e| PlanFailure::setting(&e))?;
    Ok(Planned { speeds: Some(r.speeds[1..].to_vec()), ..Planned::new(result, params) })
}

/// Export a finished plan of `scenario` to `path` (the format from its
/// extension), with the scenario's `crs` and `[export]` settings.
pub fn export_plan(
    scenario: &Scenario,
    scene: &Scene,
    cloud: &PointCloud,
    result: &PipelineResult,
    ground: Option<&GroundGrid>,
    path: &std::path::Path,
) -> Result<export::ExportSummary, export::ExportError> {
    export::Format::of(path)?;
    let geo = export::georef(scenario.crs.as_deref(), cloud)?;
    let smoothed = result.stage(bto_core::StageName::Smoothed).ok_or(export::ExportError::NoPath)?;
    let p = export::Planned {
        kind: scenario.vehicle.kind,
        scene,
        cloud,
        ground,
        path: &smoothed.points,
        speed: scenario.limits().max_speed,
    };
    let (m, summary) = export::build(&p, &geo, &scenario.export)?;
    export::write(&m, path)?;
    Ok(summary)
}
