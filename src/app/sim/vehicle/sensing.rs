//! The vehicle's LiDAR: after each physics step, the rays of that step's
//! slice of the scan are cast from the pose the vehicle has then, so a
//! moving vehicle's scan is distorted as a real one is: on an occupancy
//! grid of the same colliders (terrain, buildings, the cloud's voxels)
//! with the scenario's obstacles met as their shapes, or (`cast =
//! "rapier"`) in rapier against every collider. What the rays tell is
//! taken in by `bto_core::vehicle::perception`: returns that the prior
//! map lacks (from an obstacle that is not `known`) go into the sensed
//! map; every ray clears the voxels it passes through. A return from the
//! prior's own colliders is explained by the prior map by construction,
//! which stands for the comparison with the prior that a real system
//! makes.

use bevy::prelude::*;
use bevy_rapier3d::prelude::*;

use bto_core::Point;
use bto_core::vehicle::VehicleKind;
use bto_core::vehicle::lidar::{Lidar, Ray};
use bto_core::vehicle::perception::{Mapping, Perceiving, RecentReturns, TrueHit, cast_on_grid};
use bto_core::world::SensedMap;
use bto_core::world::caster::GridCaster;
use bto_core::world::raygrid::RayGrid;

use super::state::{Flight, Mission, Obstacle, PHYSICS_HZ, SimState, SimStatus, VehicleBody};
use crate::app::frame::{from_bevy_vec, to_bevy_vec};

/// Returns kept for drawing, at most.
const KEPT_RETURNS: usize = 60_000;
/// Returns older than this are not drawn, s.
pub const RETURN_AGE: f32 = 1.0;

/// What the vehicle's sensor knows.
#[derive(Component)]
pub struct Perception {
    pub lidar: Lidar,
    /// What the prior map lacks. A rover's is flat (z = 0): it holds the
    /// returns in the band that blocks its ground cells.
    pub map: SensedMap,
    /// Recent returns (local frame) and when they came, for the view.
    pub returns: RecentReturns,
    /// This step: rays cast and returns.
    pub rays: u32,
    pub hits: u32,
    /// The scan in progress, and whether one ended this step.
    scan: u64,
    pub scan_ended: bool,
    /// Which of the scenario's obstacles a ray has hit.
    pub seen: Vec<bool>,
    scratch: Vec<Ray>,
    /// This step's ray directions in the local frame (kept between steps:
    /// no allocation per step).
    dirs: Vec<Point>,
    /// The static world's grid, cast on by this thread and a helper.
    caster: Option<GridCaster>,
    /// Every scan, for a recording (`None`: not recording).
    pub log: Option<ScanLog>,
}

/// At most this many returns of a scan go into a recording (every k-th
/// beyond, in firing order).
pub const RECORDED_RETURNS: usize = 8192;

/// The sensed map's voxels' centres as a view draws them (a rover's flat
/// map on its ground).
pub fn sensed_voxels(m: &Mission, map: &SensedMap) -> Vec<[f32; 3]> {
    let half = map.resolution() / 2.0;
    map.occupied()
        .iter()
        .map(|c| {
            let z = match (&m.ground, m.kind) {
                (Some(g), VehicleKind::Rover) => g.ground_at(c.x, c.y) + half,
                _ => c.z,
            };
            [c.x as f32, c.y as f32, z as f32]
        })
        .collect()
}

/// The scans of a run being recorded.
#[derive(Debug, Default)]
pub struct ScanLog {
    pub scans: Vec<crate::report::recording::Scan>,
    /// The scan in progress: all its returns (local frame).
    current: Vec<[f32; 3]>,
    last_sensed: Vec<[f32; 3]>,
}

impl ScanLog {
    /// The scan that ended at `t`: its returns (decimated to
    /// [`RECORDED_RETURNS`]) and the sensed map where it changed. A rover's
    /// flat map is drawn on its ground.
    fn close(&mut self, t: f64, m: &Mission, map: &SensedMap) {
        let every = self.current.len().div_ceil(RECORDED_RETURNS).max(1);
        let returns = self.current.iter().step_by(every).copied().collect();
        self.current.clear();
        let voxels = sensed_voxels(m, map);
        let sensed = (voxels != self.last_sensed || self.scans.is_empty()).then(|| voxels.clone());
        self.last_sensed = voxels;
        self.scans.push(crate::report::recording::Scan { t, returns, sensed });
    }
}

impl Perception {
    /// `grid`: the static world to march rays through (else rapier casts
    /// against every collider); `record`: keep every scan.
    pub fn new(m: &Mission, grid: Option<std::sync::Arc<RayGrid>>, record: bool) -> Option<Self> {
        let p = m.sensor?;
        let safe = match m.kind {
            VehicleKind::Rover => m.vehicle.rover.half_width() + bto_core::vehicle::ROVER_TRACKING_MARGIN,
            _ => m.scene.world.safe_distance(),
        };
        // About half the safe distance, within 0.2…1 m.
        let res = (safe / 2.0).clamp(0.2, 1.0);
        Some(Self {
            lidar: Lidar::new(p, m.draws.0, m.draws.1),
            map: SensedMap::new(res, safe, bto_core::world::CollisionWorld::bounds(&m.scene.world)),
            returns: RecentReturns::new(KEPT_RETURNS),
            rays: 0,
            hits: 0,
            scan: 0,
            scan_ended: false,
            seen: vec![false; m.obstacles.len()],
            scratch: Vec::new(),
            dirs: Vec::new(),
            caster: grid.map(|g| GridCaster::new(g, true)),
            log: record.then(ScanLog::default),
        })
    }
}

/// The sensor frame (x forward, y left, z up) in Bevy's body axes (x
/// forward, y up, z right).
fn sensor_to_body(v: &Point) -> Vec3 {
    Vec3::new(v.x as f32, v.z as f32, -v.y as f32)
}

/// After each physics step: cast this step's rays and update the map.
pub fn scan(
    sim: Res<SimState>,
    flight: Res<Flight>,
    context: ReadRapierContext,
    obstacles: Query<&Obstacle>,
    mut q: Query<(Entity, &Transform, &mut Perception), With<VehicleBody>>,
) {
    if sim.status != SimStatus::Running {
        return;
    }
    let Some(m) = &sim.mission else { return };
    let Ok(ctx) = context.single() else { return };
    let now = (flight.steps + 1) as f64 / PHYSICS_HZ;
    for (me, tf, mut p) in &mut q {
        let p = &mut *p;
        p.scratch.clear();
        p.lidar.fire_until(now, &mut p.scratch);
        let o = p.lidar.params.offset;
        let origin = tf.translation + tf.rotation * sensor_to_body(&Point::new(o[0], o[1], o[2]));
        // Each ray in the world (the local frame), from the pose of this
        // step.
        let mut dirs = std::mem::take(&mut p.dirs);
        dirs.clear();
        dirs.extend(p.scratch.iter().map(|r| from_bevy_vec(tf.rotation * sensor_to_body(&r.direction))));
        cast_and_record(&ctx, me, m, p, &obstacles, origin, &dirs, now);
        p.dirs = dirs;
    }
}

/// Cast every ray and take it in, in firing order: the static world on
/// the sensor's grid and the scenario's obstacles as their shapes, on this
/// thread and a helper, each ray taken in as soon as it and those before
/// it are cast; without a grid, rapier for all.
#[allow(clippy::too_many_arguments)]
fn cast_and_record(
    ctx: &RapierContext<'_>,
    me: Entity,
    m: &Mission,
    p: &mut Perception,
    obstacles: &Query<&Obstacle>,
    origin: Vec3,
    dirs: &[Point],
    now: f64,
) {
    let range = p.lidar.params.range;
    let origin_local = from_bevy_vec(origin);
    let scenario_obstacle = |e: Entity| match obstacles.get(e) {
        Ok(Obstacle::Scenario(i)) => Some(*i),
        _ => None,
    };
    p.rays = dirs.len() as u32;
    let mapping = match (m.kind, &m.ground) {
        (VehicleKind::Rover, Some(g)) => Mapping::Flat(g),
        (VehicleKind::Rover, None) => Mapping::Unmapped,
        _ => Mapping::Volume,
    };
    let mut caster = p.caster.take();
    let mut into = Perceiving {
        map: &mut p.map,
        mapping,
        obstacles: &m.obstacles,
        seen: &mut p.seen,
        returns: &mut p.returns,
        log: p.log.as_mut().map(|l| &mut l.current),
        origin: origin_local,
        range,
        t: now as f32,
        hits: 0,
    };
    match &mut caster {
        Some(caster) => {
            // Where each obstacle is now: the rays meet them exactly, on this
            // thread and the helper, as rapier's colliders of the same shapes
            // would. The noise draws are made by the helper while the rays
            // are cast; with them, the rays of the next step (a Mid-360
            // makes each).
            let shapes: Vec<_> = m.obstacles.iter().map(|o| o.at(now)).collect();
            cast_on_grid(caster, &mut p.lidar, &mut into, dirs, &shapes, now + 1.0 / PHYSICS_HZ);
        }
        None => {
            ctx.with_query_pipeline(QueryFilter::default().exclude_rigid_body(me).exclude_sensors(), |qp| {
                for d in dirs {
                    // Back in Bevy's axes: exact (a swap and a sign).
                    let hit: TrueHit =
                        qp.cast_ray(origin, to_bevy_vec(d), range as f32, true).map(|(e, t)| (t, scenario_obstacle(e)));
                    let measured = p.lidar.measure(hit.map(|h| h.0 as f64));
                    into.ray(d, hit, measured);
                }
            });
        }
    }
    p.hits = into.hits;
    p.caster = caster;
    end_step(p, m, now);
}

/// The step's end: old returns forgotten, the scan counted (and logged
/// when it ended).
fn end_step(p: &mut Perception, m: &Mission, now: f64) {
    let t = now as f32;
    p.returns.forget_older(t, RETURN_AGE);
    let scan = p.lidar.scan_index(now);
    p.scan_ended = scan != p.scan;
    p.scan = scan;
    if let Some(log) = p.log.as_mut().filter(|_| p.scan_ended) {
        log.close(now, m, &p.map);
    }
}
