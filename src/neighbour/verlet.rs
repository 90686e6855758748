//! Verlet lists (Verlet 1967): cell-grid candidates within an enlarged reach `R = need·(1 +
//! skin)`, rebuilt only when a particle may have moved into range, and refined to the exact
//! neighbour lists every step. The candidates hold indices only (4 bytes an entry instead of
//! the 24 of a 2D [`Neighbour`]): the refinement recomputes `r_ij` from the positions anyway.
//!
//! A pair outside `R` at the last build can be within the current need `max a · h` only if
//! `need + 2 d_max > R`, with `d_max` the largest displacement since the build; below that
//! the candidates are complete and the refined lists equal a fresh search (tested against
//! the brute-force oracle on moving particles). The decision uses a maximum, which does not
//! depend on the order of evaluation, and the refined lists keep the candidates' fixed order:
//! results stay independent of the thread count.

use super::{
    CHUNK, CellGrid, Csr, Domain, Neighbour, NeighbourError, NeighbourLists, Prune, Roles, accept,
    chunks_heap_bytes,
};
use crate::math::Vector;
use crate::smoothing::{Isotropic, KernelShape};
use rayon::prelude::*;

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
    partial_max: Vec<f64>,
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
            partial_max: Vec::new(),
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
            + self.partial_max.capacity() * 8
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
        let need = shapes.iter().map(|s| s.a()).fold(1.0, f64::max) * h;
        let domain = *self.grid.domain();
        let rebuild = !self.valid
            || self.built_at.len() != x.len()
            || need + 2.0 * self.max_displacement(&domain, x) > self.reach;
        if rebuild {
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
                    let spare = chunk.entries.spare_capacity_mut();
                    let mut n = 0;
                    for &j in list {
                        let r = domain.min_image(xi - x[j as usize]);
                        spare[n].write(Neighbour { r, j });
                        n += accept(&r, si, &shapes[j as usize], h, prune) as usize;
                    }
                    // SAFETY: slots `0..n` of the spare capacity were written above
                    // (`n ≤ list.len() ≤ spare.len()` after the `reserve`).
                    unsafe { chunk.entries.set_len(chunk.entries.len() + n) };
                    chunk.offsets.push(chunk.entries.len() as u32);
                }
            });
        Ok(rebuild)
    }

    /// Largest displacement since the last build (minimum image), per chunk then reduced.
    fn max_displacement(&mut self, domain: &Domain<D>, x: &[Vector<D>]) -> f64 {
        if self.built_at.len() != x.len() {
            return f64::INFINITY;
        }
        let built = &self.built_at;
        x.par_chunks(CHUNK * 8)
            .enumerate()
            .map(|(c, xs)| {
                xs.iter()
                    .enumerate()
                    .map(|(k, p)| domain.min_image(p - built[c * CHUNK * 8 + k]).norm())
                    .fold(0.0, f64::max)
            })
            .collect_into_vec(&mut self.partial_max);
        self.partial_max.iter().copied().fold(0.0, f64::max)
    }
}
