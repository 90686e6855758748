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
//! An entry is what its shape's readers need ([`SolverShape::Cached`]): the whole
//! [`PairKernel`] for eSPH and ASPH, whose gradients follow the shapes' metrics (two of them
//! under `per_term`), and for SPH only `w` and the gradient's factor `s = W'(|r|)/|r|`
//! ([`IsotropicPair`], 16 bytes instead of 40 in 2D), from which a reader rebuilds
//! `∇W = r s` exactly as the evaluation forms it. The fill and the force pass of a large SPH scene stream tens of megabytes of
//! entries a step, so the smaller entry is less memory traffic on both sides. Measured (the
//! cylinder wake's SPH case at D/Δx = 16, 39 k fluid particles, alternating runs): the fill
//! 14 % and the force pass 8 % faster, bit for bit the same results. Keeping `|r|` as well
//! (24 bytes), so that the Müller viscosity need not take the square root again, was slower;
//! so was one shared gradient (24 bytes instead of 40) for eSPH's average rule: the force
//! pass gained 6 % and the fill lost as much.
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
use crate::smoothing::{PairGeometry, PairKernel, PairRule};
use rayon::prelude::*;

/// One entry of the cache: what the readers need of a pair's [`PairKernel`], kept in the
/// form its shape chooses ([`SolverShape::Cached`]).
pub trait CachedPair<const D: usize>: Copy + Send + Sync + std::fmt::Debug + 'static {
    /// The entry of the pair of shapes `si`, `sj` at `r = x_i − x_j`: what
    /// [`SolverShape::pair`] evaluates, in this form.
    fn of_pair<S: SolverShape<D>, K: Kernel<D>>(
        rule: PairRule,
        kernel: &K,
        si: &S,
        sj: &S,
        r: &Vector<D>,
    ) -> Self;

    /// The density weight `w_ij`.
    fn w(&self) -> f64;

    /// The pair kernel of the entry whose separation is `r`, bit for bit the one
    /// [`SolverShape::pair`] evaluates there.
    fn kernel(&self, r: &Vector<D>) -> PairKernel<D>;
}

impl<const D: usize> CachedPair<D> for PairKernel<D> {
    #[inline(always)]
    fn of_pair<S: SolverShape<D>, K: Kernel<D>>(
        rule: PairRule,
        kernel: &K,
        si: &S,
        sj: &S,
        r: &Vector<D>,
    ) -> Self {
        S::pair(rule, kernel, si, sj, r)
    }

    #[inline(always)]
    fn w(&self) -> f64 {
        self.w
    }

    #[inline(always)]
    fn kernel(&self, _r: &Vector<D>) -> PairKernel<D> {
        *self
    }
}

/// The isotropic shape's entry ([`Isotropic`](crate::smoothing::Isotropic), whose every
/// rule is `own` with `H = I`): `w = W(|r|)` and `s = W'(|r|)/|r|`. The isotropic pair
/// kernel is `w = 1·W(q)` and `∇W = r (1·W'(q)/q)` for both sides ([`PairRule::kernel`]),
/// and the unit factors are exact, so [`CachedPair::kernel`] rebuilds it bit for bit as
/// `r s`. It reads no shape: only the isotropic shape takes it as its entry.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct IsotropicPair {
    /// `W(|r|)`.
    pub w: f64,
    /// `W'(|r|)/|r|`.
    pub s: f64,
}

impl IsotropicPair {
    /// The entry of `kernel` at separation `r`.
    #[inline(always)]
    pub fn new<const D: usize, K: Kernel<D>>(kernel: &K, r: &Vector<D>) -> Self {
        let q = PairGeometry::isotropic_distance(r);
        Self {
            w: kernel.value(q),
            s: kernel.derivative_over_r(q),
        }
    }
}

impl<const D: usize> CachedPair<D> for IsotropicPair {
    #[inline(always)]
    fn of_pair<S: SolverShape<D>, K: Kernel<D>>(
        _rule: PairRule,
        kernel: &K,
        _si: &S,
        _sj: &S,
        r: &Vector<D>,
    ) -> Self {
        debug_assert!(
            !S::STRETCHES && !S::EVOLVES,
            "a round entry for shaped kernels"
        );
        Self::new(kernel, r)
    }

    #[inline(always)]
    fn w(&self) -> f64 {
        self.w
    }

    #[inline(always)]
    fn kernel(&self, r: &Vector<D>) -> PairKernel<D> {
        let grad = r * self.s;
        PairKernel {
            w: self.w,
            grad_i: grad,
            grad_j: grad,
        }
    }
}

/// Per chunk of the neighbour lists, one entry ([`SolverShape::Cached`]) per list entry
/// (same offsets).
#[derive(Clone, Debug)]
pub struct PairCache<const D: usize, S: SolverShape<D>> {
    chunks: Vec<Vec<S::Cached>>,
    /// Per fluid particle, the summation density of the last fill that asked for it.
    sums: Vec<f64>,
    /// Query particles covered (the fluid); 0 until filled (off).
    n: usize,
}

impl<const D: usize, S: SolverShape<D>> Default for PairCache<D, S> {
    fn default() -> Self {
        Self {
            chunks: Vec::new(),
            sums: Vec::new(),
            n: 0,
        }
    }
}

impl<const D: usize, S: SolverShape<D>> PairCache<D, S> {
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
    pub fn fill<K: Kernel<D>>(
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
                    out.extend(list.of(k).iter().map(|nb| {
                        S::Cached::of_pair(rule, kernel, si, &shapes[nb.j as usize], &nb.r)
                    }));
                    if let Some(m) = summation {
                        let mut sum = m[i] * w0;
                        for (nb, pk) in list.of(k).iter().zip(&out[start..]) {
                            sum += m[nb.j as usize] * pk.w();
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

    /// The entries of fluid particle `i`, in list order (empty when off or when `i` is not
    /// covered).
    #[inline]
    pub fn of<'a>(&'a self, lists: &NeighbourLists<D>, i: usize) -> &'a [S::Cached] {
        self.in_chunk(lists, i / CHUNK, i % CHUNK)
    }

    /// As [`Self::of`] for the `k`-th particle of chunk `c`.
    #[inline]
    pub fn in_chunk<'a>(
        &'a self,
        lists: &NeighbourLists<D>,
        c: usize,
        k: usize,
    ) -> &'a [S::Cached] {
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
            .map(|c| c.capacity() * std::mem::size_of::<S::Cached>())
            .sum::<usize>()
            + self.sums.capacity() * std::mem::size_of::<f64>()
            + self.chunks.capacity() * std::mem::size_of::<Vec<S::Cached>>()
    }
}

/// Entry `e`'s pair kernel for a reader of the cache: rebuilt from the cached entry when
/// `cached` (from [`PairCache::of`] or [`PairCache::in_chunk`]) holds it, otherwise
/// `S::pair` evaluated at `r` with the shapes `si`, `sj`: the same numbers either way.
#[inline(always)]
pub fn cached_or_evaluated<const D: usize, S: SolverShape<D>, K: Kernel<D>>(
    cached: &[S::Cached],
    e: usize,
    rule: PairRule,
    kernel: &K,
    si: &S,
    sj: &S,
    r: &Vector<D>,
) -> PairKernel<D> {
    match cached.get(e) {
        Some(entry) => entry.kernel(r),
        None => S::pair(rule, kernel, si, sj, r),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernel::KernelKind;
    use crate::smoothing::Isotropic;

    /// Separations inside and beyond the support `h`, in every direction, 0 included.
    fn separations<const D: usize>(h: f64) -> Vec<Vector<D>> {
        (0..2000)
            .map(|k| {
                let t = k as f64;
                let radius = 1.2 * h * ((0.37 * t).sin().abs());
                let mut r = Vector::<D>::from_fn(|d, _| (1.3 * t + 2.1 * d as f64).cos());
                let norm = r.norm();
                if norm > 0.0 {
                    r *= radius / norm;
                }
                r
            })
            .chain(std::iter::once(Vector::<D>::zeros()))
            .collect()
    }

    fn isotropic_entry_rebuilds_the_pair_kernel<const D: usize>() {
        let h = 0.3;
        for kind in KernelKind::ALL
            .into_iter()
            .filter(|k| k.dimensions().contains(&D))
        {
            let kernel = kind.build::<D>(h).unwrap();
            for rule in PairRule::ALL {
                for r in separations::<D>(h) {
                    let entry = IsotropicPair::of_pair(rule, &kernel, &Isotropic, &Isotropic, &r);
                    let direct = <Isotropic as SolverShape<D>>::pair(
                        rule, &kernel, &Isotropic, &Isotropic, &r,
                    );
                    let rebuilt = CachedPair::<D>::kernel(&entry, &r);
                    // Bit for bit (`to_bits`, so that a NaN would not pass either).
                    let bits = |pk: &PairKernel<D>| {
                        let mut b = vec![pk.w.to_bits()];
                        b.extend(
                            pk.grad_i
                                .iter()
                                .chain(pk.grad_j.iter())
                                .map(|x| x.to_bits()),
                        );
                        b
                    };
                    assert_eq!(bits(&rebuilt), bits(&direct), "{kind:?} {rule:?} at {r:?}");
                    assert_eq!(entry.w.to_bits(), direct.w.to_bits());
                }
            }
        }
    }

    #[test]
    fn the_isotropic_entry_rebuilds_the_pair_kernel_bit_for_bit() {
        isotropic_entry_rebuilds_the_pair_kernel::<1>();
        isotropic_entry_rebuilds_the_pair_kernel::<2>();
        isotropic_entry_rebuilds_the_pair_kernel::<3>();
    }

    #[test]
    fn the_isotropic_entry_is_smaller_than_the_full_kernel() {
        assert_eq!(std::mem::size_of::<IsotropicPair>(), 16);
        assert_eq!(std::mem::size_of::<PairKernel<2>>(), 40);
    }
}
