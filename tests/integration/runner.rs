//! The runner through its library API, with small studies defined here: checks can fail,
//! errors leave no partial report, results do not depend on the thread count, unstable cases
//! are results, a check never passes on a case that did not complete, a runaway case ends at
//! its wall-clock budget as a recorded result, a case over the resource budget is refused
//! before anything runs, and leftovers of interrupted runs are cleaned up.

use esph::report::plot::{Axis, Curve, Figure};
use esph::study::budget::{Budget, Estimate};
use esph::study::runner::{RunError, RunOptions, run_study};
use esph::study::spec::StudySpec;
use esph::study::validate::check_study;
use esph::study::{
    Case, CaseError, CaseOutput, CaseStatus, InputError, Progress, Series, Study, Summary,
    SummaryInput,
};
use indicatif::ProgressBar;
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// What the toy study should do wrong, if anything.
#[derive(Clone, Copy, PartialEq)]
enum Mode {
    Fine,
    CaseFails,
    BadSeries,
    /// Every case with `n = 2` loops until its wall-clock budget ends it.
    Runaway,
}

struct Toy(Mode);

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ToyParams {
    x: f64,
    n: i64,
}

impl Study for Toy {
    fn id(&self) -> &'static str {
        "toy"
    }
    fn validate(&self, case: &Case) -> Result<(), InputError> {
        case.decode::<ToyParams>().map(|_| ())
    }
    fn estimate(&self, case: &Case) -> Result<Estimate, InputError> {
        let p: ToyParams = case.decode()?;
        Ok(Estimate::new(p.x * 1e6, 10.0, 100.0))
    }
    fn run_case(&self, case: &Case, progress: &Progress) -> Result<CaseOutput, CaseError> {
        let p: ToyParams = case
            .decode()
            .map_err(|e| CaseError::new(&case.label, e.to_string()))?;
        if self.0 == Mode::CaseFails && p.n == 2 {
            return Err(CaseError::new(&case.label, "deliberate failure"));
        }
        if self.0 == Mode::Runaway && p.n == 2 {
            let case_progress = progress.case(&case.label, 1.0);
            let mut step = 0u64;
            let limit = loop {
                if let Some(limit) = case_progress.exceeded() {
                    break limit;
                }
                step += 1;
                std::thread::sleep(std::time::Duration::from_millis(1));
            };
            let mut out = CaseOutput::default();
            out.metric("value", 0.0);
            out.metric("square", p.x * p.x);
            out.status = CaseStatus::TimedOut {
                t: step as f64 * 1e-3,
                step,
                limit_s: limit.as_secs_f64(),
            };
            return Ok(out);
        }
        let mut out = CaseOutput::default();
        // A deterministic but non-trivial value, so thread-count independence is tested.
        let v: f64 = (0..10_000)
            .map(|i| ((i as f64) * p.x).sin() / (1.0 + p.n as f64))
            .sum();
        out.metric("value", v);
        out.metric("square", p.x * p.x);
        let mut history = Series::new("history", &["t [s]", "e [J]"]);
        for step in 0..3 {
            history.push(&case.label, vec![step as f64, p.x * step as f64]);
        }
        out.series.push(history);
        if p.x > 2.5 {
            out.status = CaseStatus::Unstable {
                t: 0.5,
                step: 7,
                reason: "blew up".into(),
            };
        }
        Ok(out)
    }
    fn summarise(&self, input: &SummaryInput<'_>) -> Result<Summary, CaseError> {
        let mut s = Summary::default();
        let mut fig = Figure::new(
            if self.0 == Mode::BadSeries {
                "bad name!"
            } else {
                "squares"
            },
            "x²",
            Axis::linear("x", "m"),
            Axis::log("x²", "m²"),
        );
        fig.push(Curve::line(
            "x²",
            input
                .cases
                .iter()
                .zip(input.outputs)
                .map(|(c, o)| (c.params["x"].as_float().unwrap(), o.get("square").unwrap()))
                .collect(),
        ));
        s.figures.push(fig);
        s.markdown = "toy results".into();
        Ok(s)
    }
}

const SPEC: &str = r#"
question = "Does the runner work?"
[parameters]
x = 1.0
n = 1
[ranges]
x = "[0, 10]"
n = "[1, 4]"
[sweep.main]
x = [1.0, 2.0, 3.0]
n = [1, 2]
[profiles.quick]
estimated_runtime_s = 0.1
[profiles.full]
estimated_runtime_s = 0.1
[[checks]]
name = "squares_small"
metric = "square"
cases = "group=main;n=1"
rule = "<="
target = 5.0
why = "x = 3 gives 9, so this must fail for one case"
reference = "analytic: x²"
[[checks]]
name = "squares_bounded"
metric = "square"
cases = "group=main;n=2"
rule = "<="
target = 100.0
why = "every square is below 100, but x = 3 is unstable: that row must not pass"
reference = "analytic: x²"
[[checks]]
name = "typo_matches_nothing"
metric = "sqaure"
rule = "<="
target = 1e9
why = "a selector that matches nothing must fail"
reference = "analytic: none"
[[checks]]
name = "all_completed"
metric = "completed"
aggregate = "min"
rule = ">="
target = 1.0
why = "x = 3 is unstable"
reference = "analytic: none"
"#;

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("esph-runner-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn run(
    mode: Mode,
    out: &Path,
    threads: usize,
) -> Result<esph::study::runner::StudyResult, RunError> {
    run_with(mode, out, threads, &RunOptions::new(Path::new(".")))
}

fn run_with(
    mode: Mode,
    out: &Path,
    threads: usize,
    options: &RunOptions,
) -> Result<esph::study::runner::StudyResult, RunError> {
    let spec = StudySpec::parse(Path::new("studies/toy.toml"), SPEC).unwrap();
    let resolved = spec.resolve("quick", &[], Path::new("reference")).unwrap();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| run_study(&Toy(mode), &resolved, out, &ProgressBar::hidden(), options))
}

#[test]
fn checks_fail_when_they_should_and_reports_are_complete() {
    let out = scratch("complete");
    let r = run(Mode::Fine, &out, 2).unwrap();
    let verdicts: Vec<(&str, &str, bool)> = r
        .checks
        .iter()
        .map(|c| (c.check.as_str(), c.case.as_str(), c.pass))
        .collect();
    assert_eq!(
        verdicts,
        [
            ("squares_small", "group=main;x=1;n=1", true),
            ("squares_small", "group=main;x=2;n=1", true),
            ("squares_small", "group=main;x=3;n=1", false),
            ("squares_bounded", "group=main;x=1;n=2", true),
            ("squares_bounded", "group=main;x=2;n=2", true),
            ("squares_bounded", "group=main;x=3;n=2", false),
            ("typo_matches_nothing", "sqaure@*", false),
            ("all_completed", "min(completed@*) of 6", false),
        ]
    );
    let dir = out.join("toy");
    let checks = std::fs::read_to_string(dir.join("checks.csv")).unwrap();
    assert!(
        checks.contains("squares_small,group=main;x=3;n=1,9,<=,5,fail,analytic: x²"),
        "{checks}"
    );
    let metrics = std::fs::read_to_string(dir.join("metrics.csv")).unwrap();
    assert_eq!(
        metrics.lines().filter(|l| l.contains(",wall_s,")).count(),
        6
    );
    assert!(metrics.contains("group=main;x=3;n=2,unstable_t,0.5"));
    let series = std::fs::read_to_string(dir.join("series_squares.csv")).unwrap();
    assert!(series.starts_with("case,x [m],x² [m²]\n"), "{series}");
    let report = std::fs::read_to_string(dir.join("report.md")).unwrap();
    assert!(
        report.contains("blew up") && report.contains("no metric matches"),
        "{report}"
    );
    assert!(dir.join("fig_squares.svg").is_file() && dir.join("fig_squares.png").is_file());
    std::fs::remove_dir_all(&out).unwrap();
}

#[test]
fn results_do_not_depend_on_thread_count() {
    let (a, b) = (scratch("threads1"), scratch("threads2"));
    run(Mode::Fine, &a, 1).unwrap();
    run(Mode::Fine, &b, 2).unwrap();
    let strip = |p: &Path| -> Vec<String> {
        std::fs::read_to_string(p.join("toy/metrics.csv"))
            .unwrap()
            .lines()
            .filter(|l| !l.contains(",wall_s,"))
            .map(String::from)
            .collect()
    };
    assert_eq!(strip(&a), strip(&b));
    assert_eq!(
        std::fs::read_to_string(a.join("toy/checks.csv")).unwrap(),
        std::fs::read_to_string(b.join("toy/checks.csv")).unwrap()
    );
    std::fs::remove_dir_all(&a).unwrap();
    std::fs::remove_dir_all(&b).unwrap();
}

fn entries(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .map(|r| {
            r.map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
                .collect()
        })
        .unwrap_or_default()
}

#[test]
fn a_failing_case_or_write_leaves_no_partial_report_and_keeps_the_old_one() {
    for mode in [Mode::CaseFails, Mode::BadSeries] {
        let out = scratch(if mode == Mode::CaseFails {
            "case-fails"
        } else {
            "bad-series"
        });
        assert!(run(mode, &out, 2).is_err());
        assert!(entries(&out).is_empty(), "left behind: {:?}", entries(&out));
        // A previous good report survives a failed re-run untouched.
        run(Mode::Fine, &out, 2).unwrap();
        let before = std::fs::read_to_string(out.join("toy/checks.csv")).unwrap();
        assert!(run(mode, &out, 2).is_err());
        assert_eq!(entries(&out), ["toy"]);
        assert_eq!(
            std::fs::read_to_string(out.join("toy/checks.csv")).unwrap(),
            before
        );
        std::fs::remove_dir_all(&out).unwrap();
    }
}

#[test]
fn unknown_parameter_is_an_input_error_naming_file_and_key() {
    let spec = StudySpec::parse(
        Path::new("studies/toy.toml"),
        &SPEC.replace("n = 1\n[ranges]", "n = 1\nm = \"two\"\n[ranges]"),
    )
    .unwrap();
    let resolved = spec.resolve("quick", &[], Path::new("reference")).unwrap();
    let e = check_study(&Toy(Mode::Fine), &resolved, &Budget::for_machine(1)).unwrap_err();
    let msg = e.to_string();
    assert!(
        msg.contains("studies/toy.toml") && msg.contains("unknown field `m`"),
        "{msg}"
    );
    assert_eq!(e.errors[0].key.as_deref(), Some("parameters.m"), "{msg}");
    assert_eq!(
        e.errors[0].line,
        Some(6),
        "the spec's own line of `m = \"two\"`: {msg}"
    );
}

#[test]
fn a_check_never_passes_on_a_case_that_did_not_complete() {
    let out = scratch("incomplete");
    let r = run(Mode::Fine, &out, 2).unwrap();
    let row = r
        .checks
        .iter()
        .find(|c| c.check == "squares_bounded" && c.case == "group=main;x=3;n=2")
        .unwrap();
    assert_eq!(row.value, 9.0, "the value meets the rule");
    assert!(row.failed(), "but the case is unstable: {row:?}");
    assert!(
        row.note
            .as_deref()
            .unwrap()
            .contains("unstable at t = 0.500"),
        "{row:?}"
    );
    let report = std::fs::read_to_string(out.join("toy/report.md")).unwrap();
    assert!(
        report.contains("rests on a case that did not complete"),
        "{report}"
    );
    std::fs::remove_dir_all(&out).unwrap();
}

#[test]
fn a_runaway_case_ends_at_its_budget_as_a_recorded_result() {
    let out = scratch("runaway");
    let options = RunOptions {
        case_timeout: Some(std::time::Duration::from_millis(50)),
        ..RunOptions::new(Path::new("."))
    };
    let r = run_with(Mode::Runaway, &out, 2, &options).unwrap();
    let metrics = std::fs::read_to_string(out.join("toy/metrics.csv")).unwrap();
    for x in [1, 2, 3] {
        let case = format!("group=main;x={x};n=2");
        assert!(
            metrics.contains(&format!("{case},completed,0")),
            "{metrics}"
        );
        assert!(
            metrics.contains(&format!("{case},timed_out_step,")),
            "{metrics}"
        );
    }
    assert!(
        r.checks
            .iter()
            .filter(|c| c.check == "squares_bounded")
            .all(|c| c.failed()),
        "no check passes on a timed-out case"
    );
    let report = std::fs::read_to_string(out.join("toy/report.md")).unwrap();
    assert!(
        report.contains("wall-clock budget of 0.05 s exceeded"),
        "{report}"
    );
    std::fs::remove_dir_all(&out).unwrap();
}

#[test]
fn a_case_over_the_budget_is_refused_before_anything_runs() {
    let out = scratch("budget");
    let options = RunOptions {
        budget: Budget {
            max_particles: Some(2.5e6),
            max_bytes: 1e12,
        },
        ..RunOptions::new(Path::new("."))
    };
    let Err(RunError::Input(p)) = run_with(Mode::Fine, &out, 2, &options) else {
        panic!("x = 3 estimates 3e6 particles");
    };
    let msg = p.to_string();
    assert!(
        msg.contains("group=main;x=3;n=1")
            && msg.contains("3.00e6 particles")
            && msg.contains("--max-particles"),
        "{msg}"
    );
    assert_eq!(
        p.errors.len(),
        2,
        "both x = 3 cases, listed together: {msg}"
    );
    assert!(!out.exists(), "nothing ran, nothing was written");
}

/// A process id that does not run now.
fn dead_pid() -> u32 {
    (1_000_000..)
        .find(|p| !Path::new(&format!("/proc/{p}")).exists())
        .unwrap()
}

#[test]
fn leftovers_of_interrupted_runs_are_removed_by_the_next_run() {
    let out = scratch("leftovers");
    run(Mode::Fine, &out, 2).unwrap();
    let stale = out.join(format!(".toy.partial-{}", dead_pid()));
    std::fs::create_dir_all(&stale).unwrap();
    std::fs::write(stale.join("metrics.csv"), "half").unwrap();
    run(Mode::Fine, &out, 2).unwrap();
    assert_eq!(
        entries(&out),
        ["toy"],
        "the stale partial directory is gone"
    );
    // Interrupted between moving the old report aside and moving the new one in: the old
    // one is put back, then replaced by the new run.
    let old = out.join(format!(".toy.old-{}", dead_pid()));
    std::fs::rename(out.join("toy"), &old).unwrap();
    esph::study::runner::remove_leftovers(&out, "toy").unwrap();
    assert_eq!(entries(&out), ["toy"], "the last whole report is restored");
    std::fs::remove_dir_all(&out).unwrap();
}
