//! The validation phase: everything a run needs is checked before any case runs, and every
//! problem is reported at once (exit status 2), each naming the file, the key and what is
//! allowed.
//!
//! For each requested study: the spec parses (errors cite the spec file's own line); the
//! profile and the `--set` overrides apply; the sweeps count to at most
//! [`super::sweep::MAX_CASES`] cases (checked arithmetic); every numeric parameter has a
//! declared range, and every case's parameters are finite and inside the spec's `[ranges]`,
//! and pass the study's own validation; every
//! case's resource estimate fits the [`Budget`]; every reference file opens, parses and has
//! the declared columns; every check selects a case (or says `derived = true`; unless
//! `--set sweep.…` replaced a sweep, which makes another experiment whose unmatched checks
//! fail in the report). Then the summary spec parses and the output directory is writable.
//!
//! Entry points: [`validate_run`] (the whole run, from the command line's request),
//! [`check_study`] (one resolved study), [`Problems`], [`Plan`].

use super::budget::{Budget, Estimate};
use super::check::case_matches;
use super::overrides::Override;
use super::ranges::non_finite;
use super::reference::ReferenceTable;
use super::spec::{ResolvedSpec, StudySpec, cite};
use super::{InputError, Study};
use crate::summary::{SUMMARY_SPEC, SummarySpec};
use std::fmt;
use std::path::{Path, PathBuf};

/// At most this many problems are listed per study (the rest are counted): one bad `--set`
/// can make every case of a large sweep wrong in the same way.
pub const MAX_LISTED: usize = 12;

/// Every problem the validation phase found.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Problems {
    /// Problems in files (specs, references): each names its file and, mostly, a key.
    pub errors: Vec<InputError>,
    /// Problems of the command line itself (an unknown study, an unwritable `--out`).
    pub usage: Vec<String>,
    /// Problems found but not listed (beyond [`MAX_LISTED`] per study).
    pub unlisted: usize,
}

impl Problems {
    /// Whether nothing was found.
    pub fn is_empty(&self) -> bool {
        self.errors.is_empty() && self.usage.is_empty() && self.unlisted == 0
    }

    fn extend_capped(&mut self, errors: Vec<InputError>) {
        let n = errors.len();
        self.errors.extend(errors.into_iter().take(MAX_LISTED));
        self.unlisted += n.saturating_sub(MAX_LISTED);
    }
}

impl From<InputError> for Problems {
    fn from(e: InputError) -> Self {
        Self {
            errors: vec![e],
            ..Self::default()
        }
    }
}

impl fmt::Display for Problems {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let mut first = true;
        let mut line = |f: &mut fmt::Formatter<'_>, s: &dyn fmt::Display| {
            let sep = if first { "" } else { "\n" };
            first = false;
            write!(f, "{sep}error: {s}")
        };
        for u in &self.usage {
            line(f, u)?;
        }
        for e in &self.errors {
            line(f, e)?;
        }
        if self.unlisted > 0 {
            line(
                f,
                &format!("… and {} more problems of the same kinds", self.unlisted),
            )?;
        }
        Ok(())
    }
}

impl std::error::Error for Problems {}

/// What `esph run` was asked to do.
#[derive(Clone, Debug)]
pub struct RunRequest<'a> {
    /// The project root (holds `studies/` and `reference/`).
    pub root: &'a Path,
    /// Study ids, or `all`.
    pub ids: &'a [String],
    /// Profile name.
    pub profile: &'a str,
    /// `--set` overrides.
    pub overrides: &'a [Override],
    /// `--surface`.
    pub surface: bool,
    /// The output directory (`None`: nothing is written, as for `esph cases`).
    pub out: Option<&'a Path>,
    /// The per-case budget.
    pub budget: Budget,
}

/// A study ready to run: its resolved spec and the estimate of every case.
pub struct PreparedStudy {
    /// The study.
    pub study: &'static dyn Study,
    /// Its resolved, validated spec.
    pub spec: ResolvedSpec,
    /// One estimate per case, in case order.
    pub estimates: Vec<Estimate>,
}

/// Everything a validated run needs.
pub struct Plan {
    /// The studies, in the order they run.
    pub studies: Vec<PreparedStudy>,
    /// The summary spec.
    pub summary: SummarySpec,
}

/// The spec file of study `id` under `root`.
pub fn spec_path(root: &Path, id: &str) -> PathBuf {
    root.join("studies").join(format!("{id}.toml"))
}

/// Validates a whole run: every problem of every requested study, the summary spec and the
/// output directory, found before anything runs.
pub fn validate_run(req: &RunRequest<'_>) -> Result<Plan, Problems> {
    let mut problems = Problems::default();
    let all = req.ids.iter().any(|i| i == "all");
    let chosen: Vec<&'static dyn Study> = if all {
        if req.ids.len() > 1 {
            problems
                .usage
                .push("`all` cannot be combined with study ids".into());
        }
        crate::studies::registry().to_vec()
    } else {
        let mut v = Vec::new();
        for id in req.ids {
            match crate::studies::find(id) {
                Some(s) => v.push(s),
                None => problems.usage.push(unknown_study(id, true)),
            }
        }
        v
    };
    let mut studies = Vec::new();
    for s in chosen {
        let spec = match StudySpec::load(&spec_path(req.root, s.id())) {
            Ok(spec) => spec,
            Err(e) => {
                problems.errors.push(e);
                continue;
            }
        };
        let mut overrides = req.overrides.to_vec();
        if req.surface {
            if spec.parameters.contains_key("surface") {
                overrides.push(Override {
                    path: "surface.enabled".into(),
                    raw: "true".into(),
                });
            } else if !all {
                problems.usage.push(format!(
                    "{}: --surface: this study has no snapshots (no [parameters.surface] table)",
                    s.id()
                ));
                continue;
            }
        }
        let resolved = match spec.resolve(req.profile, &overrides, &req.root.join("reference")) {
            Ok(r) => r,
            Err(e) => {
                problems.errors.push(e);
                continue;
            }
        };
        match check_study(s, &resolved, &req.budget) {
            Ok(estimates) => studies.push(PreparedStudy {
                study: s,
                spec: resolved,
                estimates,
            }),
            Err(p) => {
                problems.errors.extend(p.errors);
                problems.unlisted += p.unlisted;
            }
        }
    }
    let summary = SummarySpec::load(&req.root.join(SUMMARY_SPEC));
    if let Err(e) = &summary {
        problems.errors.push(e.clone());
    }
    if let Some(Err(e)) = req.out.map(check_writable) {
        problems.usage.push(e);
    }
    match summary {
        Ok(summary) if problems.is_empty() => Ok(Plan { studies, summary }),
        _ => Err(problems),
    }
}

/// The message for an unknown study id.
pub fn unknown_study(id: &str, all_allowed: bool) -> String {
    let known: Vec<_> = crate::studies::registry().iter().map(|s| s.id()).collect();
    format!(
        "unknown study `{id}`; known: {}{}",
        known.join(", "),
        if all_allowed { ", or `all`" } else { "" }
    )
}

/// Validates one resolved study: cases, ranges, the study's own checks, estimates against
/// `budget`, reference files, check selectors. Returns the estimates, one per case.
pub fn check_study(
    study: &dyn Study,
    spec: &ResolvedSpec,
    budget: &Budget,
) -> Result<Vec<Estimate>, Problems> {
    let mut problems = Problems::default();
    let mut errors = Vec::new();
    if spec.cases.is_empty() {
        errors.push(InputError::key(
            &spec.file,
            "sweep",
            "the sweeps expand to no cases: add a [sweep.<group>] table",
        ));
    }
    let from_cli: Vec<&str> = spec
        .overrides
        .iter()
        .filter_map(|o| o.split_once('=').map(|(k, _)| k))
        .collect();
    errors.extend(
        spec.ranges
            .unranged(&spec.parameters, &spec.file)
            .into_iter()
            .map(|e| cite(&spec.lines, e)),
    );
    let mut estimates = Vec::with_capacity(spec.cases.len());
    for case in &spec.cases {
        let mut found = non_finite(case);
        found.extend(spec.ranges.check(case));
        if found.is_empty()
            && let Err(e) = study.validate(case)
        {
            found.push(e);
        }
        if found.is_empty() {
            match study.estimate(case) {
                Ok(e) => {
                    if let Err(m) = budget.check(&e) {
                        found.push(InputError::file(
                            &case.file,
                            format!(
                                "case {}: refused before running: {m}; coarsen the case or \
                                 raise the budget",
                                case.label
                            ),
                        ));
                    }
                    estimates.push(e);
                }
                Err(e) => found.push(e),
            }
        }
        errors.extend(found.into_iter().map(|e| locate(spec, case, &from_cli, e)));
    }
    for (i, r) in spec.references.iter().enumerate() {
        let path = spec.reference_dir.join(&r.file);
        let result = ReferenceTable::load(&path)
            .map_err(|m| (format!("references[{i}].file"), m))
            .and_then(|t| {
                t.check_columns(&r.columns)
                    .map_err(|m| (format!("references[{i}].columns"), m))
            });
        if let Err((key, m)) = result {
            errors.push(cite(
                &spec.lines,
                InputError::key(
                    &spec.file,
                    key,
                    format!("reference `{}`: {}: {m}", r.id, path.display()),
                ),
            ));
        }
    }
    // `--set sweep.…` makes another experiment of the study (the README's Buchner tank), and
    // `--set sweep=<groups>` runs part of it: the spec's checks may then select none of its
    // cases, and fail in the report.
    let sweeps_replaced = spec
        .overrides
        .iter()
        .any(|o| o.starts_with("sweep.") || o.starts_with("sweep="));
    for (i, c) in spec.checks.iter().enumerate() {
        if c.derived
            || sweeps_replaced
            || spec.cases.iter().any(|k| case_matches(&c.cases, &k.label))
        {
            continue;
        }
        errors.push(cite(
            &spec.lines,
            InputError::key(
                &spec.file,
                format!("checks[{i}] ({}).cases", c.name),
                format!(
                    "`{}` selects no case of profile `{}` (cases look like `{}`); a check that \
                     reads summary metrics says `derived = true`",
                    c.cases,
                    spec.profile,
                    spec.cases.first().map_or("", |k| k.label.as_str())
                ),
            ),
        ));
    }
    problems.extend_capped(errors);
    if problems.is_empty() {
        Ok(estimates)
    } else {
        Err(problems)
    }
}

/// A case error citing where the offending value came from: the `--set` that gave it (no
/// line), or the line of the sweep, profile or parameter entry in the spec file.
fn locate(spec: &ResolvedSpec, case: &super::Case, from_cli: &[&str], e: InputError) -> InputError {
    let Some(path) = e.key.as_deref().and_then(|k| k.strip_prefix("parameters.")) else {
        return cite(&spec.lines, e);
    };
    if let Some(set) = from_cli
        .iter()
        .find(|k| **k == path || path.starts_with(&format!("{k}.")))
    {
        let mut e = e;
        e.message = format!("{} (given by --set {set}=…)", e.message);
        return e;
    }
    let candidates = [
        format!("sweep.{}.{path}", case.group),
        format!("profiles.{}.sweep.{}.{path}", spec.profile, case.group),
        format!("profiles.{}.parameters.{path}", spec.profile),
        format!("parameters.{path}"),
    ];
    let swept = case.swept.iter().any(|(k, _)| k == path);
    let line = candidates
        .iter()
        .skip(if swept { 0 } else { 2 })
        .find_map(|k| spec.lines.exact(k))
        .or_else(|| spec.lines.line_of(&format!("parameters.{path}")));
    e.at_line(line)
}

/// Whether `out` is, or can be created as, a writable directory (nothing is created).
pub fn check_writable(out: &Path) -> Result<(), String> {
    let shown = out.display();
    if out.exists() && !out.is_dir() {
        return Err(format!("--out {shown}: exists and is not a directory"));
    }
    let existing = out
        .ancestors()
        .find(|a| a.exists() || a.as_os_str().is_empty())
        .map(|a| {
            if a.as_os_str().is_empty() {
                Path::new(".")
            } else {
                a
            }
        })
        .unwrap_or(Path::new("."));
    if !existing.is_dir() {
        return Err(format!(
            "--out {shown}: {} is not a directory",
            existing.display()
        ));
    }
    let probe = existing.join(format!(".esph-write-probe-{}", std::process::id()));
    match std::fs::write(&probe, b"") {
        Ok(()) => {
            let _ = std::fs::remove_file(&probe);
            Ok(())
        }
        Err(e) => Err(format!(
            "--out {shown}: cannot write in {}: {e}",
            existing.display()
        )),
    }
}
