//! Best against best: a pick rule stated in `studies/summary.toml` before anything runs
//! chooses one SPH and one eSPH configuration of a flow study on some seeds, and the claim
//! tests judge that pair on fresh seeds by paired log-ratios with a Holm correction (issue 14,
//! items 4–5).
//!
//! A `[[picks]]` entry lists the candidate configurations of each side (case selectors of one
//! configuration each, without the seed key), the same number on both sides (the same tuning
//! budget), the key that numbers the seeds (`pair_by`: `seed` for a jittered lattice,
//! `replica` for a start-up perturbation, see [`crate::harness::ensemble`]), and two disjoint
//! seed sets, `select` and `judge`. The rule, on the `select` seeds only:
//!
//! 1. an eSPH candidate is eligible when it completed on every `select` seed and its mean
//!    `stretch_metric` (the run's mean a over the fluid, `a_mean`) is at least
//!    `stretch_min`: a configuration that does not stretch is SPH at a higher cost, not eSPH;
//!    the eligible one with the best mean `objective` stands for eSPH;
//! 2. an SPH candidate is eligible when it completed on every `select` seed and its mean
//!    `cost` is at most that of the chosen eSPH (equal or lower cost: a finer SPH is allowed
//!    when it costs no more); the eligible one with the best mean `objective` stands for SPH.
//!
//! [`Pick::paired`] then judges a metric on the `judge` seeds that ran (a profile may run
//! some of them: at least 3, each on both sides or on neither): for each seed r the log-ratio
//! d_r = ln(x_eSPH,r / x_SPH,r), their mean d̄ and standard deviation s over n seeds, the
//! ratio exp(d̄) with its two-sided 95 % Student-t interval exp(d̄ ± t₀.₉₇₅,ₙ₋₁·s/√n), and
//! the one-sided p-values of the claim's side and of the wrong side of the margin, from
//! T = (d̄ − ln target)/(s/√n) with n − 1 degrees of freedom. Pairing by seed removes the
//! variance the two runs of one seed share (the same jittered lattice). [`holm`] adjusts the
//! p-values across every paired test of the summary (Holm 1979, Scand. J. Statist. 6:65): a
//! test is supported when its adjusted claim-side p is below [`ALPHA_ONE_SIDED`] = 0.025 (its
//! Holm-adjusted 95 % interval lies on the claim's side of the margin), not supported when its
//! adjusted wrong-side p is, and inconclusive when neither (the interval straddles the margin).
//!
//! **Two estimators** ([`Estimator`], a test's `estimator` key). The log-ratio above
//! (`geometric_mean`, the default) estimates exp E(ln(x_eSPH/x_SPH)); it is ill-conditioned
//! when the per-seed values approach zero, since one small denominator moves the mean log by
//! as much as the methods differ, and undefined when they change sign. `ratio_of_means` estimates θ = E(x_eSPH)/E(x_SPH) by
//! x̄_eSPH/x̄_SPH with Fieller's interval (Fieller 1954, J. R. Stat. Soc. B 16:175): with
//! D_r(θ) = x_eSPH,r − θ·x_SPH,r, the one-sided p-values at the margin θ₀ are the paired
//! t-test of D_r(θ₀) (n − 1 degrees of freedom; with E(x_SPH) > 0, θ < θ₀ exactly when
//! E(D(θ₀)) < 0), and the interval is the set of θ that test does not reject at 2.5 % on
//! either side: the roots of (x̄_e − θx̄_s)² = t²·(V_ee − 2θV_es + θ²V_ss)/n. It is bounded
//! only when x̄_s is clearly above zero (x̄_s² > t²·V_ss/n); otherwise the test cannot be
//! judged.
//!
//! **The rival anisotropy.** A rule may also list `asph` candidates (as many as `sph`): ASPH
//! (Owen et al. 1998, [`crate::method::asph`]) is chosen by eSPH's rule (step 1), SPH again at
//! a cost no higher than the chosen ASPH's (step 2), and the claim tests judge that second
//! pair by the same paired tests in a Holm family of its own ([`Rival`]): the summary's
//! ASPH column, which says whether a claim holds for anisotropy in general or for the
//! velocity rule only.
//!
//! Entry points: [`PickSpec`], [`Pick::choose`], [`Pick::paired`], [`Paired`], [`Estimator`], [`Rival`],
//! [`holm`], [`blocks`], [`write_csv`].

use super::StudyData;
use crate::report::document::{Block, Cell, Table, Tone};
use crate::report::fmt_sig;
use crate::study::check::{CaseOutcomes, Rule, case_matches};
use serde::Deserialize;
use statrs::distribution::{ContinuousCDF, StudentsT};
use std::path::Path;

/// One-sided level of a supported (or refuted) paired test after Holm's adjustment: the
/// upper (lower) end of a two-sided 95 % interval.
pub const ALPHA_ONE_SIDED: f64 = 0.025;

/// The anisotropic side of a pair: eSPH (the claims' subject) or ASPH (the rival).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Rival {
    /// Ellipsoidal SPH, the `esph` candidates.
    Esph,
    /// ASPH, the `asph` candidates.
    Asph,
}

impl Rival {
    /// `eSPH` or `ASPH`.
    pub fn label(self) -> &'static str {
        match self {
            Rival::Esph => "eSPH",
            Rival::Asph => "ASPH",
        }
    }

    /// The candidates' side name: `esph` or `asph`.
    pub fn side(self) -> &'static str {
        match self {
            Rival::Esph => "esph",
            Rival::Asph => "asph",
        }
    }
}

/// How a paired test turns the judge seeds' pairs into one ratio with its interval.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Estimator {
    /// exp(mean of ln(x_eSPH,r / x_SPH,r)) with the Student-t interval of the log-ratios.
    #[default]
    GeometricMean,
    /// mean x_eSPH / mean x_SPH with Fieller's interval: for metrics whose per-seed values
    /// approach zero or change sign, where a log-ratio is ill-conditioned or undefined (the
    /// SPH mean must still be clearly above zero).
    RatioOfMeans,
}

impl Estimator {
    /// How a note names it.
    pub fn describe(self) -> &'static str {
        match self {
            Estimator::GeometricMean => "geometric mean of the per-seed ratios",
            Estimator::RatioOfMeans => "ratio of the seed means, Fieller's interval",
        }
    }
}

/// Which way the objective is better.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Better {
    /// Smaller is better (an error).
    Lower,
    /// Larger is better.
    Higher,
}

/// One `[[picks]]` entry of `studies/summary.toml`.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PickSpec {
    /// Id the claim tests name (`pick = "…"`).
    pub id: String,
    /// The flow study whose cases are the candidates.
    pub study: String,
    /// The metric the rule ranks by.
    pub objective: String,
    /// Which way `objective` is better.
    pub better: Better,
    /// The cost metric (`pair_evaluations`, `wall_s`): SPH may cost no more than eSPH.
    pub cost: String,
    /// The metric that says how much a configuration stretches.
    #[serde(default = "a_mean")]
    pub stretch_metric: String,
    /// The smallest mean `stretch_metric` of an eligible eSPH configuration.
    pub stretch_min: f64,
    /// The case key that numbers the seeds.
    pub pair_by: String,
    /// Seeds the rule chooses on.
    pub select: Vec<u64>,
    /// Fresh seeds the claims are judged on (those of them the profile ran).
    pub judge: Vec<u64>,
    /// SPH candidates: one case selector per configuration, without `pair_by`.
    pub sph: Vec<String>,
    /// eSPH candidates, as many as `sph`.
    pub esph: Vec<String>,
    /// ASPH candidates (none, or as many as `sph`): the rival judged by the same tests.
    #[serde(default)]
    pub asph: Vec<String>,
    /// Why these candidates and this rule.
    pub why: String,
}

fn a_mean() -> String {
    "a_mean".into()
}

impl PickSpec {
    /// Consistency of the entry: `(key, message)` on error.
    pub fn validate(&self) -> Result<(), (String, String)> {
        let e = |k: &str, m: String| Err((k.to_string(), m));
        if self.id.trim().is_empty() {
            return e("id", "must not be empty".into());
        }
        if self.sph.is_empty() || self.sph.len() != self.esph.len() {
            return e(
                "esph",
                format!(
                    "each side needs the same number (≥ 1) of candidates, the same tuning \
                     budget: {} SPH, {} eSPH",
                    self.sph.len(),
                    self.esph.len()
                ),
            );
        }
        if !self.asph.is_empty() && self.asph.len() != self.sph.len() {
            return e(
                "asph",
                format!(
                    "ASPH needs as many candidates as SPH, the same tuning budget: {} SPH, {} \
                     ASPH",
                    self.sph.len(),
                    self.asph.len()
                ),
            );
        }
        if self.select.is_empty() {
            return e("select", "needs at least one seed to choose on".into());
        }
        if self.judge.len() < 3 {
            return e(
                "judge",
                format!(
                    "needs at least 3 fresh seeds for an interval ({} given)",
                    self.judge.len()
                ),
            );
        }
        if let Some(s) = self.judge.iter().find(|s| self.select.contains(s)) {
            return e(
                "judge",
                format!("seed {s} is also in `select`: judge on fresh seeds only"),
            );
        }
        let key = format!("{}=", self.pair_by);
        if self.pair_by.trim().is_empty() {
            return e("pair_by", "must name the case key of the seeds".into());
        }
        for (side, list) in [
            ("sph", &self.sph),
            ("esph", &self.esph),
            ("asph", &self.asph),
        ] {
            if let Some(c) = list
                .iter()
                .find(|c| c.split(';').any(|kv| kv.trim().starts_with(&key)))
            {
                return e(
                    side,
                    format!(
                        "`{c}` names `{}`: the rule adds the seed itself",
                        self.pair_by
                    ),
                );
            }
        }
        if !self.stretch_min.is_finite() {
            return e("stretch_min", "must be finite".into());
        }
        if self.why.trim().is_empty() {
            return e("why", "must say why these candidates and this rule".into());
        }
        Ok(())
    }
}

/// A candidate's numbers on the `select` seeds.
#[derive(Clone, Debug, PartialEq)]
pub struct Candidate {
    /// `sph`, `esph` or `asph`.
    pub side: &'static str,
    /// Its case selector.
    pub selector: String,
    /// Mean objective over the seeds it completed.
    pub objective: f64,
    /// Mean cost.
    pub cost: f64,
    /// Mean stretch metric.
    pub stretch: f64,
    /// Mean of the runs' largest a (`a_max`; NaN where a study does not report it).
    pub a_max: f64,
    /// Why it is not eligible (`None`: eligible).
    pub excluded: Option<String>,
}

/// The outcome of a pick rule.
#[derive(Clone, Debug, PartialEq)]
pub struct Pick {
    /// The rule.
    pub spec: PickSpec,
    /// Every candidate, SPH first, in spec order.
    pub candidates: Vec<Candidate>,
    /// The chosen SPH and eSPH candidates (indices into `candidates`), or why none.
    pub chosen: Result<(usize, usize), String>,
    /// The chosen SPH and ASPH candidates, or why none (`None`: the rule lists no ASPH).
    pub chosen_asph: Option<Result<(usize, usize), String>>,
}

/// A paired judgement of one metric on the `judge` seeds.
#[derive(Clone, Debug, PartialEq)]
pub struct Paired {
    /// How `ratio` and its interval were estimated.
    pub estimator: Estimator,
    /// Number of seeds.
    pub n: usize,
    /// The ratio eSPH/SPH: exp(mean log-ratio), or the ratio of the means.
    pub ratio: f64,
    /// Lower end of its two-sided 95 % interval.
    pub lo: f64,
    /// Upper end.
    pub hi: f64,
    /// One-sided p-value that the ratio is on the claim's side of the margin.
    pub p_claim: f64,
    /// One-sided p-value that it is on the wrong side.
    pub p_wrong: f64,
    /// Every seed's (seed, SPH value, eSPH value).
    pub seeds: Vec<(u64, f64, f64)>,
}

impl Paired {
    /// The seed means of the SPH and the rival side.
    pub fn means(&self) -> (f64, f64) {
        let side = |f: fn(&(u64, f64, f64)) -> f64| self.seeds.iter().map(f).collect::<Vec<_>>();
        (mean(&side(|r| r.1)), mean(&side(|r| r.2)))
    }
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

impl Pick {
    /// Applies the rule to the study's data on the `select` seeds.
    pub fn choose(spec: &PickSpec, d: Option<&StudyData>) -> Self {
        let Some(d) = d else {
            return Self {
                spec: spec.clone(),
                candidates: Vec::new(),
                chosen: Err(format!("study `{}` not run", spec.study)),
                chosen_asph: (!spec.asph.is_empty())
                    .then(|| Err(format!("study `{}` not run", spec.study))),
            };
        };
        let outcomes = outcomes(d);
        let mut candidates = Vec::new();
        for (side, list) in [
            ("sph", &spec.sph),
            ("esph", &spec.esph),
            ("asph", &spec.asph),
        ] {
            for sel in list {
                candidates.push(candidate(spec, d, &outcomes, side, sel));
            }
        }
        let best = |side: &str, cands: &[Candidate], cost_cap: f64| {
            let mut best: Option<usize> = None;
            for (i, c) in cands.iter().enumerate() {
                if c.side != side || c.excluded.is_some() || c.cost > cost_cap {
                    continue;
                }
                let better = best.is_none_or(|b| match spec.better {
                    Better::Lower => c.objective < cands[b].objective,
                    Better::Higher => c.objective > cands[b].objective,
                });
                if better {
                    best = Some(i);
                }
            }
            best
        };
        let pair = |rival: Rival| match best(rival.side(), &candidates, f64::INFINITY) {
            None => Err(format!(
                "no {} candidate completed every select seed with mean `{}` ≥ {}",
                rival.label(),
                spec.stretch_metric,
                spec.stretch_min
            )),
            Some(e) => match best("sph", &candidates, candidates[e].cost) {
                None => Err(format!(
                    "no SPH candidate completed every select seed at a `{}` ≤ {}'s {}",
                    spec.cost,
                    rival.label(),
                    fmt_sig(candidates[e].cost, 4)
                )),
                Some(s) => Ok((s, e)),
            },
        };
        let chosen = pair(Rival::Esph);
        let chosen_asph = (!spec.asph.is_empty()).then(|| pair(Rival::Asph));
        Self {
            spec: spec.clone(),
            candidates,
            chosen,
            chosen_asph,
        }
    }

    /// The chosen indices of `rival`'s pair (`None`: the rule lists no such candidates).
    pub fn chosen_for(&self, rival: Rival) -> Option<Result<(usize, usize), String>> {
        match rival {
            Rival::Esph => Some(self.chosen.clone()),
            Rival::Asph => self.chosen_asph.clone(),
        }
    }

    /// The chosen (SPH, rival) selectors of `rival`'s pair (`None`: no such candidates).
    pub fn pair_for(&self, rival: Rival) -> Option<Result<(&str, &str), String>> {
        self.chosen_for(rival).map(|c| {
            let (s, e) = c?;
            Ok((
                self.candidates[s].selector.as_str(),
                self.candidates[e].selector.as_str(),
            ))
        })
    }

    /// The chosen (SPH, eSPH) selectors.
    pub fn pair(&self) -> Result<(&str, &str), String> {
        let (s, e) = self.chosen.clone()?;
        Ok((&self.candidates[s].selector, &self.candidates[e].selector))
    }

    /// Judges `metric` of the chosen (SPH, eSPH) pair on the `judge` seeds against
    /// `rule target` (`<=` or `>=`) with `estimator`. `Err` says why it cannot (a missing
    /// case, a value ≤ 0 for a log-ratio, an SPH mean not clearly above zero for a ratio of
    /// means, or a case that did not complete, whose description starts with
    /// `did not complete:`).
    pub fn paired(
        &self,
        d: &StudyData,
        metric: &str,
        rule: Rule,
        target: f64,
        estimator: Estimator,
    ) -> Result<Paired, String> {
        self.paired_for(Rival::Esph, d, metric, rule, target, estimator)
    }

    /// [`Self::paired`] for `rival`'s pair (ASPH: rival/SPH ratios).
    pub fn paired_for(
        &self,
        rival: Rival,
        d: &StudyData,
        metric: &str,
        rule: Rule,
        target: f64,
        estimator: Estimator,
    ) -> Result<Paired, String> {
        let (s, e) = match self.pair_for(rival) {
            Some(pair) => pair?,
            None => return Err(format!("the rule lists no {} candidates", rival.label())),
        };
        let outcomes = outcomes(d);
        let mut seeds = Vec::new();
        let mut incomplete = Vec::new();
        for &r in &self.spec.judge {
            let (cs, ce) = (self.seeded(s, r), self.seeded(e, r));
            let has = |sel: &str| d.metrics.iter().any(|m| case_matches(sel, &m.case));
            if !has(&cs) && !has(&ce) {
                continue;
            }
            let mut side = |sel: &str| -> Result<f64, String> {
                let (v, behind) = one(d, &outcomes, metric, sel)?;
                incomplete.extend(behind);
                Ok(v)
            };
            let (vs, ve) = (side(&cs)?, side(&ce)?);
            seeds.push((r, vs, ve));
        }
        if seeds.len() < 3 {
            return Err(format!(
                "{} of the judge seeds ran on both sides; an interval needs 3",
                seeds.len()
            ));
        }
        if !incomplete.is_empty() {
            return Err(format!("did not complete: {}", incomplete.join("; ")));
        }
        let t = StudentsT::new(0.0, 1.0, (seeds.len() - 1) as f64).map_err(|e| e.to_string())?;
        let stats = match estimator {
            Estimator::GeometricMean => {
                if let Some((r, vs, ve)) =
                    seeds.iter().find(|(_, vs, ve)| !(*vs > 0.0 && *ve > 0.0))
                {
                    return Err(format!(
                        "`{metric}` at {}={r} is SPH {} / {} {}: a log-ratio needs positive values",
                        self.spec.pair_by,
                        fmt_sig(*vs, 3),
                        rival.label(),
                        fmt_sig(*ve, 3)
                    ));
                }
                geometric_mean(&seeds, &t, target)
            }
            Estimator::RatioOfMeans => {
                ratio_of_means(&seeds, &t, target).map_err(|e| format!("`{metric}`: {e}"))?
            }
        };
        let (p_claim, p_wrong) = match rule {
            Rule::Le => (stats.below, 1.0 - stats.below),
            Rule::Ge => (1.0 - stats.below, stats.below),
            r => return Err(format!("a paired test takes `<=` or `>=`, not `{r}`")),
        };
        Ok(Paired {
            estimator,
            n: seeds.len(),
            ratio: stats.ratio,
            lo: stats.lo,
            hi: stats.hi,
            p_claim,
            p_wrong,
            seeds,
        })
    }

    fn seeded(&self, selector: &str, seed: u64) -> String {
        format!("{selector};{}={seed}", self.spec.pair_by)
    }
}

/// A ratio, its two-sided 95 % interval, and the one-sided probability that a statistic at
/// the margin lies below the observed one (the claim-side p of a `<=` test).
struct RatioStats {
    ratio: f64,
    lo: f64,
    hi: f64,
    below: f64,
}

/// The t cdf at `z`; with a zero spread (identical seeds) z is ±∞ or NaN: ±∞ maps to 1 and
/// 0, NaN to 0.5.
fn cdf_or_half(t: &StudentsT, z: f64) -> f64 {
    if z.is_nan() { 0.5 } else { t.cdf(z) }
}

/// Mean and sample standard deviation.
fn mean_sd(v: &[f64]) -> (f64, f64) {
    let m = mean(v);
    let var = v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (v.len() - 1) as f64;
    (m, var.sqrt())
}

/// exp(d̄) with exp(d̄ ± t·s/√n), d_r = ln(x_eSPH,r / x_SPH,r) (values checked positive).
fn geometric_mean(seeds: &[(u64, f64, f64)], t: &StudentsT, target: f64) -> RatioStats {
    let logs: Vec<f64> = seeds.iter().map(|(_, vs, ve)| (ve / vs).ln()).collect();
    let (m, sd) = mean_sd(&logs);
    let se = sd / (logs.len() as f64).sqrt();
    let q = t.inverse_cdf(0.975);
    RatioStats {
        ratio: m.exp(),
        lo: (m - q * se).exp(),
        hi: (m + q * se).exp(),
        below: cdf_or_half(t, (m - target.ln()) / se),
    }
}

/// x̄_e/x̄_s with Fieller's interval; the p-value from the paired t-test of
/// D_r = x_e,r − target·x_s,r. `Err` when x̄_s ≤ 0 (a ratio to it says nothing about which
/// side is smaller) or not clearly above zero (the interval would be unbounded).
fn ratio_of_means(
    seeds: &[(u64, f64, f64)],
    t: &StudentsT,
    target: f64,
) -> Result<RatioStats, String> {
    let n = seeds.len() as f64;
    let s: Vec<f64> = seeds.iter().map(|r| r.1).collect();
    let e: Vec<f64> = seeds.iter().map(|r| r.2).collect();
    let (ms, sds) = mean_sd(&s);
    let (me, sde) = mean_sd(&e);
    let cov = s
        .iter()
        .zip(&e)
        .map(|(x, y)| (x - ms) * (y - me))
        .sum::<f64>()
        / (n - 1.0);
    let q = t.inverse_cdf(0.975);
    let q2n = q * q / n;
    // (x̄_e − θx̄_s)² ≤ q²(V_ee − 2θV_es + θ²V_ss)/n  ⇔  aθ² − 2bθ + c ≤ 0.
    let a = ms * ms - q2n * sds * sds;
    let b = me * ms - q2n * cov;
    let c = me * me - q2n * sde * sde;
    if ms.is_nan() || ms <= 0.0 {
        return Err(format!(
            "the SPH mean {} is not above zero: a ratio to it cannot say whether the other \
             side is smaller",
            fmt_sig(ms, 3)
        ));
    }
    if a <= 0.0 {
        return Err(format!(
            "the SPH mean {} is not clearly above zero (its 95 % half-width {}): Fieller's \
             interval of the ratio of means is unbounded",
            fmt_sig(ms, 3),
            fmt_sig(q * sds / n.sqrt(), 3)
        ));
    }
    let root = (b * b - a * c).max(0.0).sqrt();
    let d: Vec<f64> = s.iter().zip(&e).map(|(x, y)| y - target * x).collect();
    let (md, sdd) = mean_sd(&d);
    Ok(RatioStats {
        ratio: me / ms,
        lo: (b - root) / a,
        hi: (b + root) / a,
        below: cdf_or_half(t, md / (sdd / n.sqrt())),
    })
}

fn outcomes(d: &StudyData) -> CaseOutcomes {
    CaseOutcomes::from_metrics(
        &d.metrics,
        crate::studies::find(&d.id).map_or(&[], |s| s.outcome_metrics()),
    )
}

/// The value of `metric` in the one case `sel` selects, with the incomplete cases it rests on.
fn one(
    d: &StudyData,
    outcomes: &CaseOutcomes,
    metric: &str,
    sel: &str,
) -> Result<(f64, Vec<String>), String> {
    let found: Vec<_> = d
        .metrics
        .iter()
        .filter(|m| m.name == metric && case_matches(sel, &m.case))
        .collect();
    match found.as_slice() {
        [m] => Ok((m.value, outcomes.behind(m))),
        [] => Err(format!(
            "no metric `{metric}` in cases `{sel}` of {}/metrics.csv",
            d.id
        )),
        many => Err(format!(
            "`{sel}` selects {} cases of {}: a candidate names one configuration",
            many.len(),
            d.id
        )),
    }
}

fn candidate(
    spec: &PickSpec,
    d: &StudyData,
    outcomes: &CaseOutcomes,
    side: &'static str,
    sel: &str,
) -> Candidate {
    let mut c = Candidate {
        side,
        selector: sel.to_string(),
        objective: f64::NAN,
        cost: f64::NAN,
        stretch: f64::NAN,
        a_max: f64::NAN,
        excluded: None,
    };
    let mut cols: [Vec<f64>; 3] = Default::default();
    let mut incomplete = Vec::new();
    for &r in &spec.select {
        let case = format!("{sel};{}={r}", spec.pair_by);
        for (col, metric) in [&spec.objective, &spec.cost, &spec.stretch_metric]
            .into_iter()
            .enumerate()
        {
            match one(d, outcomes, metric, &case) {
                Ok((v, behind)) => {
                    cols[col].push(v);
                    if col == 0 {
                        incomplete.extend(behind);
                    }
                }
                Err(e) => {
                    c.excluded = Some(e);
                    return c;
                }
            }
        }
    }
    c.objective = mean(&cols[0]);
    c.cost = mean(&cols[1]);
    c.stretch = mean(&cols[2]);
    let a_max: Vec<f64> = spec
        .select
        .iter()
        .filter_map(|r| one(d, outcomes, "a_max", &format!("{sel};{}={r}", spec.pair_by)).ok())
        .map(|(v, _)| v)
        .collect();
    if a_max.len() == spec.select.len() {
        c.a_max = mean(&a_max);
    }
    if !incomplete.is_empty() {
        c.excluded = Some(format!("did not complete: {}", incomplete.join("; ")));
    } else if side != "sph" && (c.stretch.is_nan() || c.stretch < spec.stretch_min) {
        c.excluded = Some(format!(
            "does not stretch: mean `{}` {} < {}",
            spec.stretch_metric,
            fmt_sig(c.stretch, 3),
            spec.stretch_min
        ));
    } else if !c.objective.is_finite() {
        c.excluded = Some(format!("`{}` is {}", spec.objective, c.objective));
    }
    c
}

/// The summary's "Best against best" section: each rule and its candidates.
pub fn blocks(picks: &[Pick]) -> Vec<Block> {
    if picks.is_empty() {
        return Vec::new();
    }
    let mut out = vec![
        Block::Heading(2, "Best against best".into()),
        Block::Paragraph(
            "Each rule below was stated in `studies/summary.toml` before the runs. On its \
             *select* seeds it takes the eSPH candidate with the best mean objective among \
             those that completed every seed and stretch (mean a at least the stated \
             minimum), then the SPH candidate with the best mean objective among those that \
             completed and cost no more than that eSPH; both sides have the same number of \
             candidates. The `paired` claim tests judge the chosen pair on the *judge* seeds, \
             which the choice never saw."
                .into(),
        ),
    ];
    for p in picks {
        let s = &p.spec;
        let seeds = |v: &[u64]| v.iter().map(u64::to_string).collect::<Vec<_>>().join(", ");
        out.push(Block::Heading(
            3,
            format!("`{}` (study `{}`)", s.id, s.study),
        ));
        out.push(Block::Paragraph(format!(
            "Objective `{}` ({} is better), cost `{}`, eSPH eligible at mean `{}` ≥ {}; \
             `{}` = {} to choose, {} to judge. {} **Chosen:** {}",
            s.objective,
            match s.better {
                Better::Lower => "lower",
                Better::Higher => "higher",
            },
            s.cost,
            s.stretch_metric,
            s.stretch_min,
            s.pair_by,
            seeds(&s.select),
            seeds(&s.judge),
            s.why.trim(),
            match p.pair() {
                Ok((a, b)) => format!("SPH `{a}`, eSPH `{b}`."),
                Err(e) => format!("none: {e}."),
            } + &match p.pair_for(Rival::Asph) {
                Some(Ok((a, b))) => format!(" ASPH's pair: SPH `{a}`, ASPH `{b}`."),
                Some(Err(e)) => format!(" ASPH's pair: none: {e}."),
                None => String::new(),
            }
        )));
        let mut t = Table::new(&[
            "side",
            "configuration",
            "objective (mean)",
            "cost (mean)",
            "mean a",
            "largest a",
            "status",
        ]);
        let chosen = p.chosen.clone().ok();
        let chosen_asph = p.chosen_asph.clone().and_then(Result::ok);
        for (i, c) in p.candidates.iter().enumerate() {
            let status = match (&c.excluded, chosen) {
                (Some(why), _) => Cell::toned(why.clone(), Tone::Fail),
                (None, Some((a, b))) if i == a || i == b => Cell::toned("chosen", Tone::Pass),
                (None, _) if chosen_asph.is_some_and(|(a, b)| i == a || i == b) => {
                    Cell::toned("chosen (ASPH's pair)", Tone::Pass)
                }
                (None, _)
                    if c.side == "sph"
                        && chosen.is_some_and(|(_, e)| c.cost > p.candidates[e].cost) =>
                {
                    Cell::toned("costs more than the chosen eSPH", Tone::Open)
                }
                (None, _) => "eligible".into(),
            };
            t.row(vec![
                c.side.into(),
                format!("`{}`", c.selector).into(),
                fmt_sig(c.objective, 4).into(),
                fmt_sig(c.cost, 4).into(),
                fmt_sig(c.stretch, 3).into(),
                fmt_sig(c.a_max, 3).into(),
                status,
            ]);
        }
        out.push(Block::Table(t));
    }
    out
}

/// `picks.csv`: one row per candidate.
pub fn write_csv(path: &Path, picks: &[Pick]) -> Result<(), String> {
    let num = crate::report::fmt_num;
    let mut rows = Vec::new();
    for p in picks {
        let chosen = p.chosen.clone().ok();
        let chosen_asph = p.chosen_asph.clone().and_then(Result::ok);
        for (i, c) in p.candidates.iter().enumerate() {
            let is_chosen = chosen.is_some_and(|(a, b)| i == a || i == b)
                || chosen_asph.is_some_and(|(a, b)| i == a || i == b);
            rows.push(vec![
                p.spec.id.clone(),
                p.spec.study.clone(),
                c.side.to_string(),
                c.selector.clone(),
                num(c.objective),
                num(c.cost),
                num(c.stretch),
                num(c.a_max),
                if is_chosen { "1" } else { "0" }.to_string(),
                c.excluded.clone().unwrap_or_default(),
            ]);
        }
    }
    crate::report::csv_out::write_table(
        path,
        &[
            "pick",
            "study",
            "side",
            "configuration",
            "objective",
            "cost",
            "a_mean",
            "a_max",
            "chosen",
            "excluded",
        ],
        rows,
    )
}

/// Holm's step-down adjustment of p-values (NaN entries are left out of the family and stay
/// NaN): sorted ascending, p̃₍ᵢ₎ = max over j ≤ i of min(1, (m − j + 1)·p₍ⱼ₎).
pub fn holm(p: &[f64]) -> Vec<f64> {
    let mut order: Vec<usize> = (0..p.len()).filter(|&i| !p[i].is_nan()).collect();
    order.sort_by(|&a, &b| p[a].total_cmp(&p[b]).then(a.cmp(&b)));
    let m = order.len();
    let mut out = vec![f64::NAN; p.len()];
    let mut running = 0.0f64;
    for (j, &i) in order.iter().enumerate() {
        running = running.max(((m - j) as f64 * p[i]).min(1.0));
        out[i] = running;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::study::Metric;
    use std::collections::BTreeMap;

    fn spec() -> PickSpec {
        PickSpec {
            id: "p".into(),
            study: "flow".into(),
            objective: "err".into(),
            better: Better::Lower,
            cost: "cost".into(),
            stretch_metric: "a_mean".into(),
            stretch_min: 1.1,
            pair_by: "seed".into(),
            select: vec![1, 2],
            judge: vec![3, 4, 5],
            sph: vec!["m=s1".into(), "m=s2".into()],
            esph: vec!["m=e1".into(), "m=e2".into()],
            asph: Vec::new(),
            why: "w".into(),
        }
    }

    /// Candidates with (err, cost, a_mean) on every seed 1–5, err scaled by `seed_err`.
    fn rows(cands: &[(&str, f64, f64, f64)], seed_err: impl Fn(u64) -> f64) -> StudyData {
        let mut metrics = Vec::new();
        for (m, err, cost, a) in cands {
            for s in 1..=5u64 {
                let case = format!("m={m};seed={s}");
                for (name, value) in [
                    ("err", err * seed_err(s)),
                    ("cost", *cost),
                    ("a_mean", *a),
                    ("completed", 1.0),
                ] {
                    metrics.push(Metric {
                        case: case.clone(),
                        name: name.into(),
                        value,
                    });
                }
            }
        }
        StudyData {
            id: "flow".into(),
            metrics,
            provenance: BTreeMap::new(),
        }
    }

    /// Two candidates per side with a seed noise both sides share: the chosen pair (s1, e1)
    /// has eSPH at exactly 0.8 of SPH on every seed.
    fn proportional_rows() -> StudyData {
        rows(
            &[
                ("s1", 0.10, 10.0, 1.0),
                ("s2", 0.30, 10.0, 1.0),
                ("e1", 0.08, 20.0, 1.4),
                ("e2", 0.30, 20.0, 1.4),
            ],
            |s| 1.0 + 0.5 * (s as f64).sin(),
        )
    }

    /// Multiplies `err` of each listed case by its factor.
    fn scale_err(d: &mut StudyData, factors: &[(&str, f64)]) {
        for m in d.metrics.iter_mut().filter(|m| m.name == "err") {
            if let Some((_, f)) = factors.iter().find(|(c, _)| *c == m.case) {
                m.value *= f;
            }
        }
    }

    #[test]
    fn the_rule_takes_the_best_stretching_esph_and_the_best_sph_that_costs_no_more() {
        // e1 is the most accurate but does not stretch; s2 is the most accurate SPH but
        // costs more than the chosen e2.
        let d = rows(
            &[
                ("s1", 0.20, 10.0, 1.0),
                ("s2", 0.05, 30.0, 1.0),
                ("e1", 0.01, 15.0, 1.05),
                ("e2", 0.10, 20.0, 1.4),
            ],
            |_| 1.0,
        );
        let p = Pick::choose(&spec(), Some(&d));
        assert_eq!(p.pair().unwrap(), ("m=s1", "m=e2"));
        assert!(
            p.candidates[2]
                .excluded
                .as_deref()
                .unwrap()
                .contains("does not stretch")
        );
        let mut cheap = spec();
        cheap.stretch_min = 2.0;
        let p = Pick::choose(&cheap, Some(&d));
        assert!(p.pair().unwrap_err().contains("no eSPH candidate"));
    }

    #[test]
    fn a_candidate_unstable_on_a_select_seed_is_not_eligible() {
        let mut d = rows(
            &[
                ("s1", 0.20, 10.0, 1.0),
                ("s2", 0.10, 10.0, 1.0),
                ("e1", 0.10, 20.0, 1.4),
                ("e2", 0.15, 20.0, 1.4),
            ],
            |_| 1.0,
        );
        for m in &mut d.metrics {
            if m.case == "m=s2;seed=2" && m.name == "completed" {
                m.value = 0.0;
            }
        }
        let p = Pick::choose(&spec(), Some(&d));
        assert_eq!(p.pair().unwrap(), ("m=s1", "m=e1"));
        assert!(
            p.candidates[1]
                .excluded
                .as_deref()
                .unwrap()
                .contains("did not complete")
        );
    }

    #[test]
    fn the_paired_interval_is_the_t_interval_of_the_log_ratios() {
        // Seed noise shared by both sides cancels in the pairing: eSPH is 0.8 of SPH on
        // every judge seed, so the interval is exactly 0.8 and the claim (≤ 0.95) holds
        // with p = 0, however large the shared noise.
        let d = proportional_rows();
        let p = Pick::choose(&spec(), Some(&d));
        let r = p
            .paired(&d, "err", Rule::Le, 0.95, Estimator::GeometricMean)
            .unwrap();
        assert_eq!(r.n, 3);
        assert!((r.ratio - 0.8).abs() < 1e-12 && (r.hi - 0.8).abs() < 1e-12);
        assert!(r.p_claim < 1e-9 && r.p_wrong > 1.0 - 1e-9, "{r:?}");
        // Independent seed noise: d = ln 0.8 + {+0.1, −0.1, 0}: s = 0.1, the half-width is
        // t₀.₉₇₅,₂·0.1/√3 = 4.303·0.0577 = 0.248 in the log.
        let mut d = d;
        scale_err(
            &mut d,
            &[
                ("m=e1;seed=3", 0.1f64.exp()),
                ("m=e1;seed=4", (-0.1f64).exp()),
            ],
        );
        let r = p
            .paired(&d, "err", Rule::Le, 0.95, Estimator::GeometricMean)
            .unwrap();
        let half = 4.302652729911275 * 0.1 / 3f64.sqrt();
        assert!((r.ratio.ln() - 0.8f64.ln()).abs() < 1e-12);
        assert!((r.hi.ln() - (0.8f64.ln() + half)).abs() < 1e-9, "{r:?}");
        assert!(r.p_claim < 0.5 && r.p_claim > 0.0 && (r.p_claim + r.p_wrong - 1.0).abs() < 1e-12);
        // A seed the profile did not run on either side leaves the family; one run on one
        // side only is an error.
        let mut five = p.clone();
        five.spec.judge = vec![3, 4, 5, 6];
        assert_eq!(
            five.paired(&d, "err", Rule::Le, 0.95, Estimator::GeometricMean)
                .unwrap()
                .n,
            3
        );
        let mut one_sided = d.clone();
        one_sided.metrics.retain(|m| m.case != "m=s1;seed=4");
        let err = p
            .paired(&one_sided, "err", Rule::Le, 0.95, Estimator::GeometricMean)
            .unwrap_err();
        assert!(
            err.contains("no metric `err` in cases `m=s1;seed=4`"),
            "{err}"
        );
        five.spec.judge = vec![3, 4, 8, 9];
        let err = five
            .paired(&d, "err", Rule::Le, 0.95, Estimator::GeometricMean)
            .unwrap_err();
        assert!(err.contains("2 of the judge seeds"), "{err}");
        // A judge case that did not complete is reported, not averaged over.
        for m in &mut d.metrics {
            if m.case == "m=e1;seed=5" && m.name == "completed" {
                m.value = 0.0;
            }
        }
        let err = p
            .paired(&d, "err", Rule::Le, 0.95, Estimator::GeometricMean)
            .unwrap_err();
        assert!(err.starts_with("did not complete: m=e1;seed=5"), "{err}");
    }

    #[test]
    fn the_ratio_of_means_interval_is_fiellers() {
        // Proportional seeds: x̄_e/x̄_s is exactly 0.8 and Fieller's set shrinks to it.
        let mut d = proportional_rows();
        let p = Pick::choose(&spec(), Some(&d));
        let ratio = |d: &StudyData| p.paired(d, "err", Rule::Le, 0.95, Estimator::RatioOfMeans);
        let r = ratio(&d).unwrap();
        assert_eq!(r.estimator, Estimator::RatioOfMeans);
        assert!((r.ratio - 0.8).abs() < 1e-12, "{r:?}");
        assert!(
            (r.lo - 0.8).abs() < 1e-6 && (r.hi - 0.8).abs() < 1e-6,
            "{r:?}"
        );
        // Unlike the log-ratio's, this p is not zero: D_r(0.95) = −0.15·x_s,r still carries the
        // denominator's scatter; it is just below 2.5 %, as the interval's end at 0.8 says.
        assert!(r.p_claim < ALPHA_ONE_SIDED, "{r:?}");
        // Independent noise on eSPH: each end of the interval is where the paired t-test of
        // D_r(θ) = x_e,r − θ·x_s,r sits exactly at t₀.₉₇₅,₂ = 4.3027 on its side.
        scale_err(&mut d, &[("m=e1;seed=3", 1.3), ("m=e1;seed=4", 0.8)]);
        let r = ratio(&d).unwrap();
        let t_of = |theta: f64| {
            let dr: Vec<f64> = r.seeds.iter().map(|(_, s, e)| e - theta * s).collect();
            let (m, sd) = mean_sd(&dr);
            m / (sd / 3f64.sqrt())
        };
        let q = 4.302652729911275;
        assert!((t_of(r.lo) - q).abs() < 1e-9, "{}", t_of(r.lo));
        assert!((t_of(r.hi) + q).abs() < 1e-9, "{}", t_of(r.hi));
        let (ms, me) = r.means();
        let sum = |f: fn(&(u64, f64, f64)) -> f64| r.seeds.iter().map(f).sum::<f64>();
        assert!((ms - sum(|x| x.1) / 3.0).abs() < 1e-15 && (me - sum(|x| x.2) / 3.0).abs() < 1e-15);
        assert!((r.ratio - me / ms).abs() < 1e-12);
        // The claim-side p is the same t-test at the margin: below 2.5 % exactly when the
        // whole interval lies below it.
        assert_eq!(r.p_claim < ALPHA_ONE_SIDED, r.hi < 0.95, "{r:?}");
        let r_ge = p
            .paired(&d, "err", Rule::Ge, r.hi, Estimator::RatioOfMeans)
            .unwrap();
        assert!((r_ge.p_wrong - 0.025).abs() < 1e-9, "{r_ge:?}");
        // An SPH mean that does not clear zero leaves the ratio unbounded: no judgement.
        for m in &mut d.metrics {
            if m.name == "err" && m.case.starts_with("m=s1;") {
                m.value = match m.case.as_str() {
                    "m=s1;seed=3" => 0.01,
                    "m=s1;seed=4" => -0.008,
                    _ => 0.0,
                };
            }
        }
        let err = ratio(&d).unwrap_err();
        assert!(err.contains("not clearly above zero"), "{err}");
        for m in &mut d.metrics {
            if m.name == "err" && m.case == "m=s1;seed=5" {
                m.value = -0.01;
            }
        }
        let err = ratio(&d).unwrap_err();
        assert!(err.contains("is not above zero"), "{err}");
    }

    #[test]
    fn holm_multiplies_the_smallest_p_by_the_family_size_and_stays_monotone() {
        let a = holm(&[0.01, 0.04, f64::NAN, 0.03]);
        assert!((a[0] - 0.03).abs() < 1e-15);
        assert!((a[3] - 0.06).abs() < 1e-15);
        assert!((a[1] - 0.06).abs() < 1e-15, "monotone: max(0.06, 0.04)");
        assert!(a[2].is_nan());
        assert_eq!(
            holm(&[0.3, 0.2]),
            vec![0.4, 0.4],
            "step-down stays monotone"
        );
        assert_eq!(holm(&[0.9, 0.8]), vec![1.0, 1.0], "capped at 1");
    }

    #[test]
    fn malformed_picks_are_rejected() {
        let mut s = spec();
        s.esph.pop();
        assert_eq!(s.validate().unwrap_err().0, "esph");
        let mut s = spec();
        s.asph = vec!["m=a1".into()];
        assert_eq!(s.validate().unwrap_err().0, "asph");
        let mut s = spec();
        s.judge = vec![2, 3, 4];
        assert!(s.validate().unwrap_err().1.contains("fresh"));
        let mut s = spec();
        s.judge = vec![3, 4];
        assert_eq!(s.validate().unwrap_err().0, "judge");
        let mut s = spec();
        s.sph[0] = "m=s1;seed=1".into();
        assert_eq!(s.validate().unwrap_err().0, "sph");
        assert!(spec().validate().is_ok());
    }
}
