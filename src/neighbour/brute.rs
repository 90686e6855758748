//! The brute-force oracle: every pair tested, `O(N²)`. Used only by tests.

use super::{Domain, Neighbour, Prune, Roles, accept};
use crate::math::Vector;
use crate::smoothing::KernelShape;

/// For each particle, its neighbours by the same rule as [`CellGrid::search`](super::CellGrid::search),
/// in increasing `j`.
pub fn brute_force<const D: usize, S: KernelShape<D>>(
    domain: &Domain<D>,
    x: &[Vector<D>],
    shapes: &[S],
    h: f64,
    roles: Roles,
    prune: Prune,
) -> Vec<Vec<Neighbour<D>>> {
    (0..x.len())
        .map(|i| {
            (0..roles.n_sources)
                .filter(|&j| roles.keeps(i, j))
                .filter_map(|j| {
                    let r = domain.min_image(x[i] - x[j]);
                    accept(&r, &shapes[i], &shapes[j], h, prune)
                        .then_some(Neighbour { r, j: j as u32 })
                })
                .collect()
        })
        .collect()
}
