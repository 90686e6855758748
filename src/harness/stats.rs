//! The standard diagnostics of a flow run: what every flow study records about its cases,
//! accumulated from the solver's per-step [`StepDiagnostics`].
//!
//! | metric | meaning |
//! | --- | --- |
//! | `steps`, `fluid_particles`, `particle_steps`, `pair_evaluations`, `neighbour_rebuilds` | cost: steps taken, fluid particles, their product, neighbour pairs of fluid particles evaluated, Verlet candidate rebuilds (full cell-grid searches) |
//! | `dt_mean` | mean step |
//! | `a_mean`, `a_clamped_fraction` | time means over steps of the mean `a` and of the fraction of particles at the cap `a_max` (eSPH; 1 and 0 for SPH) |
//! | `a_mean_max`, `a_max`, `a_clamped_max` | the largest mean `a`, the largest `a` and the largest clamped fraction over the run |
//! | `compression_max`, `compression_mean_max` | the largest compression `(ρ/ρ₀ − 1)⁺` of any particle, and the largest over time of its particle mean (the bulk) |
//! | `density_error_max` | the largest `|ρ/ρ₀ − 1|` (includes the summation-density deficit at a free surface) |
//!
//! Time means divide by `max(steps, 1)`; maxima start from the quantity's value at rest
//! (`a = 1`, compression 0).
//!
//! Entry point: [`RunStats`].

use crate::diagnostics::StepDiagnostics;
use crate::study::CaseOutput;

/// Accumulated per-step diagnostics of one run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RunStats {
    /// Steps taken.
    pub steps: u64,
    /// Neighbour pairs evaluated.
    pub pairs: u64,
    /// Verlet candidate rebuilds (full cell-grid searches).
    pub rebuilds: u64,
    /// `Σ Δt`.
    pub dt_sum: f64,
    /// `Σ mean a`.
    pub a_mean_sum: f64,
    /// Largest mean `a`.
    pub a_mean_max: f64,
    /// Largest `a`.
    pub a_max: f64,
    /// `Σ` fraction at the cap.
    pub clamped_sum: f64,
    /// Largest fraction at the cap.
    pub clamped_max: f64,
    /// Largest compression.
    pub compression_max: f64,
    /// `Σ` mean compression.
    pub compression_mean_sum: f64,
    /// Largest mean compression.
    pub compression_mean_max: f64,
    /// Largest `|ρ/ρ₀ − 1|`.
    pub density_error_max: f64,
    /// `Σ` mean `|ρ/ρ₀ − 1|`.
    pub density_error_mean_sum: f64,
}

impl Default for RunStats {
    fn default() -> Self {
        Self {
            steps: 0,
            pairs: 0,
            rebuilds: 0,
            dt_sum: 0.0,
            a_mean_sum: 0.0,
            a_mean_max: 1.0,
            a_max: 1.0,
            clamped_sum: 0.0,
            clamped_max: 0.0,
            compression_max: 0.0,
            compression_mean_sum: 0.0,
            compression_mean_max: 0.0,
            density_error_max: 0.0,
            density_error_mean_sum: 0.0,
        }
    }
}

impl RunStats {
    /// Adds one step.
    pub fn add(&mut self, d: &StepDiagnostics) {
        self.steps += 1;
        self.pairs += d.pairs;
        self.rebuilds += d.neighbour_rebuilds;
        self.dt_sum += d.dt;
        self.a_mean_sum += d.a_mean;
        self.a_mean_max = self.a_mean_max.max(d.a_mean);
        self.a_max = self.a_max.max(d.a_max);
        self.clamped_sum += d.a_clamped_fraction;
        self.clamped_max = self.clamped_max.max(d.a_clamped_fraction);
        self.compression_max = self.compression_max.max(d.compression_max);
        self.compression_mean_sum += d.compression_mean;
        self.compression_mean_max = self.compression_mean_max.max(d.compression_mean);
        self.density_error_max = self.density_error_max.max(d.density_error_max);
        self.density_error_mean_sum += d.density_error_mean;
    }

    /// `sum` divided by the steps (at least 1): a time mean over steps.
    pub fn mean(&self, sum: f64) -> f64 {
        sum / self.steps.max(1) as f64
    }

    /// Records the metrics of the module doc for a run of `n_fluid` fluid particles.
    pub fn record(&self, n_fluid: usize, out: &mut CaseOutput) {
        out.metric("steps", self.steps as f64);
        out.metric("fluid_particles", n_fluid as f64);
        out.metric("particle_steps", (self.steps * n_fluid as u64) as f64);
        out.metric("pair_evaluations", self.pairs as f64);
        out.metric("neighbour_rebuilds", self.rebuilds as f64);
        out.metric("dt_mean", self.mean(self.dt_sum));
        out.metric("a_mean", self.mean(self.a_mean_sum));
        out.metric("a_mean_max", self.a_mean_max);
        out.metric("a_max", self.a_max);
        out.metric("a_clamped_fraction", self.mean(self.clamped_sum));
        out.metric("a_clamped_max", self.clamped_max);
        out.metric("compression_max", self.compression_max);
        out.metric("compression_mean_max", self.compression_mean_max);
        out.metric("density_error_max", self.density_error_max);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn means_and_maxima() {
        let mut s = RunStats::default();
        let mut d = StepDiagnostics {
            dt: 0.1,
            a_mean: 1.2,
            a_max: 1.5,
            compression_mean: 0.01,
            compression_max: 0.05,
            pairs: 10,
            ..StepDiagnostics::default()
        };
        s.add(&d);
        d.a_mean = 1.0;
        d.a_max = 1.0;
        d.compression_max = 0.02;
        s.add(&d);
        assert_eq!(s.steps, 2);
        assert_eq!(s.pairs, 20);
        assert!((s.mean(s.a_mean_sum) - 1.1).abs() < 1e-15);
        assert_eq!((s.a_mean_max, s.a_max, s.compression_max), (1.2, 1.5, 0.05));
        let mut out = CaseOutput::default();
        s.record(100, &mut out);
        assert_eq!(out.get("particle_steps"), Some(200.0));
        assert_eq!(RunStats::default().mean(0.0), 0.0);
    }
}
