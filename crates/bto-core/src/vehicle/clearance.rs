//! Distance from a vehicle to the nearest obstacle of a scene: cloud points
//! (k-d tree), the terrain, and — when the scene plans with solid
//! buildings — the building columns themselves (not dilated).

use crate::geom::Point;
use crate::scene::Scene;
use crate::world::ObstacleMode;

/// Distance from `p` (local frame) to the nearest obstacle, capped at `cap`
/// metres (the building search only looks that far).
pub fn air_clearance(scene: &Scene, p: &Point, cap: f64) -> f64 {
    let s = &scene.surface;
    let mut best = scene.world.clearance_within(p, cap);
    best = best.min((p.z - s.ground_at(p.x, p.y)).max(0.0));
    if scene.world.mode() != ObstacleMode::Solid {
        return best;
    }
    let r = (best / s.cell).ceil() as i64 + 1;
    let cx = ((p.x - s.origin[0]) / s.cell).floor() as i64;
    let cy = ((p.y - s.origin[1]) / s.cell).floor() as i64;
    for j in (cy - r).max(0)..=(cy + r).min(s.ny as i64 - 1) {
        for i in (cx - r).max(0)..=(cx + r).min(s.nx as i64 - 1) {
            let c = j as usize * s.nx + i as usize;
            let roof = s.roof[c];
            if roof.is_nan() {
                continue;
            }
            let x0 = s.origin[0] + i as f64 * s.cell;
            let y0 = s.origin[1] + j as f64 * s.cell;
            let dx = (x0 - p.x).max(0.0).max(p.x - (x0 + s.cell));
            let dy = (y0 - p.y).max(0.0).max(p.y - (y0 + s.cell));
            let dz = (p.z - roof as f64).max(0.0).max(s.ground[c] as f64 - p.z);
            best = best.min((dx * dx + dy * dy + dz * dz).sqrt());
        }
    }
    best
}
