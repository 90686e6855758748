//! Small fixed-size linear algebra for per-particle quantities.
//!
//! Vectors and tensors are nalgebra's stack-allocated types, const generic over the spatial
//! dimension `D ∈ {1, 2, 3}`, so 2D and 3D scenes live in one binary and dispatch once at the
//! top (`match dim { 2 => run::<2>(), 3 => run::<3>() }`). Larger systems (least-squares fits)
//! use faer instead.
//!
//! Entry points: [`Vector`], [`Tensor`], [`unit_ball_volume`], [`unit_sphere_area`],
//! [`determinant`], [`symmetric_eigen`], [`powi`].

use std::f64::consts::PI;

/// A position, velocity or gradient in `D` dimensions.
pub type Vector<const D: usize> = nalgebra::SVector<f64, D>;

/// A `D × D` tensor (kernel metric, velocity gradient, moment matrix).
pub type Tensor<const D: usize> = nalgebra::SMatrix<f64, D, D>;

/// `xⁿ` by repeated squaring, inlined: bit for bit what `f64::powi` returns at run time.
///
/// With an exponent known only at run time (Tait's γ, the shifting's and the tensile
/// control's `n`), `f64::powi` is a call to compiler-builtins' `__powidf2`, which squares `x`
/// once per bit of `|n|` and multiplies the squares of the set bits into the result, lowest
/// first (then `1/r` for `n < 0`). The call cost more than its few multiplications: every
/// floating-point register is caller-saved, so a loop that calls it per pair spills and
/// reloads its sums around each call. This is the same sequence of operations in the
/// caller's loop. Measured on `esph bench`'s δ⁺-SPH row (alternating runs): the
/// renormalisation pass, which takes `(w/W(Δx))ⁿ` per pair for the shifting, 27–32 % faster
/// against the untouched passes, with bit for bit the same results.
#[inline(always)]
pub fn powi(x: f64, n: i32) -> f64 {
    let mut e = n.unsigned_abs();
    let mut a = x;
    let mut r = if e & 1 == 1 { a } else { 1.0 };
    e >>= 1;
    while e != 0 {
        a *= a;
        if e & 1 == 1 {
            r *= a;
        }
        e >>= 1;
    }
    if n < 0 { 1.0 / r } else { r }
}

/// Volume of the unit ball in `d` dimensions: 2, π, 4π/3 for d = 1, 2, 3.
///
/// # Panics
/// For `d` outside 1..=3, which no scene of this workbench uses.
pub fn unit_ball_volume(d: usize) -> f64 {
    match d {
        1 => 2.0,
        2 => PI,
        3 => 4.0 * PI / 3.0,
        _ => panic!("dimension {d} is not supported (1, 2 or 3)"),
    }
}

/// Surface measure of the unit sphere in `d` dimensions: 2 (two points), 2π, 4π.
///
/// # Panics
/// For `d` outside 1..=3.
pub fn unit_sphere_area(d: usize) -> f64 {
    d as f64 * unit_ball_volume(d)
}

/// The spatial dimensions the workbench supports.
pub const SUPPORTED_DIMENSIONS: [usize; 3] = [1, 2, 3];

/// Determinant of a `D × D` tensor, `D ≤ 3`, in closed form (nalgebra's generic
/// `determinant` needs dimension bounds that const-generic code cannot name).
///
/// # Panics
/// For `D > 3`.
pub fn determinant<const D: usize>(t: &Tensor<D>) -> f64 {
    match D {
        0 => 1.0,
        1 => t[(0, 0)],
        2 => t[(0, 0)] * t[(1, 1)] - t[(0, 1)] * t[(1, 0)],
        3 => {
            t[(0, 0)] * (t[(1, 1)] * t[(2, 2)] - t[(1, 2)] * t[(2, 1)])
                - t[(0, 1)] * (t[(1, 0)] * t[(2, 2)] - t[(1, 2)] * t[(2, 0)])
                + t[(0, 2)] * (t[(1, 0)] * t[(2, 1)] - t[(1, 1)] * t[(2, 0)])
        }
        _ => panic!("dimension {D} is not supported"),
    }
}

/// Eigen-decomposition of a symmetric `D × D` tensor by cyclic Jacobi rotations
/// (Golub & Van Loan, "Matrix Computations", §8.5). Returns eigenvalues sorted in decreasing
/// order and the matching unit eigenvectors as the columns of the second value.
pub fn symmetric_eigen<const D: usize>(t: &Tensor<D>) -> (Vector<D>, Tensor<D>) {
    let mut a = (*t + t.transpose()) * 0.5;
    let mut v = Tensor::<D>::identity();
    for _sweep in 0..50 {
        let off: f64 = (0..D)
            .flat_map(|p| (p + 1..D).map(move |q| (p, q)))
            .map(|(p, q)| a[(p, q)] * a[(p, q)])
            .sum();
        let scale: f64 = (0..D).map(|p| a[(p, p)] * a[(p, p)]).sum::<f64>() + off;
        if off <= 1e-32 * scale || off == 0.0 {
            break;
        }
        for p in 0..D {
            for q in p + 1..D {
                if a[(p, q)] == 0.0 {
                    continue;
                }
                let theta = (a[(q, q)] - a[(p, p)]) / (2.0 * a[(p, q)]);
                let tan = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let tan = if theta == 0.0 { 1.0 } else { tan };
                let c = 1.0 / (tan * tan + 1.0).sqrt();
                let s = tan * c;
                let mut rot = Tensor::<D>::identity();
                rot[(p, p)] = c;
                rot[(q, q)] = c;
                rot[(p, q)] = s;
                rot[(q, p)] = -s;
                a = rot.transpose() * a * rot;
                v *= rot;
            }
        }
    }
    let mut order: Vec<usize> = (0..D).collect();
    order.sort_by(|&i, &j| a[(j, j)].total_cmp(&a[(i, i)]));
    let values = Vector::<D>::from_fn(|i, _| a[(order[i], order[i])]);
    let vectors = Tensor::<D>::from_fn(|r, c| v[(r, order[c])]);
    (values, vectors)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn powi_is_bit_for_bit_the_run_time_powi() {
        use std::hint::black_box;
        let xs = [
            0.0,
            -0.0,
            1.0,
            -1.0,
            0.5,
            0.1,
            0.7362,
            1.0001,
            0.999,
            1.3,
            -2.7,
            3.1e-3,
            7.9e5,
            1e-200,
            1e200,
            f64::MIN_POSITIVE,
            f64::INFINITY,
            f64::NAN,
        ];
        for &x in &xs {
            for n in -12..=12 {
                let expected = black_box(x).powi(black_box(n));
                let got = powi(x, n);
                assert_eq!(
                    got.to_bits(),
                    expected.to_bits(),
                    "{x}^{n}: {got} against {expected}"
                );
            }
            for n in [i32::MAX, i32::MIN, 31, 64, 127] {
                let expected = black_box(x).powi(black_box(n));
                assert_eq!(powi(x, n).to_bits(), expected.to_bits(), "{x}^{n}");
            }
        }
        // Values whose powers round: a few thousand of them, every exponent the solver uses.
        for k in 0..4000 {
            let x = 0.2 + 1.6 * (k as f64 * 0.618_033_988_749_895).fract();
            for n in [2, 3, 4, 6, 7, 8] {
                let expected = black_box(x).powi(black_box(n));
                assert_eq!(powi(x, n).to_bits(), expected.to_bits(), "{x}^{n}");
            }
        }
    }

    #[test]
    fn symmetric_eigen_reconstructs_the_tensor() {
        let t = Tensor::<3>::new(4.0, 1.0, -2.0, 1.0, 3.0, 0.5, -2.0, 0.5, 1.0);
        let (l, v) = symmetric_eigen(&t);
        let back = v * Tensor::<3>::from_diagonal(&l) * v.transpose();
        assert!((back - t).norm() < 1e-12, "{back}");
        assert!((v.transpose() * v - Tensor::<3>::identity()).norm() < 1e-12);
        assert!(l[0] >= l[1] && l[1] >= l[2]);
        assert!((determinant(&t) - l.iter().product::<f64>()).abs() < 1e-12);
        let d = Tensor::<2>::new(2.0, 0.0, 0.0, 5.0);
        let (l2, _) = symmetric_eigen(&d);
        assert_eq!((l2[0], l2[1]), (5.0, 2.0));
    }
}
