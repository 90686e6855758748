//! The rest-density bias of an ellipsoidal kernel on a perfect lattice: what summation density
//! over-counts (or under-counts) when a kernel is stretched, before the particles move at all.
//!
//! Masses are calibrated with the round kernel (`m = ρ₀ / Σ_n W(|n|Δx)`, the solver), so a
//! particle whose kernel has the shape `S` on the lattice of spacing `Δx` sees
//!
//! ```text
//! ρ/ρ₀ − 1 = Σ_n W(|H n Δx|) / Σ_n W(|n Δx|) − 1,
//! ```
//!
//! the sum over every lattice point `n ∈ Z^D` with `H` the shape's transform
//! (`q² = rᵀ M r`, [`super::KernelShape`]). The method note (`shared/design/esph-method.md`, "Time step
//! and resolution") quotes ±1–5 % at `h = 2Δx` and +46 % at `h = 1.5Δx`, `a = 1.8` along a
//! lattice axis (`b·h` narrower than the spacing). The stability study compares it with the
//! compression of the most compressed particles where a run fails (issue 14, root cause).
//!
//! Entry point: [`lattice_bias`].

use super::{Ellipsoid, shaped_value};
use crate::kernel::Kernel;
use crate::math::Vector;

/// `Σ_n W(|H n Δx|) / Σ_n W(|n Δx|) − 1` for the spheroid with long semi-axis factor `a`
/// along `axis` (any length; zero: the round kernel, bias 0), kernel `kernel` of support `h`,
/// lattice spacing `dx`; in 1–3 dimensions.
pub fn lattice_bias<const D: usize, K: Kernel<D>>(
    kernel: &K,
    a: f64,
    axis: &Vector<D>,
    dx: f64,
) -> f64 {
    let shape = Ellipsoid::<D>::from_axes(a.max(1.0), axis);
    let reach = (a.max(1.0) * kernel.support() / dx).ceil() as i64 + 1;
    let (mut stretched, mut round) = (0.0, 0.0);
    let mut n = [-reach; D];
    loop {
        let mut r = Vector::<D>::zeros();
        for d in 0..D {
            r[d] = n[d] as f64 * dx;
        }
        stretched += shaped_value(kernel, &shape, &r);
        round += kernel.value(r.norm());
        // The next lattice point of the cube [−reach, reach]^D.
        let mut d = 0;
        loop {
            if d == D {
                return stretched / round - 1.0;
            }
            n[d] += 1;
            if n[d] <= reach {
                break;
            }
            n[d] = -reach;
            d += 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernel::KernelKind;

    #[test]
    fn the_round_kernel_has_no_bias_and_the_method_note_values_hold() {
        let dx = 1.0;
        let k = KernelKind::Poly6.build::<2>(2.0).unwrap();
        let x = Vector::<2>::new(1.0, 0.0);
        assert!(lattice_bias(&k, 1.0, &x, dx).abs() < 1e-15);
        // At h = 1.5Δx, a = 1.8 along a lattice axis: +46 % (method note).
        let k15 = KernelKind::Poly6.build::<2>(1.5).unwrap();
        let b = lattice_bias(&k15, 1.8, &x, dx);
        assert!((b - 0.46).abs() < 0.01, "{b}");
        // At h = 2Δx the bias is a few per cent.
        let b2 = lattice_bias(&k, 1.8, &x, dx);
        assert!(b2.abs() < 0.06, "{b2}");
        // A stretch at 45° to the lattice sees a different lattice.
        let diag = lattice_bias(&k15, 1.8, &Vector::<2>::new(1.0, 1.0), dx);
        assert!((diag - b).abs() > 0.01, "{diag} {b}");
    }
}
