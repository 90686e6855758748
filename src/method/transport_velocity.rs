//! The transport-velocity formulation: particles move with a transport velocity
//! `ṽ = v + δv` that differs from the momentum velocity `v` by a background-pressure
//! correction, which keeps the particle distribution regular without touching the momentum
//! equation's pressure (so the background pressure causes no force error).
//!
//! - [`TransportVelocity::Adami2013`] (Adami, Hu & Adams 2013, "A transport-velocity
//!   formulation for smoothed particle hydrodynamics", JCP 241:292, eq. 8 and 13), for
//!   confined flows, with `V = m/ρ` and `p_b = background·ρ₀c₀²`:
//!
//!   ```text
//!   (dṽ/dt − dv/dt)_i = −(p_b/m_i) Σ_j (V_i² + V_j²) ∇W_ij                  (eq. 13)
//!   a_i += (1/m_i) Σ_j (V_i² + V_j²) ½(A_i + A_j)·∇W_ij,   A = ρ v ⊗ (ṽ − v)  (eq. 8)
//!   ```
//!
//!   Adami et al. take `p_b` of the order of the EOS's reference pressure `ρ₀c₀²` (their
//!   Taylor–Green and cavity runs: `p_b = ρ₀c₀²`, with `χ = 0` in the EOS): `background = 1`.
//!
//! - [`TransportVelocity::Zhang2017`] (Zhang, Hu & Adams 2017, "A generalized
//!   transport-velocity formulation for smoothed particle hydrodynamics", JCP 337:216,
//!   eq. 17 and 22), which also serves free surfaces: the background pressure follows the
//!   local pressure, `p⁰_i = min(10|p_i|, p_ref)`, `p_ref = reference·ρ₀c₀²`, so that a
//!   surface particle (`p ≈ 0`) is not pulled outwards, and the correction uses the kernel
//!   `W̃` at half the support radius:
//!
//!   ```text
//!   (dṽ/dt − dv/dt)_i = −p⁰_i Σ_j (m_j/ρ_i²) ∇W̃_ij                         (eq. 22, sign as PySPH)
//!   a_i += Σ_j m_j (A_i/ρ_i² + A_j/ρ_j²)·∇W_ij                               (eq. 17)
//!   ```
//!
//! `(A·∇W)_α = A_αβ ∂_β W = ρ v_α (δv·∇W)`. The extra stress `A` is the momentum flux
//! carried by the difference between the two velocities; it is kept by default
//! (`extra_stress = true`) and can be dropped (Adami et al. show it matters little at
//! moderate Re; dropping it makes the scheme advect momentum with the wrong velocity).
//! Both forms of the `A` term are antisymmetric in the pair, so linear momentum is
//! conserved; the background term moves particles only.
//!
//! Integration: the kick of `fraction·Δt` sets `δv = fraction·Δt·(dṽ/dt − dv/dt)` and the
//! drift moves `x ← x + Δt (v + δv)` (Adami 2013 eq. 14: `ṽ^{n+½} = v^{n+½} + ½Δt (…)` with
//! kick-drift-kick; `ṽ = v + Δt (…)` with symplectic Euler). The gradients are the pair
//! rule's mean gradient `½(g_i + g_j)` of the pressure kernel, so eSPH's stretched kernels
//! enter as in every other pair term. Walls take part in the background sum (their particles
//! complete the lattice a fluid particle sees) but carry no `A`.
//!
//! ```toml
//! transport_velocity = { kind = "adami2013", background = 1.0, extra_stress = true }
//! transport_velocity = { kind = "zhang2017", reference = 1.0 }
//! ```
//!
//! Entry points: [`TransportVelocity`] (the spec), [`StretchVelocity`] (which velocity sets
//! eSPH's stretch), [`TransportRun`] (the run-time form and its pair sums).

use crate::kernel::{AnyKernel, KernelError, KernelKind};
use crate::math::Vector;
use serde::{Deserialize, Serialize};

fn one() -> f64 {
    1.0
}
fn yes() -> bool {
    true
}

/// The transport-velocity formulation, as named in method files.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum TransportVelocity {
    /// Adami, Hu & Adams 2013: constant background pressure (confined flows).
    Adami2013 {
        /// Background pressure `p_b` in units of `ρ₀c₀²` (default 1).
        #[serde(default = "one")]
        background: f64,
        /// Keep the extra stress `A = ρ v ⊗ (ṽ − v)` (default true).
        #[serde(default = "yes")]
        extra_stress: bool,
    },
    /// Zhang, Hu & Adams 2017 (GTVF): background `min(10|p_i|, p_ref)` (free surfaces too).
    Zhang2017 {
        /// `p_ref` in units of `ρ₀c₀²` (default 1).
        #[serde(default = "one")]
        reference: f64,
        /// Keep the extra stress `A = ρ v ⊗ (ṽ − v)` (default true).
        #[serde(default = "yes")]
        extra_stress: bool,
    },
}

impl TransportVelocity {
    /// Range check; `Err` names the key.
    pub fn check(&self) -> Result<(), String> {
        let (key, value) = match *self {
            TransportVelocity::Adami2013 { background, .. } => ("background", background),
            TransportVelocity::Zhang2017 { reference, .. } => ("reference", reference),
        };
        if value > 0.0 && value <= 100.0 {
            Ok(())
        } else {
            Err(format!(
                "transport_velocity.{key} = {value} is outside (0, 100] (units of ρ₀c₀²)"
            ))
        }
    }

    /// The run-time form for rest density `rho0`, sound speed `c0` and pressure kernel
    /// `kernel` at support `h` (Zhang's correction kernel is built at `h/2`).
    pub fn build<const D: usize>(
        &self,
        rho0: f64,
        c0: f64,
        kernel: KernelKind,
        h: f64,
    ) -> Result<TransportRun<D>, KernelError> {
        let scale = rho0 * c0 * c0;
        Ok(match *self {
            TransportVelocity::Adami2013 {
                background,
                extra_stress,
            } => TransportRun {
                pressure: background * scale,
                extra_stress,
                half: None,
            },
            TransportVelocity::Zhang2017 {
                reference,
                extra_stress,
            } => TransportRun {
                pressure: reference * scale,
                extra_stress,
                half: Some(kernel.build::<D>(0.5 * h)?),
            },
        })
    }
}

/// Which velocity sets eSPH's stretch.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StretchVelocity {
    /// The momentum velocity `v` (the default; the only one without a transport velocity).
    #[default]
    Momentum,
    /// The transport velocity `ṽ = v + δv` the particle actually moves with: the literal
    /// reading of "the focal distance is the distance travelled in one step" (needs a
    /// transport velocity).
    Transport,
    /// The Galilean-invariant variant of issue 14: the velocity relative to the
    /// neighbourhood's Shepard mean, `u_i = v_i − ū_i`,
    /// `ū_i = Σ_j W(|r_ij|, h) v_j / Σ_j W(|r_ij|, h)` over `i` itself and its fluid
    /// neighbours inside the round support `|r_ij| < h` (density kernel, walls left out).
    /// The mean is taken over the previous evaluation's neighbour lists and velocities (the
    /// shapes must exist before this evaluation's lists are built), so `u_i` lags one
    /// evaluation; the first evaluation has none and is isotropic. A uniform stream, or one
    /// accelerated uniformly, stretches nothing, whatever its speed in the lab frame: a
    /// kernel stretches along the particle's motion through its neighbours, not through the
    /// frame.
    Relative,
}

/// The run-time form of [`TransportVelocity`].
#[derive(Clone, Copy, Debug)]
pub struct TransportRun<const D: usize> {
    /// `p_b` (Adami) or `p_ref` (Zhang), absolute.
    pub pressure: f64,
    /// Whether the `A` term is on.
    pub extra_stress: bool,
    /// Zhang's half-support kernel (`None`: Adami).
    pub half: Option<AnyKernel<D>>,
}

/// The per-particle sums of the transport terms, accumulated over the neighbours of `i`.
#[derive(Clone, Copy, Debug)]
pub struct TransportSums<const D: usize> {
    /// `Σ_j (V_i² + V_j²) ∇W_ij` (Adami) or `Σ_j m_j ∇W̃_ij` (Zhang).
    pub background: Vector<D>,
    /// The `A` term's acceleration (without Adami's `1/m_i`).
    pub stress: Vector<D>,
}

impl<const D: usize> Default for TransportSums<D> {
    fn default() -> Self {
        Self {
            background: Vector::<D>::zeros(),
            stress: Vector::<D>::zeros(),
        }
    }
}

/// What one pair needs from particles `i` and `j`: volume `V = m/ρ`, mass, density,
/// momentum velocity and `δv = ṽ − v` (zero for walls).
#[derive(Clone, Copy, Debug)]
pub struct TransportParticle<const D: usize> {
    /// `V = m/ρ`.
    pub vol: f64,
    /// `m`.
    pub m: f64,
    /// `ρ`.
    pub rho: f64,
    /// `v`.
    pub v: Vector<D>,
    /// `ṽ − v`.
    pub dv: Vector<D>,
}

impl<const D: usize> TransportRun<D> {
    /// Adds pair `(i, j)` with the pair's mean gradient `g` of the pressure kernel at
    /// `r = x_i − x_j` (`ghalf`: Zhang's half-support gradient, evaluated by the caller
    /// only when [`TransportRun::half`] is set). `fluid_j`: whether `j` carries `A`.
    #[inline]
    pub fn add_pair(
        &self,
        sums: &mut TransportSums<D>,
        pi: &TransportParticle<D>,
        pj: &TransportParticle<D>,
        g: &Vector<D>,
        ghalf: &Vector<D>,
        fluid_j: bool,
    ) {
        let adami = self.half.is_none();
        let v2 = pi.vol * pi.vol + pj.vol * pj.vol;
        if adami {
            sums.background += g * v2;
        } else {
            sums.background += ghalf * pj.m;
        }
        if self.extra_stress && fluid_j {
            if adami {
                // ½(A_i + A_j)·g with A·g = ρ v (δv·g), times (V_i² + V_j²).
                let ag = pi.v * (pi.rho * pi.dv.dot(g)) + pj.v * (pj.rho * pj.dv.dot(g));
                sums.stress += ag * (0.5 * v2);
            } else {
                // m_j (A_i/ρ_i² + A_j/ρ_j²)·g with A/ρ² = v ⊗ δv / ρ.
                let ag = pi.v * (pi.dv.dot(g) / pi.rho) + pj.v * (pj.dv.dot(g) / pj.rho);
                sums.stress += ag * pj.m;
            }
        }
    }

    /// `(dṽ/dt − dv/dt, a_A)` of particle `i` (mass `m`, density `rho`, pressure `p`) from
    /// its sums.
    #[inline]
    pub fn finish(&self, sums: &TransportSums<D>, m: f64, rho: f64, p: f64) -> [Vector<D>; 2] {
        match self.half {
            None => [
                sums.background * (-self.pressure / m),
                sums.stress * (1.0 / m),
            ],
            Some(_) => {
                let p0 = (10.0 * p.abs()).min(self.pressure);
                [sums.background * (-p0 / (rho * rho)), sums.stress]
            }
        }
    }

    /// Zhang's half-support kernel gradient for the pair's geometry under `rule`
    /// (zero for Adami, which does not use it).
    #[inline]
    pub fn half_gradient<S: crate::method::SolverShape<D>>(
        &self,
        rule: crate::smoothing::PairRule,
        geometry: &crate::smoothing::PairGeometry<D>,
    ) -> Vector<D> {
        match &self.half {
            Some(k) => {
                let pk = S::pair_from(rule, k, geometry);
                (pk.grad_i + pk.grad_j) * 0.5
            }
            None => Vector::<D>::zeros(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_with_defaults_and_rejects_unknown_keys() {
        let t: TransportVelocity = toml::from_str("kind = \"adami2013\"").unwrap();
        assert_eq!(
            t,
            TransportVelocity::Adami2013 {
                background: 1.0,
                extra_stress: true
            }
        );
        let z: TransportVelocity =
            toml::from_str("kind = \"zhang2017\"\nreference = 2.0\nextra_stress = false").unwrap();
        assert!(matches!(
            z,
            TransportVelocity::Zhang2017 {
                reference: 2.0,
                extra_stress: false
            }
        ));
        assert!(
            toml::from_str::<TransportVelocity>("kind = \"adami2013\"\nbackgrund = 1").is_err()
        );
        assert!(
            TransportVelocity::Adami2013 {
                background: 0.0,
                extra_stress: true
            }
            .check()
            .unwrap_err()
            .contains("transport_velocity.background")
        );
    }

    /// The extra stress of a pair is antisymmetric under `i ↔ j` (both forms), so it
    /// conserves linear momentum; the background sum of a pair is odd in `r`.
    #[test]
    fn pair_terms_are_antisymmetric() {
        let a = TransportParticle::<2> {
            vol: 0.011,
            m: 1.1,
            rho: 1.02,
            v: Vector::<2>::new(0.3, -0.7),
            dv: Vector::<2>::new(0.01, 0.02),
        };
        let b = TransportParticle::<2> {
            vol: 0.009,
            m: 0.9,
            rho: 0.98,
            v: Vector::<2>::new(-0.2, 0.4),
            dv: Vector::<2>::new(-0.03, 0.005),
        };
        let g = Vector::<2>::new(1.3, -0.4);
        for half in [None, Some(KernelKind::WendlandC2.build::<2>(0.5).unwrap())] {
            let run = TransportRun::<2> {
                pressure: 100.0,
                extra_stress: true,
                half,
            };
            let (mut sij, mut sji) = (TransportSums::default(), TransportSums::default());
            run.add_pair(&mut sij, &a, &b, &g, &g, true);
            run.add_pair(&mut sji, &b, &a, &(-g), &(-g), true);
            // Force on i is m_i a_i: Adami's sums carry 1/m_i, Zhang's m_j.
            let (fi, fj) = if run.half.is_none() {
                (sij.stress, sji.stress)
            } else {
                (sij.stress * a.m, sji.stress * b.m)
            };
            assert!((fi + fj).norm() < 1e-15, "{fi} {fj}");
        }
    }
}
