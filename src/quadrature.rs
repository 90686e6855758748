//! Numerical quadrature used as the oracle for kernel normalisation and moments.
//!
//! - [`adaptive_gauss_kronrod`]: globally adaptive 7/15-point Gauss–Kronrod on an interval
//!   (Piessens et al. 1983, QUADPACK's QAG), vector-valued, so one pass integrates all the
//!   components of a moment.
//! - [`integrate_ball`]: `∫ f(r) dV` over the ball `|r| < R` (or any star-shaped region given
//!   by its extent along each direction) in `D` dimensions, in world polar
//!   (2D) or spherical (3D) coordinates: an adaptive radial integral along each direction, the
//!   trapezoid rule in azimuth (spectrally accurate for smooth periodic integrands) and
//!   Gauss–Legendre in `cos θ`. It evaluates `f` at world points only, so it is an independent
//!   check of the ellipsoidal transform, not a restatement of it.

use crate::math::Vector;
use std::f64::consts::PI;

/// Kronrod nodes (non-negative half) of the 15-point rule.
const XGK: [f64; 8] = [
    0.991_455_371_120_812_6,
    0.949_107_912_342_758_5,
    0.864_864_423_359_769_1,
    0.741_531_185_599_394_4,
    0.586_087_235_467_691_1,
    0.405_845_151_377_397_2,
    0.207_784_955_007_898_5,
    0.0,
];
/// Kronrod weights matching [`XGK`].
const WGK: [f64; 8] = [
    0.022_935_322_010_529_22,
    0.063_092_092_629_978_55,
    0.104_790_010_322_250_2,
    0.140_653_259_715_525_9,
    0.169_004_726_639_267_9,
    0.190_350_578_064_785_4,
    0.204_432_940_075_298_9,
    0.209_482_141_084_727_8,
];
/// Gauss weights of the embedded 7-point rule (nodes XGK[1], XGK[3], XGK[5], XGK[7]).
const WG: [f64; 4] = [
    0.129_484_966_168_869_7,
    0.279_705_391_489_276_7,
    0.381_830_050_505_118_9,
    0.417_959_183_673_469_4,
];

/// One G7K15 panel: (Kronrod estimate, |Kronrod − Gauss| error estimate per component).
fn panel<const N: usize>(f: &impl Fn(f64) -> [f64; N], a: f64, b: f64) -> ([f64; N], f64) {
    let c = 0.5 * (a + b);
    let half = 0.5 * (b - a);
    let mut k = [0.0; N];
    let mut g = [0.0; N];
    for (i, (&x, &wk)) in XGK.iter().zip(WGK.iter()).enumerate() {
        let points: &[f64] = if x == 0.0 {
            &[c]
        } else {
            &[c - half * x, c + half * x]
        };
        for &p in points {
            let v = f(p);
            for n in 0..N {
                k[n] += wk * v[n];
                if i % 2 == 1 {
                    g[n] += WG[i / 2] * v[n];
                }
            }
        }
    }
    let mut err = 0.0_f64;
    for (kn, gn) in k.iter_mut().zip(g.iter_mut()) {
        *kn *= half;
        *gn *= half;
        err = err.max((*kn - *gn).abs());
    }
    (k, err)
}

/// `∫_a^b f(x) dx` for a vector-valued `f`, refining the worst panel until the summed error
/// estimate is below `abs_tol` or `max_panels` panels are used. Returns (integral, error).
pub fn adaptive_gauss_kronrod<const N: usize>(
    f: impl Fn(f64) -> [f64; N],
    a: f64,
    b: f64,
    abs_tol: f64,
    max_panels: usize,
) -> ([f64; N], f64) {
    let mut panels = vec![(a, b, panel(&f, a, b))];
    loop {
        let total_err: f64 = panels.iter().map(|p| p.2.1).sum();
        if total_err <= abs_tol || panels.len() >= max_panels {
            let mut sum = [0.0; N];
            for p in &panels {
                for (s, v) in sum.iter_mut().zip(p.2.0) {
                    *s += v;
                }
            }
            return (sum, total_err);
        }
        let worst = panels
            .iter()
            .enumerate()
            .max_by(|x, y| x.1.2.1.total_cmp(&y.1.2.1))
            .map(|(i, _)| i)
            .expect("at least one panel");
        let (lo, hi, _) = panels.swap_remove(worst);
        let mid = 0.5 * (lo + hi);
        panels.push((lo, mid, panel(&f, lo, mid)));
        panels.push((mid, hi, panel(&f, mid, hi)));
    }
}

/// Gauss–Legendre nodes and weights on `[−1, 1]` (Newton on the Legendre recurrence).
pub fn gauss_legendre(n: usize) -> Vec<(f64, f64)> {
    (0..n)
        .map(|i| {
            let mut x = (PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
            let mut dp = 1.0;
            for _ in 0..100 {
                let (mut p0, mut p1) = (1.0, x);
                for k in 2..=n {
                    let p2 = ((2 * k - 1) as f64 * x * p1 - (k - 1) as f64 * p0) / k as f64;
                    p0 = p1;
                    p1 = p2;
                }
                dp = n as f64 * (x * p1 - p0) / (x * x - 1.0);
                let step = p1 / dp;
                x -= step;
                if step.abs() < 1e-16 {
                    break;
                }
            }
            (x, 2.0 / ((1.0 - x * x) * dp * dp))
        })
        .collect()
}

/// Resolution of [`integrate_ball`].
#[derive(Clone, Copy, Debug)]
pub struct BallQuadrature {
    /// Azimuthal trapezoid points.
    pub azimuths: usize,
    /// Gauss–Legendre points in `cos θ` (3D only).
    pub polar: usize,
    /// Absolute tolerance of each radial integral.
    pub radial_tol: f64,
}

impl Default for BallQuadrature {
    fn default() -> Self {
        Self {
            azimuths: 96,
            polar: 48,
            radial_tol: 1e-14,
        }
    }
}

/// `∫ f(r) dV` over the star-shaped region `|r| < extent(r̂)` in `D ∈ {1, 2, 3}` dimensions,
/// in world coordinates (a ball of radius `R`: `|_| R`). Ending each ray where a kernel's
/// support ends keeps the adaptive rule from straddling the kink there.
///
/// # Panics
/// For `D` outside 1..=3.
pub fn integrate_ball<const D: usize, const N: usize>(
    f: impl Fn(&Vector<D>) -> [f64; N],
    extent: impl Fn(&Vector<D>) -> f64,
    q: BallQuadrature,
) -> [f64; N] {
    let mut total = [0.0; N];
    for (dir, weight) in ball_directions::<D>(q) {
        let radial = |s: f64| {
            let v = f(&(dir * s));
            let jac = s.powi(D as i32 - 1);
            v.map(|x| x * jac)
        };
        let (val, _) = adaptive_gauss_kronrod(radial, 0.0, extent(&dir), q.radial_tol, 4000);
        for (t, v) in total.iter_mut().zip(val) {
            *t += weight * v;
        }
    }
    total
}

/// Unit directions with their solid-angle weights: ±1 (1D), the trapezoid rule in azimuth
/// (2D), Gauss–Legendre in `cos θ` × trapezoid in azimuth (3D).
pub fn ball_directions<const D: usize>(q: BallQuadrature) -> Vec<(Vector<D>, f64)> {
    let mut out = Vec::new();
    match D {
        1 => {
            for s in [1.0, -1.0] {
                let mut v = Vector::<D>::zeros();
                v[0] = s;
                out.push((v, 1.0));
            }
        }
        2 => {
            let w = 2.0 * PI / q.azimuths as f64;
            for k in 0..q.azimuths {
                let phi = w * (k as f64 + 0.5);
                let mut v = Vector::<D>::zeros();
                v[0] = phi.cos();
                v[1] = phi.sin();
                out.push((v, w));
            }
        }
        3 => {
            let w_phi = 2.0 * PI / q.azimuths as f64;
            for (mu, w_mu) in gauss_legendre(q.polar) {
                let s = (1.0 - mu * mu).sqrt();
                for k in 0..q.azimuths {
                    let phi = w_phi * (k as f64 + 0.5);
                    let mut v = Vector::<D>::zeros();
                    v[0] = s * phi.cos();
                    v[1] = s * phi.sin();
                    v[2] = mu;
                    out.push((v, w_mu * w_phi));
                }
            }
        }
        _ => panic!("dimension {D} is not supported"),
    }
    out
}
