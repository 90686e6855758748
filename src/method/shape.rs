//! The shape type the solver is generic over: [`Isotropic`] compiles to plain SPH (one kernel
//! evaluation per pair, no shape data), [`Ellipsoid`] to eSPH (the pair rule combines two
//! shaped kernels), [`SmoothingTensor`] to ASPH (a shape that is state, evolved each step by
//! [`AsphRun::update`]). With `a = 1` all give bit-identical numbers. A pair's transformed
//! distances ([`PairGeometry`]) are computed once and shared by all the kernels it evaluates.

use super::asph::AsphRun;
use super::pair_cache::{CachedPair, IsotropicPair};
use crate::kernel::Kernel;
use crate::math::{Tensor, Vector};
use crate::smoothing::{
    Ellipsoid, Isotropic, KernelShape, PairGeometry, PairKernel, PairRule, SmoothingTensor, Stretch,
};

/// A kernel shape the solver can hold per particle.
pub trait SolverShape<const D: usize>:
    KernelShape<D> + Default + std::fmt::Debug + 'static
{
    /// Whether shapes depend on the velocity (eSPH).
    const STRETCHES: bool;

    /// Whether shapes are state evolved by the flow (ASPH).
    const EVOLVES: bool = false;

    /// The next shape under ASPH's update ([`AsphRun::update`]) with velocity gradient `l`,
    /// ideal metric `ideal` (none: no vote), density ratio `ρ/ρ₀` and step `dt`; shapes that
    /// do not evolve keep themselves.
    #[inline]
    fn evolved(
        &self,
        _run: &AsphRun,
        _l: &Tensor<D>,
        _ideal: Option<&Tensor<D>>,
        _density_ratio: f64,
        _dt: f64,
    ) -> Self {
        *self
    }

    /// What the pair cache keeps per entry ([`super::pair_cache`]).
    type Cached: CachedPair<D>;

    /// The shape of a fluid particle with velocity `u` for step `dt` (eSPH rule).
    fn stretched(u: &Vector<D>, dt: f64, h: f64, stretch: &Stretch) -> Self;

    /// An imposed shape ([`ShapeField`](super::ShapeField)); the isotropic shape ignores it
    /// (the solver refuses shape fields for SPH before this is reached).
    fn imposed(shape: Ellipsoid<D>) -> Self;

    /// What the pair's kernels need of the two shapes ([`PairGeometry`]): computed once per
    /// pair and shared by every kernel the pair evaluates. The default is the rule's general
    /// form ([`PairRule::geometry`]); the isotropic shape overrides it with one evaluation.
    #[inline(always)]
    fn geometry(rule: PairRule, si: &Self, sj: &Self, r: &Vector<D>) -> PairGeometry<D> {
        rule.geometry(si, sj, r)
    }

    /// Density weight and the two pressure gradients for the pair, from its geometry.
    #[inline(always)]
    fn pair_from<K: Kernel<D>>(rule: PairRule, kernel: &K, g: &PairGeometry<D>) -> PairKernel<D> {
        rule.kernel(kernel, g)
    }

    /// The pair's kernel value only (density summation, Laplacian kernels), from its geometry.
    #[inline(always)]
    fn value_from<K: Kernel<D>>(rule: PairRule, kernel: &K, g: &PairGeometry<D>) -> f64 {
        rule.value(kernel, g)
    }

    /// Density weight and the two pressure gradients for the pair.
    #[inline]
    fn pair<K: Kernel<D>>(
        rule: PairRule,
        kernel: &K,
        si: &Self,
        sj: &Self,
        r: &Vector<D>,
    ) -> PairKernel<D> {
        Self::pair_from(rule, kernel, &Self::geometry(rule, si, sj, r))
    }

    /// The pair's kernel value only (density summation, Laplacian kernels).
    #[inline]
    fn pair_value<K: Kernel<D>>(
        rule: PairRule,
        kernel: &K,
        si: &Self,
        sj: &Self,
        r: &Vector<D>,
    ) -> f64 {
        Self::value_from(rule, kernel, &Self::geometry(rule, si, sj, r))
    }
}

impl<const D: usize> SolverShape<D> for Isotropic {
    const STRETCHES: bool = false;
    type Cached = IsotropicPair;

    #[inline]
    fn stretched(_u: &Vector<D>, _dt: f64, _h: f64, _stretch: &Stretch) -> Self {
        Isotropic
    }

    #[inline]
    fn imposed(_shape: Ellipsoid<D>) -> Self {
        Isotropic
    }

    /// One kernel evaluation whatever the rule: with `H = I` every rule reduces to `own`.
    #[inline(always)]
    fn geometry(_rule: PairRule, _si: &Self, _sj: &Self, r: &Vector<D>) -> PairGeometry<D> {
        PairGeometry::isotropic(r)
    }

    #[inline(always)]
    fn pair_from<K: Kernel<D>>(_rule: PairRule, kernel: &K, g: &PairGeometry<D>) -> PairKernel<D> {
        PairRule::Own.kernel(kernel, g)
    }

    #[inline(always)]
    fn value_from<K: Kernel<D>>(_rule: PairRule, kernel: &K, g: &PairGeometry<D>) -> f64 {
        PairRule::Own.value(kernel, g)
    }
}

impl<const D: usize> SolverShape<D> for Ellipsoid<D> {
    const STRETCHES: bool = true;
    type Cached = PairKernel<D>;

    #[inline]
    fn stretched(u: &Vector<D>, dt: f64, h: f64, stretch: &Stretch) -> Self {
        Ellipsoid::from_velocity(u, dt, h, stretch)
    }

    #[inline]
    fn imposed(shape: Ellipsoid<D>) -> Self {
        shape
    }
}

impl<const D: usize> SolverShape<D> for SmoothingTensor<D> {
    const STRETCHES: bool = false;
    const EVOLVES: bool = true;
    type Cached = PairKernel<D>;

    /// Not reached: ASPH shapes are evolved, not stretched.
    #[inline]
    fn stretched(_u: &Vector<D>, _dt: f64, _h: f64, _stretch: &Stretch) -> Self {
        SmoothingTensor::isotropic()
    }

    /// Not reached: the solver refuses shape fields for ASPH.
    #[inline]
    fn imposed(_shape: Ellipsoid<D>) -> Self {
        SmoothingTensor::isotropic()
    }

    #[inline]
    fn evolved(
        &self,
        run: &AsphRun,
        l: &Tensor<D>,
        ideal: Option<&Tensor<D>>,
        density_ratio: f64,
        dt: f64,
    ) -> Self {
        run.update(self, l, ideal, density_ratio, dt)
    }
}
