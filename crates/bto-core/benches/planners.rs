//! Benchmarks (divan): `cargo bench -p bto-core`.
//!
//! 2D: BTO-RRT's whole pipeline and RRT-Connect's raw search on the
//! paper's eight maps. 3D: LAZ decode, k-d tree build, nearest-neighbour
//! queries, solid-layer build, and Delft end to end.

use std::path::PathBuf;
use std::sync::OnceLock;

use bto_core::cloud::PointCloud;
use bto_core::experiments::PAPER_MAPS;
use bto_core::scene::{ObstacleChoice, SceneOptions, build_scene};
use bto_core::world::{KdIndex, SurfaceModel, SurfaceParams};
use bto_core::{Control, GridWorld, Pipeline, PipelineParams, PlanParams, PlannerKind, Point};
use divan::Bencher;

fn main() {
    divan::main();
}

fn assets() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../assets")
}

const MAPS: [&str; 8] = ["map1", "map2", "map3", "map4", "map5", "map6", "map7", "map8"];

fn grid(name: &str) -> GridWorld {
    GridWorld::load(&assets().join(format!("maps2d/{name}.bmp"))).unwrap()
}

/// BTO-RRT core + down-sample + up-sample (1000) + smoother, seeds cycling.
#[divan::bench(args = MAPS, sample_count = 60)]
fn bto_pipeline_2d(bencher: Bencher, map: &str) {
    let world = grid(map);
    let q = PAPER_MAPS.iter().find(|q| q.name == map).unwrap();
    let mut seed = 0;
    bencher.bench_local(|| {
        seed += 1;
        let p = PipelineParams { plan: PlanParams::paper_2d(), seed, ..Default::default() };
        Pipeline::run(&world, q.start(), q.goal(), &p, &Control::default()).unwrap()
    });
}

#[divan::bench(args = MAPS, sample_count = 60)]
fn rrt_connect_raw_2d(bencher: Bencher, map: &str) {
    let world = grid(map);
    let q = PAPER_MAPS.iter().find(|q| q.name == map).unwrap();
    let mut seed = 0;
    bencher.bench_local(|| {
        seed += 1;
        let p = PipelineParams {
            planner: PlannerKind::RrtConnect,
            plan: PlanParams::paper_2d(),
            optimize: false,
            seed,
            ..Default::default()
        };
        Pipeline::run(&world, q.start(), q.goal(), &p, &Control::default()).unwrap()
    });
}

fn delft_path() -> PathBuf {
    assets().join("clouds/delft_ahn3_1.laz")
}

fn delft() -> &'static PointCloud {
    static C: OnceLock<PointCloud> = OnceLock::new();
    C.get_or_init(|| PointCloud::load(&delft_path(), None).unwrap())
}

#[divan::bench(sample_count = 10)]
fn laz_decode_delft() -> PointCloud {
    PointCloud::load(&delft_path(), None).unwrap()
}

#[divan::bench(sample_count = 10)]
fn kd_tree_build_delft() -> KdIndex {
    KdIndex::build(&delft().points).unwrap()
}

/// 10 000 nearest-neighbour queries around the cloud.
#[divan::bench(sample_count = 20)]
fn nearest_10k_delft(bencher: Bencher) {
    let idx = KdIndex::build(&delft().points).unwrap();
    let b = delft().local_bounds();
    let queries: Vec<Point> = (0..10_000)
        .map(|i| {
            let f = |k: usize, m: f64| ((i * 7919 + k * 104729) % 1000) as f64 / 1000.0 * m;
            Point::new(b.min[0] + f(0, b.max[0] - b.min[0]), b.min[1] + f(1, b.max[1] - b.min[1]), f(2, 30.0))
        })
        .collect();
    bencher.bench_local(|| queries.iter().map(|q| idx.nearest(q).0).sum::<f64>());
}

#[divan::bench(sample_count = 10)]
fn solid_layer_build_delft() -> SurfaceModel {
    SurfaceModel::build(delft(), &SurfaceParams::for_safe_distance(0.87)).unwrap()
}

/// Scene, then plan and the three steps: street level (4.5 m) or over the canal (15 m).
fn delft_plan(c: &PointCloud, obstacles: ObstacleChoice, low: bool) {
    let scene = build_scene(c, &SceneOptions { obstacles, ..Default::default() }).unwrap();
    let (s, g) = if low {
        (Point::new(84958.0, 447619.0, 4.5), Point::new(84823.0, 447442.0, 4.5))
    } else {
        (Point::new(84960.0, 447522.0, 15.0), Point::new(84872.0, 447451.0, 15.0))
    };
    let p = scene.pipeline_params();
    let r = Pipeline::run(&scene.world, c.to_local(&s), c.to_local(&g), &p, &Control::default()).unwrap();
    assert!(r.success());
}

/// Scene build (k-d tree, analysis, surface) + plan + three steps, cloud in memory.
#[divan::bench(args = ["solid", "points"], sample_count = 10)]
fn delft_scene_and_plan_street_level(mode: &str) {
    delft_plan(delft(), if mode == "solid" { ObstacleChoice::Solid } else { ObstacleChoice::Points }, true);
}

/// The whole thing from the file: LAZ decode + scene + plan + smooth.
#[divan::bench(sample_count = 10)]
fn delft_end_to_end_from_file() {
    delft_plan(&PointCloud::load(&delft_path(), None).unwrap(), ObstacleChoice::Auto, false);
}
