//! Clouds in feet: the unit read from GeoTIFF keys, WKT (LAS 1.4) and the
//! PLY comment, or given by the user; points in metres in the local frame,
//! positions back in the file's units; files written keep their units.

mod common;

use bto_core::Point;
use bto_core::cloud::city::{CityParams, generate};
use bto_core::cloud::copc::{CopcWriteOptions, write_copc};
use bto_core::cloud::tiles::{load_tiles_in, merge};
use bto_core::cloud::units::US_FOOT;
use bto_core::cloud::wkt::projected_wkt_for;
use bto_core::cloud::{
    LinearUnit, PointCloud, Projection, UnitSource, Units, UnitsOverride, read_las, write_las_points, write_ply_cloud,
};
use common::cloud::*;

fn small_city() -> PointCloud {
    let p = CityParams { spacing: 1.5, facade_spacing: None, ..Default::default() };
    generate(&p).0
}

fn units(h: LinearUnit, v: LinearUnit, source: UnitSource) -> Units {
    Units { horizontal: h, vertical: v, source }
}

/// Write `cloud` as LAS in `u`, stated by GeoTIFF keys or by WKT.
fn write_in(cloud: &PointCloud, u: Units, name: &str) -> std::path::PathBuf {
    let projection = match u.source {
        UnitSource::Wkt => Projection::from_wkt(&projected_wkt_for(&u, "test")),
        UnitSource::None => Projection::default(),
        _ => Projection::geotiff_for(&u, None),
    };
    let c = cloud.clone().expressed_in(u, projection);
    let path = tmp(name);
    let pts: Vec<Point> = c.points.iter().map(|p| Point::new(p[0].into(), p[1].into(), p[2].into())).collect();
    write_las_points(&path, &pts, &c, c.attributes.classification.as_deref(), None).unwrap();
    path
}

/// The largest distance between corresponding local points (metres).
fn max_gap(a: &PointCloud, b: &PointCloud) -> f64 {
    assert_eq!(a.len(), b.len());
    a.points
        .iter()
        .zip(&b.points)
        .map(|(p, q)| (0..3).map(|k| (f64::from(p[k]) - f64::from(q[k])).abs()).fold(0.0, f64::max))
        .fold(0.0, f64::max)
}

#[test]
fn the_same_city_in_metres_and_in_feet_reads_to_the_same_metres() {
    let city = small_city();
    let m = read_las(&write_in(&city, Units::METRES, "city_m.las"), None).unwrap();
    for (u, name) in [
        (units(LinearUnit::Foot, LinearUnit::Foot, UnitSource::GeotiffKey), "city_ft_keys.las"),
        (units(LinearUnit::Foot, LinearUnit::Foot, UnitSource::Wkt), "city_ft_wkt.las"),
        (units(LinearUnit::UsFoot, LinearUnit::UsFoot, UnitSource::GeotiffKey), "city_usft.las"),
    ] {
        let path = write_in(&city, u, name);
        let f = read_las(&path, None).unwrap();
        assert_eq!(f.units, u, "{name}");
        if u.source == UnitSource::Wkt {
            assert!(f.projection.wkt_text().is_some(), "{name}: LAS 1.4 WKT kept");
        }
        // The same points in metres (the integers are the same; f64 rounding only).
        assert!(max_gap(&m, &f) < 1e-5, "{name}: {}", max_gap(&m, &f));
        // File coordinates are in the file's unit: the extent is 1/0.3048 as large.
        let (bm, bf) = (m.file_bounds(), f.file_bounds());
        let ratio = (bf.max[0] - bf.min[0]) / (bm.max[0] - bm.min[0]);
        assert!((ratio - 1.0 / u.horizontal.metres()).abs() < 1e-6, "{name}: {ratio}");
        assert!((bf.min[0] * u.horizontal.metres() - bm.min[0]).abs() < 1e-3, "{name}");
        // A start typed in the file's units lands where the metric one does.
        let start_m = Point::new(bm.min[0] + 20.0, bm.min[1] + 30.0, 12.0);
        let start_f = Point::new(
            start_m.x / u.horizontal.metres(),
            start_m.y / u.horizontal.metres(),
            12.0 / u.vertical.metres(),
        );
        assert!((m.to_local(&start_m) - f.to_local(&start_f)).norm() < 1e-6, "{name}");
        assert!((f.to_file(&f.to_local(&start_f)) - start_f).norm() < 1e-6);
    }
}

#[test]
fn us_survey_feet_are_not_international_feet() {
    let city = small_city();
    let ft =
        read_las(&write_in(&city, units(LinearUnit::Foot, LinearUnit::Foot, UnitSource::GeotiffKey), "ft.las"), None)
            .unwrap();
    let us =
        read_las(&write_in(&city, units(LinearUnit::UsFoot, LinearUnit::UsFoot, UnitSource::Wkt), "usft.las"), None)
            .unwrap();
    assert_eq!(ft.units.horizontal, LinearUnit::Foot);
    assert_eq!(us.units.horizontal, LinearUnit::UsFoot);
    // 2 ppm apart: on coordinates of 1.3 million feet that is 2.6 feet.
    assert!(max_gap(&ft, &us) < 1e-5);
    // The same file coordinates read as the other foot land elsewhere.
    let as_ft = PointCloud::load_in_units(&tmp("usft.las"), &UnitsOverride::parse("foot").unwrap(), None).unwrap();
    let far = as_ft.file_bounds().max[0] * 0.3048 - us.file_bounds().max[0] * US_FOOT;
    assert!(far.abs() > 0.1, "an international-foot reading moves the far corner by {far} m");
}

/// The feet file with its coordinate-system record renamed so that
/// nothing states the unit (same bytes otherwise).
fn without_units(path: &std::path::Path, name: &str) -> std::path::PathBuf {
    let mut bytes = std::fs::read(path).unwrap();
    let tag = b"LASF_Projection";
    let mut found = 0;
    for i in 0..bytes.len() - tag.len() {
        if &bytes[i..i + tag.len()] == tag {
            bytes[i + 5] = b'X';
            found += 1;
        }
    }
    assert!(found > 0);
    let out = tmp(name);
    std::fs::write(&out, bytes).unwrap();
    out
}

#[test]
fn a_file_without_a_unit_is_metres_unless_the_user_says_feet() {
    let city = small_city();
    let keyed = write_in(&city, units(LinearUnit::Foot, LinearUnit::Foot, UnitSource::GeotiffKey), "keyed.las");
    let bare = without_units(&keyed, "bare.las");
    let with_keys = read_las(&keyed, None).unwrap();
    let as_metres = read_las(&bare, None).unwrap();
    assert_eq!(as_metres.units, Units::METRES);
    assert_eq!(as_metres.units.source, UnitSource::None);
    let told = PointCloud::load_in_units(&bare, &UnitsOverride::parse("foot").unwrap(), None).unwrap();
    assert_eq!(
        (told.units.horizontal, told.units.vertical, told.units.source),
        (LinearUnit::Foot, LinearUnit::Foot, UnitSource::Option)
    );
    // Exactly the keyed file's points: the override is applied while reading.
    assert_eq!(told.points, with_keys.points);
    assert_eq!(told.origin, with_keys.origin);
    // The app's path: the cloud read in metres, then rescaled.
    let rescaled = as_metres.with_units(&UnitsOverride::parse("foot").unwrap());
    assert!(max_gap(&rescaled, &with_keys) < 1e-4);
}

#[test]
fn a_vertical_unit_other_than_the_horizontal_is_honoured() {
    let city = small_city();
    let m = read_las(&write_in(&city, Units::METRES, "hv_m.las"), None).unwrap();
    for source in [UnitSource::GeotiffKey, UnitSource::Wkt] {
        let u = units(LinearUnit::Metre, LinearUnit::Foot, source);
        let f = read_las(&write_in(&city, u, "hv_ft.las"), None).unwrap();
        assert_eq!(f.units, u);
        assert!(max_gap(&m, &f) < 1e-5);
        let (bm, bf) = (m.file_bounds(), f.file_bounds());
        assert!((bf.max[0] - bm.max[0]).abs() < 1e-3, "x stays in metres");
        assert!((bf.max[2] * 0.3048 - bm.max[2]).abs() < 1e-3, "z in feet: {} vs {}", bf.max[2], bm.max[2]);
        assert!((f.z_to_local(bf.max[2]) - m.z_to_local(bm.max[2])).abs() < 1e-6);
    }
    // The option can set them apart too.
    let o = UnitsOverride::parse("us-foot,metre").unwrap();
    assert_eq!((o.horizontal, o.vertical), (Some(LinearUnit::UsFoot), Some(LinearUnit::Metre)));
}

#[test]
fn written_clouds_keep_their_units() {
    let city = small_city();
    let ft = units(LinearUnit::Foot, LinearUnit::Foot, UnitSource::GeotiffKey);
    let f = read_las(&write_in(&city, ft, "keep.las"), None).unwrap();
    // PLY: a comment states the unit.
    let ply = tmp("keep.ply");
    write_ply_cloud(&ply, &f).unwrap();
    let back = PointCloud::load(&ply, None).unwrap();
    assert_eq!((back.units.horizontal, back.units.source), (LinearUnit::Foot, UnitSource::PlyComment));
    assert!(max_gap(&back, &f) < 1e-4);
    // COPC cannot carry GeoTIFF keys: a WKT states the unit.
    let copc = tmp("keep.copc.laz");
    write_copc(&copc, &f, &CopcWriteOptions::default()).unwrap();
    let back = PointCloud::load(&copc, None).unwrap();
    assert_eq!(back.units.horizontal, LinearUnit::Foot);
    // COPC stores points in octree order: compare them sorted, to the millimetre.
    let sorted = |c: &PointCloud| {
        let mut v: Vec<[i64; 3]> = c.points.iter().map(|p| p.map(|x| (f64::from(x) * 1000.0).round() as i64)).collect();
        v.sort_unstable();
        v
    };
    let (a, b) = (sorted(&back), sorted(&f));
    assert_eq!(a.len(), b.len());
    assert!(a.iter().zip(&b).all(|(p, q)| (0..3).all(|k| (p[k] - q[k]).abs() <= 1)));
    // LAS: the same keys.
    let las = tmp("keep2.laz");
    let pts: Vec<Point> = f.points.iter().map(|p| Point::new(p[0].into(), p[1].into(), p[2].into())).collect();
    write_las_points(&las, &pts, &f, None, None).unwrap();
    let back = read_las(&las, None).unwrap();
    assert_eq!(back.units, f.units);
    assert_eq!(back.projection, f.projection);
    // A cloud in feet that the user labelled (no records) is written with keys.
    let bare = without_units(&tmp("keep.las"), "keep_bare.las");
    let told = PointCloud::load_in_units(&bare, &UnitsOverride::parse("foot").unwrap(), None).unwrap();
    assert!(told.projection.is_empty());
    let out = tmp("keep3.las");
    write_las_points(&out, &pts, &told, None, None).unwrap();
    assert_eq!(read_las(&out, None).unwrap().units.horizontal, LinearUnit::Foot);
}

#[test]
fn tiles_in_feet_and_metres_merge_after_conversion() {
    let city = small_city();
    // Split the city in two halves at x = 80 m (local), one written in
    // metres (no unit stated), the other in feet (GeoTIFF keys).
    let split = |west: bool| {
        let keep: Vec<bool> = city.points.iter().map(|p| (p[0] < 80.0) == west).collect();
        let mut c = city.clone();
        let mut k = keep.iter();
        c.points.retain(|_| *k.next().unwrap());
        c.attributes.retain_indices(&keep);
        c
    };
    let west = write_in(&split(true), Units::METRES, "west_m.las");
    let east =
        write_in(&split(false), units(LinearUnit::Foot, LinearUnit::Foot, UnitSource::GeotiffKey), "east_ft.las");
    let loaded = load_tiles_in(&[west.clone(), east.clone()], None, &UnitsOverride::default(), None).unwrap();
    assert_eq!(loaded.cloud.len(), city.len());
    assert_eq!(loaded.cloud.units, Units::METRES, "the first tile's units");
    assert_eq!(loaded.notes.len(), 1, "{:?}", loaded.notes);
    assert!(loaded.notes[0].contains("east_ft.las") && loaded.notes[0].contains("foot"), "{}", loaded.notes[0]);
    // Every point where the metric city has it (file coordinates, metres).
    let whole = read_las(&write_in(&city, Units::METRES, "whole_m.las"), None).unwrap();
    let index = bto_core::world::KdIndex::build(&whole.points).unwrap();
    let worst = loaded
        .cloud
        .points
        .iter()
        .map(|p| {
            let file = loaded.cloud.to_file(&Point::new(p[0].into(), p[1].into(), p[2].into()));
            index.nearest(&whole.to_local(&file)).0
        })
        .fold(0.0, f64::max);
    assert!(worst < 2e-3, "a point moved by {worst} m");
    // The other way round: the merged scene is in feet, the metric tile converted.
    let flipped = merge(&[&read_las(&east, None).unwrap(), &read_las(&west, None).unwrap()]).unwrap();
    assert_eq!(flipped.units.horizontal, LinearUnit::Foot);
    let b = flipped.file_bounds();
    let w = whole.file_bounds();
    assert!((b.min[0] * 0.3048 - w.min[0]).abs() < 1e-2 && (b.max[0] * 0.3048 - w.max[0]).abs() < 1e-2);
}

#[test]
fn the_unit_decides_the_density_in_metres() {
    let city = small_city();
    let m = read_las(&write_in(&city, Units::METRES, "dens_m.las"), None).unwrap();
    let f = read_las(
        &write_in(&city, units(LinearUnit::Foot, LinearUnit::Foot, UnitSource::GeotiffKey), "dens_ft.las"),
        None,
    )
    .unwrap();
    let idx = |c: &PointCloud| bto_core::world::KdIndex::build(&c.points).unwrap();
    let dm = bto_core::cloud::analyze_density(&m, &idx(&m), 3, 0.0);
    let df = bto_core::cloud::analyze_density(&f, &idx(&f), 3, 0.0);
    assert!((dm.safe_distance - df.safe_distance).abs() < 1e-5, "{} vs {}", dm.safe_distance, df.safe_distance);
}
