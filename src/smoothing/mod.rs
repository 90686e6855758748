//! Per-particle kernel shapes: isotropic, ellipsoidal along the velocity (eSPH), or a general
//! smoothing tensor (ASPH, [`SmoothingTensor`]).
//!
//! eSPH (Jong-Hyun Kim, Korea University, 2011) stretches each particle's kernel into a
//! spheroid with semi-axes `a·h ≥ b·h = c·h` along its velocity `û`, `a·b^(D−1) = 1`, so the
//! kernel stays normalised. The spherical kernel is seen through `z = H r` with
//!
//! ```text
//! H = (1/b) I + (1/a − 1/b) û ûᵀ,  det H = 1,   M = H²,   q² = rᵀ M r,
//! W_i(r) = w(q),   ∇W_i(r) = (w′(q)/q) · M r
//! ```
//!
//! (a general shape with `det H ≠ 1`, ASPH's scale, multiplies both by `det H`).
//!
//! The focal distance `2h·sqrt(a² − b²)` equals the scaled travel `gain·|u|Δt`, capped at
//! `a_max` ([`stretch`]). The derivation is in `shared/design/esph-method.md`.
//!
//! Entry points: the [`KernelShape`] trait with its two implementations, [`Isotropic`] (a
//! zero-sized fast path for SPH) and [`Ellipsoid`] (eSPH; with `a = 1` it gives results
//! bit-identical to [`Isotropic`], so SPH and eSPH are one code path); [`SmoothingTensor`]
//! (ASPH's symmetric `G`, `det G = 1`, any axes); [`shaped_value`],
//! [`shaped_gradient`]; the stretch solvers in [`stretch`]; [`PairRule`], how two
//! particles with different shapes share one interaction; and [`lattice_bias`], the rest-density
//! bias of a stretched kernel on a perfect lattice.

mod ellipsoid;
mod lattice_bias;
mod pair_rule;
mod smoothing_tensor;
pub mod stretch;

pub use ellipsoid::Ellipsoid;
pub use lattice_bias::lattice_bias;
pub use pair_rule::{PairGeometry, PairKernel, PairRule};
pub use smoothing_tensor::SmoothingTensor;
pub use stretch::Stretch;

use crate::kernel::Kernel;
use crate::math::{Tensor, Vector};

/// A kernel shape: the metric through which a radial kernel is evaluated.
pub trait KernelShape<const D: usize>: Copy + Send + Sync {
    /// Long semi-axis factor `a ≥ 1`: the support reaches `a·h` along the axis.
    fn a(&self) -> f64;
    /// Short semi-axis factor `b = a^(−1/(D−1))`.
    fn b(&self) -> f64;
    /// `q² = rᵀ M r`, the squared transformed distance.
    fn q2(&self, r: &Vector<D>) -> f64;
    /// `M r`.
    fn metric_times(&self, r: &Vector<D>) -> Vector<D>;
    /// The transform `H` (symmetric).
    fn h_matrix(&self) -> Tensor<D>;
    /// `det H`, the factor that keeps `det H · w(|H r|)` normalised: 1 for SPH's and eSPH's
    /// shapes (`a·b^(D−1) = 1`), ASPH's scale otherwise.
    #[inline]
    fn det(&self) -> f64 {
        1.0
    }
}

/// The isotropic shape of standard SPH: `H = I`. Zero-sized, so generic solver code with
/// `S = Isotropic` compiles to plain SPH.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Isotropic;

impl<const D: usize> KernelShape<D> for Isotropic {
    #[inline]
    fn a(&self) -> f64 {
        1.0
    }
    #[inline]
    fn b(&self) -> f64 {
        1.0
    }
    #[inline]
    fn q2(&self, r: &Vector<D>) -> f64 {
        r.norm_squared()
    }
    #[inline]
    fn metric_times(&self, r: &Vector<D>) -> Vector<D> {
        *r
    }
    fn h_matrix(&self) -> Tensor<D> {
        Tensor::<D>::identity()
    }
}

/// `W_i(r) = det H · w(q)`, `q = sqrt(rᵀ M r)`.
#[inline]
pub fn shaped_value<const D: usize, K: Kernel<D>, S: KernelShape<D>>(
    kernel: &K,
    shape: &S,
    r: &Vector<D>,
) -> f64 {
    shape.det() * kernel.value(shape.q2(r).sqrt())
}

/// `∇W_i(r) = det H · (w′(q)/q) · M r`.
#[inline]
pub fn shaped_gradient<const D: usize, K: Kernel<D>, S: KernelShape<D>>(
    kernel: &K,
    shape: &S,
    r: &Vector<D>,
) -> Vector<D> {
    let q = shape.q2(r).sqrt();
    shape.metric_times(r) * (shape.det() * kernel.derivative_over_r(q))
}

/// Value and gradient together, sharing `q`.
#[inline]
pub fn shaped_value_gradient<const D: usize, K: Kernel<D>, S: KernelShape<D>>(
    kernel: &K,
    shape: &S,
    r: &Vector<D>,
) -> (f64, Vector<D>) {
    let (q, det) = (shape.q2(r).sqrt(), shape.det());
    (
        det * kernel.value(q),
        shape.metric_times(r) * (det * kernel.derivative_over_r(q)),
    )
}
