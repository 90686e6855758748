//! Accuracy baselines: our own accepted numbers, compared with tight tolerances to catch
//! regressions. Not a reference: a baseline says "this is what the code computed when we last
//! looked", never "this is right" (that is what [`super::check`] and `reference/` are for).
//!
//! # Where things live
//!
//! - **Which metrics, which direction, which tolerances, and why**: the `[[baselines]]`
//!   entries of `studies/<id>.toml`, reviewed with the study:
//!
//!   ```toml
//!   [[baselines]]
//!   metric = "l2.corrected.sincos"          # `*` wildcards allowed
//!   cases = "group=convergence"             # `key=glob;…` selector (empty: every case)
//!   direction = "lower"                     # lower | higher | neither: which way is better
//!   spread_factor = 6.0                     # optional: tolerance ≥ 6 × the ensemble spread
//!   abs_tol = 1e-15                         # |value − baseline| ≤ max(abs_tol, rel_tol·|baseline|)
//!   rel_tol = 1e-9
//!   why = "…"                               # why this metric, why these tolerances
//!   ```
//!
//!   A metric belongs to the first entry that selects it. An entry that selects nothing in a
//!   run is an error (a typo must not silently gate nothing); the wall-clock timings (`wall_s`,
//!   the per-pass `pass_wall_s.<pass>`) cannot be selected (they are not deterministic).
//! - **The accepted numbers**: `tests/baselines/<id>.<profile>.csv` with header
//!   `case,metric,value,abs_tol,rel_tol,spread_factor,spread,members`, written only by
//!   `esph baseline accept`. Only the measurements (value, and for an ensemble its spread
//!   and size) are read as the contract: the tolerances and the list of gated metrics are
//!   the spec's (reviewed with the study), so an edited CSV (a tolerance set to `inf`, a
//!   deleted row or file) cannot loosen the gate. The file's tolerance columns record what
//!   was accepted; when they differ from the spec's, a pending file is due and the diff says
//!   so. A spread is a measurement like a value: a hand-edited one shows in review as any
//!   edited value does.
//!
//! # Ensembles: the statistical gate of chaotic flows
//!
//! A deterministic metric (a lattice sum, a damped flow's error) is gated at `rel_tol` ~1e-9
//! to 1e-6. A chaotic flow's metric (a dam-break front, a wake's Strouhal number) moves by
//! far more when the last bits of one `exp` differ between CPUs, because the flow amplifies
//! them. Its entry gives `spread_factor = k`, and the baseline stores, instead of one run's
//! value, the mean and sample standard deviation s of an **ensemble**: the study run as
//! members 0 … n−1 ([`crate::harness::ensemble`]: member m > 0 starts with the fluid
//! displaced by ±1e-8·Δx, seeded with m; `esph baseline ensemble`, [`ensemble_rows`]). The
//! tolerance is `max(abs_tol, rel_tol·|mean|, k·s)`. On the machine that measured it the run
//! is member 0 and so within the ensemble by construction; on another CPU it is a fresh
//! draw, which falls outside k·s with probability 2·P(T_{n−1} > k/√(1 + 1/n)) for normal
//! scatter (k = 6, n = 6: 3e-3). A change of the method that moves the metric by more than
//! k·s regresses; one that does not could not be told from a CPU change. Such a row is
//! accepted only from an ensemble of at least [`MIN_MEMBERS`] runs: a changed value from
//! one `baseline diff` run is proposed with `members = 1`, which [`accept_all`] refuses.
//!
//! # Verdicts
//!
//! Per (case, metric): `unchanged` (within the spec's tolerance), `improved` / `regressed`
//! (outside it, in the declared better / worse direction; a NaN where the baseline is a
//! number is `regressed`), `new` (selected by the spec but not in the baseline file, or no
//! file at all), `missing` (in the baseline but not produced, or no longer selected).
//! `regressed`, `missing` and `new` fail: a metric the spec gates must have an accepted value.
//!
//! Any verdict other than `unchanged`, or file tolerances that differ from the spec's, makes
//! a pending file `<baseline>.csv.new` beside the baseline: unchanged rows keep their accepted
//! value (so many small changes, each within tolerance, cannot drift the baseline), the others
//! take the new value, missing rows are dropped. When everything is unchanged a stale pending
//! file is removed. Nothing is written when the `CI` environment variable is set to a true
//! value ([`in_ci`]). [`accept_all`] promotes pending files all or nothing.
//!
//! Entry points: [`BaselineSpec`], [`diff_study`], [`accept_all`], [`compare`], [`Status`],
//! [`in_ci`].

use super::baseline_series::{current_distances, curves_path, read_curves};
use super::check::{case_matches, glob};
use super::spec::StudySpec;
use super::{InputError, Metric};
use crate::report::csv_out::{read_metrics, read_provenance};
use crate::report::{fmt_num, fmt_sig};
use serde::{Deserialize, Serialize};
use std::collections::{HashMap, HashSet};
use std::fmt;
use std::path::{Path, PathBuf};

/// Where baseline files live, relative to the project directory.
pub const BASELINE_DIR: &str = "tests/baselines";

/// The header of a baseline file.
pub const HEADER: [&str; 8] = [
    "case",
    "metric",
    "value",
    "abs_tol",
    "rel_tol",
    "spread_factor",
    "spread",
    "members",
];

/// The fewest members an ensemble-gated row may be accepted from: with two the sample
/// spread is one difference, too noisy to scale a tolerance by.
pub const MIN_MEMBERS: u64 = 3;

/// Which way a metric gets better.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Direction {
    /// Smaller is better (errors, costs).
    Lower,
    /// Larger is better (convergence orders).
    Higher,
    /// No better side (a ratio whose ideal is 1, a time of impact): any move outside the
    /// tolerance is a regression.
    Neither,
}

/// One `[[baselines]]` entry of a study file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BaselineSpec {
    /// Metric name pattern (`*` wildcards).
    pub metric: String,
    /// Case selector `key=glob;…`; empty selects every case.
    #[serde(default)]
    pub cases: String,
    /// Which way is better.
    pub direction: Direction,
    /// Absolute tolerance.
    pub abs_tol: f64,
    /// Tolerance relative to the accepted value.
    pub rel_tol: f64,
    /// For metrics that scatter under round-off (chaotic flows): the tolerance is also at
    /// least this multiple of the spread of an ensemble of perturbed runs, which the file
    /// records (`esph baseline ensemble`, [`ensemble_rows`]). Absent: a deterministic metric.
    #[serde(default)]
    pub spread_factor: Option<f64>,
    /// Why this metric is gated and why these tolerances.
    pub why: String,
}

impl BaselineSpec {
    /// Consistency of the entry itself.
    pub fn validate(&self) -> Result<(), String> {
        for (name, t) in [("abs_tol", self.abs_tol), ("rel_tol", self.rel_tol)] {
            if !t.is_finite() || t < 0.0 {
                return Err(format!("`{name}` = {t} must be finite and ≥ 0"));
            }
        }
        if let Some(k) = self.spread_factor
            && !(k.is_finite() && k > 0.0 && k <= 100.0)
        {
            return Err(format!(
                "`spread_factor` = {k} must be in (0, 100]: the tolerance in ensemble spreads"
            ));
        }
        if let Some(timing) = ["wall_s", "pass_wall_s.forces"]
            .into_iter()
            .find(|t| glob(&self.metric, t))
        {
            return Err(format!(
                "`metric = \"{}\"` selects `{timing}`, a wall-clock timing, which is not \
                 deterministic; gate a deterministic cost such as `pair_evaluations` instead",
                self.metric
            ));
        }
        if self.why.trim().is_empty() {
            return Err("`why` must say why this metric and these tolerances".into());
        }
        Ok(())
    }
}

/// One row of a baseline file.
#[derive(Clone, Debug, PartialEq)]
pub struct BaselineRow {
    /// Case label.
    pub case: String,
    /// Metric name.
    pub metric: String,
    /// Accepted value.
    pub value: f64,
    /// Absolute tolerance.
    pub abs_tol: f64,
    /// Relative tolerance.
    pub rel_tol: f64,
    /// Tolerance in ensemble spreads (0: a deterministic metric).
    pub spread_factor: f64,
    /// The ensemble's sample standard deviation (0 for a single run).
    pub spread: f64,
    /// How many runs the value and spread come from (1: a single run).
    pub members: u64,
}

impl BaselineRow {
    /// `max(abs_tol, rel_tol·|value|, spread_factor·spread)`.
    pub fn tolerance(&self) -> f64 {
        self.abs_tol
            .max(self.rel_tol * self.value.abs())
            .max(self.spread_factor * self.spread)
    }

    /// Whether the spec gates this row by an ensemble's spread.
    pub fn is_ensemble(&self) -> bool {
        self.spread_factor > 0.0
    }
}

/// `tests/baselines/<id>.<profile>.csv` under `dir`.
pub fn baseline_path(dir: &Path, study: &str, profile: &str) -> PathBuf {
    dir.join(format!("{study}.{profile}.csv"))
}

/// The pending file beside a baseline: `<file>.new`.
pub fn pending_path(baseline: &Path) -> PathBuf {
    let mut s = baseline.as_os_str().to_owned();
    s.push(".new");
    PathBuf::from(s)
}

/// Whether the `CI` environment variable is set to a true value: then nothing is written.
/// Unset, empty, `0`, `false`, `no` and `off` (any case) are false; anything else (`true`,
/// `1`, a CI system's name) is true.
pub fn in_ci() -> bool {
    ci_value_is_true(std::env::var_os("CI").as_deref().and_then(|v| v.to_str()))
}

/// Whether a value of the `CI` variable counts as set ([`in_ci`]).
pub fn ci_value_is_true(value: Option<&str>) -> bool {
    match value.map(|v| v.trim().to_ascii_lowercase()) {
        None => false,
        Some(v) => !matches!(v.as_str(), "" | "0" | "false" | "no" | "off"),
    }
}

/// A CSV reader of `path` whose header must be `header` (the baseline and curves files).
pub fn open_with_header(
    path: &Path,
    header: &[&str],
) -> Result<csv::Reader<std::fs::File>, InputError> {
    let err = |m: String| InputError::file(path, m);
    let mut r = csv::Reader::from_path(path).map_err(|e| err(e.to_string()))?;
    let headers = r.headers().map_err(|e| err(e.to_string()))?.clone();
    if headers.iter().collect::<Vec<_>>() != header {
        return Err(err(format!(
            "header is `{}`, expected `{}`",
            headers.iter().collect::<Vec<_>>().join(","),
            header.join(",")
        )));
    }
    Ok(r)
}

/// Reads a baseline file; a missing file is an empty baseline.
pub fn read_baseline(path: &Path) -> Result<Vec<BaselineRow>, InputError> {
    if !path.exists() {
        return Ok(Vec::new());
    }
    let err = |m: String| InputError::file(path, m);
    let mut r = open_with_header(path, &HEADER)?;
    let mut rows = Vec::new();
    let mut seen = HashSet::new();
    for (i, rec) in r.records().enumerate() {
        let line = i + 2;
        let rec = rec.map_err(|e| err(format!("line {line}: {e}")))?;
        let bad = |col: usize, e: String| {
            err(format!(
                "line {line}: `{}` = `{}`: {e}",
                HEADER[col], &rec[col]
            ))
        };
        let num = |col: usize| rec[col].parse::<f64>().map_err(|e| bad(col, e.to_string()));
        let row = BaselineRow {
            case: rec[0].to_string(),
            metric: rec[1].to_string(),
            value: num(2)?,
            abs_tol: num(3)?,
            rel_tol: num(4)?,
            spread_factor: num(5)?,
            spread: num(6)?,
            members: rec[7].parse::<u64>().map_err(|e| bad(7, e.to_string()))?,
        };
        if !(row.spread.is_finite() && row.spread >= 0.0) || row.members == 0 {
            return Err(bad(
                6,
                "the spread must be finite and ≥ 0, and members ≥ 1".into(),
            ));
        }
        if !seen.insert((row.case.clone(), row.metric.clone())) {
            return Err(err(format!(
                "line {line}: ({}, {}) appears twice",
                row.case, row.metric
            )));
        }
        rows.push(row);
    }
    Ok(rows)
}

/// Writes a baseline file (through a temporary file and a rename).
pub fn write_baseline(path: &Path, rows: &[BaselineRow]) -> Result<(), String> {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    }
    let tmp = pending_path(path).with_extension(format!("tmp-{}", std::process::id()));
    let e = |e: csv::Error| format!("{}: {e}", tmp.display());
    let mut w = csv::Writer::from_path(&tmp).map_err(e)?;
    w.write_record(HEADER).map_err(e)?;
    for r in rows {
        w.write_record([
            r.case.as_str(),
            r.metric.as_str(),
            &fmt_num(r.value),
            &fmt_num(r.abs_tol),
            &fmt_num(r.rel_tol),
            &fmt_num(r.spread_factor),
            &fmt_num(r.spread),
            &r.members.to_string(),
        ])
        .map_err(e)?;
    }
    w.flush().map_err(|e| format!("{}: {e}", tmp.display()))?;
    drop(w);
    std::fs::rename(&tmp, path).map_err(|e| format!("{}: {e}", path.display()))
}

/// A metric of the run selected by a `[[baselines]]` entry: its current value with the
/// entry's tolerances and direction.
#[derive(Clone, Debug, PartialEq)]
pub struct Selected {
    /// Current value and the spec's tolerances.
    pub row: BaselineRow,
    /// Which way is better.
    pub direction: Direction,
}

/// The metrics of a run selected by `specs`, in run order. Errors (as `(entry index,
/// message)`) when an entry selects nothing.
pub fn select(
    specs: &[BaselineSpec],
    metrics: &[Metric],
) -> Result<Vec<Selected>, (usize, String)> {
    let mut used = vec![0usize; specs.len()];
    let mut out = Vec::new();
    for m in metrics {
        let hit = specs
            .iter()
            .position(|s| glob(&s.metric, &m.name) && case_matches(&s.cases, &m.case));
        if let Some(i) = hit {
            used[i] += 1;
            let s = &specs[i];
            out.push(Selected {
                row: BaselineRow {
                    case: m.case.clone(),
                    metric: m.name.clone(),
                    value: m.value,
                    abs_tol: s.abs_tol,
                    rel_tol: s.rel_tol,
                    spread_factor: s.spread_factor.unwrap_or(0.0),
                    spread: 0.0,
                    members: 1,
                },
                direction: s.direction,
            });
        }
    }
    if let Some(i) = used.iter().position(|&n| n == 0) {
        let s = &specs[i];
        return Err((
            i,
            format!(
                "selects no metric of the run (metric `{}` in cases `{}`), or only metrics an \
                 earlier entry already selected",
                s.metric, s.cases
            ),
        ));
    }
    Ok(out)
}

/// A per-metric verdict against the baseline.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Status {
    /// Within the accepted tolerance.
    Unchanged,
    /// Outside it, in the better direction.
    Improved,
    /// Outside it, in the worse direction (fails).
    Regressed,
    /// Selected, but not in the baseline.
    New,
    /// In the baseline, but not produced or no longer selected (fails).
    Missing,
}

impl Status {
    /// Every status, in the order summaries list them.
    pub const ALL: [Status; 5] = [
        Status::Unchanged,
        Status::Improved,
        Status::Regressed,
        Status::New,
        Status::Missing,
    ];

    /// Whether this verdict fails the gate: a regression, a lost metric, or a gated metric
    /// with no accepted value.
    pub fn fails(self) -> bool {
        matches!(self, Status::Regressed | Status::Missing | Status::New)
    }
}

impl fmt::Display for Status {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.pad(match self {
            Status::Unchanged => "unchanged",
            Status::Improved => "improved",
            Status::Regressed => "regressed",
            Status::New => "new",
            Status::Missing => "missing",
        })
    }
}

/// One line of a diff.
#[derive(Clone, Debug, PartialEq)]
pub struct DiffRow {
    /// Case label.
    pub case: String,
    /// Metric name.
    pub metric: String,
    /// Verdict.
    pub status: Status,
    /// Accepted value, if any.
    pub baseline: Option<f64>,
    /// Current value, if any.
    pub current: Option<f64>,
    /// The tolerance the comparison used (the accepted one), if compared.
    pub tolerance: Option<f64>,
    /// Extra information (why missing, changed tolerances).
    pub note: Option<String>,
}

/// The comparison of a run with a baseline.
#[derive(Clone, Debug, PartialEq)]
pub struct Diff {
    /// Baseline rows in file order that were compared or missing, then new rows, in run order.
    pub rows: Vec<DiffRow>,
    /// What the baseline file would become on acceptance.
    pub proposed: Vec<BaselineRow>,
    /// Whether `proposed` differs from the baseline (a pending file is due).
    pub pending: bool,
}

impl Diff {
    /// Whether any row fails the gate.
    pub fn failed(&self) -> bool {
        self.rows.iter().any(|r| r.status.fails())
    }

    /// Number of rows with `status`.
    pub fn count(&self, status: Status) -> usize {
        self.rows.iter().filter(|r| r.status == status).count()
    }
}

fn verdict(b: f64, v: f64, tol: f64, dir: Direction) -> Status {
    match (b.is_nan(), v.is_nan()) {
        (true, true) => Status::Unchanged,
        (false, true) => Status::Regressed,
        (true, false) => Status::Improved,
        (false, false) if (v - b).abs() <= tol => Status::Unchanged,
        (false, false) => {
            let better = match dir {
                Direction::Lower => v < b,
                Direction::Higher => v > b,
                Direction::Neither => false,
            };
            if better {
                Status::Improved
            } else {
                Status::Regressed
            }
        }
    }
}

/// The accepted row `b` (its value and ensemble) under the spec's tolerances of `current`.
fn accepted_under_spec(b: &BaselineRow, current: &BaselineRow) -> BaselineRow {
    BaselineRow {
        value: b.value,
        spread: b.spread,
        members: b.members,
        ..current.clone()
    }
}

/// The rows an ensemble of runs of one study proposes (`esph baseline ensemble`):
/// `members[m]` holds member m's metrics ([`crate::harness::ensemble`]; member 0 is the run
/// as specified). A row the spec gates by spread (`spread_factor`) gets the members' mean
/// as its value, their sample standard deviation as its spread and their count; any other
/// row takes member 0's value, as `esph baseline diff` would propose it. Every member must
/// produce every selected metric, and a metric that is NaN (an unstable case) in some
/// members but not in all cannot be gated: both are errors naming the metric.
pub fn ensemble_rows(
    specs: &[BaselineSpec],
    members: &[Vec<Metric>],
) -> Result<Vec<BaselineRow>, String> {
    let n = members.len();
    if (n as u64) < MIN_MEMBERS {
        return Err(format!(
            "{n} members: an ensemble needs at least {MIN_MEMBERS}"
        ));
    }
    let chosen: Vec<Vec<Selected>> = members
        .iter()
        .enumerate()
        .map(|(m, metrics)| {
            select(specs, metrics).map_err(|(i, e)| format!("member {m}: baselines[{i}] {e}"))
        })
        .collect::<Result<_, _>>()?;
    let index: Vec<HashMap<(&str, &str), f64>> = chosen
        .iter()
        .map(|sel| {
            sel.iter()
                .map(|s| ((s.row.case.as_str(), s.row.metric.as_str()), s.row.value))
                .collect()
        })
        .collect();
    let mut rows = Vec::new();
    for s in &chosen[0] {
        let key = (s.row.case.as_str(), s.row.metric.as_str());
        let mut row = s.row.clone();
        if row.is_ensemble() {
            let values: Vec<f64> = index
                .iter()
                .enumerate()
                .map(|(m, ix)| {
                    ix.get(&key).copied().ok_or_else(|| {
                        format!(
                            "member {m} does not produce {} [{}], member 0 does (a case \
                             that fails in some members only, say): a metric the \
                             perturbation decides cannot be gated",
                            key.1, key.0
                        )
                    })
                })
                .collect::<Result<_, _>>()?;
            let nan = values.iter().filter(|v| v.is_nan()).count();
            if nan == n {
                row.value = f64::NAN;
                row.spread = 0.0;
            } else if nan > 0 {
                return Err(format!(
                    "{} [{}] is NaN in {nan} of {n} members (an unstable case in some, not \
                     all): a metric the perturbation decides cannot be gated",
                    key.1, key.0
                ));
            } else {
                let mean = values.iter().sum::<f64>() / n as f64;
                let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
                row.value = mean;
                row.spread = var.sqrt();
            }
            row.members = n as u64;
        }
        rows.push(row);
    }
    Ok(rows)
}

/// Compares the selected metrics of a run with the accepted rows. `metrics` (every metric of
/// the run) only serves to say why a row is missing.
pub fn compare(baseline: &[BaselineRow], selected: &[Selected], metrics: &[Metric]) -> Diff {
    let current: HashMap<(&str, &str), &Selected> = selected
        .iter()
        .map(|s| ((s.row.case.as_str(), s.row.metric.as_str()), s))
        .collect();
    let produced: HashSet<(&str, &str)> = metrics
        .iter()
        .map(|m| (m.case.as_str(), m.name.as_str()))
        .collect();
    let accepted: HashMap<(&str, &str), &BaselineRow> = baseline
        .iter()
        .map(|b| ((b.case.as_str(), b.metric.as_str()), b))
        .collect();
    let mut rows = Vec::new();
    let mut pending = false;
    for b in baseline {
        let key = (b.case.as_str(), b.metric.as_str());
        match current.get(&key) {
            None => {
                pending = true;
                let why = if produced.contains(&key) {
                    "no longer selected by a [[baselines]] entry"
                } else {
                    "not produced by the run"
                };
                rows.push(DiffRow {
                    case: b.case.clone(),
                    metric: b.metric.clone(),
                    status: Status::Missing,
                    baseline: Some(b.value),
                    current: None,
                    tolerance: None,
                    note: Some(why.into()),
                });
            }
            Some(s) => {
                let tol = accepted_under_spec(b, &s.row).tolerance();
                let status = verdict(b.value, s.row.value, tol, s.direction);
                let retuned = s.row.abs_tol != b.abs_tol
                    || s.row.rel_tol != b.rel_tol
                    || s.row.spread_factor != b.spread_factor;
                pending |= status != Status::Unchanged || retuned;
                let mut notes = Vec::new();
                if s.row.is_ensemble() {
                    notes.push(format!(
                        "ensemble of {}: spread {}, tolerance {}× spread",
                        b.members,
                        fmt_sig(b.spread, 2),
                        fmt_num(s.row.spread_factor)
                    ));
                }
                if retuned {
                    notes.push(format!(
                        "compared with the spec's tolerances abs {} rel {} spread_factor {}; the file records abs {} rel {} spread_factor {}",
                        fmt_num(s.row.abs_tol),
                        fmt_num(s.row.rel_tol),
                        fmt_num(s.row.spread_factor),
                        fmt_num(b.abs_tol),
                        fmt_num(b.rel_tol),
                        fmt_num(b.spread_factor)
                    ));
                }
                if s.row.is_ensemble() && status != Status::Unchanged {
                    notes.push(
                        "an ensemble-gated value is accepted only from a new ensemble \
                         (`esph baseline ensemble`)"
                            .into(),
                    );
                }
                rows.push(DiffRow {
                    case: b.case.clone(),
                    metric: b.metric.clone(),
                    status,
                    baseline: Some(b.value),
                    current: Some(s.row.value),
                    tolerance: Some(tol),
                    note: (!notes.is_empty()).then(|| notes.join("; ")),
                });
            }
        }
    }
    let mut proposed = Vec::new();
    for s in selected {
        let key = (s.row.case.as_str(), s.row.metric.as_str());
        let mut row = s.row.clone();
        match accepted.get(&key) {
            Some(b) => {
                let kept = accepted_under_spec(b, &s.row);
                if verdict(b.value, s.row.value, kept.tolerance(), s.direction) == Status::Unchanged
                {
                    row = kept;
                }
            }
            None => {
                pending = true;
                rows.push(DiffRow {
                    case: row.case.clone(),
                    metric: row.metric.clone(),
                    status: Status::New,
                    baseline: None,
                    current: Some(row.value),
                    tolerance: None,
                    note: None,
                });
            }
        }
        proposed.push(row);
    }
    Diff {
        rows,
        proposed,
        pending,
    }
}

/// What happened to the pending file.
#[derive(Clone, Debug, PartialEq)]
pub enum PendingFile {
    /// Nothing pending, none there.
    None,
    /// Written (or overwritten).
    Written(PathBuf),
    /// Everything unchanged: a stale pending file was removed.
    RemovedStale(PathBuf),
    /// Due, but `CI` is set: not written.
    SkippedInCi(PathBuf),
}

/// The baseline diff of one study.
#[derive(Clone, Debug)]
pub struct StudyDiff {
    /// Study id.
    pub study: String,
    /// The baseline file (which may not exist yet).
    pub baseline_file: PathBuf,
    /// Whether the baseline file exists.
    pub baseline_exists: bool,
    /// The comparison.
    pub diff: Diff,
    /// The pending file's fate.
    pub pending: PendingFile,
}

/// Compares the report of `spec`'s study under `reports` with its baseline under `baselines`
/// for `profile`, and writes, refreshes or removes the pending file (unless `ci`).
///
/// Bad input (exit status 2): no report, a report of another profile, with `--set`
/// overrides, or of an edited spec (its hash differs); a malformed baseline file; a
/// `[[baselines]]` entry that selects nothing.
pub fn diff_study(
    spec: &StudySpec,
    reports: &Path,
    baselines: &Path,
    profile: &str,
    ci: bool,
) -> Result<StudyDiff, InputError> {
    let dir = reports.join(&spec.id);
    let metrics_file = dir.join("metrics.csv");
    if !metrics_file.is_file() {
        return Err(InputError::file(
            &metrics_file,
            format!(
                "no report: run `esph run {} --profile {profile} --out {}` first",
                spec.id,
                reports.display()
            ),
        ));
    }
    let prov_file = dir.join("provenance.csv");
    let prov = read_provenance(&prov_file).map_err(|e| {
        InputError::file(
            &prov_file,
            format!("{e} (reports written before provenance.csv existed must be re-run)"),
        )
    })?;
    let get = |k: &str| {
        prov.iter()
            .find(|(key, _)| key == k)
            .map(|(_, v)| v.as_str())
            .unwrap_or("")
    };
    if get("profile") != profile {
        return Err(InputError::key(
            &prov_file,
            "profile",
            format!(
                "the report is of profile `{}`, the baseline asked for is `{profile}`: re-run \
                 with `--profile {profile}` or pass `--profile {}`",
                get("profile"),
                get("profile")
            ),
        ));
    }
    if !get("overrides").is_empty() {
        return Err(InputError::key(
            &prov_file,
            "overrides",
            format!(
                "the run used `--set {}`; baselines compare unmodified runs",
                get("overrides")
            ),
        ));
    }
    let resolved = spec.resolve(profile, &[], Path::new("reference"))?;
    if get("spec_hash") != resolved.hash {
        return Err(InputError::key(
            &prov_file,
            "spec_hash",
            format!(
                "the report was made from another version of {} (hash {}, now {}): re-run it",
                spec.file.display(),
                get("spec_hash"),
                resolved.hash
            ),
        ));
    }
    let mut metrics =
        read_metrics(&metrics_file).map_err(|e| InputError::file(&metrics_file, e))?;
    let curves_file = curves_path(baselines, &spec.id, profile);
    let curves = read_curves(&curves_file)?;
    metrics.extend(
        current_distances(&spec.series_baselines, &dir, &curves)
            .map_err(|e| InputError::file(&curves_file, e))?,
    );
    let mut gates = spec.baselines.clone();
    gates.extend(spec.series_baselines.iter().map(|s| s.as_baseline()));
    let selected = select(&gates, &metrics).map_err(|(i, m)| {
        let key = match i.checked_sub(spec.baselines.len()) {
            None => format!("baselines[{i}]"),
            Some(j) => format!("series_baselines[{j}]"),
        };
        InputError::key(&spec.file, key, m)
    })?;
    let baseline_file = baseline_path(baselines, &spec.id, profile);
    let accepted = read_baseline(&baseline_file)?;
    let diff = compare(&accepted, &selected, &metrics);
    let pending_file = pending_path(&baseline_file);
    let io = |e: String| InputError::file(&pending_file, e);
    let pending = if diff.pending {
        if ci {
            PendingFile::SkippedInCi(pending_file)
        } else {
            write_baseline(&pending_file, &diff.proposed).map_err(io)?;
            PendingFile::Written(pending_file)
        }
    } else if pending_file.exists() && !ci {
        std::fs::remove_file(&pending_file).map_err(|e| io(e.to_string()))?;
        PendingFile::RemovedStale(pending_file)
    } else {
        PendingFile::None
    };
    Ok(StudyDiff {
        study: spec.id.clone(),
        baseline_exists: baseline_file.exists(),
        baseline_file,
        diff,
        pending,
    })
}

/// Promotes `<baseline>.new` to `<baseline>` for every study of `studies` and `profile`, all
/// or nothing: refused when `ci`; every pending file must exist and parse before any is
/// promoted, and a failed rename puts back the files already promoted.
pub fn accept_all(
    baselines: &Path,
    studies: &[String],
    profile: &str,
    ci: bool,
) -> Result<Vec<PathBuf>, String> {
    if ci {
        return Err(
            "the CI environment variable is set: `baseline accept` writes nothing in CI".into(),
        );
    }
    let mut problems = Vec::new();
    let mut moves = Vec::new();
    for study in studies {
        let target = baseline_path(baselines, study, profile);
        let pending = pending_path(&target);
        if !pending.is_file() {
            problems.push(format!(
                "{}: nothing pending; `esph baseline diff {study} --profile {profile}` writes it \
                 when a run differs from the baseline",
                pending.display()
            ));
            continue;
        }
        match read_baseline(&pending) {
            Err(e) => {
                problems.push(e.to_string());
                continue;
            }
            Ok(rows) => {
                let single: Vec<String> = rows
                    .iter()
                    .filter(|r| r.is_ensemble() && r.members < MIN_MEMBERS)
                    .map(|r| format!("{} [{}]", r.metric, r.case))
                    .collect();
                if !single.is_empty() {
                    problems.push(format!(
                        "{}: {} gated by an ensemble's spread but measured by fewer than \
                         {MIN_MEMBERS} runs ({}); `esph baseline ensemble {study} --profile \
                         {profile}` measures them",
                        pending.display(),
                        if single.len() == 1 {
                            "a row is"
                        } else {
                            "rows are"
                        },
                        single.join(", ")
                    ));
                    continue;
                }
            }
        }
        let previous = std::fs::read(&target).ok();
        moves.push((pending, target, previous));
        let curves = curves_path(baselines, study, profile);
        let curves_pending = pending_path(&curves);
        if curves_pending.is_file() {
            if let Err(e) = read_curves(&curves_pending) {
                problems.push(e.to_string());
                continue;
            }
            let previous = std::fs::read(&curves).ok();
            moves.push((curves_pending, curves, previous));
        }
    }
    if !problems.is_empty() {
        return Err(format!("nothing accepted: {}", problems.join("; ")));
    }
    let mut done: Vec<&(PathBuf, PathBuf, Option<Vec<u8>>)> = Vec::new();
    for m in &moves {
        let (pending, target, _) = m;
        if let Err(e) = std::fs::rename(pending, target) {
            for (p, t, previous) in done {
                let _ = std::fs::rename(t, p);
                if let Some(bytes) = previous {
                    let _ = std::fs::write(t, bytes);
                }
            }
            return Err(format!(
                "{}: {e}; nothing accepted (the files already promoted were put back)",
                target.display()
            ));
        }
        done.push(m);
    }
    Ok(moves.into_iter().map(|(_, t, _)| t).collect())
}

/// Every pending file under `baselines` for `profile`, as study ids (sorted).
pub fn pending_studies(baselines: &Path, profile: &str) -> Vec<String> {
    let suffix = format!(".{profile}.csv.new");
    let mut out: Vec<String> = std::fs::read_dir(baselines)
        .into_iter()
        .flatten()
        .filter_map(|e| e.ok())
        .filter_map(|e| {
            e.file_name()
                .to_str()
                .and_then(|n| n.strip_suffix(&suffix))
                .map(str::to_string)
        })
        .collect();
    out.sort();
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(case: &str, metric: &str, value: f64) -> BaselineRow {
        BaselineRow {
            case: case.into(),
            metric: metric.into(),
            value,
            abs_tol: 0.0,
            rel_tol: 1e-9,
            spread_factor: 0.0,
            spread: 0.0,
            members: 1,
        }
    }

    fn sel(case: &str, metric: &str, value: f64, direction: Direction) -> Selected {
        Selected {
            row: row(case, metric, value),
            direction,
        }
    }

    fn m(case: &str, name: &str, value: f64) -> Metric {
        Metric {
            case: case.into(),
            name: name.into(),
            value,
        }
    }

    #[test]
    fn verdicts_follow_the_direction_and_tolerance() {
        use Direction::*;
        assert_eq!(verdict(1.0, 1.0 + 5e-10, 1e-9, Lower), Status::Unchanged);
        assert_eq!(verdict(1.0, 1.1, 1e-9, Lower), Status::Regressed);
        assert_eq!(verdict(1.0, 0.9, 1e-9, Lower), Status::Improved);
        assert_eq!(verdict(2.0, 2.1, 1e-9, Higher), Status::Improved);
        assert_eq!(verdict(2.0, 1.9, 1e-9, Higher), Status::Regressed);
        assert_eq!(verdict(2.0, 1.9, 1e-9, Neither), Status::Regressed);
        assert_eq!(verdict(2.0, 2.1, 1e-9, Neither), Status::Regressed);
        assert_eq!(verdict(2.0, 2.0, 1e-9, Neither), Status::Unchanged);
        assert_eq!(verdict(1.0, f64::NAN, 1e-9, Lower), Status::Regressed);
        assert_eq!(verdict(f64::NAN, f64::NAN, 1e-9, Lower), Status::Unchanged);
    }

    #[test]
    fn compare_reports_every_status_and_proposes_without_drift() {
        let base = vec![
            row("c1", "err", 1.0),
            row("c2", "err", 1.0),
            row("c3", "err", 1.0),
            row("c4", "err", 1.0),
        ];
        let current = vec![
            sel("c1", "err", 1.0 + 1e-12, Direction::Lower),
            sel("c2", "err", 0.5, Direction::Lower),
            sel("c3", "err", 2.0, Direction::Lower),
            sel("c5", "err", 3.0, Direction::Lower),
        ];
        let metrics = vec![m("c4", "err", 1.0)];
        let d = compare(&base, &current, &metrics);
        let statuses: Vec<Status> = d.rows.iter().map(|r| r.status).collect();
        assert_eq!(
            statuses,
            [
                Status::Unchanged,
                Status::Improved,
                Status::Regressed,
                Status::Missing,
                Status::New
            ]
        );
        assert!(d.failed() && d.pending);
        assert_eq!(
            d.rows[3].note.as_deref(),
            Some("no longer selected by a [[baselines]] entry")
        );
        let proposed: Vec<(&str, f64)> = d
            .proposed
            .iter()
            .map(|r| (r.case.as_str(), r.value))
            .collect();
        assert_eq!(
            proposed,
            [("c1", 1.0), ("c2", 0.5), ("c3", 2.0), ("c5", 3.0)],
            "unchanged rows keep the accepted value; missing ones are dropped"
        );
    }

    #[test]
    fn identical_runs_leave_nothing_pending_and_tolerance_edits_do() {
        let base = vec![row("c", "err", 1.0)];
        let d = compare(&base, &[sel("c", "err", 1.0, Direction::Lower)], &[]);
        assert!(!d.pending && !d.failed());
        let mut s = sel("c", "err", 1.0, Direction::Lower);
        s.row.rel_tol = 1e-6;
        let d = compare(&base, &[s], &[]);
        assert!(d.pending && !d.failed());
        assert!(
            d.rows[0]
                .note
                .as_deref()
                .unwrap()
                .contains("spec's tolerances")
        );
    }

    #[test]
    fn selection_takes_the_first_entry_and_rejects_empty_entries() {
        let spec = |metric: &str, cases: &str| BaselineSpec {
            metric: metric.into(),
            cases: cases.into(),
            direction: Direction::Lower,
            abs_tol: 0.0,
            rel_tol: 1e-9,
            spread_factor: None,
            why: "w".into(),
        };
        let metrics = vec![m("group=a;x=1", "err", 1.0), m("group=b;x=1", "err", 2.0)];
        let s = select(&[spec("err", "group=a"), spec("e*", "")], &metrics).unwrap();
        assert_eq!(s.len(), 2);
        let e = select(&[spec("err", ""), spec("err", "group=b")], &metrics).unwrap_err();
        assert_eq!(e.0, 1);
        assert!(spec("*", "").validate().unwrap_err().contains("wall_s"));
        let mut bad = spec("err", "");
        bad.rel_tol = -1.0;
        assert!(bad.validate().unwrap_err().contains("rel_tol"));
    }

    #[test]
    fn the_spec_decides_the_tolerance_and_new_metrics_fail() {
        let mut loose = row("c", "err", 1.0);
        loose.abs_tol = f64::INFINITY;
        let d = compare(&[loose], &[sel("c", "err", 2.0, Direction::Lower)], &[]);
        assert_eq!(
            d.rows[0].status,
            Status::Regressed,
            "an `inf` in the file gates nothing away"
        );
        assert!(
            d.rows[0]
                .note
                .as_deref()
                .unwrap()
                .contains("spec's tolerances")
        );
        let d = compare(&[], &[sel("c", "err", 1.0, Direction::Lower)], &[]);
        assert_eq!(d.rows[0].status, Status::New);
        assert!(d.failed(), "a gated metric without an accepted value fails");
    }

    fn spread_spec(metric: &str, k: Option<f64>) -> BaselineSpec {
        BaselineSpec {
            metric: metric.into(),
            cases: String::new(),
            direction: Direction::Lower,
            abs_tol: 0.0,
            rel_tol: 1e-9,
            spread_factor: k,
            why: "w".into(),
        }
    }

    #[test]
    fn an_ensemble_gives_mean_and_sample_spread_and_gates_by_a_multiple_of_it() {
        let specs = [spread_spec("front", Some(4.0)), spread_spec("pairs", None)];
        let members: Vec<Vec<Metric>> = [1.0, 2.0, 3.0]
            .iter()
            .map(|&v| vec![m("c", "front", v), m("c", "pairs", 10.0 * v)])
            .collect();
        let rows = ensemble_rows(&specs, &members).unwrap();
        assert_eq!(rows.len(), 2);
        let (front, pairs) = (&rows[0], &rows[1]);
        assert_eq!((front.value, front.spread, front.members), (2.0, 1.0, 3));
        assert_eq!(front.tolerance(), 4.0, "4 × the sample spread (n − 1 = 2)");
        assert_eq!(
            (pairs.value, pairs.spread, pairs.members),
            (10.0, 0.0, 1),
            "a deterministic row takes member 0's value"
        );
        let current = |v: f64| {
            vec![Selected {
                row: BaselineRow {
                    value: v,
                    spread_factor: 4.0,
                    ..row("c", "front", v)
                },
                direction: Direction::Lower,
            }]
        };
        let base = vec![front.clone()];
        assert_eq!(
            compare(&base, &current(5.9), &[]).rows[0].status,
            Status::Unchanged
        );
        let d = compare(&base, &current(6.1), &[]);
        assert_eq!(d.rows[0].status, Status::Regressed);
        assert!(d.rows[0].note.as_deref().unwrap().contains("new ensemble"));
        assert_eq!(
            d.proposed[0].members, 1,
            "a changed ensemble row is proposed from one run, which accept refuses"
        );
        let d = compare(&base, &current(2.5), &[]);
        assert!(
            !d.pending,
            "an unchanged ensemble row keeps its centre and spread"
        );
        assert_eq!(d.proposed[0], *front);
    }

    #[test]
    fn an_ensemble_refuses_too_few_members_and_metrics_some_members_lose() {
        let specs = [spread_spec("front", Some(4.0))];
        let two = vec![vec![m("c", "front", 1.0)]; 2];
        assert!(
            ensemble_rows(&specs, &two)
                .unwrap_err()
                .contains("at least 3")
        );
        let mixed = vec![
            vec![m("c", "front", 1.0)],
            vec![m("c", "front", f64::NAN)],
            vec![m("c", "front", 1.0)],
        ];
        assert!(
            ensemble_rows(&specs, &mixed)
                .unwrap_err()
                .contains("NaN in 1 of 3")
        );
        let all_nan = vec![vec![m("c", "front", f64::NAN)]; 3];
        let r = ensemble_rows(&specs, &all_nan).unwrap();
        assert!(r[0].value.is_nan() && r[0].spread == 0.0);
        let lost = vec![
            vec![m("c", "front", 1.0), m("d", "front", 1.0)],
            vec![m("c", "front", 1.0)],
            vec![m("c", "front", 1.0), m("d", "front", 1.0)],
        ];
        assert!(
            ensemble_rows(&specs, &lost)
                .unwrap_err()
                .contains("member 1")
        );
        let mut bad = spread_spec("front", Some(0.0));
        assert!(bad.validate().unwrap_err().contains("spread_factor"));
        bad.spread_factor = Some(f64::INFINITY);
        assert!(bad.validate().is_err());
    }

    #[test]
    fn accept_refuses_ensemble_rows_from_one_run() {
        let dir = std::env::temp_dir().join(format!("esph-accept-ens-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let target = baseline_path(&dir, "flow", "quick");
        let one = BaselineRow {
            spread_factor: 6.0,
            ..row("c", "front", 1.0)
        };
        write_baseline(&pending_path(&target), std::slice::from_ref(&one)).unwrap();
        let ids = vec!["flow".to_string()];
        let e = accept_all(&dir, &ids, "quick", false).unwrap_err();
        assert!(e.contains("esph baseline ensemble flow"), "{e}");
        let measured = BaselineRow {
            spread: 0.1,
            members: 5,
            ..one
        };
        write_baseline(&pending_path(&target), std::slice::from_ref(&measured)).unwrap();
        accept_all(&dir, &ids, "quick", false).unwrap();
        assert_eq!(read_baseline(&target).unwrap(), [measured]);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn ci_counts_only_when_true() {
        for v in [
            None,
            Some(""),
            Some("0"),
            Some("false"),
            Some("FALSE"),
            Some("no"),
            Some("off"),
        ] {
            assert!(!ci_value_is_true(v), "{v:?}");
        }
        for v in ["1", "true", "yes", "woodpecker"] {
            assert!(ci_value_is_true(Some(v)), "{v}");
        }
    }

    #[test]
    fn accept_is_all_or_nothing() {
        let dir = std::env::temp_dir().join(format!("esph-accept-unit-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let rows = vec![row("c", "m", 1.0)];
        let good = baseline_path(&dir, "good", "quick");
        write_baseline(&good, &rows).unwrap();
        write_baseline(&pending_path(&good), &[row("c", "m", 2.0)]).unwrap();
        let bad = baseline_path(&dir, "bad", "quick");
        write_baseline(&bad, &rows).unwrap();
        std::fs::write(pending_path(&bad), "case,metric\n").unwrap();
        let ids = vec!["good".to_string(), "bad".to_string()];
        let e = accept_all(&dir, &ids, "quick", false).unwrap_err();
        assert!(
            e.contains("nothing accepted") && e.contains("header"),
            "{e}"
        );
        assert_eq!(
            read_baseline(&good).unwrap(),
            rows,
            "the good file was not promoted"
        );
        assert!(pending_path(&good).exists());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn files_round_trip() {
        let dir = std::env::temp_dir().join(format!("esph-baseline-unit-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let p = baseline_path(&dir, "s", "quick");
        let rows = vec![row("group=a;x=1", "err", 0.1 + 0.2), row("c", "m", 1e-300)];
        write_baseline(&p, &rows).unwrap();
        assert_eq!(read_baseline(&p).unwrap(), rows);
        assert_eq!(pending_studies(&dir, "quick"), Vec::<String>::new());
        write_baseline(&pending_path(&p), &rows).unwrap();
        assert_eq!(pending_studies(&dir, "quick"), ["s"]);
        let s = vec!["s".to_string()];
        assert!(
            accept_all(&dir, &s, "quick", true)
                .unwrap_err()
                .contains("CI")
        );
        assert_eq!(
            accept_all(&dir, &s, "quick", false).unwrap(),
            std::slice::from_ref(&p)
        );
        assert!(
            accept_all(&dir, &s, "quick", false).is_err(),
            "nothing pending"
        );
        std::fs::write(&p, "case,metric,value\n").unwrap();
        assert!(
            read_baseline(&p)
                .unwrap_err()
                .to_string()
                .contains("header")
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
