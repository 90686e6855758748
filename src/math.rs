//! Small fixed-size linear algebra for per-particle quantities.
//!
//! Vectors and tensors are nalgebra's stack-allocated types, const generic over the spatial
//! dimension `D ∈ {1, 2, 3}`, so 2D and 3D scenes live in one binary and dispatch once at the
//! top (`match dim { 2 => run::<2>(), 3 => run::<3>() }`). Larger systems (least-squares fits)
//! use faer instead.
//!
//! Entry points: [`Vector`], [`Tensor`], [`unit_ball_volume`], [`unit_sphere_area`],
//! [`determinant`].

use std::f64::consts::PI;

/// A position, velocity or gradient in `D` dimensions.
pub type Vector<const D: usize> = nalgebra::SVector<f64, D>;

/// A `D × D` tensor (kernel metric, velocity gradient, moment matrix).
pub type Tensor<const D: usize> = nalgebra::SMatrix<f64, D, D>;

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
