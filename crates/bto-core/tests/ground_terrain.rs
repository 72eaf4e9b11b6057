//! The rover's ground model on generated terrain: slopes, noise, sparse
//! returns, kerbs, a canal with a bridge, a walled courtyard, and the
//! ground filter of unclassified clouds.

use bto_core::cloud::{Attributes, PointCloud};
use bto_core::vehicle::ground_plan::{GroundPlanError, ground_params, plan_on_ground, rover_ground_params};
use bto_core::vehicle::{ROVER_TRACKING_MARGIN, RoverParams};
use bto_core::world::{GroundGrid, SurfaceModel, SurfaceParams};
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
                let noise = sigma * bto_core::vehicle::wind::standard_normal(rng);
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
    assert!(why.starts_with("terrain steeper"), "{why}");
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
    assert!(why.starts_with("no ground"), "{why}");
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
    assert!(why.starts_with("a 0.1") && why.contains("m step"), "{why}");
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
    assert!(separated_by.starts_with("an obstacle"), "{separated_by}");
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
