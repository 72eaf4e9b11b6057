//! Vehicle parameters drawn from distributions, one draw per campaign run
//! (seeded: run `i` from its own stream).

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// `{ normal = [mean, sigma] }` or `{ uniform = [low, high] }`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum Distribution {
    Normal([f64; 2]),
    Uniform([f64; 2]),
}

/// A distribution that cannot be drawn from.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DistributionError {
    #[error("normal = [mean, sigma] needs a finite mean and sigma ≥ 0, got {0:?}")]
    Normal([f64; 2]),
    #[error("uniform = [low, high] needs finite low ≤ high, got {0:?}")]
    Uniform([f64; 2]),
}

impl Distribution {
    pub fn validate(&self) -> Result<(), DistributionError> {
        match *self {
            Distribution::Normal([m, s]) if m.is_finite() && s.is_finite() && s >= 0.0 => Ok(()),
            Distribution::Uniform([a, b]) if a.is_finite() && b.is_finite() && a <= b => Ok(()),
            Distribution::Normal(v) => Err(DistributionError::Normal(v)),
            Distribution::Uniform(v) => Err(DistributionError::Uniform(v)),
        }
    }

    /// One draw, positive: a draw ≤ 0 is drawn again (a truncated
    /// distribution); `None` if 100 draws were not positive.
    pub fn draw_positive(&self, rng: &mut ChaCha8Rng) -> Option<f64> {
        (0..100).map(|_| self.draw(rng)).find(|v| *v > 0.0)
    }

    pub fn draw(&self, rng: &mut ChaCha8Rng) -> f64 {
        match *self {
            Distribution::Uniform([a, b]) => {
                if a == b {
                    a
                } else {
                    rng.random_range(a..b)
                }
            }
            Distribution::Normal([m, s]) => m + s * crate::stats::standard_normal(rng),
        }
    }
}

/// The generator of run `stream`'s variation (apart from its wind and
/// estimation noise).
pub fn rng(seed: u64, stream: u64) -> ChaCha8Rng {
    let mut r = ChaCha8Rng::seed_from_u64(seed ^ 0x7661_7279_7661_7279);
    r.set_stream(stream);
    r
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn draws_follow_their_distribution() {
        let mut r = rng(1, 0);
        let n = 50_000;
        let v: Vec<f64> = (0..n).map(|_| Distribution::Normal([1.5, 0.1]).draw(&mut r)).collect();
        let mean = v.iter().sum::<f64>() / n as f64;
        let sd = (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64).sqrt();
        assert!((mean - 1.5).abs() < 0.005 && (sd - 0.1).abs() < 0.005, "{mean} {sd}");
        let u: Vec<f64> = (0..n).map(|_| Distribution::Uniform([2.0, 4.0]).draw(&mut r)).collect();
        assert!(u.iter().all(|x| (2.0..4.0).contains(x)));
        assert!((u.iter().sum::<f64>() / n as f64 - 3.0).abs() < 0.02);
        assert!(Distribution::Normal([-5.0, 0.1]).draw_positive(&mut r).is_none());
        assert!(Distribution::Uniform([3.0, 1.0]).validate().is_err());
    }
}
