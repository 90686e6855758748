//! A profile's verdict as committed small files: the best-against-best picks and their
//! paired claim tests, with the metrics they read and where they came from (issue 14, item 6).
//!
//! The quick profile is a smoke test of the machinery (3 judge seeds, coarse lattices); the
//! verdict that counts is the full profile's, whose runs take minutes to hours on 2 cores, so
//! it is committed. `esph verdict --profile full` runs every study a `[[picks]]` entry chooses
//! among, with only the sweep groups its candidates name (`--set sweep=<group>,…`, see
//! [`groups_needed`]), and the groups the `in_verdict` ratio tests name (a flow judged by
//! batch means over one long run per side rather than by seeds: the cylinder wake), into
//! `reports/verdict-<profile>-runs/` (with its own case cache; not committed), evaluates the
//! picks, the `compare = "paired"` claim tests and those ratio tests exactly as the summary
//! does ([`evaluate`]: the same rule, the same Holm family for the paired tests), and writes
//! `reports/verdict-<profile>/` whole or not at all ([`write()`]):
//!
//! - `claims.csv` and `picks.csv`, in the summary's formats;
//! - `metrics.csv` (`study,case,metric,value`): every metric the picks and the tests read, of
//!   every candidate case ([`metrics_read`]) — enough to recompute both, bit for bit;
//! - `provenance.csv` (`key,value`): the profile, git revision, date, the command, the build,
//!   the FNV-1a 64 hash of `studies/summary.toml`, and per study its resolved spec hash
//!   (which covers its method library entries) and the `--set` it ran with;
//! - `report.md`: one line per pick and per `in_verdict` test, the claims and picks tables,
//!   and the provenance.
//!
//! [`Committed::read`] reads such a directory back. The summary re-evaluates it from its
//! `metrics.csv` with the current summary spec ([`Committed::reevaluate`]), says whether that
//! still gives its `claims.csv`, and lists the specs that changed since it was computed
//! ([`fingerprints`]): a changed spec means the verdict is stale and the command must run
//! again. Code changes are visible only through the revision it records.
//!
//! Entry points: [`groups_needed`], [`verdict_only`], [`evaluate`], [`metrics_read`],
//! [`fingerprints`], [`write()`], [`Committed`], [`blocks`].

use super::best_of::{self, Pick, Rival};
use super::claims::{self, ClaimResult, TestResult, TestSpec, group_pattern};
use super::{StudyData, SummarySpec};
use crate::report::document::{Block, Document, Table};
use crate::report::fmt_num;
use crate::study::check::{RUNNER_OUTCOME_METRICS, case_matches, glob};
use crate::study::overrides::Override;
use crate::study::spec::{StudySpec, fnv1a};
use crate::study::{InputError, Metric};
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The directory (under the reports directory) of the verdict of `profile`.
pub fn dir_name(profile: &str) -> String {
    format!("verdict-{profile}")
}

/// The directory (under the reports directory) of the study reports and case cache the
/// verdict of `profile` was computed from.
pub fn runs_dir_name(profile: &str) -> String {
    format!("verdict-{profile}-runs")
}

/// Whether the verdict judges test `t`: every `paired` test, and the `ratio` tests marked
/// `in_verdict` (batch-means tests of single long runs).
fn judged(t: &TestSpec) -> bool {
    t.compare == claims::Compare::Paired || t.in_verdict
}

/// The summary spec with only what a verdict judges: the picks, and the claims' `paired`
/// and `in_verdict` tests (claims without one are dropped; no accuracy-versus-cost charts).
pub fn verdict_only(spec: &SummarySpec) -> SummarySpec {
    let claims = spec
        .claims
        .iter()
        .filter_map(|c| {
            let tests: Vec<_> = c.tests.iter().filter(|t| judged(t)).cloned().collect();
            (!tests.is_empty()).then(|| claims::ClaimSpec { tests, ..c.clone() })
        })
        .collect();
    SummarySpec {
        accuracy_cost: Vec::new(),
        picks: spec.picks.clone(),
        claims,
        file: spec.file.clone(),
    }
}

/// The `in_verdict` tests of `spec`.
fn in_verdict_tests(spec: &SummarySpec) -> impl Iterator<Item = &TestSpec> {
    spec.claims
        .iter()
        .flat_map(|c| &c.tests)
        .filter(|t| t.in_verdict)
}

/// Per study the verdict runs, the sweep groups it needs, in the spec's order, of the groups
/// `profile` runs (`None`: some pick candidate names no group, so the whole study runs): the
/// groups a `[[picks]]` entry's candidates name (an error when the profile runs none of
/// them), and those an `in_verdict` test's selectors name (a study whose profile runs none
/// of them is not run for it, and the test is inconclusive). `spec_of` loads a study's spec.
pub fn groups_needed(
    summary: &SummarySpec,
    profile: &str,
    project: &Path,
    spec_of: impl Fn(&str) -> Result<StudySpec, InputError>,
) -> Result<BTreeMap<String, Option<Vec<String>>>, InputError> {
    // Per study: the picks' patterns (`None`: the whole study) and the tests' patterns.
    type Patterns = (Option<Option<Vec<String>>>, Vec<String>);
    let mut patterns: BTreeMap<String, Patterns> = BTreeMap::new();
    for p in &summary.picks {
        let (picked, _) = patterns.entry(p.study.clone()).or_default();
        let entry = picked.get_or_insert(Some(Vec::new()));
        for sel in p.sph.iter().chain(&p.esph).chain(&p.asph) {
            match (group_pattern(sel), entry.as_mut()) {
                (Some(g), Some(list)) => list.push(g.to_string()),
                (None, _) => *entry = None,
                (Some(_), None) => {}
            }
        }
    }
    for t in in_verdict_tests(summary) {
        let (_, tested) = patterns.entry(t.study.clone()).or_default();
        tested.extend(t.selectors().filter_map(group_pattern).map(String::from));
    }
    let mut out = BTreeMap::new();
    for (study, (picked, tested)) in patterns {
        if picked == Some(None) {
            out.insert(study, None);
            continue;
        }
        let spec = spec_of(&study)?;
        if let Some(p) = tested
            .iter()
            .find(|p| !spec.sweep.iter().any(|g| glob(p, &g.name)))
        {
            return Err(InputError::key(
                &summary.file,
                "claims.tests",
                format!("an `in_verdict` test names group `{p}`, which `{study}` does not have"),
            ));
        }
        let resolved = spec.resolve(profile, &[], &project.join("reference"))?;
        let names_of = |pats: &[String]| -> Vec<String> {
            resolved
                .sweep
                .iter()
                .map(|g| g.name.clone())
                .filter(|n| pats.iter().any(|p| glob(p, n)))
                .collect()
        };
        if let Some(Some(pats)) = &picked
            && names_of(pats).is_empty()
        {
            return Err(InputError::key(
                &summary.file,
                "picks",
                format!(
                    "the candidates of `{study}` name groups {} of which the {profile} \
                     profile runs none",
                    pats.join(", ")
                ),
            ));
        }
        let all: Vec<String> = picked
            .flatten()
            .unwrap_or_default()
            .into_iter()
            .chain(tested)
            .collect();
        let names = names_of(&all);
        if !names.is_empty() {
            out.insert(study, Some(names));
        }
    }
    Ok(out)
}

/// The `--set` a verdict runs a study with: `sweep=<groups>` or none.
pub fn overrides(groups: &Option<Vec<String>>) -> Vec<Override> {
    groups
        .iter()
        .map(|g| Override {
            path: "sweep".into(),
            raw: g.join(","),
        })
        .collect()
}

/// The picks and the claim tests of `spec` (reduce it with [`verdict_only`] first)
/// evaluated on `data`, as the summary evaluates them.
pub fn evaluate(
    spec: &SummarySpec,
    registered: &[&str],
    data: &BTreeMap<String, StudyData>,
) -> (Vec<Pick>, Vec<ClaimResult>) {
    let picks: Vec<Pick> = spec
        .picks
        .iter()
        .map(|p| Pick::choose(p, data.get(&p.study)))
        .collect();
    let claims = claims::evaluate(&spec.claims, &picks, registered, data);
    (picks, claims)
}

/// Every metric a verdict reads, per study: of every case a pick candidate selects (any
/// seed), the pick's objective, cost, stretch metric and `a_max`, the metrics of the paired
/// tests that name the pick, and the metrics that say how the case ended; of every case an
/// `in_verdict` test selects, its metric and spread, `a_mean`, `a_max` and how it ended.
pub fn metrics_read(
    spec: &SummarySpec,
    data: &BTreeMap<String, StudyData>,
) -> Vec<(String, Metric)> {
    let mut wanted: BTreeMap<&str, (BTreeSet<String>, Vec<&str>)> = BTreeMap::new();
    for p in &spec.picks {
        let (names, selectors) = wanted.entry(p.study.as_str()).or_default();
        names.extend([&p.objective, &p.cost, &p.stretch_metric].map(String::clone));
        for t in spec.claims.iter().flat_map(|c| &c.tests) {
            if t.pick.as_deref() == Some(p.id.as_str()) {
                names.insert(t.metric.clone());
            }
        }
        selectors.extend(
            p.sph
                .iter()
                .chain(&p.esph)
                .chain(&p.asph)
                .map(String::as_str),
        );
    }
    for t in in_verdict_tests(spec) {
        let (names, selectors) = wanted.entry(t.study.as_str()).or_default();
        names.insert(t.metric.clone());
        names.extend(t.spread.iter().cloned());
        names.insert("a_mean".into());
        selectors.extend(t.selectors());
    }
    let mut out = Vec::new();
    for (study, (mut names, selectors)) in wanted {
        // Of every case read: its largest a and how it ended.
        names.insert("a_max".into());
        names.extend(RUNNER_OUTCOME_METRICS.map(String::from));
        if let Some(s) = crate::studies::find(study) {
            names.extend(s.outcome_metrics().iter().map(|m| m.to_string()));
        }
        let Some(d) = data.get(study) else { continue };
        for m in &d.metrics {
            if names.contains(&m.name) && selectors.iter().any(|s| case_matches(s, &m.case)) {
                out.push((study.to_string(), m.clone()));
            }
        }
    }
    out
}

/// Per study of `groups` (from [`groups_needed`]), the resolved spec's hash as the verdict
/// runs it, and the hash of the summary spec's text: `(key, value)` rows of
/// `provenance.csv` (`spec_hash.<study>`, `set.<study>`, `summary_spec_fnv1a`).
pub fn fingerprints(
    project: &Path,
    profile: &str,
    groups: &BTreeMap<String, Option<Vec<String>>>,
    spec_of: impl Fn(&str) -> Result<StudySpec, InputError>,
) -> Result<Vec<(String, String)>, InputError> {
    let mut rows = Vec::new();
    for (study, g) in groups {
        let o = overrides(g);
        let resolved = spec_of(study)?.resolve(profile, &o, &project.join("reference"))?;
        rows.push((format!("spec_hash.{study}"), resolved.hash));
        rows.push((
            format!("set.{study}"),
            o.iter()
                .map(|o| format!("{}={}", o.path, o.raw))
                .collect::<Vec<_>>()
                .join(" "),
        ));
    }
    let file = project.join(super::SUMMARY_SPEC);
    let text = std::fs::read(&file).map_err(|e| InputError::file(&file, e.to_string()))?;
    rows.push((
        "summary_spec_fnv1a".into(),
        format!("{:016x}", fnv1a(&text)),
    ));
    Ok(rows)
}

/// Writes `reports/<dir_name(profile)>/` atomically: the verdict's claims, picks, the
/// metrics read and `provenance` (key, value rows).
pub fn write(
    reports: &Path,
    profile: &str,
    picks: &[Pick],
    claims: &[ClaimResult],
    metrics: &[(String, Metric)],
    provenance: &[(String, String)],
) -> Result<PathBuf, String> {
    let doc = document(profile, picks, claims, provenance);
    crate::study::runner::write_atomically(reports, &dir_name(profile), |tmp| {
        claims::write_csv(&tmp.join("claims.csv"), claims)?;
        best_of::write_csv(&tmp.join("picks.csv"), picks)?;
        crate::report::csv_out::write_table(
            &tmp.join("metrics.csv"),
            &["study", "case", "metric", "value"],
            metrics
                .iter()
                .map(|(s, m)| vec![s.clone(), m.case.clone(), m.name.clone(), fmt_num(m.value)]),
        )?;
        crate::report::csv_out::write_table(
            &tmp.join("provenance.csv"),
            &["key", "value"],
            provenance.iter().map(|(k, v)| vec![k.clone(), v.clone()]),
        )?;
        std::fs::write(tmp.join("report.md"), doc.markdown()).map_err(|e| format!("report.md: {e}"))
    })
}

/// One line per pick: the pair it chose (and how far eSPH stretches) and every paired
/// test of it, ratio eSPH/SPH with its interval and verdict: where stretched eSPH was judged,
/// and its accuracy and cost there against SPH. Then one line per `in_verdict` ratio test:
/// its two cases, ratio, interval and verdict.
pub fn pick_lines(picks: &[Pick], claims: &[ClaimResult]) -> Vec<String> {
    let ratio_lines = claims
        .iter()
        .flat_map(|c| &c.tests)
        .filter(|t| t.spec.in_verdict)
        .map(|t| {
            format!(
                "`{}` `{}` (one run a side, no pick): eSPH `{}` against SPH `{}`; eSPH/SPH {} \
                 ({}: {}; {})",
                t.spec.study,
                t.spec.metric,
                t.spec.esph.as_deref().unwrap_or_default(),
                t.spec.sph.as_deref().unwrap_or_default(),
                crate::report::fmt_sig(t.value, 3),
                t.spec.rule_text(),
                t.verdict,
                t.note
            )
        });
    picks
        .iter()
        .map(|p| {
            let head = format!("`{}` ({})", p.spec.id, p.spec.study);
            let esph = pair_line(p, Rival::Esph, claims.iter().flat_map(|c| &c.tests));
            match pair_line(p, Rival::Asph, claims.iter().flat_map(|c| &c.asph_tests)) {
                Some(asph) => format!("{head}: {}; the rival: {asph}", esph.unwrap_or_default()),
                None => format!("{head}: {}", esph.unwrap_or_default()),
            }
        })
        .chain(ratio_lines)
        .collect()
}

/// `rival`'s pair of pick `p` and its paired tests among `tests` (`None`: the pick lists no
/// such candidates).
fn pair_line<'t>(
    p: &Pick,
    rival: Rival,
    tests: impl Iterator<Item = &'t TestResult>,
) -> Option<String> {
    let num = |v: f64| crate::report::fmt_sig(v, 3);
    let (s, e) = match p.chosen_for(rival)? {
        Ok(pair) => pair,
        Err(why) => {
            return Some(match rival {
                Rival::Esph => format!("no pair, {why}"),
                Rival::Asph => format!("no ASPH pair, {why}"),
            });
        }
    };
    let (sc, ec) = (&p.candidates[s], &p.candidates[e]);
    let tests: Vec<String> = tests
        .filter(|t| t.spec.pick.as_deref() == Some(p.spec.id.as_str()))
        .map(|t| {
            let interval = t.interval.map_or(String::new(), |(lo, hi, _)| {
                format!(" [{}, {}]", num(lo), num(hi))
            });
            format!(
                "`{}` {}{interval} ({}: {})",
                t.spec.metric,
                num(t.value),
                t.spec.rule_text(),
                t.verdict
            )
        })
        .collect();
    let label = rival.label();
    Some(format!(
        "{label} `{}` (mean a {}, largest {}) against SPH `{}`; {label}/SPH {}",
        ec.selector,
        num(ec.stretch),
        num(ec.a_max),
        sc.selector,
        if tests.is_empty() {
            "not judged".to_string()
        } else {
            tests.join(", ")
        }
    ))
}

/// Headings one level down (a section inside another document).
fn demoted(blocks: Vec<Block>) -> Vec<Block> {
    blocks
        .into_iter()
        .map(|b| match b {
            Block::Heading(l, t) => Block::Heading((l + 1).min(6), t),
            b => b,
        })
        .collect()
}

fn provenance_table(provenance: &[(String, String)]) -> Block {
    let mut t = Table::new(&["key", "value"]);
    for (k, v) in provenance {
        t.row(vec![format!("`{k}`").into(), format!("`{v}`").into()]);
    }
    Block::Table(t)
}

fn document(
    profile: &str,
    picks: &[Pick],
    claims: &[ClaimResult],
    provenance: &[(String, String)],
) -> Document {
    let mut d = Document::default();
    d.push(Block::Heading(1, format!("The {profile}-profile verdict")));
    d.push(Block::Paragraph(format!(
        "Written by `esph verdict --profile {profile}` from the best-against-best rules, \
         the paired claim tests and the `in_verdict` ratio tests of `studies/summary.toml`, \
         on the {profile} profile's runs of the sweep groups the rules' candidates and those \
         tests name. `metrics.csv` holds every number the \
         tables below read; the summary of any later run re-evaluates it and says whether the \
         specs changed since."
    )));
    d.push(Block::Bullets(pick_lines(picks, claims)));
    d.blocks.extend(demoted(claims::blocks(claims)));
    d.blocks.extend(demoted(best_of::blocks(picks)));
    d.push(Block::Heading(2, "Provenance".into()));
    d.push(provenance_table(provenance));
    d
}

/// A committed verdict read back from its directory.
#[derive(Clone, Debug)]
pub struct Committed {
    /// The directory.
    pub dir: PathBuf,
    /// `provenance.csv`, in file order.
    pub provenance: Vec<(String, String)>,
    /// `metrics.csv`, per study.
    pub data: BTreeMap<String, StudyData>,
    /// The text of `claims.csv`.
    pub claims_csv: String,
}

impl Committed {
    /// Reads `dir`; `Ok(None)` when it holds no verdict.
    pub fn read(dir: &Path) -> Result<Option<Self>, String> {
        let claims = dir.join("claims.csv");
        if !claims.is_file() {
            return Ok(None);
        }
        let at = |f: &str, e: &dyn std::fmt::Display| format!("{}: {e}", dir.join(f).display());
        let claims_csv = std::fs::read_to_string(&claims).map_err(|e| at("claims.csv", &e))?;
        let provenance = crate::report::csv_out::read_provenance(&dir.join("provenance.csv"))?;
        let path = dir.join("metrics.csv");
        let mut r = csv::Reader::from_path(&path).map_err(|e| at("metrics.csv", &e))?;
        let mut data: BTreeMap<String, StudyData> = BTreeMap::new();
        for rec in r.records() {
            let rec = rec.map_err(|e| at("metrics.csv", &e))?;
            let (Some(study), Some(case), Some(name), Some(value)) =
                (rec.get(0), rec.get(1), rec.get(2), rec.get(3))
            else {
                return Err(at("metrics.csv", &"a row with fewer than 4 fields"));
            };
            let value: f64 = value
                .parse()
                .map_err(|e| at("metrics.csv", &format!("`{value}`: {e}")))?;
            data.entry(study.to_string())
                .or_insert_with(|| StudyData {
                    id: study.to_string(),
                    metrics: Vec::new(),
                    provenance: BTreeMap::new(),
                })
                .metrics
                .push(Metric {
                    case: case.to_string(),
                    name: name.to_string(),
                    value,
                });
        }
        Ok(Some(Self {
            dir: dir.to_path_buf(),
            provenance,
            data,
            claims_csv,
        }))
    }

    /// A provenance value, or `?`.
    pub fn prov(&self, key: &str) -> &str {
        self.provenance
            .iter()
            .find(|(k, _)| k == key)
            .map_or("?", |(_, v)| v.as_str())
    }

    /// The picks and claims of `spec` (the summary spec: reduced here) on the committed
    /// metrics, and whether they give the committed `claims.csv` byte for byte.
    pub fn reevaluate(
        &self,
        spec: &SummarySpec,
        registered: &[&str],
    ) -> Result<(Vec<Pick>, Vec<ClaimResult>, bool), String> {
        let spec = verdict_only(spec);
        let (picks, claims) = evaluate(&spec, registered, &self.data);
        let same = claims::csv_text(&claims)? == self.claims_csv;
        Ok((picks, claims, same))
    }

    /// The fingerprints of `current` (from [`fingerprints`] now) that differ from the
    /// committed ones, as `key: committed → current`.
    pub fn changed(&self, current: &[(String, String)]) -> Vec<String> {
        let mut out = Vec::new();
        for (k, v) in current {
            let was = self.prov(k);
            if was != v {
                out.push(format!("`{k}`: `{was}` → `{v}`"));
            }
        }
        for (k, v) in &self.provenance {
            if (k.starts_with("spec_hash.") || k.starts_with("set."))
                && !current.iter().any(|(c, _)| c == k)
            {
                out.push(format!("`{k}`: `{v}` → no longer run"));
            }
        }
        out
    }
}

/// The summary's section on a committed verdict: its provenance, whether it is current, and
/// its claims re-evaluated from its own metrics. `changed` is [`Committed::changed`] (or why
/// the fingerprints could not be computed).
pub fn blocks(
    committed: &Committed,
    profile: &str,
    reevaluated: &Result<(Vec<Pick>, Vec<ClaimResult>, bool), String>,
    changed: &Result<Vec<String>, String>,
) -> Vec<Block> {
    let mut out = vec![Block::Heading(2, format!("The {profile}-profile verdict"))];
    out.push(Block::Paragraph(format!(
        "The claims judged best against best on the {profile} profile, committed in \
         `reports/{}/` (computed at revision `{}` on {}, by `{}`). The claims table at the top \
         of this summary comes from the reports of this run, whatever their profile; this one \
         is the committed run's, re-evaluated from its `metrics.csv`.",
        dir_name(profile),
        committed.prov("git_revision"),
        committed.prov("date_utc"),
        committed.prov("command"),
    )));
    match changed {
        Ok(c) if c.is_empty() => out.push(Block::Paragraph(
            "**Current:** every study spec it ran (method entries included) and \
             `studies/summary.toml` are as they were; code changes since its revision are \
             not detected."
                .into(),
        )),
        Ok(c) => out.push(Block::Paragraph(format!(
            "**Stale:** these changed since it was computed, so its numbers describe older \
             specs; run `cargo run --release -- verdict --profile {profile}` again: {}.",
            c.join("; ")
        ))),
        Err(e) => out.push(Block::Paragraph(format!(
            "**Not checked against the specs:** {e}."
        ))),
    }
    match reevaluated {
        Ok((picks, claims, same)) => {
            if !same {
                out.push(Block::Paragraph(format!(
                    "**Its `claims.csv` differs from a re-evaluation of its `metrics.csv` with \
                     the current `studies/summary.toml`:** the table below is the \
                     re-evaluation; run `cargo run --release -- verdict --profile {profile}` \
                     again."
                )));
            }
            out.push(claims::verdict_table(claims));
            out.push(Block::Paragraph(
                "Per flow and resolution, the pair each rule chose and its paired ratios:".into(),
            ));
            out.push(Block::Bullets(pick_lines(picks, claims)));
        }
        Err(e) => out.push(Block::Paragraph(format!("**Cannot re-evaluate it:** {e}."))),
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    const SUMMARY: &str = r#"
[[accuracy_cost]]
id = "c"
study = "flow"
title = "t"
resolution = "n"
error = "err"
error_label = "e"
costs = [{ metric = "cost", label = "cost", unit = "1" }]
methods = [{ label = "SPH", role = "sph", cases = "m=s1" }]

[[picks]]
id = "p"
study = "flow"
objective = "err"
better = "lower"
cost = "cost"
stretch_min = 1.1
pair_by = "seed"
select = [1, 2]
judge = [3, 4, 5]
sph = ["group=best;m=s1", "group=best;m=s2"]
esph = ["group=best;m=e1", "group=best;m=e2"]
why = "w"

[[claims]]
id = "less"
claim = "less error"

[[claims.tests]]
study = "flow"
metric = "err"
compare = "paired"
pick = "p"
rule = "<="
target = 0.95
why = "w"

[[claims.tests]]
study = "flow"
metric = "cost"
compare = "ratio"
sph = "m=s1"
esph = "m=e1"
aggregate = "sum"
rule = "<="
target = 1.1
why = "w"

[[claims]]
id = "cheap"
claim = "no added cost"

[[claims.tests]]
study = "flow"
metric = "cost"
compare = "ratio"
sph = "m=s1"
esph = "m=e1"
aggregate = "sum"
rule = "<="
target = 1.1
why = "w"

[[claims]]
id = "wake"
claim = "less error in the wake"

[[claims.tests]]
study = "wake"
metric = "err"
compare = "ratio"
sph = "group=long;m=s1"
esph = "group=long;m=e1"
aggregate = "max"
rule = "<="
target = 0.95
spread = "err_rel_ci"
in_verdict = true
why = "w"
"#;

    fn summary() -> SummarySpec {
        SummarySpec::parse(Path::new("studies/summary.toml"), SUMMARY).unwrap()
    }

    /// Candidates on seeds 1–5 of group `best` (and one case of another group), with a
    /// seed-dependent error shared by both sides and eSPH at 0.8 of SPH.
    fn data() -> BTreeMap<String, StudyData> {
        let mut metrics = Vec::new();
        let mut push = |case: String, name: &str, value: f64| {
            metrics.push(Metric {
                case,
                name: name.into(),
                value,
            })
        };
        for (m, err, cost, a) in [
            ("s1", 0.10, 10.0, 1.0),
            ("s2", 0.30, 10.0, 1.0),
            ("e1", 0.08, 20.0, 1.4),
            ("e2", 0.30, 20.0, 1.4),
        ] {
            for s in 1..=5u64 {
                let case = format!("group=best;m={m};seed={s}");
                let shared = 1.0 + 0.5 * (s as f64).sin();
                push(case.clone(), "err", err * shared);
                push(case.clone(), "cost", cost);
                push(case.clone(), "a_mean", a);
                push(case.clone(), "a_max", a + 0.2);
                push(case.clone(), "completed", 1.0);
                push(case, "unread", 7.0);
            }
        }
        push("group=other;m=s1".into(), "err", 1.0);
        let d = StudyData {
            id: "flow".into(),
            metrics,
            provenance: BTreeMap::new(),
        };
        // One long run a side, eSPH at 0.8 of SPH ± 5 % (each side's batch-means spread
        // 0.05/√2), and a case of another group.
        let mut wake = Vec::new();
        for (case, err) in [
            ("group=long;m=s1", 0.1),
            ("group=long;m=e1", 0.08),
            ("group=short;m=s1", 9.0),
        ] {
            for (name, value) in [
                ("err", err),
                ("err_rel_ci", 0.05 / 2f64.sqrt()),
                ("a_mean", 1.3),
                ("completed", 1.0),
                ("unread", 7.0),
            ] {
                wake.push(Metric {
                    case: case.into(),
                    name: name.into(),
                    value,
                });
            }
        }
        let w = StudyData {
            id: "wake".into(),
            metrics: wake,
            provenance: BTreeMap::new(),
        };
        BTreeMap::from([("flow".to_string(), d), ("wake".to_string(), w)])
    }

    #[test]
    fn a_verdict_keeps_the_paired_and_in_verdict_tests_and_the_metrics_they_read() {
        let reduced = verdict_only(&summary());
        assert!(reduced.accuracy_cost.is_empty());
        assert_eq!(reduced.picks.len(), 1);
        let ids: Vec<&str> = reduced.claims.iter().map(|c| c.id.as_str()).collect();
        assert_eq!(
            ids,
            ["less", "wake"],
            "a claim without a paired or in_verdict test is dropped"
        );
        assert_eq!(reduced.claims[0].tests.len(), 1);
        let read = metrics_read(&reduced, &data());
        let (flow, wake): (Vec<_>, Vec<_>) = read.iter().partition(|(s, _)| s == "flow");
        assert_eq!(flow.len(), 4 * 5 * 5, "err, cost, a_mean, a_max, completed");
        assert!(
            flow.iter()
                .all(|(_, m)| m.name != "unread" && m.case.starts_with("group=best;"))
        );
        assert_eq!(wake.len(), 2 * 4, "err, err_rel_ci, a_mean, completed");
        assert!(
            wake.iter()
                .all(|(_, m)| m.name != "unread" && m.case.starts_with("group=long;"))
        );
        assert_eq!(group_pattern("group=best_*;method=x"), Some("best_*"));
        assert_eq!(group_pattern("method=x"), None);
    }

    #[test]
    fn an_in_verdict_test_is_judged_by_its_batch_means_interval_and_needs_groups() {
        let reduced = verdict_only(&summary());
        let (picks, claims) = evaluate(&reduced, &["flow", "wake"], &data());
        let wake = &claims[1].tests[0];
        assert!((wake.value - 0.8).abs() < 1e-12);
        // 0.8·(1 ± 0.05) lies below 0.95: supported.
        assert_eq!(wake.verdict, claims::Verdict::Supported, "{}", wake.note);
        let lines = pick_lines(&picks, &claims);
        assert_eq!(lines.len(), 2);
        assert!(lines[1].starts_with("`wake` `err` (one run a side, no pick)"));
        assert!(lines[1].contains("interval 0.760–0.840"), "{}", lines[1]);

        // Without the wake study's data the test is inconclusive, never support.
        let mut d = data();
        d.remove("wake");
        let (_, claims) = evaluate(&reduced, &["flow", "wake"], &d);
        assert_eq!(claims[1].verdict, claims::Verdict::Inconclusive);

        // A profile that skips the group: inconclusive, and the note says why.
        let mut d = data();
        if let Some(w) = d.get_mut("wake") {
            w.metrics.retain(|m| m.case.starts_with("group=short;"));
        }
        let (_, claims) = evaluate(&reduced, &["flow", "wake"], &d);
        let t = &claims[1].tests[0];
        assert_eq!(t.verdict, claims::Verdict::Inconclusive);
        assert!(t.note.contains("group `long` did not run"), "{}", t.note);

        // A selector without a group cannot be in the verdict; only a ratio test can.
        let bad = SUMMARY.replacen("sph = \"group=long;m=s1\"", "sph = \"m=s1\"", 1);
        let e = SummarySpec::parse(Path::new("studies/summary.toml"), &bad).unwrap_err();
        assert!(e.to_string().contains("in_verdict"), "{e}");
        let bad = SUMMARY.replacen(
            "target = 0.95\nwhy",
            "target = 0.95\nin_verdict = true\nwhy",
            1,
        );
        let e = SummarySpec::parse(Path::new("studies/summary.toml"), &bad).unwrap_err();
        assert!(e.to_string().contains("only a `ratio` test"), "{e}");
    }

    #[test]
    fn a_written_verdict_reads_back_and_reevaluates_to_its_own_claims() {
        let reduced = verdict_only(&summary());
        let (picks, claims) = evaluate(&reduced, &["flow"], &data());
        assert_eq!(
            picks[0].pair().unwrap(),
            ("group=best;m=s1", "group=best;m=e1")
        );
        assert_eq!(claims[0].verdict, claims::Verdict::Supported);
        let dir = std::env::temp_dir().join(format!("esph-verdict-unit-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let metrics = metrics_read(&reduced, &data());
        let prov = vec![
            ("profile".to_string(), "full".to_string()),
            ("spec_hash.flow".to_string(), "abc".to_string()),
        ];
        let written = write(&dir, "full", &picks, &claims, &metrics, &prov).unwrap();
        let c = Committed::read(&written).unwrap().unwrap();
        assert_eq!(c.prov("profile"), "full");
        let (_, again, same) = c.reevaluate(&summary(), &["flow"]).unwrap();
        assert!(same, "the committed metrics give the committed claims");
        assert_eq!(again, claims);
        assert!(c.changed(&prov).is_empty());
        let changed = c.changed(&[("spec_hash.flow".to_string(), "abd".to_string())]);
        assert_eq!(changed, ["`spec_hash.flow`: `abc` → `abd`"]);

        // A hand-edited claims.csv no longer matches its metrics.
        let csv = written.join("claims.csv");
        let text = std::fs::read_to_string(&csv).unwrap();
        std::fs::write(&csv, text.replacen("supported", "not supported", 1)).unwrap();
        let c = Committed::read(&written).unwrap().unwrap();
        assert!(!c.reevaluate(&summary(), &["flow"]).unwrap().2);
        assert!(Committed::read(&dir.join("none")).unwrap().is_none());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
