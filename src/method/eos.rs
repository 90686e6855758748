//! Equations of state: pressure from density in weakly compressible SPH.
//!
//! - [`Eos::Linear`], Müller, Charypar & Gross 2003: `p = k (ρ − ρ₀)` with the stiffness
//!   written as `k = c₀²` so that every EOS is parameterised by its sound speed.
//! - [`Eos::Tait`], Becker & Teschner 2007 (WCSPH, after Monaghan 1994):
//!   `p = B ((ρ/ρ₀)^γ − 1)`, `B = ρ₀ c₀²/γ`, `γ = 7`.
//!
//! The sound speed is given directly or from a Mach target, `c₀ = v_ref / Ma` ([`SoundSpeed`]);
//! the density error then scales as `Ma²` (Monaghan 1994). Negative pressures (tension at the
//! free surface under summation density) are kept or clamped to zero ([`Eos`] field
//! `clamp_negative`). Entry points: [`Eos`], [`EquationOfState`].

use crate::math::powi;
use serde::{Deserialize, Serialize};

/// How the sound speed is chosen.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged, deny_unknown_fields)]
pub enum SoundSpeed {
    /// `c₀` in m/s.
    Given {
        /// Sound speed.
        c0: f64,
    },
    /// `c₀ = v_ref / mach`.
    Mach {
        /// Target Mach number `v_ref / c₀`.
        mach: f64,
        /// Reference (largest expected) flow speed, e.g. `sqrt(2gH)` for a dam break.
        v_ref: f64,
    },
}

impl SoundSpeed {
    /// The sound speed `c₀`.
    pub fn c0(&self) -> f64 {
        match *self {
            SoundSpeed::Given { c0 } => c0,
            SoundSpeed::Mach { mach, v_ref } => v_ref / mach,
        }
    }
}

fn yes() -> bool {
    true
}

/// An equation of state, as named in study files.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Eos {
    /// Müller et al. 2003, `p = c₀² (ρ − ρ₀)`.
    Linear {
        /// Sound speed (`sound = { c0 = … }` or `{ mach = …, v_ref = … }`).
        sound: SoundSpeed,
        /// Clamp `p < 0` to 0 (default true).
        #[serde(default = "yes")]
        clamp_negative: bool,
    },
    /// Becker & Teschner 2007, `p = B((ρ/ρ₀)^7 − 1)`, `B = ρ₀ c₀²/7`.
    Tait {
        /// Sound speed (`sound = { c0 = … }` or `{ mach = …, v_ref = … }`).
        sound: SoundSpeed,
        /// Clamp `p < 0` to 0 (default true).
        #[serde(default = "yes")]
        clamp_negative: bool,
    },
}

impl Default for Eos {
    fn default() -> Self {
        Eos::Tait {
            sound: SoundSpeed::Given { c0: 62.6 },
            clamp_negative: true,
        }
    }
}

impl Eos {
    /// The run-time form for rest density `rho0`.
    pub fn build(&self, rho0: f64) -> EquationOfState {
        let (sound, clamp, gamma) = match *self {
            Eos::Linear {
                sound,
                clamp_negative,
            } => (sound, clamp_negative, 1),
            Eos::Tait {
                sound,
                clamp_negative,
            } => (sound, clamp_negative, 7),
        };
        let c0 = sound.c0();
        EquationOfState {
            rho0,
            c0,
            gamma,
            b: rho0 * c0 * c0 / gamma as f64,
            clamp_negative: clamp,
        }
    }
}

/// `p = B((ρ/ρ₀)^γ − 1)` with `B = ρ₀c₀²/γ`; `γ = 1` is the linear EOS `c₀²(ρ − ρ₀)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EquationOfState {
    /// Rest density.
    pub rho0: f64,
    /// Sound speed at rest.
    pub c0: f64,
    /// Exponent (1 or 7).
    pub gamma: i32,
    /// Stiffness `B = ρ₀c₀²/γ`.
    pub b: f64,
    /// Whether negative pressures are clamped to 0.
    pub clamp_negative: bool,
}

impl EquationOfState {
    /// Pressure from density.
    #[inline]
    pub fn pressure(&self, rho: f64) -> f64 {
        let p = if self.gamma == 1 {
            self.c0 * self.c0 * (rho - self.rho0)
        } else {
            self.b * (powi(rho / self.rho0, self.gamma) - 1.0)
        };
        if self.clamp_negative { p.max(0.0) } else { p }
    }

    /// Density from pressure (the inverse, used for wall particles by Adami et al. 2012).
    ///
    /// Tait's root `x^{1/γ}` is `pow`, a libm call. At `x = 1` (`p = 0`: a wall particle with
    /// no fluid neighbour, or one whose tension the clamp removed) it is skipped: `pow(1, y)`
    /// is exactly 1 (C99 Annex F.9.4.4), so the result is bit for bit the same. Measured on
    /// `esph bench`'s SPH row (Tait, 1 288 wall particles, most far from the water): the walls
    /// pass 45 % faster (its ratio to the density pass 0.34 → 0.18, alternating runs).
    #[inline]
    pub fn density(&self, p: f64) -> f64 {
        if self.gamma == 1 {
            self.rho0 + p / (self.c0 * self.c0)
        } else {
            let x = (p / self.b + 1.0).max(0.0);
            if x == 1.0 {
                self.rho0
            } else {
                self.rho0 * x.powf(1.0 / self.gamma as f64)
            }
        }
    }

    /// Local sound speed `sqrt(dp/dρ)` at density `rho`.
    pub fn sound_speed(&self, rho: f64) -> f64 {
        if self.gamma == 1 {
            self.c0
        } else {
            self.c0 * (rho / self.rho0).powf(0.5 * (self.gamma - 1) as f64)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tait_and_linear_invert_and_have_sound_speed_c0() {
        for eos in [
            Eos::Tait {
                sound: SoundSpeed::Given { c0: 20.0 },
                clamp_negative: false,
            },
            Eos::Linear {
                sound: SoundSpeed::Mach {
                    mach: 0.1,
                    v_ref: 2.0,
                },
                clamp_negative: false,
            },
        ] {
            let e = eos.build(1000.0);
            assert_eq!(e.c0, 20.0);
            for rho in [990.0, 1000.0, 1013.0] {
                assert!((e.density(e.pressure(rho)) - rho).abs() < 1e-9);
            }
            // dp/dρ at ρ₀ is c₀² (central difference, error O(δ²)).
            let d = 1e-3;
            let slope = (e.pressure(1000.0 + d) - e.pressure(1000.0 - d)) / (2.0 * d);
            assert!((slope / 400.0 - 1.0).abs() < 1e-6, "{slope}");
        }
    }

    #[test]
    fn tait_density_is_bit_for_bit_the_root_at_every_pressure() {
        let e = Eos::default().build(1000.0);
        assert_ne!(e.gamma, 1);
        let root = |p: f64| e.rho0 * (p / e.b + 1.0).max(0.0).powf(1.0 / e.gamma as f64);
        let mut ps = vec![
            0.0,
            -0.0,
            1e-300,
            -1e-300,
            1e-12,
            -1e-12,
            -e.b,
            -2.0 * e.b,
            1e9,
        ];
        ps.extend((0..2000).map(|k| (k as f64 - 1000.0) * 0.37 * e.b / 1000.0));
        for p in ps {
            assert_eq!(e.density(p).to_bits(), root(p).to_bits(), "p = {p}");
        }
        assert_eq!(e.density(0.0), e.rho0);
    }

    #[test]
    fn clamp_removes_tension() {
        let e = Eos::default().build(1000.0);
        assert_eq!(e.pressure(990.0), 0.0);
        assert!(e.pressure(1010.0) > 0.0);
    }

    #[test]
    fn parses_both_sound_speed_forms() {
        let e: Eos = toml::from_str("kind = \"tait\"\nsound = { c0 = 62.6 }").unwrap();
        assert_eq!(e.build(1.0).c0, 62.6);
        let e: Eos =
            toml::from_str("kind = \"linear\"\nsound = { mach = 0.05, v_ref = 1.0 }").unwrap();
        assert_eq!(e.build(1.0).c0, 20.0);
        assert!(toml::from_str::<Eos>("kind = \"tait\"\nsound = { c0 = 1.0, x = 1 }").is_err());
        assert!(toml::from_str::<Eos>("kind = \"tait\"\nsound = { c0 = 1.0 }\nbogus = 2").is_err());
    }
}
