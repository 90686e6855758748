//! Criterion benchmarks of each solver pass on its own: the issue-4 dam-break block
//! (`Δx = 0.03`, 2 211 fluid particles, fixed `Δt`) after 300 steps, on one thread, for SPH
//! and eSPH (gain 100) with the bench's terms (`esph bench`), and δ⁺-SPH (Sun et al. 2017:
//! the modern baseline of `studies/methods.toml`, Wendland C2 at 3Δx, continuity density with
//! Antuono's diffusion and shifting), whose passes share the pair-kernel cache, also with the
//! cache off (`delta_plus_sph_uncached`: the same numbers, each pass evaluating its kernels).
//!
//! Each benchmark steps the solver and reports only the named pass's time (the solver's own
//! pass timers, [`esph::method::PassTimes`], through criterion's `iter_custom`), so a pass's
//! cost per step comes with criterion's statistics and its change detection. Samples step
//! the state on from step 300 and start again from there after 1000 steps, so they all
//! measure the same stretch of the collapse.
//! `cargo bench --bench passes`.

use criterion::{Criterion, criterion_group, criterion_main};
use esph::bench::{BenchConfig, BenchMethod, bench_config, bench_pool};
use esph::method::{RunConfig, Simulation};
use std::hint::black_box;
use std::time::Duration;

/// Steps a benchmark runs from the settled state before it starts again.
const SPAN: u64 = 1000;

fn passes(c: &mut Criterion) {
    // The bench's rows at its defaults (eSPH gain 100, a_max 1.8), each on its own scene.
    let bench = BenchConfig::default();
    let row = |r: BenchMethod| (r.method(&bench), r.scene(&bench));
    let uncached = RunConfig {
        cache_pair_kernels: false,
        ..bench_config()
    };
    let (sph, esph, delta_plus) = (
        row(BenchMethod::Sph),
        row(BenchMethod::Esph),
        row(BenchMethod::DeltaPlusSph),
    );
    let cases = [
        ("sph", sph.0, sph.1, bench_config()),
        ("esph", esph.0, esph.1, bench_config()),
        (
            "delta_plus_sph",
            delta_plus.0,
            delta_plus.1.clone(),
            bench_config(),
        ),
        (
            "delta_plus_sph_uncached",
            delta_plus.0,
            delta_plus.1,
            uncached,
        ),
    ];
    for (name, method, scene, config) in cases {
        let pool = bench_pool(1);
        // The state after 300 steps; benchmarks step it on for at most `SPAN` steps before
        // starting again from there (untimed), so every sample sees the same stretch of the
        // collapse.
        let settled = || {
            let mut sim = Simulation::new(method, scene.clone(), config).expect("bench solver");
            let out = sim.run(f64::INFINITY, 300, |_, _| {});
            assert!(out.is_completed(), "{name}: {out:?}");
            sim
        };
        let mut sim = pool.install(settled);
        let mut group = c.benchmark_group(format!("pass/{name}"));
        // The passes the method runs (more than 1 % of its warm-up time; the others are
        // the timers' own overhead).
        let total = sim.times().total().as_secs_f64();
        let timed: Vec<&str> = sim
            .times()
            .entries()
            .iter()
            .filter(|(_, t)| t.as_secs_f64() > 0.01 * total)
            .map(|(pass, _)| *pass)
            .collect();
        for pass in timed {
            group.bench_function(pass, |b| {
                pool.install(|| {
                    b.iter_custom(|iters| {
                        if sim.diagnostics().step > 300 + SPAN {
                            sim = settled();
                        }
                        sim.reset_times();
                        for _ in 0..iters {
                            let step = sim.step();
                            assert!(black_box(step).is_ok(), "{name} went unstable");
                        }
                        let times = sim.times().entries();
                        times.iter().find(|(p, _)| *p == pass).map(|e| e.1).unwrap()
                    })
                })
            });
        }
        group.finish();
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .sample_size(20)
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(2));
    targets = passes
}
criterion_main!(benches);
