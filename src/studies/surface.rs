//! Study `surface`: how accurately do the implicit function, mean-curvature-flow smoothing and
//! contour extraction recover a known surface from particles, for the three kernel shapes?
//!
//! Each case samples particles at the cell centres of a lattice inside a known shape (disc,
//! rounded square, sphere, thin sheet; optionally jittered from a seed), builds the colour
//! field `φ = Σ V_j det(G_j) w(|G_j(x − c_j)|)` with isotropic kernels (Müller et al. 2003),
//! eSPH velocity ellipsoids (the particles are given a uniform velocity along x and the step
//! that makes the stretch rule give `a = ellipsoid.a`: a static shape seen by a moving
//! kernel), or Yu & Turk 2013 anisotropic kernels, smooths `φ` by mean-curvature flow (Osher &
//! Fedkiw 2002) and extracts the iso-level with marching squares (2D) or marching tetrahedra
//! (3D). After each listed number of smoothing iterations it measures, at the extracted
//! vertices, the signed distance `s` to the exact surface in units of `Δx`:
//! `mean_abs_dist_dx`, `max_abs_dist_dx`, `shrink_dx` (mean of `s`: negative means the surface
//! moved inwards), `bump_dx` (RMS of `s` about its mean: bumpiness); `measure_rel_err`
//! (enclosed area or volume), `radius_err_dx` (radius of the equal-measure disc/sphere minus
//! the exact radius, disc and sphere), `curvature_rel_err` (mean of the level-set curvature
//! `−∇·(∇φ/|∇φ|)` at the vertices against `(D − 1)/R`, disc and sphere), `components`, and in
//! 3D `boundary_edges` (0 when the mesh is watertight). `optimum_iterations` is the listed
//! count with the least `mean_abs_dist_dx`; `bump_ratio_first` and `bump_ratio_at_optimum` are
//! `bump_dx` after the first non-zero count and at the optimum, over `bump_dx` before smoothing.

use crate::kernel::KernelKind;
use crate::math::Vector;
use crate::report::plot::{Axis, Curve, Figure};
use crate::smoothing::Stretch;
use crate::study::budget::{Estimate, flow_bytes_per_particle};
use crate::study::{
    Case, CaseError, CaseOutput, InputError, Progress, Series, Study, Summary, SummaryInput,
};
use crate::surface::export::contour_picture;
use crate::surface::marching_squares::{Polyline, contours, polygon_area};
use crate::surface::marching_tetrahedra::iso_surface;
use crate::surface::mean_curvature::{curvature, smooth};
use crate::surface::{Grid, SurfaceKernel, TestShape, colour_field};
use serde::Deserialize;
use std::fmt::Write;

/// The study.
pub struct SurfaceStudy;

#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
struct Params {
    /// `disc`, `rounded_square`, `sphere` or `sheet`.
    shape: String,
    /// `isotropic`, `velocity_ellipsoid` or `yu_turk_2013`.
    kernel_shape: String,
    /// Particle spacing.
    dx: f64,
    /// Jitter amplitude as a fraction of `dx`.
    jitter: f64,
    seed: u64,
    /// Radial kernel of the colour field.
    kernel: KernelKind,
    /// Kernel support radius over `dx`.
    support_over_dx: f64,
    /// Grid spacing over `dx`.
    grid_over_dx: f64,
    iso_level: f64,
    /// Mean-curvature-flow coefficient β.
    beta: f64,
    /// Smoothing iteration counts at which the surface is measured (increasing).
    iterations: Vec<usize>,
    shapes: ShapeSizes,
    ellipsoid: EllipsoidParams,
    yu_turk: YuTurkParams,
}

#[derive(Deserialize, Debug, Clone, Copy)]
#[serde(deny_unknown_fields)]
struct ShapeSizes {
    disc_radius: f64,
    square_half_side: f64,
    square_corner_radius: f64,
    sphere_radius: f64,
    sheet_half_thickness: f64,
    sheet_half_extent: f64,
}

#[derive(Deserialize, Debug, Clone, Copy)]
#[serde(deny_unknown_fields)]
struct EllipsoidParams {
    a: f64,
    a_max: f64,
}

#[derive(Deserialize, Debug, Clone, Copy)]
#[serde(deny_unknown_fields)]
struct YuTurkParams {
    neighbourhood: f64,
    k_r: f64,
    k_n: f64,
    n_eps_2d: usize,
    n_eps_3d: usize,
    lambda: f64,
}

impl Params {
    fn test_shape(&self) -> Option<TestShape> {
        let s = self.shapes;
        Some(match self.shape.as_str() {
            "disc" => TestShape::Disc {
                radius: s.disc_radius,
            },
            "rounded_square" => TestShape::RoundedSquare {
                half_side: s.square_half_side,
                corner_radius: s.square_corner_radius,
            },
            "sphere" => TestShape::Sphere {
                radius: s.sphere_radius,
            },
            "sheet" => TestShape::Sheet {
                half_thickness: s.sheet_half_thickness,
                half_extent: s.sheet_half_extent,
            },
            _ => return None,
        })
    }

    /// The surface kernel, with the velocity-ellipsoid step chosen so that `a = ellipsoid.a`
    /// for particles moving at unit speed along x (gain 1).
    fn surface_kernel(&self, dim: usize) -> Option<SurfaceKernel> {
        let h = self.support_over_dx * self.dx;
        Some(match self.kernel_shape.as_str() {
            "isotropic" => SurfaceKernel::Isotropic,
            "velocity_ellipsoid" => {
                let a = self.ellipsoid.a;
                // a² − b² = k², b = a^(−1/(D−1)); k = |u|Δt/(2h) with |u| = 1.
                let b = if dim == 2 { 1.0 / a } else { 1.0 / a.sqrt() };
                let k = (a * a - b * b).sqrt();
                SurfaceKernel::VelocityEllipsoid {
                    stretch: Stretch {
                        gain: 1.0,
                        a_max: self.ellipsoid.a_max,
                    },
                    dt: 2.0 * h * k,
                }
            }
            "yu_turk_2013" => SurfaceKernel::YuTurk2013 {
                neighbourhood: self.yu_turk.neighbourhood,
                k_r: self.yu_turk.k_r,
                k_n: self.yu_turk.k_n,
                n_eps: if dim == 2 {
                    self.yu_turk.n_eps_2d
                } else {
                    self.yu_turk.n_eps_3d
                },
                lambda: self.yu_turk.lambda,
            },
            _ => return None,
        })
    }
}

fn positive(case: &Case, key: &str, v: f64) -> Result<(), InputError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(case.invalid(key, format!("must be > 0, got {v}")))
    }
}

fn decode(case: &Case) -> Result<Params, InputError> {
    let p: Params = case.decode()?;
    let shape = p.test_shape().ok_or_else(|| {
        case.invalid(
            "shape",
            format!(
                "`{}` is not a shape (allowed: disc, rounded_square, sphere, sheet)",
                p.shape
            ),
        )
    })?;
    p.surface_kernel(shape.dimension()).ok_or_else(|| {
        case.invalid(
            "kernel_shape",
            format!(
                "`{}` is not a kernel shape (allowed: isotropic, velocity_ellipsoid, yu_turk_2013)",
                p.kernel_shape
            ),
        )
    })?;
    positive(case, "dx", p.dx)?;
    positive(case, "support_over_dx", p.support_over_dx)?;
    positive(case, "grid_over_dx", p.grid_over_dx)?;
    positive(case, "beta", p.beta)?;
    if !(0.0..0.5).contains(&p.jitter) {
        return Err(case.invalid("jitter", format!("must be in [0, 0.5), got {}", p.jitter)));
    }
    if !(p.ellipsoid.a >= 1.0 && p.ellipsoid.a <= p.ellipsoid.a_max) {
        return Err(case.invalid(
            "ellipsoid.a",
            format!(
                "must be in [1, a_max = {}], got {}",
                p.ellipsoid.a_max, p.ellipsoid.a
            ),
        ));
    }
    if p.iterations.is_empty() || p.iterations.windows(2).any(|w| w[0] >= w[1]) {
        return Err(case.invalid(
            "iterations",
            format!(
                "must be a non-empty increasing list, got {:?}",
                p.iterations
            ),
        ));
    }
    if !(0.0..1.0).contains(&p.iso_level) {
        return Err(case.invalid(
            "iso_level",
            format!("must be in (0, 1), got {}", p.iso_level),
        ));
    }
    Ok(p)
}

/// What one extraction measured.
struct Measured {
    values: Vec<(&'static str, f64)>,
    mean_abs: f64,
    bump: f64,
}

/// Measures vertices `points` of an extracted surface with enclosed `measure`.
fn measure<const D: usize>(
    shape: &TestShape,
    points: &[Vector<D>],
    enclosed: f64,
    components: usize,
    kappa: &Grid<D>,
    dx: f64,
) -> Measured {
    let n = points.len().max(1) as f64;
    let sd: Vec<f64> = points
        .iter()
        .map(|p| shape.signed_distance(p) / dx)
        .collect();
    let mean = sd.iter().sum::<f64>() / n;
    let mean_abs = sd.iter().map(|s| s.abs()).sum::<f64>() / n;
    let max_abs = sd.iter().fold(0.0_f64, |m, s| m.max(s.abs()));
    let bump = (sd.iter().map(|s| (s - mean).powi(2)).sum::<f64>() / n).sqrt();
    let mut values = vec![
        ("mean_abs_dist_dx", mean_abs),
        ("max_abs_dist_dx", max_abs),
        ("shrink_dx", mean),
        ("bump_dx", bump),
        ("measure_rel_err", enclosed / shape.measure() - 1.0),
        ("components", components as f64),
    ];
    if let Some(k_exact) = shape.constant_curvature() {
        let radius = (D as f64 - 1.0) / k_exact;
        let equal_radius = match D {
            2 => (enclosed / std::f64::consts::PI).sqrt(),
            _ => (enclosed * 3.0 / (4.0 * std::f64::consts::PI)).cbrt(),
        };
        values.push(("radius_err_dx", (equal_radius - radius) / dx));
        let k_mean = points.iter().map(|p| -kappa.interpolate(p)).sum::<f64>() / n;
        values.push(("curvature_rel_err", k_mean / k_exact - 1.0));
    }
    Measured {
        values,
        mean_abs,
        bump,
    }
}

/// The colour field of a case's particles.
fn field<const D: usize>(p: &Params, shape: &TestShape) -> (Vec<Vector<D>>, Grid<D>) {
    let x = shape.sample::<D>(p.dx, p.jitter, p.seed);
    let mut u = Vector::<D>::zeros();
    u[0] = 1.0;
    let v = vec![u; x.len()];
    let h = p.support_over_dx * p.dx;
    let transforms = p
        .surface_kernel(D)
        .expect("validated")
        .transforms(&x, &v, h);
    let unit = p.kernel.build::<D>(1.0).expect("validated");
    let phi = colour_field(
        &unit,
        &transforms,
        p.dx.powi(D as i32),
        p.grid_over_dx * p.dx,
    );
    (x, phi)
}

fn run<const D: usize>(p: &Params, label: &str) -> Result<CaseOutput, CaseError>
where
    Dim: Extract<D>,
{
    let shape = p.test_shape().expect("validated");
    let (x, phi0) = field::<D>(p, &shape);
    let mut out = CaseOutput::default();
    out.metric("particles", x.len() as f64);
    out.metric("grid_nodes", phi0.len() as f64);
    let mut series = Series::new(
        "surface_vs_iterations",
        &[
            "iterations [1]",
            "mean_abs_dist [dx]",
            "max_abs_dist [dx]",
            "shrink [dx]",
            "bump [dx]",
            "measure_rel_err [1]",
        ],
    );
    let mut phi = phi0;
    let mut done = 0;
    let mut best = (f64::INFINITY, 0usize);
    let mut bumps = Vec::new();
    for &it in &p.iterations {
        phi = smooth(&phi, p.beta, it - done);
        done = it;
        let kappa = curvature(&phi);
        let surface = Dim::extract(&phi, p.iso_level);
        let mut m = measure::<D>(
            &shape,
            &surface.points,
            surface.enclosed,
            surface.components,
            &kappa,
            p.dx,
        );
        if let Some(b) = surface.boundary_edges {
            m.values.push(("boundary_edges", b as f64));
        }
        if m.mean_abs < best.0 {
            best = (m.mean_abs, it);
        }
        bumps.push((it, m.bump));
        let get = |k: &str| m.values.iter().find(|v| v.0 == k).map_or(f64::NAN, |v| v.1);
        series.push(
            label,
            vec![
                it as f64,
                get("mean_abs_dist_dx"),
                get("max_abs_dist_dx"),
                get("shrink_dx"),
                get("bump_dx"),
                get("measure_rel_err"),
            ],
        );
        for (name, v) in m.values {
            out.metric(format!("{name}.it{it}"), v);
        }
    }
    out.metric("optimum_iterations", best.1 as f64);
    if let Some(&(0, unsmoothed)) = bumps.first() {
        if let Some(next) = bumps.iter().find(|b| b.0 > 0) {
            out.metric("bump_ratio_first", next.1 / unsmoothed);
        }
        let at_optimum = bumps
            .iter()
            .find(|b| b.0 == best.1)
            .map_or(f64::NAN, |b| b.1);
        out.metric("bump_ratio_at_optimum", at_optimum / unsmoothed);
    }
    out.series.push(series);
    Ok(out)
}

/// An extracted surface: its vertices, enclosed area or volume, number of components and,
/// for meshes, the number of edges not shared by two triangles.
struct Extracted<const D: usize> {
    points: Vec<Vector<D>>,
    enclosed: f64,
    components: usize,
    boundary_edges: Option<usize>,
}

/// Contour extraction per dimension: marching squares in 2D, marching tetrahedra in 3D.
trait Extract<const D: usize> {
    fn extract(grid: &Grid<D>, level: f64) -> Extracted<D>;
}

/// The dimension dispatcher for [`Extract`].
struct Dim;

impl Extract<2> for Dim {
    fn extract(grid: &Grid<2>, level: f64) -> Extracted<2> {
        let lines = contours(grid, level);
        Extracted {
            enclosed: lines.iter().map(|l| polygon_area(&l.points)).sum(),
            components: lines.len(),
            points: lines.into_iter().flat_map(|l| l.points).collect(),
            boundary_edges: None,
        }
    }
}

impl Extract<3> for Dim {
    fn extract(grid: &Grid<3>, level: f64) -> Extracted<3> {
        let mesh = iso_surface(grid, level);
        Extracted {
            enclosed: mesh.volume(),
            components: 1,
            boundary_edges: Some(mesh.boundary_edges().len()),
            points: mesh.vertices,
        }
    }
}

impl Study for SurfaceStudy {
    fn id(&self) -> &'static str {
        "surface"
    }

    fn validate(&self, case: &Case) -> Result<(), InputError> {
        decode(case).map(|_| ())
    }

    /// The particles filling the shape grown by one support (its measure over `Δx^D`) and the
    /// colour-field grid over its bounding box, evaluated once.
    fn estimate(&self, case: &Case) -> Result<Estimate, InputError> {
        let p = decode(case)?;
        let s = p.shapes;
        let m = p.support_over_dx * p.dx;
        let pi = std::f64::consts::PI;
        let (dim, measure, half) = match p.shape.as_str() {
            "sphere" => (
                3,
                4.0 / 3.0 * pi * (s.sphere_radius + m).powi(3),
                s.sphere_radius,
            ),
            "sheet" => (
                3,
                (2.0 * (s.sheet_half_extent + m)).powi(2) * 2.0 * (s.sheet_half_thickness + m),
                s.sheet_half_extent,
            ),
            "disc" => (2, pi * (s.disc_radius + m).powi(2), s.disc_radius),
            _ => (
                2,
                (2.0 * (s.square_half_side + m)).powi(2),
                s.square_half_side,
            ),
        };
        let particles = measure / p.dx.powi(dim);
        let side = 2.0 * (half + m);
        let nodes = (side / (p.grid_over_dx * p.dx) + 1.0).powi(dim);
        let reach = p.support_over_dx * p.ellipsoid.a_max;
        Ok(Estimate {
            particles,
            steps: 1.0,
            bytes: particles * flow_bytes_per_particle(dim as u32, reach) + nodes * 64.0,
        })
    }

    fn run_case(&self, case: &Case, progress: &Progress) -> Result<CaseOutput, CaseError> {
        let p = decode(case).map_err(|e| CaseError::new(&case.label, e.to_string()))?;
        progress.message(case.label.clone());
        match p.test_shape().expect("validated").dimension() {
            2 => run::<2>(&p, &case.label),
            _ => run::<3>(&p, &case.label),
        }
    }

    fn summarise(&self, input: &SummaryInput<'_>) -> Result<Summary, CaseError> {
        let mut summary = Summary::default();
        let mut md = String::new();
        let mut by_kernel: Vec<(String, Figure)> = Vec::new();
        let _ = writeln!(
            md,
            "### Before smoothing and at the optimum\n\nDistances in Δx, signed distance negative inside; the full curves are in `series_surface_vs_iterations.csv`.\n\n| case | mean abs dist (0) | shrink (0) | bump (0) | optimum iterations | mean abs dist (opt) | shrink (opt) | bump (opt) | area/volume error (0) | curvature error (0) |\n| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"
        );
        for (case, out) in input.cases.iter().zip(input.outputs) {
            let opt = out.get("optimum_iterations").unwrap_or(0.0);
            let get = |name: &str, it: f64| out.get(&format!("{name}.it{it}")).unwrap_or(f64::NAN);
            let _ = writeln!(
                md,
                "| `{}` | {:.3} | {:+.3} | {:.3} | {opt} | {:.3} | {:+.3} | {:.3} | {:+.2e} | {} |",
                case.label,
                get("mean_abs_dist_dx", 0.0),
                get("shrink_dx", 0.0),
                get("bump_dx", 0.0),
                get("mean_abs_dist_dx", opt),
                get("shrink_dx", opt),
                get("bump_dx", opt),
                get("measure_rel_err", 0.0),
                out.get("curvature_rel_err.it0")
                    .map_or("–".to_string(), |v| format!("{v:+.3}")),
            );
        }
        for (case, out) in input.cases.iter().zip(input.outputs) {
            let p = decode(case).map_err(|e| CaseError::new(&case.label, e.to_string()))?;
            let Some(series) = out
                .series
                .iter()
                .find(|s| s.name == "surface_vs_iterations")
            else {
                continue;
            };
            let pts: Vec<(f64, f64)> = series
                .rows
                .iter()
                .map(|(_, r)| (r[0].max(0.5), r[1]))
                .collect();
            let fig_name = format!("error_vs_iterations_{}_{}", case.group, p.shape);
            let fig = match by_kernel.iter_mut().find(|(n, _)| *n == fig_name) {
                Some((_, f)) => f,
                None => {
                    by_kernel.push((
                        fig_name.clone(),
                        Figure::new(
                            fig_name.clone(),
                            format!(
                                "{} ({}): mean |distance| to the exact surface",
                                p.shape, case.group
                            ),
                            Axis::log("smoothing iterations (0 plotted at 0.5)", "1"),
                            Axis::linear("mean |signed distance|", "Δx"),
                        ),
                    ));
                    &mut by_kernel.last_mut().expect("pushed").1
                }
            };
            let label: Vec<String> = case
                .swept
                .iter()
                .filter(|(k, _)| k != "shape")
                .map(|(k, v)| match v.as_str() {
                    Some(text) => format!("{k}={text}"),
                    None => format!("{k}={v}"),
                })
                .collect();
            fig.push(Curve::line(label.join(" "), pts));
        }
        md.push('\n');
        // Contour pictures for the 2D cases without jitter, at the optimum iteration count.
        for (case, out) in input.cases.iter().zip(input.outputs) {
            let p = decode(case).map_err(|e| CaseError::new(&case.label, e.to_string()))?;
            let shape = p.test_shape().expect("validated");
            if shape.dimension() != 2 || p.jitter != 0.0 {
                continue;
            }
            let optimum = out.get("optimum_iterations").unwrap_or(0.0) as usize;
            let (x, phi) = field::<2>(&p, &shape);
            let lines = contours(&smooth(&phi, p.beta, optimum), p.iso_level);
            let exact = exact_outline(&shape, p.dx / 4.0);
            let kernel = if p.kernel_shape.to_string().contains("yu_turk") {
                format!("{} (λ = {})", p.kernel_shape, p.yu_turk.lambda)
            } else {
                p.kernel_shape.to_string()
            };
            let title = format!(
                "{} · {kernel} · {optimum} MCF iteration{}",
                p.shape,
                if optimum == 1 { "" } else { "s" }
            );
            let slug = crate::harness::slug(&case.label);
            let picture =
                contour_picture(format!("contour_{slug}"), &title, "1", &x, &lines, &exact);
            let name = picture.svg_file();
            summary.pictures.push(picture);
            let _ = writeln!(
                md,
                "![{title}]({name})\n\n*{title}: particles (grey), extracted contour (blue), exact shape (red, dashed).*\n"
            );
        }
        summary.figures = by_kernel.into_iter().map(|(_, f)| f).collect();
        summary.markdown = md;
        Ok(summary)
    }
}

/// The exact outline of a 2D test shape, as the zero contour of its signed distance on a
/// fine grid.
fn exact_outline(shape: &TestShape, spacing: f64) -> Vec<Polyline> {
    let e = Vector::<2>::repeat(shape.bounding_half_extent() * 1.1);
    let mut g = Grid::covering(&-e, &e, spacing);
    for idx in 0..g.len() {
        let x = g.node(g.node_of(idx));
        g.values[idx] = -shape.signed_distance(&x);
    }
    contours(&g, 0.0)
}
