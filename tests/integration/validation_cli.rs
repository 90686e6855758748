//! The validation phase through the binary (issue 16): bad input is found before any case
//! runs and reported all at once with exit status 2, naming the file, the key and what is
//! allowed; the project root comes from the working directory or `--root`, never from the
//! build directory; `index.md` follows each study as it finishes.

use crate::project::{Scratch, edit, esph_ci, root, scratch_project};
use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

/// Runs the binary in `cwd` without `CI`.
fn esph(cwd: &Path, args: &[&str]) -> Output {
    esph_ci(cwd, None, args)
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A scratch project: the real `studies/` and `reference/`.
fn project(name: &str) -> Scratch {
    scratch_project("validation", name)
}

#[test]
fn late_problems_are_found_before_anything_runs_and_listed_together() {
    let d = project("late");
    std::fs::remove_file(d.join("reference/hydrostatic_tank_adami2012.csv")).unwrap();
    edit(
        &d.join("studies/gradient-accuracy.toml"),
        "cases = \"group=jittered\"",
        "cases = \"group=jitterd\"",
    );
    std::fs::write(d.join("a-file"), "not a directory").unwrap();
    let start = Instant::now();
    let o = esph(
        &d,
        &["run", "hydrostatic", "gradient-accuracy", "--out", "a-file"],
    );
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    for needle in [
        "hydrostatic.toml:",
        "references[0].file",
        "hydrostatic_tank_adami2012.csv",
        "gradient-accuracy.toml:",
        ".cases",
        "`group=jitterd` selects no case",
        "--out a-file: exists and is not a directory",
    ] {
        assert!(e.contains(needle), "`{needle}` missing from:\n{e}");
    }
    assert!(
        start.elapsed() < Duration::from_secs(20),
        "found before running"
    );
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn an_unwritable_out_is_refused_before_running() {
    let d = project("unwritable");
    let o = esph(&d, &["run", "gradient-accuracy", "--out", "/proc/esph-out"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("--out /proc/esph-out"),
        "{}",
        stderr(&o)
    );
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn a_reference_with_a_missing_column_exits_2_naming_file_and_column() {
    let d = project("column");
    let p = d.join("reference/hydrostatic_tank_adami2012.csv");
    let t = std::fs::read_to_string(&p).unwrap();
    let cut: Vec<String> = t
        .lines()
        .map(|l| {
            if l.starts_with('#') {
                l.to_string()
            } else {
                l.split(',').take(2).collect::<Vec<_>>().join(",")
            }
        })
        .collect();
    std::fs::write(&p, cut.join("\n") + "\n").unwrap();
    let o = esph(&d, &["run", "hydrostatic", "--out", "out"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains("references[0].columns")
            && e.contains("no column `p_over_rho_g_H`")
            && e.contains("hydrostatic_tank_adami2012.csv"),
        "{e}"
    );
    assert!(!d.join("out/hydrostatic").exists());
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn too_many_jobs_are_refused_with_the_real_input_error_and_no_threads() {
    let o = esph(
        &root(),
        &[
            "run",
            "hydrostatic",
            "--jobs",
            "100000",
            "--set",
            "t_end=inf",
            "--dry-run",
        ],
    );
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains("--jobs 100000") && e.contains("cores") && e.contains("--force-jobs"),
        "{e}"
    );
    assert!(
        e.contains("parameters.t_end") && e.contains("not a finite number"),
        "the input error is reported too: {e}"
    );
    assert!(!e.contains("Some("), "{e}");
}

#[test]
fn infinite_values_are_refused_naming_the_key() {
    for (set, key) in [
        ("t_end=inf", "parameters.t_end"),
        (
            "methods.esph_wendland.gain=inf",
            "parameters.methods.esph_wendland.gain",
        ),
    ] {
        let o = esph(&root(), &["run", "hydrostatic", "--set", set, "--dry-run"]);
        assert_eq!(o.status.code(), Some(2), "--set {set}: {}", stderr(&o));
        let e = stderr(&o);
        assert!(e.contains(key) && e.contains("--set"), "--set {set}: {e}");
    }
}

#[test]
fn eight_keys_of_256_values_are_an_error_not_an_empty_group() {
    let list = format!(
        "[{}]",
        (0..256)
            .map(|i| format!("{}.0", i + 1))
            .collect::<Vec<_>>()
            .join(",")
    );
    let kernels = format!(
        "[{}]",
        (0..256)
            .map(|i| format!("\"k{i}\""))
            .collect::<Vec<_>>()
            .join(",")
    );
    let mut args: Vec<String> = vec!["run".into(), "gradient-accuracy".into(), "--dry-run".into()];
    for key in [
        "dx",
        "h_over_dx",
        "a",
        "orientation_deg",
        "jitter",
        "confidence",
    ] {
        args.push("--set".into());
        args.push(format!("sweep.convergence.{key}={list}"));
    }
    args.push("--set".into());
    args.push(format!(
        "sweep.convergence.seed=[{}]",
        (1..=256)
            .map(|i| i.to_string())
            .collect::<Vec<_>>()
            .join(",")
    ));
    args.push("--set".into());
    args.push(format!("sweep.convergence.kernel={kernels}"));
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let o = esph(&root(), &args);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains("sweep.convergence") && e.contains("256 × 256") && e.contains("10000"),
        "{e}"
    );
}

#[test]
fn parse_errors_cite_the_spec_files_own_line() {
    let d = project("lines");
    let spec = d.join("studies/gradient-accuracy.toml");
    edit(
        &spec,
        "kernel = \"cubic_spline\"",
        "kernel = \"cubic_splin\"",
    );
    let line = std::fs::read_to_string(&spec)
        .unwrap()
        .lines()
        .position(|l| l.starts_with("kernel = \"cubic_splin\""))
        .unwrap()
        + 1;
    let o = esph(&d, &["run", "gradient-accuracy", "--dry-run"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains(&format!(
            "gradient-accuracy.toml:{line}: key `parameters.kernel`"
        )) && e.contains("unknown variant `cubic_splin`"),
        "line {line} of the spec file: {e}"
    );
    assert!(!e.contains("TOML parse error at line 1"), "{e}");
    edit(&spec, "jitter = 0.0\n", "jitter = \n");
    let o = esph(&d, &["run", "gradient-accuracy", "--dry-run"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let jitter_line = std::fs::read_to_string(&spec)
        .unwrap()
        .lines()
        .position(|l| l.starts_with("jitter = "))
        .unwrap()
        + 1;
    assert!(
        stderr(&o).contains(&format!("gradient-accuracy.toml:{jitter_line}:")),
        "syntax errors cite their line: {}",
        stderr(&o)
    );
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn the_root_is_the_working_directory_or_root_never_the_build_directory() {
    let outside =
        std::env::temp_dir().join(format!("esph-validation-outside-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&outside);
    std::fs::create_dir_all(&outside).unwrap();
    let o = esph(&outside, &["list"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("not inside an esph project") && stderr(&o).contains("--root"),
        "{}",
        stderr(&o)
    );
    let d = project("root");
    let o = esph(
        &outside,
        &[
            "--root",
            d.to_str().unwrap(),
            "run",
            "kernel-normalisation",
            "--out",
            "out",
        ],
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let report =
        std::fs::read_to_string(outside.join("out/kernel-normalisation/report.md")).unwrap();
    assert!(
        report.contains(&format!("| project root | `{}` |", d.display())),
        "report.md says which root: {report}"
    );
    let o = esph(&outside, &["--root", outside.to_str().unwrap(), "list"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    std::fs::remove_dir_all(&outside).unwrap();
    std::fs::remove_dir_all(&d).unwrap();
}

/// Runs a quick study and a long one; while the long one runs, `index.md` must already show
/// the quick one's fresh verdict (not the stale one it held before), then the run is ended.
#[test]
fn the_index_is_rewritten_after_each_study() {
    let d = project("index");
    let out = d.join("out");
    std::fs::create_dir_all(out.join("kernel-normalisation")).unwrap();
    std::fs::write(
        out.join("kernel-normalisation/checks.csv"),
        "check,case,value,rule,target,verdict,reference\nold,x,1,<=,0,fail,analytic: x\n",
    )
    .unwrap();
    std::fs::write(out.join("index.md"), "stale").unwrap();
    let mut child = Command::new(env!("CARGO_BIN_EXE_esph"))
        .current_dir(&d)
        .args([
            "run",
            "kernel-normalisation",
            "cylinder-wake",
            "--out",
            "out",
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("binary starts");
    let deadline = Instant::now() + Duration::from_secs(120);
    let mut index = String::new();
    while Instant::now() < deadline {
        index = std::fs::read_to_string(out.join("index.md")).unwrap_or_default();
        if index.contains("`kernel-normalisation`") && !index.contains("**1 fail**") {
            break;
        }
        std::thread::sleep(Duration::from_millis(200));
    }
    let still_running = child.try_wait().unwrap().is_none();
    let _ = child.kill();
    let _ = child.wait();
    assert!(
        index.contains("| `kernel-normalisation` |") && index.contains("4/4 pass"),
        "index.md after the first study:\n{index}"
    );
    assert!(still_running, "the second study was still running");
    std::fs::remove_dir_all(&d).unwrap();
}

/// `--case-timeout` ends the cases of a real flow study as recorded `timed out` results: the
/// report is written, says so, and no check passes on them.
#[test]
fn a_case_timeout_ends_flow_cases_as_recorded_results() {
    let out = std::env::temp_dir().join(format!("esph-validation-timeout-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let start = Instant::now();
    let o = esph(
        &root(),
        &[
            "run",
            "hydrostatic",
            "--case-timeout",
            "0.2",
            "--out",
            out.to_str().unwrap(),
        ],
    );
    assert_eq!(
        o.status.code(),
        Some(1),
        "checks fail on timed-out cases\n{}",
        stderr(&o)
    );
    assert!(start.elapsed() < Duration::from_secs(60));
    let metrics = std::fs::read_to_string(out.join("hydrostatic/metrics.csv")).unwrap();
    assert_eq!(metrics.matches(",completed,0\n").count(), 4, "{metrics}");
    assert_eq!(metrics.matches(",timed_out_t,").count(), 4, "{metrics}");
    let report = std::fs::read_to_string(out.join("hydrostatic/report.md")).unwrap();
    assert!(
        report.contains("wall-clock budget of 0.2 s exceeded"),
        "{report}"
    );
    let checks = std::fs::read_to_string(out.join("hydrostatic/checks.csv")).unwrap();
    assert!(!checks.contains(",pass,"), "{checks}");
    let o = esph(
        &root(),
        &["run", "hydrostatic", "--case-timeout", "0", "--dry-run"],
    );
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    std::fs::remove_dir_all(&out).unwrap();
}

#[test]
fn each_bad_value_is_reported_under_its_own_key() {
    for (set, key, needle) in [
        (
            "methods.sph_wendland.support_over_dx=6",
            "parameters.methods.sph_wendland.support_over_dx",
            "[1, 5]",
        ),
        ("layers=2", "parameters.layers", "do not cover the reach"),
        (
            "methods.esph_wendland.a_max=1e6",
            "parameters.methods.esph_wendland",
            "must be in [1, 4]",
        ),
        ("layers=1000000000", "parameters.layers", "[1, 16]"),
        ("dx=1e-4", "--max-memory", "particles"),
        ("dx=1e-9", "--max-memory", "5.00e17 particles"),
        ("width=1e12", "parameters.width", "(0, 1000]"),
    ] {
        // A stated budget, so that `dx=1e-4` (136 GiB) is refused on any machine.
        let o = esph(
            &root(),
            &[
                "run",
                "hydrostatic",
                "--set",
                set,
                "--max-memory",
                "8G",
                "--dry-run",
            ],
        );
        assert_eq!(o.status.code(), Some(2), "--set {set}: {}", stderr(&o));
        let e = stderr(&o);
        assert!(
            e.contains("hydrostatic.toml") && e.contains(key) && e.contains(needle),
            "--set {set}: {e}"
        );
    }
}

#[test]
fn a_numeric_parameter_without_a_declared_range_is_refused() {
    let d = project("unranged");
    edit(
        &d.join("studies/hydrostatic.toml"),
        "ramp = \"[0, 100]\"\n",
        "",
    );
    let o = esph(&d, &["run", "hydrostatic", "--dry-run"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("parameters.ramp") && stderr(&o).contains("needs a declared range"),
        "{}",
        stderr(&o)
    );
    std::fs::remove_dir_all(&d).unwrap();
}
