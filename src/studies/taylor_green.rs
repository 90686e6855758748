//! Study `taylor-green`: decay of the 2D Taylor–Green vortex, the numerical-diffusion number
//! `ν_eff/ν` of SPH and eSPH.
//!
//! Periodic unit square, `U = 1`, `ν = 1/Re`, `c₀ = (c0_over_u)·U`, initial velocity the exact
//! field [`TaylorGreen`] (Adami, Hu & Adams 2013, JCP 241:292, §4.1) on a regular or seeded
//! jittered lattice, pressure from summation density (the exact initial pressure is not
//! imposed; it is ≤ ρU²/4 against ρc₀² = 100ρU², an acoustic transient of 0.25 % in density).
//! The exact kinetic energy decays as `e^{2bt}`, `b = −8π²ν`.
//!
//! Per case: `ke_over_exact`, `vmax_over_exact` at the end (`E/E₀` over `e^{2bt}`, `max|v|/U`
//! over `e^{bt}`), `vmax_worst_rel_err` = the largest `|max|v|/(U e^{bt}) − 1|` over all
//! samples (a lattice break-up shows as a burst of particle speed that the end value and the
//! energy fit can miss), `nu_ratio` = `ν_eff/ν` from the least-squares slope `s` of `ln(E/E₀)`
//! against `t` over the samples (`ν_eff/ν = s/(2b)`) with its interval `nu_ratio_lo/hi`,
//! `decay_rate_rel_err` = `|ν_eff/ν − 1|` (the relative error of the fitted decay rate),
//! `nu_excess` = `ν_eff/ν − 1` signed (the dissipation beyond the physical viscosity's, in units
//! of it: positive is numerical diffusion, negative a decay slower than the exact one),
//! `l1_error` (time-averaged `Σ|v − v_exact| / Σ|v_exact|` at the particles), the a-priori
//! lattice factor `lattice_factor` = `Λ(k)` of the viscous operator for the vortex's wave
//! vector `k = 2π(1, 1)` ([`viscous::lattice_factor`]), and for eSPH the method note's
//! `metric`-mode prediction: `nu_parallel` = `⟨a²⟩`, `nu_perp` = `⟨b²⟩` (particle and time
//! averages, in units of ν), and `nu_predicted` = `Λ · Σ_i Σ_c ∇v_cᵀ M_i⁻¹ ∇v_c / Σ_i |∇v|²`
//! with `M⁻¹ = b² I + (a² − b²) ûûᵀ` at each particle's own `a` and velocity direction, i.e.
//! the energy dissipation of `∇·(ν M⁻¹ ∇v)` to leading order (`isotropic` mode: `Λ`). Cost:
//! `particle_steps`, `pair_evaluations`, `steps`, `a_mean`, `a_max`, `a_clamped_fraction`.
//!
//! The summary gives each eSPH case the verdict "less / same / more diffusive than SPH at
//! equal cost" against the SPH method its `sph_reference` names (SPH-Müller for the classic
//! groups, the SPH entry with the same terms for each modern group) on the same lattice, Re
//! and end time, whose `ν_eff/ν` is interpolated in log(pair evaluations) across resolutions.
//!
//! Entry point: [`TaylorGreenStudy`].

use super::viscous;
use crate::analytic::taylor_green::TaylorGreen;
use crate::harness::{self, FlowCase, FlowRun, Physics, ResolvedMethod};
use crate::math::Vector;
use crate::method::{RunConfig, ViscosityMode};
use crate::particles::Particles;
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
use std::f64::consts::PI;
use std::fmt::Write;

/// The study.
pub struct TaylorGreenStudy;

#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
struct Params {
    nx: usize,
    re: f64,
    jitter: f64,
    seed: u64,
    /// A uniform stream `U₀ = advection·U` along x added to the vortex (issue 14's frame
    /// test): the exact flow is the vortex advected, `v(x, t) = v_TG(x − U₀t, t) + U₀`.
    advection: f64,
    c0_over_u: f64,
    t_end: f64,
    sample_dt: f64,
    /// The SPH method each eSPH case is judged against (same viscous term).
    sph_reference: String,
    same_band: f64,
    max_steps: u64,
    confidence: f64,
}

/// A decoded case.
type Setup = FlowCase<Params>;

/// `U = 1`, `ν = U/Re`, `c₀ = (c0_over_u)·U`.
fn physics(p: &Params) -> Physics {
    let u0 = 1.0;
    Physics {
        nu: Some(u0 / p.re),
        c0: p.c0_over_u * u0,
        reference_speed: u0,
    }
}

fn setup(case: &Case) -> Result<Setup, InputError> {
    let (p, entry): (Params, _) = harness::decode(case)?;
    let bad = |key: &str, msg: String| Err(case.invalid(key, msg));
    if !(p.re > 0.0 && p.re.is_finite()) {
        return bad("re", format!("{} must be > 0", p.re));
    }
    if !(0.0..=0.3).contains(&p.jitter) {
        return bad("jitter", format!("{} is outside [0, 0.3]", p.jitter));
    }
    if !(0.0..=2.0).contains(&p.advection) {
        return bad(
            "advection",
            format!("{} is outside [0, 2] (U₀/U)", p.advection),
        );
    }
    if p.c0_over_u.is_nan() || p.c0_over_u < 5.0 {
        return bad(
            "c0_over_u",
            format!("{} < 5: not weakly compressible", p.c0_over_u),
        );
    }
    if p.nx == 0 {
        return bad("nx", "must be > 0".into());
    }
    let method = harness::resolve::<2>(case, &entry, &physics(&p), 1.0 / p.nx as f64)?;
    viscous::check_method(&method)
        .map_err(|m| case.invalid(&format!("methods.{}", method.id), m))?;
    let reach = method.reach_over_dx() * 1.25;
    if !(p.nx as f64 >= 2.0 * reach && p.nx <= 400) {
        return bad("nx", format!("{} is outside [2.5 a_max h/Δx, 400]", p.nx));
    }
    if !(p.t_end > 0.0 && p.sample_dt > 0.0 && p.sample_dt * 4.0 <= p.t_end) {
        return bad(
            "sample_dt",
            "need t_end > 0 and at least four samples (sample_dt ≤ t_end/4)".into(),
        );
    }
    if !(p.same_band >= 0.0 && p.confidence > 0.5 && p.confidence < 1.0) {
        return bad("same_band", "same_band ≥ 0, confidence in (0.5, 1)".into());
    }
    Ok(Setup::new(case, p, method))
}

/// Whether an eSPH method evaluates its viscosity at the transformed distance.
fn metric_mode(m: &ResolvedMethod) -> bool {
    m.esph()
        .is_some_and(|e| e.viscosity_mode == ViscosityMode::Metric)
}

/// `(Σ|v − v_exact|, Σ|v_exact − U₀|, Σ ∇vᵀM⁻¹∇v, Σ|∇v|², Σ a², Σ b²)` at time `t`, the
/// vortex advected by `drift = U₀` (its exact field at `x − U₀t`); the stretch direction of
/// the anisotropy prediction is the lab-frame velocity, the momentum rule's.
fn sample(
    tg: &TaylorGreen,
    x: &[Vector<2>],
    v: &[Vector<2>],
    a: &[f64],
    t: f64,
    drift: Vector<2>,
) -> [f64; 6] {
    let k = 2.0 * PI / tg.length;
    let amp = tg.u0 * (tg.decay_rate() * t).exp();
    let mut s = [0.0; 6];
    for i in 0..x.len() {
        let xc = x[i] - drift * t;
        let e = tg.velocity(&xc, t);
        s[0] += (v[i] - drift - e).norm();
        s[1] += e.norm();
        let (sx, cx) = (k * xc[0]).sin_cos();
        let (sy, cy) = (k * xc[1]).sin_cos();
        // Rows: ∇u, ∇v (exact).
        let gu = Vector::<2>::new(amp * k * sx * sy, -amp * k * cx * cy);
        let gv = Vector::<2>::new(amp * k * cx * cy, -amp * k * sx * sy);
        let (ai, bi) = (a[i], 1.0 / a[i]);
        let speed = v[i].norm();
        let u = if speed > 0.0 {
            v[i] / speed
        } else {
            Vector::<2>::new(1.0, 0.0)
        };
        let q = |g: &Vector<2>| bi * bi * g.norm_squared() + (ai * ai - bi * bi) * u.dot(g).powi(2);
        s[2] += q(&gu) + q(&gv);
        s[3] += gu.norm_squared() + gv.norm_squared();
        s[4] += ai * ai;
        s[5] += bi * bi;
    }
    s
}

fn run(case: &Case, s: &Setup, progress: &Progress) -> Result<CaseOutput, CaseError> {
    let (p, label) = (&s.p, case.label.as_str());
    let u0 = 1.0;
    let nu = u0 / p.re;
    let tg = TaylorGreen {
        u0,
        length: 1.0,
        nu,
        rho: 1.0,
    };
    let dx = 1.0 / p.nx as f64;
    let h = s.method.h(dx);
    let mut sc =
        scene::periodic_box::<2>(&Vector::<2>::new(1.0, 1.0), dx, h, 1.0, p.jitter, p.seed);
    let drift = Vector::<2>::new(p.advection * u0, 0.0);
    for i in 0..sc.particles.len() {
        sc.particles.v[i] = tg.velocity(&sc.particles.x[i], 0.0) + drift;
    }
    let mut run = FlowRun::new(
        label,
        &s.method,
        sc,
        RunConfig::default(),
        p.t_end,
        progress,
    )?
    .max_steps(p.max_steps);
    let nf = run.particles().n_fluid();
    // The vortex's kinetic energy and peak speed in the frame moving with the stream (the
    // periodic box conserves momentum, so the stream stays U₀).
    let ke = |pt: &Particles<2>| {
        (0..nf)
            .map(|i| 0.5 * pt.m[i] * (pt.v[i] - drift).norm_squared())
            .sum::<f64>()
    };
    let vmax = |pt: &Particles<2>| {
        pt.v[..nf]
            .iter()
            .map(|v| (v - drift).norm())
            .fold(0.0, f64::max)
    };
    let ke0 = ke(run.particles());
    let vmax0 = vmax(run.particles());
    let mut out = CaseOutput::default();
    let mut series = Series::new("decay", &["t", "vmax_over_U", "ke_over_ke0"]);
    series.push(label, vec![0.0, vmax0 / u0, 1.0]);
    let (mut ts, mut lnke) = (vec![0.0], vec![0.0]);
    let mut sums = [0.0; 6];
    let mut samples = 0usize;
    let mut vmax_worst = (vmax0 / u0 - 1.0).abs();
    let n_samples = (p.t_end / p.sample_dt).round() as usize;
    for k in 1..=n_samples {
        let target = k as f64 * p.sample_dt;
        run.advance_to(target, |_| {})?;
        if !run.is_running() {
            break;
        }
        let t = run.time();
        let (e, vm) = (ke(run.particles()) / ke0, vmax(run.particles()) / u0);
        series.push(label, vec![t, vm, e]);
        if e.is_nan() || e <= 0.0 {
            break;
        }
        vmax_worst = vmax_worst.max((vm / tg.vmax_ratio(t) - 1.0).abs());
        ts.push(t);
        lnke.push(e.ln());
        let pt = run.particles();
        let s = sample(&tg, &pt.x[..nf], &pt.v[..nf], &pt.a[..nf], t, drift);
        for (acc, v) in sums.iter_mut().zip(s) {
            *acc += v;
        }
        samples += 1;
    }
    run.record(&mut out);
    let two_b = 2.0 * tg.decay_rate();
    let fit = linear_fit(&ts, &lnke, p.confidence);
    let completed = out.status == CaseStatus::Completed;
    let (r, lo, hi) = match fit {
        Some(f) if completed => (f.slope / two_b, f.slope_hi / two_b, f.slope_lo / two_b),
        _ => (f64::NAN, f64::NAN, f64::NAN),
    };
    out.metric("nu_ratio", r);
    out.metric("decay_rate_rel_err", (r - 1.0).abs());
    out.metric("nu_excess", r - 1.0);
    out.metric("nu_ratio_lo", lo);
    out.metric("nu_ratio_hi", hi);
    let lattice = viscous::method_lattice_factor(
        &s.method,
        Some(Vector::<2>::new(1.0, 1.0) * (2.0 * PI / p.nx as f64)),
    );
    out.metric("lattice_factor", lattice);
    out.metric("nu_ratio_minus_lattice", r - lattice);
    let t_last = ts.last().copied().unwrap_or(0.0);
    let end = |v: f64| if completed { v } else { f64::NAN };
    out.metric(
        "ke_over_exact",
        end(lnke.last().map_or(f64::NAN, |l| l.exp()) / tg.kinetic_energy_ratio(t_last)),
    );
    out.metric(
        "vmax_over_exact",
        end(vmax(run.particles()) / u0 / tg.vmax_ratio(t_last)),
    );
    out.metric("vmax_worst_rel_err", end(vmax_worst));
    out.metric(
        "l1_error",
        end(if samples > 0 {
            sums[0] / sums[1]
        } else {
            f64::NAN
        }),
    );
    if s.method.esph().is_some() {
        let n = (samples * nf) as f64;
        let mean = |v: f64| if samples > 0 { v / n } else { f64::NAN };
        out.metric("nu_parallel", mean(sums[4]));
        out.metric("nu_perp", mean(sums[5]));
        let aniso = if metric_mode(&s.method) {
            sums[2] / sums[3]
        } else {
            1.0
        };
        out.metric("nu_predicted", end(lattice * aniso));
    }
    out.series.push(series);
    Ok(out)
}

impl Study for TaylorGreenStudy {
    fn id(&self) -> &'static str {
        "taylor-green"
    }

    fn validate(&self, case: &Case) -> Result<(), InputError> {
        setup(case).map(|_| ())
    }

    /// The periodic unit box of `nx²` particles; steps at the tighter of the acoustic and
    /// viscous limits to `t_end`.
    fn estimate(&self, case: &Case) -> Result<Estimate, InputError> {
        let s = setup(case)?;
        let p = &s.p;
        let particles = (p.nx as f64).powi(2);
        let dx = 1.0 / p.nx as f64;
        let e = harness::estimate::<2>(particles, dx, &s.method, &physics(p), 0.0, p.t_end);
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
    /// A case judged by a pairing of its own, not by the per-case verdict or the literal
    /// comparison (whose labels name neither seed nor stream): one of a group's seeds
    /// (`seed` swept, paired by the summary's pick rules, `studies/summary.toml`) or of the
    /// frame test (`advection` swept, paired with the same case at rest). Left out of the
    /// figures, which show one run per configuration.
    seeded: bool,
}

impl Row<'_> {
    fn is_esph(&self) -> bool {
        self.method.esph().is_some()
    }
}

/// `y` of the SPH reference points `(log pairs, y)` at `log pairs = x`, linear in between and
/// held at the ends; the flag says whether `x` was outside the range.
fn interpolate(points: &[(f64, f64)], x: f64) -> Option<(f64, bool)> {
    let first = points.first()?;
    let last = points.last()?;
    if x <= first.0 {
        return Some((first.1, x < first.0));
    }
    if x >= last.0 {
        return Some((last.1, x > last.0));
    }
    points.windows(2).find(|w| x <= w[1].0).map(|w| {
        let f = (x - w[0].0) / (w[1].0 - w[0].0);
        (w[0].1 + f * (w[1].1 - w[0].1), false)
    })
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
                seeded: c.swept.iter().any(|(k, _)| k == "seed" || k == "advection"),
            })
        })
        .collect::<Result<_, _>>()
        .map_err(|e| CaseError::new("summary", e.to_string()))?;
    let mut s = Summary::default();
    let get = |o: &CaseOutput, m: &str| o.get(m).unwrap_or(f64::NAN);
    let mut keys: Vec<String> = rows.iter().map(|r| r.key.clone()).collect();
    keys.sort();
    keys.dedup();
    let mut lattices: Vec<(f64, f64)> = rows.iter().map(|r| (r.p.re, r.p.jitter)).collect();
    lattices.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    lattices.dedup();
    let md = &mut s.markdown;

    let _ = writeln!(
        md,
        "### Effective viscosity and decay\n\nν_eff/ν from the least-squares slope of ln(E/E₀) against t (interval in brackets); Λ is the a-priori lattice factor of the viscous operator for the vortex's wave vector; E/E_exact and max|v|/exact at the end time, the worst |max|v|/exact − 1| over all samples; L1 is Σ|v − v_exact|/Σ|v_exact| averaged over samples. eSPH: ν_∥ = ⟨a²⟩ν and ν_⊥ = ⟨b²⟩ν (method note, `metric` mode), predicted ν_eff/ν (see the module doc), verdict against the case's SPH reference (SPH-Müller, or the SPH entry with the same terms for a modern group) at equal cost (pair evaluations) and the same end time.\n"
    );
    let _ = writeln!(
        md,
        "| method | Re | jitter | seed | nx | t_end | status | ν_eff/ν | Λ | E/E_exact | max\\|v\\|/exact | worst \\|max\\|v\\|/exact − 1\\| | L1 | ā | clamped | ν_∥/ν | ν_⊥/ν | predicted ν_eff/ν | pairs | verdict |\n| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"
    );
    for r in &rows {
        let status = r.out.status.table_cell("t", "");
        let mut verdict = String::from("—");
        if r.is_esph() && !r.seeded {
            let sph: Vec<(f64, f64, f64)> = {
                let mut v: Vec<(f64, f64, f64)> = rows
                    .iter()
                    .filter(|q| {
                        !q.seeded
                            && q.method.id == r.p.sph_reference
                            && q.p.re == r.p.re
                            && q.p.jitter == r.p.jitter
                            && q.p.t_end == r.p.t_end
                    })
                    .map(|q| {
                        let half = 0.5 * (get(q.out, "nu_ratio_hi") - get(q.out, "nu_ratio_lo"));
                        (
                            get(q.out, "pair_evaluations").ln(),
                            get(q.out, "nu_ratio"),
                            half,
                        )
                    })
                    .filter(|q| q.0.is_finite() && q.1.is_finite())
                    .collect();
                v.sort_by(|a, b| a.0.total_cmp(&b.0));
                v
            };
            let pts: Vec<(f64, f64)> = sph.iter().map(|q| (q.0, q.1)).collect();
            let x = get(r.out, "pair_evaluations").ln();
            let mine = get(r.out, "nu_ratio");
            let band = r.p.same_band;
            let unstable = r.out.status != CaseStatus::Completed;
            let (code, text) = match interpolate(&pts, x) {
                _ if unstable => (2.0, "unstable".to_string()),
                Some((sph_ratio, outside)) if mine.is_finite() => {
                    let d = mine - sph_ratio;
                    let (c, w) = if d < -band {
                        (-1.0, "less diffusive")
                    } else if d > band {
                        (1.0, "more diffusive")
                    } else {
                        (0.0, "same")
                    };
                    s.metrics.push(Metric {
                        case: format!(
                            "group=verdict;method={};re={};jitter={};nx={}",
                            r.key, r.p.re, r.p.jitter, r.p.nx
                        ),
                        name: "sph_nu_ratio_at_equal_cost".into(),
                        value: sph_ratio,
                    });
                    (
                        c,
                        format!(
                            "{w} (SPH {}{})",
                            fmt_sig(sph_ratio, 3),
                            if outside {
                                ", beyond SPH's cost range: end value"
                            } else {
                                ""
                            }
                        ),
                    )
                }
                _ => (
                    f64::NAN,
                    "no verdict: unstable or no SPH reference".to_string(),
                ),
            };
            s.metrics.push(Metric {
                case: format!(
                    "group=verdict;method={};re={};jitter={};nx={}",
                    r.key, r.p.re, r.p.jitter, r.p.nx
                ),
                name: "verdict".into(),
                value: code,
            });
            verdict = text;
        }
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} | {} | {status} | {} [{}, {}] | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {verdict} |",
            r.key,
            r.p.re,
            r.p.jitter,
            r.p.seed,
            r.p.nx,
            r.p.t_end,
            fmt_sig(get(r.out, "nu_ratio"), 4),
            fmt_sig(get(r.out, "nu_ratio_lo"), 3),
            fmt_sig(get(r.out, "nu_ratio_hi"), 3),
            fmt_sig(get(r.out, "lattice_factor"), 3),
            fmt_sig(get(r.out, "ke_over_exact"), 3),
            fmt_sig(get(r.out, "vmax_over_exact"), 3),
            fmt_sig(get(r.out, "vmax_worst_rel_err"), 2),
            fmt_sig(get(r.out, "l1_error"), 3),
            fmt_sig(get(r.out, "a_mean"), 4),
            fmt_sig(get(r.out, "a_clamped_fraction"), 2),
            fmt_sig(get(r.out, "nu_parallel"), 3),
            fmt_sig(get(r.out, "nu_perp"), 3),
            fmt_sig(get(r.out, "nu_predicted"), 3),
            fmt_sig(get(r.out, "pair_evaluations"), 3),
        );
    }

    // Literal eSPH (gain 1, the shape following the step) against SPH-Müller on the same
    // particles.
    for r in rows.iter().filter(|r| {
        !r.seeded
            && r.method
                .esph()
                .is_some_and(|e| e.gain == 1.0 && e.time_scale.is_none())
    }) {
        if let Some(q) = rows.iter().find(|q| {
            !q.seeded
                && q.method.id == r.p.sph_reference
                && q.p.nx == r.p.nx
                && q.p.re == r.p.re
                && q.p.jitter == r.p.jitter
        }) {
            s.metrics.push(Metric {
                case: format!(
                    "group=literal;method={};re={};jitter={};nx={}",
                    r.key, r.p.re, r.p.jitter, r.p.nx
                ),
                name: "literal_minus_sph".into(),
                value: get(r.out, "nu_ratio") - get(q.out, "nu_ratio"),
            });
        }
    }

    // The frame test: each advected case against the same case at rest.
    let advected: Vec<&Row<'_>> = rows.iter().filter(|r| r.p.advection > 0.0).collect();
    if !advected.is_empty() {
        let md = &mut s.markdown;
        let _ = writeln!(
            md,
            "\n### Frame: the vortex advected by a uniform stream U₀ against the vortex at rest\n\nThe same lattice and seed, the stream added to the initial velocity; ν_eff/ν from the kinetic energy in the frame moving with the stream. A Galilean-invariant method decays alike in both frames (up to the step, which the CFL limit shortens with the faster lab-frame speeds).\n\n| method | nx | U₀/U | ν_eff/ν at rest | advected | shift | mean a at rest | advected | status advected |\n| --- | --- | --- | --- | --- | --- | --- | --- | --- |"
        );
        for r in advected {
            let Some(q) = rows.iter().find(|q| {
                q.p.advection == 0.0
                    && q.key == r.key
                    && q.p.nx == r.p.nx
                    && q.p.re == r.p.re
                    && q.p.jitter == r.p.jitter
                    && q.p.seed == r.p.seed
                    && q.p.t_end == r.p.t_end
            }) else {
                continue;
            };
            // A run that did not complete has no decay rate to compare: NaN fails the check.
            let completed = |row: &Row<'_>| row.out.status == CaseStatus::Completed;
            let shift = if completed(r) && completed(q) {
                get(r.out, "nu_ratio") - get(q.out, "nu_ratio")
            } else {
                f64::NAN
            };
            s.metrics.push(Metric {
                case: format!(
                    "group=frame;method={};nx={};advection={}",
                    r.key, r.p.nx, r.p.advection
                ),
                name: "frame_shift".into(),
                value: shift,
            });
            let _ = writeln!(
                md,
                "| {} | {} | {} | {} | {} | {} | {} | {} | {} |",
                r.key,
                r.p.nx,
                r.p.advection,
                fmt_sig(get(q.out, "nu_ratio"), 4),
                fmt_sig(get(r.out, "nu_ratio"), 4),
                fmt_sig(shift, 3),
                fmt_sig(get(q.out, "a_mean"), 3),
                fmt_sig(get(r.out, "a_mean"), 3),
                r.out.status.table_cell("t", ""),
            );
        }
    }

    // A-priori expectations that the runs contradicted (see the set-up), with the measurement.
    let md = &mut s.markdown;
    let _ = writeln!(
        md,
        "\n### A-priori expectation (reported, not checked)\n\nStated before the first run: SPH's ν_eff/ν within ±0.2 (nx = 25) / ±0.1 (nx = 50) of Λ on the regular lattice and ±0.4 / ±0.2 on the 0.1Δx-jittered one, halving with Δx beyond. The set-up says why these are no longer checks.\n\n| method | jitter | nx | ν_eff/ν − Λ | expected within | holds |\n| --- | --- | --- | --- | --- | --- |"
    );
    for r in rows.iter().filter(|r| !r.is_esph()) {
        let base = if r.p.jitter > 0.0 { 0.4 } else { 0.2 };
        let bound = base * 25.0 / r.p.nx as f64;
        let d = get(r.out, "nu_ratio_minus_lattice");
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | ±{} | {} |",
            r.key,
            r.p.jitter,
            r.p.nx,
            fmt_sig(d, 3),
            fmt_sig(bound, 2),
            if d.abs() <= bound { "yes" } else { "**no**" }
        );
    }

    // From here on (convergence and figures) one run per configuration: the seeded groups'
    // draws are the summary's statistics and the frame table's pairs.
    let rows: Vec<Row<'_>> = rows.into_iter().filter(|r| !r.seeded).collect();
    let mut keys: Vec<String> = rows.iter().map(|r| r.key.clone()).collect();
    keys.sort();
    keys.dedup();

    // SPH approaching 1: |ν_eff/ν − 1| at the finest over the coarsest resolution.
    let ids = |esph: bool| {
        let mut ids: Vec<&str> = Vec::new();
        for r in rows.iter().filter(|r| r.is_esph() == esph) {
            if !ids.contains(&r.method.id.as_str()) {
                ids.push(&r.method.id);
            }
        }
        ids
    };
    for method in ids(false) {
        for &(re, jitter) in &lattices {
            let mut sel: Vec<(usize, f64)> = rows
                .iter()
                .filter(|r| r.method.id == method && r.p.re == re && r.p.jitter == jitter)
                .map(|r| (r.p.nx, (get(r.out, "nu_ratio") - 1.0).abs()))
                .collect();
            sel.sort_by_key(|q| q.0);
            if let (Some(c), Some(f)) = (sel.first(), sel.last())
                && f.0 > c.0
            {
                s.metrics.push(Metric {
                    case: format!("group=convergence;method={method};re={re};jitter={jitter}"),
                    name: "excess_finest_over_coarsest".into(),
                    value: f.1 / c.1,
                });
            }
        }
    }

    // Figures: decay curves per lattice and resolution.
    let decay = |r: &Row<'_>, col: usize| -> Vec<(f64, f64)> {
        r.out
            .series
            .iter()
            .filter(|sr| sr.name == "decay")
            .flat_map(|sr| sr.rows.iter())
            .map(|(_, v)| (v[0], v[col]))
            .collect()
    };
    let mut nxs: Vec<usize> = rows.iter().map(|r| r.p.nx).collect();
    nxs.sort();
    nxs.dedup();
    let mut t_ends: Vec<f64> = rows.iter().map(|r| r.p.t_end).collect();
    t_ends.sort_by(f64::total_cmp);
    t_ends.dedup();
    let mut panels: Vec<(f64, f64, usize, f64)> = Vec::new();
    for &(re, jitter) in &lattices {
        for &nx in &nxs {
            for &t_end in &t_ends {
                panels.push((re, jitter, nx, t_end));
            }
        }
    }
    for (re, jitter, nx, t_end) in panels {
        let sel: Vec<&Row<'_>> = rows
            .iter()
            .filter(|r| r.p.re == re && r.p.jitter == jitter && r.p.nx == nx && r.p.t_end == t_end)
            .collect();
        if sel.is_empty() {
            continue;
        }
        // The first end time keeps the plain name; a group run longer gets its own figure.
        let suffix = if t_end == t_ends[0] {
            String::new()
        } else {
            format!("_t{}", t_end.to_string().replace('.', "p"))
        };
        let mut fig = Figure::new(
            format!(
                "decay_re{}_jitter{}_nx{nx}{suffix}",
                re,
                jitter.to_string().replace('.', "p")
            ),
            format!(
                "Kinetic energy decay, Re = {re}, jitter {jitter}·Δx, nx = {nx}, to t = {t_end}"
            ),
            Axis::linear("t", "L/U"),
            Axis::log("E/E₀", "1"),
        );
        let tg = TaylorGreen {
            u0: 1.0,
            length: 1.0,
            nu: 1.0 / re,
            rho: 1.0,
        };
        fig.push(Curve::reference(
            "exact exp(2bt)",
            (0..=20)
                .map(|k| {
                    let t = t_end * k as f64 / 20.0;
                    (t, tg.kinetic_energy_ratio(t))
                })
                .collect(),
        ));
        for r in sel.iter().take(7) {
            fig.push(Curve::line(r.key.clone(), decay(r, 2)));
        }
        s.figures.push(fig);
    }
    for &(re, jitter) in &lattices {
        let mut fig = Figure::new(
            format!(
                "nu_vs_resolution_re{re}_jitter{}",
                jitter.to_string().replace('.', "p")
            ),
            format!("ν_eff/ν vs nx, Re = {re}, jitter {jitter}·Δx"),
            Axis::log("nx", "1"),
            Axis::linear("ν_eff/ν", "1"),
        );
        for key in &keys {
            let pts: Vec<(f64, f64)> = rows
                .iter()
                .filter(|r| &r.key == key && r.p.re == re && r.p.jitter == jitter)
                .map(|r| (r.p.nx as f64, get(r.out, "nu_ratio")))
                .collect();
            if !pts.is_empty() {
                fig.push(Curve::line(key.clone(), pts));
            }
        }
        let mut references: Vec<&str> = rows.iter().map(|r| r.p.sph_reference.as_str()).collect();
        references.sort_unstable();
        references.dedup();
        // One curve per distinct Λ series (references with the same viscous operator share
        // it), labelled with every reference that has it.
        let mut curves: Vec<(String, Vec<(f64, f64)>)> = Vec::new();
        for id in references {
            let lat: Vec<(f64, f64)> = rows
                .iter()
                .filter(|r| r.method.id == id && r.p.re == re && r.p.jitter == jitter)
                .map(|r| (r.p.nx as f64, get(r.out, "lattice_factor")))
                .collect();
            if lat.is_empty() {
                continue;
            }
            match curves.iter_mut().find(|(_, l)| *l == lat) {
                Some((ids, _)) => *ids = format!("{ids}, {id}"),
                None => curves.push((id.to_string(), lat)),
            }
        }
        for (ids, lat) in curves {
            fig.push(Curve::reference(format!("Λ ({ids}, a priori)"), lat));
        }
        s.figures.push(fig);
    }
    for &nx in &nxs {
        let mut fig = Figure::new(
            format!("nu_vs_mean_a_nx{nx}"),
            format!("ν_eff/ν vs time-averaged mean a, nx = {nx}"),
            Axis::linear("mean a", "1"),
            Axis::linear("ν_eff/ν", "1"),
        );
        for variant in ids(true) {
            let metric = rows
                .iter()
                .any(|r| r.method.id == variant && metric_mode(&r.method));
            for &(re, jitter) in &lattices {
                let mut pts: Vec<(f64, f64, f64)> = rows
                    .iter()
                    .filter(|r| {
                        r.method.id == variant
                            && r.p.nx == nx
                            && r.p.re == re
                            && r.p.jitter == jitter
                            // An unstable run's mean a covers its start only.
                            && r.out.status == CaseStatus::Completed
                    })
                    .map(|r| {
                        (
                            get(r.out, "a_mean"),
                            get(r.out, "nu_ratio"),
                            get(r.out, "nu_predicted"),
                        )
                    })
                    .collect();
                if pts.is_empty() {
                    continue;
                }
                pts.sort_by(|a, b| a.0.total_cmp(&b.0));
                fig.push(Curve::line(
                    format!("{variant}, Re {re}, jitter {jitter}"),
                    pts.iter().map(|p| (p.0, p.1)).collect(),
                ));
                if metric {
                    fig.push(Curve::reference(
                        format!("predicted, Re {re}, jitter {jitter}"),
                        pts.iter().map(|p| (p.0, p.2)).collect(),
                    ));
                }
            }
        }
        let unstable: Vec<String> = rows
            .iter()
            .filter(|r| r.p.nx == nx && r.out.status != CaseStatus::Completed)
            .map(|r| r.key.clone())
            .collect();
        if !unstable.is_empty() {
            fig.push(Curve::not_plotted("unstable", &unstable));
        }
        for r in rows
            .iter()
            .filter(|r| r.method.id == r.p.sph_reference && r.p.nx == nx)
        {
            fig.push(Curve::points(
                format!("{}, Re {}, jitter {}", r.method.id, r.p.re, r.p.jitter),
                vec![(1.0, get(r.out, "nu_ratio"))],
            ));
        }
        s.figures.push(fig);
    }
    let mut fig = Figure::new(
        "error_vs_wall_time",
        "|ν_eff/ν − 1| vs wall time, one point per case",
        Axis::log("wall time", "s"),
        Axis::log("|ν_eff/ν − 1|", "1"),
    );
    for key in &keys {
        fig.push(Curve::points(
            key.clone(),
            rows.iter()
                .filter(|r| &r.key == key)
                .map(|r| (get(r.out, "wall_s"), (get(r.out, "nu_ratio") - 1.0).abs()))
                .collect(),
        ));
    }
    let unstable: Vec<String> = rows
        .iter()
        .filter(|r| r.out.status != CaseStatus::Completed)
        .map(|r| format!("{} nx = {}", r.key, r.p.nx))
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
    fn round_kernels_predict_the_physical_viscosity() {
        let tg = TaylorGreen {
            u0: 1.0,
            length: 1.0,
            nu: 0.01,
            rho: 1.0,
        };
        let x: Vec<Vector<2>> =
            crate::scene::lattice(&Vector::<2>::zeros(), &Vector::<2>::new(1.0, 1.0), 0.05);
        let v: Vec<Vector<2>> = x.iter().map(|p| tg.velocity(p, 0.0)).collect();
        let still = Vector::<2>::zeros();
        let s = sample(&tg, &x, &v, &vec![1.0; x.len()], 0.0, still);
        assert!(s[0] < 1e-12);
        assert!((s[2] / s[3] - 1.0).abs() < 1e-12);
        // The vortex carried by a stream, sampled in the stream's frame, is the vortex at rest.
        let drift = Vector::<2>::new(0.7, 0.0);
        let moving: Vec<Vector<2>> = v.iter().map(|u| u + drift).collect();
        let carried = sample(&tg, &x, &moving, &vec![1.0; x.len()], 0.0, drift);
        for (a, b) in carried.iter().zip(&s) {
            assert!((a - b).abs() <= 1e-12 * b.abs().max(1.0), "{a} vs {b}");
        }
        // A uniform stretch: the prediction lies between b² and a².
        let s = sample(&tg, &x, &v, &vec![1.5; x.len()], 0.0, still);
        let r = s[2] / s[3];
        assert!(r > 1.0 / 2.25 && r < 2.25, "{r}");
    }

    #[test]
    fn interpolation_holds_the_ends() {
        let pts = [(0.0, 1.0), (1.0, 3.0)];
        assert_eq!(interpolate(&pts, 0.5), Some((2.0, false)));
        assert_eq!(interpolate(&pts, 2.0), Some((3.0, true)));
        assert_eq!(interpolate(&[], 2.0), None);
    }
}
