//! Distance from a vehicle to the nearest obstacle of a scene: cloud points
//! (k-d tree), the terrain, and — when the scene plans with solid
//! buildings — the building columns themselves (not dilated).

use crate::geom::Point;
use crate::kd::KdIndex;
use crate::scene::Scene;
use crate::world::ObstacleMode;

/// Distance from `p` (local frame) to the nearest obstacle, capped at `cap`
/// metres (the building search only looks that far).
pub fn air_clearance(scene: &Scene, p: &Point, cap: f64) -> f64 {
    with_surface(scene, p, scene.world.clearance_within(p, cap))
}

/// [`air_clearance`] along a path: the same distance, with the cloud
/// points' part from `near` (see [`NearPoints`]).
pub fn air_clearance_near(scene: &Scene, near: &mut NearPoints, p: &Point, cap: f64) -> f64 {
    with_surface(scene, p, near.clearance(scene.world.index(), p, cap))
}

/// `points` (the distance to the nearest cloud point, capped) with the
/// terrain and, in solid mode, the building columns.
fn with_surface(scene: &Scene, p: &Point, points: f64) -> f64 {
    let s = &scene.surface;
    let mut best = points;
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

/// How far from the last k-d query [`NearPoints`] answers without another, m.
const SKIN: f64 = 0.25;

/// The cloud points near a moving vehicle, so that its clearance needs a
/// k-d query only every [`SKIN`] metres instead of every step, and stays
/// exact.
///
/// At an anchor `a` with capped clearance `c = min(d(a), cap)` it keeps
/// every point within `c + 2·SKIN`. For a position `p` less than `SKIN`
/// from `a`, the point nearest to `p`, when nearer than `cap`, lies within
/// `min(d(a) + δ, cap) + δ < c + 2·SKIN` of `a` (δ = |p − a|, the distance
/// being 1-Lipschitz): it is among the kept points, and their minimum is
/// the clearance. When none is nearer than `cap`, the minimum is at least
/// `cap`. Flying 1–5 m from facades that is a scan of a few hundred points
/// a step against a k-d query of about a microsecond.
#[derive(Debug, Clone, Default)]
pub struct NearPoints {
    /// The last query's position and cap.
    anchor: Option<(Point, f64)>,
    x: Vec<f32>,
    y: Vec<f32>,
    z: Vec<f32>,
    /// Queries made (for tests and benchmarks).
    pub queries: usize,
}

impl NearPoints {
    /// Distance from `p` to the nearest point of `index`, at most `cap`
    /// ([`crate::world::CloudWorld::clearance_within`]'s answer). `index`
    /// must be the same from call to call (a new one needs a new tracker).
    pub fn clearance(&mut self, index: &KdIndex, p: &Point, cap: f64) -> f64 {
        let fresh = self.anchor.is_some_and(|(a, c)| c == cap && (p - a).norm() < SKIN);
        if !fresh {
            let at = index.nearest_within(p, cap).map_or(cap, |d| d.min(cap));
            let near = index.points_within(p, at + 2.0 * SKIN);
            self.x = near.iter().map(|q| q[0]).collect();
            self.y = near.iter().map(|q| q[1]).collect();
            self.z = near.iter().map(|q| q[2]).collect();
            self.anchor = Some((*p, cap));
            self.queries += 1;
        }
        let (qx, qy, qz) = (p.x as f32, p.y as f32, p.z as f32);
        let mut best = f32::INFINITY;
        for ((x, y), z) in self.x.iter().zip(&self.y).zip(&self.z) {
            let (dx, dy, dz) = (x - qx, y - qy, z - qz);
            best = best.min(dx * dx + dy * dy + dz * dz);
        }
        (best as f64).max(0.0).sqrt().min(cap)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    #[test]
    fn near_points_give_the_k_d_clearance_along_a_wandering_path() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        // A wall, a floor and scattered points.
        let mut pts: Vec<[f32; 3]> = Vec::new();
        for i in 0..60 {
            for j in 0..30 {
                pts.push([i as f32 * 0.2, 3.0, j as f32 * 0.2]);
                pts.push([i as f32 * 0.2, j as f32 * 0.2 - 3.0, 0.0]);
            }
        }
        for _ in 0..300 {
            pts.push([rng.random_range(-5.0..17.0), rng.random_range(-8.0..12.0), rng.random_range(0.0..9.0)]);
        }
        let index = KdIndex::build(&pts).unwrap();
        let mut near = NearPoints::default();
        let mut p = Point::new(1.0, 0.0, 1.0);
        let brute = |p: &Point, cap: f64| {
            pts.iter()
                .map(|q| {
                    ((q[0] as f64 - p.x).powi(2) + (q[1] as f64 - p.y).powi(2) + (q[2] as f64 - p.z).powi(2)).sqrt()
                })
                .fold(cap, f64::min)
        };
        let steps = 20_000;
        for k in 0..steps {
            // Small steps, now and then a jump, and a smaller cap a while.
            let step = if k % 5000 == 4999 { 3.0 } else { 0.02 };
            p += Point::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0))
                .normalize()
                * step;
            p.x = p.x.clamp(-6.0, 18.0);
            p.y = p.y.clamp(-9.0, 13.0);
            p.z = p.z.clamp(-1.0, 10.0);
            let cap = if (8000..9000).contains(&k) { 1.0 } else { 5.0 };
            let got = near.clearance(&index, &p, cap);
            let want = index.nearest_within(&p, cap).map_or(cap, |d| d.min(cap));
            assert!((got - want).abs() < 1e-5, "step {k} at {p:?}: {got} against {want}");
            assert!((got - brute(&p, cap)).abs() < 1e-4, "step {k}: {got} against brute force");
        }
        // Far fewer queries than steps.
        assert!(near.queries < steps / 5, "{} queries", near.queries);
    }
}
