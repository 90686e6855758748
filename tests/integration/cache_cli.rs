//! The case cache and sweeps spread over processes (issue 17), through the binary, on the
//! cheapest studies: a rerun reuses every case and says so; a one-case edit of the spec
//! recomputes exactly that case; an edit of one method entry only the cases that run it, and
//! an edit of a reference file every case; a cached result is bit-identical to a fresh one
//! (every CSV, figure and picture); a study run as 3 shards plus `esph report` gives the
//! metrics of one run; bad keys and shards are usage errors (exit status 2) found before
//! anything runs; a damaged entry is recomputed; a case that timed out is not stored.

use crate::project::{Scratch, edit, esph_ci, read, scratch_project, text};
use std::path::Path;
use std::process::Output;

fn esph(cwd: &Path, args: &[&str]) -> Output {
    esph_ci(cwd, None, args)
}

/// Runs and expects exit status `code`; returns stdout.
fn esph_ok(cwd: &Path, code: i32, args: &[&str]) -> String {
    let o = esph(cwd, args);
    assert_eq!(o.status.code(), Some(code), "{args:?}\n{}", text(&o));
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// A scratch project: the real `studies/` and `reference/`.
fn project(name: &str) -> Scratch {
    scratch_project("cache", name)
}

/// `metrics.csv` without the wall-clock timings (`wall_s`, `pass_wall_s.<pass>`).
fn metrics_but_wall(report: &Path) -> String {
    read(&report.join("metrics.csv"))
        .lines()
        .filter(|l| !l.contains(",wall_s,") && !l.contains(",pass_wall_s."))
        .map(|l| format!("{l}\n"))
        .collect()
}

/// The rows `| case | key | result |` of the report's case cache table, as (case, result).
fn cache_table(report: &Path) -> Vec<(String, String)> {
    read(&report.join("report.md"))
        .lines()
        .filter_map(|l| {
            let cells: Vec<&str> = l.split('|').map(str::trim).collect();
            match cells.as_slice() {
                ["", case, key, result, ""] if key.starts_with('`') => {
                    Some((case.to_string(), result.to_string()))
                }
                _ => None,
            }
        })
        .collect()
}

fn computed(report: &Path) -> Vec<String> {
    cache_table(report)
        .into_iter()
        .filter(|(_, r)| r == "computed")
        .map(|(c, _)| c)
        .collect()
}

const GRADIENT: &str = "studies/gradient-accuracy.toml";

#[test]
fn a_rerun_reuses_every_case_and_a_one_case_edit_recomputes_exactly_that_case() {
    let d = project("rerun");
    let report = d.join("out/gradient-accuracy");
    let run = |extra: &[&str]| {
        let mut args = vec!["run", "gradient-accuracy", "--jobs", "2", "--out", "out"];
        args.extend_from_slice(extra);
        esph_ok(&d, 0, &args)
    };
    let first = run(&[]);
    assert!(first.contains("0 of 42 cases cached"), "{first}");
    assert_eq!(computed(&report).len(), 42);
    let original = read(&report.join("metrics.csv"));
    let entries = std::fs::read_dir(d.join("out/.cache/gradient-accuracy"))
        .unwrap()
        .count();
    assert_eq!(entries, 42, "one entry per case");

    let again = run(&[]);
    assert!(again.contains("42 of 42 cases cached"), "{again}");
    assert!(computed(&report).is_empty());
    assert!(read(&report.join("report.md")).contains("42 of 42 cases **cached**"));
    assert_eq!(
        read(&report.join("metrics.csv")),
        original,
        "a cached case keeps every metric of the run that computed it, wall_s included"
    );

    // One value of the quick profile's smoothing sweep changed: one new case.
    edit(
        &d.join(GRADIENT),
        "sweep.smoothing = { h_over_dx = [1.5, 2.0, 3.0, 4.0] }",
        "sweep.smoothing = { h_over_dx = [1.5, 2.0, 3.0, 3.5] }",
    );
    let edited = run(&[]);
    assert!(edited.contains("41 of 42 cases cached"), "{edited}");
    assert_eq!(computed(&report), ["group=smoothing;h_over_dx=3.5"]);

    // --fresh recomputes every case, to the same bits.
    let cached = metrics_but_wall(&report);
    let fresh = run(&["--fresh"]);
    assert!(fresh.contains("0 of 42 cases cached"), "{fresh}");
    assert_eq!(computed(&report).len(), 42);
    assert_eq!(metrics_but_wall(&report), cached);
    std::fs::remove_dir_all(&d).unwrap();
}

/// The hydrostatic tank, coarse and short (3 flow cases, 1 s).
const HYDROSTATIC: [&str; 6] = [
    "--set",
    "dx=0.05",
    "--set",
    "t_end=0.5",
    "--set",
    "ramp=0.25",
];

#[test]
fn a_method_edit_reruns_its_cases_and_a_reference_edit_every_case() {
    let d = project("touched");
    let report = d.join("out/hydrostatic");
    let run = || {
        let mut args = vec!["run", "hydrostatic", "--out", "out"];
        args.extend_from_slice(&HYDROSTATIC);
        // The checks fail at this resolution (exit status 1); the cache does not care.
        esph_ok(&d, 1, &args)
    };
    run();
    assert_eq!(computed(&report).len(), 4);
    run();
    assert!(computed(&report).is_empty());
    // The eSPH entry of the method library: the two eSPH cases, not the SPH or ASPH one.
    let library = d.join("studies/methods.toml");
    let t = read(&library);
    let at = t.find("\n[esph_wendland]\n").expect("the entry");
    let (head, entry) = t.split_at(at);
    let entry = entry.replacen("\na_max = 1.8\n", "\na_max = 1.7\n", 1);
    assert_ne!(entry, t[at..], "a_max is set in the entry");
    std::fs::write(&library, format!("{head}{entry}")).unwrap();
    run();
    assert_eq!(
        computed(&report),
        [
            "group=esph;method=esph_wendland;methods.esph_wendland.gain=1",
            "group=esph;method=esph_wendland;methods.esph_wendland.gain=100",
        ]
    );
    // The study's reference file: every case (a case may read it).
    let reference = d.join("reference/hydrostatic_tank_adami2012.csv");
    let mut t = read(&reference);
    t.push('\n');
    std::fs::write(&reference, t).unwrap();
    run();
    assert_eq!(computed(&report).len(), 4);
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn a_cached_result_is_bit_identical_to_a_fresh_one_pictures_included() {
    let d = project("identical");
    let args = [
        "run",
        "dam-break",
        "--set",
        "sweep.convergence.method=[\"sph\", \"esph\"]",
        "--set",
        "sweep.convergence.resolution=[8]",
        "--set",
        "sweep.modern.resolution=[8]",
        "--set",
        "sweep.best_coarse.method=[\"delta_sph\"]",
        "--set",
        "sweep.best_coarse.resolution=[8]",
        "--set",
        "sweep.best_coarse.replica=[1]",
        "--set",
        "sweep.best_fine.method=[\"esph_map\"]",
        "--set",
        "sweep.best_fine.resolution=[8]",
        "--set",
        "sweep.best_fine.replica=[1]",
        "--set",
        "t_end_front_scale=1.0",
        "--set",
        "snapshots_front_scale=[0.5]",
        "--surface",
        "--out",
    ];
    let run = |out: &str, extra: &[&str]| {
        let mut a = args.to_vec();
        a.push(out);
        a.extend_from_slice(extra);
        // The checks want the quick profile's resolutions (exit status 1).
        esph_ok(&d, 1, &a)
    };
    run("a", &[]);
    let cached = run("a", &[]);
    assert!(cached.contains("6 of 6 cases cached"), "{cached}");
    run("b", &["--fresh"]);
    let (a, b) = (d.join("a/dam-break"), d.join("b/dam-break"));
    let mut names: Vec<String> = std::fs::read_dir(&a)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert!(
        names.iter().any(|n| n.starts_with("surface_snapshot_")),
        "the cases draw pictures with contours: {names:?}"
    );
    let mut compared = 0;
    for name in &names {
        if matches!(
            name.as_str(),
            "report.md" | "section.html" | "provenance.csv" | "metrics.csv"
        ) || name.contains("wall_time")
        {
            continue;
        }
        let (x, y) = (
            std::fs::read(a.join(name)).unwrap(),
            std::fs::read(b.join(name)).unwrap(),
        );
        assert!(
            x == y,
            "{name} differs between the cached and the fresh run"
        );
        compared += 1;
    }
    assert!(compared >= 20, "{compared} files compared: {names:?}");
    assert_eq!(metrics_but_wall(&a), metrics_but_wall(&b));
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn three_shards_and_report_give_the_metrics_of_one_run() {
    let d = project("shards");
    esph_ok(
        &d,
        0,
        &["run", "gradient-accuracy", "--jobs", "1", "--out", "one"],
    );
    let keys = esph_ok(&d, 0, &["cases", "gradient-accuracy"]);
    let keys: Vec<&str> = keys.lines().collect();
    assert_eq!(keys.len(), 42);
    assert!(keys.iter().all(|k| k.starts_with("gradient-accuracy/")));
    let mut total = 0;
    for shard in ["1/3", "2/3", "3/3"] {
        if shard == "3/3" {
            // Before the last shard the report lacks its cases: nothing is written.
            let o = esph(&d, &["report", "gradient-accuracy", "--reports", "sharded"]);
            assert_eq!(o.status.code(), Some(1), "{}", text(&o));
            assert!(
                text(&o).contains("14 of 42 cases are not in the cache"),
                "{}",
                text(&o)
            );
            assert!(!d.join("sharded/gradient-accuracy").exists());
        }
        let out = esph_ok(
            &d,
            0,
            &[
                "run",
                "gradient-accuracy",
                "--shard",
                shard,
                "--jobs",
                "1",
                "--out",
                "sharded",
            ],
        );
        assert!(
            out.contains("gradient-accuracy: 14 of 42 cases: 14 computed, 0 cached"),
            "{out}"
        );
        total += 14;
    }
    assert_eq!(total, keys.len());
    assert!(
        !d.join("sharded/gradient-accuracy").exists(),
        "shards write no report"
    );
    let report = esph_ok(
        &d,
        0,
        &["report", "gradient-accuracy", "--reports", "sharded"],
    );
    assert!(report.contains("42 of 42 cases cached"), "{report}");
    let (one, sharded) = (
        d.join("one/gradient-accuracy"),
        d.join("sharded/gradient-accuracy"),
    );
    assert_eq!(metrics_but_wall(&sharded), metrics_but_wall(&one));
    assert_eq!(
        read(&sharded.join("checks.csv")),
        read(&one.join("checks.csv"))
    );
    assert!(d.join("sharded/index.md").is_file());

    // One case by its key: computed once, then found.
    let key = keys[5];
    let run_one = |dir: &str| esph_ok(&d, 0, &["run", "--case", key, "--case", key, "--out", dir]);
    assert!(run_one("single").contains("1 of 42 cases: 1 computed, 0 cached"));
    assert!(run_one("single").contains("1 of 42 cases: 0 computed, 1 cached"));
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn bad_keys_and_shards_are_usage_errors_before_anything_runs() {
    let d = project("bad");
    let zero = "gradient-accuracy/00000000000000000000000000000000";
    let keys = esph_ok(
        &d,
        0,
        &["cases", "gradient-accuracy", "--set", "dx=0.03125"],
    );
    let key = keys.lines().last().unwrap().to_string();
    for (args, needle) in [
        (
            vec!["run", "--case", zero],
            "no case of gradient-accuracy has this key with --profile quick and no --set",
        ),
        // A key of another --set names no case without it.
        (
            vec!["run", "--case", key.as_str()],
            "esph cases gradient-accuracy",
        ),
        (
            vec!["run", "--case", "gradient-accuracy/xyz"],
            "expected a key",
        ),
        (
            vec![
                "run",
                "--case",
                "no-such-study/00000000000000000000000000000000",
            ],
            "unknown study `no-such-study`",
        ),
        (
            vec!["run", "gradient-accuracy", "--shard", "0/3"],
            "1 ≤ I ≤ N",
        ),
        (
            vec!["run", "gradient-accuracy", "--shard", "4/3"],
            "1 ≤ I ≤ N",
        ),
        (
            vec!["run", "hydrostatic", "--shard", "1/2", "--vtk"],
            "--vtk with --case or --shard",
        ),
        (
            vec!["run", "gradient-accuracy", "--case", zero],
            "cannot be used with",
        ),
        (
            vec!["cases", "gradient-accuracy", "--set", "nope=1"],
            "gradient-accuracy.toml",
        ),
        (
            vec!["report", "gradient-accuracy", "--profile", "huge"],
            "profiles.huge",
        ),
    ] {
        let o = esph(&d, &args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", text(&o));
        assert!(
            text(&o).contains(needle),
            "{args:?}: `{needle}` in {}",
            text(&o)
        );
    }
    assert!(!d.join("reports").exists(), "nothing ran or was written");
    let ok = esph_ok(&d, 0, &["run", "--case", &key, "--set", "dx=0.03125"]);
    assert!(ok.contains("1 computed"), "{ok}");
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn a_damaged_entry_is_recomputed_with_a_warning() {
    let d = project("damaged");
    let args = [
        "run",
        "gradient-accuracy",
        "--set",
        "sweep.smoothing.h_over_dx=[2.0]",
        "--out",
        "out",
    ];
    esph_ok(&d, 0, &args);
    let dir = d.join("out/.cache/gradient-accuracy");
    let entry = std::fs::read_dir(&dir)
        .unwrap()
        .next()
        .unwrap()
        .unwrap()
        .path();
    std::fs::write(&entry, "{\"key\": \"trunc").unwrap();
    let o = esph(&d, &args);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    assert!(
        text(&o).contains("ignoring a damaged cache entry"),
        "{}",
        text(&o)
    );
    let n = std::fs::read_dir(&dir).unwrap().count();
    assert!(
        text(&o).contains(&format!("{} of {n} cases cached", n - 1)),
        "{}",
        text(&o)
    );
    assert!(
        read(&entry).starts_with("{\"key\":\"esph case key 1"),
        "rewritten"
    );
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn a_timed_out_case_is_not_stored() {
    let d = project("timeout");
    // The quick hydrostatic cases take seconds each: 0.2 s stops every one of them.
    let args = [
        "run",
        "hydrostatic",
        "--case-timeout",
        "0.2",
        "--out",
        "out",
    ];
    for _ in 0..2 {
        let out = esph_ok(&d, 1, &args);
        assert!(out.contains("0 of 4 cases cached"), "{out}");
    }
    assert!(!d.join("out/.cache/hydrostatic").exists());
    assert!(
        read(&d.join("out/hydrostatic/report.md")).contains("Not stored: the 4 that timed out")
    );
    std::fs::remove_dir_all(&d).unwrap();
}
