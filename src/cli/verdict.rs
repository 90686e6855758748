//! `esph verdict [--profile full] [--jobs N] [--fresh]`: computes a profile's best-against-best
//! verdict and writes it as the committed small files of [`crate::summary::verdict`].
//!
//! Each study a `[[picks]]` entry chooses among runs with only the sweep groups the
//! candidates name (`--set sweep=…`), into `<root>/reports/verdict-<profile>-runs/` (its own
//! case cache: a second run computes nothing unless the code or a spec changed); the study's
//! checks are evaluated as usual but do not decide the exit status, since they judge the
//! groups left out too. Then the picks and the paired claim tests are evaluated and
//! `<root>/reports/verdict-<profile>/` is written whole or not at all.
//!
//! It refuses to start (exit status 2, naming the files) when the checkout's source, specs,
//! reference data or manifests differ from `HEAD`: the committed verdict records the
//! revision it ran from ([`uncommitted_inputs`]; outside a git checkout it runs, as
//! `unknown`).
//!
//! Exit status: 0 when the verdict was written, 1 when a study could not run or the files
//! could not be written, 2 for bad input.
//!
//! Entry point: [`verdict`].

use super::{load_spec, progress_bar, thread_count};
use crate::report::markdown::utc_now;
use crate::studies;
use crate::study::budget::Budget;
use crate::study::cache::{CacheMode, build_id, cache_dir};
use crate::study::runner::{RunError, RunOptions, git_revision, run_study, uncommitted_inputs};
use crate::study::validate::{RunRequest, validate_run};
use crate::summary::verdict::{self, verdict_only};
use crate::summary::{SUMMARY_SPEC, StudyData, SummarySpec};
use std::collections::BTreeMap;
use std::path::Path;
use std::process::ExitCode;
use std::time::Instant;

/// `esph verdict`'s options.
#[derive(clap::Args, Debug)]
pub struct VerdictArgs {
    /// Profile whose verdict to compute (the summary shows the `full` one).
    #[arg(long, default_value = "full")]
    pub profile: String,
    /// Worker threads (default: one per core; at most the number of cores).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Recompute every case instead of reusing the verdict's case cache.
    #[arg(long)]
    pub fresh: bool,
}

/// Runs the studies the picks need and writes `reports/verdict-<profile>/`.
pub fn verdict(root: &Path, a: &VerdictArgs) -> ExitCode {
    let start = Instant::now();
    // The verdict is committed as the outcome of one revision: refuse to compute it from
    // inputs that no commit holds (its provenance would name a revision it did not run).
    let dirty = uncommitted_inputs(root);
    if !dirty.is_empty() {
        eprintln!(
            "error: {} has uncommitted changes to files the verdict depends on ({}): commit them first, so that the verdict's provenance names the revision it ran from",
            root.display(),
            dirty.join(", ")
        );
        return ExitCode::from(2);
    }
    // The revision the runs start from (the tree may change while they run).
    let revision = git_revision(root);
    let threads = match thread_count(a.jobs, false) {
        Ok(t) => t,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    let summary = match SummarySpec::load(&root.join(SUMMARY_SPEC)) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    let spec_of = |id: &str| load_spec(root, id);
    let groups = match verdict::groups_needed(&summary, &a.profile, root, spec_of) {
        Ok(g) => g,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    // The specs' hashes as they are now, when the runs start from them: a spec edited while
    // the cases run must not be recorded as the one they ran with.
    let fingerprints = match verdict::fingerprints(root, &a.profile, &groups, spec_of) {
        Ok(f) => f,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    let reports = root.join("reports");
    let runs = reports.join(verdict::runs_dir_name(&a.profile));
    let budget = Budget::for_machine(threads);
    let mut plans = Vec::new();
    for (study, g) in &groups {
        let overrides = verdict::overrides(g);
        let request = RunRequest {
            root,
            ids: std::slice::from_ref(study),
            profile: &a.profile,
            overrides: &overrides,
            surface: false,
            out: Some(&runs),
            budget,
        };
        match validate_run(&request) {
            Ok(plan) => plans.push(plan),
            Err(problems) => {
                eprintln!("{problems}");
                return ExitCode::from(2);
            }
        }
    }
    let options = RunOptions {
        root: root.to_path_buf(),
        budget,
        case_timeout: None,
        vtk: false,
        vtk_every: None,
        cache: if a.fresh {
            CacheMode::Fresh(cache_dir(&runs))
        } else {
            CacheMode::Reuse(cache_dir(&runs))
        },
    };
    let pool = match rayon::ThreadPoolBuilder::new().num_threads(threads).build() {
        Ok(p) => p,
        Err(e) => {
            eprintln!("error: cannot start {threads} worker threads: {e}");
            return ExitCode::from(1);
        }
    };
    for plan in &plans {
        for p in &plan.studies {
            let bar = progress_bar();
            match pool.install(|| run_study(p.study, &p.spec, &runs, &bar, &options)) {
                Ok(r) => println!(
                    "{}: {} cases ({} cached), {:.1} s -> {} (its checks also judge the groups \
                     a verdict does not run: they are not part of it)",
                    r.id,
                    r.cases,
                    r.cached,
                    r.wall_s,
                    r.dir.join("report.md").display()
                ),
                Err(e) => {
                    bar.abandon();
                    eprintln!("error: {}: {e}", p.spec.id);
                    return ExitCode::from(if matches!(e, RunError::Input(_)) {
                        2
                    } else {
                        1
                    });
                }
            }
        }
    }
    let registered: Vec<&str> = studies::registry().iter().map(|s| s.id()).collect();
    let mut data = BTreeMap::new();
    for study in groups.keys() {
        match StudyData::read(&runs, study) {
            Ok(Some(d)) => {
                data.insert(study.clone(), d);
            }
            Ok(None) => {
                eprintln!("error: {study}: no report in {}", runs.display());
                return ExitCode::from(1);
            }
            Err(e) => {
                eprintln!("error: {e}");
                return ExitCode::from(1);
            }
        }
    }
    let reduced = verdict_only(&summary);
    let (picks, claims) = verdict::evaluate(&reduced, &registered, &data);
    let metrics = verdict::metrics_read(&reduced, &data);
    let mut provenance = vec![
        ("profile".to_string(), a.profile.clone()),
        ("git_revision".to_string(), revision),
        ("date_utc".to_string(), utc_now()),
        (
            "command".to_string(),
            format!(
                "cargo run --release -- verdict --profile {}{}",
                a.profile,
                a.jobs.map(|j| format!(" --jobs {j}")).unwrap_or_default()
            ),
        ),
        ("build".to_string(), build_id().to_string()),
        ("threads".to_string(), threads.to_string()),
    ];
    provenance.extend(fingerprints);
    provenance.push((
        "wall_s".to_string(),
        format!("{:.1}", start.elapsed().as_secs_f64()),
    ));
    match verdict::write(&reports, &a.profile, &picks, &claims, &metrics, &provenance) {
        Ok(dir) => {
            println!(
                "verdict ({}): {} -> {}",
                a.profile,
                claims
                    .iter()
                    .map(|c| format!("{} {}", c.id, c.verdict))
                    .collect::<Vec<_>>()
                    .join(", "),
                dir.join("report.md").display()
            );
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(1)
        }
    }
}
