//! The viscosity Laplacian kernel: Müller, Charypar & Gross 2003's `∇²W_visc = 45/(πh⁶)(h − r)`
//! used directly as a Laplacian kernel, normalised separately in each dimension.
//!
//! `L(r) = C (h − r)` for `r < h`, with `C = 12/h⁴` (1D), `40/(πh⁵)` (2D), `45/(πh⁶)` (3D),
//! chosen so that `∫ L(r) r² dV = 2D`: then `Σ V_j (v_j − v_i) L(r_ij) → ∇²v`
//! (see [`Normalisation::SecondMoment`]). In 3D this is exactly the Laplacian of
//! [`MullerViscosity`](super::MullerViscosity).

use super::{Kernel, KernelError, KernelKind, Normalisation, checked_support, per_dimension};
use std::f64::consts::PI;

/// `C (h − r)`: a Laplacian kernel, support `h`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ViscosityLaplacian<const D: usize> {
    h: f64,
    c: f64,
}

impl<const D: usize> ViscosityLaplacian<D> {
    /// Builds the kernel with support radius `h`.
    pub fn new(h: f64) -> Result<Self, KernelError> {
        let h = checked_support(h)?;
        let c = per_dimension::<D>(
            KernelKind::ViscosityLaplacian,
            [
                Some(12.0 / h.powi(4)),
                Some(40.0 / (PI * h.powi(5))),
                Some(45.0 / (PI * h.powi(6))),
            ],
        )?;
        Ok(Self { h, c })
    }
}

impl<const D: usize> Kernel<D> for ViscosityLaplacian<D> {
    fn kind(&self) -> KernelKind {
        KernelKind::ViscosityLaplacian
    }
    fn support(&self) -> f64 {
        self.h
    }
    /// `C (h − r)`.
    #[inline]
    fn value(&self, r: f64) -> f64 {
        if r >= self.h {
            0.0
        } else {
            self.c * (self.h - r)
        }
    }
    /// `−C`.
    #[inline]
    fn derivative(&self, r: f64) -> f64 {
        if r >= self.h { 0.0 } else { -self.c }
    }
    /// Not meaningful: this kernel already is a Laplacian.
    fn laplacian(&self, _r: f64) -> Option<f64> {
        None
    }
    fn normalisation(&self) -> Normalisation {
        Normalisation::SecondMoment
    }
}
