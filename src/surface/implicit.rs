//! The implicit surface function: a colour field on a grid from particles.
//!
//! `φ(x) = Σ_j V_j det(G_j) w(|G_j (x − c_j)|)` (Müller, Charypar & Gross 2003's colour field,
//! with per-particle anisotropic transforms as in Yu & Turk 2013), `w` a kernel of unit
//! support, `V_j` the particle volume. Deep inside the fluid `φ ≈ 1`; at a flat free surface of
//! a lattice whose particles sit at cell centres, `φ ≈ 1/2` half a spacing beyond the last
//! particle, so the iso-level 1/2 places the surface where the fluid volume ends.
//!
//! Entry point: [`colour_field`]. Accumulation is serial in particle order, so the field does
//! not depend on thread count.

use super::grid::Grid;
use super::kernel_shapes::support_radius;
use crate::kernel::Kernel;
use crate::math::{Tensor, Vector};

/// Evaluates `φ` on a grid covering the particles with a margin of their support.
pub fn colour_field<const D: usize, K: Kernel<D>>(
    unit_kernel: &K,
    transforms: &[(Vector<D>, Tensor<D>)],
    volume: f64,
    spacing: f64,
) -> Grid<D> {
    assert!(
        (unit_kernel.support() - 1.0).abs() < 1e-12,
        "colour_field takes a kernel of unit support"
    );
    let reach: Vec<f64> = transforms.iter().map(|(_, g)| support_radius(g)).collect();
    let mut lo = Vector::<D>::repeat(f64::INFINITY);
    let mut hi = Vector::<D>::repeat(f64::NEG_INFINITY);
    for ((c, _), r) in transforms.iter().zip(&reach) {
        for a in 0..D {
            lo[a] = lo[a].min(c[a] - r);
            hi[a] = hi[a].max(c[a] + r);
        }
    }
    let mut grid = Grid::covering(&lo, &hi, spacing);
    for ((c, g), r) in transforms.iter().zip(&reach) {
        let det = crate::math::determinant(g).abs();
        let first: [usize; D] = std::array::from_fn(|a| {
            (((c[a] - r - grid.origin[a]) / spacing).floor().max(0.0)) as usize
        });
        let last: [usize; D] = std::array::from_fn(|a| {
            (((c[a] + r - grid.origin[a]) / spacing).ceil() as usize).min(grid.dims[a] - 1)
        });
        let values = &mut grid.values;
        let (origin, dims) = (grid.origin, grid.dims);
        super::grid::for_each_node_in_box(first, last, |node| {
            let x = Vector::<D>::from_fn(|a, _| origin[a] + node[a] as f64 * spacing);
            let q = (g * (x - c)).norm();
            if q < 1.0 {
                let mut idx = 0;
                for a in (0..D).rev() {
                    idx = idx * dims[a] + node[a];
                }
                values[idx] += volume * det * unit_kernel.value(q);
            }
        });
    }
    grid
}
