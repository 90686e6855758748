//! Exact solutions the flow studies compare against, computed in code (the tabulated copies
//! in `reference/` are checked against these by `tests/integration/analytic.rs`).
//!
//! Entry points: [`poiseuille::startup_velocity`], [`taylor_green::TaylorGreen`].

pub mod poiseuille;
pub mod taylor_green;
