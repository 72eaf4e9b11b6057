use rand::Rng;

use crate::geom::{Point, cumulative_length, dedup_path};
use crate::world::CollisionWorld;

/// Iterated random partial shortcuts (the paper's up-sample step).
///
/// Each iteration draws `d1 ≤ d2` uniformly along the path, interpolates the
/// points γ1, γ2 at those arc lengths (continuous, never rounded), and when
/// γ1 → γ2 is free replaces everything between them. The pieces p_i → γ1 and
/// γ2 → p_{j+1} are checked too, so every kept segment passed the exact test.
/// The length never increases; the endpoints never move.
pub fn upsample<W: CollisionWorld + ?Sized, R: Rng + ?Sized>(
    world: &W,
    path: &[Point],
    iters: usize,
    rng: &mut R,
) -> Vec<Point> {
    let mut p = path.to_vec();
    if p.len() < 2 {
        return p;
    }
    let mut cs = cumulative_length(&p);
    for _ in 0..iters {
        let total = *cs.last().expect("non-empty");
        if total <= 0.0 {
            break;
        }
        let (mut d1, mut d2) = (rng.random::<f64>() * total, rng.random::<f64>() * total);
        if d1 > d2 {
            std::mem::swap(&mut d1, &mut d2);
        }
        let i = segment_at(&cs, d1);
        let j = segment_at(&cs, d2);
        if i == j {
            continue; // both on one straight segment: nothing to gain
        }
        let g1 = interpolate(&p, &cs, i, d1);
        let g2 = interpolate(&p, &cs, j, d2);
        if !world.segment_free(&g1, &g2) || !world.segment_free(&p[i], &g1) || !world.segment_free(&g2, &p[j + 1]) {
            continue;
        }
        let mut next = Vec::with_capacity(p.len() - (j - i) + 2);
        next.extend_from_slice(&p[..=i]);
        next.push(g1);
        next.push(g2);
        next.extend_from_slice(&p[j + 1..]);
        dedup_path(&mut next, 1e-9);
        p = next;
        cs = cumulative_length(&p);
    }
    p
}

/// Index `i` of the segment with `cs[i] ≤ d < cs[i+1]` (the last segment for
/// `d` at the very end).
fn segment_at(cs: &[f64], d: f64) -> usize {
    let n = cs.len();
    let i = cs.partition_point(|&c| c <= d);
    i.saturating_sub(1).min(n - 2)
}

fn interpolate(p: &[Point], cs: &[f64], i: usize, d: f64) -> Point {
    let h = cs[i + 1] - cs[i];
    if h <= 0.0 {
        return p[i];
    }
    let a = ((d - cs[i]) / h).clamp(0.0, 1.0);
    p[i] * (1.0 - a) + p[i + 1] * a
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn segment_lookup() {
        let cs = [0.0, 1.0, 3.0, 6.0];
        assert_eq!(segment_at(&cs, 0.0), 0);
        assert_eq!(segment_at(&cs, 0.99), 0);
        assert_eq!(segment_at(&cs, 1.0), 1);
        assert_eq!(segment_at(&cs, 5.9), 2);
        assert_eq!(segment_at(&cs, 6.0), 2);
    }
}
