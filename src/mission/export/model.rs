//! The mission, format-neutral: its items, the export's settings, errors.

use serde::{Deserialize, Serialize};

use bto_core::Point;
use bto_core::geo::{GeoCrs, GeoError};
use bto_core::vehicle::VehicleKind;

pub const NAV_WAYPOINT: u16 = 16;
pub const NAV_LOITER_UNLIM: u16 = 17;
pub const NAV_RETURN_TO_LAUNCH: u16 = 20;
pub const NAV_LAND: u16 = 21;
pub const NAV_TAKEOFF: u16 = 22;
pub const DO_CHANGE_SPEED: u16 = 178;
/// MAV_FRAME_GLOBAL (AMSL), MAV_FRAME_MISSION, MAV_FRAME_GLOBAL_RELATIVE_ALT.
pub const FRAME_GLOBAL: u8 = 0;
pub const FRAME_MISSION: u8 = 2;
pub const FRAME_RELATIVE: u8 = 3;

/// Which autopilot reads the file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Firmware {
    #[default]
    Px4,
    Ardupilot,
}

impl Firmware {
    /// QGroundControl's `firmwareType` (MAV_AUTOPILOT).
    pub fn code(self) -> u8 {
        match self {
            Firmware::Px4 => 12,
            Firmware::Ardupilot => 3,
        }
    }
    pub(crate) fn of_code(c: u64) -> Self {
        if c == 3 { Firmware::Ardupilot } else { Firmware::Px4 }
    }
}

/// What the vehicle does at the goal.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum AtGoal {
    #[default]
    Land,
    Loiter,
    Rtl,
}

/// How altitudes are written.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum AltitudeRef {
    /// Above home (frame 3): the default.
    #[default]
    Relative,
    /// Above mean sea level (frame 0): only for orthometric vertical datums.
    Amsl,
}

/// `[export]` in a scenario: how its mission is exported (CLI flags fill it).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ExportConfig {
    pub firmware: Firmware,
    /// The autopilot's acceptance radius, m (the decimation checks the
    /// corners it cuts).
    pub acceptance: f64,
    pub at_goal: AtGoal,
    /// Hold time at each waypoint, s.
    pub hold_s: f64,
    /// Clearance beyond the safe distance every straight leg keeps, m.
    pub margin: f64,
    pub altitude: AltitudeRef,
}

impl Default for ExportConfig {
    fn default() -> Self {
        Self {
            firmware: Firmware::Px4,
            acceptance: 1.0,
            at_goal: AtGoal::Land,
            hold_s: 0.0,
            margin: 0.5,
            altitude: AltitudeRef::Relative,
        }
    }
}

/// One mission item (a QGC SimpleItem / a WPL row).
#[derive(Debug, Clone, PartialEq)]
pub struct Item {
    pub command: u16,
    pub frame: u8,
    /// param1..4, latitude, longitude, altitude; `None` is NaN (null in JSON).
    pub params: [Option<f64>; 7],
    pub auto_continue: bool,
}

/// A mission, format-neutral.
#[derive(Debug, Clone, PartialEq)]
pub struct MissionFile {
    pub firmware: Firmware,
    pub vehicle: VehicleKind,
    /// Latitude, longitude (degrees), altitude (m, the cloud's vertical datum).
    pub home: [f64; 3],
    pub cruise_speed: f64,
    pub hover_speed: f64,
    pub items: Vec<Item>,
    /// Inclusion polygon (latitude, longitude), clockwise.
    pub fence: Vec<[f64; 2]>,
    /// The fence's ceiling, m above home.
    pub max_altitude: f64,
    /// The planned (smoothed) path: latitude, longitude, m above home.
    pub path: Vec<[f64; 3]>,
}

/// What an export kept.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ExportSummary {
    pub waypoints: usize,
    pub smoothed_points: usize,
    pub length_m: f64,
    /// The waypoints, local frame (for plots).
    #[serde(skip)]
    pub at: Vec<Point>,
}

#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    #[error(
        "the cloud names no coordinate system, so its positions cannot be put in latitude and longitude: pass --crs EPSG:<code> (e.g. --crs EPSG:7415 for RD New + NAP), or set crs = \"EPSG:<code>\" in the scenario"
    )]
    NoCrs,
    #[error("{0}")]
    Geo(#[from] GeoError),
    #[error(
        "AMSL altitudes need a vertical datum known to be above sea level, and {0} has none: export relative altitudes (the default), or name a compound system such as EPSG:7415"
    )]
    NotOrthometric(GeoCrs),
    #[error("the plan has no smoothed path to export")]
    NoPath,
    #[error(
        "no {end} spot within {PAD_SEARCH_M} m of ({:.2}, {:.2}, {:.2}) has open sky between the ground and the plan's altitude (trees, overhangs, roofs): move the plan's {end} end",
        near[0], near[1], near[2]
    )]
    NoPad { end: End, near: [f64; 3] },
    #[error("cannot write {path}: {reason}")]
    Write { path: String, reason: String },
    #[error("cannot read the mission {path}: {reason}")]
    Read { path: String, reason: ReadError },
    #[error("{0}: unknown mission format (expected .plan, .waypoints or .geojson)")]
    Format(String),
}

/// Why a mission file cannot be read.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ReadError {
    #[error("{0}")]
    Io(String),
    #[error("not JSON: {0}")]
    NotJson(String),
    #[error("not a QGroundControl plan (fileType is not \"Plan\")")]
    NotPlan,
    #[error("{0} is missing or not a number")]
    NotNumber(&'static str),
    #[error("plannedHomePosition must be [latitude, longitude, altitude]")]
    Home,
    #[error("no mission items")]
    NoItems,
    #[error("item {item}: {kind} items (surveys, corridor scans) are not supported: flatten them in QGroundControl")]
    ComplexItem { item: usize, kind: String },
    #[error("item {item}: {what}")]
    Item { item: usize, what: &'static str },
    #[error("a GeoJSON export is for maps; fly the .plan or .waypoints file")]
    GeoJson,
    #[error("not a QGC WPL 110 file (first line)")]
    NotWpl,
    #[error("row {row}: {found} columns, expected 12")]
    Columns { row: usize, found: usize },
    #[error("row {row}: column {column} is not a number")]
    RowNumber { row: usize, column: usize },
    #[error("no home row (item 0)")]
    NoHomeRow,
}

/// Why a mission cannot be flown.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RouteError {
    #[error("{0}")]
    Geo(#[from] GeoError),
    #[error("item {item}: command {command} is not one the simulator flies")]
    Command { item: usize, command: u16 },
    #[error("the mission has no item to fly")]
    Empty,
}

/// Which end of a flight a pad is for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum End {
    Takeoff,
    Landing,
}

impl std::fmt::Display for End {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            End::Takeoff => "takeoff",
            End::Landing => "landing",
        })
    }
}

/// How far from a plan's end a takeoff or landing spot is looked for, m.
pub const PAD_SEARCH_M: f64 = 30.0;
