//! The renormalisation matrix and the neighbour pass built on it, which serves the δ-SPH
//! density gradient ([`super::density_diffusion`], Antuono et al. 2010), the free-surface
//! detector ([`super::surface_detector`], Marrone et al. 2010) and particle shifting
//! ([`super::shifting`]). It runs only when one of them is on.
//!
//! For fluid particle `i` with neighbours `j` (fluid and wall), `V_j = m_j/ρ_j`,
//! `r_ji = x_j − x_i` and the pair rule's mean density-kernel gradient `∇_i W_ij`:
//!
//! ```text
//! B_i = Σ_j r_ji ⊗ ∇_i W_ij V_j,     L_i = (B_iᵀ)⁻¹      (Randles & Libersky 1996; Bonet & Lok 1999)
//! ⟨∇ρ⟩_i^L = L_i Σ_j (ρ_j − ρ_i) ∇_i W_ij V_j          (first-order consistent: exact for linear ρ)
//! λ_i = smallest eigenvalue of ½(B_i + B_iᵀ),   n_i ∝ −L_i Σ_j ∇_i W_ij V_j     (Marrone 2010)
//! ```
//!
//! `B_i = I` in a full neighbourhood of any normalised kernel, stretched or not
//! (`∫ −r ⊗ ∇W dV = I ∫ W dV`), so `λ_i` measures how much of the support is filled. For a
//! linear field `ρ_j − ρ_i = G·r_ji` the sum is `B_iᵀ G`, hence the transpose (the two agree
//! for SPH, whose `B_i` is symmetric; eSPH's non-central gradients make it not). Where
//! `B_i` is nearly singular (isolated particles and splashes, `λ_i ≤` [`INVERT_ABOVE`]) the
//! correction is dropped (`L_i = I`).
//!
//! The pass is two gather loops over the neighbour lists, chunk by chunk (thread-count
//! independent): the first computes `B_i`, `λ_i`, `n_i`, `⟨∇ρ⟩_i^L`, the surface test and
//! the raw shift; the second (shifting only) finds the particles within the support of a
//! surface particle and applies the surface rule.
//!
//! Entry points: [`RenormalisationPass`] with [`RenormalisationPass::compute`] and its
//! per-particle outputs, [`PassInput`], [`min_eigenvalue`], [`inverse`].

use super::pair_cache::{PairCache, cached_or_evaluated};
use super::shape::SolverShape;
use super::shifting::{Shifting, SurfaceZone};
use super::surface_detector::{LambdaClass, in_scan_region};
use crate::kernel::Kernel;
use crate::math::{Tensor, Vector, determinant, powi};
use crate::neighbour::{CHUNK, NeighbourLists};
use crate::smoothing::PairRule;
use rayon::prelude::*;

/// Below this `λ_i` the renormalisation is dropped (`L_i = I`).
pub const INVERT_ABOVE: f64 = 0.1;

/// The smallest eigenvalue of the symmetric part of `t` (closed forms for `D ≤ 3`; 3D by
/// the trigonometric solution of the characteristic cubic, Smith 1961).
pub fn min_eigenvalue<const D: usize>(t: &Tensor<D>) -> f64 {
    let s = (t + t.transpose()) * 0.5;
    match D {
        1 => s[(0, 0)],
        2 => {
            let (a, b, d) = (s[(0, 0)], s[(0, 1)], s[(1, 1)]);
            let half_diff = 0.5 * (a - d);
            0.5 * (a + d) - (half_diff * half_diff + b * b).sqrt()
        }
        3 => {
            let off = s[(0, 1)].powi(2) + s[(0, 2)].powi(2) + s[(1, 2)].powi(2);
            let q = s.trace() / 3.0;
            if off == 0.0 {
                return s[(0, 0)].min(s[(1, 1)]).min(s[(2, 2)]);
            }
            let p2 = (0..3).map(|k| (s[(k, k)] - q).powi(2)).sum::<f64>() + 2.0 * off;
            let p = (p2 / 6.0).sqrt();
            let shifted = (s - Tensor::<D>::identity() * q) / p;
            let r = (0.5 * determinant(&shifted)).clamp(-1.0, 1.0);
            let phi = r.acos() / 3.0;
            q + 2.0 * p * (phi + 2.0 * std::f64::consts::FRAC_PI_3).cos()
        }
        _ => panic!("dimension {D} is not supported"),
    }
}

/// The inverse of `t` for `D ≤ 3` by the adjugate, or `None` when `det t = 0`.
pub fn inverse<const D: usize>(t: &Tensor<D>) -> Option<Tensor<D>> {
    let det = determinant(t);
    if det == 0.0 || !det.is_finite() {
        return None;
    }
    let m = |r: usize, c: usize| t[(r, c)];
    let adj = match D {
        1 => Tensor::<D>::from_element(1.0),
        2 => Tensor::<D>::from_fn(|r, c| match (r, c) {
            (0, 0) => m(1, 1),
            (0, 1) => -m(0, 1),
            (1, 0) => -m(1, 0),
            _ => m(0, 0),
        }),
        3 => Tensor::<D>::from_fn(|r, c| {
            // adj(t)[r][c] = cofactor(c, r).
            let (r1, r2) = ((c + 1) % 3, (c + 2) % 3);
            let (c1, c2) = ((r + 1) % 3, (r + 2) % 3);
            m(r1, c1) * m(r2, c2) - m(r1, c2) * m(r2, c1)
        }),
        _ => panic!("dimension {D} is not supported"),
    };
    Some(adj / det)
}

/// Everything the pass reads (sources are fluid then wall particles, as in the solver).
pub struct PassInput<'a, const D: usize, S: SolverShape<D>, K> {
    /// Neighbour lists of the fluid particles (and beyond; only `[0, n_fluid)` is read).
    pub lists: &'a NeighbourLists<D>,
    /// The lists' pair kernels of `kernel` under `rule`, when cached (an empty cache: the
    /// pass evaluates them).
    pub pairs: &'a PairCache<D, S>,
    /// Kernel shapes of the sources.
    pub shapes: &'a [S],
    /// `m/ρ` of the sources.
    pub vol: &'a [f64],
    /// `ρ` of the sources.
    pub rho: &'a [f64],
    /// Velocities (fluid particles are read).
    pub v: &'a [Vector<D>],
    /// The density kernel.
    pub kernel: &'a K,
    /// The pair rule.
    pub rule: PairRule,
    /// Number of fluid particles.
    pub n_fluid: usize,
    /// Support radius `h`.
    pub h: f64,
    /// Lattice spacing `Δx` (for `W(Δx)` of the tensile correction).
    pub dx: f64,
    /// Sound speed `c₀`.
    pub c0: f64,
}

/// The pass and its per-fluid-particle outputs.
#[derive(Clone, Debug, Default)]
pub struct RenormalisationPass<const D: usize> {
    density_gradient: bool,
    shifting: Option<Shifting>,
    /// `λ_i`.
    pub lambda: Vec<f64>,
    /// `⟨∇ρ⟩_i^L` (zero unless the density gradient is needed).
    pub grad_rho: Vec<Vector<D>>,
    /// Marrone's unit normal `n_i` (zero unless shifting).
    pub normal: Vec<Vector<D>>,
    /// On the free surface (the detector; false unless shifting).
    pub surface: Vec<bool>,
    /// Where each particle sits relative to the surface (shifting).
    pub zone: Vec<SurfaceZone>,
    /// The shift velocity `δu_i` after the surface rule (`δr_i = Δt δu_i`; shifting).
    pub shift: Vec<Vector<D>>,
    raw: Vec<Vector<D>>,
}

impl<const D: usize> RenormalisationPass<D> {
    /// A pass computing the renormalised density gradient (`density_gradient`) and/or the
    /// quantities of `shifting`; `None` when neither is asked for.
    pub fn new(density_gradient: bool, shifting: Option<Shifting>) -> Option<Self> {
        (density_gradient || shifting.is_some()).then(|| Self {
            density_gradient,
            shifting,
            ..Self::default()
        })
    }

    /// Heap bytes held.
    pub fn heap_bytes(&self) -> usize {
        let v = std::mem::size_of::<Vector<D>>();
        self.lambda.capacity() * 8
            + (self.grad_rho.capacity()
                + self.normal.capacity()
                + self.shift.capacity()
                + self.raw.capacity())
                * v
            + self.surface.capacity()
            + self.zone.capacity() * std::mem::size_of::<SurfaceZone>()
    }

    /// Runs the pass for the current state.
    pub fn compute<S: SolverShape<D>, K: Kernel<D>>(&mut self, input: &PassInput<'_, D, S, K>) {
        let nf = input.n_fluid;
        self.lambda.resize(nf, 0.0);
        self.grad_rho.resize(nf, Vector::<D>::zeros());
        self.normal.resize(nf, Vector::<D>::zeros());
        self.surface.resize(nf, false);
        self.zone.resize(nf, SurfaceZone::Interior);
        self.shift.resize(nf, Vector::<D>::zeros());
        self.raw.resize(nf, Vector::<D>::zeros());
        let (want_grad, shifting) = (self.density_gradient, self.shifting);
        let w_dx = input.kernel.value(input.dx);
        let scan_radius = 0.5 * input.h;
        self.lambda
            .par_chunks_mut(CHUNK)
            .zip(self.grad_rho.par_chunks_mut(CHUNK))
            .zip(self.normal.par_chunks_mut(CHUNK))
            .zip(self.surface.par_chunks_mut(CHUNK))
            .zip(self.raw.par_chunks_mut(CHUNK))
            .enumerate()
            .for_each(|(c, ((((lam_c, grad_c), n_c), surf_c), raw_c))| {
                let chunk = &input.lists.chunks[c];
                for k in 0..lam_c.len() {
                    let i = c * CHUNK + k;
                    let nbs = chunk.of(k);
                    let si = &input.shapes[i];
                    let rho_i = input.rho[i];
                    let mut b = Tensor::<D>::zeros();
                    let mut grad_sum = Vector::<D>::zeros();
                    let mut rho_grad = Vector::<D>::zeros();
                    let mut shift_sum = Vector::<D>::zeros();
                    let cached = input.pairs.in_chunk(input.lists, c, k);
                    for (e, nb) in nbs.iter().enumerate() {
                        let j = nb.j as usize;
                        let pk = cached_or_evaluated(
                            cached,
                            e,
                            input.rule,
                            input.kernel,
                            si,
                            &input.shapes[j],
                            &nb.r,
                        );
                        let g = (pk.grad_i + pk.grad_j) * 0.5;
                        let vj = input.vol[j];
                        b -= (nb.r * vj) * g.transpose();
                        if want_grad {
                            rho_grad += g * ((input.rho[j] - rho_i) * vj);
                        }
                        if let Some(s) = &shifting {
                            let (r, n) = s.tensile();
                            grad_sum += g * vj;
                            shift_sum += g * (vj * (1.0 + r * powi(pk.w / w_dx, n)));
                        }
                    }
                    let lambda = min_eigenvalue(&b);
                    let l = if lambda > INVERT_ABOVE {
                        inverse(&b.transpose()).unwrap_or_else(Tensor::<D>::identity)
                    } else {
                        Tensor::<D>::identity()
                    };
                    lam_c[k] = lambda;
                    if want_grad {
                        grad_c[k] = l * rho_grad;
                    }
                    if let Some(s) = &shifting {
                        let nu = -(l * grad_sum);
                        let norm = nu.norm();
                        let n = if norm > 0.0 {
                            nu / norm
                        } else {
                            Vector::<D>::zeros()
                        };
                        n_c[k] = n;
                        surf_c[k] = match s.detector().classify(lambda) {
                            LambdaClass::Surface => true,
                            LambdaClass::Interior => false,
                            LambdaClass::Scan => {
                                !nbs.iter().any(|nb| in_scan_region(&-nb.r, &n, scan_radius))
                            }
                        };
                        let speed = input.v[i].norm();
                        raw_c[k] = shift_sum * -s.rate_factor(input.h, input.c0, speed);
                    }
                }
            });
        let Some(shifting) = shifting else {
            return;
        };
        let (surface, normal, raw) = (&self.surface, &self.normal, &self.raw);
        self.zone
            .par_chunks_mut(CHUNK)
            .zip(self.shift.par_chunks_mut(CHUNK))
            .enumerate()
            .for_each(|(c, (zone_c, shift_c))| {
                let chunk = &input.lists.chunks[c];
                for k in 0..zone_c.len() {
                    let i = c * CHUNK + k;
                    let zone = if surface[i] {
                        SurfaceZone::Surface
                    } else if chunk
                        .of(k)
                        .iter()
                        .any(|nb| (nb.j as usize) < nf && surface[nb.j as usize])
                    {
                        SurfaceZone::Near
                    } else {
                        SurfaceZone::Interior
                    };
                    zone_c[k] = zone;
                    shift_c[k] = shifting.surface_rule(zone, &raw[i], &normal[i]);
                }
            });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::symmetric_eigen;

    #[test]
    fn min_eigenvalue_and_inverse_match_jacobi_and_the_identity() {
        let t3 = Tensor::<3>::new(1.1, 0.2, -0.1, 0.25, 0.9, 0.05, -0.1, 0.0, 0.6);
        let (l, _) = symmetric_eigen(&t3);
        assert!((min_eigenvalue(&t3) - l[2]).abs() < 1e-12);
        let t2 = Tensor::<2>::new(0.8, 0.3, 0.1, 0.5);
        let (l2, _) = symmetric_eigen(&t2);
        assert!((min_eigenvalue(&t2) - l2[1]).abs() < 1e-12);
        assert_eq!(min_eigenvalue(&Tensor::<3>::identity()), 1.0);
        assert!((inverse(&t3).unwrap() * t3 - Tensor::<3>::identity()).norm() < 1e-12);
        assert!((inverse(&t2).unwrap() * t2 - Tensor::<2>::identity()).norm() < 1e-12);
        assert!(inverse(&Tensor::<2>::zeros()).is_none());
    }
}
