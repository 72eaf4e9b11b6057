//! Natural cubic splines parameterised by cumulative chord length.

use crate::geom::Point;

/// One coordinate of a natural cubic spline:
/// on `[s_j, s_{j+1}]`, `f(s) = a_j + b_j t + c_j t² + d_j t³` with `t = s − s_j`.
#[derive(Debug, Clone)]
pub struct CubicSpline {
    pub a: Vec<f64>,
    pub b: Vec<f64>,
    pub c: Vec<f64>,
    pub d: Vec<f64>,
}

impl CubicSpline {
    /// Fit through `(s[j], y[j])` with natural ends (`c_0 = c_n = 0`).
    /// `s` must be strictly increasing and hold at least two values.
    pub fn fit(s: &[f64], y: &[f64]) -> Self {
        let n = s.len() - 1; // number of intervals
        let h: Vec<f64> = (0..n).map(|j| s[j + 1] - s[j]).collect();
        let mut c = vec![0.0; n + 1];
        if n >= 2 {
            // Tridiagonal system for c_1 … c_{n−1} (Thomas algorithm).
            let m = n - 1;
            let mut diag = vec![0.0; m];
            let mut upper = vec![0.0; m];
            let mut rhs = vec![0.0; m];
            for k in 0..m {
                let j = k + 1;
                diag[k] = 2.0 * (h[j - 1] + h[j]);
                upper[k] = h[j];
                rhs[k] = 3.0 / h[j] * (y[j + 1] - y[j]) - 3.0 / h[j - 1] * (y[j] - y[j - 1]);
            }
            for k in 1..m {
                let lower = h[k]; // coefficient of c_{j-1} in row j = k+1
                let w = lower / diag[k - 1];
                diag[k] -= w * upper[k - 1];
                rhs[k] -= w * rhs[k - 1];
            }
            c[m] = rhs[m - 1] / diag[m - 1];
            for k in (0..m - 1).rev() {
                c[k + 1] = (rhs[k] - upper[k] * c[k + 2]) / diag[k];
            }
        }
        let mut b = vec![0.0; n];
        let mut d = vec![0.0; n];
        for j in 0..n {
            b[j] = (y[j + 1] - y[j]) / h[j] - h[j] * (2.0 * c[j] + c[j + 1]) / 3.0;
            d[j] = (c[j + 1] - c[j]) / (3.0 * h[j]);
        }
        Self { a: y.to_vec(), b, c, d }
    }

    fn eval_in(&self, j: usize, t: f64) -> [f64; 3] {
        let (a, b, c, d) = (self.a[j], self.b[j], self.c[j], self.d[j]);
        [a + t * (b + t * (c + t * d)), b + t * (2.0 * c + 3.0 * t * d), 2.0 * c + 6.0 * t * d]
    }
}

/// A 3D curve `(x(s), y(s), z(s))` through the key points.
#[derive(Debug, Clone)]
pub struct NaturalSpline {
    /// Knot parameters: cumulative chord length of the key points.
    pub knots: Vec<f64>,
    pub axes: [CubicSpline; 3],
}

impl NaturalSpline {
    /// Fit through `points` (at least two, no two consecutive equal).
    pub fn fit(points: &[Point]) -> Self {
        let knots = crate::geom::cumulative_length(points);
        let axis = |k: usize| {
            let y: Vec<f64> = points.iter().map(|p| p[k]).collect();
            CubicSpline::fit(&knots, &y)
        };
        Self { knots: knots.clone(), axes: [axis(0), axis(1), axis(2)] }
    }

    /// Parameter range `[0, total chord length]`.
    pub fn length_param(&self) -> f64 {
        *self.knots.last().expect("at least two knots")
    }

    /// Interval index for parameter `s`.
    pub fn interval(&self, s: f64) -> usize {
        let n = self.knots.len() - 1;
        self.knots.partition_point(|&k| k <= s).saturating_sub(1).min(n - 1)
    }

    /// Position, first and second derivative with respect to `s`.
    pub fn eval_all(&self, s: f64) -> [Point; 3] {
        let j = self.interval(s);
        let t = s - self.knots[j];
        let [x, y, z] = [0, 1, 2].map(|k| self.axes[k].eval_in(j, t));
        [Point::new(x[0], y[0], z[0]), Point::new(x[1], y[1], z[1]), Point::new(x[2], y[2], z[2])]
    }

    pub fn eval(&self, s: f64) -> Point {
        self.eval_all(s)[0]
    }

    /// Samples at most `spacing` apart in the parameter, knots included
    /// exactly. Also returns, for each sample, the interval it ends.
    pub fn sample(&self, spacing: f64) -> (Vec<Point>, Vec<usize>) {
        let mut pts = vec![self.eval(0.0)];
        let mut interval = vec![0];
        for j in 0..self.knots.len() - 1 {
            let (s0, s1) = (self.knots[j], self.knots[j + 1]);
            let n = ((s1 - s0) / spacing).ceil().max(1.0) as usize;
            for k in 1..=n {
                let s = s0 + (s1 - s0) * k as f64 / n as f64;
                let t = s - s0;
                let p = if k == n {
                    Point::new(self.axes[0].a[j + 1], self.axes[1].a[j + 1], self.axes[2].a[j + 1])
                } else {
                    Point::from([0, 1, 2].map(|a| self.axes[a].eval_in(j, t)[0]))
                };
                pts.push(p);
                interval.push(j);
            }
        }
        (pts, interval)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interpolates_and_has_natural_ends() {
        let pts: Vec<Point> = [(0.0, 0.0), (3.0, 4.0), (6.0, 0.0), (9.0, 4.0), (12.0, 1.0)]
            .iter()
            .map(|&(x, y)| Point::new(x, y, 0.0))
            .collect();
        let sp = NaturalSpline::fit(&pts);
        for (p, s) in pts.iter().zip(&sp.knots) {
            assert!((sp.eval(*s) - p).norm() < 1e-9);
        }
        let [_, _, dd0] = sp.eval_all(0.0);
        let [_, _, ddn] = sp.eval_all(sp.length_param());
        assert!(dd0.norm() < 1e-9 && ddn.norm() < 1e-9, "{dd0} {ddn}");
        // C2 across every interior knot: left and right limits agree.
        for j in 1..sp.knots.len() - 1 {
            let s = sp.knots[j];
            for k in 0..3 {
                let left = sp.axes[k].eval_in(j - 1, s - sp.knots[j - 1]);
                let right = sp.axes[k].eval_in(j, 0.0);
                for o in 0..3 {
                    assert!((left[o] - right[o]).abs() < 1e-8, "knot {j} axis {k} order {o}: {left:?} vs {right:?}");
                }
            }
        }
    }

    #[test]
    fn two_points_is_a_straight_line() {
        let sp = NaturalSpline::fit(&[Point::new(0.0, 0.0, 0.0), Point::new(4.0, 3.0, 0.0)]);
        assert!((sp.eval(2.5) - Point::new(2.0, 1.5, 0.0)).norm() < 1e-12);
    }
}
