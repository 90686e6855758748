//! Running a resolved study: validate it ([`super::validate::check_study`]), run the cases in
//! parallel, costliest first ([`super::queue`]; results collected in case order so nothing
//! depends on the thread count),
//! each with its wall-clock budget — or reuse a case's result from the case cache
//! ([`super::cache`]) when its key matches — summarise, evaluate the checks, and write the
//! report atomically (into `DIR/.<id>.partial-<pid>`, renamed to `DIR/<id>` only when every
//! file is written: a report is whole or absent). Leftovers of an interrupted earlier run of the same
//! study (a `.partial-<pid>` or `.old-<pid>` of a process that is gone) are removed first,
//! and a report that an interruption left only as `.old-<pid>` is put back.
//!
//! A sweep spread over processes runs in two steps: [`run_cases`] runs a subset of a study's
//! cases into the cache and writes no report; [`assemble_study`] writes the report from the
//! cache alone once every case is there.
//!
//! Entry points: [`run_study`], [`run_cases`], [`assemble_study`], [`RunOptions`],
//! [`StudyResult`], [`CasesRun`], [`RunError`],
//! [`project_root`], [`git_revision`], [`uncommitted_inputs`], [`write_atomically`].

use super::budget::{Budget, Estimate};
use super::cache::{self, CacheMode, CaseKey, CaseOrigin, build_id, case_keys};
use super::check::{CaseOutcomes, CheckRow, evaluate};
use super::queue::longest_first;
use super::spec::ResolvedSpec;
use super::validate::{Problems, check_study};
use super::{CaseError, CaseOutput, CaseStatus, Metric, Progress, Study, SummaryInput, VtkOptions};
use crate::report::{self, Provenance, StudyReport};
use indicatif::ProgressBar;
use std::fmt;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Why a study produced no report.
#[derive(Debug)]
pub enum RunError {
    /// Bad input (exit status 2).
    Input(Problems),
    /// A case or the summary failed (exit status 1).
    Case(CaseError),
    /// The report could not be written (exit status 1).
    Output(String),
    /// A case cache entry could not be written, or the cache is off where it is needed
    /// (exit status 1).
    Cache(String),
    /// A report assembled from the cache lacks cases (exit status 1).
    Missing(String),
}

impl fmt::Display for RunError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RunError::Input(e) => write!(f, "{e}"),
            RunError::Case(e) => write!(f, "{e}"),
            RunError::Output(e) => write!(f, "writing report: {e}"),
            RunError::Cache(e) => write!(f, "case cache: {e}"),
            RunError::Missing(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for RunError {}

/// A study that ran and wrote its report.
#[derive(Debug)]
pub struct StudyResult {
    /// Study id.
    pub id: String,
    /// The report directory.
    pub dir: PathBuf,
    /// Evaluated checks.
    pub checks: Vec<CheckRow>,
    /// Wall time, seconds.
    pub wall_s: f64,
    /// Cases in the report.
    pub cases: usize,
    /// Of them, reused from the case cache.
    pub cached: usize,
}

impl StudyResult {
    /// Whether no check failed the run (every row passed, is inconclusive, or is a known
    /// failure).
    pub fn passed(&self) -> bool {
        self.checks.iter().all(|c| !c.fails_the_run())
    }
}

/// How a study runs.
#[derive(Clone, Debug)]
pub struct RunOptions {
    /// The project root the specs and references were read from (recorded in the report).
    pub root: PathBuf,
    /// The per-case resource budget.
    pub budget: Budget,
    /// The wall-clock budget of one case (`--case-timeout`), if any: a case past it stops
    /// and records *timed out* (see [`Progress::with_case_timeout`]).
    pub case_timeout: Option<std::time::Duration>,
    /// Cases write VTK series (`esph run --vtk`) into `<out>/vtk/<study>/<case>/`.
    pub vtk: bool,
    /// Simulated time between VTK frames (`--vtk-every`; `None`: 50 frames a case).
    pub vtk_every: Option<f64>,
    /// How cases use the case cache ([`cache`]).
    pub cache: CacheMode,
}

impl RunOptions {
    /// Options for `root` with the machine's default budget, no time limit and no cache.
    pub fn new(root: &Path) -> Self {
        Self {
            root: root.to_path_buf(),
            budget: Budget::for_machine(rayon::current_num_threads()),
            case_timeout: None,
            vtk: false,
            vtk_every: None,
            cache: CacheMode::Off,
        }
    }
}

/// The project root holding `studies/` and `reference/`: `explicit` (`--root`) when given,
/// else the nearest of the working directory and its ancestors with a `studies/` folder.
/// Never the directory the binary was built in: a binary copied elsewhere and run outside a
/// checkout is told so instead of silently reading another tree's specs.
pub fn project_root(explicit: Option<&Path>) -> Result<PathBuf, String> {
    if let Some(root) = explicit {
        return if root.join("studies").is_dir() {
            Ok(root.to_path_buf())
        } else {
            Err(format!(
                "--root {}: no studies/ directory there",
                root.display()
            ))
        };
    }
    let cwd = std::env::current_dir().map_err(|e| format!("no working directory: {e}"))?;
    cwd.ancestors()
        .find(|d| d.join("studies").is_dir())
        .map(Path::to_path_buf)
        .ok_or_else(|| {
            format!(
                "{} is not inside an esph project (no studies/ directory here or above): run from a checkout or pass --root DIR",
                cwd.display()
            )
        })
}

/// `git rev-parse HEAD` in `dir`, with `-dirty` when tracked files differ; `unknown` without
/// git or outside a repository.
pub fn git_revision(dir: &Path) -> String {
    let run = |args: &[&str]| {
        std::process::Command::new("git")
            .args(args)
            .current_dir(dir)
            .output()
            .ok()
            .filter(|o| o.status.success())
            .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
    };
    match run(&["rev-parse", "HEAD"]) {
        Some(rev) if !rev.is_empty() => {
            let dirty = run(&["status", "--porcelain", "--untracked-files=no"])
                .is_some_and(|s| !s.is_empty());
            if dirty { format!("{rev}-dirty") } else { rev }
        }
        _ => "unknown".into(),
    }
}

/// The files a result depends on (the solver's source, the specs, the reference data and the
/// build's manifests) that differ from `HEAD` in `dir`'s git checkout, as `git status` names
/// them; empty without git, outside a repository or on a clean tree. Reports are left out:
/// they are what a run writes.
pub fn uncommitted_inputs(dir: &Path) -> Vec<String> {
    std::process::Command::new("git")
        .args(["status", "--porcelain", "--untracked-files=no", "--"])
        .args(["src", "studies", "reference", "Cargo.toml", "Cargo.lock"])
        .current_dir(dir)
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| {
            String::from_utf8_lossy(&o.stdout)
                .lines()
                .filter_map(|l| l.get(3..).map(str::to_string))
                .collect()
        })
        .unwrap_or_default()
}

/// Runs every case (or reuses its cached result, [`RunOptions::cache`]), summarises,
/// evaluates the checks and writes `out_dir/<id>/`.
pub fn run_study(
    study: &dyn Study,
    spec: &ResolvedSpec,
    out_dir: &Path,
    bar: &ProgressBar,
    options: &RunOptions,
) -> Result<StudyResult, RunError> {
    let start = Instant::now();
    let estimates = check_study(study, spec, &options.budget).map_err(RunError::Input)?;
    let keys = case_keys(spec).map_err(|e| RunError::Input(e.into()))?;
    let all: Vec<usize> = (0..spec.cases.len()).collect();
    let obtained = obtain(study, spec, &keys, &estimates, &all, out_dir, bar, options)?;
    let cases = obtained
        .into_iter()
        .zip(&keys)
        .map(|((output, cached), key)| {
            let origin = CaseOrigin {
                key: key.id(),
                cached,
            };
            (output, origin)
        })
        .collect();
    write_report(study, spec, cases, out_dir, bar, options, start)
}

/// What [`run_cases`] did for one study.
#[derive(Debug)]
pub struct CasesRun {
    /// Study id.
    pub id: String,
    /// Cases computed (and stored).
    pub computed: usize,
    /// Cases whose entry was already in the cache.
    pub cached: usize,
    /// The study's directory in the cache.
    pub dir: PathBuf,
}

/// Runs the cases `indices` of a study into the cache (reusing the entries already there
/// unless [`CacheMode::Fresh`]) and writes no report: one shard of a sweep spread over
/// processes, assembled later by [`assemble_study`]. The cache must not be
/// [`CacheMode::Off`].
pub fn run_cases(
    study: &dyn Study,
    spec: &ResolvedSpec,
    indices: &[usize],
    out_dir: &Path,
    bar: &ProgressBar,
    options: &RunOptions,
) -> Result<CasesRun, RunError> {
    let estimates = check_study(study, spec, &options.budget).map_err(RunError::Input)?;
    let Some(dir) = options.cache.dir() else {
        return Err(RunError::Cache(
            "off, but running selected cases stores them there".into(),
        ));
    };
    let keys = case_keys(spec).map_err(|e| RunError::Input(e.into()))?;
    let obtained = obtain(
        study, spec, &keys, &estimates, indices, out_dir, bar, options,
    )?;
    bar.finish_and_clear();
    let cached = obtained.iter().filter(|(_, c)| *c).count();
    Ok(CasesRun {
        id: spec.id.clone(),
        computed: obtained.len() - cached,
        cached,
        dir: dir.join(&spec.id),
    })
}

/// Writes `out_dir/<id>/` from the cache alone, running nothing: every case must have an
/// entry ([`RunError::Missing`] lists those that do not). The report is the one
/// [`run_study`] writes when it finds every case cached.
pub fn assemble_study(
    study: &dyn Study,
    spec: &ResolvedSpec,
    out_dir: &Path,
    bar: &ProgressBar,
    options: &RunOptions,
) -> Result<StudyResult, RunError> {
    let start = Instant::now();
    check_study(study, spec, &options.budget).map_err(RunError::Input)?;
    let Some(dir) = options.cache.dir() else {
        return Err(RunError::Cache(
            "off, but a report is assembled from it".into(),
        ));
    };
    let keys = case_keys(spec).map_err(|e| RunError::Input(e.into()))?;
    let mut cases = Vec::with_capacity(keys.len());
    let mut missing = Vec::new();
    for key in &keys {
        match cache::store::load(dir, key) {
            Ok(Some(o)) => cases.push((
                o,
                CaseOrigin {
                    key: key.id(),
                    cached: true,
                },
            )),
            Ok(None) => missing.push(key.id()),
            Err(e) => missing.push(format!("{} (unreadable: {e})", key.id())),
        }
    }
    if !missing.is_empty() {
        return Err(RunError::Missing(format!(
            "{} of {} cases are not in the cache {}: {}{}; run them with `esph run --case KEY` \
             (same --profile and --set), or run the study",
            missing.len(),
            keys.len(),
            dir.display(),
            missing[..missing.len().min(MISSING_LISTED)].join(", "),
            if missing.len() > MISSING_LISTED {
                ", …"
            } else {
                ""
            }
        )));
    }
    write_report(study, spec, cases, out_dir, bar, options, start)
}

/// At most this many missing keys are listed by [`assemble_study`].
const MISSING_LISTED: usize = 5;

/// The output of each case of `indices`, in that order, with whether it came from the
/// cache: looked up first unless the cache is off or fresh; run otherwise (in parallel,
/// costliest first by the validation's `estimates`, one per case of `spec`, with `wall_s`
/// added), and stored unless the cache is off or the case timed out.
#[allow(clippy::too_many_arguments)]
fn obtain(
    study: &dyn Study,
    spec: &ResolvedSpec,
    keys: &[CaseKey],
    estimates: &[Estimate],
    indices: &[usize],
    out_dir: &Path,
    bar: &ProgressBar,
    options: &RunOptions,
) -> Result<Vec<(CaseOutput, bool)>, RunError> {
    bar.set_length(indices.len() as u64);
    bar.set_prefix(spec.id.clone());
    let vtk = options.vtk.then(|| VtkOptions {
        dir: out_dir.join("vtk").join(&spec.id),
        link: format!("../vtk/{}", spec.id),
        every: options.vtk_every,
    });
    let progress = Progress::new(bar.clone())
        .with_vtk(vtk)
        .with_case_timeout(options.case_timeout);
    let reuse = match &options.cache {
        CacheMode::Reuse(d) => Some(d.as_path()),
        CacheMode::Off | CacheMode::Fresh(_) => None,
    };
    // Longest first by the estimated particle-steps: the costliest case sets the study's
    // wall time unless it starts at once (see `queue`).
    let cost = |&i: &usize| estimates[i].particles * estimates[i].steps;
    let results: Vec<Result<(CaseOutput, bool), RunError>> = longest_first(indices, cost, |&i| {
        let (case, key) = (&spec.cases[i], &keys[i]);
        if let Some(dir) = reuse {
            match cache::store::load(dir, key) {
                Ok(Some(o)) => {
                    bar.inc(1);
                    return Ok((o, true));
                }
                Ok(None) => {}
                Err(e) => bar.suspend(|| {
                    eprintln!("warning: ignoring a damaged cache entry ({e}); running the case")
                }),
            }
        }
        let t0 = Instant::now();
        let out = study.run_case(case, &progress);
        bar.inc(1);
        let mut out = out.map_err(RunError::Case)?;
        out.metric("wall_s", t0.elapsed().as_secs_f64());
        if let Some(dir) = options.cache.dir()
            && !matches!(out.status, CaseStatus::TimedOut { .. })
        {
            cache::store::store(dir, key, &out).map_err(RunError::Cache)?;
        }
        Ok((out, false))
    });
    results.into_iter().collect()
}

/// Summarises the output of every case (in case order, with where it came from), evaluates
/// the checks and writes `out_dir/<id>/`.
fn write_report(
    study: &dyn Study,
    spec: &ResolvedSpec,
    cases: Vec<(CaseOutput, CaseOrigin)>,
    out_dir: &Path,
    bar: &ProgressBar,
    options: &RunOptions,
    start: Instant,
) -> Result<StudyResult, RunError> {
    let (outputs, origins): (Vec<CaseOutput>, Vec<CaseOrigin>) = cases.into_iter().unzip();
    let mut metrics = Vec::new();
    for (case, out) in spec.cases.iter().zip(&outputs) {
        let mut seen = std::collections::HashSet::new();
        let status = match &out.status {
            CaseStatus::Completed => vec![("completed", 1.0)],
            CaseStatus::Unstable { t, step, .. } => {
                vec![
                    ("completed", 0.0),
                    ("unstable_t", *t),
                    ("unstable_step", *step as f64),
                ]
            }
            CaseStatus::TimedOut { t, step, .. } => {
                vec![
                    ("completed", 0.0),
                    ("timed_out_t", *t),
                    ("timed_out_step", *step as f64),
                ]
            }
        };
        let all = out
            .metrics
            .iter()
            .map(|(n, v)| (n.as_str(), *v))
            .chain(status);
        for (name, value) in all {
            if !seen.insert(name.to_string()) {
                return Err(RunError::Case(CaseError::new(
                    &case.label,
                    format!("metric `{name}` recorded twice"),
                )));
            }
            metrics.push(Metric {
                case: case.label.clone(),
                name: name.to_string(),
                value,
            });
        }
    }
    bar.set_message("summarising");
    let mut summary = study
        .summarise(&SummaryInput {
            spec,
            cases: &spec.cases,
            outputs: &outputs,
        })
        .map_err(RunError::Case)?;
    // A figure none of whose groups ran (a profile's or `--set`'s selection, the verdict's
    // best groups) would be empty axes: it is not written, nor listed.
    summary.figures.retain(|f| !f.curves.is_empty());
    metrics.extend(summary.metrics.iter().cloned());
    let outcomes = CaseOutcomes::from_metrics(&metrics, study.outcome_metrics());
    let checks = evaluate(&spec.checks, &metrics, &outcomes);
    let provenance = Provenance {
        git_revision: git_revision(&options.root),
        date_utc: report::markdown::utc_now(),
        threads: rayon::current_num_threads(),
        wall_s: start.elapsed().as_secs_f64(),
        version: env!("CARGO_PKG_VERSION").to_string(),
        build: build_id().to_string(),
        root: options.root.display().to_string(),
    };
    let rep = StudyReport {
        spec,
        cases: &spec.cases,
        outputs: &outputs,
        origins: &origins,
        cache_dir: options.cache.dir(),
        summary: &summary,
        metrics: &metrics,
        checks: &checks,
        provenance: &provenance,
    };
    let dir = write_atomically(out_dir, &spec.id, |tmp| report::write_study(tmp, &rep))
        .map_err(RunError::Output)?;
    bar.finish_and_clear();
    Ok(StudyResult {
        id: spec.id.clone(),
        dir,
        checks,
        wall_s: provenance.wall_s,
        cases: origins.len(),
        cached: origins.iter().filter(|o| o.cached).count(),
    })
}

/// Calls `write` on a fresh temporary directory beside `out_dir/<id>`, then replaces
/// `out_dir/<id>` with it. On error the temporary directory is removed and any previous
/// report is left as it was.
pub fn write_atomically(
    out_dir: &Path,
    id: &str,
    write: impl FnOnce(&Path) -> Result<(), String>,
) -> Result<PathBuf, String> {
    let pid = std::process::id();
    std::fs::create_dir_all(out_dir).map_err(|e| format!("{}: {e}", out_dir.display()))?;
    remove_leftovers(out_dir, id)?;
    let tmp = out_dir.join(format!(".{id}.partial-{pid}"));
    if tmp.exists() {
        std::fs::remove_dir_all(&tmp).map_err(|e| format!("{}: {e}", tmp.display()))?;
    }
    std::fs::create_dir(&tmp).map_err(|e| format!("{}: {e}", tmp.display()))?;
    if let Err(e) = write(&tmp) {
        let _ = std::fs::remove_dir_all(&tmp);
        return Err(e);
    }
    let target = out_dir.join(id);
    let old = out_dir.join(format!(".{id}.old-{pid}"));
    if target.exists() {
        std::fs::rename(&target, &old).map_err(|e| format!("{}: {e}", target.display()))?;
    }
    if let Err(e) = std::fs::rename(&tmp, &target) {
        let _ = std::fs::rename(&old, &target);
        let _ = std::fs::remove_dir_all(&tmp);
        return Err(format!("{}: {e}", target.display()));
    }
    if old.exists() {
        std::fs::remove_dir_all(&old).map_err(|e| format!("{}: {e}", old.display()))?;
    }
    Ok(target)
}

/// Removes `.<id>.partial-<pid>` and `.<id>.old-<pid>` directories under `out_dir` whose
/// process is gone (an interrupted run); an `.old` one is moved back to `<id>` first when
/// the interruption left no `<id>` (it was the last whole report).
pub fn remove_leftovers(out_dir: &Path, id: &str) -> Result<(), String> {
    let Ok(entries) = std::fs::read_dir(out_dir) else {
        return Ok(());
    };
    let target = out_dir.join(id);
    for entry in entries.flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        let Some(rest) = name.strip_prefix(&format!(".{id}.")) else {
            continue;
        };
        let (kind, pid) = match rest.split_once('-') {
            Some((kind @ ("partial" | "old"), pid)) => (kind, pid),
            _ => continue,
        };
        let Ok(pid) = pid.parse::<u32>() else {
            continue;
        };
        if pid == std::process::id() || process_alive(pid) {
            continue;
        }
        let path = entry.path();
        if kind == "old" && !target.exists() {
            std::fs::rename(&path, &target).map_err(|e| format!("{}: {e}", path.display()))?;
        } else {
            std::fs::remove_dir_all(&path).map_err(|e| format!("{}: {e}", path.display()))?;
        }
    }
    Ok(())
}

/// Whether process `pid` still runs (Linux: `/proc/<pid>` exists). Elsewhere every pid is
/// taken to be alive, so nothing of a running process is ever removed.
fn process_alive(pid: u32) -> bool {
    let proc_dir = Path::new("/proc");
    !proc_dir.join("self").exists() || proc_dir.join(pid.to_string()).exists()
}
