//! The time-stepping engine, generic over the kernel shape `S` ([`SolverShape`]).
//!
//! One force evaluation (the fractional step of Müller et al. 2003, as in WCSPH, Becker &
//! Teschner 2007) runs these passes, each a rayon loop over fixed chunks of particles that
//! writes only its own chunk (gather style), so results do not depend on the thread count:
//!
//! 1. **shapes** (eSPH): `a_i`, `H_i` from the current velocity and the step's `Δt`;
//! 2. **neighbours**: Verlet-skin candidates from the cell grid, refined to exact CSR lists
//!    with `r_ij` stored once and reused by every pass; then **pair_kernels**, when the
//!    density and pressure kernels are one and a second pass reads it: each entry's pair
//!    kernel, evaluated once for the density, renormalisation, force, kick, EDAC and ASPH
//!    passes ([`super::pair_cache`]; bit-identical to evaluating it in each), which with
//!    summation density also sums `ρ_i` as it goes (so that sum is timed there, not under
//!    density);
//! 3. **density**: summation `ρ_i = m_i w(0) + Σ_j m_j w_ij` (or the continuity value), EOS;
//! 4. **walls**: Adami 2012 extrapolated `p_w`, `ρ_w`, `ṽ_w`; probes by Shepard interpolation;
//!    then, only with Antuono density diffusion or shifting, **renormalisation**: `L_i`,
//!    `λ_i`, the δ-SPH density gradient, the free surface and the shift
//!    ([`super::renormalisation`]);
//! 5. **forces**: pressure, viscosity, body force (and `dρ/dt` for continuity, with the
//!    density diffusion of [`super::density_diffusion`] in a loop of its own), and the
//!    optional terms in the same pair loop: the transport velocity's background correction
//!    and extra stress ([`transport_velocity`](super::transport_velocity)), EDAC's `dp/dt`
//!    ([`edac`](super::edac)) and the tensile control ([`tensile`](super::tensile));
//!
//! then, with continuity density, the **kick rate** `Σ_j m_j (a_i − a_j)·ḡ_ij` of `dρ/dt`
//! (`continuity_kick_pass`), so that `ρ` drifts with the kicked velocity as the
//! positions do (symplectic Euler for the acoustic pair `(ρ, v)`);
//!
//! and the **integrate** pass updates the fluid (moved by `Δt(v + δu)` with shifting) and accumulates the diagnostics and the
//! failure checks per chunk (reduced in chunk order). Particles are reordered by cell every
//! `reorder_every` steps for memory locality. After warm-up a step allocates nothing.

use super::asph::{AsphRun, VOTE_CENTRED, velocity_gradient};
use super::boundary::{WallCondition, WallSums, wall_layers_needed};
use super::density_diffusion::DensityDiffusion;
use super::edac::EdacRun;
use super::integrator::{StepAxis, stretched_dt};
use super::pair_cache::{CachedPair, PairCache, cached_or_evaluated};
use super::renormalisation::{PassInput, RenormalisationPass};
use super::shape::SolverShape;
use super::shape_field::ShapeField;
use super::sponge::Sponge;
use super::tensile::TensileRun;
use super::transport_velocity::{StretchVelocity, TransportParticle, TransportRun, TransportSums};
use super::viscosity::{self, Viscosity, ViscosityMode};
use super::{Density, EquationOfState, Integrator, Method, PressureForm, RunConfig, StepControl};
use crate::diagnostics::{Instability, Outcome, StepDiagnostics};
use crate::kernel::{AnyKernel, Kernel, KernelError, ViscosityLaplacian};
use crate::math::{Tensor, Vector};
use crate::neighbour::{CHUNK, Domain, NeighbourLists, Prune, Roles, VerletSearch};
use crate::particles::{Particles, PermuteScratch};
use crate::scene::{Scene, WallBox};
use crate::smoothing::stretch::short_axis;
use crate::smoothing::{Ellipsoid, Isotropic, PairRule, SmoothingTensor, Stretch};
use rayon::prelude::*;
use std::fmt;
use std::time::{Duration, Instant};

/// Why a solver cannot be built.
#[derive(Clone, Debug, PartialEq)]
pub enum SolverError {
    /// A kernel cannot be built.
    Kernel(KernelError),
    /// A parameter is out of range.
    Parameter(String),
}

impl fmt::Display for SolverError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SolverError::Kernel(e) => write!(f, "{e}"),
            SolverError::Parameter(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for SolverError {}

impl From<KernelError> for SolverError {
    fn from(e: KernelError) -> Self {
        SolverError::Kernel(e)
    }
}

/// Wall-clock time spent in each pass, summed over the run.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PassTimes {
    /// eSPH shapes.
    pub shapes: Duration,
    /// Neighbour search: the Verlet candidates' builds and the lists' refinement every step.
    pub neighbours: Duration,
    /// The pair-kernel cache's fill ([`PairCache::fill`]): the kernel evaluations the passes
    /// share, and with summation density the density sums.
    pub pair_kernels: Duration,
    /// Density and EOS.
    pub density: Duration,
    /// Walls and probes.
    pub walls: Duration,
    /// Forces.
    pub forces: Duration,
    /// Integration, diagnostics and checks.
    pub integrate: Duration,
    /// Reordering by cell.
    pub reorder: Duration,
    /// The renormalisation pass (δ-SPH density gradient, free surface, shifting).
    pub renormalisation: Duration,
}

impl PassTimes {
    /// `(name, time)` for each pass.
    pub fn entries(&self) -> [(&'static str, Duration); 9] {
        [
            ("shapes", self.shapes),
            ("neighbours", self.neighbours),
            ("pair_kernels", self.pair_kernels),
            ("density", self.density),
            ("walls", self.walls),
            ("forces", self.forces),
            ("integrate", self.integrate),
            ("reorder", self.reorder),
            ("renormalisation", self.renormalisation),
        ]
    }

    /// Sum of all passes.
    pub fn total(&self) -> Duration {
        self.entries().iter().map(|e| e.1).sum()
    }
}

/// The optional terms of a method in run-time form, checked.
struct OptionalTerms<const D: usize> {
    transport: Option<TransportRun<D>>,
    edac: Option<EdacRun>,
    tensile: Option<TensileRun>,
    stretch_transport: bool,
    stretch_relative: bool,
}

impl<const D: usize> OptionalTerms<D> {
    fn build(
        method: &Method,
        terms: &super::SphTerms,
        eos: &EquationOfState,
        h: f64,
        dx: f64,
    ) -> Result<Self, SolverError> {
        let bad = SolverError::Parameter;
        let kind = terms.pressure.kernel;
        let transport = match &terms.transport_velocity {
            Some(t) => {
                t.check().map_err(bad)?;
                Some(t.build::<D>(eos.rho0, eos.c0, kind, h)?)
            }
            None => None,
        };
        let edac = match &terms.edac {
            Some(e) => {
                e.check().map_err(bad)?;
                Some(e.build(eos.c0, h))
            }
            None => None,
        };
        let tensile = match &terms.tensile {
            Some(t) => {
                t.check().map_err(bad)?;
                let w_dx = kind.build::<D>(h)?.value(dx);
                if w_dx.is_nan() || w_dx <= 0.0 {
                    return Err(bad(format!(
                        "tensile: the pressure kernel vanishes at the particle spacing (Δx = {dx} ≥ h = {h})"
                    )));
                }
                Some(t.build(eos.rho0, eos.c0, w_dx))
            }
            None => None,
        };
        let stretch_transport = match method {
            Method::Esph(e) => e.stretch_velocity == Some(StretchVelocity::Transport),
            Method::Sph(_) | Method::Asph(_) => false,
        };
        if stretch_transport && transport.is_none() {
            return Err(bad(
                "stretch_velocity = \"transport\" needs a transport_velocity".into(),
            ));
        }
        let stretch_relative = match method {
            Method::Esph(e) => e.stretch_velocity == Some(StretchVelocity::Relative),
            Method::Sph(_) | Method::Asph(_) => false,
        };
        Ok(Self {
            transport,
            edac,
            tensile,
            stretch_transport,
            stretch_relative,
        })
    }
}

/// Per-chunk partial sums of the integrate pass.
#[derive(Clone, Copy, Debug, Default)]
struct Partial {
    mass: f64,
    momentum: [f64; 3],
    angular: [f64; 3],
    kinetic: f64,
    potential: f64,
    err_max: f64,
    err_sum: f64,
    comp_max: f64,
    comp_sum: f64,
    speed_max: f64,
    acc_max: f64,
    a_sum: f64,
    a_max: f64,
    clamped: usize,
    penetration: f64,
    non_finite: Option<u32>,
    left: Option<u32>,
    crossed: Option<u32>,
}

fn pad3<const D: usize>(v: &Vector<D>) -> [f64; 3] {
    std::array::from_fn(|d| if d < D { v[d] } else { 0.0 })
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// The solver for kernel shape `S`: [`Isotropic`] for SPH, [`Ellipsoid`] for eSPH,
/// [`SmoothingTensor`] for ASPH.
#[derive(Debug)]
pub struct Solver<const D: usize, S: SolverShape<D>> {
    particles: Particles<D>,
    domain: Domain<D>,
    walls_at: Option<WallBox<D>>,
    gravity: Vector<D>,
    sponge: Option<Sponge<D>>,
    h: f64,
    dx: f64,
    method: Method,
    config: RunConfig,
    eos: EquationOfState,
    continuity: bool,
    pressure_form: PressureForm,
    viscosity: Viscosity,
    k_density: AnyKernel<D>,
    k_pressure: AnyKernel<D>,
    k_visc: ViscosityLaplacian<D>,
    rule: PairRule,
    stretch: Stretch,
    /// The stretch's fixed time scale `τ` (`EsphTerms::time_scale`; `None`: `τ = Δt`).
    stretch_time: Option<f64>,
    /// The length the step limits act on under the stretch rule.
    step_axis: StepAxis,
    /// A frozen shape `a(x)`, `û(x)` replacing the stretch rule (eSPH only).
    shape_field: Option<ShapeField<D>>,
    metric_viscosity: bool,
    /// The length of the step limits: `h` for SPH and without stretch, `b(a_max)·h` under a
    /// frozen shape field; the stretch rule takes its own ([`Solver::step_size`]).
    step_length: f64,
    walls_move: bool,
    /// ASPH's update, when the method is ASPH.
    asph: Option<AsphRun>,
    /// ASPH: per fluid particle, the velocity gradient `L_i` of the last evaluation.
    asph_grad: Vec<Tensor<D>>,
    /// ASPH: per fluid particle, the ideal metric (the vote) of the last evaluation, `None`
    /// where the support is not full.
    asph_ideal: Vec<Option<Tensor<D>>>,
    /// Transport-velocity formulation, when on.
    transport: Option<TransportRun<D>>,
    /// EDAC, when on.
    edac: Option<EdacRun>,
    /// Tensile-instability control, when on.
    tensile: Option<TensileRun>,
    /// eSPH shapes from the transport velocity `v + δv` (`stretch_velocity = "transport"`).
    stretch_transport: bool,
    /// Per fluid particle, `v_i − ū_i` of the last evaluation, the velocity that stretches
    /// the next one's shapes (`stretch_velocity = "relative"`; empty when off).
    stretch_relative: Vec<Vector<D>>,
    /// Per fluid particle, `dṽ/dt − dv/dt` of the last force evaluation (empty when off).
    transport_acc: Vec<Vector<D>>,
    /// Per fluid particle, EDAC's `dp/dt` of the last evaluation (empty when off).
    dp: Vec<f64>,
    /// Per fluid particle, the mean pressure of it and its neighbours (EDAC's
    /// `subtract_mean`; empty when off).
    p_mean: Vec<f64>,
    /// The time over which the next evaluation advances EDAC's pressure (`Δt`; 0 for the
    /// leapfrog's first evaluation, whose pressure is the initial one).
    pressure_step: f64,
    /// Per fluid particle, `δv = ṽ − v` set by the last drift (empty when off).
    transport_dv: Vec<Vector<D>>,
    /// Lattice layers of the thinnest walled face (`usize::MAX` without walls).
    wall_layers: usize,
    /// Density diffusion (continuity density only).
    diffusion: Option<DensityDiffusion>,
    /// The renormalisation pass, when a term needs it.
    renorm: Option<RenormalisationPass<D>>,
    /// Whether the pair kernels are cached for the passes that share them ([`PairCache`]).
    cache_pairs: bool,
    pair_cache: PairCache<D, S>,
    search: VerletSearch<D>,
    lists: NeighbourLists<D>,
    shapes: Vec<S>,
    acc: Vec<Vector<D>>,
    drho: Vec<f64>,
    /// Continuity density: `Σ_j m_j (a_i − a_j)·ḡ_ij` per fluid particle at the last
    /// evaluation, the rate at which the kicks change `dρ/dt` (empty with summation density).
    drho_kick: Vec<f64>,
    /// The velocity kicks (in time) applied since the last evaluation.
    kicked: f64,
    /// Pressure coefficient per source (see `coefficients`).
    coef: Vec<f64>,
    /// `m/ρ` per source.
    vol: Vec<f64>,
    wall_v: Vec<Vector<D>>,
    /// Per chunk of fluid particles: the force they exert on the walls (last evaluation),
    /// in total and its viscous part.
    wall_force_chunks: Vec<[Vector<D>; 2]>,
    partials: Vec<Partial>,
    scratch: PermuteScratch<D>,
    order: Vec<u32>,
    tmp_v: Vec<Vector<D>>,
    tmp_s: Vec<f64>,
    /// Reorder scratch for shapes that are state (ASPH).
    tmp_shapes: Vec<S>,
    t: f64,
    steps: u64,
    dt0: Option<f64>,
    speed_max: f64,
    acc_max: f64,
    have_acc: bool,
    /// Candidate-list rebuilds in the current step.
    rebuilds: u64,
    times: PassTimes,
    last: StepDiagnostics,
    pairs: u64,
}

impl<const D: usize, S: SolverShape<D>> Solver<D, S> {
    /// Builds the solver; fluid and wall masses are calibrated so that the density kernel
    /// sums to `ρ₀` on the perfect lattice of spacing `Δx` (`m = ρ₀ / Σ_lattice W`).
    pub fn new(method: Method, scene: Scene<D>, config: RunConfig) -> Result<Self, SolverError> {
        let terms = method.terms();
        validate_free_surface_terms(&terms)?;
        let (rule, stretch, mode) = match method {
            Method::Sph(_) => (
                PairRule::Average,
                Stretch {
                    gain: 0.0,
                    a_max: 1.0,
                },
                ViscosityMode::Metric,
            ),
            Method::Esph(e) => (e.pair_rule, e.stretch(), e.viscosity_mode),
            Method::Asph(t) => (
                t.pair_rule,
                Stretch {
                    gain: 0.0,
                    a_max: t.a_max,
                },
                t.viscosity_mode,
            ),
        };
        let (stretch_time, step_axis) = match method {
            Method::Sph(_) | Method::Asph(_) => (None, StepAxis::OwnShapes),
            Method::Esph(e) => (e.time_scale, e.step_axis),
        };
        let asph = match &method {
            Method::Asph(t) => Some(AsphRun::new(t).map_err(SolverError::Parameter)?),
            _ => None,
        };
        if stretch_time.is_some_and(|tau| !(tau.is_finite() && tau > 0.0)) {
            return Err(SolverError::Parameter(format!(
                "the stretch's time_scale must be finite and > 0, got {stretch_time:?}"
            )));
        }
        if S::STRETCHES != matches!(method, Method::Esph(_))
            || S::EVOLVES != matches!(method, Method::Asph(_))
        {
            return Err(SolverError::Parameter(format!(
                "shape type does not match method `{}`",
                method.name()
            )));
        }
        if !(stretch.a_max >= 1.0 && stretch.gain >= 0.0) {
            return Err(SolverError::Parameter(format!(
                "bad eSPH stretch {stretch:?}"
            )));
        }
        let h = scene.h;
        if !(h.is_finite() && h > 0.0 && scene.dx > 0.0 && scene.rho0 > 0.0) {
            return Err(SolverError::Parameter("h, dx and rho0 must be > 0".into()));
        }
        let k_density = terms.density.kernel().build::<D>(h)?;
        let k_pressure = terms.pressure.kernel.build::<D>(h)?;
        let k_visc = ViscosityLaplacian::<D>::new(h)?;
        let mut particles = scene.particles;
        let m = scene.rho0 / lattice_sum(&k_density, scene.dx, h);
        let ns = particles.n_sources();
        for mi in &mut particles.m[..ns] {
            *mi = m;
        }
        let eos = terms.eos.build(scene.rho0);
        for i in 0..particles.n_fluid() {
            particles.p[i] = eos.pressure(particles.rho[i]);
        }
        // ASPH's shapes may reach the cap's short axis in any step.
        let b_min = if stretch.gain > 0.0 || asph.is_some() {
            short_axis::<D>(stretch.a_max)
        } else {
            1.0
        };
        let n = particles.len();
        let nf = particles.n_fluid();
        let walls_move = particles.v[nf..particles.n_sources()]
            .iter()
            .any(|v| v.norm_squared() > 0.0);
        let optional = OptionalTerms::<D>::build(&method, &terms, &eos, h, scene.dx)?;
        let wall_layers = scene.walls_at.map_or(usize::MAX, |w| {
            thinnest_wall(&w, &particles.x[nf..particles.n_sources()], scene.dx)
        });
        check_wall_layers(wall_layers, method.kernel_reach() * h, scene.dx)?;
        let continuity = matches!(terms.density, Density::Continuity { .. });
        if scene.sponge.is_some_and(|s| s.density_tau.is_some()) && !continuity {
            return Err(SolverError::Parameter(
                "the sponge's density relaxation needs continuity density (summation \
                 recomputes ρ from the positions every step)"
                    .into(),
            ));
        }
        let renorm = RenormalisationPass::new(
            terms
                .density_diffusion
                .is_some_and(|d| d.needs_density_gradient()),
            terms.shifting,
        );
        let same_kernel =
            k_density.kind() == k_pressure.kind() && k_density.support() == k_pressure.support();
        let cache_pairs = config.cache_pair_kernels
            && PairCache::<D, S>::wanted(
                same_kernel,
                [
                    !continuity,
                    renorm.is_some(),
                    continuity,
                    optional.edac.is_some(),
                    asph.is_some(),
                ],
            );
        Ok(Self {
            domain: scene.domain,
            walls_at: scene.walls_at,
            gravity: scene.gravity,
            sponge: scene.sponge,
            h,
            dx: scene.dx,
            method,
            config,
            eos,
            continuity,
            pressure_form: terms.pressure.form,
            viscosity: terms.viscosity,
            k_density,
            k_pressure,
            k_visc,
            rule,
            stretch,
            stretch_time,
            step_axis,
            shape_field: None,
            metric_viscosity: mode == ViscosityMode::Metric,
            step_length: b_min * h,
            walls_move,
            asph,
            asph_grad: if asph.is_some() {
                vec![Tensor::<D>::zeros(); nf]
            } else {
                Vec::new()
            },
            asph_ideal: if asph.is_some() {
                vec![None; nf]
            } else {
                Vec::new()
            },
            transport: optional.transport,
            edac: optional.edac,
            tensile: optional.tensile,
            stretch_transport: optional.stretch_transport,
            stretch_relative: if optional.stretch_relative {
                vec![Vector::<D>::zeros(); nf]
            } else {
                Vec::new()
            },
            transport_acc: if optional.transport.is_some() {
                vec![Vector::<D>::zeros(); nf]
            } else {
                Vec::new()
            },
            dp: if optional.edac.is_some() {
                vec![0.0; nf]
            } else {
                Vec::new()
            },
            pressure_step: 0.0,
            p_mean: if optional.edac.is_some_and(|e| e.subtract_mean) {
                vec![0.0; nf]
            } else {
                Vec::new()
            },
            transport_dv: if optional.transport.is_some() {
                vec![Vector::<D>::zeros(); nf]
            } else {
                Vec::new()
            },
            wall_layers,
            diffusion: terms.density_diffusion,
            renorm,
            cache_pairs,
            pair_cache: PairCache::default(),
            search: VerletSearch::new(scene.domain, config.neighbour_skin),
            lists: NeighbourLists::default(),
            shapes: vec![S::default(); n],
            acc: vec![Vector::<D>::zeros(); nf],
            drho: vec![0.0; nf],
            drho_kick: if continuity {
                vec![0.0; nf]
            } else {
                Vec::new()
            },
            kicked: 0.0,
            coef: vec![0.0; ns],
            vol: vec![0.0; ns],
            wall_v: particles.v[nf..particles.n_sources()].to_vec(),
            wall_force_chunks: vec![[Vector::<D>::zeros(); 2]; nf.div_ceil(CHUNK)],
            partials: vec![Partial::default(); nf.div_ceil(CHUNK)],
            scratch: PermuteScratch::default(),
            order: Vec::new(),
            tmp_v: Vec::new(),
            tmp_s: Vec::new(),
            tmp_shapes: Vec::new(),
            t: 0.0,
            steps: 0,
            dt0: None,
            speed_max: particles.v[..nf]
                .iter()
                .map(|v| v.norm())
                .fold(0.0, f64::max),
            acc_max: scene.gravity.norm(),
            have_acc: false,
            rebuilds: 0,
            times: PassTimes::default(),
            last: StepDiagnostics::default(),
            pairs: 0,
            particles,
        })
    }

    /// The particles.
    pub fn particles(&self) -> &Particles<D> {
        &self.particles
    }

    /// `dρ/dt` of each fluid particle at the last force evaluation (continuity density:
    /// the continuity term plus density diffusion; zero with summation density).
    pub fn density_rate(&self) -> &[f64] {
        &self.drho
    }

    /// The renormalisation pass's outputs at the last force evaluation (`λ_i`, the δ-SPH
    /// density gradient, the free surface and the shift), when a term needs the pass.
    pub fn renormalisation(&self) -> Option<&RenormalisationPass<D>> {
        self.renorm.as_ref()
    }

    /// Imposes the frozen shape `field` on every fluid particle from now on, in place of the
    /// stretch rule (`None` restores the rule); the step limits then use `b(a_max)·h`. An
    /// error for SPH, whose kernels are isotropic by definition. See [`ShapeField`].
    pub fn set_shape_field(&mut self, field: Option<ShapeField<D>>) -> Result<(), SolverError> {
        if !S::STRETCHES {
            return Err(SolverError::Parameter(
                "a shape field needs an eSPH method (SPH kernels are isotropic)".into(),
            ));
        }
        let a_cap = if field.is_some() || self.stretch.gain > 0.0 {
            self.stretch.a_max
        } else {
            1.0
        };
        check_wall_layers(self.wall_layers, a_cap * self.h, self.dx)?;
        self.step_length = short_axis::<D>(a_cap) * self.h;
        self.shape_field = field;
        Ok(())
    }

    /// The method.
    pub fn method(&self) -> &Method {
        &self.method
    }

    /// The equation of state.
    pub fn eos(&self) -> &EquationOfState {
        &self.eos
    }

    /// Simulated time.
    pub fn time(&self) -> f64 {
        self.t
    }

    /// Steps taken.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Diagnostics of the last step.
    pub fn diagnostics(&self) -> &StepDiagnostics {
        &self.last
    }

    /// The force the fluid exerts on all wall particles at the last force evaluation,
    /// `F = −Σ_f m_f a_f^walls` (pressure and viscous parts of the fluid's acceleration due
    /// to wall neighbours; by action and reaction the force on the walls). Summed in chunk
    /// order, so it does not depend on the thread count.
    pub fn wall_force(&self) -> Vector<D> {
        self.wall_force_chunks
            .iter()
            .fold(Vector::<D>::zeros(), |acc, f| acc + f[0])
    }

    /// The viscous part of [`Self::wall_force`]: the reaction to the viscous term's wall
    /// pairs (the skin friction, where `wall_force` also holds the pressure and tensile parts).
    pub fn wall_viscous_force(&self) -> Vector<D> {
        self.wall_force_chunks
            .iter()
            .fold(Vector::<D>::zeros(), |acc, f| acc + f[1])
    }

    /// Acceleration `dv/dt` of each fluid particle at the last force evaluation.
    pub fn accelerations(&self) -> &[Vector<D>] {
        &self.acc
    }

    /// `δv = ṽ − v` of each fluid particle after the last drift (empty without a transport
    /// velocity).
    pub fn transport_correction(&self) -> &[Vector<D>] {
        &self.transport_dv
    }

    /// `dṽ/dt − dv/dt` of each fluid particle at the last force evaluation (empty without a
    /// transport velocity).
    pub fn transport_acceleration(&self) -> &[Vector<D>] {
        &self.transport_acc
    }

    /// EDAC's `dp/dt` of each fluid particle at the last force evaluation (empty without
    /// EDAC).
    pub fn pressure_rate(&self) -> &[f64] {
        &self.dp
    }

    /// Time per pass so far.
    pub fn times(&self) -> &PassTimes {
        &self.times
    }

    /// Resets the pass timers (e.g. after warm-up).
    pub fn reset_times(&mut self) {
        self.times = PassTimes::default();
    }

    /// Heap bytes held by the particles and all solver buffers.
    pub fn heap_bytes(&self) -> usize {
        let v = std::mem::size_of::<Vector<D>>();
        self.particles.heap_bytes()
            + self.search.heap_bytes()
            + self.lists.heap_bytes()
            + self.shapes.capacity() * std::mem::size_of::<S>()
            + (self.acc.capacity() + self.wall_v.capacity()) * v
            + (self.drho.capacity() + self.drho_kick.capacity()) * 8
            + (self.dp.capacity() + self.p_mean.capacity()) * 8
            + (self.transport_acc.capacity() + self.transport_dv.capacity()) * v
            + self.stretch_relative.capacity() * v
            + self.wall_force_chunks.capacity() * 2 * v
            + self.partials.capacity() * std::mem::size_of::<Partial>()
            + self.order.capacity() * 4
            + self.renorm.as_ref().map_or(0, |r| r.heap_bytes())
            + self.pair_cache.heap_bytes()
    }

    /// Gravity at time `t` (with the optional Adami 2012 ramp).
    fn gravity_at(&self, t: f64) -> Vector<D> {
        match self.config.gravity_ramp {
            Some(tau) if t < tau => {
                self.gravity * (0.5 * ((-0.5 + t / tau) * std::f64::consts::PI).sin() + 0.5)
            }
            _ => self.gravity,
        }
    }

    /// Advances one step, or reports why the state is unstable (the state is then left as
    /// it was after the failing step).
    pub fn step(&mut self) -> Result<StepDiagnostics, Instability> {
        let dt = self.step_size();
        if let StepControl::Adaptive { .. } = self.config.step {
            let dt0 = *self.dt0.get_or_insert(dt);
            if !(dt.is_finite() && dt >= self.config.dt_collapse * dt0) {
                return Err(Instability::DtCollapse { dt, dt0 });
            }
        }
        if self.config.reorder_every > 0
            && self.steps.is_multiple_of(self.config.reorder_every as u64)
        {
            self.reorder();
        }
        match self.config.integrator {
            Integrator::SymplecticEuler => {
                self.pressure_step = dt;
                self.evaluate(dt, self.t)?;
                self.integrate(dt, 1.0, true);
            }
            Integrator::Leapfrog => {
                if !self.have_acc {
                    self.pressure_step = 0.0;
                    self.evaluate(dt, self.t)?;
                }
                self.integrate(dt, 0.5, true);
                self.pressure_step = dt;
                self.evaluate(dt, self.t + dt)?;
                self.integrate(dt, 0.5, false);
            }
        }
        self.evolve_shapes(dt);
        self.t += dt;
        self.steps += 1;
        let g = self.gravity_at(self.t);
        self.finish_step(dt, &g)
    }

    /// This step's `Δt`: the limits on `step_length` (SPH, a frozen shape field, or
    /// `step_axis = "cap"`: `b(a_max)·h`), or, under the stretch rule, on the shortest axis of
    /// the shapes this `Δt` produces, with the largest speed the shapes are stretched by
    /// (`|v|`, or `|v + δv|` with the transport velocity): [`stretched_dt`] when the shape
    /// follows the step, the limits on `b(a(speed, τ))·h` when its time scale `τ` is fixed.
    fn step_size(&self) -> f64 {
        let (step, c0, nu) = (&self.config.step, self.eos.c0, self.viscosity.nu());
        let (speed, acc) = (self.speed_max, self.acc_max);
        let limits = |length: f64| step.dt(length, c0, speed, acc, nu);
        if !(S::STRETCHES
            && self.shape_field.is_none()
            && self.stretch.gain > 0.0
            && self.step_axis == StepAxis::OwnShapes)
        {
            return limits(self.step_length);
        }
        let nf = self.particles.n_fluid();
        let stretch_speed = if !self.stretch_relative.is_empty() {
            self.stretch_relative
                .par_chunks(CHUNK)
                .map(|us| us.iter().map(|u| u.norm()).fold(0.0, f64::max))
                .reduce(|| 0.0, f64::max)
        } else if self.stretch_transport {
            let (v, dv) = (&self.particles.v[..nf], &self.transport_dv);
            v.par_chunks(CHUNK)
                .enumerate()
                .map(|(c, vs)| {
                    vs.iter()
                        .enumerate()
                        .map(|(k, vi)| (vi + dv[c * CHUNK + k]).norm())
                        .fold(0.0, f64::max)
                })
                .reduce(|| 0.0, f64::max)
        } else {
            speed
        };
        match self.stretch_time {
            Some(tau) => {
                let a = self.stretch.a::<D>(stretch_speed, tau, self.h);
                limits(short_axis::<D>(a) * self.h)
            }
            None => stretched_dt::<D>(limits, &self.stretch, self.h, stretch_speed),
        }
    }

    /// Runs until `t_end` or `max_steps` steps, calling `observe` after every step.
    pub fn run(
        &mut self,
        t_end: f64,
        max_steps: u64,
        mut observe: impl FnMut(&Self, &StepDiagnostics),
    ) -> Outcome {
        while self.t < t_end && self.steps < max_steps {
            match self.step() {
                Ok(d) => observe(self, &d),
                Err(reason) => {
                    return Outcome::Unstable {
                        t: self.t,
                        step: self.steps,
                        reason,
                    };
                }
            }
        }
        Outcome::Completed {
            t: self.t,
            steps: self.steps,
        }
    }

    /// Sorts fluid and wall particles by cell (separately, keeping the ranges).
    fn reorder(&mut self) {
        let start = Instant::now();
        let nf = self.particles.n_fluid();
        let ns = self.particles.n_sources();
        // The support radius, not the eSPH reach: SPH and eSPH with a ≡ 1 reorder alike.
        let reach = self.h;
        for (lo, hi) in [(0, nf), (nf, ns)] {
            self.order.clear();
            self.order.extend_from_slice(
                self.search
                    .grid_mut()
                    .order_by_cell(&self.particles.x[lo..hi], reach),
            );
            self.particles
                .permute_range(lo, &self.order, &mut self.scratch);
            if lo == 0 {
                permute(&mut self.acc, &self.order, &mut self.tmp_v);
                permute(&mut self.drho, &self.order, &mut self.tmp_s);
                if S::EVOLVES {
                    permute(&mut self.shapes[..nf], &self.order, &mut self.tmp_shapes);
                }
                if !self.drho_kick.is_empty() {
                    permute(&mut self.drho_kick, &self.order, &mut self.tmp_s);
                }
                if !self.stretch_relative.is_empty() {
                    permute(&mut self.stretch_relative, &self.order, &mut self.tmp_v);
                }
                if !self.transport_dv.is_empty() {
                    permute(&mut self.transport_acc, &self.order, &mut self.tmp_v);
                    permute(&mut self.transport_dv, &self.order, &mut self.tmp_v);
                }
                if !self.dp.is_empty() {
                    permute(&mut self.dp, &self.order, &mut self.tmp_s);
                }
                if let Some(r) = self.renorm.as_mut().filter(|r| !r.shift.is_empty()) {
                    permute(&mut r.shift, &self.order, &mut self.tmp_v);
                }
            } else {
                permute(&mut self.wall_v, &self.order, &mut self.tmp_v);
            }
        }
        self.search.invalidate();
        self.times.reorder += start.elapsed();
    }

    /// Shapes, neighbours, density, walls and forces for the current state at time `t`.
    fn evaluate(&mut self, dt: f64, t: f64) -> Result<(), Instability> {
        let g = &self.gravity_at(t);
        let nf = self.particles.n_fluid();
        let ns = self.particles.n_sources();

        // 1. Shapes from the current velocity and this step's Δt (or the fixed time scale).
        let t0 = Instant::now();
        if S::STRETCHES {
            let (h, stretch, field) = (self.h, self.stretch, &self.shape_field);
            let tau = self.stretch_time.unwrap_or(dt);
            let (v, x) = (&self.particles.v, &self.particles.x);
            let (transport, dv) = (self.stretch_transport, &self.transport_dv);
            let relative = &self.stretch_relative;
            set_shapes(
                &mut self.shapes[..nf],
                &mut self.particles.a[..nf],
                |i, _| match field {
                    Some(f) => S::imposed(f.shape(&x[i], stretch.a_max)),
                    None => {
                        let u = if !relative.is_empty() {
                            relative[i]
                        } else if transport {
                            v[i] + dv[i]
                        } else {
                            v[i]
                        };
                        S::stretched(&u, tau, h, &stretch)
                    }
                },
            );
        }
        let t1 = Instant::now();
        self.times.shapes += t1 - t0;

        // 2. Neighbours.
        // The pair tensor's support is its own: it keeps every pair in the ball. The
        // `isotropic` viscosity mode evaluates the round kernel, whose support |r| < h
        // reaches pairs outside both stretched supports (across the axes, where
        // b·h < |r| < h): it keeps those too. Every pair left out contributes an exact zero
        // to every sum, so the pruning changes no result.
        let round_viscosity = !self.metric_viscosity && self.viscosity != Viscosity::None;
        let prune = if self.rule == PairRule::PairTensor {
            Prune::Ball
        } else if round_viscosity {
            Prune::SupportOrRound
        } else {
            Prune::Support
        };
        let roles = Roles {
            n_sources: ns,
            n_full: nf,
        };
        let rebuilt = self
            .search
            .update(
                &self.particles.x,
                &self.shapes,
                self.h,
                roles,
                prune,
                &mut self.lists,
            )
            .map_err(|e| Instability::Neighbour(e.to_string()))?;
        self.rebuilds += rebuilt as u64;
        if !self.stretch_relative.is_empty() {
            self.relative_velocity_pass();
        }
        let t2 = Instant::now();
        self.times.neighbours += t2 - t1;

        // The paper's kernels (and Wendland C2) get compiled passes; others go through
        // `AnyKernel`'s run-time dispatch.
        match (self.k_density, self.k_pressure) {
            (AnyKernel::Poly6(kd), AnyKernel::Spiky(kp)) => self.passes(&kd, &kp, g, t, t2),
            (AnyKernel::WendlandC2(kd), AnyKernel::WendlandC2(kp)) => {
                self.passes(&kd, &kp, g, t, t2)
            }
            (kd, kp) => self.passes(&kd, &kp, g, t, t2),
        }
        self.pairs += self.lists.pairs_in(0..nf) as u64;
        self.have_acc = true;
        self.kicked = 0.0;
        Ok(())
    }

    /// Passes 3–5 with the density kernel `kd` and the pressure kernel `kp` at time `t`.
    fn passes<KD: Kernel<D>, KP: Kernel<D>>(
        &mut self,
        kd: &KD,
        kp: &KP,
        g: &Vector<D>,
        t: f64,
        t2: Instant,
    ) {
        let nf = self.particles.n_fluid();
        let ns = self.particles.n_sources();
        // Müller's and Adami's forms take the pressure itself, Monaghan's p/ρ².
        let raw = self.pressure_form != PressureForm::Monaghan1992;
        let offset = self.tensile.map_or(0.0, |t| t.offset());
        let eos_pressure = self.edac.is_none();
        // 2b. The pair kernels, when more than one pass reads them.
        let summation = !self.continuity;
        if self.cache_pairs {
            let masses = summation.then_some(&self.particles.m[..]);
            self.pair_cache
                .fill(&self.lists, &self.shapes, self.rule, kd, nf, masses);
        }
        let t2b = Instant::now();
        self.times.pair_kernels += t2b - t2;
        let t2 = t2b;
        // 3. Density and pressure of the fluid.
        {
            let Particles { m, rho, p, .. } = &mut self.particles;
            let (lists, shapes, rule, k, eos) =
                (&self.lists, &self.shapes, self.rule, kd, &self.eos);
            let (cache, cached_pairs) = (&self.pair_cache, self.cache_pairs);
            let w0 = k.value(0.0);
            rho[..nf]
                .par_chunks_mut(CHUNK)
                .zip(p[..nf].par_chunks_mut(CHUNK))
                .zip(self.coef[..nf].par_chunks_mut(CHUNK))
                .zip(self.vol[..nf].par_chunks_mut(CHUNK))
                .enumerate()
                .for_each(|(c, (((rho_c, p_c), coef_c), vol_c))| {
                    let chunk = &lists.chunks[c];
                    for kk in 0..rho_c.len() {
                        let i = c * CHUNK + kk;
                        if summation && cached_pairs {
                            // Summed by the cache's fill, in this order.
                            rho_c[kk] = cache.density_sum(i);
                        } else if summation {
                            let si = &shapes[i];
                            let mut sum = m[i] * w0;
                            for nb in chunk.of(kk) {
                                let j = nb.j as usize;
                                sum += m[j] * S::pair_value(rule, k, si, &shapes[j], &nb.r);
                            }
                            rho_c[kk] = sum;
                        }
                        if eos_pressure {
                            p_c[kk] = eos.pressure(rho_c[kk]);
                        }
                        (coef_c[kk], vol_c[kk]) =
                            coefficients(raw, m[i], rho_c[kk], p_c[kk] + offset);
                    }
                });
        }
        if let Some(e) = self.edac {
            self.edac_pass(&e, kp, raw, offset);
        }
        let t3 = Instant::now();
        self.times.density += t3 - t2;

        // 4. Walls (Adami 2012) and probes (Shepard).
        {
            let Particles { v, rho, p, m, .. } = &mut self.particles;
            let m = &*m;
            let (rho_f, rho_rest) = rho.split_at_mut(nf);
            let (p_f, p_rest) = p.split_at_mut(nf);
            let (v_f, v_rest) = v.split_at_mut(nf);
            let (lists, k, eos) = (&self.lists, kd, &self.eos);
            let (rho_f, p_f, v_f) = (&*rho_f, &*p_f, &*v_f);
            let (rho_w, rho_probe) = rho_rest.split_at_mut(ns - nf);
            let (p_w, p_probe) = p_rest.split_at_mut(ns - nf);
            let (v_w, v_probe) = v_rest.split_at_mut(ns - nf);
            let v_w = &*v_w;
            let g = *g;
            rho_w
                .par_chunks_mut(CHUNK)
                .zip(p_w.par_chunks_mut(CHUNK))
                .zip(self.wall_v.par_chunks_mut(CHUNK))
                .zip(self.coef[nf..ns].par_chunks_mut(CHUNK))
                .zip(self.vol[nf..ns].par_chunks_mut(CHUNK))
                .enumerate()
                .for_each(|(c, ((((rho_c, p_c), vt_c), coef_c), vol_c))| {
                    for kk in 0..rho_c.len() {
                        let w = nf + c * CHUNK + kk;
                        let mut sums = WallSums::<D>::default();
                        for nb in lists.of(w) {
                            let f = nb.j as usize;
                            let wk = k.value(nb.r.norm());
                            sums.add(wk, p_f[f], rho_f[f], &nb.r, &v_f[f]);
                        }
                        let vw = v_w[c * CHUNK + kk];
                        let (pw, vt) = sums.extrapolate(&g, &vw);
                        let pw = if eos.clamp_negative { pw.max(0.0) } else { pw };
                        p_c[kk] = pw;
                        rho_c[kk] = eos.density(pw);
                        vt_c[kk] = vt;
                        (coef_c[kk], vol_c[kk]) = coefficients(raw, m[w], rho_c[kk], pw + offset);
                    }
                });
            rho_probe
                .par_iter_mut()
                .zip(p_probe.par_iter_mut())
                .zip(v_probe.par_iter_mut())
                .enumerate()
                .for_each(|(kk, ((rho_c, p_c), v_c))| {
                    let (mut sw, mut sp, mut sr) = (0.0, 0.0, 0.0);
                    let mut sv = Vector::<D>::zeros();
                    for nb in lists.of(ns + kk) {
                        let f = nb.j as usize;
                        let wk = k.value(nb.r.norm());
                        sw += wk;
                        sp += wk * p_f[f];
                        sr += wk * rho_f[f];
                        sv += v_f[f] * wk;
                    }
                    let inv = if sw > 0.0 { 1.0 / sw } else { 0.0 };
                    *rho_c = sr * inv;
                    *p_c = sp * inv;
                    *v_c = sv * inv;
                });
        }
        if !self.p_mean.is_empty() {
            let p = &self.particles.p;
            self.lists.map_into(&mut self.p_mean, |i, nb| {
                let sum = nb.iter().fold(p[i], |s, n| s + p[n.j as usize]);
                sum / (nb.len() + 1) as f64
            });
        }
        let t4 = Instant::now();
        self.times.walls += t4 - t3;

        // 4b. Renormalisation: δ-SPH density gradient, free surface, shift.
        if let Some(renorm) = &mut self.renorm {
            let Particles { v, rho, .. } = &self.particles;
            renorm.compute(&PassInput {
                lists: &self.lists,
                pairs: &self.pair_cache,
                shapes: &self.shapes,
                vol: &self.vol,
                rho,
                v,
                kernel: kd,
                rule: self.rule,
                n_fluid: nf,
                h: self.h,
                dx: self.dx,
                c0: self.eos.c0,
            });
        }
        let t5 = Instant::now();
        self.times.renormalisation += t5 - t4;

        // 5. Forces.
        {
            let Particles { x, m, v, rho, .. } = &self.particles;
            let ctx = ForceContext {
                x,
                m,
                v,
                rho,
                coef: &self.coef,
                vol: &self.vol,
                wall_v: &self.wall_v,
                shapes: &self.shapes,
                nf,
                rule: self.rule,
                visc_rule: if self.rule == PairRule::PerTerm {
                    PairRule::Average
                } else {
                    self.rule
                },
                k_pressure: kp,
                k_density: kd,
                density_is_pressure: kd.kind() == kp.kind() && kd.support() == kp.support(),
                k_visc: &self.k_visc,
                form: self.pressure_form,
                viscosity: self.viscosity,
                metric: self.metric_viscosity,
                no_slip: self.config.wall == WallCondition::NoSlip,
                continuity: self.continuity,
                c0: self.eos.c0,
                rho0_visc: self.eos.rho0,
                h: self.h,
                eta2: 0.01 * self.h * self.h,
                g: *g,
                sponge: self.sponge.map(|s| (s, s.target(t))),
                p: &self.particles.p,
                p_mean: &self.p_mean,
                transport_dv: &self.transport_dv,
                transport: self.transport,
                tensile: self.tensile,
                diffusion: self
                    .diffusion
                    .map(|d| (d, d.coefficient(self.h, self.eos.c0))),
                grad_rho: self.renorm.as_ref().map_or(&[], |r| &r.grad_rho),
                rho0_g_over_c2: *g * (self.eos.rho0 / (self.eos.c0 * self.eos.c0)),
            };
            let plain = ctx.is_plain();
            let (lists, cache) = (&self.lists, &self.pair_cache);
            self.wall_force_chunks
                .resize(nf.div_ceil(CHUNK), [Vector::<D>::zeros(); 2]);
            // One chunk of fluid particles; `shift_c` is empty without a transport velocity.
            let run = |c: usize,
                       acc_c: &mut [Vector<D>],
                       drho_c: &mut [f64],
                       fw: &mut [Vector<D>; 2],
                       shift_c: &mut [Vector<D>]| {
                let chunk = &lists.chunks[c];
                *fw = [Vector::<D>::zeros(); 2];
                for kk in 0..acc_c.len() {
                    let i = c * CHUNK + kk;
                    let cached = cache.in_chunk(lists, c, kk);
                    let nbs = chunk.of(kk);
                    let f = match (plain, cached.is_empty()) {
                        (true, true) => ctx.force::<true, false>(i, nbs, cached),
                        (true, false) => ctx.force::<true, true>(i, nbs, cached),
                        (false, true) => ctx.force::<false, false>(i, nbs, cached),
                        (false, false) => ctx.force::<false, true>(i, nbs, cached),
                    };
                    acc_c[kk] = f.acc;
                    drho_c[kk] = f.drho;
                    fw[0] -= f.from_walls * m[i];
                    fw[1] -= f.viscous_from_walls * m[i];
                    if let Some(r) = shift_c.get_mut(kk) {
                        *r = f.transport;
                    }
                }
            };
            let chunks = self
                .acc
                .par_chunks_mut(CHUNK)
                .zip(self.drho.par_chunks_mut(CHUNK))
                .zip(self.wall_force_chunks.par_iter_mut());
            if self.transport_acc.is_empty() {
                chunks
                    .enumerate()
                    .for_each(|(c, ((acc_c, drho_c), fw))| run(c, acc_c, drho_c, fw, &mut []));
            } else {
                chunks
                    .zip(self.transport_acc.par_chunks_mut(CHUNK))
                    .enumerate()
                    .for_each(|(c, (((acc_c, drho_c), fw), shift_c))| {
                        run(c, acc_c, drho_c, fw, shift_c)
                    });
            }
        }
        if self.continuity {
            self.continuity_kick_pass(kd);
        }
        let t6 = Instant::now();
        self.times.forces += t6 - t5;
        if self.asph.is_some() {
            self.asph_pass(kp);
            self.times.shapes += t6.elapsed();
        }
    }

    /// ASPH: the velocity gradient `L_i` and the ideal metric (the vote,
    /// [`AsphRun::vote`]) of every fluid particle from this evaluation's lists, in list order
    /// ([`super::asph`]): `B_i`, `A_i` with the pair rule's mean pressure-kernel gradient,
    /// walls at their condition's velocity `ṽ_w`; no vote where the neighbourhood is off
    /// centre, `h·|Σ_j V_j ∇_i W_ij| >` [`VOTE_CENTRED`].
    fn asph_pass<KP: Kernel<D>>(&mut self, kp: &KP) {
        let Some(run) = self.asph else {
            return;
        };
        let nf = self.particles.n_fluid();
        let (lists, shapes, rule, vol, dx, h) = (
            &self.lists,
            &self.shapes,
            self.rule,
            &self.vol,
            self.dx,
            self.h,
        );
        let (v, wall_v) = (&self.particles.v, &self.wall_v);
        let cache = &self.pair_cache;
        self.asph_grad
            .par_chunks_mut(CHUNK)
            .zip(self.asph_ideal.par_chunks_mut(CHUNK))
            .enumerate()
            .for_each(|(c, (grad_c, ideal_c))| {
                let chunk = &lists.chunks[c];
                for kk in 0..grad_c.len() {
                    let i = c * CHUNK + kk;
                    let si = &shapes[i];
                    let nbs = chunk.of(kk);
                    let (mut a, mut b) = (Tensor::<D>::zeros(), Tensor::<D>::zeros());
                    let mut first = Vector::<D>::zeros();
                    let cached = cache.in_chunk(lists, c, kk);
                    for (e, nb) in nbs.iter().enumerate() {
                        let j = nb.j as usize;
                        let pk = cached_or_evaluated(cached, e, rule, kp, si, &shapes[j], &nb.r);
                        let grad = (pk.grad_i + pk.grad_j) * (0.5 * vol[j]);
                        let vj = if j < nf { v[j] } else { wall_v[j - nf] };
                        a += (vj - v[i]) * grad.transpose();
                        b -= nb.r * grad.transpose();
                        first += grad;
                    }
                    grad_c[kk] = velocity_gradient(&a, &b);
                    let full = h * first.norm() <= VOTE_CENTRED;
                    ideal_c[kk] = full.then(|| run.vote(nbs.iter().map(|nb| &nb.r), dx));
                }
            });
    }

    /// ASPH (a no-op otherwise): every fluid particle's next shape from the last evaluation's
    /// `L_i` and vote and its density ratio `ρ_i/ρ₀` over the step `dt` ([`AsphRun::update`]),
    /// and its `a` for the diagnostics.
    fn evolve_shapes(&mut self, dt: f64) {
        let start = Instant::now();
        let Some(run) = self.asph else {
            return;
        };
        let nf = self.particles.n_fluid();
        let (grad, ideal) = (&self.asph_grad, &self.asph_ideal);
        let (rho, rho0) = (&self.particles.rho, self.eos.rho0);
        set_shapes(
            &mut self.shapes[..nf],
            &mut self.particles.a[..nf],
            |i, s| s.evolved(&run, &grad[i], ideal[i].as_ref(), rho[i] / rho0, dt),
        );
        self.times.shapes += start.elapsed();
    }

    /// Continuity density: `Σ_j m_j (a_i − a_j)·ḡ_ij` of every fluid particle (`ḡ` the pair
    /// rule's mean density-kernel gradient, `a_j = 0` for walls), so that the drift can
    /// advance `ρ` with the velocity the positions move with. Symplectic Euler then updates
    /// `v` from the old density and `(x, ρ)` from the new velocity; updating `ρ` and `v` both
    /// from the old state (explicit Euler for the acoustic pair) grows every acoustic mode
    /// whose physical or numerical viscosity does not damp it (the same reasoning as EDAC's
    /// pressure, [`Self::edac_pass`]).
    /// `v_i − ū_i` for the next evaluation's stretch (`stretch_velocity = "relative"`, see
    /// [`StretchVelocity::Relative`]): the Shepard mean over `i` and its fluid neighbours in
    /// this evaluation's lists inside the round support `|r| < h`, in list order.
    fn relative_velocity_pass(&mut self) {
        let nf = self.particles.n_fluid();
        let (lists, v, k, h) = (&self.lists, &self.particles.v, &self.k_density, self.h);
        let w0 = k.value(0.0);
        self.stretch_relative[..nf]
            .par_chunks_mut(CHUNK)
            .enumerate()
            .for_each(|(c, out)| {
                let chunk = &lists.chunks[c];
                for (kk, o) in out.iter_mut().enumerate() {
                    let i = c * CHUNK + kk;
                    let (mut sum, mut weight) = (v[i] * w0, w0);
                    for nb in chunk.of(kk) {
                        let j = nb.j as usize;
                        let r = nb.r.norm();
                        if j < nf && r < h {
                            let w = k.value(r);
                            sum += v[j] * w;
                            weight += w;
                        }
                    }
                    *o = v[i] - sum / weight;
                }
            });
    }

    fn continuity_kick_pass<KD: Kernel<D>>(&mut self, kd: &KD) {
        let nf = self.particles.n_fluid();
        let m = &self.particles.m;
        let (shapes, rule, acc) = (&self.shapes, self.rule, &self.acc);
        let (lists, cache) = (&self.lists, &self.pair_cache);
        lists.map_into(&mut self.drho_kick, |i, neighbours| {
            let si = &shapes[i];
            let cached = cache.of(lists, i);
            let mut sum = 0.0;
            for (e, nb) in neighbours.iter().enumerate() {
                let j = nb.j as usize;
                let gd = cached_or_evaluated(cached, e, rule, kd, si, &shapes[j], &nb.r);
                let a_j = if j < nf { acc[j] } else { Vector::<D>::zeros() };
                sum += m[j] * (acc[i] - a_j).dot(&((gd.grad_i + gd.grad_j) * 0.5));
            }
            sum
        });
    }

    /// EDAC ([`edac`](super::edac)): `dp/dt` of every fluid particle from the current
    /// velocities and pressures (walls with their last extrapolated pressure), then
    /// `p ← p + pressure_step·dp/dt` and the fluid's pressure coefficients, so that the walls
    /// and forces of this evaluation read the advanced pressure. Advancing `p` from the old
    /// velocity and `v` from the new pressure is symplectic Euler for the acoustic pair
    /// `(p, v)` (with leapfrog, `p` drifts with the half-step velocity); updating both from
    /// the old state (explicit Euler) grows every acoustic mode.
    fn edac_pass<KP: Kernel<D>>(&mut self, e: &EdacRun, kp: &KP, raw: bool, offset: f64) {
        let nf = self.particles.n_fluid();
        {
            let Particles { m, v, rho, p, .. } = &self.particles;
            let (shapes, rule, vol) = (&self.shapes, self.rule, &self.vol);
            let (lists, cache) = (&self.lists, &self.pair_cache);
            lists.map_into(&mut self.dp, |i, neighbours| {
                let si = &shapes[i];
                let cached = cache.of(lists, i);
                let mut sum = 0.0;
                for (entry, nb) in neighbours.iter().enumerate() {
                    let j = nb.j as usize;
                    let pk = cached_or_evaluated(cached, entry, rule, kp, si, &shapes[j], &nb.r);
                    let g = (pk.grad_i + pk.grad_j) * 0.5;
                    // Walls enter with their prescribed velocity.
                    sum += e.pair(
                        m[i],
                        m[j],
                        rho[i],
                        rho[j],
                        vol[i],
                        vol[j],
                        p[i],
                        p[j],
                        &(v[i] - v[j]),
                        &nb.r,
                        &g,
                    );
                }
                sum
            });
        }
        let step = self.pressure_step;
        let Particles { m, rho, p, .. } = &mut self.particles;
        let dp = &self.dp;
        p[..nf]
            .par_iter_mut()
            .zip(self.coef[..nf].par_iter_mut())
            .enumerate()
            .for_each(|(i, (p_i, coef_i))| {
                *p_i += step * dp[i];
                *coef_i = coefficients(raw, m[i], rho[i], *p_i + offset).0;
            });
    }

    /// Kick by `fraction·Δt`; with `drift`, then move the fluid (and moving walls) by `Δt`.
    fn integrate(&mut self, dt: f64, fraction: f64, drift: bool) {
        let start = Instant::now();
        let nf = self.particles.n_fluid();
        let domain = self.domain;
        let kick = fraction * dt;
        self.kicked += kick;
        // Continuity density drifts like the positions, with the velocity they drift with:
        // `dρ/dt` at the kicked velocity is the evaluation's value plus `kicked·Σ m_j a_ij·ḡ`
        // (the continuity term is linear in v; the walls' velocities are held at the values
        // the evaluation extrapolated).
        let (continuity, kicked) = (self.continuity && drift, self.kicked);
        // The transport velocity's correction of this kick, `δv = kick·(dṽ/dt − dv/dt)`.
        let transport = drift && self.transport.is_some();
        if transport {
            let shift = &self.transport_acc;
            self.transport_dv
                .par_iter_mut()
                .enumerate()
                .for_each(|(i, dv)| *dv = shift[i] * kick);
        }
        let Particles { x, v, rho, .. } = &mut self.particles;
        let (acc, drho, dv) = (&self.acc, &self.drho, &self.transport_dv);
        let drho_kick = &self.drho_kick;
        let shift = self
            .renorm
            .as_ref()
            .filter(|r| !r.shift.is_empty())
            .map(|r| &r.shift);
        x[..nf]
            .par_chunks_mut(CHUNK)
            .zip(v[..nf].par_chunks_mut(CHUNK))
            .zip(rho[..nf].par_chunks_mut(CHUNK))
            .enumerate()
            .for_each(|(c, ((x_c, v_c), rho_c))| {
                for k in 0..x_c.len() {
                    let i = c * CHUNK + k;
                    v_c[k] += acc[i] * kick;
                    if continuity {
                        rho_c[k] += (drho[i] + kicked * drho_kick[i]) * dt;
                    }
                    if drift {
                        let u = if transport { v_c[k] + dv[i] } else { v_c[k] };
                        let u = match shift {
                            Some(du) => u + du[i],
                            None => u,
                        };
                        x_c[k] = domain.wrap(x_c[k] + u * dt);
                    }
                }
            });
        if drift && self.walls_move {
            let ns = self.particles.n_sources();
            let Particles { x, v, .. } = &mut self.particles;
            for i in nf..ns {
                x[i] = domain.wrap(x[i] + v[i] * dt);
            }
        }
        self.times.integrate += start.elapsed();
    }

    /// Diagnostics and failure checks after a step.
    fn finish_step(&mut self, dt: f64, g: &Vector<D>) -> Result<StepDiagnostics, Instability> {
        let start = Instant::now();
        let nf = self.particles.n_fluid();
        let Particles {
            x,
            v,
            m,
            rho,
            a,
            id,
            ..
        } = &self.particles;
        let (acc, domain, walls_at) = (&self.acc, &self.domain, &self.walls_at);
        let rho0 = self.eos.rho0;
        let a_cap = self.stretch.a_max - 1e-12;
        // A particle whose centre is deeper than half the support inside a wall has most of
        // its kernel there: it has gone through the wall's surface, not merely grazed it.
        // (The summation density's deficit lets a thin film sink by ~h/4 before its own
        // pressure holds it; a depth independent of h would stop valid runs at 3–4Δx.)
        let tol = 0.5 * self.h;
        let g = *g;
        self.partials.resize(nf.div_ceil(CHUNK), Partial::default());
        self.partials
            .par_iter_mut()
            .enumerate()
            .for_each(|(c, part)| {
                *part = Partial::default();
                for i in c * CHUNK..((c + 1) * CHUNK).min(nf) {
                    let (xi, vi, mi) = (x[i], v[i], m[i]);
                    let ok =
                        xi.iter().chain(vi.iter()).all(|q| q.is_finite()) && rho[i].is_finite();
                    if !ok {
                        part.non_finite.get_or_insert(id[i]);
                        continue;
                    }
                    if !domain.contains(&xi) {
                        part.left.get_or_insert(id[i]);
                    }
                    if let Some(w) = walls_at {
                        let depth = w.penetration(&xi);
                        part.penetration = part.penetration.max(depth);
                        if depth > tol {
                            part.crossed.get_or_insert(id[i]);
                        }
                    }
                    part.mass += mi;
                    let p3 = pad3(&(vi * mi));
                    let l = cross(pad3(&xi), p3);
                    for d in 0..3 {
                        part.momentum[d] += p3[d];
                        part.angular[d] += l[d];
                    }
                    let v2 = vi.norm_squared();
                    part.kinetic += 0.5 * mi * v2;
                    part.potential -= mi * g.dot(&xi);
                    let err = (rho[i] / rho0 - 1.0).abs();
                    part.err_max = part.err_max.max(err);
                    part.err_sum += err;
                    let comp = (rho[i] / rho0 - 1.0).max(0.0);
                    part.comp_max = part.comp_max.max(comp);
                    part.comp_sum += comp;
                    part.speed_max = part.speed_max.max(v2.sqrt());
                    part.acc_max = part.acc_max.max(acc[i].norm());
                    part.a_sum += a[i];
                    part.a_max = part.a_max.max(a[i]);
                    if (S::STRETCHES || S::EVOLVES) && a[i] >= a_cap {
                        part.clamped += 1;
                    }
                }
            });
        let mut t = Partial::default();
        for p in &self.partials {
            t.mass += p.mass;
            for d in 0..3 {
                t.momentum[d] += p.momentum[d];
                t.angular[d] += p.angular[d];
            }
            t.kinetic += p.kinetic;
            t.potential += p.potential;
            t.err_max = t.err_max.max(p.err_max);
            t.err_sum += p.err_sum;
            t.comp_max = t.comp_max.max(p.comp_max);
            t.comp_sum += p.comp_sum;
            t.speed_max = t.speed_max.max(p.speed_max);
            t.acc_max = t.acc_max.max(p.acc_max);
            t.a_sum += p.a_sum;
            t.a_max = t.a_max.max(p.a_max);
            t.clamped += p.clamped;
            t.penetration = t.penetration.max(p.penetration);
            t.non_finite = t.non_finite.or(p.non_finite);
            t.left = t.left.or(p.left);
            t.crossed = t.crossed.or(p.crossed);
        }
        let nff = nf.max(1) as f64;
        self.last = StepDiagnostics {
            step: self.steps,
            t: self.t,
            dt,
            mass: t.mass,
            momentum: t.momentum,
            angular_momentum: t.angular,
            kinetic_energy: t.kinetic,
            potential_energy: t.potential,
            density_error_max: t.err_max,
            density_error_mean: t.err_sum / nff,
            compression_max: t.comp_max,
            compression_mean: t.comp_sum / nff,
            speed_max: t.speed_max,
            a_mean: if nf > 0 { t.a_sum / nff } else { 1.0 },
            a_max: t.a_max.max(1.0),
            a_clamped_fraction: t.clamped as f64 / nff,
            wall_penetration_max: t.penetration,
            pairs: std::mem::take(&mut self.pairs),
            neighbour_rebuilds: std::mem::take(&mut self.rebuilds),
        };
        self.speed_max = t.speed_max;
        self.acc_max = t.acc_max;
        self.times.integrate += start.elapsed();
        if let Some(particle) = t.non_finite {
            return Err(Instability::NonFinite { particle });
        }
        if let Some(particle) = t.left {
            return Err(Instability::LeftDomain { particle });
        }
        if let Some(particle) = t.crossed {
            return Err(Instability::CrossedWall { particle });
        }
        if t.comp_max > self.config.density_error_bound {
            return Err(Instability::DensityError {
                value: t.comp_max,
                bound: self.config.density_error_bound,
            });
        }
        Ok(self.last)
    }
}

/// The lattice layers of the thinnest walled face of `walls`: `round(depth/Δx + ½)` for the
/// deepest wall particle beyond that face (0 for a walled face without wall particles).
fn thinnest_wall<const D: usize>(walls: &WallBox<D>, wall_x: &[Vector<D>], dx: f64) -> usize {
    let mut thinnest = usize::MAX;
    for d in 0..D {
        for (walled, sign) in [(walls.walled[d].0, -1.0), (walls.walled[d].1, 1.0)] {
            if !walled {
                continue;
            }
            let face = if sign < 0.0 { walls.lo[d] } else { walls.hi[d] };
            let depth = wall_x
                .iter()
                .map(|x| sign * (x[d] - face))
                .fold(0.0, f64::max);
            let layers = if depth > 0.0 {
                (depth / dx + 0.5).round() as usize
            } else {
                0
            };
            thinnest = thinnest.min(layers);
        }
    }
    thinnest
}

/// Walls of `layers` lattice layers must hold a kernel reaching `reach` from their surface.
fn check_wall_layers(layers: usize, reach: f64, dx: f64) -> Result<(), SolverError> {
    let needed = wall_layers_needed(reach, dx);
    if layers < needed {
        return Err(SolverError::Parameter(format!(
            "the walls are {layers} particle layers thick but kernels reach {:.3}Δx (a·h, a the method's largest stretch): at least {needed} wall layers are needed (⌈a·h/Δx⌉)",
            reach / dx
        )));
    }
    Ok(())
}

/// Density diffusion needs continuity density; every option's parameters in range.
fn validate_free_surface_terms(terms: &super::SphTerms) -> Result<(), SolverError> {
    if let Some(d) = &terms.density_diffusion {
        if !matches!(terms.density, Density::Continuity { .. }) {
            return Err(SolverError::Parameter(
                "density_diffusion diffuses the continuity equation: it needs density = { kind = \"continuity\" } (summation density has no density equation to diffuse)".into(),
            ));
        }
        d.validate().map_err(SolverError::Parameter)?;
    }
    if let Some(s) = &terms.shifting {
        s.validate().map_err(SolverError::Parameter)?;
    }
    Ok(())
}

/// Per-source pressure coefficient (`p/ρ²`, or `p` itself for Müller's and Adami's forms:
/// `raw`) and volume `m/ρ`, so that the force loop divides nothing per pair.
#[inline]
fn coefficients(raw: bool, m: f64, rho: f64, p: f64) -> (f64, f64) {
    (if raw { p } else { p / (rho * rho) }, m / rho)
}

/// Sets every fluid particle's shape to `next(i, current)` and its `a` for the diagnostics, in
/// fixed chunks (the stretch rule, a shape field, ASPH's evolution).
fn set_shapes<const D: usize, S: SolverShape<D>>(
    shapes: &mut [S],
    a: &mut [f64],
    next: impl Fn(usize, &S) -> S + Sync,
) {
    shapes
        .par_chunks_mut(CHUNK)
        .zip(a.par_chunks_mut(CHUNK))
        .enumerate()
        .for_each(|(c, (s, a))| {
            for k in 0..s.len() {
                s[k] = next(c * CHUNK + k, &s[k]);
                a[k] = s[k].a();
            }
        });
}

fn permute<T: Copy>(data: &mut [T], order: &[u32], tmp: &mut Vec<T>) {
    tmp.clear();
    tmp.extend(order.iter().map(|&k| data[k as usize]));
    data[..order.len()].copy_from_slice(tmp);
}

/// `Σ_{n ∈ Z^D} W(|n| Δx)`: the density a perfect lattice of unit masses gives.
fn lattice_sum<const D: usize, K: Kernel<D>>(k: &K, dx: f64, h: f64) -> f64 {
    let n = (h / dx).ceil() as i64 + 1;
    let side = (2 * n + 1) as usize;
    let total = side.pow(D as u32);
    (0..total)
        .map(|mut idx| {
            let mut r2 = 0.0;
            for _ in 0..D {
                let c = (idx % side) as i64 - n;
                idx /= side;
                r2 += (c as f64 * dx).powi(2);
            }
            k.value(r2.sqrt())
        })
        .sum()
}

/// Everything the force pass reads.
struct ForceContext<'a, const D: usize, S, KD, KP> {
    x: &'a [Vector<D>],
    m: &'a [f64],
    v: &'a [Vector<D>],
    rho: &'a [f64],
    coef: &'a [f64],
    vol: &'a [f64],
    wall_v: &'a [Vector<D>],
    shapes: &'a [S],
    nf: usize,
    rule: PairRule,
    visc_rule: PairRule,
    k_pressure: &'a KP,
    k_density: &'a KD,
    /// The density kernel is the pressure kernel (the same kind and support): the density
    /// gradient of a pair is then the pressure gradient already evaluated, bit for bit.
    density_is_pressure: bool,
    k_visc: &'a ViscosityLaplacian<D>,
    form: PressureForm,
    viscosity: Viscosity,
    metric: bool,
    no_slip: bool,
    continuity: bool,
    c0: f64,
    /// `ρ₀`, so that Müller's dynamic viscosity is `μ = ρ₀ ν`.
    rho0_visc: f64,
    h: f64,
    eta2: f64,
    g: Vector<D>,
    /// The sponge and its target velocity at this time.
    sponge: Option<(Sponge<D>, Vector<D>)>,
    /// Pressures (fluid and walls) as the EOS, EDAC and the wall extrapolation set them.
    p: &'a [f64],
    /// `δv` per fluid particle (empty without a transport velocity).
    transport_dv: &'a [Vector<D>],
    /// EDAC's neighbourhood mean pressure per fluid particle (empty when not subtracted).
    p_mean: &'a [f64],
    transport: Option<TransportRun<D>>,
    tensile: Option<TensileRun>,
    /// Density diffusion and its prefactor `δ h_s c₀`.
    diffusion: Option<(DensityDiffusion, f64)>,
    /// `⟨∇ρ⟩^L` of the fluid (Antuono 2010; empty otherwise).
    grad_rho: &'a [Vector<D>],
    /// `ρ₀ g / c₀²` (Fourtakas 2019).
    rho0_g_over_c2: Vector<D>,
}

/// A sum kept apart for fluid and wall neighbours. Two named fields (not a two-element
/// array indexed by a run-time side) let the force loop hold both in registers: the array
/// form made every pair's update a load-add-store through the stack.
#[derive(Clone, Copy)]
struct BySide<const D: usize> {
    fluid: Vector<D>,
    wall: Vector<D>,
}

impl<const D: usize> BySide<D> {
    fn zeros() -> Self {
        Self {
            fluid: Vector::<D>::zeros(),
            wall: Vector::<D>::zeros(),
        }
    }

    #[inline(always)]
    fn add(&mut self, wall: bool, x: Vector<D>) {
        if wall {
            self.wall += x;
        } else {
            self.fluid += x;
        }
    }

    #[inline(always)]
    fn sub(&mut self, wall: bool, x: Vector<D>) {
        if wall {
            self.wall -= x;
        } else {
            self.fluid -= x;
        }
    }
}

/// The result of [`ForceContext::force`] for one fluid particle.
struct Forces<const D: usize> {
    /// `dv/dt`.
    acc: Vector<D>,
    /// `dρ/dt` (continuity).
    drho: f64,
    /// The part of `dv/dt` due to wall neighbours (pressure, viscous, tensile).
    from_walls: Vector<D>,
    /// Its viscous part.
    viscous_from_walls: Vector<D>,
    /// The transport velocity's `dṽ/dt − dv/dt` (zero without).
    transport: Vector<D>,
}

impl<const D: usize, S: SolverShape<D>, KD: Kernel<D>, KP: Kernel<D>>
    ForceContext<'_, D, S, KD, KP>
{
    /// Acceleration and `dρ/dt` of fluid particle `i` from its neighbours, the part of
    /// the acceleration due to wall neighbours (pressure, viscous, tensile), and the rates of
    /// the transport velocity and EDAC.
    ///
    /// `PLAIN` compiles the loop without the per-pair branches of the optional terms (EDAC's
    /// mean subtraction, the difference and Adami pressure forms, the transport velocity,
    /// the tensile control, continuity density): callers pass `true` only when
    /// [`Self::is_plain`] holds, and the result is then bit-identical to `false`'s.
    /// `CACHED` reads each pair's pressure kernel from `cached` (the pair cache, one entry
    /// per neighbour) and computes the pair's geometry only for the terms that still need it;
    /// otherwise the geometry is computed once per pair up front, as every kernel needs it.
    #[inline]
    fn force<const PLAIN: bool, const CACHED: bool>(
        &self,
        i: usize,
        neighbours: &[crate::neighbour::Neighbour<D>],
        cached: &[S::Cached],
    ) -> Forces<D> {
        let (rho_i, v_i, coef_i) = (self.rho[i], self.v[i], self.coef[i]);
        let si = &self.shapes[i];
        // Fluid and wall contributions are summed apart ([`BySide`]) so that the force on
        // the walls is available without a second pass.
        let mut a_p = BySide::<D>::zeros();
        let mut a_v = BySide::<D>::zeros();
        let mut drho = 0.0;
        // The optional terms: `a_x` holds the pressure-like ones (Adami's form, Sun's
        // difference form, Monaghan's artificial stress), also split by side.
        let p_i = self.p[i];
        let difference = !PLAIN && self.tensile.is_some_and(|t| t.difference_form(p_i));
        let standard = PLAIN || (!difference && self.form != PressureForm::Adami2013);
        let optional = !PLAIN && (self.transport.is_some() || self.tensile.is_some());
        let mut a_x = BySide::<D>::zeros();
        let mut sums = TransportSums::<D>::default();
        let stress_i = self.tensile.map_or(0.0, |t| t.stress(p_i, rho_i));
        let me = self.transport_particle(i);
        // EDAC's `subtract_mean`: the pressure force sees p − p̄_i (coefficients p or p/ρ²).
        let p_mean = if PLAIN {
            None
        } else {
            self.p_mean.get(i).copied()
        };
        let unit = |rho: f64| match self.form {
            PressureForm::Monaghan1992 => 1.0 / (rho * rho),
            _ => 1.0,
        };
        let coef_i = match p_mean {
            Some(pm) => coef_i - pm * unit(rho_i),
            None => coef_i,
        };
        // The wall pressure force the subtraction removes: the force on the walls is reported
        // with the pressure itself (the neighbourhood mean varies along a body, so the
        // subtracted wall terms would not integrate to the body's pressure force).
        let (mut lost_p, mut lost_x) = (Vector::<D>::zeros(), Vector::<D>::zeros());
        // `D_i / (δ h_s c₀)`: the density diffusion from the fluid neighbours.
        let mut diffusion_sum = 0.0;
        let zero = Vector::<D>::zeros();
        for (e, nb) in neighbours.iter().enumerate() {
            let j = nb.j as usize;
            let r = &nb.r;
            let sj = &self.shapes[j];
            let (m_j, rho_j, coef_j) = (self.m[j], self.rho[j], self.coef[j]);
            let coef_j = match p_mean {
                Some(pm) => coef_j - pm * unit(rho_j),
                None => coef_j,
            };
            let wall = j >= self.nf;
            // The pair's transformed distances, shared by every kernel below: computed at
            // most once, and only when a kernel is not in the pair cache.
            let (pk, geom) = if CACHED {
                (cached[e].kernel(r), None)
            } else {
                let g = S::geometry(self.rule, si, sj, r);
                (S::pair_from(self.rule, self.k_pressure, &g), Some(g))
            };
            // (A macro, not a closure: a closure called from several terms was not inlined,
            // which cost eSPH's force pass a fifth.)
            macro_rules! geom {
                () => {
                    match geom {
                        Some(g) => g,
                        None => S::geometry(self.rule, si, sj, r),
                    }
                };
            }
            if standard {
                // Müller: coef = p, times ½ m_j/ρ_j (÷ρ_i below); Monaghan: coef = p/ρ², times m_j.
                let weight = match self.form {
                    PressureForm::Muller2003 => 0.5 * self.vol[j],
                    _ => m_j,
                };
                a_p.sub(wall, (pk.grad_i * coef_i + pk.grad_j * coef_j) * weight);
                if let (true, Some(pm)) = (wall, p_mean) {
                    lost_p +=
                        (pk.grad_i * (pm * unit(rho_i)) + pk.grad_j * (pm * unit(rho_j))) * weight;
                }
            } else if difference {
                // Sun et al. 2018: −(1/ρ_i) V_j (p_j − p_i) ḡ.
                let g = (pk.grad_i + pk.grad_j) * 0.5;
                a_x.sub(wall, g * (self.vol[j] * (self.p[j] - p_i) / rho_i));
            } else {
                // Adami 2013: −(1/m_i)(V_i² + V_j²)(ρ_j p_i g_i + ρ_i p_j g_j)/(ρ_i + ρ_j).
                let (vi, vj) = (self.vol[i], self.vol[j]);
                let w = (vi * vi + vj * vj) / ((rho_i + rho_j) * self.m[i]);
                a_x.sub(
                    wall,
                    (pk.grad_i * (rho_j * coef_i) + pk.grad_j * (rho_i * coef_j)) * w,
                );
                if let (true, Some(pm)) = (wall, p_mean) {
                    lost_x += (pk.grad_i * (rho_j * pm) + pk.grad_j * (rho_i * pm)) * w;
                }
            }
            if optional {
                let g = (pk.grad_i + pk.grad_j) * 0.5;
                if let Some(tv) = &self.transport {
                    let ghalf = tv.half_gradient::<S>(self.rule, &geom!());
                    tv.add_pair(
                        &mut sums,
                        &me,
                        &self.transport_particle(j),
                        &g,
                        &ghalf,
                        !wall,
                    );
                }
                if let Some(t) = &self.tensile {
                    let stress_j = t.stress(self.p[j], rho_j);
                    // A pair-symmetric kernel value (per_term's `w` is `i`'s own kernel).
                    let w = if self.rule == PairRule::PerTerm {
                        S::value_from(PairRule::Average, self.k_pressure, &geom!())
                    } else {
                        pk.w
                    };
                    let f = t.pair_factor(stress_i, stress_j, w);
                    if f != 0.0 {
                        a_x.sub(wall, g * (m_j * f));
                    }
                }
            }
            let v_j = if wall {
                self.wall_v[j - self.nf]
            } else {
                self.v[j]
            };
            // The pair rule's mean density-kernel gradient, for continuity and for the
            // density diffusion (which sums over fluid neighbours apart, in list order, so
            // that adding it leaves the rest of the sum unchanged).
            let diffusing = !wall && self.diffusion.is_some();
            if (!PLAIN && self.continuity) || diffusing {
                let gd = if self.density_is_pressure {
                    pk
                } else {
                    S::pair_from(self.rule, self.k_density, &geom!())
                };
                let mean = (gd.grad_i + gd.grad_j) * 0.5;
                if !PLAIN && self.continuity {
                    drho += m_j * (v_i - v_j).dot(&mean);
                }
                if let (true, Some((diffusion, _))) = (diffusing, &self.diffusion) {
                    diffusion_sum += diffusion.pair(
                        rho_i,
                        rho_j,
                        r,
                        &mean,
                        self.vol[j],
                        self.grad_rho.get(i).unwrap_or(&zero),
                        self.grad_rho.get(j).unwrap_or(&zero),
                        &self.rho0_g_over_c2,
                    );
                }
            }
            if wall && !self.no_slip {
                continue;
            }
            match self.viscosity {
                Viscosity::None => {}
                Viscosity::Muller2003 { nu } => {
                    let l = if self.metric {
                        S::value_from(self.visc_rule, self.k_visc, &geom!())
                    } else {
                        self.k_visc.value(r.norm())
                    };
                    // μ/ρ_i · m_j/ρ_j with μ = ρ₀ν: symmetric in i, j (momentum conserving).
                    a_v.add(
                        wall,
                        (v_j - v_i) * (self.rho0_visc * nu * self.vol[j] / rho_i * l),
                    );
                }
                Viscosity::Morris1997 { nu, eta } => {
                    let g = self.mean_gradient(&pk, r);
                    let f = viscosity::morris1997_factor(
                        nu,
                        rho_i,
                        rho_j,
                        r.dot(&g),
                        r.norm_squared(),
                        eta * eta * self.h * self.h,
                    );
                    a_v.add(wall, (v_i - v_j) * (m_j * f));
                }
                Viscosity::Monaghan1992 { alpha, beta } => {
                    let vij = v_i - v_j;
                    let pi = viscosity::monaghan1992_pi(
                        alpha,
                        beta,
                        self.h,
                        vij.dot(r),
                        r.norm_squared(),
                        self.eta2,
                        self.c0,
                        0.5 * (rho_i + rho_j),
                    );
                    a_v.sub(wall, self.mean_gradient(&pk, r) * (m_j * pi));
                }
            }
        }
        let scale = match self.form {
            PressureForm::Muller2003 => 1.0 / rho_i,
            _ => 1.0,
        };
        let mut from_walls = a_p.wall * scale + a_v.wall;
        let mut transport = Vector::<D>::zeros();
        if optional || !standard {
            from_walls += a_x.wall;
        }
        let mut a = a_p.fluid * scale + a_v.fluid + from_walls + self.g;
        if optional || !standard {
            a += a_x.fluid;
        }
        if p_mean.is_some() {
            from_walls -= lost_p * scale + lost_x;
        }
        if let Some(tv) = &self.transport {
            let [shift, stress] = tv.finish(&sums, self.m[i], rho_i, p_i);
            transport = shift;
            a += stress;
        }
        if let Some((sponge, target)) = &self.sponge {
            a += sponge.acceleration(target, &self.x[i], &v_i);
            // Zero without density relaxation, which `new` refuses for summation density.
            drho += sponge.density_rate(&self.x[i], rho_i, self.rho0_visc);
        }
        if let Some((_, coefficient)) = &self.diffusion {
            drho += coefficient * diffusion_sum;
        }
        Forces {
            acc: a,
            drho,
            from_walls,
            viscous_from_walls: a_v.wall,
            transport,
        }
    }

    /// Whether none of the optional per-pair terms is on (see [`Self::force`]).
    fn is_plain(&self) -> bool {
        self.p_mean.is_empty()
            && self.tensile.is_none()
            && self.transport.is_none()
            && self.form != PressureForm::Adami2013
            && !self.continuity
    }

    /// What the transport terms need of source `j` (walls carry no `δv`).
    #[inline]
    fn transport_particle(&self, j: usize) -> TransportParticle<D> {
        TransportParticle {
            vol: self.vol[j],
            m: self.m[j],
            rho: self.rho[j],
            v: self.v[j],
            dv: if j < self.nf && !self.transport_dv.is_empty() {
                self.transport_dv[j]
            } else {
                Vector::<D>::zeros()
            },
        }
    }

    /// `½(g_i + g_j)` (metric mode) or the isotropic gradient (control).
    #[inline]
    fn mean_gradient(&self, pk: &crate::smoothing::PairKernel<D>, r: &Vector<D>) -> Vector<D> {
        if self.metric {
            (pk.grad_i + pk.grad_j) * 0.5
        } else {
            self.k_pressure.gradient(r)
        }
    }
}

/// A solver with the shape chosen at run time from the method: the entry point for studies.
#[derive(Debug)]
pub enum Simulation<const D: usize> {
    /// SPH (isotropic fast path).
    Sph(Box<Solver<D, Isotropic>>),
    /// eSPH.
    Esph(Box<Solver<D, Ellipsoid<D>>>),
    /// ASPH.
    Asph(Box<Solver<D, SmoothingTensor<D>>>),
}

macro_rules! forward {
    ($self:expr, $s:ident => $body:expr) => {
        match $self {
            Simulation::Sph($s) => $body,
            Simulation::Esph($s) => $body,
            Simulation::Asph($s) => $body,
        }
    };
}

impl<const D: usize> Simulation<D> {
    /// Builds the solver `method` selects.
    pub fn new(method: Method, scene: Scene<D>, config: RunConfig) -> Result<Self, SolverError> {
        Ok(match method {
            Method::Sph(_) => Simulation::Sph(Box::new(Solver::new(method, scene, config)?)),
            Method::Esph(_) => Simulation::Esph(Box::new(Solver::new(method, scene, config)?)),
            Method::Asph(_) => Simulation::Asph(Box::new(Solver::new(method, scene, config)?)),
        })
    }

    /// One step.
    pub fn step(&mut self) -> Result<StepDiagnostics, Instability> {
        forward!(self, s => s.step())
    }

    /// Runs until `t_end` or `max_steps`, calling `observe(particles, diagnostics)` after
    /// each step.
    pub fn run(
        &mut self,
        t_end: f64,
        max_steps: u64,
        mut observe: impl FnMut(&Particles<D>, &StepDiagnostics),
    ) -> Outcome {
        forward!(self, s => s.run(t_end, max_steps, |s, d| observe(s.particles(), d)))
    }

    /// The particles.
    pub fn particles(&self) -> &Particles<D> {
        forward!(self, s => s.particles())
    }

    /// `dρ/dt` at the last force evaluation ([`Solver::density_rate`]).
    pub fn density_rate(&self) -> &[f64] {
        forward!(self, s => s.density_rate())
    }

    /// The renormalisation pass's outputs ([`Solver::renormalisation`]).
    pub fn renormalisation(&self) -> Option<&RenormalisationPass<D>> {
        forward!(self, s => s.renormalisation())
    }

    /// Imposes a frozen eSPH shape field ([`Solver::set_shape_field`]; an error for SPH).
    pub fn set_shape_field(&mut self, field: Option<ShapeField<D>>) -> Result<(), SolverError> {
        forward!(self, s => s.set_shape_field(field))
    }

    /// Diagnostics of the last step.
    pub fn diagnostics(&self) -> &StepDiagnostics {
        forward!(self, s => s.diagnostics())
    }

    /// The force of the fluid on the walls ([`Solver::wall_force`]).
    pub fn wall_force(&self) -> Vector<D> {
        forward!(self, s => s.wall_force())
    }

    /// Its viscous part ([`Solver::wall_viscous_force`]).
    pub fn wall_viscous_force(&self) -> Vector<D> {
        forward!(self, s => s.wall_viscous_force())
    }

    /// The equation of state.
    pub fn eos(&self) -> &EquationOfState {
        forward!(self, s => s.eos())
    }

    /// `dv/dt` of each fluid particle at the last force evaluation.
    pub fn accelerations(&self) -> &[Vector<D>] {
        forward!(self, s => s.accelerations())
    }

    /// `δv = ṽ − v` per fluid particle ([`Solver::transport_correction`]).
    pub fn transport_correction(&self) -> &[Vector<D>] {
        forward!(self, s => s.transport_correction())
    }

    /// `dṽ/dt − dv/dt` per fluid particle ([`Solver::transport_acceleration`]).
    pub fn transport_acceleration(&self) -> &[Vector<D>] {
        forward!(self, s => s.transport_acceleration())
    }

    /// EDAC's `dp/dt` per fluid particle ([`Solver::pressure_rate`]).
    pub fn pressure_rate(&self) -> &[f64] {
        forward!(self, s => s.pressure_rate())
    }

    /// Pass timers.
    pub fn times(&self) -> &PassTimes {
        forward!(self, s => s.times())
    }

    /// Resets the pass timers.
    pub fn reset_times(&mut self) {
        forward!(self, s => s.reset_times())
    }

    /// Simulated time.
    pub fn time(&self) -> f64 {
        forward!(self, s => s.time())
    }

    /// Heap bytes held.
    pub fn heap_bytes(&self) -> usize {
        forward!(self, s => s.heap_bytes())
    }
}
