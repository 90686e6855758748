//! The size-scaling benchmark (`esph bench --sizes`): the dam break of the throughput bench at
//! several particle counts, SPH and eSPH, on 1 and 2 threads, so that the per-particle cost
//! can be compared from a few thousand to half a million particles.
//!
//! Each size `N` (fluid particles wanted) sets the spacing `Δx = sqrt(2/N)` of the 1 × 2
//! column (so `N` is met to within the lattice's rounding) and the step
//! `Δt = 1.8e-4·Δx/0.03` (the reference bench's acoustic CFL number at every size,
//! [`bench_config_at`](super::bench_config_at)). Every run takes
//! `clamp(work / N, min_steps, max_steps)` steps, so that each measures about the same number
//! of particle-steps: a large size is timed over fewer steps of the early slump, a small one
//! over more of the flow. The reported cost per particle-step is therefore for comparable but
//! not identical states (the neighbour count is printed beside it; the skin rebuilds follow
//! the displacement per step, which the CFL scaling keeps similar in lattice units).
//!
//! Reported per (size, method, threads): fluid and wall particles, steps, wall seconds,
//! fluid particle-steps/s, pair evaluations/s, mean neighbours, nanoseconds per fluid
//! particle-step and its ratio to the smallest size on the same method and thread count, the
//! 2-thread speedup (2-thread rate over 1-thread rate), and solver heap bytes per particle;
//! then, per pass, the nanoseconds per fluid particle-step and each pass's own 2-thread
//! speedup, which says where the serial work is (issue 15, item 3).
//!
//! Entry points: [`ScalingConfig`], [`run_scaling_bench`], [`ScalingTable`] (prints as
//! markdown).

use super::{BenchConfig, BenchRow, at_every_thread_count, fastest_in_rounds, run_case};
use crate::method::PassTimes;
use crate::smoothing::Stretch;
use std::fmt;

/// What to run.
#[derive(Clone, Debug, PartialEq)]
pub struct ScalingConfig {
    /// Fluid particle counts wanted (each sets `Δx = sqrt(2/N)`).
    pub sizes: Vec<usize>,
    /// Particle-steps per run (steps = `work / N`, clamped).
    pub work: f64,
    /// Fewest steps per run.
    pub min_steps: u64,
    /// Most steps per run.
    pub max_steps: u64,
    /// Thread counts.
    pub threads: Vec<usize>,
    /// eSPH gain and cap.
    pub stretch: Stretch,
    /// Runs per (size, method, threads); the fastest is reported.
    pub repeat: usize,
}

impl Default for ScalingConfig {
    fn default() -> Self {
        Self {
            sizes: vec![2_000, 50_000, 500_000],
            work: 1e7,
            min_steps: 10,
            max_steps: 3000,
            threads: vec![1, 2],
            stretch: Stretch {
                gain: 100.0,
                a_max: 1.8,
            },
            repeat: 1,
        }
    }
}

impl ScalingConfig {
    /// The spacing for `n` fluid particles in the 1 × 2 column.
    pub fn dx(n: usize) -> f64 {
        (2.0 / n.max(1) as f64).sqrt()
    }

    /// Steps for a run of `n` fluid particles.
    pub fn steps(&self, n: usize) -> u64 {
        ((self.work / n.max(1) as f64).round() as u64).clamp(self.min_steps, self.max_steps)
    }
}

/// One measured run at one size.
#[derive(Clone, Debug)]
pub struct ScalingRow {
    /// The size asked for.
    pub size: usize,
    /// The spacing used.
    pub dx: f64,
    /// The run.
    pub row: BenchRow,
}

impl ScalingRow {
    /// Nanoseconds of wall time per fluid particle-step.
    pub fn ns_per_particle_step(&self) -> f64 {
        1e9 / self.row.particle_steps_per_s
    }
}

/// All runs of a scaling bench.
#[derive(Clone, Debug, Default)]
pub struct ScalingTable {
    /// One row per (size, method, threads), sizes in the order asked.
    pub rows: Vec<ScalingRow>,
}

/// Runs SPH and eSPH at every size and thread count.
pub fn run_scaling_bench(config: &ScalingConfig) -> ScalingTable {
    let mut rows = Vec::new();
    for &size in &config.sizes {
        let dx = ScalingConfig::dx(size);
        let bench = BenchConfig {
            dx,
            steps: config.steps(size),
            threads: config.threads.clone(),
            gain: config.stretch.gain,
            a_max: config.stretch.a_max,
            repeat: config.repeat,
            methods: vec![super::BenchMethod::Sph, super::BenchMethod::Esph],
        };
        let cases = at_every_thread_count(bench.methods.iter().copied(), &config.threads);
        let best = fastest_in_rounds(
            &cases,
            config.repeat,
            |(m, t)| run_case(m, t, &bench),
            |r| r.seconds,
        );
        rows.extend(best.into_iter().map(|row| ScalingRow { size, dx, row }));
    }
    ScalingTable { rows }
}

impl ScalingTable {
    /// The row of the same method and thread count at the smallest size.
    fn smallest(&self, r: &ScalingRow) -> Option<&ScalingRow> {
        self.rows
            .iter()
            .filter(|s| s.row.method == r.row.method && s.row.threads == r.row.threads)
            .min_by_key(|s| s.row.fluid)
    }

    /// The 1-thread row of the same size and method.
    fn one_thread(&self, r: &ScalingRow) -> Option<&ScalingRow> {
        self.rows
            .iter()
            .find(|s| s.size == r.size && s.row.method == r.row.method && s.row.threads == 1)
    }
}

impl fmt::Display for ScalingTable {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "| size | Δx | method | threads | fluid | walls | steps | wall s | fluid particle-steps/s | pairs/s | neighbours | ns per particle-step | × smallest | 2-thread speedup | heap B/particle | outcome |"
        )?;
        writeln!(f, "{}|", "|---".repeat(16))?;
        for r in &self.rows {
            let b = &r.row;
            let ratio = self
                .smallest(r)
                .map(|s| r.ns_per_particle_step() / s.ns_per_particle_step());
            let speedup = self
                .one_thread(r)
                .filter(|_| b.threads > 1)
                .map(|s| b.particle_steps_per_s / s.row.particle_steps_per_s);
            let outcome = match &b.outcome {
                crate::diagnostics::Outcome::Completed { .. } => "completed".to_string(),
                crate::diagnostics::Outcome::Unstable { step, reason, .. } => {
                    format!("unstable at {step}: {reason}")
                }
            };
            writeln!(
                f,
                "| {} | {:.5} | {} | {} | {} | {} | {} | {:.2} | {:.3e} | {:.3e} | {:.1} | {:.0} | {} | {} | {:.0} | {} |",
                r.size,
                r.dx,
                b.method,
                b.threads,
                b.fluid,
                b.particles - b.fluid,
                b.steps,
                b.seconds,
                b.particle_steps_per_s,
                b.pairs_per_s,
                b.mean_neighbours,
                r.ns_per_particle_step(),
                ratio.map_or("–".into(), |x| format!("{x:.2}")),
                speedup.map_or("–".into(), |x| format!("{x:.2}")),
                b.heap_bytes_per_particle,
                outcome
            )?;
        }
        writeln!(f)?;
        writeln!(
            f,
            "Time per fluid particle-step by pass (ns; on 2 threads, with the pass's own 2-thread speedup):"
        )?;
        writeln!(f)?;
        let names: Vec<&str> = PassTimes::default().entries().iter().map(|e| e.0).collect();
        writeln!(
            f,
            "| size | method | threads | {} | total |",
            names.join(" | ")
        )?;
        writeln!(f, "|---|---|---|{}---|", "---|".repeat(names.len()))?;
        let per_step = |r: &ScalingRow, d: std::time::Duration| {
            d.as_secs_f64() * 1e9 / (r.row.fluid as f64 * r.row.steps.max(1) as f64)
        };
        for r in &self.rows {
            let one = self.one_thread(r).filter(|_| r.row.threads > 1);
            let cell = |mine: std::time::Duration, theirs: Option<std::time::Duration>| {
                let ns = per_step(r, mine);
                match (one, theirs) {
                    // A pass that does not run (shapes for SPH) shows no speedup.
                    (Some(o), Some(t)) if ns >= 0.05 => {
                        format!("{ns:.1} (×{:.2})", per_step(o, t) / ns)
                    }
                    _ => format!("{ns:.1}"),
                }
            };
            let theirs = one.map(|o| o.row.times.entries());
            let cells: Vec<String> = r
                .row
                .times
                .entries()
                .iter()
                .enumerate()
                .map(|(k, e)| cell(e.1, theirs.map(|t| t[k].1)))
                .collect();
            writeln!(
                f,
                "| {} | {} | {} | {} | {} |",
                r.size,
                r.row.method,
                r.row.threads,
                cells.join(" | "),
                cell(r.row.times.total(), one.map(|o| o.row.times.total()))
            )?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_spacing_and_steps_follow_the_size() {
        let c = ScalingConfig::default();
        // 2/Δx² fluid particles in the column: 2 000 → Δx ≈ 0.0316.
        assert!((ScalingConfig::dx(2_000) - 0.031_622_776_601_683_79).abs() < 1e-15);
        assert_eq!(c.steps(2_000), 3000);
        assert_eq!(c.steps(50_000), 200);
        assert_eq!(c.steps(500_000), 20);
        assert_eq!(c.steps(100_000_000), 10);
    }

    #[test]
    fn a_small_scaling_run_reports_every_size_method_and_thread_count() {
        let c = ScalingConfig {
            sizes: vec![200, 800],
            work: 4e3,
            min_steps: 3,
            max_steps: 20,
            threads: vec![1, 2],
            ..ScalingConfig::default()
        };
        let t = run_scaling_bench(&c);
        assert_eq!(t.rows.len(), 2 * 2 * 2);
        for r in &t.rows {
            assert_eq!(r.row.steps, c.steps(r.size), "{r:?}");
            // The lattice meets the size to within its rounding at the column's edges.
            let n = r.row.fluid as f64;
            assert!(
                (n / r.size as f64 - 1.0).abs() < 0.15,
                "{} for {}",
                n,
                r.size
            );
        }
        let text = t.to_string();
        // The rate table, a blank line, the pass table's title, a blank line, its rows.
        assert_eq!(
            text.lines().count(),
            2 + t.rows.len() + 3 + 2 + t.rows.len()
        );
        assert!(
            text.contains("| 200 |") && text.contains("| 800 |"),
            "{text}"
        );
        // Every 2-thread row's passes carry their speedup over the 1-thread row; the
        // 1-thread rows' do not.
        let passes: Vec<&str> = text.lines().skip(2 + t.rows.len() + 5).collect();
        assert_eq!(passes.len(), t.rows.len());
        for l in passes {
            let two = l.split('|').nth(3).map(str::trim) == Some("2");
            assert_eq!(l.contains("(×"), two, "{l}");
        }
    }
}
