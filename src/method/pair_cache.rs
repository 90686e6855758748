//! The pair-kernel cache: each fluid particle's neighbour-list entries with their
//! [`PairKernel`] (`w_ij`, `g_i`, `g_j` of the density kernel under the pair rule), evaluated
//! once per force evaluation and read by every pass that would otherwise evaluate the same
//! kernel again.
//!
//! With δ-SPH and δ⁺-SPH terms (one kernel for density and pressure, continuity density,
//! the renormalisation pass) a pair's kernel was evaluated three times per evaluation: the
//! renormalisation, the force pass and the continuity kick (`Σ_j m_j (a_i − a_j)·ḡ_ij`);
//! for eSPH and ASPH each evaluation is two shaped kernels ([`PairRule::Average`]). The
//! cache evaluates it once, with the same call ([`SolverShape::pair`]) every reader made,
//! so the numbers are bit-identical: the readers keep their summation order (list order)
//! and read exactly the `PairKernel` they computed before.
//!
//! With summation density the fill also sums `ρ_i = m_i W(0) + Σ_j m_j w_ij` as it goes
//! ([`PairCache::density_sum`]), in the density pass's order (the self term, then list
//! order), so that pass does not read the lists and the cache again.
//!
//! It is on ([`PairCache::wanted`]) when the density and pressure kernels are one kernel
//! and a second pass reads it (summation density, the renormalisation, continuity's kick,
//! EDAC, ASPH's velocity gradient); otherwise every pass evaluates its own kernel as before. Entry points:
//! [`PairCache::fill`], [`PairCache::of`], and for the readers [`cached_or_evaluated`].
//!
//! [`PairRule::Average`]: crate::smoothing::PairRule::Average

use super::shape::SolverShape;
use crate::kernel::Kernel;
use crate::math::Vector;
use crate::neighbour::{CHUNK, NeighbourLists};
use crate::smoothing::{PairKernel, PairRule};
use rayon::prelude::*;

/// Per chunk of the neighbour lists, one [`PairKernel`] per entry (same offsets).
#[derive(Clone, Debug, Default)]
pub struct PairCache<const D: usize> {
    chunks: Vec<Vec<PairKernel<D>>>,
    /// Per fluid particle, the summation density of the last fill that asked for it.
    sums: Vec<f64>,
    /// Query particles covered (the fluid); 0 until filled (off).
    n: usize,
}

impl<const D: usize> PairCache<D> {
    /// Whether the cache pays: one kernel for density and pressure (the force pass reads it)
    /// and at least one other reader on: `[summation density, the renormalisation,
    /// continuity's kick, EDAC, ASPH's velocity gradient]`.
    pub fn wanted(same_kernel: bool, other_readers: [bool; 5]) -> bool {
        same_kernel && other_readers.contains(&true)
    }

    /// Evaluates `kernel` under `rule` for every entry of the first `n_fluid` query
    /// particles of `lists` (a rayon task per chunk, each writing its own chunk). With
    /// `summation = Some(m)` it also sums each particle's density `m_i W(0) + Σ_j m_j w_ij`
    /// (masses `m`; [`Self::density_sum`]).
    pub fn fill<S: SolverShape<D>, K: Kernel<D>>(
        &mut self,
        lists: &NeighbourLists<D>,
        shapes: &[S],
        rule: PairRule,
        kernel: &K,
        n_fluid: usize,
        summation: Option<&[f64]>,
    ) {
        let chunks = n_fluid.div_ceil(CHUNK);
        self.n = n_fluid;
        self.chunks.resize_with(chunks, Vec::new);
        let w0 = kernel.value(0.0);
        // One slot per fluid particle (unused without summation).
        self.sums.resize(n_fluid, 0.0);
        self.chunks
            .par_iter_mut()
            .zip(lists.chunks[..chunks].par_iter())
            .zip(self.sums.par_chunks_mut(CHUNK))
            .enumerate()
            .for_each(|(c, ((out, list), sums))| {
                out.clear();
                // `sums` has one slot per fluid particle of the chunk.
                for (k, density) in sums.iter_mut().enumerate() {
                    let i = c * CHUNK + k;
                    let si = &shapes[i];
                    let start = out.len();
                    out.extend(
                        list.of(k)
                            .iter()
                            .map(|nb| S::pair(rule, kernel, si, &shapes[nb.j as usize], &nb.r)),
                    );
                    if let Some(m) = summation {
                        let mut sum = m[i] * w0;
                        for (nb, pk) in list.of(k).iter().zip(&out[start..]) {
                            sum += m[nb.j as usize] * pk.w;
                        }
                        *density = sum;
                    }
                }
            });
    }

    /// Fluid particle `i`'s summation density from the last fill that asked for it.
    #[inline]
    pub fn density_sum(&self, i: usize) -> f64 {
        self.sums[i]
    }

    /// The kernels of fluid particle `i`'s entries, in list order (empty when off or when
    /// `i` is not covered).
    #[inline]
    pub fn of<'a>(&'a self, lists: &NeighbourLists<D>, i: usize) -> &'a [PairKernel<D>] {
        self.in_chunk(lists, i / CHUNK, i % CHUNK)
    }

    /// As [`Self::of`] for the `k`-th particle of chunk `c`.
    #[inline]
    pub fn in_chunk<'a>(
        &'a self,
        lists: &NeighbourLists<D>,
        c: usize,
        k: usize,
    ) -> &'a [PairKernel<D>] {
        if c * CHUNK + k >= self.n {
            return &[];
        }
        let offsets = &lists.chunks[c].offsets;
        &self.chunks[c][offsets[k] as usize..offsets[k + 1] as usize]
    }

    /// Heap bytes held.
    pub fn heap_bytes(&self) -> usize {
        self.chunks
            .iter()
            .map(|c| c.capacity() * std::mem::size_of::<PairKernel<D>>())
            .sum::<usize>()
            + self.sums.capacity() * std::mem::size_of::<f64>()
            + self.chunks.capacity() * std::mem::size_of::<Vec<PairKernel<D>>>()
    }
}

/// Entry `e`'s pair kernel for a reader of the cache: the cached one when `cached` (from
/// [`PairCache::of`] or [`PairCache::in_chunk`]) holds it, otherwise `S::pair` evaluated at
/// `r` with the shapes `si`, `sj`, exactly as the cache would have.
#[inline(always)]
pub fn cached_or_evaluated<const D: usize, S: SolverShape<D>, K: Kernel<D>>(
    cached: &[PairKernel<D>],
    e: usize,
    rule: PairRule,
    kernel: &K,
    si: &S,
    sj: &S,
    r: &Vector<D>,
) -> PairKernel<D> {
    match cached.get(e) {
        Some(pk) => *pk,
        None => S::pair(rule, kernel, si, sj, r),
    }
}
