//! The baseline gate can fail: in a scratch copy of the project, a perturbed metric is
//! `regressed`, a removed one `missing` (exit status 1), an improvement passes with a
//! reminder; with `CI` set nothing is written and `accept` is refused; a pending file is
//! accepted and then the diff is clean; a report of the wrong profile is bad input. The
//! gate cannot be fooled by editing its CSV (a tolerance set to `inf`, a deleted file), by
//! `CI=false`, or by a bad pending file among good ones (`accept` is all or nothing). The
//! simulation gate sees physics: Poiseuille's SPH-Morris with a 10 % wider kernel regresses
//! every gated row it produces, while the unchanged run, on one thread, is `unchanged`; and
//! the statistical gate of a chaotic flow does too: the dam break's SPH with a 10 % larger
//! artificial viscosity leaves the ensemble's tolerance on every gated row.

use crate::project::{Scratch, copy_dir, edit, esph_ci, root, scratch_project, text};
use std::path::Path;
use std::process::Output;

/// Runs the binary in `cwd`; `ci` sets or removes the `CI` variable.
fn esph(cwd: &Path, ci: bool, args: &[&str]) -> Output {
    esph_ci(cwd, ci.then_some("1"), args)
}

/// A scratch project with the real study files and accepted baselines, and a fresh quick
/// report of `gradient-accuracy` (the cheapest study) in `<scratch>/out`.
fn scratch_with_report(name: &str) -> Scratch {
    let d = Scratch::new(&format!("baseline-{name}"));
    copy_dir(&root().join("studies"), &d.join("studies"));
    copy_dir(&root().join("tests/baselines"), &d.join("tests/baselines"));
    let o = esph(
        &d,
        false,
        &["run", "gradient-accuracy", "--jobs", "2", "--out", "out"],
    );
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    d
}

const BASELINE: &str = "tests/baselines/gradient-accuracy.quick.csv";
const PENDING: &str = "tests/baselines/gradient-accuracy.quick.csv.new";
const CASE: &str = "group=convergence;dx=0.015625;a=1";

/// Rewrites one metric of the report: `f(value)`, or removes the row when `f` gives None.
fn edit_metric(d: &Path, case: &str, metric: &str, f: impl Fn(f64) -> Option<f64>) {
    let p = d.join("out/gradient-accuracy/metrics.csv");
    let prefix = format!("{case},{metric},");
    let mut hit = false;
    let out: Vec<String> = std::fs::read_to_string(&p)
        .unwrap()
        .lines()
        .filter_map(|l| match l.strip_prefix(&prefix) {
            Some(v) => {
                hit = true;
                f(v.parse().unwrap()).map(|x| format!("{prefix}{x:?}"))
            }
            None => Some(l.to_string()),
        })
        .collect();
    assert!(hit, "no row {prefix}");
    std::fs::write(&p, out.join("\n") + "\n").unwrap();
}

fn diff(d: &Path, ci: bool) -> Output {
    esph(
        d,
        ci,
        &["baseline", "diff", "gradient-accuracy", "--reports", "out"],
    )
}

#[test]
fn a_fresh_run_is_unchanged_and_writes_nothing() {
    let d = scratch_with_report("fresh");
    let o = diff(&d, false);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        out.contains("22 unchanged, 0 improved, 0 regressed, 0 new, 0 missing"),
        "{out}"
    );
    assert!(!d.join(PENDING).exists());
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn regressed_and_missing_fail_and_ci_writes_nothing() {
    let d = scratch_with_report("regress");
    let accepted = std::fs::read_to_string(d.join(BASELINE)).unwrap();
    // 1 % worse: far outside rel_tol 1e-9, far inside any physical tolerance.
    edit_metric(&d, CASE, "l2.corrected.sincos", |v| Some(v * 1.01));
    edit_metric(&d, CASE, "pair_evaluations", |_| None);

    let o = diff(&d, true);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        out.contains(&format!("regressed  l2.corrected.sincos [{CASE}]")),
        "{out}"
    );
    assert!(
        out.contains(&format!("missing    pair_evaluations [{CASE}]")),
        "{out}"
    );
    assert!(out.contains("CI is set: not writing"), "{out}");
    assert!(!d.join(PENDING).exists(), "CI=1 writes no pending file");
    let o = esph(&d, true, &["baseline", "accept", "gradient-accuracy"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("CI"), "{}", text(&o));
    assert_eq!(
        std::fs::read_to_string(d.join(BASELINE)).unwrap(),
        accepted,
        "CI=1 leaves the baseline as it was"
    );

    let o = diff(&d, false);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let pending = std::fs::read_to_string(d.join(PENDING)).expect("pending file written");
    assert!(!pending.contains(&format!("{CASE},pair_evaluations,")));
    assert_eq!(
        accepted.lines().count() - 1,
        pending.lines().count(),
        "the missing row is dropped, nothing else"
    );
    let o = esph(&d, false, &["baseline", "accept"]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    assert!(!d.join(PENDING).exists());
    assert_eq!(std::fs::read_to_string(d.join(BASELINE)).unwrap(), pending);
    let o = diff(&d, false);
    assert_eq!(
        o.status.code(),
        Some(0),
        "accepted: clean again\n{}",
        text(&o)
    );
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn improvements_pass_with_a_reminder_and_the_direction_matters() {
    let d = scratch_with_report("improve");
    edit_metric(&d, CASE, "l2.corrected.sincos", |v| Some(v * 0.99));
    let order_case = "group=convergence;a=1;estimator=corrected;field=sincos";
    edit_metric(&d, order_case, "order", |v| Some(v - 0.01));
    let o = diff(&d, false);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        out.contains(&format!("improved   l2.corrected.sincos [{CASE}]")),
        "{out}"
    );
    assert!(
        out.contains(&format!("regressed  order [{order_case}]")),
        "a lower order is worse (direction = higher): {out}"
    );
    assert!(out.contains("to lock the improvement in"), "{out}");
    edit_metric(&d, order_case, "order", |v| Some(v + 0.01));
    let o = diff(&d, false);
    assert_eq!(
        o.status.code(),
        Some(0),
        "improved alone passes\n{}",
        text(&o)
    );
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn bad_input_exits_2() {
    let d = scratch_with_report("bad-input");
    let o = esph(
        &d,
        false,
        &[
            "baseline",
            "diff",
            "gradient-accuracy",
            "--profile",
            "full",
            "--reports",
            "out",
        ],
    );
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("profile"), "{}", text(&o));
    let o = esph(&d, false, &["baseline", "diff", "no-such-study"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    let o = esph(
        &d,
        false,
        &["baseline", "diff", "surface", "--reports", "out"],
    );
    assert_eq!(o.status.code(), Some(2), "no report yet\n{}", text(&o));
    assert!(text(&o).contains("esph run surface"), "{}", text(&o));
    let spec = d.join("studies/gradient-accuracy.toml");
    let t = std::fs::read_to_string(&spec).unwrap();
    std::fs::write(
        &spec,
        t.replace("direction = \"higher\"", "direction = \"up\""),
    )
    .unwrap();
    let o = diff(&d, false);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        text(&o).contains("gradient-accuracy.toml") && text(&o).contains("lower"),
        "the file and the allowed values are named\n{}",
        text(&o)
    );
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn an_edited_baseline_file_cannot_loosen_the_gate() {
    let d = scratch_with_report("edited-file");
    edit_metric(&d, CASE, "l2.corrected.sincos", |v| Some(v * 1.01));
    let p = d.join(BASELINE);
    let loosened: Vec<String> = std::fs::read_to_string(&p)
        .unwrap()
        .lines()
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            if l.starts_with("case,") {
                l.to_string()
            } else {
                format!(
                    "{},{},{},inf,inf,{},{},{}",
                    f[0], f[1], f[2], f[5], f[6], f[7]
                )
            }
        })
        .collect();
    std::fs::write(&p, loosened.join("\n") + "\n").unwrap();
    let o = diff(&d, true);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        out.contains(&format!("regressed  l2.corrected.sincos [{CASE}]")),
        "the spec's tolerance decides, not the file's inf: {out}"
    );
    assert!(out.contains("the file records abs inf rel inf"), "{out}");
    std::fs::remove_file(&p).unwrap();
    let o = diff(&d, true);
    assert_eq!(
        o.status.code(),
        Some(1),
        "a study that declares baselines fails without its file\n{}",
        text(&o)
    );
    assert!(String::from_utf8_lossy(&o.stdout).contains("(no baseline yet)"));
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn ci_counts_only_when_set_to_a_true_value() {
    let d = scratch_with_report("ci-false");
    edit_metric(&d, CASE, "l2.corrected.sincos", |v| Some(v * 0.99));
    let o = esph_ci(
        &d,
        Some("false"),
        &["baseline", "diff", "gradient-accuracy", "--reports", "out"],
    );
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    assert!(
        d.join(PENDING).exists(),
        "CI=false is not CI: the pending file is written"
    );
    let o = esph_ci(&d, Some("true"), &["baseline", "accept"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    let o = esph_ci(&d, Some("0"), &["baseline", "accept"]);
    assert_eq!(o.status.code(), Some(0), "CI=0 is not CI\n{}", text(&o));
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn accept_is_all_or_nothing() {
    let d = scratch_with_report("accept-all");
    edit_metric(&d, CASE, "l2.corrected.sincos", |v| Some(v * 0.99));
    let o = diff(&d, false);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let accepted = std::fs::read_to_string(d.join(BASELINE)).unwrap();
    let bad = d.join("tests/baselines/kernel-normalisation.quick.csv.new");
    std::fs::write(
        &bad,
        "case,metric,value,abs_tol,rel_tol,spread_factor,spread,members\nc,m,not-a-number,0,0,0,0,1\n",
    )
    .unwrap();
    let o = esph(&d, false, &["baseline", "accept"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("nothing accepted"), "{}", text(&o));
    assert_eq!(
        std::fs::read_to_string(d.join(BASELINE)).unwrap(),
        accepted,
        "the good pending file was not promoted either"
    );
    assert!(d.join(PENDING).exists() && bad.exists());
    std::fs::remove_dir_all(&d).unwrap();
}

/// The verdicts of the gated rows of `case` in a diff's output, as (verdict, metric).
fn verdicts_of(o: &Output, case: &str) -> Vec<(String, String)> {
    let tag = format!("[{case}]");
    String::from_utf8_lossy(&o.stdout)
        .lines()
        .filter(|l| l.contains(&tag))
        .filter_map(|l| {
            let mut w = l.split_whitespace();
            Some((w.next()?.to_string(), w.next()?.to_string()))
        })
        .collect()
}

/// In a scratch copy restricted to SPH-Morris at L/Δx = 20 (and one case of each eSPH check;
/// the other gated rows are then `missing`, which fails too, so the verdict of every row of
/// the two SPH cases is asserted): the
/// run as accepted, on one thread, is `unchanged` on all 8 gated rows of each case (L2 and L∞ at three times and steady); with the
/// kernel support widened by 10 % (3Δx → 3.3Δx, a change of the discretisation that moves the
/// velocity errors by 2–20 %) every one of them is `regressed`.
#[test]
fn a_wider_kernel_regresses_the_poiseuille_gate() {
    let d = scratch_project("baseline", "poiseuille");
    copy_dir(&root().join("tests/baselines"), &d.join("tests/baselines"));
    let spec = d.join("studies/poiseuille.toml");
    edit(
        &spec,
        "sweep.sph = { n = [10, 20] }",
        "sweep.sph = { method = [\"sph_morris\"], n = [20] }",
    );
    edit(
        &spec,
        "sweep.esph_literal = { n = [10, 20] }",
        "sweep.esph_literal = { method = [\"esph_metric\"], re = [10.0], n = [10] }",
    );
    edit(
        &spec,
        "sweep.esph_bite = { n = [10, 20] }",
        "sweep.esph_bite = { method = [\"esph_metric_a1p1\", \"esph_metric_a1p5\"], re = [10.0], n = [10] }",
    );
    let cases = [
        "group=sph;method=sph_morris;re=0.0125;n=20",
        "group=sph;method=sph_morris;re=10;n=20",
    ];
    let run_and_diff = |out: &str, jobs: &str| {
        esph(
            &d,
            false,
            &["run", "poiseuille", "--jobs", jobs, "--out", out],
        );
        let o = esph(
            &d,
            true,
            &["baseline", "diff", "poiseuille", "--reports", out],
        );
        assert_eq!(o.status.code(), Some(1), "{}", text(&o));
        o
    };
    let same = run_and_diff("same", "1");
    for case in cases {
        let v = verdicts_of(&same, case);
        assert_eq!(v.len(), 8, "{case}: {v:?}\n{}", text(&same));
        assert!(v.iter().all(|(s, _)| s == "unchanged"), "{case}: {v:?}");
    }
    let lib = d.join("studies/methods.toml");
    let t = std::fs::read_to_string(&lib).unwrap();
    let at = t.find("[sph_morris]").expect("an sph_morris entry");
    let (head, tail) = t.split_at(at);
    let tail = tail.replacen("support_over_dx = 3.0", "support_over_dx = 3.3", 1);
    assert_ne!(tail, t[at..], "sph_morris has support_over_dx = 3.0");
    std::fs::write(&lib, format!("{head}{tail}")).unwrap();
    let wider = run_and_diff("wider", "2");
    for case in cases {
        let v = verdicts_of(&wider, case);
        assert_eq!(v.len(), 8, "{case}: {v:?}\n{}", text(&wider));
        assert!(v.iter().all(|(s, _)| s == "regressed"), "{case}: {v:?}");
    }
}

/// The statistical gate of a chaotic flow sees physics. In a scratch copy restricted to the
/// dam break's classic SPH, without the checks (which read the other methods' cases; the
/// gated rows of those are then `missing`, so the verdict of every row of the case asserted
/// on is): at 20 particles per column width the run as accepted, on one thread where the
/// ensemble ran on two, is `unchanged` on all 7 gated rows (front error, height error, impact
/// time, impact pressure, energy loss, and the front and height curves); with the artificial
/// viscosity α raised by 10 % (0.1 → 0.11) every one of them leaves its tolerance of 6
/// ensemble spreads (the front error by ~100 spreads), those without a better side as
/// `regressed`.
#[test]
fn a_ten_percent_viscosity_change_leaves_the_dam_break_ensemble() {
    let d = scratch_project("baseline", "dam-break");
    copy_dir(&root().join("tests/baselines"), &d.join("tests/baselines"));
    let spec = d.join("studies/dam-break.toml");
    edit(
        &spec,
        "sweep.modern = { method = [\"delta_plus_sph\", \"esph_delta_plus\"], resolution = [40.0] }\nsweep.best_coarse = { replica = [1, 2, 3, 4, 5] }\nsweep.best_fine = { resolution = [30.0], replica = [1, 2, 3, 4, 5] }\nskip = [\"asph\", \"asph_cap\", \"asph_plus_cap\", \"terms\", \"viability_sph\", \"viability_esph\", \"viability_esph_sph_step\", \"asph_scale\"]",
        "sweep.convergence = { method = [\"sph\"] }\nskip = [\"asph\", \"asph_cap\", \"asph_plus_cap\", \"terms\", \"modern\", \"best_coarse\", \"best_fine\", \"viability_sph\", \"viability_esph\", \"viability_esph_sph_step\", \"asph_scale\"]",
    );
    let t = std::fs::read_to_string(&spec).unwrap();
    let (checks, gate) = (
        t.find("[[checks]]").expect("checks"),
        t.find("# Regression gate").expect("the gate's entries"),
    );
    assert!(checks < gate, "the checks come before the gate's entries");
    std::fs::write(&spec, format!("{}{}", &t[..checks], &t[gate..])).unwrap();
    let case = "group=convergence;method=sph;resolution=20";
    let run_and_diff = |out: &str, jobs: &str| {
        let o = esph(
            &d,
            false,
            &["run", "dam-break", "--jobs", jobs, "--out", out],
        );
        assert!(o.status.code().is_some(), "{}", text(&o));
        let o = esph(
            &d,
            true,
            &["baseline", "diff", "dam-break", "--reports", out],
        );
        assert_eq!(o.status.code(), Some(1), "{}", text(&o));
        let v = verdicts_of(&o, case);
        assert_eq!(v.len(), 7, "{v:?}\n{}", text(&o));
        v
    };
    let same = run_and_diff("same", "1");
    assert!(same.iter().all(|(s, _)| s == "unchanged"), "{same:?}");
    let lib = d.join("studies/methods.toml");
    let t = std::fs::read_to_string(&lib).unwrap();
    let at = t.find("[sph]").expect("an sph entry");
    let (head, tail) = t.split_at(at);
    let tail = tail.replacen(
        "viscosity = { kind = \"monaghan1992\", alpha = 0.1 }",
        "viscosity = { kind = \"monaghan1992\", alpha = 0.11 }",
        1,
    );
    assert_ne!(tail, t[at..], "sph has α = 0.1");
    std::fs::write(&lib, format!("{head}{tail}")).unwrap();
    let viscous = run_and_diff("viscous", "2");
    assert!(
        viscous
            .iter()
            .all(|(s, _)| s == "regressed" || s == "improved"),
        "{viscous:?}"
    );
    for metric in [
        "impact_t.far_wall",
        "p_peak.far_wall",
        "energy_loss_frac",
        "curve.front.Z",
        "curve.height.H",
    ] {
        assert!(
            viscous.contains(&("regressed".to_string(), metric.to_string())),
            "{metric}: {viscous:?}"
        );
    }
}

/// `baseline ensemble` is refused before anything runs: with `CI` set (it writes), with fewer
/// than three members (a spread of one difference), and for a study none of whose entries is
/// gated by spread.
#[test]
fn ensemble_refuses_ci_small_ensembles_and_deterministic_studies() {
    let d = scratch_project("baseline", "ensemble-refusals");
    for (ci, args, says) in [
        (true, vec!["dam-break"], "CI"),
        (false, vec!["dam-break", "--members", "2"], "3 to"),
        (false, vec!["poiseuille"], "nothing to measure by ensemble"),
    ] {
        let mut all = vec!["baseline", "ensemble"];
        all.extend(args);
        let o = esph(&d, ci, &all);
        assert_eq!(o.status.code(), Some(2), "{}", text(&o));
        assert!(text(&o).contains(says), "{says}: {}", text(&o));
    }
    assert!(
        !d.join("reports").exists(),
        "nothing ran, nothing was written"
    );
    std::fs::remove_dir_all(&d).unwrap();
}
