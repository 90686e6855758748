//! The uniform cell grid: cells at least as wide as the search reach, sources binned by
//! counting sort (stable, so particles in a cell stay in index order), queries scanning the
//! `3^D` surrounding cells.

use super::{CHUNK, Domain, Neighbour, NeighbourError, NeighbourLists, Prune, Roles, accept};
use crate::math::Vector;
use crate::smoothing::KernelShape;
use rayon::prelude::*;

/// A reusable uniform cell grid over a [`Domain`]. All buffers are kept between searches.
#[derive(Clone, Debug)]
pub struct CellGrid<const D: usize> {
    domain: Domain<D>,
    dims: [usize; D],
    inv_cell: [f64; D],
    /// `cell_start[c]..cell_start[c + 1]` indexes `sorted` for cell `c`.
    cell_start: Vec<u32>,
    /// Source indices sorted by cell (stable).
    sorted: Vec<u32>,
    /// Cell of each source.
    cell_of: Vec<u32>,
}

impl<const D: usize> CellGrid<D> {
    /// An empty grid over `domain`.
    pub fn new(domain: Domain<D>) -> Self {
        Self {
            domain,
            dims: [1; D],
            inv_cell: [0.0; D],
            cell_start: Vec::new(),
            sorted: Vec::new(),
            cell_of: Vec::new(),
        }
    }

    /// The domain.
    pub fn domain(&self) -> &Domain<D> {
        &self.domain
    }

    /// Cells per direction of the last search.
    pub fn dims(&self) -> [usize; D] {
        self.dims
    }

    /// Sources of the last search in cell order (a stable sort by cell).
    pub fn cell_order(&self) -> &[u32] {
        &self.sorted
    }

    /// Heap bytes held.
    pub fn heap_bytes(&self) -> usize {
        (self.cell_start.capacity() + self.sorted.capacity() + self.cell_of.capacity()) * 4
    }

    /// Cell coordinates of `x` (clamped into the grid).
    #[inline]
    fn coords(&self, x: &Vector<D>) -> [usize; D] {
        let mut c = [0usize; D];
        for d in 0..D {
            let f = ((x[d] - self.domain.lo[d]) * self.inv_cell[d]).floor();
            c[d] = if f <= 0.0 {
                0
            } else {
                (f as usize).min(self.dims[d] - 1)
            };
        }
        c
    }

    #[inline]
    fn linear(&self, c: &[usize; D]) -> usize {
        let mut l = 0;
        for d in (0..D).rev() {
            l = l * self.dims[d] + c[d];
        }
        l
    }

    /// Finds, for every particle `i` in `0..x.len()`, the sources `j` with
    /// `|r_ij| < max(a_i, a_j)·h` (see [`Prune`] and [`Roles`]) and writes them to `out`.
    ///
    /// Positions must lie inside the domain in periodic directions (wrap them first); in
    /// the other directions particles outside are clamped into the edge cells, which stays
    /// correct but slows the search if many are far out.
    pub fn search<S: KernelShape<D>>(
        &mut self,
        x: &[Vector<D>],
        shapes: &[S],
        h: f64,
        roles: Roles,
        prune: Prune,
        out: &mut NeighbourLists<D>,
    ) -> Result<(), NeighbourError> {
        assert_eq!(x.len(), shapes.len(), "one shape per particle");
        assert!(roles.n_sources <= x.len() && roles.n_full <= x.len());
        if x.len() > u32::MAX as usize {
            return Err(NeighbourError::TooManyParticles(x.len()));
        }
        let a_max = shapes.iter().map(|s| s.a()).fold(1.0, f64::max);
        let reach = a_max * h;
        if !(reach.is_finite() && reach > 0.0) {
            return Err(NeighbourError::BadReach(reach));
        }
        if let Some(i) = x.iter().position(|p| !p.iter().all(|c| c.is_finite())) {
            return Err(NeighbourError::NonFinitePosition(i));
        }
        for d in 0..D {
            let l = self.domain.length(d);
            if self.domain.periodic[d] && l < 2.0 * reach {
                return Err(NeighbourError::PeriodTooShort {
                    dim: d,
                    length: l,
                    reach,
                });
            }
        }
        self.set_dims(reach);
        self.bin(&x[..roles.n_sources]);

        out.reset(x.len());
        let this = &*self;
        out.chunks
            .par_iter_mut()
            .enumerate()
            .for_each(|(c, chunk)| {
                let start = c * CHUNK;
                let end = (start + CHUNK).min(x.len());
                chunk.offsets.clear();
                chunk.entries.clear();
                chunk.offsets.push(0);
                for i in start..end {
                    this.gather(i, x, shapes, h, roles, prune, &mut chunk.entries);
                    chunk.offsets.push(chunk.entries.len() as u32);
                }
            });
        Ok(())
    }

    /// Bins `x` into cells of width at least `reach` and returns their indices in cell order
    /// (stable): the permutation used to keep particles sorted by cell.
    pub fn order_by_cell(&mut self, x: &[Vector<D>], reach: f64) -> &[u32] {
        self.set_dims(reach);
        self.bin(x);
        &self.sorted
    }

    fn set_dims(&mut self, reach: f64) {
        for d in 0..D {
            let l = self.domain.length(d);
            if self.domain.periodic[d] {
                // An integer number of cells, each at least `reach` wide.
                self.dims[d] = ((l / reach).floor() as usize).max(1);
                self.inv_cell[d] = self.dims[d] as f64 / l;
            } else {
                self.dims[d] = ((l / reach).ceil() as usize).max(1);
                self.inv_cell[d] = 1.0 / reach;
            }
        }
    }

    /// Counting sort of the sources by cell.
    fn bin(&mut self, sources: &[Vector<D>]) {
        let n_cells: usize = self.dims.iter().product();
        let mut cell_of = std::mem::take(&mut self.cell_of);
        let this = &*self;
        sources
            .par_iter()
            .map(|p| this.linear(&this.coords(p)) as u32)
            .collect_into_vec(&mut cell_of);
        self.cell_of = cell_of;
        self.cell_start.clear();
        self.cell_start.resize(n_cells + 1, 0);
        for &c in &self.cell_of {
            self.cell_start[c as usize + 1] += 1;
        }
        for c in 0..n_cells {
            self.cell_start[c + 1] += self.cell_start[c];
        }
        self.sorted.clear();
        self.sorted.resize(sources.len(), 0);
        // Stable fill, using `cell_start[c]` as the cursor of cell `c`; shifted back below.
        for (i, &c) in self.cell_of.iter().enumerate() {
            let slot = &mut self.cell_start[c as usize];
            self.sorted[*slot as usize] = i as u32;
            *slot += 1;
        }
        for c in (1..=n_cells).rev() {
            self.cell_start[c] = self.cell_start[c - 1];
        }
        self.cell_start[0] = 0;
    }

    /// Appends the neighbours of `i` to `out` in the fixed order.
    #[allow(clippy::too_many_arguments)]
    #[inline]
    fn gather<S: KernelShape<D>>(
        &self,
        i: usize,
        x: &[Vector<D>],
        shapes: &[S],
        h: f64,
        roles: Roles,
        prune: Prune,
        out: &mut Vec<Neighbour<D>>,
    ) {
        let xi = x[i];
        let si = &shapes[i];
        let home = self.coords(&xi);
        // Per direction, the distinct neighbouring cell coordinates in increasing offset
        // order; a periodic direction with fewer than three cells must not repeat a cell.
        let mut cand = [[0usize; 3]; D];
        let mut ncand = [0usize; D];
        for d in 0..D {
            let n = self.dims[d];
            let per = self.domain.periodic[d];
            for off in -1i64..=1 {
                if per && ((n == 1 && off != 0) || (n == 2 && off == 1)) {
                    continue;
                }
                let c = home[d] as i64 + off;
                let c = if per {
                    c.rem_euclid(n as i64)
                } else if c < 0 || c >= n as i64 {
                    continue;
                } else {
                    c
                };
                cand[d][ncand[d]] = c as usize;
                ncand[d] += 1;
            }
        }
        let total: usize = ncand.iter().product();
        let mut cell = [0usize; D];
        for k in 0..total {
            // Lexicographic with the last direction slowest.
            let mut rem = k;
            for d in 0..D {
                cell[d] = cand[d][rem % ncand[d]];
                rem /= ncand[d];
            }
            let l = self.linear(&cell);
            let range = self.cell_start[l] as usize..self.cell_start[l + 1] as usize;
            for &j in &self.sorted[range] {
                let j = j as usize;
                if !roles.keeps(i, j) {
                    continue;
                }
                let r = self.domain.min_image(xi - x[j]);
                if accept(&r, si, &shapes[j], h, prune) {
                    out.push(Neighbour { r, j: j as u32 });
                }
            }
        }
    }
}
