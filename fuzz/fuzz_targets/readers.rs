#![no_main]
//! Every reader on arbitrary bytes: an error or a cloud, never a panic.

use bto_core::cloud::PointCloud;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    for name in ["f.las", "f.laz", "f.ply"] {
        if let Ok(c) = PointCloud::from_bytes(data.to_vec(), name) {
            assert!(c.points.iter().all(|p| p.iter().all(|v| v.is_finite())));
        }
    }
});
