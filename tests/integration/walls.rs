//! Walls that hold at every support: the dam break (H/Δx = 20, quick-sized) runs to the
//! end (T = 3.3, the front at the far wall) at support 2, 3 and 4Δx for SPH, eSPH with a
//! biting stretch and δ⁺-SPH (continuity density, Fourtakas diffusion, Sun shifting), and walls
//! thinner than the kernels' reach are refused.
//!
//! Why runs at 3–4Δx used to stop ("particle 9 crossed a wall"): with summation density a
//! thin film on the bed has a density deficit that grows with the support (the empty half
//! of its kernel), its pressure is clamped at zero, and the Adami 2012 wall pressure alone
//! (the hydrostatic head of a zero-pressure film) supplies at most half the force that holds
//! it against gravity: the film sinks until the wall's own particles raise its density to
//! ρ₀. Measured with the check off: 0.2Δx at 2Δx, 0.5–0.8Δx at 3Δx, ~1Δx at 4Δx, then it
//! comes back. The old check stopped runs at Δx/2 whatever the support; the check is now
//! half the support, and the deepest penetration is reported every step.

use esph::kernel::KernelKind;
use esph::method::*;
use esph::scene;
use esph::smoothing::Stretch;

const RHO0: f64 = 1000.0;
const G: f64 = 9.81;

fn sph() -> SphTerms {
    SphTerms {
        eos: Eos::Tait {
            sound: SoundSpeed::Given {
                c0: 10.0 * (2.0 * G * 2.0f64).sqrt(),
            },
            clamp_negative: true,
        },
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

/// Continuity density (poly6), Fourtakas diffusion, Sun shifting: the δ⁺-SPH terms that hold
/// at every support with the paper's kernels (Wendland C2 at 2Δx, h_s = Δx, is too narrow
/// and lets the impact at the far wall through; Antuono's term goes unstable at 2Δx, H/Δx =
/// 40: see the closing note of issue 13).
fn delta_plus() -> SphTerms {
    SphTerms {
        density: Density::Continuity {
            kernel: KernelKind::Poly6,
        },
        density_diffusion: Some(DensityDiffusion {
            kind: DiffusionKind::Fourtakas2019,
            delta: 0.1,
        }),
        shifting: Some(toml::from_str("kind = \"sun2017\"").unwrap()),
        ..sph()
    }
}

/// Runs the dam break at `support`·Δx with the fewest wall layers the method allows;
/// returns the deepest wall penetration in Δx.
fn run(method: Method, support: f64) -> f64 {
    let dx = 2.0 / 20.0;
    let layers = boundary::wall_layers_needed(method.kernel_reach() * support * dx, dx);
    let s = scene::dam_break::<2>(1.0, 2.0, 4.0, 3.0, dx, support * dx, layers, RHO0, G);
    let config: RunConfig =
        toml::from_str("wall = \"free_slip\"\nstep = { kind = \"adaptive\", cfl = 0.25 }").unwrap();
    let mut sim = Simulation::new(method, s, config).unwrap();
    let t_end = 3.3 / (2.0 * G).sqrt();
    let mut deepest: f64 = 0.0;
    let out = sim.run(t_end, u64::MAX, |_, d| {
        deepest = deepest.max(d.wall_penetration_max)
    });
    assert!(
        out.is_completed(),
        "{} at {support}Δx: {out:?}",
        method.name()
    );
    deepest / dx
}

#[test]
fn the_dam_break_runs_to_the_end_at_support_2_3_and_4_dx() {
    for support in [2.0, 3.0, 4.0] {
        let sph_depth = run(Method::Sph(sph()), support);
        let stretched = EsphTerms::from_sph(
            sph(),
            Stretch {
                gain: 100.0,
                a_max: 1.8,
            },
        );
        let esph_depth = run(Method::Esph(stretched), support);
        let delta_plus_depth = run(Method::Sph(delta_plus()), support);
        // Below the crossing depth by construction (the run completed); continuity density
        // has no film deficit, so δ⁺-SPH does not enter the walls (0 measured here, ≤ 0.09Δx
        // at H/Δx = 40).
        assert!(
            delta_plus_depth < 0.1 * support,
            "{support}: {delta_plus_depth}"
        );
        assert!(sph_depth < 0.5 * support && esph_depth < 0.5 * support);
    }
}

#[test]
fn walls_thinner_than_the_kernels_reach_are_refused() {
    let dx = 0.1;
    let dam = |support: f64, layers| {
        scene::dam_break::<2>(1.0, 2.0, 4.0, 3.0, dx, support * dx, layers, RHO0, G)
    };
    let config = RunConfig::default();
    let err = Simulation::new(Method::Sph(sph()), dam(4.0, 3), config).unwrap_err();
    assert!(err.to_string().contains("at least 4 wall layers"), "{err}");
    assert!(Simulation::new(Method::Sph(sph()), dam(4.0, 4), config).is_ok());
    let stretched = |gain| Method::Esph(EsphTerms::from_sph(sph(), Stretch { gain, a_max: 1.8 }));
    let err = Simulation::new(stretched(100.0), dam(4.0, 7), config).unwrap_err();
    assert!(err.to_string().contains("at least 8 wall layers"), "{err}");
    assert!(Simulation::new(stretched(100.0), dam(4.0, 8), config).is_ok());
    // Without a stretch eSPH kernels stay round; a frozen shape field makes them reach a_max·h.
    let mut sim = Simulation::new(stretched(0.0), dam(2.0, 2), config).unwrap();
    let field = ShapeField::uniform(1.5, esph::math::Vector::<2>::new(1.0, 0.0));
    let err = sim.set_shape_field(Some(field)).unwrap_err();
    assert!(err.to_string().contains("at least 4 wall layers"), "{err}");
}
