//! The three kernel shapes the implicit surface can be built with. Each gives every particle
//! a centre `c_j` and a transform `G_j`, and the particle contributes
//! `V_j det(G_j) w(|G_j (x − c_j)|)` with `w` a kernel of unit support:
//!
//! - **isotropic** (Müller et al. 2003 colour field; Zhu & Bridson 2005): `G = I/h`, `c = x`;
//! - **velocity ellipsoids** (eSPH): `G = H_j/h` from the particle's velocity through the
//!   stretch rule ([`Ellipsoid::from_velocity`]), `det H = 1`;
//! - **Yu & Turk 2013** ("Reconstructing surfaces of particle-based fluids using anisotropic
//!   kernels", ACM TOG 32(1)): weighted PCA of the neighbourhood, `w_ij = 1 − (r/r_n)³`,
//!   weighted mean `x̄_i`, covariance `C_i = R Σ Rᵀ`, `Σ̃ = k_s diag(σ₁, max(σ_k, σ₁/k_r))`
//!   when the particle has more than `N_ε` neighbours (else `k_n I`), `G = R Σ̃⁻¹ Rᵀ / h`;
//!   centres smoothed as `c = (1 − λ) x + λ x̄`.
//!
//! One deviation from Yu & Turk, stated: instead of their dimensional `k_s = 1400`, `k_s` is
//! `1/σ_iso`, the inverse covariance eigenvalue of a full uniform neighbourhood under the same
//! weight (`σ_iso = 5r_n²/28` in 2D, `3r_n²/20` in 3D), so an interior particle gets exactly
//! the isotropic kernel whatever the units.
//!
//! Entry point: [`SurfaceKernel::transforms`]. Neighbours are found by brute force: the
//! surface study's particle counts are small.

use crate::math::{Tensor, Vector, symmetric_eigen};
use crate::smoothing::{Ellipsoid, KernelShape, Stretch};
use serde::{Deserialize, Serialize};

/// How each particle's kernel is shaped for surface reconstruction.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "shape", rename_all = "snake_case", deny_unknown_fields)]
pub enum SurfaceKernel {
    /// `G = I/h`.
    Isotropic,
    /// eSPH ellipsoids from each particle's velocity and the step `dt`.
    VelocityEllipsoid {
        /// Stretch gain and cap.
        stretch: Stretch,
        /// The time step the stretch rule uses.
        dt: f64,
    },
    /// Yu & Turk 2013 anisotropic kernels from the neighbourhood's weighted PCA.
    YuTurk2013 {
        /// Neighbourhood radius `r_n` as a multiple of `h` (Yu & Turk: 2).
        neighbourhood: f64,
        /// Largest ratio between principal axes (Yu & Turk: 4).
        k_r: f64,
        /// Isotropic scale for particles with few neighbours (Yu & Turk: 0.5).
        k_n: f64,
        /// Neighbour count below which the kernel is isotropic (Yu & Turk: 25 in 3D).
        n_eps: usize,
        /// Centre smoothing weight λ (Yu & Turk: 0.9 to 1).
        lambda: f64,
    },
}

impl SurfaceKernel {
    /// The name used in reports.
    pub fn name(&self) -> &'static str {
        match self {
            SurfaceKernel::Isotropic => "isotropic",
            SurfaceKernel::VelocityEllipsoid { .. } => "velocity_ellipsoid",
            SurfaceKernel::YuTurk2013 { .. } => "yu_turk_2013",
        }
    }

    /// Per-particle `(centre, G)` for support radius `h`.
    pub fn transforms<const D: usize>(
        &self,
        x: &[Vector<D>],
        v: &[Vector<D>],
        h: f64,
    ) -> Vec<(Vector<D>, Tensor<D>)> {
        match *self {
            SurfaceKernel::Isotropic => x
                .iter()
                .map(|&xi| (xi, Tensor::<D>::identity() / h))
                .collect(),
            SurfaceKernel::VelocityEllipsoid { stretch, dt } => x
                .iter()
                .zip(v)
                .map(|(&xi, vi)| {
                    (
                        xi,
                        Ellipsoid::from_velocity(vi, dt, h, &stretch).h_matrix() / h,
                    )
                })
                .collect(),
            SurfaceKernel::YuTurk2013 {
                neighbourhood,
                k_r,
                k_n,
                n_eps,
                lambda,
            } => {
                let rn = neighbourhood * h;
                let sigma_iso = match D {
                    2 => 5.0 / 28.0,
                    3 => 3.0 / 20.0,
                    _ => 1.0 / 3.0,
                } * rn
                    * rn;
                x.iter()
                    .map(|&xi| {
                        yu_turk_transform(xi, x, rn, h, 1.0 / sigma_iso, k_r, k_n, n_eps, lambda)
                    })
                    .collect()
            }
        }
    }
}

#[allow(clippy::too_many_arguments)]
fn yu_turk_transform<const D: usize>(
    xi: Vector<D>,
    x: &[Vector<D>],
    rn: f64,
    h: f64,
    k_s: f64,
    k_r: f64,
    k_n: f64,
    n_eps: usize,
    lambda: f64,
) -> (Vector<D>, Tensor<D>) {
    let mut wsum = 0.0;
    let mut mean = Vector::<D>::zeros();
    let mut count = 0;
    let weights: Vec<(Vector<D>, f64)> = x
        .iter()
        .filter_map(|xj| {
            let r = (xj - xi).norm();
            (r < rn).then(|| (*xj, 1.0 - (r / rn).powi(3)))
        })
        .collect();
    for (xj, w) in &weights {
        wsum += w;
        mean += xj * *w;
        count += 1;
    }
    mean /= wsum;
    let centre = xi * (1.0 - lambda) + mean * lambda;
    // The particle itself counts among its neighbours, as in Yu & Turk.
    if count <= n_eps {
        return (centre, Tensor::<D>::identity() / (k_n * h));
    }
    let mut cov = Tensor::<D>::zeros();
    for (xj, w) in &weights {
        let d = xj - mean;
        cov += d * d.transpose() * *w;
    }
    cov /= wsum;
    let (sigma, rot) = symmetric_eigen(&cov);
    let largest = sigma[0].max(f64::MIN_POSITIVE);
    let inv = Vector::<D>::from_fn(|k, _| {
        let s = if k == 0 {
            largest
        } else {
            sigma[k].max(largest / k_r)
        };
        1.0 / (k_s * s)
    });
    (
        centre,
        rot * Tensor::<D>::from_diagonal(&inv) * rot.transpose() / h,
    )
}

/// `|det G|` of a transform and the radius of the ball that contains its support
/// (`1/σ_min(G)` for a unit-support kernel).
pub fn support_radius<const D: usize>(g: &Tensor<D>) -> f64 {
    let (values, _) = symmetric_eigen(&(g.transpose() * g));
    1.0 / values[D - 1].max(f64::MIN_POSITIVE).sqrt()
}
