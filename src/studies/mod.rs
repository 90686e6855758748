//! The study registry: one line per study, joined to `studies/<id>.toml` by id.
//!
//! To add a study: write `studies/<id>.toml`, write `src/studies/<id_with_underscores>.rs`
//! with a type implementing [`Study`], and add it to [`REGISTRY`]. The
//! test `tests/integration/studies.rs` checks that every TOML has a study and every study a TOML, and runs
//! every study's `quick` profile.
//!
//! Entry points: [`registry`], [`find`].

pub mod colliding_columns;
pub mod compressibility;
pub mod cylinder_wake;
pub mod dam_break;
mod free_surface;
pub mod gradient_accuracy;
pub mod hydrostatic;
pub mod kernel_normalisation;
pub mod poiseuille;
pub mod stability;
mod stability_map;
pub mod surface;
pub mod taylor_green;
pub mod viscous;

use crate::study::Study;

/// Every study, in the order `esph list` and `esph run all` use.
pub static REGISTRY: &[&dyn Study] = &[
    &kernel_normalisation::KernelNormalisation,
    &gradient_accuracy::GradientAccuracy,
    &surface::SurfaceStudy,
    &dam_break::DamBreak,
    &colliding_columns::CollidingColumns,
    &hydrostatic::Hydrostatic,
    &compressibility::Compressibility,
    &poiseuille::Poiseuille,
    &taylor_green::TaylorGreenStudy,
    &cylinder_wake::CylinderWake,
    &stability::Stability,
];

/// Every registered study.
pub fn registry() -> &'static [&'static dyn Study] {
    REGISTRY
}

/// The study with this id.
pub fn find(id: &str) -> Option<&'static dyn Study> {
    REGISTRY.iter().copied().find(|s| s.id() == id)
}
