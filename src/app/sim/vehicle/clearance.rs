//! Distances from the vehicle to the world as the clearance monitor and
//! the planning sweep measure them (one rule for both).

use bto_core::Point;

use super::state::Mission;

/// Obstacles farther than this are reported as this far, m.
pub const CLEARANCE_CAP: f64 = 5.0;

/// Distance from a rover's footprint at `p` (heading `yaw`) to the solid
/// `s`, across the band of heights it runs into: the least over points
/// along the footprint's edges, 5 cm apart, and its centre (a convex
/// solid the footprint does not overlap is nearest its edge).
pub fn footprint_shape_distance(m: &Mission, s: &bto_core::world::Shape, p: &Point, yaw: f64) -> f64 {
    let r = &m.vehicle.rover;
    let (lo, hi) = m.ground.as_ref().map_or((r.climb_height(), r.height), |g| g.obstacle_band());
    let z0 = m.ground.as_ref().map_or(p.z, |g| g.ground_at(p.x, p.y));
    let heights = [z0 + lo, z0 + (lo + hi) / 2.0, z0 + hi];
    // Far from the footprint: its centre's distance less its radius.
    let f = r.footprint_at([p.x, p.y], yaw);
    let far = heights.iter().map(|z| s.distance(&Point::new(p.x, p.y, *z))).fold(f64::INFINITY, f64::min);
    if far - f.radius() > CLEARANCE_CAP {
        return far - f.radius();
    }
    let (sn, cs) = yaw.sin_cos();
    let [hx, hy] = f.half;
    let corners = [[hx, hy], [-hx, hy], [-hx, -hy], [hx, -hy]];
    let mut best = far;
    for k in 0..4 {
        let (a, b) = (corners[k], corners[(k + 1) % 4]);
        let n = (((b[0] - a[0]).hypot(b[1] - a[1]) / 0.05).ceil() as usize).max(1);
        for i in 0..n {
            let w = i as f64 / n as f64;
            let (u, v) = (a[0] + (b[0] - a[0]) * w, a[1] + (b[1] - a[1]) * w);
            let (x, y) = (p.x + cs * u - sn * v, p.y + sn * u + cs * v);
            for z in heights {
                best = best.min(s.distance(&Point::new(x, y, z)));
            }
        }
    }
    best.max(0.0)
}
