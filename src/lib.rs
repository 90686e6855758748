//! # esph — SPH and ellipsoidal SPH, measured side by side
//!
//! A numerical verification workbench for weakly compressible SPH (Müller, Charypar & Gross
//! 2003 style, plus the kernels and terms researchers expect) and ellipsoidal SPH (eSPH,
//! Jong-Hyun Kim, Korea University, 2011), whose kernels stretch along each particle's
//! velocity. The method is written out in `shared/design/esph-method.md`.
//!
//! ## Map of the modules
//!
//! - [`analytic`]: exact solutions (start-up Poiseuille, Taylor–Green).
//! - [`math`]: `Vector<D>`, `Tensor<D>` (nalgebra, const generic dimension).
//! - [`kernel`]: poly6, spiky, Müller viscosity and its Laplacian kernel, cubic B-spline,
//!   Wendland C2, quintic spline — each with value, gradient, Laplacian and normalisation.
//! - [`smoothing`]: per-particle kernel shapes (isotropic, ellipsoidal), the stretch rule
//!   `a(k)`, and pair rules.
//! - [`quadrature`]: adaptive Gauss–Kronrod and ball integration (the normalisation oracle).
//! - [`rng`]: SplitMix64, a version-stable seeded generator.
//! - [`exact`]: serde for `f64` data that round-trips bit for bit, NaN and infinities
//!   included (the case cache's entries).
//! - [`particles`]: struct-of-arrays particle state (fluid, wall, probe), generic over `D`.
//! - [`neighbour`]: cell-grid neighbour search (periodic, ellipsoid-aware, CSR lists in a fixed
//!   order, thread-count independent) and its brute-force oracle.
//! - [`scene`]: lattice fill, seeded jitter, wall layers, periodic box, hydrostatic tank, dam
//!   break, Couette channel.
//! - [`method`]: the `sph | esph` method spec (EOS, pressure, viscosity, Adami 2012 walls,
//!   integrators) and the time-stepping solver, generic over the kernel shape.
//! - [`diagnostics`]: per-step conserved quantities, density error, a-distribution; run
//!   outcomes (`unstable { t, step, reason }`).
//! - [`vtk`]: VTK XML snapshots (`.vtu` frames and a `.pvd` series).
//! - [`bench`](mod@bench): the dam-break throughput benchmark of issue 4.
//! - [`surface`]: implicit surface from particles, mean-curvature-flow smoothing, marching
//!   squares and marching tetrahedra, SVG/PLY export.
//! - [`harness`]: the flow harness every flow study uses — method entries completed by the
//!   study's physics, the run loop with progress, budget and VTK, standard diagnostics,
//!   sampling schedules, wall pressure probes.
//! - [`study`]: the study runner — TOML specs, profiles, sweeps, `--set` overrides, checks
//!   and verdicts, least-squares fits, accuracy baselines; [`studies`]: the registry and one
//!   file per study.
//! - [`report`]: markdown reports, CSV tables, figures (plotters, bundled font), the index.
//! - [`summary`]: across studies — accuracy versus cost with Pareto fronts, eSPH/SPH cost
//!   ratios, and the claims table, all driven by `studies/summary.toml`.
//! - [`cli`]: `esph list | cases | run | report | baseline diff | baseline accept`.

pub mod analytic;
pub mod bench;
pub mod cli;
pub mod diagnostics;
pub mod exact;
pub mod harness;
pub mod kernel;
pub mod math;
pub mod method;
pub mod neighbour;
pub mod particles;
pub mod quadrature;
pub mod report;
pub mod rng;
pub mod scene;
pub mod smoothing;
pub mod studies;
pub mod study;
pub mod summary;
pub mod surface;
pub mod vorticity;
pub mod vtk;
