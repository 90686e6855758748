//! Pair rules: how particles `i` and `j` with different kernel shapes share one interaction.
//!
//! The slides are silent; these are the options of `shared/design/esph-method.md`. Every
//! interaction is written in the general form
//!
//! ```text
//! ρ_i = Σ_j m_j w_ij,    F_i = −m_i Σ_j m_j (P_i/ρ_i² g_i + P_j/ρ_j² g_j),
//! ```
//!
//! and a rule supplies `w_ij` and the two gradients `(g_i, g_j)` at `r_ij = x_i − x_j`.
//! Linear momentum is conserved exactly when the pair force is antisymmetric under `i ↔ j`.
//!
//! A rule first computes the pair's [`PairGeometry`] (the transformed distances under both
//! shapes, [`PairRule::geometry`]), then any number of kernels from it ([`PairRule::kernel`],
//! [`PairRule::value`]): the solver's force loop evaluates the pressure gradient, the
//! viscosity Laplacian and continuity from one geometry, which cut the eSPH force pass by
//! 39 % against evaluating each kernel from the shapes (literal-gain cylinder, D/Δx = 10).
//!
//! Each `W_i = det H_i · w(|H_i r|)` (`det H_i = 1` except for ASPH's scale).
//!
//! | rule | `w_ij` | `g_i`, `g_j` | momentum |
//! | --- | --- | --- | --- |
//! | `own` | `W_i(r)` | both `∇W_i(r)` | broken (control) |
//! | `average` | `½(W_i + W_j)` | both `½(∇W_i + ∇W_j)` | exact; SPH when `a = 1` (ASPH codes) |
//! | `per_term` | `W_i(r)` | `∇W_i(r)`, `∇W_j(r)` | exact; consistent with gather density |
//! | `pair_tensor` | `det H̄ w(‖H̄ r‖)`, `H̄ = ½(H_i + H_j)` | both `det H̄ (w′(q)/q) H̄² r` | exact |

use super::KernelShape;
use crate::kernel::Kernel;
use crate::math::{Vector, determinant};
use serde::{Deserialize, Serialize};

/// How two shapes share one interaction.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PairRule {
    /// `i` uses its own kernel only: the naive reading, kept as a control (breaks momentum).
    Own,
    /// Kernel average `½(W_i + W_j)`: the default.
    #[default]
    Average,
    /// Each particle's own kernel in its own pressure term.
    PerTerm,
    /// The averaged transform `H̄ = ½(H_i + H_j)` with the `det H̄` factor.
    PairTensor,
}

impl PairRule {
    /// Every rule.
    pub const ALL: [PairRule; 4] = [
        PairRule::Own,
        PairRule::Average,
        PairRule::PerTerm,
        PairRule::PairTensor,
    ];

    /// The name used in study files.
    pub fn name(self) -> &'static str {
        match self {
            PairRule::Own => "own",
            PairRule::Average => "average",
            PairRule::PerTerm => "per_term",
            PairRule::PairTensor => "pair_tensor",
        }
    }

    /// Whether the rule conserves linear momentum.
    pub fn conserves_momentum(self) -> bool {
        self != PairRule::Own
    }

    /// Evaluates the pair weights at `r = x_i − x_j` for the kernel `kernel`: the
    /// [`PairGeometry`] of the pair, then [`Self::kernel`].
    #[inline]
    pub fn evaluate<const D: usize, K: Kernel<D>, S: KernelShape<D>>(
        self,
        kernel: &K,
        shape_i: &S,
        shape_j: &S,
        r: &Vector<D>,
    ) -> PairKernel<D> {
        self.kernel(kernel, &self.geometry(shape_i, shape_j, r))
    }

    /// What every kernel of the pair needs of the two shapes at `r = x_i − x_j`.
    #[inline(always)]
    pub fn geometry<const D: usize, S: KernelShape<D>>(
        self,
        shape_i: &S,
        shape_j: &S,
        r: &Vector<D>,
    ) -> PairGeometry<D> {
        match self {
            PairRule::Own => PairGeometry::one_metric(
                self,
                shape_i.q2(r).sqrt(),
                shape_i.metric_times(r),
                shape_i.det(),
            ),
            PairRule::Average | PairRule::PerTerm => PairGeometry {
                rule: self,
                q_i: shape_i.q2(r).sqrt(),
                q_j: shape_j.q2(r).sqrt(),
                m_i: shape_i.metric_times(r),
                m_j: shape_j.metric_times(r),
                det_i: shape_i.det(),
                det_j: shape_j.det(),
            },
            PairRule::PairTensor => {
                let h = (shape_i.h_matrix() + shape_j.h_matrix()) * 0.5;
                let hr = h * r;
                let m = h * hr;
                PairGeometry::one_metric(self, hr.norm(), m, determinant(&h))
            }
        }
    }

    /// The pair weights of `kernel` from the pair's geometry (made by this rule, or by
    /// `per_term` for `average`: see [`PairGeometry`]).
    #[inline(always)]
    pub fn kernel<const D: usize, K: Kernel<D>>(
        self,
        kernel: &K,
        g: &PairGeometry<D>,
    ) -> PairKernel<D> {
        debug_assert!(g.serves(self), "{:?} geometry used for {self:?}", g.rule);
        match self {
            PairRule::Own | PairRule::PairTensor => {
                let grad = g.m_i * (g.det_i * kernel.derivative_over_r(g.q_i));
                PairKernel {
                    w: g.det_i * kernel.value(g.q_i),
                    grad_i: grad,
                    grad_j: grad,
                }
            }
            PairRule::Average => {
                let gi = g.m_i * (g.det_i * kernel.derivative_over_r(g.q_i));
                let gj = g.m_j * (g.det_j * kernel.derivative_over_r(g.q_j));
                let grad = (gi + gj) * 0.5;
                PairKernel {
                    w: 0.5 * (g.det_i * kernel.value(g.q_i) + g.det_j * kernel.value(g.q_j)),
                    grad_i: grad,
                    grad_j: grad,
                }
            }
            PairRule::PerTerm => PairKernel {
                w: g.det_i * kernel.value(g.q_i),
                grad_i: g.m_i * (g.det_i * kernel.derivative_over_r(g.q_i)),
                grad_j: g.m_j * (g.det_j * kernel.derivative_over_r(g.q_j)),
            },
        }
    }

    /// The pair's kernel value `w_ij` only, from its geometry (density summation, Laplacian
    /// kernels): the `w` of [`Self::kernel`] without the gradients.
    #[inline(always)]
    pub fn value<const D: usize, K: Kernel<D>>(self, kernel: &K, g: &PairGeometry<D>) -> f64 {
        debug_assert!(g.serves(self), "{:?} geometry used for {self:?}", g.rule);
        match self {
            PairRule::Own | PairRule::PerTerm | PairRule::PairTensor => {
                g.det_i * kernel.value(g.q_i)
            }
            PairRule::Average => {
                0.5 * (g.det_i * kernel.value(g.q_i) + g.det_j * kernel.value(g.q_j))
            }
        }
    }
}

/// What the kernels of one pair need of its two shapes, computed once per pair and shared by
/// every kernel the pair evaluates (pressure gradient, viscosity Laplacian, continuity,
/// tensile control, transport velocity): the transformed distances `q_i = |H_i r|`,
/// `q_j = |H_j r|`, the vectors `M_i r`, `M_j r` and the factors `det H_i`, `det H_j`
/// (`pair_tensor`: `q = |H̄ r|`, `H̄² r` and `det H̄`). The distances are in length units, so
/// kernels of different supports share them.
///
/// A geometry made by `per_term` also serves `average` (both need both shapes' distances);
/// every other rule's serves only itself.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PairGeometry<const D: usize> {
    rule: PairRule,
    q_i: f64,
    q_j: f64,
    m_i: Vector<D>,
    m_j: Vector<D>,
    det_i: f64,
    det_j: f64,
}

impl<const D: usize> PairGeometry<D> {
    /// The geometry of an isotropic pair: `q = |r|`, `M r = r` (any rule but `pair_tensor`
    /// reduces to it).
    #[inline(always)]
    pub fn isotropic(r: &Vector<D>) -> Self {
        Self::one_metric(PairRule::Own, Self::isotropic_distance(r), *r, 1.0)
    }

    /// The isotropic pair's `q = |r|`, as [`Self::isotropic`] computes it (the pair cache's
    /// isotropic entry takes the same, bit for bit).
    #[inline(always)]
    pub fn isotropic_distance(r: &Vector<D>) -> f64 {
        r.norm_squared().sqrt()
    }

    /// A geometry whose two sides share one metric (`own`, `pair_tensor`, isotropic).
    #[inline(always)]
    fn one_metric(rule: PairRule, q: f64, m: Vector<D>, det: f64) -> Self {
        Self {
            rule,
            q_i: q,
            q_j: q,
            m_i: m,
            m_j: m,
            det_i: det,
            det_j: det,
        }
    }

    /// Whether this geometry holds what `rule` evaluates.
    pub fn serves(&self, rule: PairRule) -> bool {
        self.rule == rule || (self.rule == PairRule::PerTerm && rule == PairRule::Average)
    }
}

/// The weights a [`PairRule`] supplies for one pair.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PairKernel<const D: usize> {
    /// Density weight `w_ij`.
    pub w: f64,
    /// Gradient multiplying `i`'s pressure term.
    pub grad_i: Vector<D>,
    /// Gradient multiplying `j`'s pressure term.
    pub grad_j: Vector<D>,
}
