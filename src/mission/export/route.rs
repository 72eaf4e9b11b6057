//! A mission file → the route the simulator flies, as an autopilot would.

use bto_core::Point;
use bto_core::cloud::PointCloud;
use bto_core::geo::Georef;
use bto_core::scene::Scene;
use bto_core::vehicle::VehicleKind;

use super::model::*;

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
