//! The rover's ground model on generated terrain: slopes, noise, sparse
//! returns, kerbs, a canal with a bridge, a walled courtyard, and the
//! ground filter of unclassified clouds.

use bto_core::cloud::{Attributes, PointCloud};
use bto_core::vehicle::ground_plan::{GroundPlanError, ground_params, plan_on_ground, rover_ground_params};
use bto_core::vehicle::{ROVER_TRACKING_MARGIN, RoverParams};
use bto_core::world::ground::Separation;
use bto_core::world::{Blocked, GroundGrid, SurfaceModel, SurfaceParams};
use bto_core::{CollisionWorld, Control, Point, StageName};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const GROUND: u8 = 2;
const BUILDING_LIKE: u8 = 1;
const BRIDGE: u8 = 17;

/// Points of a generated terrain, file coordinates (a large offset, like
/// a real CRS) and classes.
#[derive(Default)]
struct Terrain {
    pts: Vec<[f64; 3]>,
    cls: Vec<u8>,
}

const OFFSET: [f64; 2] = [155_000.0, 463_000.0];

impl Terrain {
    /// Returns on a jittered lattice of `density` per m² over
    /// `[x0, x1] × [y0, y1]`, at `z(x, y)` (none where it gives `None`)
    /// plus normal noise of `sigma`.
    #[allow(clippy::too_many_arguments)]
    fn sample(
        &mut self,
        rng: &mut ChaCha8Rng,
        [x0, x1, y0, y1]: [f64; 4],
        density: f64,
        sigma: f64,
        class: u8,
        z: impl Fn(f64, f64) -> Option<f64>,
    ) {
        let s = 1.0 / density.sqrt();
        let (nx, ny) = (((x1 - x0) / s).round() as usize, ((y1 - y0) / s).round() as usize);
        for i in 0..nx {
            for j in 0..ny {
                let x = x0 + (i as f64 + 0.5 + rng.random_range(-0.3..0.3)) * s;
                let y = y0 + (j as f64 + 0.5 + rng.random_range(-0.3..0.3)) * s;
                let Some(h) = z(x, y) else { continue };
                let noise = sigma * bto_core::stats::standard_normal(rng);
                self.pts.push([x + OFFSET[0], y + OFFSET[1], h + noise]);
                self.cls.push(class);
            }
        }
    }

    /// A wall of returns from `a` to `b` (local x, y), 2 m high.
    fn wall(&mut self, a: [f64; 2], b: [f64; 2]) {
        let len = (b[0] - a[0]).hypot(b[1] - a[1]);
        let n = (len / 0.2).ceil() as usize;
        for k in 0..=n {
            let t = k as f64 / n as f64;
            for h in 1..10 {
                self.pts.push([
                    a[0] + t * (b[0] - a[0]) + OFFSET[0],
                    a[1] + t * (b[1] - a[1]) + OFFSET[1],
                    h as f64 * 0.2,
                ]);
                self.cls.push(BUILDING_LIKE);
            }
        }
    }

    fn cloud(&self, classified: bool) -> PointCloud {
        let attributes = Attributes { classification: classified.then(|| self.cls.clone()), ..Default::default() };
        PointCloud::from_file_coords("terrain", self.pts.iter().copied(), self.pts.len(), attributes).unwrap()
    }
}

fn rng() -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(7)
}

fn grid(cloud: &PointCloud, rover: &RoverParams) -> GroundGrid {
    let surface = SurfaceModel::build(cloud, &SurfaceParams::for_safe_distance(1.0)).unwrap();
    GroundGrid::build(cloud, &surface, &rover_ground_params(cloud, rover, ROVER_TRACKING_MARGIN)).unwrap()
}

/// Local coordinates of a file-frame ground position.
fn at(cloud: &PointCloud, x: f64, y: f64) -> Point {
    cloud.to_local(&Point::new(x + OFFSET[0], y + OFFSET[1], 0.0))
}

/// The share of the cells whose centre lies inside `[x0, x1] × [y0, y1]`
/// (local to the terrain) that the planner may use.
fn free_share(g: &GroundGrid, cloud: &PointCloud, [x0, x1, y0, y1]: [f64; 4]) -> f64 {
    let (mut n, mut free) = (0, 0);
    let mut y = y0;
    while y <= y1 {
        let mut x = x0;
        while x <= x1 {
            n += 1;
            free += usize::from(g.is_free(&at(cloud, x, y)));
            x += g.cell;
        }
        y += g.cell;
    }
    free as f64 / n as f64
}

fn plane(deg: f64) -> impl Fn(f64, f64) -> Option<f64> {
    move |x, _| Some(x * deg.to_radians().tan())
}

#[test]
fn a_10_degree_street_is_drivable_and_a_25_degree_ramp_is_not() {
    let rover = RoverParams::default();
    let mut t = Terrain::default();
    t.sample(&mut rng(), [0.0, 40.0, 0.0, 12.0], 10.0, 0.02, GROUND, plane(10.0));
    let cloud = t.cloud(true);
    let g = grid(&cloud, &rover);
    let share = free_share(&g, &cloud, [1.5, 38.5, 1.5, 10.5]);
    assert!(share > 0.999, "10°: {share}");
    assert!(g.connected(&at(&cloud, 2.0, 6.0), &at(&cloud, 38.0, 6.0)));

    // Flat, a 25° ramp from x = 15 to 25, flat again.
    let ramp = |x: f64, _| Some(((x - 15.0).clamp(0.0, 10.0)) * 25f64.to_radians().tan());
    let mut t = Terrain::default();
    t.sample(&mut rng(), [0.0, 40.0, 0.0, 12.0], 10.0, 0.02, GROUND, ramp);
    let cloud = t.cloud(true);
    let g = grid(&cloud, &rover);
    assert!(free_share(&g, &cloud, [17.0, 23.0, 1.5, 10.5]) < 0.01);
    assert!(free_share(&g, &cloud, [1.5, 12.0, 1.5, 10.5]) > 0.999);
    let (a, b) = (at(&cloud, 5.0, 6.0), at(&cloud, 35.0, 6.0));
    assert!(!g.connected(&a, &b));
    let why = g.separation(&a, &b);
    assert!(matches!(why, Separation::Blocked { by: Blocked::Steep, .. }), "{why}");
}

#[test]
fn ground_with_5_cm_of_noise_is_drivable_everywhere() {
    let mut t = Terrain::default();
    t.sample(&mut rng(), [0.0, 50.0, 0.0, 50.0], 16.0, 0.05, GROUND, |_, _| Some(0.0));
    let cloud = t.cloud(true);
    let g = grid(&cloud, &RoverParams::default());
    let share = free_share(&g, &cloud, [1.0, 49.0, 1.0, 49.0]);
    assert_eq!(share, 1.0, "{:?}", g.stats);
    assert_eq!(g.stats.components, 1);
}

#[test]
fn sparse_ground_with_holes_up_to_2_m_is_drivable_and_a_canal_is_not() {
    // 0.3 returns per m² on a gentle slope: the returns lie about 1.8 m
    // apart; holes of 2 m without returns; a 6 m canal without returns at
    // x 20..26.
    let holes = [[8.0, 8.0], [12.0, 20.0], [35.0, 10.0], [42.0, 24.0]];
    let hole = move |x: f64, y: f64| holes.iter().any(|h| (x - h[0]).hypot(y - h[1]) < 1.0);
    let z = move |x: f64, y: f64| (!(20.0..26.0).contains(&x) && !hole(x, y)).then_some(0.02 * x + 0.01 * y);
    let mut t = Terrain::default();
    t.sample(&mut rng(), [0.0, 50.0, 0.0, 30.0], 0.3, 0.02, GROUND, z);
    let cloud = t.cloud(true);
    let g = grid(&cloud, &RoverParams::default());
    assert!(g.stats.filled > g.stats.cells / 2, "most cells were interpolated: {:?}", g.stats);
    assert!(free_share(&g, &cloud, [2.0, 17.0, 2.0, 28.0]) == 1.0, "{:?}", g.stats);
    assert!(free_share(&g, &cloud, [29.0, 48.0, 2.0, 28.0]) == 1.0, "{:?}", g.stats);
    assert!(free_share(&g, &cloud, [21.0, 25.0, 0.0, 30.0]) == 0.0);
    let (a, b) = (at(&cloud, 10.0, 15.0), at(&cloud, 40.0, 15.0));
    assert!(!g.connected(&a, &b));
    let why = g.separation(&a, &b);
    assert!(matches!(why, Separation::Blocked { by: Blocked::NoGround, .. }), "{why}");
}

fn kerb(h: f64) -> (PointCloud, GroundGrid) {
    // Road below y = 8, pavement h higher above.
    let mut t = Terrain::default();
    t.sample(&mut rng(), [0.0, 30.0, 0.0, 16.0], 12.0, 0.015, GROUND, |_, y| Some(if y < 8.0 { 0.0 } else { h }));
    let cloud = t.cloud(true);
    let rover = RoverParams::default();
    assert_eq!(rover.wheel_radius, 0.12);
    let g = grid(&cloud, &rover);
    (cloud, g)
}

#[test]
fn a_12_cm_kerb_blocks_a_rover_on_12_cm_wheels_and_a_4_cm_one_does_not() {
    let (cloud, g) = kerb(0.12);
    let (road, pavement) = (at(&cloud, 15.0, 3.0), at(&cloud, 15.0, 13.0));
    assert!(g.is_free(&road) && g.is_free(&pavement));
    assert!(!g.connected(&road, &pavement), "{:?}", g.stats);
    let why = g.separation(&road, &pavement);
    assert!(matches!(why, Separation::Step { height, .. } if (0.1..0.2).contains(&height)), "{why}");
    assert!(free_share(&g, &cloud, [1.0, 29.0, 7.5, 8.5]) == 0.0);

    let (cloud, g) = kerb(0.04);
    assert!(g.connected(&at(&cloud, 15.0, 3.0), &at(&cloud, 15.0, 13.0)));
    assert_eq!(free_share(&g, &cloud, [1.0, 29.0, 1.0, 15.0]), 1.0, "{:?}", g.stats);
    assert_eq!(g.stats.step, 0);
}

#[test]
fn a_canal_is_crossed_only_over_its_bridge() {
    // Banks at z = 1; a canal (no returns: water reflects away) at
    // x 18..26; a bridge deck (class 17) at y 20..24 at the banks' level.
    let mut t = Terrain::default();
    let mut r = rng();
    t.sample(&mut r, [0.0, 44.0, 0.0, 40.0], 10.0, 0.02, GROUND, |x, _| (!(18.0..26.0).contains(&x)).then_some(1.0));
    t.sample(&mut r, [18.0, 26.0, 20.0, 24.0], 10.0, 0.02, BRIDGE, |_, _| Some(1.05));
    let cloud = t.cloud(true);
    let g = grid(&cloud, &RoverParams::default());
    let (a, b) = (at(&cloud, 8.0, 5.0), at(&cloud, 36.0, 5.0));
    assert!(g.connected(&a, &b), "{:?}", g.stats);
    let params = ground_params(&g, 1.0);
    let with_z = |p: Point| Point::new(p.x, p.y, g.ground_at(p.x, p.y));
    let r = plan_on_ground(&g, with_z(a), with_z(b), &params, &Control::default()).unwrap();
    let path = &r.stage(StageName::Smoothed).unwrap().points;
    // Over the water the path keeps to the deck (at the banks, where the
    // canal's corners are rounded by the interpolation, within 0.3 m).
    let over = |x0: f64, x1: f64| -> Vec<f64> {
        path.iter()
            .map(|p| cloud.to_file(p))
            .filter(|p| (x0..x1).contains(&(p.x - OFFSET[0])))
            .map(|p| p.y - OFFSET[1])
            .collect()
    };
    let (mid, rim) = (over(19.0, 25.0), over(18.0, 26.0));
    assert!(!mid.is_empty());
    assert!(mid.iter().all(|y| (20.0..24.0).contains(y)), "{mid:?}");
    assert!(rim.iter().all(|y| (19.7..24.3).contains(y)), "{rim:?}");

    // Without the bridge the far bank cannot be reached.
    let mut t = Terrain::default();
    t.sample(&mut rng(), [0.0, 44.0, 0.0, 40.0], 10.0, 0.02, GROUND, |x, _| {
        (!(18.0..26.0).contains(&x)).then_some(1.0)
    });
    let cloud = t.cloud(true);
    let g = grid(&cloud, &RoverParams::default());
    assert!(!g.connected(&at(&cloud, 8.0, 5.0), &at(&cloud, 36.0, 5.0)));
}

#[test]
fn a_walled_off_goal_is_unreachable_at_once_with_the_reason() {
    let mut t = Terrain::default();
    t.sample(&mut rng(), [0.0, 40.0, 0.0, 40.0], 10.0, 0.02, GROUND, |_, _| Some(0.0));
    // A courtyard walled on all four sides.
    for (a, b) in [
        ([20.0, 20.0], [32.0, 20.0]),
        ([32.0, 20.0], [32.0, 32.0]),
        ([32.0, 32.0], [20.0, 32.0]),
        ([20.0, 32.0], [20.0, 20.0]),
    ] {
        t.wall(a, b);
    }
    let cloud = t.cloud(true);
    let g = grid(&cloud, &RoverParams::default());
    let with_z = |p: Point| Point::new(p.x, p.y, g.ground_at(p.x, p.y));
    let (a, b) = (with_z(at(&cloud, 5.0, 5.0)), with_z(at(&cloud, 26.0, 26.0)));
    let params = ground_params(&g, 1.0);
    let t0 = std::time::Instant::now();
    let r = plan_on_ground(&g, a, b, &params, &Control::default());
    let Err(GroundPlanError::Unreachable { separated_by, nearest }) = r else { panic!("{:?}", r.err()) };
    assert!(matches!(separated_by, Separation::Blocked { by: Blocked::Obstacle, .. }), "{separated_by}");
    // The nearest reachable point lies just outside the wall (6 m from the
    // goal: the wall's 6 m, its half-width and the rover's).
    let n = cloud.to_file(&nearest);
    let (nx, ny) = (n.x - OFFSET[0], n.y - OFFSET[1]);
    let outside = !(20.0..=32.0).contains(&nx) || !(20.0..=32.0).contains(&ny);
    assert!(outside && (nx - 26.0).hypot(ny - 26.0) < 7.5, "{nx}, {ny}");
    assert!(t0.elapsed().as_secs_f64() < 5.0, "no search ran");
}

#[test]
fn the_ground_filter_of_an_unclassified_city_agrees_with_its_classes() {
    use bto_core::cloud::city::{CityParams, generate};
    let p =
        CityParams { spacing: 0.5, facade_spacing: None, kerb_height: 0.12, ground_noise: 0.02, ..Default::default() };
    let (classified, _) = generate(&p);
    let mut unclassified = classified.clone();
    unclassified.attributes.classification = None;
    let rover = RoverParams::default();
    let (a, b) = (grid(&classified, &rover), grid(&unclassified, &rover));
    assert!(!a.ground_filtered && b.ground_filtered);
    let same = (0..a.nx * a.ny)
        .filter(|&c| {
            let q = Point::new(
                a.origin[0] + ((c % a.nx) as f64 + 0.5) * a.cell,
                a.origin[1] + ((c / a.nx) as f64 + 0.5) * a.cell,
                0.0,
            );
            a.is_free(&q) == b.is_free(&q)
        })
        .count();
    let agree = same as f64 / (a.nx * a.ny) as f64;
    assert!(agree > 0.95, "agreement {agree}: {:?} vs {:?}", a.stats, b.stats);
    assert!(b.stats.step > 0, "the filter keeps the kerbs: {:?}", b.stats);
}

#[test]
fn a_start_or_goal_a_little_off_the_drivable_ground_moves_onto_it_and_farther_off_is_refused() {
    use bto_core::vehicle::ground_plan::{End, place_on_ground};
    let mut t = Terrain::default();
    t.sample(&mut rng(), [0.0, 30.0, 0.0, 20.0], 10.0, 0.01, GROUND, |_, _| Some(0.0));
    t.wall([15.0, 0.0], [15.0, 20.0]);
    let cloud = t.cloud(true);
    let rover = RoverParams::default();
    let g = grid(&cloud, &rover);
    let on = |x: f64, y: f64| {
        let p = at(&cloud, x, y);
        Point::new(p.x, p.y, g.ground_at(p.x, p.y))
    };
    // 0.4 m from the wall: inside the rover's half-width + margin (0.45 m
    // plus the wall's own cell), so not drivable, but within its length.
    let (start, goal) = (on(5.0, 10.0), on(14.6, 10.0));
    assert!(g.why_invalid(&goal).is_some());
    let ([s, gl], snaps) = place_on_ground(&g, start, goal, rover.length).unwrap();
    assert_eq!(s, start);
    assert_eq!(snaps.len(), 1);
    assert_eq!(snaps[0].which, End::Goal);
    assert!(snaps[0].distance() <= rover.length && g.is_free(&gl), "{:?}", snaps[0]);
    assert!(g.connected(&s, &gl));
    let text = snaps[0].describe(|p| cloud.to_file(p));
    assert!(text.starts_with("the rover's goal") && text.contains("moved"), "{text}");
    // On top of the wall, 2 m from drivable ground: refused, naming the
    // nearest drivable point.
    let mut t2 = Terrain::default();
    t2.sample(&mut rng(), [0.0, 30.0, 0.0, 20.0], 10.0, 0.01, GROUND, |_, _| Some(0.0));
    for k in 0..12 {
        t2.wall([13.0 + 0.33 * k as f64, 0.0], [13.0 + 0.33 * k as f64, 20.0]);
    }
    let cloud2 = t2.cloud(true);
    let g2 = grid(&cloud2, &rover);
    let p = cloud2.to_local(&Point::new(15.0 + OFFSET[0], 10.0 + OFFSET[1], 0.0));
    let p = Point::new(p.x, p.y, g2.ground_at(p.x, p.y));
    let s2 = cloud2.to_local(&Point::new(5.0 + OFFSET[0], 10.0 + OFFSET[1], 0.0));
    let s2 = Point::new(s2.x, s2.y, g2.ground_at(s2.x, s2.y));
    let r = place_on_ground(&g2, s2, p, rover.length);
    assert!(
        matches!(&r, Err(GroundPlanError::NotDrivable { which: End::Goal, nearest: Some(_), .. })),
        "{:?}",
        r.as_ref().err()
    );
}

/// The yard of [`bto_core::cloud::yard`]: the ground mostly as overlap
/// returns (class 12) 6–8 cm above a sparse class-2 strip, grass (class 3)
/// up to 8 cm, two parked cars, noise.
fn yard(p: &bto_core::cloud::yard::YardParams) -> (PointCloud, GroundGrid) {
    let cloud = bto_core::cloud::yard::generate_yard(p);
    let g = grid(&cloud, &RoverParams::default());
    (cloud, g)
}

fn yard_at(cloud: &PointCloud, p: &bto_core::cloud::yard::YardParams, x: f64, y: f64) -> Point {
    let o = p.origin;
    cloud.to_local(&Point::new(x + o[0], y + o[1], p.ground(x, y) + o[2]))
}

/// [`free_share`] on the yard's coordinates.
fn yard_free_share(g: &GroundGrid, cloud: &PointCloud, p: &bto_core::cloud::yard::YardParams, r: [f64; 4]) -> f64 {
    let (mut n, mut free) = (0, 0);
    let mut y = r[2];
    while y <= r[3] {
        let mut x = r[0];
        while x <= r[1] {
            n += 1;
            free += usize::from(g.is_free(&yard_at(cloud, p, x, y)));
            x += g.cell;
        }
        y += g.cell;
    }
    free as f64 / n as f64
}

#[test]
fn overlap_returns_are_ground_grass_and_noise_never_block_and_cars_do() {
    use bto_core::cloud::yard::YardParams;
    use bto_core::world::Contact;
    let p = YardParams::default();
    let (cloud, g) = yard(&p);
    let by = |class: u8| *g.classes.iter().find(|c| c.class == Some(class)).expect("class present");
    let (overlap, grass, ground, cars) = (by(12), by(3), by(2), by(1));
    assert!(overlap.ground as f64 > 0.99 * (overlap.ground + overlap.other + overlap.obstacle) as f64, "{overlap:?}");
    assert_eq!(grass.obstacle, 0, "{grass:?}");
    assert!(ground.ground > 0 && ground.obstacle == 0, "{ground:?}");
    assert!(cars.obstacle > 0, "the cars' sides are obstacles: {cars:?}");
    for noise in [by(7), by(18)] {
        assert_eq!(noise.dropped, noise.ground + noise.obstacle + noise.other + noise.dropped, "{noise:?}");
    }
    // The ground follows the overlap strip, not 7 cm of phantom steps.
    let free = yard_free_share(&g, &cloud, &p, [2.0, 14.0, 2.0, 28.0]);
    assert!(free > 0.99, "open yard: {free}");
    // The car's sides are solid; its inside (under the roof, above the
    // rover) is closed off by them.
    let side = yard_at(&cloud, &p, 20.0, 15.0 - 0.88);
    assert_eq!(g.solid_at(side.x, side.y), Some(Contact::Obstacle), "the car's side");
    assert!(!g.connected(&yard_at(&cloud, &p, 20.0, 15.0), &yard_at(&cloud, &p, 5.0, 15.0)));
    // Only the cars (and nothing in the open yard) are solid.
    let solid: Vec<usize> = (0..g.nx * g.ny).filter(|&k| g.contact(k).is_some()).collect();
    let o = p.origin;
    for &k in &solid {
        let [x, y] = g.cell_corner(k);
        let q = cloud.to_file(&Point::new(x + g.cell / 2.0, y + g.cell / 2.0, 0.0));
        let (x, y) = (q.x - o[0], q.y - o[1]);
        let near_car = p.cars.iter().any(|c| {
            (x - c.centre[0]).abs() < c.size[0] / 2.0 + 0.3 && (y - c.centre[1]).abs() < c.size[1] / 2.0 + 0.3
        });
        assert!(near_car, "a solid cell at ({x:.2}, {y:.2}) away from the cars");
    }
    let ring = p.cars.iter().map(|c| 2.0 * (c.size[0] + c.size[1])).sum::<f64>() / g.cell;
    assert!(solid.len() as f64 > 0.8 * ring, "{} solid cells, the cars' sides span {ring:.0}", solid.len());
    // Around the cars from one end of the yard to the other.
    let (a, b) = (yard_at(&cloud, &p, 4.0, 15.0), yard_at(&cloud, &p, 56.0, 15.0));
    let r = plan_on_ground(&g, a, b, &ground_params(&g, 1.0), &Control::default()).unwrap();
    let smooth = r.stage(StageName::Smoothed).expect("a smoothed path");
    assert!(g.path_free(&smooth.points));
}

#[test]
fn footprint_distances_agree_with_a_brute_force_and_the_moving_cache() {
    use bto_core::cloud::yard::YardParams;
    use bto_core::world::{Footprint, NearCells};
    let p = YardParams::default();
    let (cloud, g) = yard(&p);
    let brute = |f: &Footprint, cap: f64| {
        (0..g.nx * g.ny)
            .filter(|&k| g.contact(k).is_some())
            .map(|k| {
                let [x0, y0] = g.cell_corner(k);
                f.distance_to_square(x0, y0, g.cell)
            })
            .fold(cap, f64::min)
    };
    let mut near = NearCells::default();
    let mut r = rng();
    // A wandering footprint past both cars, 2 cm a step.
    let (mut x, mut y, mut yaw) = (10.0f64, 15.0f64, 0.0f64);
    for step in 0..3000 {
        yaw += r.random_range(-0.05..0.05);
        x = (x + 0.02 * yaw.cos()).clamp(1.0, 59.0);
        y = (y + 0.02 * yaw.sin()).clamp(9.0, 21.0);
        let c = yard_at(&cloud, &p, x, y);
        let f = Footprint { centre: [c.x, c.y], yaw, half: [0.4, 0.25] };
        let (moving, _) = near.distance(&g, &f, 5.0);
        let (exact, _) = g.footprint_distance(&f, 5.0);
        assert!((moving - exact).abs() < 1e-9, "step {step}: {moving} vs {exact}");
        if step % 50 == 0 {
            let slow = brute(&f, 5.0);
            assert!((exact - slow).abs() < 1e-9, "step {step}: {exact} vs {slow}");
        }
    }
    assert!(near.queries < 3000 / 5, "{} grid queries", near.queries);
}

#[test]
fn a_goal_on_a_25_percent_bank_is_moved_off_it_or_refused_with_the_reason() {
    use bto_core::cloud::yard::{Bank, YardParams};
    use bto_core::vehicle::ground_plan::{End, place_on_ground};
    use bto_core::world::Invalid;
    let p = YardParams { cars: Vec::new(), bank: Some(Bank { x0: 40.0, x1: 46.0, grade: 0.25 }), ..Default::default() };
    let (cloud, g) = yard(&p);
    let rover = RoverParams::default();
    let on = |x: f64| {
        let q = yard_at(&cloud, &p, x, 15.0);
        Point::new(q.x, q.y, g.ground_at(q.x, q.y))
    };
    let start = on(10.0);
    // The bank is drivable (14° < 15°), so the rover may drive on it...
    assert!(g.is_free(&on(43.0)), "{:?}", g.why_invalid(&on(43.0)));
    // ... but not stop on it: in its middle, refused with the reason.
    let r = place_on_ground(&g, start, on(43.0), rover.length);
    match &r {
        Err(GroundPlanError::NotDrivable {
            which: End::Goal,
            reason: Invalid::SteepToStop { slope_deg, .. },
            nearest,
        }) => {
            assert!((slope_deg - 14.04).abs() < 1.0, "{slope_deg}");
            let q = nearest.expect("a nearest stopping point");
            assert!(g.why_not_stoppable(&q).is_none());
        }
        other => panic!("{other:?}"),
    }
    let text = r.unwrap_err().to_string();
    assert!(text.contains("slope") && text.contains("stops on"), "{text}");
    // At its foot, within the rover's length of level ground: moved there
    // (the bank's foot, a change of slope, is also near blocked cells).
    let ([_, goal], snaps) = place_on_ground(&g, start, on(40.3), rover.length).unwrap();
    assert_eq!(snaps.len(), 1);
    assert!(g.why_not_stoppable(&goal).is_none() && snaps[0].distance() <= rover.length, "{:?}", snaps[0]);
    // Level ground stays as it is.
    let ([_, level], snaps) = place_on_ground(&g, start, on(30.0), rover.length).unwrap();
    assert!(snaps.is_empty() && level == on(30.0));
}

#[test]
fn a_strip_of_candidates_fills_the_ground_and_scattered_feet_do_not() {
    // Sparse ground, and either an overlap strip 7 cm up or unclassified
    // returns scattered 0–12 cm up (the feet of things, low growth).
    type Lift<'a> = &'a dyn Fn(&mut ChaCha8Rng) -> f64;
    let build = |extra: Option<(u8, Lift)>| {
        let mut r = rng();
        let mut t = Terrain::default();
        t.sample(&mut r, [0.0, 30.0, 0.0, 20.0], 1.0, 0.01, GROUND, |_, _| Some(0.0));
        if let Some((class, lift)) = extra {
            let n_ground = t.pts.len();
            t.sample(&mut r, [0.0, 30.0, 0.0, 20.0], 8.0, 0.0, class, |_, _| Some(0.0));
            for p in &mut t.pts[n_ground..] {
                p[2] += lift(&mut r);
            }
        }
        let cloud = t.cloud(true);
        let g = grid(&cloud, &RoverParams::default());
        (cloud, g)
    };
    let strip = build(Some((12, &|r| 0.07 + 0.01 * bto_core::stats::standard_normal(r))));
    let feet = build(Some((BUILDING_LIKE, &|r| r.random_range(0.0..0.12))));
    let bare = build(None);
    // The ground's height (file z) on a 1 m lattice inside the yard.
    let heights = |(cloud, g): &(PointCloud, GroundGrid)| {
        let mut out = Vec::new();
        for i in 2..28 {
            for j in 2..18 {
                let p = at(cloud, i as f64, j as f64);
                out.push(cloud.to_file(&Point::new(p.x, p.y, g.ground_at(p.x, p.y))).z);
            }
        }
        out
    };
    let differ = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let (hs, hf, hb) = (heights(&strip), heights(&feet), heights(&bare));
    // The strip gives many more cells a height, at the ground's level.
    assert!(strip.1.stats.filled * 3 < bare.1.stats.filled * 2, "{} vs {}", strip.1.stats.filled, bare.1.stats.filled);
    assert!((mean(&hs) - mean(&hb)).abs() < 0.01, "{} vs {}", mean(&hs), mean(&hb));
    // Scattered feet give none: the ground classes' surface is kept ...
    assert!(differ(&hf, &hb) < 0.02, "the feet moved the ground by {} m", differ(&hf, &hb));
    // ... and those above the climb are obstacles, not ground.
    let by = |g: &GroundGrid, k: u8| *g.classes.iter().find(|c| c.class == Some(k)).unwrap();
    let (f, s) = (by(&feet.1, BUILDING_LIKE), by(&strip.1, 12));
    assert!(f.ground > 0 && f.obstacle > 0, "{f:?}");
    assert_eq!(s.obstacle, 0, "{s:?}");
}
