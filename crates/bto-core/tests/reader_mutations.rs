//! A seeded mutation fuzzer over the readers, run as a normal test: valid
//! LAS, LAZ and PLY files with flipped bytes, overwritten header fields and
//! truncations must give an error or a cloud — never a panic, hang or
//! out-of-memory. (`fuzz/` has the same as a cargo-fuzz target.)

mod common;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use bto_core::cloud::PointCloud;
use common::cloud::*;

fn mutate(base: &[u8], rng: &mut ChaCha8Rng, header_len: usize) -> Vec<u8> {
    let mut b = base.to_vec();
    match rng.random_range(0..4) {
        0 => {
            // Flip a few bytes, mostly in the header.
            for _ in 0..rng.random_range(1..8) {
                let i = if rng.random_bool(0.7) {
                    rng.random_range(0..header_len.min(b.len()))
                } else {
                    rng.random_range(0..b.len())
                };
                b[i] ^= 1 << rng.random_range(0..8);
            }
        }
        1 => {
            // Overwrite a 4- or 8-byte field with an extreme value.
            let i = rng.random_range(0..header_len.min(b.len()).saturating_sub(8).max(1));
            let v: [u8; 8] = match rng.random_range(0..3) {
                0 => [0xff; 8],
                1 => [0; 8],
                _ => (u32::MAX / 3).to_le_bytes().repeat(2).try_into().unwrap(),
            };
            let n = if rng.random_bool(0.5) { 4 } else { 8 };
            b[i..i + n].copy_from_slice(&v[..n]);
        }
        2 => {
            let cut = rng.random_range(0..b.len());
            b.truncate(cut);
        }
        _ => {
            // Garbage appended, a byte removed in the middle.
            if !b.is_empty() {
                let i = rng.random_range(0..b.len());
                b.remove(i);
            }
            b.extend((0..rng.random_range(0..64)).map(|_| rng.random::<u8>()));
        }
    }
    b
}

fn survive(name: &str, base: Vec<u8>, header_len: usize, rounds: usize, seed: u64) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut errors = 0;
    for round in 0..rounds {
        let bytes = mutate(&base, &mut rng, header_len);
        let r = std::panic::catch_unwind(|| PointCloud::from_bytes(bytes.clone(), name));
        match r {
            Err(_) => {
                let path = tmp(&format!("crash-{round}-{name}"));
                std::fs::write(&path, &bytes).unwrap();
                panic!("{name}: the reader panicked on mutation {round} (saved to {})", path.display());
            }
            Ok(Err(_)) => errors += 1,
            Ok(Ok(c)) => assert!(c.points.iter().all(|p| p.iter().all(|v| v.is_finite()))),
        }
    }
    assert!(errors > 0, "{name}: no mutation was rejected — the test is not biting");
}

#[test]
fn las_mutations() {
    let base = LasFixture::new(2, 0, sample_points()).bytes();
    survive("m.las", base, 227, 3000, 1);
    let base = LasFixture::new(4, 6, sample_points()).bytes();
    survive("m14.las", base, 375, 3000, 2);
}

#[test]
fn laz_mutations() {
    // A small LAZ written by the las crate's writer.
    let pts: Vec<bto_core::Point> =
        (0..3000).map(|i| bto_core::Point::new(i as f64 * 0.1, (i % 50) as f64, (i % 7) as f64)).collect();
    let f = tmp("base.laz");
    bto_core::cloud::write_las_points(&f, &pts, [1000.0, 2000.0, 0.0], None, None).unwrap();
    survive("m.laz", std::fs::read(&f).unwrap(), 227, 1000, 3);
}

#[test]
fn ply_mutations() {
    let mut ascii = b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nproperty uchar red\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n".to_vec();
    ascii.extend_from_slice(b"1 2 3 255\n4 5 6 0\n7 8 9 10\n3 0 1 2\n");
    let hl = ascii.len() - 40;
    survive("m.ply", ascii, hl, 3000, 4);
    let mut bin = b"ply\nformat binary_big_endian 1.0\nelement vertex 50\nproperty double x\nproperty double y\nproperty double z\nend_header\n".to_vec();
    let hl = bin.len();
    for i in 0..150 {
        bin.extend_from_slice(&(i as f64).to_be_bytes());
    }
    survive("mb.ply", bin, hl, 3000, 5);
}
