//! Study `stability`: where do SPH and eSPH go unstable, and where can stretched eSPH live?
//!
//! Scenes (`flow`): the dam break of `dam-break` at a moderate resolution (a fast free-surface
//! flow in which eSPH's kernels stretch), or the Taylor–Green vortex of `taylor-green` on a
//! regular lattice (confined, viscous; `[parameters.taylor_green]`). Each case runs to a fixed time and ends *stable* or *unstable at t,
//! because …* (the solver's failure detection: non-finite state, compression past the bound,
//! a particle leaving the domain or crossing a wall, Δt collapse). The study's parameter
//! `cfl` is the CFL factor λ_c of the adaptive step (it replaces the method entry's
//! `step.cfl`); sweeping it brackets the largest stable step. Other sweeps: the Mach number
//! (c₀ = sqrt(2gH)/Ma, the study's physics), method ids and fields of the methods (entries of
//! `studies/methods.toml`: the eSPH `gain`, `stretch`, cap `a_max`, `pair_rule`,
//! `viscosity_mode`, `step_axis`, the support), and `replica`, the study's own ensemble
//! ([`crate::harness::ensemble`]: replica r > 0 starts the fluid displaced by ±1e-8·Δx).
//!
//! A *cell* of the map is a configuration: a sweep group's values except λ_c and the replica.
//! Per replica its limit is the largest stable λ_c (0 when none) and the step that allows in
//! common units, `λ_c·b` with `b = 1/a` of the largest `a` that run reached (eSPH's CFL acts on
//! the short semi-axis of the step's own shapes).
//!
//! Metrics per case: `stable` (1/0; NaN for a case stopped by the wall-clock budget, which
//! is neither), `failure_T` (end time of unstable runs, in
//! `T = n t sqrt(g/a)`), `failure_code` (0 stable, 1 non-finite, 2 compression, 3 left the
//! domain, 4 crossed a wall, 5 Δt collapse, 6 neighbour search, 7 stopped by the wall-clock
//! budget), and the harness's standard diagnostics (`dt_mean`, the a-statistics,
//! `particle_steps`, …). The summary adds per cell, as the mean over its replicas,
//! `largest_stable_cfl`, `largest_stable_dt_c0_over_h`, and `largest_stable_cfl_sd` (the
//! replicas' standard deviation, with more than one); tables per group with the failure reason
//! (or `k/n` stable replicas) at each λ_c; and heat maps (`stability_map.rs`): a group varying over
//! two axes over those axes (`esph`: gain × a_max, `fig_stable_step_esph`), groups varying over
//! the same single axis as the rows of one map.

use super::free_surface::{Column, Tank, check_lattice, check_wall_layers};
use super::stability_map::{
    by_group, cells, heat_maps, mean_sd, pm, root_cause_table, varying_axes, viability,
};
use crate::analytic::taylor_green::TaylorGreen;
use crate::diagnostics::Instability;
use crate::harness::{self, FlowRun, Physics, ResolvedMethod};
use crate::kernel::{AnyKernel, Kernel};
use crate::math::Vector;
use crate::method::{RunConfig, StepControl, WallCondition};
use crate::report::plot::{Axis, Curve, Figure};
use crate::scene::{self, dam_break};
use crate::smoothing::lattice_bias;
use crate::smoothing::stretch::short_axis;
use crate::study::budget::{Estimate, walled_box_2d};
use crate::study::{
    Case, CaseError, CaseOutput, CaseStatus, InputError, Metric, Progress, Study, Summary,
    SummaryInput,
};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::fmt::Write;

/// The study.
pub struct Stability;

/// The flow a case runs.
#[derive(Deserialize, Debug, Clone, Copy, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub(super) enum Flow {
    /// The dam break of `dam-break` (free surface, inviscid), to `t_end_front_scale`.
    DamBreak,
    /// The Taylor–Green vortex of `taylor-green` on a regular lattice (confined, viscous), to
    /// `taylor_green.t_end`.
    TaylorGreen,
}

/// The Taylor–Green flow: periodic unit square, `U = 1`, `ν = 1/Re`, `c₀ = (c0_over_u)·U`,
/// initial velocity the exact field on a regular lattice of `nx × nx` particles.
#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
struct TaylorGreenFlow {
    nx: usize,
    re: f64,
    c0_over_u: f64,
    t_end: f64,
}

#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
pub(super) struct Params {
    /// Which flow (the dam-break keys are unused by the Taylor–Green flow and the reverse).
    pub(super) flow: Flow,
    taylor_green: TaylorGreenFlow,
    column: Column,
    tank: Tank,
    resolution: f64,
    wall_layers: usize,
    g: f64,
    rho0: f64,
    /// The wall condition (free slip: the fluid is inviscid).
    wall: WallCondition,
    /// `Ma = sqrt(2gH)/c₀`.
    pub(super) mach: f64,
    /// End of the run in `T = n t sqrt(g/a)`.
    t_end_front_scale: f64,
    /// The CFL factor λ_c of the run's adaptive step: the map's axis, replacing the method
    /// entry's `step.cfl` (so a group may sweep method ids and λ_c together).
    cfl: f64,
}

impl Params {
    fn dx(&self) -> f64 {
        match self.flow {
            Flow::DamBreak => self.column.height / self.resolution,
            Flow::TaylorGreen => 1.0 / self.taylor_green.nx as f64,
        }
    }
    /// The time unit of `failure_T`: `sqrt(g/a)` (dam break, `T = n t sqrt(g/a)`) or 1.
    fn front_scale(&self) -> f64 {
        match self.flow {
            Flow::DamBreak => (self.column.height * self.g).sqrt() / self.column.width,
            Flow::TaylorGreen => 1.0,
        }
    }
    /// The run's end time.
    fn t_end(&self) -> f64 {
        match self.flow {
            Flow::DamBreak => self.t_end_front_scale / self.front_scale(),
            Flow::TaylorGreen => self.taylor_green.t_end,
        }
    }
    /// The dam break: an inviscid fluid with `c₀ = sqrt(2gH)/Ma`; Taylor–Green: `ν = 1/Re`,
    /// `c₀ = (c0_over_u)·U`, `U = 1`.
    fn physics(&self) -> Physics {
        match self.flow {
            Flow::DamBreak => {
                let v_ref = (2.0 * self.g * self.column.height).sqrt();
                Physics {
                    nu: None,
                    c0: v_ref / self.mach,
                    reference_speed: v_ref,
                }
            }
            Flow::TaylorGreen => Physics {
                nu: Some(1.0 / self.taylor_green.re),
                c0: self.taylor_green.c0_over_u,
                reference_speed: 1.0,
            },
        }
    }
    /// The rest density of the flow's fluid.
    fn rho0(&self) -> f64 {
        match self.flow {
            Flow::DamBreak => self.rho0,
            Flow::TaylorGreen => 1.0,
        }
    }
}

pub(super) fn decode(case: &Case) -> Result<(Params, ResolvedMethod), InputError> {
    let (p, entry): (Params, _) = harness::decode(case)?;
    let mut method = harness::resolve::<2>(case, &entry, &p.physics(), p.dx())?;
    let bad = |key: &str, msg: String| case.invalid(key, msg);
    for (key, v) in [
        ("mach", p.mach),
        ("resolution", p.resolution),
        ("t_end_front_scale", p.t_end_front_scale),
        ("cfl", p.cfl),
        ("column.width", p.column.width),
        ("column.height", p.column.height),
        ("g", p.g),
        ("rho0", p.rho0),
    ] {
        if !(v.is_finite() && v > 0.0) {
            return Err(bad(key, format!("must be > 0, got {v}")));
        }
    }
    match p.flow {
        Flow::DamBreak => {
            if p.tank.length <= p.column.width || p.tank.height <= p.column.height {
                return Err(bad(
                    "tank",
                    "the tank must be longer and taller than the column".into(),
                ));
            }
            check_lattice(case, &p.column, &p.tank, p.resolution)?;
            check_wall_layers(case, p.wall_layers, &method)?;
        }
        Flow::TaylorGreen => {
            let tg = &p.taylor_green;
            for (key, v) in [("taylor_green.re", tg.re), ("taylor_green.t_end", tg.t_end)] {
                if !(v.is_finite() && v > 0.0) {
                    return Err(bad(key, format!("must be > 0, got {v}")));
                }
            }
            if tg.c0_over_u.is_nan() || tg.c0_over_u < 5.0 {
                return Err(bad(
                    "taylor_green.c0_over_u",
                    format!("{} < 5: not weakly compressible", tg.c0_over_u),
                ));
            }
            let reach = method.reach_over_dx() * 1.25;
            if !(tg.nx as f64 >= 2.0 * reach && tg.nx <= 400) {
                return Err(bad(
                    "taylor_green.nx",
                    format!("{} is outside [2.5 a_max h/Δx, 400]", tg.nx),
                ));
            }
            super::viscous::check_method(&method)
                .map_err(|m| case.invalid(&format!("methods.{}", method.id), m))?;
        }
    }
    match &mut method.step {
        StepControl::Adaptive { cfl, .. } => *cfl = p.cfl,
        StepControl::Fixed { .. } => {
            return Err(case.invalid(
                &format!("methods.{}.step", method.id),
                "the stability map sweeps the CFL factor of an adaptive step; use kind = \"adaptive\"",
            ));
        }
    }
    Ok((p, method))
}

/// The share of fluid particles [`root_cause`] averages over: the most compressed 5 %.
const MOST_COMPRESSED: f64 = 0.05;

/// Where a run ended (at its failing step, or at the end): over the most compressed 5 % of the
/// fluid (at least one particle), the mean compression `ρ/ρ₀ − 1` (`top_compression`), their
/// mean `a` (`top_a`), and the rest-density bias their kernels have on a perfect lattice of
/// the run's spacing with the stretch along a lattice axis ([`lattice_bias`], the method
/// note's worst case; `top_lattice_bias`), and the summation density the round kernel gives at
/// the same positions (`top_round_compression`, walls included: whether the particles
/// themselves crowd). Summation density far above the round one is the stretched kernels'
/// over-count on the disordered positions; both high, the flow compresses.
fn root_cause(
    parts: &crate::particles::Particles<2>,
    rho0: f64,
    kernel: &AnyKernel<2>,
    dx: f64,
) -> [(&'static str, f64); 4] {
    let nf = parts.n_fluid();
    let mut order: Vec<usize> = (0..nf).collect();
    order.sort_by(|&i, &j| parts.rho[j].total_cmp(&parts.rho[i]).then(i.cmp(&j)));
    let top = &order[..((nf as f64 * MOST_COMPRESSED).ceil() as usize).clamp(1, nf.max(1))];
    let n = top.len() as f64;
    let along = Vector::<2>::new(1.0, 0.0);
    let mean = |f: &dyn Fn(usize) -> f64| top.iter().map(|&i| f(i)).sum::<f64>() / n;
    let ns = parts.n_sources();
    let round = |i: usize| {
        (0..ns)
            .map(|j| parts.m[j] * kernel.value((parts.x[i] - parts.x[j]).norm()))
            .sum::<f64>()
            / rho0
            - 1.0
    };
    [
        ("top_compression", mean(&|i| parts.rho[i] / rho0 - 1.0)),
        ("top_a", mean(&|i| parts.a[i])),
        (
            "top_lattice_bias",
            mean(&|i| lattice_bias(kernel, parts.a[i], &along, dx)),
        ),
        ("top_round_compression", mean(&round)),
    ]
}

/// The failure code of the module doc.
fn failure_code(reason: &Instability) -> f64 {
    match reason {
        Instability::NonFinite { .. } => 1.0,
        Instability::DensityError { .. } => 2.0,
        Instability::LeftDomain { .. } => 3.0,
        Instability::CrossedWall { .. } => 4.0,
        Instability::DtCollapse { .. } => 5.0,
        Instability::Neighbour(_) => 6.0,
    }
}

/// One letter per failure code for the maps.
pub(super) const CODE_LETTER: [&str; 8] = ["✓", "N", "ρ", "L", "W", "Δt", "S", "⏱"];

/// What each failure code means, for the maps' legends.
pub(super) const CODE_MEANING: [&str; 8] = [
    "stable",
    "non-finite",
    "compression past the bound",
    "left the domain",
    "crossed a wall",
    "step collapse",
    "neighbour search",
    "stopped by the wall-clock budget",
];

/// The CFL factor of a method's adaptive step.
pub(super) fn cfl(m: &ResolvedMethod) -> Option<f64> {
    match m.step {
        StepControl::Adaptive { cfl, .. } => Some(cfl),
        StepControl::Fixed { .. } => None,
    }
}

/// The shortest semi-axis factor `b` a run stepped on: `b(a)` of the largest `a` it reached
/// (2D), or of the method's cap when the run recorded none.
pub(super) fn realised_short_axis(out: &CaseOutput, m: &ResolvedMethod) -> f64 {
    short_axis::<2>(out.get("a_max").unwrap_or(m.a_max()).max(1.0))
}

impl Study for Stability {
    fn id(&self) -> &'static str {
        "stability"
    }

    fn outcome_metrics(&self) -> &'static [&'static str] {
        &["stable", "failure_T", "failure_code"]
    }

    fn validate(&self, case: &Case) -> Result<(), InputError> {
        decode(case).map(|_| ())
    }

    fn estimate(&self, case: &Case) -> Result<Estimate, InputError> {
        let (p, method) = decode(case)?;
        let dx = p.dx();
        let (n, g) = match p.flow {
            Flow::DamBreak => (
                walled_box_2d(
                    (p.column.width, p.column.height),
                    (p.tank.length, p.tank.height),
                    dx,
                    p.wall_layers as f64,
                ),
                p.g,
            ),
            Flow::TaylorGreen => ((p.taylor_green.nx * p.taylor_green.nx) as f64, 0.0),
        };
        Ok(harness::estimate::<2>(
            n,
            dx,
            &method,
            &p.physics(),
            g,
            p.t_end(),
        ))
    }

    fn run_case(&self, case: &Case, progress: &Progress) -> Result<CaseOutput, CaseError> {
        let (p, method) = decode(case).map_err(|e| CaseError::new(&case.label, e.to_string()))?;
        let dx = p.dx();
        let (scene, base) = match p.flow {
            Flow::DamBreak => (
                dam_break::<2>(
                    p.column.width,
                    p.column.height,
                    p.tank.length,
                    p.tank.height,
                    dx,
                    method.h(dx),
                    p.wall_layers,
                    p.rho0,
                    p.g,
                ),
                RunConfig {
                    wall: p.wall,
                    ..RunConfig::default()
                },
            ),
            Flow::TaylorGreen => {
                let tg = TaylorGreen {
                    u0: 1.0,
                    length: 1.0,
                    nu: 1.0 / p.taylor_green.re,
                    rho: 1.0,
                };
                let mut sc = scene::periodic_box::<2>(
                    &Vector::<2>::new(1.0, 1.0),
                    dx,
                    method.h(dx),
                    1.0,
                    0.0,
                    0,
                );
                for i in 0..sc.particles.len() {
                    sc.particles.v[i] = tg.velocity(&sc.particles.x[i], 0.0);
                }
                (sc, RunConfig::default())
            }
        };
        let t_end = p.t_end();
        let mut run = FlowRun::new(&case.label, &method, scene, base, t_end, progress)?;
        run.advance_to(t_end, |_| {})?;
        let mut out = CaseOutput::default();
        run.record(&mut out);
        let kernel = method
            .method
            .terms()
            .density
            .kernel()
            .build::<2>(method.h(dx))
            .map_err(|e| CaseError::new(&case.label, e.to_string()))?;
        for (name, value) in root_cause(run.particles(), p.rho0(), &kernel, dx) {
            out.metric(name, value);
        }
        match (run.status(), run.instability()) {
            (CaseStatus::Completed, _) => {
                out.metric("stable", 1.0);
                out.metric("failure_code", 0.0);
            }
            (CaseStatus::Unstable { t, .. }, reason) => {
                out.metric("stable", 0.0);
                out.metric("failure_T", t * p.front_scale());
                out.metric("failure_code", reason.map_or(7.0, failure_code));
            }
            // Stopped by the wall-clock budget: neither stable nor unstable.
            (CaseStatus::TimedOut { .. }, _) => {
                out.metric("stable", f64::NAN);
                out.metric("failure_code", 7.0);
            }
        }
        Ok(out)
    }

    fn summarise(&self, input: &SummaryInput<'_>) -> Result<Summary, CaseError> {
        let cells = cells(input)?;
        let mut summary = Summary::default();
        let mut md = String::new();
        let legend: Vec<String> = CODE_LETTER
            .iter()
            .zip(CODE_MEANING)
            .map(|(l, m)| format!("{l} {m}"))
            .collect();
        let _ = writeln!(
            md,
            "Cells: {}; `k/n` when k of the n replicas were stable. Columns are the CFL factor λ_c of Δt ≤ λ_c·b·h/c₀, b the shortest axis of the step; the largest stable λ_c and its step Δt·c₀/h = λ_c·b are per replica, shown as mean ± standard deviation over the replicas; b_min·h/Δx = (support/Δx)·b(a_max) is the shortest axis a kernel can reach; `a` is the largest mean a of the cell's λ_c = smallest runs.\n",
            legend.join("; ")
        );
        let mut fig = Figure::new(
            "largest_stable_step",
            "Largest stable step of the sweep",
            Axis::linear("eSPH gain (SPH plotted at 0)", "1"),
            Axis::linear("largest stable Δt·c₀/h = λ_c·b", "1"),
        );
        let mut curves: BTreeMap<String, Vec<(f64, f64)>> = BTreeMap::new();
        for (group, members) in by_group(&cells) {
            let varying = varying_axes(&members);
            let lambdas = members[0].lambdas();
            let _ = writeln!(
                md,
                "### {group}\n\n| configuration | b_min·h/Δx | {} | largest stable λ_c | as Δt·c₀/h | a |\n| --- | --- |{} --- | --- | --- |",
                lambdas
                    .iter()
                    .map(|l| format!("λ_c = {l}"))
                    .collect::<Vec<_>>()
                    .join(" | "),
                " --- |".repeat(lambdas.len())
            );
            for cell in &members {
                let label = cell.label(&varying);
                let limits = cell.limits();
                let (cfl_mean, cfl_sd) = mean_sd(limits.iter().map(|l| l.0));
                let (step_mean, step_sd) = mean_sd(limits.iter().map(|l| l.1));
                let line: Vec<String> = lambdas.iter().map(|&l| cell.entry(l)).collect();
                let _ = writeln!(
                    md,
                    "| {label} | {:.3} | {} | {} | {} | {:.3} |",
                    cell.support * short_axis::<2>(cell.a_cap),
                    line.join(" | "),
                    pm(cfl_mean, cfl_sd, 2),
                    pm(step_mean, step_sd, 3),
                    cell.a_stretch()
                );
                let case = format!("group={group};{label}");
                let mut push = |name: &str, value: f64| {
                    summary.metrics.push(Metric {
                        case: case.clone(),
                        name: name.into(),
                        value,
                    });
                };
                push("largest_stable_cfl", cfl_mean);
                push("largest_stable_dt_c0_over_h", step_mean);
                if limits.len() > 1 {
                    push("largest_stable_cfl_sd", cfl_sd);
                }
                if group == "sph" || group == "esph" {
                    let key = if cell.stretches {
                        format!("{} a_max={} Ma={}", cell.method, cell.a_cap, cell.mach)
                    } else {
                        format!("{} Ma={}", cell.method, cell.mach)
                    };
                    curves.entry(key).or_default().push((cell.gain, step_mean));
                }
            }
            md.push('\n');
        }
        viability(&cells, &mut md);
        root_cause_table(&cells, &mut md);
        for (label, mut pts) in curves {
            pts.sort_by(|a, b| a.0.total_cmp(&b.0));
            fig.push(if pts.len() == 1 {
                Curve::points(label, pts)
            } else {
                Curve::line(label, pts)
            });
        }
        summary.figures = vec![fig];
        summary.heat_maps = heat_maps(&cells);
        summary.markdown = md;
        Ok(summary)
    }
}
