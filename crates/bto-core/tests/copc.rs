//! COPC: written by us, read back by the las crate's plain LAZ reader and by
//! its COPC reader, region reads equal to the whole read cut to the region.

mod common;

use bto_core::Point;
use bto_core::cloud::city::{CityParams, generate};
use bto_core::cloud::copc::{CopcWriteOptions, Region, is_copc_file, read_copc, source_quantization, write_copc};
use bto_core::cloud::{CloudError, PointCloud, read_las, write_las_points};
use common::cloud::*;

/// A generated city with RGB, intensity and return numbers, as LAS on
/// disk (1 mm grid), and that file read back.
fn city_las(name: &str) -> (std::path::PathBuf, PointCloud) {
    let p = CityParams { size: [180.0, 170.0], spacing: 0.7, seed: 5, ..Default::default() };
    let (cloud, _) = generate(&p);
    let pts: Vec<Point> = cloud.points.iter().map(|q| Point::new(q[0] as f64, q[1] as f64, q[2] as f64)).collect();
    let path = tmp(name);
    let intensity: Vec<u16> = (0..pts.len()).map(|i| (i * 37 % 65_000) as u16).collect();
    write_las_points(&path, &pts, cloud.origin, cloud.attributes.classification.as_deref(), Some(&intensity)).unwrap();
    let read = read_las(&path, None).unwrap();
    (path, read)
}

/// Points with their attributes, in a canonical order.
fn canonical(c: &PointCloud) -> Vec<([u32; 3], u8, u16)> {
    let mut v: Vec<_> = (0..c.len())
        .map(|i| {
            (
                c.points[i].map(f32::to_bits),
                c.attributes.classification.as_ref().unwrap()[i],
                c.attributes.intensity.as_ref().unwrap()[i],
            )
        })
        .collect();
    v.sort_unstable();
    v
}

fn convert(src: &std::path::Path, cloud: &PointCloud, out: &str) -> std::path::PathBuf {
    let (scale, offset) = source_quantization(src).unwrap().expect("a LAS source has a scale");
    let path = tmp(out);
    let opts = CopcWriteOptions { scale, offset: Some(offset), ..Default::default() };
    let w = write_copc(&path, cloud, &opts).unwrap();
    assert_eq!(w.points, cloud.len() as u64);
    assert!(w.nodes > 8 && w.depth >= 2, "a real octree: {w:?}");
    path
}

#[test]
fn a_written_copc_reads_back_identically() {
    let (src, cloud) = city_las("copc_src.las");
    let copc = convert(&src, &cloud, "round.copc.laz");
    assert!(is_copc_file(&copc).unwrap());
    // LAS 1.4 header: legacy count 0 (format 6), the 64-bit count set.
    let head = std::fs::read(&copc).unwrap();
    assert_eq!((head[24], head[25], head[104] & 0x3f), (1, 4, 6));
    assert_eq!(u32::from_le_bytes(head[107..111].try_into().unwrap()), 0);
    assert_eq!(u64::from_le_bytes(head[247..255].try_into().unwrap()), cloud.len() as u64);
    assert!(!is_copc_file(&src).unwrap());
    // The plain LAZ reader (variable-size chunks) and the COPC reader agree
    // with the source, point for point and attribute for attribute.
    let plain = read_las(&copc, None).unwrap();
    assert_eq!(plain.origin, cloud.origin);
    assert_eq!(canonical(&plain), canonical(&cloud));
    let (whole, stats) = read_copc(&copc, None, None).unwrap();
    assert_eq!(stats.points_total, cloud.len() as u64);
    assert_eq!(stats.points_decoded, stats.points_total);
    assert_eq!(stats.nodes_read, stats.nodes_total);
    assert_eq!(whole.origin, plain.origin);
    assert_eq!(whole.points, plain.points, "the COPC reader reads nodes in file order");
    // The las crate's own COPC query sees every point.
    let mut r = las::CopcReader::from_path(&copc).unwrap();
    let all = r.query(las::LodSelection::All, las::BoundsSelection::All).unwrap();
    assert_eq!(all.len(), cloud.len());
    let root = r.hierarchy_entry(&las::copc::VoxelKey::ROOT).unwrap();
    assert!(root.point_count > 0 && (root.point_count as usize) < cloud.len() / 4);
}

#[test]
fn a_region_read_is_the_whole_read_cut_to_the_region() {
    let (src, cloud) = city_las("copc_src2.las");
    let copc = convert(&src, &cloud, "region.copc.laz");
    let (whole, _) = read_copc(&copc, None, None).unwrap();
    // Edges half a millimetre off the grid: no point lies on them.
    let o = whole.origin;
    let region = Region::new([o[0] + 20.0005, o[1] + 30.0005], [o[0] + 75.0005, o[1] + 64.0005]).unwrap();
    let (part, stats) = read_copc(&copc, Some(&region), None).unwrap();
    let inside: Vec<usize> = (0..whole.len())
        .filter(|&i| {
            let p = whole.points[i];
            region.contains(f64::from(p[0]) + o[0], f64::from(p[1]) + o[1])
        })
        .collect();
    assert!(!inside.is_empty());
    assert_eq!(part.origin, whole.origin);
    assert_eq!(part.points, inside.iter().map(|&i| whole.points[i]).collect::<Vec<_>>());
    let class = part.attributes.classification.as_ref().unwrap();
    assert_eq!(
        class,
        &inside.iter().map(|&i| whole.attributes.classification.as_ref().unwrap()[i]).collect::<Vec<_>>()
    );
    assert_eq!(stats.points_kept, inside.len() as u64);
    assert!(stats.nodes_read < stats.nodes_total, "{stats:?}");
    assert!(stats.points_decoded < stats.points_total && stats.points_decoded >= stats.points_kept, "{stats:?}");
    println!("region read: {stats:?}");
    // A region beside the cloud holds nothing: an error that says so.
    let away = Region::new([o[0] - 500.0, o[1] - 500.0], [o[0] - 400.0, o[1] - 400.0]).unwrap();
    let err = read_copc(&copc, Some(&away), None).unwrap_err();
    assert!(matches!(err, CloudError::EmptyRegion { .. }), "{err}");
}

#[test]
fn colours_survive_and_bad_copc_files_are_errors() {
    let (_, mut cloud) = city_las("copc_src3.las");
    cloud.attributes.rgb = Some((0..cloud.len()).map(|i| [i as u16, (i * 3) as u16, 7]).collect());
    let path = tmp("rgb.copc.laz");
    write_copc(&path, &cloud, &CopcWriteOptions { offset: Some(cloud.origin), ..Default::default() }).unwrap();
    let (back, _) = read_copc(&path, None, None).unwrap();
    let key = |c: &PointCloud| {
        let mut v: Vec<_> =
            (0..c.len()).map(|i| (c.points[i].map(f32::to_bits), c.attributes.rgb.as_ref().unwrap()[i])).collect();
        v.sort_unstable();
        v
    };
    assert_eq!(key(&back), key(&cloud));
    // Truncated: an error, not a panic.
    let bytes = std::fs::read(&path).unwrap();
    let cut = tmp("cut.copc.laz");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    assert!(read_copc(&cut, None, None).is_err());
    // A plain LAS file is not COPC.
    let (src, _) = city_las("copc_src4.las");
    let err = read_copc(&src, None, None).unwrap_err();
    assert!(err.to_string().contains("COPC"), "{err}");
    assert!(Region::new([1.0, 0.0], [0.0, 1.0]).is_err());
    assert!(Region::new([0.0, f64::NAN], [1.0, 1.0]).is_err());
}

/// A corridor read keeps the points within its radius of the line, decodes
/// less than the rectangle around it, and the world built from it is free
/// only inside: the plan stays there, and nothing starts outside.
#[test]
fn a_corridor_read_plans_inside_the_corridor_only() {
    use bto_core::scene::{SceneOptions, build_scene};
    use bto_core::world::Invalid;
    use bto_core::{CollisionWorld, Control, Pipeline, PipelineParams, PlanParams};
    let p = CityParams { size: [420.0, 420.0], spacing: 1.0, seed: 9, facade_spacing: None, ..Default::default() };
    let (cloud, _) = generate(&p);
    let path = tmp("corridor.copc.laz");
    write_copc(&path, &cloud, &CopcWriteOptions { offset: Some(cloud.origin), ..Default::default() }).unwrap();
    let (whole, _) = read_copc(&path, None, None).unwrap();
    let o = whole.origin;
    // A diagonal, south-west to north-east, 40 m either side.
    let (a, b) = ([o[0] + 30.0, o[1] + 30.0], [o[0] + 390.0, o[1] + 390.0]);
    let corridor = Region::corridor(a, b, 40.0).unwrap();
    let (part, stats) = read_copc(&path, Some(&corridor), None).unwrap();
    let (rect, rect_stats) = read_copc(&path, Some(&Region::around(a, b, 40.0)), None).unwrap();
    assert_eq!(part.region, Some(corridor));
    let inside =
        whole.points.iter().filter(|q| corridor.contains(f64::from(q[0]) + o[0], f64::from(q[1]) + o[1])).count();
    assert_eq!(part.len(), inside);
    assert!(stats.points_decoded < rect_stats.points_decoded, "{stats:?} vs {rect_stats:?}");
    assert!(stats.nodes_read < rect_stats.nodes_read);
    assert!(part.len() * 2 < rect.len(), "a diagonal band is well under half its rectangle");

    let scene = build_scene(&part, &SceneOptions::default()).unwrap();
    let w = &scene.world;
    let keep = w.keep_in().expect("a corridor cloud keeps plans inside");
    assert!((keep.radius - 40.0).abs() < 1e-9);
    let at = |x: f64, y: f64, z: f64| part.to_local(&bto_core::Point::new(o[0] + x, o[1] + y, z));
    // A corner of the bounding rectangle: inside the planning box, outside
    // the corridor, and no points there (nothing was read).
    let corner = at(380.0, 40.0, 40.0);
    assert!(w.bounds().contains(&corner));
    assert!(matches!(w.why_invalid(&corner), Some(Invalid::OutsideCorridor { .. })), "{:?}", w.why_invalid(&corner));
    assert!(!w.is_free(&corner));
    // A segment from the line out of the band stops at its edge.
    let (on, off) = (at(200.0, 200.0, 45.0), at(260.0, 140.0, 45.0));
    assert!(w.is_free(&on), "{:?}", w.why_invalid(&on));
    let t = w.first_hit(&on, &off).expect("it leaves the corridor");
    let edge = on + (off - on) * t;
    assert!((keep.distance([edge.x, edge.y]) - 40.0).abs() < 1e-6, "stops at the edge: t {t}");
    assert!(w.segments_free(&[on, off]) == vec![false]);

    let (start, goal) = (at(40.0, 40.0, 45.0), at(380.0, 380.0, 45.0));
    assert_eq!(w.why_invalid(&start), None);
    let params = PipelineParams {
        plan: PlanParams::for_step(scene.step),
        smooth: bto_core::smooth::SmoothParams::for_safe_distance(scene.safe),
        seed: 3,
        ..Default::default()
    };
    let r = Pipeline::run(w, start, goal, &params, &Control::default()).unwrap();
    assert!(r.success());
    for s in &r.stages {
        let worst = s.points.iter().map(|q| keep.distance([q.x, q.y])).fold(0.0, f64::max);
        assert!(worst <= 40.0, "stage {:?} leaves the corridor by {:.2} m", s.name, worst - 40.0);
    }
}

/// A display copy of a whole file: the top levels of the octree within a
/// point budget, in the frame of every other read, spread over the whole
/// footprint.
#[test]
fn a_level_of_detail_read_keeps_to_its_budget_and_the_frame() {
    use bto_core::cloud::copc::read_copc_lod;
    let p = CityParams { size: [400.0, 400.0], spacing: 0.5, seed: 2, facade_spacing: None, ..Default::default() };
    let (cloud, _) = generate(&p);
    let path = tmp("lod.copc.laz");
    write_copc(&path, &cloud, &CopcWriteOptions { offset: Some(cloud.origin), ..Default::default() }).unwrap();
    let (whole, _) = read_copc(&path, None, None).unwrap();
    let units = Default::default();
    let budget = whole.len() as u64 / 5;
    let (lod, stats, level) = read_copc_lod(&path, budget, &units, None).unwrap();
    assert!(level >= 1, "more than the root fits a fifth of the points");
    assert!(lod.len() as u64 <= budget && lod.len() > whole.len() / 20, "{} of {budget}", lod.len());
    assert_eq!(stats.points_decoded, lod.len() as u64);
    assert_eq!(lod.origin, whole.origin);
    let all: std::collections::HashSet<[u32; 3]> = whole.points.iter().map(|q| q.map(f32::to_bits)).collect();
    assert!(lod.points.iter().all(|q| all.contains(&q.map(f32::to_bits))), "a subset of the points, same frame");
    // It covers the whole footprint, not one corner.
    let (a, b) = (whole.local_bounds(), lod.local_bounds());
    for k in 0..2 {
        assert!(b.min[k] - a.min[k] < 10.0 && a.max[k] - b.max[k] < 10.0, "axis {k}: {b:?} within {a:?}");
    }
    // A deeper budget reads more; an unbounded one reads everything; a
    // tiny one still reads the root.
    let (more, _, deeper) = read_copc_lod(&path, budget * 4, &units, None).unwrap();
    assert!(deeper > level && more.len() > lod.len());
    assert_eq!(read_copc_lod(&path, u64::MAX, &units, None).unwrap().0.len(), whole.len());
    let (root, _, zero) = read_copc_lod(&path, 1, &units, None).unwrap();
    assert!(zero == 0 && !root.is_empty());
}

/// Written column by column (files beside the output, as a cloud too
/// large to sort in memory is), the file holds the same points, reads
/// by region the same way, and leaves no column files behind.
#[test]
fn a_copc_written_by_columns_holds_the_same_cloud() {
    let (src, cloud) = city_las("copc_columns.las");
    let (scale, offset) = source_quantization(&src).unwrap().unwrap();
    let dir = tmp("columns");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("columns.copc.laz");
    let opts = CopcWriteOptions { scale, offset: Some(offset), column_points: 3_000, ..Default::default() };
    let w = write_copc(&path, &cloud, &opts).unwrap();
    assert_eq!(w.points, cloud.len() as u64);
    let left: Vec<_> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(left, vec![std::ffi::OsString::from("columns.copc.laz")], "the column files are gone");
    let (whole, stats) = read_copc(&path, None, None).unwrap();
    assert_eq!(canonical(&whole), canonical(&cloud));
    assert_eq!(stats.points_decoded, cloud.len() as u64);
    let mut r = las::CopcReader::from_path(&path).unwrap();
    assert_eq!(r.query(las::LodSelection::All, las::BoundsSelection::All).unwrap().len(), cloud.len());
    // The top levels are gathered from every column: the root spans the city.
    let root = r.hierarchy_entry(&las::copc::VoxelKey::ROOT).unwrap();
    assert!(root.point_count > 100);
    let o = whole.origin;
    let region = Region::new([o[0] + 20.0005, o[1] + 30.0005], [o[0] + 75.0005, o[1] + 64.0005]).unwrap();
    let (part, _) = read_copc(&path, Some(&region), None).unwrap();
    let inside =
        whole.points.iter().filter(|p| region.contains(f64::from(p[0]) + o[0], f64::from(p[1]) + o[1])).count();
    assert_eq!(part.len(), inside);
}

/// The city generated strip by strip: the layout of the city generated at
/// once, about as many points, every point inside the announced box, and
/// the same points for the same seed; written as a COPC stream, it reads
/// back as pushed.
#[test]
fn a_city_in_strips_is_the_city_with_its_own_sampling() {
    use bto_core::cloud::city::{generate_in_strips, strip_bounds};
    use bto_core::cloud::copc::{CopcSpec, CopcStream, StreamPoint};
    let p = CityParams {
        size: [330.0, 250.0],
        spacing: 0.6,
        seed: 8,
        ground_noise: 0.05,
        kerb_height: 0.12,
        courtyard: true,
        ..Default::default()
    };
    let (whole, layout) = generate(&p);
    let (min, max) = strip_bounds(&p);
    let collect = || {
        let mut pts: Vec<([f64; 3], u8)> = Vec::new();
        let mut strips = 0;
        let l = generate_in_strips(&p, |xyz, class| -> Result<(), ()> {
            strips += 1;
            pts.extend(xyz.iter().copied().zip(class.iter().copied()));
            Ok(())
        })
        .unwrap();
        (pts, l, strips)
    };
    let (pts, streamed, strips) = collect();
    assert!(strips >= 4, "{strips} strips");
    assert_eq!(streamed.buildings.len(), layout.buildings.len());
    assert_eq!(streamed.trees.len(), layout.trees.len());
    let shift = [p.origin[0] - whole.origin[0], p.origin[1] - whole.origin[1]];
    let dz = p.origin[2] - whole.origin[2];
    for (a, b) in streamed.buildings.iter().zip(&layout.buildings) {
        assert!((a.min[0] + shift[0] - b.min[0]).abs() < 1e-9 && (a.min[1] + shift[1] - b.min[1]).abs() < 1e-9);
        assert!((a.height + dz - b.height).abs() < 1e-9);
    }
    let ratio = pts.len() as f64 / whole.len() as f64;
    assert!((0.99..1.01).contains(&ratio), "{} vs {} points", pts.len(), whole.len());
    assert!(pts.iter().all(|(q, _)| (0..3).all(|k| q[k] >= min[k] && q[k] <= max[k])));
    let classes: std::collections::BTreeSet<u8> = pts.iter().map(|(_, c)| *c).collect();
    assert_eq!(classes, [1, 2, 6, 17].into_iter().collect());
    // No ground under a roof, as in the city generated at once.
    let tower = &streamed.tower;
    let under = pts.iter().filter(|(q, c)| {
        let (x, y) = (q[0] - p.origin[0], q[1] - p.origin[1]);
        *c == 2 && x > tower.min[0] && x < tower.max[0] && y > tower.min[1] && y < tower.max[1]
    });
    assert_eq!(under.count(), 0);
    assert_eq!(collect().0, pts, "the same seed, the same points");
    // Through the COPC stream (by columns).
    let path = tmp("strips.copc.laz");
    let spec = CopcSpec { column_points: 20_000, ..CopcSpec::metric(min, max, p.origin, pts.len() as u64) };
    let mut s = CopcStream::create(&path, spec).unwrap();
    for (q, c) in &pts {
        s.push(&StreamPoint { xyz: *q, intensity: 1000, classification: *c, return_number: 1, rgb: [0; 3] }).unwrap();
    }
    // A point outside the announced box is an error, not a wrong file.
    let outside = StreamPoint {
        xyz: [max[0] + 1.0, min[1], min[2]],
        intensity: 0,
        classification: 2,
        return_number: 1,
        rgb: [0; 3],
    };
    assert!(s.push(&outside).is_err());
    assert_eq!(s.finish().unwrap().points, pts.len() as u64);
    let (back, _) = read_copc(&path, None, None).unwrap();
    let key = |q: [f64; 3]| q.map(|v| (v * 1000.0).round() as i64);
    let mut a: Vec<_> = pts.iter().map(|(q, _)| key(*q)).collect();
    let f = back.frame();
    let mut b: Vec<_> = back.points.iter().map(|q| key(f.to_file(q.map(f64::from)))).collect();
    a.sort_unstable();
    b.sort_unstable();
    assert_eq!(a, b);
}
