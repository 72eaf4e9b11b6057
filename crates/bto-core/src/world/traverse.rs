//! Exact 2D grid traversal (Amanatides & Woo), shared by the occupancy grid
//! and the solid-column layer.

/// Visit every cell the segment `a → b` (in cell units: cell `(i, j)` is
/// `[i, i+1) × [j, j+1)`) passes through, in order, with the parameter
/// interval `[t0, t1] ⊆ [0, 1]` spent in it. Where the segment passes exactly
/// through a cell corner, both cells beside the corner are visited too (with
/// an empty interval at the corner), so nothing squeezes between two cells
/// that touch diagonally. Stops at the first `Some` the visitor returns.
pub fn traverse<F>(a: [f64; 2], b: [f64; 2], mut visit: F) -> Option<f64>
where
    F: FnMut(i64, i64, f64, f64) -> Option<f64>,
{
    let (mut cx, mut cy) = (a[0].floor() as i64, a[1].floor() as i64);
    let (ex, ey) = (b[0].floor() as i64, b[1].floor() as i64);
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
    // Bounded: each step moves one cell closer to the end cell.
    let max_steps = (ex - cx).unsigned_abs() + (ey - cy).unsigned_abs() + 2;
    for _ in 0..max_steps {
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
    None
}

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
    fn single_cell_and_negative_directions() {
        assert_eq!(cells([0.2, 0.2], [0.8, 0.9]).len(), 1);
        let v = cells([2.5, 2.5], [0.5, 2.5]);
        assert_eq!(v.iter().map(|c| c.0).collect::<Vec<_>>(), [2, 1, 0]);
    }
}
