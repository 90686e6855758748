//! The case cache: each case's result stored under a key of everything that decides it, so
//! that a rerun reuses what has not changed and a sweep can be spread over many processes
//! or machines that share one directory.
//!
//! [`key`] says what decides a case (resolved parameters, the method spec it runs, the
//! reference files, the binary's sources and build profile) and hashes it; [`store`] keeps
//! one JSON file per case under `<out>/.cache/<study>/<hash>.json` ([`cache_dir`]). The runner
//! ([`crate::study::runner`]) looks each case up before running it ([`CacheMode`]), stores
//! what it computes, and the report says which cases were reused ([`CaseOrigin`]). A case
//! that timed out is not stored (it says nothing about the physics, and a longer budget may
//! finish it).
//!
//! Entry points: [`CacheMode`], [`CaseOrigin`], [`cache_dir`], [`key::case_keys`],
//! [`store::load`], [`store::store`].

pub mod key;
pub mod store;

pub use key::{CaseKey, build_id, case_keys, parse_case_id};

use std::path::{Path, PathBuf};

/// The cache directory of an output directory: `<out>/.cache`.
pub fn cache_dir(out: &Path) -> PathBuf {
    out.join(".cache")
}

/// How a run uses the cache.
#[derive(Clone, Debug, PartialEq)]
pub enum CacheMode {
    /// Every case runs and nothing is stored (`esph run --vtk`, whose frames only a run
    /// writes; the library's default).
    Off,
    /// Reuse the entries of this directory whose key matches; store what runs.
    Reuse(PathBuf),
    /// Run every case and store it, replacing its entry (`esph run --fresh`).
    Fresh(PathBuf),
}

impl CacheMode {
    /// The directory, when the cache is used.
    pub fn dir(&self) -> Option<&Path> {
        match self {
            CacheMode::Off => None,
            CacheMode::Reuse(d) | CacheMode::Fresh(d) => Some(d),
        }
    }
}

/// Where one case's result in a report came from.
#[derive(Clone, Debug, PartialEq)]
pub struct CaseOrigin {
    /// The case's key, `<study>/<hash>`.
    pub key: String,
    /// Reused from the cache (else computed by this run).
    pub cached: bool,
}
