//! The dam-break throughput benchmark as an ignored test (prints the table; no timing
//! thresholds): `cargo test --release --test integration solver_bench -- --ignored --nocapture`.
//! Set `ESPH_BENCH_STEPS` to shorten it.

use esph::bench::{BenchConfig, run_dam_break_bench};

#[test]
#[ignore = "benchmark: run explicitly"]
fn dam_break_bench() {
    let mut config = BenchConfig::default();
    if let Ok(s) = std::env::var("ESPH_BENCH_STEPS") {
        config.steps = s.parse().expect("ESPH_BENCH_STEPS must be an integer");
    }
    let table = run_dam_break_bench(&config);
    println!("{table}");
    assert_eq!(table.rows.len(), 10);
}

/// `--methods` selects the rows: each chosen method runs at each thread count, in the
/// table's order (SPH, eSPH, ASPH, δ⁺-SPH, eSPH δ⁺) whatever order they were asked in, and no
/// other runs; the δ⁺ rows run on their own scene, support `3Δx`: on the starting lattice an
/// interior particle has 24 neighbours within `3Δx` and 8 within the issue-4 rows' `2Δx`
/// (the same scene would give both rows one count).
#[test]
fn the_bench_runs_only_the_chosen_methods() {
    use esph::bench::BenchMethod;
    let config = BenchConfig {
        steps: 3,
        threads: vec![1],
        methods: vec![
            BenchMethod::Asph,
            BenchMethod::DeltaPlusSph,
            BenchMethod::Sph,
        ],
        ..BenchConfig::default()
    };
    let table = run_dam_break_bench(&config);
    let names: Vec<&str> = table.rows.iter().map(|r| r.method).collect();
    assert_eq!(names, ["sph", "asph", "delta_plus_sph"]);
    assert!(table.rows.iter().all(|r| r.steps == 3 && r.threads == 1));
    let ratio = table.rows[2].mean_neighbours / table.rows[0].mean_neighbours;
    assert!(
        (2.0..3.2).contains(&ratio),
        "δ⁺-SPH at 3Δx has {ratio:.2}× the neighbours of SPH at 2Δx"
    );
}
