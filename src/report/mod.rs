//! JSON reports (the contract checked from outside): `plan --json` here,
//! a headless scenario's in [`scenario`].

pub mod campaign;
pub mod ground;
pub mod recording;
pub mod scenario;

use serde::Serialize;

/// A report that could not be written.
#[derive(Debug, thiserror::Error)]
#[error("cannot write {path}: {reason}")]
pub struct WriteError {
    pub path: String,
    pub reason: String,
}

use bto_core::{PipelineParams, PipelineResult, Point, StopReason};

#[derive(Debug, Serialize)]
pub struct PlanReport {
    pub success: bool,
    pub planner: String,
    pub seed: u64,
    pub stop: StopReason,
    pub iterations: usize,
    pub map: String,
    pub start: Vec<f64>,
    pub goal: Vec<f64>,
    pub stages: Vec<StageReport>,
    pub trees: TreesReport,
    pub total_time_ms: f64,
    pub params: ParamsReport,
    /// Set when the smoother failed (the earlier stages remain valid).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub smoothing_error: Option<String>,
    /// What was read of COPC clouds (a region or corridor read).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub copc_read: Option<CopcReadReport>,
    /// The units of the numbers above: lengths, speeds and parameters in
    /// metres, positions in the file's units (absent for 2D maps: pixels).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub units: Option<UnitsReport>,
    /// A rover's ground grid: drivable shares, blocked cells by reason.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ground: Option<ground::GroundReport>,
    /// Anything the user should know about how the result was obtained.
    pub notes: Vec<String>,
}

/// What the numbers of a report on a cloud are in.
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
pub struct UnitsReport {
    /// Lengths, distances, speeds (per second) and parameters: always "metre".
    pub lengths: String,
    /// Positions (start, goal, path points, collisions): the file's units.
    pub positions: PositionUnits,
}

/// The file's units: `metre`, `foot`, `us-foot` (or "<n> m"), and where
/// they came from: `geotiff-key`, `wkt`, `option`, `ply-comment` or `none`.
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
pub struct PositionUnits {
    pub horizontal: String,
    pub vertical: String,
    pub source: String,
}

impl UnitsReport {
    pub fn of(units: &bto_core::cloud::Units) -> Self {
        Self {
            lengths: "metre".into(),
            positions: PositionUnits {
                horizontal: units.horizontal.name(),
                vertical: units.vertical.name(),
                source: units.source.as_str().into(),
            },
        }
    }
}

/// What a read of part of a COPC cloud decoded.
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
pub struct CopcReadReport {
    /// x0,y0,x1,y1 in file coordinates (a corridor's bounding rectangle).
    pub region: [f64; 4],
    /// The corridor read, when it was one (file coordinates; the radius
    /// in file units).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub corridor: Option<CorridorReport>,
    pub points_total: u64,
    pub points_decoded: u64,
    pub points_in_region: u64,
    pub nodes_total: usize,
    pub nodes_read: usize,
}

#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
pub struct CorridorReport {
    pub from: [f64; 2],
    pub to: [f64; 2],
    pub radius: f64,
}

/// One line on a corridor widened because no path lay inside it.
pub fn widened_note(from: &bto_core::cloud::copc::Region, to: &bto_core::cloud::copc::Region) -> String {
    format!("no path inside the corridor {from}: widened to {to}")
}

/// One line on what a region read of COPC files decoded.
pub fn copc_note(s: &bto_core::cloud::copc::CopcStats, region: &bto_core::cloud::copc::Region) -> String {
    format!(
        "COPC: decoded {} of {} points ({:.1} %) in {} of {} octree nodes; {} lie in the region {region}",
        s.points_decoded,
        s.points_total,
        100.0 * s.decoded_fraction(),
        s.nodes_read,
        s.nodes_total,
        s.points_kept
    )
}

impl CopcReadReport {
    pub fn of(r: &bto_core::cloud::copc::Region, s: &bto_core::cloud::copc::CopcStats) -> Self {
        Self {
            region: [r.min[0], r.min[1], r.max[0], r.max[1]],
            corridor: r.corridor.map(|c| CorridorReport { from: c.a, to: c.b, radius: c.radius }),
            points_total: s.points_total,
            points_decoded: s.points_decoded,
            points_in_region: s.points_kept,
            nodes_total: s.nodes_total,
            nodes_read: s.nodes_read,
        }
    }
}

#[derive(Debug, Serialize)]
pub struct StageReport {
    pub name: &'static str,
    pub points: Vec<Vec<f64>>,
    pub length: f64,
    pub time_ms: f64,
}

#[derive(Debug, Serialize)]
pub struct TreesReport {
    pub start: TreeReport,
    pub goal: TreeReport,
}

#[derive(Debug, Serialize)]
pub struct TreeReport {
    pub nodes: usize,
}

#[derive(Debug, Serialize)]
pub struct ParamsReport {
    pub step: f64,
    pub threshold: f64,
    pub upsample_iters: usize,
    pub max_iters: usize,
    pub random_prob: f64,
    pub goal_bias: f64,
    pub spline_spacing: f64,
    pub optimize: bool,
    /// `true`: the paper's uniform up-sample pairs only.
    pub upsample_uniform: bool,
    /// BTO-RRT's anytime settings; `null` for the first-join search.
    pub anytime: Option<bto_core::AnytimeParams>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub safe_distance: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub obstacles: Option<String>,
}

/// Converts planning-frame points into the user's coordinates.
pub trait UserFrame {
    fn to_user(&self, p: &Point) -> Vec<f64>;
}

/// 2D maps: pixels, `[x, y]`.
pub struct Pixels;

impl UserFrame for Pixels {
    fn to_user(&self, p: &Point) -> Vec<f64> {
        vec![p.x, p.y]
    }
}

impl PlanReport {
    pub fn new(
        map: &str,
        start: &Point,
        goal: &Point,
        params: &PipelineParams,
        result: &PipelineResult,
        frame: &dyn UserFrame,
    ) -> Self {
        let stages = result
            .stages
            .iter()
            .map(|s| StageReport {
                name: s.name.as_str(),
                points: s.points.iter().map(|p| frame.to_user(p)).collect(),
                length: s.length,
                time_ms: s.time_ms,
            })
            .collect();
        PlanReport {
            success: result.success(),
            planner: params.planner.name().to_string(),
            seed: params.seed,
            stop: result.plan.stop,
            iterations: result.plan.iterations,
            map: map.to_string(),
            start: frame.to_user(start),
            goal: frame.to_user(goal),
            stages,
            trees: TreesReport {
                start: TreeReport { nodes: result.plan.start_tree.len() },
                goal: TreeReport { nodes: result.plan.goal_tree.len() },
            },
            total_time_ms: result.total_time_ms,
            params: ParamsReport {
                step: params.plan.step,
                threshold: params.plan.threshold,
                upsample_iters: params.upsample_iters,
                max_iters: params.plan.max_iters,
                random_prob: params.plan.random_prob,
                goal_bias: params.plan.goal_bias,
                spline_spacing: params.smooth.sample_spacing,
                optimize: params.optimize,
                upsample_uniform: !params.upsample_local,
                anytime: params.anytime,
                safe_distance: None,
                obstacles: None,
            },
            smoothing_error: result.smooth_error.as_ref().map(|e| e.to_string()),
            copc_read: None,
            units: None,
            ground: None,
            notes: Vec::new(),
        }
    }

    pub fn write(&self, path: &std::path::Path) -> Result<(), WriteError> {
        let fail = |reason: String| WriteError { path: path.display().to_string(), reason };
        let text = serde_json::to_string_pretty(self).map_err(|e| fail(e.to_string()))?;
        std::fs::write(path, text).map_err(|e| fail(e.to_string()))
    }
}
