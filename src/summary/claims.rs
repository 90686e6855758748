//! The claims table: each claim of the seed, the tests that bear on it, and a verdict
//! computed from the studies' metrics.
//!
//! A test selects one metric of one study and either compares eSPH with SPH
//! (`compare = "ratio"`: aggregate over the `esph` cases ÷ aggregate over the `sph` cases) or
//! reads one value (`compare = "value"`: aggregate over `cases`), then applies a
//! [`Rule`] to it. A test is **inconclusive** when its study is not run (or not registered),
//! when its selection is empty, or when its value is NaN; otherwise it passes or fails.
//!
//! A test never passes on a case that did not complete (unstable, or stopped by its
//! wall-clock budget; read from the study's `completed` metrics, see
//! [`crate::study::check::CaseOutcomes`]): when a selected value rests on one, the test
//! fails, or is inconclusive where it says `on_incomplete = "inconclusive"`, and its note
//! names the case and how it ended.
//!
//! A test with a `spread` (a metric holding each case's relative uncertainty of its value)
//! is judged with error bars: the interval `value·(1 ± u)` must meet the rule as a whole to
//! pass, fails when none of it does, and is inconclusive when it straddles the target (for
//! a ratio `u` combines both sides' spreads in quadrature, to first order).
//!
//! A `paired` test judges the pair a `[[picks]]` rule chose ([`super::best_of`]) on that
//! rule's fresh judge seeds: the geometric-mean ratio eSPH/SPH of the metric with its 95 %
//! Student-t interval from the per-seed log-ratios, *supported* when the interval, after
//! Holm's correction across every paired test of the summary, lies on the claim's side of the
//! margin, *not supported* when it lies on the wrong side, *inconclusive* when it straddles it.
//! A paired test's `estimator` may instead ask for the ratio of the seed means with Fieller's
//! interval (`ratio_of_means`, [`Estimator`]), for a metric whose per-seed values approach zero.
//!
//! A claim is **not supported** as soon as one of its tests fails, **supported** when every
//! test ran and passed, and **inconclusive** otherwise (no test ran, or some passed and others
//! could not run): partial evidence for a claim is reported as such, never as support.
//!
//! Entry points: [`ClaimSpec`], [`TestSpec`], [`evaluate`], [`ClaimResult`], [`Verdict`].

use super::StudyData;
use super::best_of::{ALPHA_ONE_SIDED, Estimator, Paired, Pick, Rival, holm};
use crate::report::document::{Block, Cell, Table, Tone};
use crate::report::fmt_sig;
use crate::study::Metric;
use crate::study::check::{
    Aggregate, CaseOutcomes, OnIncomplete, Rule, agg_name, aggregate, case_matches,
};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::fmt;
use std::path::Path;

/// How a test turns metrics into one number.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Compare {
    /// aggregate(metric @ esph) / aggregate(metric @ sph).
    Ratio,
    /// aggregate(metric @ cases).
    Value,
    /// The paired log-ratio eSPH/SPH of a pick's chosen pair on its judge seeds, with a
    /// 95 % interval and Holm's correction across every paired test (see
    /// [`super::best_of`]).
    Paired,
}

/// One `[[claims.tests]]` entry.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TestSpec {
    /// Study id (need not be registered yet: then the test is inconclusive).
    pub study: String,
    /// Metric name (exact).
    pub metric: String,
    /// The comparison.
    pub compare: Compare,
    /// Case selector of the SPH side (`ratio`).
    #[serde(default)]
    pub sph: Option<String>,
    /// Case selector of the eSPH side (`ratio`).
    #[serde(default)]
    pub esph: Option<String>,
    /// Case selector (`value`).
    #[serde(default)]
    pub cases: Option<String>,
    /// The `[[picks]]` entry whose pair a `paired` test judges.
    #[serde(default)]
    pub pick: Option<String>,
    /// How the selected values are combined (not `each`; `ratio` and `value` only).
    #[serde(default)]
    pub aggregate: Option<Aggregate>,
    /// The rule the number must satisfy for the test to pass.
    pub rule: Rule,
    /// Target of the rule.
    pub target: f64,
    /// Tolerance for `within` / `rel_within`.
    #[serde(default)]
    pub tolerance: Option<f64>,
    /// Why this test bears on the claim and why this target.
    pub why: String,
    /// What a selected value from a case that did not complete makes of the test.
    #[serde(default)]
    pub on_incomplete: OnIncomplete,
    /// A metric holding each case's relative uncertainty of `metric` (a half-width over
    /// `|metric|`, for example `omega_decay_rel_ci`). With it the test judges the interval
    /// `value·(1 ± u)`, `u` the selected cases' largest spread (for `ratio`, the two sides'
    /// combined in quadrature): *supported* only when the whole interval meets the rule, *not
    /// supported* when none of it does, *inconclusive* when it straddles the target. Only
    /// with `<=` and `>=`.
    #[serde(default)]
    pub spread: Option<String>,
    /// How a `paired` test estimates its ratio (`geometric_mean`, the default, or
    /// `ratio_of_means`); only with `compare = "paired"`.
    #[serde(default)]
    pub estimator: Option<Estimator>,
    /// A `ratio` test the committed verdict also runs and judges (paired tests always are):
    /// for a flow whose error bars come from batch means over one long run rather than from
    /// seeds (the cylinder wake). Its `sph` and `esph` selectors must name a sweep group
    /// (`group=…`), which the verdict runs whole, so that group should hold only what the
    /// verdict needs (see [`super::verdict`]).
    #[serde(default)]
    pub in_verdict: bool,
}

/// One `[[claims]]` entry.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ClaimSpec {
    /// Short id (`less_diffusion`).
    pub id: String,
    /// The claim, as the seed states it.
    pub claim: String,
    /// The tests that bear on it.
    #[serde(default)]
    pub tests: Vec<TestSpec>,
}

impl ClaimSpec {
    /// Consistency of the entry: `(key, message)` on error.
    pub fn validate(&self) -> Result<(), (String, String)> {
        if self.id.trim().is_empty() || self.claim.trim().is_empty() {
            return Err(("id".into(), "`id` and `claim` must not be empty".into()));
        }
        if self.tests.is_empty() {
            return Err((
                "tests".into(),
                "a claim needs at least one [[claims.tests]] entry".into(),
            ));
        }
        for (i, t) in self.tests.iter().enumerate() {
            t.validate()
                .map_err(|(k, m)| (format!("tests[{i}].{k}"), m))?;
        }
        Ok(())
    }
}

impl TestSpec {
    /// The `sph` and `esph` case selectors the test names (a `ratio` test names both).
    pub fn selectors(&self) -> impl Iterator<Item = &str> {
        [&self.sph, &self.esph]
            .into_iter()
            .flatten()
            .map(String::as_str)
    }

    fn validate(&self) -> Result<(), (String, String)> {
        let e = |k: &str, m: &str| Err((k.to_string(), m.to_string()));
        match self.compare {
            Compare::Ratio if self.sph.is_none() || self.esph.is_none() || self.cases.is_some() => {
                return e(
                    "compare",
                    "`ratio` takes `sph` and `esph` case selectors (and no `cases`)",
                );
            }
            Compare::Value if self.cases.is_none() || self.sph.is_some() || self.esph.is_some() => {
                return e(
                    "compare",
                    "`value` takes a `cases` selector (and no `sph` / `esph`)",
                );
            }
            Compare::Paired
                if self.pick.is_none()
                    || self.sph.is_some()
                    || self.esph.is_some()
                    || self.cases.is_some() =>
            {
                return e(
                    "compare",
                    "`paired` takes a `pick` (its chosen pair and judge seeds) and no case selectors",
                );
            }
            Compare::Ratio | Compare::Value if self.pick.is_some() => {
                return e("pick", "only a `paired` test judges a pick");
            }
            Compare::Ratio | Compare::Value if self.estimator.is_some() => {
                return e(
                    "estimator",
                    "only a `paired` test takes an `estimator` (geometric_mean | ratio_of_means)",
                );
            }
            Compare::Value | Compare::Paired if self.in_verdict => {
                return e(
                    "in_verdict",
                    "only a `ratio` test takes `in_verdict` (a paired test is always in the verdict)",
                );
            }
            Compare::Ratio
                if self.in_verdict && !self.selectors().all(|s| group_pattern(s).is_some()) =>
            {
                return e(
                    "in_verdict",
                    "a test in the verdict selects its `sph` and `esph` cases by sweep group (`group=<name>;…`): the verdict runs those groups",
                );
            }
            _ => {}
        }
        match (self.compare, self.aggregate) {
            (Compare::Paired, Some(_)) => {
                return e(
                    "aggregate",
                    "a paired test combines its seeds by its `estimator`: no `aggregate`",
                );
            }
            (Compare::Paired, None) => {
                if !matches!(self.rule, Rule::Le | Rule::Ge) || self.spread.is_some() {
                    return e(
                        "rule",
                        "a paired test is judged by `<=` or `>=` against its margin, with no `spread`",
                    );
                }
                if self.target.is_nan() || self.target <= 0.0 {
                    return e("target", "a ratio margin must be > 0");
                }
            }
            (_, None | Some(Aggregate::Each)) => {
                return e(
                    "aggregate",
                    "a test needs one number: max | min | max_abs | mean | sum",
                );
            }
            _ => {}
        }
        let needs_tol = matches!(self.rule, Rule::Within | Rule::RelWithin);
        if needs_tol != self.tolerance.is_some() {
            return e(
                "tolerance",
                "`within` and `rel_within` need a `tolerance`; other rules take none",
            );
        }
        if !self.target.is_finite() {
            return e("target", "must be finite");
        }
        if self.tolerance.is_some_and(|t| !(t.is_finite() && t >= 0.0)) {
            return e("tolerance", "must be finite and ≥ 0");
        }
        if self.why.trim().is_empty() {
            return e("why", "must say why this test bears on the claim");
        }
        if self.spread.is_some() && !matches!(self.rule, Rule::Le | Rule::Ge) {
            return e(
                "spread",
                "an uncertainty interval is judged against `<=` or `>=` only",
            );
        }
        Ok(())
    }

    fn passes(&self, v: f64) -> bool {
        self.rule
            .holds(v, self.target, self.tolerance.unwrap_or(0.0))
    }

    /// `<= 1.1`, `within 0.01 ± 0.005`.
    pub fn rule_text(&self) -> String {
        match (self.rule, self.tolerance) {
            (Rule::Within, Some(t)) => format!("within {} ± {}", self.target, t),
            (Rule::RelWithin, Some(t)) => format!("within {} ± {}·|target|", self.target, t),
            (r, _) => format!("{r} {}", self.target),
        }
    }

    /// `neighbours: eSPH/SPH (sum)`.
    pub fn comparison_text(&self) -> String {
        let agg = self.aggregate.map_or("", agg_name);
        match self.compare {
            Compare::Ratio => format!("{agg}(`{}` @ esph) / {agg}(@ sph)", self.metric),
            Compare::Value => format!("{agg}(`{}`)", self.metric),
            Compare::Paired => format!(
                "paired `{}` eSPH/SPH{}, pick `{}`",
                self.metric,
                match self.estimator.unwrap_or_default() {
                    Estimator::GeometricMean => "",
                    Estimator::RatioOfMeans => " (ratio of the seed means)",
                },
                self.pick.as_deref().unwrap_or_default()
            ),
        }
    }
}

/// A verdict, for a test or a claim.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Verdict {
    /// Every test ran and passed / the test passed.
    Supported,
    /// A test failed / the test failed.
    NotSupported,
    /// Not enough evidence.
    Inconclusive,
}

impl fmt::Display for Verdict {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Verdict::Supported => "supported",
            Verdict::NotSupported => "not supported",
            Verdict::Inconclusive => "inconclusive",
        })
    }
}

/// One evaluated test.
#[derive(Clone, Debug, PartialEq)]
pub struct TestResult {
    /// The test.
    pub spec: TestSpec,
    /// The number compared (NaN when inconclusive).
    pub value: f64,
    /// Supported = passed, NotSupported = failed.
    pub verdict: Verdict,
    /// The numbers behind the value, or why it is inconclusive.
    pub note: String,
    /// A paired test's 95 % interval of the ratio and its Holm-adjusted p-value of the
    /// claim's side.
    pub interval: Option<(f64, f64, f64)>,
    /// The anisotropic side it judges: eSPH, or ASPH in the rival's column.
    pub rival: Rival,
}

impl TestResult {
    /// [`TestSpec::comparison_text`], naming the rival it judged.
    pub fn comparison_text(&self) -> String {
        match self.rival {
            Rival::Esph => self.spec.comparison_text(),
            Rival::Asph => self.spec.comparison_text().replace("eSPH/SPH", "ASPH/SPH"),
        }
    }
}

/// One evaluated claim.
#[derive(Clone, Debug, PartialEq)]
pub struct ClaimResult {
    /// Claim id.
    pub id: String,
    /// The claim.
    pub claim: String,
    /// Its verdict.
    pub verdict: Verdict,
    /// One line with the numbers.
    pub summary: String,
    /// Each test.
    pub tests: Vec<TestResult>,
    /// The rival anisotropy (ASPH) judged by the same paired tests, where their picks list
    /// ASPH candidates: its verdict (the same rule over these tests, a Holm family of its
    /// own), its line, and its tests (none: no ASPH column for this claim).
    pub asph: Option<(Verdict, String)>,
    /// The ASPH tests.
    pub asph_tests: Vec<TestResult>,
}

/// The `group=` pattern of a case selector, `None` when it names no group.
pub fn group_pattern(selector: &str) -> Option<&str> {
    selector.split(';').find_map(|cond| {
        let (k, v) = cond.trim().split_once('=')?;
        (k.trim() == "group").then(|| v.trim())
    })
}

fn select<'d>(d: &'d StudyData, metric: &str, cases: &str) -> Vec<&'d Metric> {
    d.metrics
        .iter()
        .filter(|m| m.name == metric && case_matches(cases, &m.case))
        .collect()
}

fn evaluate_test(
    t: &TestSpec,
    registered: &[&str],
    data: &BTreeMap<String, StudyData>,
) -> TestResult {
    let inconclusive = |note: String| TestResult {
        spec: t.clone(),
        value: f64::NAN,
        verdict: Verdict::Inconclusive,
        note,
        interval: None,
        rival: Rival::Esph,
    };
    let Some(d) = data.get(&t.study) else {
        let why = if registered.contains(&t.study.as_str()) {
            format!("study `{}` not run", t.study)
        } else {
            format!("study `{}` not run (not registered yet)", t.study)
        };
        return inconclusive(why);
    };
    let agg = t.aggregate.unwrap_or(Aggregate::Max);
    let outcomes = CaseOutcomes::from_metrics(
        &d.metrics,
        crate::studies::find(&t.study).map_or(&[], |s| s.outcome_metrics()),
    );
    let mut behind: Vec<String> = Vec::new();
    let mut pick = |sel: &str| {
        let found = select(d, &t.metric, sel);
        for m in &found {
            for b in outcomes.behind(m) {
                if !behind.contains(&b) {
                    behind.push(b);
                }
            }
        }
        let v: Vec<f64> = found.iter().map(|m| m.value).collect();
        let group_ran = |g: &str| {
            d.metrics
                .iter()
                .any(|m| case_matches(&format!("group={g}"), &m.case))
        };
        if let Some(g) = group_pattern(sel)
            && v.is_empty()
            && t.in_verdict
            && !group_ran(g)
        {
            return Err(format!(
                "group `{g}` did not run in this profile: the committed verdict runs and \
                 judges this test"
            ));
        }
        if v.is_empty() {
            Err(format!(
                "no metric `{}` in cases `{sel}` of {}/metrics.csv",
                t.metric, t.study
            ))
        } else {
            Ok(v)
        }
    };
    let (value, note) = match t.compare {
        Compare::Paired => return inconclusive("a paired test is judged by its pick".into()),
        Compare::Value => {
            let sel = t.cases.as_deref().unwrap_or_default();
            match pick(sel) {
                Ok(v) => {
                    let x = aggregate(agg, v.iter().copied());
                    (x, format!("{} over {} case(s)", agg_name(agg), v.len()))
                }
                Err(e) => return inconclusive(e),
            }
        }
        Compare::Ratio => {
            let (s, e) = (
                t.sph.as_deref().unwrap_or_default(),
                t.esph.as_deref().unwrap_or_default(),
            );
            match (pick(s), pick(e)) {
                (Ok(vs), Ok(ve)) => {
                    let a = aggregate(agg, vs.iter().copied());
                    let b = aggregate(agg, ve.iter().copied());
                    (
                        b / a,
                        format!(
                            "eSPH {} / SPH {} ({} over {} / {} case(s))",
                            fmt_sig(b, 4),
                            fmt_sig(a, 4),
                            agg_name(agg),
                            ve.len(),
                            vs.len()
                        ),
                    )
                }
                (Err(m), _) | (_, Err(m)) => return inconclusive(m),
            }
        }
    };
    if !behind.is_empty() {
        let why = format!(
            "rests on a case that did not complete: {}",
            behind.join("; ")
        );
        return match t.on_incomplete {
            OnIncomplete::Inconclusive => inconclusive(why),
            OnIncomplete::Fail => TestResult {
                spec: t.clone(),
                value,
                verdict: Verdict::NotSupported,
                note: format!("fails: {why}"),
                interval: None,
                rival: Rival::Esph,
            },
        };
    }
    if !value.is_finite() {
        return inconclusive(format!("value is {value}: {note}"));
    }
    if let Some(metric) = &t.spread {
        let spread_of = |sel: &str| -> Result<f64, String> {
            let v: Vec<f64> = select(d, metric, sel).iter().map(|m| m.value).collect();
            if v.is_empty() {
                return Err(format!(
                    "no spread metric `{metric}` in cases `{sel}` of {}/metrics.csv",
                    t.study
                ));
            }
            // NaN (an uncomputable spread) propagates: the test is then inconclusive.
            Ok(v.iter().fold(
                0.0f64,
                |m, x| if x.is_nan() { f64::NAN } else { m.max(x.abs()) },
            ))
        };
        let u = match t.compare {
            Compare::Value | Compare::Paired => spread_of(t.cases.as_deref().unwrap_or_default()),
            Compare::Ratio => spread_of(t.sph.as_deref().unwrap_or_default())
                .and_then(|a| spread_of(t.esph.as_deref().unwrap_or_default()).map(|b| a.hypot(b))),
        };
        let u = match u {
            Ok(u) if u.is_finite() => u,
            Ok(u) => return inconclusive(format!("spread `{metric}` is {u}: {note}")),
            Err(e) => return inconclusive(e),
        };
        let (lo, hi) = (value * (1.0 - u), value * (1.0 + u));
        let interval = format!(
            "{note}; interval {}–{} (± {} %, `{metric}`)",
            fmt_sig(lo.min(hi), 3),
            fmt_sig(lo.max(hi), 3),
            fmt_sig(100.0 * u, 2)
        );
        let verdict = match (t.passes(lo), t.passes(hi)) {
            (true, true) => Verdict::Supported,
            (false, false) => Verdict::NotSupported,
            _ => Verdict::Inconclusive,
        };
        let note = if verdict == Verdict::Inconclusive {
            format!("the interval straddles the target: {interval}")
        } else {
            interval
        };
        return TestResult {
            spec: t.clone(),
            value,
            verdict,
            note,
            interval: None,
            rival: Rival::Esph,
        };
    }
    TestResult {
        spec: t.clone(),
        value,
        verdict: if t.passes(value) {
            Verdict::Supported
        } else {
            Verdict::NotSupported
        },
        note,
        interval: None,
        rival: Rival::Esph,
    }
}

/// A test on its way to a result: paired tests wait for the family's Holm adjustment.
enum Stage {
    /// Judged.
    Done(TestResult),
    /// A paired test with its p-values, and its pair's description.
    Pending(TestSpec, Paired, String),
}

/// A paired test up to its p-values, or its result when it cannot be judged.
///
/// For `Rival::Asph`, `None` when the test's pick lists no ASPH candidates.
fn paired_test(
    t: &TestSpec,
    picks: &[Pick],
    registered: &[&str],
    data: &BTreeMap<String, StudyData>,
    rival: Rival,
) -> Option<Stage> {
    let result = |verdict: Verdict, note: String| TestResult {
        spec: t.clone(),
        value: f64::NAN,
        verdict,
        note,
        interval: None,
        rival,
    };
    let id = t.pick.as_deref().unwrap_or_default();
    let pick = picks.iter().find(|p| p.spec.id == id);
    if rival == Rival::Asph && pick.is_none_or(|p| p.spec.asph.is_empty()) {
        return None;
    }
    Some(paired_stage(t, pick, registered, data, rival, result))
}

fn paired_stage(
    t: &TestSpec,
    pick: Option<&Pick>,
    registered: &[&str],
    data: &BTreeMap<String, StudyData>,
    rival: Rival,
    result: impl Fn(Verdict, String) -> TestResult,
) -> Stage {
    let id = t.pick.as_deref().unwrap_or_default();
    let Some(pick) = pick else {
        return Stage::Done(result(Verdict::Inconclusive, format!("no pick `{id}`")));
    };
    let Some(d) = data.get(&t.study) else {
        let why = if registered.contains(&t.study.as_str()) {
            format!("study `{}` not run", t.study)
        } else {
            format!("study `{}` not run (not registered yet)", t.study)
        };
        return Stage::Done(result(Verdict::Inconclusive, why));
    };
    let pair = match pick
        .pair_for(rival)
        .unwrap_or_else(|| Err("no candidates".into()))
    {
        Ok((s, e)) => format!("SPH `{s}`, {} `{e}`", rival.label()),
        Err(e) => return Stage::Done(result(Verdict::Inconclusive, format!("pick `{id}`: {e}"))),
    };
    let estimator = t.estimator.unwrap_or_default();
    match pick.paired_for(rival, d, &t.metric, t.rule, t.target, estimator) {
        Ok(p) => Stage::Pending(t.clone(), p, pair),
        Err(e) if e.starts_with("did not complete") => Stage::Done(match t.on_incomplete {
            OnIncomplete::Inconclusive => result(Verdict::Inconclusive, format!("{pair}: {e}")),
            OnIncomplete::Fail => result(Verdict::NotSupported, format!("fails: {pair}: {e}")),
        }),
        Err(e) => Stage::Done(result(Verdict::Inconclusive, format!("{pair}: {e}"))),
    }
}

/// A paired test's verdict from its Holm-adjusted (claim side, wrong side) p-values in a
/// family of `m` paired tests.
fn judge_paired(
    t: &TestSpec,
    p: &Paired,
    pair: &str,
    adjusted: (f64, f64),
    m: usize,
    rival: Rival,
) -> TestResult {
    let verdict = if adjusted.0 < ALPHA_ONE_SIDED {
        Verdict::Supported
    } else if adjusted.1 < ALPHA_ONE_SIDED {
        Verdict::NotSupported
    } else {
        Verdict::Inconclusive
    };
    let seeds: Vec<String> = p
        .seeds
        .iter()
        .map(|(r, s, e)| format!("{r}: {}", fmt_sig(e / s, 3)))
        .collect();
    // Seeds that agree to six digits are one outcome repeated, not a sample of the scatter.
    let flat = if p.hi / p.lo - 1.0 < 1e-6 {
        "; the judge seeds agree to six digits: their perturbation did not reach this measure, so \
         the interval is one outcome repeated, not the scatter between discretisations"
    } else {
        ""
    };
    let estimate = match p.estimator {
        Estimator::GeometricMean => String::new(),
        Estimator::RatioOfMeans => {
            let (sph, other) = p.means();
            format!(
                ", {}: means SPH {}, {} {}",
                p.estimator.describe(),
                fmt_sig(sph, 3),
                rival.label(),
                fmt_sig(other, 3)
            )
        }
    };
    let note = format!(
        "{}{}/SPH {} (95 % interval {}–{}{estimate}) over {} judge seeds ({}); Holm-adjusted \
         one-sided p {} for the claim's side, {} for the wrong side, family of {m}{flat}; {pair}",
        if verdict == Verdict::Inconclusive {
            "the interval straddles the margin: "
        } else {
            ""
        },
        rival.label(),
        fmt_sig(p.ratio, 4),
        fmt_sig(p.lo, 3),
        fmt_sig(p.hi, 3),
        p.n,
        seeds.join(", "),
        fmt_sig(adjusted.0, 2),
        fmt_sig(adjusted.1, 2),
    );
    TestResult {
        spec: t.clone(),
        value: p.ratio,
        verdict,
        note,
        interval: Some((p.lo, p.hi, adjusted.0)),
        rival,
    }
}

/// Evaluates every claim against the studies' data.
///
/// `picks` are the evaluated `[[picks]]` entries the `paired` tests name; Holm's correction
/// runs over every paired test that produced an interval (the family: claims × flows).
pub fn evaluate(
    claims: &[ClaimSpec],
    picks: &[Pick],
    registered: &[&str],
    data: &BTreeMap<String, StudyData>,
) -> Vec<ClaimResult> {
    let esph: Vec<Vec<Stage>> = claims
        .iter()
        .map(|c| {
            c.tests
                .iter()
                .map(|t| match t.compare {
                    Compare::Paired => paired_test(t, picks, registered, data, Rival::Esph)
                        .expect("an eSPH stage for every paired test"),
                    _ => Stage::Done(evaluate_test(t, registered, data)),
                })
                .collect()
        })
        .collect();
    let asph: Vec<Vec<Stage>> = claims
        .iter()
        .map(|c| {
            c.tests
                .iter()
                .filter(|t| t.compare == Compare::Paired)
                .filter_map(|t| paired_test(t, picks, registered, data, Rival::Asph))
                .collect()
        })
        .collect();
    let esph = judge_family(esph, Rival::Esph);
    let asph = judge_family(asph, Rival::Asph);
    esph.into_iter()
        .zip(asph)
        .zip(claims)
        .map(|((tests, asph_tests), c)| {
            let (verdict, summary) = verdict_of(&tests);
            ClaimResult {
                id: c.id.clone(),
                claim: c.claim.clone(),
                verdict,
                summary,
                tests,
                asph: (!asph_tests.is_empty()).then(|| verdict_of(&asph_tests)),
                asph_tests,
            }
        })
        .collect()
}

/// Judges a family's paired tests with Holm's correction across the family.
fn judge_family(results: Vec<Vec<Stage>>, rival: Rival) -> Vec<Vec<TestResult>> {
    let family: Vec<&Paired> = results
        .iter()
        .flatten()
        .filter_map(|r| match r {
            Stage::Pending(_, p, _) => Some(p),
            Stage::Done(_) => None,
        })
        .collect();
    let claim_side = holm(&family.iter().map(|p| p.p_claim).collect::<Vec<_>>());
    let wrong_side = holm(&family.iter().map(|p| p.p_wrong).collect::<Vec<_>>());
    let m = family.len();
    let mut k = 0;
    results
        .into_iter()
        .map(|tests| {
            tests
                .into_iter()
                .map(|r| match r {
                    Stage::Done(t) => t,
                    Stage::Pending(t, p, pair) => {
                        let out =
                            judge_paired(&t, &p, &pair, (claim_side[k], wrong_side[k]), m, rival);
                        k += 1;
                        out
                    }
                })
                .collect()
        })
        .collect()
}

/// A claim's verdict over its tests (supported only when every test passed, not supported
/// when one failed) and its one-line evidence.
fn verdict_of(tests: &[TestResult]) -> (Verdict, String) {
    let n = tests.len();
    let count = |v: Verdict| tests.iter().filter(|t| t.verdict == v).count();
    let (pass, fail) = (count(Verdict::Supported), count(Verdict::NotSupported));
    let verdict = if fail > 0 {
        Verdict::NotSupported
    } else if pass == n {
        Verdict::Supported
    } else {
        Verdict::Inconclusive
    };
    let mut parts: Vec<String> = tests
        .iter()
        .filter(|t| t.verdict != Verdict::Inconclusive)
        .map(|t| {
            let interval = t.interval.map_or(String::new(), |(lo, hi, _)| {
                format!(" [{}, {}]", fmt_sig(lo, 3), fmt_sig(hi, 3))
            });
            format!(
                "{} `{}` = {}{interval} ({} {})",
                t.spec.study,
                t.spec.metric,
                fmt_sig(t.value, 3),
                if t.verdict == Verdict::Supported {
                    "meets"
                } else {
                    "fails"
                },
                t.spec.rule_text()
            )
        })
        .collect();
    let inconclusive = count(Verdict::Inconclusive);
    let mut reasons: Vec<&str> = Vec::new();
    for t in tests.iter().filter(|t| t.verdict == Verdict::Inconclusive) {
        if !reasons.contains(&t.note.as_str()) {
            reasons.push(&t.note);
        }
    }
    if inconclusive > 0 {
        parts.push(format!(
            "{inconclusive} of {n} test(s) inconclusive: {}",
            reasons.join("; ")
        ));
    }
    (verdict, parts.join("; "))
}

impl Verdict {
    /// The verdict's tone in the report.
    pub fn tone(self) -> Tone {
        match self {
            Verdict::Supported => Tone::Pass,
            Verdict::NotSupported => Tone::Fail,
            Verdict::Inconclusive => Tone::Open,
        }
    }
}

/// One row per claim: the claim, its verdict and the evidence line.
pub fn verdict_table(claims: &[ClaimResult]) -> Block {
    let mut t = Table::new(&[
        "claim",
        "verdict",
        "evidence",
        "ASPH, the same paired tests",
    ]);
    for c in claims {
        t.row(vec![
            format!("{} (`{}`)", c.claim, c.id).into(),
            Cell::toned(c.verdict.to_string(), c.verdict.tone()),
            c.summary.clone().into(),
            match &c.asph {
                Some((v, line)) => Cell::toned(format!("{v}: {line}"), v.tone()),
                None => "— (no pick lists ASPH)".into(),
            },
        ]);
    }
    Block::Table(t)
}

/// The claims section of the summary report.
pub fn blocks(claims: &[ClaimResult]) -> Vec<Block> {
    let mut out = vec![
        Block::Heading(2, "Claims".into()),
        Block::Paragraph(
            "A claim is *supported* only when every test of it ran and passed, *not supported* \
             as soon as one test fails, and *inconclusive* otherwise."
                .into(),
        ),
    ];
    out.push(verdict_table(claims));
    out.push(Block::Heading(3, "Tests".into()));
    out.push(Block::Paragraph(
        "A paired test's interval is the unadjusted 95 % Student-t interval of its ratio; its \
         verdict follows the Holm-adjusted one-sided p (in brackets: the claim's side) against \
         0.025, so an interval that clears the margin can still be inconclusive once the \
         family of tests is accounted for."
            .into(),
    ));
    let mut t = Table::new(&[
        "claim",
        "study",
        "comparison",
        "value",
        "95 % interval (Holm p)",
        "rule",
        "result",
        "numbers",
        "why",
    ]);
    for c in claims {
        for r in c.tests.iter().chain(&c.asph_tests) {
            let result = match r.verdict {
                Verdict::Supported => "pass",
                Verdict::NotSupported => "fail",
                Verdict::Inconclusive => "inconclusive",
            };
            t.row(vec![
                format!("`{}`", c.id).into(),
                format!("`{}`", r.spec.study).into(),
                r.comparison_text().into(),
                if r.value.is_nan() {
                    "—".to_string()
                } else {
                    fmt_sig(r.value, 4)
                }
                .into(),
                r.interval
                    .map_or("—".to_string(), |(lo, hi, p)| {
                        format!("{}–{} ({})", fmt_sig(lo, 3), fmt_sig(hi, 3), fmt_sig(p, 2))
                    })
                    .into(),
                r.spec.rule_text().into(),
                Cell::toned(result, r.verdict.tone()),
                r.note.clone().into(),
                r.spec.why.trim().into(),
            ]);
        }
    }
    out.push(Block::Table(t));
    out
}

/// `claims.csv`: one row per test, with the claim's verdict in `verdict` of a row whose
/// `study` is empty.
pub fn write_csv(path: &Path, claims: &[ClaimResult]) -> Result<(), String> {
    let text = csv_text(claims)?;
    std::fs::write(path, text).map_err(|e| format!("{}: {e}", path.display()))
}

/// The text of [`write_csv`].
pub fn csv_text(claims: &[ClaimResult]) -> Result<String, String> {
    let num = crate::report::fmt_num;
    let mut rows = Vec::new();
    for c in claims {
        let mut row = vec![String::new(); 11];
        row[0] = c.id.clone();
        row[6] = c.verdict.to_string();
        row[7] = c.summary.clone();
        rows.push(row);
        for t in c.tests.iter().chain(&c.asph_tests) {
            let interval =
                |k: fn((f64, f64, f64)) -> f64| t.interval.map_or(String::new(), |i| num(k(i)));
            rows.push(vec![
                c.id.clone(),
                t.spec.study.clone(),
                t.spec.metric.clone(),
                t.comparison_text(),
                num(t.value),
                t.spec.rule_text(),
                t.verdict.to_string(),
                t.note.clone(),
                interval(|i| i.0),
                interval(|i| i.1),
                interval(|i| i.2),
            ]);
        }
    }
    crate::report::csv_out::table_text(
        &[
            "claim",
            "study",
            "metric",
            "comparison",
            "value",
            "rule",
            "verdict",
            "note",
            "lo",
            "hi",
            "p_holm",
        ],
        rows,
    )
}

/// (supported, not supported, inconclusive) claim counts of an existing `claims.csv`.
pub fn read_counts(path: &Path) -> Result<(usize, usize, usize), String> {
    let at = |e: &dyn fmt::Display| format!("{}: {e}", path.display());
    let mut r = csv::Reader::from_path(path).map_err(|e| at(&e))?;
    let (mut s, mut n, mut i) = (0, 0, 0);
    for rec in r.records() {
        let rec = rec.map_err(|e| at(&e))?;
        if rec.get(1) != Some("") {
            continue;
        }
        match rec.get(6) {
            Some("supported") => s += 1,
            Some("not supported") => n += 1,
            _ => i += 1,
        }
    }
    Ok((s, n, i))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::study::Metric;

    fn data(metrics: &[(&str, &str, f64)]) -> BTreeMap<String, StudyData> {
        let d = StudyData {
            id: "s".into(),
            metrics: metrics
                .iter()
                .map(|(c, n, v)| Metric {
                    case: c.to_string(),
                    name: n.to_string(),
                    value: *v,
                })
                .collect(),
            provenance: BTreeMap::new(),
        };
        BTreeMap::from([("s".to_string(), d)])
    }

    fn ratio_test(study: &str, target: f64) -> TestSpec {
        TestSpec {
            study: study.into(),
            metric: "cost".into(),
            compare: Compare::Ratio,
            sph: Some("m=sph".into()),
            esph: Some("m=esph".into()),
            cases: None,
            aggregate: Some(Aggregate::Sum),
            pick: None,
            rule: Rule::Le,
            target,
            tolerance: None,
            why: "w".into(),
            on_incomplete: OnIncomplete::Fail,
            spread: None,
            estimator: None,
            in_verdict: false,
        }
    }

    fn evaluate_no_picks(
        claims: &[ClaimSpec],
        registered: &[&str],
        data: &BTreeMap<String, StudyData>,
    ) -> Vec<ClaimResult> {
        evaluate(claims, &[], registered, data)
    }

    fn claim(tests: Vec<TestSpec>) -> ClaimSpec {
        let c = ClaimSpec {
            id: "c".into(),
            claim: "claim".into(),
            tests,
        };
        c.validate().unwrap();
        c
    }

    #[test]
    fn verdicts_are_computed_from_the_numbers() {
        let d = data(&[
            ("g;m=sph;n=1", "cost", 10.0),
            ("g;m=sph;n=2", "cost", 30.0),
            ("g;m=esph;n=1", "cost", 12.0),
            ("g;m=esph;n=2", "cost", 32.0),
        ]);
        let r = evaluate_no_picks(&[claim(vec![ratio_test("s", 1.2)])], &["s"], &d);
        assert_eq!(r[0].verdict, Verdict::Supported);
        assert_eq!(r[0].tests[0].value, 44.0 / 40.0);
        let r = evaluate_no_picks(&[claim(vec![ratio_test("s", 1.05)])], &["s"], &d);
        assert_eq!(r[0].verdict, Verdict::NotSupported);
        assert!(r[0].summary.contains("1.10"), "{}", r[0].summary);
    }

    #[test]
    fn missing_evidence_is_inconclusive_never_support() {
        let d = data(&[("m=sph", "cost", 1.0), ("m=esph", "cost", 1.0)]);
        let r = evaluate_no_picks(
            &[claim(vec![ratio_test("s", 2.0), ratio_test("flow", 2.0)])],
            &["s"],
            &d,
        );
        assert_eq!(r[0].verdict, Verdict::Inconclusive);
        assert!(
            r[0].summary
                .contains("study `flow` not run (not registered yet)")
        );
        let mut typo = ratio_test("s", 2.0);
        typo.metric = "cots".into();
        let r = evaluate_no_picks(&[claim(vec![typo])], &["s"], &d);
        assert_eq!(r[0].verdict, Verdict::Inconclusive);
        assert!(r[0].tests[0].note.contains("no metric `cots`"));
        let r = evaluate_no_picks(
            &[claim(vec![ratio_test("s", 0.5), ratio_test("flow", 2.0)])],
            &["s"],
            &d,
        );
        assert_eq!(r[0].verdict, Verdict::NotSupported, "one failure decides");
    }

    #[test]
    fn a_test_never_passes_on_a_case_that_did_not_complete() {
        let d = data(&[
            ("m=sph", "cost", 1.0),
            ("m=sph", "completed", 1.0),
            ("m=esph", "cost", 1.0),
            ("m=esph", "completed", 0.0),
            ("m=esph", "unstable_t", 2.0),
        ]);
        let r = evaluate_no_picks(&[claim(vec![ratio_test("s", 2.0)])], &["s"], &d);
        assert_eq!(r[0].verdict, Verdict::NotSupported);
        assert!(
            r[0].tests[0].note.contains("m=esph (unstable at t = 2.00)"),
            "{}",
            r[0].tests[0].note
        );
        let mut t = ratio_test("s", 2.0);
        t.on_incomplete = OnIncomplete::Inconclusive;
        let r = evaluate_no_picks(&[claim(vec![t])], &["s"], &d);
        assert_eq!(r[0].verdict, Verdict::Inconclusive);
        assert!(
            r[0].summary.contains("did not complete"),
            "{}",
            r[0].summary
        );
    }

    #[test]
    fn with_a_spread_a_ratio_inside_the_noise_is_inconclusive_not_support() {
        // eSPH 0.8 of SPH against a target of 0.85: supported on the number alone, but with
        // each side's relative uncertainty u the interval is 0.8·(1 ± u·√2).
        let with = |u_sph: f64, u_esph: f64, target: f64| {
            let d = data(&[
                ("m=sph", "cost", 10.0),
                ("m=sph", "cost_rel_ci", u_sph),
                ("m=esph", "cost", 8.0),
                ("m=esph", "cost_rel_ci", u_esph),
            ]);
            let mut t = ratio_test("s", target);
            t.aggregate = Some(Aggregate::Max);
            t.spread = Some("cost_rel_ci".into());
            let r = evaluate_no_picks(&[claim(vec![t])], &["s"], &d);
            (r[0].tests[0].verdict, r[0].tests[0].note.clone())
        };
        assert_eq!(with(0.0, 0.0, 0.85).0, Verdict::Supported);
        assert_eq!(with(0.03, 0.04, 0.85).0, Verdict::Supported, "0.8 ± 5 %");
        let (v, note) = with(0.2, 0.2, 0.85);
        assert_eq!(v, Verdict::Inconclusive, "0.8 ± 28 % straddles 0.85");
        assert!(note.contains("straddles"), "{note}");
        assert_eq!(
            with(0.2, 0.2, 0.5).0,
            Verdict::NotSupported,
            "0.8 ± 28 % > 0.5"
        );
        assert_eq!(with(f64::NAN, 0.1, 0.85).0, Verdict::Inconclusive);
        let d = data(&[("m=sph", "cost", 10.0), ("m=esph", "cost", 8.0)]);
        let mut t = ratio_test("s", 0.85);
        t.spread = Some("cost_rel_ci".into());
        let r = evaluate_no_picks(&[claim(vec![t])], &["s"], &d);
        assert_eq!(r[0].tests[0].verdict, Verdict::Inconclusive);
        assert!(r[0].tests[0].note.contains("no spread metric"));
    }

    #[test]
    fn paired_tests_are_judged_by_their_interval_after_holms_correction() {
        use crate::summary::best_of::{Better, PickSpec};
        // Per judge seed: err ratio 0.8·e^{±0.05, 0} (one-sided p ≈ 0.014 against 0.95),
        // cost ratio exactly 1.2.
        let mut rows = Vec::new();
        for seed in 1..=5u64 {
            let bump = [0.0, 0.0, 0.05, -0.05, 0.0][(seed - 1) as usize];
            for (m, err, cost, a) in [
                ("s", 0.1, 10.0, 1.0),
                ("e", 0.08 * f64::exp(bump), 12.0, 1.4),
                ("a", 0.12 * f64::exp(bump), 13.0, 1.3),
            ] {
                let case = format!("m={m};seed={seed}");
                for (n, v) in [
                    ("err", err),
                    ("cost", cost),
                    ("a_mean", a),
                    ("completed", 1.0),
                ] {
                    rows.push(Metric {
                        case: case.clone(),
                        name: n.into(),
                        value: v,
                    });
                }
            }
        }
        let d = BTreeMap::from([(
            "s".to_string(),
            StudyData {
                id: "s".into(),
                metrics: rows,
                provenance: BTreeMap::new(),
            },
        )]);
        let spec = PickSpec {
            id: "p".into(),
            study: "s".into(),
            objective: "err".into(),
            better: Better::Lower,
            cost: "cost".into(),
            stretch_metric: "a_mean".into(),
            stretch_min: 1.1,
            pair_by: "seed".into(),
            select: vec![1, 2],
            judge: vec![3, 4, 5],
            sph: vec!["m=s".into()],
            esph: vec!["m=e".into()],
            asph: Vec::new(),
            why: "w".into(),
        };
        let picks = [Pick::choose(&spec, d.get("s"))];
        let test = |metric: &str| TestSpec {
            study: "s".into(),
            metric: metric.into(),
            compare: Compare::Paired,
            sph: None,
            esph: None,
            cases: None,
            pick: Some("p".into()),
            aggregate: None,
            rule: Rule::Le,
            target: 0.95,
            tolerance: None,
            why: "w".into(),
            on_incomplete: OnIncomplete::Fail,
            spread: None,
            estimator: None,
            in_verdict: false,
        };
        let alone = evaluate(&[claim(vec![test("err")])], &picks, &["s"], &d);
        let t = &alone[0].tests[0];
        assert_eq!(t.verdict, Verdict::Supported, "{}", t.note);
        let (lo, hi, p) = t.interval.unwrap();
        assert!(
            lo < 0.8 && 0.8 < hi && hi < 0.95 && p < 0.025,
            "{:?}",
            t.interval
        );
        // In a family of two, Holm doubles the smallest p: the same interval no longer
        // clears the margin; the cost test lies wholly on the wrong side.
        let both = evaluate(
            &[claim(vec![test("err")]), claim(vec![test("cost")])],
            &picks,
            &["s"],
            &d,
        );
        let (t, c) = (&both[0].tests[0], &both[1].tests[0]);
        assert_eq!(t.verdict, Verdict::Inconclusive, "{}", t.note);
        assert!(
            t.note.contains("straddles") && t.note.contains("family of 2"),
            "{}",
            t.note
        );
        assert_eq!(c.verdict, Verdict::NotSupported, "{}", c.note);
        assert!((c.value - 1.2).abs() < 1e-12);
        assert!(c.note.contains("one outcome repeated"), "{}", c.note);
        assert!(!t.note.contains("one outcome repeated"), "{}", t.note);
        assert_eq!(both[1].verdict, Verdict::NotSupported);
        let mut malformed = test("err");
        malformed.aggregate = Some(Aggregate::Max);
        assert_eq!(malformed.validate().unwrap_err().0, "aggregate");
        malformed.aggregate = None;
        malformed.sph = Some("m=s".into());
        assert_eq!(malformed.validate().unwrap_err().0, "compare");
        assert!(alone[0].asph.is_none() && alone[0].asph_tests.is_empty());
        // With ASPH candidates the same test judges ASPH against SPH in a family of its own:
        // the eSPH verdict and its family are unchanged, ASPH/SPH 1.2 fails the claim.
        let rival = [Pick::choose(
            &PickSpec {
                asph: vec!["m=a".into()],
                ..spec.clone()
            },
            d.get("s"),
        )];
        let with = evaluate(&[claim(vec![test("err")])], &rival, &["s"], &d);
        assert_eq!(with[0].tests, alone[0].tests);
        assert_eq!(with[0].verdict, alone[0].verdict);
        let a = &with[0].asph_tests[0];
        assert_eq!(a.verdict, Verdict::NotSupported, "{}", a.note);
        assert!((a.value - 1.2).abs() < 1e-9, "{}", a.value);
        assert!(
            a.note.contains("ASPH/SPH") && a.note.contains("family of 1"),
            "{}",
            a.note
        );
        assert_eq!(
            with[0].asph.as_ref().map(|x| x.0),
            Some(Verdict::NotSupported)
        );
        assert!(a.comparison_text().contains("ASPH/SPH"));
        // The ratio of means names itself and its means; SPH's err is the same on every
        // seed, so its mean is clearly above zero and the ratio is (0.08/0.1)·mean e^bump.
        let means = TestSpec {
            estimator: Some(Estimator::RatioOfMeans),
            ..test("err")
        };
        let r = &evaluate(&[claim(vec![means.clone()])], &picks, &["s"], &d)[0].tests[0];
        let expect = 0.8 * (f64::exp(0.05) + f64::exp(-0.05) + 1.0) / 3.0;
        assert!((r.value - expect).abs() < 1e-12, "{}", r.note);
        assert!(
            r.note
                .contains("ratio of the seed means, Fieller's interval: means SPH 0.1"),
            "{}",
            r.note
        );
        assert!(
            means
                .comparison_text()
                .contains("(ratio of the seed means)")
        );
    }

    #[test]
    fn malformed_tests_are_rejected() {
        let mut t = ratio_test("s", 1.0);
        t.esph = None;
        assert_eq!(t.validate().unwrap_err().0, "compare");
        let mut t = ratio_test("s", 1.0);
        t.rule = Rule::Within;
        assert_eq!(t.validate().unwrap_err().0, "tolerance");
        let mut t = ratio_test("s", 1.0);
        t.aggregate = Some(Aggregate::Each);
        assert_eq!(t.validate().unwrap_err().0, "aggregate");
        let mut t = ratio_test("s", 1.0);
        t.rule = Rule::AbsLe;
        t.spread = Some("cost_rel_ci".into());
        assert_eq!(t.validate().unwrap_err().0, "spread");
        let mut t = ratio_test("s", 1.0);
        t.estimator = Some(Estimator::RatioOfMeans);
        assert_eq!(t.validate().unwrap_err().0, "estimator");
    }
}
