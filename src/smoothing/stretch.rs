//! The eSPH stretch rule: the kernel's focal distance equals the (scaled) distance a particle
//! travels in one time step.
//!
//! Semi-axes `a·h`, `b·h`, focal distance `2h·sqrt(a² − b²)`; setting it to `gain·|u|Δt` gives
//!
//! ```text
//! a² − b² = k²,   k = gain · |u| Δt / (2h).
//! ```
//!
//! - 2D (`b = 1/a`): `a = sqrt((k² + sqrt(k⁴ + 4)) / 2)`; small `k`: `a ≈ 1 + k²/4`.
//! - 3D (`b = c = a^(−1/2)`): the positive root of `a³ − k² a − 1 = 0`, solved by Newton on
//!   `ε = a − 1` (`ε(3 + 3ε + ε² − k²) = k²`, convex, so Newton from `ε₀ = k` decreases
//!   monotonically); small `k`: `a ≈ 1 + k²/3`.
//! - 1D: no transverse axis, `a = 1`.
//!
//! `gain = 1` is the literal reading of the slides (`shared/design/esph-method.md`); at
//! WCSPH-stable steps it gives `a − 1 ≈ 1e-4`. The clamp `a ≤ a_max` (1.8 in the paper) is
//! applied to `a`, and the kernel is built from `(a, b)`, never from `k`.

use serde::{Deserialize, Serialize};

/// Below this `k` the shape is isotropic (`a = b = 1`, no axis): `k²/4 < 1e-24`.
pub const ISOTROPIC_BELOW_K: f64 = 1e-12;

/// The stretch parameters of eSPH.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Stretch {
    /// Scale on the focal-distance rule; 1 is the literal reading.
    pub gain: f64,
    /// Cap on the long semi-axis factor `a` (the paper's 1.8).
    pub a_max: f64,
}

impl Default for Stretch {
    fn default() -> Self {
        Self {
            gain: 1.0,
            a_max: 1.8,
        }
    }
}

impl Stretch {
    /// `k = gain · |u| Δt / (2h)`.
    #[inline]
    pub fn k(&self, speed: f64, dt: f64, h: f64) -> f64 {
        self.gain * speed * dt / (2.0 * h)
    }

    /// The clamped long semi-axis factor `a = min(f_D(k), a_max)`.
    #[inline]
    pub fn a<const D: usize>(&self, speed: f64, dt: f64, h: f64) -> f64 {
        stretch_factor::<D>(self.k(speed, dt, h)).min(self.a_max)
    }
}

/// Unclamped `a(k)` in `D` dimensions.
#[inline]
pub fn stretch_factor<const D: usize>(k: f64) -> f64 {
    match D {
        2 => stretch_factor_2d(k),
        3 => stretch_factor_3d(k),
        _ => 1.0,
    }
}

/// 2D closed form `a = sqrt((k² + sqrt(k⁴ + 4)) / 2)`, the root of `a² − a⁻² = k²`.
#[inline]
pub fn stretch_factor_2d(k: f64) -> f64 {
    let k2 = k * k;
    ((k2 + (k2 * k2 + 4.0).sqrt()) * 0.5).sqrt()
}

/// 3D: the positive root of `a³ − k² a − 1 = 0` by Newton on `ε = a − 1` from `ε₀ = k`.
///
/// `g(ε) = ε (3 + 3ε + ε² − k²) − k²` is convex for `ε > −1` and `g(k) = 3k + 2k² ≥ 0`, so the
/// iterates decrease monotonically to the root; iteration stops when a step no longer
/// decreases `ε` (at most 7 steps to full precision for `k ≤ 100`).
pub fn stretch_factor_3d(k: f64) -> f64 {
    if k <= 0.0 {
        return 1.0;
    }
    let k2 = k * k;
    let mut e = k;
    for _ in 0..100 {
        let g = e * (3.0 + 3.0 * e + e * e - k2) - k2;
        let dg = 3.0 + 6.0 * e + 3.0 * e * e - k2;
        let next = e - g / dg;
        if next >= e {
            break;
        }
        e = next;
    }
    1.0 + e
}

/// Short semi-axis factor from `a`: `1/a` (2D), `a^(−1/2)` (3D), 1 (1D).
#[inline]
pub fn short_axis<const D: usize>(a: f64) -> f64 {
    match D {
        2 => 1.0 / a,
        3 => 1.0 / a.sqrt(),
        _ => 1.0,
    }
}
