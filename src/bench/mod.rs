//! The dam-break throughput benchmark of issue 4: a water column 1 wide × 2 high in a tank
//! 4 wide, `Δx = 0.03` (2 211 fluid particles), support `2Δx`, Tait `c₀ = 62.6 m/s`, fixed
//! `Δt = 1.8e-4`, 3000 steps, SPH, eSPH and ASPH, 1 and 2 threads; and the modern baseline
//! δ⁺-SPH (Sun et al. 2017, `delta_plus_sph` of `studies/methods.toml`: Wendland C2 at `3Δx`,
//! continuity density with Antuono's diffusion, shifting) with eSPH on the same terms, whose
//! passes share the pair-kernel cache (the issue-4 rows share no kernel).
//!
//! Reported per run: fluid particle-steps per second of wall time (and per CPU-second: on a
//! shared machine wall time includes waiting for a core), pair evaluations per second (one pair =
//! one entry of a fluid particle's neighbour list in one step; the density and force passes
//! both visit it), mean neighbours per fluid particle, solver heap bytes per particle (all
//! particles, walls included) and the process's peak resident set per particle (`VmHWM`,
//! process-wide, so it includes earlier runs and the binary), the eSPH a-distribution, and
//! the time per pass.
//!
//! With support `2Δx`, an eSPH gain of 150 or more drives `a` to the cap 1.8 within ~1300–1900
//! steps, where the short axis `b·h = 1.1Δx` is narrower than the lattice and the summation
//! density over-counts (the lattice bias of `shared/design/esph-method.md`): compression
//! passes 20 % and the run ends as unstable. The default gain keeps the run complete.
//!
//! The same scene at several sizes (`esph bench --sizes`) is [`scaling`].
//!
//! Entry points: [`BenchConfig`], [`run_dam_break_bench`], [`BenchTable`] (prints as
//! markdown), [`BenchMethod`] (each row's method and scene), [`bench_scene`],
//! [`bench_method`], [`bench_asph`], [`bench_delta_plus`].

pub mod scaling;

use crate::diagnostics::Outcome;
use crate::kernel::KernelKind;
use crate::method::{
    AsphTerms, Eos, EsphTerms, Method, PassTimes, Pressure, PressureForm, RunConfig, Simulation,
    SoundSpeed, SphTerms, StepControl, Viscosity, WallCondition,
};
use crate::scene::{Scene, dam_break};
use crate::smoothing::Stretch;
use std::fmt;
use std::time::Instant;

/// What to run.
#[derive(Clone, Debug, PartialEq)]
pub struct BenchConfig {
    /// Lattice spacing (0.03).
    pub dx: f64,
    /// Steps per run (3000).
    pub steps: u64,
    /// Thread counts (1 and 2).
    pub threads: Vec<usize>,
    /// eSPH gain (100: `a` grows to ≈ 1.25 in the fast part of the flow; at 150 or more `a`
    /// reaches the cap 1.8 and the run stops on the density bound, see the module doc).
    pub gain: f64,
    /// eSPH cap (1.8).
    pub a_max: f64,
    /// Runs per (method, threads); the fastest is reported (on a shared machine the others
    /// mostly measure the neighbours' load). Default 1.
    pub repeat: usize,
    /// Which methods run (all three by default).
    pub methods: Vec<BenchMethod>,
}

/// One of the bench's methods (a row of its table).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum BenchMethod {
    /// [`bench_method`] without a stretch.
    Sph,
    /// [`bench_method`] with the configured gain and cap.
    Esph,
    /// [`bench_asph`] at the configured cap.
    Asph,
    /// [`bench_delta_plus`] without a stretch, support `3Δx`.
    #[value(name = "delta_plus_sph")]
    DeltaPlusSph,
    /// [`bench_delta_plus`] with the configured gain and cap, support `3Δx`.
    #[value(name = "esph_delta_plus")]
    EsphDeltaPlus,
}

impl BenchMethod {
    /// All of them, in the table's order.
    pub const ALL: [BenchMethod; 5] = [
        BenchMethod::Sph,
        BenchMethod::Esph,
        BenchMethod::Asph,
        BenchMethod::DeltaPlusSph,
        BenchMethod::EsphDeltaPlus,
    ];

    /// The row's label (the `studies/methods.toml` id where the row is one of its entries).
    pub fn label(self) -> &'static str {
        match self {
            BenchMethod::Sph => "sph",
            BenchMethod::Esph => "esph",
            BenchMethod::Asph => "asph",
            BenchMethod::DeltaPlusSph => "delta_plus_sph",
            BenchMethod::EsphDeltaPlus => "esph_delta_plus",
        }
    }

    /// The method spec under `config`.
    pub fn method(self, config: &BenchConfig) -> Method {
        let stretch = Stretch {
            gain: config.gain,
            a_max: config.a_max,
        };
        match self {
            BenchMethod::Sph => bench_method(None),
            BenchMethod::Esph => bench_method(Some(stretch)),
            BenchMethod::Asph => bench_asph(config.a_max),
            BenchMethod::DeltaPlusSph => bench_delta_plus(None),
            BenchMethod::EsphDeltaPlus => bench_delta_plus(Some(stretch)),
        }
    }

    /// The kernel support in lattice spacings: `2Δx` for the issue-4 rows, `3Δx` for the
    /// Wendland C2 rows (what their `studies/methods.toml` entries use).
    pub fn support_over_dx(self) -> f64 {
        match self {
            BenchMethod::Sph | BenchMethod::Esph | BenchMethod::Asph => 2.0,
            BenchMethod::DeltaPlusSph | BenchMethod::EsphDeltaPlus => 3.0,
        }
    }

    /// The dam-break scene at `config`'s spacing with this row's support, its walls as thick
    /// as `config`'s cap lets a kernel reach.
    pub fn scene(self, config: &BenchConfig) -> Scene<2> {
        bench_scene_with_support(config.dx, self.support_over_dx(), config.a_max)
    }
}

impl Default for BenchConfig {
    fn default() -> Self {
        Self {
            dx: 0.03,
            steps: 3000,
            threads: vec![1, 2],
            gain: 100.0,
            a_max: 1.8,
            repeat: 1,
            methods: BenchMethod::ALL.to_vec(),
        }
    }
}

/// The dam-break scene at spacing `dx` (support `2Δx`, 4 wall layers: eSPH kernels reach
/// `a_max·h = 3.6Δx`, `ρ₀ = 1000`).
pub fn bench_scene(dx: f64) -> Scene<2> {
    bench_scene_with_support(dx, 2.0, 1.8)
}

/// [`bench_scene`] with support `support_over_dx·Δx` and `⌈a_max·support_over_dx⌉` wall
/// layers (what a kernel stretched to the cap `a_max` reaches: 4 at `2Δx` and 6 at `3Δx` for
/// the default 1.8).
pub fn bench_scene_with_support(dx: f64, support_over_dx: f64, a_max: f64) -> Scene<2> {
    let layers = (a_max.max(1.0) * support_over_dx - 1e-9).ceil() as usize;
    let h = support_over_dx * dx;
    dam_break::<2>(1.0, 2.0, 4.0, 3.0, dx, h, layers, 1000.0, 9.81)
}

/// The bench's SPH terms: poly6 summation density, Tait `c₀ = 62.6`, momentum-conserving
/// pressure with the spiky gradient, Monaghan artificial viscosity `α = 0.1`.
pub fn bench_terms() -> SphTerms {
    SphTerms {
        eos: Eos::Tait {
            sound: SoundSpeed::Given { c0: 62.6 },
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

/// SPH, or eSPH with `gain` and `a_max` (average rule, metric viscosity).
pub fn bench_method(esph: Option<Stretch>) -> Method {
    match esph {
        None => Method::Sph(bench_terms()),
        Some(s) => Method::Esph(EsphTerms::from_sph(bench_terms(), s)),
    }
}

/// ASPH with the bench's terms, cap `a_max`, the default relaxation 0.2 and the average
/// rule: the rival anisotropy's cost beside eSPH's.
pub fn bench_asph(a_max: f64) -> Method {
    Method::Asph(AsphTerms::from_sph(
        bench_terms(),
        a_max,
        0.2,
        crate::smoothing::PairRule::Average,
    ))
}

/// δ⁺-SPH as `studies/methods.toml` defines `delta_plus_sph` (Sun et al. 2017: Wendland C2,
/// continuity density with Antuono 2010's diffusion δ = 0.1, Sun 2017 shifting, Tait with the
/// bench's `c₀ = 62.6`, Monaghan artificial viscosity `α = 0.1`), stepping at the bench's fixed
/// `Δt` instead of the entry's adaptive rule; with a stretch, eSPH on the same terms
/// (average rule, metric viscosity, as `esph_delta_plus`). Run it on a scene with support `3Δx`
/// ([`BenchMethod::scene`]).
pub fn bench_delta_plus(esph: Option<Stretch>) -> Method {
    const DELTA_PLUS_SPH: &str = r#"
method = "sph"
density = { kind = "continuity", kernel = "wendland_c2" }
eos = { kind = "tait", clamp_negative = true, sound = { c0 = 62.6 } }
pressure = { form = "monaghan1992", kernel = "wendland_c2" }
viscosity = { kind = "monaghan1992", alpha = 0.1 }
density_diffusion = { kind = "antuono2010", delta = 0.1 }
shifting = { kind = "sun2017" }
"#;
    let Method::Sph(terms) = toml::from_str(DELTA_PLUS_SPH).expect("the δ⁺-SPH spec parses")
    else {
        unreachable!("the spec says method = \"sph\"")
    };
    match esph {
        None => Method::Sph(terms),
        Some(s) => Method::Esph(EsphTerms::from_sph(terms, s)),
    }
}

/// The bench's run parameters: fixed `Δt = 1.8e-4`, free-slip walls, symplectic Euler.
pub fn bench_config() -> RunConfig {
    bench_config_at(REFERENCE_DX)
}

/// The spacing of the reference scene (2 211 fluid particles).
pub const REFERENCE_DX: f64 = 0.03;

/// [`bench_config`] at spacing `dx`: `Δt = 1.8e-4·dx/0.03`, the same acoustic CFL number
/// `c₀Δt/h = 0.094` at every size (exactly `1.8e-4` at `dx = 0.03`).
pub fn bench_config_at(dx: f64) -> RunConfig {
    RunConfig {
        step: StepControl::Fixed {
            dt: 1.8e-4 * (dx / REFERENCE_DX),
        },
        wall: WallCondition::FreeSlip,
        ..RunConfig::default()
    }
}

/// One measured run.
#[derive(Clone, Debug)]
pub struct BenchRow {
    /// [`BenchMethod::label`].
    pub method: &'static str,
    /// Rayon threads.
    pub threads: usize,
    /// Fluid particles.
    pub fluid: usize,
    /// All particles (fluid and wall).
    pub particles: usize,
    /// Steps completed.
    pub steps: u64,
    /// Wall-clock seconds.
    pub seconds: f64,
    /// Process CPU seconds over the run (all threads), if the platform reports it.
    pub cpu_seconds: Option<f64>,
    /// Fluid particle-steps per second.
    pub particle_steps_per_s: f64,
    /// Pair evaluations per second.
    pub pairs_per_s: f64,
    /// Mean neighbours per fluid particle.
    pub mean_neighbours: f64,
    /// Solver heap bytes per particle.
    pub heap_bytes_per_particle: f64,
    /// Process peak RSS per particle (bytes), if the platform reports it.
    pub peak_rss_per_particle: Option<f64>,
    /// Mean of `a` over the run's steps.
    pub a_mean: f64,
    /// Largest `a` seen.
    pub a_max: f64,
    /// Mean fraction at the cap.
    pub a_clamped: f64,
    /// Verlet candidate rebuilds (full cell-grid searches).
    pub rebuilds: u64,
    /// Time per pass.
    pub times: PassTimes,
    /// How the run ended.
    pub outcome: Outcome,
}

/// All runs of a bench.
#[derive(Clone, Debug, Default)]
pub struct BenchTable {
    /// One row per (method, threads).
    pub rows: Vec<BenchRow>,
}

/// The process's peak resident set in bytes (Linux `VmHWM`).
pub fn peak_rss_bytes() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024.0)
}

/// CPU seconds used by the process so far (user + system, Linux `/proc/self/stat`, 10 ms
/// resolution). On a shared machine wall time includes waiting for a core; CPU time does not.
pub fn process_cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    // Fields after the parenthesised command name; utime and stime are fields 14 and 15.
    let rest = &stat[stat.rfind(')')? + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks: f64 = f.get(11)?.parse::<f64>().ok()? + f.get(12)?.parse::<f64>().ok()?;
    Some(ticks / 100.0)
}

/// A rayon pool of `threads` workers for one bench run (the criterion benches use it too).
pub fn bench_pool(threads: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("rayon pool")
}

/// Runs one (method, threads) case.
pub fn run_case(row: BenchMethod, threads: usize, config: &BenchConfig) -> BenchRow {
    let method = row.method(config);
    bench_pool(threads).install(|| {
        let scene = row.scene(config);
        let mut sim =
            Simulation::new(method, scene, bench_config_at(config.dx)).expect("bench solver");
        let fluid = sim.particles().n_fluid();
        let particles = sim.particles().n_sources();
        let (mut pairs, mut a_sum, mut a_max, mut clamped, mut rebuilds) =
            (0u64, 0.0, 1.0f64, 0.0, 0u64);
        let cpu0 = process_cpu_seconds();
        let start = Instant::now();
        let outcome = sim.run(f64::INFINITY, config.steps, |_, d| {
            pairs += d.pairs;
            rebuilds += d.neighbour_rebuilds;
            a_sum += d.a_mean;
            a_max = a_max.max(d.a_max);
            clamped += d.a_clamped_fraction;
        });
        let seconds = start.elapsed().as_secs_f64();
        let cpu_seconds = process_cpu_seconds().zip(cpu0).map(|(b, a)| b - a);
        let steps = match outcome {
            Outcome::Completed { steps, .. } => steps,
            Outcome::Unstable { step, .. } => step,
        };
        let n = steps.max(1) as f64;
        BenchRow {
            method: row.label(),
            threads,
            fluid,
            particles,
            steps,
            seconds,
            cpu_seconds,
            particle_steps_per_s: fluid as f64 * steps as f64 / seconds,
            pairs_per_s: pairs as f64 / seconds,
            mean_neighbours: pairs as f64 / (n * fluid as f64),
            heap_bytes_per_particle: sim.heap_bytes() as f64 / particles as f64,
            peak_rss_per_particle: peak_rss_bytes().map(|b| b / particles as f64),
            a_mean: a_sum / n,
            a_max,
            a_clamped: clamped / n,
            rebuilds,
            times: *sim.times(),
            outcome,
        }
    })
}

/// Runs the bench scene (untimed) for `config.steps` steps writing `frames` VTK snapshots
/// to `<dir>/<method>.pvd`; returns the `.pvd` paths and outcomes.
pub fn write_dam_break_snapshots(
    config: &BenchConfig,
    frames: u64,
    dir: &std::path::Path,
) -> std::io::Result<Vec<(std::path::PathBuf, Outcome)>> {
    let mut written = Vec::new();
    for row in [BenchMethod::Sph, BenchMethod::Esph] {
        let mut sim = Simulation::new(
            row.method(config),
            row.scene(config),
            bench_config_at(config.dx),
        )
        .map_err(std::io::Error::other)?;
        let mut writer = crate::vtk::SnapshotWriter::new(dir, row.label())?;
        writer.write(0.0, sim.particles())?;
        let every = (config.steps / frames.max(1)).max(1);
        let mut error = None;
        let outcome = sim.run(f64::INFINITY, config.steps, |p, d| {
            if d.step.is_multiple_of(every)
                && error.is_none()
                && let Err(e) = writer.write(d.t, p)
            {
                error = Some(e);
            }
        });
        if let Some(e) = error {
            return Err(e);
        }
        written.push((writer.pvd_path(), outcome));
    }
    Ok(written)
}

/// Runs the configured methods (all of [`BenchMethod::ALL`] by default) at every thread count
/// (the fastest of `repeat` runs each, [`fastest_in_rounds`]), in the table's order.
pub fn run_dam_break_bench(config: &BenchConfig) -> BenchTable {
    let chosen = BenchMethod::ALL
        .into_iter()
        .filter(|m| config.methods.contains(m));
    let cases = at_every_thread_count(chosen, &config.threads);
    BenchTable {
        rows: fastest_in_rounds(
            &cases,
            config.repeat,
            |(m, t)| run_case(m, t, config),
            |r| r.seconds,
        ),
    }
}

/// Every (method, thread count) pair, methods outermost: the tables' row order.
pub fn at_every_thread_count(
    methods: impl IntoIterator<Item = BenchMethod>,
    threads: &[usize],
) -> Vec<(BenchMethod, usize)> {
    methods
        .into_iter()
        .flat_map(|m| threads.iter().map(move |&t| (m, t)))
        .collect()
}

/// The fastest of `repeat` runs of each of `cases`, in their order. The runs go in rounds,
/// each round running every case once, so that a slow spell of a shared host (10–30 %
/// between minutes, and for minutes at a time) falls on all the cases alike rather than on
/// the repeats of one: the ratios between rows (eSPH against SPH, 2 threads against 1) are
/// what the tables are read for. Repeating one case back to back gave 2-thread "speedups"
/// of 2.1–2.3 on 2 cores.
pub fn fastest_in_rounds<C: Copy, R>(
    cases: &[C],
    repeat: usize,
    mut run: impl FnMut(C) -> R,
    seconds: impl Fn(&R) -> f64,
) -> Vec<R> {
    let mut best: Vec<Option<R>> = cases.iter().map(|_| None).collect();
    for _ in 0..repeat.max(1) {
        for (slot, &case) in best.iter_mut().zip(cases) {
            let row = run(case);
            if slot.as_ref().is_none_or(|b| seconds(&row) < seconds(b)) {
                *slot = Some(row);
            }
        }
    }
    best.into_iter()
        .map(|b| b.expect("at least one round"))
        .collect()
}

impl fmt::Display for BenchTable {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "| method | threads | fluid | steps | wall s | CPU s | fluid particle-steps/s | per CPU-s | pairs/s | neighbours | heap B/particle | peak RSS B/particle | a mean | a max | at cap | rebuilds | outcome |"
        )?;
        writeln!(f, "{}|", "|---".repeat(17))?;
        for r in &self.rows {
            let outcome = match &r.outcome {
                Outcome::Completed { .. } => "completed".to_string(),
                Outcome::Unstable { step, reason, .. } => format!("unstable at {step}: {reason}"),
            };
            writeln!(
                f,
                "| {} | {} | {} | {} | {:.3} | {} | {:.3e} | {} | {:.3e} | {:.1} | {:.0} | {} | {:.3} | {:.3} | {:.3} | {} | {} |",
                r.method,
                r.threads,
                r.fluid,
                r.steps,
                r.seconds,
                r.cpu_seconds.map_or("n/a".into(), |c| format!("{c:.2}")),
                r.particle_steps_per_s,
                r.cpu_seconds.map_or("n/a".into(), |c| format!(
                    "{:.3e}",
                    r.fluid as f64 * r.steps as f64 / c
                )),
                r.pairs_per_s,
                r.mean_neighbours,
                r.heap_bytes_per_particle,
                r.peak_rss_per_particle
                    .map_or("n/a".into(), |b| format!("{b:.0}")),
                r.a_mean,
                r.a_max,
                r.a_clamped,
                r.rebuilds,
                outcome
            )?;
        }
        writeln!(f)?;
        writeln!(f, "Time per step by pass (µs):")?;
        writeln!(f)?;
        let names: Vec<&str> = PassTimes::default().entries().iter().map(|e| e.0).collect();
        writeln!(f, "| method | threads | {} | total |", names.join(" | "))?;
        writeln!(f, "|---|---|{}---|", "---|".repeat(names.len()))?;
        for r in &self.rows {
            let n = r.steps.max(1) as f64;
            let cells: Vec<String> = r
                .times
                .entries()
                .iter()
                .map(|e| format!("{:.1}", e.1.as_secs_f64() * 1e6 / n))
                .collect();
            writeln!(
                f,
                "| {} | {} | {} | {:.1} |",
                r.method,
                r.threads,
                cells.join(" | "),
                r.times.total().as_secs_f64() * 1e6 / n
            )?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::fastest_in_rounds;

    #[test]
    fn rounds_run_every_case_once_each_and_keep_the_fastest() {
        // Case `c` in round `k` takes `times[k][c]` seconds; the log records the order.
        let times = [[3.0, 5.0, 4.0], [2.0, 6.0, 4.5], [2.5, 1.0, 4.0]];
        let mut log = Vec::new();
        let mut round = 0;
        let best = fastest_in_rounds(
            &[0usize, 1, 2],
            3,
            |c| {
                log.push(c);
                let row = (c, times[round][c], round);
                if c == 2 {
                    round += 1;
                }
                row
            },
            |r| r.1,
        );
        assert_eq!(log, [0, 1, 2, 0, 1, 2, 0, 1, 2]);
        // Case 2 ties between rounds 0 and 2: the earlier run is kept.
        assert_eq!(best, [(0, 2.0, 1), (1, 1.0, 2), (2, 4.0, 0)]);
        // `repeat = 0` still runs one round.
        assert_eq!(
            fastest_in_rounds(&[7], 0, |c| (c, 1.0), |r| r.1),
            [(7, 1.0)]
        );
    }
}
