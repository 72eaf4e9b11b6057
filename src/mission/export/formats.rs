//! The three file formats, written and (`.plan`, `.waypoints`) read.

use std::path::Path;

use serde_json::{Value, json};

use bto_core::vehicle::VehicleKind;

use super::model::*;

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
    parse(&text, Format::of(path)?).map_err(err)
}

/// A mission file's text in `format` (a GeoJSON export is for maps only).
pub fn parse(text: &str, format: Format) -> Result<MissionFile, ReadError> {
    match format {
        Format::Plan => from_plan(text),
        Format::Wpl => from_wpl(text),
        Format::GeoJson => Err(ReadError::GeoJson),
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
