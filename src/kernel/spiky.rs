//! Spiky kernel of Desbrun & Gascuel 1996 ("Smoothed particles: a new paradigm for animating
//! highly deformable bodies"), used by Müller et al. 2003 for the pressure gradient because
//! its gradient does not vanish at the origin (no particle clustering).
//!
//! `W(r) = C (h − r)³` for `r < h`, with `C = 2/h⁴` (1D), `10/(πh⁵)` (2D), `15/(πh⁶)` (3D).
//! Its Laplacian is singular at the origin: pressure only.

use super::{Kernel, KernelError, KernelKind, checked_support, per_dimension};
use std::f64::consts::PI;

/// Desbrun & Gascuel 1996 spiky kernel, support `h`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Spiky<const D: usize> {
    h: f64,
    c: f64,
}

impl<const D: usize> Spiky<D> {
    /// Builds the kernel with support radius `h`.
    pub fn new(h: f64) -> Result<Self, KernelError> {
        let h = checked_support(h)?;
        let c = per_dimension::<D>(
            KernelKind::Spiky,
            [
                Some(2.0 / h.powi(4)),
                Some(10.0 / (PI * h.powi(5))),
                Some(15.0 / (PI * h.powi(6))),
            ],
        )?;
        Ok(Self { h, c })
    }
}

impl<const D: usize> Kernel<D> for Spiky<D> {
    fn kind(&self) -> KernelKind {
        KernelKind::Spiky
    }
    fn support(&self) -> f64 {
        self.h
    }
    /// `C (h − r)³`.
    #[inline]
    fn value(&self, r: f64) -> f64 {
        if r >= self.h {
            return 0.0;
        }
        let d = self.h - r;
        self.c * d * d * d
    }
    /// `−3 C (h − r)²`.
    #[inline]
    fn derivative(&self, r: f64) -> f64 {
        if r >= self.h {
            return 0.0;
        }
        let d = self.h - r;
        -3.0 * self.c * d * d
    }
    /// Singular at the origin.
    fn laplacian(&self, _r: f64) -> Option<f64> {
        None
    }
}
