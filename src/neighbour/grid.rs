//! The uniform cell grid: cells at least as wide as the search reach, sources binned by a
//! stable counting sort (particles in a cell stay in index order), queries scanning the
//! surrounding cells (`±SPAN` cells of width `reach/SPAN`) as contiguous runs along the first
//! direction.
//!
//! Sources that every query sees (`[0, n_full)`, the fluid) and sources only full queries see
//! (`[n_full, n_sources)`, the walls) are binned separately, so a wall or probe query scans
//! fluid candidates only. Positions are copied in cell order, so candidate reads are
//! sequential.

use super::{CHUNK, Csr, Domain, Entry, NeighbourError, NeighbourLists, Prune, Roles, accept};
use crate::math::Vector;
use crate::smoothing::KernelShape;
use rayon::prelude::*;
use std::ops::Range;

/// Below this many elements a per-particle sweep runs on one thread (less than a task's
/// scheduling cost to split).
const PAR_MIN: usize = 8192;

/// Cells per search reach: cells of width `reach / SPAN`, scanned `±SPAN` cells around the
/// query. `SPAN = 2` scans `6.25 reach²` instead of `9 reach²` (30 % fewer candidates) but
/// measured 35 % slower on the 2D dam-break bench (more cell-range look-ups for ~1 particle
/// per cell), so reach-wide cells are used.
const SPAN: usize = 1;
const STENCIL: usize = 2 * SPAN + 1;

/// Cell geometry of one search.
#[derive(Clone, Copy, Debug)]
struct Geometry<const D: usize> {
    domain: Domain<D>,
    /// Lower corner of cell 0.
    origin: Vector<D>,
    dims: [usize; D],
    inv_cell: [f64; D],
}

impl<const D: usize> Geometry<D> {
    /// Cells over the whole domain.
    fn new(domain: Domain<D>, reach: f64) -> Self {
        Self::covering(domain, reach, &domain.lo, &domain.hi)
    }

    /// Cells of width `reach` over `[lo, hi]` in the open directions (the sources' bounding
    /// box, so that a large, mostly empty domain costs nothing), over the full period in the
    /// periodic ones.
    fn covering(domain: Domain<D>, reach: f64, lo: &Vector<D>, hi: &Vector<D>) -> Self {
        let mut dims = [1; D];
        let mut inv_cell = [0.0; D];
        let mut origin = domain.lo;
        for d in 0..D {
            if domain.periodic[d] {
                let l = domain.length(d);
                // An integer number of cells, each at least `reach` wide.
                dims[d] = ((l / reach).floor() as usize).max(1);
                inv_cell[d] = dims[d] as f64 / l;
            } else {
                origin[d] = lo[d];
                let l = (hi[d] - lo[d]).max(0.0);
                dims[d] = ((l / reach).floor() as usize + 1).max(1);
                inv_cell[d] = 1.0 / reach;
            }
        }
        Self {
            domain,
            origin,
            dims,
            inv_cell,
        }
    }

    fn n_cells(&self) -> usize {
        self.dims.iter().product()
    }

    /// Cell coordinates of `x` (clamped into the grid).
    #[inline]
    fn coords(&self, x: &Vector<D>) -> [usize; D] {
        let mut c = [0usize; D];
        for d in 0..D {
            // Truncation equals floor for f > 0 (and avoids a libm call).
            let f = (x[d] - self.origin[d]) * self.inv_cell[d];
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
}

/// One set of sources sorted by cell.
#[derive(Clone, Debug, Default)]
struct Bins<const D: usize> {
    /// `cell_start[c]..cell_start[c + 1]` indexes `sorted` and `xs` for cell `c`.
    cell_start: Vec<u32>,
    /// Source indices (global) sorted by cell, stable.
    sorted: Vec<u32>,
    /// Positions in `sorted` order.
    xs: Vec<Vector<D>>,
    /// Cell of each source.
    cell_of: Vec<u32>,
    /// Fill cursor per cell.
    cursor: Vec<u32>,
}

impl<const D: usize> Bins<D> {
    /// Counting sort of `x[range]` by cell.
    fn fill(&mut self, geo: &Geometry<D>, x: &[Vector<D>], range: Range<usize>) {
        let n_cells = geo.n_cells();
        x[range.clone()]
            .par_iter()
            .with_min_len(PAR_MIN)
            .map(|p| geo.linear(&geo.coords(p)) as u32)
            .collect_into_vec(&mut self.cell_of);
        self.cell_start.clear();
        self.cell_start.resize(n_cells + 1, 0);
        for &c in &self.cell_of {
            self.cell_start[c as usize] += 1;
        }
        // Exclusive scan with the running sum in a register (no store-to-load chain).
        let mut acc = 0u32;
        for s in self.cell_start.iter_mut() {
            let n = *s;
            *s = acc;
            acc += n;
        }
        self.cursor.clear();
        self.cursor.extend_from_slice(&self.cell_start[..n_cells]);
        self.sorted.clear();
        self.sorted.resize(range.len(), 0);
        for (k, &c) in self.cell_of.iter().enumerate() {
            let slot = &mut self.cursor[c as usize];
            self.sorted[*slot as usize] = (range.start + k) as u32;
            *slot += 1;
        }
        self.sorted
            .par_iter()
            .with_min_len(PAR_MIN)
            .map(|&j| x[j as usize])
            .collect_into_vec(&mut self.xs);
    }

    fn heap_bytes(&self) -> usize {
        (self.cell_start.capacity()
            + self.sorted.capacity()
            + self.cell_of.capacity()
            + self.cursor.capacity())
            * 4
            + self.xs.capacity() * std::mem::size_of::<Vector<D>>()
    }
}

/// The componentwise bounds of `x` (an inverted box if empty).
fn bounding_box<const D: usize>(x: &[Vector<D>]) -> (Vector<D>, Vector<D>) {
    let mut lo = Vector::<D>::repeat(f64::INFINITY);
    let mut hi = Vector::<D>::repeat(f64::NEG_INFINITY);
    for p in x {
        lo = lo.inf(p);
        hi = hi.sup(p);
    }
    if x.is_empty() {
        (Vector::<D>::zeros(), Vector::<D>::zeros())
    } else {
        (lo, hi)
    }
}

/// A reusable uniform cell grid over a [`Domain`]. All buffers are kept between searches.
#[derive(Clone, Debug)]
pub struct CellGrid<const D: usize> {
    geo: Geometry<D>,
    /// Sources seen by every query.
    full: Bins<D>,
    /// Sources seen by full queries only.
    rest: Bins<D>,
}

impl<const D: usize> CellGrid<D> {
    /// An empty grid over `domain`.
    pub fn new(domain: Domain<D>) -> Self {
        Self {
            geo: Geometry::new(domain, domain.length(0).max(f64::MIN_POSITIVE)),
            full: Bins::default(),
            rest: Bins::default(),
        }
    }

    /// The domain.
    pub fn domain(&self) -> &Domain<D> {
        &self.geo.domain
    }

    /// Cells per direction of the last search.
    pub fn dims(&self) -> [usize; D] {
        self.geo.dims
    }

    /// Heap bytes held.
    pub fn heap_bytes(&self) -> usize {
        self.full.heap_bytes() + self.rest.heap_bytes()
    }

    /// Bins `x` into cells of width at least `reach` and returns their indices in cell order
    /// (stable): the permutation used to keep particles sorted by cell.
    pub fn order_by_cell(&mut self, x: &[Vector<D>], reach: f64) -> &[u32] {
        self.geo = Geometry::new(self.geo.domain, reach);
        self.full.fill(&self.geo, x, 0..x.len());
        &self.full.sorted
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
        out.reset(x.len());
        self.search_into(x, shapes, h, roles, prune, &mut out.chunks)
    }

    /// [`CellGrid::search`] into chunks of any [`Entry`] (the Verlet candidates keep only
    /// the indices), resized to the query count: the same pairs in the same order.
    pub(crate) fn search_into<S: KernelShape<D>, E: Entry<D>>(
        &mut self,
        x: &[Vector<D>],
        shapes: &[S],
        h: f64,
        roles: Roles,
        prune: Prune,
        chunks: &mut Vec<Csr<E>>,
    ) -> Result<(), NeighbourError> {
        chunks.resize_with(x.len().div_ceil(CHUNK), Csr::default);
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
        let domain = self.geo.domain;
        for d in 0..D {
            let l = domain.length(d);
            if domain.periodic[d] && l < 2.0 * reach {
                return Err(NeighbourError::PeriodTooShort {
                    dim: d,
                    length: l,
                    reach,
                });
            }
        }
        let (lo, hi) = bounding_box(&x[..roles.n_sources]);
        self.geo = Geometry::covering(domain, reach / SPAN as f64, &lo, &hi);
        let split = roles.n_full.min(roles.n_sources);
        self.full.fill(&self.geo, x, 0..split);
        self.rest.fill(&self.geo, x, split..roles.n_sources);

        let this = &*self;
        chunks.par_iter_mut().enumerate().for_each(|(c, chunk)| {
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

    /// Appends the neighbours of `i` to `out` in the fixed order: rows of cells (all but
    /// the first direction) in lexicographic order; within a row the fluid bins then the
    /// wall bins, each as the contiguous run(s) of cells along the first direction.
    #[allow(clippy::too_many_arguments)]
    #[inline]
    fn gather<S: KernelShape<D>, E: Entry<D>>(
        &self,
        i: usize,
        x: &[Vector<D>],
        shapes: &[S],
        h: f64,
        roles: Roles,
        prune: Prune,
        out: &mut Vec<E>,
    ) {
        let geo = &self.geo;
        let xi = x[i];
        let si = &shapes[i];
        let home = geo.coords(&xi);
        // Per direction, the distinct neighbouring cell coordinates in increasing offset
        // order; a short periodic direction must not repeat a cell.
        let mut cand = [[0usize; STENCIL]; D];
        let mut ncand = [0usize; D];
        for d in 0..D {
            let n = geo.dims[d] as i64;
            let per = geo.domain.periodic[d];
            for off in -(SPAN as i64)..=SPAN as i64 {
                let c = home[d] as i64 + off;
                let c = if per {
                    c.rem_euclid(n) as usize
                } else if c < 0 || c >= n {
                    continue;
                } else {
                    c as usize
                };
                if cand[d][..ncand[d]].contains(&c) {
                    continue;
                }
                cand[d][ncand[d]] = c;
                ncand[d] += 1;
            }
        }
        // Runs of consecutive cells along direction 0 (one run unless a periodic wrap).
        let mut runs = [(0usize, 0usize); STENCIL];
        let mut nruns = 0;
        for &c in &cand[0][..ncand[0]] {
            if nruns > 0 && runs[nruns - 1].1 + 1 == c {
                runs[nruns - 1].1 = c;
            } else {
                runs[nruns] = (c, c);
                nruns += 1;
            }
        }
        let any_periodic = geo.domain.periodic.iter().any(|&p| p);
        let bins: &[&Bins<D>] = if i < roles.n_full {
            &[&self.full, &self.rest]
        } else {
            &[&self.full]
        };
        let mut odo = [0usize; D];
        loop {
            let mut base = 0;
            for d in (1..D).rev() {
                base = base * geo.dims[d] + cand[d][odo[d]];
            }
            base *= geo.dims[0];
            for b in bins {
                for &(c0, c1) in &runs[..nruns] {
                    let lo = b.cell_start[base + c0] as usize;
                    let hi = b.cell_start[base + c1 + 1] as usize;
                    // Branch-free append: every candidate is written to the next free slot
                    // and the slot is kept only if the pair is accepted.
                    out.reserve(hi - lo);
                    let spare = out.spare_capacity_mut();
                    let mut n = 0;
                    for k in lo..hi {
                        let j = b.sorted[k] as usize;
                        let mut r = xi - b.xs[k];
                        if any_periodic {
                            r = geo.domain.min_image(r);
                        }
                        let keep = (j != i) & accept(&r, si, &shapes[j], h, prune);
                        spare[n].write(E::new(r, j as u32));
                        n += keep as usize;
                    }
                    // SAFETY: slots `0..n` of the spare capacity were written above
                    // (`n ≤ hi − lo ≤ spare.len()` after the `reserve`).
                    unsafe { out.set_len(out.len() + n) };
                }
            }
            let mut d = 1;
            loop {
                if d >= D {
                    return;
                }
                odo[d] += 1;
                if odo[d] < ncand[d] {
                    break;
                }
                odo[d] = 0;
                d += 1;
            }
        }
    }
}
