//! # esph — SPH and ellipsoidal SPH, measured side by side
//!
//! A numerical verification workbench for weakly compressible SPH (Müller, Charypar & Gross
//! 2003 style, plus the kernels and terms researchers expect) and ellipsoidal SPH (eSPH,
//! Jong-Hyun Kim, Korea University, 2011), whose kernels stretch along each particle's
//! velocity. The method is written out in `shared/design/esph-method.md`.
//!
//! ## Map of the modules
//!
//! - [`math`]: `Vector<D>`, `Tensor<D>` (nalgebra, const generic dimension).
//! - [`kernel`]: poly6, spiky, Müller viscosity and its Laplacian kernel, cubic B-spline,
//!   Wendland C2, quintic spline — each with value, gradient, Laplacian and normalisation.
//! - [`smoothing`]: per-particle kernel shapes (isotropic, ellipsoidal), the stretch rule
//!   `a(k)`, and pair rules.
//! - [`quadrature`]: adaptive Gauss–Kronrod and ball integration (the normalisation oracle).
//! - [`rng`]: SplitMix64, a version-stable seeded generator.

pub mod bench;
pub mod diagnostics;
pub mod kernel;
pub mod math;
pub mod method;
pub mod neighbour;
pub mod particles;
pub mod quadrature;
pub mod rng;
pub mod scene;
pub mod smoothing;
