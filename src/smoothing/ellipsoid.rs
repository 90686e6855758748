//! The ellipsoidal (spheroidal) kernel shape of eSPH: semi-axes `a·h` along the unit axis `û`
//! and `b·h` across it, `a·b^(D−1) = 1`.
//!
//! `q² = |r|²/b² + (1/a² − 1/b²)(û·r)²` and `M r = r/b² + (1/a² − 1/b²)(û·r) û`: no rotation
//! matrix is needed because the transverse axes are equal. With `a = b = 1` both formulas
//! reduce, operation by operation, to the isotropic ones (`|r|²·1 + 0`, `r·1 + 0·û`), so the
//! results are bit-identical to [`Isotropic`](super::Isotropic).

use super::KernelShape;
use super::stretch::{ISOTROPIC_BELOW_K, Stretch, short_axis};
use crate::math::{Tensor, Vector};

/// An eSPH kernel shape.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ellipsoid<const D: usize> {
    a: f64,
    b: f64,
    /// Unit axis `û`, or zero for the isotropic shape.
    axis: Vector<D>,
    /// `1/b²`.
    inv_b2: f64,
    /// `1/a² − 1/b²` (≤ 0).
    c: f64,
}

impl<const D: usize> Default for Ellipsoid<D> {
    fn default() -> Self {
        Self::isotropic()
    }
}

impl<const D: usize> Ellipsoid<D> {
    /// `a = b = 1`.
    pub fn isotropic() -> Self {
        Self {
            a: 1.0,
            b: 1.0,
            axis: Vector::<D>::zeros(),
            inv_b2: 1.0,
            c: 0.0,
        }
    }

    /// From the long semi-axis factor `a ≥ 1` and a direction (normalised here; a zero
    /// direction gives the isotropic shape). `a = 1` with a direction takes the general
    /// formulas, which then reduce exactly to the isotropic ones.
    ///
    /// # Panics
    /// If `a < 1` or is not finite: semi-axes are ordered `a ≥ b` by construction.
    pub fn from_axes(a: f64, direction: &Vector<D>) -> Self {
        assert!(
            a.is_finite() && a >= 1.0,
            "long semi-axis factor a = {a} must be ≥ 1"
        );
        let n = direction.norm();
        if D < 2 || n == 0.0 || !n.is_finite() {
            return Self::isotropic();
        }
        let b = short_axis::<D>(a);
        let inv_b2 = 1.0 / (b * b);
        Self {
            a,
            b,
            axis: direction / n,
            inv_b2,
            c: 1.0 / (a * a) - inv_b2,
        }
    }

    /// The eSPH rule: stretched along the velocity `u` so that the focal distance is
    /// `gain·|u|Δt`, clamped at `a_max`; isotropic below a tiny `k`.
    pub fn from_velocity(u: &Vector<D>, dt: f64, h: f64, stretch: &Stretch) -> Self {
        let speed = u.norm();
        if stretch.k(speed, dt, h) <= ISOTROPIC_BELOW_K {
            return Self::isotropic();
        }
        Self::from_axes(stretch.a::<D>(speed, dt, h), u)
    }

    /// The unit axis `û` (zero when isotropic).
    pub fn axis(&self) -> &Vector<D> {
        &self.axis
    }
}

impl<const D: usize> KernelShape<D> for Ellipsoid<D> {
    #[inline]
    fn a(&self) -> f64 {
        self.a
    }
    #[inline]
    fn b(&self) -> f64 {
        self.b
    }
    #[inline]
    fn q2(&self, r: &Vector<D>) -> f64 {
        let along = self.axis.dot(r);
        r.norm_squared() * self.inv_b2 + self.c * (along * along)
    }
    #[inline]
    fn metric_times(&self, r: &Vector<D>) -> Vector<D> {
        let along = self.axis.dot(r);
        r * self.inv_b2 + self.axis * (self.c * along)
    }
    /// `H = (1/b) I + (1/a − 1/b) û ûᵀ`.
    fn h_matrix(&self) -> Tensor<D> {
        Tensor::<D>::identity() / self.b
            + self.axis * self.axis.transpose() * (1.0 / self.a - 1.0 / self.b)
    }
}
