//! Planning for a ground rover: on the drivable-ground grid, in the plane,
//! with the same BTO-RRT and three optimisation steps, then lifted onto the
//! terrain.

use crate::cloud::PointCloud;
use crate::geom::Point;
use crate::pipeline::{Pipeline, PipelineError, PipelineParams, PipelineResult};
use crate::plan::Control;
use crate::scene::Scene;
use crate::world::ground::{GroundError, GroundGrid, GroundParams};

use super::rover::RoverParams;

/// A rover's start or goal may lie this far above or below the terrain, m.
pub const GROUND_Z_TOLERANCE: f64 = 2.0;

/// Which end of a mission.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum End {
    Start,
    Goal,
}

impl std::fmt::Display for End {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            End::Start => "start",
            End::Goal => "goal",
        })
    }
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GroundPlanError {
    #[error(transparent)]
    Grid(#[from] GroundError),
    #[error(
        "the rover's {which} must lie on the ground: its z is {z:.2} but the terrain there is at {ground:.2} (at most {GROUND_Z_TOLERANCE} m apart)"
    )]
    OffGround { which: End, z: f64, ground: f64 },
    #[error("the rover's {which} {reason}{}", nearest.map_or(String::new(), |q| format!("; the nearest drivable point is ({:.2}, {:.2}, {:.2})", q.x, q.y, q.z)))]
    NotDrivable { which: End, reason: crate::world::Invalid, nearest: Option<Point> },
    /// Start and goal lie in different drivable components: no path exists.
    #[error(
        "the goal cannot be reached on the ground from the start: {separated_by} lies between them; the nearest reachable point to the goal is ({:.2}, {:.2}, {:.2})",
        nearest.x, nearest.y, nearest.z
    )]
    Unreachable { separated_by: crate::world::ground::Separation, nearest: Point },
    #[error(transparent)]
    Plan(#[from] PipelineError),
}

impl GroundPlanError {
    /// Shift the coordinates it names (local → file).
    pub fn map_points(self, f: impl Fn(&Point) -> Point) -> Self {
        match self {
            GroundPlanError::OffGround { which, z, ground } => {
                let (a, b) = (f(&Point::new(0.0, 0.0, z)), f(&Point::new(0.0, 0.0, ground)));
                GroundPlanError::OffGround { which, z: a.z, ground: b.z }
            }
            GroundPlanError::Unreachable { separated_by, nearest } => {
                GroundPlanError::Unreachable { separated_by, nearest: f(&nearest) }
            }
            GroundPlanError::NotDrivable { which, reason, nearest } => {
                GroundPlanError::NotDrivable { which, reason, nearest: nearest.map(|q| f(&q)) }
            }
            GroundPlanError::Plan(p) => GroundPlanError::Plan(p.map_points(f)),
            other => other,
        }
    }
}

/// The ground grid for a rover in a scene (see [`rover_ground_params`]).
pub fn ground_grid(
    cloud: &PointCloud,
    scene: &Scene,
    rover: &RoverParams,
    margin: f64,
) -> Result<GroundGrid, GroundError> {
    GroundGrid::build(cloud, &scene.surface, &rover_ground_params(cloud, rover, margin))
}

/// The ground-grid settings for a rover on a cloud: cells of a quarter
/// metre (at most 4 M cells); obstacles and kerbs above the step it
/// climbs; slope and roughness over its footprint; blocked cells widened by
/// its half-width plus `margin`.
pub fn rover_ground_params(cloud: &PointCloud, rover: &RoverParams, margin: f64) -> GroundParams {
    let b = cloud.local_bounds();
    let area = (b.max[0] - b.min[0]).max(1.0) * (b.max[1] - b.min[1]).max(1.0);
    GroundParams {
        cell: 0.25f64.max((area / 4.0e6).sqrt()),
        step_height: rover.climb_height(),
        vehicle_height: rover.height,
        max_slope_deg: rover.max_slope_deg,
        inflate: rover.half_width() + margin,
        max_gap: rover.max_gap,
        footprint: rover.footprint(),
        stop_slope_deg: rover.max_stop_slope_deg,
    }
}

/// Pipeline parameters for the ground: the scene's step (at least four
/// cells), spline samples half a cell apart.
pub fn ground_params(grid: &GroundGrid, scene_step: f64) -> PipelineParams {
    let step = scene_step.max(4.0 * grid.cell);
    PipelineParams {
        plan: crate::plan::PlanParams::for_step(step),
        smooth: crate::smooth::SmoothParams { sample_spacing: grid.cell / 2.0, ..Default::default() },
        ..Default::default()
    }
}

/// A start or goal a little off the drivable ground, moved onto it.
#[derive(Debug, Clone, PartialEq)]
pub struct Snap {
    pub which: End,
    pub from: Point,
    pub to: Point,
    /// Why `from` could not be used.
    pub why: crate::world::Invalid,
}

impl Snap {
    pub fn distance(&self) -> f64 {
        (self.to.xy() - self.from.xy()).norm()
    }

    /// "the rover's goal … is within the rover's half-width of …: moved
    /// 0.33 m to (…)", with
    /// the points mapped by `f` (local → file).
    pub fn describe(&self, f: impl Fn(&Point) -> Point) -> String {
        let (a, b) = (f(&self.from), f(&self.to));
        format!(
            "the rover's {} ({:.2}, {:.2}) {}: moved {:.2} m to the nearest drivable point ({:.2}, {:.2}, {:.2})",
            self.which,
            a.x,
            a.y,
            self.why,
            self.distance(),
            b.x,
            b.y,
            b.z
        )
    }
}

/// Put `start` and `goal` (local frame) on the drivable ground: one that
/// lies on it stays; one off it by at most `snap_radius` (the rover's
/// length) moves to the nearest drivable cell centre — the goal's in the
/// start's component when there is one that near; one farther off is
/// refused with the nearest drivable point. Each point ends on the terrain.
pub fn place_on_ground(
    grid: &GroundGrid,
    start: Point,
    goal: Point,
    snap_radius: f64,
) -> Result<([Point; 2], Vec<Snap>), GroundPlanError> {
    let mut snaps = Vec::new();
    let mut placed = [start, goal];
    for (k, which) in [End::Start, End::Goal].into_iter().enumerate() {
        let p = placed[k];
        let ground = grid.ground_at(p.x, p.y);
        let off = (p.z - ground).abs();
        if off.is_nan() || off > GROUND_Z_TOLERANCE {
            return Err(GroundPlanError::OffGround { which, z: p.z, ground });
        }
        // The goal is where the rover comes to rest: on ground it can stop on.
        let stop = |q: &Point| match which {
            End::Goal => grid.why_not_stoppable(q),
            End::Start => None,
        };
        let Some(why) = grid.why_blocked(&p).or_else(|| stop(&p)) else { continue };
        let near = match which {
            End::Goal => grid
                .nearest_stop(&p, snap_radius, grid.component_at(&placed[0]))
                .or_else(|| grid.nearest_stop(&p, snap_radius, None)),
            End::Start => grid.nearest_drivable(&p, snap_radius),
        };
        match near {
            Some(to) if !why.is_outside() => {
                snaps.push(Snap { which, from: p, to, why: why.clone() });
                placed[k] = to;
            }
            _ => {
                let nearest = match which {
                    End::Goal => grid.nearest_stop(&p, 25.0, None),
                    End::Start => grid.nearest_drivable(&p, 25.0),
                };
                return Err(GroundPlanError::NotDrivable { which, reason: why, nearest });
            }
        }
    }
    Ok((placed, snaps))
}

/// Plan from `start` to `goal` (local frame, z on the terrain) and lift
/// every stage and both trees onto the terrain.
pub fn plan_on_ground(
    grid: &GroundGrid,
    start: Point,
    goal: Point,
    params: &PipelineParams,
    control: &Control<'_>,
) -> Result<PipelineResult, GroundPlanError> {
    for (which, p) in [(End::Start, start), (End::Goal, goal)] {
        let ground = grid.ground_at(p.x, p.y);
        let off = (p.z - ground).abs();
        if off.is_nan() || off > GROUND_Z_TOLERANCE {
            return Err(GroundPlanError::OffGround { which, z: p.z, ground });
        }
    }
    for (which, p) in [(End::Start, start), (End::Goal, goal)] {
        if let Some(reason) = grid.why_blocked(&p) {
            return Err(GroundPlanError::NotDrivable { which, reason, nearest: grid.nearest_drivable(&p, 25.0) });
        }
    }
    if let Some(reason) = grid.why_not_stoppable(&goal) {
        return Err(GroundPlanError::NotDrivable {
            which: End::Goal,
            reason,
            nearest: grid.nearest_stop(&goal, 25.0, None),
        });
    }
    // Know before searching: start and goal in different components.
    if !grid.connected(&start, &goal) {
        let nearest = grid.nearest_reachable(&start, &goal).unwrap_or(start);
        return Err(GroundPlanError::Unreachable { separated_by: grid.separation(&start, &goal), nearest });
    }
    let flat = |p: Point| Point::new(p.x, p.y, 0.0);
    let mut r = Pipeline::run(grid, flat(start), flat(goal), params, control)?;
    for s in &mut r.stages {
        s.points = grid.lift(&s.points);
        s.length = crate::geom::path_length(&s.points);
    }
    if let Some(path) = &mut r.plan.path {
        *path = grid.lift(path);
    }
    for t in [&mut r.plan.start_tree, &mut r.plan.goal_tree] {
        t.nodes = grid.lift(&t.nodes);
    }
    if let Some(s) = &mut r.smoothed {
        s.samples = grid.lift(&s.samples);
        s.key_points = grid.lift(&s.key_points);
    }
    Ok(r)
}
