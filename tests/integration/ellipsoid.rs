//! The ellipsoidal kernel shape of eSPH against independent oracles: world-coordinate
//! quadrature for the normalisation, the defining equation for the stretch factor, finite
//! differences for the gradient, the isotropic kernel for `a = 1`, and invariants over
//! random velocities, time steps and offsets.

use esph::kernel::{AnyKernel, Kernel, KernelKind, Normalisation};
use esph::math::{Vector, determinant};
use esph::quadrature::{BallQuadrature, integrate_ball};
use esph::rng::SplitMix64;
use esph::smoothing::stretch::{short_axis, stretch_factor, stretch_factor_2d, stretch_factor_3d};
use esph::smoothing::{Ellipsoid, Isotropic, KernelShape, Stretch, shaped_gradient, shaped_value};

const H: f64 = 0.9;

fn smoothing_kernels<const D: usize>() -> Vec<AnyKernel<D>> {
    KernelKind::ALL
        .iter()
        .filter(|k| k.dimensions().contains(&D))
        .map(|k| k.build::<D>(H).unwrap())
        .filter(|k| k.normalisation() == Normalisation::Unit)
        .collect()
}

/// An oblique unit direction (not along any lattice axis).
fn oblique<const D: usize>() -> Vector<D> {
    let v = Vector::<D>::from_fn(|i, _| [0.8, 0.45, -0.39][i]);
    v / v.norm()
}

fn check_normalisation<const D: usize>() {
    let q = BallQuadrature {
        azimuths: 128,
        polar: 64,
        radial_tol: 1e-13,
    };
    for k in smoothing_kernels::<D>() {
        for a in [1.2, 1.5, 1.8] {
            let s = Ellipsoid::<D>::from_axes(a, &oblique::<D>());
            // Integrate W_i at world points over the ball of radius a·h that contains the
            // support; the transform under test is not used to change variables.
            let [integral] = integrate_ball::<D, 1>(|r| [shaped_value(&k, &s, r)], |_| a * H, q);
            println!(
                "{}D {:<16} a = {a}: ∫W_i − 1 = {:+.2e}",
                D,
                k.kind().name(),
                integral - 1.0
            );
            assert!(
                (integral - 1.0).abs() < 1e-6,
                "{}D {} a = {a}: ∫W_i = {integral}",
                D,
                k.kind()
            );
        }
    }
}

#[test]
fn ellipsoidal_kernels_are_normalised_2d() {
    check_normalisation::<2>();
}

#[test]
fn ellipsoidal_kernels_are_normalised_3d() {
    check_normalisation::<3>();
}

fn ks() -> Vec<f64> {
    let mut v = vec![0.0];
    let mut k = 1e-6;
    while k <= 100.0 {
        v.push(k);
        v.push(k * 3.7);
        k *= 10.0;
    }
    v.push(100.0);
    v
}

#[test]
fn stretch_factor_solves_the_focal_rule() {
    for k in ks() {
        for (d, a) in [(2usize, stretch_factor_2d(k)), (3, stretch_factor_3d(k))] {
            let b = if d == 2 {
                short_axis::<2>(a)
            } else {
                short_axis::<3>(a)
            };
            let residual = a * a - b * b - k * k;
            assert!(
                residual.abs() < 1e-13 * (k * k).max(1.0),
                "{d}D k = {k}: a² − b² − k² = {residual:e}"
            );
            let volume = a * b.powi(d as i32 - 1);
            assert!(
                (volume - 1.0).abs() < 4e-16,
                "{d}D k = {k}: a·b^(D−1) = {volume}"
            );
            assert!(a >= 1.0 && a >= k, "{d}D k = {k}: a = {a}");
        }
    }
    assert_eq!(stretch_factor::<1>(3.0), 1.0);
}

#[test]
fn stretch_factor_small_k_series() {
    for k in [1e-4, 1e-3, 1e-2] {
        let r2 = (stretch_factor_2d(k) - 1.0) / (k * k / 4.0);
        let r3 = (stretch_factor_3d(k) - 1.0) / (k * k / 3.0);
        // Next terms: a₂ = 1 + k²/4 + k⁴/32, a₃ = 1 + k²/3 + O(k⁴); allow the O(k²)
        // relative correction plus the rounding of a = 1 + ε (half an ulp of 1, relative
        // to ε).
        let rounding = |eps: f64| f64::EPSILON / eps;
        assert!(
            (r2 - 1.0).abs() < k * k / 4.0 + rounding(k * k / 4.0),
            "2D k = {k}: {r2}"
        );
        assert!(
            (r3 - 1.0).abs() < k * k / 2.0 + rounding(k * k / 3.0),
            "3D k = {k}: {r3}"
        );
    }
}

#[test]
fn stretch_cap_is_reached_where_the_note_says() {
    // a_max = 1.8 is reached at k = 1.712 (2D) and 1.638 (3D).
    assert!((stretch_factor_2d(1.712) - 1.8).abs() < 1e-3);
    assert!((stretch_factor_3d(1.638) - 1.8).abs() < 1e-3);
    let s = Stretch {
        gain: 1.0,
        a_max: 1.8,
    };
    assert_eq!(s.a::<2>(1e3, 1.0, 1.0), 1.8);
}

fn check_unit_a_is_isotropic<const D: usize>() {
    let mut rng = SplitMix64::new(5);
    for kind in KernelKind::ALL
        .iter()
        .filter(|k| k.dimensions().contains(&D))
    {
        let k = kind.build::<D>(H).unwrap();
        for _ in 0..500 {
            let dir = Vector::<D>::from_fn(|_, _| rng.range(-1.0, 1.0));
            let s = Ellipsoid::<D>::from_axes(1.0, &dir);
            let r = Vector::<D>::from_fn(|_, _| rng.range(-H, H));
            assert_eq!(
                shaped_value(&k, &s, &r).to_bits(),
                shaped_value(&k, &Isotropic, &r).to_bits()
            );
            assert_eq!(
                shaped_value(&k, &s, &r).to_bits(),
                k.value(r.norm()).to_bits()
            );
            let (ge, gi) = (
                shaped_gradient(&k, &s, &r),
                shaped_gradient(&k, &Isotropic, &r),
            );
            for a in 0..D {
                assert_eq!(ge[a].to_bits(), gi[a].to_bits(), "{}D {kind}", D);
                assert_eq!(
                    gi[a].to_bits(),
                    k.gradient(&r)[a].to_bits(),
                    "{}D {kind}",
                    D
                );
            }
        }
    }
}

#[test]
fn unit_a_is_bit_identical_to_isotropic() {
    check_unit_a_is_isotropic::<2>();
    check_unit_a_is_isotropic::<3>();
}

fn check_gradient_fd<const D: usize>() {
    let mut rng = SplitMix64::new(9);
    for k in smoothing_kernels::<D>() {
        for a in [1.2, 1.5, 1.8] {
            let s = Ellipsoid::<D>::from_axes(a, &oblique::<D>());
            let mut checked = 0;
            while checked < 50 {
                let r = Vector::<D>::from_fn(|_, _| rng.range(-a * H, a * H));
                let q = s.q2(&r).sqrt();
                // Away from the origin (singular viscosity kernel) and inside the support.
                if !(0.1 * H..0.97 * H).contains(&q) {
                    continue;
                }
                checked += 1;
                let g = shaped_gradient(&k, &s, &r);
                let d = 1e-6 * H;
                for c in 0..D {
                    let mut e = Vector::<D>::zeros();
                    e[c] = d;
                    let fd = (shaped_value(&k, &s, &(r + e)) - shaped_value(&k, &s, &(r - e)))
                        / (2.0 * d);
                    let scale = g.norm().max(1e-3 * k.value(0.5 * H) / H);
                    assert!(
                        (fd - g[c]).abs() <= 1e-6 * scale,
                        "{}D {} a = {a}: ∂W/∂x{c} = {}, finite difference {fd}",
                        D,
                        k.kind(),
                        g[c]
                    );
                }
            }
        }
    }
}

#[test]
fn ellipsoidal_gradient_matches_finite_differences() {
    check_gradient_fd::<2>();
    check_gradient_fd::<3>();
}

fn check_properties<const D: usize>() {
    let mut rng = SplitMix64::new(2011);
    let k = KernelKind::CubicSpline.build::<D>(H).unwrap();
    for _ in 0..2000 {
        let u = Vector::<D>::from_fn(|_, _| rng.range(-20.0, 20.0));
        let dt = rng.range(0.0, 0.3);
        let stretch = Stretch {
            gain: rng.range(0.0, 5.0),
            a_max: rng.range(1.0, 2.5),
        };
        let s = Ellipsoid::<D>::from_velocity(&u, dt, H, &stretch);
        let (a, b) = (s.a(), s.b());
        assert!(
            a >= 1.0 && a <= stretch.a_max.max(1.0) && b <= 1.0,
            "a = {a}, b = {b}"
        );
        assert!((a * b.powi(D as i32 - 1) - 1.0).abs() < 1e-14);
        let hm = s.h_matrix();
        assert!(
            (determinant(&hm) - 1.0).abs() < 1e-12,
            "det H = {}",
            determinant(&hm)
        );
        if a > 1.0 {
            assert!(
                (s.axis().dot(&u) - u.norm()).abs() < 1e-9 * u.norm(),
                "axis ∥ u"
            );
        }
        let r = Vector::<D>::from_fn(|_, _| rng.range(-2.0 * H, 2.0 * H));
        // M = H², |H r|² = q², bounds b ≤ |r|/q·... : |r|²/a² ≤ q² ≤ |r|²/b².
        let mr = s.metric_times(&r);
        assert!((mr - hm * (hm * r)).norm() < 1e-12 * (1.0 + mr.norm()));
        let q2 = s.q2(&r);
        assert!((q2 - (hm * r).norm_squared()).abs() < 1e-12 * (1.0 + q2));
        let r2 = r.norm_squared();
        assert!(q2 >= r2 / (a * a) * (1.0 - 1e-12) && q2 <= r2 / (b * b) * (1.0 + 1e-12));
        if r.norm() >= a * H {
            assert_eq!(
                shaped_value(&k, &s, &r),
                0.0,
                "support inside the ball of radius a·h"
            );
        }
        assert_eq!(shaped_value(&k, &s, &r), shaped_value(&k, &s, &-r));
        assert_eq!(shaped_gradient(&k, &s, &-r), -shaped_gradient(&k, &s, &r));
    }
}

#[test]
fn random_shapes_keep_their_invariants() {
    check_properties::<2>();
    check_properties::<3>();
}
