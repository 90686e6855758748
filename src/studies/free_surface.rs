//! Free-surface measurements shared by the dam-break and colliding-column studies: surge
//! fronts robust to stray droplets, column heights, droplet counts, reference tables, and
//! particle snapshots as SVG.
//!
//! - Front: the furthest fluid particle that has at least `min_neighbours` other fluid
//!   particles within `radius` (a droplet has few), and the 99.5th percentile of the
//!   positions; both are reported. A particle centre sits `Δx/2` inside the fluid it
//!   represents, so the front (and height) add `Δx/2`.
//! - Droplets: connected components (linked within `radius`) of fewer than
//!   `min_neighbours + 1` particles.
//!
//! - Physics: the fluid is inviscid, `c₀ = mach_factor·sqrt(2gH)` from the column height
//!   ([`Setup::physics`]); the methods are entries of `studies/methods.toml` whose EOS takes
//!   that sound speed.
//!
//! - Wall pressure: [`PressureOptions`] (`[parameters.pressure]`) places the probes of
//!   [`crate::harness::probes`] and gives their filter and impact threshold in the scaling of
//!   published dam-break pressures, `t·sqrt(g/H)` and `p/(ρ₀gH)`; [`pressure_summary`] tables
//!   and draws them, with measured data where a probe names it.
//!
//! - Surfaces: with `surface.enabled` (the `--surface` flag of `esph run`), every snapshot
//!   also gets the reconstructed free surface ([`SurfaceOptions::picture`]): the isotropic colour
//!   field of [`crate::surface`], smoothed by mean-curvature flow, contoured by marching
//!   squares and drawn over the particles.
//!
//! - Set-up: [`Setup`] (column, tank, resolution, walls, physics, fronts, surfaces, probes),
//!   decoded beside each study's own parameters with the checks every free-surface case needs
//!   ([`decode`]).
//!
//! - Pressure noise: [`pressure_noise`], the particle-scale deviation of the pressure from
//!   its neighbours' mean.
//!
//! Entry points: [`Neighbourhood`], [`percentile`], [`pressure_noise`], [`read_reference`],
//! [`snapshot_picture`], [`interpolate`], [`energies`], [`SurfaceOptions`], [`Setup`], [`decode`],
//! [`check_lattice`], [`check_wall_layers`], [`PressureOptions`], [`pressure_summary`],
//! [`wall_positions`].

use crate::harness::{self, Physics, PressureProbe, ResolvedMethod, WallPressure};
use crate::math::Vector;
use crate::method::{RunConfig, WallCondition};
use crate::particles::Particles;
use crate::report::fmt_sig;
use crate::report::plot::{Axis, ColourMap, Curve, FieldPicture, Figure, Layer};
use crate::scene::Scene;
use crate::study::budget::{Estimate, walled_box_2d};
use crate::study::{Case, CaseError, InputError, SummaryInput};
use crate::surface::marching_squares::contours;
use crate::surface::mean_curvature::smooth;
use crate::surface::{SurfaceKernel, colour_field};
use plotters::style::RGBColor;
use serde::Deserialize;
use serde::de::DeserializeOwned;
use std::collections::HashMap;
use std::path::Path;
use toml::Table;

/// Fluid particles binned in cells of size `radius` for fixed-radius counts (2D).
pub struct Neighbourhood<'a> {
    x: &'a [Vector<2>],
    radius: f64,
    cells: HashMap<(i64, i64), Vec<usize>>,
}

impl<'a> Neighbourhood<'a> {
    /// Bins `x`.
    pub fn new(x: &'a [Vector<2>], radius: f64) -> Self {
        let mut cells: HashMap<(i64, i64), Vec<usize>> = HashMap::new();
        for (i, p) in x.iter().enumerate() {
            cells.entry(Self::cell(p, radius)).or_default().push(i);
        }
        Self { x, radius, cells }
    }

    fn cell(p: &Vector<2>, r: f64) -> (i64, i64) {
        ((p[0] / r).floor() as i64, (p[1] / r).floor() as i64)
    }

    /// Indices of the other particles within `radius` of particle `i`.
    pub fn neighbours(&self, i: usize) -> impl Iterator<Item = usize> + '_ {
        let (cx, cy) = Self::cell(&self.x[i], self.radius);
        let r2 = self.radius * self.radius;
        (-1..=1)
            .flat_map(move |dx| (-1..=1).map(move |dy| (cx + dx, cy + dy)))
            .filter_map(|c| self.cells.get(&c))
            .flatten()
            .copied()
            .filter(move |&j| j != i && (self.x[j] - self.x[i]).norm_squared() < r2)
    }

    /// Number of other particles within `radius` of each particle.
    pub fn counts(&self) -> Vec<usize> {
        (0..self.x.len())
            .map(|i| self.neighbours(i).count())
            .collect()
    }

    /// Connected components (particles linked within `radius`), as sizes, largest first.
    pub fn component_sizes(&self) -> Vec<usize> {
        let n = self.x.len();
        let mut seen = vec![false; n];
        let mut sizes = Vec::new();
        let mut stack = Vec::new();
        for start in 0..n {
            if seen[start] {
                continue;
            }
            seen[start] = true;
            stack.push(start);
            let mut size = 0;
            while let Some(i) = stack.pop() {
                size += 1;
                for j in self.neighbours(i) {
                    if !seen[j] {
                        seen[j] = true;
                        stack.push(j);
                    }
                }
            }
            sizes.push(size);
        }
        sizes.sort_unstable_by(|a, b| b.cmp(a));
        sizes
    }
}

/// The particle-scale pressure noise: the RMS of `p_i − ⟨p⟩_i` over the fluid particles
/// with at least `min_neighbours` others within `radius` (splashes are left out), `⟨p⟩_i`
/// the mean pressure of those neighbours, divided by `scale` (e.g. `ρ₀gH`). A smooth
/// pressure field gives `O((radius/H)²)`; the checkerboard noise of weakly compressible SPH
/// (what density diffusion damps) gives much more.
pub fn pressure_noise(
    x: &[Vector<2>],
    p: &[f64],
    radius: f64,
    min_neighbours: usize,
    scale: f64,
) -> f64 {
    let hood = Neighbourhood::new(x, radius);
    let (mut sum, mut n) = (0.0, 0usize);
    for i in 0..x.len() {
        let (mut total, mut count) = (0.0, 0usize);
        for j in hood.neighbours(i) {
            total += p[j];
            count += 1;
        }
        if count >= min_neighbours.max(1) {
            let d = p[i] - total / count as f64;
            sum += d * d;
            n += 1;
        }
    }
    if n == 0 {
        0.0
    } else {
        (sum / n as f64).sqrt() / scale
    }
}

/// The `q`-quantile (0..1) of `values` by linear interpolation between order statistics.
pub fn percentile(values: &[f64], q: f64) -> f64 {
    if values.is_empty() {
        return f64::NAN;
    }
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let pos = q.clamp(0.0, 1.0) * (v.len() - 1) as f64;
    let (lo, hi) = (pos.floor() as usize, pos.ceil() as usize);
    v[lo] + (v[hi] - v[lo]) * (pos - lo as f64)
}

/// Linear interpolation of a sampled curve `(x, y)` (x increasing) at `x0`; `None` outside.
pub fn interpolate(curve: &[(f64, f64)], x0: f64) -> Option<f64> {
    let k = curve
        .windows(2)
        .position(|w| w[0].0 <= x0 && x0 <= w[1].0)?;
    let ((x1, y1), (x2, y2)) = (curve[k], curve[k + 1]);
    Some(if x2 > x1 {
        y1 + (y2 - y1) * (x0 - x1) / (x2 - x1)
    } else {
        y1
    })
}

/// Reads columns of a reference CSV (`#` comment lines, a header) as numbers; rows where
/// any requested column is empty or not a number are skipped.
pub fn read_reference(path: &Path, columns: &[&str]) -> Result<Vec<Vec<f64>>, String> {
    let at = |e: String| format!("{}: {e}", path.display());
    let table = crate::study::reference::ReferenceTable::load(path).map_err(at)?;
    let cols: Vec<Vec<Option<f64>>> = columns
        .iter()
        .map(|c| table.numbers(c).map_err(at))
        .collect::<Result<_, _>>()?;
    Ok((0..table.rows.len())
        .filter_map(|i| cols.iter().map(|c| c[i]).collect())
        .collect())
}

/// A picture of particles coloured by `quantity` on `range`, with the walls in grey.
#[allow(clippy::too_many_arguments)]
pub fn snapshot_picture(
    name: String,
    fluid: &[Vector<2>],
    value: &[f64],
    walls: &[Vector<2>],
    range: (f64, f64),
    dx: f64,
    title: &str,
    quantity: &str,
) -> FieldPicture {
    let xy = |ps: &[Vector<2>]| ps.iter().map(|p| (p[0], p[1])).collect::<Vec<_>>();
    FieldPicture::new(name, title, Axis::linear("x", "m"), Axis::linear("y", "m"))
        .colour_by(quantity, "1", range, ColourMap::Sequential)
        .with(Layer::Solid {
            label: "wall particles".into(),
            points: xy(walls),
            diameter: dx,
            colour: RGBColor(175, 175, 175),
        })
        .with(Layer::Particles {
            points: xy(fluid),
            values: value.to_vec(),
            diameter: dx,
        })
}

/// Kinetic `½Σmv²` and potential `Σ m g y` energy of the fluid (2D, gravity along −y).
pub fn energies(parts: &Particles<2>, g: f64) -> (f64, f64) {
    let nf = parts.n_fluid();
    let ke = (0..nf)
        .map(|i| 0.5 * parts.m[i] * parts.v[i].norm_squared())
        .sum();
    let pe = (0..nf).map(|i| parts.m[i] * g * parts.x[i][1]).sum();
    (ke, pe)
}

/// Surface reconstruction of snapshots (`[parameters.surface]`).
#[derive(Deserialize, Debug, Clone, Copy)]
#[serde(deny_unknown_fields)]
pub struct SurfaceOptions {
    /// Write a surface beside every snapshot (set by `esph run --surface`).
    pub enabled: bool,
    /// Colour-field kernel support over `Δx` (poly6).
    pub support_over_dx: f64,
    /// Grid spacing over `Δx`.
    pub grid_over_dx: f64,
    /// Iso-level of the colour field (1/2: where a lattice's volume ends).
    pub iso_level: f64,
    /// Mean-curvature-flow iterations.
    pub smoothing_iterations: usize,
}

impl SurfaceOptions {
    /// The reconstructed surface of the fluid particles `x` (spacing `dx`) over them.
    pub fn picture(&self, name: String, x: &[Vector<2>], dx: f64, title: &str) -> FieldPicture {
        let v = vec![Vector::<2>::zeros(); x.len()];
        let transforms = SurfaceKernel::Isotropic.transforms(x, &v, self.support_over_dx * dx);
        let unit = crate::kernel::KernelKind::Poly6
            .build::<2>(1.0)
            .expect("poly6 is defined in 2D");
        let phi = colour_field(&unit, &transforms, dx * dx, self.grid_over_dx * dx);
        let lines = contours(
            &smooth(&phi, 1.0, self.smoothing_iterations),
            self.iso_level,
        );
        crate::surface::export::contour_picture(name, title, "m", x, &lines, &[])
    }
}

/// A water column `width × height` (`[parameters.column]`).
#[derive(Deserialize, Debug, Clone, Copy)]
#[serde(deny_unknown_fields)]
pub struct Column {
    /// Width `a`.
    pub width: f64,
    /// Height `h₀ = n²a`.
    pub height: f64,
}

/// The tank `length × height` (`[parameters.tank]`).
#[derive(Deserialize, Debug, Clone, Copy)]
#[serde(deny_unknown_fields)]
pub struct Tank {
    /// Length along the bed.
    pub length: f64,
    /// Wall height.
    pub height: f64,
}

/// How fronts and droplets are told apart (`[parameters.front]`).
#[derive(Deserialize, Debug, Clone, Copy)]
#[serde(deny_unknown_fields)]
pub struct FrontParams {
    /// Fewer fluid neighbours than this within the radius: a droplet, not the front.
    pub min_neighbours: usize,
    /// The neighbour radius over `Δx`.
    pub radius_over_dx: f64,
}

/// The parameters every free-surface case shares (`[parameters]` keys `column`, `tank`,
/// `resolution`, `wall_layers`, `mach_factor`, `g`, `rho0`, `wall`, `front`, `surface`,
/// `pressure`), decoded apart from the study's own by [`decode`].
#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
pub struct Setup {
    /// The column.
    pub column: Column,
    /// The tank.
    pub tank: Tank,
    /// Column height over `Δx`.
    pub resolution: f64,
    /// Wall particle layers.
    pub wall_layers: usize,
    /// `c₀ = mach_factor·sqrt(2gh₀)`.
    pub mach_factor: f64,
    /// Gravity.
    pub g: f64,
    /// Rest density.
    pub rho0: f64,
    /// The wall condition (free slip: the fluid is inviscid).
    pub wall: WallCondition,
    /// Fronts and droplets.
    pub front: FrontParams,
    /// Surface reconstruction of snapshots.
    pub surface: SurfaceOptions,
    /// Wall pressure probes.
    pub pressure: PressureOptions,
}

/// The keys of [`Setup`].
const SETUP_KEYS: [&str; 11] = [
    "column",
    "tank",
    "resolution",
    "wall_layers",
    "mach_factor",
    "g",
    "rho0",
    "wall",
    "front",
    "surface",
    "pressure",
];

impl Setup {
    /// The particle spacing `Δx = h₀/resolution`.
    pub fn dx(&self) -> f64 {
        self.column.height / self.resolution
    }

    /// The free-fall speed `sqrt(2gh₀)`.
    pub fn v_ref(&self) -> f64 {
        (2.0 * self.g * self.column.height).sqrt()
    }

    /// An inviscid fluid with `c₀ = mach_factor·sqrt(2gh₀)`, reference speed `sqrt(2gh₀)`.
    pub fn physics(&self) -> Physics {
        Physics {
            nu: None,
            c0: self.mach_factor * self.v_ref(),
            reference_speed: self.v_ref(),
        }
    }

    /// The run settings: the wall condition, solver defaults otherwise.
    pub fn run_config(&self) -> RunConfig {
        RunConfig {
            wall: self.wall,
            ..RunConfig::default()
        }
    }

    /// The dam-break scene of this set-up ([`crate::scene::dam_break`]) at support `h`.
    pub fn scene(&self, h: f64) -> Scene<2> {
        crate::scene::dam_break::<2>(
            self.column.width,
            self.column.height,
            self.tank.length,
            self.tank.height,
            self.dx(),
            h,
            self.wall_layers,
            self.rho0,
            self.g,
        )
    }

    /// Adds the probes to `scene`, binned over `pressure.bin·sqrt(h₀/g)`.
    pub fn probes(&self, scene: &mut Scene<2>) -> WallPressure {
        let unit = (self.column.height / self.g).sqrt();
        WallPressure::new(scene, &self.pressure.probes, self.pressure.bin * unit)
    }

    /// What `columns` columns of this set-up cost, run to `t_end` (seconds) by `method`, by
    /// arithmetic alone ([`harness::estimate`]): fluid, walls and probes.
    pub fn estimate(&self, columns: f64, method: &ResolvedMethod, t_end: f64) -> Estimate {
        let dx = self.dx();
        let particles = walled_box_2d(
            (columns * self.column.width, self.column.height),
            (self.tank.length, self.tank.height),
            dx,
            self.wall_layers as f64,
        ) + self.pressure.probes.len() as f64;
        harness::estimate::<2>(particles, dx, method, &self.physics(), self.g, t_end)
    }

    /// The impact threshold in Pa, `impact·ρ₀gh₀`.
    pub fn impact(&self) -> f64 {
        self.pressure.impact * self.rho0 * self.g * self.column.height
    }
}

/// A decoded free-surface case: the study's own parameters, the shared set-up, the method
/// with the set-up's physics, and its name in tables ([`crate::harness::method_key`]).
pub struct Decoded<P> {
    /// The study's own parameters.
    pub p: P,
    /// The shared ones.
    pub setup: Setup,
    /// The method.
    pub method: ResolvedMethod,
    /// The method's name in tables.
    pub key: String,
}

/// Decodes a free-surface case: the [`Setup`] keys into a `Setup`, the others into the
/// study's `P`, the method it runs; checks that the set-up's quantities and `positive(p)`'s
/// (key under `parameters`, value) pairs are > 0, that the tank is taller than the column,
/// that the wall layers cover the method's support and that the probes lie in the tank.
/// Errors name the file, the key and the allowed range.
pub fn decode<P: DeserializeOwned>(
    case: &Case,
    positive: impl Fn(&P) -> Vec<(&'static str, f64)>,
) -> Result<Decoded<P>, InputError> {
    let (all, entry): (Table, _) = harness::decode(case)?;
    let (mut shared, mut own) = (Table::new(), Table::new());
    for (k, v) in all {
        if SETUP_KEYS.contains(&k.as_str()) {
            shared.insert(k, v);
        } else {
            own.insert(k, v);
        }
    }
    let part = |params: Table| Case {
        params,
        ..case.clone()
    };
    let s: Setup = part(shared).decode()?;
    let p: P = part(own).decode()?;
    let method = harness::resolve::<2>(case, &entry, &s.physics(), s.dx())?;
    let bad = |key: &str, msg: String| case.invalid(key, msg);
    let shared = [
        ("column.width", s.column.width),
        ("column.height", s.column.height),
        ("resolution", s.resolution),
        ("mach_factor", s.mach_factor),
        ("g", s.g),
        ("rho0", s.rho0),
    ];
    for &(key, v) in shared.iter().chain(&positive(&p)) {
        if !(v.is_finite() && v > 0.0) {
            return Err(bad(key, format!("must be > 0, got {v}")));
        }
    }
    if s.tank.height <= s.column.height {
        return Err(bad(
            "tank.height",
            format!(
                "must exceed the column height {}, got {}",
                s.column.height, s.tank.height
            ),
        ));
    }
    check_lattice(case, &s.column, &s.tank, s.resolution)?;
    check_wall_layers(case, s.wall_layers, &method)?;
    s.pressure.check(case, &s.tank)?;
    Ok(Decoded {
        key: harness::method_key(case, &method.id),
        p,
        setup: s,
        method,
    })
}

/// An error unless the column and the tank's length are whole numbers of particle spacings
/// `Δx = h₀/resolution`: the fluid lattice fills whole cells and the wall layers continue its
/// lattice, so any other length would silently shorten the column or put the far wall off
/// its plane (fluid particles then "cross" it: at H/Δx = 40 a 3.22 m tank with a 0.6 m column
/// fails at the impact, a 3.225 m one runs).
pub fn check_lattice(
    case: &Case,
    column: &Column,
    tank: &Tank,
    resolution: f64,
) -> Result<(), InputError> {
    if (resolution - resolution.round()).abs() > 1e-9 * resolution {
        return Err(case.invalid(
            "resolution",
            format!("must be a whole number of particles per column height, got {resolution}"),
        ));
    }
    let dx = column.height / resolution;
    for (key, v) in [("column.width", column.width), ("tank.length", tank.length)] {
        let cells = v / dx;
        if (cells - cells.round()).abs() > 1e-9 * cells.max(1.0) {
            return Err(case.invalid(
                key,
                format!(
                    "{v} is {cells:.3} particle spacings Δx = column.height/resolution = {dx}; it must be a whole number (e.g. {} or {}), or choose a resolution that divides it",
                    cells.floor() * dx,
                    cells.ceil() * dx
                ),
            ));
        }
    }
    Ok(())
}

/// An error unless `layers` wall layers cover the reach `a·h` of `method`'s kernels.
pub fn check_wall_layers(
    case: &Case,
    layers: usize,
    method: &ResolvedMethod,
) -> Result<(), InputError> {
    let needed = method.wall_layers_needed();
    if layers < needed {
        return Err(case.invalid(
            "wall_layers",
            format!(
                "must be ≥ ⌈a·support_over_dx⌉ = {needed}: the kernels of method `{}` (support {}Δx, largest stretch a = {}) reach {}Δx into the walls",
                method.id,
                method.support_over_dx,
                method.method.kernel_reach(),
                method.method.kernel_reach() * method.support_over_dx
            ),
        ));
    }
    Ok(())
}

/// Positions of the wall particles.
pub fn wall_positions(parts: &Particles<2>) -> Vec<Vector<2>> {
    (0..parts.n_sources())
        .filter(|&i| parts.kind(i) == crate::particles::Kind::Wall)
        .map(|i| parts.x[i])
        .collect()
}

/// Wall pressure probes (`[parameters.pressure]`), in the scaling of published dam-break
/// pressures (`H` the column height).
#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
pub struct PressureOptions {
    /// The box filter's bin width, in `sqrt(H/g)`.
    pub bin: f64,
    /// The impact threshold, in `ρ₀gH`.
    pub impact: f64,
    /// The probes (`{ name, x, y }`, optionally `reference`: a `[[references]]` id).
    pub probes: Vec<PressureProbe>,
}

impl PressureOptions {
    /// Checks the filter, the names and that every probe lies in the tank (walls included).
    pub fn check(&self, case: &Case, tank: &Tank) -> Result<(), InputError> {
        if !(self.bin > 0.0 && self.impact > 0.0) {
            return Err(case.invalid(
                "pressure.bin",
                format!(
                    "bin and impact must be > 0, got {} and {}",
                    self.bin, self.impact
                ),
            ));
        }
        PressureProbe::check_all(&self.probes).map_err(|m| case.invalid("pressure.probes", m))?;
        for p in &self.probes {
            if !(0.0..=tank.length).contains(&p.x) || !(0.0..=tank.height).contains(&p.y) {
                return Err(case.invalid(
                    "pressure.probes",
                    format!(
                        "probe `{}` at ({}, {}) is outside the tank [0, {}] × [0, {}]",
                        p.name, p.x, p.y, tank.length, tank.height
                    ),
                ));
            }
        }
        Ok(())
    }
}

/// The table of peaks and impact times per case and probe, and one figure per probe name
/// (`wall_pressure_<name>`: `p/(ρ₀gH)` against `t·sqrt(g/H)`, with the measured series of
/// a probe that names a `[[references]]` id).
pub fn pressure_summary<P>(
    input: &SummaryInput<'_>,
    decoded: &[Decoded<P>],
    md: &mut String,
) -> Result<Vec<Figure>, CaseError> {
    use std::fmt::Write as _;
    let Some(first) = decoded.first().map(|d| &d.setup.pressure) else {
        return Ok(Vec::new());
    };
    if first.probes.is_empty() {
        return Ok(Vec::new());
    }
    let _ = writeln!(
        md,
        "### Wall pressure\n\nProbes: Shepard interpolation of the fluid pressure at each point over the support radius h (on a wall, a half-disc: the probe spans 2h of wall), box-averaged over bins of {} sqrt(H/g); impact is the first bin above {} ρ₀gH. Series in `series_pressure.csv` (`case,t,probe,p`: s, the probe's place in the list, Pa).\n\n| case | probe | x | y | 2h | peak p/(ρ₀gH) | at t·sqrt(g/H) | impact t·sqrt(g/H) |\n| --- | --- | --- | --- | --- | --- | --- | --- |",
        first.bin, first.impact
    );
    let mut figures: Vec<Figure> = Vec::new();
    for ((case, out), d) in input.cases.iter().zip(input.outputs).zip(decoded) {
        let s = &d.setup;
        let (h0, g) = (s.column.height, s.g);
        let p_scale = s.rho0 * g * h0;
        let t_scale = (g / h0).sqrt();
        let get = |m: String| out.get(&m).unwrap_or(f64::NAN);
        let h = d.method.h(s.dx());
        for (k, probe) in s.pressure.probes.iter().enumerate() {
            let _ = writeln!(
                md,
                "| `{}` | {} | {} | {} | {} | {} | {} | {} |",
                case.label,
                probe.name,
                probe.x,
                probe.y,
                fmt_sig(2.0 * h, 3),
                fmt_sig(get(format!("p_peak.{}", probe.name)) / p_scale, 3),
                fmt_sig(get(format!("p_peak_t.{}", probe.name)) * t_scale, 3),
                fmt_sig(get(format!("impact_t.{}", probe.name)) * t_scale, 3),
            );
            let fig_name = format!("wall_pressure_{}", probe.name);
            let index = match figures.iter().position(|f| f.name == fig_name) {
                Some(i) => i,
                None => {
                    let mut fig = Figure::new(
                        fig_name.clone(),
                        format!(
                            "Wall pressure at probe {} ({}, {})",
                            probe.name, probe.x, probe.y
                        ),
                        Axis::linear("t·sqrt(g/H)", "1"),
                        Axis::linear("p/(ρ₀gH)", "1"),
                    );
                    if let Some(id) = &probe.reference {
                        let key = format!("parameters.pressure.probes[{k}].reference");
                        let path = input.spec.reference_path(id).ok_or_else(|| {
                            CaseError::new(
                                "summary",
                                format!("{key}: `{id}` is not a [[references]] id of the study"),
                            )
                        })?;
                        let rows = read_reference(&path, &["t_sqrt_g_over_h", "p_over_rho_g_h"])
                            .map_err(|e| CaseError::new("summary", format!("{key}: {e}")))?;
                        fig.push(Curve::points(
                            format!("measured ({id})"),
                            rows.iter().map(|r| (r[0], r[1])).collect(),
                        ));
                    }
                    figures.push(fig);
                    figures.len() - 1
                }
            };
            let pts: Vec<(f64, f64)> = out
                .series
                .iter()
                .filter(|s| s.name == "pressure")
                .flat_map(|s| s.rows.iter())
                .filter(|(_, r)| r[1] as usize == k + 1)
                .map(|(_, r)| (r[0] * t_scale, r[2] / p_scale))
                .collect();
            if !harness::ensemble::is_replica(&case.params) {
                figures[index].push(Curve::line(format!("{} H/Δx={}", d.key, s.resolution), pts));
            }
        }
    }
    md.push('\n');
    Ok(figures)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lengths_must_be_whole_numbers_of_spacings() {
        let case = Case {
            index: 0,
            group: "g".into(),
            label: "group=g".into(),
            swept: Vec::new(),
            params: Table::new(),
            file: "studies/dam-break.toml".into(),
            reference_dir: "reference".into(),
        };
        let column = Column {
            width: 1.2,
            height: 0.6,
        };
        let tank = |length| Tank {
            length,
            height: 2.0,
        };
        assert!(check_lattice(&case, &column, &tank(3.22), 30.0).is_ok());
        assert!(check_lattice(&case, &column, &tank(3.225), 40.0).is_ok());
        let e = check_lattice(&case, &column, &tank(3.22), 40.0).unwrap_err();
        assert_eq!(e.key.as_deref(), Some("parameters.tank.length"), "{e}");
        assert!(e.message.contains("214.667"), "{e}");
        let e = check_lattice(&case, &column, &tank(3.22), 30.5).unwrap_err();
        assert_eq!(e.key.as_deref(), Some("parameters.resolution"), "{e}");
    }
}
