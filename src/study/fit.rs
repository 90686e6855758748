//! Least-squares fits and confidence intervals for study summaries.
//!
//! - [`linear_fit`]: `y = intercept + slope·x` by least squares (faer's QR solve), with the
//!   slope's two-sided Student-t confidence interval (statrs) from the residual variance —
//!   the textbook ordinary-least-squares interval (e.g. Montgomery & Runger, *Applied
//!   Statistics and Probability for Engineers*, §11.4). An observed convergence order is the
//!   slope of `log(error)` against `log(Δx)`.
//! - [`LinearFit::slope_metrics`], [`LinearFit::slope_cell`]: the fitted slope as derived
//!   metrics and as a table cell.
//! - [`mean_ci`]: sample mean with its Student-t confidence interval (seeded repetitions).

use super::Metric;
use faer::Mat;
use faer::linalg::solvers::SolveLstsq;
use statrs::distribution::{ContinuousCDF, StudentsT};

/// Result of [`linear_fit`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinearFit {
    /// Fitted slope.
    pub slope: f64,
    /// Fitted intercept.
    pub intercept: f64,
    /// Lower end of the slope's confidence interval (NaN with fewer than 3 points).
    pub slope_lo: f64,
    /// Upper end of the slope's confidence interval.
    pub slope_hi: f64,
    /// Number of points.
    pub n: usize,
}

impl LinearFit {
    /// The slope and its interval as the derived metrics `<name>`, `<name>_lo`, `<name>_hi`
    /// of `case` (e.g. an observed order or an exponent).
    pub fn slope_metrics(&self, case: &str, name: &str) -> [Metric; 3] {
        [
            ("", self.slope),
            ("_lo", self.slope_lo),
            ("_hi", self.slope_hi),
        ]
        .map(|(suffix, value)| Metric {
            case: case.to_string(),
            name: format!("{name}{suffix}"),
            value,
        })
    }

    /// `slope [lo, hi]` with two decimals, for report tables.
    pub fn slope_cell(&self) -> String {
        format!(
            "{:.2} [{:.2}, {:.2}]",
            self.slope, self.slope_lo, self.slope_hi
        )
    }
}

/// The two-sided Student-t quantile for confidence `level` with `dof` degrees of freedom.
pub fn t_quantile(level: f64, dof: f64) -> f64 {
    StudentsT::new(0.0, 1.0, dof)
        .map(|t| t.inverse_cdf(0.5 + 0.5 * level))
        .unwrap_or(f64::NAN)
}

/// Least-squares line through `(x, y)` with a `level` (e.g. 0.95) confidence interval on the
/// slope. Needs at least two distinct `x`; with exactly two the interval is undefined (NaN).
pub fn linear_fit(x: &[f64], y: &[f64], level: f64) -> Option<LinearFit> {
    let n = x.len();
    if n != y.len() || n < 2 || x.iter().chain(y).any(|v| !v.is_finite()) {
        return None;
    }
    let xm = x.iter().sum::<f64>() / n as f64;
    let sxx: f64 = x.iter().map(|v| (v - xm) * (v - xm)).sum();
    if sxx <= 0.0 {
        return None;
    }
    // Centre x so the two columns are orthogonal-ish and the QR solve well conditioned.
    let a = Mat::<f64>::from_fn(n, 2, |i, j| if j == 0 { 1.0 } else { x[i] - xm });
    let b = Mat::<f64>::from_fn(n, 1, |i, _| y[i]);
    let sol = a.qr().solve_lstsq(&b);
    let (c0, slope) = (sol[(0, 0)], sol[(1, 0)]);
    let intercept = c0 - slope * xm;
    let (lo, hi) = if n > 2 {
        let ssr: f64 = (0..n)
            .map(|i| {
                let r = y[i] - (c0 + slope * (x[i] - xm));
                r * r
            })
            .sum();
        let se = (ssr / (n - 2) as f64 / sxx).sqrt();
        let t = t_quantile(level, (n - 2) as f64);
        (slope - t * se, slope + t * se)
    } else {
        (f64::NAN, f64::NAN)
    };
    Some(LinearFit {
        slope,
        intercept,
        slope_lo: lo,
        slope_hi: hi,
        n,
    })
}

/// Sample mean and the half-width of its `level` confidence interval (NaN for one sample).
pub fn mean_ci(values: &[f64], level: f64) -> (f64, f64) {
    let n = values.len();
    if n == 0 {
        return (f64::NAN, f64::NAN);
    }
    let mean = values.iter().sum::<f64>() / n as f64;
    if n == 1 {
        return (mean, f64::NAN);
    }
    let var = values.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / (n - 1) as f64;
    let half = t_quantile(level, (n - 1) as f64) * (var / n as f64).sqrt();
    (mean, half)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exact_line_has_zero_width_interval() {
        let x = [0.0, 1.0, 2.0, 3.0];
        let y: Vec<f64> = x.iter().map(|v| 2.0 * v - 1.0).collect();
        let f = linear_fit(&x, &y, 0.95).unwrap();
        assert!((f.slope - 2.0).abs() < 1e-12 && (f.intercept + 1.0).abs() < 1e-12);
        assert!((f.slope_hi - f.slope_lo).abs() < 1e-10);
    }

    #[test]
    fn interval_matches_hand_computation() {
        // y = x + (+1, −1, +1, −1): slope 0.6 by hand, s² = 3.2/2, Sxx = 5, t(0.975, 2) = 4.3027.
        let x = [0.0, 1.0, 2.0, 3.0];
        let y = [1.0, 0.0, 3.0, 2.0];
        let f = linear_fit(&x, &y, 0.95).unwrap();
        assert!((f.slope - 0.6).abs() < 1e-12, "{f:?}");
        let half = 4.302_652_729_749_464 * (1.6_f64 / 5.0).sqrt();
        assert!((f.slope_hi - 0.6 - half).abs() < 1e-9, "{f:?}");
    }

    #[test]
    fn mean_interval() {
        let (m, h) = mean_ci(&[1.0, 2.0, 3.0], 0.95);
        assert_eq!(m, 2.0);
        assert!((h - 4.302_652_729_749_464 / 3f64.sqrt()).abs() < 1e-9);
        assert!(mean_ci(&[1.0], 0.95).1.is_nan());
    }

    #[test]
    fn degenerate_inputs() {
        assert!(linear_fit(&[1.0, 1.0], &[0.0, 1.0], 0.95).is_none());
        assert!(linear_fit(&[1.0], &[0.0], 0.95).is_none());
        assert!(linear_fit(&[1.0, 2.0], &[0.0, f64::NAN], 0.95).is_none());
    }
}
