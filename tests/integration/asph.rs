//! ASPH (Owen et al. 1998) against oracles: world-coordinate quadrature for the normalisation
//! of any smoothing tensor, a perfect lattice at rest that keeps its round kernels, a
//! stretched lattice whose vote recovers the stretch, a linear velocity field whose
//! one-step shapes are the exact deformed material ellipse, a compressed lattice whose
//! density-following scale is `det G = ρ/ρ₀`, and SPH bit for bit at `a_max = 1` (with either
//! scale).

use esph::kernel::{AnyKernel, Kernel, KernelKind, Normalisation};
use esph::math::{Tensor, Vector, determinant};
use esph::method::asph::deformed_metric;
use esph::method::*;
use esph::neighbour::Domain;
use esph::particles::{Kind, Particles};
use esph::quadrature::{BallQuadrature, integrate_ball};
use esph::scene::{self, Scene};
use esph::smoothing::{KernelShape, PairRule, SmoothingTensor, shaped_value};

const RHO0: f64 = 1000.0;
const DX: f64 = 0.05;
const H: f64 = 2.0 * DX;

fn terms() -> SphTerms {
    SphTerms {
        eos: Eos::Tait {
            sound: SoundSpeed::Given { c0: 10.0 },
            clamp_negative: false,
        },
        pressure: Pressure {
            form: PressureForm::Monaghan1992,
            ..Pressure::default()
        },
        viscosity: Viscosity::Monaghan1992 {
            alpha: 0.1,
            beta: 0.0,
        },
        ..SphTerms::default()
    }
}

fn asph(a_max: f64, relaxation: f64) -> Method {
    Method::Asph(AsphTerms::from_sph(
        terms(),
        a_max,
        relaxation,
        PairRule::Average,
    ))
}

/// Fluid particles at `x` with velocities `v` in `domain`: no walls, no gravity.
fn fluid_scene<const D: usize>(x: &[Vector<D>], v: &[Vector<D>], domain: Domain<D>) -> Scene<D> {
    let mut particles = Particles::new();
    for (xi, vi) in x.iter().zip(v) {
        particles.push(Kind::Fluid, *xi, *vi, RHO0 * DX.powi(D as i32), RHO0);
    }
    Scene {
        particles,
        domain,
        walls_at: None,
        gravity: Vector::<D>::zeros(),
        sponge: None,
        dx: DX,
        h: H,
        rho0: RHO0,
    }
}

fn rotation(theta: f64) -> Tensor<2> {
    Tensor::<2>::new(theta.cos(), -theta.sin(), theta.sin(), theta.cos())
}

#[test]
fn any_smoothing_tensor_is_normalised_in_world_coordinates() {
    let q = BallQuadrature {
        azimuths: 256,
        polar: 64,
        radial_tol: 1e-13,
    };
    let kernels: Vec<AnyKernel<2>> = KernelKind::ALL
        .iter()
        .filter(|k| k.dimensions().contains(&2))
        .map(|k| k.build::<2>(H).unwrap())
        .filter(|k| k.normalisation() == Normalisation::Unit)
        .collect();
    for (theta, s1, s2) in [(0.3, 1.6, 0.9), (1.1, 1.2, 1.0), (2.0, 0.7, 0.7)] {
        // Any symmetric positive-definite metric; from_metric normalises det G to 1.
        let r = rotation(theta);
        let m = r
            * Tensor::<2>::from_diagonal(&Vector::<2>::new(1.0 / (s1 * s1), 1.0 / (s2 * s2)))
            * r.transpose();
        // det G = 1 (the default scale) and two others (ASPH's density-following scale).
        for det in [1.0, 0.8, 1.3] {
            let s = SmoothingTensor::<2>::from_metric_with_det(&m, 3.0, det).unwrap();
            assert!((determinant(&s.h_matrix()) - det).abs() < 1e-12);
            assert!((s.det() - det).abs() < 1e-12);
            for k in &kernels {
                let reach = s.a() * H;
                let [integral] = integrate_ball::<2, 1>(|x| [shaped_value(k, &s, x)], |_| reach, q);
                assert!(
                    (integral - 1.0).abs() < 1e-6,
                    "{} θ = {theta}, a = {}, det G = {det}: ∫W = {integral}",
                    k.kind().name(),
                    s.a()
                );
            }
        }
    }
}

/// A perfect periodic lattice of side `side` at rest keeps its kernels round for `steps`
/// steps and stays at rest; in 3D through the general eigen-decomposition path of the shape
/// and the vote in 3D.
fn lattice_at_rest_keeps_round_kernels<const D: usize>(side: f64, steps: usize) {
    let s = scene::periodic_box::<D>(&Vector::<D>::repeat(side), DX, H, RHO0, 0.0, 1);
    let mut sim = Simulation::new(asph(1.8, 0.2), s, RunConfig::default()).unwrap();
    for _ in 0..steps {
        let d = sim.step().unwrap();
        assert!(d.a_max - 1.0 < 1e-9, "{D}D: a_max = {}", d.a_max);
    }
    let p = sim.particles();
    assert!(p.v[..p.n_fluid()].iter().all(|v| v.norm() < 1e-9), "{D}D");
}

#[test]
fn a_perfect_lattice_at_rest_keeps_round_constant_kernels() {
    lattice_at_rest_keeps_round_kernels::<2>(1.0, 40);
    lattice_at_rest_keeps_round_kernels::<3>(0.4, 10);
}

/// A periodic lattice stretched by `s` along x (area per particle Δx², so the SPH mass
/// still fits; a periodic box needs the stretch along an axis, the unit test
/// `asph::tests::the_vote_recovers_a_rotated_stretch` takes oblique ones): every site sees
/// a centrally symmetric neighbourhood, so it stays at rest, and with `relaxation = 1` the
/// shapes take the vote every step, computed by the solver's pass from its neighbour lists.
/// The vote must recover the stretch to within 1.5 % (its four fixed-point steps).
#[test]
fn the_vote_on_a_stretched_lattice_recovers_the_stretch() {
    let stretch = 1.3;
    let n = 24usize;
    let (sx, sy) = (DX * stretch, DX / stretch);
    let size = Vector::<2>::new(sx * n as f64, sy * n as f64);
    let mut x = Vec::new();
    for j in 0..n {
        for i in 0..n {
            x.push(Vector::<2>::new(
                (i as f64 + 0.5) * sx,
                (j as f64 + 0.5) * sy,
            ));
        }
    }
    let nf = x.len();
    let domain = Domain::new(Vector::<2>::zeros(), size).with_periodic([true; 2]);
    let s = fluid_scene(&x, &vec![Vector::<2>::zeros(); nf], domain);
    // The round kernel over-counts the stretched lattice's density (fewer, closer neighbours
    // across the stretch); at rest by symmetry, that only moves the pressure.
    let config = RunConfig {
        density_error_bound: 10.0,
        ..RunConfig::default()
    };
    let mut sim = Simulation::new(asph(1.8, 1.0), s, config).unwrap();
    for _ in 0..30 {
        sim.step().unwrap();
    }
    let p = sim.particles();
    let spread = p.a[..nf]
        .iter()
        .fold(0.0f64, |m, &ai| m.max((ai - p.a[0]).abs()));
    assert!(spread < 1e-9, "every site alike: spread {spread}");
    assert!(
        (p.a[0] / stretch - 1.0).abs() < 0.015,
        "a = {} after 30 steps of the vote, stretch {stretch}",
        p.a[0]
    );
}

/// A free patch (no walls, no gravity) with the linear velocity `v = L x`: after one step with
/// the relaxation off, every particle whose support lies inside the patch has the shape of
/// the exact material ellipse `F⁻ᵀ F⁻¹`, `F = I + Δt L`: the corrected velocity gradient
/// is exact for a linear field. In 2D and in 3D (the general eigen-decomposition path).
fn linear_flow_deforms_interior_kernels_exactly<const D: usize>(l: Tensor<D>, half: f64) {
    let lo = Vector::<D>::repeat(-half);
    let hi = Vector::<D>::repeat(half);
    let x = scene::lattice(&lo, &hi, DX);
    let v: Vec<Vector<D>> = x.iter().map(|xi| l * xi).collect();
    let s = fluid_scene(&x, &v, Domain::new(lo * 3.0, hi * 3.0));
    let config = RunConfig {
        reorder_every: 0,
        ..RunConfig::default()
    };
    let mut sim = Simulation::new(asph(3.0, 0.0), s, config).unwrap();
    let d = sim.step().unwrap();
    let exact = SmoothingTensor::<D>::from_metric(
        &deformed_metric(&Tensor::<D>::identity(), &l, d.dt).unwrap(),
        3.0,
    )
    .unwrap();
    let p = sim.particles();
    let mut checked = 0;
    for (k, x0) in x.iter().enumerate() {
        if x0.abs().max() > half - 1.5 * H {
            continue;
        }
        checked += 1;
        assert!(
            (p.a[k] - exact.a()).abs() < 1e-9,
            "{D}D x = {x0:?}: a = {}, exact {}",
            p.a[k],
            exact.a()
        );
    }
    assert!(
        checked > 100 && exact.a() > 1.0 + 1e-4,
        "{D}D: {checked}, {}",
        exact.a()
    );
}

#[test]
fn one_step_of_a_linear_flow_deforms_interior_kernels_exactly() {
    linear_flow_deforms_interior_kernels_exactly(Tensor::<2>::new(0.4, 0.7, -0.1, -0.4), 0.5);
    let l3 = Tensor::<3>::new(0.4, 0.7, 0.0, -0.1, -0.1, 0.3, 0.2, -0.5, -0.3);
    linear_flow_deforms_interior_kernels_exactly(l3, 0.4);
}

/// `scale = "density"`: a periodic lattice at rest whose continuity density starts at
/// 1.1 ρ₀ (uniform, so it stays at rest and keeps that density) must take round kernels with
/// `det G = 1.1`, semi-axes `1.1^(−1/2)` (the kernel's volume follows the particle's), and
/// keep them.
#[test]
fn the_density_scale_follows_the_particle_volume() {
    let mut s = scene::periodic_box::<2>(&Vector::<2>::new(0.6, 0.6), DX, H, RHO0, 0.0, 1);
    let nf = s.particles.n_fluid();
    for rho in &mut s.particles.rho[..nf] {
        *rho = 1.1 * RHO0;
    }
    let mut t = AsphTerms::from_sph(
        SphTerms {
            density: Density::Continuity {
                kernel: KernelKind::WendlandC2,
            },
            ..terms()
        },
        1.8,
        0.2,
        PairRule::Average,
    );
    t.scale = AsphScale::Density;
    let config = RunConfig {
        density_error_bound: 10.0,
        ..RunConfig::default()
    };
    let mut sim = Simulation::new(Method::Asph(t), s, config).unwrap();
    for _ in 0..20 {
        sim.step().unwrap();
    }
    let p = sim.particles();
    let expected = 1.1f64.powf(-0.5);
    for k in 0..nf {
        assert!((p.rho[k] / RHO0 - 1.1).abs() < 1e-9, "ρ = {}", p.rho[k]);
        assert!(
            (p.a[k] - expected).abs() < 1e-9,
            "a = {}, expected {expected}",
            p.a[k]
        );
        assert!(p.v[k].norm() < 1e-9);
    }
}

/// With the cap at 1 every shape is the exact identity: ASPH is SPH bit for bit, here on a
/// dam break with walls, a free surface and reordering, with either scale (the cap wins
/// over the density's).
#[test]
fn asph_capped_at_one_is_sph_bit_for_bit() {
    let scene = || scene::dam_break::<2>(0.5, 1.0, 2.0, 1.5, DX, H, 3, RHO0, -9.81);
    // c₀ = 10 √(2gH) for the 1 m column.
    let eos = Eos::Tait {
        sound: SoundSpeed::Given { c0: 45.0 },
        clamp_negative: true,
    };
    let sph = Method::Sph(SphTerms { eos, ..terms() });
    for scale in [AsphScale::Unit, AsphScale::Density] {
        let mut capped =
            AsphTerms::from_sph(SphTerms { eos, ..terms() }, 1.0, 0.2, PairRule::Average);
        capped.scale = scale;
        let mut a = Simulation::new(sph, scene(), RunConfig::default()).unwrap();
        let mut b = Simulation::new(Method::Asph(capped), scene(), RunConfig::default()).unwrap();
        for _ in 0..120 {
            let (da, db) = (a.step().unwrap(), b.step().unwrap());
            assert_eq!(da.dt.to_bits(), db.dt.to_bits(), "{scale:?}");
        }
        let (pa, pb) = (a.particles(), b.particles());
        assert_eq!(pa.x, pb.x, "{scale:?}");
        assert_eq!(pa.v, pb.v, "{scale:?}");
        assert_eq!(pa.rho, pb.rho, "{scale:?}");
    }
}
