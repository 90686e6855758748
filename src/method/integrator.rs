//! Time integration and step control.
//!
//! - [`Integrator::SymplecticEuler`]: `v ← v + Δt a(xⁿ, vⁿ)`, `x ← x + Δt v` (the fractional
//!   step of Müller et al. 2003).
//! - [`Integrator::Leapfrog`]: kick-drift-kick, `v^{n+½} = vⁿ + ½Δt aⁿ`,
//!   `x^{n+1} = xⁿ + Δt v^{n+½}`, `v^{n+1} = v^{n+½} + ½Δt a^{n+1}`, with `a^{n+1}` evaluated
//!   at `(x^{n+1}, v^{n+½})`; one force evaluation per step.
//!
//! Continuity density moves with the positions in both: `ρ ← ρ + Δt dρ/dt` at the velocity
//! the drift uses (the solver's kick-rate pass), so that `(ρ, v)` is integrated
//! symplectically like `(x, v)`.
//!
//! [`StepControl::Adaptive`] takes the smallest of (Monaghan 1992; Morris et al. 1997):
//!
//! ```text
//! CFL      Δt ≤ λ_c · b_min h / (c₀ + |v|_max)
//! viscous  Δt ≤ λ_ν · (b_min h)² / ν
//! force    Δt ≤ λ_f · sqrt(b_min h / |a|_max)
//! ```
//!
//! with `h` the support radius and `b_min` the shortest semi-axis factor of the step's kernels
//! (1 for SPH; `b(a_max)` for a frozen shape field). Under the eSPH stretch rule the shapes
//! depend on `Δt` itself (`a = f_D(gain·|u|Δt/2h)`), so [`stretched_dt`] takes the largest `Δt`
//! whose own shapes satisfy the limits: eSPH with `a ≈ 1` steps like SPH, and a kernel
//! stretched to `a` steps as its short axis `b(a)·h` allows, never more.
//! Entry points: [`Integrator`], [`StepControl`], [`StepControl::dt`], [`stretched_dt`].

use crate::smoothing::stretch::{Stretch, short_axis};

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

/// Which length eSPH's step limits act on (Kim 2011 does not say; issue 14 maps both).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StepAxis {
    /// The shortest semi-axis `b·h` of the shapes this step produces ([`stretched_dt`]): the
    /// step shrinks only as far as the kernels actually stretch.
    #[default]
    OwnShapes,
    /// `b(a_max)·h` whatever the current shapes: the step of the most stretched kernel the
    /// method allows, the same at every step of a run.
    Cap,
}

impl StepAxis {
    /// The default, which the method's canonical text leaves out.
    pub fn is_own_shapes(&self) -> bool {
        *self == StepAxis::OwnShapes
    }
}

/// The step of eSPH under the stretch rule. `limits(L)` is the step the limits allow on the
/// length `L` (for example [`StepControl::dt`] with the flow's sound speed, speed and
/// acceleration), `speed` the largest speed the shapes are stretched by. The fastest particle
/// gets the longest axis `a(Δt) = min(f_D(gain·speed·Δt/(2h)), a_max)` and so the shortest
/// `b(a(Δt))·h`; the step is the largest `Δt` with
///
/// ```text
/// Δt ≤ limits(b(a(Δt))·h).
/// ```
///
/// The right side falls as `Δt` grows (`a` rises, `b` falls, the limits grow with `L`), so the
/// set of admissible steps is an interval `(0, Δt*]`, with `limits(b(a_max)h) ≤ Δt* ≤
/// limits(h)`; bisection between the two finds `Δt*` to a relative 1e-12 and returns an
/// admissible step. Deterministic: the same inputs give the same `Δt`.
pub fn stretched_dt<const D: usize>(
    limits: impl Fn(f64) -> f64,
    stretch: &Stretch,
    h: f64,
    speed: f64,
) -> f64 {
    let admissible = |dt: f64| dt <= limits(short_axis::<D>(stretch.a::<D>(speed, dt, h)) * h);
    let (mut lo, mut hi) = (limits(short_axis::<D>(stretch.a_max) * h), limits(h));
    if admissible(hi) {
        return hi;
    }
    if lo >= hi {
        return lo;
    }
    while hi - lo > 1e-12 * hi {
        let mid = 0.5 * (lo + hi);
        if admissible(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    lo
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_stretched_step_is_the_largest_whose_own_shapes_satisfy_the_limits() {
        let s = StepControl::default();
        let (h, c0) = (0.1, 10.0);
        let limits = |l: f64| s.dt(l, c0, 1.0, 0.0, 0.0);
        // No stretch at all: the SPH step.
        let still = Stretch {
            gain: 1.0,
            a_max: 1.8,
        };
        assert_eq!(stretched_dt::<2>(limits, &still, h, 0.0), limits(h));
        // A strong gain pins a at the cap: the step on b(a_max)·h.
        let capped = Stretch {
            gain: 1e6,
            a_max: 1.8,
        };
        let dt = stretched_dt::<2>(limits, &capped, h, 1.0);
        assert!((dt / limits(h / 1.8) - 1.0).abs() < 1e-9, "{dt}");
        // In between the step satisfies the limits on its own shapes, and 1e-9 more does not.
        for gain in [5.0, 20.0, 50.0] {
            let st = Stretch { gain, a_max: 1.8 };
            let dt = stretched_dt::<2>(limits, &st, h, 1.0);
            let length = |dt: f64| short_axis::<2>(st.a::<2>(1.0, dt, h)) * h;
            assert!(dt <= limits(length(dt)), "gain {gain}");
            let more = dt * (1.0 + 1e-9);
            assert!(more > limits(length(more)), "gain {gain}: not the largest");
            assert!(dt > limits(h / 1.8) && dt < limits(h), "gain {gain}");
        }
        // A fixed step stays fixed.
        let fixed = StepControl::Fixed { dt: 0.5 };
        let f = |l: f64| fixed.dt(l, c0, 1.0, 0.0, 0.0);
        assert_eq!(stretched_dt::<2>(f, &capped, h, 1.0), 0.5);
    }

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
