//! The study runner: controlled numerical experiments described by `studies/<id>.toml`.
//!
//! A study is three things joined by its id: a spec file `studies/<id>.toml` (parameters,
//! sweeps, profiles, references and checks), a type implementing [`Study`] in
//! `src/studies/<id_with_underscores>.rs` (behaviour), and one line in the registry
//! [`crate::studies::registry`]. Behaviour lives in Rust, numbers live in TOML: every
//! tolerance a study is judged by is a [`check::CheckSpec`] in its spec, with a `why`.
//!
//! Entry points: [`Study`] (the trait a study implements), [`spec::StudySpec::load`] and
//! [`spec::StudySpec::resolve`] (parse, apply a profile and `--set` overrides, expand sweeps
//! into [`Case`]s), [`validate::validate_run`] (the validation phase before any case runs:
//! [`ranges`], [`reference`](mod@reference), [`budget`], [`lines`]), [`runner::run_study`] (run
//! cases in parallel, costliest first by [`queue`], each within its wall-clock budget, summarise, evaluate checks, write the
//! report atomically), [`fit`] (least-squares slope with a confidence interval),
//! [`baseline`] (regression gate against our own accepted numbers), [`methods`] (the method
//! library `studies/methods.toml` and a study's `[parameters.methods]`), [`cache`] (each
//! case's result stored under a key of everything that decides it, reused by reruns and
//! shared by the processes of a sweep), [`Progress`].
//!
//! Two verdicts, kept apart: a **check** compares a metric with a reference (analytic or
//! published) under a physical tolerance and says pass/fail; a **baseline** compares it with
//! the number we accepted last time under a tight tolerance and says unchanged / improved /
//! regressed. They live in different TOML tables, files and commands.
//!
//! # Study file schema
//!
//! ```toml
//! question = "One line: what the study answers."
//! setup = "Markdown paragraph(s) describing the set-up (optional)."
//!
//! [[methods]]                 # the variants compared (listed in the report; optional;
//! id = "standard"             # flow studies run entries of studies/methods.toml instead)
//! description = "Σ V_j f_j ∇W_ij (Monaghan 1992)"
//!
//! [parameters]                # free-form, decoded by the study (unknown keys are errors)
//! kernel = "cubic_spline"
//! [parameters.lattice]
//! h_over_dx = 2.0
//! [parameters.methods]        # flow studies: library entries run, with overrides (see
//! sph = {}                    # [`methods`]); `method = "sph"` picks one per case
//!
//! [ranges]                    # every numeric parameter's meaningful range (see ranges)
//! "lattice.h_over_dx" = "[1, 5]"
//!
//! [sweep.convergence]         # a sweep group: cartesian product of its lists
//! "lattice.h_over_dx" = [1.5, 2.0]   # dotted paths, or nested tables, name parameters
//! kernel = ["poly6", "cubic_spline"]
//!
//! [profiles.quick]            # `quick` and `full` are required
//! estimated_runtime_s = 5.0
//! parameters = { kernel = "poly6" }          # overrides, type-checked against [parameters]
//! sweep.convergence = { kernel = ["poly6"] }  # replaces listed keys' values in a group
//! skip = ["costly_group"]                     # sweep groups this profile leaves out
//!
//! [[references]]              # external data under reference/ (optional)
//! id = "ghia1982"
//! file = "ghia1982_u.csv"
//! source = "Ghia, Ghia & Shin 1982, JCP 48:387"
//! columns = ["y [1]", "u [1]"]
//!
//! [[checks]]                  # see check::CheckSpec
//! name = "partition_of_unity"
//! metric = "int_w_minus_1"    # `*` wildcards allowed
//! cases = "group=quadrature;kernel=poly6"   # `key=glob` conditions on the case label
//! aggregate = "max_abs"       # each | max | min | max_abs | mean | sum (default each)
//! rule = "abs<="              # <= | >= | abs<= | within | rel_within
//! target = 1e-8
//! tolerance = 0.1             # only for within / rel_within
//! why = "Gauss–Kronrod is converged to 1e-12; anything larger is a wrong constant."
//! reference = "analytic: ∫W dV = 1"         # a [[references]] id, or "analytic: …"
//! on_incomplete = "fail"      # or "inconclusive": a value from a case that did not complete
//! derived = false             # true: the selector names summary metrics, not cases
//! known_failure = "…"         # optional: known to fail (what was measured, which issue);
//!                             # still reported as `fail`, and the quick test requires it to fail
//! profiles = ["full"]         # optional: only these profiles judge it (default: all)
//!
//! [[baselines]]               # regression gate, see baseline::BaselineSpec (optional)
//! metric = "l2.corrected.sincos"
//! cases = "group=convergence"
//! direction = "lower"         # lower | higher | neither is better
//! abs_tol = 1e-15
//! rel_tol = 1e-9
//! spread_factor = 6.0         # optional: a chaotic flow's metric, gated by 6 ensemble spreads
//! why = "Why this metric is gated and why these tolerances."
//!
//! [[series_baselines]]        # a curve in the gate, see baseline_series (optional)
//! series = "front"            # the report's series_front.csv, column y against x
//! x = "T [1]"
//! y = "Z [1]"
//! max_shift = 0.05            # the alignment's largest time shift
//! abs_tol = 1e-9
//! spread_factor = 6.0
//! why = "…"
//! ```
//!
//! Every sweep group yields cases labelled `group=<g>;key=value;key=value` in the order the
//! file lists the keys; that label is the `case` column of every CSV the runner writes.
//!
//! A running case reports through its [`Progress`] (a bar or log lines, the wall-clock
//! budget, the VTK options of the run); a flow case's method spec goes into
//! [`CaseOutput::method`] and is printed under "Methods as run".

pub mod baseline;
pub mod baseline_series;
pub mod budget;
pub mod cache;
pub mod check;
pub mod fit;
pub mod lines;
pub mod methods;
pub mod overrides;
mod progress;
pub mod queue;
pub mod ranges;
pub mod reference;
pub mod runner;
pub mod signal;
pub mod spec;
pub mod sweep;
pub mod validate;

pub use progress::{CaseProgress, LINE_INTERVAL, Progress, VtkOptions};

use crate::report::plot::{FieldPicture, Figure, HeatMap};
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::path::PathBuf;

/// A study's behaviour. Object-safe: the registry holds `&'static dyn Study`.
pub trait Study: Send + Sync {
    /// The study id, equal to the stem of its TOML file (`kernel-normalisation`).
    fn id(&self) -> &'static str;

    /// Decodes and validates one resolved case's parameters (deny unknown keys; an error names
    /// the key and the allowed values). Called for every case before any case runs.
    fn validate(&self, case: &Case) -> Result<(), InputError>;

    /// What one validated case will take (particles, steps, bytes), by arithmetic on its
    /// parameters alone: nothing is allocated, so an absurd input gives a huge estimate that
    /// the budget refuses, never an allocation failure. Called for every case before any
    /// case runs.
    fn estimate(&self, case: &Case) -> Result<budget::Estimate, InputError>;

    /// Case metrics that describe how a case ended (for example a stability map's `stable`),
    /// and so stay meaningful when it did not complete. The runner's `completed`,
    /// `unstable_t`, `unstable_step`, `timed_out_t` and `timed_out_step` always are.
    fn outcome_metrics(&self) -> &'static [&'static str] {
        &[]
    }

    /// Runs one case. Must be deterministic; may itself use rayon.
    fn run_case(&self, case: &Case, progress: &Progress) -> Result<CaseOutput, CaseError>;

    /// Cross-case work: fits, figures, notes. Derived metrics carry their own case labels.
    fn summarise(&self, input: &SummaryInput<'_>) -> Result<Summary, CaseError>;
}

/// One resolved case: the full parameter table with the group's swept values substituted.
#[derive(Clone, Debug)]
pub struct Case {
    /// Position in the expanded case list (results are collected in this order).
    pub index: usize,
    /// The sweep group this case belongs to.
    pub group: String,
    /// `group=<g>;key=value;…`
    pub label: String,
    /// The swept keys of this case with their values, in file order.
    pub swept: Vec<(String, toml::Value)>,
    /// The resolved parameter table.
    pub params: toml::Table,
    /// The spec file, for error messages.
    pub file: PathBuf,
    /// Where the spec's reference files live (`<root>/reference`).
    pub reference_dir: PathBuf,
}

impl Case {
    /// A bad value of the parameter `parameters.<key>` in this case: the error names the file,
    /// the key and the case, and `msg` says what is allowed.
    pub fn invalid(&self, key: &str, msg: impl fmt::Display) -> InputError {
        InputError::key(
            &self.file,
            format!("parameters.{key}"),
            format!("case {}: {msg}", self.label),
        )
    }

    /// Decodes the parameter table into a study's parameter struct (which should use
    /// `#[serde(deny_unknown_fields)]`). Errors name the file, the case and the key as
    /// `parameters.<path>`; the validation phase adds the spec file's line.
    pub fn decode<T: DeserializeOwned>(&self) -> Result<T, InputError> {
        T::deserialize(toml::Value::Table(self.params.clone())).map_err(|e: toml::de::Error| {
            let (key, message) = decode_error_key(&e.to_string());
            InputError {
                file: self.file.clone(),
                key: Some(key),
                line: None,
                message: format!("case {}: {message}", self.label),
            }
        })
    }
}

/// The key a serde error of [`Case::decode`] is about, as `parameters.<path>`, and the
/// message without the `in `path`` suffix. Deserialising from a value, toml names the table
/// a value is in (`… in `lattice.kind``), and an unknown field by name in the message.
fn decode_error_key(text: &str) -> (String, String) {
    let text = text.trim_end();
    let (message, within) = match text.rsplit_once("\nin `") {
        Some((m, rest)) => (m.trim_end(), rest.strip_suffix('`').unwrap_or(rest)),
        None => (text, ""),
    };
    let field = message
        .strip_prefix("unknown field `")
        .and_then(|r| r.split_once('`'))
        .map(|(f, _)| f);
    let mut key = String::from("parameters");
    for part in [within, field.unwrap_or("")] {
        if !part.is_empty() {
            key.push('.');
            key.push_str(part);
        }
    }
    (key, message.to_string())
}

/// Bad input: a malformed spec, an unknown key, a value out of range. Exit status 2.
#[derive(Clone, Debug, PartialEq)]
pub struct InputError {
    /// The file the error is in.
    pub file: PathBuf,
    /// The offending key, as a dotted path, when there is one.
    pub key: Option<String>,
    /// The line of `file` the key is written on, when known.
    pub line: Option<usize>,
    /// What is wrong and what is allowed.
    pub message: String,
}

impl InputError {
    /// An error about `key` in `file`.
    pub fn key(
        file: impl Into<PathBuf>,
        key: impl Into<String>,
        message: impl Into<String>,
    ) -> Self {
        Self {
            file: file.into(),
            key: Some(key.into()),
            line: None,
            message: message.into(),
        }
    }

    /// An error about `file` as a whole.
    pub fn file(file: impl Into<PathBuf>, message: impl Into<String>) -> Self {
        Self {
            file: file.into(),
            key: None,
            line: None,
            message: message.into(),
        }
    }

    /// The same error, citing `line` of its file.
    pub fn at_line(mut self, line: Option<usize>) -> Self {
        self.line = line;
        self
    }
}

impl fmt::Display for InputError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file.display())?;
        if let Some(line) = self.line {
            write!(f, ":{line}")?;
        }
        match &self.key {
            Some(k) => write!(f, ": key `{k}`: {}", self.message),
            None => write!(f, ": {}", self.message),
        }
    }
}

impl std::error::Error for InputError {}

/// A genuine error while running a case or summarising (not a physical blow-up, which is a
/// [`CaseStatus::Unstable`] result). Exit status 1; the study's report is not written.
#[derive(Clone, Debug, PartialEq)]
pub struct CaseError {
    /// The case label, or `summary`.
    pub case: String,
    /// What went wrong.
    pub message: String,
}

impl CaseError {
    /// An error in `case`.
    pub fn new(case: impl Into<String>, message: impl Into<String>) -> Self {
        Self {
            case: case.into(),
            message: message.into(),
        }
    }
}

impl fmt::Display for CaseError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "case {}: {}", self.case, self.message)
    }
}

impl std::error::Error for CaseError {}

/// How a case ended.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum CaseStatus {
    /// Ran to the end.
    Completed,
    /// Stopped early for a physical reason (NaN, density error past a bound, particles lost):
    /// a result, reported, never a panic.
    Unstable {
        /// Simulated time at which it stopped.
        #[serde(with = "crate::exact")]
        t: f64,
        /// Step at which it stopped.
        step: u64,
        /// Why.
        reason: String,
    },
    /// Stopped by the wall-clock budget of a case (`esph run --case-timeout`): a recorded
    /// result that says nothing about the physics.
    TimedOut {
        /// Simulated time reached.
        #[serde(with = "crate::exact")]
        t: f64,
        /// Steps taken.
        step: u64,
        /// The budget, seconds.
        #[serde(with = "crate::exact")]
        limit_s: f64,
    },
}

impl CaseStatus {
    /// Why the case ended early (empty when it completed): the solver's reason, or
    /// `stopped at t = …: wall-clock budget of … s exceeded`.
    pub fn reason(&self) -> String {
        match self {
            CaseStatus::Completed => String::new(),
            CaseStatus::Unstable { reason, .. } => reason.clone(),
            CaseStatus::TimedOut { t, limit_s, .. } => format!(
                "stopped at t = {}: wall-clock budget of {} s exceeded",
                crate::report::fmt_sig(*t, 4),
                crate::report::fmt_num(*limit_s)
            ),
        }
    }

    /// The status as a report-table cell: `ok`, `**unstable** at <time> = <t><unit>, because
    /// <reason>` with `t` to three significant digits (e.g. `time = "τ"`, `unit = " D/U"`), or
    /// `**timed out** at <time> = <t><unit> (stopped at t = …: wall-clock budget of … s exceeded)`.
    pub fn table_cell(&self, time: &str, unit: &str) -> String {
        self.table_cell_scaled(time, 1.0, unit)
    }

    /// [`CaseStatus::table_cell`] with the time shown as `t·scale` (a study's time unit).
    pub fn table_cell_scaled(&self, time: &str, scale: f64, unit: &str) -> String {
        match self {
            CaseStatus::Completed => "ok".to_string(),
            CaseStatus::Unstable { t, reason, .. } => {
                format!(
                    "**unstable** at {time} = {}{unit}, because {reason}",
                    crate::report::fmt_sig(*t * scale, 3)
                )
            }
            CaseStatus::TimedOut { t, .. } => format!(
                "**timed out** at {time} = {}{unit} ({})",
                crate::report::fmt_sig(*t * scale, 3),
                self.reason()
            ),
        }
    }
}

/// One named metric value.
#[derive(Clone, Debug, PartialEq)]
pub struct Metric {
    /// Case label the value belongs to.
    pub case: String,
    /// Metric name (dotted names such as `l2.corrected.linear` are conventional).
    pub name: String,
    /// The value (NaN is allowed and fails every check).
    pub value: f64,
}

/// A long-format table written as `series_<name>.csv` with header `case,<columns…>`.
/// Column names carry units, e.g. `t [s]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Series {
    /// File stem after `series_`.
    pub name: String,
    /// Column names after `case`.
    pub columns: Vec<String>,
    /// (case label, values) rows; each row has `columns.len()` values.
    #[serde(with = "crate::exact")]
    pub rows: Vec<(String, Vec<f64>)>,
}

impl Series {
    /// An empty series with the given columns.
    pub fn new(name: impl Into<String>, columns: &[&str]) -> Self {
        Self {
            name: name.into(),
            columns: columns.iter().map(|c| c.to_string()).collect(),
            rows: Vec::new(),
        }
    }

    /// Appends a row.
    pub fn push(&mut self, case: &str, values: Vec<f64>) {
        self.rows.push((case.to_string(), values));
    }
}

/// The full resolved spec of the method a case ran, printed in the report.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MethodRecord {
    /// The method library id.
    pub id: String,
    /// What it is.
    pub description: String,
    /// The spec as TOML, physics included.
    pub toml: String,
}

/// What one case produces. It serialises exactly ([`crate::exact`]): the case cache
/// ([`cache`]) stores it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CaseOutput {
    /// Metrics of this case, in the order recorded (`wall_s` is added by the runner).
    #[serde(with = "crate::exact")]
    pub metrics: Vec<(String, f64)>,
    /// Series rows of this case (rows carry the case label).
    pub series: Vec<Series>,
    /// How the case ended.
    pub status: CaseStatus,
    /// Extra files of this case written beside the report, as (file name, contents); names
    /// are `[A-Za-z0-9_.-]+` and unique across the study.
    pub files: Vec<(String, String)>,
    /// Pictures of this case (particle snapshots, fields), written as `<name>.svg` and
    /// `<name>.png` beside the report; names unique across the study.
    pub pictures: Vec<FieldPicture>,
    /// The method this case ran (flow studies), for the report's "Methods as run".
    pub method: Option<MethodRecord>,
    /// The case's VTK series (`.pvd`), as a link relative to the report directory.
    pub vtk: Option<String>,
}

impl Default for CaseOutput {
    fn default() -> Self {
        Self {
            metrics: Vec::new(),
            series: Vec::new(),
            status: CaseStatus::Completed,
            files: Vec::new(),
            pictures: Vec::new(),
            method: None,
            vtk: None,
        }
    }
}

impl CaseOutput {
    /// Records a metric.
    pub fn metric(&mut self, name: impl Into<String>, value: f64) {
        self.metrics.push((name.into(), value));
    }

    /// The value of a metric, if recorded.
    pub fn get(&self, name: &str) -> Option<f64> {
        self.metrics.iter().find(|(n, _)| n == name).map(|m| m.1)
    }
}

/// What [`Study::summarise`] sees: every case and its output, in case order.
pub struct SummaryInput<'a> {
    /// The resolved spec (profile, parameters, references).
    pub spec: &'a spec::ResolvedSpec,
    /// Cases in order.
    pub cases: &'a [Case],
    /// Outputs, one per case.
    pub outputs: &'a [CaseOutput],
}

impl SummaryInput<'_> {
    /// (case, output) pairs of one sweep group.
    pub fn group<'s>(&'s self, group: &'s str) -> impl Iterator<Item = (&'s Case, &'s CaseOutput)> {
        self.cases
            .iter()
            .zip(self.outputs)
            .filter(move |(c, _)| c.group == group)
    }
}

/// What [`Study::summarise`] returns.
#[derive(Default)]
pub struct Summary {
    /// Derived metrics (fits, aggregates) with their own case labels; checks see them too.
    pub metrics: Vec<Metric>,
    /// Extra series.
    pub series: Vec<Series>,
    /// Figures, written as `fig_<name>.svg` (and `.png`); their curves are also written as
    /// `series_<name>.csv`.
    pub figures: Vec<Figure>,
    /// Heat maps, written as `fig_<name>.svg` / `.png` with their cells in
    /// `series_<name>.csv`, listed with the figures.
    pub heat_maps: Vec<HeatMap>,
    /// Pictures across cases (e.g. reconstructed contours), written as `<name>.svg` / `.png`
    /// and linked from `markdown`.
    pub pictures: Vec<FieldPicture>,
    /// Markdown for the report's results section.
    pub markdown: String,
    /// Extra files written beside the report (e.g. SVG contours, PLY meshes), as
    /// (file name, contents); names are `[A-Za-z0-9_.-]+` and may be linked from `markdown`.
    pub files: Vec<(String, String)>,
}
