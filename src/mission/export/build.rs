//! A finished plan → the waypoints an autopilot can fly, with takeoff
//! and landing spots under open sky.

use bto_core::cloud::PointCloud;
use bto_core::geo::{GeoCrs, Georef};
use bto_core::scene::Scene;
use bto_core::vehicle::VehicleKind;
use bto_core::vehicle::waypoints::{MIN_ACCEPTANCE, WaypointOptions, air_leg_check, decimate};
use bto_core::world::GroundGrid;
use bto_core::{CollisionWorld, Point};

use super::model::*;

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
