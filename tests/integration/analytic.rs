//! The exact solutions computed in code agree with the tabulated reference files that carry
//! their provenance (`reference/*.csv`): two independent evaluations of the same formula.

use esph::analytic::poiseuille::startup_velocity;
use esph::analytic::taylor_green::TaylorGreen;
use esph::math::Vector;
use std::path::Path;

/// Data rows (comment lines starting with `#` and the header skipped), split on commas.
fn rows(file: &str) -> Vec<Vec<String>> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("reference")
        .join(file);
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    text.lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .skip(1)
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect()
}

#[test]
fn poiseuille_series_matches_the_reference_table() {
    let rows = rows("poiseuille_startup_series.csv");
    assert!(rows.len() > 100);
    for r in rows {
        let tau: f64 = if r[1] == "inf" {
            f64::INFINITY
        } else {
            r[1].parse().unwrap()
        };
        let (eta, table): (f64, f64) = (r[2].parse().unwrap(), r[3].parse().unwrap());
        let code = startup_velocity(eta, tau);
        // The table has six decimals.
        assert!(
            (code - table).abs() <= 6e-7,
            "τ = {tau}, η = {eta}: code {code}, table {table}"
        );
    }
}

#[test]
fn poiseuille_centreline_history_matches() {
    let rows = rows("poiseuille_centreline_history.csv");
    let mut reached = None;
    for r in &rows {
        let (tau, table): (f64, f64) = (r[0].parse().unwrap(), r[1].parse().unwrap());
        let code = startup_velocity(0.5, tau);
        assert!(
            (code - table).abs() <= 6e-7,
            "τ = {tau}: code {code}, table {table}"
        );
        if reached.is_none() && code >= 0.99 {
            reached = Some(tau);
        }
    }
    // The reference README: 99 % of U₀ at τ = 0.470 (on the table's 0.01 grid: 0.47).
    assert_eq!(reached, Some(0.47));
}

#[test]
fn taylor_green_decay_matches_the_reference_table() {
    for r in rows("taylor_green_2d_decay.csv") {
        let (t, re): (f64, f64) = (r[0].parse().unwrap(), r[1].parse().unwrap());
        let tg = TaylorGreen {
            u0: 1.0,
            length: 1.0,
            nu: 1.0 / re,
            rho: 1.0,
        };
        let (vmax, ke): (f64, f64) = (r[2].parse().unwrap(), r[3].parse().unwrap());
        assert!(
            (tg.vmax_ratio(t) / vmax - 1.0).abs() < 1e-6,
            "t = {t}, Re = {re}"
        );
        assert!(
            (tg.kinetic_energy_ratio(t) / ke - 1.0).abs() < 1e-6,
            "t = {t}, Re = {re}"
        );
    }
}

#[test]
fn taylor_green_field_is_divergence_free_and_decays() {
    let tg = TaylorGreen {
        u0: 1.0,
        length: 1.0,
        nu: 0.01,
        rho: 1.0,
    };
    let d = 1e-6;
    for &(x, y) in &[(0.1, 0.2), (0.37, 0.81), (0.5, 0.5)] {
        let p = Vector::<2>::new(x, y);
        let ex = Vector::<2>::new(d, 0.0);
        let ey = Vector::<2>::new(0.0, d);
        let div = (tg.velocity(&(p + ex), 0.3)[0] - tg.velocity(&(p - ex), 0.3)[0]
            + tg.velocity(&(p + ey), 0.3)[1]
            - tg.velocity(&(p - ey), 0.3)[1])
            / (2.0 * d);
        assert!(div.abs() < 1e-8, "∇·u = {div}");
    }
    let p = Vector::<2>::new(0.0, 0.25);
    assert!((tg.velocity(&p, 0.0)[0] + 1.0).abs() < 1e-12);
    assert!((tg.velocity(&p, 1.0).norm() / tg.vmax_ratio(1.0) - 1.0).abs() < 1e-12);
}
