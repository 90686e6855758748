//! The method specification and the time-stepping solver for SPH and eSPH.
//!
//! A [`Method`] is data (serde, internally tagged by `method = "sph" | "esph"`, unknown
//! fields rejected) that selects each term by name:
//!
//! | term | options | default |
//! | --- | --- | --- |
//! | `density` | [`Density::Summation`] (any kernel), [`Density::Continuity`] | summation, poly6 |
//! | `eos` | [`Eos::Linear`] (Müller 2003), [`Eos::Tait`] (Becker & Teschner 2007) | Tait, c₀ = 62.6 |
//! | `pressure` | [`PressureForm::Muller2003`], [`PressureForm::Monaghan1992`] (`p/ρ²`) | Müller, spiky |
//! | `viscosity` | [`Viscosity::Muller2003`], [`Viscosity::Morris1997`] (`eta`: η/h, default 0.1), [`Viscosity::Monaghan1992`] | none |
//! | `transport_velocity` | [`TransportVelocity::Adami2013`], [`TransportVelocity::Zhang2017`] | off |
//! | `edac` | [`Edac`] (Ramachandran & Puri 2019, evolved pressure) | off |
//! | `tensile` | [`TensileControl::Monaghan2000`], [`TensileControl::Sun2018`], [`TensileControl::BackgroundPressure`] | off |
//! | `density_diffusion` | [`DensityDiffusion`]: Molteni & Colagrossi 2009, Antuono et al. 2010, Fourtakas et al. 2019 (continuity density only) | off |
//! | `shifting` | [`Shifting`]: Lind et al. 2012, Sun et al. 2017, with the Marrone et al. 2010 surface detector | off |
//! | eSPH only | `gain`, `a_max`, `pair_rule`, `viscosity_mode`, `stretch_velocity` (momentum, transport, relative) | 1, 1.8, average, metric, momentum |
//! | ASPH only | `a_max`, `relaxation`, `scale` ([`AsphScale`]: unit, density), `pair_rule`, `viscosity_mode` ([`AsphTerms`]) | 1.8, 0.2, unit, average, metric |
//!
//! ```toml
//! method = "esph"
//! gain = 20.0
//! density = { kind = "summation", kernel = "poly6" }
//! eos = { kind = "tait", sound = { c0 = 62.6 } }
//! pressure = { form = "muller2003", kernel = "spiky" }
//! viscosity = { kind = "muller2003", nu = 1e-6 }
//! # optional terms, off when absent:
//! transport_velocity = { kind = "adami2013", background = 1.0, extra_stress = true }
//! edac = { alpha = 0.5, subtract_mean = true }
//! tensile = { kind = "monaghan2000", epsilon = 0.2, n = 4 }
//! stretch_velocity = "transport"
//! density_diffusion = { kind = "antuono2010", delta = 0.1 }
//! shifting = { kind = "sun2017" }
//! ```
//!
//! SPH is eSPH with `a ≡ 1`: the solver is generic over the kernel shape ([`SolverShape`]),
//! `Isotropic` for SPH (compile-time fast path), `Ellipsoid` for eSPH, `SmoothingTensor` for
//! ASPH (`method = "asph"`, [`asph`]: a tensor evolved with the flow and relaxed towards the
//! neighbourhood's shape); with `gain = 0` (eSPH) or `a_max = 1` (ASPH) each gives
//! trajectories bit-identical to SPH (tested).
//!
//! Entry points: [`Method`], [`RunConfig`], [`Simulation`] (run-time dispatch over the
//! shape), [`Solver`] (the generic engine), and the term modules [`eos`], [`viscosity`],
//! [`boundary`] (Adami, Hu & Adams 2012 walls), [`sponge`] (velocity relaxation of periodic
//! channels), [`integrator`], [`transport_velocity`], [`edac`], [`tensile`],
//! [`density_diffusion`] and [`shifting`]. The optional terms are `Option`s that are absent
//! from a spec (and from its serialisation) when off. [`ShapeField`] imposes a frozen eSPH
//! shape `a(x)`, `û(x)` (a research and test hook).

pub mod asph;
pub mod boundary;
pub mod density_diffusion;
pub mod edac;
pub mod eos;
pub mod integrator;
pub mod pair_cache;
pub mod renormalisation;
mod shape;
mod shape_field;
pub mod shifting;
mod solver;
pub mod sponge;
pub mod surface_detector;
pub mod tensile;
pub mod transport_velocity;
pub mod viscosity;

pub use asph::{AsphScale, AsphTerms};
pub use boundary::WallCondition;
pub use density_diffusion::{DensityDiffusion, DiffusionKind};
pub use edac::Edac;
pub use eos::{Eos, EquationOfState, SoundSpeed};
pub use integrator::{Integrator, StepAxis, StepControl};
pub use shape::SolverShape;
pub use shape_field::ShapeField;
pub use shifting::Shifting;
pub use solver::{PassTimes, Simulation, Solver, SolverError};
pub use sponge::Sponge;
pub use surface_detector::Marrone2010;
pub use tensile::TensileControl;
pub use transport_velocity::{StretchVelocity, TransportVelocity};
pub use viscosity::{MORRIS_ETA, Viscosity, ViscosityMode};

use crate::kernel::KernelKind;
use crate::smoothing::{PairRule, Stretch};
use serde::{Deserialize, Serialize};

fn poly6() -> KernelKind {
    KernelKind::Poly6
}
fn spiky() -> KernelKind {
    KernelKind::Spiky
}

/// How density is obtained.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Density {
    /// `ρ_i = Σ_j m_j W_ij` including the self term (Müller et al. 2003).
    Summation {
        /// Kernel (default poly6).
        #[serde(default = "poly6")]
        kernel: KernelKind,
    },
    /// `dρ_i/dt = Σ_j m_j v_ij · ∇W_ij` (Monaghan 1992), integrated with the velocity.
    Continuity {
        /// Kernel whose gradient is used (default poly6).
        #[serde(default = "poly6")]
        kernel: KernelKind,
    },
}

impl Default for Density {
    fn default() -> Self {
        Density::Summation { kernel: poly6() }
    }
}

impl Density {
    /// The density kernel.
    pub fn kernel(&self) -> KernelKind {
        match *self {
            Density::Summation { kernel } | Density::Continuity { kernel } => kernel,
        }
    }
}

/// The form of the pressure force.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PressureForm {
    /// Müller et al. 2003 symmetric mean pressure:
    /// `a_i = −(1/ρ_i) Σ_j (m_j/ρ_j) (p_i g_i + p_j g_j)/2` (with `g_i = g_j = ∇W_ij`:
    /// `−(1/ρ_i) Σ m_j (p_i + p_j)/(2ρ_j) ∇W_ij`).
    #[default]
    Muller2003,
    /// Momentum-conserving `a_i = −Σ_j m_j (p_i/ρ_i² g_i + p_j/ρ_j² g_j)` (Monaghan 1992).
    Monaghan1992,
    /// The inter-particle-averaged form of Hu & Adams 2006 used by the transport-velocity
    /// formulation (Adami, Hu & Adams 2013, eq. 7–8), with `V = m/ρ`:
    /// `a_i = −(1/m_i) Σ_j (V_i² + V_j²) (ρ_j p_i g_i + ρ_i p_j g_j)/(ρ_i + ρ_j)`
    /// (momentum-conserving; `g_i = g_j` gives their `p̃_ij = (ρ_j p_i + ρ_i p_j)/(ρ_i + ρ_j)`).
    Adami2013,
}

/// The pressure force: form and gradient kernel.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Pressure {
    /// The form.
    #[serde(default)]
    pub form: PressureForm,
    /// Gradient kernel (default spiky, Desbrun & Gascuel 1996).
    #[serde(default = "spiky")]
    pub kernel: KernelKind,
}

impl Default for Pressure {
    fn default() -> Self {
        Self {
            form: PressureForm::default(),
            kernel: spiky(),
        }
    }
}

/// The terms shared by SPH and eSPH.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SphTerms {
    /// Density.
    #[serde(default)]
    pub density: Density,
    /// Equation of state.
    #[serde(default)]
    pub eos: Eos,
    /// Pressure force.
    #[serde(default)]
    pub pressure: Pressure,
    /// Viscosity.
    #[serde(default)]
    pub viscosity: Viscosity,
    /// Transport-velocity formulation (off when absent).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub transport_velocity: Option<TransportVelocity>,
    /// EDAC evolved pressure (off when absent).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub edac: Option<Edac>,
    /// Tensile-instability control (off when absent).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tensile: Option<TensileControl>,
    /// Density diffusion in the continuity equation (off when absent).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub density_diffusion: Option<DensityDiffusion>,
    /// Particle shifting (off when absent).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shifting: Option<Shifting>,
}

fn gain() -> f64 {
    1.0
}
fn a_max() -> f64 {
    1.8
}

/// eSPH: the SPH terms plus the shape options.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EsphTerms {
    /// Density.
    #[serde(default)]
    pub density: Density,
    /// Equation of state.
    #[serde(default)]
    pub eos: Eos,
    /// Pressure force.
    #[serde(default)]
    pub pressure: Pressure,
    /// Viscosity.
    #[serde(default)]
    pub viscosity: Viscosity,
    /// Transport-velocity formulation (off when absent).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub transport_velocity: Option<TransportVelocity>,
    /// EDAC evolved pressure (off when absent).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub edac: Option<Edac>,
    /// Tensile-instability control (off when absent).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tensile: Option<TensileControl>,
    /// Density diffusion in the continuity equation (off when absent).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub density_diffusion: Option<DensityDiffusion>,
    /// Particle shifting (off when absent).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shifting: Option<Shifting>,
    /// Scale `gain` in `k = gain·|u|Δt/(2h)` (1: the literal reading).
    #[serde(default = "gain")]
    pub gain: f64,
    /// Cap on `a` (default 1.8).
    #[serde(default = "a_max")]
    pub a_max: f64,
    /// How two shapes share a pair.
    #[serde(default)]
    pub pair_rule: PairRule,
    /// Viscous kernel under the transform.
    #[serde(default)]
    pub viscosity_mode: ViscosityMode,
    /// Which velocity sets the stretch (absent: the momentum velocity; `transport` needs
    /// `transport_velocity`; `relative`, the velocity relative to the neighbourhood mean, is
    /// the Galilean-invariant variant, [`StretchVelocity::Relative`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stretch_velocity: Option<StretchVelocity>,
    /// The time scale `τ` of a step-free stretch, `k = gain·|u|τ/(2h)` (absent: `τ = Δt`,
    /// Kim 2011's focal distance "travelled in one step", so the shape follows the step).
    /// With `τ` fixed a sweep of the step rule does not change the method (issue 14).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time_scale: Option<f64>,
    /// Which length the step limits act on (default: the shortest axis of the step's own
    /// shapes).
    #[serde(default, skip_serializing_if = "StepAxis::is_own_shapes")]
    pub step_axis: StepAxis,
}

impl Default for EsphTerms {
    fn default() -> Self {
        Self::from_sph(SphTerms::default(), Stretch::default())
    }
}

impl EsphTerms {
    /// eSPH with the given SPH terms and stretch, average rule, metric viscosity.
    pub fn from_sph(t: SphTerms, stretch: Stretch) -> Self {
        Self {
            density: t.density,
            eos: t.eos,
            pressure: t.pressure,
            viscosity: t.viscosity,
            transport_velocity: t.transport_velocity,
            edac: t.edac,
            tensile: t.tensile,
            density_diffusion: t.density_diffusion,
            shifting: t.shifting,
            gain: stretch.gain,
            a_max: stretch.a_max,
            pair_rule: PairRule::default(),
            viscosity_mode: ViscosityMode::default(),
            stretch_velocity: None,
            time_scale: None,
            step_axis: StepAxis::default(),
        }
    }

    /// The stretch parameters.
    pub fn stretch(&self) -> Stretch {
        Stretch {
            gain: self.gain,
            a_max: self.a_max,
        }
    }
}

/// A method: SPH, eSPH or ASPH with its terms.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "method", rename_all = "snake_case")]
pub enum Method {
    /// Weakly compressible SPH.
    Sph(SphTerms),
    /// Ellipsoidal SPH.
    Esph(EsphTerms),
    /// Adaptive SPH with tensor smoothing ([`asph`], Owen et al. 1998).
    Asph(AsphTerms),
}

impl Default for Method {
    fn default() -> Self {
        Method::Sph(SphTerms::default())
    }
}

impl Method {
    /// The shared terms.
    pub fn terms(&self) -> SphTerms {
        match *self {
            Method::Sph(t) => t,
            Method::Esph(e) => SphTerms {
                density: e.density,
                eos: e.eos,
                pressure: e.pressure,
                viscosity: e.viscosity,
                transport_velocity: e.transport_velocity,
                edac: e.edac,
                tensile: e.tensile,
                density_diffusion: e.density_diffusion,
                shifting: e.shifting,
            },
            Method::Asph(t) => t.terms(),
        }
    }

    /// The largest long semi-axis factor `a` a kernel of this method can take: `a_max` for
    /// eSPH with a stretch (`gain > 0`) and ASPH, 1 otherwise. Walls must be `a·h` thick.
    pub fn kernel_reach(&self) -> f64 {
        match self {
            Method::Esph(e) if e.gain > 0.0 => e.a_max.max(1.0),
            Method::Asph(t) => t.a_max.max(1.0),
            _ => 1.0,
        }
    }

    /// `"sph"`, `"esph"` or `"asph"`.
    pub fn name(&self) -> &'static str {
        match self {
            Method::Sph(_) => "sph",
            Method::Esph(_) => "esph",
            Method::Asph(_) => "asph",
        }
    }
}

fn density_bound() -> f64 {
    0.2
}
fn reorder_every() -> usize {
    25
}
fn dt_collapse() -> f64 {
    1e-3
}
fn skin() -> f64 {
    0.2
}

/// Run parameters that are not part of the method.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunConfig {
    /// Time integrator.
    #[serde(default)]
    pub integrator: Integrator,
    /// Step control.
    #[serde(default)]
    pub step: StepControl,
    /// Wall condition.
    #[serde(default)]
    pub wall: WallCondition,
    /// Stop as unstable when the compression `max (ρ/ρ₀ − 1)` exceeds this (default 0.2).
    #[serde(default = "density_bound")]
    pub density_error_bound: f64,
    /// Stop as unstable when an adaptive `Δt` falls below this fraction of the first one
    /// (default 1e-3).
    #[serde(default = "dt_collapse")]
    pub dt_collapse: f64,
    /// Reorder particles by cell every this many steps (0: never; default 25).
    #[serde(default = "reorder_every")]
    pub reorder_every: usize,
    /// Verlet skin as a fraction of the search reach (default 0.2; 0 rebuilds the cell-grid
    /// candidates every step). Results do not depend on it beyond round-off of the order.
    #[serde(default = "skin")]
    pub neighbour_skin: f64,
    /// Ramp gravity in over this time (Adami et al. 2012: `g(t) = g·½(sin((−½ + t/τ)π) + 1)`).
    #[serde(default)]
    pub gravity_ramp: Option<f64>,
    /// Evaluate each pair's kernel once per evaluation for every pass that shares it
    /// ([`pair_cache`], default on). Results are bit-identical either way (tested); off
    /// re-evaluates the kernel in each pass, for A/B timing. Not part of a study file.
    #[serde(skip, default = "cache_pair_kernels")]
    pub cache_pair_kernels: bool,
}

fn cache_pair_kernels() -> bool {
    true
}

impl Default for RunConfig {
    fn default() -> Self {
        Self {
            integrator: Integrator::default(),
            step: StepControl::default(),
            wall: WallCondition::default(),
            density_error_bound: density_bound(),
            dt_collapse: dt_collapse(),
            reorder_every: reorder_every(),
            neighbour_skin: skin(),
            gravity_ramp: None,
            cache_pair_kernels: cache_pair_kernels(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn methods_parse_tagged_and_reject_unknown_fields() {
        let m: Method = toml::from_str(
            r#"
            method = "esph"
            gain = 20.0
            density = { kind = "summation", kernel = "wendland_c2" }
            eos = { kind = "linear", sound = { c0 = 10.0 } }
            pressure = { form = "monaghan1992" }
            viscosity = { kind = "morris1997", nu = 1e-6 }
            pair_rule = "per_term"
            viscosity_mode = "isotropic"
            "#,
        )
        .unwrap();
        let Method::Esph(e) = m else { panic!("{m:?}") };
        assert_eq!(e.gain, 20.0);
        assert_eq!(e.a_max, 1.8);
        assert_eq!(e.pair_rule, PairRule::PerTerm);
        assert_eq!(e.pressure.kernel, KernelKind::Spiky);
        assert_eq!(e.density.kernel(), KernelKind::WendlandC2);
        let s: Method = toml::from_str("method = \"sph\"").unwrap();
        assert_eq!(s, Method::default());
        assert!(toml::from_str::<Method>("method = \"sph\"\ngain = 2.0").is_err());
        assert!(toml::from_str::<Method>("method = \"esph\"\ngian = 2.0").is_err());
        assert!(toml::from_str::<Method>("method = \"pcisph\"").is_err());
        let back: Method = toml::from_str(&toml::to_string(&m).unwrap()).unwrap();
        assert_eq!(back, m);
    }

    #[test]
    fn optional_terms_parse_and_stay_out_of_specs_without_them() {
        let m: Method = toml::from_str(
            r#"
            method = "esph"
            pressure = { form = "adami2013", kernel = "wendland_c2" }
            transport_velocity = { kind = "adami2013", background = 1.0, extra_stress = true }
            edac = { alpha = 0.5, subtract_mean = true }
            tensile = { kind = "monaghan2000", epsilon = 0.2, n = 4 }
            stretch_velocity = "transport"
            "#,
        )
        .unwrap();
        let Method::Esph(e) = m else { panic!("{m:?}") };
        assert_eq!(e.pressure.form, PressureForm::Adami2013);
        assert!(e.edac.is_some_and(|d| d.subtract_mean));
        assert_eq!(e.stretch_velocity, Some(StretchVelocity::Transport));
        assert!(matches!(
            m.terms().transport_velocity,
            Some(TransportVelocity::Adami2013 { .. })
        ));
        let back: Method = toml::from_str(&toml::to_string(&m).unwrap()).unwrap();
        assert_eq!(back, m);
        // Absent means off, and an existing spec serialises exactly as before.
        let plain = toml::to_string(&Method::Esph(EsphTerms::default())).unwrap();
        for key in ["transport_velocity", "edac", "tensile", "stretch_velocity"] {
            assert!(!plain.contains(key), "{plain}");
        }
        assert!(
            toml::from_str::<Method>("method = \"sph\"\nstretch_velocity = \"transport\"").is_err()
        );
        assert!(toml::from_str::<Method>("method = \"sph\"\nedac = { alfa = 1 }").is_err());
    }

    #[test]
    fn run_config_parses() {
        let c: RunConfig = toml::from_str(
            "integrator = \"leapfrog\"\nstep = { kind = \"fixed\", dt = 1e-4 }\nwall = \"free_slip\"",
        )
        .unwrap();
        assert_eq!(c.integrator, Integrator::Leapfrog);
        assert_eq!(c.step, StepControl::Fixed { dt: 1e-4 });
        assert!(toml::from_str::<RunConfig>("wal = \"free_slip\"").is_err());
    }
}
