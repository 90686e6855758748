//! Time integration and step control.
//!
//! - [`Integrator::SymplecticEuler`]: `v ← v + Δt a(xⁿ, vⁿ)`, `x ← x + Δt v` (the fractional
//!   step of Müller et al. 2003).
//! - [`Integrator::Leapfrog`]: kick-drift-kick, `v^{n+½} = vⁿ + ½Δt aⁿ`,
//!   `x^{n+1} = xⁿ + Δt v^{n+½}`, `v^{n+1} = v^{n+½} + ½Δt a^{n+1}`, with `a^{n+1}` evaluated
//!   at `(x^{n+1}, v^{n+½})`; one force evaluation per step.
//!
//! [`StepControl::Adaptive`] takes the smallest of (Monaghan 1992; Morris et al. 1997):
//!
//! ```text
//! CFL      Δt ≤ λ_c · b_min h / (c₀ + |v|_max)
//! viscous  Δt ≤ λ_ν · (b_min h)² / ν
//! force    Δt ≤ λ_f · sqrt(b_min h / |a|_max)
//! ```
//!
//! with `h` the support radius and `b_min = b(a_max)` the worst-case short semi-axis of eSPH
//! (1 for SPH). eSPH computes `Δt` first and then the shapes from that `Δt`: no fixed point.
//! Entry points: [`Integrator`], [`StepControl`], [`StepControl::dt`].

use serde::{Deserialize, Serialize};

/// Time integrator.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Integrator {
    /// Symplectic (semi-implicit) Euler.
    #[default]
    SymplecticEuler,
    /// Kick-drift-kick leapfrog.
    Leapfrog,
}

fn cfl() -> f64 {
    0.25
}
fn viscous() -> f64 {
    0.125
}
fn force() -> f64 {
    0.25
}

/// How `Δt` is chosen.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum StepControl {
    /// A fixed step.
    Fixed {
        /// `Δt`.
        dt: f64,
    },
    /// CFL, viscous and force limits with these factors.
    Adaptive {
        /// `λ_c` (default 0.25).
        #[serde(default = "cfl")]
        cfl: f64,
        /// `λ_ν` (default 0.125).
        #[serde(default = "viscous")]
        viscous: f64,
        /// `λ_f` (default 0.25).
        #[serde(default = "force")]
        force: f64,
    },
}

impl Default for StepControl {
    fn default() -> Self {
        StepControl::Adaptive {
            cfl: cfl(),
            viscous: viscous(),
            force: force(),
        }
    }
}

impl StepControl {
    /// `Δt` for length `b_min h`, sound speed `c0`, the largest speed and acceleration, and
    /// kinematic viscosity `nu` (0: no viscous limit).
    pub fn dt(&self, length: f64, c0: f64, v_max: f64, acc_max: f64, nu: f64) -> f64 {
        match *self {
            StepControl::Fixed { dt } => dt,
            StepControl::Adaptive {
                cfl,
                viscous,
                force,
            } => {
                let mut dt = cfl * length / (c0 + v_max);
                if nu > 0.0 {
                    dt = dt.min(viscous * length * length / nu);
                }
                if acc_max > 0.0 {
                    dt = dt.min(force * (length / acc_max).sqrt());
                }
                dt
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn adaptive_step_takes_the_tightest_limit() {
        let s = StepControl::default();
        assert!((s.dt(0.1, 10.0, 0.0, 0.0, 0.0) - 0.25 * 0.01).abs() < 1e-15);
        assert!((s.dt(0.1, 10.0, 0.0, 0.0, 1.0) - 0.125 * 0.01).abs() < 1e-15);
        assert!((s.dt(0.1, 1e6, 0.0, 1.0, 0.0) - 0.25 * 0.1 / 1e6).abs() < 1e-18);
        assert!((s.dt(0.1, 10.0, 0.0, 1e4, 0.0) - 0.25 * 1e-5f64.sqrt()).abs() < 1e-15);
        assert_eq!(
            StepControl::Fixed { dt: 0.5 }.dt(1.0, 1.0, 1.0, 1.0, 1.0),
            0.5
        );
    }
}
