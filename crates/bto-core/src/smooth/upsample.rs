use rand::Rng;
use serde::{Deserialize, Serialize};

use crate::geom::{Point, cumulative_length, dedup_path};
use crate::plan::Control;
use crate::world::CollisionWorld;

/// The largest up-sample iteration count accepted (about a minute on a
/// large cloud); more is refused as bad input rather than run.
pub const MAX_UPSAMPLE_ITERS: usize = 10_000_000;

/// How pairs are drawn.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct UpsampleParams {
    pub iters: usize,
    /// Local pairs: `d2 = d1 + u · local_span`. A share of the draws is
    /// local, adapting to how often each kind is accepted; 0 draws only the
    /// paper's uniform pairs.
    pub local_span: f64,
}

impl UpsampleParams {
    /// The paper's up-sample: `iters` uniform pairs.
    pub fn uniform(iters: usize) -> Self {
        Self { iters, local_span: 0.0 }
    }
    /// Uniform and local pairs; local pairs span up to three steps.
    pub fn adaptive(iters: usize, step: f64) -> Self {
        Self { iters, local_span: 3.0 * step }
    }
}

/// Iterated random partial shortcuts (the paper's up-sample step).
///
/// Each iteration draws `d1 ≤ d2` along the path, interpolates the points
/// γ1, γ2 at those arc lengths (continuous, never rounded), and when γ1 → γ2
/// is free and strictly shorter than the path between them, replaces
/// everything between them. The pieces p_i → γ1 and γ2 → p_{j+1} are checked
/// too, so every kept segment passed the exact test. The length never
/// increases; the endpoints never move. Stops early (returning the valid
/// path so far) when `control` says so.
pub fn upsample<W: CollisionWorld + ?Sized, R: Rng + ?Sized>(
    world: &W,
    path: &[Point],
    params: &UpsampleParams,
    rng: &mut R,
    control: &Control<'_>,
) -> Vec<Point> {
    let mut p = path.to_vec();
    if p.len() < 2 {
        return p;
    }
    let mut cs = cumulative_length(&p);
    // Accepted / drawn, per kind (uniform, local), with a uniform prior.
    let mut hits = [1.0f64; 2];
    let mut draws = [2.0f64; 2];
    for it in 0..params.iters {
        if it % 64 == 63 && control.should_stop().is_some() {
            break;
        }
        let total = *cs.last().expect("non-empty");
        if total <= 0.0 {
            break;
        }
        let local = params.local_span > 0.0 && {
            let (ru, rl) = (hits[0] / draws[0], hits[1] / draws[1]);
            rng.random::<f64>() < (rl / (ru + rl)).clamp(0.2, 0.8)
        };
        let (d1, d2) = if local {
            let d1 = rng.random::<f64>() * total;
            (d1, (d1 + rng.random::<f64>() * params.local_span).min(total))
        } else {
            let (a, b) = (rng.random::<f64>() * total, rng.random::<f64>() * total);
            (a.min(b), a.max(b))
        };
        let kind = usize::from(local);
        draws[kind] += 1.0;
        let i = segment_at(&cs, d1);
        let j = segment_at(&cs, d2);
        if i == j {
            continue; // both on one straight segment: nothing to gain
        }
        let g1 = interpolate(&p, &cs, i, d1);
        let g2 = interpolate(&p, &cs, j, d2);
        // Zero-gain replacements (collinear vertices) only add vertices.
        if (g2 - g1).norm() >= (d2 - d1) * (1.0 - 1e-12) {
            continue;
        }
        if !world.segment_free(&g1, &g2) || !world.segment_free(&p[i], &g1) || !world.segment_free(&g2, &p[j + 1]) {
            continue;
        }
        hits[kind] += 1.0;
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
