//! Viscous terms, each named by author and year. With `v_ij = v_i − v_j`, `r = r_ij`,
//! kinematic viscosity `ν` and the pair's gradient `ḡ` (from the pressure kernel):
//!
//! - [`Viscosity::Muller2003`] (Müller, Charypar & Gross 2003, with the separately normalised
//!   Laplacian kernel `L` of [`ViscosityLaplacian`](crate::kernel::ViscosityLaplacian)):
//!   `a_i += (μ/ρ_i) Σ_j (m_j/ρ_j) (v_j − v_i) L(r_ij)`, `μ = ρ₀ν` (pairwise symmetric).
//! - [`Viscosity::Morris1997`] (Morris, Fox & Zhu 1997, JCP 136:214, eq. 8):
//!   `a_i += Σ_j m_j (μ_i + μ_j)/(ρ_i ρ_j) · (r·ḡ)/(|r|² + η²) · v_ij`, `μ = ρν`,
//!   `η = eta·h`. Morris takes `η = 0.1` *smoothing lengths*; with the workbench's support
//!   radius `h` (about three smoothing lengths for the kernels used at `h = 3Δx`) that is
//!   `eta ≈ 0.033`. The default `eta = 0.1` (of the support radius) regularises ~9× more
//!   and lowers the discrete Laplacian on a lattice by ~5 % at `h = 3Δx`.
//! - [`Viscosity::Monaghan1992`] (artificial viscosity, Monaghan 1992 ARA&A 30:543):
//!   for `v_ij·r < 0`, `μ_ij = h v_ij·r/(|r|² + η²)`, `Π_ij = (−α c̄ μ_ij + β μ_ij²)/ρ̄`,
//!   `a_i −= Σ_j m_j Π_ij ḡ`. Here `h` is the *support radius* (the workbench convention),
//!   so `α` is half of what it would be with a smoothing length of `h/2`.
//!
//! eSPH ([`ViscosityMode`]): `metric` evaluates the Laplacian kernel at the transformed
//! distance `q` (Morris: the shaped gradient), `isotropic` uses the round kernel, over every
//! pair within its round support, as a control. The physical viscosity is then anisotropic
//! (issue 14): Müller's metric form is `∇·(ν M⁻¹∇v)`, `ν∥ = a²ν` along the axis and `ν⊥ = b²ν`
//! across in the continuum; Morris's shaped gradient over the true `|r|²` less so (0.60 and
//! 1.41 at `a = 1.5`). On the lattice at `h = 3Δx`, `a = 1.5` (Wendland C2), a shear wave
//! measures 0.397/2.35 (Müller) and 0.650/1.35 (Morris) of SPH's viscosity, the operators'
//! lattice second moments (`tests/integration/shape_field.rs`); `isotropic`: 0.999.

use serde::{Deserialize, Serialize};

/// Default Morris 1997 regularisation `η/h` (fraction of the support radius).
pub const MORRIS_ETA: f64 = 0.1;

fn morris_eta() -> f64 {
    MORRIS_ETA
}

/// A viscous term, as named in study files.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Viscosity {
    /// Inviscid.
    #[default]
    None,
    /// Müller et al. 2003 Laplacian-kernel viscosity.
    Muller2003 {
        /// Kinematic viscosity `ν` (m²/s).
        nu: f64,
    },
    /// Morris, Fox & Zhu 1997 viscosity.
    Morris1997 {
        /// Kinematic viscosity `ν` (m²/s).
        nu: f64,
        /// Regularisation `η` as a fraction of the support radius `h` (default 0.1).
        #[serde(default = "morris_eta")]
        eta: f64,
    },
    /// Monaghan 1992 artificial viscosity.
    Monaghan1992 {
        /// Linear coefficient `α`.
        alpha: f64,
        /// Quadratic coefficient `β` (default 0).
        #[serde(default)]
        beta: f64,
    },
}

impl Viscosity {
    /// The kinematic viscosity for the viscous step limit (0 for artificial viscosity, whose
    /// limit is covered by the CFL condition).
    pub fn nu(&self) -> f64 {
        match *self {
            Viscosity::Muller2003 { nu } | Viscosity::Morris1997 { nu, .. } => nu,
            _ => 0.0,
        }
    }
}

/// How eSPH evaluates the viscous kernel.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ViscosityMode {
    /// At the transformed distance `q` (anisotropic physical viscosity, `ν_∥ ∝ a²`, `ν_⊥ ∝ b²`).
    #[default]
    Metric,
    /// With the isotropic kernel (control: ellipsoids for density and pressure only).
    Isotropic,
}

/// Morris 1997 pair factor `(μ_i + μ_j)/(ρ_i ρ_j) · (r·ḡ)/(|r|² + η²)` with `μ = ρν`;
/// multiply by `m_j v_ij`.
#[inline]
pub fn morris1997_factor(nu: f64, rho_i: f64, rho_j: f64, r_dot_g: f64, r2: f64, eta2: f64) -> f64 {
    nu * (rho_i + rho_j) / (rho_i * rho_j) * r_dot_g / (r2 + eta2)
}

/// Monaghan 1992 `Π_ij` (0 for separating pairs); multiply by `−m_j ḡ`.
#[allow(clippy::too_many_arguments)]
#[inline]
pub fn monaghan1992_pi(
    alpha: f64,
    beta: f64,
    h: f64,
    v_dot_r: f64,
    r2: f64,
    eta2: f64,
    c_mean: f64,
    rho_mean: f64,
) -> f64 {
    // Branch-free (separating pairs get μ = 0, hence Π = 0) and with one division:
    // Π = (μ/ρ̄)(β μ − α c̄) with μ/ρ̄ = h v·r / ((|r|² + η²) ρ̄).
    let mu_over_rho = h * v_dot_r.min(0.0) / ((r2 + eta2) * rho_mean);
    mu_over_rho * (beta * mu_over_rho * rho_mean - alpha * c_mean)
}
