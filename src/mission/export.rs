//! A planned mission as autopilots read it, in WGS84: QGroundControl's
//! `.plan` (JSON), ArduPilot's `QGC WPL 110` text, and GeoJSON for maps;
//! and the way back, so that a mission file (ours or made elsewhere) can be
//! flown in the simulator.
//!
//! Formats, as documented by QGroundControl ("Plan File Format",
//! <https://docs.qgroundcontrol.com/master/en/qgc-dev-guide/file_formats/plan.html>),
//! ArduPilot ("File Formats", <https://mavlink.io/en/file_formats/>) and
//! RFC 7946 (GeoJSON: `[longitude, latitude, altitude]`, counter-clockwise
//! exterior rings). MAVLink command numbers from the MAVLink common set.
//!
//! Altitudes are relative to home (MAV_FRAME_GLOBAL_RELATIVE_ALT, 3) by
//! default: home and every item take their heights from the same cloud,
//! so whatever its vertical datum (ellipsoidal or above sea level), it
//! cancels out. AMSL (frame 0) only when the cloud's vertical datum is
//! known to be orthometric (e.g. NAP in EPSG:7415). Never both in one file.

use std::path::Path;

use serde::{Deserialize, Serialize};
use serde_json::{Value, json};

use bto_core::cloud::PointCloud;
use bto_core::geo::{GeoCrs, GeoError, Georef};
use bto_core::scene::Scene;
use bto_core::vehicle::VehicleKind;
use bto_core::vehicle::waypoints::{MIN_ACCEPTANCE, WaypointOptions, air_leg_check, decimate};
use bto_core::world::GroundGrid;
use bto_core::{CollisionWorld, Point};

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
    fn of_code(c: u64) -> Self {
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

/// Where a flyer can climb from the ground straight up to `q` (or come
/// down from it): below `q` if that column is clear, else the nearest
/// clear column within [`PAD_SEARCH_M`] whose level leg to `q` is clear.
/// The column is checked from the safe distance above the ground up (the
/// ground itself is where it stands).
pub fn find_pad(scene: &Scene, q: &Point) -> Option<Point> {
    let clear = air_leg_check(scene, 0.0);
    let ground = |x: f64, y: f64| scene.surface.ground_at(x, y);
    let column_clear = |x: f64, y: f64| {
        let z0 = ground(x, y) + scene.safe + 0.05;
        z0 >= q.z || clear(&Point::new(x, y, z0), &Point::new(x, y, q.z))
    };
    for r in 0..=PAD_SEARCH_M as usize {
        let n = (8 * r).max(1);
        for k in 0..n {
            let a = std::f64::consts::TAU * k as f64 / n as f64;
            let (x, y) = (q.x + r as f64 * a.cos(), q.y + r as f64 * a.sin());
            let level = Point::new(x, y, q.z);
            if column_clear(x, y) && (r == 0 || clear(&level, q)) {
                return Some(Point::new(x, y, ground(x, y)));
            }
        }
    }
    None
}

/// The coordinate system positions are exported in: the scenario's `crs`,
/// else what the cloud's records name.
pub fn georef(crs: Option<&str>, cloud: &PointCloud) -> Result<Georef, ExportError> {
    let crs = match crs {
        Some(t) => GeoCrs::parse(t)?,
        None => GeoCrs::of_projection(&cloud.projection)?.ok_or(ExportError::NoCrs)?,
    };
    Ok(Georef::new(crs)?)
}

/// Everything an export needs of a finished plan.
pub struct Planned<'a> {
    pub kind: VehicleKind,
    pub scene: &'a Scene,
    pub cloud: &'a PointCloud,
    /// The rover's ground (its legs must stay drivable).
    pub ground: Option<&'a GroundGrid>,
    /// The smoothed path, local frame.
    pub path: &'a [Point],
    pub speed: f64,
}

/// Build the mission of a plan.
pub fn build(p: &Planned<'_>, geo: &Georef, o: &ExportConfig) -> Result<(MissionFile, ExportSummary), ExportError> {
    if p.path.len() < 2 {
        return Err(ExportError::NoPath);
    }
    if o.altitude == AltitudeRef::Amsl && !geo.crs.orthometric() {
        return Err(ExportError::NotOrthometric(geo.crs));
    }
    let kept = {
        let wo = WaypointOptions { acceptance: o.acceptance };
        match p.ground {
            Some(g) => {
                let drivable = |a: &Point, b: &Point| g.segment_free(a, b);
                decimate(p.path, &wo, &drivable, &drivable)
            }
            None => decimate(p.path, &wo, &air_leg_check(p.scene, o.margin), &air_leg_check(p.scene, 0.0)),
        }
    };
    let cloud = p.cloud;
    let vmetres = cloud.units.vertical.metres();
    let flying = p.kind != VehicleKind::Rover;
    let mut pts: Vec<Point> = kept.keep.iter().map(|&k| p.path[k]).collect();
    let mut radii = kept.acceptance.clone();
    // A flyer climbs from the ground and descends to it: straight below the
    // plan's ends, or from the nearest spot with open sky.
    let (start, goal) = (pts[0], *pts.last().expect("two points at least"));
    let (home_local, land) = if flying {
        let at = |q: &Point, end: End| -> Result<Point, ExportError> {
            let file = cloud.to_file(q);
            find_pad(p.scene, q).ok_or(ExportError::NoPad { end, near: [file.x, file.y, file.z] })
        };
        let (home, land) = (at(&start, End::Takeoff)?, at(&goal, End::Landing)?);
        if (home.xy() - start.xy()).norm() > 1e-6 {
            pts.insert(0, Point::new(home.x, home.y, start.z));
            radii.insert(0, MIN_ACCEPTANCE);
        }
        if (land.xy() - goal.xy()).norm() > 1e-6 {
            pts.push(Point::new(land.x, land.y, goal.z));
            radii.push(MIN_ACCEPTANCE);
        }
        (home, land)
    } else {
        (Point::new(start.x, start.y, p.scene.surface.ground_at(start.x, start.y)), goal)
    };
    let ll = |q: &Point| -> Result<(f64, f64), ExportError> {
        let f = cloud.to_file(q);
        Ok(geo.to_wgs84(f.x, f.y)?)
    };
    let (hlat, hlon) = ll(&home_local)?;
    let home_alt = cloud.to_file(&home_local).z * vmetres;
    let frame = if o.altitude == AltitudeRef::Amsl { FRAME_GLOBAL } else { FRAME_RELATIVE };
    let alt_of = |q: &Point| match o.altitude {
        AltitudeRef::Relative => q.z - home_local.z,
        AltitudeRef::Amsl => cloud.to_file(q).z * vmetres,
    };
    let mut items = Vec::new();
    if flying {
        items.push(Item {
            command: NAV_TAKEOFF,
            frame,
            params: [Some(0.0), Some(0.0), Some(0.0), None, Some(hlat), Some(hlon), Some(alt_of(&pts[0]))],
            auto_continue: true,
        });
    }
    let speed_type = if flying { 1.0 } else { 0.0 };
    items.push(Item {
        command: DO_CHANGE_SPEED,
        frame: FRAME_MISSION,
        params: [Some(speed_type), Some(p.speed), Some(-1.0), Some(0.0), Some(0.0), Some(0.0), Some(0.0)],
        auto_continue: true,
    });
    for (k, q) in pts.iter().enumerate() {
        let (lat, lon) = ll(q)?;
        // Heading of the leg that leaves the waypoint, from true north.
        let yaw = match pts.get(k + 1) {
            Some(n) => {
                let (a, b) = (cloud.to_file(q), cloud.to_file(n));
                let grid = (b.x - a.x).atan2(b.y - a.y).to_degrees();
                Some((grid - geo.convergence_deg(a.x, a.y)?).rem_euclid(360.0))
            }
            None => None,
        };
        let alt = if flying { alt_of(q) } else { 0.0 };
        items.push(Item {
            command: NAV_WAYPOINT,
            frame,
            params: [Some(o.hold_s), Some(radii[k]), Some(0.0), yaw, Some(lat), Some(lon), Some(alt)],
            auto_continue: true,
        });
    }
    let goal = *pts.last().expect("two points at least");
    let (glat, glon) = ll(&land)?;
    if flying {
        items.push(match o.at_goal {
            AtGoal::Land => Item {
                command: NAV_LAND,
                frame,
                params: [Some(0.0), Some(0.0), Some(0.0), None, Some(glat), Some(glon), Some(0.0)],
                auto_continue: true,
            },
            AtGoal::Loiter => Item {
                command: NAV_LOITER_UNLIM,
                frame,
                params: [Some(0.0), Some(0.0), Some(0.0), None, Some(glat), Some(glon), Some(alt_of(&goal))],
                auto_continue: true,
            },
            AtGoal::Rtl => Item {
                command: NAV_RETURN_TO_LAUNCH,
                frame: FRAME_MISSION,
                params: [Some(0.0); 7],
                auto_continue: true,
            },
        });
    }
    // The fence: the planning volume's footprint, clockwise (west, north,
    // east, south corners in turn), and its ceiling above home.
    let b = p.scene.world.bounds();
    let mut fence = Vec::new();
    for (x, y) in [(b.min[0], b.min[1]), (b.min[0], b.max[1]), (b.max[0], b.max[1]), (b.max[0], b.min[1])] {
        let (lat, lon) = ll(&Point::new(x, y, 0.0))?;
        fence.push([lat, lon]);
    }
    let path =
        p.path.iter().map(|q| ll(q).map(|(lat, lon)| [lat, lon, q.z - home_local.z])).collect::<Result<Vec<_>, _>>()?;
    let length_m = p.path.windows(2).map(|w| (w[1] - w[0]).norm()).sum();
    let file = MissionFile {
        firmware: o.firmware,
        vehicle: p.kind,
        home: [hlat, hlon, home_alt],
        cruise_speed: p.speed,
        hover_speed: p.speed,
        items,
        fence,
        max_altitude: b.max[2] - home_local.z,
        path,
    };
    Ok((file, ExportSummary { waypoints: pts.len(), smoothed_points: p.path.len(), length_m, at: pts }))
}

/// The format a file name asks for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    Plan,
    Wpl,
    GeoJson,
}

impl Format {
    pub fn of(path: &Path) -> Result<Self, ExportError> {
        match path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase).as_deref() {
            Some("plan") => Ok(Format::Plan),
            Some("waypoints") | Some("txt") => Ok(Format::Wpl),
            Some("geojson") | Some("json") => Ok(Format::GeoJson),
            _ => Err(ExportError::Format(path.display().to_string())),
        }
    }
}

/// Write `m` in the format its extension names.
pub fn write(m: &MissionFile, path: &Path) -> Result<(), ExportError> {
    let text = match Format::of(path)? {
        Format::Plan => serde_json::to_string_pretty(&to_plan(m)).expect("JSON values serialise"),
        Format::Wpl => to_wpl(m),
        Format::GeoJson => serde_json::to_string_pretty(&to_geojson(m)).expect("JSON values serialise"),
    };
    std::fs::write(path, text)
        .map_err(|e| ExportError::Write { path: path.display().to_string(), reason: e.to_string() })
}

/// Read a `.plan` or `.waypoints` file.
pub fn read(path: &Path) -> Result<MissionFile, ExportError> {
    let err = |reason: ReadError| ExportError::Read { path: path.display().to_string(), reason };
    let text = std::fs::read_to_string(path).map_err(|e| err(ReadError::Io(e.to_string())))?;
    match Format::of(path)? {
        Format::Plan => from_plan(&text).map_err(err),
        Format::Wpl => from_wpl(&text).map_err(err),
        Format::GeoJson => Err(err(ReadError::GeoJson)),
    }
}

fn mav_type(k: VehicleKind) -> u8 {
    if k == VehicleKind::Rover { 10 } else { 2 }
}

fn json_num(v: Option<f64>) -> Value {
    v.filter(|x| x.is_finite()).map_or(Value::Null, |x| json!(x))
}

/// QGroundControl's plan file.
pub fn to_plan(m: &MissionFile) -> Value {
    let items: Vec<Value> = m
        .items
        .iter()
        .enumerate()
        .map(|(k, it)| {
            let mut v = json!({
                "type": "SimpleItem",
                "command": it.command,
                "frame": it.frame,
                "params": it.params.iter().map(|p| json_num(*p)).collect::<Vec<_>>(),
                "doJumpId": k + 1,
                "autoContinue": it.auto_continue,
            });
            if it.frame != FRAME_MISSION {
                v["AltitudeMode"] = json!(if it.frame == FRAME_GLOBAL { 2 } else { 1 });
                v["Altitude"] = json_num(it.params[6]);
                v["AMSLAltAboveTerrain"] = Value::Null;
            }
            v
        })
        .collect();
    json!({
        "fileType": "Plan",
        "version": 1,
        "groundStation": "bto-sim",
        "mission": {
            "version": 2,
            "firmwareType": m.firmware.code(),
            "vehicleType": mav_type(m.vehicle),
            "cruiseSpeed": m.cruise_speed,
            "hoverSpeed": m.hover_speed,
            "plannedHomePosition": m.home,
            "items": items,
        },
        "geoFence": {
            "version": 2,
            "circles": [],
            "polygons": [{ "inclusion": true, "version": 1, "polygon": m.fence }],
            "maxAltitude": m.max_altitude,
        },
        "rallyPoints": { "version": 2, "points": [] },
        "bto_sim": { "path": m.path },
    })
}

fn from_plan(text: &str) -> Result<MissionFile, ReadError> {
    let v: Value = serde_json::from_str(text).map_err(|e| ReadError::NotJson(e.to_string()))?;
    if v["fileType"] != "Plan" {
        return Err(ReadError::NotPlan);
    }
    let ms = &v["mission"];
    let num = |x: &Value, what: &'static str| x.as_f64().ok_or(ReadError::NotNumber(what));
    let home = ms["plannedHomePosition"].as_array().filter(|h| h.len() == 3).ok_or(ReadError::Home)?;
    let mut items = Vec::new();
    for (k, it) in ms["items"].as_array().ok_or(ReadError::NoItems)?.iter().enumerate() {
        let item = k + 1;
        if it["type"] != "SimpleItem" {
            return Err(ReadError::ComplexItem { item, kind: it["type"].to_string() });
        }
        let ps = it["params"]
            .as_array()
            .filter(|p| p.len() == 7)
            .ok_or(ReadError::Item { item, what: "params must hold 7 values" })?;
        let mut params = [None; 7];
        for (p, x) in params.iter_mut().zip(ps) {
            *p = x.as_f64();
        }
        items.push(Item {
            command: it["command"].as_u64().ok_or(ReadError::Item { item, what: "no command" })? as u16,
            frame: it["frame"].as_u64().ok_or(ReadError::Item { item, what: "no frame" })? as u8,
            params,
            auto_continue: it["autoContinue"].as_bool().unwrap_or(true),
        });
    }
    let fence = v["geoFence"]["polygons"]
        .as_array()
        .and_then(|p| p.first())
        .and_then(|p| p["polygon"].as_array())
        .map(|pts| pts.iter().filter_map(|q| Some([q[0].as_f64()?, q[1].as_f64()?])).collect())
        .unwrap_or_default();
    let path = v["bto_sim"]["path"]
        .as_array()
        .map(|pts| pts.iter().filter_map(|q| Some([q[0].as_f64()?, q[1].as_f64()?, q[2].as_f64()?])).collect())
        .unwrap_or_default();
    Ok(MissionFile {
        firmware: Firmware::of_code(ms["firmwareType"].as_u64().unwrap_or(12)),
        vehicle: if ms["vehicleType"].as_u64() == Some(10) { VehicleKind::Rover } else { VehicleKind::Quadrotor },
        home: [num(&home[0], "home latitude")?, num(&home[1], "home longitude")?, num(&home[2], "home altitude")?],
        cruise_speed: ms["cruiseSpeed"].as_f64().unwrap_or(0.0),
        hover_speed: ms["hoverSpeed"].as_f64().unwrap_or(0.0),
        items,
        fence,
        max_altitude: v["geoFence"]["maxAltitude"].as_f64().unwrap_or(f64::INFINITY),
        path,
    })
}

/// ArduPilot's (Mission Planner's) text format: tab-separated, item 0 home
/// (absolute altitude).
pub fn to_wpl(m: &MissionFile) -> String {
    let num = |v: Option<f64>| v.filter(|x| x.is_finite()).map_or("0".to_string(), |x| format!("{x:.8}"));
    let mut out = String::from("QGC WPL 110\n");
    let home = [Some(0.0), Some(0.0), Some(0.0), Some(0.0), Some(m.home[0]), Some(m.home[1]), Some(m.home[2])];
    let rows = std::iter::once((true, FRAME_GLOBAL, NAV_WAYPOINT, home, true))
        .chain(m.items.iter().map(|it| (false, it.frame, it.command, it.params, it.auto_continue)));
    for (k, (current, frame, command, params, auto)) in rows.enumerate() {
        let p: Vec<String> = params.iter().map(|v| num(*v)).collect();
        out.push_str(&format!(
            "{k}\t{}\t{frame}\t{command}\t{}\t{}\n",
            u8::from(current),
            p.join("\t"),
            u8::from(auto)
        ));
    }
    out
}

fn from_wpl(text: &str) -> Result<MissionFile, ReadError> {
    let mut lines = text.lines().filter(|l| !l.trim().is_empty());
    let head = lines.next().unwrap_or("");
    if !head.starts_with("QGC WPL 110") {
        return Err(ReadError::NotWpl);
    }
    let mut rows = Vec::new();
    for (n, l) in lines.enumerate() {
        let f: Vec<&str> = l.split('\t').map(str::trim).collect();
        if f.len() != 12 {
            return Err(ReadError::Columns { row: n, found: f.len() });
        }
        let x = |i: usize| f[i].parse::<f64>().map_err(|_| ReadError::RowNumber { row: n, column: i + 1 });
        let mut params = [None; 7];
        for (i, p) in params.iter_mut().enumerate() {
            *p = Some(x(4 + i)?);
        }
        rows.push(Item { command: x(3)? as u16, frame: x(2)? as u8, params, auto_continue: x(11)? != 0.0 });
    }
    let home = rows.first().ok_or(ReadError::NoHomeRow)?.params;
    let items: Vec<Item> = rows[1..].to_vec();
    let speed = items.iter().find(|i| i.command == DO_CHANGE_SPEED).and_then(|i| i.params[1]).unwrap_or(0.0);
    let rover = !items.iter().any(|i| i.command == NAV_TAKEOFF);
    Ok(MissionFile {
        firmware: Firmware::Ardupilot,
        vehicle: if rover { VehicleKind::Rover } else { VehicleKind::Quadrotor },
        home: [home[4].unwrap_or(0.0), home[5].unwrap_or(0.0), home[6].unwrap_or(0.0)],
        cruise_speed: speed,
        hover_speed: speed,
        items,
        fence: Vec::new(),
        max_altitude: f64::INFINITY,
        path: Vec::new(),
    })
}

/// GeoJSON for QGIS and web maps: the planned path, the waypoints, the fence.
pub fn to_geojson(m: &MissionFile) -> Value {
    let abs = |rel: f64| rel + m.home[2];
    let mut features = vec![json!({
        "type": "Feature",
        "properties": { "name": "planned path", "altitude": "m in the cloud's vertical datum" },
        "geometry": { "type": "LineString", "coordinates": m.path.iter().map(|p| [p[1], p[0], abs(p[2])]).collect::<Vec<_>>() },
    })];
    for (k, it) in m.items.iter().enumerate().filter(|(_, it)| it.params[4].is_some_and(|v| v != 0.0)) {
        let alt = it.params[6].unwrap_or(0.0);
        let alt = if it.frame == FRAME_RELATIVE { abs(alt) } else { alt };
        features.push(json!({
            "type": "Feature",
            "properties": { "seq": k + 1, "command": it.command, "acceptance_m": json_num(it.params[1]) },
            "geometry": { "type": "Point", "coordinates": [it.params[5], it.params[4], alt] },
        }));
    }
    // RFC 7946: exterior rings counter-clockwise, closed.
    let mut ring: Vec<[f64; 2]> = m.fence.iter().rev().map(|p| [p[1], p[0]]).collect();
    if let Some(first) = ring.first().copied() {
        ring.push(first);
        features.push(json!({
            "type": "Feature",
            "properties": { "name": "geofence", "max_altitude_above_home_m": m.max_altitude },
            "geometry": { "type": "Polygon", "coordinates": [ring] },
        }));
    }
    json!({ "type": "FeatureCollection", "features": features })
}

/// A mission as the simulator flies it, in the cloud's local frame.
pub struct Route {
    /// Where the vehicle starts (on or just above the ground at home, for
    /// a flyer), then every point it heads for in turn.
    pub points: Vec<Point>,
    /// Acceptance radius per point, m.
    pub acceptance: Vec<f64>,
    /// The speed in effect on the way to each point, m/s (the latest speed
    /// change, else the plan's cruise speed; NaN: none given).
    pub speeds: Vec<f64>,
    /// The waypoints' own positions (for drawing).
    pub waypoints: Vec<Point>,
}

/// Height above the ground at which a flyer's simulated flight starts and
/// ends (touch-down itself is not simulated).
pub const GROUND_CLEARANCE: f64 = 1.0;

/// Turn a mission into the route an autopilot flies: takeoff straight up
/// to the first altitude, legs to each waypoint (taken within its
/// acceptance radius; 0 in a file is the autopilots' default of 2 m),
/// then land, loiter or return to launch. Relative altitudes are taken
/// from the scan's ground at home, where the real vehicle takes off.
pub fn route(m: &MissionFile, geo: &Georef, cloud: &PointCloud, scene: &Scene) -> Result<Route, RouteError> {
    let vmetres = cloud.units.vertical.metres();
    let local = |lat: f64, lon: f64| -> Result<Point, RouteError> {
        let (x, y) = geo.from_wgs84(lat, lon)?;
        Ok(cloud.to_local(&Point::new(x, y, 0.0)))
    };
    let home = local(m.home[0], m.home[1])?;
    let ground_at = |p: &Point| scene.surface.ground_at(p.x, p.y);
    let home = Point::new(home.x, home.y, ground_at(&home));
    let flyer = m.vehicle != VehicleKind::Rover;
    let lift = if flyer { GROUND_CLEARANCE } else { 0.0 };
    let z_of = |it: &Item, at: &Point| -> f64 {
        let alt = it.params[6].unwrap_or(0.0);
        match it.frame {
            FRAME_GLOBAL => cloud.z_to_local(alt / vmetres),
            _ if !flyer => ground_at(at),
            _ => home.z + alt,
        }
    };
    let mut pts = vec![Point::new(home.x, home.y, home.z + lift)];
    let mut acc = vec![0.0];
    let mut waypoints = Vec::new();
    let mut speed = if m.cruise_speed > 0.0 { m.cruise_speed } else { f64::NAN };
    let mut speeds = vec![speed];
    let default_acceptance = 2.0;
    for (k, it) in m.items.iter().enumerate() {
        let here = *pts.last().expect("starts at home");
        let at = |it: &Item| -> Result<Point, RouteError> {
            match (it.params[4], it.params[5]) {
                (Some(lat), Some(lon)) if lat != 0.0 || lon != 0.0 => local(lat, lon),
                _ => Ok(here),
            }
        };
        match it.command {
            NAV_TAKEOFF => {
                let p = Point::new(here.x, here.y, z_of(it, &here));
                pts.push(p);
                acc.push(0.0);
                speeds.push(speed);
            }
            NAV_WAYPOINT | NAV_LOITER_UNLIM => {
                let mut p = at(it)?;
                p.z = z_of(it, &p) + if flyer { 0.0 } else { lift };
                waypoints.push(p);
                pts.push(p);
                let r = it.params[1].unwrap_or(0.0);
                acc.push(if r > 0.0 { r } else { default_acceptance });
                speeds.push(speed);
            }
            NAV_LAND => {
                let mut p = at(it)?;
                let above = Point::new(p.x, p.y, here.z);
                if (above - here).norm() > 1e-6 {
                    pts.push(above);
                    acc.push(0.0);
                    speeds.push(speed);
                }
                p.z = ground_at(&p) + lift;
                pts.push(p);
                acc.push(0.0);
                speeds.push(speed);
            }
            NAV_RETURN_TO_LAUNCH => {
                pts.push(Point::new(home.x, home.y, here.z));
                acc.push(0.0);
                speeds.push(speed);
                pts.push(Point::new(home.x, home.y, home.z + lift));
                acc.push(0.0);
                speeds.push(speed);
            }
            DO_CHANGE_SPEED => {
                // -1 (or 0) leaves the speed unchanged.
                if let Some(s) = it.params[1].filter(|s| *s > 0.0) {
                    speed = s;
                }
            }
            other => return Err(RouteError::Command { item: k + 1, command: other }),
        }
    }
    if pts.len() < 2 {
        return Err(RouteError::Empty);
    }
    Ok(Route { points: pts, acceptance: acc, speeds, waypoints })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> MissionFile {
        MissionFile {
            firmware: Firmware::Px4,
            vehicle: VehicleKind::Quadrotor,
            home: [52.0, 4.35, -0.5],
            cruise_speed: 3.0,
            hover_speed: 3.0,
            items: vec![
                Item {
                    command: NAV_TAKEOFF,
                    frame: FRAME_RELATIVE,
                    params: [Some(0.0), Some(0.0), Some(0.0), None, Some(52.0), Some(4.35), Some(5.0)],
                    auto_continue: true,
                },
                Item {
                    command: DO_CHANGE_SPEED,
                    frame: FRAME_MISSION,
                    params: [Some(1.0), Some(3.0), Some(-1.0), Some(0.0), Some(0.0), Some(0.0), Some(0.0)],
                    auto_continue: true,
                },
                Item {
                    command: NAV_WAYPOINT,
                    frame: FRAME_RELATIVE,
                    params: [Some(0.0), Some(1.0), Some(0.0), Some(93.5), Some(52.0001), Some(4.3502), Some(5.0)],
                    auto_continue: true,
                },
                Item {
                    command: NAV_LAND,
                    frame: FRAME_RELATIVE,
                    params: [Some(0.0), Some(0.0), Some(0.0), None, Some(52.0001), Some(4.3502), Some(0.0)],
                    auto_continue: true,
                },
            ],
            fence: vec![[51.99, 4.34], [52.01, 4.34], [52.01, 4.36], [51.99, 4.36]],
            max_altitude: 30.0,
            path: vec![[52.0, 4.35, 5.0], [52.0001, 4.3502, 5.0]],
        }
    }

    #[test]
    fn a_plan_file_round_trips() {
        let m = sample();
        let text = serde_json::to_string(&to_plan(&m)).unwrap();
        assert!(text.contains("\"params\":[0.0,0.0,0.0,null,52.0,4.35,5.0]"), "NaN is null: {text}");
        assert_eq!(from_plan(&text).unwrap(), m);
        let v = to_plan(&m);
        assert_eq!((v["fileType"].as_str(), v["version"].as_u64()), (Some("Plan"), Some(1)));
        assert_eq!(v["mission"]["version"], 2);
        assert_eq!(v["mission"]["firmwareType"], 12);
        assert_eq!(v["mission"]["items"][0]["doJumpId"], 1);
        assert_eq!(v["mission"]["items"][0]["AltitudeMode"], 1);
    }

    #[test]
    fn wpl_has_twelve_columns_and_home_first() {
        let m = sample();
        let text = to_wpl(&m);
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines[0], "QGC WPL 110");
        assert_eq!(lines.len(), 2 + m.items.len(), "a header, home and the items");
        for l in &lines[1..] {
            assert_eq!(l.split('\t').count(), 12, "{l}");
        }
        let home: Vec<&str> = lines[1].split('\t').collect();
        assert_eq!((home[0], home[1], home[2], home[3]), ("0", "1", "0", "16"));
        assert_eq!(home[8].parse::<f64>().unwrap(), 52.0);
        let back = from_wpl(&text).unwrap();
        assert_eq!(back.home, m.home);
        assert_eq!(back.items.len(), m.items.len());
        assert_eq!(back.items[2].params[4], Some(52.0001));
    }

    #[test]
    fn geojson_puts_longitude_first_and_winds_the_fence_counter_clockwise() {
        let v = to_geojson(&sample());
        let f = v["features"].as_array().unwrap();
        let line = &f[0]["geometry"]["coordinates"][0];
        assert_eq!((line[0].as_f64(), line[1].as_f64()), (Some(4.35), Some(52.0)));
        let ring = f.last().unwrap()["geometry"]["coordinates"][0].as_array().unwrap();
        let area: f64 = ring
            .windows(2)
            .map(|w| {
                w[0][0].as_f64().unwrap() * w[1][1].as_f64().unwrap()
                    - w[1][0].as_f64().unwrap() * w[0][1].as_f64().unwrap()
            })
            .sum();
        assert!(area > 0.0, "counter-clockwise: positive signed area, got {area}");
        assert_eq!(ring.first(), ring.last());
    }
}
