//! Mean-curvature-flow smoothing of the implicit function (Osher & Fedkiw 2002, "Level Set
//! Methods and Dynamic Implicit Surfaces", ch. 4): every level set moves along its normal with
//! speed proportional to its mean curvature,
//!
//! ```text
//! φ_τ = β κ |∇φ|,   κ |∇φ| = Δφ − (∇φᵀ ∇∇φ ∇φ) / |∇φ|²,
//! ```
//!
//! explicit in pseudo-time with central differences and the stable step
//! `Δτ = ½ · Δx² / (2 D β)`. The equation is geometric (it moves level sets, whatever the
//! values of `φ` between them), so no reinitialisation to a distance function is done, and
//! none is needed: the colour field keeps its iso-level. Where `|∇φ|` vanishes the update is
//! regularised by `|∇φ|² + ε²`. A circle of radius `R` shrinks as `R² = R₀² − 2βτ` (2D), a
//! sphere as `R² = R₀² − 4βτ` (3D): the test of this module.
//!
//! Entry points: [`smooth`], [`stable_step`], [`curvature`].

use super::grid::Grid;
use crate::math::{Tensor, Vector};

/// The pseudo-time step used: half the explicit stability limit `Δx²/(2Dβ)`.
pub fn stable_step<const D: usize>(spacing: f64, beta: f64) -> f64 {
    0.5 * spacing * spacing / (2.0 * D as f64 * beta)
}

/// Gradient and Hessian at a node by central differences.
fn derivatives<const D: usize>(g: &Grid<D>, node: [usize; D]) -> (Vector<D>, Tensor<D>) {
    let dx = g.spacing;
    let centre = g.at(node);
    let grad = g.gradient(node);
    let mut hess = Tensor::<D>::zeros();
    for a in 0..D {
        hess[(a, a)] =
            (g.neighbour(node, a, 1) - 2.0 * centre + g.neighbour(node, a, -1)) / (dx * dx);
        for b in a + 1..D {
            let mut v = 0.0;
            for (sa, sb, sign) in [(1, 1, 1.0), (1, -1, -1.0), (-1, 1, -1.0), (-1, -1, 1.0)] {
                let mut n = node;
                n[a] = (node[a] as isize + sa).clamp(0, g.dims[a] as isize - 1) as usize;
                n[b] = (node[b] as isize + sb).clamp(0, g.dims[b] as isize - 1) as usize;
                v += sign * g.at(n);
            }
            hess[(a, b)] = v / (4.0 * dx * dx);
            hess[(b, a)] = hess[(a, b)];
        }
    }
    (grad, hess)
}

/// `iterations` explicit steps of mean-curvature flow with coefficient `beta`.
pub fn smooth<const D: usize>(field: &Grid<D>, beta: f64, iterations: usize) -> Grid<D> {
    let dtau = stable_step::<D>(field.spacing, beta);
    let eps2 = 1e-12 / (field.spacing * field.spacing);
    let mut current = field.clone();
    let mut next = field.clone();
    for _ in 0..iterations {
        for idx in 0..current.len() {
            let node = current.node_of(idx);
            let (grad, hess) = derivatives(&current, node);
            let g2 = grad.norm_squared();
            let speed = hess.trace() - (grad.transpose() * hess * grad)[(0, 0)] / (g2 + eps2);
            next.values[idx] = current.values[idx] + dtau * beta * speed;
        }
        std::mem::swap(&mut current, &mut next);
    }
    current
}

/// The level-set curvature `κ = ∇·(∇φ/|∇φ|)` at every node (the sum of principal
/// curvatures; for `φ` increasing inwards it is `−(D − 1)/R` on a circle or sphere).
pub fn curvature<const D: usize>(field: &Grid<D>) -> Grid<D> {
    let mut out = field.clone();
    for idx in 0..field.len() {
        let (grad, hess) = derivatives(field, field.node_of(idx));
        let g2 = grad.norm_squared();
        out.values[idx] = if g2 > 0.0 {
            (hess.trace() * g2 - (grad.transpose() * hess * grad)[(0, 0)]) / g2.powf(1.5)
        } else {
            0.0
        };
    }
    out
}
