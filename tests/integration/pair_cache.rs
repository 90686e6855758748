//! The pair-kernel cache's oracle (`src/method/pair_cache.rs`): every method whose passes
//! share one kernel runs bit for bit the same with the cache on and off
//! (`RunConfig::cache_pair_kernels`) — δ⁺-SPH, eSPH and ASPH with its terms, the `per_term`
//! rule, summation density, EDAC, the transport velocity, SPH's Müller viscosity and eSPH's
//! metric one (the terms that still need the pair's geometry) — and the cache is really on in each (it holds
//! heap the uncached run does not).

use esph::math::Vector;
use esph::method::{Method, RunConfig, Simulation, StepControl, WallCondition};
use esph::scene::{self, Scene};
use std::f64::consts::TAU;

/// δ-SPH's terms (continuity density, Antuono's diffusion), Wendland C2 for density and
/// pressure.
const DELTA: &str = r#"
density = { kind = "continuity", kernel = "wendland_c2" }
eos = { kind = "tait", clamp_negative = true, sound = { c0 = 40.0 } }
pressure = { form = "monaghan1992", kernel = "wendland_c2" }
viscosity = { kind = "monaghan1992", alpha = 0.1 }
density_diffusion = { kind = "antuono2010", delta = 0.1 }
"#;

/// Summation density with one kernel for density and pressure, Morris viscosity.
const SUMMATION: &str = r#"
density = { kind = "summation", kernel = "wendland_c2" }
eos = { kind = "linear", clamp_negative = false, sound = { c0 = 20.0 } }
pressure = { form = "monaghan1992", kernel = "wendland_c2" }
viscosity = { kind = "morris1997", nu = 0.01, eta = 0.0333333333333333 }
"#;

fn method(head: &str, terms: &str, extra: &str) -> Method {
    toml::from_str(&format!("{head}\n{terms}\n{extra}")).unwrap_or_else(|e| panic!("{e}"))
}

/// The dam break at `Δx = 0.05`, support 3Δx, 6 wall layers (eSPH at the cap reaches 5.4Δx).
fn dam_break() -> Scene<2> {
    let dx = 0.05;
    scene::dam_break::<2>(1.0, 2.0, 4.0, 3.0, dx, 3.0 * dx, 6, 1000.0, 9.81)
}

/// A jittered periodic unit box, 24 × 24, support 3Δx, in a smooth shear.
fn shear_cloud() -> Scene<2> {
    let dx = 1.0 / 24.0;
    let mut s = scene::periodic_box::<2>(&Vector::<2>::new(1.0, 1.0), dx, 3.0 * dx, 1000.0, 0.1, 5);
    for k in 0..s.particles.len() {
        let x = s.particles.x[k];
        s.particles.v[k] = Vector::<2>::new((TAU * x[1]).sin(), 0.7 * (TAU * x[0]).cos());
    }
    s
}

/// 300 steps of `method` in `scene` with the cache on or off: the solver and its heap.
fn run(method: Method, scene: Scene<2>, dt: f64, cache: bool) -> (Simulation<2>, usize) {
    let config = RunConfig {
        step: StepControl::Fixed { dt },
        wall: WallCondition::NoSlip,
        density_error_bound: 1.0,
        cache_pair_kernels: cache,
        ..RunConfig::default()
    };
    let mut sim = Simulation::new(method, scene, config).unwrap_or_else(|e| panic!("{e}"));
    let out = sim.run(f64::INFINITY, 300, |_, _| {});
    assert!(out.is_completed(), "{out:?}");
    let heap = sim.heap_bytes();
    (sim, heap)
}

/// Bit-for-bit equality, naming the first particle that differs.
fn same<T: PartialEq + std::fmt::Debug>(name: &str, what: &str, on: &[T], off: &[T]) {
    assert_eq!(on.len(), off.len(), "{name}: {what}");
    if let Some(k) = (0..on.len()).find(|&k| on[k] != off[k]) {
        panic!(
            "{name}: {what} of particle {k}: {:?} with the cache, {:?} without",
            on[k], off[k]
        );
    }
}

fn assert_cache_changes_nothing(name: &str, method: Method, scene: fn() -> Scene<2>, dt: f64) {
    let (on, heap_on) = run(method, scene(), dt, true);
    let (off, heap_off) = run(method, scene(), dt, false);
    let (a, b) = (on.particles(), off.particles());
    same(name, "positions", &a.x, &b.x);
    same(name, "velocities", &a.v, &b.v);
    same(name, "densities", &a.rho, &b.rho);
    same(name, "pressures", &a.p, &b.p);
    assert_eq!(on.wall_force(), off.wall_force(), "{name}: wall force");
    assert!(
        heap_on > heap_off,
        "{name}: the cache was not on ({heap_on} against {heap_off} heap bytes)"
    );
}

#[test]
fn the_free_surface_methods_run_bit_for_bit_with_and_without_the_cache() {
    let sph = "method = \"sph\"";
    let esph = "method = \"esph\"\ngain = 300.0\na_max = 1.8";
    let asph = "method = \"asph\"\na_max = 1.8\nrelaxation = 0.2";
    let shifting = "shifting = { kind = \"sun2017\" }";
    let cases = [
        ("δ⁺-SPH", method(sph, DELTA, shifting)),
        ("eSPH δ⁺ (average)", method(esph, DELTA, shifting)),
        (
            "eSPH δ (per_term)",
            method(&format!("{esph}\npair_rule = \"per_term\""), DELTA, ""),
        ),
        ("ASPH δ⁺", method(asph, DELTA, shifting)),
        ("eSPH summation", method(esph, SUMMATION, "")),
    ];
    for (name, m) in cases {
        assert_cache_changes_nothing(name, m, dam_break, 2e-4);
    }
}

#[test]
fn the_confined_terms_run_bit_for_bit_with_and_without_the_cache() {
    let sph = "method = \"sph\"";
    let esph = "method = \"esph\"\ngain = 300.0\na_max = 1.8";
    let muller = r#"
density = { kind = "summation", kernel = "wendland_c2" }
eos = { kind = "linear", clamp_negative = false, sound = { c0 = 20.0 } }
pressure = { form = "monaghan1992", kernel = "wendland_c2" }
viscosity = { kind = "muller2003", nu = 0.01 }
"#;
    let transport =
        "transport_velocity = { kind = \"adami2013\", background = 1.0, extra_stress = true }";
    let cases = [
        (
            "EDAC",
            method(
                sph,
                SUMMATION,
                "edac = { alpha = 0.5, subtract_mean = true }",
            ),
        ),
        (
            "eSPH EDAC",
            method(esph, SUMMATION, "edac = { alpha = 0.5 }"),
        ),
        ("transport velocity", method(sph, SUMMATION, transport)),
        (
            "eSPH transport velocity",
            method(esph, SUMMATION, transport),
        ),
        ("SPH Müller viscosity", method(sph, muller, "")),
        ("eSPH metric Müller viscosity", method(esph, muller, "")),
    ];
    for (name, m) in cases {
        assert_cache_changes_nothing(name, m, shear_cloud, 5e-4);
    }
}
