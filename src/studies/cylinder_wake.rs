//! Study `cylinder-wake`: 2D flow past a circular cylinder, the Kármán vortex street of SPH
//! and eSPH against Williamson's Strouhal fit and 2D numerical drag and lift.
//!
//! Units `D = U = ρ₀ = 1`, `ν = 1/Re`, time in `D/U`, `c₀ = (c0_over_u)·U`. The box is doubly
//! periodic (`length × width`, blockage `D/width`): a row of cylinders one `width` apart,
//! driven by the velocity-relaxation zone [`Sponge`] at `x ∈ [0, sponge_length)` that also
//! erases the wake before it re-enters; the cylinder centre is `upstream` downstream of the
//! zone's end, on the centre line. The cylinder is concentric rings of fixed wall particles
//! ([`scene::cylinder_channel`]) with the no-slip condition of Adami, Hu & Adams 2012; the
//! fluid starts at `U` everywhere (impulsive start) and a transverse pulse of the sponge's
//! target (`pulse`·U over `pulse_time`) breaks the symmetry.
//!
//! Per case: the force on the cylinder from the particle interactions
//! ([`Simulation::wall_force`](crate::method::Simulation::wall_force)), averaged over bins
//! of `sample_dt` ([`crate::harness::TimeBins`]: this removes the acoustic noise of weak
//! compressibility: the sound crosses a support radius in
//! `h/c₀ ≪ sample_dt`) as `Cd = 2F_x/(ρ₀U²D)`, `Cl = 2F_y/(ρ₀U²D)` (series `forces`); over
//! the window `t ≥ t_settle`: `st` (dominant frequency of `Cl`, Hann window and log-parabola
//! peak fit, [`signal::dominant_frequency`](crate::study::signal::dominant_frequency); NaN
//! when the strongest power in `st_band` lies on its edge, which is no peak) with
//! `st_prominence`; `cd_mean`; `cd_viscous_mean`, the part of it from the viscous term's wall
//! pairs ([`Simulation::wall_viscous_force`](crate::method::Simulation::wall_viscous_force):
//! the skin friction of the no-slip wall), and `cd_viscous_share` its fraction of `cd_mean`
//! (Dennis & Chang 1970 at Re = 40, as quoted second-hand: 0.53 of 1.522, a share of
//! 0.35); the shedding-mode amplitudes `cl_amp` (least-squares sinusoid at the strongest
//! in-band frequency, `st` when there is a peak) and `cd_amp` (at twice it), which leave out
//! the broadband noise that
//! `cl_rms_amp` (√2 × rms, the convention of Qu et al. 2013 for clean signals) includes;
//! `st_periods`, `st_crossings`, `st_ci_half` (the Strouhal numbers `1/P` of the individual
//! shedding periods between upward zero crossings of `Cl` low-passed over a quarter period,
//! their mean and Student-t half-width at `confidence`); `st_rel_err = |st/St_ref − 1|`
//! with `St_ref` Williamson's fit at this Re (`st_reference`), and `st_rel_err_blockage`
//! against `St_ref·(1 + ε)` with the Allen & Vincenti blockage `ε` (`blockage_epsilon`) of
//! the box and the reference drag `cd_reference` (`cd_reference_blockage` is that drag
//! times `(1 + ε)²`). Vorticity: every `vorticity_every` in the window the
//! velocity is interpolated to a grid of `grid_per_d` nodes per D ([`VorticityGrid`]) and
//! the peak `|ω|` across the wake (`|y − y_c| ≤ 2D`) recorded at each of `stations`
//! (distances from the cylinder centre, in D); `omega_peak.x<s>` is its window mean and
//! `omega_decay` the least-squares slope of `ln ω_peak` against `x/D` (per D, negative when
//! the vortices weaken downstream: the diffusion measure), `omega_decay_ci_half` its
//! batch-means half-width at `confidence` and `omega_decay_rel_ci` that over `|omega_decay|`
//! (what a claim compares it with); `wake_void_fraction` is the window
//! mean of `wake_void_fraction`'s share of empty nodes behind the cylinder (the tensile
//! instability's void in the recirculation bubble), `recirculation_length` the distance
//! `L_w/D` from the rear of the cylinder to the end of the window-mean reverse flow on the
//! centre line, and `cl_growth_rate` (with `_lo`, `_hi`) the growth rate of the lift
//! envelope per D/U (negative: the lift dies out). The last grid is drawn as
//! `vorticity_<case>.svg`. Cost and shape: `particle_steps`, `pair_evaluations`, `steps`,
//! `a_mean`, `a_max`, `a_clamped_fraction` (time averages) and the final distribution
//! `a_p50`, `a_p90`, `a_p99`.
//!
//! Entry point: [`CylinderWake`].

use super::free_surface::{percentile, read_reference};
use super::viscous;
use crate::harness::{self, FlowCase, FlowRun, Physics, ResolvedMethod, Schedule, TimeBins, slug};
use crate::math::Vector;
use crate::method::{Density, RunConfig, Sponge};
use crate::report::fmt_sig;
use crate::report::plot::{Axis, ColourMap, Curve, FieldPicture, Figure, Layer};
use crate::scene;
use crate::study::budget::Estimate;
use crate::study::fit::{LinearFit, linear_fit};
use crate::study::signal::{
    crossing_periods, dominant_frequency, mean_interval, moving_average, sinusoid_amplitude,
};
use crate::study::{
    Case, CaseError, CaseOutput, CaseStatus, InputError, Metric, Progress, Series, Study, Summary,
    SummaryInput,
};
use crate::vorticity::VorticityGrid;
use serde::Deserialize;
use std::fmt::Write;

/// The study.
pub struct CylinderWake;

#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
struct Params {
    re: f64,
    n: usize,
    wall_layers: usize,
    c0_over_u: f64,
    length: f64,
    width: f64,
    upstream: f64,
    sponge_length: f64,
    sponge_tau: f64,
    /// The sponge's density relaxation time `τ_ρ` (0: velocity relaxation only).
    sponge_density_tau: f64,
    pulse: f64,
    pulse_time: f64,
    t_end: f64,
    t_settle: f64,
    sample_dt: f64,
    vorticity_every: f64,
    grid_per_d: usize,
    stations: Vec<f64>,
    st_band: [f64; 2],
    cd_reference: f64,
    omega_range: f64,
    /// The SPH method eSPH cases are compared with (same viscous term).
    sph_reference: String,
    max_steps: u64,
    confidence: f64,
}

/// A decoded case.
type Setup = FlowCase<Params>;

/// `D = U = ρ₀ = 1`: `ν = 1/Re`, `c₀ = (c0_over_u)·U`.
fn physics(p: &Params) -> Physics {
    Physics {
        nu: Some(1.0 / p.re),
        c0: p.c0_over_u,
        reference_speed: 1.0,
    }
}

impl Params {
    fn dx(&self) -> f64 {
        1.0 / self.n as f64
    }

    fn centre(&self) -> Vector<2> {
        Vector::<2>::new(self.sponge_length + self.upstream, 0.5 * self.width)
    }
}

fn is_whole(x: f64) -> bool {
    (x - x.round()).abs() < 1e-9
}

fn setup(case: &Case) -> Result<Setup, InputError> {
    let (p, entry): (Params, _) = harness::decode(case)?;
    let bad = |key: &str, msg: String| Err(case.invalid(key, msg));
    if !(p.re > 0.0 && p.re <= 1000.0) {
        return bad("re", format!("{} is outside (0, 1000]", p.re));
    }
    if !(6..=200).contains(&p.n) {
        return bad("n", format!("{} is outside 6..=200 (D/Δx)", p.n));
    }
    if !(p.c0_over_u >= 5.0 && p.c0_over_u <= 100.0) {
        return bad("c0_over_u", format!("{} is outside [5, 100]", p.c0_over_u));
    }
    let method = harness::resolve::<2>(case, &entry, &physics(&p), p.dx())?;
    viscous::check_method(&method)
        .map_err(|m| case.invalid(&format!("methods.{}", method.id), m))?;
    if (p.wall_layers as f64) < method.reach_over_dx() {
        return bad(
            "wall_layers",
            format!(
                "{} rings do not cover the reach a_max h/Δx = {} of `{}`",
                p.wall_layers,
                method.reach_over_dx(),
                method.id
            ),
        );
    }
    for (key, v) in [("length", p.length), ("width", p.width)] {
        if !(v > 0.0 && is_whole(v * p.n as f64)) {
            return bad(
                key,
                format!("{v} must be > 0 and a whole number of spacings D/n"),
            );
        }
    }
    if p.width.is_nan() || p.width < 4.0 {
        return bad(
            "width",
            format!("{} is below 4 D (blockage > 25 %)", p.width),
        );
    }
    let r = 0.5 + method.reach_over_dx() * p.dx();
    if !(p.upstream >= 1.0 && p.upstream + r + p.sponge_length < p.length - 1.0) {
        return bad(
            "upstream",
            format!(
                "{} must be ≥ 1 D and leave ≥ 1 D of wake inside length {}",
                p.upstream, p.length
            ),
        );
    }
    if !(p.sponge_length > 0.0 && p.sponge_tau > 0.0 && p.sponge_tau <= p.sponge_length) {
        return bad(
            "sponge_tau",
            "sponge_length > 0, 0 < sponge_tau ≤ sponge_length (the zone must relax what crosses it)".into(),
        );
    }
    // Forward Euler on ρ̇ = −σ(ρ − ρ₀)/τ_ρ is stable for Δt < 2τ_ρ; the acoustic step is at
    // most 0.25·h/c₀ with h ≤ 4Δx, so τ_ρ ≥ 1/(n·c₀/U) keeps Δt/τ_ρ ≤ 1.
    let tau_rho_min = 1.0 / (p.n as f64 * p.c0_over_u);
    let continuity = matches!(method.method.terms().density, Density::Continuity { .. });
    if p.sponge_density_tau != 0.0 && !continuity {
        return bad(
            "sponge_density_tau",
            format!(
                "{}: `{}` uses summation density, which recomputes ρ from the positions every step; the density relaxation needs continuity density (0 turns it off)",
                p.sponge_density_tau, method.id
            ),
        );
    }
    if p.sponge_density_tau != 0.0 && p.sponge_density_tau < tau_rho_min {
        return bad(
            "sponge_density_tau",
            format!(
                "{} must be 0 (off) or ≥ 1/(n·c0_over_u) = {tau_rho_min:.3e} D/U (stable explicit relaxation)",
                p.sponge_density_tau
            ),
        );
    }
    if !(p.pulse.abs() <= 0.5 && p.pulse_time >= 0.0) {
        return bad("pulse", "|pulse| ≤ 0.5 U, pulse_time ≥ 0".into());
    }
    if !(p.t_settle > 0.0 && p.t_settle < p.t_end && p.sample_dt > 0.0) {
        return bad(
            "t_settle",
            "0 < t_settle < t_end and sample_dt > 0 are required".into(),
        );
    }
    if (p.t_end - p.t_settle) / p.sample_dt < 16.0 {
        return bad(
            "sample_dt",
            "the window t_end − t_settle must hold at least 16 samples".into(),
        );
    }
    if !(p.vorticity_every > 0.0 && (2..=40).contains(&p.grid_per_d)) {
        return bad(
            "grid_per_d",
            "vorticity_every > 0 and grid_per_d in 2..=40 are required".into(),
        );
    }
    let g = p.grid_per_d as f64;
    if !(is_whole(p.length * g) && is_whole(p.width * g)) {
        return bad(
            "grid_per_d",
            format!(
                "the grid spacing D/{} must divide length {} and width {}",
                p.grid_per_d, p.length, p.width
            ),
        );
    }
    if p.stations
        .iter()
        .any(|s| !(*s > 0.5 && p.centre()[0] + s < p.length))
        || p.stations.len() < 2
    {
        return bad(
            "stations",
            "at least two stations, each > 0.5 D behind the centre and inside the box".into(),
        );
    }
    if !(p.cd_reference > 0.0 && p.cd_reference < 10.0) {
        return bad(
            "cd_reference",
            format!("{} is outside (0, 10)", p.cd_reference),
        );
    }
    if !(p.st_band[0] > 0.0 && p.st_band[1] > p.st_band[0]) {
        return bad("st_band", "0 < st_band[0] < st_band[1]".into());
    }
    if !(p.omega_range > 0.0 && p.confidence > 0.5 && p.confidence < 1.0) {
        return bad(
            "omega_range",
            "omega_range > 0, confidence in (0.5, 1)".into(),
        );
    }
    Ok(Setup::new(case, p, method))
}

/// The band within which two `omega_decay` values are "the same": the measure scatters by
/// 12 % between windows of one SPH run (D/Δx = 20, Re = 100: −0.208 over t = 20–40 and
/// −0.234 over 20–60 D/U), so differences below 15 % are not evidence.
const DECAY_SCATTER: f64 = 0.15;

/// `omega_decay` from `(station x/D, mean peak |ω|)` pairs: the least-squares slope of
/// `ln ω` against `x/D` over the stations with a positive mean (None with fewer than two).
fn decay_slope(station_means: impl IntoIterator<Item = (f64, f64)>, level: f64) -> Option<f64> {
    let (xs, ln_w): (Vec<f64>, Vec<f64>) = station_means
        .into_iter()
        .filter(|(_, m)| *m > 0.0)
        .map(|(s, m)| (s, m.ln()))
        .unzip();
    linear_fit(&xs, &ln_w, level).map(|f| f.slope)
}

/// Batches of the window's vorticity snapshots behind [`decay_batch_half_width`].
const DECAY_BATCHES: usize = 4;

/// The uncertainty of `omega_decay` by batch means (Flyvbjerg & Petersen 1989; the standard
/// treatment of a correlated series): the window's snapshots are cut into
/// [`DECAY_BATCHES`] contiguous batches, each batch's decay is the slope of `ln` of its own
/// station means, and the Student-t half-width (at `level`) of the mean of those slopes,
/// `t_{B−1} s/√B`, is returned. Four batches of the quick window's 20 snapshots span about
/// one shedding period each (St ≈ 0.17, one snapshot a D/U), so neighbouring batches are
/// treated as independent; NaN with fewer than two usable batches.
fn decay_batch_half_width(stations: &[f64], peaks: &[Vec<f64>], level: f64) -> f64 {
    let n = peaks.iter().map(Vec::len).min().unwrap_or(0);
    let len = n / DECAY_BATCHES;
    if len == 0 {
        return f64::NAN;
    }
    let slopes: Vec<f64> = (0..DECAY_BATCHES)
        .filter_map(|b| {
            let means = stations.iter().zip(peaks).map(|(s, w)| {
                let batch = &w[b * len..(b + 1) * len];
                (*s, batch.iter().sum::<f64>() / len as f64)
            });
            decay_slope(means, level)
        })
        .collect();
    if slopes.len() < 2 {
        return f64::NAN;
    }
    mean_interval(&slopes, level).1
}

/// Williamson 1988's fit `St = −3.3265/Re + 0.1816 + 1.6e-4 Re` (Phys. Fluids 31:2742),
/// tabulated in `reference/cylinder_strouhal_vs_re_fits.csv`; NaN below the onset Re ≈ 47.
/// The fraction of vorticity-grid nodes in the box `0.5 D ≤ x − x_c ≤ 2.5 D`,
/// `|y − y_c| ≤ 1 D` behind the cylinder (units of D, radius ½: the box starts at the rear
/// surface, and nodes inside the circle, where the cylinder and its wall layers are, are left
/// out) whose fluid number density `Σ_j W V₀` is below ½, i.e. whose velocity the grid leaves
/// empty ([`VorticityGrid`]). At `grid_per_d = 8` the box holds 256 nodes (one node is 0.004);
/// the nearest lies 0.066 D (1.3 Δx at D/Δx = 20) off the surface, where fluid that wets the
/// convex wall fills more than half of a node's support.
fn wake_void_fraction(g: &VorticityGrid, centre: Vector<2>) -> f64 {
    let (mut nodes, mut empty) = (0usize, 0usize);
    for j in 0..g.n[1] {
        for i in 0..g.n[0] {
            let d = g.node(i, j) - centre;
            if (0.5..=2.5).contains(&d[0]) && d[1].abs() <= 1.0 && d.norm() >= 0.5 {
                nodes += 1;
                empty += g.velocity[j * g.n[0] + i][0].is_nan() as usize;
            }
        }
    }
    empty as f64 / nodes.max(1) as f64
}

/// The window-mean streamwise velocity on the wake centre line: per grid column, the sum and
/// count of `u` over the two node rows within one spacing of `y_c` (empty nodes skipped).
#[derive(Default)]
struct CentreLine {
    x: Vec<f64>,
    sum: Vec<f64>,
    count: Vec<usize>,
}

impl CentreLine {
    fn add(&mut self, g: &VorticityGrid, centre: Vector<2>) {
        if self.x.is_empty() {
            self.x = (0..g.n[0]).map(|i| g.node(i, 0)[0]).collect();
            self.sum = vec![0.0; g.n[0]];
            self.count = vec![0; g.n[0]];
        }
        for j in 0..g.n[1] {
            if (g.node(0, j)[1] - centre[1]).abs() >= g.spacing {
                continue;
            }
            for i in 0..g.n[0] {
                let u = g.velocity[j * g.n[0] + i][0];
                if u.is_finite() {
                    self.sum[i] += u;
                    self.count[i] += 1;
                }
            }
        }
    }

    /// The recirculation length `L_w/D` (Wu & Shu 2009's definition): from the rear of the
    /// cylinder (`x_c + D/2`) to where the mean centre-line velocity turns from negative to
    /// positive, interpolated linearly between nodes; 0 when the first node behind the
    /// cylinder already moves downstream, NaN when no grid was sampled or the reverse flow
    /// never ends.
    fn recirculation_length(&self, centre: Vector<2>) -> f64 {
        let rear = centre[0] + 0.5;
        let mut prev: Option<(f64, f64)> = None;
        for i in 0..self.x.len() {
            if self.x[i] <= rear || self.count[i] == 0 {
                continue;
            }
            let u = self.sum[i] / self.count[i] as f64;
            match prev {
                None if u >= 0.0 => return 0.0,
                Some((x0, u0)) if u0 < 0.0 && u >= 0.0 => {
                    return x0 + (self.x[i] - x0) * (-u0 / (u - u0)) - rear;
                }
                _ => {}
            }
            prev = Some((self.x[i], u));
        }
        f64::NAN
    }
}

/// The growth rate of the lift envelope: the least-squares slope (per D/U, with its interval
/// at `confidence`) of `ln` of the rms of `Cl` about its window mean in consecutive segments
/// of one shedding period `1/st` (5 D/U when `st` is not finite), against the segment
/// centres. Negative: the lift decays (a steady wake after the start-up pulse); near zero: a
/// saturated street.
fn lift_growth(cl: &[f64], t0: f64, dt: f64, st: f64, confidence: f64) -> Option<LinearFit> {
    let period = if st.is_finite() && st > 0.0 {
        1.0 / st
    } else {
        5.0
    };
    let len = ((period / dt).round() as usize).max(2);
    let m = cl.iter().sum::<f64>() / cl.len().max(1) as f64;
    let (t, ln_rms): (Vec<f64>, Vec<f64>) = cl
        .chunks_exact(len)
        .enumerate()
        .map(|(k, seg)| {
            let rms = (seg.iter().map(|c| (c - m).powi(2)).sum::<f64>() / len as f64).sqrt();
            (t0 + (k as f64 + 0.5) * len as f64 * dt, rms.ln())
        })
        .unzip();
    linear_fit(&t, &ln_rms, confidence)
}

fn williamson_st(re: f64) -> f64 {
    if re < 47.0 {
        f64::NAN
    } else {
        -3.3265 / re + 0.1816 + 1.6e-4 * re
    }
}

/// The Allen & Vincenti 1944 blockage `ε = ε_s + ε_w` of a cylinder in a channel (or a
/// periodic row) of width `w` (in D): solid blockage `(π²/12)(D/W)²`, wake blockage
/// `(D/4W)·Cd` with the reference drag `cd`. The free-stream speed at the body is `U(1 + ε)`,
/// so frequencies scale by `1 + ε` and forces by `(1 + ε)²`.
fn blockage(w: f64, cd: f64) -> f64 {
    std::f64::consts::PI.powi(2) / 12.0 / (w * w) + cd / (4.0 * w)
}

/// The odd number of samples (spacing `dt`) nearest a quarter period at Strouhal number
/// `st` (1 when `st` is not finite): the low-pass of the crossing count and the lift figure.
fn quarter_period_samples(st: f64, dt: f64) -> usize {
    ((0.25 / (st * dt)).round() as usize).max(1) | 1
}

fn run(case: &Case, s: &Setup, progress: &Progress) -> Result<CaseOutput, CaseError> {
    let (p, label) = (&s.p, case.label.as_str());
    let err = |m: String| CaseError::new(label, m);
    let dx = p.dx();
    let h = s.method.h(dx);
    let centre = p.centre();
    let mut scene = scene::cylinder_channel(
        p.length,
        p.width,
        centre,
        1.0,
        dx,
        h,
        p.wall_layers,
        1.0,
        1.0,
    );
    let sponge = Sponge {
        start: 0.0,
        length: p.sponge_length,
        period: p.length,
        speed: 1.0,
        tau: p.sponge_tau,
        pulse: p.pulse,
        pulse_time: p.pulse_time,
        density_tau: (p.sponge_density_tau > 0.0).then_some(p.sponge_density_tau),
    };
    sponge.check().map_err(err)?;
    scene.sponge = Some(sponge);
    let kernel = s.method.method.terms().density.kernel();
    let kernel = kernel.build::<2>(h).map_err(|e| err(e.to_string()))?;
    let domain = scene.domain;
    let mut run = FlowRun::new(
        label,
        &s.method,
        scene,
        RunConfig::default(),
        p.t_end,
        progress,
    )?
    .max_steps(p.max_steps);
    let nf = run.particles().n_fluid();
    let mut out = CaseOutput::default();
    let mut bins = TimeBins::new(p.sample_dt, 3);
    let mut peaks: Vec<Vec<f64>> = vec![Vec::new(); p.stations.len()];
    let mut voids: Vec<f64> = Vec::new();
    let mut centreline = CentreLine::default();
    let mut grids = Schedule::every(p.vorticity_every, p.t_settle);
    let mut last_grid: Option<(f64, VorticityGrid)> = None;
    let spacing = 1.0 / p.grid_per_d as f64;
    run.advance_to(p.t_end, |step| {
        let t = step.t();
        let force = step.sim.wall_force();
        let friction = step.sim.wall_viscous_force();
        bins.add(t, t - step.t_before, [force[0], force[1], friction[0]]);
        if grids.due(t) {
            let parts = step.particles();
            let g = VorticityGrid::sample(
                &parts.x[..nf],
                &parts.v[..nf],
                dx * dx,
                &kernel,
                &domain,
                spacing,
            );
            for (k, st) in p.stations.iter().enumerate() {
                peaks[k].push(g.column_peak(centre[0] + st, centre[1], 2.0));
            }
            voids.push(wake_void_fraction(&g, centre));
            centreline.add(&g, centre);
            last_grid = Some((t, g));
        }
    })?;
    run.record(&mut out);
    // Cd = 2F_x/(ρ₀U²D), Cl = 2F_y/(ρ₀U²D) with ρ₀ = U = D = 1, and Cd's viscous part.
    let coefficients: Vec<(f64, f64, f64, f64)> = bins
        .samples
        .iter()
        .map(|(t, f)| (*t, 2.0 * f[0], 2.0 * f[1], 2.0 * f[2]))
        .collect();
    let mut series = Series::new("forces", &["t_UD", "Cd", "Cl"]);
    for (t, cd, cl, _) in &coefficients {
        series.push(label, vec![*t, *cd, *cl]);
    }
    let completed = out.status == CaseStatus::Completed;
    let window: Vec<&(f64, f64, f64, f64)> =
        coefficients.iter().filter(|s| s.0 >= p.t_settle).collect();
    let cd: Vec<f64> = window.iter().map(|s| s.1).collect();
    let cl: Vec<f64> = window.iter().map(|s| s.2).collect();
    let cd_viscous: Vec<f64> = window.iter().map(|s| s.3).collect();
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
    let amp = |v: &[f64]| {
        let m = mean(v);
        (2.0 * v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / v.len().max(1) as f64).sqrt()
    };
    let nan_unless = |ok: bool, v: f64| if ok { v } else { f64::NAN };
    let ok = completed && cd.len() >= 16;
    let peak = dominant_frequency(&cl, p.sample_dt, p.st_band[0], p.st_band[1]);
    // St only from a peak inside `st_band`; the mode amplitudes are taken at the strongest
    // in-band frequency either way (a steady wake's is its residual oscillation).
    let strongest = peak.map_or(f64::NAN, |q| q.frequency);
    let st = peak
        .filter(|q| q.interior)
        .map_or(f64::NAN, |q| q.frequency);
    out.metric("st", nan_unless(ok, st));
    out.metric(
        "st_prominence",
        nan_unless(ok, peak.map_or(f64::NAN, |q| q.prominence)),
    );
    // Shedding amplitudes: the lift mode at St, the drag mode at 2 St.
    let cl_amp = sinusoid_amplitude(&cl, p.sample_dt, strongest);
    out.metric("cd_mean", nan_unless(ok, mean(&cd)));
    out.metric("cd_viscous_mean", nan_unless(ok, mean(&cd_viscous)));
    out.metric(
        "cd_viscous_share",
        nan_unless(ok, mean(&cd_viscous) / mean(&cd)),
    );
    out.metric(
        "cd_amp",
        nan_unless(ok, sinusoid_amplitude(&cd, p.sample_dt, 2.0 * strongest)),
    );
    out.metric("cl_mean", nan_unless(ok, mean(&cl)));
    out.metric("cl_amp", nan_unless(ok, cl_amp));
    out.metric("cl_rms_amp", nan_unless(ok, amp(&cl)));
    let t0 = window.first().map_or(0.0, |s| s.0);
    let growth = lift_growth(&cl, t0, p.sample_dt, strongest, p.confidence).filter(|_| ok);
    for (suffix, v) in [
        ("", growth.map_or(f64::NAN, |f| f.slope)),
        ("_lo", growth.map_or(f64::NAN, |f| f.slope_lo)),
        ("_hi", growth.map_or(f64::NAN, |f| f.slope_hi)),
    ] {
        out.metric(format!("cl_growth_rate{suffix}"), v);
    }
    // Crossings of Cl low-passed over a quarter period (keeps sinc(¼) = 90 % of the mode),
    // with a hysteresis of half the smoothed mode's amplitude.
    let smooth = moving_average(&cl, quarter_period_samples(strongest, p.sample_dt));
    let periods = crossing_periods(&smooth, t0, p.sample_dt, 0.45 * cl_amp);
    let st_each: Vec<f64> = periods.iter().map(|t| 1.0 / t).collect();
    let (st_mean, st_half) = mean_interval(&st_each, p.confidence);
    out.metric("st_periods", nan_unless(ok, st_each.len() as f64));
    out.metric("st_crossings", nan_unless(ok, st_mean));
    out.metric("st_ci_half", nan_unless(ok, st_half));
    let st_ref = williamson_st(p.re);
    let eps = blockage(p.width, p.cd_reference);
    out.metric("st_reference", st_ref);
    out.metric("blockage_epsilon", eps);
    out.metric("st_rel_err", nan_unless(ok, (st / st_ref - 1.0).abs()));
    out.metric(
        "st_rel_err_blockage",
        nan_unless(ok, (st / (st_ref * (1.0 + eps)) - 1.0).abs()),
    );
    out.metric(
        "cd_reference_blockage",
        p.cd_reference * (1.0 + eps).powi(2),
    );
    let mut station_means = Vec::new();
    for (k, s) in p.stations.iter().enumerate() {
        let m = if ok && !peaks[k].is_empty() {
            mean(&peaks[k])
        } else {
            f64::NAN
        };
        out.metric(format!("omega_peak.x{s}"), m);
        station_means.push((*s, m));
    }
    let decay = if ok {
        decay_slope(station_means, p.confidence).unwrap_or(f64::NAN)
    } else {
        f64::NAN
    };
    out.metric("omega_decay", decay);
    let decay_half = nan_unless(
        ok,
        decay_batch_half_width(&p.stations, &peaks, p.confidence),
    );
    out.metric("omega_decay_ci_half", decay_half);
    out.metric("omega_decay_rel_ci", decay_half / decay.abs());
    out.metric(
        "wake_void_fraction",
        nan_unless(ok && !voids.is_empty(), mean(&voids)),
    );
    out.metric(
        "recirculation_length",
        nan_unless(ok, centreline.recirculation_length(centre)),
    );
    let parts = run.particles();
    let a: Vec<f64> = parts.a[..nf].to_vec();
    out.metric("a_p50", percentile(&a, 0.5));
    out.metric("a_p90", percentile(&a, 0.9));
    out.metric("a_p99", percentile(&a, 0.99));
    out.metric("gain", s.method.gain());
    out.metric("blockage", 1.0 / p.width);
    out.metric("n_wall", parts.n_wall() as f64);
    out.series.push(series);
    if let Some((t, g)) = last_grid {
        let title = format!(
            "{} · Re {} · D/Δx = {} · W = {} D · ω D/U at t = {t:.1} D/U",
            s.method.id, p.re, p.n, p.width
        );
        let name = format!("vorticity_{}", slug(label));
        out.pictures
            .push(field_picture(&g, centre, p, name, &title));
    }
    Ok(out)
}

/// The vorticity grid as a picture: one cell per node on a diverging scale of ±`omega_range`,
/// the cylinder in grey, the sponge zone outlined.
fn field_picture(
    g: &VorticityGrid,
    centre: Vector<2>,
    p: &Params,
    name: String,
    title: &str,
) -> FieldPicture {
    let values = (0..g.n[1])
        .flat_map(|j| (0..g.n[0]).map(move |i| g.omega_at(i, j)))
        .collect();
    FieldPicture::new(name, title, Axis::linear("x", "D"), Axis::linear("y", "D"))
        .colour_by(
            "ω D/U",
            "1",
            (-p.omega_range, p.omega_range),
            ColourMap::Diverging,
        )
        .with(Layer::Grid {
            origin: (0.0, 0.0),
            spacing: (g.spacing, g.spacing),
            n: (g.n[0], g.n[1]),
            values,
        })
        .with(Layer::Disc {
            label: "cylinder".into(),
            centre: (centre[0], centre[1]),
            radius: 0.5,
        })
        .with(Layer::Zone {
            label: "sponge".into(),
            corners: ((0.0, 0.0), (p.sponge_length, p.width)),
        })
}

impl Study for CylinderWake {
    fn id(&self) -> &'static str {
        "cylinder-wake"
    }

    fn validate(&self, case: &Case) -> Result<(), InputError> {
        setup(case).map(|_| ())
    }

    /// The periodic channel `length × width` at `D/Δx = n` with the cylinder's rings;
    /// steps at the tighter of the acoustic and viscous limits to `t_end`.
    fn estimate(&self, case: &Case) -> Result<Estimate, InputError> {
        let s = setup(case)?;
        let p = &s.p;
        let dx = p.dx();
        let particles = (p.length / dx + 1.0) * (p.width / dx + 1.0);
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
    group: String,
    label: String,
    key: String,
    out: &'a CaseOutput,
}

fn summarise(input: &SummaryInput<'_>) -> Result<Summary, CaseError> {
    let err = |m: String| CaseError::new("summary", m);
    let rows: Vec<Row<'_>> = input
        .cases
        .iter()
        .zip(input.outputs)
        .map(|(c, o)| {
            setup(c).map(|s| Row {
                key: s.key,
                group: c.group.clone(),
                label: c.label.clone(),
                p: s.p,
                method: s.method,
                out: o,
            })
        })
        .collect::<Result<_, _>>()
        .map_err(|e| err(e.to_string()))?;
    let mut s = Summary::default();
    let get = |o: &CaseOutput, m: &str| o.get(m).unwrap_or(f64::NAN);
    let level = rows.first().map_or(0.95, |r| r.p.confidence);
    let pct = (level * 100.0).round();
    let md = &mut s.markdown;
    let first = rows.first().map(|r| r.p.clone());
    if let Some(p) = &first {
        let _ = writeln!(
            md,
            "### Set-up\n\nDoubly periodic box {} D × {} D (blockage D/W = {:.1} %), sponge 0 ≤ x < {} D (τ = {} D/U), cylinder centre {} D behind the sponge; c₀ = {} U; transverse pulse {} U over {} D/U. Measurement window t ≥ {} D/U up to {} D/U, forces averaged over {} D/U bins.\n",
            p.length,
            p.width,
            100.0 / p.width,
            p.sponge_length,
            p.sponge_tau,
            p.upstream,
            p.c0_over_u,
            p.pulse,
            p.pulse_time,
            p.t_settle,
            p.t_end,
            p.sample_dt
        );
    }
    let _ = writeln!(
        md,
        "### Strouhal number, drag and lift\n\nReference: Williamson 1988 fit St(Re) (0.1643 at Re = 100); Liu, Zheng & Sung 1998 (2D): Cd = 1.350, Cl = ±0.339 at Re = 100; Braza et al. 1986: Cd = 1.40, Cl = ±0.75, St = 0.200 at Re = 200. `St` is the spectral peak of Cl; `St (periods)` the mean over shedding periods with its {pct} % interval; `St err` against Williamson, `St err (ε)` against Williamson × (1 + ε) for the box's blockage. Cl amp and Cd amp are the shedding modes (least-squares sinusoids at St and 2 St); `Cl √2·rms` includes the broadband noise. Cost in particle-steps and wall seconds; ā, a_max are time averages, a₉₉ the final 99th percentile.\n"
    );
    let _ = writeln!(
        md,
        "| method | Re | D/Δx | W/D | status | St | St (periods) | St err | St err (ε) | Cd | Cd amp | Cl amp | Cl √2·rms | ω decay /D | particle-steps | wall s | ā | a_max | a₉₉ |\n| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"
    );
    for r in &rows {
        let status = r.out.status.table_cell("t", " D/U");
        let o = r.out;
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {status} | {} | {} ± {} (n = {}) | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            r.key,
            r.p.re,
            r.p.n,
            r.p.width,
            fmt_sig(get(o, "st"), 3),
            fmt_sig(get(o, "st_crossings"), 3),
            fmt_sig(get(o, "st_ci_half"), 2),
            get(o, "st_periods"),
            fmt_sig(get(o, "st_rel_err"), 2),
            fmt_sig(get(o, "st_rel_err_blockage"), 2),
            fmt_sig(get(o, "cd_mean"), 3),
            fmt_sig(get(o, "cd_amp"), 2),
            fmt_sig(get(o, "cl_amp"), 3),
            fmt_sig(get(o, "cl_rms_amp"), 3),
            fmt_sig(get(o, "omega_decay"), 3),
            fmt_sig(get(o, "particle_steps"), 3),
            fmt_sig(get(o, "wall_s"), 3),
            fmt_sig(get(o, "a_mean"), 5),
            fmt_sig(get(o, "a_max"), 4),
            fmt_sig(get(o, "a_p99"), 4),
        );
    }

    // eSPH against SPH at the same Re, resolution and box.
    let _ = writeln!(
        md,
        "\n### eSPH against SPH (same Re, D/Δx and box)\n\nRatios eSPH / SPH-Müller (the same viscosity operator family). A smaller vortex-decay rate |ω decay| means less numerical diffusion of the street (the paper's claim); differences within ±15 % are inside the measure's own scatter between windows of one run.\n\n| eSPH variant | Re | D/Δx | St ratio | Cd ratio | Cl amp ratio | ω decay ratio | cost ratio (wall s) | verdict on diffusion |\n| --- | --- | --- | --- | --- | --- | --- | --- | --- |"
    );
    for r in rows.iter().filter(|r| r.method.esph().is_some()) {
        let Some(base) = rows.iter().find(|b| {
            b.method.id == r.p.sph_reference
                && b.p.re == r.p.re
                && b.p.n == r.p.n
                && b.p.width == r.p.width
        }) else {
            continue;
        };
        let ratio = |m: &str| get(r.out, m) / get(base.out, m);
        let decay = ratio("omega_decay");
        let verdict = if !decay.is_finite() {
            "no verdict (a run did not complete)".to_string()
        } else if decay < 1.0 - DECAY_SCATTER {
            "less diffusive than SPH".to_string()
        } else if decay > 1.0 + DECAY_SCATTER {
            "more diffusive than SPH".to_string()
        } else {
            format!(
                "same as SPH within the measure's scatter (±{:.0} %)",
                100.0 * DECAY_SCATTER
            )
        };
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {verdict} |",
            r.key,
            r.p.re,
            r.p.n,
            fmt_sig(ratio("st"), 3),
            fmt_sig(ratio("cd_mean"), 3),
            fmt_sig(ratio("cl_amp"), 3),
            fmt_sig(decay, 3),
            fmt_sig(ratio("wall_s"), 3),
        );
        s.metrics.push(Metric {
            case: format!("{};vs={}", r.label, r.p.sph_reference),
            name: "omega_decay_ratio".into(),
            value: decay,
        });
    }

    // Figures.
    let mut cl_fig = Figure::new(
        "lift_history",
        "Lift coefficient Cl(t), Re = 100",
        Axis::linear("t", "D/U"),
        Axis::linear("Cl", "1"),
    );
    let mut st_fig = Figure::new(
        "strouhal_vs_resolution",
        "Strouhal number against resolution, Re = 100",
        Axis::linear("D/Δx", "1"),
        Axis::linear("St", "1"),
    );
    let mut decay_fig = Figure::new(
        "vortex_peak_downstream",
        "Peak |ω| across the wake against distance behind the cylinder",
        Axis::linear("x − x_c", "D"),
        Axis::log("peak |ω|", "U/D"),
    );
    let mut cost_fig = Figure::new(
        "st_error_vs_cost",
        "Strouhal error against wall time, Re = 100",
        Axis::log("wall time", "s"),
        Axis::log("|St/St_ref − 1|", "1"),
    );
    let fits = input
        .spec
        .reference_path("williamson_1988")
        .ok_or_else(|| err("reference williamson_1988 missing in the study file".into()))
        .and_then(|path| read_reference(&path, &["Re", "St_williamson1988"]).map_err(err))?;
    let st100 = fits
        .iter()
        .find(|r| r[0] == 100.0)
        .map_or(f64::NAN, |r| r[1]);
    let ns: Vec<f64> = rows.iter().map(|r| r.p.n as f64).collect();
    let (n_lo, n_hi) = (
        ns.iter().copied().fold(f64::INFINITY, f64::min),
        ns.iter().copied().fold(0.0, f64::max),
    );
    if n_hi > n_lo {
        st_fig.push(Curve::reference(
            "Williamson 1988 fit (0.1643)",
            vec![(n_lo, st100), (n_hi, st100)],
        ));
        if let Some(p) = &first {
            let st_eps = st100 * (1.0 + blockage(p.width, p.cd_reference));
            st_fig.push(Curve::reference(
                format!(
                    "Williamson × (1 + ε), blockage {:.0} % ({})",
                    100.0 / p.width,
                    fmt_sig(st_eps, 4)
                ),
                vec![(n_lo, st_eps), (n_hi, st_eps)],
            ));
        }
    }
    let mut keys: Vec<&str> = rows.iter().map(|r| r.key.as_str()).collect();
    keys.sort_unstable();
    keys.dedup();
    let mut no_peak = Vec::new();
    for key in &keys {
        let sel: Vec<&Row<'_>> = rows
            .iter()
            .filter(|r| r.key == *key && r.p.re == 100.0 && r.group != "blockage")
            .collect();
        let pts: Vec<(f64, f64)> = sel
            .iter()
            .map(|r| (r.p.n as f64, get(r.out, "st")))
            .filter(|p| p.1.is_finite())
            .collect();
        no_peak.extend(
            sel.iter()
                .filter(|r| !get(r.out, "st").is_finite())
                .map(|r| format!("{key} D/Δx = {}", r.p.n)),
        );
        if !pts.is_empty() {
            st_fig.push(Curve::points(*key, pts));
        }
        let cost: Vec<(f64, f64)> = rows
            .iter()
            .filter(|r| r.key == *key && r.p.re == 100.0)
            .map(|r| (get(r.out, "wall_s"), get(r.out, "st_rel_err")))
            .filter(|p| p.0 > 0.0 && p.1 > 0.0)
            .collect();
        if !cost.is_empty() {
            cost_fig.push(Curve::points(*key, cost));
        }
    }
    if !no_peak.is_empty() {
        st_fig.push(Curve::not_plotted(
            "no shedding peak inside st_band (or the run did not complete)",
            &no_peak,
        ));
    }
    let n_show = rows
        .iter()
        .filter(|r| r.p.re == 100.0)
        .map(|r| r.p.n)
        .max()
        .unwrap_or(0);
    for r in rows
        .iter()
        .filter(|r| r.p.re == 100.0 && r.group != "blockage")
    {
        let tag = format!("{} D/Δx={}", r.key, r.p.n);
        if r.p.n == n_show {
            let pts: Vec<(f64, f64)> = r
                .out
                .series
                .iter()
                .find(|s| s.name == "forces")
                .map(|s| s.rows.iter().map(|(_, v)| (v[0], v[2])).collect())
                .unwrap_or_default();
            // The same low-pass as the crossing count: a quarter period at the measured St.
            let w = quarter_period_samples(get(r.out, "st"), r.p.sample_dt);
            let cl: Vec<f64> = pts.iter().map(|q| q.1).collect();
            let smooth = moving_average(&cl, w)
                .into_iter()
                .zip(&pts)
                .map(|(c, q)| (q.0, c))
                .collect();
            cl_fig.push(Curve::line(tag.clone(), pts));
            cl_fig.push(Curve::line(
                format!("{tag}, running mean over a quarter period"),
                smooth,
            ));
        }
        let pts: Vec<(f64, f64)> =
            r.p.stations
                .iter()
                .map(|st| (*st, get(r.out, &format!("omega_peak.x{st}"))))
                .filter(|p| p.1 > 0.0)
                .collect();
        if !pts.is_empty() {
            decay_fig.push(Curve::line(tag, pts));
        }
    }
    s.figures = vec![cl_fig, st_fig, decay_fig, cost_fig];

    // Vorticity pictures, SPH and eSPH side by side per Re and resolution.
    let _ = writeln!(
        md,
        "\n### Vorticity at the end of each run\n\nInterpolated to the grid (Shepard), ω = ∂v/∂x − ∂u/∂y; the same colour scale in every picture.\n"
    );
    let mut shown = Vec::new();
    for r in &rows {
        if shown.contains(&(r.p.re.to_bits(), r.p.n, r.p.width.to_bits())) {
            continue;
        }
        shown.push((r.p.re.to_bits(), r.p.n, r.p.width.to_bits()));
        let same: Vec<&Row<'_>> = rows
            .iter()
            .filter(|q| q.p.re == r.p.re && q.p.n == r.p.n && q.p.width == r.p.width)
            .collect();
        let _ = writeln!(
            md,
            "Re = {}, D/Δx = {}, W = {} D:\n",
            r.p.re, r.p.n, r.p.width
        );
        let _ = writeln!(
            md,
            "| {} |\n|{}",
            same.iter()
                .map(|q| q.key.as_str())
                .collect::<Vec<_>>()
                .join(" | "),
            " --- |".repeat(same.len())
        );
        let cells: Vec<String> = same
            .iter()
            .map(|q| {
                let name = format!("vorticity_{}.svg", slug(&q.label));
                if q.out.pictures.iter().any(|f| f.svg_file() == name) {
                    format!("![{name}]({name})")
                } else {
                    "(no snapshot: the run ended before the window)".into()
                }
            })
            .collect();
        let _ = writeln!(md, "| {} |\n", cells.join(" | "));
    }
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn williamson_fit_matches_the_reference_table() {
        assert!((williamson_st(100.0) - 0.1643).abs() < 1e-4);
        assert!((williamson_st(150.0) - 0.1834).abs() < 1e-4);
        assert!(williamson_st(40.0).is_nan());
    }

    /// Allen & Vincenti at W = 10 D with Liu's Cd = 1.35: ε = 0.0082 + 0.0338.
    #[test]
    fn blockage_at_ten_percent() {
        let e = blockage(10.0, 1.35);
        assert!((e - 0.0420).abs() < 1e-4, "{e}");
        assert!((1.35 * (1.0 + e).powi(2) - 1.466).abs() < 1e-3);
    }

    /// A void of 2 × 3 nodes behind the cylinder, one empty node outside the box and one
    /// inside the circle: 6 of the box's 256 nodes (D/8 grid) are empty.
    #[test]
    fn void_fraction_counts_empty_nodes_in_the_box_only() {
        let (spacing, n) = (0.125, [64, 40]);
        let mut g = VorticityGrid {
            spacing,
            n,
            lo: Vector::<2>::zeros(),
            velocity: vec![Vector::<2>::zeros(); n[0] * n[1]],
            omega: vec![0.0; n[0] * n[1]],
        };
        let centre = Vector::<2>::new(4.0, 2.5);
        let mut clear = |x: f64, y: f64| {
            let (i, j) = ((x / spacing) as usize, (y / spacing) as usize);
            g.velocity[j * n[0] + i] = Vector::<2>::repeat(f64::NAN);
        };
        for (dx, dy) in [
            (1.0, 0.0),
            (1.125, 0.0),
            (1.0, 0.125),
            (1.125, 0.125),
            (1.0, -0.125),
        ] {
            clear(centre[0] + dx + 0.01, centre[1] + dy + 0.01);
        }
        clear(centre[0] + 2.0 + 0.01, centre[1] - 0.25 + 0.01);
        clear(centre[0] + 3.0 + 0.01, centre[1] + 0.01);
        clear(centre[0] + 0.01, centre[1] + 0.01);
        let f = wake_void_fraction(&g, centre);
        assert!((f - 6.0 / 256.0).abs() < 1e-12, "{f}");
    }

    /// A lift decaying as e^{−0.05 t} has growth rate −0.05; the mean centre line of a wake
    /// with reverse flow to 2 D behind the rear gives L_w/D = 2.
    #[test]
    fn lift_growth_and_recirculation_length_of_known_fields() {
        let dt = 0.1;
        let cl: Vec<f64> = (0..600)
            .map(|k| {
                let t = k as f64 * dt;
                0.3 * (-0.05 * t).exp() * (std::f64::consts::TAU * 0.2 * t).sin()
            })
            .collect();
        let f = lift_growth(&cl, 0.0, dt, 0.2, 0.95).unwrap();
        assert!((f.slope + 0.05).abs() < 2e-3, "{f:?}");
        assert!(f.slope_hi < 0.0);
        let (spacing, n) = (0.125, [64, 40]);
        let centre = Vector::<2>::new(4.0, 2.5);
        let mut g = VorticityGrid {
            spacing,
            n,
            lo: Vector::<2>::zeros(),
            velocity: vec![Vector::<2>::zeros(); n[0] * n[1]],
            omega: vec![0.0; n[0] * n[1]],
        };
        for j in 0..n[1] {
            for i in 0..n[0] {
                let x = g.node(i, j)[0] - centre[0];
                g.velocity[j * n[0] + i] = Vector::<2>::new(x - 2.5, 0.0);
            }
        }
        let mut line = CentreLine::default();
        line.add(&g, centre);
        assert!((line.recirculation_length(centre) - 2.0).abs() < 1e-12);
    }
}
