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
    assert_eq!(table.rows.len(), 6);
}

/// `--methods` selects the rows: each chosen method runs at each thread count, in the
/// table's order (SPH, eSPH, ASPH) whatever order they were asked in, and no other runs.
#[test]
fn the_bench_runs_only_the_chosen_methods() {
    use esph::bench::BenchMethod;
    let config = BenchConfig {
        steps: 3,
        threads: vec![1],
        methods: vec![BenchMethod::Asph, BenchMethod::Sph],
        ..BenchConfig::default()
    };
    let table = run_dam_break_bench(&config);
    let names: Vec<&str> = table.rows.iter().map(|r| r.method).collect();
    assert_eq!(names, ["sph", "asph"]);
    assert!(table.rows.iter().all(|r| r.steps == 3 && r.threads == 1));
}
