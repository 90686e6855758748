//! Criterion benchmarks of the engine: neighbour search on a moving dam-break state at two
//! resolutions, and one full solver step (SPH and eSPH, gain 100) on the issue-4 dam-break
//! block after 1000 steps, each on one thread.
//! `cargo bench --bench step`.

use criterion::{Criterion, criterion_group, criterion_main};
use esph::bench::{bench_config, bench_method, bench_pool, bench_scene};
use esph::method::Simulation;
use esph::neighbour::{CellGrid, NeighbourLists, Prune, Roles};
use esph::smoothing::{Isotropic, Stretch};
use std::hint::black_box;
use std::time::Duration;

/// A dam-break state after `steps` steps (the column has started to collapse).
fn settled(dx: f64, steps: u64, esph: Option<Stretch>) -> Simulation<2> {
    let mut sim = Simulation::new(bench_method(esph), bench_scene(dx), bench_config()).unwrap();
    let out = sim.run(f64::INFINITY, steps, |_, _| {});
    assert!(out.is_completed(), "{out:?}");
    sim
}

fn neighbour_search(c: &mut Criterion) {
    for dx in [0.03, 0.015] {
        let sim = settled(dx, 300, None);
        let p = sim.particles();
        let shapes = vec![Isotropic; p.len()];
        let roles = Roles {
            n_sources: p.n_sources(),
            n_full: p.n_fluid(),
        };
        let mut grid = CellGrid::new(bench_scene(dx).domain);
        let mut lists = NeighbourLists::default();
        let pool = bench_pool(1);
        c.bench_function(
            &format!("neighbour_search/dam_break/n_fluid={}/1thread", p.n_fluid()),
            |b| {
                pool.install(|| {
                    b.iter(|| {
                        grid.search(
                            black_box(&p.x),
                            &shapes,
                            2.0 * dx,
                            roles,
                            Prune::Ball,
                            &mut lists,
                        )
                        .unwrap();
                        black_box(lists.len())
                    })
                })
            },
        );
    }
}

fn full_step(c: &mut Criterion) {
    let stretch = Stretch {
        gain: 100.0,
        a_max: 1.8,
    };
    for (name, esph) in [("sph", None), ("esph", Some(stretch))] {
        let pool = bench_pool(1);
        let mut sim = pool.install(|| settled(0.03, 1000, esph));
        c.bench_function(&format!("step/dam_break_dx0.03/{name}/1thread"), |b| {
            pool.install(|| b.iter(|| black_box(sim.step().is_ok())))
        });
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .sample_size(20)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2));
    targets = neighbour_search, full_step
}
criterion_main!(benches);
