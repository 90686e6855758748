//! The general ellipsoidal kernel shape of ASPH: a symmetric positive-definite transform `G`
//! whose axes and semi-axis ratios are free (eSPH's [`Ellipsoid`] is the special case of one
//! long axis and `D − 1` equal short ones, `det = 1`).
//!
//! The kernel is the spherical one seen through `z = G r` (Shapiro et al. 1996; Owen,
//! Villumsen, Shapiro & Martel 1998, who write `η = G r` with `G` the inverse of the
//! smoothing tensor), with the Jacobian that keeps it normalised:
//!
//! ```text
//! M = G²,   q² = rᵀ M r,   W_i(r) = det G · w(q),   ∇W_i(r) = det G · (w′(q)/q) · M r.
//! ```
//!
//! With `G = V diag(λ_k) Vᵀ` the kernel's semi-axes are `h/λ_k`: `a = 1/λ_min` (the long one)
//! and `b = 1/λ_max` (the short one). `det G = 1` (the default: SPH's kernel volume) unless the
//! method's scale follows the particle volume ([`crate::method::AsphScale`]).
//!
//! Entry points: [`SmoothingTensor::from_metric`] (normalises `det` to 1 and applies the cap on
//! the semi-axes), [`SmoothingTensor::from_metric_with_det`] (any `det`),
//! [`SmoothingTensor::metric`]. The exact identity (`G = I`, produced whenever every
//! normalised and capped eigenvalue is exactly 1, for instance under `a_max = 1`) takes the
//! isotropic formulas, so it is bit-identical to [`Isotropic`](super::Isotropic).
//!
//! [`Ellipsoid`]: super::Ellipsoid

use super::KernelShape;
use super::stretch::short_axis;
use crate::math::{Tensor, Vector, symmetric_eigen};

/// An ASPH kernel shape (see the module doc).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SmoothingTensor<const D: usize> {
    /// `G` (symmetric positive-definite).
    g: Tensor<D>,
    /// `det G`, the kernel's normalisation factor.
    det: f64,
    /// `M = G²`.
    m: Tensor<D>,
    /// Long semi-axis factor `1/λ_min(G)`.
    a: f64,
    /// Short semi-axis factor `1/λ_max(G)`.
    b: f64,
    /// `G = I` exactly: the isotropic formulas.
    round: bool,
}

impl<const D: usize> Default for SmoothingTensor<D> {
    fn default() -> Self {
        Self::isotropic()
    }
}

impl<const D: usize> SmoothingTensor<D> {
    /// `G = I`.
    pub fn isotropic() -> Self {
        Self {
            g: Tensor::<D>::identity(),
            m: Tensor::<D>::identity(),
            det: 1.0,
            a: 1.0,
            b: 1.0,
            round: true,
        }
    }

    /// The shape whose metric is proportional to the symmetric positive-definite `m`
    /// (`M = c·m`, `c` making `det G = 1`), with every semi-axis factor clamped into
    /// `[b(a_max), a_max]` (`b(a) = a^(−1/(D−1))`, eSPH's short axis at the cap) at
    /// `det G = 1`: clamp and renormalise until both hold (one pass in 2D, where the
    /// bounds are reciprocal).
    ///
    /// Returns `None` if `m` is not symmetric positive-definite and finite.
    pub fn from_metric(m: &Tensor<D>, a_max: f64) -> Option<Self> {
        if D == 2 {
            return Self::from_metric_2d(m, a_max);
        }
        Self::from_metric_with_det(m, a_max, 1.0)
    }

    /// [`Self::from_metric`] with `det G = det` instead of 1 (the kernel's volume `1/det`
    /// times SPH's), as far as the cap allows: the semi-axes are clamped into
    /// `[b(a_max), a_max]` and renormalised until both hold, the cap winning where they
    /// conflict (the bounds decide the neighbour search's reach and the time step).
    ///
    /// Returns `None` if `m` is not symmetric positive-definite and finite, or `det` is not
    /// positive and finite.
    pub fn from_metric_with_det(m: &Tensor<D>, a_max: f64, det: f64) -> Option<Self> {
        let (mu, v) = symmetric_eigen(m);
        if !mu.iter().all(|&x| x.is_finite() && x > 0.0)
            || a_max.is_nan()
            || a_max < 1.0
            || !(det > 0.0 && det.is_finite())
        {
            return None;
        }
        // λ_k(G) = sqrt(μ_k), bounded to [1/a_max, 1/b(a_max)].
        let (lo, hi) = (1.0 / a_max, 1.0 / short_axis::<D>(a_max));
        let mut lambda = mu.map(f64::sqrt);
        for _ in 0..64 {
            let current: f64 = lambda.iter().product();
            let scale = (current / det).powf(-1.0 / D as f64);
            let next = lambda.map(|l| (l * scale).clamp(lo, hi));
            let done = next == lambda;
            lambda = next;
            if done {
                break;
            }
        }
        if lambda.iter().all(|&l| l == 1.0) {
            return Some(Self::isotropic());
        }
        let g = v * Tensor::<D>::from_diagonal(&lambda) * v.transpose();
        let m = v * Tensor::<D>::from_diagonal(&lambda.map(|l| l * l)) * v.transpose();
        let (l_min, l_max) = (lambda.min(), lambda.max());
        Some(Self {
            g: (g + g.transpose()) * 0.5,
            m: (m + m.transpose()) * 0.5,
            // `det = 1` always fits the cap (`lo · hi^(D−1) = 1`): kept exact.
            det: if det == 1.0 {
                1.0
            } else {
                lambda.iter().product()
            },
            a: 1.0 / l_min,
            b: 1.0 / l_max,
            round: false,
        })
    }

    /// [`Self::from_metric`] in closed form for `D = 2`: `m`'s eigenvalues `μ₁ ≥ μ₂` and the
    /// axis angle `θ = ½ atan2(2m₀₁, m₀₀ − m₁₁)`; `det G = 1` gives `G`'s eigenvalues
    /// `t = (μ₁/μ₂)^(1/4)` and `1/t`, the cap `t ≤ a_max`, so `a = t`, `b = 1/t`.
    fn from_metric_2d(m: &Tensor<D>, a_max: f64) -> Option<Self> {
        let (p, q, r) = (m[(0, 0)], 0.5 * (m[(0, 1)] + m[(1, 0)]), m[(1, 1)]);
        let mean = 0.5 * (p + r);
        let radius = (0.5 * (p - r)).hypot(q);
        let (mu1, mu2) = (mean + radius, mean - radius);
        if !(mu1.is_finite() && mu2 > 0.0) || a_max.is_nan() || a_max < 1.0 {
            return None;
        }
        let t = (mu1 / mu2).sqrt().sqrt().min(a_max);
        if t == 1.0 {
            return Some(Self::isotropic());
        }
        let theta = 0.5 * (2.0 * q).atan2(p - r);
        let (c, s) = (theta.cos(), theta.sin());
        // G = t e₁e₁ᵀ + (1/t) e₂e₂ᵀ with e₁ = (c, s), e₂ = (−s, c); M likewise with t².
        let tensor = |l1: f64, l2: f64| {
            let mut out = Tensor::<D>::zeros();
            out[(0, 0)] = l1 * c * c + l2 * s * s;
            out[(1, 1)] = l1 * s * s + l2 * c * c;
            out[(0, 1)] = (l1 - l2) * c * s;
            out[(1, 0)] = out[(0, 1)];
            out
        };
        Some(Self {
            g: tensor(t, 1.0 / t),
            m: tensor(t * t, 1.0 / (t * t)),
            det: 1.0,
            a: t,
            b: 1.0 / t,
            round: false,
        })
    }

    /// The metric `M = G²`.
    pub fn metric(&self) -> &Tensor<D> {
        &self.m
    }
}

impl<const D: usize> KernelShape<D> for SmoothingTensor<D> {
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
        if self.round {
            r.norm_squared()
        } else {
            r.dot(&(self.m * r))
        }
    }
    #[inline]
    fn metric_times(&self, r: &Vector<D>) -> Vector<D> {
        if self.round { *r } else { self.m * r }
    }
    fn h_matrix(&self) -> Tensor<D> {
        self.g
    }
    #[inline]
    fn det(&self) -> f64 {
        self.det
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::determinant;

    fn rotation(theta: f64) -> Tensor<2> {
        Tensor::<2>::new(theta.cos(), -theta.sin(), theta.sin(), theta.cos())
    }

    #[test]
    fn a_metric_is_normalised_to_unit_determinant_with_its_axes() {
        // Semi-axes 1.5 h along 0.6 rad, h/1.5 across: G = R diag(1/1.5, 1.5) Rᵀ, M = G².
        let r = rotation(0.6);
        let g = r * Tensor::<2>::from_diagonal(&Vector::<2>::new(1.0 / 1.5, 1.5)) * r.transpose();
        let s = SmoothingTensor::<2>::from_metric(&(g * g * 7.0), 1.8).unwrap();
        assert!((determinant(&s.h_matrix()) - 1.0).abs() < 1e-12);
        assert!((s.h_matrix() - g).norm() < 1e-12, "{}", s.h_matrix());
        assert!((s.a() - 1.5).abs() < 1e-12 && (s.b() - 1.0 / 1.5).abs() < 1e-12);
        // The long axis: q = 1.5 at r = 1.5 û, so the support reaches a·h along û.
        let u = Vector::<2>::new(0.6f64.cos(), 0.6f64.sin());
        assert!((s.q2(&(u * 1.5)) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn the_2d_closed_form_agrees_with_the_eigen_decomposition() {
        let r = rotation(-1.1);
        for (s1, s2) in [(2.0, 0.5), (0.9, 1.3), (1.0, 1.0 + 1e-9)] {
            let m = r * Tensor::<2>::from_diagonal(&Vector::<2>::new(s1, s2)) * r.transpose();
            let closed = SmoothingTensor::<2>::from_metric(&m, 1.8).unwrap();
            let (mu, v) = symmetric_eigen(&m);
            let t = (mu[0] / mu[1]).sqrt().sqrt().min(1.8);
            let g = v * Tensor::<2>::from_diagonal(&Vector::<2>::new(t, 1.0 / t)) * v.transpose();
            assert!(
                (closed.h_matrix() - g).norm() < 1e-12,
                "{}",
                closed.h_matrix()
            );
            assert!((closed.metric() - g * g).norm() < 1e-12);
            assert!((closed.a() - t).abs() < 1e-12 && (closed.b() - 1.0 / t).abs() < 1e-12);
        }
    }

    /// Any determinant: the axes are kept and the volume scales; at `det = 1` the general
    /// path agrees with the 2D closed form; where the cap and the determinant conflict, the
    /// cap wins.
    #[test]
    fn a_metric_takes_any_determinant_within_the_cap() {
        let r = rotation(0.4);
        let m = r * Tensor::<2>::from_diagonal(&Vector::<2>::new(0.5, 2.0)) * r.transpose();
        let unit = SmoothingTensor::<2>::from_metric(&m, 1.8).unwrap();
        let general = SmoothingTensor::<2>::from_metric_with_det(&m, 1.8, 1.0).unwrap();
        assert!((general.h_matrix() - unit.h_matrix()).norm() < 1e-12);
        assert_eq!(general.det(), 1.0);
        let big = SmoothingTensor::<2>::from_metric_with_det(&m, 1.8, 1.2).unwrap();
        assert!(
            (big.det() - 1.2).abs() < 1e-12 && (determinant(&big.h_matrix()) - 1.2).abs() < 1e-12
        );
        assert!((big.h_matrix() - unit.h_matrix() * 1.2f64.sqrt()).norm() < 1e-12);
        assert!((big.a() - unit.a() / 1.2f64.sqrt()).abs() < 1e-12);
        // det 4 needs λ = 2 > 1/b(1.2) = 1.2: both axes sit at the short cap.
        let capped = SmoothingTensor::<2>::from_metric_with_det(&m, 1.2, 4.0).unwrap();
        assert!((capped.a() - 1.0 / 1.2).abs() < 1e-12 && (capped.b() - 1.0 / 1.2).abs() < 1e-12);
        assert!((capped.det() - 1.44).abs() < 1e-12);
        assert_eq!(
            SmoothingTensor::<2>::from_metric_with_det(&m, 1.8, 0.0),
            None
        );
    }

    #[test]
    fn the_cap_bounds_every_semi_axis_at_unit_determinant() {
        let m = Tensor::<2>::from_diagonal(&Vector::<2>::new(1.0 / 9.0, 9.0));
        let s = SmoothingTensor::<2>::from_metric(&m, 1.8).unwrap();
        assert!((s.a() - 1.8).abs() < 1e-12 && (s.b() - 1.0 / 1.8).abs() < 1e-12);
        let m3 = Tensor::<3>::from_diagonal(&Vector::<3>::new(0.01, 0.02, 5000.0));
        let s3 = SmoothingTensor::<3>::from_metric(&m3, 1.8).unwrap();
        assert!(s3.a() <= 1.8 + 1e-9 && s3.b() >= 1.0 / 1.8f64.sqrt() - 1e-9);
        assert!((determinant(&s3.h_matrix()) - 1.0).abs() < 1e-9);
        assert_eq!(
            SmoothingTensor::<2>::from_metric(&m, 1.0),
            Some(SmoothingTensor::isotropic())
        );
        assert_eq!(SmoothingTensor::<2>::from_metric(&(m * -1.0), 1.8), None);
    }
}
