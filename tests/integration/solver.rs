//! Solver physics and engineering checks: hydrostatic tank (pressure profile and rest),
//! the force on the walls against the momentum balance, dam-break front against Martin & Moyce
//! 1952, SPH = eSPH(a ≡ 1) bit for bit, thread-count independence, conservation, Couette flow
//! with a moving wall, a sponge driving a periodic channel, failure as a result.

use esph::diagnostics::{Instability, Outcome};
use esph::kernel::KernelKind;
use esph::math::Vector;
use esph::method::*;
use esph::particles::Particles;
use esph::scene::{self, Scene};
use esph::smoothing::PairRule;

use std::f64::consts::TAU;

const RHO0: f64 = 1000.0;

fn tait(c0: f64) -> Eos {
    Eos::Tait {
        sound: SoundSpeed::Given { c0 },
        clamp_negative: true,
    }
}

/// Adami 2012-like tank, `g = 1`, `H = 0.5`, `Δx = H/20`, Wendland C2 with support 3.6Δx
/// (Adami's quintic at h = 1.2Δx has support 3.6Δx), `c₀ = 10 sqrt(gH)`, α = 0.24.
fn hydrostatic(form: PressureForm, integrator: Integrator) -> (Simulation<2>, f64, f64) {
    let (depth, dx, g) = (0.5, 0.025, 1.0);
    let s = scene::hydrostatic_tank::<2>(1.0, depth, 0.7, dx, 3.6 * dx, 4, RHO0, g);
    let terms = SphTerms {
        density: Density::Summation {
            kernel: KernelKind::WendlandC2,
        },
        eos: tait(10.0 * (g * depth).sqrt()),
        pressure: Pressure {
            form,
            kernel: KernelKind::WendlandC2,
        },
        viscosity: Viscosity::Monaghan1992 {
            alpha: 0.24,
            beta: 0.0,
        },
        ..SphTerms::default()
    };
    let config = RunConfig {
        gravity_ramp: Some(1.0),
        integrator,
        ..RunConfig::default()
    };
    (
        Simulation::new(Method::Sph(terms), s, config).unwrap(),
        depth,
        g,
    )
}

/// Probe pressures below `y_max` as `(y, p)`.
fn probes(p: &Particles<2>, y_max: f64) -> Vec<(f64, f64)> {
    (p.n_sources()..p.len())
        .map(|i| (p.x[i][1], p.p[i]))
        .filter(|(y, _)| *y <= y_max)
        .collect()
}

fn slope(points: &[(f64, f64)]) -> f64 {
    let n = points.len() as f64;
    let (mx, my) = points
        .iter()
        .fold((0.0, 0.0), |a, p| (a.0 + p.0 / n, a.1 + p.1 / n));
    let sxy: f64 = points.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let sxx: f64 = points.iter().map(|p| (p.0 - mx).powi(2)).sum();
    sxy / sxx
}

#[test]
fn hydrostatic_tank_matches_rho_g_depth_and_stays_at_rest() {
    for integrator in [Integrator::SymplecticEuler, Integrator::Leapfrog] {
        hydrostatic_check(integrator);
    }
}

fn hydrostatic_check(integrator: Integrator) {
    let (mut sim, depth, g) = hydrostatic(PressureForm::Monaghan1992, integrator);
    let mut speed_late: f64 = 0.0;
    let out = sim.run(4.0, 100_000, |_, d| {
        if d.t > 3.0 {
            speed_late = speed_late.max(d.speed_max);
        }
    });
    assert!(out.is_completed(), "{out:?}");
    let scale = RHO0 * g * depth;
    // Interior probes: one support radius (0.09) below the surface, where the summation
    // density is complete. 3 % of ρgH: the kernel's discrete gradient moment at 3.6Δx and the
    // settling residue measured ~1 % here; a wrong wall term or a factor-2 force is ≥ 10 %.
    let interior = probes(sim.particles(), depth - 0.09);
    assert!(interior.len() >= 15);
    for (y, p) in &interior {
        let exact = RHO0 * g * (depth - y);
        assert!(
            (p - exact).abs() < 0.03 * scale,
            "y = {y}: p = {p}, ρg(H − y) = {exact}"
        );
    }
    // At rest: residual currents below 3 % of the long-wave speed sqrt(gH) (≈ 0.02 measured;
    // the column falls at ~sqrt(gH) without walls or pressure).
    assert!(
        speed_late < 0.03 * (g * depth).sqrt(),
        "max speed {speed_late}"
    );
    // Compression at the bottom ≈ gH/c₀² = 1 % (Tait, linearised); allow 0.5–2 %.
    let d = sim.diagnostics();
    assert!(
        d.compression_max > 0.005 && d.compression_max < 0.02,
        "{d:?}"
    );
}

/// The force on the walls is the reaction to the wall part of the fluid's acceleration. With
/// momentum-conserving fluid–fluid terms (Monaghan's pressure form and viscosity) the fluid's
/// momentum change per step is `Δt(M g − F_walls)` exactly, so `F_walls = M g − ΔP/Δt` to
/// round-off at every step, and at rest it carries the fluid's weight, by pressure.
#[test]
fn wall_force_is_weight_minus_momentum_change() {
    let (mut sim, _, g) = hydrostatic(PressureForm::Monaghan1992, Integrator::SymplecticEuler);
    assert!(sim.run(1.5, 100_000, |_, _| {}).is_completed());
    let mass: f64 = {
        let p = sim.particles();
        p.m[..p.n_fluid()].iter().sum()
    };
    let weight = Vector::<2>::new(0.0, -mass * g);
    for _ in 0..50 {
        let before = sim.diagnostics().momentum;
        let d = sim.step().unwrap();
        let dp = Vector::<2>::new(d.momentum[0] - before[0], d.momentum[1] - before[1]);
        let expected = weight - dp / d.dt;
        let f = sim.wall_force();
        assert!(
            (f - expected).norm() < 1e-9 * mass * g,
            "F = {f:?}, M g − ΔP/Δt = {expected:?}"
        );
        // At rest the walls carry the weight (residual sloshing is a few per cent of it).
        assert!((f[1] + mass * g).abs() < 0.05 * mass * g, "{f:?}");
        assert!(f[0].abs() < 0.01 * mass * g, "{f:?}");
        // And they carry it by pressure: the viscous part is the residual sloshing's.
        let friction = sim.wall_viscous_force();
        assert!(friction.norm() < 0.01 * mass * g, "{friction:?}");
    }
}

/// Müller et al. 2003's mean-pressure form `Σ m_j (p_i + p_j)/(2ρ_j) ∇W` estimates ∇p/2 in
/// the interior (`Σ V_j p_i ∇W ≈ 0`): hydrostatic balance then needs twice the pressure
/// gradient. This records that property of the published form (the paper's stiffness is a
/// tuning constant, which hides it).
#[test]
fn muller2003_pressure_form_settles_at_twice_the_hydrostatic_gradient() {
    let (mut sim, depth, g) = hydrostatic(PressureForm::Muller2003, Integrator::SymplecticEuler);
    let out = sim.run(3.0, 100_000, |_, _| {});
    assert!(out.is_completed(), "{out:?}");
    let s = -slope(&probes(sim.particles(), depth - 0.09)) / (RHO0 * g);
    assert!((s - 2.0).abs() < 0.2, "dp/dy = {s} ρg, expected ≈ 2 ρg");
}

fn dam(dx: f64) -> Scene<2> {
    // 4 wall layers: eSPH kernels reach a_max·h = 3.6Δx.
    scene::dam_break::<2>(1.0, 2.0, 4.0, 3.0, dx, 2.0 * dx, 4, RHO0, 9.81)
}

fn dam_terms() -> SphTerms {
    SphTerms {
        eos: tait(62.6),
        pressure: Pressure {
            form: PressureForm::Monaghan1992,
            kernel: KernelKind::Spiky,
        },
        viscosity: Viscosity::Monaghan1992 {
            alpha: 0.1,
            beta: 0.0,
        },
        ..SphTerms::default()
    }
}

fn front(p: &Particles<2>) -> f64 {
    p.x[..p.n_fluid()].iter().map(|x| x[0]).fold(0.0, f64::max)
}

#[test]
fn dam_break_front_runs_ahead_of_martin_moyce_by_a_bounded_margin() {
    // Free slip at the walls: the inviscid set-up of the classic comparisons (with no-slip and
    // artificial viscosity through the floor this resolution lags the experiment by ~6 %).
    let config = RunConfig {
        wall: WallCondition::FreeSlip,
        ..RunConfig::default()
    };
    let mut sim = Simulation::new(Method::Sph(dam_terms()), dam(0.05), config).unwrap();
    let g = 9.81f64;
    // T = t sqrt(2g/a) with a = 1; Martin & Moyce Table 2: Z(1.43) = 1.67, Z(2.51) = 3.0.
    let checks = [(1.43, 1.67), (2.51, 3.0)];
    let mut seen = Vec::new();
    let out = sim.run(2.6 / (2.0 * g).sqrt(), 100_000, |p, d| {
        let t_star = d.t * (2.0 * g).sqrt();
        for (k, (t_ref, _)) in checks.iter().enumerate() {
            if seen.len() == k && t_star >= *t_ref {
                seen.push(front(p));
            }
        }
    });
    assert!(out.is_completed(), "{out:?}");
    assert_eq!(seen.len(), 2);
    for ((t_ref, z_ref), z) in checks.iter().zip(&seen) {
        // The experiment lags simulations (gate removal; reference/README), and 2Δx support
        // at Δx = a/20 is coarse: accept −5 % … +25 % of the measured front.
        assert!(
            *z > 0.95 * z_ref && *z < 1.25 * z_ref,
            "T = {t_ref}: front {z}, Martin & Moyce {z_ref}"
        );
    }
}

fn states(sim: &Simulation<2>) -> Vec<(u32, [u64; 5])> {
    let p = sim.particles();
    let mut v: Vec<_> = (0..p.n_fluid())
        .map(|i| {
            (
                p.id[i],
                [
                    p.x[i][0].to_bits(),
                    p.x[i][1].to_bits(),
                    p.v[i][0].to_bits(),
                    p.v[i][1].to_bits(),
                    p.rho[i].to_bits(),
                ],
            )
        })
        .collect();
    v.sort();
    v
}

#[test]
fn sph_equals_esph_with_gain_zero_bit_for_bit() {
    let variants = [
        (dam_terms(), PairRule::Average, Integrator::SymplecticEuler),
        (
            SphTerms {
                viscosity: Viscosity::Muller2003 { nu: 1e-3 },
                pressure: Pressure::default(),
                ..dam_terms()
            },
            PairRule::PerTerm,
            Integrator::Leapfrog,
        ),
        (
            SphTerms {
                viscosity: Viscosity::Morris1997 {
                    nu: 1e-3,
                    eta: MORRIS_ETA,
                },
                density: Density::Continuity {
                    kernel: KernelKind::CubicSpline,
                },
                ..dam_terms()
            },
            PairRule::Own,
            Integrator::SymplecticEuler,
        ),
        (dam_terms(), PairRule::PairTensor, Integrator::Leapfrog),
    ];
    for (terms, rule, integrator) in variants {
        let config = RunConfig {
            integrator,
            reorder_every: 7,
            ..RunConfig::default()
        };
        let mut sph = Simulation::new(Method::Sph(terms), dam(0.08), config).unwrap();
        let mut e = EsphTerms::from_sph(
            terms,
            esph::smoothing::Stretch {
                gain: 0.0,
                a_max: 1.8,
            },
        );
        e.pair_rule = rule;
        let mut esph = Simulation::new(Method::Esph(e), dam(0.08), config).unwrap();
        assert!(matches!(esph, Simulation::Esph(_)));
        let a = sph.run(1.0, 150, |_, _| {});
        let b = esph.run(1.0, 150, |_, _| {});
        assert_eq!(a, b);
        assert!(
            sph.diagnostics().speed_max > 0.5,
            "the column must be moving"
        );
        assert_eq!(states(&sph), states(&esph), "{rule:?} {integrator:?}");
        assert_eq!(esph.diagnostics().a_max, 1.0);
    }
}

fn biting_esph() -> Method {
    let mut e = EsphTerms::from_sph(
        dam_terms(),
        esph::smoothing::Stretch {
            gain: 1000.0,
            a_max: 1.8,
        },
    );
    e.viscosity = Viscosity::Muller2003 { nu: 1e-4 };
    Method::Esph(e)
}

#[test]
fn one_and_two_threads_give_identical_trajectories() {
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut sim = Simulation::new(biting_esph(), dam(0.05), RunConfig::default()).unwrap();
            let out = sim.run(1.0, 200, |_, _| {});
            (out, *sim.diagnostics(), states(&sim))
        })
    };
    let (one, two) = (run(1), run(2));
    assert!(one.1.a_max > 1.3, "eSPH must be stretching: {:?}", one.1);
    assert_eq!(one, two);
}

#[test]
fn momentum_is_conserved_by_symmetric_rules_and_not_by_own() {
    let cloud = || {
        let mut s = scene::periodic_box::<2>(&Vector::<2>::new(1.0, 1.0), 0.04, 0.1, RHO0, 0.2, 3);
        for (k, v) in s.particles.v.iter_mut().enumerate() {
            let x = s.particles.x[k];
            *v = Vector::<2>::new((TAU * x[1]).sin(), (TAU * x[0]).cos()) * 2.0;
        }
        s
    };
    let net = |rule: PairRule| {
        let mut e = EsphTerms::from_sph(
            SphTerms {
                eos: tait(20.0),
                pressure: Pressure {
                    form: PressureForm::Monaghan1992,
                    kernel: KernelKind::Spiky,
                },
                viscosity: Viscosity::Muller2003 { nu: 1e-3 },
                ..SphTerms::default()
            },
            esph::smoothing::Stretch {
                gain: 500.0,
                a_max: 1.8,
            },
        );
        e.pair_rule = rule;
        // A jittered cloud compresses locally by > 20 % at the first step: widen the bound.
        let config = RunConfig {
            density_error_bound: 1.0,
            ..RunConfig::default()
        };
        let mut sim = Simulation::new(Method::Esph(e), cloud(), config).unwrap();
        let p0 = sim
            .particles()
            .v
            .iter()
            .fold(Vector::<2>::zeros(), |a, v| a + v)
            * sim.particles().m[0];
        let out = sim.run(1.0, 50, |_, _| {});
        assert!(out.is_completed(), "{out:?}");
        let d = sim.diagnostics();
        assert!(d.a_max > 1.2, "{d:?}");
        let p = Vector::<2>::new(d.momentum[0], d.momentum[1]);
        (p - p0).norm() / (d.mass * 2.0)
    };
    // Relative to the momentum scale m·|v|: round-off for symmetric rules.
    assert!(net(PairRule::Average) < 1e-12);
    assert!(net(PairRule::PerTerm) < 1e-12);
    assert!(net(PairRule::Own) > 1e-6);
}

/// A 2 × 0.5 periodic box at rest (Δx = 0.05, support 3Δx, ρ₀ = 1) with a sponge zone
/// 0 ≤ x < 0.5 (τ = 0.05) of the given target speed, pulse and density relaxation.
fn sponge_box(speed: f64, pulse: f64, pulse_time: f64, density_tau: Option<f64>) -> Scene<2> {
    let dx = 0.05;
    let mut s = scene::periodic_box::<2>(&Vector::<2>::new(2.0, 0.5), dx, 3.0 * dx, 1.0, 0.0, 0);
    s.sponge = Some(Sponge {
        start: 0.0,
        length: 0.5,
        period: 2.0,
        speed,
        tau: 0.05,
        pulse,
        pulse_time,
        density_tau,
    });
    s
}

/// The sponge tests' SPH: linear EOS with c₀ = 20, Monaghan's pressure form and Wendland C2,
/// Müller viscosity ν = 0.01, and the given density estimator.
fn sponge_terms(density: Density) -> SphTerms {
    SphTerms {
        eos: Eos::Linear {
            sound: SoundSpeed::Given { c0: 20.0 },
            clamp_negative: false,
        },
        pressure: Pressure {
            form: PressureForm::Monaghan1992,
            kernel: KernelKind::WendlandC2,
        },
        density,
        viscosity: Viscosity::Muller2003 { nu: 0.01 },
        ..SphTerms::default()
    }
}

/// A periodic box at rest with a sponge zone: the zone is the only source of momentum, so
/// the whole box must come up to the sponge's speed (the periodic channel's mass flux), and
/// the transverse pulse must leave no transverse drift once it has ended.
#[test]
fn sponge_drives_a_periodic_box_to_its_speed() {
    let u = 1.0;
    let s = sponge_box(u, 0.2, 0.5, None);
    let terms = sponge_terms(Density::Summation {
        kernel: KernelKind::WendlandC2,
    });
    let mut sim = Simulation::new(Method::Sph(terms), s, RunConfig::default()).unwrap();
    let mut peak_vy: f64 = 0.0;
    let out = sim.run(6.0, 1_000_000, |p, d| {
        if d.t < 0.5 {
            let m: f64 = p.m[..p.n_fluid()].iter().sum();
            peak_vy = peak_vy.max(d.momentum[1].abs() / m);
        }
    });
    assert!(out.is_completed(), "{out:?}");
    let p = sim.particles();
    let m: f64 = p.m[..p.n_fluid()].iter().sum();
    let d = sim.diagnostics();
    // The box is driven only through the zone (a quarter of it, τ = 0.05): the mean speed
    // approaches U with the box's spin-up time; by t = 6 the residue is below 1 %.
    assert!((d.momentum[0] / m - u).abs() < 0.01 * u, "{d:?}");
    // The pulse did push sideways (the sponge acts), and left no drift.
    assert!(peak_vy > 0.01 * u, "{peak_vy}");
    assert!((d.momentum[1] / m).abs() < 0.01 * u, "{d:?}");
}

/// The sponge's density relaxation (continuity density): a box at rest, compressed by 2 %,
/// loses its excess density in the zone (and, through the pressure waves that follow, in the
/// box) much faster with `τ_ρ` than without; with summation density the option is refused.
#[test]
fn the_sponge_relaxes_the_density_of_a_continuity_run() {
    let run = |density_tau: Option<f64>, density: Density| {
        let mut s = sponge_box(0.0, 0.0, 0.0, density_tau);
        let nf = s.particles.n_fluid();
        s.particles.rho[..nf].iter_mut().for_each(|r| *r = 1.02);
        let terms = sponge_terms(density);
        let mut sim = Simulation::new(Method::Sph(terms), s, RunConfig::default())?;
        let out = sim.run(0.5, 1_000_000, |_, _| {});
        assert!(out.is_completed(), "{out:?}");
        let p = sim.particles();
        Ok::<f64, esph::method::SolverError>(
            p.rho[..nf].iter().map(|r| (r - 1.0).abs()).sum::<f64>() / nf as f64,
        )
    };
    let continuity = Density::Continuity {
        kernel: KernelKind::WendlandC2,
    };
    let without = run(None, continuity).unwrap();
    let with = run(Some(0.01), continuity).unwrap();
    assert!(without > 0.015, "{without}");
    assert!(with < 0.5 * without, "{with} against {without}");
    let summation = Density::Summation {
        kernel: KernelKind::WendlandC2,
    };
    assert!(run(Some(0.01), summation).is_err());
}

/// A wall-bounded channel scene run to `t_end` with linear-EOS SPH (sound speed `c0`),
/// Monaghan's pressure form and summation density with Wendland C2, and Morris 1997
/// viscosity `nu`; the run must complete.
fn channel_after(scene: Scene<2>, nu: f64, c0: f64, t_end: f64) -> Simulation<2> {
    let terms = SphTerms {
        eos: Eos::Linear {
            sound: SoundSpeed::Given { c0 },
            clamp_negative: false,
        },
        pressure: Pressure {
            form: PressureForm::Monaghan1992,
            kernel: KernelKind::WendlandC2,
        },
        density: Density::Summation {
            kernel: KernelKind::WendlandC2,
        },
        viscosity: Viscosity::Morris1997 {
            nu,
            eta: MORRIS_ETA,
        },
        ..SphTerms::default()
    };
    let mut sim = Simulation::new(Method::Sph(terms), scene, RunConfig::default()).unwrap();
    let out = sim.run(t_end, 1_000_000, |_, _| {});
    assert!(out.is_completed(), "{out:?}");
    sim
}

#[test]
fn couette_flow_reaches_the_linear_profile() {
    // Height 0.2, top wall at U = 0.1, ν = 0.01: diffusion time H²/ν = 4 s; after 6 s the
    // start-up transient is below 1 % (first mode decays as exp(−π²νt/H²) = 4e-7).
    let (height, u, nu, dx) = (0.2, 0.1, 0.01, 0.01);
    let s = scene::couette::<2>(0.1, height, dx, 3.0 * dx, 3, RHO0, u);
    let sim = channel_after(s, nu, 10.0 * u, 6.0);
    let p = sim.particles();
    for i in 0..p.n_fluid() {
        let exact = u * p.x[i][1] / height;
        // 3 % of U: Morris viscosity at the wall with 3 wall layers is first-order accurate
        // in the near-wall cell; the interior is closer.
        assert!(
            (p.v[i][0] - exact).abs() < 0.03 * u,
            "y = {}: u = {}",
            p.x[i][1],
            p.v[i][0]
        );
        assert!(p.v[i][1].abs() < 0.03 * u);
    }
}

/// In a steady Poiseuille channel driven by the body force `g e₀` the walls carry the whole
/// driving force `M g` (momentum balance), and they carry it as friction: the viscous part
/// of the wall force ([`Simulation::wall_viscous_force`]) is `M g`, the pressure part along
/// the flat walls vanishes. What the cylinder's `cd_viscous_share` rests on.
#[test]
fn a_poiseuille_channel_loads_its_walls_by_friction_alone() {
    // Height 0.2, ν = 0.01, U_max = gH²/(8ν) = 0.1: steady after 6 s, as the Couette test.
    let (height, nu, dx) = (0.2, 0.01, 0.01);
    let g = 8.0 * nu * 0.1 / (height * height);
    let mut s = scene::couette::<2>(0.1, height, dx, 3.0 * dx, 3, RHO0, 0.0);
    s.gravity = Vector::<2>::new(g, 0.0);
    let sim = channel_after(s, nu, 1.0, 6.0);
    let drive = {
        let p = sim.particles();
        p.m[..p.n_fluid()].iter().sum::<f64>() * g
    };
    let (total, friction) = (sim.wall_force(), sim.wall_viscous_force());
    assert!(
        (friction[0] - drive).abs() < 0.02 * drive,
        "friction {friction:?} against M g = {drive}"
    );
    assert!(
        (total[0] - friction[0]).abs() < 0.01 * drive,
        "pressure part along the walls {} of M g = {drive}",
        total[0] - friction[0]
    );
}

#[test]
fn failures_are_results_not_panics() {
    // A step far beyond the CFL limit blows the column up.
    let config = RunConfig {
        step: StepControl::Fixed { dt: 0.02 },
        ..RunConfig::default()
    };
    let mut sim = Simulation::new(Method::Sph(dam_terms()), dam(0.1), config).unwrap();
    let out = sim.run(10.0, 1000, |_, _| {});
    assert!(matches!(out, Outcome::Unstable { .. }), "{out:?}");

    // A particle fired through the floor crosses the wall.
    let mut s = dam(0.1);
    s.particles.v[0] = Vector::<2>::new(0.0, -500.0);
    let mut sim = Simulation::new(Method::Sph(dam_terms()), s, RunConfig::default()).unwrap();
    let out = sim.run(1.0, 1000, |_, _| {});
    let Outcome::Unstable { reason, step, .. } = out else {
        panic!("{out:?}")
    };
    assert!(
        matches!(
            reason,
            Instability::CrossedWall { particle: 0 } | Instability::LeftDomain { particle: 0 }
        ),
        "{reason:?} at step {step}"
    );

    // The adaptive step shrinking below 90 % of the first as the column accelerates.
    let config = RunConfig {
        dt_collapse: 0.9,
        ..RunConfig::default()
    };
    let mut sim = Simulation::new(Method::Sph(dam_terms()), dam(0.1), config).unwrap();
    let out = sim.run(10.0, 100_000, |_, _| {});
    let Outcome::Unstable { reason, .. } = out else {
        panic!("{out:?}")
    };
    assert!(
        matches!(reason, Instability::DtCollapse { .. }),
        "{reason:?}"
    );

    // Particles stacked on one spot: compression beyond the bound at the first step.
    let mut s = scene::periodic_box::<2>(&Vector::<2>::new(1.0, 1.0), 0.05, 0.1, RHO0, 0.0, 1);
    for x in &mut s.particles.x[..50] {
        *x = Vector::<2>::new(0.5, 0.5);
    }
    let mut sim = Simulation::new(Method::Sph(dam_terms()), s, RunConfig::default()).unwrap();
    let Outcome::Unstable { reason, step, .. } = sim.run(1.0, 10, |_, _| {}) else {
        panic!("must fail")
    };
    assert!(
        matches!(reason, Instability::DensityError { .. }),
        "{reason:?}"
    );
    assert_eq!(step, 1);
}

#[test]
fn three_dimensional_dam_break_runs_and_conserves_mass() {
    // 3D smoke test: a 0.3 × 0.3 × 0.6 column in a 0.9-wide tank (Δx = 0.05, 432 fluid
    // particles: 6 × 6 × 12), SPH and eSPH, 150 steps: completes, mass is constant, the column falls.
    let s = || scene::dam_break::<3>(0.3, 0.6, 0.9, 0.8, 0.05, 0.1, 4, RHO0, 9.81);
    let esph = EsphTerms::from_sph(
        dam_terms(),
        esph::smoothing::Stretch {
            gain: 300.0,
            a_max: 1.8,
        },
    );
    for method in [Method::Sph(dam_terms()), Method::Esph(esph)] {
        let mut sim = Simulation::new(method, s(), RunConfig::default()).unwrap();
        assert_eq!(sim.particles().n_fluid(), 432);
        let mass0 = sim.particles().m[0] * 432.0;
        let out = sim.run(1.0, 150, |_, _| {});
        assert!(out.is_completed(), "{out:?}");
        let d = sim.diagnostics();
        assert!((d.mass - mass0).abs() < 1e-9 * mass0);
        assert!(d.momentum[2] < 0.0 && d.speed_max > 0.3, "{d:?}");
    }
}

/// An inviscid standing acoustic wave `v_x = ε sin(2πx)` in a periodic box with continuity
/// density (no viscosity, no diffusion: nothing damps it), run for ~9 acoustic periods at the
/// default CFL step. Symplectic Euler (`v` from the old density, `ρ` and `x` from the new
/// velocity) keeps its amplitude bounded, with both integrators; advancing `ρ` and `v` both
/// from the old state (explicit Euler for the acoustic pair) multiplies it by
/// `≈ 1 + (ωΔt)²/2` a step, here `ωΔt ≈ 0.15`, ×70 over the run.
#[test]
fn continuity_density_keeps_an_inviscid_acoustic_wave_bounded() {
    for integrator in [Integrator::SymplecticEuler, Integrator::Leapfrog] {
        let (dx, c0, eps) = (1.0 / 32.0, 10.0, 0.01);
        let mut s =
            scene::periodic_box::<2>(&Vector::<2>::new(1.0, 1.0), dx, 3.0 * dx, 1.0, 0.0, 0);
        for k in 0..s.particles.len() {
            let x = s.particles.x[k][0];
            s.particles.v[k] = Vector::<2>::new(eps * (TAU * x).sin(), 0.0);
        }
        let terms = SphTerms {
            eos: Eos::Linear {
                sound: SoundSpeed::Given { c0 },
                clamp_negative: false,
            },
            pressure: Pressure {
                form: PressureForm::Monaghan1992,
                kernel: KernelKind::WendlandC2,
            },
            density: Density::Continuity {
                kernel: KernelKind::WendlandC2,
            },
            viscosity: Viscosity::None,
            ..SphTerms::default()
        };
        let config = RunConfig {
            integrator,
            ..RunConfig::default()
        };
        let mut sim = Simulation::new(Method::Sph(terms), s, config).unwrap();
        let mut peak: f64 = 0.0;
        let out = sim.run(0.9, 1_000_000, |p, _| {
            let vmax = p.v[..p.n_fluid()]
                .iter()
                .map(|v| v.norm())
                .fold(0.0, f64::max);
            peak = peak.max(vmax);
        });
        let Outcome::Completed { steps, .. } = out else {
            panic!("{integrator:?}: {out:?}");
        };
        assert!(steps > 300, "{integrator:?}: {steps} steps");
        // The wave exchanges kinetic and acoustic energy; its speed amplitude stays ε.
        assert!(
            peak < 1.1 * eps,
            "{integrator:?}: peak |v| {peak:e} against ε = {eps:e}"
        );
    }
}

/// eSPH's stretch with a fixed time scale τ (`EsphTerms::time_scale`): in a lattice drifting
/// at `U`, every kernel gets `a = f₂(k)`, `k = gain·U·τ/(2h)`, whatever the CFL factor, and the
/// step is the CFL limit on that shape's short axis (`step_axis = "own_shapes"`) or on
/// `b(a_max)·h` (`"cap"`); with `τ = Δt` (Kim 2011's rule) the shape follows the step.
#[test]
fn a_fixed_stretch_time_scale_keeps_the_shapes_when_the_step_changes() {
    use esph::smoothing::stretch::stretch_factor_2d;
    let (dx, h, c0, u) = (0.05, 0.1, 20.0, 1.0);
    let drift = || {
        let mut s = scene::periodic_box::<2>(&Vector::<2>::new(1.0, 1.0), dx, h, RHO0, 0.0, 3);
        for v in &mut s.particles.v {
            *v = Vector::<2>::new(u, 0.0);
        }
        s
    };
    let first_step = |cfl: f64, gain: f64, tau: Option<f64>, axis: StepAxis| {
        let mut e = EsphTerms::from_sph(
            SphTerms {
                eos: tait(c0),
                ..SphTerms::default()
            },
            esph::smoothing::Stretch { gain, a_max: 1.8 },
        );
        e.time_scale = tau;
        e.step_axis = axis;
        let config = RunConfig {
            step: StepControl::Adaptive {
                cfl,
                viscous: 0.125,
                force: 0.25,
            },
            ..RunConfig::default()
        };
        let mut sim = Simulation::new(Method::Esph(e), drift(), config).unwrap();
        let d = sim.step().unwrap();
        (d.dt, d.a_max)
    };
    let k = 0.8;
    let tau = 2.0 * k * h / u;
    let a_k = stretch_factor_2d(k);
    for cfl in [0.1, 0.25, 0.5] {
        let (dt, a) = first_step(cfl, 1.0, Some(tau), StepAxis::OwnShapes);
        assert!((a - a_k).abs() < 1e-12, "cfl {cfl}: a {a}, expected {a_k}");
        let own = cfl * h / a_k / (c0 + u);
        assert!((dt / own - 1.0).abs() < 1e-12, "cfl {cfl}: dt {dt}, {own}");
        let (dt_cap, a_cap) = first_step(cfl, 1.0, Some(tau), StepAxis::Cap);
        assert_eq!(a_cap, a, "the step rule does not change the shapes");
        let cap = cfl * h / 1.8 / (c0 + u);
        assert!(
            (dt_cap / cap - 1.0).abs() < 1e-12,
            "cfl {cfl}: {dt_cap}, {cap}"
        );
    }
    // τ = Δt: the same gain stretches more at the larger step.
    let (_, a_small) = first_step(0.25, 200.0, None, StepAxis::OwnShapes);
    let (_, a_large) = first_step(0.5, 200.0, None, StepAxis::OwnShapes);
    assert!(a_large > a_small + 0.05, "{a_small} {a_large}");
    // A time scale must be positive.
    let e = EsphTerms {
        time_scale: Some(0.0),
        ..EsphTerms::default()
    };
    assert!(Simulation::new(Method::Esph(e), drift(), RunConfig::default()).is_err());
}

/// The Galilean-invariant stretch (`stretch_velocity = "relative"`, issue 14): a uniform
/// stream stretches nothing however fast it moves, where the lab-frame rule stretches every
/// kernel to `a = f₂(k)`; and a Taylor–Green vortex advected at `U₀` gets the kernels of the
/// one at rest (the same stretch factors, to round-off, after the same fixed steps), where
/// the lab-frame rule stretches the advected one far more.
#[test]
fn the_relative_stretch_velocity_is_galilean_invariant() {
    use esph::smoothing::stretch::stretch_factor_2d;
    let (dx, h, c0) = (0.05, 0.15, 20.0);
    let run = |k: f64, velocity: Option<StretchVelocity>, v: &dyn Fn(&Vector<2>) -> Vector<2>| {
        let mut s = scene::periodic_box::<2>(&Vector::<2>::new(1.0, 1.0), dx, h, RHO0, 0.0, 3);
        for (x, vel) in s.particles.x.iter().zip(s.particles.v.iter_mut()) {
            *vel = v(x);
        }
        let mut e = EsphTerms::from_sph(
            SphTerms {
                eos: Eos::Linear {
                    sound: SoundSpeed::Given { c0 },
                    clamp_negative: false,
                },
                density: Density::Continuity {
                    kernel: KernelKind::WendlandC2,
                },
                pressure: Pressure {
                    form: PressureForm::Monaghan1992,
                    kernel: KernelKind::WendlandC2,
                },
                ..SphTerms::default()
            },
            esph::smoothing::Stretch {
                gain: 1.0,
                a_max: 1.8,
            },
        );
        // k at |u| = 1: τ = 2kh.
        e.time_scale = Some(2.0 * k * h);
        e.stretch_velocity = velocity;
        let config = RunConfig {
            step: StepControl::Fixed { dt: 0.1 * h / c0 },
            ..RunConfig::default()
        };
        let mut sim = Simulation::new(Method::Esph(e), s, config).unwrap();
        for _ in 0..10 {
            sim.step().unwrap();
        }
        let p = sim.particles();
        let mut a = p.a[..p.n_fluid()].to_vec();
        a.sort_by(f64::total_cmp);
        a
    };
    let relative = Some(StretchVelocity::Relative);
    let stream = |_: &Vector<2>| Vector::<2>::new(1.0, 0.5);
    let k = 0.8;
    let lab = run(k, None, &stream);
    let a_k = stretch_factor_2d(k * 1.25f64.sqrt());
    assert!(
        lab.iter().all(|a| (a - a_k).abs() < 1e-9),
        "lab frame: a {} … {}, expected {a_k}",
        lab[0],
        lab[lab.len() - 1]
    );
    let rel = run(k, relative, &stream);
    assert!(
        rel.iter().all(|a| (a - 1.0).abs() < 1e-12),
        "relative: a up to {}",
        rel[rel.len() - 1]
    );
    // The vortex u = (sin 2πx cos 2πy, −cos 2πx sin 2πy)·0.5, at rest and advected.
    let vortex = |x: &Vector<2>| {
        let (sx, cx) = (TAU * x[0]).sin_cos();
        let (sy, cy) = (TAU * x[1]).sin_cos();
        Vector::<2>::new(sx * cy, -cx * sy) * 0.5
    };
    let u0 = Vector::<2>::new(1.0, 0.0);
    let advected = |x: &Vector<2>| vortex(x) + u0;
    // The relative velocity of a smooth field is its curvature over the support,
    // v_i − ū_i ≈ −(second moment)·∇²v ~ 1e-2·|v| here: it takes k = 40 at |u| = 1 for the
    // vortex to stretch visibly (measured: k = 0.8 gives a − 1 ≈ 1e-4).
    let k_vortex = 40.0;
    let (rest, moving) = (
        run(k_vortex, relative, &vortex),
        run(k_vortex, relative, &advected),
    );
    let worst = rest
        .iter()
        .zip(&moving)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(
        worst < 1e-6,
        "advected vortex: stretch factors differ by {worst:e}"
    );
    assert!(
        rest[rest.len() - 1] > 1.05,
        "the vortex itself stretches: largest a {}",
        rest[rest.len() - 1]
    );
    let (lab_rest, lab_moving) = (run(k, None, &vortex), run(k, None, &advected));
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    assert!(
        mean(&lab_moving) > mean(&lab_rest) + 0.1,
        "the lab-frame rule stretches the advected vortex more: mean a {} against {}",
        mean(&lab_moving),
        mean(&lab_rest)
    );
}
