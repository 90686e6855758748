//! Periodic-signal analysis for force histories: the dominant frequency of a uniformly
//! sampled signal and the periods between its zero crossings.
//!
//! - [`dominant_frequency`]: the mean is removed, a Hann window applied and the discrete-time
//!   Fourier transform's power `|X(f)|²` scanned on a grid finer than `1/T` (zero-padding by
//!   evaluation, not by FFT: the signals here have at most a few thousand samples); the peak
//!   is refined by a parabola through the log-power of the three grid points around it (a
//!   Gaussian peak fit; Gasior & Gonzalez 2004, CERN-AB-2004-023, show the Hann-window bias
//!   of this estimator is below 1 % of the bin width).
//! - [`sinusoid_amplitude`]: the amplitude `√(a² + b²)` of the least-squares fit
//!   `y ≈ c + a cos 2πft + b sin 2πft` at a given frequency, the amplitude of one mode: unlike
//!   `√2 × rms` it does not count broadband noise (only the noise's own component at `f`).
//! - [`moving_average`]: the centred running mean over `w` samples (a box low-pass; a
//!   sinusoid of period `P` keeps `sinc(w·dt/P)` of its amplitude).
//! - [`crossing_periods`]: upward crossings of the mean with hysteresis (the signal must fall
//!   below `mean − θ` before the next upward crossing of `mean + θ` counts), each crossing
//!   time linearly interpolated at the mean; the periods are the differences. Their mean and
//!   Student-t confidence interval ([`mean_interval`]) give the frequency's spread over
//!   periods.
//!
//! Entry points: [`dominant_frequency`], [`sinusoid_amplitude`], [`moving_average`],
//! [`crossing_periods`], [`mean_interval`].

use super::fit::t_quantile;
use nalgebra::{Matrix3, Vector3};

/// The dominant frequency of a signal and its spectral power.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Peak {
    /// Frequency (cycles per unit time).
    pub frequency: f64,
    /// Whether the largest power lies inside the band (a spectral peak) rather than on
    /// one of its edges.
    pub interior: bool,
    /// Power at the peak over the mean power in the scanned band (a prominence measure).
    pub prominence: f64,
}

/// Power `|Σ_k w_k (y_k − ȳ) e^{−2πi f t_k}|²` of a Hann-windowed signal at frequency `f`.
fn power(y: &[f64], dt: f64, f: f64) -> f64 {
    let n = y.len();
    let (mut re, mut im) = (0.0, 0.0);
    for (k, v) in y.iter().enumerate() {
        let w = 0.5 - 0.5 * (2.0 * std::f64::consts::PI * k as f64 / (n - 1) as f64).cos();
        let phase = 2.0 * std::f64::consts::PI * f * k as f64 * dt;
        re += w * v * phase.cos();
        im -= w * v * phase.sin();
    }
    re * re + im * im
}

/// The frequency of largest power in `[f_lo, f_hi]` of `y` sampled every `dt`, scanned at a
/// spacing of `1/(8 n dt)` and refined by a log-parabola; `None` for fewer than 8 samples or
/// an empty band. A largest power on the band's edge is returned unrefined with
/// [`Peak::interior`] false: the power still rises out of the band, so there is no peak
/// inside it, and the edge is no frequency of the signal.
pub fn dominant_frequency(y: &[f64], dt: f64, f_lo: f64, f_hi: f64) -> Option<Peak> {
    let n = y.len();
    if n < 8 || !(f_hi > f_lo && f_lo >= 0.0 && dt > 0.0) {
        return None;
    }
    let mean = y.iter().sum::<f64>() / n as f64;
    let y: Vec<f64> = y.iter().map(|v| v - mean).collect();
    let df = 1.0 / (8.0 * n as f64 * dt);
    let m = ((f_hi - f_lo) / df).floor() as usize + 1;
    if m < 3 {
        return None;
    }
    let spectrum: Vec<f64> = (0..m)
        .map(|k| power(&y, dt, f_lo + k as f64 * df))
        .collect();
    let (k, &peak) = spectrum
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.total_cmp(b.1))?;
    let interior = k > 0 && k + 1 < m;
    let mean_power = spectrum.iter().sum::<f64>() / m as f64;
    let mut f = f_lo + k as f64 * df;
    if interior && peak > 0.0 {
        let (a, b, c) = (
            spectrum[k - 1].max(f64::MIN_POSITIVE).ln(),
            peak.ln(),
            spectrum[k + 1].max(f64::MIN_POSITIVE).ln(),
        );
        let denom = a - 2.0 * b + c;
        if denom < 0.0 {
            f += 0.5 * (a - c) / denom * df;
        }
    }
    Some(Peak {
        frequency: f,
        interior,
        prominence: if mean_power > 0.0 {
            peak / mean_power
        } else {
            0.0
        },
    })
}

/// Amplitude of the least-squares sinusoid of frequency `f` (with a constant) through `y`
/// sampled every `dt`; NaN with fewer than 3 samples or a singular fit.
pub fn sinusoid_amplitude(y: &[f64], dt: f64, f: f64) -> f64 {
    if y.len() < 3 {
        return f64::NAN;
    }
    let mut m = Matrix3::<f64>::zeros();
    let mut rhs = Vector3::<f64>::zeros();
    for (k, v) in y.iter().enumerate() {
        let phase = 2.0 * std::f64::consts::PI * f * k as f64 * dt;
        let basis = Vector3::new(1.0, phase.cos(), phase.sin());
        m += basis * basis.transpose();
        rhs += basis * *v;
    }
    match m.lu().solve(&rhs) {
        Some(c) => c[1].hypot(c[2]),
        None => f64::NAN,
    }
}

/// Centred running mean over `w` samples (`w` odd is centred exactly); the ends average the
/// samples available.
pub fn moving_average(y: &[f64], w: usize) -> Vec<f64> {
    let half = w / 2;
    (0..y.len())
        .map(|k| {
            let lo = k.saturating_sub(half);
            let hi = (k + half + 1).min(y.len());
            y[lo..hi].iter().sum::<f64>() / (hi - lo) as f64
        })
        .collect()
}

/// Periods between successive upward mean crossings of `y` (sampled every `dt` from `t0`)
/// with hysteresis `threshold` (see the module doc).
pub fn crossing_periods(y: &[f64], t0: f64, dt: f64, threshold: f64) -> Vec<f64> {
    if y.len() < 2 {
        return Vec::new();
    }
    let mean = y.iter().sum::<f64>() / y.len() as f64;
    let mut armed = false;
    let mut crossings = Vec::new();
    let mut last_below: Option<usize> = None;
    for k in 0..y.len() {
        let v = y[k] - mean;
        if v < -threshold {
            armed = true;
        }
        if v < 0.0 {
            last_below = Some(k);
        }
        if armed
            && v > threshold
            && let Some(j) = last_below
        {
            // Interpolate the mean crossing between samples j and j + 1.
            let (a, b) = (y[j] - mean, y[j + 1] - mean);
            let s = if b != a { -a / (b - a) } else { 0.0 };
            crossings.push(t0 + (j as f64 + s) * dt);
            armed = false;
        }
    }
    crossings.windows(2).map(|w| w[1] - w[0]).collect()
}

/// Mean and half-width of the Student-t confidence interval at `level` of `values`; the
/// half-width is NaN for fewer than two values.
pub fn mean_interval(values: &[f64], level: f64) -> (f64, f64) {
    let n = values.len();
    if n == 0 {
        return (f64::NAN, f64::NAN);
    }
    let mean = values.iter().sum::<f64>() / n as f64;
    if n < 2 {
        return (mean, f64::NAN);
    }
    let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
    let t = t_quantile(level, (n - 1) as f64);
    (mean, t * (var / n as f64).sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::SplitMix64;
    use std::f64::consts::PI;

    fn sine(f: f64, n: usize, dt: f64, noise: f64) -> Vec<f64> {
        let mut g = SplitMix64::new(3);
        (0..n)
            .map(|k| 1.3 + (2.0 * PI * f * k as f64 * dt + 0.4).sin() + g.range(-noise, noise))
            .collect()
    }

    /// A sine off the DFT bins is found to well under the bin width 1/T.
    #[test]
    fn dominant_frequency_of_a_noisy_sine() {
        let (f, dt, n) = (0.1643, 0.1, 300);
        let y = sine(f, n, dt, 0.5);
        let p = dominant_frequency(&y, dt, 0.05, 0.5).unwrap();
        assert!(p.interior);
        let bin = 1.0 / (n as f64 * dt);
        assert!((p.frequency - f).abs() < 0.05 * bin, "{p:?} bin {bin}");
        assert!(p.prominence > 5.0, "{p:?}");
        assert!(dominant_frequency(&y[..5], dt, 0.05, 0.5).is_none());
    }

    /// A mode outside the band leaves its largest in-band power on an edge: no peak (the
    /// cylinder's barely shedding wakes reported `St = st_band[0]` before this flag).
    #[test]
    fn a_maximum_on_the_band_edge_is_no_peak() {
        let (dt, n) = (0.1, 300);
        let below = dominant_frequency(&sine(0.02, n, dt, 0.0), dt, 0.05, 0.5).unwrap();
        assert!(!below.interior && below.frequency == 0.05, "{below:?}");
        let y = sine(0.52, n, dt, 0.0);
        let above = dominant_frequency(&y, dt, 0.05, 0.5).unwrap();
        assert!(
            !above.interior && (above.frequency - 0.5).abs() < 1e-3,
            "{above:?}"
        );
        assert!(dominant_frequency(&y, dt, 0.05, 1.0).unwrap().interior);
    }

    #[test]
    fn sinusoid_amplitude_ignores_broadband_noise() {
        let (f, dt) = (0.1643, 0.1);
        let y = sine(f, 400, dt, 0.8);
        let a = sinusoid_amplitude(&y, dt, f);
        assert!((a - 1.0).abs() < 0.05, "{a}");
        // Uniform noise of half-width 0.8 alone has rms 0.46: √2 × rms would read 0.65.
        let noise: Vec<f64> = sine(f, 400, dt, 0.8)
            .iter()
            .zip(sine(f, 400, dt, 0.0))
            .map(|(a, b)| a - b)
            .collect();
        assert!(sinusoid_amplitude(&noise, dt, f) < 0.1);
        let smooth = moving_average(&y, 5);
        assert_eq!(smooth.len(), y.len());
        assert!((moving_average(&[1.0, 2.0, 3.0, 4.0], 3)[1] - 2.0).abs() < 1e-15);
    }

    #[test]
    fn crossing_periods_of_a_noisy_sine() {
        let (f, dt) = (0.2, 0.05);
        let y = sine(f, 1000, dt, 0.2);
        let periods = crossing_periods(&y, 0.0, dt, 0.5);
        // 1000 × 0.05 = 50 time units: 10 periods, 9 or 10 crossings → 8 or 9 periods.
        assert!((8..=9).contains(&periods.len()), "{periods:?}");
        let (mean, half) = mean_interval(&periods, 0.95);
        assert!((mean - 5.0).abs() < 0.05, "{mean}");
        assert!(half > 0.0 && half < 0.1, "{half}");
        // Without hysteresis, noise near the mean makes spurious short periods.
        assert!(crossing_periods(&y, 0.0, dt, 0.0).len() > periods.len());
    }

    #[test]
    fn mean_interval_matches_the_t_table() {
        // n = 5, t(0.975, 4) = 2.776: values with sd 1 → half-width 2.776/√5.
        let v = [-1.0, -0.5, 0.0, 0.5, 1.0];
        let sd = (2.5f64 / 4.0).sqrt();
        let (m, h) = mean_interval(&v, 0.95);
        assert_eq!(m, 0.0);
        assert!((h - 2.776 * sd / 5f64.sqrt()).abs() < 1e-3, "{h}");
        assert!(mean_interval(&[1.0], 0.95).1.is_nan());
    }
}
