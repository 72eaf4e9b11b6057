//! Sampling and interval estimates that the core's layers share (the
//! generated clouds, wind, estimation noise, distributions, campaigns).

use rand::Rng;

/// A standard normal draw (Box–Muller): the core's normal sampler (wind,
/// estimation noise, distributions, the generated city), except the
/// LiDAR's range noise, which draws hundreds of thousands a simulated
/// second and takes rand_distr's ziggurat (a third of the time).
pub fn standard_normal(rng: &mut impl Rng) -> f64 {
    let u1: f64 = rng.random_range(f64::MIN_POSITIVE..1.0);
    let u2: f64 = rng.random();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// Wilson's score interval for `passed` successes in `runs` trials at
/// confidence `z` (1.96: 95 %): (low, high).
pub fn wilson(passed: usize, runs: usize, z: f64) -> (f64, f64) {
    if runs == 0 {
        return (0.0, 1.0);
    }
    let n = runs as f64;
    let p = passed as f64 / n;
    let z2 = z * z;
    let centre = (p + z2 / (2.0 * n)) / (1.0 + z2 / n);
    let half = z / (1.0 + z2 / n) * (p * (1.0 - p) / n + z2 / (4.0 * n * n)).sqrt();
    ((centre - half).max(0.0), (centre + half).min(1.0))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wilson_bounds_match_known_values() {
        // Wilson (1927) as tabulated, e.g. 19/20 at 95 %: 0.7639 – 0.9911.
        let (lo, hi) = wilson(19, 20, 1.96);
        assert!((lo - 0.7639).abs() < 5e-4 && (hi - 0.9911).abs() < 5e-4, "{lo} {hi}");
        let (lo, hi) = wilson(0, 10, 1.96);
        assert!(lo == 0.0 && (hi - 0.2775).abs() < 5e-4, "{hi}");
        let (lo, hi) = wilson(200, 200, 1.96);
        assert!((lo - 0.9812).abs() < 5e-4 && hi == 1.0, "{lo}");
    }
}
