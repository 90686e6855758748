//! The confined-flow terms (transport velocity, EDAC, tensile control, Adami's pressure form):
//! a brute-force oracle for every new neighbour operator, a uniform periodic flow that must
//! stay uniform, EDAC fluid at rest, momentum conservation where the scheme promises it, and
//! SPH = eSPH(gain 0) bit for bit with the terms on.

use esph::kernel::{Kernel, KernelKind, WendlandC2};
use esph::math::Vector;
use esph::method::*;
use esph::neighbour::Domain;
use esph::scene::{self, Scene};
use esph::smoothing::{Ellipsoid, KernelShape, PairRule, Stretch, shaped_value_gradient};
use std::f64::consts::TAU;

const C0: f64 = 10.0;
const NU: f64 = 0.01;
const ETA: f64 = 1.0 / 30.0;

fn base_terms(form: PressureForm) -> SphTerms {
    SphTerms {
        density: Density::Summation {
            kernel: KernelKind::WendlandC2,
        },
        eos: Eos::Linear {
            sound: SoundSpeed::Given { c0: C0 },
            clamp_negative: false,
        },
        pressure: Pressure {
            form,
            kernel: KernelKind::WendlandC2,
        },
        viscosity: Viscosity::Morris1997 { nu: NU, eta: ETA },
        ..SphTerms::default()
    }
}

/// Adami's TVF with the extra stress, EDAC, Monaghan's artificial stress, Adami's form.
fn adami_terms() -> SphTerms {
    adami_terms_mean(false)
}

/// [`adami_terms`] with EDAC's `subtract_mean`.
fn adami_terms_mean(subtract_mean: bool) -> SphTerms {
    SphTerms {
        transport_velocity: Some(TransportVelocity::Adami2013 {
            background: 1.0,
            extra_stress: true,
        }),
        edac: Some(Edac {
            subtract_mean,
            ..Edac::default()
        }),
        tensile: Some(TensileControl::Monaghan2000 { epsilon: 0.2, n: 4 }),
        ..base_terms(PressureForm::Adami2013)
    }
}

/// Zhang's GTVF, EOS pressure, Sun's tensile control, Monaghan's form.
fn zhang_terms() -> SphTerms {
    SphTerms {
        transport_velocity: Some(TransportVelocity::Zhang2017 {
            reference: 1.0,
            extra_stress: true,
        }),
        tensile: Some(TensileControl::Sun2018 {}),
        ..base_terms(PressureForm::Monaghan1992)
    }
}

fn esph(terms: SphTerms, gain: f64, rule: PairRule, transport: bool) -> Method {
    let mut e = EsphTerms::from_sph(terms, Stretch { gain, a_max: 1.8 });
    e.pair_rule = rule;
    if transport {
        e.stretch_velocity = Some(StretchVelocity::Transport);
    }
    Method::Esph(e)
}

/// A jittered periodic unit box, `n × n`, support 3Δx, with a smooth shear velocity.
fn cloud(n: usize, jitter: f64, seed: u64) -> Scene<2> {
    let dx = 1.0 / n as f64;
    let mut s =
        scene::periodic_box::<2>(&Vector::<2>::new(1.0, 1.0), dx, 3.0 * dx, 1.0, jitter, seed);
    for k in 0..s.particles.len() {
        let x = s.particles.x[k];
        s.particles.v[k] = Vector::<2>::new((TAU * x[1]).sin(), 0.7 * (TAU * x[0]).cos());
    }
    s
}

fn config() -> RunConfig {
    RunConfig {
        reorder_every: 0,
        density_error_bound: 1.0,
        ..RunConfig::default()
    }
}

/// The state a force evaluation starts from.
struct State {
    x: Vec<Vector<2>>,
    v: Vec<Vector<2>>,
    p: Vec<f64>,
    dv: Vec<Vector<2>>,
    m: f64,
}

/// What the oracle returns per fluid particle: `dv/dt`, `dṽ/dt − dv/dt`, `dp/dt`.
struct Oracle {
    acc: Vec<Vector<2>>,
    shift: Vec<Vector<2>>,
    dp: Vec<f64>,
}

/// Brute-force evaluation over all pairs (minimum image) of the method's terms as written
/// in the module docs of `transport_velocity`, `edac`, `tensile` and the pressure forms,
/// with the kernel average rule and stretched shapes for eSPH (`gain > 0`).
fn oracle(
    terms: &SphTerms,
    s: &State,
    dt: f64,
    h: f64,
    dx: f64,
    stretch: Option<(Stretch, bool)>,
) -> Oracle {
    let n = s.x.len();
    let domain =
        Domain::new(Vector::<2>::zeros(), Vector::<2>::new(1.0, 1.0)).with_periodic([true, true]);
    let k = WendlandC2::<2>::new(h).unwrap();
    let half = WendlandC2::<2>::new(0.5 * h).unwrap();
    let shapes: Vec<Ellipsoid<2>> = (0..n)
        .map(|i| match stretch {
            Some((st, transport)) => {
                let u = if transport && !s.dv.is_empty() {
                    s.v[i] + s.dv[i]
                } else {
                    s.v[i]
                };
                Ellipsoid::from_velocity(&u, dt, h, &st)
            }
            None => Ellipsoid::isotropic(),
        })
        .collect();
    // (W̄, ḡ) of the pair under the average rule.
    let pair = |kern: &WendlandC2<2>, i: usize, j: usize, r: &Vector<2>| {
        let (wi, gi) = shaped_value_gradient(kern, &shapes[i], r);
        let (wj, gj) = shaped_value_gradient(kern, &shapes[j], r);
        (0.5 * (wi + wj), (gi + gj) * 0.5)
    };
    let r_of = |i: usize, j: usize| domain.min_image(s.x[i] - s.x[j]);
    let m = s.m;
    let rho: Vec<f64> = (0..n)
        .map(|i| {
            m * k.value(0.0)
                + (0..n)
                    .filter(|&j| j != i)
                    .map(|j| m * pair(&k, i, j, &r_of(i, j)).0)
                    .sum::<f64>()
        })
        .collect();
    let vol: Vec<f64> = rho.iter().map(|r| m / r).collect();
    let c0 = C0;
    let mut p: Vec<f64> = match terms.edac {
        Some(_) => s.p.clone(),
        None => rho.iter().map(|r| c0 * c0 * (r - 1.0)).collect(),
    };
    let mut dp = Vec::new();
    if let Some(e) = terms.edac {
        let nu_e = e.alpha * c0 * h / 24.0;
        let eps2 = (h / 30.0).powi(2);
        dp = (0..n)
            .map(|i| {
                (0..n)
                    .filter(|&j| j != i)
                    .map(|j| {
                        let r = r_of(i, j);
                        let (_, g) = pair(&k, i, j, &r);
                        let div = rho[i] / rho[j] * c0 * c0 * m * (s.v[i] - s.v[j]).dot(&g);
                        let eta = 2.0 * nu_e * rho[i] * rho[j] / (rho[i] + rho[j]);
                        let damp = (vol[i].powi(2) + vol[j].powi(2)) / m * eta * r.dot(&g)
                            / (r.norm_squared() + eps2)
                            * (p[i] - p[j]);
                        div + damp
                    })
                    .sum()
            })
            .collect();
        for i in 0..n {
            p[i] += dt * dp[i];
        }
    }
    // EDAC's `subtract_mean`: the mean over i and its neighbours (either support covers
    // the pair), from the advanced pressures; no subtraction otherwise.
    let p_mean: Vec<f64> = (0..n)
        .map(|i| match terms.edac {
            Some(e) if e.subtract_mean => {
                let near: Vec<usize> = (0..n)
                    .filter(|&j| {
                        let r = r_of(i, j);
                        j != i && (shapes[i].q2(&r) < h * h || shapes[j].q2(&r) < h * h)
                    })
                    .collect();
                (p[i] + near.iter().map(|&j| p[j]).sum::<f64>()) / (near.len() + 1) as f64
            }
            _ => 0.0,
        })
        .collect();
    let w_dx = k.value(dx);
    let stress = |i: usize| match terms.tensile {
        Some(TensileControl::Monaghan2000 { epsilon, .. }) if p[i] < 0.0 => {
            -epsilon * p[i] / rho[i].powi(2)
        }
        _ => 0.0,
    };
    let mut acc = vec![Vector::<2>::zeros(); n];
    let mut shift = vec![Vector::<2>::zeros(); n];
    for i in 0..n {
        let sun = matches!(terms.tensile, Some(TensileControl::Sun2018 {})) && p[i] < 0.0;
        let mut a = Vector::<2>::zeros();
        let mut b = Vector::<2>::zeros();
        let (pi, pm) = (p[i], p_mean[i]);
        for j in (0..n).filter(|&j| j != i) {
            let r = r_of(i, j);
            let (w, g) = pair(&k, i, j, &r);
            a -= if sun {
                g * (vol[j] * (p[j] - p[i]) / rho[i])
            } else {
                match terms.pressure.form {
                    PressureForm::Adami2013 => {
                        g * ((vol[i].powi(2) + vol[j].powi(2)) / ((rho[i] + rho[j]) * m)
                            * (rho[j] * (pi - pm) + rho[i] * (p[j] - pm)))
                    }
                    _ => g * (m * ((pi - pm) / rho[i].powi(2) + (p[j] - pm) / rho[j].powi(2))),
                }
            };
            if let Some(TensileControl::Monaghan2000 { n: e, .. }) = terms.tensile {
                a -= g * (m * (stress(i) + stress(j)) * (w / w_dx).powi(e));
            }
            let morris = NU * (rho[i] + rho[j]) / (rho[i] * rho[j]) * r.dot(&g)
                / (r.norm_squared() + (ETA * h).powi(2));
            a += (s.v[i] - s.v[j]) * (m * morris);
            match terms.transport_velocity {
                Some(TransportVelocity::Adami2013 { background, .. }) => {
                    let v2 = vol[i].powi(2) + vol[j].powi(2);
                    b -= g * (background * c0 * c0 / m * v2);
                    let ag =
                        s.v[i] * (rho[i] * s.dv[i].dot(&g)) + s.v[j] * (rho[j] * s.dv[j].dot(&g));
                    a += ag * (0.5 * v2 / m);
                }
                Some(TransportVelocity::Zhang2017 { reference, .. }) => {
                    let p0 = (10.0 * p[i].abs()).min(reference * c0 * c0);
                    let (_, gh) = pair(&half, i, j, &r);
                    b -= gh * (p0 * m / rho[i].powi(2));
                    let ag =
                        s.v[i] * (s.dv[i].dot(&g) / rho[i]) + s.v[j] * (s.dv[j].dot(&g) / rho[j]);
                    a += ag * m;
                }
                None => {}
            }
        }
        acc[i] = a;
        shift[i] = b;
    }
    Oracle { acc, shift, dp }
}

fn max_norm(v: &[Vector<2>]) -> f64 {
    v.iter().map(|x| x.norm()).fold(0.0, f64::max)
}

/// Runs one step (so that `δv` is set), snapshots the state, runs the second step and
/// compares its evaluation with the oracle.
fn check_against_oracle(terms: SphTerms, method: Method, stretch: Option<(Stretch, bool)>) {
    let n = 16;
    let dx = 1.0 / n as f64;
    let mut sim = Simulation::new(method, cloud(n, 0.15, 5), config()).unwrap();
    sim.step().unwrap();
    let p = sim.particles();
    let nf = p.n_fluid();
    let state = State {
        x: p.x[..nf].to_vec(),
        v: p.v[..nf].to_vec(),
        p: p.p[..nf].to_vec(),
        dv: sim.transport_correction().to_vec(),
        m: p.m[0],
    };
    assert!(
        max_norm(&state.dv) > 1e-4,
        "the transport correction must be active"
    );
    let d = sim.step().unwrap();
    if stretch.is_some() {
        assert!(d.a_max > 1.2, "eSPH must be stretching: {d:?}");
    }
    let o = oracle(&terms, &state, d.dt, 3.0 * dx, dx, stretch);
    let close = |got: &[Vector<2>], want: &[Vector<2>], what: &str| {
        let scale = max_norm(want);
        assert!(scale > 0.0, "{what}: zero");
        for (i, (g, w)) in got.iter().zip(want).enumerate() {
            assert!(
                (g - w).norm() <= 1e-10 * scale,
                "{what} {i}: {g} vs {w} (scale {scale})"
            );
        }
    };
    close(sim.accelerations(), &o.acc, "acceleration");
    close(
        sim.transport_acceleration(),
        &o.shift,
        "transport acceleration",
    );
    if terms.edac.is_some() {
        let scale = o.dp.iter().map(|x| x.abs()).fold(0.0, f64::max);
        for (g, w) in sim.pressure_rate().iter().zip(&o.dp) {
            assert!((g - w).abs() <= 1e-10 * scale, "dp/dt {g} vs {w}");
        }
    } else {
        assert!(sim.pressure_rate().is_empty());
    }
}

#[test]
fn adami_tvf_edac_and_artificial_stress_match_brute_force() {
    for mean in [false, true] {
        let t = adami_terms_mean(mean);
        check_against_oracle(t, Method::Sph(t), None);
    }
}

#[test]
fn zhang_gtvf_and_sun_control_match_brute_force() {
    check_against_oracle(zhang_terms(), Method::Sph(zhang_terms()), None);
}

#[test]
fn stretched_kernels_enter_the_new_terms_through_the_pair_rule() {
    let st = Stretch {
        gain: 300.0,
        a_max: 1.8,
    };
    for transport in [false, true] {
        check_against_oracle(
            adami_terms(),
            esph(adami_terms(), st.gain, PairRule::Average, transport),
            Some((st, transport)),
        );
        check_against_oracle(
            zhang_terms(),
            esph(zhang_terms(), st.gain, PairRule::Average, transport),
            Some((st, transport)),
        );
    }
}

/// On a perfect periodic lattice `Σ_j ∇W_ij = 0`: the background pressure moves nothing and
/// a uniform flow stays uniform (velocity and lattice) under every transport form, with EDAC
/// and the extra stress on, to round-off.
#[test]
fn transport_velocity_keeps_a_uniform_periodic_flow_uniform() {
    let u = Vector::<2>::new(1.0, 0.3);
    for terms in [adami_terms(), zhang_terms()] {
        let mut s = cloud(20, 0.0, 1);
        s.particles.v.iter_mut().for_each(|v| *v = u);
        let x0 = s.particles.x.clone();
        let domain = s.domain;
        let mut sim = Simulation::new(Method::Sph(terms), s, RunConfig::default()).unwrap();
        let out = sim.run(1.0, 200, |_, _| {});
        assert!(out.is_completed(), "{out:?}");
        let p = sim.particles();
        let t = sim.time();
        for i in 0..p.n_fluid() {
            assert!((p.v[i] - u).norm() < 1e-12, "{:?}", p.v[i]);
            let k = p.id[i] as usize;
            let drift = domain.min_image(p.x[i] - x0[k] - u * t).norm();
            assert!(drift < 1e-10, "particle {k} drifted {drift}");
        }
        assert!(max_norm(sim.transport_correction()) < 1e-12);
    }
}

/// With EDAC the pressure is a state that only velocity divergence and pressure differences
/// change: a jittered fluid at rest, and a jittered uniform flow without the extra stress,
/// keep their velocity exactly while the transport velocity regularises the particles (the
/// spread of the number density falls).
#[test]
fn edac_keeps_a_disordered_fluid_at_rest_and_a_uniform_flow_uniform() {
    let spread = |sim: &Simulation<2>| {
        let rho = &sim.particles().rho[..sim.particles().n_fluid()];
        let mean = rho.iter().sum::<f64>() / rho.len() as f64;
        (rho.iter().map(|r| (r - mean).powi(2)).sum::<f64>() / rho.len() as f64).sqrt()
    };
    for u in [Vector::<2>::zeros(), Vector::<2>::new(0.8, -0.5)] {
        let mut s = cloud(20, 0.2, 9);
        s.particles.v.iter_mut().for_each(|v| *v = u);
        let terms = SphTerms {
            transport_velocity: Some(TransportVelocity::Adami2013 {
                background: 1.0,
                extra_stress: false,
            }),
            edac: Some(Edac::default()),
            ..base_terms(PressureForm::Adami2013)
        };
        let mut sim = Simulation::new(Method::Sph(terms), s, config()).unwrap();
        sim.step().unwrap();
        let before = spread(&sim);
        let out = sim.run(1.0, 300, |_, _| {});
        assert!(out.is_completed(), "{out:?}");
        let p = sim.particles();
        for i in 0..p.n_fluid() {
            assert_eq!(p.v[i], u, "particle {i}");
            assert_eq!(p.p[i], 0.0);
        }
        let after = spread(&sim);
        assert!(after < 0.5 * before, "density spread {before} -> {after}");
    }
}

/// Adami's form, both transport forms' extra stress and Monaghan's artificial stress are
/// antisymmetric pair terms: a disordered, stretching eSPH cloud keeps its momentum to
/// round-off under the symmetric pair rules. Sun et al.'s difference form does not (it is
/// not a pair-antisymmetric force): the control.
#[test]
fn momentum_is_conserved_except_by_the_difference_form() {
    let net = |terms: SphTerms, rule: PairRule| {
        let mut sim =
            Simulation::new(esph(terms, 500.0, rule, true), cloud(20, 0.2, 3), config()).unwrap();
        let m = sim.particles().m[0];
        let p0 = sim
            .particles()
            .v
            .iter()
            .fold(Vector::<2>::zeros(), |a, v| a + v)
            * m;
        let out = sim.run(1.0, 50, |_, _| {});
        assert!(out.is_completed(), "{out:?}");
        let d = sim.diagnostics();
        assert!(d.a_max > 1.2, "{d:?}");
        (Vector::<2>::new(d.momentum[0], d.momentum[1]) - p0).norm() / d.mass
    };
    let zhang_monaghan = SphTerms {
        tensile: Some(TensileControl::Monaghan2000 { epsilon: 0.2, n: 4 }),
        ..zhang_terms()
    };
    for rule in [PairRule::Average, PairRule::PerTerm] {
        assert!(net(adami_terms(), rule) < 1e-12, "{rule:?}");
        assert!(net(zhang_monaghan, rule) < 1e-12, "{rule:?}");
    }
    assert!(net(zhang_terms(), PairRule::Average) > 1e-8);
}

/// Sun et al.'s difference form exerts no force under a uniform (negative) pressure on a
/// disordered cloud, where the standard form pulls the particles together.
#[test]
fn difference_form_has_no_force_under_uniform_tension() {
    let run = |tensile: Option<TensileControl>| {
        let mut s = cloud(20, 0.2, 4);
        s.particles
            .v
            .iter_mut()
            .for_each(|v| *v = Vector::<2>::zeros());
        // EDAC keeps the initial EOS pressure of ρ = 0.99 ρ₀: p = −0.01 ρ₀c₀² everywhere.
        s.particles.rho.iter_mut().for_each(|r| *r = 0.99);
        let terms = SphTerms {
            edac: Some(Edac::default()),
            tensile,
            ..base_terms(PressureForm::Monaghan1992)
        };
        let mut sim = Simulation::new(Method::Sph(terms), s, config()).unwrap();
        sim.step().unwrap();
        assert!((sim.particles().p[0] + 0.01 * C0 * C0).abs() < 1e-12);
        max_norm(sim.accelerations())
    };
    assert!(run(None) > 1.0);
    assert_eq!(run(Some(TensileControl::Sun2018 {})), 0.0);
}

fn states(sim: &Simulation<2>) -> Vec<(u32, [u64; 6])> {
    let p = sim.particles();
    let mut v: Vec<_> = (0..p.n_fluid())
        .map(|i| {
            let b = |x: f64| x.to_bits();
            (
                p.id[i],
                [
                    b(p.x[i][0]),
                    b(p.x[i][1]),
                    b(p.v[i][0]),
                    b(p.v[i][1]),
                    b(p.rho[i]),
                    b(p.p[i]),
                ],
            )
        })
        .collect();
    v.sort();
    v
}

/// SPH and eSPH with `gain = 0` are one code path with the new terms on too: a Couette
/// channel (walls, a moving wall) gives bit-identical trajectories, with either stretch
/// velocity and both integrators.
#[test]
fn sph_equals_esph_with_gain_zero_with_the_new_terms() {
    let couette = || {
        let dx = 0.02;
        let mut s = scene::couette::<2>(0.2, 0.2, dx, 3.0 * dx, 6, 1.0, 1.0);
        for k in 0..s.particles.n_fluid() {
            let y = s.particles.x[k][1];
            s.particles.v[k] = Vector::<2>::new(y / 0.2, 0.1 * (TAU * y / 0.2).sin());
        }
        s
    };
    let background = SphTerms {
        tensile: Some(TensileControl::BackgroundPressure { pressure: 0.05 }),
        ..base_terms(PressureForm::Monaghan1992)
    };
    let cases = [
        (adami_terms(), Integrator::SymplecticEuler, false),
        (adami_terms(), Integrator::Leapfrog, true),
        (zhang_terms(), Integrator::SymplecticEuler, true),
        (background, Integrator::Leapfrog, false),
    ];
    for (terms, integrator, transport) in cases {
        let config = RunConfig {
            integrator,
            reorder_every: 7,
            ..RunConfig::default()
        };
        let mut sph = Simulation::new(Method::Sph(terms), couette(), config).unwrap();
        let mut e = Simulation::new(
            esph(terms, 0.0, PairRule::Average, transport),
            couette(),
            config,
        )
        .unwrap();
        let a = sph.run(1.0, 120, |_, _| {});
        let b = e.run(1.0, 120, |_, _| {});
        assert!(a.is_completed(), "{a:?}");
        assert_eq!(a, b);
        assert_eq!(states(&sph), states(&e), "{integrator:?}");
        assert_eq!(sph.wall_force(), e.wall_force());
    }
}

#[test]
fn bad_options_are_rejected_with_their_key() {
    let err = |m: Method| {
        Simulation::new(m, cloud(16, 0.0, 1), config())
            .unwrap_err()
            .to_string()
    };
    let mut e = EsphTerms::from_sph(base_terms(PressureForm::Monaghan1992), Stretch::default());
    e.stretch_velocity = Some(StretchVelocity::Transport);
    assert!(err(Method::Esph(e)).contains("transport_velocity"));
    let t = SphTerms {
        edac: Some(Edac {
            alpha: -1.0,
            ..Edac::default()
        }),
        ..base_terms(PressureForm::Monaghan1992)
    };
    assert!(err(Method::Sph(t)).contains("edac.alpha"));
    let t = SphTerms {
        transport_velocity: Some(TransportVelocity::Zhang2017 {
            reference: 0.0,
            extra_stress: true,
        }),
        ..base_terms(PressureForm::Monaghan1992)
    };
    assert!(err(Method::Sph(t)).contains("transport_velocity.reference"));
}

/// The new passes gather per particle in a fixed neighbour order: one and two threads give
/// the same trajectory bit for bit.
#[test]
fn one_and_two_threads_agree_with_the_new_terms() {
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let method = esph(adami_terms_mean(true), 300.0, PairRule::Average, true);
            let mut sim = Simulation::new(method, cloud(24, 0.1, 2), RunConfig::default()).unwrap();
            let out = sim.run(1.0, 60, |_, _| {});
            (out, states(&sim))
        })
    };
    assert_eq!(run(1), run(2));
}
