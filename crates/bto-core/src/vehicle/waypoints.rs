//! Waypoints an autopilot can fly. An autopilot does not fly our spline: it
//! flies straight legs between waypoints, and takes a waypoint as reached
//! once within its acceptance radius, heading for the next one from there
//! (it cuts the corner). [`decimate`] keeps the fewest points of a path such
//! that every leg and every cut corner passes the leg check;
//! [`flown_route`] is the route such a mission flies.

use crate::geom::Point;
use crate::scene::Scene;

/// How the waypoints are chosen.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WaypointOptions {
    /// The autopilot's acceptance radius, m.
    pub acceptance: f64,
}

/// Where a route fails the leg check.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RouteProblem {
    /// The straight leg from waypoint `from` to the next.
    Leg { from: usize },
    /// The corner cut at waypoint `at` (from its switch point to the next waypoint).
    Corner { at: usize },
}

/// The air legs' check: free in the planning world (the safe distance, the
/// ceiling, solid buildings) and, sampled every `margin / 2` or closer, at
/// least the safe distance plus `margin` from every obstacle.
pub fn air_leg_check(scene: &Scene, margin: f64) -> impl Fn(&Point, &Point) -> bool + '_ {
    let need = scene.safe + margin.max(0.0);
    let spacing = (margin / 2.0).clamp(0.05, 0.25);
    move |a: &Point, b: &Point| {
        use crate::world::CollisionWorld;
        if !scene.world.segment_free(a, b) {
            return false;
        }
        let n = ((b - a).norm() / spacing).ceil().max(1.0) as usize;
        (0..=n).all(|i| super::air_clearance(scene, &(a + (b - a) * (i as f64 / n as f64)), need + 1.0) >= need)
    }
}

/// Where the autopilot switches from waypoint `k`'s incoming leg to its
/// outgoing one: `acceptance` before `k` on the way in (or the previous
/// switch point, when the leg is shorter).
fn switch_point(from: &Point, to: &Point, acceptance: f64) -> Point {
    let d = to - from;
    let len = d.norm();
    if len <= acceptance { *from } else { to - d * (acceptance / len) }
}

/// The route a mission flies: from the first waypoint, straight at each
/// next one until within its acceptance radius (`acceptance[k]`), then on
/// to the one after; the last waypoint is reached exactly. One point per
/// waypoint: point `k` is where waypoint `k` is taken.
pub fn flown_route(waypoints: &[Point], acceptance: &[f64]) -> Vec<Point> {
    let mut route: Vec<Point> = waypoints.iter().take(1).copied().collect();
    for k in 1..waypoints.len() {
        let from = route[k - 1];
        let r = acceptance.get(k).copied().unwrap_or(0.0);
        route.push(if k + 1 == waypoints.len() { waypoints[k] } else { switch_point(&from, &waypoints[k], r) });
    }
    route
}

/// Every leg and cut corner of `waypoints` that fails `clear`.
pub fn route_problems(
    waypoints: &[Point],
    acceptance: &[f64],
    clear: &dyn Fn(&Point, &Point) -> bool,
) -> Vec<RouteProblem> {
    let mut out = Vec::new();
    for (k, w) in waypoints.windows(2).enumerate() {
        if !clear(&w[0], &w[1]) {
            out.push(RouteProblem::Leg { from: k });
        }
    }
    // The flown route's legs from a switch point on are the cut corners.
    let route = flown_route(waypoints, acceptance);
    for (k, w) in route.windows(2).enumerate().skip(1) {
        if (w[1] - w[0]).norm() > 1e-9 && !clear(&w[0], &w[1]) {
            out.push(RouteProblem::Corner { at: k });
        }
    }
    out
}

/// The smallest acceptance radius a mission asks for, m: autopilots read
/// 0 as "use my default" (PX4's NAV_ACC_RAD, ArduPilot's WPNAV_RADIUS,
/// both about 2 m), so a waypoint to be flown through gets this instead.
pub const MIN_ACCEPTANCE: f64 = 0.1;

/// Kept points of a path and the acceptance radius of each.
#[derive(Debug, Clone, PartialEq)]
pub struct Decimated {
    /// Indices into the path, first and last included.
    pub keep: Vec<usize>,
    /// Acceptance radius per kept point, m: the requested one, smaller
    /// where even the path's own points would cut a corner too close.
    pub acceptance: Vec<f64>,
}

/// The fewest points of `path` such that every straight leg between them
/// passes `strict` (the safe distance plus a margin) — or, where the path
/// itself runs closer than that so that no leg longer than one step would,
/// `clear` (the planner's own safe distance) — and every corner the
/// autopilot cuts within its acceptance radius passes `clear`.
/// Consecutive points of the path are always kept as a leg (the planner
/// checked them), so where nothing coarser is safe the mission keeps the
/// path's own points; where even those would cut a corner too close, that
/// waypoint's acceptance radius shrinks (to [`MIN_ACCEPTANCE`]).
pub fn decimate(
    path: &[Point],
    o: &WaypointOptions,
    strict: &dyn Fn(&Point, &Point) -> bool,
    clear: &dyn Fn(&Point, &Point) -> bool,
) -> Decimated {
    let mut keep = farthest_legs(path, strict, clear);
    let mut acceptance = vec![o.acceptance; keep.len()];
    // Corners the autopilot would cut into an obstacle: keep more of the
    // path's points around them until they clear, up to the first corner
    // where nothing is left to add. A change at `at` also moves the corner
    // before it, so the search resumes there.
    let mut from = 1;
    loop {
        let pts: Vec<Point> = keep.iter().map(|&k| path[k]).collect();
        let Some(at) = first_bad_corner(&pts, &acceptance, clear, from) else { break };
        let before = added_between(&mut keep, &mut acceptance, at - 1, o.acceptance);
        let after = added_between(&mut keep, &mut acceptance, at + usize::from(before), o.acceptance);
        if !(before || after) {
            break;
        }
        from = at.saturating_sub(1).max(1);
    }
    // Where that is not enough: a smaller acceptance radius (radii only
    // shrink, so this ends).
    let pts: Vec<Point> = keep.iter().map(|&k| path[k]).collect();
    let mut from = 1;
    while let Some(at) = first_bad_corner(&pts, &acceptance, clear, from) {
        if acceptance[at] <= MIN_ACCEPTANCE {
            from = at + 1;
            continue;
        }
        acceptance[at] = (acceptance[at] / 2.0).max(MIN_ACCEPTANCE);
        from = at.saturating_sub(1).max(1);
    }
    // The points added round a corner come as clusters a path step apart,
    // legs an autopilot cannot resolve: merge them.
    resolve_short_legs(path, &mut keep, &mut acceptance, strict, clear);
    Decimated { keep, acceptance }
}

/// No leg shorter than the acceptance radius of the waypoint it leads to:
/// an autopilot takes such a waypoint at once (or stops at each), so the
/// mission would not say what it flies. A waypoint next to a short leg is
/// dropped where it adds nothing (the leg that replaces it keeps the
/// margin of the two it replaces, and the route has no more failed legs or
/// corners than before); what
/// remains gets the leg's length as its radius; and a leg shorter than even
/// [`MIN_ACCEPTANCE`] (a duplicate waypoint) loses one of its ends where the
/// leg that replaces it passes `clear`.
fn resolve_short_legs(
    path: &[Point],
    keep: &mut Vec<usize>,
    acceptance: &mut Vec<f64>,
    strict: &dyn Fn(&Point, &Point) -> bool,
    clear: &dyn Fn(&Point, &Point) -> bool,
) {
    let pts = |keep: &[usize]| -> Vec<Point> { keep.iter().map(|&k| path[k]).collect() };
    let leg = |keep: &[usize], k: usize| (path[keep[k]] - path[keep[k - 1]]).norm();
    let problems = |keep: &[usize], acc: &[f64]| route_problems(&pts(keep), acc, clear).len();
    let mut now = problems(keep, acceptance);
    let mut k = 1;
    while k + 1 < keep.len() {
        let short = leg(keep, k) < acceptance[k] || leg(keep, k + 1) < acceptance[k + 1];
        let (a, b, c) = (path[keep[k - 1]], path[keep[k]], path[keep[k + 1]]);
        // The leg that replaces two keeps their margin: `strict`, or, where
        // neither had it, `clear`.
        let kept_margin = strict(&a, &c) || (!strict(&a, &b) && !strict(&b, &c) && clear(&a, &c));
        if short && kept_margin {
            let (mut kt, mut at) = (keep.clone(), acceptance.clone());
            kt.remove(k);
            at.remove(k);
            let after = problems(&kt, &at);
            if after <= now {
                (*keep, *acceptance, now) = (kt, at, after);
                k = k.saturating_sub(1).max(1);
                continue;
            }
        }
        k += 1;
    }
    for (k, r) in acceptance.iter_mut().enumerate().skip(1) {
        *r = r.min(leg(keep, k)).max(MIN_ACCEPTANCE);
    }
    let mut k = 1;
    while k < keep.len() && keep.len() > 2 {
        if leg(keep, k) >= MIN_ACCEPTANCE {
            k += 1;
            continue;
        }
        // Drop the later end, or the earlier one at the mission's end.
        let drop = if k + 1 < keep.len() { k } else { k - 1 };
        if drop == 0 || !clear(&path[keep[drop - 1]], &path[keep[drop + 1]]) {
            k += 1;
            continue;
        }
        keep.remove(drop);
        acceptance.remove(drop);
        if drop < keep.len() {
            acceptance[drop] =
                acceptance[drop].min((path[keep[drop]] - path[keep[drop - 1]]).norm()).max(MIN_ACCEPTANCE);
        }
    }
}

/// The first waypoint from `from` on whose cut corner (the flown leg from
/// its switch point) fails `clear`.
fn first_bad_corner(
    waypoints: &[Point],
    acceptance: &[f64],
    clear: &dyn Fn(&Point, &Point) -> bool,
    from: usize,
) -> Option<usize> {
    let route = flown_route(waypoints, acceptance);
    (from.max(1)..route.len().saturating_sub(1))
        .find(|&k| (route[k + 1] - route[k]).norm() > 1e-9 && !clear(&route[k], &route[k + 1]))
}

/// Greedy: from each kept point, the farthest point reachable by one leg
/// that passes `strict` (or, when not even two steps do, `clear`).
fn farthest_legs(
    path: &[Point],
    strict: &dyn Fn(&Point, &Point) -> bool,
    clear: &dyn Fn(&Point, &Point) -> bool,
) -> Vec<usize> {
    if path.len() <= 2 {
        return (0..path.len()).collect();
    }
    let mut keep = vec![0usize];
    let mut i = 0;
    while i + 1 < path.len() {
        let mut j = i + 1;
        while j + 1 < path.len() && strict(&path[i], &path[j + 1]) {
            j += 1;
        }
        if j == i + 1 {
            while j + 1 < path.len() && clear(&path[i], &path[j + 1]) {
                j += 1;
            }
        }
        keep.push(j);
        i = j;
    }
    keep
}

/// Put the path point halfway between kept points `k` and `k + 1` back in
/// (with acceptance radius `r`); `false` when they are neighbours on the path.
fn added_between(keep: &mut Vec<usize>, acceptance: &mut Vec<f64>, k: usize, r: f64) -> bool {
    let (a, b) = (keep[k], keep[k + 1]);
    if b - a < 2 {
        return false;
    }
    keep.insert(k + 1, (a + b) / 2);
    acceptance.insert(k + 1, r);
    true
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// A wall x ∈ [4, 6], y ≤ 8 (a leg is clear when it keeps 0.5 m from it).
    fn clear_of_wall(a: &Point, b: &Point) -> bool {
        let n = 200;
        (0..=n).all(|i| {
            let p = a + (b - a) * (i as f64 / n as f64);
            let dx = (4.0 - p.x).max(0.0).max(p.x - 6.0);
            let dy = (p.y - 8.0).max(0.0);
            (dx * dx + dy * dy).sqrt() >= 0.5
        })
    }

    #[test]
    fn a_straight_path_keeps_its_ends_and_a_bent_one_its_corner() {
        let line: Vec<Point> = (0..=20).map(|i| Point::new(0.0, i as f64, 0.0)).collect();
        let o = WaypointOptions { acceptance: 1.0 };
        assert_eq!(decimate(&line, &o, &|_, _| true, &|_, _| true).keep, vec![0, 20]);
        // Up x = 2, over the wall's end at y = 9, down x = 8.
        let mut bent: Vec<Point> = (0..=9).map(|i| Point::new(2.0, i as f64, 0.0)).collect();
        bent.extend((1..=6).map(|i| Point::new(2.0 + i as f64, 9.0, 0.0)));
        bent.extend((0..9).rev().map(|i| Point::new(8.0, i as f64, 0.0)));
        let d = decimate(&bent, &o, &clear_of_wall, &clear_of_wall);
        assert!(d.keep.len() < bent.len() / 3, "{:?}", d.keep);
        let pts: Vec<Point> = d.keep.iter().map(|&k| bent[k]).collect();
        assert!(route_problems(&pts, &d.acceptance, &clear_of_wall).is_empty());
    }

    #[test]
    fn a_wide_acceptance_radius_keeps_more_points_at_a_tight_corner() {
        let mut bent: Vec<Point> = (0..=90).map(|i| Point::new(2.0, i as f64 * 0.1, 0.0)).collect();
        bent.extend((1..=60).map(|i| Point::new(2.0 + i as f64 * 0.1, 9.0, 0.0)));
        bent.extend((0..90).rev().map(|i| Point::new(8.0, i as f64 * 0.1, 0.0)));
        let narrow = decimate(&bent, &WaypointOptions { acceptance: 0.2 }, &clear_of_wall, &clear_of_wall);
        let wide = decimate(&bent, &WaypointOptions { acceptance: 3.0 }, &clear_of_wall, &clear_of_wall);
        assert!(wide.keep.len() > narrow.keep.len(), "{} vs {}", wide.keep.len(), narrow.keep.len());
        let pts: Vec<Point> = wide.keep.iter().map(|&k| bent[k]).collect();
        assert!(route_problems(&pts, &wide.acceptance, &clear_of_wall).is_empty());
    }

    /// Random paths around random round obstacles: no kept leg and no cut
    /// corner comes closer than the clearance the check asks for.
    #[test]
    fn no_leg_or_cut_corner_of_random_paths_comes_too_close() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        for _ in 0..40 {
            let posts: Vec<Point> =
                (0..6).map(|_| Point::new(rng.random_range(0.0..40.0), rng.random_range(0.0..40.0), 0.0)).collect();
            let dist = |p: &Point| posts.iter().map(|c| (p - c).norm() - 1.0).fold(f64::INFINITY, f64::min);
            let clear = |a: &Point, b: &Point| {
                let n = ((b - a).norm() / 0.05).ceil().max(1.0) as usize;
                (0..=n).all(|i| dist(&(a + (b - a) * (i as f64 / n as f64))) >= 0.8)
            };
            // A random walk that keeps its own points clear.
            let mut path = vec![Point::new(0.0, 0.0, 0.0)];
            for _ in 0..5000 {
                if path.len() >= 300 {
                    break;
                }
                let last = *path.last().unwrap();
                let step = Point::new(rng.random_range(-0.1..0.5), rng.random_range(-0.1..0.5), 0.0);
                let next = last + step;
                if clear(&last, &next) {
                    path.push(next);
                }
                if path.len() > 1 && rng.random::<f64>() < 0.01 {
                    break;
                }
            }
            if path.len() < 3 {
                continue;
            }
            let o = WaypointOptions { acceptance: rng.random_range(0.2..2.0) };
            let d = decimate(&path, &o, &clear, &clear);
            assert_resolvable(&path, &d);
            let pts: Vec<Point> = d.keep.iter().map(|&k| path[k]).collect();
            assert_eq!((d.keep[0], *d.keep.last().unwrap()), (0, path.len() - 1));
            // From the first switch point on, what is flown; and every leg.
            let route = flown_route(&pts, &d.acceptance);
            for w in route.windows(2).skip(1).chain(pts.windows(2)) {
                let n = ((w[1] - w[0]).norm() / 0.01).ceil().max(1.0) as usize;
                for i in 0..=n {
                    let p = w[0] + (w[1] - w[0]) * (i as f64 / n as f64);
                    assert!(dist(&p) >= 0.8 - 0.03, "{p:?} at {:.3}", dist(&p));
                }
            }
        }
    }

    /// Every leg at least as long as the acceptance radius of the waypoint
    /// it leads to, and no duplicate waypoints.
    fn assert_resolvable(path: &[Point], d: &Decimated) {
        for k in 1..d.keep.len() {
            let leg = (path[d.keep[k]] - path[d.keep[k - 1]]).norm();
            assert!(leg >= d.acceptance[k] - 1e-9, "leg {k}: {leg:.3} m < acceptance {:.3} m", d.acceptance[k]);
            assert!(leg >= MIN_ACCEPTANCE - 1e-9, "leg {k}: {leg:.3} m");
        }
    }

    #[test]
    fn no_leg_is_shorter_than_its_acceptance_radius_and_no_waypoint_repeats() {
        // A wide radius at a tight corner: the old rule clustered the
        // path's own points there.
        let mut bent: Vec<Point> = (0..=90).map(|i| Point::new(2.0, i as f64 * 0.1, 0.0)).collect();
        bent.extend((1..=60).map(|i| Point::new(2.0 + i as f64 * 0.1, 9.0, 0.0)));
        bent.extend((0..90).rev().map(|i| Point::new(8.0, i as f64 * 0.1, 0.0)));
        let d = decimate(&bent, &WaypointOptions { acceptance: 2.5 }, &clear_of_wall, &clear_of_wall);
        assert_resolvable(&bent, &d);
        let pts: Vec<Point> = d.keep.iter().map(|&k| bent[k]).collect();
        assert!(route_problems(&pts, &d.acceptance, &clear_of_wall).is_empty());
        // A path with a repeated point and one 5 cm on.
        let mut line: Vec<Point> = (0..=10).map(|i| Point::new(0.0, i as f64, 0.0)).collect();
        line.insert(5, line[5]);
        line.insert(7, line[6] + Point::new(0.05, 0.0, 0.0));
        let zigzag = |a: &Point, b: &Point| (a - b).norm() < 1.5;
        let d = decimate(&line, &WaypointOptions { acceptance: 2.0 }, &zigzag, &zigzag);
        assert_resolvable(&line, &d);
    }

    #[test]
    fn the_flown_route_cuts_corners_by_the_acceptance_radius() {
        let w = [Point::new(0.0, 0.0, 0.0), Point::new(10.0, 0.0, 0.0), Point::new(10.0, 10.0, 0.0)];
        let r = flown_route(&w, &[2.0; 3]);
        assert_eq!(r.len(), 3);
        assert!((r[1] - Point::new(8.0, 0.0, 0.0)).norm() < 1e-12);
        assert_eq!(r[2], w[2], "the last waypoint is reached");
    }
}
