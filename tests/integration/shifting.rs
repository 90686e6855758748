//! Particle shifting (Lind et al. 2012, Sun et al. 2017) and the operators under it (the
//! renormalisation matrix and the Marrone et al. 2010 surface detector): the pass agrees with
//! a brute-force evaluation; a perfect lattice stays still; no free-surface particle moves
//! along its normal; a frozen, varying eSPH shape drifts a lattice by a bounded amount;
//! shifting conserves linear momentum; and SPH = eSPH(gain 0) stays bit for bit with
//! density diffusion and shifting on.

use esph::kernel::{Kernel, KernelKind};
use esph::math::{Tensor, Vector, symmetric_eigen};
use esph::method::pair_cache::PairCache;
use esph::method::renormalisation::{INVERT_ABOVE, PassInput, RenormalisationPass};
use esph::method::shifting::SurfaceZone;
use esph::method::*;
use esph::neighbour::{CellGrid, NeighbourLists, Prune, Roles};
use esph::particles::Particles;
use esph::rng::SplitMix64;
use esph::scene::{self, Scene};
use esph::smoothing::{Ellipsoid, PairRule, Stretch};

const RHO0: f64 = 1000.0;

fn sun() -> Shifting {
    toml::from_str("kind = \"sun2017\"").unwrap()
}

fn lind() -> Shifting {
    toml::from_str("kind = \"lind2012\"").unwrap()
}

fn terms(shifting: Shifting, kernel: KernelKind) -> SphTerms {
    SphTerms {
        density: Density::Continuity { kernel },
        eos: Eos::Linear {
            sound: SoundSpeed::Given { c0: 10.0 },
            clamp_negative: false,
        },
        pressure: Pressure {
            form: PressureForm::Monaghan1992,
            kernel,
        },
        shifting: Some(shifting),
        ..SphTerms::default()
    }
}

/// Brute force, all pairs: `(λ_i, n_i, surface_i, ⟨∇ρ⟩_i)` of every fluid particle.
fn oracle(
    p: &Particles<2>,
    shapes: &[Ellipsoid<2>],
    kernel: &impl Kernel<2>,
    h: f64,
    lambda_surface: f64,
    lambda_interior: f64,
) -> Vec<(f64, Vector<2>, bool, Vector<2>)> {
    let ns = p.n_sources();
    (0..p.n_fluid())
        .map(|i| {
            let mut b = Tensor::<2>::zeros();
            let (mut gsum, mut rgrad) = (Vector::<2>::zeros(), Vector::<2>::zeros());
            for j in (0..ns).filter(|&j| j != i) {
                let r = p.x[i] - p.x[j];
                let pk = PairRule::Average.evaluate(kernel, &shapes[i], &shapes[j], &r);
                let g = (pk.grad_i + pk.grad_j) * 0.5;
                let vj = p.m[j] / p.rho[j];
                b += (-r * vj) * g.transpose();
                gsum += g * vj;
                rgrad += g * ((p.rho[j] - p.rho[i]) * vj);
            }
            let (eig, _) = symmetric_eigen(&b);
            let lambda = eig[1];
            let l = if lambda > INVERT_ABOVE {
                b.transpose().try_inverse().unwrap()
            } else {
                Tensor::<2>::identity()
            };
            let nu = -(l * gsum);
            let n = nu / nu.norm();
            let radius = 0.5 * h;
            let covered = (0..ns).filter(|&j| j != i).any(|j| {
                let d = p.x[j] - p.x[i];
                if d.norm() >= 2f64.sqrt() * radius {
                    (p.x[j] - (p.x[i] + n * radius)).norm() < radius
                } else {
                    let t = Vector::<2>::new(-n[1], n[0]);
                    let to_t = d - n * radius;
                    n.dot(&to_t).abs() + t.dot(&to_t).abs() < radius
                }
            });
            let surface = lambda <= lambda_surface || (lambda <= lambda_interior && !covered);
            (lambda, n, surface, l * rgrad)
        })
        .collect()
}

/// A jittered tank (walls, free surface) with random stretched shapes and rough densities.
fn rough_tank() -> (Scene<2>, Vec<Ellipsoid<2>>) {
    let mut s = scene::hydrostatic_tank::<2>(0.6, 0.4, 0.6, 0.025, 0.075, 4, RHO0, 1.0);
    let nf = s.particles.n_fluid();
    scene::jitter(&mut s.particles.x[..nf], 0.15 * 0.025, 11);
    let mut g = SplitMix64::new(4);
    let ns = s.particles.n_sources();
    for k in 0..ns {
        s.particles.rho[k] = RHO0 * (1.0 + g.range(-0.01, 0.01));
    }
    let shapes = (0..ns)
        .map(|k| {
            if k < nf {
                let dir = Vector::<2>::new(g.range(-1.0, 1.0), g.range(-1.0, 1.0));
                Ellipsoid::from_axes(1.0 + g.range(0.0, 0.6), &dir)
            } else {
                Ellipsoid::isotropic()
            }
        })
        .collect();
    (s, shapes)
}

#[test]
fn the_renormalisation_pass_agrees_with_a_brute_force_evaluation() {
    let (s, shapes) = rough_tank();
    let p = &s.particles;
    let (nf, ns) = (p.n_fluid(), p.n_sources());
    let kernel = KernelKind::WendlandC2.build::<2>(s.h).unwrap();
    let mut lists = NeighbourLists::default();
    let roles = Roles {
        n_sources: ns,
        n_full: nf,
    };
    CellGrid::new(s.domain)
        .search(&p.x[..ns], &shapes, s.h, roles, Prune::Support, &mut lists)
        .unwrap();
    let vol: Vec<f64> = (0..ns).map(|k| p.m[k] / p.rho[k]).collect();
    let mut pass = RenormalisationPass::new(true, Some(sun())).unwrap();
    pass.compute(&PassInput {
        lists: &lists,
        pairs: &PairCache::default(),
        shapes: &shapes,
        vol: &vol,
        rho: &p.rho,
        v: &p.v,
        kernel: &kernel,
        rule: PairRule::Average,
        n_fluid: nf,
        h: s.h,
        dx: s.dx,
        c0: 10.0,
    });
    let want = oracle(p, &shapes, &kernel, s.h, 0.2, 0.75);
    let mut surface = 0;
    for (i, &(lambda, n, on_surface, grad)) in want.iter().enumerate() {
        assert!((pass.lambda[i] - lambda).abs() < 1e-12, "λ_{i}");
        assert!((pass.normal[i] - n).norm() < 1e-9, "n_{i}");
        assert!(
            (pass.grad_rho[i] - grad).norm() < 1e-9 * grad.norm().max(1.0),
            "∇ρ_{i}"
        );
        assert_eq!(pass.surface[i], on_surface, "surface_{i}, λ = {lambda}");
        surface += on_surface as usize;
    }
    // The top row (24 particles across) and not the bulk: the detector finds the surface.
    assert!((20..=60).contains(&surface), "{surface} surface particles");
    // Inside, far from the surface and the walls, the kernel is full: λ ≈ 1.
    let bulk = (0..nf).filter(|&i| {
        let x = p.x[i];
        x[0] > 0.2 && x[0] < 0.4 && x[1] > 0.1 && x[1] < 0.25
    });
    for i in bulk {
        assert!(
            !pass.surface[i] && pass.lambda[i] > 0.75,
            "bulk λ_{i} = {}",
            pass.lambda[i]
        );
    }
}

fn displacement(sim: &Simulation<2>, x0: &[Vector<2>], period: f64) -> f64 {
    let p = sim.particles();
    (0..p.n_fluid())
        .map(|k| {
            let r = p.x[k] - x0[p.id[k] as usize];
            r.map(|c| c - period * (c / period).round()).norm()
        })
        .fold(0.0, f64::max)
}

fn lattice_box(dx: f64) -> Scene<2> {
    scene::periodic_box::<2>(&Vector::<2>::new(1.0, 1.0), dx, 3.0 * dx, RHO0, 0.0, 1)
}

#[test]
fn shifting_leaves_a_perfect_lattice_still() {
    let dx = 0.04;
    for (shifting, esph) in [(sun(), false), (sun(), true), (lind(), false)] {
        let t = terms(shifting, KernelKind::WendlandC2);
        let mut s = lattice_box(dx);
        // Lind's shift scales with |u|: move the lattice.
        for v in &mut s.particles.v {
            *v = Vector::<2>::new(0.3, 0.1);
        }
        let x0 = s.particles.x.clone();
        let method = if esph {
            Method::Esph(EsphTerms::from_sph(
                t,
                Stretch {
                    gain: 0.0,
                    a_max: 1.8,
                },
            ))
        } else {
            Method::Sph(t)
        };
        let mut sim = Simulation::new(method, s, RunConfig::default()).unwrap();
        if esph {
            let f = ShapeField::uniform(1.5, Vector::<2>::new(1.0, 2.0));
            sim.set_shape_field(Some(f)).unwrap();
        }
        assert!(sim.run(f64::INFINITY, 200, |_, _| {}).is_completed());
        let advected: Vec<Vector<2>> = x0
            .iter()
            .map(|x| x + Vector::<2>::new(0.3, 0.1) * sim.time())
            .collect();
        let moved = displacement(&sim, &advected, 1.0);
        assert!(
            moved < 1e-10 * dx,
            "{shifting:?} esph={esph}: moved {moved:e}"
        );
        let shift = sim
            .renormalisation()
            .unwrap()
            .shift
            .iter()
            .map(|s| s.norm());
        assert!(
            shift.fold(0.0, f64::max) < 1e-10,
            "shift velocity on a lattice"
        );
    }
}

/// A jittered square of fluid in open space (no gravity, no walls), at rest.
fn free_square() -> Scene<2> {
    let dx = 0.04;
    let mut s = scene::periodic_box::<2>(&Vector::<2>::new(0.6, 0.6), dx, 3.0 * dx, RHO0, 0.2, 2);
    s.domain = esph::neighbour::Domain::new(Vector::<2>::repeat(-0.5), Vector::<2>::repeat(1.1));
    s
}

#[test]
fn no_free_surface_particle_moves_along_its_normal() {
    for shifting in [sun(), lind()] {
        let mut s = free_square();
        // Lind needs a speed: a uniform drift, subtracted below.
        let u = Vector::<2>::new(0.2, 0.0);
        for v in &mut s.particles.v {
            *v = u;
        }
        let config = RunConfig {
            step: StepControl::Fixed { dt: 1e-4 },
            ..RunConfig::default()
        };
        let mut sim = Simulation::new(
            Method::Sph(terms(shifting, KernelKind::WendlandC2)),
            s,
            config,
        )
        .unwrap();
        // Reorder once, then compare positions across one step in a fixed order.
        sim.step().unwrap();
        let before: Vec<Vector<2>> = sim.particles().x.clone();
        sim.step().unwrap();
        let r = sim.renormalisation().unwrap();
        let p = sim.particles();
        let (mut on_surface, mut moved_inside) = (0, 0.0_f64);
        for (k, x_before) in before.iter().enumerate().take(p.n_fluid()) {
            // The shift is the displacement beyond the particle's own velocity.
            let shift = p.x[k] - x_before - p.v[k] * 1e-4;
            let normal = shift.dot(&r.normal[k]);
            match r.zone[k] {
                SurfaceZone::Surface => {
                    on_surface += 1;
                    assert!(
                        normal.abs() < 1e-14,
                        "{shifting:?}: surface particle {k} moved {normal:e} along n"
                    );
                }
                SurfaceZone::Near => assert!(normal.abs() < 1e-14),
                SurfaceZone::Interior => moved_inside = moved_inside.max(shift.norm()),
            }
        }
        // The square's perimeter (15 particles a side) is found, and the jittered inside moves.
        assert!(
            (40..=90).contains(&on_surface),
            "{on_surface} on the surface"
        );
        assert!(
            moved_inside > 1e-9,
            "{shifting:?}: the interior must be shifted"
        );
    }
}

#[test]
fn a_frozen_varying_stretch_drifts_a_shifted_lattice_by_a_bounded_amount() {
    // a(x) = 1 + 0.1 sin²(πx) along x on a periodic lattice at rest, continuity density and
    // linear EOS: ρ stays ρ₀, p stays 0, v stays 0, and only the shift moves particles,
    // because Σ_j ∇W_ij ≠ 0 where the stretch varies. Measured (sun2017, Δx = h/3): the
    // lattice first settles 0.025Δx away from its sites (400 steps), then the settled state
    // rearranges (at ~1600 steps) to 0.44Δx and saturates (0.47Δx after 12 800 steps). The
    // bound: half a spacing at 3200 steps, and exactly still under a uniform stretch.
    let dx = 0.04;
    let field = |amp: f64| {
        ShapeField::new(move |x: &Vector<2>| {
            let a = 1.0 + amp * (std::f64::consts::PI * x[0]).sin().powi(2);
            (a, Vector::<2>::new(1.0, 0.0))
        })
    };
    let run = |amp: f64, steps: u64| {
        let t = terms(sun(), KernelKind::WendlandC2);
        let e = EsphTerms::from_sph(
            t,
            Stretch {
                gain: 0.0,
                a_max: 1.8,
            },
        );
        let s = lattice_box(dx);
        let x0 = s.particles.x.clone();
        let mut sim = Simulation::new(Method::Esph(e), s, RunConfig::default()).unwrap();
        sim.set_shape_field(Some(field(amp))).unwrap();
        assert!(sim.run(f64::INFINITY, steps, |_, _| {}).is_completed());
        assert_eq!(sim.diagnostics().speed_max, 0.0);
        displacement(&sim, &x0, 1.0) / dx
    };
    assert!(run(0.0, 200) < 1e-10);
    let early = run(0.1, 400);
    assert!(early > 1e-3 && early < 0.05, "settled offset {early}");
    let late = run(0.1, 3200);
    assert!(late < 0.5, "drift {late} Δx");
}

#[test]
fn shifting_and_diffusion_conserve_linear_momentum() {
    let mut s = scene::periodic_box::<2>(&Vector::<2>::new(1.0, 1.0), 0.04, 0.12, RHO0, 0.2, 3);
    for k in 0..s.particles.n_fluid() {
        let x = s.particles.x[k];
        let w = std::f64::consts::TAU;
        s.particles.v[k] = Vector::<2>::new((w * x[1]).sin(), (w * x[0]).cos()) * 0.5;
    }
    for shifting in [sun(), lind()] {
        let mut t = terms(shifting, KernelKind::WendlandC2);
        t.density_diffusion = Some(DensityDiffusion {
            kind: DiffusionKind::Antuono2010,
            delta: 0.1,
        });
        // A jittered cloud compresses locally by > 20 % within tens of steps (as in the
        // solver's momentum test): widen the bound, this checks conservation only.
        let config = RunConfig {
            density_error_bound: 1.0,
            ..RunConfig::default()
        };
        let mut sim = Simulation::new(Method::Sph(t), s.clone(), config).unwrap();
        let p0 = {
            let p = sim.particles();
            (0..p.n_fluid()).fold(Vector::<2>::zeros(), |a, k| a + p.v[k] * p.m[k])
        };
        let out = sim.run(f64::INFINITY, 50, |_, _| {});
        assert!(out.is_completed(), "{out:?}");
        let d = sim.diagnostics();
        let p1 = Vector::<2>::new(d.momentum[0], d.momentum[1]);
        assert!(
            (p1 - p0).norm() < 1e-12 * d.mass * 0.5,
            "{shifting:?}: {p0:?} → {p1:?}"
        );
    }
}

fn states(sim: &Simulation<2>) -> Vec<(u32, [u64; 5])> {
    let p = sim.particles();
    let mut v: Vec<_> = (0..p.n_fluid())
        .map(|i| {
            let bits = [p.x[i][0], p.x[i][1], p.v[i][0], p.v[i][1], p.rho[i]].map(f64::to_bits);
            (p.id[i], bits)
        })
        .collect();
    v.sort();
    v
}

#[test]
fn sph_equals_esph_with_gain_zero_with_diffusion_and_shifting_on() {
    let dam = || scene::dam_break::<2>(1.0, 2.0, 4.0, 3.0, 0.08, 0.24, 4, RHO0, 9.81);
    for (kind, shifting, rule) in [
        (DiffusionKind::Antuono2010, sun(), PairRule::Average),
        (DiffusionKind::Fourtakas2019, lind(), PairRule::PerTerm),
        (DiffusionKind::Molteni2009, sun(), PairRule::PairTensor),
    ] {
        let terms = SphTerms {
            eos: Eos::Tait {
                sound: SoundSpeed::Given { c0: 62.6 },
                clamp_negative: true,
            },
            viscosity: Viscosity::Monaghan1992 {
                alpha: 0.1,
                beta: 0.0,
            },
            density_diffusion: Some(DensityDiffusion { kind, delta: 0.1 }),
            ..terms(shifting, KernelKind::WendlandC2)
        };
        let config = RunConfig {
            reorder_every: 7,
            ..RunConfig::default()
        };
        let mut sph = Simulation::new(Method::Sph(terms), dam(), config).unwrap();
        let mut e = EsphTerms::from_sph(
            terms,
            Stretch {
                gain: 0.0,
                a_max: 1.8,
            },
        );
        e.pair_rule = rule;
        let mut esph = Simulation::new(Method::Esph(e), dam(), config).unwrap();
        let a = sph.run(1.0, 150, |_, _| {});
        let b = esph.run(1.0, 150, |_, _| {});
        assert_eq!(a, b);
        assert!(
            sph.diagnostics().speed_max > 0.5,
            "the column must be moving"
        );
        assert_eq!(
            states(&sph),
            states(&esph),
            "{kind:?} {shifting:?} {rule:?}"
        );
    }
}
