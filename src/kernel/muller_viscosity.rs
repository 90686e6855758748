//! Viscosity kernel of Müller, Charypar & Gross 2003 (SCA), whose Laplacian is positive.
//!
//! `W(r) = C (−r³/(2h³) + r²/h² + h/(2r) − 1)` for `0 < r < h`, with `C = 10/(3πh²)` (2D),
//! `15/(2πh³)` (3D); not normalisable in 1D (`∫ h/(2r) dr` diverges). The value is singular
//! at the origin: solvers use only its Laplacian, which in 3D is `45/(πh⁶)(h − r)` and in 2D
//! is singular (`C(h/(2r³) + 4/h² − 9r/(2h³))`); 2D codes use the separately normalised
//! [`ViscosityLaplacian`](super::ViscosityLaplacian) instead.

use super::{Kernel, KernelError, KernelKind, checked_support, per_dimension};
use std::f64::consts::PI;

/// Müller et al. 2003 viscosity kernel, support `h`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MullerViscosity<const D: usize> {
    h: f64,
    c: f64,
}

impl<const D: usize> MullerViscosity<D> {
    /// Builds the kernel with support radius `h` (2D and 3D only).
    pub fn new(h: f64) -> Result<Self, KernelError> {
        let h = checked_support(h)?;
        let c = per_dimension::<D>(
            KernelKind::MullerViscosity,
            [
                None,
                Some(10.0 / (3.0 * PI * h * h)),
                Some(15.0 / (2.0 * PI * h.powi(3))),
            ],
        )?;
        Ok(Self { h, c })
    }
}

impl<const D: usize> Kernel<D> for MullerViscosity<D> {
    fn kind(&self) -> KernelKind {
        KernelKind::MullerViscosity
    }
    fn support(&self) -> f64 {
        self.h
    }
    /// `C (−r³/(2h³) + r²/h² + h/(2r) − 1)`; infinite at `r = 0`.
    fn value(&self, r: f64) -> f64 {
        if r >= self.h {
            return 0.0;
        }
        let h = self.h;
        self.c * (-r.powi(3) / (2.0 * h.powi(3)) + r * r / (h * h) + h / (2.0 * r) - 1.0)
    }
    /// `C (−3r²/(2h³) + 2r/h² − h/(2r²))`.
    fn derivative(&self, r: f64) -> f64 {
        if r >= self.h {
            return 0.0;
        }
        let h = self.h;
        self.c * (-3.0 * r * r / (2.0 * h.powi(3)) + 2.0 * r / (h * h) - h / (2.0 * r * r))
    }
    /// `W″ + (D − 1) W′/r`: `45/(πh⁶)(h − r)` in 3D, singular in 2D.
    fn laplacian(&self, r: f64) -> Option<f64> {
        if r >= self.h {
            return Some(0.0);
        }
        let h = self.h;
        let second = self.c * (-3.0 * r / h.powi(3) + 2.0 / (h * h) + h / r.powi(3));
        Some(second + (D as f64 - 1.0) * self.derivative(r) / r)
    }
}
