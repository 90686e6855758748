//! Neighbour search: a uniform cell grid with counting sort by cell, periodic aware, and the
//! brute-force oracle it is tested against.
//!
//! A pair `(i, j)` is a neighbour when `|r_ij| < max(a_i, a_j)·h` (the ball that contains both
//! kernel supports; for eSPH `a ≤ a_max`), with `r_ij = x_i − x_j` taken as the minimum image
//! in periodic directions. [`Prune::Support`] keeps only pairs that lie inside at least one
//! of the two actual kernel supports (`q_i < h` or `q_j < h`), which is exact for every pair
//! rule whose kernels vanish outside both supports (`own`, `average`, `per_term`);
//! [`Prune::SupportOrRound`] adds the pairs within the round radius `h`, for a method that
//! also evaluates a round kernel.
//!
//! Lists are stored in CSR form per fixed-size chunk of query particles ([`CHUNK`]): each
//! chunk is filled by one rayon task (gather style: a task writes only its own chunk, no
//! atomics), and within a particle the neighbours come in a fixed order (stencil cells in
//! lexicographic order, particles in a cell by index). The lists are therefore identical for
//! any thread count, and every sum taken over them in list order is bit-reproducible.
//!
//! [`VerletSearch`] keeps cell-grid candidates within a skin and rebuilds them only when a
//! particle may have moved into range; every step it refines them to exactly the lists a
//! fresh search gives.
//!
//! Entry points: [`Domain`], [`Roles`], [`CellGrid::search`], [`VerletSearch::update`],
//! [`NeighbourLists`], [`brute_force`].

mod brute;
mod grid;
mod verlet;

pub use brute::brute_force;
pub use grid::CellGrid;
pub use verlet::VerletSearch;

use crate::math::Vector;
use rayon::prelude::*;
use std::fmt;

/// Query particles per chunk of the neighbour lists (and per task of every solver pass).
pub const CHUNK: usize = 128;

/// The simulation box: `[lo, hi)` in each direction, optionally periodic.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Domain<const D: usize> {
    /// Lower corner.
    pub lo: Vector<D>,
    /// Upper corner.
    pub hi: Vector<D>,
    /// Periodic directions.
    pub periodic: [bool; D],
}

impl<const D: usize> Domain<D> {
    /// A box, not periodic.
    pub fn new(lo: Vector<D>, hi: Vector<D>) -> Self {
        Self {
            lo,
            hi,
            periodic: [false; D],
        }
    }

    /// The same box with the given periodic directions.
    pub fn with_periodic(mut self, periodic: [bool; D]) -> Self {
        self.periodic = periodic;
        self
    }

    /// Edge length in direction `d`.
    #[inline]
    pub fn length(&self, d: usize) -> f64 {
        self.hi[d] - self.lo[d]
    }

    /// The minimum image of a difference vector whose components are below one box length
    /// (true for two positions inside the box).
    #[inline]
    pub fn min_image(&self, mut r: Vector<D>) -> Vector<D> {
        for d in 0..D {
            if self.periodic[d] {
                let l = self.length(d);
                if r[d] > 0.5 * l {
                    r[d] -= l;
                } else if r[d] < -0.5 * l {
                    r[d] += l;
                }
            }
        }
        r
    }

    /// Whether `x` lies farther than `margin` from every periodic face. A point `y` closer
    /// to such an `x` than `margin` (true separation) then sits in the box unwrapped, and
    /// `x − y` is its own minimum image: [`Self::min_image`] of it changes nothing.
    #[inline]
    pub fn interior(&self, x: &Vector<D>, margin: f64) -> bool {
        (0..D).all(|d| {
            !self.periodic[d] || (x[d] - self.lo[d] > margin && self.hi[d] - x[d] > margin)
        })
    }

    /// Wraps a position into `[lo, hi)` in the periodic directions.
    #[inline]
    pub fn wrap(&self, mut x: Vector<D>) -> Vector<D> {
        for d in 0..D {
            if self.periodic[d] {
                let l = self.length(d);
                if x[d] >= self.hi[d] || x[d] < self.lo[d] {
                    x[d] -= l * ((x[d] - self.lo[d]) / l).floor();
                    if x[d] >= self.hi[d] {
                        x[d] = self.lo[d];
                    }
                }
            }
        }
        x
    }

    /// Whether `x` lies inside the box in the non-periodic directions.
    #[inline]
    pub fn contains(&self, x: &Vector<D>) -> bool {
        (0..D).all(|d| self.periodic[d] || (x[d] >= self.lo[d] && x[d] < self.hi[d]))
    }
}

/// Which particles see which: particles `[0, n_sources)` can be neighbours; queries
/// `[0, n_full)` see every source, queries `[n_full, len)` see only sources `[0, n_full)`
/// (walls and probes need only their fluid neighbours).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Roles {
    /// Particles that can appear in lists.
    pub n_sources: usize,
    /// Queries that see all sources.
    pub n_full: usize,
}

impl Roles {
    /// Every particle sees every other.
    pub fn all(n: usize) -> Self {
        Self {
            n_sources: n,
            n_full: n,
        }
    }

    /// Whether query `i` keeps source `j`.
    #[inline]
    pub fn keeps(&self, i: usize, j: usize) -> bool {
        i != j && (i < self.n_full || j < self.n_full)
    }
}

/// Which pairs to keep.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Prune {
    /// `|r| < max(a_i, a_j)·h`.
    Ball,
    /// `|r| < max(a_i, a_j)·h` and (`q_i(r) < h` or `q_j(r) < h`).
    Support,
    /// `|r| < max(a_i, a_j)·h` and (`q_i(r) < h` or `q_j(r) < h` or `|r| < h`): the pairs
    /// of [`Prune::Support`] and of the round kernel of radius `h` (eSPH's `isotropic`
    /// viscosity mode evaluates it, and it reaches pairs across the axes, `b·h < |r| < h`,
    /// that lie outside both stretched supports).
    SupportOrRound,
}

/// One neighbour of a query particle `i`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Neighbour<const D: usize> {
    /// `r_ij = x_i − x_j` (minimum image).
    pub r: Vector<D>,
    /// Index `j`.
    pub j: u32,
}

/// What a list stores per neighbour: the whole [`Neighbour`] (the lists the passes read), or
/// only its index `j` (the Verlet candidates, whose `r_ij` is recomputed every step anyway).
pub trait Entry<const D: usize>: Copy + Send + Sync {
    /// The entry of neighbour `j` at `r = x_i − x_j`.
    fn new(r: Vector<D>, j: u32) -> Self;
}

impl<const D: usize> Entry<D> for Neighbour<D> {
    #[inline]
    fn new(r: Vector<D>, j: u32) -> Self {
        Neighbour { r, j }
    }
}

impl<const D: usize> Entry<D> for u32 {
    #[inline]
    fn new(_r: Vector<D>, j: u32) -> Self {
        j
    }
}

/// CSR lists of one chunk of query particles, with entries `E`.
#[derive(Clone, Debug)]
pub struct Csr<E> {
    /// `offsets[k]..offsets[k + 1]` indexes `entries` for the chunk's `k`-th particle.
    pub offsets: Vec<u32>,
    /// The neighbours, particle after particle.
    pub entries: Vec<E>,
}

impl<E> Default for Csr<E> {
    fn default() -> Self {
        Self {
            offsets: Vec::new(),
            entries: Vec::new(),
        }
    }
}

impl<E> Csr<E> {
    /// The neighbours of the chunk's `k`-th particle.
    #[inline]
    pub fn of(&self, k: usize) -> &[E] {
        &self.entries[self.offsets[k] as usize..self.offsets[k + 1] as usize]
    }

    /// Heap bytes held.
    pub fn heap_bytes(&self) -> usize {
        self.offsets.capacity() * 4 + self.entries.capacity() * std::mem::size_of::<E>()
    }
}

/// Heap bytes held by a list of chunks (the chunks' own buffers and the list's).
pub(crate) fn chunks_heap_bytes<E>(chunks: &Vec<Csr<E>>) -> usize {
    chunks.iter().map(Csr::heap_bytes).sum::<usize>()
        + chunks.capacity() * std::mem::size_of::<Csr<E>>()
}

/// CSR lists of one chunk of query particles, with their `r_ij`.
pub type ChunkLists<const D: usize> = Csr<Neighbour<D>>;

/// Neighbour lists of every query particle, in chunks of [`CHUNK`].
#[derive(Clone, Debug, Default)]
pub struct NeighbourLists<const D: usize> {
    /// One CSR block per chunk of [`CHUNK`] query particles.
    pub chunks: Vec<ChunkLists<D>>,
    n: usize,
}

impl<const D: usize> NeighbourLists<D> {
    /// Number of query particles.
    pub fn len(&self) -> usize {
        self.n
    }

    /// Whether there are no query particles.
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// The neighbours of particle `i`.
    #[inline]
    pub fn of(&self, i: usize) -> &[Neighbour<D>] {
        self.chunks[i / CHUNK].of(i % CHUNK)
    }

    /// Total number of neighbours of particles `range`.
    pub fn pairs_in(&self, range: std::ops::Range<usize>) -> usize {
        range.map(|i| self.of(i).len()).sum()
    }

    /// Heap bytes held.
    pub fn heap_bytes(&self) -> usize {
        chunks_heap_bytes(&self.chunks)
    }

    /// `out[i] = f(i, neighbours of i)` for the first `out.len()` query particles, a rayon
    /// task per chunk writing only its own chunk (gather style: the result does not depend on
    /// the thread count).
    pub fn map_into<T: Send>(&self, out: &mut [T], f: impl Fn(usize, &[Neighbour<D>]) -> T + Sync) {
        out.par_chunks_mut(CHUNK)
            .zip(self.chunks.par_iter())
            .enumerate()
            .for_each(|(c, (out_c, chunk))| {
                for (kk, o) in out_c.iter_mut().enumerate() {
                    *o = f(c * CHUNK + kk, chunk.of(kk));
                }
            });
    }

    /// Prepares `n` query particles worth of (cleared) chunks, keeping buffers.
    pub(crate) fn reset(&mut self, n: usize) {
        self.n = n;
        self.chunks
            .resize_with(n.div_ceil(CHUNK), ChunkLists::default);
    }
}

/// Why a search cannot run.
#[derive(Clone, Debug, PartialEq)]
pub enum NeighbourError {
    /// A periodic direction shorter than twice the reach: the minimum image is ambiguous.
    PeriodTooShort {
        /// Direction.
        dim: usize,
        /// Box length.
        length: f64,
        /// Search reach `max a · h`.
        reach: f64,
    },
    /// The reach is not finite and positive.
    BadReach(f64),
    /// A position is not finite.
    NonFinitePosition(usize),
    /// More particles than `u32` indices.
    TooManyParticles(usize),
}

impl fmt::Display for NeighbourError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            NeighbourError::PeriodTooShort { dim, length, reach } => write!(
                f,
                "periodic direction {dim} has length {length} < 2 × reach {reach}"
            ),
            NeighbourError::BadReach(r) => write!(f, "search reach {r} is not finite and > 0"),
            NeighbourError::NonFinitePosition(i) => {
                write!(f, "particle {i} has a non-finite position")
            }
            NeighbourError::TooManyParticles(n) => write!(f, "{n} particles exceed u32 indices"),
        }
    }
}

impl std::error::Error for NeighbourError {}

/// The shell outside which [`accept`] needs no shape: a pair closer than the smallest short
/// semi-axis `b_min·h` of all shapes is kept, one at or beyond the search reach
/// `need = max(1, a_max)·h` is dropped, whatever the two shapes and the [`Prune`] rule.
///
/// Inside `b_min·h` the pair lies inside the short-axis ball of every shape, so `q_i < h`
/// (`q² = rᵀMr ≤ |r|²/b_i²`) and the ball test `|r| < max(a_i, a_j)·h` holds (`b ≤ a`); the
/// core is shrunk by 1e-9 (relative) so that the rounding of `q²` (a few ulp, ≤ 1e-14 for
/// `a/b ≤ 10`) cannot turn it. At or beyond `need` the ball test fails exactly: `max(a_i,
/// a_j)·h ≤ need` in floating point too (rounding is monotone). So the refinement decides by
/// `|r|²` alone outside the shell ([`ShellBounds::decided`]) and calls [`accept`] only
/// within it: bit for bit the same lists. It pays where the shell is thin (eSPH's literal
/// stretch, `a − 1 ≈ 1e-5`, where almost no candidate lies in it and the branch is
/// predictable), so [`ShellBounds::thin`] returns it only when `1 < need/(b_min·h) ≤`
/// [`ShellBounds::MAX_RATIO`] (round shapes give `need = b_min·h = h`, and their [`accept`]
/// is the ball test already).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct ShellBounds {
    /// The middle of the shell in `|r|²`: between `(b_min·h)²·(1 − 1e-9)` (below it, kept)
    /// and `need²` (at or above it, dropped).
    mid2: f64,
    /// Half the shell's width in `|r|²`, widened by 0.1 % so that the rounding of
    /// `|r|² − mid2` (an ulp of `|r|²`, where the width is at least 1e-9 of it) cannot put a
    /// pair of the shell outside it.
    half2: f64,
}

impl ShellBounds {
    /// The widest shell, as the ratio of its radii, for which the bounds are used: a shell
    /// holding a few per cent of the candidates keeps the branch into [`accept`] predictable.
    pub(crate) const MAX_RATIO: f64 = 1.05;

    /// The bounds between the smallest short semi-axis `inner = b_min·h` and the search
    /// reach `need`, when that shell is neither empty nor wider than [`Self::MAX_RATIO`];
    /// `None` otherwise.
    pub(crate) fn thin(inner: f64, need: f64) -> Option<Self> {
        (inner > 0.0 && need > inner && need <= Self::MAX_RATIO * inner).then(|| {
            let (core2, outer2) = (inner * inner * (1.0 - 1e-9), need * need);
            Self {
                mid2: 0.5 * (core2 + outer2),
                half2: 0.5 * (outer2 - core2) * 1.001,
            }
        })
    }

    /// Whether a pair at `r` is kept, where `|r|²` decides it (outside the shell); `None`
    /// within the shell, where [`accept`] must look at the shapes.
    #[inline(always)]
    pub(crate) fn decided<const D: usize>(&self, r: &Vector<D>) -> Option<bool> {
        // One comparison: `core | outside` as two would be compiled to two branches, the
        // first as unpredictable as the pair's fate.
        let r2 = r.norm_squared();
        ((r2 - self.mid2).abs() > self.half2).then_some(r2 < self.mid2)
    }
}

/// Whether a pair at `r` is kept, given the two shapes (shared by the grid and the oracle).
/// Always inlined: with a plain `#[inline]` the compiler kept ASPH's instantiation out of
/// line, a call per candidate of the refinement (its neighbour pass 11 % slower on the
/// bench, measured against the force pass in alternating runs).
#[inline(always)]
pub(crate) fn accept<const D: usize, S: crate::smoothing::KernelShape<D>>(
    r: &Vector<D>,
    si: &S,
    sj: &S,
    h: f64,
    prune: Prune,
) -> bool {
    // Evaluated without short-circuit branches: in a disordered flow the outcome is
    // unpredictable and a mispredicted branch costs more than the arithmetic.
    let reach = si.a().max(sj.a()) * h;
    let ball = r.norm_squared() < reach * reach;
    match prune {
        Prune::Ball => ball,
        Prune::Support => {
            let h2 = h * h;
            ball & ((si.q2(r) < h2) | (sj.q2(r) < h2))
        }
        Prune::SupportOrRound => {
            let h2 = h * h;
            ball & ((si.q2(r) < h2) | (sj.q2(r) < h2) | (r.norm_squared() < h2))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::SplitMix64;
    use crate::smoothing::{Ellipsoid, Isotropic, KernelShape};

    /// Shapes with `a = 1 + (k mod 10)/10·(a_max − 1)` (every tenth exactly round), their
    /// axes turning by 0.7 rad from one to the next.
    fn shapes(n: usize, a_max: f64) -> Vec<Ellipsoid<2>> {
        (0..n)
            .map(|k| {
                let a = 1.0 + (k % 10) as f64 / 10.0 * (a_max - 1.0);
                let angle = 0.7 * k as f64;
                Ellipsoid::from_axes(a, &Vector::<2>::new(angle.cos(), angle.sin()))
            })
            .collect()
    }

    /// The search reach `max(1, a_max)·h`, as `VerletSearch::update` takes it.
    fn reach<S: KernelShape<2>>(s: &[S], h: f64) -> f64 {
        s.iter().map(|s| s.a()).fold(1.0, f64::max) * h
    }

    /// The smallest short semi-axis factor.
    fn short<S: KernelShape<2>>(s: &[S]) -> f64 {
        s.iter().map(|s| s.b()).fold(f64::INFINITY, f64::min)
    }

    #[test]
    fn shell_bounds_decide_as_accept_does_at_the_boundaries() {
        // Pairs at the radii where a wrong bound would flip a decision: the core's edge
        // b_min·h, the round support h, each shape's axes, and the reach, each scaled by
        // 1 ± 1e-12 and 1 ± 1e-9; every rule, many directions and shape pairs.
        let mut g = SplitMix64::new(3);
        let h = 0.05;
        for a_max in [1.0 + 1e-5, 1.02] {
            let s = shapes(400, a_max);
            let (need, b_min) = (reach(&s, h), short(&s));
            let shell = ShellBounds::thin(b_min * h, need).expect("a thin shell");
            let (mut kept, mut dropped) = (0, 0);
            for k in 0..4000 {
                let (ki, kj) = (k % 400, (k * 7 + 1) % 400);
                let (si, sj) = (&s[ki], &s[kj]);
                // A random direction, and each shape's long and short axis (`shapes` turns
                // them by 0.7 rad a shape), where `q` meets `|r|/a` and `|r|/b`.
                let (ai, aj) = (0.7 * ki as f64, 0.7 * kj as f64);
                let quarter = std::f64::consts::FRAC_PI_2;
                let random = g.range(0.0, std::f64::consts::TAU);
                for theta in [random, ai, aj, ai + quarter, aj + quarter] {
                    let unit = Vector::<2>::new(theta.cos(), theta.sin());
                    for radius in [b_min, si.b(), sj.b(), 1.0, si.a(), sj.a(), need / h] {
                        for f in [1.0 - 1e-9, 1.0 - 1e-12, 1.0, 1.0 + 1e-12, 1.0 + 1e-9] {
                            let r = unit * (radius * h * f);
                            for prune in [Prune::Ball, Prune::Support, Prune::SupportOrRound] {
                                let exact = accept(&r, si, sj, h, prune);
                                let bounded = shell
                                    .decided(&r)
                                    .unwrap_or_else(|| accept(&r, si, sj, h, prune));
                                assert_eq!(bounded, exact, "{r:?}");
                                if exact {
                                    kept += 1;
                                } else {
                                    dropped += 1;
                                }
                            }
                        }
                    }
                }
            }
            assert!(
                kept > 50_000 && dropped > 50_000,
                "{kept} kept, {dropped} dropped"
            );
        }
    }

    #[test]
    fn shell_bounds_only_for_thin_shells_of_shapes_not_round() {
        let h = 0.1;
        let thin = |s: &[Ellipsoid<2>]| ShellBounds::thin(short(s) * h, reach(s, h));
        assert!(thin(&shapes(100, 1.0 + 1e-5)).is_some());
        // a/b = a² in 2D: a = 1.1 makes the shell 21 % wide.
        assert!(thin(&shapes(100, 1.1)).is_none());
        // Round shapes: the shell is empty.
        assert!(thin(&[Ellipsoid::<2>::isotropic(); 10]).is_none());
        let iso = [Isotropic; 10];
        assert!(ShellBounds::thin(short(&iso) * h, reach(&iso, h)).is_none());
    }
}
