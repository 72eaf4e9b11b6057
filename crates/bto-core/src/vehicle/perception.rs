//! What a LiDAR step's rays tell the vehicle, in firing order: each ray's
//! report (the sensor's dropout and noise on the true range), the sensed
//! map updated with it, and its return kept for a view. Rays cast on the
//! grid ([`cast_on_grid`]) and rays a caller casts itself (the physics
//! engine's, where there is no grid) are taken in the same way
//! ([`Perceiving::ray`]).

use std::collections::VecDeque;

use super::lidar::{Draws, Lidar};
use crate::geom::Point;
use crate::world::caster::GridCaster;
use crate::world::{GroundGrid, MovingShape, SensedMap, Shape};

/// How the rays update the sensed map.
#[derive(Debug, Clone, Copy)]
pub enum Mapping<'a> {
    /// The map is the volume (a quadrotor's): a return that the prior map
    /// lacks marks its voxel, every ray clears the voxels it passes
    /// through, and one that finds nothing in range clears its whole
    /// length.
    Volume,
    /// The map is the plane of this ground grid (a rover's): a return
    /// blocks when it lies between the step the rover climbs and its
    /// height above the ground; a ray that ends no higher than that band
    /// clears the cells it crossed.
    Flat(&'a GroundGrid),
    /// The map is left as it is.
    Unmapped,
}

/// The latest returns with the time of each, at most a number of them
/// (the oldest go first).
#[derive(Debug, Clone, Default)]
pub struct RecentReturns {
    items: VecDeque<(Point, f32)>,
    cap: usize,
}

impl RecentReturns {
    pub fn new(cap: usize) -> Self {
        Self { items: VecDeque::new(), cap }
    }

    pub fn push(&mut self, end: Point, t: f32) {
        if self.cap == 0 {
            return;
        }
        if self.items.len() >= self.cap {
            self.items.pop_front();
        }
        self.items.push_back((end, t));
    }

    /// Those older than `age` at time `t` forgotten.
    pub fn forget_older(&mut self, t: f32, age: f32) {
        while self.items.front().is_some_and(|(_, at)| t - at > age) {
            self.items.pop_front();
        }
    }

    pub fn len(&self) -> usize {
        self.items.len()
    }

    pub fn is_empty(&self) -> bool {
        self.items.is_empty()
    }

    /// Oldest first.
    pub fn iter(&self) -> impl Iterator<Item = &(Point, f32)> + '_ {
        self.items.iter()
    }
}

/// One step's rays being taken in: where they update the map and keep
/// their returns.
#[derive(Debug)]
pub struct Perceiving<'a> {
    pub map: &'a mut SensedMap,
    pub mapping: Mapping<'a>,
    /// The scenario's obstacles (a return from one that is not `known`
    /// marks the map) and which of them a ray has hit.
    pub obstacles: &'a [MovingShape],
    pub seen: &'a mut [bool],
    pub returns: &'a mut RecentReturns,
    /// Every return of the step, when a recording wants them.
    pub log: Option<&'a mut Vec<[f32; 3]>>,
    /// The sensor's position and range, and the step's time.
    pub origin: Point,
    pub range: f64,
    pub t: f32,
    /// Returns taken so far.
    pub hits: u32,
}

/// A ray's true hit: its distance and which of the scenario's obstacles
/// it met (none: the static world).
pub type TrueHit = Option<(f32, Option<usize>)>;

impl Perceiving<'_> {
    /// One ray along the unit `dir`: its true hit and its report
    /// (`measured`, the sensor's draws applied to that hit).
    pub fn ray(&mut self, dir: &Point, hit: TrueHit, measured: Option<f64>) {
        let which = hit.and_then(|h| h.1);
        let new = which.is_some_and(|i| self.obstacles.get(i).is_some_and(|o| !o.known));
        let origin = self.origin;
        match measured {
            Some(r) => {
                let end = origin + dir * r;
                self.hits += 1;
                if let Some(seen) = which.and_then(|i| self.seen.get_mut(i)) {
                    *seen = true;
                }
                self.returns.push(end, self.t);
                if let Some(log) = &mut self.log {
                    log.push([end.x as f32, end.y as f32, end.z as f32]);
                }
                match self.mapping {
                    Mapping::Volume => self.map.integrate(&origin, &end, new),
                    Mapping::Flat(g) => integrate_flat(g, self.map, &origin, &end, new),
                    Mapping::Unmapped => {}
                }
            }
            // Nothing within range: the whole ray is free (a lost return
            // says nothing).
            None if hit.is_none() && matches!(self.mapping, Mapping::Volume) => {
                self.map.integrate(&origin, &(origin + dir * self.range), false);
            }
            None => {}
        }
    }
}

/// A rover's flat map (see [`Mapping::Flat`]).
fn integrate_flat(g: &GroundGrid, map: &mut SensedMap, origin: &Point, end: &Point, new: bool) {
    // Far (1 µm) beyond the rounding of the ground's interpolation.
    const MARGIN: f64 = 1e-6;
    let (lo, hi) = g.obstacle_band();
    // The bounds on the ground below the return settle most rays without
    // its height (the heights are megabytes; their bounds stay in the
    // cache): a return above the band wherever the ground is, or one that
    // the map lacks no reason to mark and below the band wherever it is.
    let (below, above) = g.ground_bounds_at(end.x, end.y);
    if end.z - hi > above + MARGIN {
        return;
    }
    let blocks = if new || end.z - hi >= below - MARGIN {
        let h = end.z - g.ground_at(end.x, end.y);
        if h > hi {
            return;
        }
        new && h > lo
    } else {
        false
    };
    let flat = |p: &Point| Point::new(p.x, p.y, 0.5 * map.resolution());
    map.integrate(&flat(origin), &flat(end), blocks);
}

/// The step's rays along the unit `dirs` from `into.origin`, cast on the
/// grid with `shapes` (the scenario's obstacles where they are now, in
/// the order of `into.obstacles`) and taken in ray by ray while the
/// caster's helper casts the rest. The sensor's draws for them (and the
/// rays it fires at `next`, a Mid-360's) are made alongside, those the
/// helper made ahead between the steps first; once the step is cast, the
/// helper is lent as many draws again for the next.
pub fn cast_on_grid(
    caster: &mut GridCaster,
    lidar: &mut Lidar,
    into: &mut Perceiving<'_>,
    dirs: &[Point],
    shapes: &[Shape],
    next: f64,
) {
    if let Some(lent) = caster.take_idle::<Draws>() {
        lidar.take_back(lent);
    }
    let params = lidar.params;
    let draws = lidar.start_draws_ahead(dirs.len(), next);
    let origin = into.origin;
    let draws = caster.cast_each(&origin, dirs, params.range, shapes, draws, |k, cast, draws| {
        let hit = match cast.shape {
            Some((t, i)) => Some((t, Some(i))),
            None => cast.hit.map(|t| (t, None)),
        };
        let measured = params.apply(draws.out[k], hit.map(|h| h.0 as f64));
        into.ray(&dirs[k], hit, measured);
    });
    lidar.end_draws(draws);
    if caster.helped().is_some() {
        caster.post_idle(lidar.lend_draws(dirs.len()));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::Aabb;
    use crate::world::Motion;

    fn obstacles() -> Vec<MovingShape> {
        let b = |name: &str, known| MovingShape {
            name: name.into(),
            shape: Shape::Sphere { center: Point::new(10.0, 0.0, 2.0), radius: 1.0 },
            motion: Motion::Still,
            known,
        };
        vec![b("known", true), b("unknown", false)]
    }

    struct Parts {
        map: SensedMap,
        seen: Vec<bool>,
        returns: RecentReturns,
        log: Vec<[f32; 3]>,
    }

    fn parts() -> Parts {
        let bounds = Aabb::new(Point::repeat(-50.0), Point::repeat(50.0));
        Parts {
            map: SensedMap::new(0.5, 1.0, bounds),
            seen: vec![false; 2],
            returns: RecentReturns::new(3),
            log: vec![],
        }
    }

    fn perceiving<'a>(p: &'a mut Parts, mapping: Mapping<'a>, obstacles: &'a [MovingShape]) -> Perceiving<'a> {
        Perceiving {
            map: &mut p.map,
            mapping,
            obstacles,
            seen: &mut p.seen,
            returns: &mut p.returns,
            log: Some(&mut p.log),
            origin: Point::new(0.0, 0.0, 2.0),
            range: 30.0,
            t: 1.0,
            hits: 0,
        }
    }

    /// A return from an obstacle the prior map lacks marks the map; one
    /// from a known obstacle or the static world does not; a ray that
    /// finds nothing clears the voxels on its whole length; a lost return
    /// says nothing.
    #[test]
    fn returns_mark_and_rays_clear_the_volume() {
        let obs = obstacles();
        let mut p = parts();
        let x = Point::x();
        {
            let mut into = perceiving(&mut p, Mapping::Volume, &obs);
            into.ray(&x, Some((9.0, Some(0))), Some(9.0));
            assert_eq!(into.map.len(), 0, "a known obstacle's return");
            into.ray(&x, Some((9.0, None)), Some(9.0));
            assert_eq!(into.map.len(), 0, "the static world's return");
            into.ray(&x, Some((9.0, Some(1))), Some(9.0));
            into.ray(&x, Some((9.0, Some(1))), Some(9.0));
            assert_eq!(into.map.len(), 1, "an unknown obstacle's returns");
            // A lost return (the draws dropped it) leaves the map.
            into.ray(&x, Some((9.0, Some(1))), None);
            into.ray(&x, Some((9.0, None)), None);
            assert_eq!(into.map.len(), 1);
            assert_eq!(into.hits, 4);
            // Rays that find nothing pass through the voxel until its
            // evidence is spent.
            for _ in 0..4 {
                into.ray(&x, None, None);
            }
            assert_eq!(into.map.len(), 0, "cleared by rays through it");
        }
        assert_eq!(p.seen, [true, true]);
        assert_eq!(p.log.len(), 4);
        assert_eq!(p.log[0], [9.0, 0.0, 2.0]);
        // The view keeps the last three.
        assert_eq!(p.returns.len(), 3);
    }

    #[test]
    fn recent_returns_forget_the_old_and_the_oldest() {
        let mut r = RecentReturns::new(2);
        for k in 0..3 {
            r.push(Point::repeat(k as f64), k as f32);
        }
        assert_eq!(r.iter().map(|(_, t)| *t).collect::<Vec<_>>(), [1.0, 2.0]);
        r.forget_older(2.5, 1.0);
        assert_eq!(r.iter().map(|(_, t)| *t).collect::<Vec<_>>(), [2.0]);
        r.forget_older(10.0, 1.0);
        assert!(r.is_empty());
        let mut none = RecentReturns::new(0);
        none.push(Point::zeros(), 0.0);
        assert!(none.is_empty());
    }

    /// A rover's flat map: a return in the band above the ground blocks
    /// its cell, one above the band is ignored, one on the ground clears
    /// the way to it; a ray that finds nothing leaves the plane as it is.
    #[test]
    fn a_flat_map_holds_what_blocks_a_rover() {
        let mut pts = Vec::new();
        for i in 0..120 {
            for j in 0..80 {
                pts.push([i as f64 * 0.25 - 15.0, j as f64 * 0.25 - 10.0, 0.0]);
            }
        }
        let cloud =
            crate::cloud::PointCloud::from_file_coords("plane", pts.iter().copied(), pts.len(), Default::default())
                .unwrap();
        let g = crate::world::ground::test_grid(&cloud);
        let (lo, hi) = g.obstacle_band();
        let obs = obstacles();
        let mut p = parts();
        let mut into = perceiving(&mut p, Mapping::Flat(&g), &obs);
        into.origin = Point::new(0.0, 0.0, 1.0);
        let to = |x: f64, z: f64| {
            let d = Point::new(x, 0.0, z) - Point::new(0.0, 0.0, 1.0);
            (d.normalize(), d.norm())
        };
        // Above the band: ignored.
        let (d, r) = to(8.0, hi + 0.3);
        into.ray(&d, Some((r as f32, Some(1))), Some(r));
        assert_eq!(into.map.len(), 0);
        // In the band: blocks.
        let (d, r) = to(8.0, (lo + hi) / 2.0);
        into.ray(&d, Some((r as f32, Some(1))), Some(r));
        assert_eq!(into.map.len(), 1);
        // Nothing found: the plane is left alone.
        into.ray(&d, None, None);
        assert_eq!(into.map.len(), 1);
        // Returns on the ground beyond it clear the way through it (a
        // return's evidence outweighs one pass).
        let (d, r) = to(12.0, 0.0);
        into.ray(&d, Some((r as f32, None)), Some(r));
        assert_eq!(into.map.len(), 1);
        into.ray(&d, Some((r as f32, None)), Some(r));
        assert_eq!(into.map.len(), 0, "ground returns beyond clear it");
    }
}
