//! Study `colliding-columns`: two equal water columns at the two ends of a tank collapse
//! toward each other and collide — the "colliding water after dam breaking" of the eSPH
//! slides, which claim more detailed, less damped motion for eSPH.
//!
//! Scene: columns `column.width × column.height` against both end walls of a tank
//! `tank.length` long, mirror images of each other about the tank's centre (the right column
//! is the left one's lattice mirrored exactly), Adami 2012 walls with the study's `wall`
//! condition, an inviscid fluid with `c₀ = mach_factor·sqrt(2gh₀)`, `h₀ = column.height`; the
//! methods are entries of `studies/methods.toml`. Wall pressure probes
//! (`[parameters.pressure]`, one on each end wall by default: their series must mirror each
//! other). With `jitter > 0` the left column starts displaced by up to `jitter·Δx`, seeded
//! by the case's `replica`, before it is mirrored: the `best_*` groups' replicas.
//!
//! Metrics per case: `symmetry_error_mean_dx` and `symmetry_error_max_dx` over time (the mean
//! distance from each particle's mirror image to the nearest particle, in `Δx`: exact
//! symmetry is 0; it grows with numerical noise), `front_speed_over_ritter` (the left front's
//! speed, fitted by least squares while it is between `front_fit_from` and `front_fit_to`
//! column widths from its wall, over Ritter's dry-bed value `2·sqrt(g h₀)`), and, for n² = 2,
//! `front_speed_over_martin_moyce` (over the slope of Martin & Moyce's Table 2 in the same
//! window: until the fronts meet, each half is their dam break) and
//! `front_speed_rel_err_martin_moyce` (its distance from 1), `jet_peak_over_h0`
//! (the highest particle with neighbours in the central strip `|x − L/2| < 2Δx`),
//! `droplets_max` and `droplets_end` (connected components of fewer than
//! `front.min_neighbours + 1` particles), `energy_loss_frac`, the harness's standard
//! diagnostics ([`crate::harness::RunStats`]: `compression_mean_max`, the a-statistics, cost)
//! and the probes' `p_peak.<probe>`, `p_peak_t.<probe>`, `impact_t.<probe>`.

use super::free_surface::{
    self, Neighbourhood, Setup, energies, pressure_summary, read_reference, snapshot_picture,
    wall_positions,
};
use crate::harness::{FlowRun, Schedule, ensemble, slug};
use crate::math::Vector;
use crate::particles::{Kind, Particles};
use crate::report::plot::{Axis, Curve, FieldPicture, Figure};
use crate::study::budget::Estimate;
use crate::study::{
    Case, CaseError, CaseOutput, InputError, Progress, Series, Study, Summary, SummaryInput,
};
use serde::Deserialize;
use std::fmt::Write;

/// The study.
pub struct CollidingColumns;

/// The study's own parameters (the shared ones are [`Setup`]).
#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
struct Params {
    /// End time in units of `sqrt(h₀/g)`.
    t_end: f64,
    /// Output spacing in units of `sqrt(h₀/g)`.
    sample_dt: f64,
    /// Window of the front-speed fit, in column widths from the wall.
    front_fit_from: f64,
    front_fit_to: f64,
    /// Snapshot times in units of `sqrt(h₀/g)`.
    snapshots: Vec<f64>,
    /// Initial disorder of the left column before it is mirrored (the two stay mirror
    /// images): each fluid coordinate displaced uniformly in `[−jitter, jitter]·Δx`, seeded
    /// by the case's `replica` (a fresh pair of columns per replica, the same for every
    /// method).
    jitter: f64,
}

/// Seed of the initial disorder of replica `r`: [`JITTER_SEED`]` + r`.
const JITTER_SEED: u64 = 0xc011_0000;

/// The time unit `sqrt(h₀/g)`.
fn time_unit(s: &Setup) -> f64 {
    (s.column.height / s.g).sqrt()
}

type Decoded = free_surface::Decoded<Params>;

fn decode(case: &Case) -> Result<Decoded, InputError> {
    let d: Decoded = free_surface::decode(case, |p: &Params| {
        vec![("t_end", p.t_end), ("sample_dt", p.sample_dt)]
    })?;
    let (p, s) = (&d.p, &d.setup);
    let bad = |key: &str, msg: String| case.invalid(key, msg);
    if s.tank.length < 3.0 * s.column.width {
        return Err(bad(
            "tank.length",
            format!(
                "must be at least three column widths ({}), got {}",
                3.0 * s.column.width,
                s.tank.length
            ),
        ));
    }
    if !(p.front_fit_from >= 1.0
        && p.front_fit_to > p.front_fit_from
        && p.front_fit_to * s.column.width < 0.5 * s.tank.length)
    {
        return Err(bad(
            "front_fit_to",
            "the fit window must satisfy 1 ≤ from < to and end before the tank centre".into(),
        ));
    }
    if !(0.0..=0.3).contains(&p.jitter) {
        return Err(bad(
            "jitter",
            format!("must be in [0, 0.3] (Δx), got {}", p.jitter),
        ));
    }
    Ok(d)
}

/// The two-column scene: a dam-break tank with the column, displaced by `jitter` (amplitude,
/// seed) if given, mirrored to the far end.
fn scene(s: &Setup, h: f64, jitter: Option<(f64, u64)>) -> crate::scene::Scene<2> {
    let mut scene = s.scene(h);
    let nf = scene.particles.n_fluid();
    if let Some((amplitude, seed)) = jitter {
        crate::scene::jitter(&mut scene.particles.x[..nf], amplitude, seed);
    }
    for i in 0..nf {
        let x = scene.particles.x[i];
        let (m, rho) = (scene.particles.m[i], scene.particles.rho[i]);
        scene.particles.push(
            Kind::Fluid,
            Vector::<2>::new(s.tank.length - x[0], x[1]),
            Vector::<2>::zeros(),
            m,
            rho,
        );
    }
    scene
}

/// Mean and max over particles of the distance from each mirror image to the nearest
/// particle, in `Δx` (capped at the search radius `2Δx`).
fn symmetry_error(x: &[Vector<2>], length: f64, dx: f64) -> (f64, f64) {
    let radius = 2.0 * dx;
    let mirrored: Vec<Vector<2>> = x
        .iter()
        .map(|q| Vector::<2>::new(length - q[0], q[1]))
        .collect();
    let all: Vec<Vector<2>> = x.iter().chain(&mirrored).copied().collect();
    let joint = Neighbourhood::new(&all, radius);
    let n = x.len();
    let (mut sum, mut max) = (0.0, 0.0_f64);
    for k in 0..n {
        let image = n + k;
        let d = joint
            .neighbours(image)
            .filter(|&j| j < n)
            .map(|j| (all[j] - all[image]).norm())
            .fold(radius, f64::min);
        sum += d / dx;
        max = max.max(d / dx);
    }
    (sum / n as f64, max)
}

fn run_case(d: &Decoded, case: &Case, progress: &Progress) -> Result<CaseOutput, CaseError> {
    let (p, s, label) = (&d.p, &d.setup, case.label.as_str());
    let err = |m: String| CaseError::new(label, m);
    let dx = s.dx();
    let unit = time_unit(s);
    let jitter = if p.jitter > 0.0 {
        let r = ensemble::replica_of(&case.params).map_err(err)?;
        Some((p.jitter * dx, JITTER_SEED + r))
    } else {
        None
    };
    let mut scene = scene(s, d.method.h(dx), jitter);
    let mut probes = s.probes(&mut scene);
    let mut run = FlowRun::new(
        label,
        &d.method,
        scene,
        s.run_config(),
        p.t_end * unit,
        progress,
    )?;
    let n_fluid = run.particles().n_fluid();
    let (ke0, pe0) = energies(run.particles(), s.g);
    let mut out = CaseOutput::default();
    let mut history = Series::new(
        "history",
        &[
            "t [sqrt(h0/g)]",
            "symmetry_mean [dx]",
            "jet_height [h0]",
            "droplets [1]",
            "left_front [a]",
        ],
    );
    let mut fit_points = Vec::new();
    let (mut sym_mean_max, mut sym_max, mut jet_peak, mut droplets_max, mut droplets_end) =
        (0.0_f64, 0.0_f64, 0.0_f64, 0usize, 0usize);
    // A replica is a statistical draw of its configuration: its metrics, not its pictures.
    let snapshot_times: Vec<f64> = if ensemble::is_replica(&case.params) {
        Vec::new()
    } else {
        p.snapshots.iter().map(|s| s * unit).collect()
    };
    let mut snapshots = Schedule::at(&snapshot_times);
    let mut sampling = Schedule::every(p.sample_dt * unit, p.sample_dt * unit);
    let mut observe = |parts: &Particles<2>, t: f64| {
        let x = &parts.x[..n_fluid];
        let (sm, sx) = symmetry_error(x, s.tank.length, dx);
        let hood = Neighbourhood::new(x, s.front.radius_over_dx * dx);
        let counts = hood.counts();
        let solid: Vec<usize> = (0..n_fluid)
            .filter(|&i| counts[i] >= s.front.min_neighbours)
            .collect();
        let centre = 0.5 * s.tank.length;
        let jet = solid
            .iter()
            .filter(|&&i| (x[i][0] - centre).abs() < 2.0 * dx)
            .map(|&i| x[i][1] + 0.5 * dx)
            .fold(0.0, f64::max);
        let left_front = solid
            .iter()
            .filter(|&&i| x[i][0] < centre)
            .map(|&i| x[i][0] + 0.5 * dx)
            .fold(0.0, f64::max);
        let droplets = hood
            .component_sizes()
            .iter()
            .filter(|&&size| size <= s.front.min_neighbours)
            .count();
        sym_mean_max = sym_mean_max.max(sm);
        sym_max = sym_max.max(sx);
        jet_peak = jet_peak.max(jet);
        droplets_max = droplets_max.max(droplets);
        droplets_end = droplets;
        let zf = left_front / s.column.width;
        if zf >= p.front_fit_from && zf <= p.front_fit_to {
            fit_points.push((t, left_front));
        }
        history.push(
            label,
            vec![t / unit, sm, jet / s.column.height, droplets as f64, zf],
        );
    };
    observe(run.particles(), 0.0);
    run.advance_to(p.t_end * unit, |step| {
        probes.add(step);
        let (t, parts) = (step.t(), step.particles());
        if sampling.due(t) {
            observe(parts, t);
        }
        while snapshots.due(t) {
            let picture = snapshot(parts, d, label, t / unit);
            if s.surface.enabled {
                let (name, title) = (&picture.name, format!("surface · {}", picture.title));
                let x = &parts.x[..parts.n_fluid()];
                let surface = s.surface.picture(format!("surface_{name}"), x, dx, &title);
                out.pictures.push(surface);
            }
            out.pictures.push(picture);
        }
    })?;
    run.record(&mut out);
    probes.record(label, s.impact(), &mut out);
    let speed = slope(&fit_points);
    let ritter = 2.0 * (s.g * s.column.height).sqrt();
    let (ke, pe) = energies(run.particles(), s.g);
    out.metric("symmetry_error_mean_dx", sym_mean_max);
    out.metric("symmetry_error_max_dx", sym_max);
    out.metric("front_speed_over_ritter", speed / ritter);
    if (s.column.height / s.column.width - 2.0).abs() < 1e-9 {
        // Before the fronts meet each half is Martin & Moyce's n² = 2 dam break: their
        // Table 2 front over the same window of Z, in the same units.
        let table = read_reference(
            &case
                .reference_dir
                .join("dambreak_martin_moyce1952_n2_2_front_table2.csv"),
            &["T", "Z"],
        )
        .map_err(err)?;
        let window: Vec<(f64, f64)> = table
            .iter()
            .filter(|r| r[1] >= p.front_fit_from && r[1] <= p.front_fit_to)
            .map(|r| (r[0], r[1]))
            .collect();
        // dz/dt = dZ/dT · sqrt(g h₀) for n² = 2, so dZ/dT / 2 is the speed over Ritter's.
        let mm = slope(&window) / 2.0;
        out.metric("martin_moyce_front_speed_over_ritter", mm);
        out.metric("front_speed_over_martin_moyce", speed / ritter / mm);
        out.metric(
            "front_speed_rel_err_martin_moyce",
            (speed / ritter / mm - 1.0).abs(),
        );
    }
    out.metric("front_fit_points", fit_points.len() as f64);
    out.metric("jet_peak_over_h0", jet_peak / s.column.height);
    out.metric("droplets_max", droplets_max as f64);
    out.metric("droplets_end", droplets_end as f64);
    out.metric("energy_loss_frac", (ke0 + pe0 - ke - pe) / (pe0 - pe));
    out.series.push(history);
    Ok(out)
}

/// Least-squares slope of `(t, x)` points; NaN with fewer than 3.
fn slope(points: &[(f64, f64)]) -> f64 {
    if points.len() < 3 {
        return f64::NAN;
    }
    let n = points.len() as f64;
    let (mt, mx) = (
        points.iter().map(|p| p.0).sum::<f64>() / n,
        points.iter().map(|p| p.1).sum::<f64>() / n,
    );
    let num: f64 = points.iter().map(|p| (p.0 - mt) * (p.1 - mx)).sum();
    let den: f64 = points.iter().map(|p| (p.0 - mt).powi(2)).sum();
    num / den
}

fn snapshot(parts: &Particles<2>, d: &Decoded, label: &str, t: f64) -> FieldPicture {
    let s = &d.setup;
    let nf = parts.n_fluid();
    let walls = wall_positions(parts);
    let v_ref = (2.0 * s.g * s.column.height).sqrt();
    let speed: Vec<f64> = parts.v[..nf].iter().map(|v| v.norm() / v_ref).collect();
    let name = format!("snapshot_{}_t{t:.2}", slug(label));
    let title = format!(
        "{} · h0/Δx = {} · t = {t:.2} sqrt(h0/g)",
        d.key, s.resolution
    );
    let (x, what) = (&parts.x[..nf], "|v|/sqrt(2gh0)");
    snapshot_picture(name, x, &speed, &walls, (0.0, 1.0), s.dx(), &title, what)
}

impl Study for CollidingColumns {
    fn id(&self) -> &'static str {
        "colliding-columns"
    }

    fn validate(&self, case: &Case) -> Result<(), InputError> {
        decode(case).map(|_| ())
    }

    fn estimate(&self, case: &Case) -> Result<Estimate, InputError> {
        let d = decode(case)?;
        let s = &d.setup;
        Ok(s.estimate(2.0, &d.method, d.p.t_end * time_unit(s)))
    }

    fn run_case(&self, case: &Case, progress: &Progress) -> Result<CaseOutput, CaseError> {
        let d = decode(case).map_err(|e| CaseError::new(&case.label, e.to_string()))?;
        run_case(&d, case, progress)
    }

    fn summarise(&self, input: &SummaryInput<'_>) -> Result<Summary, CaseError> {
        let err = |m: String| CaseError::new("summary", m);
        let ritter = read_reference(
            &input
                .spec
                .reference_dir
                .join("ritter_dry_bed_dambreak_similarity.csv"),
            &["xi", "h_over_h0"],
        )
        .map_err(err)?;
        let front_speed_xi = ritter
            .iter()
            .filter(|r| r[1] == 0.0)
            .map(|r| r[0])
            .fold(f64::INFINITY, f64::min);
        let mut jet = Figure::new(
            "jet_height",
            "Central jet height",
            Axis::linear("t", "sqrt(h0/g)"),
            Axis::linear("jet height", "h0"),
        );
        let mut drops = Figure::new(
            "droplets",
            "Detached droplets",
            Axis::linear("t", "sqrt(h0/g)"),
            Axis::linear("droplets", "1"),
        );
        let mut sym = Figure::new(
            "symmetry_error",
            "Mirror-symmetry error (noise)",
            Axis::linear("t", "sqrt(h0/g)"),
            Axis::linear("mean distance of mirror images", "Δx"),
        );
        let mut md = String::new();
        let _ = writeln!(
            md,
            "Ritter's dry-bed front moves at ξ = x/(t·sqrt(g h₀)) = {front_speed_xi} (first dry point of `ritter_dry_bed_dambreak_similarity.csv`), i.e. 2·sqrt(g h₀); real fronts are slower.\n\n| case | status | front speed / Ritter | / Martin & Moyce | jet peak / h₀ | droplets (max) | droplets (end) | symmetry error mean [Δx] | max [Δx] | energy lost | bulk compression | mean a (max) | max a | wall s |\n| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"
        );
        let decoded: Vec<Decoded> = input
            .cases
            .iter()
            .map(decode)
            .collect::<Result<_, _>>()
            .map_err(|e| err(e.to_string()))?;
        for ((case, out), d) in input.cases.iter().zip(input.outputs).zip(&decoded) {
            let s = &d.setup;
            let g = |k: &str| out.get(k).unwrap_or(f64::NAN);
            let status = out
                .status
                .table_cell_scaled("t", 1.0 / time_unit(s), " sqrt(h0/g)");
            let _ = writeln!(
                md,
                "| `{}` | {status} | {:.3} | {:.3} | {:.3} | {} | {} | {:.3} | {:.2} | {:.3} | {:.4} | {:.4} | {:.3} | {:.1} |",
                case.label,
                g("front_speed_over_ritter"),
                g("front_speed_over_martin_moyce"),
                g("jet_peak_over_h0"),
                g("droplets_max"),
                g("droplets_end"),
                g("symmetry_error_mean_dx"),
                g("symmetry_error_max_dx"),
                g("energy_loss_frac"),
                g("compression_mean_max"),
                g("a_mean_max"),
                g("a_max"),
                g("wall_s")
            );
            // Replicas are statistical draws: the table lists them, the figures do not.
            if ensemble::is_replica(&case.params) {
                continue;
            }
            let rows: Vec<&Vec<f64>> = out
                .series
                .iter()
                .filter(|s| s.name == "history")
                .flat_map(|s| s.rows.iter().map(|r| &r.1))
                .collect();
            let name = format!("{} h0/Δx={}", d.key, s.resolution);
            jet.push(Curve::line(
                name.clone(),
                rows.iter().map(|r| (r[0], r[2])).collect(),
            ));
            drops.push(Curve::line(
                name.clone(),
                rows.iter().map(|r| (r[0], r[3])).collect(),
            ));
            sym.push(Curve::line(
                name,
                rows.iter().map(|r| (r[0], r[1])).collect(),
            ));
        }
        md.push('\n');
        let mut figures = vec![jet, drops, sym];
        figures.extend(pressure_summary(input, &decoded, &mut md)?);
        for out in input.outputs {
            for picture in &out.pictures {
                let _ = writeln!(md, "![{}]({})\n", picture.title, picture.svg_file());
            }
        }
        Ok(Summary {
            figures,
            markdown: md,
            ..Summary::default()
        })
    }
}
