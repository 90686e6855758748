//! Wendland C2 kernel (Wendland 1995, "Piecewise polynomial, positive definite and compactly
//! supported radial functions of minimal degree"; its use in SPH: Dehnen & Aly 2012, MNRAS
//! 425:1068, which shows it is free of the pairing instability).
//!
//! With support `h` and `q = r/h`: `W = σ (1 − q)⁴ (1 + 4q)` for `q < 1`, with
//! `σ = 3/(2h)` (1D, for this same profile), `7/(πh²)` (2D), `21/(2πh³)` (3D).

use super::{Kernel, KernelError, KernelKind, checked_support, per_dimension};
use std::f64::consts::PI;

/// Wendland C2, support `h`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WendlandC2<const D: usize> {
    h: f64,
    inv_h: f64,
    sigma: f64,
}

impl<const D: usize> WendlandC2<D> {
    /// Builds the kernel with support radius `h`.
    pub fn new(h: f64) -> Result<Self, KernelError> {
        let h = checked_support(h)?;
        let sigma = per_dimension::<D>(
            KernelKind::WendlandC2,
            [
                Some(3.0 / (2.0 * h)),
                Some(7.0 / (PI * h * h)),
                Some(21.0 / (2.0 * PI * h.powi(3))),
            ],
        )?;
        Ok(Self {
            h,
            inv_h: 1.0 / h,
            sigma,
        })
    }
}

impl<const D: usize> Kernel<D> for WendlandC2<D> {
    fn kind(&self) -> KernelKind {
        KernelKind::WendlandC2
    }
    fn support(&self) -> f64 {
        self.h
    }
    /// `σ (1 − q)⁴ (1 + 4q)`.
    #[inline]
    fn value(&self, r: f64) -> f64 {
        let q = r * self.inv_h;
        if q >= 1.0 {
            return 0.0;
        }
        let d = 1.0 - q;
        let d2 = d * d;
        self.sigma * d2 * d2 * (1.0 + 4.0 * q)
    }
    /// `−20 σ q (1 − q)³ / h`.
    #[inline]
    fn derivative(&self, r: f64) -> f64 {
        r * self.derivative_over_r(r)
    }
    /// `−20 σ (1 − q)³ / h²`, finite at the origin.
    #[inline]
    fn derivative_over_r(&self, r: f64) -> f64 {
        let q = r * self.inv_h;
        if q >= 1.0 {
            return 0.0;
        }
        let d = 1.0 - q;
        -20.0 * self.sigma * d * d * d * self.inv_h * self.inv_h
    }
    /// `−20 σ/h² (1 − q)² ((1 − 4q) + (D − 1)(1 − q))`.
    fn laplacian(&self, r: f64) -> Option<f64> {
        let q = r * self.inv_h;
        if q >= 1.0 {
            return Some(0.0);
        }
        let d = 1.0 - q;
        let f = (1.0 - 4.0 * q) + (D as f64 - 1.0) * d;
        Some(-20.0 * self.sigma * self.inv_h * self.inv_h * d * d * f)
    }
}
