//! Quintic spline kernel (M6) as used by Morris, Fox & Zhu 1997 ("Modeling low Reynolds
//! number incompressible flows using SPH", JCP 136:214).
//!
//! With smoothing length `s = h/3` (support `h = 3s`) and `q = r/s`:
//! `W = σ/s^D · [(3 − q)⁵₊ − 6 (2 − q)⁵₊ + 15 (1 − q)⁵₊]`, `x₊ = max(x, 0)`, with
//! `σ = 1/120` (1D), `7/(478π)` (2D), `1/(120π)` (3D). (The often-quoted 3D constant
//! `3/(359π)` is 0.28 % too large.)

use super::{Kernel, KernelError, KernelKind, checked_support, per_dimension};
use std::f64::consts::PI;

/// Morris 1997 quintic spline, support `h` (= 3 smoothing lengths).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QuinticSpline<const D: usize> {
    h: f64,
    inv_s: f64,
    /// `σ / s^D`.
    c: f64,
}

impl<const D: usize> QuinticSpline<D> {
    /// Builds the kernel with support radius `h`.
    pub fn new(h: f64) -> Result<Self, KernelError> {
        let h = checked_support(h)?;
        let sigma = per_dimension::<D>(
            KernelKind::QuinticSpline,
            [
                Some(1.0 / 120.0),
                Some(7.0 / (478.0 * PI)),
                Some(1.0 / (120.0 * PI)),
            ],
        )?;
        let s = h / 3.0;
        Ok(Self {
            h,
            inv_s: 1.0 / s,
            c: sigma / s.powi(D as i32),
        })
    }

    /// The bracket of `dW/dq`: `−5(3 − q)⁴₊ + 30(2 − q)⁴₊ − 75(1 − q)⁴₊`.
    #[inline]
    fn dbracket(q: f64) -> f64 {
        let mut f = 0.0;
        if q < 3.0 {
            f -= 5.0 * (3.0 - q).powi(4);
        }
        if q < 2.0 {
            f += 30.0 * (2.0 - q).powi(4);
        }
        if q < 1.0 {
            f -= 75.0 * (1.0 - q).powi(4);
        }
        f
    }
}

/// Below this `q`, `W′/r` is taken from its limit `−120σ/s^(D+2)` (relative error ≤ q²,
/// avoiding the cancellation of the bracket).
const QUINTIC_ORIGIN_Q: f64 = 1e-5;

impl<const D: usize> Kernel<D> for QuinticSpline<D> {
    fn kind(&self) -> KernelKind {
        KernelKind::QuinticSpline
    }
    fn support(&self) -> f64 {
        self.h
    }
    #[inline]
    fn value(&self, r: f64) -> f64 {
        let q = r * self.inv_s;
        let mut f = 0.0;
        if q < 3.0 {
            f += (3.0 - q).powi(5);
        }
        if q < 2.0 {
            f -= 6.0 * (2.0 - q).powi(5);
        }
        if q < 1.0 {
            f += 15.0 * (1.0 - q).powi(5);
        }
        self.c * f
    }
    #[inline]
    fn derivative(&self, r: f64) -> f64 {
        self.c * self.inv_s * Self::dbracket(r * self.inv_s)
    }
    #[inline]
    fn derivative_over_r(&self, r: f64) -> f64 {
        let q = r * self.inv_s;
        let f = if q < QUINTIC_ORIGIN_Q {
            -120.0
        } else {
            Self::dbracket(q) / q
        };
        self.c * self.inv_s * self.inv_s * f
    }
    fn laplacian(&self, r: f64) -> Option<f64> {
        let q = r * self.inv_s;
        let mut f = 0.0;
        if q < 3.0 {
            f += 20.0 * (3.0 - q).powi(3);
        }
        if q < 2.0 {
            f -= 120.0 * (2.0 - q).powi(3);
        }
        if q < 1.0 {
            f += 300.0 * (1.0 - q).powi(3);
        }
        let second = self.c * self.inv_s * self.inv_s * f;
        Some(second + (D as f64 - 1.0) * self.derivative_over_r(r))
    }
}
