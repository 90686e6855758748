//! Density diffusion (Molteni & Colagrossi 2009, Antuono et al. 2010, Fourtakas et al. 2019):
//! the flux conserves mass (`Σ_i V_i D_i = 0`), Antuono's term vanishes for a linear density
//! field wherever the kernel is renormalised (also on a disordered cloud, also with eSPH's
//! stretched kernels), Molteni's only to first order on a symmetric lattice, and on a hydrostatic column
//! Fourtakas's and Antuono's terms vanish while Molteni's drives the free surface. Every
//! check reads `dρ/dt` at rest (`v = 0`), where the continuity term is exactly zero and
//! `dρ/dt` is the diffusion alone.

use esph::kernel::KernelKind;
use esph::math::Vector;
use esph::method::*;
use esph::neighbour::Domain;
use esph::particles::{Kind, Particles};
use esph::scene::{self, Scene};
use esph::smoothing::Stretch;

const RHO0: f64 = 1000.0;
const KINDS: [DiffusionKind; 3] = [
    DiffusionKind::Molteni2009,
    DiffusionKind::Antuono2010,
    DiffusionKind::Fourtakas2019,
];

fn terms(kind: DiffusionKind, kernel: KernelKind, eos: Eos) -> SphTerms {
    SphTerms {
        density: Density::Continuity { kernel },
        eos,
        pressure: Pressure {
            form: PressureForm::Monaghan1992,
            kernel,
        },
        density_diffusion: Some(DensityDiffusion { kind, delta: 0.1 }),
        ..SphTerms::default()
    }
}

fn linear_eos(c0: f64) -> Eos {
    Eos::Linear {
        sound: SoundSpeed::Given { c0 },
        clamp_negative: false,
    }
}

/// `(V_i, dρ_i/dt)` per fluid particle after one evaluation of the state `scene` (densities
/// as given, velocities zero), in creation order.
fn rates(method: Method, scene: Scene<2>, field: Option<ShapeField<2>>) -> Vec<(f64, f64)> {
    let rho0: Vec<f64> = scene.particles.rho.clone();
    let config = RunConfig {
        step: StepControl::Fixed { dt: 1e-6 },
        density_error_bound: 10.0,
        ..RunConfig::default()
    };
    let mut sim = Simulation::new(method, scene, config).unwrap();
    if let Some(f) = field {
        sim.set_shape_field(Some(f)).unwrap();
    }
    sim.step().unwrap();
    let p = sim.particles();
    let mut out = vec![(0.0, 0.0); p.n_fluid()];
    for k in 0..p.n_fluid() {
        let id = p.id[k] as usize;
        out[id] = (p.m[k] / rho0[id], sim.density_rate()[k]);
    }
    out
}

/// A periodic box of jittered particles with a rough density field.
fn rough_box() -> Scene<2> {
    let mut s = scene::periodic_box::<2>(&Vector::<2>::new(1.0, 1.0), 0.04, 0.1, RHO0, 0.25, 9);
    for (k, rho) in s.particles.rho.iter_mut().enumerate() {
        let x = s.particles.x[k];
        *rho =
            RHO0 * (1.0 + 0.01 * (17.0 * x[0]).sin() * (11.0 * x[1]).cos() + 1e-3 * (k % 7) as f64);
    }
    s
}

fn varying_field() -> ShapeField<2> {
    ShapeField::new(|x: &Vector<2>| {
        let a = 1.0 + 0.5 * (std::f64::consts::TAU * x[0]).sin().powi(2);
        (a, Vector::<2>::new(1.0, x[1] - 0.5))
    })
}

#[test]
fn the_diffusive_flux_conserves_mass_for_sph_and_esph() {
    for kind in KINDS {
        for esph in [false, true] {
            let t = terms(kind, KernelKind::WendlandC2, linear_eos(10.0));
            let (method, field) = if esph {
                let e = EsphTerms::from_sph(
                    t,
                    Stretch {
                        gain: 0.0,
                        a_max: 1.8,
                    },
                );
                (Method::Esph(e), Some(varying_field()))
            } else {
                (Method::Sph(t), None)
            };
            let r = rates(method, rough_box(), field);
            let net: f64 = r.iter().map(|(v, d)| v * d).sum();
            let scale: f64 = r.iter().map(|(v, d)| (v * d).abs()).sum();
            assert!(scale > 0.0);
            assert!(
                net.abs() < 1e-12 * scale,
                "{kind:?} esph={esph}: Σ V D = {net:e} of {scale:e}"
            );
        }
    }
}

/// An open square of particles (no walls, no gravity) with `ρ = ρ₀ + G·x`.
fn linear_square(jitter: f64) -> Scene<2> {
    let (dx, side) = (0.04, 1.0);
    let mut x = scene::lattice(&Vector::<2>::zeros(), &Vector::<2>::new(side, side), dx);
    scene::jitter(&mut x, jitter * dx, 5);
    let g = Vector::<2>::new(30.0, -20.0);
    let mut particles = Particles::new();
    for p in &x {
        particles.push(
            Kind::Fluid,
            *p,
            Vector::<2>::zeros(),
            RHO0 * dx * dx,
            RHO0 + g.dot(p),
        );
    }
    Scene {
        particles,
        domain: Domain::new(Vector::<2>::repeat(-1.0), Vector::<2>::repeat(2.0)),
        walls_at: None,
        gravity: Vector::<2>::zeros(),
        sponge: None,
        dx,
        h: 3.0 * dx,
        rho0: RHO0,
    }
}

#[test]
fn antuono_vanishes_for_a_linear_density_field_molteni_only_on_a_symmetric_lattice() {
    let method = |kind| Method::Sph(terms(kind, KernelKind::WendlandC2, linear_eos(10.0)));
    let positions = {
        let s = linear_square(0.0);
        s.particles.x.clone()
    };
    let bulk: Vec<bool> = positions
        .iter()
        .map(|p| p.iter().all(|&c| (0.12..=0.88).contains(&c)))
        .collect();
    let max_over = |r: &[(f64, f64)], keep: &dyn Fn(usize) -> bool| {
        r.iter()
            .enumerate()
            .filter(|(k, _)| keep(*k))
            .map(|(_, (_, d))| d.abs())
            .fold(0.0, f64::max)
    };
    // The scale: Molteni at the edges, where half the kernel is empty.
    let molteni = rates(method(DiffusionKind::Molteni2009), linear_square(0.0), None);
    let scale = max_over(&molteni, &|_| true);
    assert!(scale > 1.0, "{scale}");
    // On the symmetric lattice only the O(|G r|²/ρ) residue of V_j = m_j/ρ_j varying with
    // ρ_j is left (3e-3 of the edge value measured); disorder breaks the first-order
    // cancellation (0.4 of it measured).
    let symmetric = max_over(&molteni, &|k| bulk[k]);
    assert!(
        symmetric < 1e-2 * scale,
        "symmetric bulk: {symmetric:e} of {scale:e}"
    );
    let molteni_jittered = rates(method(DiffusionKind::Molteni2009), linear_square(0.2), None);
    let disordered = max_over(&molteni_jittered, &|k| bulk[k]);
    assert!(
        disordered > 0.1 * scale,
        "disordered bulk: {disordered:e} of {scale:e}"
    );
    for jitter in [0.0, 0.2] {
        let antuono = rates(
            method(DiffusionKind::Antuono2010),
            linear_square(jitter),
            None,
        );
        let worst = max_over(&antuono, &|_| true);
        assert!(
            worst < 1e-9 * scale,
            "Antuono, jitter {jitter}: {worst:e} of {scale:e}"
        );
    }
    // eSPH: stretched, position-dependent kernels give non-central gradients and a
    // non-symmetric B_i; the renormalised gradient still cancels the linear field.
    let e = EsphTerms::from_sph(
        terms(
            DiffusionKind::Antuono2010,
            KernelKind::WendlandC2,
            linear_eos(10.0),
        ),
        Stretch {
            gain: 0.0,
            a_max: 1.8,
        },
    );
    let stretched = rates(Method::Esph(e), linear_square(0.2), Some(varying_field()));
    let worst = max_over(&stretched, &|_| true);
    assert!(worst < 1e-9 * scale, "Antuono eSPH: {worst:e} of {scale:e}");
}

/// A tank at rest with the hydrostatic density of the linear EOS, `ρ = ρ₀ + ρ₀ g (H − y)/c₀²`.
fn hydrostatic_column() -> (Scene<2>, f64) {
    let (depth, dx, g, c0) = (0.5, 0.025, 1.0, 10.0 * 0.5f64.sqrt());
    let mut s = scene::hydrostatic_tank::<2>(1.0, depth, 0.7, dx, 3.0 * dx, 4, RHO0, g);
    for k in 0..s.particles.n_fluid() {
        s.particles.rho[k] = RHO0 + RHO0 * g * (depth - s.particles.x[k][1]) / (c0 * c0);
    }
    (s, c0)
}

#[test]
fn a_hydrostatic_column_is_left_at_rest_by_fourtakas_and_antuono_not_by_molteni() {
    let (s, c0) = hydrostatic_column();
    let h = s.h;
    let x: Vec<Vector<2>> = s.particles.x[..s.particles.n_fluid()].to_vec();
    // Away from the side walls and the bottom by 2h (Antuono's gradient of a neighbour
    // within h of a wall sees the walls' extrapolated densities); any distance from the
    // free surface: that is where the kernel is truncated.
    let bulk = |k: usize| x[k][0] > 2.0 * h && x[k][0] < 1.0 - 2.0 * h && x[k][1] > 2.0 * h;
    let surface = |k: usize| bulk(k) && x[k][1] > 0.5 - h;
    let run = |kind| {
        let method = Method::Sph(terms(kind, KernelKind::WendlandC2, linear_eos(c0)));
        rates(method, hydrostatic_column().0, None)
    };
    let worst = |r: &[(f64, f64)], keep: &dyn Fn(usize) -> bool| {
        (0..r.len())
            .filter(|&k| keep(k))
            .map(|k| r[k].1.abs())
            .fold(0.0, f64::max)
    };
    let molteni = run(DiffusionKind::Molteni2009);
    let scale = worst(&molteni, &surface);
    // Molteni's flux at the surface: the density deficit it would build up is real.
    assert!(scale > 1e-3, "{scale}");
    let fourtakas = run(DiffusionKind::Fourtakas2019);
    assert!(
        worst(&fourtakas, &|_| true) < 1e-9 * scale,
        "Fourtakas, everywhere"
    );
    let antuono = run(DiffusionKind::Antuono2010);
    assert!(
        worst(&antuono, &bulk) < 1e-9 * scale,
        "Antuono, bulk and surface"
    );
}

#[test]
fn density_diffusion_needs_continuity_density() {
    let mut t = terms(
        DiffusionKind::Molteni2009,
        KernelKind::Poly6,
        linear_eos(10.0),
    );
    t.density = Density::Summation {
        kernel: KernelKind::Poly6,
    };
    let err = Simulation::new(Method::Sph(t), rough_box(), RunConfig::default()).unwrap_err();
    assert!(err.to_string().contains("continuity"), "{err}");
    t.density = Density::Continuity {
        kernel: KernelKind::Poly6,
    };
    t.density_diffusion = Some(DensityDiffusion {
        kind: DiffusionKind::Molteni2009,
        delta: f64::NAN,
    });
    let err = Simulation::new(Method::Sph(t), rough_box(), RunConfig::default()).unwrap_err();
    assert!(err.to_string().contains("density_diffusion.delta"), "{err}");
}
