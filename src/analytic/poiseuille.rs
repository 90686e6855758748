//! Start-up plane Poiseuille flow: fluid at rest between plates `y = 0` and `y = L`, driven
//! from `t = 0` by a uniform body force `F` along the channel (Morris, Fox & Zhu 1997, JCP
//! 136:214, eq. 22, here with the sign that makes the flow go along `+F`).
//!
//! ```text
//! u(y, t) = F/(2ν) y (L − y) − Σ_{n≥0} 4FL²/(νπ³(2n+1)³) sin((2n+1)πy/L) exp(−(2n+1)²π²νt/L²)
//! ```
//!
//! Normalised by the steady centreline velocity `U₀ = FL²/(8ν)`, with `η = y/L`, `τ = νt/L²`:
//! `u/U₀ = 4η(1 − η) − Σ_k 32/(π³k³) sin(kπη) exp(−k²π²τ)`, `k = 2n + 1`.
//!
//! Entry points: [`startup_velocity`], [`steady_centreline`].

use std::f64::consts::PI;

/// Odd terms summed: enough for 1e-9 at `τ = 0` (the series converges as `1/k³`; later
/// times converge exponentially faster).
pub const SERIES_TERMS: usize = 20_000;

/// `u/U₀` at `η = y/L` and `τ = νt/L²`; `τ = ∞` gives the steady parabola.
pub fn startup_velocity(eta: f64, tau: f64) -> f64 {
    let steady = 4.0 * eta * (1.0 - eta);
    if tau.is_infinite() {
        return steady;
    }
    let mut transient = 0.0;
    for n in 0..SERIES_TERMS {
        let k = (2 * n + 1) as f64;
        let decay = (-k * k * PI * PI * tau).exp();
        if decay == 0.0 {
            break;
        }
        transient += 32.0 / (PI.powi(3) * k.powi(3)) * (k * PI * eta).sin() * decay;
    }
    steady - transient
}

/// The steady centreline velocity `U₀ = F L² / (8ν)`.
pub fn steady_centreline(force: f64, width: f64, nu: f64) -> f64 {
    force * width * width / (8.0 * nu)
}
