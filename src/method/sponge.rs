//! A velocity-relaxation (sponge) zone: the driving of a periodic channel towards a uniform
//! stream, as used for flow past bodies in periodic boxes.
//!
//! Inside the slab `x₀ ≤ x₀' < x₀ + L_s` along `e₀` (measured periodically), fluid particles
//! feel the relaxation acceleration
//!
//! ```text
//! a_s(x, v, t) = σ(x) (u_target(t) − v) / τ,   σ(x) = sin²(π (x₀' − x₀) / L_s),
//! u_target(t) = U e₀ + δ U sin(π t / T_p) e₁   for t < T_p, else U e₀,
//! ```
//!
//! a smooth ramp in and out of the zone (no jump in forcing at its edges) with relaxation time
//! `τ`. In a periodic channel the zone both drives the mass flux (to `U` per unit width, by
//! continuity everywhere) and wipes out the wake before it re-enters upstream of the body: a
//! disturbance crossing the zone at speed `U` is damped by `exp(−L_s/(2Uτ))`. The optional
//! transverse pulse `δ` (a brief change of incidence) breaks the symmetry of the start so that
//! vortex shedding sets in within a few convective times instead of growing from round-off.
//! The idea is the relaxation ("sponge", "fringe") zone of spectral channel codes (Nordström,
//! Nordin & Henningson 1999, SIAM J. Sci. Comput. 20:1365), applied per particle.
//!
//! Explicit integration of the relaxation alone is stable for `Δt < 2τ` (forward Euler on
//! `v̇ = −v/τ`); the acoustic step of weakly compressible SPH is far below that for any
//! relaxation time of a convective scale.
//!
//! **Density relaxation** (optional, continuity density only): the zone also relaxes the
//! density towards the rest density,
//!
//! ```text
//! (dρ/dt)_s = σ(x) (ρ₀ − ρ) / τ_ρ,
//! ```
//!
//! the sponge layer of compressible-flow codes, which damps every variable of the wave
//! towards the target state (Israeli & Orszag 1981, J. Comput. Phys. 41:115; Colonius 2004,
//! Annu. Rev. Fluid Mech. 36:315). Relaxing the velocity alone absorbs little of a sound wave:
//! at `c₀ = 10 U` a wave crosses the `1.5 D` zone in `0.15 D/U`, keeping `exp(−½·0.15/τ)` =
//! 47 % of its velocity at `τ = 0.1`, and the density part is untouched. In a periodic box the
//! sound that the body and its wake radiate then stays in the box; `τ_ρ ≪ L_s/c₀` absorbs it.
//! Forward Euler on `ρ̇ = −(ρ − ρ₀)/τ_ρ` is stable for `Δt < 2τ_ρ`.
//!
//! Entry points: [`Sponge`], [`Sponge::acceleration`], [`Sponge::density_rate`].

use crate::math::Vector;

/// The relaxation zone of a periodic channel, along `e₀`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sponge<const D: usize> {
    /// Start `x₀` of the zone.
    pub start: f64,
    /// Length `L_s`.
    pub length: f64,
    /// Period of the box along `e₀` (for the periodic distance from `x₀`).
    pub period: f64,
    /// Stream speed `U`.
    pub speed: f64,
    /// Relaxation time `τ`.
    pub tau: f64,
    /// Transverse pulse amplitude `δ` (fraction of `U`).
    pub pulse: f64,
    /// Pulse duration `T_p` (0: none).
    pub pulse_time: f64,
    /// Density relaxation time `τ_ρ` (`None`: the zone relaxes the velocity only).
    pub density_tau: Option<f64>,
}

impl<const D: usize> Sponge<D> {
    /// Range checks; `Err` names the field.
    pub fn check(&self) -> Result<(), String> {
        if !(self.length > 0.0 && self.length < self.period) {
            return Err(format!(
                "sponge length {} must lie in (0, period {})",
                self.length, self.period
            ));
        }
        if !(self.tau > 0.0 && self.speed.is_finite() && self.pulse.is_finite()) {
            return Err(format!("sponge τ = {} must be > 0", self.tau));
        }
        if let Some(t) = self.density_tau
            && !(t > 0.0 && t.is_finite())
        {
            return Err(format!("sponge density τ_ρ = {t} must be > 0"));
        }
        if self.pulse_time.is_nan() || self.pulse_time < 0.0 {
            return Err(format!("pulse time {} must be ≥ 0", self.pulse_time));
        }
        Ok(())
    }

    /// The target velocity `u_target(t)`.
    pub fn target(&self, t: f64) -> Vector<D> {
        let mut u = Vector::<D>::zeros();
        u[0] = self.speed;
        if D > 1 && t < self.pulse_time {
            u[1] = self.pulse * self.speed * (std::f64::consts::PI * t / self.pulse_time).sin();
        }
        u
    }

    /// The zone weight `σ(x)` in `[0, 1]`.
    pub fn weight(&self, x: &Vector<D>) -> f64 {
        let s = (x[0] - self.start).rem_euclid(self.period);
        if s < self.length {
            (std::f64::consts::PI * s / self.length).sin().powi(2)
        } else {
            0.0
        }
    }

    /// `a_s = σ(x)(u_target − v)/τ` for a particle at `x` with velocity `v`, given the
    /// target of this time.
    #[inline]
    pub fn acceleration(&self, target: &Vector<D>, x: &Vector<D>, v: &Vector<D>) -> Vector<D> {
        let w = self.weight(x);
        if w > 0.0 {
            (target - v) * (w / self.tau)
        } else {
            Vector::<D>::zeros()
        }
    }

    /// `(dρ/dt)_s = σ(x)(ρ₀ − ρ)/τ_ρ` for a particle at `x` of density `rho` (0 without
    /// density relaxation).
    #[inline]
    pub fn density_rate(&self, x: &Vector<D>, rho: f64, rho0: f64) -> f64 {
        match self.density_tau {
            Some(tau) => {
                let w = self.weight(x);
                if w > 0.0 { w * (rho0 - rho) / tau } else { 0.0 }
            }
            None => 0.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sponge() -> Sponge<2> {
        Sponge {
            start: 9.0,
            length: 2.0,
            period: 10.0,
            speed: 1.5,
            tau: 0.1,
            pulse: 0.2,
            pulse_time: 4.0,
            density_tau: None,
        }
    }

    #[test]
    fn weight_is_a_smooth_periodic_bump() {
        let s = sponge();
        let at = |x: f64| s.weight(&Vector::<2>::new(x, 0.3));
        assert_eq!(at(5.0), 0.0);
        assert!(at(9.0).abs() < 1e-15);
        // The middle of the zone is at x = 10 ≡ 0 (periodic).
        assert!((at(0.0) - 1.0).abs() < 1e-12);
        assert!((at(10.0) - 1.0).abs() < 1e-12);
        assert!((at(9.5) - 0.5).abs() < 1e-12);
        assert!((at(0.5) - 0.5).abs() < 1e-12);
        assert!(s.check().is_ok());
        assert!(Sponge::<2> { tau: 0.0, ..s }.check().is_err());
        assert!(
            Sponge::<2> {
                density_tau: Some(0.0),
                ..s
            }
            .check()
            .is_err()
        );
        assert!(Sponge::<2> { length: 10.0, ..s }.check().is_err());
    }

    #[test]
    fn target_has_the_pulse_then_the_stream() {
        let s = sponge();
        let u = s.target(2.0);
        assert_eq!(u[0], 1.5);
        assert!((u[1] - 0.3).abs() < 1e-12);
        assert_eq!(s.target(4.0)[1], 0.0);
        let a = s.acceleration(
            &s.target(5.0),
            &Vector::<2>::new(0.0, 0.0),
            &Vector::zeros(),
        );
        assert!((a - Vector::<2>::new(15.0, 0.0)).norm() < 1e-12);
    }

    #[test]
    fn density_relaxes_to_rest_inside_the_zone_only() {
        let s = Sponge::<2> {
            density_tau: Some(0.01),
            ..sponge()
        };
        let at = |x: f64, rho: f64| s.density_rate(&Vector::<2>::new(x, 0.3), rho, 1.0);
        assert!((at(0.0, 1.02) + 2.0).abs() < 1e-12);
        assert!((at(9.5, 0.99) - 0.5).abs() < 1e-12);
        assert_eq!(at(5.0, 1.02), 0.0);
        assert_eq!(sponge().density_rate(&Vector::<2>::zeros(), 1.02, 1.0), 0.0);
    }
}
