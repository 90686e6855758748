//! Poly6 kernel of Müller, Charypar & Gross 2003 ("Particle-based fluid simulation for
//! interactive applications", SCA), used for density.
//!
//! `W(r) = C (h² − r²)³` for `r < h`, with `C = 35/(32h⁷)` (1D), `4/(πh⁸)` (2D),
//! `315/(64πh⁹)` (3D). Its gradient vanishes at `r = 0`, so it is not used for pressure.

use super::{Kernel, KernelError, KernelKind, checked_support, per_dimension};
use std::f64::consts::PI;

/// Müller et al. 2003 poly6, support `h`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Poly6<const D: usize> {
    h: f64,
    h2: f64,
    c: f64,
}

impl<const D: usize> Poly6<D> {
    /// Builds the kernel with support radius `h`.
    pub fn new(h: f64) -> Result<Self, KernelError> {
        let h = checked_support(h)?;
        let c = per_dimension::<D>(
            KernelKind::Poly6,
            [
                Some(35.0 / (32.0 * h.powi(7))),
                Some(4.0 / (PI * h.powi(8))),
                Some(315.0 / (64.0 * PI * h.powi(9))),
            ],
        )?;
        Ok(Self { h, h2: h * h, c })
    }
}

impl<const D: usize> Kernel<D> for Poly6<D> {
    fn kind(&self) -> KernelKind {
        KernelKind::Poly6
    }
    fn support(&self) -> f64 {
        self.h
    }
    /// `C (h² − r²)³`.
    #[inline]
    fn value(&self, r: f64) -> f64 {
        if r >= self.h {
            return 0.0;
        }
        let d = self.h2 - r * r;
        self.c * d * d * d
    }
    /// `−6 C r (h² − r²)²`.
    #[inline]
    fn derivative(&self, r: f64) -> f64 {
        r * self.derivative_over_r(r)
    }
    /// `−6 C (h² − r²)²`, finite at the origin.
    #[inline]
    fn derivative_over_r(&self, r: f64) -> f64 {
        if r >= self.h {
            return 0.0;
        }
        let d = self.h2 - r * r;
        -6.0 * self.c * d * d
    }
    /// `−6 C (h² − r²) (D (h² − r²) − 4r²)`; 3D: `−945/(32πh⁹)(h² − r²)(3h² − 7r²)`.
    fn laplacian(&self, r: f64) -> Option<f64> {
        if r >= self.h {
            return Some(0.0);
        }
        let d = self.h2 - r * r;
        Some(-6.0 * self.c * d * (D as f64 * d - 4.0 * r * r))
    }
}
