//! The flow harness: what every flow study shares, so that a study keeps only its scene
//! parameters, its physics metrics and its figures.
//!
//! A flow study's case goes through four steps, each one call here:
//!
//! 1. **Decode** ([`decode`]): the case's parameters split into the study's own struct and
//!    the [`MethodEntry`] it runs (`method = "<id>"` and the `[parameters.methods]` entries
//!    of `studies/methods.toml`, see [`crate::study::methods`]). Every listed entry is
//!    checked; a swept `methods.<id>.…` key of a method the case does not run is an error.
//! 2. **Resolve** ([`resolve`]): the study states its [`Physics`] (ν, c₀, the reference
//!    speed) and the entry becomes the [`ResolvedMethod`] the solver runs
//!    ([`method`] says what belongs to whom, and refuses every value that would go unused).
//! 3. **Run** ([`FlowRun`]): the simulation of (scene, method, the study's run settings),
//!    stepped with a progress bar, a wall-clock budget and optional VTK frames; per-step
//!    hooks ([`Step`]) and [`Schedule`]s for sampling at times; wall pressure probes
//!    ([`WallPressure`]).
//! 4. **Record** ([`FlowRun::record`]): the standard diagnostics ([`RunStats`]: cost,
//!    a-distribution, compression), the outcome (*unstable at t = …, because …*), the
//!    method's full spec for the report's "Methods as run", and the VTK link.
//!
//! [`method_key`] names a case's method in tables and derived labels (the id, with each
//! swept method field appended: `esph_metric_gain100`); [`slug`] makes a label a file name.
//!
//! Entry points: [`decode`], [`resolve`], [`FlowCase`], [`FlowRun`], [`RunStats`], [`Schedule`],
//! [`WallPressure`], [`estimate`], [`method_key`].

pub mod bins;
pub mod ensemble;
pub mod method;
pub mod probes;
pub mod run;
pub mod schedule;
pub mod stats;

pub use bins::TimeBins;
pub use method::{MethodEntry, Physics, ResolvedMethod, StretchRule};
pub use probes::{PressureProbe, WallPressure};
pub use run::{FlowRun, Step, estimate};
pub use schedule::Schedule;
pub use stats::RunStats;

use crate::study::sweep::format_value;
use crate::study::{Case, InputError};
use serde::de::DeserializeOwned;
use toml::Value;

/// Splits a flow case's parameters into the study's own (`T`, which should deny unknown
/// fields; `method` and `methods` are taken out first) and the method entry the case runs.
pub fn decode<T: DeserializeOwned>(case: &Case) -> Result<(T, MethodEntry), InputError> {
    let mut own = case.clone();
    let id = own.params.remove("method");
    let listed = own.params.remove("methods");
    ensemble::take(&mut own.params).map_err(|m| case.invalid(ensemble::KEY, m))?;
    ensemble::take_replica(&mut own.params).map_err(|m| case.invalid(ensemble::REPLICA_KEY, m))?;
    let params: T = own.decode()?;
    let Some(Value::Table(listed)) = listed else {
        return Err(case.invalid(
            "methods",
            "missing: list the methods this study runs, `[parameters.methods]` with ids of studies/methods.toml",
        ));
    };
    let mut chosen = None;
    let Some(Value::String(id)) = id else {
        return Err(case.invalid(
            "method",
            "missing: the id of the method this case runs (one of [parameters.methods])",
        ));
    };
    for (lid, table) in &listed {
        let Value::Table(table) = table else {
            return Err(case.invalid(&format!("methods.{lid}"), "expected a table"));
        };
        let entry = MethodEntry::parse(lid, table)
            .and_then(|e| e.check_fields().map(|_| e))
            .map_err(|m| case.invalid(&format!("methods.{lid}"), m))?;
        if lid == &id {
            chosen = Some(entry);
        }
    }
    let entry = chosen.ok_or_else(|| {
        case.invalid(
            "method",
            format!(
                "`{id}` is not listed in [parameters.methods] (has: {})",
                listed.keys().cloned().collect::<Vec<_>>().join(", ")
            ),
        )
    })?;
    for (path, _) in &case.swept {
        if let Some(rest) = path.strip_prefix("methods.") {
            let of = rest.split('.').next().unwrap_or("");
            if of != id {
                return Err(InputError::key(
                    &case.file,
                    format!("sweep.{}.{path}", case.group),
                    format!(
                        "case {}: sweeps a field of method `{of}`, but the case runs `{id}`; sweep the fields of the method a group runs (one group per method)",
                        case.label
                    ),
                ));
            }
        }
    }
    Ok((params, entry))
}

/// A decoded flow case: the study's own parameters, the method it runs (completed by the
/// study's physics) and the method's name in tables ([`method_key`]).
#[derive(Clone, Debug)]
pub struct FlowCase<P> {
    /// The study's own parameters.
    pub p: P,
    /// The method.
    pub method: ResolvedMethod,
    /// The method's name in tables and derived labels.
    pub key: String,
}

impl<P> FlowCase<P> {
    /// `case` decoded into `p` running `method`.
    pub fn new(case: &Case, p: P, method: ResolvedMethod) -> Self {
        Self {
            key: method_key(case, &method.id),
            p,
            method,
        }
    }
}

/// Completes `entry` with the study's physics at spacing `dx` (errors name the entry's key),
/// for the case's ensemble member and replica ([`ensemble`]).
pub fn resolve<const D: usize>(
    case: &Case,
    entry: &MethodEntry,
    physics: &Physics,
    dx: f64,
) -> Result<ResolvedMethod, InputError> {
    let mut method = entry
        .resolve::<D>(physics, dx)
        .map_err(|m| case.invalid(&format!("methods.{}", entry.id), m))?;
    let member = match case.params.get(ensemble::KEY) {
        Some(v) => ensemble::member(v).map_err(|m| case.invalid(ensemble::KEY, m))?,
        None => 0,
    };
    let replica =
        ensemble::replica_of(&case.params).map_err(|m| case.invalid(ensemble::REPLICA_KEY, m))?;
    method.start_seed = ensemble::seed(member, replica);
    Ok(method)
}

/// The name of a case's method in tables and derived labels: the id, then for each swept
/// field of that method `_<last path segment><value>` (`esph_metric` with
/// `methods.esph_metric.gain = 100` swept: `esph_metric_gain100`).
pub fn method_key(case: &Case, id: &str) -> String {
    let prefix = format!("methods.{id}.");
    let mut key = id.to_string();
    for (path, value) in &case.swept {
        if let Some(field) = path.strip_prefix(&prefix) {
            let last = field.rsplit('.').next().unwrap_or(field);
            key.push_str(&format!("_{last}{}", format_value(value)));
        }
    }
    key
}

/// A case label as a file-name fragment (`[A-Za-z0-9_]`).
pub fn slug(label: &str) -> String {
    label
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde::Deserialize;
    use std::path::PathBuf;

    #[derive(Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Own {
        re: f64,
    }

    fn case(params: &str, swept: &[(&str, Value)]) -> Case {
        Case {
            index: 0,
            group: "g".into(),
            label: "group=g".into(),
            swept: swept
                .iter()
                .map(|(k, v)| (k.to_string(), v.clone()))
                .collect(),
            params: toml::from_str(params).unwrap(),
            file: PathBuf::from("studies/x.toml"),
            reference_dir: PathBuf::from("reference"),
        }
    }

    const PARAMS: &str = r#"
re = 100.0
method = "b"
[methods.a]
description = "a"
method = "sph"
support_over_dx = 2.0
eos = { kind = "tait" }
[methods.b]
description = "b"
method = "esph"
support_over_dx = 2.0
gain = 3.0
eos = { kind = "tait" }
"#;

    #[test]
    fn a_case_decodes_into_its_parameters_and_method() {
        let c = case(PARAMS, &[("methods.b.gain", Value::Float(3.0))]);
        let (own, entry): (Own, MethodEntry) = decode(&c).unwrap();
        assert_eq!(own.re, 100.0);
        assert_eq!(entry.id, "b");
        assert_eq!(method_key(&c, "b"), "b_gain3");
        let physics = Physics {
            nu: None,
            c0: 10.0,
            reference_speed: 1.0,
        };
        assert_eq!(resolve::<2>(&c, &entry, &physics, 0.1).unwrap().gain(), 3.0);
    }

    #[test]
    fn mismatched_methods_and_sweeps_name_the_key() {
        let wrong_sweep = case(PARAMS, &[("methods.a.support_over_dx", Value::Float(3.0))]);
        let e = decode::<Own>(&wrong_sweep).err().unwrap();
        assert_eq!(
            e.key.as_deref(),
            Some("sweep.g.methods.a.support_over_dx"),
            "{e}"
        );
        let unlisted = case(&PARAMS.replace("method = \"b\"", "method = \"c\""), &[]);
        let e = decode::<Own>(&unlisted).err().unwrap();
        assert_eq!(e.key.as_deref(), Some("parameters.method"), "{e}");
        // A misspelled field fails even in an entry the case does not run.
        let bad_entry = case(
            &PARAMS.replace("method = \"sph\"", "method = \"sph\"\ngian = 3.0"),
            &[],
        );
        let e = decode::<Own>(&bad_entry).err().unwrap();
        assert_eq!(e.key.as_deref(), Some("parameters.methods.a"), "{e}");
        assert!(e.message.contains("gian"), "{e}");
    }
}
