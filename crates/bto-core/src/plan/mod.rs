//! Sampling-based planners: BTO-RRT and the baselines it is compared with.
//!
//! All planners share [`PlanParams`], the [`Tree`] type, the [`Control`]
//! (cancel flag, time budget, progress) and the [`CollisionWorld`] they plan
//! in. Every random draw comes from the RNG the caller passes in.

mod birrt;
mod bto;
mod connect;
mod rrt;
mod rrt_star;
mod search;
mod tree;

pub use search::{Control, PlanError, PlanOutput, PlanParams, PlannerKind, Progress, StopReason, validate_query};
pub use tree::{NearestCache, Tree};

use rand::Rng;

use crate::geom::Point;
use crate::world::CollisionWorld;
use search::Search;

/// Run the chosen planner. Start and goal are validated first.
pub fn plan<W: CollisionWorld + ?Sized, R: Rng + ?Sized>(
    kind: PlannerKind,
    world: &W,
    start: Point,
    goal: Point,
    params: &PlanParams,
    rng: &mut R,
    control: &Control<'_>,
) -> Result<PlanOutput, PlanError> {
    validate_query(world, &start, &goal, params)?;
    if kind == PlannerKind::Bto && params.threshold > params.step {
        return Err(PlanError::BadParam(format!(
            "threshold {} is larger than the step {}: BTO-RRT keeps new nodes at least a threshold from \
             the tree, so a step that short can never add one (use a threshold of at most the step)",
            params.threshold, params.step
        )));
    }
    let search = Search { world, start, goal, params, rng, control };
    let mut out = match kind {
        PlannerKind::Bto => bto::plan(search),
        PlannerKind::Rrt => rrt::plan(search),
        PlannerKind::Birrt => birrt::plan(search),
        PlannerKind::RrtConnect => connect::plan(search),
        PlannerKind::RrtStar => rrt_star::plan(search),
    };
    if let Some(path) = out.path.as_mut() {
        crate::geom::dedup_path(path, 1e-9);
        // Endpoints are exact by construction; make sure of it.
        debug_assert_eq!(path.first(), Some(&start));
        debug_assert_eq!(path.last(), Some(&goal));
    }
    Ok(out)
}
