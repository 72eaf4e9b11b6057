//! Exact 2D grid traversal (Amanatides & Woo), shared by the occupancy grid
//! and the solid-column layer.

use crate::geom::floor_i64;

/// Visit every cell the segment `a → b` (in cell units: cell `(i, j)` is
/// `[i, i+1) × [j, j+1)`) passes through, in order, with the parameter
/// interval `[t0, t1] ⊆ [0, 1]` spent in it. Where the segment passes exactly
/// through a cell corner, both cells beside the corner are visited too (with
/// an empty interval at the corner), so nothing squeezes between two cells
/// that touch diagonally. Stops at the first `Some` the visitor returns.
///
/// A segment that would cross more than [`MAX_TRAVERSE_CELLS`] cells, or
/// whose walk does not reach its end cell (rounding), is reported blocked at
/// the point reached: the fallback is never "free".
pub fn traverse<F>(a: [f64; 2], b: [f64; 2], mut visit: F) -> Option<f64>
where
    F: FnMut(i64, i64, f64, f64) -> Option<f64>,
{
    let (mut cx, mut cy) = (floor_i64(a[0]), floor_i64(a[1]));
    let (ex, ey) = (floor_i64(b[0]), floor_i64(b[1]));
    let dx = b[0] - a[0];
    let dy = b[1] - a[1];
    let step_x: i64 = if dx > 0.0 {
        1
    } else if dx < 0.0 {
        -1
    } else {
        0
    };
    let step_y: i64 = if dy > 0.0 {
        1
    } else if dy < 0.0 {
        -1
    } else {
        0
    };
    let t_delta_x = if step_x != 0 { 1.0 / dx.abs() } else { f64::INFINITY };
    let t_delta_y = if step_y != 0 { 1.0 / dy.abs() } else { f64::INFINITY };
    let mut t_max_x = match step_x {
        1 => ((cx + 1) as f64 - a[0]) / dx,
        -1 => (cx as f64 - a[0]) / dx,
        _ => f64::INFINITY,
    };
    let mut t_max_y = match step_y {
        1 => ((cy + 1) as f64 - a[1]) / dy,
        -1 => (cy as f64 - a[1]) / dy,
        _ => f64::INFINITY,
    };
    let mut t = 0.0;
    // Bounded: each step moves one cell closer to the end cell. `abs_diff`
    // cannot overflow, whatever the (saturated) cell indices.
    let cells = ex.abs_diff(cx).saturating_add(ey.abs_diff(cy));
    if cells > MAX_TRAVERSE_CELLS {
        return Some(0.0);
    }
    for _ in 0..cells + 2 {
        let t_next = t_max_x.min(t_max_y).min(1.0);
        if let Some(hit) = visit(cx, cy, t, t_next) {
            return Some(hit);
        }
        if (cx == ex && cy == ey) || t_next >= 1.0 {
            return None;
        }
        t = t_next;
        if (t_max_x - t_max_y).abs() <= 1e-12 {
            if let Some(hit) = visit(cx + step_x, cy, t, t).or_else(|| visit(cx, cy + step_y, t, t)) {
                return Some(hit);
            }
            cx += step_x;
            cy += step_y;
            t_max_x += t_delta_x;
            t_max_y += t_delta_y;
        } else if t_max_x < t_max_y {
            cx += step_x;
            t_max_x += t_delta_x;
        } else {
            cy += step_y;
            t_max_y += t_delta_y;
        }
    }
    Some(t)
}

/// The longest walk [`traverse`] takes (cells); longer segments are blocked.
pub const MAX_TRAVERSE_CELLS: u64 = 1 << 24;

#[cfg(test)]
mod tests {
    use super::*;

    fn cells(a: [f64; 2], b: [f64; 2]) -> Vec<(i64, i64, f64, f64)> {
        let mut v = Vec::new();
        traverse(a, b, |x, y, t0, t1| {
            v.push((x, y, t0, t1));
            None
        });
        v
    }

    #[test]
    fn visits_cells_in_order_with_intervals() {
        let v = cells([0.5, 0.5], [2.5, 0.5]);
        assert_eq!(v.iter().map(|c| (c.0, c.1)).collect::<Vec<_>>(), [(0, 0), (1, 0), (2, 0)]);
        assert!((v[1].2 - 0.25).abs() < 1e-12 && (v[1].3 - 0.75).abs() < 1e-12);
        assert_eq!(v[2].3, 1.0);
    }

    #[test]
    fn corner_visits_both_sides() {
        let v = cells([0.5, 0.5], [1.5, 1.5]);
        let ids: Vec<_> = v.iter().map(|c| (c.0, c.1)).collect();
        assert_eq!(ids, [(0, 0), (1, 0), (0, 1), (1, 1)]);
    }

    #[test]
    fn walks_that_do_not_finish_are_blocked_never_free() {
        // Far beyond any grid: more cells than the walk may take.
        assert_eq!(traverse([0.5, 0.5], [1e12, 0.5], |_, _, _, _| None), Some(0.0));
        // Saturated indices must not overflow the cell count.
        assert!(traverse([1e300, 0.5], [-1e300, 0.5], |_, _, _, _| None).is_some());
        assert!(traverse([f64::MAX, f64::MIN], [f64::MIN, f64::MAX], |_, _, _, _| None).is_some());
        // An ordinary walk still reports free.
        assert_eq!(traverse([0.5, 0.5], [9.5, 3.2], |_, _, _, _| None), None);
    }

    #[test]
    fn single_cell_and_negative_directions() {
        assert_eq!(cells([0.2, 0.2], [0.8, 0.9]).len(), 1);
        let v = cells([2.5, 2.5], [0.5, 2.5]);
        assert_eq!(v.iter().map(|c| c.0).collect::<Vec<_>>(), [2, 1, 0]);
    }
}
