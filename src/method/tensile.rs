//! Tensile-instability control: what keeps particles from clumping where the pressure is
//! negative (the recirculation bubble behind a cylinder, vortex cores). Where `p < 0` the
//! standard pressure force `−m_j (p_i/ρ_i² + p_j/ρ_j²) ∇W_ij` is attractive between
//! neighbours, and on a lattice that attraction is unstable (Swegle et al. 1995).
//!
//! - [`TensileControl::Monaghan2000`] (Monaghan 2000, "SPH without a tensile instability",
//!   JCP 159:290), in its tension-only fluid form: a repulsive artificial stress in the pair term,
//!
//!   ```text
//!   a_i −= Σ_j m_j (R_i + R_j) f_ijⁿ ∇W_ij,  f_ij = W_ij / W(Δx),
//!   R_i = ε |p_i|/ρ_i² if p_i < 0, else 0,
//!   ```
//!
//!   with Monaghan's `ε = 0.2`, `n = 4`; `W` is the pressure kernel (for eSPH the pair
//!   rule's value, made pair-symmetric under `per_term`, and its mean gradient) and `Δx` the
//!   initial particle spacing. The pair term is
//!   antisymmetric: linear momentum is conserved.
//!
//! - [`TensileControl::Sun2018`] (the tensile-instability control of δ⁺-SPH, Sun, Colagrossi,
//!   Marrone, Antuono & Zhang 2018, "Multi-resolution Delta-plus-SPH with tensile instability
//!   control", Comput. Phys. Commun. 224:63): a particle with `p_i < 0` takes the difference form
//!
//!   ```text
//!   a_i = −(1/ρ_i) Σ_j V_j (p_j − p_i) ∇W_ij
//!   ```
//!
//!   (exactly zero for uniform pressure, so no attraction), while `p_i ≥ 0` keeps the chosen
//!   pressure form. The mixed scheme does **not** conserve linear momentum. Sun et al. also
//!   exclude particles at and near a free surface (where the difference form loses the
//!   surface's pressure jump); this implementation has no surface detector and applies the
//!   difference form to every particle with `p_i < 0`: use it in confined flows.
//!
//! - [`TensileControl::BackgroundPressure`]: the oldest remedy, a uniform background
//!   pressure added to every pressure in the momentum equation (fluid and wall), the EOS
//!   offset `p = c₀²(ρ − ρ₀) + p_b` of Morris, Fox & Zhu 1997 and the `χ` of Adami et al.
//!   2013's EOS, `p_b = pressure·ρ₀c₀²`. It keeps pressures positive but adds the force
//!   error `p_b Σ_j m_j (1/ρ_i² + 1/ρ_j²) ∇W_ij` wherever the particles are disordered —
//!   the error the transport-velocity formulation moves out of the momentum equation.
//!
//! ```toml
//! tensile = { kind = "monaghan2000", epsilon = 0.2, n = 4 }
//! tensile = { kind = "sun2018" }
//! tensile = { kind = "background_pressure", pressure = 0.01 }
//! ```
//!
//! Entry points: [`TensileControl`] (the spec), [`TensileRun`] (the run-time form).

use crate::math::powi;
use serde::{Deserialize, Serialize};

fn epsilon() -> f64 {
    0.2
}
fn exponent() -> i32 {
    4
}

/// A tensile-instability control, as named in method files.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum TensileControl {
    /// Monaghan 2000 artificial stress.
    Monaghan2000 {
        /// `ε` (default 0.2).
        #[serde(default = "epsilon")]
        epsilon: f64,
        /// Exponent `n` of `f = W/W(Δx)` (default 4).
        #[serde(default = "exponent")]
        n: i32,
    },
    /// Sun et al. 2018 (δ⁺-SPH): the difference form where `p_i < 0`.
    Sun2018 {},
    /// A uniform background pressure in the momentum equation.
    BackgroundPressure {
        /// `p_b` in units of `ρ₀c₀²`.
        pressure: f64,
    },
}

impl TensileControl {
    /// Range check; `Err` names the key.
    pub fn check(&self) -> Result<(), String> {
        match *self {
            TensileControl::Monaghan2000 { epsilon, n } => {
                if !(epsilon > 0.0 && epsilon <= 1.0) {
                    return Err(format!("tensile.epsilon = {epsilon} is outside (0, 1]"));
                }
                if !(1..=8).contains(&n) {
                    return Err(format!("tensile.n = {n} is outside 1..=8"));
                }
                Ok(())
            }
            TensileControl::Sun2018 {} => Ok(()),
            TensileControl::BackgroundPressure { pressure } => {
                if pressure > 0.0 && pressure <= 10.0 {
                    Ok(())
                } else {
                    Err(format!(
                        "tensile.pressure = {pressure} is outside (0, 10] (units of ρ₀c₀²)"
                    ))
                }
            }
        }
    }

    /// The run-time form for rest density `rho0`, sound speed `c0` and `w_dx = W(Δx)` of
    /// the pressure kernel.
    pub fn build(&self, rho0: f64, c0: f64, w_dx: f64) -> TensileRun {
        match *self {
            TensileControl::Monaghan2000 { epsilon, n } => TensileRun::Monaghan2000 {
                epsilon,
                n,
                inv_w_dx: 1.0 / w_dx,
            },
            TensileControl::Sun2018 {} => TensileRun::Sun2018,
            TensileControl::BackgroundPressure { pressure } => TensileRun::BackgroundPressure {
                pressure: pressure * rho0 * c0 * c0,
            },
        }
    }
}

/// The run-time form of [`TensileControl`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum TensileRun {
    /// Monaghan 2000 with `1/W(Δx)`.
    Monaghan2000 {
        /// `ε`.
        epsilon: f64,
        /// `n`.
        n: i32,
        /// `1/W(Δx)`.
        inv_w_dx: f64,
    },
    /// Sun et al. 2018.
    Sun2018,
    /// Absolute background pressure.
    BackgroundPressure {
        /// `p_b`.
        pressure: f64,
    },
}

impl TensileRun {
    /// The pressure offset added to every pressure in the momentum equation.
    #[inline]
    pub fn offset(&self) -> f64 {
        match *self {
            TensileRun::BackgroundPressure { pressure } => pressure,
            _ => 0.0,
        }
    }

    /// Monaghan's `R_i = ε|p|/ρ²` for `p < 0` (0 otherwise, and for the other controls).
    #[inline]
    pub fn stress(&self, p: f64, rho: f64) -> f64 {
        match *self {
            TensileRun::Monaghan2000 { epsilon, .. } if p < 0.0 => -epsilon * p / (rho * rho),
            _ => 0.0,
        }
    }

    /// Monaghan's pair factor `(R_i + R_j) f_ijⁿ` for the pair's kernel value `w`: multiply
    /// by `−m_j ∇W_ij` for the acceleration of `i`.
    #[inline]
    pub fn pair_factor(&self, r_i: f64, r_j: f64, w: f64) -> f64 {
        match *self {
            TensileRun::Monaghan2000 { n, inv_w_dx, .. } => (r_i + r_j) * powi(w * inv_w_dx, n),
            _ => 0.0,
        }
    }

    /// Whether particle `i` at pressure `p` takes Sun et al.'s difference form.
    #[inline]
    pub fn difference_form(&self, p: f64) -> bool {
        matches!(self, TensileRun::Sun2018) && p < 0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_and_checks() {
        let t: TensileControl = toml::from_str("kind = \"monaghan2000\"").unwrap();
        assert_eq!(t, TensileControl::Monaghan2000 { epsilon: 0.2, n: 4 });
        let s: TensileControl = toml::from_str("kind = \"sun2018\"").unwrap();
        assert_eq!(s, TensileControl::Sun2018 {});
        assert!(toml::from_str::<TensileControl>("kind = \"sun2018\"\nepsilon = 1").is_err());
        assert!(
            TensileControl::BackgroundPressure { pressure: -1.0 }
                .check()
                .unwrap_err()
                .contains("tensile.pressure")
        );
    }

    /// Artificial stress acts only under tension, grows with `W/W(Δx)`, and is repulsive:
    /// `−m_j (R_i + R_j) fⁿ ∇W` points from `j` to `i` because `∇_i W` points from `i` to
    /// `j` for a decreasing kernel.
    #[test]
    fn artificial_stress_is_repulsive_under_tension_only() {
        let run = TensileControl::Monaghan2000 { epsilon: 0.2, n: 4 }.build(1.0, 10.0, 2.0);
        assert_eq!(run.stress(5.0, 1.0), 0.0);
        let ri = run.stress(-5.0, 1.0);
        assert!((ri - 1.0).abs() < 1e-15);
        assert!((run.pair_factor(ri, 0.0, 2.0) - 1.0).abs() < 1e-15);
        assert!((run.pair_factor(ri, 0.0, 1.0) - 1.0 / 16.0).abs() < 1e-15);
        assert!(run.pair_factor(ri, ri, 1.0) > 0.0);
        assert!(!run.difference_form(-1.0));
        assert!(TensileRun::Sun2018.difference_form(-1.0));
        assert!(!TensileRun::Sun2018.difference_form(0.0));
    }
}
