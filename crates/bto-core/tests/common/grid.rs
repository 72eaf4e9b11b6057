// Shared helpers for the 2D tests (included with `mod`).
#![allow(dead_code)]

use std::path::PathBuf;

use bto_core::{GridWorld, Point};

pub fn maps_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../assets/maps2d")
}

pub fn load_map(name: &str) -> GridWorld {
    GridWorld::load(&maps_dir().join(format!("{name}.bmp"))).expect("paper map loads")
}

pub fn p2(x: f64, y: f64) -> Point {
    Point::new(x, y, 0.0)
}

/// A grid from ASCII art: '#' is an obstacle; each character is `scale` px.
pub fn ascii_world(rows: &[&str], scale: usize) -> GridWorld {
    let h = rows.len() * scale;
    let w = rows[0].len() * scale;
    let mut cells = vec![false; w * h];
    for (r, row) in rows.iter().enumerate() {
        for (c, ch) in row.chars().enumerate() {
            if ch == '#' {
                for y in r * scale..(r + 1) * scale {
                    for x in c * scale..(c + 1) * scale {
                        cells[y * w + x] = true;
                    }
                }
            }
        }
    }
    GridWorld::from_cells(w, h, cells).unwrap()
}
