//! ASPH, adaptive SPH with tensor smoothing (Shapiro, Martel, Villumsen & Owen 1996; Owen,
//! Villumsen, Shapiro & Martel 1998): each fluid particle carries a smoothing tensor, the
//! transform `G_i` of a [`SmoothingTensor`] (`det G = 1`), that follows the local deformation
//! of the flow and relaxes towards the shape of its neighbourhood. It is the established
//! rival of eSPH's velocity-stretched kernel: both enter every pass through the same kernel
//! shape and pair rules.
//!
//! **Evolution** (Owen et al. 1998, §2.2: the ellipse `|G r| = 1` is a material ellipse of the
//! velocity field, `dG/dt = −G ∂v/∂x` with the rotation term that keeps `G` symmetric). We
//! advance the metric `M = GᵀG`, which is all the kernel sees and is symmetric by
//! construction, so no rotation term is needed: over a step with the velocity gradient
//! `L_i = ∂v/∂x` held fixed, a point `r` moves to `F r`, `F = I + Δt L_i`, and
//!
//! ```text
//! M_i ← F⁻ᵀ M_i F⁻¹,       dM/dt = −(Lᵀ M + M L) + O(Δt),
//! ```
//!
//! which is Owen's symmetric-`G` equation with its rotation term, exact for the discrete map
//! `x ← x + Δt L x`, and keeps `M` positive-definite. `L_i` is the first-order-consistent
//! gradient of the renormalisation pass (`B_i` as in [`super::renormalisation`]):
//! `L_i = [Σ_j (v_j − v_i) ⊗ ∇_i W_ij V_j] B_i⁻¹`, exact for a linear field, with `B_i⁻¹`
//! dropped where `B_i` is nearly singular (`λ_min ≤` [`INVERT_ABOVE`]).
//!
//! **Ideal shape** (the second-moment idea of later ASPH codes, e.g. Spheral's
//! `ASPHSmoothingScale` by J. M. Owen, LLNL, which is newer than the 1998 paper, whose ideal
//! `H` fixes the scale only; the form below is ours): the second moment of the neighbours'
//! *directions* seen through a trial transform `G`, weighted towards the nearest shells,
//!
//! ```text
//! ψ(G) = Σ_j ϖ(|G r_ij|/R) η̂_ij η̂_ijᵀ,  η = G r_ij,  ϖ(s) = (1 − s²)³ for s < 1,  R = 2Δx,
//! G_{k+1}² ∝ G_k ψ̂(G_k) G_k   (ψ̂ = ψ/det(ψ)^(1/D)),   G_0 = I,   M_ideal = G_K²,  K = 4,
//! ```
//!
//! which lengthens the kernel where the neighbours seen through it are sparse and shortens
//! it where they crowd. On an affine image `A·Λ` of a square or hexagonal lattice `Λ`,
//! `G = A⁻¹` (normalised) is the attracting fixed point of the iteration (the neighbours seen
//! through it form `Λ`, whose moment is isotropic); the iteration converges linearly (rate
//! ≈ 0.45 at `R = 2Δx`), so `K = 4` steps from the round kernel recover a stretch of 1.1–1.6
//! to within 1.1 % (tested). The vote is *absolute*, a function of the neighbourhood alone:
//! in a continuum every `G` is a fixed point (the moment of directions is isotropic
//! whatever `G`), so a vote relative to the particle's current shape (one step of the
//! iteration from `G_i`) has no restoring force, and the sampling noise of a disordered
//! neighbourhood (`~1/√N` per step) random-walks the shapes to the cap: measured, the
//! Taylor–Green vortex at nx = 25 reached mean a 1.77 of 1.8 that way. `R` is a fixed
//! `2Δx`, not the support: the discreteness the vote reads fades as the weight spans more
//! shells (at `R = 3Δx`, 4 steps recover only 1.19 of a 1.3 stretch). The vote sees the pairs
//! in the neighbour lists (inside either particle's support). Fewer than `D` independent
//! neighbours (`ψ` singular) end the iteration at the current `G_k`.
//!
//! **Update**, once per step after the drift: `M̂` normalised to `det = 1`,
//!
//! ```text
//! M_i ← (1 − ω) M̂_evolved + ω M̂_ideal,     then det G = 1 and a, 1/b ≤ a_max,
//! ```
//!
//! with `ω = relaxation` per step (default 0.2, the lower end of Spheral's blend weight
//! `0.2(1 + s)`). `ω = 0` is Owen 1998's evolution alone; `ω = 1` takes the neighbourhood's
//! shape every step. **Scale** ([`AsphScale`]): by default `det G = 1` keeps the kernel's
//! volume (and so the neighbour count at `ρ₀`) that of SPH, and the constant volume lets the
//! cap `a_max` compare with eSPH's directly. `scale = "density"` sets `det G = ρ_i/ρ₀` after
//! the shape, Owen 1998's neighbour-count target for particles of equal mass: a weakly
//! compressible liquid keeps `|ρ/ρ₀ − 1|` within a few per cent, so it moves the kernel's
//! volume by the same few per cent. The kernel is `det G · w(|G r|)` either way. It needs a
//! gradient-based viscosity (Morris 1997 or Monaghan 1992): the Müller 2003 Laplacian
//! kernel's value, read at `q = |G r|`, would miss the scale's `det G^(2/D)`. The semi-axes
//! are clamped into `[b(a_max), a_max]` (eSPH's short axis at the cap, `b = a^(−1/(D−1))`),
//! the cap winning over the scale where they conflict. Measured (full profiles): in the
//! Taylor–Green vortex, the dam break and the hydrostatic column the density scale moves the
//! headline metrics by less than the seed-to-seed scatter (`studies/*.toml`, groups
//! `asph_scale`).
//! Shifting regularises the particle distribution and so pulls the ideal shape towards the
//! round one: run ASPH with and without it.
//!
//! **What the vote does in a liquid (measured, quick profiles).** It is stable on a lattice
//! and reads a lattice's stretch, but a liquid's particles are disordered: the vote's
//! `~1/√N` sampling noise is read as anisotropy, the stretched kernels push the particles
//! into the shape they vote for, and the kernels drift towards the cap. A hydrostatic
//! column at rest (Wendland C2, 3.6Δx) reached mean a 1.47 and a pressure error of 0.23 ρ₀gH
//! with relaxation 0.2, and went unstable at t = 3.54 with relaxation 1; the evolution alone
//! kept a = 1.01 and SPH's pressure error (0.017). In shear the evolution alone has no
//! bound but the cap (Poiseuille: mean a 1.68). The cap therefore decides ASPH's shapes in
//! every flow tried; the studies run eSPH's 1.8 and smaller caps.
//!
//! With `a_max = 1` every shape is the exact identity and ASPH is bit-identical to SPH
//! (tested). Entry points: [`AsphTerms`] (the method spec), [`AsphRun`] with
//! [`AsphRun::update`], and the pure steps [`deformed_metric`] and [`ideal_metric`].

use super::Density;
use super::renormalisation::{INVERT_ABOVE, inverse, min_eigenvalue};
use super::{
    DensityDiffusion, Edac, Eos, Pressure, Shifting, SphTerms, TensileControl, TransportVelocity,
    Viscosity, ViscosityMode,
};
use crate::math::{Tensor, Vector, determinant};
use crate::smoothing::{KernelShape, PairRule, SmoothingTensor};
use serde::{Deserialize, Serialize};

fn a_max() -> f64 {
    1.8
}
fn relaxation() -> f64 {
    0.2
}

/// How ASPH sets the kernel's scale, `det G` (the shape, [`AsphRun::update`], sets its axes).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AsphScale {
    /// `det G = 1`: SPH's kernel volume whatever the density (the default).
    #[default]
    Unit,
    /// `det G = ρ_i/ρ₀`: the kernel's volume `h^D/det G` follows the particle's volume
    /// `m/ρ_i`, so the mass inside the kernel, and with equal masses the neighbour count,
    /// stays that of the fluid at rest: Owen et al. 1998's neighbour-count target for the
    /// ideal `H` (`h ∝ (m/ρ)^(1/D)`, the variable-`h` rule of Springel & Hernquist 2002), set
    /// exactly each step rather than relaxed, as far as the cap on the semi-axes allows. The
    /// reported `a` is then the long semi-axis with the scale in it (below 1 for a round
    /// kernel in compressed fluid).
    Density,
}

/// ASPH: the SPH terms plus the smoothing tensor's options.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AsphTerms {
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
    /// Cap on the long semi-axis factor (default 1.8, eSPH's), and `b ≥ b(a_max)`.
    #[serde(default = "a_max")]
    pub a_max: f64,
    /// `ω`, the weight of the ideal shape per step (default 0.2; 0: evolution only).
    #[serde(default = "relaxation")]
    pub relaxation: f64,
    /// The kernel's scale (default `unit`, `det G = 1`).
    #[serde(default)]
    pub scale: AsphScale,
    /// How two shapes share a pair.
    #[serde(default)]
    pub pair_rule: PairRule,
    /// Viscous kernel under the transform.
    #[serde(default)]
    pub viscosity_mode: ViscosityMode,
}

impl AsphTerms {
    /// The shared terms.
    pub fn terms(&self) -> SphTerms {
        SphTerms {
            density: self.density,
            eos: self.eos,
            pressure: self.pressure,
            viscosity: self.viscosity,
            transport_velocity: self.transport_velocity,
            edac: self.edac,
            tensile: self.tensile,
            density_diffusion: self.density_diffusion,
            shifting: self.shifting,
        }
    }

    /// ASPH with the given SPH terms and options, metric viscosity.
    pub fn from_sph(t: SphTerms, a_max: f64, relaxation: f64, pair_rule: PairRule) -> Self {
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
            a_max,
            relaxation,
            scale: AsphScale::Unit,
            pair_rule,
            viscosity_mode: ViscosityMode::default(),
        }
    }
}

/// The vote runs only where the neighbourhood is centred: `h·|Σ_j V_j ∇_i W_ij| ≤
/// VOTE_CENTRED` (the sum vanishes for any centrally symmetric neighbourhood, a stretched
/// lattice included, and is of order 1 at a free surface: Marrone et al. 2010's normal before
/// renormalisation). Near a free surface the neighbours in the surface's own row are all
/// present while those across it are halved, so the moment of directions reads the surface
/// as a stretch along it.
pub const VOTE_CENTRED: f64 = 0.2;

/// The fixed-point steps of the ideal-shape vote.
pub const VOTE_ITERATIONS: usize = 4;

/// The vote's radius `R` over the particle spacing.
pub const VOTE_RADIUS_OVER_DX: f64 = 2.0;

/// The run-time part of ASPH: the cap, the relaxation weight and the scale rule.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AsphRun {
    /// Cap on the semi-axes.
    pub a_max: f64,
    /// `ω` per step.
    pub relaxation: f64,
    /// How `det G` is set.
    pub scale: AsphScale,
}

impl AsphRun {
    /// From the spec, or an error naming the bad value.
    pub fn new(t: &AsphTerms) -> Result<Self, String> {
        if !(t.a_max >= 1.0 && t.a_max.is_finite()) {
            return Err(format!("ASPH a_max = {} must be ≥ 1 and finite", t.a_max));
        }
        if !(0.0..=1.0).contains(&t.relaxation) {
            return Err(format!(
                "ASPH relaxation = {} must be in [0, 1]",
                t.relaxation
            ));
        }
        if t.scale == AsphScale::Density && matches!(t.viscosity, Viscosity::Muller2003 { .. }) {
            return Err(
                "ASPH scale = \"density\" needs viscosity morris1997 or monaghan1992: \
                 the muller2003 Laplacian kernel does not carry the scale's factor"
                    .into(),
            );
        }
        Ok(Self {
            a_max: t.a_max,
            relaxation: t.relaxation,
            scale: t.scale,
        })
    }

    /// The next shape of a particle with shape `s`, velocity gradient `l`, ideal metric
    /// `ideal` ([`Self::vote`]; `None`: no vote, the evolution alone) and density ratio
    /// `ρ_i/ρ₀` (read by [`AsphScale::Density`] only) over a step `dt` (see the module doc).
    /// A step that would make the metric singular (`det F ≤ 0`: the flow folds the kernel
    /// within one step) keeps the shape.
    pub fn update<const D: usize>(
        &self,
        s: &SmoothingTensor<D>,
        l: &Tensor<D>,
        ideal: Option<&Tensor<D>>,
        density_ratio: f64,
        dt: f64,
    ) -> SmoothingTensor<D> {
        let Some(evolved) = deformed_metric(s.metric(), l, dt) else {
            return *s;
        };
        let w = self.relaxation;
        let m = match ideal {
            Some(ideal) if w > 0.0 => unit_determinant(&evolved) * (1.0 - w) + ideal * w,
            _ => unit_determinant(&evolved),
        };
        match self.scale {
            AsphScale::Unit => SmoothingTensor::from_metric(&m, self.a_max),
            AsphScale::Density => {
                SmoothingTensor::from_metric_with_det(&m, self.a_max, density_ratio)
            }
        }
        .unwrap_or(*s)
    }
}

/// `F⁻ᵀ M F⁻¹` with `F = I + Δt L`: the metric of the material ellipse after one step of the
/// velocity gradient `L` (`None` when `det F ≤ 0`).
pub fn deformed_metric<const D: usize>(m: &Tensor<D>, l: &Tensor<D>, dt: f64) -> Option<Tensor<D>> {
    let f = Tensor::<D>::identity() + l * dt;
    if determinant(&f).is_nan() || determinant(&f) <= 0.0 {
        return None;
    }
    let f_inv = inverse(&f)?;
    let out = f_inv.transpose() * m * f_inv;
    Some((out + out.transpose()) * 0.5)
}

impl AsphRun {
    /// The ideal metric `M_ideal` of a particle whose neighbours lie at `r` (each
    /// `x_i − x_j`), at spacing `dx`: [`VOTE_ITERATIONS`] steps of the direction-moment
    /// iteration from the round kernel, each capped like a shape (see the module doc).
    pub fn vote<'a, const D: usize>(
        &self,
        r: impl Iterator<Item = &'a Vector<D>> + Clone,
        dx: f64,
    ) -> Tensor<D> {
        let radius = VOTE_RADIUS_OVER_DX * dx;
        let mut shape = SmoothingTensor::<D>::isotropic();
        for _ in 0..VOTE_ITERATIONS {
            let psi = direction_moment(&shape.h_matrix(), r.clone(), radius);
            match ideal_metric(&shape, &psi)
                .and_then(|m| SmoothingTensor::from_metric(&m, self.a_max))
            {
                Some(next) => shape = next,
                None => break,
            }
        }
        *shape.metric()
    }
}

/// `ψ(G) = Σ ϖ(|G r|/R) η̂ η̂ᵀ` over the neighbour offsets `r`, `ϖ(s) = (1 − s²)³` for `s < 1`.
pub fn direction_moment<'a, const D: usize>(
    g: &Tensor<D>,
    r: impl Iterator<Item = &'a Vector<D>>,
    radius: f64,
) -> Tensor<D> {
    let inv_r2 = 1.0 / (radius * radius);
    let mut psi = Tensor::<D>::zeros();
    for rj in r {
        let eta = g * rj;
        let q2 = eta.norm_squared();
        let s2 = q2 * inv_r2;
        if s2 < 1.0 && q2 > 0.0 {
            let w = (1.0 - s2).powi(3);
            psi += eta * eta.transpose() * (w / q2);
        }
    }
    psi
}

/// One step of the vote: `G ψ̂ G` normalised to `det = 1` for the shape `s`, or `None` when
/// `ψ` is singular or not finite (fewer than `D` independent neighbours).
pub fn ideal_metric<const D: usize>(s: &SmoothingTensor<D>, psi: &Tensor<D>) -> Option<Tensor<D>> {
    let scale = psi.trace().abs();
    if !(scale > 0.0 && scale.is_finite()) || min_eigenvalue(psi) <= 1e-9 * scale {
        return None;
    }
    let g = s.h_matrix();
    let m = g * unit_determinant(&((psi + psi.transpose()) * 0.5)) * g;
    Some(unit_determinant(&((m + m.transpose()) * 0.5)))
}

/// `m / det(m)^(1/D)` (symmetric positive-definite `m`).
fn unit_determinant<const D: usize>(m: &Tensor<D>) -> Tensor<D> {
    m * determinant(m).powf(-1.0 / D as f64)
}

/// The velocity gradient from its raw sum `A = Σ_j (v_j − v_i) ⊗ ∇_i W_ij V_j` and
/// `B = Σ_j r_ji ⊗ ∇_i W_ij V_j`: `A B⁻¹`, or `A` where `B` is nearly singular.
pub fn velocity_gradient<const D: usize>(a: &Tensor<D>, b: &Tensor<D>) -> Tensor<D> {
    if min_eigenvalue(b) > INVERT_ABOVE
        && let Some(b_inv) = inverse(b)
    {
        a * b_inv
    } else {
        *a
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Owen 1998's evolution with the relaxation off follows a material ellipse in a pure
    /// strain `L = diag(ε, −ε)`: the long semi-axis is `e^{εt}` in the limit. One step gives
    /// the axis ratio `sqrt((1 + εΔt)/(1 − εΔt)) = e^{εΔt}(1 + O(Δt³))` once `det G = 1` is
    /// restored, so for this flow the update is second order: the error falls 4× when the
    /// step halves.
    #[test]
    fn the_evolution_follows_a_material_ellipse_in_a_pure_strain() {
        let eps = 0.5;
        let l = Tensor::<2>::new(eps, 0.0, 0.0, -eps);
        let run = AsphRun {
            a_max: 10.0,
            relaxation: 0.0,
            scale: AsphScale::Unit,
        };
        let t_end = 0.6;
        let error = |steps: usize| {
            let dt = t_end / steps as f64;
            let mut s = SmoothingTensor::<2>::isotropic();
            for _ in 0..steps {
                s = run.update(&s, &l, None, 1.0, dt);
            }
            // Exact: the ellipse stretches by e^{εt} along x, so a = e^{εt}.
            (s.a() - (eps * t_end).exp()).abs()
        };
        let (e1, e2) = (error(50), error(100));
        assert!(e1 < 1e-4, "{e1}");
        assert!((e1 / e2 - 4.0).abs() < 0.2, "order: {e1} / {e2}");
    }

    /// A rotation keeps the shape's axes attached to the material: a solid-body rotation by
    /// θ turns the long axis by θ (the rotation term of Owen 1998).
    #[test]
    fn a_rigid_rotation_turns_the_axes_with_the_material() {
        let run = AsphRun {
            a_max: 10.0,
            relaxation: 0.0,
            scale: AsphScale::Unit,
        };
        let m = Tensor::<2>::from_diagonal(&Vector::<2>::new(1.0 / 4.0, 4.0));
        let mut s = SmoothingTensor::<2>::from_metric(&m, 10.0).unwrap();
        let omega = 1.0;
        let l = Tensor::<2>::new(0.0, -omega, omega, 0.0);
        let steps = 2000;
        for _ in 0..steps {
            s = run.update(&s, &l, None, 1.0, 0.5 / steps as f64);
        }
        // After θ = 0.5 rad the long axis (2 h) points along (cos θ, sin θ).
        let u = Vector::<2>::new(0.5f64.cos(), 0.5f64.sin());
        assert!(
            (s.q2(&(u * 2.0)) - 1.0).abs() < 2e-3,
            "{}",
            s.q2(&(u * 2.0))
        );
        assert!((s.a() - 2.0).abs() < 2e-3);
    }

    /// The density scale needs a gradient-based viscosity.
    #[test]
    fn the_density_scale_refuses_the_laplacian_kernel_viscosity() {
        let mut t = AsphTerms::from_sph(SphTerms::default(), 1.8, 0.2, PairRule::Average);
        t.scale = AsphScale::Density;
        t.viscosity = Viscosity::Muller2003 { nu: 1e-3 };
        let err = AsphRun::new(&t).unwrap_err();
        assert!(err.contains("scale") && err.contains("muller2003"), "{err}");
        t.viscosity = Viscosity::Morris1997 { nu: 1e-3, eta: 0.1 };
        assert_eq!(AsphRun::new(&t).unwrap().scale, AsphScale::Density);
    }

    /// The vote's oracle: lattices stretched by `s` along an oblique axis, the neighbour
    /// offsets listed by brute force; the vote must recover the stretch (`a = s` along the
    /// axis) to within 1.5 % (4 linear steps at rate ≈ 0.45 from the round kernel).
    #[test]
    fn the_vote_recovers_a_rotated_stretch() {
        let theta = 0.5f64;
        let axis = Vector::<2>::new(theta.cos(), theta.sin());
        let across = Vector::<2>::new(-theta.sin(), theta.cos());
        let run = AsphRun {
            a_max: 1.8,
            relaxation: 1.0,
            scale: AsphScale::Unit,
        };
        let dx = 0.1;
        for s in [1.1, 1.3, 1.6] {
            let sites: Vec<Vector<2>> = (-9i32..=9)
                .flat_map(|i| (-9i32..=9).map(move |j| (i, j)))
                .filter(|&(i, j)| (i, j) != (0, 0))
                .map(|(i, j)| (axis * (i as f64 * s) + across * (j as f64 / s)) * dx)
                .collect();
            let shape =
                SmoothingTensor::<2>::from_metric(&run.vote(sites.iter(), dx), 1.8).unwrap();
            assert!(
                (shape.a() / s - 1.0).abs() < 0.015,
                "s = {s}: a = {}",
                shape.a()
            );
            // The long semi-axis a·h lies along the stretch: q = 1 at r = a·h·axis.
            let q2 = shape.q2(&(axis * shape.a()));
            assert!((q2 - 1.0).abs() < 1e-9, "s = {s}: q² = {q2} along the axis");
        }
        // The round lattice votes for the round kernel.
        let square: Vec<Vector<2>> = (-4i32..=4)
            .flat_map(|i| (-4i32..=4).map(move |j| Vector::<2>::new(i as f64, j as f64) * dx))
            .filter(|r| r.norm() > 0.0)
            .collect();
        let m = run.vote(square.iter(), dx);
        assert!((m - Tensor::<2>::identity()).norm() < 1e-12, "{m}");
    }
}
