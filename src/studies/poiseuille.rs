//! Study `poiseuille`: start-up plane Poiseuille flow between no-slip walls, SPH and eSPH
//! against the series solution.
//!
//! Fluid at rest between plates `y = 0` and `y = L`, periodic along x, driven from `t = 0` by
//! a uniform body force `F` (Morris, Fox & Zhu 1997, JCP 136:214, §4.1). Walls are lattice
//! layers with the extrapolated no-slip velocity and pressure of Adami, Hu & Adams 2012 (JCP
//! 231:7057). Units: `L = ν = ρ₀ = 1`, so `U₀ = FL²/(8ν) = Re`, `F = 8Re` and `τ = νt/L² = t`.
//! Sound speed from Morris 1997 §2.3, `c₀² = max(U₀², νU₀/L, FL)/δ` with density variation
//! `δ`. The exact profile is [`startup_velocity`] (series, Morris 1997 eq. 22).
//!
//! Per sampled time (`tau<τ>`, and `steady` at `tau_steady`) and case: `linf.*` and `l2.*` of
//! `(u − u_exact)/U₀` over the fluid particles (exact evaluated at the time actually reached),
//! `wall_slip.*` (the row-mean profile extrapolated quadratically to each wall, minus the same
//! extrapolation of the exact profile, mean of both walls). Cost: `particle_steps`,
//! `pair_evaluations`, `steps`; eSPH shape distribution `a_mean`, `a_max`,
//! `a_clamped_fraction` (time averages over steps). `lattice_factor`: the a-priori factor of
//! the viscous operator on the initial lattice ([`viscous::lattice_factor`]), `steady_bound` =
//! `|1/Λ − 1| + c_wall·Δx/L`, `steady_linf_margin = linf.steady − steady_bound`. For eSPH,
//! `metric_prediction_linf`: the distance of the steady profile from the method note's
//! prediction for the `metric` mode, `d/dy(ν b²(y) du/dy) = −F` with the measured row-mean
//! `b = 1/a` (for `isotropic`, `b = 1`), divided by the lattice factor `Λ` of Müller's
//! operator at `a = 1` (the bias SPH-Müller itself carries); `metric_prediction_centre` its
//! largest row value.
//!
//! The summary fits observed orders in `Δx` (`crate::study::fit::linear_fit` of log L∞ against
//! log Δx) per method and Re, and draws profiles, error against `Δx` and error against cost.
//!
//! Entry point: [`Poiseuille`].

use super::viscous;
use crate::analytic::poiseuille::startup_velocity;
use crate::harness::{self, FlowCase, FlowRun, Physics, ResolvedMethod};
use crate::math::Vector;
use crate::method::{RunConfig, ViscosityMode};
use crate::report::fmt_sig;
use crate::report::plot::{Axis, Curve, Figure};
use crate::scene;
use crate::study::budget::Estimate;
use crate::study::fit::linear_fit;
use crate::study::{
    Case, CaseError, CaseOutput, CaseStatus, InputError, Metric, Progress, Series, Study, Summary,
    SummaryInput,
};
use serde::Deserialize;
use std::fmt::Write;

/// The study.
pub struct Poiseuille;

#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
struct Params {
    re: f64,
    n: usize,
    length_cells: usize,
    wall_layers: usize,
    delta: f64,
    taus: Vec<f64>,
    tau_steady: f64,
    wall_coefficient: f64,
    max_steps: u64,
    confidence: f64,
}

/// A decoded case.
type Setup = FlowCase<Params>;

/// Units `L = ν = ρ₀ = 1`: `U₀ = Re`, `F = 8νU₀/L²`, Morris's `c₀² = max(U₀², νU₀/L, FL)/δ`.
fn physics(p: &Params) -> Physics {
    let nu = 1.0;
    let u0 = p.re;
    let force = 8.0 * nu * u0;
    Physics {
        nu: Some(nu),
        c0: (u0 * u0).max(nu * u0).max(force).sqrt() / p.delta.sqrt(),
        reference_speed: u0,
    }
}

fn setup(case: &Case) -> Result<Setup, InputError> {
    let (p, entry): (Params, _) = harness::decode(case)?;
    let bad = |key: &str, msg: String| Err(case.invalid(key, msg));
    if !(p.re > 0.0 && p.re <= 100.0) {
        return bad("re", format!("{} is outside (0, 100]", p.re));
    }
    if !(6..=200).contains(&p.n) {
        return bad("n", format!("{} is outside 6..=200", p.n));
    }
    if !(p.delta > 0.0 && p.delta <= 0.1) {
        return bad("delta", format!("{} is outside (0, 0.1]", p.delta));
    }
    let method = harness::resolve::<2>(case, &entry, &physics(&p), 1.0 / p.n as f64)?;
    viscous::check_method(&method)
        .map_err(|m| case.invalid(&format!("methods.{}", method.id), m))?;
    let reach = method.reach_over_dx();
    if (p.length_cells as f64) < 2.0 * 1.25 * reach {
        return bad(
            "length_cells",
            format!(
                "{} is shorter than the periodic minimum 2.5 a_max h/Δx = {:.1}",
                p.length_cells,
                2.5 * reach
            ),
        );
    }
    if (p.wall_layers as f64) < reach {
        return bad(
            "wall_layers",
            format!(
                "{} layers do not cover the reach a_max h/Δx = {reach} of `{}`",
                p.wall_layers, method.id
            ),
        );
    }
    if p.taus.iter().any(|t| !(*t > 0.0 && *t < p.tau_steady)) || p.taus.is_empty() {
        return bad("taus", "each τ must lie in (0, tau_steady)".into());
    }
    if !(p.wall_coefficient >= 0.0 && p.confidence > 0.5 && p.confidence < 1.0) {
        return bad(
            "wall_coefficient",
            "wall_coefficient ≥ 0, confidence in (0.5, 1)".into(),
        );
    }
    Ok(Setup::new(case, p, method))
}

fn tau_key(tau: f64) -> String {
    format!("tau{tau}")
}

/// Row means of `(u/U₀, a)` by lattice row (`n` rows).
fn rows(x: &[Vector<2>], v: &[Vector<2>], a: &[f64], n: usize, u0: f64) -> Vec<(f64, f64)> {
    let mut sum = vec![(0.0, 0.0, 0usize); n];
    for i in 0..x.len() {
        let k = ((x[i][1] * n as f64).floor().max(0.0) as usize).min(n - 1);
        sum[k].0 += v[i][0] / u0;
        sum[k].1 += a[i];
        sum[k].2 += 1;
    }
    sum.iter()
        .map(|s| {
            let c = s.2.max(1) as f64;
            (s.0 / c, s.1 / c)
        })
        .collect()
}

/// Quadratic extrapolation to the wall from rows at ½, 3⁄2, 5⁄2 spacings.
fn to_wall(u: [f64; 3]) -> f64 {
    (15.0 * u[0] - 10.0 * u[1] + 3.0 * u[2]) / 8.0
}

/// The steady `metric`-mode profile of `d/dη(b² du/dη) = −8` (normalised; `u(0) = u(1) = 0`)
/// with the row-mean `b² = 1/a²`, by midpoint quadrature of `du/dη = (C − 8η)/b²`.
fn metric_prediction(a_rows: &[f64]) -> Vec<f64> {
    let n = a_rows.len();
    let d = 1.0 / n as f64;
    let inv_b2: Vec<f64> = a_rows.iter().map(|a| a * a).collect();
    // u(η) = ∫₀^η (C − 8s) a²(s) ds with u(1) = 0 fixes C.
    let (mut s1, mut s0) = (0.0, 0.0);
    for (k, w) in inv_b2.iter().enumerate() {
        let s = (k as f64 + 0.5) * d;
        s0 += w * d;
        s1 += 8.0 * s * w * d;
    }
    let c = s1 / s0;
    let mut u = Vec::with_capacity(n);
    let mut acc = 0.0;
    for (k, w) in inv_b2.iter().enumerate() {
        let s0 = k as f64 * d;
        let mid = s0 + 0.25 * d;
        // Value at the row centre: integrate half a row.
        u.push(acc + (c - 8.0 * mid) * w * 0.5 * d);
        acc += (c - 8.0 * (s0 + 0.5 * d)) * w * d;
    }
    u
}

fn run(case: &Case, s: &Setup, progress: &Progress) -> Result<CaseOutput, CaseError> {
    let (p, label) = (&s.p, case.label.as_str());
    let physics = physics(p);
    let nu = 1.0;
    let u0 = p.re;
    let dx = 1.0 / p.n as f64;
    let h = s.method.h(dx);
    let mut scene = scene::couette::<2>(
        p.length_cells as f64 * dx,
        1.0,
        dx,
        h,
        p.wall_layers,
        1.0,
        0.0,
    );
    scene.gravity = Vector::<2>::new(8.0 * nu * u0, 0.0);
    let t_end = p.tau_steady * 1.0 / nu;
    let mut run = FlowRun::new(
        label,
        &s.method,
        scene,
        RunConfig::default(),
        t_end,
        progress,
    )?
    .max_steps(p.max_steps);
    let nf = run.particles().n_fluid();
    let mut out = CaseOutput::default();
    let mut series = Series::new("profile", &["tau", "eta", "u_over_U0"]);
    let mut times: Vec<(String, f64)> = p.taus.iter().map(|t| (tau_key(*t), *t)).collect();
    times.push(("steady".into(), p.tau_steady));
    let mut last_rows = Vec::new();
    for (key, tau) in &times {
        run.advance_to(tau * 1.0 / nu, |_| {})?;
        if !run.is_running() {
            for m in ["linf", "l2", "wall_slip"] {
                out.metric(format!("{m}.{key}"), f64::NAN);
            }
            continue;
        }
        let t = run.time() * nu;
        let part = run.particles();
        let (x, v, a) = (&part.x[..nf], &part.v[..nf], &part.a[..nf]);
        let (mut emax, mut e2) = (0.0_f64, 0.0);
        for i in 0..nf {
            let e = v[i][0] / u0 - startup_velocity(x[i][1], t);
            emax = emax.max(e.abs());
            e2 += e * e;
        }
        let r = rows(x, v, a, p.n, u0);
        let eta = |k: usize| (k as f64 + 0.5) / p.n as f64;
        let exact_rows: Vec<f64> = (0..p.n).map(|k| startup_velocity(eta(k), t)).collect();
        let lo = [0, 1, 2];
        let hi = [p.n - 1, p.n - 2, p.n - 3];
        let slip = 0.5
            * (to_wall(lo.map(|k| r[k].0)) - to_wall(lo.map(|k| exact_rows[k]))
                + to_wall(hi.map(|k| r[k].0))
                - to_wall(hi.map(|k| exact_rows[k])));
        out.metric(format!("linf.{key}"), emax);
        out.metric(format!("l2.{key}"), (e2 / nf as f64).sqrt());
        out.metric(format!("wall_slip.{key}"), slip);
        for (k, row) in r.iter().enumerate() {
            series.push(label, vec![*tau, eta(k), row.0]);
        }
        last_rows = r;
    }
    run.record(&mut out);
    let lattice = viscous::method_lattice_factor(&s.method, None);
    let bound = (1.0 / lattice - 1.0).abs() + p.wall_coefficient * dx;
    out.metric("lattice_factor", lattice);
    out.metric("steady_bound", bound);
    let steady = out.get("linf.steady").unwrap_or(f64::NAN);
    out.metric("steady_linf_margin", steady - bound);
    let completed = out.status == CaseStatus::Completed;
    if let Some(e) = s.method.esph() {
        let pred = if completed && !last_rows.is_empty() {
            let a_rows: Vec<f64> = if e.viscosity_mode == ViscosityMode::Metric {
                last_rows.iter().map(|r| r.1).collect()
            } else {
                vec![1.0; last_rows.len()]
            };
            let t = s.method.method.terms();
            let lattice_a1 =
                viscous::lattice_factor(t.density.kernel(), s.method.support_over_dx, None, None);
            let u: Vec<f64> = metric_prediction(&a_rows)
                .into_iter()
                .map(|u| u / lattice_a1)
                .collect();
            let pred_centre = u.iter().copied().fold(0.0, f64::max);
            out.metric("metric_prediction_centre", pred_centre);
            last_rows
                .iter()
                .zip(&u)
                .map(|(r, u)| (r.0 - u).abs())
                .fold(0.0, f64::max)
        } else {
            f64::NAN
        };
        out.metric("metric_prediction_linf", pred);
    }
    let centre = last_rows.iter().map(|r| r.0).reduce(f64::max);
    out.metric(
        "centre_u_over_U0.steady",
        match centre {
            Some(c) if completed => c,
            _ => f64::NAN,
        },
    );
    out.metric("gain", s.method.gain());
    out.metric("c0_over_U0", physics.c0 / u0);
    out.series.push(series);
    Ok(out)
}

impl Study for Poiseuille {
    fn id(&self) -> &'static str {
        "poiseuille"
    }

    fn validate(&self, case: &Case) -> Result<(), InputError> {
        setup(case).map(|_| ())
    }

    /// The channel of `length_cells × n` fluid particles between wall layers; steps at the
    /// tighter of the acoustic and viscous limits to the steady time.
    fn estimate(&self, case: &Case) -> Result<Estimate, InputError> {
        let s = setup(case)?;
        let p = &s.p;
        let (n, length) = (p.n as f64, p.length_cells as f64);
        let particles = length * (n + 2.0 * p.wall_layers as f64 + 1.0);
        let physics = physics(p);
        let force = 8.0 * physics.nu.unwrap_or(0.0) * physics.reference_speed;
        let e =
            harness::estimate::<2>(particles, 1.0 / n, &s.method, &physics, force, p.tau_steady);
        Ok(Estimate {
            steps: e.steps.min(p.max_steps as f64),
            ..e
        })
    }

    fn run_case(&self, case: &Case, progress: &Progress) -> Result<CaseOutput, CaseError> {
        let s = setup(case).map_err(|e| CaseError::new(&case.label, e.to_string()))?;
        run(case, &s, progress)
    }

    fn summarise(&self, input: &SummaryInput<'_>) -> Result<Summary, CaseError> {
        summarise(input)
    }
}

struct Row<'a> {
    p: Params,
    method: ResolvedMethod,
    key: String,
    out: &'a CaseOutput,
}

fn summarise(input: &SummaryInput<'_>) -> Result<Summary, CaseError> {
    let rows: Vec<Row<'_>> = input
        .cases
        .iter()
        .zip(input.outputs)
        .map(|(c, o)| {
            setup(c).map(|s| Row {
                key: s.key,
                p: s.p,
                method: s.method,
                out: o,
            })
        })
        .collect::<Result<_, _>>()
        .map_err(|e| CaseError::new("summary", e.to_string()))?;
    let mut s = Summary::default();
    let get = |o: &CaseOutput, m: &str| o.get(m).unwrap_or(f64::NAN);
    let level = rows.first().map(|r| r.p.confidence).unwrap_or(0.95);
    let pct = (level * 100.0).round();
    let mut keys: Vec<String> = rows.iter().map(|r| r.key.clone()).collect();
    keys.dedup();
    keys.sort();
    keys.dedup();
    let mut res: Vec<f64> = rows.iter().map(|r| r.p.re).collect();
    res.sort_by(f64::total_cmp);
    res.dedup();
    let taus: Vec<(String, f64)> = rows
        .first()
        .map(|r| {
            let mut t: Vec<(String, f64)> = r.p.taus.iter().map(|t| (tau_key(*t), *t)).collect();
            t.push(("steady".into(), r.p.tau_steady));
            t
        })
        .unwrap_or_default();
    let md = &mut s.markdown;

    // Error table.
    let _ = writeln!(
        md,
        "### Error against the series solution\n\nL∞ of (u − u_exact)/U₀ over the fluid particles at each τ (steady: τ = {}); `bound` is the a-priori steady tolerance |1/Λ − 1| + c_wall·Δx/L; slip is the extrapolated wall velocity minus the exact one, /U₀; cost in particle-steps and pair evaluations; ā, a_max and the clamped fraction are time averages (eSPH).\n",
        taus.last().map(|t| t.1).unwrap_or(f64::NAN)
    );
    let head: Vec<String> = taus.iter().map(|t| format!("L∞ {}", t.0)).collect();
    let _ = writeln!(
        md,
        "| method | Re | L/Δx | status | {} | L2 steady | bound | slip steady | steps | particle-steps | pairs | ā | a_max | clamped |\n| --- | --- | --- | --- |{} --- | --- | --- | --- | --- | --- | --- | --- | --- |",
        head.join(" | "),
        " --- |".repeat(taus.len())
    );
    for r in &rows {
        let status = r.out.status.table_cell("τ", "");
        let cells: Vec<String> = taus
            .iter()
            .map(|t| fmt_sig(get(r.out, &format!("linf.{}", t.0)), 3))
            .collect();
        let _ = writeln!(
            md,
            "| {} | {} | {} | {status} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            r.key,
            r.p.re,
            r.p.n,
            cells.join(" | "),
            fmt_sig(get(r.out, "l2.steady"), 3),
            fmt_sig(get(r.out, "steady_bound"), 3),
            fmt_sig(get(r.out, "wall_slip.steady"), 2),
            get(r.out, "steps"),
            fmt_sig(get(r.out, "particle_steps"), 3),
            fmt_sig(get(r.out, "pair_evaluations"), 3),
            fmt_sig(get(r.out, "a_mean"), 4),
            fmt_sig(get(r.out, "a_max"), 4),
            fmt_sig(get(r.out, "a_clamped_fraction"), 2),
        );
    }

    // Observed orders.
    let _ = writeln!(
        md,
        "\n### Observed order in Δx (steady L∞, fixed h/Δx)\n\nLeast-squares slope of log L∞ against log Δx with its {pct} % interval (NaN with two resolutions).\n\n| method | Re | order | interval | points |\n| --- | --- | --- | --- | --- |"
    );
    for key in &keys {
        for &re in &res {
            let pts: Vec<(f64, f64)> = rows
                .iter()
                .filter(|r| &r.key == key && r.p.re == re)
                .map(|r| (1.0 / r.p.n as f64, get(r.out, "linf.steady")))
                .filter(|p| p.1.is_finite() && p.1 > 0.0)
                .collect();
            let fit = linear_fit(
                &pts.iter().map(|p| p.0.ln()).collect::<Vec<_>>(),
                &pts.iter().map(|p| p.1.ln()).collect::<Vec<_>>(),
                level,
            );
            let case = format!("group=order;method={key};re={re}");
            let (o, lo, hi) = fit.map_or((f64::NAN, f64::NAN, f64::NAN), |f| {
                (f.slope, f.slope_lo, f.slope_hi)
            });
            for (name, v) in [("order", o), ("order_lo", lo), ("order_hi", hi)] {
                s.metrics.push(Metric {
                    case: case.clone(),
                    name: name.into(),
                    value: v,
                });
            }
            let _ = writeln!(
                md,
                "| {key} | {re} | {} | [{}, {}] | {} |",
                fmt_sig(o, 3),
                fmt_sig(lo, 3),
                fmt_sig(hi, 3),
                pts.len()
            );
        }
    }

    // eSPH against the method note's metric-mode prediction.
    let esph: Vec<&Row<'_>> = rows.iter().filter(|r| r.method.esph().is_some()).collect();
    if !esph.is_empty() {
        let _ = writeln!(
            md,
            "\n### eSPH against the method note's viscosity prediction\n\nThe `metric` mode should converge to d/dy(ν b² du/dy) = −F: with the measured row-mean a (b = 1/a) that predicts the steady centreline below; `isotropic` predicts the parabola. Both predictions are divided by Müller's lattice factor Λ at a = 1 (the bias SPH-Müller carries), so what remains is wall error and what the prediction misses. `max |u − u_pred|` is over rows, /U₀.\n\n| method | Re | L/Δx | centre u/U₀ | predicted centre | max \\|u − u_pred\\| | L∞ vs exact |\n| --- | --- | --- | --- | --- | --- | --- |"
        );
        for r in esph {
            let _ = writeln!(
                md,
                "| {} | {} | {} | {} | {} | {} | {} |",
                r.key,
                r.p.re,
                r.p.n,
                fmt_sig(get(r.out, "centre_u_over_U0.steady"), 4),
                fmt_sig(get(r.out, "metric_prediction_centre"), 4),
                fmt_sig(get(r.out, "metric_prediction_linf"), 3),
                fmt_sig(get(r.out, "linf.steady"), 3),
            );
        }
    }

    // Profiles: one figure per method and Re, finest resolution.
    let profile_rows = |r: &Row<'_>, tau: f64| -> Vec<(f64, f64)> {
        r.out
            .series
            .iter()
            .filter(|sr| sr.name == "profile")
            .flat_map(|sr| sr.rows.iter())
            .filter(|(_, v)| v[0] == tau)
            .map(|(_, v)| (v[2], v[1]))
            .collect()
    };
    for key in &keys {
        for &re in &res {
            let Some(r) = rows
                .iter()
                .filter(|r| &r.key == key && r.p.re == re)
                .max_by_key(|r| r.p.n)
            else {
                continue;
            };
            let mut fig = Figure::new(
                format!("profiles_{key}_re{re}").replace('.', "p"),
                format!(
                    "{key}, Re = {re}, L/Δx = {}: u/U₀ (row means) vs exact",
                    r.p.n
                ),
                Axis::linear("u/U₀", "1"),
                Axis::linear("η = y/L", "1"),
            );
            for (name, tau) in &taus {
                fig.push(Curve::points(name.clone(), profile_rows(r, *tau)));
            }
            for (name, tau) in &taus {
                let pts = (0..=50)
                    .map(|k| {
                        let eta = k as f64 / 50.0;
                        (startup_velocity(eta, *tau), eta)
                    })
                    .collect();
                fig.push(Curve::reference(format!("exact {name}"), pts));
            }
            s.figures.push(fig);
        }
    }

    // Error vs Δx and vs cost.
    for &re in &res {
        let mut fig = Figure::new(
            format!("error_vs_dx_re{}", re.to_string().replace('.', "p")),
            format!("Steady L∞ error vs Δx/L, Re = {re}"),
            Axis::log("Δx/L", "1"),
            Axis::log("L∞ (u − u_exact)/U₀", "1"),
        );
        let mut unstable = Vec::new();
        for key in &keys {
            let sel: Vec<&Row<'_>> = rows
                .iter()
                .filter(|r| &r.key == key && r.p.re == re)
                .collect();
            fig.push(Curve::line(
                key.clone(),
                sel.iter()
                    .map(|r| (1.0 / r.p.n as f64, get(r.out, "linf.steady")))
                    .collect(),
            ));
            unstable.extend(
                sel.iter()
                    .filter(|r| r.out.status != CaseStatus::Completed)
                    .map(|r| format!("{} L/Δx = {}", r.key, r.p.n)),
            );
        }
        if !unstable.is_empty() {
            fig.push(Curve::not_plotted("unstable", &unstable));
        }
        let dxs: Vec<f64> = rows.iter().map(|r| 1.0 / r.p.n as f64).collect();
        let (lo, hi) = dxs
            .iter()
            .fold((f64::INFINITY, 0.0_f64), |(l, h), v| (l.min(*v), h.max(*v)));
        if hi > lo {
            fig.push(Curve::slope_guide(1.0, hi, lo, 0.1));
            fig.push(Curve::slope_guide(2.0, hi, lo, 0.1));
        }
        s.figures.push(fig);
    }
    let mut fig = Figure::new(
        "error_vs_wall_time",
        "Steady L∞ error vs wall time, one point per case",
        Axis::log("wall time", "s"),
        Axis::log("L∞ (u − u_exact)/U₀", "1"),
    );
    for key in &keys {
        fig.push(Curve::points(
            key.clone(),
            rows.iter()
                .filter(|r| &r.key == key)
                .map(|r| (get(r.out, "wall_s"), get(r.out, "linf.steady")))
                .collect(),
        ));
    }
    let unstable: Vec<String> = rows
        .iter()
        .filter(|r| r.out.status != CaseStatus::Completed)
        .map(|r| format!("{} L/Δx = {}", r.key, r.p.n))
        .collect();
    if !unstable.is_empty() {
        fig.push(Curve::not_plotted("unstable", &unstable));
    }
    s.figures.push(fig);
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn metric_prediction_is_the_parabola_for_round_kernels() {
        let n = 40;
        let u = metric_prediction(&vec![1.0; n]);
        for (k, u) in u.iter().enumerate() {
            let eta = (k as f64 + 0.5) / n as f64;
            assert!((u - 4.0 * eta * (1.0 - eta)).abs() < 1e-12, "{k}: {u}");
        }
        // A uniform a scales the profile by a² (cross-stream viscosity ν b² = ν/a²).
        let v = metric_prediction(&vec![1.5; n]);
        assert!((v[n / 2] / u[n / 2] - 2.25).abs() < 1e-12);
    }

    #[test]
    fn wall_extrapolation_is_exact_for_parabolas() {
        let f = |y: f64| 3.0 + 2.0 * y - 5.0 * y * y;
        assert!((to_wall([f(0.5), f(1.5), f(2.5)]) - f(0.0)).abs() < 1e-12);
    }
}
