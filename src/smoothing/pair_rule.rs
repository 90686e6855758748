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
//! | rule | `w_ij` | `g_i`, `g_j` | momentum |
//! | --- | --- | --- | --- |
//! | `own` | `W_i(r)` | both `∇W_i(r)` | broken (control) |
//! | `average` | `½(W_i + W_j)` | both `½(∇W_i + ∇W_j)` | exact; SPH when `a = 1` (ASPH codes) |
//! | `per_term` | `W_i(r)` | `∇W_i(r)`, `∇W_j(r)` | exact; consistent with gather density |
//! | `pair_tensor` | `det H̄ w(‖H̄ r‖)`, `H̄ = ½(H_i + H_j)` | both `det H̄ (w′(q)/q) H̄² r` | exact |

use super::{KernelShape, shaped_value_gradient};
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

    /// Evaluates the pair weights at `r = x_i − x_j` for the kernel `kernel`.
    #[inline]
    pub fn evaluate<const D: usize, K: Kernel<D>, S: KernelShape<D>>(
        self,
        kernel: &K,
        shape_i: &S,
        shape_j: &S,
        r: &Vector<D>,
    ) -> PairKernel<D> {
        match self {
            PairRule::Own => {
                let (w, g) = shaped_value_gradient(kernel, shape_i, r);
                PairKernel {
                    w,
                    grad_i: g,
                    grad_j: g,
                }
            }
            PairRule::Average => {
                let (wi, gi) = shaped_value_gradient(kernel, shape_i, r);
                let (wj, gj) = shaped_value_gradient(kernel, shape_j, r);
                let g = (gi + gj) * 0.5;
                PairKernel {
                    w: 0.5 * (wi + wj),
                    grad_i: g,
                    grad_j: g,
                }
            }
            PairRule::PerTerm => {
                let (wi, gi) = shaped_value_gradient(kernel, shape_i, r);
                let gj = super::shaped_gradient(kernel, shape_j, r);
                PairKernel {
                    w: wi,
                    grad_i: gi,
                    grad_j: gj,
                }
            }
            PairRule::PairTensor => {
                let h = (shape_i.h_matrix() + shape_j.h_matrix()) * 0.5;
                let det = determinant(&h);
                let hr = h * r;
                let q = hr.norm();
                let g = (h * hr) * (det * kernel.derivative_over_r(q));
                PairKernel {
                    w: det * kernel.value(q),
                    grad_i: g,
                    grad_j: g,
                }
            }
        }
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
