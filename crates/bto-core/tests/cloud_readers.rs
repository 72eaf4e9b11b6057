//! Readers against independently built files: exact counts, bounds,
//! attributes; every kind of bad file gets its error, never a panic.

mod common;

use bto_core::cloud::{CloudError, PointCloud};
use common::cloud::*;

fn check_fixture(fx: &LasFixture, name: &str) {
    let path = tmp(name);
    std::fs::write(&path, fx.bytes()).unwrap();
    let c = PointCloud::load(&path, None).unwrap_or_else(|e| panic!("{name}: {e}"));
    assert_eq!(c.len(), fx.points.len(), "{name}: point count");
    let b = c.file_bounds();
    let (mut min, mut max) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    for i in 0..fx.points.len() {
        let p = fx.coords(i);
        for k in 0..3 {
            min[k] = min[k].min(p[k]);
            max[k] = max[k].max(p[k]);
        }
    }
    for k in 0..3 {
        assert!((b.min[k] - min[k]).abs() < 1e-3, "{name}: min[{k}] {} vs {}", b.min[k], min[k]);
        assert!((b.max[k] - max[k]).abs() < 1e-3, "{name}: max[{k}] {} vs {}", b.max[k], max[k]);
    }
    // Every point round-trips through the local frame within 1 mm.
    for i in 0..fx.points.len() {
        let q = c.points[i];
        let f = c.to_file(&bto_core::Point::new(q[0] as f64, q[1] as f64, q[2] as f64));
        let e = fx.coords(i);
        assert!(
            (f.x - e[0]).abs() < 1e-3 && (f.y - e[1]).abs() < 1e-3 && (f.z - e[2]).abs() < 1e-3,
            "{name}: point {i}"
        );
    }
    let class = c.attributes.classification.as_ref().unwrap();
    let intensity = c.attributes.intensity.as_ref().unwrap();
    let ret = c.attributes.return_number.as_ref().unwrap();
    for (i, p) in fx.points.iter().enumerate() {
        assert_eq!((class[i], intensity[i], ret[i]), (p.1, p.2, p.3), "{name}: attributes of point {i}");
    }
    assert_eq!(c.attributes.rgb.is_some(), fx.format == 2, "{name}: rgb presence");
    if let Some(rgb) = &c.attributes.rgb {
        assert_eq!(rgb[0], [1000, 2000, 3000]);
    }
}

#[test]
fn las_versions_1_0_to_1_4_read_exactly() {
    check_fixture(&LasFixture::new(0, 0, sample_points()), "v10.las");
    check_fixture(&LasFixture::new(2, 0, sample_points()), "v12.las");
    check_fixture(&LasFixture::new(2, 2, sample_points()), "v12rgb.las");
    check_fixture(&LasFixture::new(3, 0, sample_points()), "v13.las");
    check_fixture(&LasFixture::new(4, 6, sample_points()), "v14.las");
}

#[test]
fn real_delft_laz_counts_and_extent() {
    let c = PointCloud::load(&assets().join("clouds/delft_ahn3_1.laz"), None).unwrap();
    assert_eq!(c.len(), 640_510);
    let b = c.file_bounds();
    let size = [b.max[0] - b.min[0], b.max[1] - b.min[1], b.max[2] - b.min[2]];
    assert!((size[0] - 191.7).abs() < 0.1 && (size[1] - 228.5).abs() < 0.1 && (size[2] - 20.0).abs() < 0.1, "{size:?}");
    assert!(b.min[0] > 84_000.0 && b.min[1] > 447_000.0, "file coordinates kept: {b:?}");
    // The local frame keeps millimetres: compare with the las crate directly.
    let mut r = las::Reader::from_path(assets().join("clouds/delft_ahn3_1.laz")).unwrap();
    let pd = r.read_points(5000).unwrap();
    for (i, ((x, y), z)) in pd.x().zip(pd.y()).zip(pd.z()).enumerate() {
        let q = c.points[i];
        let f = c.to_file(&bto_core::Point::new(q[0] as f64, q[1] as f64, q[2] as f64));
        assert!((f.x - x).abs() < 1e-3 && (f.y - y).abs() < 1e-3 && (f.z - z).abs() < 1e-3, "point {i}");
    }
    let classes = c.attributes.classification.as_ref().unwrap();
    for k in [1u8, 2, 6, 9, 26] {
        assert!(classes.contains(&k), "class {k} present");
    }
}

fn load_bytes(bytes: Vec<u8>, name: &str) -> Result<PointCloud, CloudError> {
    let path = tmp(name);
    std::fs::write(&path, &bytes).unwrap();
    let from_file = PointCloud::load(&path, None);
    let from_mem = PointCloud::from_bytes(bytes, name);
    assert_eq!(from_file.is_ok(), from_mem.is_ok(), "{name}: file and memory readers agree");
    from_file
}

#[test]
fn bad_las_files_get_clear_errors() {
    let good = LasFixture::new(2, 0, sample_points()).bytes();
    // Truncated in the middle of the points.
    let err = load_bytes(good[..good.len() - 50].to_vec(), "cut.las").unwrap_err();
    assert!(matches!(err, CloudError::Truncated { .. } | CloudError::Las { .. }), "{err}");
    // A header that claims far more points than the file holds.
    let mut fx = LasFixture::new(2, 0, sample_points());
    fx.claimed = Some(4_000_000_000);
    let err = load_bytes(fx.bytes(), "liar.las").unwrap_err();
    assert!(err.to_string().contains("claims") || err.to_string().contains("not a valid"), "{err}");
    // Wrong magic.
    let mut bad = good.clone();
    bad[..4].copy_from_slice(b"LASX");
    let err = load_bytes(bad, "magic.las").unwrap_err();
    assert!(matches!(err, CloudError::Las { .. }), "{err}");
    // Only half a header.
    assert!(load_bytes(good[..100].to_vec(), "header.las").is_err());
    // No points at all.
    let err = load_bytes(LasFixture::new(2, 0, vec![]).bytes(), "empty.las").unwrap_err();
    assert!(matches!(err, CloudError::Empty { .. }), "{err}");
    // A NaN scale makes every coordinate NaN.
    let mut fx = LasFixture::new(2, 0, sample_points());
    fx.scale[1] = f64::NAN;
    let err = load_bytes(fx.bytes(), "nan.las").unwrap_err();
    assert!(matches!(err, CloudError::NonFinite { .. }) || err.to_string().contains("not a valid"), "{err}");
    // Random garbage with the right extension.
    assert!(load_bytes(vec![0x42; 4096], "garbage.laz").is_err());
}

#[test]
fn large_files_read_in_order_across_batches_and_name_the_bad_point() {
    // 2.6 M points: three reading batches, the first two converted on two
    // threads. Every point must come back in file order, and a bad point
    // in the second batch must be named by its index in the file.
    let n = 2_600_000usize;
    let pts: Vec<([i32; 3], u8, u16, u8)> =
        (0..n).map(|i| ([(i % 5000) as i32 * 7, (i / 5000) as i32 * 11, (i % 97) as i32], 2, 0, 1)).collect();
    let mut fx = LasFixture::new(2, 0, pts);
    let c = load_bytes(fx.bytes(), "big.las").unwrap();
    assert_eq!(c.len(), n);
    for i in (0..n).step_by(997).chain([n - 1]) {
        let f = c.to_file(&bto_core::Point::new(c.points[i][0] as f64, c.points[i][1] as f64, c.points[i][2] as f64));
        let want = fx.coords(i);
        assert!((f.x - want[0]).abs() < 1e-3 && (f.y - want[1]).abs() < 1e-3, "point {i}: {f} vs {want:?}");
    }
    let bad = 1_500_017;
    fx.points[bad].0[0] = 2_000_000_000; // 2 000 km east of the others
    match load_bytes(fx.bytes(), "far.las").unwrap_err() {
        CloudError::Extent { index, .. } => assert_eq!(index, bad as u64),
        e => panic!("expected an extent error, got {e}"),
    }
    fx.points[bad].0[0] = 0;
    let bytes = fx.bytes();
    let cut = bytes.len() - 20 * 1_000_000; // inside the second batch
    match load_bytes(bytes[..cut].to_vec(), "cut.las").unwrap_err() {
        CloudError::Truncated { claimed, found, .. } => assert_eq!((claimed, found), (n as u64, 1_600_000)),
        e => panic!("expected a truncation error, got {e}"),
    }
}

#[test]
fn truncated_laz_is_an_error_not_a_panic() {
    let bytes = std::fs::read(assets().join("clouds/delft_ahn3_2.laz")).unwrap();
    for cut in [bytes.len() / 2, bytes.len() - 1000, 400] {
        let r = load_bytes(bytes[..cut].to_vec(), "cut.laz");
        assert!(r.is_err(), "a LAZ cut at {cut} bytes loaded");
    }
    // Cut inside the points: named as a truncated file, not by the LAZ
    // decoder's I/O error.
    let r = load_bytes(bytes[..bytes.len() / 2].to_vec(), "cut.laz");
    assert!(matches!(r, Err(CloudError::EndsEarly { .. } | CloudError::Truncated { .. })), "{:?}", r.map(|c| c.len()));
}

fn ply_ascii(n_claimed: usize, rows: &[&str], extra_header: &str) -> Vec<u8> {
    let mut s = format!(
        "ply\nformat ascii 1.0\ncomment fixture\nelement vertex {n_claimed}\nproperty double x\nproperty double y\nproperty float z\n{extra_header}end_header\n"
    );
    for r in rows {
        s.push_str(r);
        s.push('\n');
    }
    s.into_bytes()
}

#[test]
fn ply_ascii_with_extra_properties() {
    let header = "property float nx\nproperty float ny\nproperty float nz\nproperty uchar red\nproperty uchar green\nproperty uchar blue\nproperty float intensity\nelement face 1\nproperty list uchar int vertex_indices\n";
    let rows = [
        "85000.5 447000.25 1.5 0 0 1 255 0 0 12",
        "85010.5 447020.25 -2.5 0 0 1 0 255 0 13",
        "85005.0 447010.00 7.0 0 0 1 0 0 255 14",
        "3 0 1 2",
    ];
    let c = load_bytes(ply_ascii(3, &rows, header), "a.ply").unwrap();
    assert_eq!(c.len(), 3);
    let b = c.file_bounds();
    assert_eq!((b.min[0], b.max[0]), (85000.5, 85010.5));
    assert_eq!((b.min[1], b.max[1]), (447000.25, 447020.25));
    assert_eq!((b.min[2], b.max[2]), (-2.5, 7.0));
    assert_eq!(c.attributes.rgb.as_ref().unwrap()[0], [65535, 0, 0]);
    assert_eq!(c.attributes.intensity.as_ref().unwrap(), &vec![12, 13, 14]);
    assert!(c.attributes.classification.is_none());
}

fn ply_binary(big_endian: bool, pts: &[[f32; 3]], claimed: usize) -> Vec<u8> {
    let fmt = if big_endian { "binary_big_endian" } else { "binary_little_endian" };
    let mut b = format!(
        "ply\nformat {fmt} 1.0\nelement vertex {claimed}\nproperty float x\nproperty float y\nproperty float z\nproperty uchar scalar_Classification\nend_header\n"
    )
    .into_bytes();
    for p in pts {
        for v in p {
            b.extend_from_slice(&if big_endian { v.to_be_bytes() } else { v.to_le_bytes() });
        }
        b.push(6);
    }
    b
}

#[test]
fn ply_binary_both_endians() {
    let pts = [[1.0f32, 2.0, 3.0], [-4.0, 5.5, 6.25], [10.0, -20.0, 0.5]];
    for be in [false, true] {
        let c = load_bytes(ply_binary(be, &pts, 3), if be { "be.ply" } else { "le.ply" }).unwrap();
        assert_eq!(c.len(), 3);
        let b = c.file_bounds();
        assert_eq!(b.min, [-4.0, -20.0, 0.5]);
        assert_eq!(b.max, [10.0, 5.5, 6.25]);
        assert_eq!(c.attributes.classification.as_ref().unwrap(), &vec![6, 6, 6]);
    }
}

#[test]
fn bad_ply_files_get_clear_errors() {
    let pts = [[1.0f32, 2.0, 3.0], [4.0, 5.0, 6.0]];
    // The header claims more vertices than the data holds.
    let err = load_bytes(ply_binary(false, &pts, 1000), "short.ply").unwrap_err();
    assert!(matches!(err, CloudError::Ply { .. }), "{err}");
    let err = load_bytes(ply_ascii(5, &["1 2 3", "4 5 6"], ""), "short_ascii.ply").unwrap_err();
    assert!(matches!(err, CloudError::Ply { .. }), "{err}");
    // A count so large it must not be preallocated.
    assert!(load_bytes(ply_binary(false, &pts, usize::MAX / 2), "huge.ply").is_err());
    // Lies about types: a non-number in an ascii float column.
    assert!(load_bytes(ply_ascii(2, &["1 2 three", "4 5 6"], ""), "type.ply").is_err());
    // No z.
    let no_z =
        b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nend_header\n1 2\n".to_vec();
    let err = load_bytes(no_z, "noz.ply").unwrap_err();
    assert!(err.to_string().contains("'z'"), "{err}");
    // NaN coordinates.
    let err = load_bytes(ply_ascii(2, &["1 2 3", "nan 5 6"], ""), "nan.ply").unwrap_err();
    assert!(matches!(err, CloudError::NonFinite { .. }) || matches!(err, CloudError::Ply { .. }), "{err}");
    // Empty.
    let err = load_bytes(ply_ascii(0, &[], ""), "empty.ply").unwrap_err();
    assert!(matches!(err, CloudError::Empty { .. }), "{err}");
    // Not a PLY at all.
    assert!(load_bytes(b"solid ascii stl\n".to_vec(), "stl.ply").is_err());
}

#[test]
fn writers_round_trip_in_file_coordinates() {
    use bto_core::Point;
    let origin = [85_000.0, 447_000.0, -1.0];
    let path: Vec<Point> =
        (0..50).map(|i| Point::new(i as f64 * 0.37, 10.0 + i as f64, 5.0 + (i as f64).sin())).collect();
    for ext in ["las", "laz"] {
        let f = tmp(&format!("path.{ext}"));
        bto_core::cloud::write_las_points(&f, &path, origin, None, None).unwrap();
        let c = PointCloud::load(&f, None).unwrap();
        assert_eq!(c.len(), 50);
        for (i, q) in c.points.iter().enumerate() {
            let back = c.to_file(&Point::new(q[0] as f64, q[1] as f64, q[2] as f64));
            let want = path[i] + Point::from(origin);
            assert!((back - want).norm() < 1e-3 + 1e-9, "{ext}: point {i} {back} vs {want}");
        }
    }
    let f = tmp("path.ply");
    bto_core::cloud::write_ply_polyline(&f, &path, origin).unwrap();
    let c = PointCloud::load(&f, None).unwrap();
    assert_eq!(c.len(), 50);
    let text = std::fs::read_to_string(&f).unwrap();
    assert!(text.contains("element edge 49"), "polyline edges");
}

/// Point-wise LAZ (LASzip compressor 1, older LAStools output) is valid:
/// it must read to exactly the points of the same cloud stored uncompressed,
/// for LAS 1.0–1.3 and with and without colour. A truncated copy is a
/// truncation error, not a panic message.
#[test]
fn pointwise_laz_reads_the_same_points_as_the_uncompressed_file() {
    for (minor, format) in [(0, 0), (2, 0), (2, 2), (3, 0)] {
        let fx = LasFixture::new(minor, format, sample_points());
        let plain = fx.bytes();
        let laz_bytes = pointwise_laz(&plain);
        assert!(laz_bytes.len() < plain.len(), "it really is compressed");
        let name = format!("pointwise_{minor}_{format}.laz");
        let a = load_bytes(plain.clone(), "plain.las").unwrap();
        let b = load_bytes(laz_bytes.clone(), &name).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(a.origin, b.origin);
        assert_eq!(a.points, b.points, "{name}");
        assert_eq!(a.attributes.classification, b.attributes.classification);
        assert_eq!(a.attributes.intensity, b.attributes.intensity);
        assert_eq!(a.attributes.return_number, b.attributes.return_number);
        assert_eq!(a.attributes.rgb, b.attributes.rgb);
        let cut = laz_bytes[..laz_bytes.len() * 2 / 3].to_vec();
        let err = load_bytes(cut, &format!("cut_{name}")).unwrap_err();
        assert!(matches!(err, CloudError::Truncated { .. } | CloudError::Las { .. }), "{err}");
    }
}

/// Decoding from memory (the app's asset loader) reports its progress,
/// rising to 1.
#[test]
fn decoding_from_bytes_reports_progress_up_to_one() {
    let bytes = std::fs::read(assets().join("clouds/delft_ahn3_1.laz")).unwrap();
    let seen = std::sync::Mutex::new(Vec::new());
    let cb = |f: f64| seen.lock().unwrap().push(f);
    let c = PointCloud::from_bytes_with_progress(bytes, "delft_ahn3_1.laz", Some(&cb)).unwrap();
    assert_eq!(c.len(), 640_510);
    let seen = seen.into_inner().unwrap();
    assert!(!seen.is_empty());
    assert!(seen.windows(2).all(|w| w[0] <= w[1]), "{seen:?}");
    assert_eq!(*seen.last().unwrap(), 1.0);
}
