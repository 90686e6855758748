//! The 2D Taylor–Green vortex in the periodic square `[0, L]²`: an exact Navier–Stokes
//! solution, in the form used by SPH codes (Adami, Hu & Adams 2013, JCP 241:292; PySPH's
//! `taylor_green.py`):
//!
//! ```text
//! u = −U e^{bt} cos(2πx/L) sin(2πy/L),   v = U e^{bt} sin(2πx/L) cos(2πy/L),
//! p = −(ρU²/4) e^{2bt} (cos(4πx/L) + cos(4πy/L)),   b = −8π²ν/L².
//! ```
//!
//! The velocity amplitude decays as `e^{bt}` and the kinetic energy as `e^{2bt}`; with `U = L = 1`,
//! `b = −8π²/Re`.
//!
//! Entry point: [`TaylorGreen`].

use crate::math::Vector;
use std::f64::consts::PI;

/// A Taylor–Green vortex with amplitude `u0`, period `length`, viscosity `nu`, density `rho`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TaylorGreen {
    /// Velocity amplitude `U`.
    pub u0: f64,
    /// Period `L`.
    pub length: f64,
    /// Kinematic viscosity `ν`.
    pub nu: f64,
    /// Density `ρ`.
    pub rho: f64,
}

impl TaylorGreen {
    /// The decay rate `b = −8π²ν/L²` of the velocity amplitude.
    pub fn decay_rate(&self) -> f64 {
        -8.0 * PI * PI * self.nu / (self.length * self.length)
    }

    /// Velocity at `x` and time `t`.
    pub fn velocity(&self, x: &Vector<2>, t: f64) -> Vector<2> {
        let k = 2.0 * PI / self.length;
        let amp = self.u0 * (self.decay_rate() * t).exp();
        Vector::<2>::new(
            -amp * (k * x[0]).cos() * (k * x[1]).sin(),
            amp * (k * x[0]).sin() * (k * x[1]).cos(),
        )
    }

    /// Pressure at `x` and time `t` (mean zero).
    pub fn pressure(&self, x: &Vector<2>, t: f64) -> f64 {
        let k = 4.0 * PI / self.length;
        -0.25
            * self.rho
            * self.u0
            * self.u0
            * (2.0 * self.decay_rate() * t).exp()
            * ((k * x[0]).cos() + (k * x[1]).cos())
    }

    /// `max|v|(t)/U = e^{bt}`.
    pub fn vmax_ratio(&self, t: f64) -> f64 {
        (self.decay_rate() * t).exp()
    }

    /// `E_k(t)/E_k(0) = e^{2bt}`.
    pub fn kinetic_energy_ratio(&self, t: f64) -> f64 {
        (2.0 * self.decay_rate() * t).exp()
    }
}
