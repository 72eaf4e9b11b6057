//! Several tiles, one scene: the two adjacent Delft AHN3 tiles as separate
//! files, merged in one local frame, with a path from one to the other.

mod common;

use bto_core::cloud::crs::crs_of_file;
use bto_core::cloud::tiles::{expand_cloud_paths, merge};
use bto_core::cloud::{CloudError, PointCloud, load_tiles};
use bto_core::scene::{SceneOptions, build_scene};
use bto_core::{CollisionWorld, Control, Pipeline, Point, StageName};
use common::cloud::*;

fn tiles() -> Vec<std::path::PathBuf> {
    vec![assets().join("clouds/delft_ahn3_1.laz"), assets().join("clouds/delft_ahn3_2.laz")]
}

#[test]
fn a_path_runs_from_one_tile_to_the_adjacent_one() {
    let one = PointCloud::load(&tiles()[0], None).unwrap();
    let two = PointCloud::load(&tiles()[1], None).unwrap();
    let both = load_tiles(&tiles(), None).unwrap();
    assert_eq!(both.len(), one.len() + two.len());
    // Every point keeps its file coordinates (within f32 rounding).
    for (cloud, offset) in [(&one, 0), (&two, one.len())] {
        for i in (0..cloud.len()).step_by(997) {
            let p = cloud.points[i].map(f64::from);
            let q = both.points[offset + i].map(f64::from);
            let a = cloud.to_file(&Point::new(p[0], p[1], p[2]));
            let b = both.to_file(&Point::new(q[0], q[1], q[2]));
            assert!((a - b).norm() < 1e-3, "point {i}: {a:?} vs {b:?}");
        }
    }
    assert!(both.attributes.classification.is_some());
    let crs = crs_of_file(&tiles()[0]).unwrap();
    assert_eq!(crs, crs_of_file(&tiles()[1]).unwrap());
    println!("Delft tiles: {crs:?}");
    // West of x = 85000 is tile 1, east of it tile 2.
    let start_file = Point::new(84930.0, 447520.0, 32.0);
    let goal_file = Point::new(85050.0, 447520.0, 32.0);
    assert!(one.file_bounds().max[0] < 85000.0 && two.file_bounds().min[0] > 85000.0);
    let scene = build_scene(&both, &SceneOptions::default()).unwrap();
    let (s, g) = (both.to_local(&start_file), both.to_local(&goal_file));
    let r = Pipeline::run(&scene.world, s, g, &scene.pipeline_params(), &Control::default()).unwrap();
    assert!(r.success(), "no path across the tile border");
    let best = r.best().unwrap();
    assert!(scene.world.path_free(&best.points));
    assert!(r.stage(StageName::Smoothed).is_some());
    // One tile alone does not contain the goal.
    let scene1 = build_scene(&one, &SceneOptions::default()).unwrap();
    let e = Pipeline::run(
        &scene1.world,
        one.to_local(&start_file),
        one.to_local(&goal_file),
        &scene1.pipeline_params(),
        &Control::default(),
    );
    assert!(e.is_err(), "the goal lies outside tile 1");
}

#[test]
fn folders_and_patterns_name_the_tiles() {
    let dir = assets().join("clouds");
    let from_dir = expand_cloud_paths(std::slice::from_ref(&dir)).unwrap();
    assert!(from_dir.contains(&tiles()[0]) && from_dir.contains(&tiles()[1]));
    let pattern = dir.join("delft_ahn3_*.laz");
    assert_eq!(expand_cloud_paths(&[pattern]).unwrap(), tiles());
    let none = dir.join("no_such_tile_*.laz");
    assert!(matches!(expand_cloud_paths(&[none]), Err(CloudError::Io { .. })));
}

#[test]
fn tiles_with_different_scales_and_offsets_merge_exactly() {
    let mut a = LasFixture::new(2, 0, sample_points());
    a.scale = [0.01; 3];
    a.offset = [85_000.0, 447_000.0, 0.0];
    let mut b = LasFixture::new(2, 0, sample_points());
    b.scale = [0.001; 3];
    b.offset = [85_100.0, 447_050.0, 5.0];
    let (pa, pb) = (tmp("scale_a.las"), tmp("scale_b.las"));
    std::fs::write(&pa, a.bytes()).unwrap();
    std::fs::write(&pb, b.bytes()).unwrap();
    let m = load_tiles(&[pa.clone(), pb.clone()], None).unwrap();
    assert_eq!(m.len(), a.points.len() + b.points.len());
    for (k, fx) in [(0, &a), (a.points.len(), &b)] {
        for i in 0..fx.points.len() {
            let q = m.points[k + i].map(f64::from);
            let f = m.to_file(&Point::new(q[0], q[1], q[2]));
            let e = fx.coords(i);
            assert!((f.x - e[0]).abs() < 1e-3 && (f.y - e[1]).abs() < 1e-3 && (f.z - e[2]).abs() < 1e-3);
        }
    }
    assert_eq!(crs_of_file(&pa).unwrap(), None);
    assert!(merge(&[]).is_err());
}

/// A small LAS file whose GeoTIFF keys name `epsg` (ProjectedCSTypeGeoKey).
fn las_with_epsg(name: &str, epsg: u16, x0: f64) -> std::path::PathBuf {
    let mut b = las::Builder::from((1, 2));
    let keys: [u16; 8] = [1, 1, 0, 1, 3072, 0, 1, epsg];
    let data = keys.iter().flat_map(|k| k.to_le_bytes()).collect();
    b.vlrs.push(las::Vlr { user_id: "LASF_Projection".into(), record_id: 34735, description: String::new(), data });
    let path = tmp(name);
    let mut w = las::Writer::from_path(&path, b.into_header().unwrap()).unwrap();
    for i in 0..50 {
        w.write_point(las::Point { x: x0 + i as f64, y: 447_000.0, z: 1.0, ..Default::default() }).unwrap();
    }
    w.close().unwrap();
    path
}

#[test]
fn tiles_in_different_coordinate_systems_are_an_error_naming_both() {
    let a = las_with_epsg("rd.las", 28992, 85_000.0);
    let b = las_with_epsg("rd2.las", 28992, 85_100.0);
    let c = las_with_epsg("utm.las", 25832, 85_200.0);
    assert_eq!(crs_of_file(&a).unwrap().map(|c| c.0).as_deref(), Some("EPSG:28992"));
    assert_eq!(load_tiles(&[a.clone(), b.clone()], None).unwrap().len(), 100);
    let e = load_tiles(&[a.clone(), b, c.clone()], None).unwrap_err();
    assert!(matches!(e, CloudError::CrsMismatch { .. }), "{e}");
    let msg = e.to_string();
    assert!(msg.contains("rd.las") && msg.contains("utm.las") && msg.contains("EPSG:25832"), "{msg}");
}
