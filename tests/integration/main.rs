//! The integration tests, one module per concern, compiled into one test binary.
//!
//! One binary rather than one per file: in an optimised build every test crate that steps
//! the solver instantiates its generic passes again (`tests/solver.rs` alone took 98 CPU-s to
//! compile as its own crate), so a binary per file multiplied the compile time of
//! `cargo test --release`. Run one module with `cargo test --release --test integration
//! <module>::`. The two tests that install a counting global allocator
//! (`tests/solver_alloc.rs`, `tests/fuzz_validation.rs`) stay binaries of their own, since an
//! allocator is process-wide.

mod analytic;
mod asph;
mod baseline_cli;
mod browser;
mod cache_cli;
mod confined_terms;
mod density_diffusion;
mod ellipsoid;
mod harness;
mod html_report;
mod kernel_conformance;
mod neighbour;
mod pair_cache;
mod pair_rules;
mod project;
mod runner;
mod runner_cli;
mod shape_field;
mod shifting;
mod solver;
mod solver_bench;
mod studies;
mod surface;
mod validation_cli;
mod verdict_cli;
mod vtk;
mod walls;
