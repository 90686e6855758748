//! The `esph` command line: `esph list`, `esph run <id>…|all [--profile quick|full]
//! [--out DIR] [--jobs N] [--set key.path=value]…` and `esph bench [--steps N]
//! [--threads 1,2] [--gain G] [--a-max A] [--dx DX] [--repeat N] [--snapshots N --out DIR]` (the
//! dam-break throughput benchmark, optionally writing VTK frames).
//!
//! Exit status: 0 when every check of every study passes, 1 when a check fails or a case
//! errs, 2 for bad usage or bad input (a malformed spec, an unknown key, a bad `--set`). All
//! specs are loaded, resolved and validated before any study runs, so bad input never leaves
//! a partial set of reports behind.
//!
//! Entry points: [`Cli`], [`main_with`].

use crate::report::index::write_index;
use crate::studies;
use crate::study::overrides::Override;
use crate::study::runner::{RunError, project_dir, run_study, validate_cases};
use crate::study::spec::{ResolvedSpec, StudySpec};
use crate::study::{InputError, Study};
use clap::{Parser, Subcommand};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Numerical verification workbench: SPH and ellipsoidal SPH side by side.
#[derive(Parser, Debug)]
#[command(name = "esph", version, about)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// Subcommands.
#[derive(Subcommand, Debug)]
pub enum Command {
    /// List every study: id, question, estimated runtime per profile.
    List,
    /// Run studies and write their reports.
    Run {
        /// Study ids, or `all`.
        #[arg(required = true)]
        studies: Vec<String>,
        /// Profile: `quick` (seconds per study) or `full` (paper quality).
        #[arg(long, default_value = "quick")]
        profile: String,
        /// Output directory.
        #[arg(long, default_value = "reports")]
        out: PathBuf,
        /// Worker threads (default: all cores).
        #[arg(long)]
        jobs: Option<usize>,
        /// Override a parameter: `key.path=value` (TOML value syntax), or a sweep list:
        /// `sweep.<group>.<key>=[…]`. Repeatable; applies to every study run.
        #[arg(long = "set", value_name = "KEY=VALUE", value_parser = Override::parse)]
        set: Vec<Override>,
    },
    /// Throughput benchmark: the 2D dam-break block of issue 4 (SPH and eSPH, per thread
    /// count), printed as a markdown table with a per-pass breakdown.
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
        /// eSPH cap on a.
        #[arg(long, default_value_t = 1.8)]
        a_max: f64,
        /// Lattice spacing.
        #[arg(long, default_value_t = 0.03)]
        dx: f64,
        /// Runs per (method, threads); the fastest is reported.
        #[arg(long, default_value_t = 1)]
        repeat: usize,
        /// After the timed runs, rerun SPH and eSPH untimed writing this many VTK frames
        /// (`.vtu` + `.pvd`) each.
        #[arg(long, default_value_t = 0)]
        snapshots: u64,
        /// Directory for the snapshots.
        #[arg(long, default_value = "reports/bench-snapshots")]
        out: PathBuf,
    },
}

/// Loads the spec of a registered study from `<project>/studies/<id>.toml`.
pub fn load_spec(project: &Path, id: &str) -> Result<StudySpec, InputError> {
    StudySpec::load(&project.join("studies").join(format!("{id}.toml")))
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

/// Resolves and validates every requested study; any error is bad input (exit 2).
fn prepare(
    project: &Path,
    ids: &[String],
    profile: &str,
    set: &[Override],
) -> Result<Vec<(&'static dyn Study, ResolvedSpec)>, String> {
    let registry = studies::registry();
    let chosen: Vec<&'static dyn Study> = if ids.iter().any(|i| i == "all") {
        if ids.len() > 1 {
            return Err("`all` cannot be combined with study ids".into());
        }
        registry.to_vec()
    } else {
        ids.iter()
            .map(|id| {
                studies::find(id).ok_or_else(|| {
                    let known: Vec<_> = registry.iter().map(|s| s.id()).collect();
                    format!(
                        "unknown study `{id}`; known: {}, or `all`",
                        known.join(", ")
                    )
                })
            })
            .collect::<Result<_, _>>()?
    };
    let mut out = Vec::new();
    for s in chosen {
        let spec = load_spec(project, s.id()).map_err(|e| e.to_string())?;
        let resolved = spec
            .resolve(profile, set, &project.join("reference"))
            .map_err(|e| e.to_string())?;
        validate_cases(s, &resolved).map_err(|e| e.to_string())?;
        out.push((s, resolved));
    }
    Ok(out)
}

fn run(ids: &[String], profile: &str, out: &Path, set: &[Override]) -> ExitCode {
    let project = project_dir();
    let prepared = match prepare(&project, ids, profile, set) {
        Ok(p) => p,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    let mut failed = false;
    for (study, spec) in &prepared {
        let bar = progress_bar();
        match run_study(*study, spec, out, &bar) {
            Ok(r) => {
                let pass = r.checks.iter().filter(|c| c.pass).count();
                println!(
                    "{}: {pass}/{} checks pass ({:.1} s) -> {}",
                    r.id,
                    r.checks.len(),
                    r.wall_s,
                    r.dir.join("report.md").display()
                );
                for c in r.checks.iter().filter(|c| !c.pass) {
                    println!(
                        "  FAIL {} [{}]: value {} vs {} {}{}",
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
                failed |= !r.passed();
            }
            Err(e) => {
                bar.abandon();
                eprintln!("error: {}: {e}", spec.id);
                if matches!(e, RunError::Input(_)) {
                    return ExitCode::from(2);
                }
                failed = true;
            }
        }
    }
    let index: Vec<(&str, String)> = studies::registry()
        .iter()
        .map(|s| {
            let q = load_spec(&project, s.id())
                .map(|sp| sp.question)
                .unwrap_or_default();
            (s.id(), q)
        })
        .collect();
    let index: Vec<(&str, &str)> = index.iter().map(|(i, q)| (*i, q.as_str())).collect();
    if let Err(e) = write_index(out, &index) {
        eprintln!("error: {e}");
        failed = true;
    }
    if failed {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    }
}

fn bench(config: crate::bench::BenchConfig, snapshots: u64, out: &Path) -> ExitCode {
    if config.threads.contains(&0) || config.steps == 0 || !(config.dx > 0.0 && config.dx < 0.5) {
        eprintln!("error: --threads must be ≥ 1, --steps ≥ 1, 0 < --dx < 0.5");
        return ExitCode::from(2);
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
    match cli.command {
        Command::List => list(&project_dir()),
        Command::Bench {
            steps,
            threads,
            gain,
            a_max,
            dx,
            repeat,
            snapshots,
            out,
        } => bench(
            crate::bench::BenchConfig {
                dx,
                steps,
                threads,
                gain,
                a_max,
                repeat,
            },
            snapshots,
            &out,
        ),
        Command::Run {
            studies,
            profile,
            out,
            jobs,
            set,
        } => {
            let mut builder = rayon::ThreadPoolBuilder::new();
            if let Some(n) = jobs {
                if n == 0 {
                    eprintln!("error: --jobs must be at least 1");
                    return ExitCode::from(2);
                }
                builder = builder.num_threads(n);
            }
            match builder.build() {
                Ok(pool) => pool.install(|| run(&studies, &profile, &out, &set)),
                Err(e) => {
                    eprintln!("error: cannot start {jobs:?} worker threads: {e}");
                    ExitCode::from(1)
                }
            }
        }
    }
}
