//! The `esph` command line:
//!
//! - `esph list`
//! - `esph cases <id>…|all [--profile P] [--set …] [--surface]` prints the key of every case
//!   (`<study>/<hash>`, [`crate::study::cache::key`]), one per line;
//! - `esph run <id>…|all [--profile quick|full] [--out DIR] [--jobs N] [--set key.path=value]…
//!   [--surface] [--vtk [--vtk-every T]] [--fresh]` runs studies, reusing every case whose
//!   result is in the case cache `DIR/.cache/` ([`crate::study::cache`]; `--fresh` recomputes,
//!   `--vtk` bypasses it), then rewrites `DIR/summary/` and `DIR/index.md` from every report
//!   on disk; `--vtk` writes a ParaView series of every flow case into
//!   `DIR/vtk/<study>/<case>/`; `esph run --case KEY…` or `esph run <id>…|all --shard I/N`
//!   runs only those cases into the cache and writes no report;
//! - `esph report [<id>…|all [--profile P] [--set …] [--surface]] [--reports DIR]` writes the
//!   studies' reports from the case cache alone (every case must be there), then rewrites the
//!   summary and the index without running;
//! - `esph bench [--steps N] [--threads 1,2] [--gain G] [--a-max A] [--dx DX] [--repeat N]
//!   [--methods sph,esph,asph,delta_plus_sph,esph_delta_plus] [--snapshots N --out DIR]` runs the dam-break throughput benchmark of issue 4
//!   ([`crate::bench`]) and optionally writes VTK frames;
//! - `esph baseline diff [id…] [--profile P] [--reports DIR]` compares reports with
//!   `tests/baselines/<id>.<P>.csv` (see [`crate::study::baseline`]); without ids, every study
//!   with `[[baselines]]` entries or a baseline file;
//! - `esph verdict [--profile full] [--jobs N] [--fresh]` runs the sweep groups the
//!   best-against-best picks need and writes the profile's verdict as small files,
//!   `reports/verdict-<profile>/` ([`crate::summary::verdict`]);
//! - `esph baseline accept [id…] [--profile P]` promotes pending `.new` files (without ids:
//!   every pending file of the profile);
//! - `esph baseline ensemble [id…] [--profile P] [--members N] [--reports DIR] [--jobs J]`
//!   runs each study as N ensemble members ([`crate::harness::ensemble`]) and writes a
//!   pending file with the mean and spread of every metric gated by spread.
//!
//! Every command but `bench` reads the project root: `--root DIR`, else the nearest of the
//! working directory and its ancestors with a `studies/` folder (never the directory the
//! binary was built in); each report records the root it was made from.
//!
//! `run` validates everything before any case runs ([`crate::study::validate`]): specs,
//! ranges, overrides, sweep sizes, reference files, check selectors, each case's resource
//! estimate against the budget (`--max-memory`, `--max-particles`), and the output
//! directory; `--dry-run` stops there and prints the estimates. `--jobs` is at most the
//! number of cores unless `--force-jobs`; `--case-timeout S` stops a case after S seconds of
//! wall time as a recorded result (`timed out`). `index.md` is rewritten after each study.
//!
//! `cases` and `report` validate as `run` does, without a memory budget (the machine that
//! runs a case checks its own); a `--case` key that names no case is a usage error.
//!
//! Exit status: 0 when no check of any study fails (`run`, `report`; inconclusive checks are
//! reported, not failed; `run --case`/`--shard` evaluate no check), or no gated metric
//! regressed, went missing or has no accepted value (`baseline diff`); 1 when a check fails,
//! a case errs, a case is missing from the cache (`report`), or the gate fails; 2 for bad
//! usage or bad input (a malformed spec, an unknown key, a value outside its range, a case
//! over the budget, a bad `--set`, an unwritable `--out`, a bad `--case` key or `--shard`, a
//! report of the wrong profile, `baseline accept` with `CI` set or a bad pending file), with
//! every problem listed at once.
//!
//! Entry points: [`Cli`], [`main_with`].

mod verdict;

use crate::report::index::write_index;
use crate::report::{fmt_num, fmt_sig};
use crate::studies;
use crate::study::baseline::{self, BASELINE_DIR, PendingFile, Status, StudyDiff};
use crate::study::baseline_series;
use crate::study::budget::{Budget, Estimate, fmt_bytes, parse_bytes};
use crate::study::cache::{CacheMode, CaseKey, cache_dir, case_keys, parse_case_id};
use crate::study::overrides::Override;
use crate::study::runner::{
    RunError, RunOptions, StudyResult, assemble_study, project_root, run_cases, run_study,
};
use crate::study::spec::StudySpec;
use crate::study::validate::{
    Plan, PreparedStudy, Problems, RunRequest, spec_path, unknown_study, validate_run,
};
use crate::study::{InputError, Study};
use crate::summary::{SUMMARY_SPEC, SummarySpec, write_summary};
use clap::{Parser, Subcommand};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Numerical verification workbench: SPH and ellipsoidal SPH side by side.
#[derive(Parser, Debug)]
#[command(name = "esph", version, about)]
pub struct Cli {
    /// The project root (holds `studies/` and `reference/`); default: the nearest of the
    /// working directory and its ancestors with a `studies/` folder.
    #[arg(long, global = true)]
    pub root: Option<PathBuf>,
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// Subcommands.
#[derive(Subcommand, Debug)]
pub enum Command {
    /// List every study: id, question, estimated runtime per profile.
    List,
    /// Throughput benchmark: the 2D dam-break block of issue 4 (SPH, eSPH and ASPH, per thread
    /// count, then δ⁺-SPH and eSPH on its terms), printed as a markdown table with a per-pass
    /// breakdown.
    Bench {
        /// Steps per run.
        #[arg(long, default_value_t = 3000)]
        steps: u64,
        /// Thread counts, comma separated.
        #[arg(long, value_delimiter = ',', default_value = "1,2")]
        threads: Vec<usize>,
        /// eSPH gain.
        #[arg(long, default_value_t = 100.0)]
        gain: f64,
        /// eSPH and ASPH cap on a.
        #[arg(long, default_value_t = 1.8)]
        a_max: f64,
        /// Lattice spacing.
        #[arg(long, default_value_t = 0.03)]
        dx: f64,
        /// Runs per (method, threads); the fastest is reported. The runs go in rounds (every
        /// row once per round), so that a slow spell of the host falls on all rows alike.
        #[arg(long, default_value_t = 1)]
        repeat: usize,
        /// Methods to run, comma separated (the fixed scene only): sph, esph, asph,
        /// delta_plus_sph, esph_delta_plus.
        #[arg(
            long,
            value_delimiter = ',',
            default_value = "sph,esph,asph,delta_plus_sph,esph_delta_plus"
        )]
        methods: Vec<crate::bench::BenchMethod>,
        /// Instead of the fixed scene, the size-scaling table: the dam break at these fluid
        /// particle counts (comma separated, e.g. `2000,50000,500000`; `Δx = sqrt(2/N)`,
        /// `Δt` at a fixed CFL number), `--work` particle-steps per run.
        #[arg(long, value_delimiter = ',')]
        sizes: Vec<usize>,
        /// With `--sizes`: fluid particle-steps per run (steps = work / N, 10 to `--steps`).
        #[arg(long, default_value_t = 1e7)]
        work: f64,
        /// After the timed runs, rerun SPH and eSPH untimed writing this many VTK frames
        /// (`.vtu` + `.pvd`) each.
        #[arg(long, default_value_t = 0)]
        snapshots: u64,
        /// Directory for the snapshots.
        #[arg(long, default_value = "reports/bench-snapshots")]
        out: PathBuf,
    },
    /// List the key of every case of the studies, one per line (`<study>/<hash>`), for
    /// `esph run --case KEY`.
    Cases(CasesArgs),
    /// Run studies and write their reports.
    Run(RunArgs),
    /// Compute a profile's best-against-best verdict (the picks and the paired claim
    /// tests of studies/summary.toml) and write it to `reports/verdict-<profile>/`, the small
    /// files committed for the full profile.
    Verdict(verdict::VerdictArgs),
    /// Assemble study reports from the case cache (with study ids), then rewrite the
    /// cross-study summary and the index from the reports on disk.
    Report {
        /// Study ids, or `all`, whose reports are written from the case cache of the
        /// reports directory (every case must be there); without ids, nothing is assembled.
        studies: Vec<String>,
        /// Profile the cases were run with.
        #[arg(long, default_value = "quick", requires = "studies")]
        profile: String,
        /// The overrides the cases were run with (`key.path=value`, as for `esph run`).
        #[arg(long = "set", value_name = "KEY=VALUE", value_parser = Override::parse, requires = "studies")]
        set: Vec<Override>,
        /// The cases were run with `--surface`.
        #[arg(long, requires = "studies")]
        surface: bool,
        /// Reports directory.
        #[arg(long, default_value = "reports")]
        reports: PathBuf,
    },
    /// Accuracy baselines: compare reports with accepted numbers, or accept pending ones.
    Baseline {
        /// What to do.
        #[command(subcommand)]
        action: BaselineCommand,
    },
}

/// `esph baseline …`.
#[derive(Subcommand, Debug)]
pub enum BaselineCommand {
    /// Compare the latest reports with `tests/baselines/<study>.<profile>.csv`; a difference
    /// writes `<file>.new` (not when `CI` is set).
    Diff {
        /// Study ids (default: every study with `[[baselines]]` or a baseline file).
        studies: Vec<String>,
        /// Profile of the baseline (the reports must be of this profile).
        #[arg(long, default_value = "quick")]
        profile: String,
        /// Reports directory.
        #[arg(long, default_value = "reports")]
        reports: PathBuf,
    },
    /// Measure the spread of every metric a study gates by an ensemble (`spread_factor`):
    /// run the study as members 0 … N−1 (`--set ensemble_member=m`, each report in
    /// `<reports>/ensemble/member-<m>/`, the cases cached in `<reports>/.cache/`, so member 0
    /// reuses `esph run`'s) and write `<file>.new` with each such metric's mean, sample
    /// standard deviation and count (refused when `CI` is set).
    Ensemble {
        /// Study ids (default: every study with a `spread_factor` entry).
        studies: Vec<String>,
        /// Profile of the baseline.
        #[arg(long, default_value = "quick")]
        profile: String,
        /// Ensemble size, member 0 (the run as specified) included.
        #[arg(long, default_value_t = 6)]
        members: u64,
        /// Reports directory (its case cache is shared with `esph run`).
        #[arg(long, default_value = "reports")]
        reports: PathBuf,
        /// Worker threads (default: one per core).
        #[arg(long)]
        jobs: Option<usize>,
    },
    /// Promote pending `<file>.new` baselines (refused when `CI` is set).
    Accept {
        /// Study ids (default: every pending file of the profile).
        studies: Vec<String>,
        /// Profile of the baseline.
        #[arg(long, default_value = "quick")]
        profile: String,
    },
}

/// Loads the spec of a registered study from `<project>/studies/<id>.toml`.
pub fn load_spec(project: &Path, id: &str) -> Result<StudySpec, InputError> {
    StudySpec::load(&spec_path(project, id))
}

fn parse_count(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(v) if v.is_finite() && v >= 1.0 => Ok(v),
        _ => Err(format!("`{s}`: expected a count ≥ 1 such as 2e6")),
    }
}

fn parse_seconds(s: &str) -> Result<f64, String> {
    positive_finite(s, "number of seconds")
}

fn parse_sim_time(s: &str) -> Result<f64, String> {
    positive_finite(s, "simulated time")
}

fn positive_finite(s: &str, what: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 => Ok(v),
        _ => Err(format!("`{s}`: expected a positive, finite {what}")),
    }
}

fn list(project: &Path) -> ExitCode {
    println!(
        "{:<24} {:>9} {:>9}  question",
        "study", "quick [s]", "full [s]"
    );
    let mut code = ExitCode::SUCCESS;
    for s in studies::registry() {
        match load_spec(project, s.id()) {
            Ok(spec) => println!(
                "{:<24} {:>9} {:>9}  {}",
                s.id(),
                spec.profiles["quick"].estimated_runtime_s,
                spec.profiles["full"].estimated_runtime_s,
                spec.question
            ),
            Err(e) => {
                eprintln!("error: {e}");
                code = ExitCode::from(2);
            }
        }
    }
    code
}

fn progress_bar() -> ProgressBar {
    let bar = ProgressBar::with_draw_target(Some(0), ProgressDrawTarget::stderr());
    bar.set_style(
        ProgressStyle::with_template("{prefix:>24} [{bar:30}] {pos}/{len} cases {elapsed} {msg}")
            .expect("valid template")
            .progress_chars("=> "),
    );
    bar
}

/// The registered studies named by `ids`; an unknown id is a usage error.
fn find_studies(ids: &[String], all_allowed: bool) -> Result<Vec<&'static dyn Study>, String> {
    ids.iter()
        .map(|id| studies::find(id).ok_or_else(|| unknown_study(id, all_allowed)))
        .collect()
}

/// `esph cases`'s options: which cases, resolved as `esph run` resolves them.
#[derive(clap::Args, Debug)]
pub struct CasesArgs {
    /// Study ids, or `all`.
    #[arg(required = true)]
    pub studies: Vec<String>,
    /// Profile.
    #[arg(long, default_value = "quick")]
    pub profile: String,
    /// Override a parameter (as for `esph run`).
    #[arg(long = "set", value_name = "KEY=VALUE", value_parser = Override::parse)]
    pub set: Vec<Override>,
    /// As for `esph run --surface`.
    #[arg(long)]
    pub surface: bool,
}

/// `esph run`'s options.
#[derive(clap::Args, Debug)]
pub struct RunArgs {
    /// Study ids, or `all` (none with `--case`: a key names its study).
    #[arg(required_unless_present = "case", conflicts_with = "case")]
    pub studies: Vec<String>,
    /// Profile: `quick` (seconds per study) or `full` (paper quality).
    #[arg(long, default_value = "quick")]
    pub profile: String,
    /// Output directory.
    #[arg(long, default_value = "reports")]
    pub out: PathBuf,
    /// Worker threads (default: all cores; at most the number of cores unless
    /// `--force-jobs`).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Allow `--jobs` above the number of cores.
    #[arg(long)]
    pub force_jobs: bool,
    /// Largest particle count of one case (default: memory alone decides).
    #[arg(long, value_parser = parse_count)]
    pub max_particles: Option<f64>,
    /// Largest estimated memory of one case, e.g. `4G` (default: 3/4 of physical memory
    /// shared by the worker threads).
    #[arg(long, value_parser = parse_bytes)]
    pub max_memory: Option<f64>,
    /// Wall-clock budget of one case, seconds: a case still running then is stopped and
    /// recorded as `timed out`.
    #[arg(long, value_parser = parse_seconds)]
    pub case_timeout: Option<f64>,
    /// Validate everything and print each study's case count and largest estimate; run
    /// nothing.
    #[arg(long)]
    pub dry_run: bool,
    /// Override a parameter: `key.path=value` (TOML value syntax), or a sweep list:
    /// `sweep.<group>.<key>=[…]`. Repeatable; applies to every study run.
    #[arg(long = "set", value_name = "KEY=VALUE", value_parser = Override::parse)]
    pub set: Vec<Override>,
    /// Also write the reconstructed free surface of every snapshot (studies with a
    /// `[parameters.surface]` table; the same as `--set surface.enabled=true` there).
    #[arg(long)]
    pub surface: bool,
    /// Write a VTK time series (`.pvd` of `.vtu` frames, for ParaView) of every flow case
    /// into `<out>/vtk/<study>/<case>/`; the report links them.
    #[arg(long)]
    pub vtk: bool,
    /// Simulated time between VTK frames (default: 50 frames a case); implies `--vtk`.
    #[arg(long, value_name = "T", value_parser = parse_sim_time)]
    pub vtk_every: Option<f64>,
    /// Recompute every case instead of reusing its result from the case cache
    /// (`<out>/.cache/`), and store the new results there.
    #[arg(long)]
    pub fresh: bool,
    /// Run only the case with this key (as `esph cases` prints it, with the same
    /// `--profile` and `--set`) into the case cache, writing no report (`esph report`
    /// assembles it). Repeatable.
    #[arg(long = "case", value_name = "KEY", conflicts_with = "shard")]
    pub case: Vec<String>,
    /// Run only shard I of N (1 ≤ I ≤ N) of the studies' cases, every N-th case in
    /// `esph cases` order starting with the I-th, into the case cache, writing no report.
    #[arg(long, value_name = "I/N", value_parser = parse_shard)]
    pub shard: Option<(usize, usize)>,
}

fn parse_shard(s: &str) -> Result<(usize, usize), String> {
    let bad = || format!("`{s}`: expected I/N with 1 ≤ I ≤ N, e.g. 2/8");
    let (i, n) = s.split_once('/').ok_or_else(bad)?;
    match (i.trim().parse::<usize>(), n.trim().parse::<usize>()) {
        (Ok(i), Ok(n)) if 1 <= i && i <= n => Ok((i, n)),
        _ => Err(bad()),
    }
}

/// The worker-thread count: `--jobs`, at least 1 and at most the cores unless forced.
fn thread_count(jobs: Option<usize>, force: bool) -> Result<usize, String> {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    match jobs {
        None => Ok(cores),
        Some(0) => Err("--jobs must be at least 1".into()),
        Some(n) if n > cores && !force => Err(format!(
            "--jobs {n}: this machine has {cores} cores; more threads than cores only slow \
             the run down (pass --force-jobs to insist)"
        )),
        Some(n) => Ok(n),
    }
}

fn run(root: &Path, a: &RunArgs) -> ExitCode {
    let jobs = thread_count(a.jobs, a.force_jobs);
    let threads = *jobs.as_ref().unwrap_or(&1);
    let mut budget = Budget::for_machine(threads);
    if let Some(b) = a.max_memory {
        budget.max_bytes = b;
    }
    budget.max_particles = a.max_particles;
    let vtk = a.vtk || a.vtk_every.is_some();
    let selecting = !a.case.is_empty() || a.shard.is_some();
    let mut usage = Vec::new();
    if let Err(e) = &jobs {
        usage.push(e.clone());
    }
    if vtk && selecting {
        usage.push(
            "--vtk with --case or --shard: a run of selected cases only fills the case cache, \
             which a VTK run bypasses; run the whole study with --vtk instead"
                .into(),
        );
    }
    let mut ids = a.studies.clone();
    for key in &a.case {
        match parse_case_id(key) {
            Ok((study, _)) if !ids.iter().any(|i| i == study) => ids.push(study.to_string()),
            Ok(_) => {}
            Err(e) => usage.push(e),
        }
    }
    let request = RunRequest {
        root,
        ids: &ids,
        profile: &a.profile,
        overrides: &a.set,
        surface: a.surface,
        out: Some(&a.out),
        budget,
    };
    let validated = validate_run(&request).and_then(|plan| {
        let chosen = if selecting {
            Some(select_cases(&plan, a)?)
        } else {
            None
        };
        Ok((plan, chosen))
    });
    let (plan, chosen) = match validated {
        Ok(v) if usage.is_empty() => v,
        result => {
            let mut problems = result.err().unwrap_or_default();
            problems.usage.splice(0..0, usage);
            eprintln!("{problems}");
            return ExitCode::from(2);
        }
    };
    if a.dry_run {
        print_estimates(&plan, &budget);
        return ExitCode::SUCCESS;
    }
    let cache = if vtk {
        CacheMode::Off
    } else if a.fresh {
        CacheMode::Fresh(cache_dir(&a.out))
    } else {
        CacheMode::Reuse(cache_dir(&a.out))
    };
    let options = RunOptions {
        root: root.to_path_buf(),
        budget,
        case_timeout: a.case_timeout.map(std::time::Duration::from_secs_f64),
        vtk,
        vtk_every: a.vtk_every,
        cache,
    };
    match rayon::ThreadPoolBuilder::new().num_threads(threads).build() {
        Ok(pool) => pool.install(|| match &chosen {
            Some(chosen) => run_selected(&plan, chosen, &a.out, &options),
            None => run_plan(root, &plan, &a.out, &options),
        }),
        Err(e) => {
            eprintln!("error: cannot start {threads} worker threads: {e}");
            ExitCode::from(1)
        }
    }
}

/// The keys of every case of every study of a validated plan, in plan order.
fn plan_keys(plan: &Plan) -> Result<Vec<Vec<CaseKey>>, Problems> {
    let mut problems = Problems::default();
    let mut keys = Vec::new();
    for p in &plan.studies {
        match case_keys(&p.spec) {
            Ok(k) => keys.push(k),
            Err(e) => {
                problems.errors.push(e);
                keys.push(Vec::new());
            }
        }
    }
    if problems.is_empty() {
        Ok(keys)
    } else {
        Err(problems)
    }
}

/// The cases `--case` or `--shard` select, as case indices per study of the plan. A key
/// that names no case of its study (under this profile and these overrides) is a usage
/// error.
fn select_cases(plan: &Plan, a: &RunArgs) -> Result<Vec<Vec<usize>>, Problems> {
    let keys = plan_keys(plan)?;
    let mut chosen = vec![Vec::new(); plan.studies.len()];
    if let Some((i, n)) = a.shard {
        let all = keys
            .iter()
            .enumerate()
            .flat_map(|(s, k)| (0..k.len()).map(move |c| (s, c)));
        for (position, (s, c)) in all.enumerate() {
            if position % n == i - 1 {
                chosen[s].push(c);
            }
        }
    }
    let mut problems = Problems::default();
    for id in &a.case {
        let Ok((study, hash)) = parse_case_id(id) else {
            continue;
        };
        let Some(s) = plan.studies.iter().position(|p| p.spec.id == study) else {
            continue;
        };
        match keys[s].iter().position(|k| k.hash == hash) {
            Some(c) if chosen[s].contains(&c) => {}
            Some(c) => chosen[s].push(c),
            None => problems
                .usage
                .push(unknown_key(id, &plan.studies[s], &a.profile)),
        }
    }
    if problems.is_empty() {
        Ok(chosen)
    } else {
        Err(problems)
    }
}

/// The message for a `--case` key that names no case.
fn unknown_key(id: &str, p: &PreparedStudy, profile: &str) -> String {
    let sets: String = p
        .spec
        .overrides
        .iter()
        .map(|o| format!(" --set {o}"))
        .collect();
    format!(
        "--case {id}: no case of {study} has this key with --profile {profile}{}; \
         `esph cases {study} --profile {profile}{sets}` lists its {} keys (a key changes with \
         the profile, the --set overrides, the study's spec, the method library, the reference \
         files and the binary's sources)",
        if sets.is_empty() {
            " and no --set".to_string()
        } else {
            format!(" and{sets}")
        },
        p.spec.cases.len(),
        study = p.spec.id,
    )
}

/// `esph cases`: validates the studies as `esph run` does (with no memory budget: the
/// machine that runs a case checks its own) and prints every case key.
fn cases(root: &Path, a: &CasesArgs) -> ExitCode {
    let request = RunRequest {
        root,
        ids: &a.studies,
        profile: &a.profile,
        overrides: &a.set,
        surface: a.surface,
        out: None,
        budget: Budget::unlimited(),
    };
    match validate_run(&request).and_then(|plan| plan_keys(&plan)) {
        Ok(keys) => {
            for k in keys.iter().flatten() {
                println!("{}", k.id());
            }
            ExitCode::SUCCESS
        }
        Err(problems) => {
            eprintln!("{problems}");
            ExitCode::from(2)
        }
    }
}

/// Runs the selected cases of each study into the cache; no report.
fn run_selected(plan: &Plan, chosen: &[Vec<usize>], out: &Path, options: &RunOptions) -> ExitCode {
    let mut failed = false;
    if chosen.iter().all(Vec::is_empty) {
        println!("no cases selected (the studies have fewer cases than shards)");
    }
    for (p, indices) in plan.studies.iter().zip(chosen) {
        if indices.is_empty() {
            continue;
        }
        let bar = progress_bar();
        match run_cases(p.study, &p.spec, indices, out, &bar, options) {
            Ok(r) => println!(
                "{}: {} of {} cases: {} computed, {} cached -> {}",
                r.id,
                indices.len(),
                p.spec.cases.len(),
                r.computed,
                r.cached,
                r.dir.display()
            ),
            Err(e) => {
                bar.abandon();
                eprintln!("error: {}: {e}", p.spec.id);
                if matches!(e, RunError::Input(_)) {
                    return ExitCode::from(2);
                }
                failed = true;
            }
        }
    }
    if failed {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    }
}

fn print_estimates(plan: &Plan, budget: &Budget) {
    println!(
        "budget per case: {}{}",
        fmt_bytes(budget.max_bytes),
        budget
            .max_particles
            .map(|p| format!(", {} particles", fmt_sig(p, 3)))
            .unwrap_or_default()
    );
    for p in &plan.studies {
        let largest =
            p.estimates
                .iter()
                .copied()
                .fold(None, |acc: Option<Estimate>, e| match acc {
                    Some(a) if a.bytes >= e.bytes => Some(a),
                    _ => Some(e),
                });
        println!(
            "{}: {} cases, largest: {}",
            p.spec.id,
            p.spec.cases.len(),
            largest.map_or_else(|| "—".to_string(), |e| e.to_string())
        );
    }
}

/// One study's line (checks, time, cached cases, report), then each check that did not pass.
fn print_result(r: &StudyResult) {
    let pass = r.checks.iter().filter(|c| c.pass).count();
    let inconclusive = r.checks.iter().filter(|c| c.inconclusive).count();
    println!(
        "{}: {pass}/{} checks pass{} ({:.1} s, {} of {} cases cached) -> {}",
        r.id,
        r.checks.len(),
        if inconclusive > 0 {
            format!(", {inconclusive} inconclusive")
        } else {
            String::new()
        },
        r.wall_s,
        r.cached,
        r.cases,
        r.dir.join("report.md").display()
    );
    for c in r.checks.iter().filter(|c| !c.pass) {
        println!(
            "  {} {} [{}]: value {} vs {} {}{}",
            if c.inconclusive {
                "INCONCLUSIVE"
            } else if c.known_failure {
                "FAIL (known failure)"
            } else {
                "FAIL"
            },
            c.check,
            c.case,
            c.value,
            c.rule,
            c.target,
            c.note
                .as_ref()
                .map(|n| format!(" ({n})"))
                .unwrap_or_default()
        );
    }
}

fn run_plan(root: &Path, plan: &Plan, out: &Path, options: &RunOptions) -> ExitCode {
    let mut failed = false;
    for p in &plan.studies {
        let bar = progress_bar();
        match run_study(p.study, &p.spec, out, &bar, options) {
            Ok(r) => {
                print_result(&r);
                failed |= !r.passed();
            }
            Err(e) => {
                bar.abandon();
                eprintln!("error: {}: {e}", p.spec.id);
                if matches!(e, RunError::Input(_)) {
                    return ExitCode::from(2);
                }
                failed = true;
            }
        }
        if let Err(e) = write_study_index(root, out) {
            eprintln!("error: {e}");
            failed = true;
        }
    }
    if let Err(e) = write_rollups(root, &plan.summary, out) {
        eprintln!("error: {e}");
        failed = true;
    }
    if failed {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    }
}

/// Rewrites `out/summary/` and then `out/index.md` (which links the summary) from the reports
/// on disk.
fn write_rollups(project: &Path, summary: &SummarySpec, out: &Path) -> Result<(), String> {
    let ids: Vec<&str> = studies::registry().iter().map(|s| s.id()).collect();
    let result = write_summary(summary, &ids, out, project)?;
    println!(
        "summary: {} -> {}",
        result
            .claims
            .iter()
            .map(|c| format!("{} {}", c.id, c.verdict))
            .collect::<Vec<_>>()
            .join(", "),
        result.dir.join("report.md").display()
    );
    write_study_index(project, out)
}

/// Rewrites `out/index.md` from the reports on disk (after each study, so it never shows a
/// verdict that is not on disk).
fn write_study_index(project: &Path, out: &Path) -> Result<(), String> {
    let index: Vec<(&str, String)> = studies::registry()
        .iter()
        .map(|s| {
            let q = load_spec(project, s.id())
                .map(|sp| sp.question)
                .unwrap_or_default();
            (s.id(), q)
        })
        .collect();
    let index: Vec<(&str, &str)> = index.iter().map(|(i, q)| (*i, q.as_str())).collect();
    write_index(out, &index)
}

/// `esph report`: with study ids, each study's report assembled from the case cache of
/// `reports` (validated as `esph run` validates, with no memory budget); then the summary
/// and the index rewritten from the reports on disk.
fn report(project: &Path, a: &ReportArgs<'_>) -> ExitCode {
    let summary = match SummarySpec::load(&project.join(SUMMARY_SPEC)) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    let mut failed = false;
    if !a.studies.is_empty() {
        let request = RunRequest {
            root: project,
            ids: a.studies,
            profile: a.profile,
            overrides: a.set,
            surface: a.surface,
            out: Some(a.reports),
            budget: Budget::unlimited(),
        };
        let plan = match validate_run(&request) {
            Ok(p) => p,
            Err(problems) => {
                eprintln!("{problems}");
                return ExitCode::from(2);
            }
        };
        let options = RunOptions {
            budget: Budget::unlimited(),
            cache: CacheMode::Reuse(cache_dir(a.reports)),
            ..RunOptions::new(project)
        };
        for p in &plan.studies {
            match assemble_study(
                p.study,
                &p.spec,
                a.reports,
                &ProgressBar::hidden(),
                &options,
            ) {
                Ok(r) => {
                    print_result(&r);
                    failed |= !r.passed();
                    if let Err(e) = write_study_index(project, a.reports) {
                        eprintln!("error: {e}");
                        failed = true;
                    }
                }
                Err(e) => {
                    eprintln!("error: {}: {e}", p.spec.id);
                    if matches!(e, RunError::Input(_)) {
                        return ExitCode::from(2);
                    }
                    failed = true;
                }
            }
        }
        if !a.reports.is_dir() {
            return ExitCode::from(1);
        }
    } else if !a.reports.is_dir() {
        eprintln!(
            "error: {}: no reports directory; `esph run all` writes it",
            a.reports.display()
        );
        return ExitCode::from(2);
    }
    if let Err(e) = write_rollups(project, &summary, a.reports) {
        eprintln!("error: {e}");
        failed = true;
    }
    if failed {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    }
}

/// `esph report`'s arguments.
struct ReportArgs<'a> {
    studies: &'a [String],
    profile: &'a str,
    set: &'a [Override],
    surface: bool,
    reports: &'a Path,
}

/// `path` relative to the project directory when it is inside it (for messages).
fn shown(project: &Path, path: &Path) -> String {
    path.strip_prefix(project)
        .unwrap_or(path)
        .display()
        .to_string()
}

fn print_diff(project: &Path, d: &StudyDiff, profile: &str) {
    println!(
        "{} [{profile}] vs {}{}",
        d.study,
        shown(project, &d.baseline_file),
        if d.baseline_exists {
            ""
        } else {
            " (no baseline yet)"
        }
    );
    for r in &d.diff.rows {
        let num = |v: Option<f64>| v.map(fmt_num).unwrap_or_else(|| "—".into());
        let detail = match r.status {
            Status::New => format!("{} (not in the baseline)", num(r.current)),
            Status::Missing => format!(
                "baseline {} ({})",
                num(r.baseline),
                r.note.as_deref().unwrap_or("")
            ),
            _ => format!(
                "{} (baseline {}, tolerance {}){}",
                num(r.current),
                num(r.baseline),
                r.tolerance.map(|t| fmt_sig(t, 2)).unwrap_or_default(),
                r.note
                    .as_ref()
                    .map(|n| format!("; {n}"))
                    .unwrap_or_default()
            ),
        };
        println!("  {:<10} {} [{}]: {detail}", r.status, r.metric, r.case);
    }
    let counts: Vec<String> = Status::ALL
        .iter()
        .map(|s| format!("{} {s}", d.diff.count(*s)))
        .collect();
    println!("  {}", counts.join(", "));
    let improved = d.diff.count(Status::Improved);
    if improved > 0 {
        println!(
            "  {improved} improved: review, then `esph baseline accept {} --profile {profile}` to lock the improvement in",
            d.study
        );
    }
    match &d.pending {
        PendingFile::Written(p) => println!(
            "  wrote {}: review it, then `esph baseline accept {} --profile {profile}`",
            shown(project, p),
            d.study
        ),
        PendingFile::SkippedInCi(p) => {
            println!("  CI is set: not writing {}", shown(project, p))
        }
        PendingFile::RemovedStale(p) => println!("  removed stale {}", shown(project, p)),
        PendingFile::None => {}
    }
}

fn baseline_diff(project: &Path, ids: &[String], profile: &str, reports: &Path) -> ExitCode {
    let dir = project.join(BASELINE_DIR);
    let chosen = match find_studies(ids, false) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    let mut specs = Vec::new();
    let candidates = if ids.is_empty() {
        studies::registry().to_vec()
    } else {
        chosen
    };
    for s in candidates {
        let spec = match load_spec(project, s.id()) {
            Ok(spec) => spec,
            Err(e) => {
                eprintln!("error: {e}");
                return ExitCode::from(2);
            }
        };
        let has_file = baseline::baseline_path(&dir, s.id(), profile).exists();
        if spec.baselines.is_empty() && !has_file {
            if !ids.is_empty() {
                eprintln!(
                    "error: {}: no [[baselines]] entries and no {}: nothing to compare",
                    spec.file.display(),
                    baseline::baseline_path(&dir, s.id(), profile).display()
                );
                return ExitCode::from(2);
            }
            continue;
        }
        specs.push(spec);
    }
    let ci = baseline::in_ci();
    let mut failed = false;
    for spec in &specs {
        match baseline::diff_study(spec, reports, &dir, profile, ci) {
            Ok(d) => {
                print_diff(project, &d, profile);
                failed |= d.diff.failed();
            }
            Err(e) => {
                eprintln!("error: {e}");
                return ExitCode::from(2);
            }
        }
    }
    if failed {
        println!(
            "baseline: regressed, missing or unaccepted metrics (exit status 1); a gated metric \
             with no accepted value is accepted with `esph baseline accept`"
        );
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    }
}

/// The studies `esph baseline ensemble` measures: `ids`, each of which must gate a metric by
/// spread, or (no ids) every registered study that does.
fn ensemble_specs(project: &Path, ids: &[String]) -> Result<Vec<StudySpec>, String> {
    let candidates = if ids.is_empty() {
        studies::registry().to_vec()
    } else {
        find_studies(ids, false)?
    };
    let mut specs = Vec::new();
    for s in candidates {
        let spec = load_spec(project, s.id()).map_err(|e| e.to_string())?;
        if spec.baselines.iter().any(|b| b.spread_factor.is_some())
            || !spec.series_baselines.is_empty()
        {
            specs.push(spec);
        } else if !ids.is_empty() {
            return Err(format!(
                "{}: no [[baselines]] entry has a spread_factor and there are no \
                 [[series_baselines]]: nothing to measure by ensemble",
                spec.file.display()
            ));
        }
    }
    Ok(specs)
}

/// Runs member `m` of one study (validated like `esph run --set ensemble_member=m`) and
/// returns its metrics and report directory.
fn run_member(
    project: &Path,
    id: &str,
    profile: &str,
    m: u64,
    reports: &Path,
) -> Result<(Vec<crate::study::Metric>, PathBuf), (u8, String)> {
    let set = [Override::parse(&format!("ensemble_member={m}")).map_err(|e| (2, e))?];
    let out = reports.join("ensemble").join(format!("member-{m}"));
    let ids = [id.to_string()];
    let budget = Budget::for_machine(rayon::current_num_threads());
    let request = RunRequest {
        root: project,
        ids: &ids,
        profile,
        overrides: &set,
        surface: false,
        out: Some(&out),
        budget,
    };
    let plan = validate_run(&request).map_err(|p| (2, p.to_string()))?;
    let options = RunOptions {
        budget,
        cache: CacheMode::Reuse(cache_dir(reports)),
        ..RunOptions::new(project)
    };
    let p = &plan.studies[0];
    let bar = progress_bar();
    let r = run_study(p.study, &p.spec, &out, &bar, &options).map_err(|e| {
        bar.abandon();
        (1, format!("{id} member {m}: {e}"))
    })?;
    println!(
        "{id} member {m}: {} of {} cases cached ({:.1} s)",
        r.cached, r.cases, r.wall_s
    );
    let file = r.dir.join("metrics.csv");
    let metrics = crate::report::csv_out::read_metrics(&file)
        .map_err(|e| (1, format!("{}: {e}", file.display())))?;
    Ok((metrics, r.dir))
}

fn baseline_ensemble(
    project: &Path,
    ids: &[String],
    profile: &str,
    members: u64,
    reports: &Path,
    jobs: Option<usize>,
) -> ExitCode {
    let fail = |code: u8, m: String| {
        eprintln!("error: {m}");
        ExitCode::from(code)
    };
    if baseline::in_ci() {
        return fail(
            2,
            "the CI environment variable is set: `baseline ensemble` writes nothing in CI".into(),
        );
    }
    let max = crate::harness::ensemble::MAX_MEMBER as u64 + 1;
    if !(baseline::MIN_MEMBERS..=max).contains(&members) {
        return fail(
            2,
            format!(
                "--members {members}: an ensemble has {} to {max} members",
                baseline::MIN_MEMBERS
            ),
        );
    }
    let threads = match thread_count(jobs, false) {
        Ok(t) => t,
        Err(e) => return fail(2, e),
    };
    let specs = match ensemble_specs(project, ids) {
        Ok(s) => s,
        Err(e) => return fail(2, e),
    };
    let pool = match rayon::ThreadPoolBuilder::new().num_threads(threads).build() {
        Ok(p) => p,
        Err(e) => return fail(1, format!("cannot start {threads} worker threads: {e}")),
    };
    let dir = project.join(BASELINE_DIR);
    for spec in &specs {
        let mut per_member = Vec::new();
        let mut member_dirs = Vec::new();
        for m in 0..members {
            match pool.install(|| run_member(project, &spec.id, profile, m, reports)) {
                Ok((metrics, report)) => {
                    per_member.push(metrics);
                    member_dirs.push(report);
                }
                Err((code, e)) => return fail(code, e),
            }
        }
        let measured =
            baseline::ensemble_rows(&spec.baselines, &per_member).and_then(|mut rows| {
                let (curves, curve_rows) =
                    baseline_series::ensemble_curves(&spec.series_baselines, &member_dirs)?;
                rows.extend(curve_rows);
                Ok((rows, curves))
            });
        let (rows, curves) = match measured {
            Ok(r) => r,
            Err(e) => return fail(1, format!("{}: {e}", spec.id)),
        };
        let pending = baseline::pending_path(&baseline::baseline_path(&dir, &spec.id, profile));
        if let Err(e) = baseline::write_baseline(&pending, &rows) {
            return fail(1, e);
        }
        if !curves.is_empty() {
            let file =
                baseline::pending_path(&baseline_series::curves_path(&dir, &spec.id, profile));
            if let Err(e) = baseline_series::write_curves(&file, &curves) {
                return fail(1, e);
            }
            println!(
                "  wrote {} ({} curves)",
                shown(project, &file),
                curves.len()
            );
        }
        println!("{} [{profile}], {members} members:", spec.id);
        for r in rows.iter().filter(|r| r.is_ensemble()) {
            let measured = if r.metric.starts_with("curve.") {
                format!("RMS distance from member 0 {}", fmt_sig(r.spread, 2))
            } else {
                format!(
                    "{} ± {} (relative {})",
                    fmt_sig(r.value, 6),
                    fmt_sig(r.spread, 2),
                    fmt_sig(r.spread / r.value.abs(), 2)
                )
            };
            println!(
                "  {} [{}]: {measured}, tolerance {}",
                r.metric,
                r.case,
                fmt_sig(r.tolerance(), 2)
            );
        }
        println!(
            "  wrote {}: review it, then `esph baseline accept {} --profile {profile}`",
            shown(project, &pending),
            spec.id
        );
    }
    ExitCode::SUCCESS
}

fn baseline_accept(project: &Path, ids: &[String], profile: &str) -> ExitCode {
    let dir = project.join(BASELINE_DIR);
    if let Err(e) = find_studies(ids, false) {
        eprintln!("error: {e}");
        return ExitCode::from(2);
    }
    let ci = baseline::in_ci();
    let targets = if ids.is_empty() && !ci {
        baseline::pending_studies(&dir, profile)
    } else {
        ids.to_vec()
    };
    if targets.is_empty() && !ci {
        println!(
            "nothing to accept: no {}/*.{profile}.csv.new",
            dir.display()
        );
        return ExitCode::SUCCESS;
    }
    match baseline::accept_all(&dir, &targets, profile, ci) {
        Ok(paths) => {
            for p in paths {
                println!("accepted {}", shown(project, &p));
            }
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}

fn bench(
    config: crate::bench::BenchConfig,
    sizes: Vec<usize>,
    work: f64,
    snapshots: u64,
    out: &Path,
) -> ExitCode {
    if config.threads.contains(&0) || config.steps == 0 || !(config.dx > 0.0 && config.dx < 0.5) {
        eprintln!("error: --threads must be ≥ 1, --steps ≥ 1, 0 < --dx < 0.5");
        return ExitCode::from(2);
    }
    if !sizes.is_empty() {
        if sizes.iter().any(|&n| !(100..=5_000_000).contains(&n))
            || !(work.is_finite() && (1e3..=1e10).contains(&work))
        {
            eprintln!(
                "error: --sizes must be in [100, 5000000] fluid particles, --work in [1e3, 1e10]"
            );
            return ExitCode::from(2);
        }
        let scaling = crate::bench::scaling::ScalingConfig {
            sizes,
            work,
            max_steps: config.steps,
            threads: config.threads.clone(),
            stretch: crate::smoothing::Stretch {
                gain: config.gain,
                a_max: config.a_max,
            },
            repeat: config.repeat,
            ..Default::default()
        };
        println!("{}", crate::bench::scaling::run_scaling_bench(&scaling));
        return ExitCode::SUCCESS;
    }
    println!("{}", crate::bench::run_dam_break_bench(&config));
    if snapshots > 0 {
        match crate::bench::write_dam_break_snapshots(&config, snapshots, out) {
            Ok(written) => {
                for (pvd, outcome) in written {
                    println!("snapshots: {} ({outcome:?})", pvd.display());
                }
            }
            Err(e) => {
                eprintln!("error: writing snapshots to {}: {e}", out.display());
                return ExitCode::from(1);
            }
        }
    }
    ExitCode::SUCCESS
}

/// Runs the parsed command line.
pub fn main_with(cli: Cli) -> ExitCode {
    if let Command::Bench {
        steps,
        threads,
        gain,
        a_max,
        dx,
        repeat,
        methods,
        sizes,
        work,
        snapshots,
        out,
    } = cli.command
    {
        return bench(
            crate::bench::BenchConfig {
                dx,
                steps,
                threads,
                gain,
                a_max,
                repeat,
                methods,
            },
            sizes,
            work,
            snapshots,
            &out,
        );
    }
    let root = match project_root(cli.root.as_deref()) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    match cli.command {
        Command::Bench { .. } => unreachable!("handled above"),
        Command::List => list(&root),
        Command::Cases(args) => cases(&root, &args),
        Command::Report {
            studies,
            profile,
            set,
            surface,
            reports,
        } => report(
            &root,
            &ReportArgs {
                studies: &studies,
                profile: &profile,
                set: &set,
                surface,
                reports: &reports,
            },
        ),
        Command::Baseline { action } => match action {
            BaselineCommand::Diff {
                studies,
                profile,
                reports,
            } => baseline_diff(&root, &studies, &profile, &reports),
            BaselineCommand::Accept { studies, profile } => {
                baseline_accept(&root, &studies, &profile)
            }
            BaselineCommand::Ensemble {
                studies,
                profile,
                members,
                reports,
                jobs,
            } => baseline_ensemble(&root, &studies, &profile, members, &reports, jobs),
        },
        Command::Run(args) => run(&root, &args),
        Command::Verdict(args) => verdict::verdict(&root, &args),
    }
}
