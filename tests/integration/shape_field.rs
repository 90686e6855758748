//! The frozen eSPH shape field: imposed from position every step, capped at `a_max`, refused
//! by SPH, and on a perfect periodic lattice a uniform field leaves the lattice at rest.

use esph::math::Vector;
use esph::method::*;
use esph::scene;
use esph::smoothing::Stretch;

const RHO0: f64 = 1000.0;

fn lattice_box() -> scene::Scene<2> {
    scene::periodic_box::<2>(&Vector::<2>::new(1.0, 1.0), 0.05, 0.15, RHO0, 0.0, 1)
}

fn esph(gain: f64) -> Method {
    let terms = SphTerms {
        eos: Eos::Tait {
            sound: SoundSpeed::Given { c0: 10.0 },
            clamp_negative: false,
        },
        pressure: Pressure {
            form: PressureForm::Monaghan1992,
            ..Pressure::default()
        },
        ..SphTerms::default()
    };
    Method::Esph(EsphTerms::from_sph(terms, Stretch { gain, a_max: 1.8 }))
}

#[test]
fn sph_refuses_a_shape_field() {
    let mut sim = Simulation::new(Method::default(), lattice_box(), RunConfig::default()).unwrap();
    let field = ShapeField::uniform(1.5, Vector::<2>::new(1.0, 0.0));
    assert!(sim.set_shape_field(Some(field)).is_err());
}

#[test]
fn the_field_sets_a_from_position_not_velocity() {
    let mut s = lattice_box();
    for v in &mut s.particles.v {
        *v = Vector::<2>::new(0.3, -0.2);
    }
    let mut sim = Simulation::new(esph(0.0), s, RunConfig::default()).unwrap();
    let free = sim.step().unwrap();
    assert_eq!(free.a_max, 1.0, "gain 0 without a field is isotropic");
    // a(x) = 1 + 2x: capped at a_max = 1.8 for x > 0.4.
    let field = ShapeField::new(|x: &Vector<2>| (1.0 + 2.0 * x[0], Vector::<2>::new(0.0, 1.0)));
    sim.set_shape_field(Some(field)).unwrap();
    let before: std::collections::HashMap<u32, Vector<2>> = {
        let p = sim.particles();
        p.id.iter().zip(&p.x).map(|(&id, &x)| (id, x)).collect()
    };
    let d = sim.step().unwrap();
    let p = sim.particles();
    // Shapes are set from the positions at the start of the step.
    for k in 0..p.n_fluid() {
        let x = before[&p.id[k]];
        let expected = (1.0 + 2.0 * x[0]).clamp(1.0, 1.8);
        assert!(
            (p.a[k] - expected).abs() < 1e-15,
            "x = {x:?}: a = {}",
            p.a[k]
        );
    }
    assert_eq!(d.a_max, 1.8);
    assert!(d.a_clamped_fraction > 0.5);
    // The step limit acts on the short semi-axis b(a_max)·h = h/1.8.
    assert!(
        (d.dt / free.dt - 1.0 / 1.8).abs() < 1e-9,
        "{} vs {}",
        d.dt,
        free.dt
    );
    sim.set_shape_field(None).unwrap();
    assert_eq!(sim.step().unwrap().a_max, 1.0);
}

#[test]
fn a_uniform_field_leaves_a_perfect_lattice_at_rest() {
    let mut sim = Simulation::new(esph(0.0), lattice_box(), RunConfig::default()).unwrap();
    let field = ShapeField::uniform(1.6, Vector::<2>::new(1.0, 1.0));
    sim.set_shape_field(Some(field)).unwrap();
    let x0 = sim.particles().x.clone();
    let out = sim.run(f64::INFINITY, 50, |_, _| {});
    assert!(out.is_completed(), "{out:?}");
    let d = sim.diagnostics();
    assert_eq!(d.a_max, 1.6);
    // Every particle sees the same point-symmetric neighbourhood: Σ_j ∇W_ij = 0 to round-off.
    assert!(d.speed_max < 1e-10, "speed {}", d.speed_max);
    let p = sim.particles();
    let moved = (0..p.n_fluid())
        .map(|k| (p.x[k] - x0[p.id[k] as usize]).norm())
        .fold(0.0, f64::max);
    assert!(moved < 1e-12, "moved {moved}");
}
