//! Checks: the tolerances a study is judged by, declared in its TOML and evaluated by the
//! runner from metrics (case metrics and the summary's derived metrics alike).
//!
//! A check selects metrics by name (`*` wildcards) and by case (`key=glob` conditions on the
//! case label, `;`-separated, all of which must hold), optionally aggregates them, and applies
//! a rule. A check that selects nothing **fails** with a message saying so: a check must be
//! able to fail, and a typo in a selector must not pass silently. NaN fails every rule.
//!
//! A check never passes on a case that did not complete (unstable, or stopped by its
//! wall-clock budget): a selected value that rests on such a case makes the row **fail**, or,
//! where the spec says `on_incomplete = "inconclusive"` (a check about the region where runs
//! go unstable), **inconclusive**; either way the note names the case and how it ended. The
//! exceptions are outcome metrics, which describe how a case ended and so mean the same for
//! every case ([`CaseOutcomes`]). A derived (summary) metric rests on the cases its label
//! selects, read as a selector (its `key=value` pairs, keys that no case label has ignored).
//!
//! Before anything runs, a selector must select a case of the resolved spec, unless the check
//! says `derived = true` (it reads summary metrics, whose labels are no case's).
//!
//! Entry points: [`CheckSpec`], [`evaluate`], [`CheckRow`], [`CaseOutcomes`], [`aggregate`],
//! [`case_matches`].

use super::Metric;
use serde::{Deserialize, Serialize};
use std::fmt;

/// The comparison a check applies.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Rule {
    /// `value ≤ target`
    #[serde(rename = "<=")]
    Le,
    /// `value ≥ target`
    #[serde(rename = ">=")]
    Ge,
    /// `|value| ≤ target`
    #[serde(rename = "abs<=")]
    AbsLe,
    /// `|value − target| ≤ tolerance`
    #[serde(rename = "within")]
    Within,
    /// `|value − target| ≤ tolerance·|target|`
    #[serde(rename = "rel_within")]
    RelWithin,
}

impl Rule {
    fn needs_tolerance(self) -> bool {
        matches!(self, Rule::Within | Rule::RelWithin)
    }

    /// Whether `v` satisfies the rule (NaN never does); `tolerance` is used by `within` and
    /// `rel_within` only.
    pub fn holds(self, v: f64, target: f64, tolerance: f64) -> bool {
        !v.is_nan()
            && match self {
                Rule::Le => v <= target,
                Rule::Ge => v >= target,
                Rule::AbsLe => v.abs() <= target,
                Rule::Within => (v - target).abs() <= tolerance,
                Rule::RelWithin => (v - target).abs() <= tolerance * target.abs(),
            }
    }
}

/// How the selected values are combined before the rule applies.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Aggregate {
    /// The rule applies to every selected value (one row each).
    #[default]
    Each,
    /// Largest value.
    Max,
    /// Smallest value.
    Min,
    /// Largest |value|.
    MaxAbs,
    /// Arithmetic mean.
    Mean,
    /// Sum (e.g. a total cost over resolutions).
    Sum,
}

/// One `[[checks]]` entry.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CheckSpec {
    /// Check name (the `check` column).
    pub name: String,
    /// Metric name pattern.
    pub metric: String,
    /// Case selector: `key=glob;key=glob`; empty or `*` selects every case.
    #[serde(default)]
    pub cases: String,
    /// How values are combined.
    #[serde(default)]
    pub aggregate: Aggregate,
    /// The comparison.
    pub rule: Rule,
    /// The target value.
    pub target: f64,
    /// Tolerance for `within` / `rel_within`.
    #[serde(default)]
    pub tolerance: Option<f64>,
    /// Why this tolerance: the justification, printed in the report.
    pub why: String,
    /// A `[[references]]` id, or `analytic: …`.
    pub reference: String,
    /// What a selected value from a case that did not complete makes of the row.
    #[serde(default, skip_serializing_if = "OnIncomplete::is_default")]
    pub on_incomplete: OnIncomplete,
    /// The selector names derived (summary) metrics, whose labels are no case's: it is not
    /// required to select a case before the run.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub derived: bool,
    /// A check known to fail: what was measured and which issue tracks it. The verdict is
    /// unchanged (a failing row says `fail` in every report, with this text beside the
    /// tolerance) but does not fail the run's exit status ([`CheckRow::fails_the_run`]); the
    /// quick-profile test requires such a check to fail, so one that starts passing must lose
    /// this key in the same change.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub known_failure: Option<String>,
    /// The profiles whose runs judge this check (empty: every profile). A check whose
    /// question only the full run can answer (a window the quick run does not reach) names
    /// `["full"]`; the other profiles neither evaluate it nor require it to select a case.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub profiles: Vec<String>,
}

/// What a check (or claim test) does when a selected value rests on a case that did not
/// complete.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum OnIncomplete {
    /// The row fails (the default: a partial run proves nothing).
    #[default]
    Fail,
    /// The row is inconclusive, neither pass nor fail: for checks about the region where
    /// runs go unstable, where an unstable case is a finding rather than a defect.
    Inconclusive,
}

impl OnIncomplete {
    fn is_default(&self) -> bool {
        *self == OnIncomplete::Fail
    }
}

/// How the cases of a run ended, read from its metrics: which did not complete and why, and
/// which metrics describe the outcome itself.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct CaseOutcomes {
    /// Every case label (the labels with a `completed` metric).
    cases: Vec<String>,
    /// (case label, how it ended) of the cases that did not complete.
    incomplete: Vec<(String, String)>,
    /// Metric names that describe how a case ended.
    outcome_metrics: Vec<String>,
}

/// The metrics the runner records about how each case ended.
pub const RUNNER_OUTCOME_METRICS: [&str; 5] = [
    "completed",
    "unstable_t",
    "unstable_step",
    "timed_out_t",
    "timed_out_step",
];

impl CaseOutcomes {
    /// From a run's metrics (`completed`, `unstable_t`, `timed_out_t` per case) and the
    /// study's own outcome metrics.
    pub fn from_metrics(metrics: &[Metric], study_outcome_metrics: &[&str]) -> Self {
        let value = |case: &str, name: &str| {
            metrics
                .iter()
                .find(|m| m.case == case && m.name == name)
                .map(|m| m.value)
        };
        let mut out = Self {
            outcome_metrics: RUNNER_OUTCOME_METRICS
                .iter()
                .chain(study_outcome_metrics)
                .map(|s| s.to_string())
                .collect(),
            ..Self::default()
        };
        for m in metrics.iter().filter(|m| m.name == "completed") {
            out.cases.push(m.case.clone());
            if m.value == 1.0 {
                continue;
            }
            let how = match (value(&m.case, "unstable_t"), value(&m.case, "timed_out_t")) {
                (Some(t), _) => format!("unstable at t = {}", crate::report::fmt_sig(t, 3)),
                (None, Some(t)) => format!(
                    "stopped by its wall-clock budget at t = {}",
                    crate::report::fmt_sig(t, 3)
                ),
                (None, None) => "did not complete".to_string(),
            };
            out.incomplete.push((m.case.clone(), how));
        }
        out
    }

    /// Whether `name` describes how a case ended.
    pub fn is_outcome(&self, name: &str) -> bool {
        self.outcome_metrics.iter().any(|m| m == name)
    }

    /// The incomplete cases a metric rests on, as `case (how it ended)`: none for an outcome
    /// metric; its own case for a case metric; for a derived metric, the incomplete cases its
    /// label selects.
    pub fn behind(&self, m: &Metric) -> Vec<String> {
        if self.is_outcome(&m.name) || self.incomplete.is_empty() {
            return Vec::new();
        }
        let show = |(c, how): &(String, String)| format!("{c} ({how})");
        if self.cases.iter().any(|c| c == &m.case) {
            return self
                .incomplete
                .iter()
                .filter(|(c, _)| c == &m.case)
                .map(show)
                .collect();
        }
        let known_key = |k: &str| {
            self.cases.iter().any(|c| {
                c.split(';')
                    .any(|kv| kv.split_once('=').is_some_and(|(ck, _)| ck == k))
            })
        };
        let selector: Vec<&str> = m
            .case
            .split(';')
            .filter(|kv| kv.split_once('=').is_some_and(|(k, _)| known_key(k)))
            .collect();
        if selector.is_empty() {
            return Vec::new();
        }
        let selector = selector.join(";");
        self.incomplete
            .iter()
            .filter(|(c, _)| case_matches(&selector, c))
            .map(show)
            .collect()
    }
}

impl CheckSpec {
    /// Consistency of the spec itself (rule and tolerance, non-empty justification).
    pub fn validate(&self) -> Result<(), String> {
        match (self.rule.needs_tolerance(), self.tolerance) {
            (true, None) => return Err(format!("rule `{}` needs a `tolerance`", self.rule)),
            (false, Some(_)) => {
                return Err(format!(
                    "rule `{}` takes no `tolerance` (use `target`)",
                    self.rule
                ));
            }
            (true, Some(t)) if !(t.is_finite() && t >= 0.0) => {
                return Err(format!("tolerance {t} must be finite and ≥ 0"));
            }
            _ => {}
        }
        if !self.target.is_finite() {
            return Err("target must be finite".into());
        }
        if self.why.trim().is_empty() {
            return Err("`why` must say why this tolerance".into());
        }
        if self
            .known_failure
            .as_ref()
            .is_some_and(|k| k.trim().is_empty())
        {
            return Err(
                "`known_failure` must say what was measured and which issue tracks it".into(),
            );
        }
        Ok(())
    }

    /// The rule as written in `checks.csv` (`within ±0.2`).
    pub fn rule_text(&self) -> String {
        match self.tolerance {
            Some(t) if self.rule == Rule::RelWithin => format!("rel_within ±{t}"),
            Some(t) => format!("within ±{t}"),
            None => self.rule.to_string(),
        }
    }

    fn passes(&self, v: f64) -> bool {
        self.rule
            .holds(v, self.target, self.tolerance.unwrap_or(0.0))
    }
}

impl fmt::Display for Rule {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Rule::Le => "<=",
            Rule::Ge => ">=",
            Rule::AbsLe => "abs<=",
            Rule::Within => "within",
            Rule::RelWithin => "rel_within",
        })
    }
}

/// One row of `checks.csv`.
#[derive(Clone, Debug, PartialEq)]
pub struct CheckRow {
    /// Check name; `name[metric]` when the metric pattern has a wildcard and the
    /// aggregate is `each`.
    pub check: String,
    /// Case label (for `each`), else the aggregate and the selector (`max(metric@cases) of n`).
    pub case: String,
    /// The value compared (NaN when nothing was selected).
    pub value: f64,
    /// Rule text.
    pub rule: String,
    /// Target.
    pub target: f64,
    /// `true` = pass.
    pub pass: bool,
    /// Neither pass nor fail: a selected value rests on a case that did not complete and the
    /// check says `on_incomplete = "inconclusive"` (`pass` is then `false`).
    pub inconclusive: bool,
    /// Reference id or `analytic: …`.
    pub reference: String,
    /// Set when the row failed or is inconclusive for a reason other than the value (no
    /// match, a case that did not complete).
    pub note: Option<String>,
    /// The spec marks the check `known_failure`: a failing row still says `fail`, but does
    /// not fail the run.
    pub known_failure: bool,
}

impl CheckRow {
    /// Whether the row fails (not passed, not inconclusive).
    pub fn failed(&self) -> bool {
        !self.pass && !self.inconclusive
    }

    /// Whether the row fails the run: it fails and is not a known failure.
    pub fn fails_the_run(&self) -> bool {
        self.failed() && !self.known_failure
    }

    /// `pass`, `fail` or `inconclusive`.
    pub fn verdict(&self) -> &'static str {
        if self.pass {
            "pass"
        } else if self.inconclusive {
            "inconclusive"
        } else {
            "fail"
        }
    }
}

/// `*` glob match (no other metacharacters).
pub fn glob(pattern: &str, s: &str) -> bool {
    let parts: Vec<&str> = pattern.split('*').collect();
    if parts.len() == 1 {
        return pattern == s;
    }
    let (first, last) = (parts[0], parts[parts.len() - 1]);
    if !s.starts_with(first) || s.len() < first.len() + last.len() || !s.ends_with(last) {
        return false;
    }
    let mut rest = &s[first.len()..s.len() - last.len()];
    for mid in &parts[1..parts.len() - 1] {
        match rest.find(mid) {
            Some(i) => rest = &rest[i + mid.len()..],
            None => return false,
        }
    }
    true
}

/// Whether a case label satisfies a selector (`key=glob;…`, empty or `*` = all).
pub fn case_matches(selector: &str, label: &str) -> bool {
    let sel = selector.trim();
    if sel.is_empty() || sel == "*" {
        return true;
    }
    let pairs: Vec<(&str, &str)> = label
        .split(';')
        .filter_map(|kv| kv.split_once('='))
        .collect();
    sel.split(';')
        .all(|cond| match cond.trim().split_once('=') {
            Some((k, pat)) => pairs
                .iter()
                .any(|(lk, lv)| *lk == k.trim() && glob(pat.trim(), lv)),
            None => false,
        })
}

/// Evaluates every check against every metric; `outcomes` says which cases did not complete.
pub fn evaluate(
    checks: &[CheckSpec],
    metrics: &[Metric],
    outcomes: &CaseOutcomes,
) -> Vec<CheckRow> {
    let mut rows = Vec::new();
    for c in checks {
        let selected: Vec<&Metric> = metrics
            .iter()
            .filter(|m| glob(&c.metric, &m.name) && case_matches(&c.cases, &m.case))
            .collect();
        let selector = if c.cases.trim().is_empty() {
            format!("{}@*", c.metric)
        } else {
            format!("{}@{}", c.metric, c.cases)
        };
        let row = |check: String, case: String, value: f64, behind: Vec<String>| {
            let (note, inconclusive) = if behind.is_empty() {
                (None, false)
            } else {
                (
                    Some(format!(
                        "rests on a case that did not complete: {}",
                        behind.join("; ")
                    )),
                    c.on_incomplete == OnIncomplete::Inconclusive,
                )
            };
            CheckRow {
                check,
                case,
                value,
                rule: c.rule_text(),
                target: c.target,
                pass: note.is_none() && c.passes(value),
                inconclusive,
                reference: c.reference.clone(),
                note,
                known_failure: c.known_failure.is_some(),
            }
        };
        if selected.is_empty() {
            let mut r = row(c.name.clone(), selector, f64::NAN, Vec::new());
            r.pass = false;
            r.note = Some(format!(
                "no metric matches `{}` in cases `{}`",
                c.metric, c.cases
            ));
            rows.push(r);
            continue;
        }
        let agg = match c.aggregate {
            Aggregate::Each => {
                for m in &selected {
                    let name = if c.metric.contains('*') {
                        format!("{}[{}]", c.name, m.name)
                    } else {
                        c.name.clone()
                    };
                    rows.push(row(name, m.case.clone(), m.value, outcomes.behind(m)));
                }
                continue;
            }
            a => aggregate(a, selected.iter().map(|m| m.value)),
        };
        let mut behind: Vec<String> = Vec::new();
        for m in &selected {
            for b in outcomes.behind(m) {
                if !behind.contains(&b) {
                    behind.push(b);
                }
            }
        }
        rows.push(row(
            c.name.clone(),
            format!(
                "{}({selector}) of {}",
                agg_name(c.aggregate),
                selected.len()
            ),
            agg,
            behind,
        ));
    }
    rows
}

/// Combines values by `a` (NaN propagates; no values give NaN). [`Aggregate::Each`] has no
/// single value: it yields NaN here (callers handle it row by row).
pub fn aggregate(a: Aggregate, values: impl Iterator<Item = f64>) -> f64 {
    match a {
        Aggregate::Each => f64::NAN,
        Aggregate::Max => fold_nan(values, f64::max),
        Aggregate::Min => fold_nan(values, f64::min),
        Aggregate::MaxAbs => fold_nan(values.map(f64::abs), f64::max),
        Aggregate::Mean => {
            let (sum, n) = values.fold((0.0, 0usize), |(s, n), v| (s + v, n + 1));
            if n == 0 { f64::NAN } else { sum / n as f64 }
        }
        Aggregate::Sum => values.sum(),
    }
}

/// The aggregate's name as written in check rows and the summary (`max_abs`).
pub fn agg_name(a: Aggregate) -> &'static str {
    match a {
        Aggregate::Each => "each",
        Aggregate::Max => "max",
        Aggregate::Min => "min",
        Aggregate::MaxAbs => "max_abs",
        Aggregate::Mean => "mean",
        Aggregate::Sum => "sum",
    }
}

/// A fold that propagates NaN (f64::max would drop it).
fn fold_nan(values: impl Iterator<Item = f64>, f: fn(f64, f64) -> f64) -> f64 {
    values
        .fold(None, |acc: Option<f64>, v| {
            Some(match acc {
                _ if v.is_nan() => f64::NAN,
                Some(a) if a.is_nan() => a,
                Some(a) => f(a, v),
                None => v,
            })
        })
        .unwrap_or(f64::NAN)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn m(case: &str, name: &str, value: f64) -> Metric {
        Metric {
            case: case.into(),
            name: name.into(),
            value,
        }
    }

    fn check(toml_src: &str) -> CheckSpec {
        let c: CheckSpec = toml::from_str(toml_src).unwrap();
        c.validate().unwrap();
        c
    }

    #[test]
    fn globs_and_selectors() {
        assert!(glob("l2.*.linear", "l2.corrected.linear"));
        assert!(!glob("l2.*.linear", "l2.corrected.quadratic"));
        assert!(glob("*", "x"));
        assert!(glob("a*", "a"));
        assert!(!glob("ab*ba", "aba"));
        assert!(case_matches("group=g;k=p*", "group=g;k=poly6;h=2"));
        assert!(!case_matches("group=g;k=s*", "group=g;k=poly6"));
        assert!(!case_matches("missing=1", "group=g"));
        assert!(case_matches("", "group=g"));
    }

    #[test]
    fn rules_pass_and_fail() {
        let metrics = [
            m("group=a;x=1", "err", 1e-9),
            m("group=a;x=2", "err", -3e-8),
        ];
        let base = "name='c'\nmetric='err'\nwhy='w'\nreference='analytic: x'\n";
        let rows = evaluate(
            &[check(&format!("{base}rule='abs<='\ntarget=1e-8\n"))],
            &metrics,
            &CaseOutcomes::default(),
        );
        assert_eq!(
            rows.iter().map(|r| r.pass).collect::<Vec<_>>(),
            [true, false]
        );
        let rows = evaluate(
            &[check(&format!(
                "{base}rule='abs<='\ntarget=1e-8\naggregate='max_abs'\n"
            ))],
            &metrics,
            &CaseOutcomes::default(),
        );
        assert_eq!(rows.len(), 1);
        assert!(!rows[0].pass);
        assert_eq!(rows[0].value, 3e-8);
        let rows = evaluate(
            &[check(&format!(
                "{base}rule='within'\ntarget=0.0\ntolerance=1e-8\naggregate='max'\n"
            ))],
            &metrics,
            &CaseOutcomes::default(),
        );
        assert!(rows[0].pass);
        let rows = evaluate(
            &[check(&format!(
                "{base}rule='rel_within'\ntarget=2.0\ntolerance=0.1\n"
            ))],
            &[
                m("c", "err", 2.1),
                m("d", "err", 2.3),
                m("e", "err", f64::NAN),
            ],
            &CaseOutcomes::default(),
        );
        assert_eq!(
            rows.iter().map(|r| r.pass).collect::<Vec<_>>(),
            [true, false, false]
        );
    }

    #[test]
    fn a_check_matching_nothing_fails() {
        let c = check(
            "name='c'\nmetric='nope'\nrule='<='\ntarget=1.0\nwhy='w'\nreference='analytic: x'\n",
        );
        let rows = evaluate(&[c], &[m("group=a", "err", 0.0)], &CaseOutcomes::default());
        assert_eq!(rows.len(), 1);
        assert!(!rows[0].pass);
        assert!(rows[0].note.as_deref().unwrap().contains("no metric"));
    }

    #[test]
    fn nan_poisons_aggregates() {
        let c = check(
            "name='c'\nmetric='e'\nrule='<='\ntarget=1.0\naggregate='max'\nwhy='w'\nreference='analytic: x'\n",
        );
        let rows = evaluate(
            &[c],
            &[m("a", "e", 0.0), m("b", "e", f64::NAN), m("c", "e", 0.5)],
            &CaseOutcomes::default(),
        );
        assert!(rows[0].value.is_nan());
        assert!(!rows[0].pass);
    }

    #[test]
    fn a_check_never_passes_on_a_case_that_did_not_complete() {
        let metrics = [
            m("group=g;r=1", "err", 0.01),
            m("group=g;r=1", "completed", 1.0),
            m("group=g;r=2", "err", 0.01),
            m("group=g;r=2", "completed", 0.0),
            m("group=g;r=2", "unstable_t", 1.75),
            m("group=g;fit=r1-r2", "slope", 2.0),
        ];
        let outcomes = CaseOutcomes::from_metrics(&metrics, &["stable"]);
        let base =
            "name='c'\nmetric='err'\nrule='<='\ntarget=0.1\nwhy='w'\nreference='analytic: x'\n";
        let rows = evaluate(&[check(base)], &metrics, &outcomes);
        assert_eq!(
            rows.iter().map(|r| r.verdict()).collect::<Vec<_>>(),
            ["pass", "fail"]
        );
        assert!(
            rows[1]
                .note
                .as_deref()
                .unwrap()
                .contains("group=g;r=2 (unstable at t = 1.75)"),
            "{:?}",
            rows[1].note
        );
        let agg = format!("{base}aggregate='max'\n");
        let rows = evaluate(&[check(&agg)], &metrics, &outcomes);
        assert_eq!(
            rows[0].verdict(),
            "fail",
            "an aggregate over an unstable case fails"
        );
        let inconclusive = format!("{agg}on_incomplete='inconclusive'\n");
        let rows = evaluate(&[check(&inconclusive)], &metrics, &outcomes);
        assert_eq!(rows[0].verdict(), "inconclusive");
        assert!(!rows[0].failed() && !rows[0].pass);
        let derived = base.replace("'err'", "'slope'").replace("0.1", "3.0");
        let rows = evaluate(&[check(&derived)], &metrics, &outcomes);
        assert_eq!(
            rows[0].verdict(),
            "fail",
            "a derived metric rests on the cases its label selects"
        );
        let outcome = base
            .replace("'err'", "'completed'")
            .replace("rule='<='", "rule='>='")
            .replace("0.1", "0.0");
        let rows = evaluate(&[check(&outcome)], &metrics, &outcomes);
        assert_eq!(
            rows.iter().map(|r| r.verdict()).collect::<Vec<_>>(),
            ["pass", "pass"],
            "outcome metrics count"
        );
    }

    #[test]
    fn tolerance_consistency() {
        let c: CheckSpec = toml::from_str(
            "name='c'\nmetric='e'\nrule='within'\ntarget=1.0\nwhy='w'\nreference='r'\n",
        )
        .unwrap();
        assert!(c.validate().is_err());
        let c: CheckSpec = toml::from_str(
            "name='c'\nmetric='e'\nrule='<='\ntarget=1.0\ntolerance=1.0\nwhy='w'\nreference='r'\n",
        )
        .unwrap();
        assert!(c.validate().is_err());
        let c: CheckSpec = toml::from_str(
            "name='c'\nmetric='e'\nrule='within'\ntarget=1.0\ntolerance=inf\nwhy='w'\nreference='r'\n",
        )
        .unwrap();
        assert!(c.validate().unwrap_err().contains("finite"));
    }

    /// A known failure must say what was measured; it is kept through a round trip (the spec
    /// the report prints) and leaves the verdict alone.
    #[test]
    fn a_known_failure_says_why_and_keeps_its_verdict() {
        let base = "name='c'\nmetric='e'\nrule='<='\ntarget=1.0\nwhy='w'\nreference='r'\n";
        let c: CheckSpec = toml::from_str(&format!("{base}known_failure=' '\n")).unwrap();
        assert!(c.validate().unwrap_err().contains("known_failure"));
        let c = check(&format!("{base}known_failure='issue 13: 2.0 measured'\n"));
        assert_eq!(c.known_failure.as_deref(), Some("issue 13: 2.0 measured"));
        let back: CheckSpec = toml::from_str(&toml::to_string(&c).unwrap()).unwrap();
        assert_eq!(back, c);
        assert!(
            !toml::to_string(&check(base))
                .unwrap()
                .contains("known_failure")
        );
        let rows = evaluate(&[c], &[m("x", "e", 2.0)], &CaseOutcomes::default());
        assert_eq!(rows[0].verdict(), "fail");
        assert!(rows[0].failed() && !rows[0].fails_the_run());
        let rows = evaluate(
            &[check(base)],
            &[m("x", "e", 2.0)],
            &CaseOutcomes::default(),
        );
        assert!(rows[0].fails_the_run());
    }
}
