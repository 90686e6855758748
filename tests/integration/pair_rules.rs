//! Pair rules on a seeded random cloud with random ellipsoidal shapes: the momentum-conserving
//! rules give equal and opposite pair forces (net force at rounding level), the `own` rule
//! does not (the test shows the defect exists). Net torque is reported, not asserted: forces
//! between ellipsoidal kernels are non-central under every rule.

use esph::kernel::{Kernel, KernelKind};
use esph::math::{Tensor, Vector};
use esph::rng::SplitMix64;
use esph::smoothing::{
    Ellipsoid, KernelShape, PairRule, SmoothingTensor, shaped_gradient, shaped_value,
};

struct Cloud<const D: usize> {
    x: Vec<Vector<D>>,
    shape: Vec<Ellipsoid<D>>,
    p: Vec<f64>,
    rho: Vec<f64>,
    m: Vec<f64>,
}

fn cloud<const D: usize>(n: usize, seed: u64) -> Cloud<D> {
    let mut g = SplitMix64::new(seed);
    let mut c = Cloud {
        x: vec![],
        shape: vec![],
        p: vec![],
        rho: vec![],
        m: vec![],
    };
    for _ in 0..n {
        c.x.push(Vector::<D>::from_fn(|_, _| g.range(0.0, 1.0)));
        let dir = Vector::<D>::from_fn(|_, _| g.range(-1.0, 1.0));
        c.shape.push(Ellipsoid::from_axes(g.range(1.0, 1.8), &dir));
        c.p.push(g.range(0.5, 2.0));
        c.rho.push(g.range(0.9, 1.1));
        c.m.push(g.range(0.8, 1.2));
    }
    c
}

/// (net force / Σ|F|, net torque / Σ|r × F|) for the pressure force
/// `F_i = −m_i Σ_j m_j (P_i/ρ_i² g_i + P_j/ρ_j² g_j)`, each particle gathering from all.
fn balance<const D: usize>(c: &Cloud<D>, rule: PairRule) -> (f64, f64) {
    let k = KernelKind::Spiky.build::<D>(0.5).unwrap();
    let n = c.x.len();
    let mut forces = vec![Vector::<D>::zeros(); n];
    let mut pairs = 0;
    for (i, force) in forces.iter_mut().enumerate() {
        for j in 0..n {
            if i == j {
                continue;
            }
            let r = c.x[i] - c.x[j];
            if r.norm() >= 1.8 * k.support() {
                continue;
            }
            let pk = rule.evaluate(&k, &c.shape[i], &c.shape[j], &r);
            if pk.grad_i.norm() > 0.0 {
                pairs += 1;
            }
            let (ai, aj) = (
                c.p[i] / (c.rho[i] * c.rho[i]),
                c.p[j] / (c.rho[j] * c.rho[j]),
            );
            *force -= (pk.grad_i * ai + pk.grad_j * aj) * (c.m[i] * c.m[j]);
        }
    }
    assert!(
        pairs > 10 * n,
        "the cloud must be dense enough to test anything ({pairs} pairs)"
    );
    let net: Vector<D> = forces.iter().sum();
    let total: f64 = forces.iter().map(|f| f.norm()).sum();
    let (mut torque, mut torque_scale) = (0.0, 0.0);
    if D >= 2 {
        for (x, f) in c.x.iter().zip(&forces) {
            let t = x[0] * f[1] - x[1] * f[0];
            torque += t;
            torque_scale += t.abs();
        }
    }
    (
        net.norm() / total,
        torque.abs() / torque_scale.max(f64::MIN_POSITIVE),
    )
}

fn check<const D: usize>() {
    let c = cloud::<D>(80, 1234 + D as u64);
    for rule in PairRule::ALL {
        let (net, torque) = balance(&c, rule);
        println!(
            "{}D {:<12} |ΣF|/Σ|F| = {net:.2e}   |Στ|/Σ|τ| (z) = {torque:.2e}",
            D,
            rule.name()
        );
        if rule.conserves_momentum() {
            assert!(net < 1e-12, "{}D {}: net force {net:e}", D, rule.name());
        } else {
            assert!(
                net > 1e-3,
                "{}D {}: the defect should show, net force {net:e}",
                D,
                rule.name()
            );
        }
    }
}

#[test]
fn momentum_conserving_rules_balance_2d() {
    check::<2>();
}

#[test]
fn momentum_conserving_rules_balance_3d() {
    check::<3>();
}

#[test]
fn rules_agree_when_shapes_are_isotropic() {
    let k = KernelKind::CubicSpline.build::<2>(1.0).unwrap();
    let iso = Ellipsoid::<2>::isotropic();
    let r = Vector::<2>::new(0.3, -0.2);
    for rule in PairRule::ALL {
        let pk = rule.evaluate(&k, &iso, &iso, &r);
        assert_eq!(pk.w, k.value(r.norm()), "{}", rule.name());
        assert_eq!(pk.grad_i, k.gradient(&r), "{}", rule.name());
        assert_eq!(pk.grad_j, k.gradient(&r), "{}", rule.name());
    }
}

/// The definitions of the module doc from the explicit transforms `H_i`, `H_j`: `W_i(r) =
/// w(|H_i r|)`, `∇W_i(r) = (w′(q)/q) H_i² r`, and for `pair_tensor` `det H̄ w(|H̄ r|)`.
fn by_definition<K: Kernel<2>>(
    rule: PairRule,
    k: &K,
    si: &Ellipsoid<2>,
    sj: &Ellipsoid<2>,
    r: &Vector<2>,
) -> (f64, Vector<2>, Vector<2>) {
    use esph::smoothing::KernelShape;
    let own = |s: &Ellipsoid<2>| {
        let h = s.h_matrix();
        let q = (h * r).norm();
        (k.value(q), h * h * r * k.derivative_over_r(q))
    };
    let ((wi, gi), (wj, gj)) = (own(si), own(sj));
    match rule {
        PairRule::Own => (wi, gi, gi),
        PairRule::Average => (0.5 * (wi + wj), (gi + gj) * 0.5, (gi + gj) * 0.5),
        PairRule::PerTerm => (wi, gi, gj),
        PairRule::PairTensor => {
            let h = (si.h_matrix() + sj.h_matrix()) * 0.5;
            let q = (h * r).norm();
            let g = h * h * r * (h.determinant() * k.derivative_over_r(q));
            (h.determinant() * k.value(q), g, g)
        }
    }
}

/// One pair geometry, computed once, serves kernels of different supports (the solver
/// shares it between the pressure gradient, the viscosity Laplacian and continuity): each
/// kernel's weights match the definitions, and `per_term`'s geometry also serves `average`.
#[test]
fn one_pair_geometry_serves_every_kernel_of_the_pair() {
    let c = cloud::<2>(40, 99);
    let kernels = [
        KernelKind::WendlandC2.build::<2>(0.5).unwrap(),
        KernelKind::ViscosityLaplacian.build::<2>(0.25).unwrap(),
    ];
    let close = |a: f64, b: f64, scale: f64| (a - b).abs() <= 1e-12 * scale;
    let mut inside = 0;
    for i in 0..c.x.len() {
        for j in 0..c.x.len() {
            let r = c.x[i] - c.x[j];
            for rule in PairRule::ALL {
                let geometry = rule.geometry(&c.shape[i], &c.shape[j], &r);
                let mut uses = vec![rule];
                if rule == PairRule::PerTerm {
                    uses.push(PairRule::Average);
                }
                for &use_as in &uses {
                    assert!(geometry.serves(use_as));
                    for k in &kernels {
                        let (w, gi, gj) = by_definition(use_as, k, &c.shape[i], &c.shape[j], &r);
                        let pk = use_as.kernel(k, &geometry);
                        let scale_w = k.value(0.0).abs();
                        let scale_g = 1.0 + gi.norm() + gj.norm();
                        inside += (w != 0.0) as usize;
                        assert!(close(pk.w, w, scale_w), "{rule:?} as {use_as:?}: w");
                        assert!(close(use_as.value(k, &geometry), w, scale_w));
                        for d in 0..2 {
                            assert!(close(pk.grad_i[d], gi[d], scale_g), "{use_as:?}: g_i");
                            assert!(close(pk.grad_j[d], gj[d], scale_g), "{use_as:?}: g_j");
                        }
                    }
                }
            }
        }
    }
    assert!(inside > 1000, "too few pairs inside a support ({inside})");
    let g = PairRule::Average.geometry(&c.shape[0], &c.shape[1], &(c.x[0] - c.x[1]));
    assert!(!g.serves(PairRule::PairTensor) && !g.serves(PairRule::PerTerm));
}

/// A scaled smoothing tensor (ASPH's `det G ≠ 1`): with both particles alike every rule is
/// the shape's own normalised kernel `det G · w(|G r|)`, and `average` of two different
/// scales is the mean of the two normalised kernels.
#[test]
fn rules_carry_the_normalisation_of_a_scaled_smoothing_tensor() {
    let k = KernelKind::WendlandC2.build::<2>(1.0).unwrap();
    let m = Tensor::<2>::new(1.4, 0.3, 0.3, 0.8);
    let (si, sj) = (
        SmoothingTensor::<2>::from_metric_with_det(&m, 1.8, 1.3).unwrap(),
        SmoothingTensor::<2>::from_metric_with_det(&m, 1.8, 0.8).unwrap(),
    );
    let r = Vector::<2>::new(0.3, -0.2);
    let (w_i, g_i) = (shaped_value(&k, &si, &r), shaped_gradient(&k, &si, &r));
    assert!((w_i / (1.3 * k.value(si.q2(&r).sqrt())) - 1.0).abs() < 1e-12);
    for rule in PairRule::ALL {
        let pk = rule.evaluate(&k, &si, &si, &r);
        assert!((pk.w - w_i).abs() < 1e-12 * w_i, "{}", rule.name());
        assert!(
            (pk.grad_i - g_i).norm() < 1e-12 * g_i.norm(),
            "{}",
            rule.name()
        );
    }
    let avg = PairRule::Average.evaluate(&k, &si, &sj, &r);
    let w_j = shaped_value(&k, &sj, &r);
    assert!((avg.w - 0.5 * (w_i + w_j)).abs() < 1e-12 * w_i);
}
