//! Verlet lists (Verlet 1967): cell-grid candidates within an enlarged reach `R = need·(1 +
//! skin)`, rebuilt only when a particle may have moved into range, and refined to the exact
//! neighbour lists every step. The candidates hold indices only (4 bytes an entry instead of
//! the 24 of a 2D [`Neighbour`]): the refinement recomputes `r_ij` from the positions anyway.
//!
//! A pair outside `R` at the last build can be within the current need `max a · h` only if
//! `need + |d_i − d_j| > R` for displacements `d` since the build. Two bounds on
//! `|d_i − d_j|` are taken, the smaller deciding: `2 d_max` (`d_max` the largest
//! displacement) and the diagonal of the box that holds every displacement (`d_i − d_j` lies
//! componentwise within the box's extent). The second is what a stream needs: when
//! everything drifts at `U` (the cylinder wake), `2 d_max` grows with `2·1.6 U t` while the
//! box of displacements grows with the spread of the velocities only. Below the bound the
//! candidates are complete and the refined lists equal a fresh search (tested against the
//! brute-force oracle on moving particles). The decision uses maxima and minima, which do
//! not depend on the order of evaluation, and the refined lists keep the candidates' fixed
//! order: results stay independent of the thread count.
//!
//! Every candidate is within `R + bound` of its particle between builds (`bound` the
//! displacement bound above), so a particle farther than that from every periodic face
//! ([`Domain::interior`]) takes `r_ij` as the plain difference: bit for bit the minimum image,
//! without its per-candidate tests. Measured: the refinement of the periodic cylinder wake
//! (D/Δx = 10) 3.3 → 2.1 s of a 13.5 s run, and the neighbour pass of the open dam break of
//! `esph bench` (where every particle is interior) 231 → 168 µs a step.
//!
//! When every shape is nearly round (eSPH's literal stretch, `a − 1 ≈ 1e-5`) the refinement
//! decides each candidate by `|r|²` alone outside the thin shell between the shortest and the
//! longest semi-axis ([`ShellBounds`]), and tests the two shapes only within it: bit for bit
//! the same lists (tested at the shell's edges and against the brute-force oracle on moving
//! particles).

use super::{
    CHUNK, CellGrid, Csr, Domain, Neighbour, NeighbourError, NeighbourLists, Prune, Roles,
    ShellBounds, accept, chunks_heap_bytes,
};
use crate::math::Vector;
use crate::smoothing::{Isotropic, KernelShape};
use rayon::prelude::*;
use std::mem::MaybeUninit;

/// Neighbour search with a skin, reusing candidates across steps.
#[derive(Clone, Debug)]
pub struct VerletSearch<const D: usize> {
    grid: CellGrid<D>,
    /// Candidate indices only: `r_ij` is recomputed from the positions at every refinement.
    candidates: Vec<Csr<u32>>,
    built_at: Vec<Vector<D>>,
    reach: f64,
    skin: f64,
    valid: bool,
    rebuilds: u64,
    partial: Vec<DisplacementBox<D>>,
}

impl<const D: usize> VerletSearch<D> {
    /// A search over `domain` with skin fraction `skin ≥ 0` (0: rebuild every call).
    pub fn new(domain: Domain<D>, skin: f64) -> Self {
        Self {
            grid: CellGrid::new(domain),
            candidates: Vec::new(),
            built_at: Vec::new(),
            reach: 0.0,
            skin: skin.max(0.0),
            valid: false,
            rebuilds: 0,
            partial: Vec::new(),
        }
    }

    /// Forces a rebuild at the next update (particles were reordered, added or removed).
    pub fn invalidate(&mut self) {
        self.valid = false;
    }

    /// Candidate-list builds so far.
    pub fn rebuilds(&self) -> u64 {
        self.rebuilds
    }

    /// The cell grid (for ordering particles by cell).
    pub fn grid_mut(&mut self) -> &mut CellGrid<D> {
        &mut self.grid
    }

    /// Heap bytes held.
    pub fn heap_bytes(&self) -> usize {
        self.grid.heap_bytes()
            + chunks_heap_bytes(&self.candidates)
            + self.built_at.capacity() * std::mem::size_of::<Vector<D>>()
            + self.partial.capacity() * std::mem::size_of::<DisplacementBox<D>>()
    }

    /// Writes to `out` exactly what [`CellGrid::search`] would, rebuilding the candidates
    /// first if they may be incomplete. Returns whether it rebuilt.
    pub fn update<S: KernelShape<D>>(
        &mut self,
        x: &[Vector<D>],
        shapes: &[S],
        h: f64,
        roles: Roles,
        prune: Prune,
        out: &mut NeighbourLists<D>,
    ) -> Result<bool, NeighbourError> {
        // The reach from the largest long semi-axis, and the smallest short one for the shell
        // below, in one pass.
        let (a_max, b_min) = shapes.iter().fold((1.0, f64::INFINITY), |(a, b), s| {
            (f64::max(a, s.a()), f64::min(b, s.b()))
        });
        let need = a_max * h;
        let domain = *self.grid.domain();
        let mut bound = if self.valid {
            self.relative_displacement_bound(&domain, x)
        } else {
            f64::INFINITY
        };
        let rebuild = !self.valid || self.built_at.len() != x.len() || need + bound > self.reach;
        if rebuild {
            bound = 0.0;
            let mut reach = need * (1.0 + self.skin);
            // Keep the minimum image unambiguous: the skin may not push past half a period.
            for d in 0..D {
                if domain.periodic[d] {
                    reach = reach.min(0.5 * domain.length(d)).max(need);
                }
            }
            let iso = vec![Isotropic; x.len()];
            self.grid
                .search_into(x, &iso, reach, roles, Prune::Ball, &mut self.candidates)?;
            self.built_at.clear();
            self.built_at.extend_from_slice(x);
            self.reach = reach;
            self.valid = true;
            self.rebuilds += 1;
        }
        out.reset(x.len());
        let candidates = &self.candidates;
        // Every candidate is now closer than `R + bound` (`|r| < R` at the build, and
        // `|d_i − d_j| ≤ bound` since; 1 % more for the bound's own rounding): a particle
        // farther than that from the periodic faces sees every candidate unwrapped, so its
        // `r_ij` is the plain difference, bit for bit what the minimum image gives.
        let margin = 1.01 * (self.reach + bound);
        // Nearly round shapes (eSPH's literal stretch): decided by `|r|²` outside the thin
        // shell between the shortest and the longest semi-axis, bit for bit `accept`.
        let shell = ShellBounds::thin(b_min * h, need);
        out.chunks
            .par_iter_mut()
            .enumerate()
            .for_each(|(c, chunk)| {
                let cand = &candidates[c];
                chunk.offsets.clear();
                chunk.entries.clear();
                chunk.offsets.push(0);
                let start = c * CHUNK;
                for k in 0..cand.offsets.len() - 1 {
                    let i = start + k;
                    let (xi, si) = (x[i], &shapes[i]);
                    let list = cand.of(k);
                    chunk.entries.reserve(list.len());
                    let spare = &mut chunk.entries.spare_capacity_mut()[..list.len()];
                    let plain = |r| r;
                    let image = |r| domain.min_image(r);
                    let exact = |r: &Vector<D>, sj: &S| accept(r, si, sj, h, prune);
                    let n = match (domain.interior(&xi, margin), shell) {
                        (true, None) => refine(list, x, xi, shapes, plain, exact, spare),
                        (false, None) => refine(list, x, xi, shapes, image, exact, spare),
                        (interior, Some(shell)) => {
                            let bounded = |r: &Vector<D>, sj: &S| {
                                shell
                                    .decided(r)
                                    .unwrap_or_else(|| accept(r, si, sj, h, prune))
                            };
                            if interior {
                                refine(list, x, xi, shapes, plain, bounded, spare)
                            } else {
                                refine(list, x, xi, shapes, image, bounded, spare)
                            }
                        }
                    };
                    // SAFETY: `refine` wrote slots `0..n` of the spare capacity
                    // (`n ≤ list.len() ≤ spare.len()` after the `reserve`).
                    unsafe { chunk.entries.set_len(chunk.entries.len() + n) };
                    chunk.offsets.push(chunk.entries.len() as u32);
                }
            });
        Ok(rebuild)
    }

    /// A bound on `|d_i − d_j|` over all pairs since the last build (minimum-image
    /// displacements): the smaller of `2 max |d|` and the diagonal of the displacements'
    /// bounding box, per chunk then reduced.
    fn relative_displacement_bound(&mut self, domain: &Domain<D>, x: &[Vector<D>]) -> f64 {
        if self.built_at.len() != x.len() {
            return f64::INFINITY;
        }
        let built = &self.built_at;
        x.par_chunks(CHUNK * 8)
            .enumerate()
            .map(|(c, xs)| {
                let mut b = DisplacementBox::<D>::empty();
                for (k, p) in xs.iter().enumerate() {
                    b.add(&domain.min_image(p - built[c * CHUNK * 8 + k]));
                }
                b
            })
            .collect_into_vec(&mut self.partial);
        let b = self
            .partial
            .iter()
            .fold(DisplacementBox::<D>::empty(), |a, b| a.merge(b));
        (2.0 * b.max_norm).min((b.hi - b.lo).norm())
    }
}

/// Writes particle `i`'s candidates `list` as [`Neighbour`]s into `spare`, `r_ij =
/// image(x_i − x_j)`, advancing past those `keep` accepts; returns how many were kept (the
/// kept ones first, in candidate order). Written branch-free: every candidate is written, and
/// the next one overwrites it if it was not kept.
#[inline(always)]
fn refine<const D: usize, S: KernelShape<D>>(
    list: &[u32],
    x: &[Vector<D>],
    xi: Vector<D>,
    shapes: &[S],
    image: impl Fn(Vector<D>) -> Vector<D>,
    keep: impl Fn(&Vector<D>, &S) -> bool,
    spare: &mut [MaybeUninit<Neighbour<D>>],
) -> usize {
    let mut n = 0;
    for &j in list {
        let r = image(xi - x[j as usize]);
        spare[n].write(Neighbour { r, j });
        n += keep(&r, &shapes[j as usize]) as usize;
    }
    n
}

/// The bounding box and the largest norm of a set of displacements.
#[derive(Clone, Copy, Debug)]
struct DisplacementBox<const D: usize> {
    lo: Vector<D>,
    hi: Vector<D>,
    max_norm: f64,
}

impl<const D: usize> DisplacementBox<D> {
    fn empty() -> Self {
        Self {
            lo: Vector::<D>::repeat(f64::INFINITY),
            hi: Vector::<D>::repeat(f64::NEG_INFINITY),
            max_norm: 0.0,
        }
    }

    #[inline]
    fn add(&mut self, d: &Vector<D>) {
        self.lo = self.lo.inf(d);
        self.hi = self.hi.sup(d);
        self.max_norm = self.max_norm.max(d.norm());
    }

    fn merge(self, o: &Self) -> Self {
        Self {
            lo: self.lo.inf(&o.lo),
            hi: self.hi.sup(&o.hi),
            max_norm: self.max_norm.max(o.max_norm),
        }
    }
}
