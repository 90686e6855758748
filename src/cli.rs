//! The `esph` command line: `esph list` and `esph run <id>…|all [--profile quick|full]
//! [--out DIR] [--jobs N] [--set key.path=value]…`.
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
        /// Also write the reconstructed free surface of every snapshot (studies with a
        /// `[parameters.surface]` table; the same as `--set surface.enabled=true` there).
        #[arg(long)]
        surface: bool,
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
    surface: bool,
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
        let mut set = set.to_vec();
        if surface {
            if spec.parameters.contains_key("surface") {
                set.push(Override {
                    path: "surface.enabled".into(),
                    raw: "true".into(),
                });
            } else if !ids.iter().any(|i| i == "all") {
                return Err(format!(
                    "{}: --surface: this study has no snapshots (no [parameters.surface] table)",
                    s.id()
                ));
            }
        }
        let resolved = spec
            .resolve(profile, &set, &project.join("reference"))
            .map_err(|e| e.to_string())?;
        validate_cases(s, &resolved).map_err(|e| e.to_string())?;
        out.push((s, resolved));
    }
    Ok(out)
}

fn run(ids: &[String], profile: &str, out: &Path, set: &[Override], surface: bool) -> ExitCode {
    let project = project_dir();
    let prepared = match prepare(&project, ids, profile, set, surface) {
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

/// Runs the parsed command line.
pub fn main_with(cli: Cli) -> ExitCode {
    match cli.command {
        Command::List => list(&project_dir()),
        Command::Run {
            studies,
            profile,
            out,
            jobs,
            set,
            surface,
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
                Ok(pool) => pool.install(|| run(&studies, &profile, &out, &set, surface)),
                Err(e) => {
                    eprintln!("error: cannot start {jobs:?} worker threads: {e}");
                    ExitCode::from(1)
                }
            }
        }
    }
}
