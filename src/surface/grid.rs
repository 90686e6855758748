//! A uniform node grid in `D` dimensions holding a scalar field, with the finite differences
//! and interpolation the surface pipeline needs.
//!
//! Entry points: [`Grid::covering`], [`Grid::node`], [`Grid::index`], [`Grid::gradient`],
//! [`Grid::interpolate`] (multilinear).

use crate::math::Vector;

/// A scalar field sampled at the nodes `origin + i·spacing`, `i ∈ [0, dims)`; the first
/// axis varies fastest in `values`.
#[derive(Clone, Debug, PartialEq)]
pub struct Grid<const D: usize> {
    /// Position of node `(0, …, 0)`.
    pub origin: Vector<D>,
    /// Node spacing (the same along every axis).
    pub spacing: f64,
    /// Number of nodes along each axis.
    pub dims: [usize; D],
    /// Field values, first axis fastest.
    pub values: Vec<f64>,
}

impl<const D: usize> Grid<D> {
    /// A zero field covering the box `[lo, hi]` with the given spacing (one node beyond on
    /// each side, so that a field vanishing outside the box closes its contours).
    pub fn covering(lo: &Vector<D>, hi: &Vector<D>, spacing: f64) -> Self {
        let origin = lo - Vector::<D>::repeat(spacing);
        let dims = std::array::from_fn(|a| ((hi[a] - lo[a]) / spacing).ceil() as usize + 3);
        let n = dims.iter().product();
        Self {
            origin,
            spacing,
            dims,
            values: vec![0.0; n],
        }
    }

    /// Number of nodes.
    pub fn len(&self) -> usize {
        self.values.len()
    }

    /// Whether the grid has no nodes.
    pub fn is_empty(&self) -> bool {
        self.values.is_empty()
    }

    /// Linear index of a node.
    #[inline]
    pub fn index(&self, node: [usize; D]) -> usize {
        let mut idx = 0;
        for a in (0..D).rev() {
            idx = idx * self.dims[a] + node[a];
        }
        idx
    }

    /// Node multi-index of a linear index.
    #[inline]
    pub fn node_of(&self, mut idx: usize) -> [usize; D] {
        std::array::from_fn(|a| {
            let i = idx % self.dims[a];
            idx /= self.dims[a];
            i
        })
    }

    /// Position of a node.
    #[inline]
    pub fn node(&self, node: [usize; D]) -> Vector<D> {
        Vector::<D>::from_fn(|a, _| self.origin[a] + node[a] as f64 * self.spacing)
    }

    /// Value at a node.
    #[inline]
    pub fn at(&self, node: [usize; D]) -> f64 {
        self.values[self.index(node)]
    }

    /// Value at the node offset by `delta` along axis `axis`, clamped to the grid
    /// (zero-gradient boundary).
    #[inline]
    pub fn neighbour(&self, node: [usize; D], axis: usize, delta: isize) -> f64 {
        let mut n = node;
        n[axis] = (node[axis] as isize + delta).clamp(0, self.dims[axis] as isize - 1) as usize;
        self.at(n)
    }

    /// Central-difference gradient at a node.
    pub fn gradient(&self, node: [usize; D]) -> Vector<D> {
        Vector::<D>::from_fn(|a, _| {
            (self.neighbour(node, a, 1) - self.neighbour(node, a, -1)) / (2.0 * self.spacing)
        })
    }

    /// Multilinear interpolation at a point (clamped to the grid).
    pub fn interpolate(&self, x: &Vector<D>) -> f64 {
        let mut base = [0usize; D];
        let mut frac = [0.0; D];
        for a in 0..D {
            let s = ((x[a] - self.origin[a]) / self.spacing).clamp(0.0, (self.dims[a] - 1) as f64);
            let i = (s.floor() as usize).min(self.dims[a].saturating_sub(2));
            base[a] = i;
            frac[a] = s - i as f64;
        }
        let mut sum = 0.0;
        for corner in 0..(1usize << D) {
            let mut w = 1.0;
            let mut node = base;
            for a in 0..D {
                if corner >> a & 1 == 1 {
                    node[a] += 1;
                    w *= frac[a];
                } else {
                    w *= 1.0 - frac[a];
                }
            }
            if w != 0.0 {
                sum += w * self.at(node);
            }
        }
        sum
    }
}

/// Calls `f` on every node of the box `[first, last]` (inclusive), first axis fastest.
pub fn for_each_node_in_box<const D: usize>(
    first: [usize; D],
    last: [usize; D],
    mut f: impl FnMut([usize; D]),
) {
    if (0..D).any(|a| first[a] > last[a]) {
        return;
    }
    let mut node = first;
    loop {
        f(node);
        let mut a = 0;
        while a < D && node[a] == last[a] {
            node[a] = first[a];
            a += 1;
        }
        if a == D {
            return;
        }
        node[a] += 1;
    }
}
