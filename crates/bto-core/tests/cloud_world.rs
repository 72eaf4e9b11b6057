//! The point-cloud collision world, the density analysis and 3D planning
//! on real and generated cities, checked by brute force.

mod common;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use bto_core::cloud::city::{CityParams, generate};
use bto_core::cloud::{Attributes, PointCloud, analyze_density};
use bto_core::geom::Aabb;
use bto_core::scene::{ObstacleChoice, SceneOptions, build_scene};
use bto_core::world::surface::{SurfaceModel, SurfaceParams};
use bto_core::world::verify::{BruteForceClearance, RoofCheck};
use bto_core::world::{CloudWorld, KdIndex, ObstacleMode};
use bto_core::{CollisionWorld, Control, Pipeline, PipelineParams, PlanParams, Point, StageName};
use common::cloud::*;

fn cloud_from(points: Vec<[f64; 3]>) -> PointCloud {
    let n = points.len();
    PointCloud::from_file_coords("test", points.into_iter(), n, Attributes::default()).unwrap()
}

/// A flat world with only the points given (no floor below z = -100).
fn world_of(cloud: &PointCloud, safe: f64) -> CloudWorld {
    let mut surface = SurfaceModel::build(cloud, &SurfaceParams::for_safe_distance(safe)).unwrap();
    surface.ground.iter_mut().for_each(|g| *g = -1000.0);
    let b = cloud.local_bounds();
    let bounds = Aabb {
        min: [b.min[0] - 50.0, b.min[1] - 50.0, b.min[2] - 50.0],
        max: [b.max[0] + 50.0, b.max[1] + 50.0, b.max[2] + 50.0],
    };
    CloudWorld::new(KdIndex::build(&cloud.points).unwrap(), &surface, safe, bounds, ObstacleMode::Points)
}

#[test]
fn density_of_a_regular_grid_is_its_spacing() {
    let mut pts = Vec::new();
    for i in 0..60 {
        for j in 0..60 {
            pts.push([i as f64 * 0.5 + 1000.0, j as f64 * 0.5, 3.0]);
        }
    }
    let c = cloud_from(pts);
    let idx = KdIndex::build(&c.points).unwrap();
    let d = analyze_density(&c, &idx, 3, 0.25);
    // The 3rd nearest neighbour of a grid point is 0.5 away (4 neighbours at 0.5).
    // (Corner points see their 3rd neighbour on the diagonal: a tiny excess.)
    assert!((d.mean - 0.5).abs() < 2e-3, "mean {}", d.mean);
    assert!(d.std < 0.02, "std {}", d.std);
    assert!(d.min > 0.499 && d.max < 0.71);
    assert!((d.safe_distance - (d.mean + 3.0 * d.std + 0.25)).abs() < 1e-12, "safe = mean + 3 std + radius");
    assert!((d.step - 2.0 * (d.mean + 3.0 * d.std)).abs() < 1e-12, "step = 2 (mean + 3 std)");
    assert_eq!(d.histogram.iter().map(|b| b.count).sum::<usize>(), d.sample_size);
}

#[test]
fn scan_lines_with_shared_coordinates_index_correctly() {
    // 20 000 points on 4 scan lines: every point of a line shares y and z.
    let mut pts = Vec::new();
    for line in 0..4 {
        for i in 0..5000 {
            pts.push([i as f64 * 0.01, line as f64 * 2.0, 1.0]);
        }
    }
    // Plus exact duplicates.
    for _ in 0..500 {
        pts.push([10.0, 2.0, 1.0]);
    }
    let c = cloud_from(pts);
    let idx = KdIndex::build(&c.points).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    for _ in 0..300 {
        let q = Point::new(rng.random_range(-5.0..60.0), rng.random_range(-3.0..9.0), rng.random_range(-2.0..4.0));
        let (d, _) = idx.nearest(&q);
        let brute = c
            .points
            .iter()
            .map(|p| (Point::new(p[0] as f64, p[1] as f64, p[2] as f64) - q).norm())
            .fold(f64::INFINITY, f64::min);
        assert!((d - brute).abs() < 1e-4, "nearest {d} vs brute force {brute} at {q}");
    }
}

#[test]
fn bounded_nearest_queries_agree_with_unbounded_ones() {
    // The sphere trace and `is_free` use radius-bounded queries: within the
    // bound they must give the exact distance, beyond it nothing.
    let mut rng = ChaCha8Rng::seed_from_u64(13);
    let pts: Vec<[f64; 3]> = (0..5000)
        .map(|_| [rng.random_range(0.0..50.0), rng.random_range(0.0..50.0), rng.random_range(0.0..3.0)])
        .collect();
    let c = cloud_from(pts);
    let idx = KdIndex::build(&c.points).unwrap();
    let world = world_of(&c, 0.5);
    let (mut inside, mut outside) = (0, 0);
    for _ in 0..2000 {
        let q = Point::new(rng.random_range(-10.0..60.0), rng.random_range(-10.0..60.0), rng.random_range(-5.0..15.0));
        let (d, _) = idx.nearest(&q);
        let r = rng.random_range(0.0..8.0);
        match idx.nearest_within(&q, r) {
            Some(b) => {
                assert_eq!(b, d, "bounded query at {q} (radius {r}) gave {b}, unbounded {d}");
                assert!(d <= r * (1.0 + 1e-5), "found {d} beyond the radius {r}");
                inside += 1;
            }
            None => {
                assert!(d > r, "nothing within {r} of {q}, but the nearest point is {d} away");
                outside += 1;
            }
        }
        assert_eq!(world.clearance_within(&q, r), d.min(r));
        // k nearest within a bound: the first of the unbounded k nearest.
        let p = [q.x as f32, q.y as f32, q.z as f32];
        let all = idx.knn_distances(&p, 4);
        let near = idx.knn_distances_within(&p, 4, r);
        assert_eq!(near[..], all[..near.len()], "bounded k-NN at {q} (radius {r})");
        assert!(near.len() == 4 || all[near.len()] > r, "a neighbour within {r} was missed at {q}");
    }
    assert!(inside > 200 && outside > 200, "both cases exercised: {inside} / {outside}");
}

#[test]
fn sphere_traced_segments_agree_with_brute_force() {
    // A thin wall of points 0.4 m apart: with safe 0.5 no segment may pass.
    let mut pts = Vec::new();
    for i in 0..50 {
        for k in 0..25 {
            pts.push([10.0, i as f64 * 0.4, k as f64 * 0.4]);
        }
    }
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    for _ in 0..400 {
        pts.push([rng.random_range(0.0..20.0), rng.random_range(0.0..20.0), rng.random_range(0.0..10.0)]);
    }
    let c = cloud_from(pts);
    let safe = 0.5;
    let w = world_of(&c, safe);
    let brute = BruteForceClearance::new(&c.points, 1.0);
    let mut blocked = 0;
    for _ in 0..1500 {
        let a = Point::new(rng.random_range(0.0..20.0), rng.random_range(0.0..20.0), rng.random_range(0.0..10.0));
        let b = Point::new(rng.random_range(0.0..20.0), rng.random_range(0.0..20.0), rng.random_range(0.0..10.0));
        let clearance = brute.segment_clearance(&a, &b, 10.0);
        let free = w.segment_free(&a, &b);
        // Exact up to the documented 0.1 % conservative tolerance.
        if clearance > safe * 1.0011 {
            assert!(free, "segment with clearance {clearance} reported blocked");
        }
        if clearance <= safe {
            assert!(!free, "segment with clearance {clearance} < safe reported free");
            blocked += 1;
        }
    }
    assert!(blocked > 100, "the test must exercise blocked segments ({blocked})");
    // Crossing the wall between two of its points is always blocked.
    assert!(!w.segment_free(&Point::new(5.0, 10.2, 5.2), &Point::new(15.0, 10.2, 5.2)));
}

fn delft() -> PointCloud {
    PointCloud::load(&assets().join("clouds/delft_ahn3_1.laz"), None).unwrap()
}

fn plan_3d(world: &CloudWorld, start: Point, goal: Point, step: f64, safe: f64, seed: u64) -> bto_core::PipelineResult {
    let params = PipelineParams {
        plan: PlanParams::for_step(step),
        smooth: bto_core::smooth::SmoothParams::for_safe_distance(safe),
        seed,
        ..Default::default()
    };
    let r = Pipeline::run(world, start, goal, &params, &Control::default()).unwrap();
    assert!(r.success(), "no path from {start} to {goal} (seed {seed})");
    assert_eq!(r.stages.len(), 4, "{:?}", r.smooth_error);
    r
}

#[test]
fn delft_quadrotor_path_across_the_canal_keeps_the_safe_distance() {
    let c = delft();
    let scene = build_scene(&c, &SceneOptions::default()).unwrap();
    assert_eq!(scene.world.mode(), ObstacleMode::Solid, "classified airborne cloud → solid");
    // North of the canal to south of it, 15 m above the datum.
    let start = c.to_local(&Point::new(84960.0, 447522.0, 15.0));
    let goal = c.to_local(&Point::new(84872.0, 447451.0, 15.0));
    let brute = BruteForceClearance::new(&c.points, 2.0);
    let roofs = RoofCheck::new(&c.points, c.attributes.classification.as_ref().unwrap(), 6, 0.25);
    for seed in 0..3 {
        let r = plan_3d(&scene.world, start, goal, scene.step, scene.safe, seed);
        for s in &r.stages {
            assert_eq!(s.points[0], start);
            assert_eq!(*s.points.last().unwrap(), goal);
            let clearance = brute.path_clearance(&s.points, 3.0 * scene.safe);
            assert!(clearance > scene.safe, "stage {:?}: clearance {clearance:.3} < safe {:.3}", s.name, scene.safe);
            let under = roofs.samples_under_roofs(&s.points, 0.1);
            assert!(
                under.is_empty(),
                "stage {:?} has {} samples under roofs, e.g. {:?}",
                s.name,
                under.len(),
                under[0]
            );
        }
    }
}

#[test]
fn delft_street_level_paths_stay_out_of_buildings() {
    let c = delft();
    // A street-level flight: the planning volume ends 8 m above the datum,
    // below the roofs, so the path must use the streets.
    let ceiling = c.to_local(&Point::new(0.0, 0.0, 8.0)).z;
    let opts = SceneOptions { obstacles: ObstacleChoice::Solid, max_z: Some(ceiling), ..Default::default() };
    let scene = build_scene(&c, &opts).unwrap();
    let roofs = RoofCheck::new(&c.points, c.attributes.classification.as_ref().unwrap(), 6, 0.25);
    // 4.5 m above the datum. From the open ground north-east through a
    // narrow street between row houses, over the canal, to the south-west.
    let start = c.to_local(&Point::new(84958.0, 447619.0, 4.5));
    let goal = c.to_local(&Point::new(84823.0, 447442.0, 4.5));
    for seed in 0..3 {
        let r = plan_3d(&scene.world, start, goal, scene.step, scene.safe, seed);
        for s in &r.stages {
            let under = roofs.samples_under_roofs(&s.points, 0.1);
            assert!(
                under.is_empty(),
                "seed {seed} stage {:?}: {} samples under roofs, e.g. {:?}",
                s.name,
                under.len(),
                under[0]
            );
            let ground_ok = s.points.iter().all(|p| p.z >= scene.surface.ground_at(p.x, p.y) + scene.safe - 1e-6);
            assert!(ground_ok, "stage {:?} goes below the terrain floor", s.name);
        }
        // It stayed at street level, so it really went between buildings.
        let smooth = r.stage(StageName::Smoothed).unwrap();
        assert!(smooth.points.iter().all(|p| p.z <= ceiling + 1e-9));
    }
}

fn city(facades: bool) -> (PointCloud, bto_core::cloud::city::CityLayout) {
    let mut p = CityParams::default();
    if !facades {
        p.facade_spacing = None;
    }
    generate(&p)
}

fn inside(b: &bto_core::cloud::city::Building, p: &Point) -> bool {
    p.x > b.min[0] && p.x < b.max[0] && p.y > b.min[1] && p.y < b.max[1] && p.z < b.height
}

fn samples(path: &[Point], spacing: f64) -> Vec<Point> {
    let mut out = Vec::new();
    for w in path.windows(2) {
        let n = ((w[1] - w[0]).norm() / spacing).ceil().max(1.0) as usize;
        out.extend((0..=n).map(|k| w[0] + (w[1] - w[0]) * (k as f64 / n as f64)));
    }
    out
}

#[test]
fn generated_city_path_goes_around_the_tower_never_through() {
    let (c, layout) = city(true);
    let scene = build_scene(&c, &SceneOptions { obstacles: ObstacleChoice::Points, ..Default::default() }).unwrap();
    let t = layout.tower;
    let y = (t.min[1] + t.max[1]) / 2.0;
    let start = Point::new(t.min[0] - 6.0, y, 15.0);
    let goal = Point::new(t.max[0] + 6.0, y, 15.0);
    let brute = BruteForceClearance::new(&c.points, 2.0);
    for seed in 0..3 {
        let r = plan_3d(&scene.world, start, goal, scene.step, scene.safe, seed);
        for s in &r.stages {
            let bad = samples(&s.points, 0.1).into_iter().filter(|p| inside(&t, p)).count();
            assert_eq!(bad, 0, "stage {:?} passes through the tower", s.name);
            assert!(brute.path_clearance(&s.points, 3.0 * scene.safe) > scene.safe);
        }
    }
}

#[test]
fn generated_city_narrow_street_three_safe_distances_wide_is_used() {
    let safe = 1.0;
    let mut p = CityParams { narrow_street: 3.0 * safe, ..Default::default() };
    p.facade_spacing = Some(0.5);
    let (c, layout) = generate(&p);
    let opts =
        SceneOptions { safe: Some(safe), step: Some(2.0), obstacles: ObstacleChoice::Points, ..Default::default() };
    let scene = build_scene(&c, &opts).unwrap();
    let (xs, ys) = layout.narrow_street;
    let x = (xs[0] + xs[1]) / 2.0;
    let start = Point::new(x, ys[0] - 5.0, 4.0);
    let goal = Point::new(x, ys[1] + 5.0, 4.0);
    for seed in 0..3 {
        let r = plan_3d(&scene.world, start, goal, scene.step, scene.safe, seed);
        let smooth = r.stage(StageName::Smoothed).unwrap();
        let mid = (ys[0] + ys[1]) / 2.0;
        let in_street = samples(&smooth.points, 0.2)
            .iter()
            .any(|p| (p.y - mid).abs() < 2.0 && p.x > xs[0] && p.x < xs[1] && p.z < 18.0);
        assert!(in_street, "seed {seed}: the path did not go through the street");
        for b in &layout.buildings {
            assert!(samples(&smooth.points, 0.1).iter().all(|p| !inside(b, p)), "through a building");
        }
    }
}

#[test]
fn generated_city_tunnel_is_passed_through_not_around() {
    let (c, layout) = city(true);
    let scene = build_scene(&c, &SceneOptions { obstacles: ObstacleChoice::Points, ..Default::default() }).unwrap();
    let (xs, ys, h) = layout.tunnel;
    let y = (ys[0] + ys[1]) / 2.0;
    let start = Point::new(xs[0] - 5.0, y, 2.5);
    let goal = Point::new(xs[1] + 5.0, y, 2.5);
    let r = plan_3d(&scene.world, start, goal, scene.step, scene.safe, 0);
    let smooth = r.stage(StageName::Smoothed).unwrap();
    let mid_x = (xs[0] + xs[1]) / 2.0;
    let under_deck = smooth.points.iter().any(|p| (p.x - mid_x).abs() < 2.0 && p.y > ys[0] && p.y < ys[1] && p.z < h);
    assert!(under_deck, "the path did not pass under the deck");
    assert!(smooth.length < 1.2 * (goal - start).norm(), "detour: {}", smooth.length);
}

#[test]
fn hollow_towers_solid_mode_goes_around_points_mode_goes_through() {
    // Toronto-like: dense roofs, no wall points; start and goal 15 m above
    // the street on either side of a 60 m tower.
    let (c, layout) = city(false);
    let t = layout.tower;
    let y = (t.min[1] + t.max[1]) / 2.0;
    let start = Point::new(t.min[0] - 6.0, y, 15.0);
    let goal = Point::new(t.max[0] + 6.0, y, 15.0);
    let solid = build_scene(&c, &SceneOptions { obstacles: ObstacleChoice::Solid, ..Default::default() }).unwrap();
    let points = build_scene(&c, &SceneOptions { obstacles: ObstacleChoice::Points, ..Default::default() }).unwrap();
    for seed in 0..3 {
        let r = plan_3d(&solid.world, start, goal, solid.step, solid.safe, seed);
        for s in &r.stages {
            let bad = samples(&s.points, 0.1).into_iter().filter(|p| inside(&t, p)).count();
            assert_eq!(bad, 0, "solid mode, stage {:?}: {bad} samples inside the tower", s.name);
        }
        let r = plan_3d(&points.world, start, goal, points.step, points.safe, seed);
        let raw = r.stage(StageName::Raw).unwrap();
        let through = samples(&raw.points, 0.1).into_iter().filter(|p| inside(&t, p)).count();
        assert!(through > 0, "points mode should (wrongly) fly through the hollow tower");
    }
    // auto picks solid for this classified airborne-like cloud.
    let auto = build_scene(&c, &SceneOptions::default()).unwrap();
    assert_eq!(auto.world.mode(), ObstacleMode::Solid);
}

#[test]
fn unclassified_hollow_city_is_detected_as_airborne() {
    let (mut c, layout) = city(false);
    c.attributes.classification = None;
    let scene = build_scene(&c, &SceneOptions::default()).unwrap();
    assert_eq!(scene.auto.mode, ObstacleMode::Solid, "{}", scene.auto.reason);
    assert!(!scene.notes.is_empty(), "unclassified solid mode says it is conservative");
    // The ground filter recovered the flat ground under the tower.
    let t = layout.tower;
    let g = scene.surface.ground_at((t.min[0] + t.max[0]) / 2.0, (t.min[1] + t.max[1]) / 2.0);
    assert!(g.abs() < 1.0, "ground under the tower: {g}");
    // A scan with facades (terrestrial-like), unclassified → points.
    let (mut c, _) = city(true);
    c.attributes.classification = None;
    let scene = build_scene(&c, &SceneOptions::default()).unwrap();
    assert_eq!(scene.auto.mode, ObstacleMode::Points, "{}", scene.auto.reason);
}

#[test]
fn bad_surface_settings_are_errors() {
    let (c, _) = city(false);
    for r in [0.0, -1.0, f64::NAN] {
        let e = build_scene(&c, &SceneOptions { resolution: Some(r), ..Default::default() }).err().expect("rejected");
        assert!(e.to_string().contains("resolution"), "{e}");
    }
    let e =
        build_scene(&c, &SceneOptions { height_threshold: f64::NAN, ..Default::default() }).err().expect("rejected");
    assert!(e.to_string().contains("threshold"), "{e}");
    let e = build_scene(&c, &SceneOptions { safe: Some(-1.0), ..Default::default() }).err().expect("rejected");
    assert!(e.to_string().contains("safe"), "{e}");
}

#[test]
fn start_inside_the_safe_distance_or_outside_is_rejected() {
    let (c, layout) = city(true);
    let scene = build_scene(&c, &SceneOptions::default()).unwrap();
    let t = layout.tower;
    let roof = Point::new((t.min[0] + t.max[0]) / 2.0, (t.min[1] + t.max[1]) / 2.0, t.height + 0.1);
    let far = Point::new(-500.0, 0.0, 10.0);
    let ok = Point::new(t.min[0] - 6.0, 20.0, 15.0);
    let params = PipelineParams::default();
    use bto_core::world::Invalid;
    use bto_core::{PipelineError, PlanError};
    let e = Pipeline::run(&scene.world, roof, ok, &params, &Control::default()).unwrap_err();
    assert!(matches!(e, PipelineError::Plan(PlanError::BadStart { .. })), "{e}");
    let e = Pipeline::run(&scene.world, ok, far, &params, &Control::default()).unwrap_err();
    assert!(
        matches!(
            e,
            PipelineError::Plan(PlanError::BadGoal {
                reason: Invalid::OutsideVolume { .. } | Invalid::OutsideCloud,
                ..
            })
        ),
        "{e}"
    );
    let inside_tower = Point::new(roof.x, roof.y, 20.0);
    let e = Pipeline::run(&scene.world, ok, inside_tower, &params, &Control::default()).unwrap_err();
    assert!(matches!(e, PipelineError::Plan(PlanError::BadGoal { reason: Invalid::InsideBuilding { .. }, .. })), "{e}");
}

/// Sphere tracing stops within a tolerance of the safe distance; `is_free`
/// uses the same band. A segment that ends inside the band must not be
/// reported free while its endpoint is not.
#[test]
fn segment_and_point_checks_agree_in_the_tolerance_band() {
    let safe = 1.0;
    let c = cloud_from(vec![[1000.0, 0.0, 0.0], [1100.0, 100.0, 10.0]]);
    let w = world_of(&c, safe);
    let o = c.to_local(&Point::new(1000.0, 0.0, 0.0));
    // 0.5 ‰ of the safe distance outside it: within the 1 ‰ band.
    let end = o + Point::new(safe * 1.0005, 0.0, 0.0);
    let start = o + Point::new(3.0 * safe, 0.0, 0.0);
    assert!(!w.is_free(&end), "inside the tolerance band counts as blocked");
    assert!(w.is_free(&start));
    assert!(!w.segment_free(&start, &end));
    assert!(!w.segment_free(&end, &start));
    assert_eq!(w.first_hit(&start, &end), Some(1.0));
    assert!(w.segment_free(&start, &(o + Point::new(1.01 * safe, 0.0, 0.0))));
}

/// A click ray meets the roof of the generated tower when it points at it,
/// the ground beside it, and nothing when it points at the sky.
#[test]
fn a_ray_meets_the_surface_under_the_cursor() {
    let p = CityParams { size: [180.0, 170.0], spacing: 0.7, facade_spacing: None, seed: 3, ..Default::default() };
    let (cloud, layout) = generate(&p);
    let scene = build_scene(&cloud, &SceneOptions::default()).unwrap();
    let s = &scene.surface;
    let t = &layout.tower;
    let (cx, cy) = ((t.min[0] + t.max[0]) / 2.0, (t.min[1] + t.max[1]) / 2.0);
    // Straight down on the tower: its roof height.
    let hit = s.ray_hit(&Point::new(cx, cy, 200.0), &Point::new(0.0, 0.0, -1.0), 500.0).unwrap();
    assert!((hit.z - t.height).abs() < 1.0, "{hit:?} vs roof {}", t.height);
    assert!((hit.x - cx).abs() < 1e-9 && (hit.y - cy).abs() < 1e-9);
    // Obliquely at the street west of the tower: the ground there.
    let street = Point::new(t.min[0] - 6.0, cy, 0.0);
    let from = Point::new(street.x - 40.0, cy, 40.0);
    let hit = s.ray_hit(&from, &(street - from), 500.0).unwrap();
    assert!((hit - street).norm() < 1.0, "{hit:?}");
    // Upwards: nothing.
    assert!(s.ray_hit(&Point::new(cx, cy, 200.0), &Point::new(0.1, 0.0, 1.0), 500.0).is_none());
    // Outside the grid looking away from it: nothing.
    assert!(s.ray_hit(&Point::new(-100.0, -100.0, 10.0), &Point::new(-1.0, 0.0, 0.0), 500.0).is_none());
}

/// The polyline check gives exactly the segment-by-segment answers, on
/// random polylines of short and long steps through a generated city.
#[test]
fn polyline_checks_equal_segment_by_segment_checks() {
    let p = CityParams { size: [180.0, 170.0], spacing: 0.7, seed: 4, ..Default::default() };
    let (cloud, _) = generate(&p);
    let scene = build_scene(&cloud, &SceneOptions::default()).unwrap();
    let w = &scene.world;
    let b = w.bounds();
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let (mut free, mut blocked) = (0, 0);
    for _ in 0..200 {
        let mut pts = vec![Point::new(
            rng.random_range(b.min[0]..b.max[0]),
            rng.random_range(b.min[1]..b.max[1]),
            rng.random_range(b.min[2]..b.max[2]),
        )];
        for _ in 0..60 {
            let step = if rng.random_bool(0.8) { 0.2 } else { 6.0 };
            let d = Point::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-0.3..0.3));
            let last = *pts.last().unwrap();
            pts.push(last + d.normalize() * step);
        }
        let one_by_one: Vec<bool> = pts.windows(2).map(|s| w.segment_free(&s[0], &s[1])).collect();
        assert_eq!(w.segments_free(&pts), one_by_one);
        free += one_by_one.iter().filter(|f| **f).count();
        blocked += one_by_one.iter().filter(|f| !**f).count();
    }
    assert!(free > 1000 && blocked > 100, "both answers exercised: {free} free, {blocked} blocked");
}
