//! Every study file has a registered study and vice versa, every referenced reference file
//! exists, and every study's `quick` profile runs through the binary with all checks passing
//! (the README's main command, `esph run all`, on a fresh output directory). The same run is
//! the CI accuracy gate: `esph baseline diff` (with `CI` set, so nothing is written) must find
//! no `regressed` or `missing` metric for any study with a quick baseline file, and the summary
//! must be written, with every claim test of a study that ran finding its metric. The same
//! reports' `index.html` is then opened in headless Chromium (see `browser/`): no broken image,
//! no script error, no page wider than the window, a section for every study; its screenshot is
//! left in `target/tmp/index-screenshot-<width>.png`.

use crate::browser;
use crate::project::{Scratch, read};

use esph::study::spec::StudySpec;
use std::collections::BTreeSet;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn study_files() -> BTreeSet<String> {
    std::fs::read_dir(root().join("studies"))
        .expect("studies/ exists")
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .filter(|p| !p.ends_with(esph::summary::SUMMARY_SPEC))
        .filter(|p| !p.ends_with(esph::study::methods::LIBRARY_FILE))
        .map(|p| p.file_stem().unwrap().to_string_lossy().into_owned())
        .collect()
}

#[test]
fn every_toml_has_a_study_and_every_study_a_toml() {
    let registered: BTreeSet<String> = esph::studies::registry()
        .iter()
        .map(|s| s.id().to_string())
        .collect();
    assert_eq!(
        study_files(),
        registered,
        "studies/*.toml and the registry in src/studies/mod.rs differ"
    );
    assert!(!registered.is_empty());
    assert!(
        !registered.contains(esph::summary::SUMMARY_DIR),
        "`summary` is the cross-study report's directory, not a study id"
    );
    esph::summary::SummarySpec::load(&root().join(esph::summary::SUMMARY_SPEC))
        .unwrap_or_else(|e| panic!("{e}"));
}

#[test]
fn every_spec_parses_and_every_reference_file_exists() {
    for id in study_files() {
        let spec = StudySpec::load(&root().join("studies").join(format!("{id}.toml")))
            .unwrap_or_else(|e| panic!("{e}"));
        assert!(
            !spec.checks.is_empty(),
            "{id}: a study without checks judges nothing"
        );
        for r in &spec.references {
            let p = root().join("reference").join(&r.file);
            assert!(
                p.is_file(),
                "{id}: reference `{}` names missing file {}",
                r.id,
                p.display()
            );
        }
        for c in &spec.checks {
            assert!(
                c.reference.starts_with("analytic:")
                    || spec.references.iter().any(|r| r.id == c.reference),
                "{id}: check {} has an unknown reference",
                c.name
            );
        }
    }
}

#[test]
fn quick_profiles_run_and_pass() {
    let out = Scratch::new("studies-quick");
    let run = Command::new(env!("CARGO_BIN_EXE_esph"))
        .current_dir(root())
        .args(["run", "all", "--profile", "quick", "--jobs", "2", "--out"])
        .arg(&*out)
        .output()
        .expect("binary runs");
    let stdout = String::from_utf8_lossy(&run.stdout);
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert_eq!(
        run.status.code(),
        Some(0),
        "stdout:\n{stdout}\nstderr:\n{stderr}"
    );
    for s in esph::studies::registry() {
        let dir = out.join(s.id());
        for f in ["report.md", "metrics.csv", "checks.csv"] {
            assert!(dir.join(f).is_file(), "{}: missing {f}", s.id());
        }
        let checks = read(&dir.join("checks.csv"));
        assert!(checks.starts_with("check,case,value,rule,target,verdict,reference\n"));
        let spec = esph::cli::load_spec(&root(), s.id()).unwrap();
        for l in checks.lines().skip(1) {
            let name = l.split([',', '[']).next().unwrap_or("");
            let spec_of = spec.checks.iter().find(|c| c.name == name);
            let may_be_inconclusive = spec_of
                .is_some_and(|c| c.on_incomplete == esph::study::check::OnIncomplete::Inconclusive);
            if spec_of.is_some_and(|c| c.known_failure.is_some()) {
                // Strict: a known failure that passes must lose its `known_failure` key.
                assert!(
                    l.contains(",fail,"),
                    "{}: a check marked known_failure did not fail; remove the key:\n{l}",
                    s.id()
                );
                continue;
            }
            assert!(
                l.contains(",pass,") || (may_be_inconclusive && l.contains(",inconclusive,")),
                "{}: a check that did not pass (inconclusive only where the spec says \
                 on_incomplete = \"inconclusive\"; fail only where it says known_failure):\n{l}\n{checks}",
                s.id()
            );
        }
        let metrics = read(&dir.join("metrics.csv"));
        assert!(metrics.starts_with("case,metric,value\n"));
        estimates_bound_what_the_cases_took(*s, &spec, &metrics);
        let cases: BTreeSet<&str> = metrics
            .lines()
            .skip(1)
            .filter_map(|l| l.split(',').next())
            .filter(|c| !c.contains("estimator="))
            .collect();
        let timed: BTreeSet<&str> = metrics
            .lines()
            .filter(|l| l.contains(",wall_s,"))
            .filter_map(|l| l.split(',').next())
            .collect();
        let case_rows: BTreeSet<&str> = cases
            .iter()
            .copied()
            .filter(|c| timed.contains(c))
            .collect();
        assert!(
            !timed.is_empty() && case_rows == timed,
            "{}: every case records wall_s",
            s.id()
        );
        let report = read(&dir.join("report.md"));
        for needle in [
            "## Checks",
            "## Provenance",
            "git revision",
            "resolved-spec hash",
            "threads | 2",
        ] {
            assert!(
                report.contains(needle),
                "{}: report.md lacks `{needle}`",
                s.id()
            );
        }
        let figures: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| n.starts_with("fig_") && n.ends_with(".svg"))
            .collect();
        assert!(!figures.is_empty(), "{}: no figures", s.id());
        for f in figures {
            let stem = f.trim_start_matches("fig_").trim_end_matches(".svg");
            assert!(
                dir.join(format!("series_{stem}.csv")).is_file(),
                "{}: figure {f} has no series",
                s.id()
            );
            assert!(dir.join(format!("fig_{stem}.png")).is_file());
        }
    }
    let index = read(&out.join("index.md"));
    for s in esph::studies::registry() {
        assert!(
            index.contains(&format!("[report]({}/report.md)", s.id())),
            "index.md:\n{index}"
        );
    }
    assert!(
        index.contains("[Summary](summary/report.md)"),
        "index.md links the summary:\n{index}"
    );
    let summary = read(&out.join("summary/report.md"));
    for needle in [
        "## Claims",
        "## Best against best",
        "## Accuracy versus cost",
        "## eSPH / SPH cost ratio",
    ] {
        assert!(summary.contains(needle), "summary lacks `{needle}`");
    }
    let claims = read(&out.join("summary/claims.csv"));
    let ran: Vec<&str> = esph::studies::registry().iter().map(|s| s.id()).collect();
    for line in claims.lines().skip(1) {
        let study = line.split(',').nth(1).unwrap_or("");
        assert!(
            !ran.contains(&study) || !line.contains("no metric"),
            "a claim test of `{study}`, which ran, selects nothing: fix studies/summary.toml\n{line}"
        );
    }
    // Every pick rule's candidates name cases the quick profile ran, one configuration each.
    let picks = read(&out.join("summary/picks.csv"));
    assert!(picks.lines().count() > 1, "no pick candidates:\n{picks}");
    for line in picks.lines().skip(1) {
        assert!(
            !line.contains("no metric") && !line.contains("a candidate names one"),
            "a pick candidate selects no case, or several: fix studies/summary.toml\n{line}"
        );
    }
    accuracy_gate(&out);
    html_report_renders(&out);
    // The case cache (`<out>/.cache`) stays, by design; anything else hidden is a leftover
    // of a report written in a temporary directory.
    let cache = esph::study::cache::cache_dir(&out);
    assert!(
        cache.is_dir(),
        "the run stores its cases in {}",
        cache.display()
    );
    let leftovers: Vec<_> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| {
            p != &cache
                && p.file_name()
                    .is_some_and(|n| n.to_string_lossy().starts_with('.'))
        })
        .collect();
    assert!(leftovers.is_empty(), "temporary files left: {leftovers:?}");
    std::fs::remove_dir_all(&out).unwrap();
}

/// `index.html` is self-contained and, in headless Chromium at a desktop and a narrow
/// window, shows every study's section and every figure, with no script error and nothing
/// wider than the window.
fn html_report_renders(out: &Path) {
    let index = out.join("index.html");
    let html = read(&index);
    assert!(!html.contains("<script"), "index.html runs no script");
    assert!(
        !html.contains("src=\"http") && !html.contains("href=\"http://"),
        "index.html loads nothing from the network"
    );
    let figures: usize = esph::studies::registry()
        .iter()
        .map(|s| s.id())
        .chain([esph::summary::SUMMARY_DIR])
        .map(|id| {
            std::fs::read_dir(out.join(id))
                .unwrap()
                .filter(|e| {
                    let n = e.as_ref().unwrap().file_name();
                    let n = n.to_string_lossy();
                    n.starts_with("fig_") && n.ends_with(".svg")
                })
                .count()
        })
        .sum();
    let expected: Vec<String> = std::iter::once("summary".to_string())
        .chain(
            esph::studies::registry()
                .iter()
                .map(|s| format!("study-{}", s.id())),
        )
        .collect();
    for id in &expected {
        assert!(
            html.contains(&format!("<section id=\"{id}\"")),
            "index.html has no section {id}"
        );
    }
    let Some(exe) = browser::find() else {
        browser::skip(
            "no Chromium for index.html (set ESPH_CHROMIUM, or `apt-get install chromium`; \
             .ci/run installs it)",
        );
        return;
    };
    for size in [(1280, 900), (720, 900)] {
        let page = browser::inspect(&exe, &index, size).unwrap_or_else(|e| panic!("{e}"));
        let shot = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
            .join(format!("index-screenshot-{}.png", size.0));
        std::fs::write(&shot, &page.screenshot).unwrap();
        let problems = page.problems(&expected);
        assert!(
            problems.is_empty(),
            "index.html at {size:?} (screenshot {}):\n{}",
            shot.display(),
            problems.join("\n")
        );
        assert!(
            page.images >= figures,
            "{} images on the page, {figures} figures in the reports",
            page.images
        );
        let _ = writeln!(
            std::io::stderr(),
            "index.html at {}×{}: {} images, {} sections, {:.0} px tall, no problem; screenshot {}",
            size.0,
            size.1,
            page.images,
            page.sections.len(),
            page.height,
            shot.display()
        );
    }
}

/// The resource estimate of every case against what it measured: particles at least the
/// fluid particles and at most 4× all the particles the case held (fluid and walls; the
/// estimate's bounding box may add more), steps of a
/// completed case within a factor 4 of those taken.
fn estimates_bound_what_the_cases_took(
    study: &dyn esph::study::Study,
    spec: &StudySpec,
    metrics: &str,
) {
    let resolved = spec
        .resolve("quick", &[], &root().join("reference"))
        .unwrap();
    let value = |case: &str, name: &str| {
        metrics.lines().find_map(|l| {
            l.strip_prefix(&format!("{case},{name},"))
                .and_then(|v| v.parse::<f64>().ok())
        })
    };
    for case in &resolved.cases {
        let e = study.estimate(case).unwrap();
        let particles = value(&case.label, "fluid_particles").or(value(&case.label, "particles"));
        let held = particles.map(|n| n + value(&case.label, "wall_particles").unwrap_or(0.0));
        if let (Some(n), Some(held)) = (particles, held) {
            assert!(
                e.particles >= n && e.particles <= 4.0 * held,
                "{}: {}: estimate {} particles, measured {n} fluid, {held} in all",
                study.id(),
                case.label,
                e.particles
            );
        }
        let completed = value(&case.label, "completed") == Some(1.0);
        let steps = value(&case.label, "steps")
            .or_else(|| Some(value(&case.label, "particle_steps")? / particles?));
        if let (Some(steps), true) = (steps, completed) {
            assert!(
                e.steps >= steps / 4.0 && e.steps <= 4.0 * steps,
                "{}: {}: estimate {} steps, took {steps}",
                study.id(),
                case.label,
                e.steps
            );
        }
    }
}

/// The accuracy regression gate: every registered study declares `[[baselines]]` (the
/// chaotic flows by an ensemble's spread, see `src/study/baseline.rs`) and is compared with its
/// quick baseline file; `regressed`, `missing` or
/// `new` (no accepted value, or no file at all) fails the build (so `.ci/run` does). `CI` is
/// set so the diff writes no pending file into the work tree.
fn accuracy_gate(out: &Path) {
    let gated: Vec<&str> = esph::studies::registry()
        .iter()
        .map(|s| s.id())
        .filter(|id| {
            let declares = !esph::cli::load_spec(&root(), id)
                .unwrap()
                .baselines
                .is_empty();
            declares
                || root()
                    .join(format!("tests/baselines/{id}.quick.csv"))
                    .is_file()
        })
        .collect();
    let ungated: Vec<&str> = esph::studies::registry()
        .iter()
        .map(|s| s.id())
        .filter(|id| !gated.contains(id))
        .collect();
    assert!(
        ungated.is_empty(),
        "every study is gated (issue 17); these declare no [[baselines]]: {ungated:?}"
    );
    let diff = Command::new(env!("CARGO_BIN_EXE_esph"))
        .current_dir(root())
        .env("CI", "1")
        .args(["baseline", "diff"])
        .args(&gated)
        .args(["--profile", "quick", "--reports"])
        .arg(out)
        .output()
        .expect("binary runs");
    let stdout = String::from_utf8_lossy(&diff.stdout);
    let stderr = String::from_utf8_lossy(&diff.stderr);
    let bad: Vec<&str> = stdout
        .lines()
        .filter(|l| {
            let l = l.trim_start();
            l.starts_with("regressed") || l.starts_with("missing") || l.starts_with("new ")
        })
        .collect();
    assert!(
        diff.status.code() == Some(0) && bad.is_empty(),
        "accuracy regression against tests/baselines/ (if intended: `esph run all`, \
         `esph baseline diff`, review the .new files, `esph baseline accept`):\n{}\n\
         stdout:\n{stdout}\nstderr:\n{stderr}",
        bad.join("\n")
    );
    for id in &gated {
        assert!(
            stdout.contains(&format!("{id} [quick] vs tests/baselines/{id}.quick.csv")),
            "{id} was not compared:\n{stdout}"
        );
    }
}

#[test]
fn results_do_not_depend_on_thread_count() {
    let metrics = |jobs: &str| {
        let out =
            std::env::temp_dir().join(format!("esph-studies-jobs{jobs}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&out);
        let run = Command::new(env!("CARGO_BIN_EXE_esph"))
            .current_dir(root())
            .args(["run", "gradient-accuracy", "--jobs", jobs, "--out"])
            .arg(&out)
            .output()
            .expect("binary runs");
        assert_eq!(
            run.status.code(),
            Some(0),
            "{}",
            String::from_utf8_lossy(&run.stderr)
        );
        let m: Vec<String> = read(&out.join("gradient-accuracy/metrics.csv"))
            .lines()
            .filter(|l| !l.contains(",wall_s,"))
            .map(String::from)
            .collect();
        let c = read(&out.join("gradient-accuracy/checks.csv"));
        std::fs::remove_dir_all(&out).unwrap();
        (m, c)
    };
    assert_eq!(metrics("1"), metrics("2"));
}
