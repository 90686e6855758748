//! The committed full-profile verdict (issue 14, item 6), through the binary: `esph verdict`
//! runs only the sweep groups the picks name and writes its small files; a rerun reuses every
//! case; the summary shows the verdict re-evaluated from its own metrics, says *current*
//! until a spec it ran changes and *stale* after, and notices a hand-edited `claims.csv`.
//! And the checkout's own `reports/verdict-full/` re-evaluates to its `claims.csv` with the
//! current summary spec.
//!
//! The scratch project's full profile shrinks the best groups (Taylor–Green nx = 14 to
//! t = 0.2, the dam break at H/Δx = 10, the colliding columns at h₀/Δx = 10) so the machinery runs in seconds; what it tests is the
//! plumbing, not the physics.

use crate::project::{edit, esph_ci, read, root, scratch_project, text};
use esph::summary::verdict::Committed;
use esph::summary::{SUMMARY_SPEC, SummarySpec};
use std::path::Path;
use std::process::Output;

fn esph(cwd: &Path, args: &[&str]) -> Output {
    esph_ci(cwd, None, args)
}

fn registered() -> Vec<&'static str> {
    esph::studies::registry().iter().map(|s| s.id()).collect()
}

#[test]
fn the_committed_full_verdict_reevaluates_to_its_own_claims() {
    let dir = root().join("reports").join("verdict-full");
    let c = Committed::read(&dir)
        .unwrap()
        .expect("reports/verdict-full/ is committed");
    assert_eq!(c.prov("profile"), "full");
    let spec = SummarySpec::load(&root().join(SUMMARY_SPEC)).unwrap();
    let (picks, claims, same) = c.reevaluate(&spec, &registered()).unwrap();
    assert!(
        same,
        "reports/verdict-full/claims.csv is not what its metrics.csv gives with the current \
         studies/summary.toml: run `cargo run --release -- verdict --profile full` again"
    );
    // A rule may find no pair (the colliding columns at h₀/Δx = 40: no eSPH candidate
    // completed); the verdict still judges the others.
    assert!(!claims.is_empty() && picks.iter().any(|p| p.pair().is_ok()));
}

#[test]
fn esph_verdict_writes_small_files_that_the_summary_checks() {
    let p = scratch_project("verdict", "cli");
    edit(
        &p.join("studies/taylor-green.toml"),
        "[profiles.full]\nestimated_runtime_s = 1200.0\n",
        "[profiles.full]\nestimated_runtime_s = 1200.0\n\
         sweep.best_coarse = { nx = [14], t_end = [0.2] }\n\
         sweep.best_fine = { nx = [14], t_end = [0.2] }\n\
         sweep.tuned_coarse = { nx = [14], t_end = [0.2] }\n\
         sweep.tuned_fine = { nx = [14], t_end = [0.2] }\n\
         sweep.equal_cost_coarse = { nx = [14], t_end = [0.2] }\n\
         sweep.equal_cost_fine = { nx = [14], t_end = [0.2] }\n",
    );
    edit(
        &p.join("studies/dam-break.toml"),
        "[profiles.full]\nestimated_runtime_s = 600.0\n",
        "[profiles.full]\nestimated_runtime_s = 600.0\n\
         sweep.best_coarse = { resolution = [10.0] }\n\
         sweep.best_fine = { resolution = [10.0] }\n",
    );
    edit(
        &p.join("studies/colliding-columns.toml"),
        "[profiles.full]\nestimated_runtime_s = 900.0\n",
        "[profiles.full]\nestimated_runtime_s = 900.0\n\
         sweep.best_coarse = { method = [\"delta_sph\", \"delta_plus_sph\", \"esph_map_k4\", \"esph_map_shifting_k4\"], resolution = [10.0] }\n\
         sweep.best_fine = { method = [\"delta_sph\", \"delta_plus_sph\", \"esph_map_k4\", \"esph_map_shifting_k4\"], resolution = [10.0] }\n",
    );
    // The cylinder's best-against-best group, which the `in_verdict` ratio tests name: the
    // coarsest lattice and the shortest window the study accepts, with the D/Δx = 10 test
    // moved to it (its cases are counted and judged, not read); the D/Δx = 12 tests select
    // no case of this cut-down profile.
    for side in ["delta_plus_sph_morris", "esph_tg_plus_isotropic"] {
        edit(
            &p.join(SUMMARY_SPEC),
            &format!("\"group=best;method={side};n=10\""),
            &format!("\"group=best;method={side};n=6\""),
        );
    }
    edit(
        &p.join("studies/cylinder-wake.toml"),
        "[profiles.full]\nestimated_runtime_s = 26200.0\n",
        "[profiles.full]\nestimated_runtime_s = 26200.0\n\
         parameters = { t_end = 3.0, t_settle = 1.0 }\n\
         sweep.best = { n = [6] }\n",
    );
    let p: &std::path::Path = &p;
    let o = esph(p, &["verdict", "--jobs", "1"]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let out = String::from_utf8_lossy(&o.stdout).into_owned();
    // Six candidates × 8 seeds × 2 groups where the rules list ASPH too. Taylor–Green: 10 seeds
    // (the select seeds 1–2 and the judge seeds 9–16) at two Reynolds numbers in the best
    // groups, 18 (1–2, 17–32) in the tuned ones, 10 (1–2, 25–32) for the equal-cost groups'
    // three SPH candidates. The colliding columns' groups are cut to their four SPH and eSPH
    // candidates here (its ASPH rows then read "no candidate"), which keeps this test's cost:
    // the candidates' cases are what it counts, not what they show.
    assert!(out.contains("taylor-green: 516 cases (0 cached)"), "{out}");
    assert!(out.contains("dam-break: 96 cases (0 cached)"), "{out}");
    assert!(
        out.contains("colliding-columns: 64 cases (0 cached)"),
        "{out}"
    );
    assert!(out.contains("cylinder-wake: 2 cases (0 cached)"), "{out}");
    // The verdict runs only the best groups: the study's figures of the other groups (ν_eff/ν
    // against nx of the unseeded lattices) have no curve and are neither written nor listed.
    let tg = p.join("reports/verdict-full-runs/taylor-green");
    assert!(tg.join("report.md").is_file());
    assert!(!tg.join("fig_nu_vs_resolution_re100_jitter0p1.svg").exists());
    assert!(!read(&tg.join("report.md")).contains("nu_vs_resolution"));
    let dir = p.join("reports/verdict-full");
    for f in [
        "claims.csv",
        "picks.csv",
        "metrics.csv",
        "provenance.csv",
        "report.md",
    ] {
        assert!(dir.join(f).is_file(), "{f}");
    }
    let prov = read(&dir.join("provenance.csv"));
    assert!(
        prov.contains("set.taylor-green,\"sweep=best_coarse,best_fine,tuned_coarse,tuned_fine,equal_cost_coarse,equal_cost_fine\""),
        "{prov}"
    );
    assert!(prov.contains("set.cylinder-wake,sweep=best"), "{prov}");
    let metrics = read(&dir.join("metrics.csv"));
    assert!(
        metrics.lines().skip(1).all(|l| [
            ",group=best_",
            ",group=tuned_",
            ",group=equal_cost_",
            "cylinder-wake,group=best;"
        ]
        .iter()
        .any(|g| l.contains(g))),
        "only the candidates' cases are kept"
    );
    assert!(
        metrics.contains(
            "cylinder-wake,group=best;method=esph_tg_plus_isotropic;n=6,omega_decay_rel_ci,"
        ),
        "the in_verdict tests' spreads are kept"
    );
    // The D/Δx = 6 test is judged from its batch means (the window is too short for four
    // batches: inconclusive); the D/Δx = 12 ones, which select nothing here, are kept, not
    // dropped.
    let claims_csv = read(&dir.join("claims.csv"));
    for needle in [
        "spread `omega_decay_rel_ci` is NaN",
        "no metric `omega_decay` in cases `group=best;method=delta_plus_sph_morris;n=12`",
        "no metric `pair_evaluations` in cases `group=best;method=delta_plus_sph_morris;n=12`",
    ] {
        assert!(claims_csv.contains(needle), "{needle}: {claims_csv}");
    }
    let again = esph(p, &["verdict", "--jobs", "1"]);
    assert!(
        String::from_utf8_lossy(&again.stdout).contains("taylor-green: 516 cases (516 cached)"),
        "{}",
        text(&again)
    );

    let summary = |p: &Path| {
        let o = esph(p, &["report", "--reports", "reports"]);
        assert!(o.status.success(), "{}", text(&o));
        read(&p.join("reports/summary/report.md"))
    };
    let s = summary(p);
    assert!(s.contains("## The full-profile verdict"), "{s}");
    assert!(s.contains("**Current:**"), "{s}");
    assert!(!s.contains("differs from a re-evaluation"), "{s}");

    edit(
        &p.join("studies/taylor-green.toml"),
        "[profiles.full]\nestimated_runtime_s = 1200.0\n",
        "[profiles.full]\nestimated_runtime_s = 1200.0\nparameters = { sample_dt = 0.01 }\n",
    );
    let s = summary(p);
    assert!(s.contains("**Stale:**"), "{s}");
    assert!(s.contains("`spec_hash.taylor-green`"), "{s}");
    assert!(!s.contains("`spec_hash.dam-break`"), "{s}");

    let claims = dir.join("claims.csv");
    let t = read(&claims);
    let tampered = ["not supported", "inconclusive"]
        .iter()
        .map(|v| t.replacen(&format!(",{v},"), ",supported,", 1))
        .find(|x| *x != t)
        .expect("a claim that is not supported");
    std::fs::write(&claims, tampered).unwrap();
    let s = summary(p);
    assert!(s.contains("differs from a re-evaluation"), "{s}");
    std::fs::remove_dir_all(p).unwrap();
}

/// A verdict records the revision it ran from, so it refuses to start from a checkout whose
/// specs differ from `HEAD` (naming the file), and starts once they are committed.
#[test]
fn esph_verdict_refuses_uncommitted_specs() {
    let p = scratch_project("verdict", "dirty");
    let p: &Path = &p;
    let git = |args: &[&str]| {
        std::process::Command::new("git")
            .args([
                "-c",
                "user.name=esph-test",
                "-c",
                "user.email=esph-test@localhost",
            ])
            .args(args)
            .current_dir(p)
            .output()
    };
    if !git(&["init", "-q"]).is_ok_and(|o| o.status.success()) {
        println!("SKIPPED verdict dirty-tree test: no git");
        return;
    }
    assert!(
        git(&["add", "studies", "reference"])
            .unwrap()
            .status
            .success()
    );
    assert!(
        git(&["commit", "-q", "-m", "specs"])
            .unwrap()
            .status
            .success()
    );
    let summary = p.join(SUMMARY_SPEC);
    let t = read(&summary);
    std::fs::write(&summary, format!("{t}\n# an uncommitted edit\n")).unwrap();
    let o = esph(
        p,
        &["verdict", "--profile", "no-such-profile", "--jobs", "1"],
    );
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("uncommitted changes") && err.contains("studies/summary.toml"),
        "{err}"
    );
    // Committed, the same call gets past the check (and stops on the unknown profile).
    assert!(
        git(&["commit", "-q", "-am", "edit"])
            .unwrap()
            .status
            .success()
    );
    let o = esph(
        p,
        &["verdict", "--profile", "no-such-profile", "--jobs", "1"],
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!err.contains("uncommitted changes"), "{err}");
}
