//! Study `stability`: where do SPH and eSPH go unstable?
//!
//! Scene: the dam break of `dam-break` at a moderate resolution (a fast flow in which eSPH's
//! kernels stretch). Each case runs to a fixed time and ends *stable* or *unstable at t,
//! because …* (the solver's failure detection: non-finite state, compression past the bound,
//! a particle leaving the domain or crossing a wall, Δt collapse). Sweeps: the Mach number
//! (c₀ = sqrt(2gH)/Ma, the study's physics) and fields of the methods (entries `sph` and
//! `esph` of `studies/methods.toml`): the CFL factor `step.cfl`, the eSPH `gain` and cap
//! `a_max`, the `pair_rule` and the `viscosity_mode`.
//!
//! Metrics per case: `stable` (1/0; NaN for a case stopped by the wall-clock budget, which
//! is neither), `failure_T` (end time of unstable runs, in
//! `T = n t sqrt(g/a)`), `failure_code` (0 stable, 1 non-finite, 2 compression, 3 left the
//! domain, 4 crossed a wall, 5 Δt collapse, 6 neighbour search, 7 stopped by the wall-clock
//! budget), and the harness's standard diagnostics (`dt_mean`, the a-statistics,
//! `particle_steps`, …). The summary adds, per method and (gain, a_max), the largest
//! stable CFL factor of the sweep (`largest_stable_cfl`, 0 when none is stable) and the step
//! it allows in common units (`largest_stable_dt_c0_over_h` = λ_c·b, with `b = 1/a` of the
//! largest `a` that case reached: eSPH's CFL acts on the short semi-axis of the step's own
//! shapes), and maps as tables with the failure reason in each cell; the `esph`
//! group is also drawn as a heat map over gain × a_max (`fig_stable_step_map`).

use super::free_surface::{Column, Tank, check_lattice, check_wall_layers};
use crate::diagnostics::Instability;
use crate::harness::{self, FlowRun, Physics, ResolvedMethod};
use crate::method::{RunConfig, StepControl, ViscosityMode, WallCondition};
use crate::report::plot::{Axis, Curve, Figure, HeatCell, HeatMap};
use crate::scene::dam_break;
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

#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
struct Params {
    column: Column,
    tank: Tank,
    resolution: f64,
    wall_layers: usize,
    g: f64,
    rho0: f64,
    /// The wall condition (free slip: the fluid is inviscid).
    wall: WallCondition,
    /// `Ma = sqrt(2gH)/c₀`.
    mach: f64,
    /// End of the run in `T = n t sqrt(g/a)`.
    t_end_front_scale: f64,
}

impl Params {
    fn dx(&self) -> f64 {
        self.column.height / self.resolution
    }
    fn front_scale(&self) -> f64 {
        (self.column.height * self.g).sqrt() / self.column.width
    }
    /// An inviscid fluid with `c₀ = sqrt(2gH)/Ma`.
    fn physics(&self) -> Physics {
        let v_ref = (2.0 * self.g * self.column.height).sqrt();
        Physics {
            nu: None,
            c0: v_ref / self.mach,
            reference_speed: v_ref,
        }
    }
}

fn decode(case: &Case) -> Result<(Params, ResolvedMethod), InputError> {
    let (p, entry): (Params, _) = harness::decode(case)?;
    let method = harness::resolve::<2>(case, &entry, &p.physics(), p.dx())?;
    let bad = |key: &str, msg: String| case.invalid(key, msg);
    for (key, v) in [
        ("mach", p.mach),
        ("resolution", p.resolution),
        ("t_end_front_scale", p.t_end_front_scale),
        ("column.width", p.column.width),
        ("column.height", p.column.height),
        ("g", p.g),
        ("rho0", p.rho0),
    ] {
        if !(v.is_finite() && v > 0.0) {
            return Err(bad(key, format!("must be > 0, got {v}")));
        }
    }
    if p.tank.length <= p.column.width || p.tank.height <= p.column.height {
        return Err(bad(
            "tank",
            "the tank must be longer and taller than the column".into(),
        ));
    }
    check_lattice(case, &p.column, &p.tank, p.resolution)?;
    check_wall_layers(case, p.wall_layers, &method)?;
    if cfl(&method).is_none() {
        return Err(case.invalid(
            &format!("methods.{}.step", method.id),
            "the stability map sweeps the CFL factor of an adaptive step; use kind = \"adaptive\"",
        ));
    }
    Ok((p, method))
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
const CODE_LETTER: [&str; 8] = ["✓", "N", "ρ", "L", "W", "Δt", "S", "⏱"];

/// What each failure code means, for the maps' legends.
const CODE_MEANING: [&str; 8] = [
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
fn cfl(m: &ResolvedMethod) -> Option<f64> {
    match m.step {
        StepControl::Adaptive { cfl, .. } => Some(cfl),
        StepControl::Fixed { .. } => None,
    }
}

/// The shortest semi-axis factor `b` a run stepped on: `b(a)` of the largest `a` it reached
/// (2D), or of the method's cap when the run recorded none.
fn realised_short_axis(out: &CaseOutput, m: &ResolvedMethod) -> f64 {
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
        let n = walled_box_2d(
            (p.column.width, p.column.height),
            (p.tank.length, p.tank.height),
            dx,
            p.wall_layers as f64,
        );
        let t_end = p.t_end_front_scale / p.front_scale();
        Ok(harness::estimate::<2>(
            n,
            dx,
            &method,
            &p.physics(),
            p.g,
            t_end,
        ))
    }

    fn run_case(&self, case: &Case, progress: &Progress) -> Result<CaseOutput, CaseError> {
        let (p, method) = decode(case).map_err(|e| CaseError::new(&case.label, e.to_string()))?;
        let dx = p.dx();
        let scene = dam_break::<2>(
            p.column.width,
            p.column.height,
            p.tank.length,
            p.tank.height,
            dx,
            method.h(dx),
            p.wall_layers,
            p.rho0,
            p.g,
        );
        let base = RunConfig {
            wall: p.wall,
            ..RunConfig::default()
        };
        let t_end = p.t_end_front_scale / p.front_scale();
        let mut run = FlowRun::new(&case.label, &method, scene, base, t_end, progress)?;
        run.advance_to(t_end, |_| {})?;
        let mut out = CaseOutput::default();
        run.record(&mut out);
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
        let err = |m: String| CaseError::new("summary", m);
        let mut summary = Summary::default();
        let mut md = String::new();
        // (group, row key) → column (cfl) → code; and the largest stable cfl per row.
        let mut maps: BTreeMap<String, BTreeMap<String, BTreeMap<String, usize>>> = BTreeMap::new();
        let mut largest: BTreeMap<String, BTreeMap<String, f64>> = BTreeMap::new();
        // b of each row's largest stable case, from the largest a it reached: the step is
        // λ_c·b·h/c₀ at most (1 for SPH, and for eSPH with a ≈ 1).
        let mut axis: BTreeMap<(String, String), f64> = BTreeMap::new();
        for (case, out) in input.cases.iter().zip(input.outputs) {
            let (p, m) = decode(case).map_err(|e| err(e.to_string()))?;
            let code = out.get("failure_code").unwrap_or(f64::NAN) as usize;
            let row = match m.esph() {
                None => format!("{} Ma={}", m.id, p.mach),
                Some(e) => format!(
                    "{} gain={} a_max={} Ma={} {} {}",
                    m.id,
                    e.gain,
                    e.a_max,
                    p.mach,
                    e.pair_rule.name(),
                    match e.viscosity_mode {
                        ViscosityMode::Metric => "metric",
                        ViscosityMode::Isotropic => "isotropic",
                    }
                ),
            };
            let cfl = cfl(&m).unwrap_or(f64::NAN);
            maps.entry(case.group.clone())
                .or_default()
                .entry(row.clone())
                .or_default()
                .insert(format!("{cfl}"), code.min(7));
            let best = largest
                .entry(case.group.clone())
                .or_default()
                .entry(row.clone())
                .or_insert(0.0);
            if code == 0 && cfl > *best {
                *best = cfl;
                axis.insert(
                    (case.group.clone(), row.clone()),
                    realised_short_axis(out, &m),
                );
            }
        }
        let legend: Vec<String> = CODE_LETTER
            .iter()
            .zip(CODE_MEANING)
            .map(|(l, m)| format!("{l} {m}"))
            .collect();
        let _ = writeln!(
            md,
            "Cells: {}. Columns are the CFL factor λ_c of Δt ≤ λ_c·b·h/c₀, b the shortest axis of the step.\n",
            legend.join("; ")
        );
        let mut fig = Figure::new(
            "largest_stable_step",
            "Largest stable step of the sweep",
            Axis::linear("eSPH gain (SPH plotted at 0)", "1"),
            Axis::linear("largest stable Δt·c₀/h = λ_c·b", "1"),
        );
        let mut curves: BTreeMap<String, Vec<(f64, f64)>> = BTreeMap::new();
        for (group, rows) in &maps {
            let cols: std::collections::BTreeSet<&String> =
                rows.values().flat_map(|r| r.keys()).collect();
            let _ = writeln!(
                md,
                "### {group}\n\n| case | {} | largest stable λ_c | as Δt·c₀/h |\n| --- |{} --- | --- |",
                cols.iter()
                    .map(|c| format!("λ_c = {c}"))
                    .collect::<Vec<_>>()
                    .join(" | "),
                " --- |".repeat(cols.len())
            );
            for (row, cells) in rows {
                let best = largest[group][row];
                let line: Vec<&str> = cols
                    .iter()
                    .map(|c| cells.get(*c).map_or("–", |&k| CODE_LETTER[k]))
                    .collect();
                let step = best
                    * axis
                        .get(&(group.clone(), row.clone()))
                        .copied()
                        .unwrap_or(1.0);
                let _ = writeln!(md, "| {row} | {} | {best} | {step:.3} |", line.join(" | "));
                for (name, value) in [
                    ("largest_stable_cfl", best),
                    ("largest_stable_dt_c0_over_h", step),
                ] {
                    summary.metrics.push(Metric {
                        case: format!("group={group};{row}"),
                        name: name.into(),
                        value,
                    });
                }
                if group == "sph" || group == "esph" {
                    let (key, gain) = match row.split_whitespace().collect::<Vec<_>>().as_slice() {
                        [id, ma] => (format!("{id} {ma}"), 0.0),
                        [id, g, a, ma, ..] => (
                            format!("{id} {a} {ma}"),
                            g.trim_start_matches("gain=").parse().unwrap_or(f64::NAN),
                        ),
                        _ => continue,
                    };
                    curves.entry(key).or_default().push((gain, step));
                }
            }
            md.push('\n');
        }
        for (label, mut pts) in curves {
            pts.sort_by(|a, b| a.0.total_cmp(&b.0));
            fig.push(if pts.len() == 1 {
                Curve::points(label, pts)
            } else {
                Curve::line(label, pts)
            });
        }
        summary.figures = vec![fig];
        summary.heat_maps = vec![step_map(input)?];
        summary.markdown = md;
        Ok(summary)
    }
}

/// The `esph` group as a heat map over (gain, a_max): colour = the largest stable step
/// λ_c·b of the λ_c sweep (b = 1/a of the largest a the run reached), letter = why the next larger λ_c failed (grey cells, none
/// stable: why the smallest failed), `+` when every swept λ_c is stable (the limit lies
/// above the sweep).
fn step_map(input: &SummaryInput<'_>) -> Result<HeatMap, CaseError> {
    // (gain, a_max) → runs of the λ_c sweep as (λ_c, failure code, b of the run's largest a).
    type Runs = Vec<(f64, usize, f64)>;
    let mut cells: BTreeMap<(String, String), Runs> = BTreeMap::new();
    for (case, out) in input.group("esph") {
        let (_, m) = decode(case).map_err(|e| CaseError::new("summary", e.to_string()))?;
        let Some(e) = m.esph() else { continue };
        let code = (out.get("failure_code").unwrap_or(f64::NAN) as usize).min(7);
        let key = (format!("{}", e.gain), format!("{}", e.a_max));
        let cfl = cfl(&m).unwrap_or(f64::NAN);
        cells
            .entry(key)
            .or_default()
            .push((cfl, code, realised_short_axis(out, &m)));
    }
    let sorted = |pick: fn(&(String, String)) -> &String| {
        let mut v: Vec<String> = cells.keys().map(|k| pick(k).clone()).collect();
        v.sort_by(|a, b| {
            a.parse::<f64>()
                .unwrap_or(0.0)
                .total_cmp(&b.parse().unwrap_or(0.0))
        });
        v.dedup();
        v
    };
    let (gains, caps) = (sorted(|k| &k.0), sorted(|k| &k.1));
    let mut h = HeatMap::new(
        "stable_step_map",
        "eSPH: largest stable step over gain × a_max (letter: why the next λ_c failed)",
        ("eSPH gain", gains.clone()),
        ("a_max", caps.clone()),
        "largest stable Δt·c₀/h = λ_c·b [1]",
    );
    h.marks = CODE_LETTER
        .iter()
        .zip(CODE_MEANING)
        .skip(1)
        .map(|(l, m)| (l.to_string(), m.to_string()))
        .chain([("+".to_string(), "stable at every λ_c swept".to_string())])
        .collect();
    for ((gain, cap), mut runs) in cells {
        runs.sort_by(|a, b| a.0.total_cmp(&b.0));
        let stable = runs.iter().rposition(|r| r.1 == 0);
        let value = stable.map_or(f64::NAN, |k| runs[k].0 * runs[k].2);
        let mark = match stable {
            Some(k) if k + 1 == runs.len() => "+".to_string(),
            Some(k) => CODE_LETTER[runs[k + 1].1].to_string(),
            None => CODE_LETTER[runs[0].1].to_string(),
        };
        h.cells.push(HeatCell {
            x: gains.iter().position(|g| *g == gain).unwrap_or(0),
            y: caps.iter().position(|c| *c == cap).unwrap_or(0),
            value,
            mark: Some(mark),
        });
    }
    Ok(h)
}
