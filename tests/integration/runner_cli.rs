//! The binary's contract: bad input exits 2 with the file and the key named; `--set` works and
//! is type-checked; unknown studies are usage errors; `list` lists every study.

use crate::project::Scratch;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn esph(cwd: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_esph"))
        .current_dir(cwd)
        .args(args)
        .output()
        .expect("binary runs")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn scratch(name: &str) -> Scratch {
    Scratch::new(&format!("cli-{name}"))
}

/// A scratch project whose `studies/gradient-accuracy.toml` is `text`.
fn project_with(name: &str, text: &str) -> Scratch {
    let d = scratch(name);
    std::fs::create_dir_all(d.join("studies")).unwrap();
    for entry in std::fs::read_dir(root().join("studies")).unwrap() {
        let p = entry.unwrap().path();
        std::fs::copy(&p, d.join("studies").join(p.file_name().unwrap())).unwrap();
    }
    std::fs::write(d.join("studies/gradient-accuracy.toml"), text).unwrap();
    d
}

fn real_spec() -> String {
    std::fs::read_to_string(root().join("studies/gradient-accuracy.toml")).unwrap()
}

#[test]
fn list_shows_every_study() {
    let o = esph(&root(), &["list"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let out = String::from_utf8_lossy(&o.stdout);
    for s in esph::studies::registry() {
        assert!(out.contains(s.id()), "{out}");
    }
}

#[test]
fn malformed_toml_exits_2_naming_the_file() {
    let d = project_with("malformed", "question = \"q\"\n[parameters\nkernel = 1\n");
    let out = d.join("out");
    let o = esph(
        &d,
        &["run", "gradient-accuracy", "--out", out.to_str().unwrap()],
    );
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("gradient-accuracy.toml"),
        "{}",
        stderr(&o)
    );
    assert!(!out.join("gradient-accuracy").exists());
}

#[test]
fn unknown_parameter_key_in_toml_exits_2_naming_it() {
    let text = real_spec().replacen("[parameters]\n", "[parameters]\nbogus_key = 1\n", 1);
    let d = project_with("unknown-key", &text);
    let o = esph(
        &d,
        &[
            "run",
            "gradient-accuracy",
            "--out",
            d.join("out").to_str().unwrap(),
        ],
    );
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains("gradient-accuracy.toml") && e.contains("bogus_key"),
        "{e}"
    );
    assert!(
        e.contains("expected one of"),
        "the allowed keys are listed: {e}"
    );
}

#[test]
fn unknown_top_level_key_exits_2() {
    let text = format!("questions = \"typo\"\n{}", real_spec());
    let d = project_with("top-level", &text);
    let o = esph(
        &d,
        &[
            "run",
            "gradient-accuracy",
            "--out",
            d.join("out").to_str().unwrap(),
        ],
    );
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("questions"), "{}", stderr(&o));
}

#[test]
fn out_of_range_value_exits_2_naming_key_and_range() {
    let o = esph(
        &root(),
        &[
            "run",
            "gradient-accuracy",
            "--set",
            "jitter=0.9",
            "--out",
            scratch("range").to_str().unwrap(),
        ],
    );
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains("parameters.jitter") && e.contains("[0, 0.45]"),
        "{e}"
    );
}

/// The cylinder wake validates its box before running anything: a grid that does not divide
/// the box, a sponge slower than its zone, a cylinder too close to the box's end.
#[test]
fn cylinder_wake_rejects_a_bad_box_naming_the_key() {
    for (set, key, range) in [
        ("grid_per_d=1", "parameters.grid_per_d", "[2, 40]"),
        ("length=12.1", "parameters.grid_per_d", "must divide"),
        (
            "sponge_tau=2.0",
            "parameters.sponge_tau",
            "sponge_tau ≤ sponge_length",
        ),
        ("upstream=13.5", "parameters.upstream", "≥ 1 D"),
        ("n=4", "parameters.n", "[6, 200]"),
    ] {
        let o = esph(
            &root(),
            &[
                "run",
                "cylinder-wake",
                "--set",
                set,
                "--out",
                scratch("cylinder").to_str().unwrap(),
            ],
        );
        assert_eq!(o.status.code(), Some(2), "--set {set}: {}", stderr(&o));
        let e = stderr(&o);
        assert!(
            e.contains("cylinder-wake.toml") && e.contains(key) && e.contains(range),
            "--set {set}: {e}"
        );
    }
}

#[test]
fn bad_set_exits_2_naming_file_and_key() {
    let out = scratch("bad-set");
    for (set, key) in [
        ("nope=1", "nope"),
        ("dx=\"coarse\"", "dx"),
        ("seed=1.5", "seed"),
        ("sweep.nogroup.dx=[0.1]", "sweep.nogroup.dx"),
        ("novalue", "novalue"),
    ] {
        let o = esph(
            &root(),
            &[
                "run",
                "gradient-accuracy",
                "--set",
                set,
                "--out",
                out.to_str().unwrap(),
            ],
        );
        assert_eq!(o.status.code(), Some(2), "--set {set}: {}", stderr(&o));
        let e = stderr(&o);
        assert!(e.contains(key), "--set {set}: {e}");
        if set.contains('=') {
            assert!(e.contains("gradient-accuracy.toml"), "--set {set}: {e}");
        }
    }
    assert!(
        !out.join("gradient-accuracy").exists(),
        "bad input leaves no report"
    );
}

#[test]
fn unknown_study_and_bad_profile_exit_2() {
    let o = esph(&root(), &["run", "no-such-study"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("kernel-normalisation"),
        "known studies are listed: {}",
        stderr(&o)
    );
    let o = esph(&root(), &["run", "gradient-accuracy", "--profile", "huge"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("profiles.huge"), "{}", stderr(&o));
}

#[test]
fn set_overrides_change_the_run() {
    let out = scratch("set-ok");
    let o = esph(
        &root(),
        &[
            "run",
            "gradient-accuracy",
            "--jobs",
            "1",
            "--set",
            "kernel=wendland_c2",
            "--set",
            "sweep.jittered.seed=[11, 12]",
            "--out",
            out.to_str().unwrap(),
        ],
    );
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}\n{}",
        String::from_utf8_lossy(&o.stdout),
        stderr(&o)
    );
    let report = std::fs::read_to_string(out.join("gradient-accuracy/report.md")).unwrap();
    assert!(
        report.contains("kernel=wendland_c2") && report.contains("kernel = \"wendland_c2\""),
        "overrides are recorded"
    );
    let metrics = std::fs::read_to_string(out.join("gradient-accuracy/metrics.csv")).unwrap();
    assert!(
        metrics.contains("seed=12") && !metrics.contains("seed=1,"),
        "sweep list replaced"
    );
    std::fs::remove_dir_all(&out).unwrap();
}

/// Output into a closed pipe (`esph list | head -0`) ends the binary quietly, by `SIGPIPE`,
/// instead of a `println!` panic ("failed printing to stdout: Broken pipe", exit 101). The
/// pipe's read end is closed before the binary starts, so every write meets it closed.
#[cfg(unix)]
#[test]
fn a_closed_stdout_ends_the_binary_quietly() {
    use std::os::unix::process::ExitStatusExt;
    let (reader, writer) = std::io::pipe().unwrap();
    drop(reader);
    let o = Command::new(env!("CARGO_BIN_EXE_esph"))
        .current_dir(root())
        .arg("list")
        .stdout(writer)
        .output()
        .expect("binary runs");
    assert_eq!(
        o.status.signal(),
        Some(libc::SIGPIPE),
        "{:?}: {}",
        o.status,
        stderr(&o)
    );
    assert!(!stderr(&o).contains("panicked"), "{}", stderr(&o));
}
