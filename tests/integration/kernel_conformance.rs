//! Conformance of every kernel in every dimension where it is defined: normalisation by
//! quadrature, vanishing first moment of the gradient, first-moment consistency
//! `∫ r ⊗ ∇W = −I`, compact support, gradient and Laplacian against finite differences, and
//! the odd symmetry of the gradient. A kernel added to `KernelKind::ALL` inherits all of it.

use esph::kernel::{AnyKernel, Kernel, KernelKind, Normalisation};
use esph::math::{Vector, unit_sphere_area};
use esph::quadrature::{BallQuadrature, adaptive_gauss_kronrod, integrate_ball};
use esph::rng::SplitMix64;

const H: f64 = 0.7;

fn kernels<const D: usize>() -> Vec<AnyKernel<D>> {
    KernelKind::ALL
        .iter()
        .filter(|k| k.dimensions().contains(&D))
        .map(|k| k.build::<D>(H).expect("defined in D"))
        .collect()
}

/// `∫ W dV` (or `∫ L r² dV` for a Laplacian kernel) from the radial integral.
fn radial_normalisation<const D: usize>(k: &AnyKernel<D>) -> f64 {
    let power = match k.normalisation() {
        Normalisation::Unit => D as i32 - 1,
        Normalisation::SecondMoment => D as i32 + 1,
    };
    let (v, _) = adaptive_gauss_kronrod(|r| [k.value(r) * r.powi(power)], 0.0, H, 1e-15, 4000);
    unit_sphere_area(D) * v[0]
}

fn expected_normalisation<const D: usize>(k: &AnyKernel<D>) -> f64 {
    match k.normalisation() {
        Normalisation::Unit => 1.0,
        Normalisation::SecondMoment => 2.0 * D as f64,
    }
}

fn check_normalisation<const D: usize>() {
    for k in kernels::<D>() {
        let err = radial_normalisation(&k) - expected_normalisation(&k);
        println!(
            "{}D {:<20} normalisation error {err:+.3e}",
            D,
            k.kind().name()
        );
        assert!(
            err.abs() < 1e-8,
            "{}D {}: normalisation error {err:e}",
            D,
            k.kind()
        );
    }
}

#[test]
fn normalisation_1d() {
    check_normalisation::<1>();
}
#[test]
fn normalisation_2d() {
    check_normalisation::<2>();
}
#[test]
fn normalisation_3d() {
    check_normalisation::<3>();
}

/// `∫ ∇W dV = 0` and `∫ r ⊗ ∇W dV = −I`, integrated over the ball in world coordinates.
fn check_gradient_moments<const D: usize>() {
    for k in kernels::<D>() {
        if k.normalisation() != Normalisation::Unit {
            continue;
        }
        // Müller's viscosity kernel has |∇W| ~ 1/r²: its first moment converges, but ∫∇W
        // along a ray diverges in 2D (only the principal value vanishes).
        let first_ok = !(k.kind() == KernelKind::MullerViscosity && D == 2);
        let q = BallQuadrature::default();
        let out = integrate_ball::<D, 13>(
            |r| {
                let g = k.gradient(r);
                let mut v = [0.0; 13];
                for a in 0..D {
                    if first_ok {
                        v[a] = g[a];
                    }
                    for b in 0..D {
                        v[3 + a * D + b] = r[a] * g[b];
                    }
                }
                v[12] = if first_ok { g.norm() } else { 0.0 };
                v
            },
            |_| H,
            q,
        );
        let scale = out[12];
        if first_ok {
            let first = (0..D).map(|a| out[a].abs()).fold(0.0, f64::max);
            println!(
                "{}D {:<20} |∫∇W| = {first:.3e} (∫|∇W| = {scale:.3e})",
                D,
                k.kind().name()
            );
            assert!(
                first < 1e-10 * scale,
                "{}D {}: ∫∇W = {first:e}",
                D,
                k.kind()
            );
        }
        let mut worst = 0.0_f64;
        for a in 0..D {
            for b in 0..D {
                let target = if a == b { -1.0 } else { 0.0 };
                worst = worst.max((out[3 + a * D + b] - target).abs());
            }
        }
        println!(
            "{}D {:<20} max|∫r⊗∇W + I| = {worst:.3e}",
            D,
            k.kind().name()
        );
        assert!(worst < 1e-9, "{}D {}: ∫ r⊗∇W + I = {worst:e}", D, k.kind());
    }
}

#[test]
fn gradient_moments_1d() {
    check_gradient_moments::<1>();
}
#[test]
fn gradient_moments_2d() {
    check_gradient_moments::<2>();
}
#[test]
fn gradient_moments_3d() {
    check_gradient_moments::<3>();
}

fn check_support<const D: usize>() {
    for k in kernels::<D>() {
        for r in [H, H * (1.0 + 1e-12), 1.5 * H, 3.0 * H] {
            assert_eq!(
                k.value(r),
                0.0,
                "{}D {} W({r}) ≠ 0 outside support",
                D,
                k.kind()
            );
            assert_eq!(k.derivative(r), 0.0, "{}D {} W′({r}) ≠ 0", D, k.kind());
        }
        let inside = k.value(H * (1.0 - 1e-3));
        assert!(
            inside > 0.0,
            "{}D {}: W just inside the support is {inside}",
            D,
            k.kind()
        );
        assert!(k.value(0.5 * H) > 0.0);
    }
}

#[test]
fn support_is_respected() {
    check_support::<1>();
    check_support::<2>();
    check_support::<3>();
}

/// Radii away from the origin (singular kernels) for derivative checks.
const RADII: [f64; 7] = [0.11, 0.23, 0.41, 0.52, 0.61, 0.77, 0.93];

fn check_finite_differences<const D: usize>() {
    let mut rng = SplitMix64::new(7);
    for k in kernels::<D>() {
        for s in RADII {
            let r = s * H;
            let d = 1e-6 * H;
            let fd = (k.value(r + d) - k.value(r - d)) / (2.0 * d);
            let an = k.derivative(r);
            assert!(
                (fd - an).abs() <= 1e-6 * an.abs().max(1e-3 * k.value(0.5 * H) / H),
                "{}D {} W′({r}) = {an}, finite difference {fd}",
                D,
                k.kind()
            );
            // Vector gradient against finite differences of W(|r|) along each axis.
            let mut dir = Vector::<D>::from_fn(|_, _| rng.range(-1.0, 1.0));
            dir /= dir.norm();
            let x = dir * r;
            let g = k.gradient(&x);
            for a in 0..D {
                let mut e = Vector::<D>::zeros();
                e[a] = d;
                let fd = (k.value((x + e).norm()) - k.value((x - e).norm())) / (2.0 * d);
                assert!(
                    (fd - g[a]).abs() <= 1e-6 * g.norm().max(1e-3 * k.value(0.5 * H) / H),
                    "{}D {} ∂W/∂x{a} = {}, finite difference {fd}",
                    D,
                    k.kind(),
                    g[a]
                );
            }
            // Laplacian against the divergence of the gradient by central differences.
            if let Some(lap) = k.laplacian(r) {
                let d = 1e-5 * H;
                let mut div = 0.0;
                for a in 0..D {
                    let mut e = Vector::<D>::zeros();
                    e[a] = d;
                    div += (k.gradient(&(x + e))[a] - k.gradient(&(x - e))[a]) / (2.0 * d);
                }
                let scale = lap.abs().max(k.value(0.5 * H) / (H * H));
                assert!(
                    (div - lap).abs() <= 1e-5 * scale,
                    "{}D {} ∇²W({r}) = {lap}, finite-difference divergence {div}",
                    D,
                    k.kind()
                );
            }
        }
    }
}

#[test]
fn derivatives_match_finite_differences() {
    check_finite_differences::<1>();
    check_finite_differences::<2>();
    check_finite_differences::<3>();
}

fn check_odd_gradient<const D: usize>() {
    let mut rng = SplitMix64::new(11);
    for k in kernels::<D>() {
        for _ in 0..200 {
            let x = Vector::<D>::from_fn(|_, _| rng.range(-H, H));
            assert_eq!(k.gradient(&-x), -k.gradient(&x), "{}D {}", D, k.kind());
        }
        assert_eq!(k.gradient(&Vector::<D>::zeros()), Vector::<D>::zeros());
    }
}

#[test]
fn gradient_is_odd() {
    check_odd_gradient::<1>();
    check_odd_gradient::<2>();
    check_odd_gradient::<3>();
}

#[test]
fn undefined_dimensions_are_errors() {
    let err = KernelKind::MullerViscosity.build::<1>(1.0).unwrap_err();
    assert!(err.to_string().contains("not defined in 1D"), "{err}");
    assert!(KernelKind::Poly6.build::<2>(0.0).is_err());
    assert!(KernelKind::Poly6.build::<2>(f64::NAN).is_err());
}
