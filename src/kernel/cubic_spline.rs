//! Cubic B-spline kernel (M4) of Monaghan & Lattanzio 1985, in the form of Monaghan 1992
//! ("Smoothed particle hydrodynamics", ARA&A 30:543).
//!
//! With smoothing length `s = h/2` (support `h = 2s`) and `q = r/s`:
//! `W = σ/s^D · (1 − 3q²/2 + 3q³/4)` for `q < 1`, `σ/s^D · (2 − q)³/4` for `1 ≤ q < 2`,
//! with `σ = 2/3` (1D), `10/(7π)` (2D), `1/π` (3D).

use super::{Kernel, KernelError, KernelKind, checked_support, per_dimension};
use std::f64::consts::PI;

/// Monaghan 1992 cubic B-spline, support `h` (= 2 smoothing lengths).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CubicSpline<const D: usize> {
    h: f64,
    inv_s: f64,
    /// `σ / s^D`.
    c: f64,
}

impl<const D: usize> CubicSpline<D> {
    /// Builds the kernel with support radius `h`.
    pub fn new(h: f64) -> Result<Self, KernelError> {
        let h = checked_support(h)?;
        let sigma = per_dimension::<D>(
            KernelKind::CubicSpline,
            [Some(2.0 / 3.0), Some(10.0 / (7.0 * PI)), Some(1.0 / PI)],
        )?;
        let s = 0.5 * h;
        Ok(Self {
            h,
            inv_s: 1.0 / s,
            c: sigma / s.powi(D as i32),
        })
    }
}

impl<const D: usize> Kernel<D> for CubicSpline<D> {
    fn kind(&self) -> KernelKind {
        KernelKind::CubicSpline
    }
    fn support(&self) -> f64 {
        self.h
    }
    #[inline]
    fn value(&self, r: f64) -> f64 {
        let q = r * self.inv_s;
        if q < 1.0 {
            self.c * (1.0 - 1.5 * q * q + 0.75 * q * q * q)
        } else if q < 2.0 {
            let d = 2.0 - q;
            self.c * 0.25 * d * d * d
        } else {
            0.0
        }
    }
    #[inline]
    fn derivative(&self, r: f64) -> f64 {
        let q = r * self.inv_s;
        let dq = if q < 1.0 {
            -3.0 * q + 2.25 * q * q
        } else if q < 2.0 {
            let d = 2.0 - q;
            -0.75 * d * d
        } else {
            0.0
        };
        self.c * self.inv_s * dq
    }
    /// Finite at the origin: `−3σ/s^(D+2)`.
    #[inline]
    fn derivative_over_r(&self, r: f64) -> f64 {
        let q = r * self.inv_s;
        let f = if q < 1.0 {
            -3.0 + 2.25 * q
        } else if q < 2.0 {
            let d = 2.0 - q;
            -0.75 * d * d / q
        } else {
            0.0
        };
        self.c * self.inv_s * self.inv_s * f
    }
    fn laplacian(&self, r: f64) -> Option<f64> {
        let q = r * self.inv_s;
        let second = if q < 1.0 {
            -3.0 + 4.5 * q
        } else if q < 2.0 {
            1.5 * (2.0 - q)
        } else {
            0.0
        };
        let second = self.c * self.inv_s * self.inv_s * second;
        Some(second + (D as f64 - 1.0) * self.derivative_over_r(r))
    }
}
