//! The planning sweep: a rover's chassis moved along its timed reference —
//! on the terrain under its wheels, heading along the path, its suspension
//! at rest — through the physics world it will drive in, with no
//! controller. A pose in contact, or nearer an obstacle than the clearance
//! monitor allows, is a planning defect (the plan asked for it), not the
//! vehicle's fault.

use bevy::prelude::*;
use bevy_rapier3d::parry::bounding_volume::BoundingVolume;
use bevy_rapier3d::parry::math::Pose;
use bevy_rapier3d::parry::query;
use bevy_rapier3d::parry::shape::{Cuboid, HeightField, Shape};
use bevy_rapier3d::prelude::Collider;

use bto_core::Point;
use bto_core::vehicle::RoverParams;

use super::clearance::footprint_shape_distance;
use super::state::{Mission, Obstacle, Sweep, SweepContact};
use crate::app::frame::{to_bevy, to_bevy_quat};

/// Poses this far apart along the path, m.
const SPACING: f64 = 0.1;
/// Distances beyond this are reported as this far, m...
const CAP: f64 = 5.0;
/// ... and the ground's (the chassis rides about 0.18 m above it).
const GROUND_CAP: f64 = 0.5;

/// The chassis' distance to the heightfield `h` (the chassis at `rel` in
/// its frame): to the nearest of its triangles under the chassis (parry
/// measures no distance to a heightfield as a whole).
fn ground_distance(rel: &Pose, chassis: &Cuboid, h: &HeightField) -> f64 {
    let aabb = chassis.compute_aabb(rel).loosened(GROUND_CAP as f32);
    let mut best = GROUND_CAP as f32;
    h.map_elements_in_local_aabb(&aabb, &mut |_, tri| {
        if let Ok(d) = query::distance(rel, chassis, &Pose::IDENTITY, tri) {
            best = best.min(d);
        }
    });
    best as f64
}

/// The chassis' pose at rest on the terrain at `(x, y)`, heading `yaw`
/// (local frame): the plane through the ground under the four wheels, the
/// chassis its suspension's static sag above it.
pub fn rest_pose(m: &Mission, x: f64, y: f64, yaw: f64) -> (Point, nalgebra::UnitQuaternion<f64>) {
    let p = &m.vehicle.rover;
    let (s, c) = yaw.sin_cos();
    let (a, b) = (p.wheelbase / 2.0, p.width / 2.0);
    let wheel = |u: f64, v: f64| {
        let (wx, wy) = (x + c * u - s * v, y + s * u + c * v);
        m.ground_at(wx, wy)
    };
    let (fl, fr, rl, rr) = (wheel(a, b), wheel(a, -b), wheel(-a, b), wheel(-a, -b));
    let pitch = -((fl + fr) - (rl + rr)) / 2.0 / (2.0 * a);
    let roll = ((fl + rl) - (fr + rr)) / 2.0 / (2.0 * b);
    let attitude = nalgebra::UnitQuaternion::from_euler_angles(roll.atan(), pitch.atan(), yaw);
    let up = attitude * nalgebra::Vector3::z();
    let base = Point::new(x, y, (fl + fr + rl + rr) / 4.0);
    (base + up * ride_height(p), attitude)
}

/// The chassis centre's height above the ground at rest: the wheel radius
/// and the suspension's rest length, less its static sag (rapier's
/// suspension force is its stiffness times the compression times the
/// chassis mass, so four wheels carry the weight at g / (4 stiffness)),
/// plus half the chassis.
fn ride_height(p: &RoverParams) -> f64 {
    let sag = (9.81 / (4.0 * p.suspension_stiffness)).min(0.8 * p.suspension_rest);
    p.wheel_radius + p.suspension_rest - sag + p.chassis_height / 2.0
}

/// Sweep the rover's chassis along the mission's trajectory through
/// `colliders` (the static world as spawned) and the scenario's known
/// obstacles, and the footprint through the ground grid's solid cells (the
/// clearance monitor's view). The clearance limit is the monitor's: contact.
pub fn sweep(m: &Mission, colliders: &[(Obstacle, &Collider, &Transform)]) -> Sweep {
    let p = &m.vehicle.rover;
    let chassis = Cuboid::new(Vec3::new(p.length as f32 / 2.0, p.chassis_height as f32 / 2.0, p.width as f32 / 2.0));
    let tr = &m.trajectory;
    let n = ((tr.length() / SPACING).ceil() as usize).max(1);
    let mut out = Sweep {
        poses: 0,
        min_clearance_m: CAP,
        min_ground_gap_m: CAP,
        min_footprint_clearance_m: CAP,
        contacts: Vec::new(),
    };
    let mut touching = false;
    for k in 0..=n {
        let t = tr.duration() * k as f64 / n as f64;
        let r = tr.sample(t);
        let (centre, attitude) = rest_pose(m, r.position.x, r.position.y, r.yaw);
        let pose = Pose::from_parts(to_bevy(&centre), to_bevy_quat(&attitude));
        out.poses += 1;
        let mut hit: Option<(String, f64)> = None;
        let note = |what: String, d: f64, hit: &mut Option<(String, f64)>| {
            if d <= 0.0 && hit.is_none() {
                *hit = Some((what, d));
            }
        };
        for (what, collider, transform) in colliders {
            let at = Pose::from_parts(transform.translation, transform.rotation);
            let d = match collider.raw.as_heightfield() {
                Some(h) => ground_distance(&at.inv_mul(&pose), &chassis, h),
                None => query::distance(&pose, &chassis, &at, &*collider.raw).unwrap_or(CAP as f32) as f64,
            };
            match what {
                Obstacle::Terrain => {
                    out.min_ground_gap_m = out.min_ground_gap_m.min(d);
                    note("ground".into(), d, &mut hit);
                }
                _ => {
                    out.min_clearance_m = out.min_clearance_m.min(d.min(CAP));
                    note(what.name(m), d, &mut hit);
                }
            }
        }
        if let Some(g) = &m.ground {
            let f = p.footprint_at([centre.x, centre.y], r.yaw);
            let (d, what) = g.footprint_distance(&f, CAP);
            out.min_footprint_clearance_m = out.min_footprint_clearance_m.min(d);
            note(what.map_or("obstacle", |k| k.name()).into(), d, &mut hit);
        }
        for o in m.obstacles.iter().filter(|o| o.known) {
            let d = footprint_shape_distance(m, &o.at(t), &centre, r.yaw);
            out.min_clearance_m = out.min_clearance_m.min(d);
            note(o.name.clone(), d, &mut hit);
        }
        match hit {
            Some((with, distance_m)) if !touching => {
                out.contacts.push(SweepContact { t, position: centre, with, distance_m });
                touching = true;
            }
            Some(_) => {}
            None => touching = false,
        }
    }
    out
}
