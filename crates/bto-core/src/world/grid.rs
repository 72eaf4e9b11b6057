//! 2D occupancy grid loaded from an image (white free, black obstacle).
//!
//! Coordinates are image pixels: `x` = column, `y` = row, origin at the
//! top-left corner. Points are continuous; `(x, y)` lies in pixel
//! `(floor x, floor y)`. One pixel is one unit of length.

use std::path::Path;

use super::collision::CollisionWorld;
use crate::geom::{Aabb, Point, floor_i64};

#[derive(Debug, thiserror::Error)]
pub enum GridError {
    #[error("cannot read map {path}: {source}")]
    Io {
        path: String,
        #[source]
        source: std::io::Error,
    },
    #[error("cannot decode map {path} as an image: {source}")]
    Decode {
        path: String,
        #[source]
        source: image::ImageError,
    },
    #[error("map {path} is empty (0 x 0 pixels)")]
    Empty { path: String },
    #[error("grid data has {got} cells, expected {width} x {height}")]
    Size { width: usize, height: usize, got: usize },
}

/// A planar occupancy grid.
#[derive(Debug, Clone)]
pub struct GridWorld {
    width: usize,
    height: usize,
    /// Row-major, `true` = obstacle.
    blocked: Vec<bool>,
}

impl GridWorld {
    /// Build from row-major occupancy (`true` = obstacle).
    pub fn from_cells(width: usize, height: usize, blocked: Vec<bool>) -> Result<Self, GridError> {
        if blocked.len() != width * height {
            return Err(GridError::Size { width, height, got: blocked.len() });
        }
        if width == 0 || height == 0 {
            return Err(GridError::Empty { path: "<memory>".into() });
        }
        Ok(Self { width, height, blocked })
    }

    /// Decode an image (BMP, PNG): pixels darker than mid-grey are obstacles.
    pub fn from_image_bytes(bytes: &[u8], name: &str) -> Result<Self, GridError> {
        let img =
            image::load_from_memory(bytes).map_err(|source| GridError::Decode { path: name.to_string(), source })?;
        let luma = img.to_luma8();
        let (w, h) = (luma.width() as usize, luma.height() as usize);
        if w == 0 || h == 0 {
            return Err(GridError::Empty { path: name.to_string() });
        }
        let blocked = luma.pixels().map(|p| p.0[0] < 128).collect();
        Ok(Self { width: w, height: h, blocked })
    }

    /// Load a map file.
    pub fn load(path: &Path) -> Result<Self, GridError> {
        let name = path.display().to_string();
        let bytes = std::fs::read(path).map_err(|source| GridError::Io { path: name.clone(), source })?;
        Self::from_image_bytes(&bytes, &name)
    }

    pub fn width(&self) -> usize {
        self.width
    }
    pub fn height(&self) -> usize {
        self.height
    }

    /// Is pixel `(cx, cy)` an obstacle? Pixels outside the image are.
    pub fn cell_blocked(&self, cx: i64, cy: i64) -> bool {
        if cx < 0 || cy < 0 || cx >= self.width as i64 || cy >= self.height as i64 {
            return true;
        }
        self.blocked[cy as usize * self.width + cx as usize]
    }

    /// An independent check, for verification: sample every segment of
    /// `path` at `spacing` pixels and test each sample's pixel. Slower than
    /// the exact traversal and shares no code with it.
    pub fn sampled_path_free(&self, path: &[Point], spacing: f64) -> bool {
        path.windows(2).all(|w| {
            let d = w[1] - w[0];
            let n = (d.norm() / spacing).ceil().max(1.0) as usize;
            (0..=n).all(|k| {
                let p = w[0] + d * (k as f64 / n as f64);
                !self.cell_blocked(p.x.floor() as i64, p.y.floor() as i64)
            })
        }) && path.iter().all(|p| !self.cell_blocked(p.x.floor() as i64, p.y.floor() as i64))
    }

    /// Fraction of pixels that are obstacles.
    pub fn obstacle_fraction(&self) -> f64 {
        self.blocked.iter().filter(|b| **b).count() as f64 / self.blocked.len() as f64
    }
}

impl CollisionWorld for GridWorld {
    fn bounds(&self) -> Aabb {
        Aabb::new(Point::zeros(), Point::new(self.width as f64, self.height as f64, 0.0))
    }

    fn dim(&self) -> usize {
        2
    }

    fn is_free(&self, p: &Point) -> bool {
        p.x.is_finite() && p.y.is_finite() && !self.cell_blocked(floor_i64(p.x), floor_i64(p.y))
    }

    /// Exact grid traversal: every pixel the segment passes through is
    /// visited; where it passes exactly through a pixel corner, both pixels
    /// beside the corner are checked too, so a path never squeezes
    /// diagonally between two obstacle pixels.
    ///
    /// A segment is free only if both endpoints are: an endpoint on a pixel
    /// boundary belongs to the pixel `is_free` looks at, which the walk may
    /// only touch.
    fn first_hit(&self, a: &Point, b: &Point) -> Option<f64> {
        if !self.is_free(a) {
            return Some(0.0);
        }
        super::traverse::traverse([a.x, a.y], [b.x, b.y], |cx, cy, t0, _| self.cell_blocked(cx, cy).then_some(t0))
            .or_else(|| (!self.is_free(b)).then_some(1.0))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn world(rows: &[&str]) -> GridWorld {
        let h = rows.len();
        let w = rows[0].len();
        let cells = rows.iter().flat_map(|r| r.chars().map(|c| c == '#')).collect();
        GridWorld::from_cells(w, h, cells).unwrap()
    }

    fn p(x: f64, y: f64) -> Point {
        Point::new(x, y, 0.0)
    }

    #[test]
    fn thin_wall_is_never_jumped() {
        let w = world(&["..#..", "..#..", "..#.."]);
        assert!(!w.segment_free(&p(0.5, 1.5), &p(4.5, 1.5)));
        assert!(w.segment_free(&p(0.5, 1.5), &p(1.9, 0.2)));
        let t = w.first_hit(&p(0.5, 1.5), &p(4.5, 1.5)).unwrap();
        assert!((t - 1.5 / 4.0).abs() < 1e-9, "t = {t}");
    }

    #[test]
    fn diagonal_corner_squeeze_is_blocked() {
        // Two obstacle pixels touching at a corner: the diagonal through the
        // corner point is blocked.
        let w = world(&["#.", ".#"]);
        assert!(!w.segment_free(&p(1.5, 0.5), &p(0.5, 1.5)));
        let w2 = world(&[".#", "#."]);
        assert!(!w2.segment_free(&p(0.5, 0.5), &p(1.5, 1.5)));
    }

    /// An endpoint on a pixel boundary lies in the pixel to its right or
    /// below (`floor`); the walk towards it only touches that pixel. Segment
    /// and point checks must agree there.
    #[test]
    fn segment_is_free_only_if_its_endpoints_are() {
        let w = world(&["..#", "...", "..."]);
        let end = p(2.0, 0.5);
        assert!(!w.is_free(&end));
        assert!(!w.segment_free(&p(0.5, 0.5), &end));
        assert_eq!(w.first_hit(&p(0.5, 0.5), &end), Some(1.0));
        assert!(!w.segment_free(&end, &p(0.5, 0.5)));
        let w2 = world(&["...", "...", ".#."]);
        assert!(!w2.segment_free(&p(1.5, 0.5), &p(1.5, 2.0)));
        // A polyline of free segments is then a free path.
        let path = [p(0.5, 0.5), p(1.99, 0.5), p(1.5, 2.5)];
        assert!(path.windows(2).all(|s| w.segment_free(&s[0], &s[1])));
        assert!(w.path_free(&path));
    }

    #[test]
    fn out_of_bounds_is_blocked() {
        let w = world(&["...", "..."]);
        assert!(!w.is_free(&p(3.0, 0.5)));
        assert!(!w.is_free(&p(-0.1, 0.5)));
        assert!(!w.segment_free(&p(0.5, 0.5), &p(3.5, 0.5)));
        assert!(w.segment_free(&p(0.5, 0.5), &p(2.5, 1.5)));
    }

    #[test]
    fn vertical_and_reverse_segments() {
        let w = world(&["...", ".#.", "..."]);
        assert!(!w.segment_free(&p(1.5, 2.5), &p(1.5, 0.5)));
        assert!(w.segment_free(&p(0.5, 2.5), &p(0.5, 0.5)));
        assert!(!w.segment_free(&p(2.5, 1.5), &p(0.5, 1.5)));
    }

    #[test]
    fn garbage_bytes_are_a_decode_error() {
        let err = GridWorld::from_image_bytes(b"not an image", "x.bmp").unwrap_err();
        assert!(err.to_string().contains("x.bmp"), "{err}");
    }
}
