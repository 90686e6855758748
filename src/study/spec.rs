//! Study spec files: parsing, validation, profiles, overrides, and the resolved spec.
//!
//! The schema is documented in [the module above](super). [`StudySpec::load`] parses a file
//! and validates everything that can be checked without running (unknown top-level keys,
//! sweep keys against parameters, profile overrides, check rules, reference ids, baseline
//! entries);
//! [`StudySpec::resolve`] applies a profile and `--set` overrides and expands the sweeps into
//! cases. The resolved spec has a canonical text (sorted keys) and its FNV-1a hash, the
//! provenance fingerprint printed in each report.
//!
//! Entry points: [`StudySpec`], [`ResolvedSpec`], [`Reference`], [`fnv1a`].

use super::baseline::BaselineSpec;
use super::baseline_series::SeriesBaselineSpec;
use super::check::CheckSpec;
use super::lines::{KeyLines, line_at};
use super::overrides::{Override, conform, flatten, locate, lookup, set_leaf};
use super::ranges::Ranges;
use super::sweep::{SweepGroup, expand, sweep_values};
use super::{Case, InputError};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use toml::{Table, Value};

/// The profiles every spec must define.
pub const REQUIRED_PROFILES: [&str; 2] = ["quick", "full"];

/// A method variant compared by the study (documentation for the report).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MethodSpec {
    /// Short id used in metric names.
    pub id: String,
    /// What it is, with its citation.
    pub description: String,
}

/// External reference data under `reference/`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Reference {
    /// Id that checks name in `reference`.
    pub id: String,
    /// File name under `reference/`.
    pub file: String,
    /// Citation (paper, DOI, table).
    pub source: String,
    /// Column names with units.
    pub columns: Vec<String>,
}

/// A profile: overrides and an estimate of the run time.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Profile {
    /// Estimated wall time on 2 cores, seconds.
    pub estimated_runtime_s: f64,
    /// Parameter overrides (same shape as `[parameters]`).
    #[serde(default)]
    pub parameters: Table,
    /// Sweep overrides: `group → key → values`.
    #[serde(default)]
    pub sweep: Table,
    /// Sweep groups this profile leaves out (e.g. a costly group only `full` runs).
    #[serde(default)]
    pub skip: Vec<String>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSpec {
    question: String,
    #[serde(default)]
    setup: String,
    #[serde(default)]
    methods: Vec<MethodSpec>,
    parameters: Table,
    #[serde(default)]
    sweep: Table,
    profiles: BTreeMap<String, Profile>,
    #[serde(default)]
    references: Vec<Reference>,
    #[serde(default)]
    checks: Vec<CheckSpec>,
    #[serde(default)]
    baselines: Vec<BaselineSpec>,
    #[serde(default)]
    series_baselines: Vec<SeriesBaselineSpec>,
    #[serde(default)]
    ranges: Table,
}

/// A parsed, validated study file.
#[derive(Clone, Debug)]
pub struct StudySpec {
    /// File stem.
    pub id: String,
    /// The file.
    pub file: PathBuf,
    /// One-line question.
    pub question: String,
    /// Set-up description (markdown).
    pub setup: String,
    /// Method variants.
    pub methods: Vec<MethodSpec>,
    /// Base parameters.
    pub parameters: Table,
    /// Base sweep groups.
    pub sweep: Vec<SweepGroup>,
    /// Profiles by name.
    pub profiles: BTreeMap<String, Profile>,
    /// Reference data.
    pub references: Vec<Reference>,
    /// Checks.
    pub checks: Vec<CheckSpec>,
    /// Metrics gated against `tests/baselines/` (see [`super::baseline`]).
    pub baselines: Vec<BaselineSpec>,
    /// Curves gated against `tests/baselines/` (see [`super::baseline_series`]).
    pub series_baselines: Vec<SeriesBaselineSpec>,
    /// Declared ranges of the numeric parameters (see [`super::ranges`]).
    pub ranges: Ranges,
    /// The line of each key in the file, for error messages.
    pub lines: KeyLines,
}

/// A spec with one profile and the overrides applied, expanded into cases.
#[derive(Clone, Debug)]
pub struct ResolvedSpec {
    /// Study id.
    pub id: String,
    /// The file.
    pub file: PathBuf,
    /// Profile name.
    pub profile: String,
    /// The question.
    pub question: String,
    /// Set-up description.
    pub setup: String,
    /// Method variants.
    pub methods: Vec<MethodSpec>,
    /// Resolved parameters (sweeps not substituted).
    pub parameters: Table,
    /// Resolved sweep groups.
    pub sweep: Vec<SweepGroup>,
    /// Reference data, paths resolved against `reference_dir`.
    pub references: Vec<Reference>,
    /// Where reference files live.
    pub reference_dir: PathBuf,
    /// Checks.
    pub checks: Vec<CheckSpec>,
    /// The expanded cases.
    pub cases: Vec<Case>,
    /// The profile's run-time estimate.
    pub estimated_runtime_s: f64,
    /// The overrides given on the command line, as typed.
    pub overrides: Vec<String>,
    /// Canonical text of parameters, sweeps and checks (sorted keys).
    pub canonical: String,
    /// FNV-1a 64 of `canonical`, 16 hex digits.
    pub hash: String,
    /// Declared ranges of the numeric parameters.
    pub ranges: Ranges,
    /// The line of each key in the spec file, for error messages.
    pub lines: KeyLines,
}

impl StudySpec {
    /// Reads and validates `path` (the id is the file stem).
    pub fn load(path: &Path) -> Result<Self, InputError> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| InputError::file(path, format!("cannot read: {e}")))?;
        Self::parse(path, &text)
    }

    /// Parses and validates spec text as if read from `path`. Errors cite the line of the
    /// key they are about.
    pub fn parse(path: &Path, text: &str) -> Result<Self, InputError> {
        let lines = KeyLines::parse(text);
        Self::parse_inner(path, text, lines.clone()).map_err(|e| cite(&lines, e))
    }

    fn parse_inner(path: &Path, text: &str, lines: KeyLines) -> Result<Self, InputError> {
        let raw: RawSpec = toml::from_str(text).map_err(|e: toml::de::Error| {
            InputError::file(
                path,
                format!("invalid study file: {}", e.to_string().trim_end()),
            )
            .at_line(e.span().map(|s| line_at(text, s.start)))
        })?;
        let id = path
            .file_stem()
            .and_then(|s| s.to_str())
            .ok_or_else(|| InputError::file(path, "file name is not UTF-8"))?
            .to_string();
        let parameters = super::methods::expand(path, raw.parameters)?;
        let sweep = SweepGroup::parse_all(&raw.sweep, &parameters, path, "sweep")?;
        let ranges = Ranges::parse(&raw.ranges, &parameters, path)?;
        let spec = StudySpec {
            id,
            file: path.to_path_buf(),
            question: raw.question,
            setup: raw.setup,
            methods: raw.methods,
            parameters,
            sweep,
            profiles: raw.profiles,
            references: raw.references,
            checks: raw.checks,
            baselines: raw.baselines,
            series_baselines: raw.series_baselines,
            ranges,
            lines,
        };
        for p in REQUIRED_PROFILES {
            if !spec.profiles.contains_key(p) {
                return Err(InputError::key(
                    path,
                    format!("profiles.{p}"),
                    "missing: every study needs `quick` and `full` profiles",
                ));
            }
        }
        for (name, p) in &spec.profiles {
            if !(p.estimated_runtime_s.is_finite() && p.estimated_runtime_s >= 0.0) {
                return Err(InputError::key(
                    path,
                    format!("profiles.{name}.estimated_runtime_s"),
                    "must be a finite number of seconds ≥ 0",
                ));
            }
        }
        for (i, c) in spec.checks.iter().enumerate() {
            let key = format!("checks[{i}] ({})", c.name);
            c.validate().map_err(|m| InputError::key(path, &key, m))?;
            if let Some(p) = c.profiles.iter().find(|p| !spec.profiles.contains_key(*p)) {
                return Err(InputError::key(
                    path,
                    format!("{key}.profiles"),
                    format!(
                        "no profile `{p}`; profiles: {}",
                        spec.profiles.keys().cloned().collect::<Vec<_>>().join(", ")
                    ),
                ));
            }
            let known = spec.references.iter().any(|r| r.id == c.reference);
            if !known && !c.reference.starts_with("analytic:") {
                return Err(InputError::key(
                    path,
                    format!("{key}.reference"),
                    format!(
                        "`{}` is neither a [[references]] id nor `analytic: …`",
                        c.reference
                    ),
                ));
            }
        }
        for (i, b) in spec.baselines.iter().enumerate() {
            b.validate()
                .map_err(|m| InputError::key(path, format!("baselines[{i}] ({})", b.metric), m))?;
        }
        for (i, b) in spec.series_baselines.iter().enumerate() {
            b.validate().map_err(|m| {
                InputError::key(path, format!("series_baselines[{i}] ({})", b.series), m)
            })?;
        }
        for name in spec.profiles.keys() {
            spec.resolve(name, &[], Path::new("reference"))?;
        }
        Ok(spec)
    }

    /// Applies profile `profile` and the overrides, and expands the sweeps.
    pub fn resolve(
        &self,
        profile: &str,
        overrides: &[Override],
        reference_dir: &Path,
    ) -> Result<ResolvedSpec, InputError> {
        let file = &self.file;
        let prof = self.profiles.get(profile).ok_or_else(|| {
            let known = self.profiles.keys().cloned().collect::<Vec<_>>().join(", ");
            InputError::key(
                file,
                format!("profiles.{profile}"),
                format!("no such profile; defined: {known}"),
            )
        })?;
        let mut params = self.parameters.clone();
        let section = format!("profiles.{profile}.parameters");
        for (path, v) in flatten(&prof.parameters) {
            set_leaf(&mut params, &path, v, file, &section)
                .map_err(|e| cite(&self.lines, reword(e, &section)))?;
        }
        let mut groups = self.sweep.clone();
        for (gname, body) in &prof.sweep {
            let key = format!("profiles.{profile}.sweep.{gname}");
            let group = groups
                .iter_mut()
                .find(|g| &g.name == gname)
                .ok_or_else(|| {
                    InputError::key(
                        file,
                        &key,
                        format!(
                            "no sweep group `{gname}`; groups: {}",
                            group_names(&self.sweep)
                        ),
                    )
                })?;
            let Value::Table(body) = body else {
                return Err(cite(
                    &self.lines,
                    InputError::key(file, &key, "expected a table of `key = [values…]`"),
                ));
            };
            for (path, values) in flatten(body) {
                let values = sweep_values(&path, values, &params, file, &key)
                    .map_err(|e| cite(&self.lines, e))?;
                group.set(&path, values);
            }
        }
        for gname in &prof.skip {
            if !groups.iter().any(|g| &g.name == gname) {
                return Err(InputError::key(
                    file,
                    format!("profiles.{profile}.skip"),
                    format!(
                        "no sweep group `{gname}`; groups: {}",
                        group_names(&self.sweep)
                    ),
                ));
            }
        }
        groups.retain(|g| !prof.skip.contains(&g.name));
        for o in overrides.iter().filter(|o| o.path == "sweep") {
            keep_groups(o, &mut groups, &prof.skip, file)?;
        }
        for o in overrides.iter().filter(|o| o.path != "sweep") {
            apply_override(o, &mut params, &mut groups, file)?;
        }
        // Sweep values must still conform to the (possibly overridden) parameters.
        for g in &groups {
            for (path, values) in &g.keys {
                let existing = lookup(&params, path).expect("checked at parse");
                for v in values {
                    conform(existing, v.clone()).map_err(|m| {
                        InputError::key(file, format!("sweep.{}.{path}", g.name), m)
                    })?;
                }
            }
        }
        let cases = expand(&groups, &params, file, reference_dir)?;
        let checks: Vec<CheckSpec> = self
            .checks
            .iter()
            .filter(|c| c.profiles.is_empty() || c.profiles.iter().any(|p| p == profile))
            .cloned()
            .collect();
        let canonical = canonical_text(profile, &params, &groups, &checks);
        Ok(ResolvedSpec {
            id: self.id.clone(),
            file: file.clone(),
            profile: profile.to_string(),
            question: self.question.clone(),
            setup: self.setup.clone(),
            methods: self.methods.clone(),
            parameters: params,
            sweep: groups,
            references: self.references.clone(),
            reference_dir: reference_dir.to_path_buf(),
            checks,
            cases,
            estimated_runtime_s: prof.estimated_runtime_s,
            overrides: overrides
                .iter()
                .map(|o| format!("{}={}", o.path, o.raw))
                .collect(),
            hash: format!("{:016x}", fnv1a(canonical.as_bytes())),
            canonical,
            ranges: self.ranges.clone(),
            lines: self.lines.clone(),
        })
    }
}

impl ResolvedSpec {
    /// The path of a reference file by id.
    pub fn reference_path(&self, id: &str) -> Option<PathBuf> {
        self.references
            .iter()
            .find(|r| r.id == id)
            .map(|r| self.reference_dir.join(&r.file))
    }
}

/// The sections of a spec file whose keys an error can be about (an error about a `--set`
/// key names the key as typed, which is in no file).
const SECTIONS: [&str; 9] = [
    "parameters",
    "sweep",
    "profiles",
    "checks",
    "baselines",
    "series_baselines",
    "references",
    "ranges",
    "methods",
];

/// `e` citing the line of its key in the spec file, when the key is written there.
pub fn cite(lines: &KeyLines, e: InputError) -> InputError {
    if e.line.is_some() {
        return e;
    }
    let line = e
        .key
        .as_deref()
        .filter(|k| {
            SECTIONS
                .iter()
                .any(|s| k.strip_prefix(s).is_some_and(|r| r.starts_with(['.', '['])))
        })
        .and_then(|k| lines.line_of(k));
    e.at_line(line)
}

fn reword(mut e: InputError, section: &str) -> InputError {
    if e.message.starts_with("unknown key") {
        e.message =
            format!("overrides a parameter that does not exist in [parameters] (in [{section}])");
    }
    e
}

fn group_names(groups: &[SweepGroup]) -> String {
    groups
        .iter()
        .map(|g| g.name.as_str())
        .collect::<Vec<_>>()
        .join(", ")
}

/// `--set sweep=<group>,<group>…` (or a TOML array of names): keeps only the named sweep
/// groups, applied before every other override. Each name must be a group of the spec that
/// the profile runs.
fn keep_groups(
    o: &Override,
    groups: &mut Vec<SweepGroup>,
    skipped: &[String],
    file: &Path,
) -> Result<(), InputError> {
    let names: Vec<String> = match super::overrides::parse_value(&o.raw, &Value::Array(vec![])) {
        Ok(Value::Array(items)) => items
            .iter()
            .map(|v| v.as_str().map(str::to_string))
            .collect::<Option<_>>()
            .ok_or_else(|| {
                InputError::key(
                    file,
                    &o.path,
                    "expected group names: sweep=<group>,<group>…",
                )
            })?,
        _ => o.raw.split(',').map(|n| n.trim().to_string()).collect(),
    };
    let known = group_names(groups);
    for n in &names {
        if skipped.contains(n) {
            return Err(InputError::key(
                file,
                &o.path,
                format!("sweep group `{n}` is skipped by this profile; it runs: {known}"),
            ));
        }
        if n.is_empty() || !groups.iter().any(|g| &g.name == n) {
            return Err(InputError::key(
                file,
                &o.path,
                format!("no sweep group `{n}`; groups: {known}"),
            ));
        }
    }
    groups.retain(|g| names.contains(&g.name));
    Ok(())
}

/// One `--set`: `sweep.<group>.<key>=[…]` replaces a sweep list; any other path replaces a
/// parameter and pins it (a single-value list) in every group that sweeps it.
fn apply_override(
    o: &Override,
    params: &mut Table,
    groups: &mut [SweepGroup],
    file: &Path,
) -> Result<(), InputError> {
    let rekey = |mut e: InputError| {
        e.key = Some(o.path.clone());
        e
    };
    if let Some(rest) = o.path.strip_prefix("sweep.") {
        let (gname, path) = rest.split_once('.').ok_or_else(|| {
            InputError::key(file, &o.path, "expected sweep.<group>.<key>=[values…]")
        })?;
        let names = group_names(groups);
        let group = groups.iter_mut().find(|g| g.name == gname).ok_or_else(|| {
            InputError::key(
                file,
                &o.path,
                format!("no sweep group `{gname}`; groups: {names}"),
            )
        })?;
        let value = super::overrides::parse_value(&o.raw, &Value::Array(vec![]))
            .map_err(|m| InputError::key(file, &o.path, m))?;
        let values =
            sweep_values(path, value, params, file, &format!("sweep.{gname}")).map_err(rekey)?;
        group.set(path, values);
        return Ok(());
    }
    let existing = locate(params, &o.path, file, "parameters").map_err(rekey)?;
    let value = o
        .value(existing)
        .map_err(|m| InputError::key(file, &o.path, m))?;
    set_leaf(params, &o.path, value, file, "parameters").map_err(rekey)?;
    let new = lookup(params, &o.path).expect("just set").clone();
    for g in groups.iter_mut() {
        if g.keys.iter().any(|(k, _)| k == &o.path) {
            g.set(&o.path, vec![new.clone()]);
        }
    }
    Ok(())
}

/// Deterministic text of a value with sorted keys and round-trip floats.
pub fn canonical_value(v: &Value, out: &mut String) {
    match v {
        Value::String(s) => out.push_str(&format!("{s:?}")),
        Value::Integer(i) => out.push_str(&i.to_string()),
        Value::Float(f) => out.push_str(&format!("{f:?}")),
        Value::Boolean(b) => out.push_str(&b.to_string()),
        Value::Datetime(d) => out.push_str(&d.to_string()),
        Value::Array(a) => {
            out.push('[');
            for (i, x) in a.iter().enumerate() {
                if i > 0 {
                    out.push(',');
                }
                canonical_value(x, out);
            }
            out.push(']');
        }
        Value::Table(t) => {
            let mut keys: Vec<&String> = t.keys().collect();
            keys.sort();
            out.push('{');
            for (i, k) in keys.into_iter().enumerate() {
                if i > 0 {
                    out.push(',');
                }
                out.push_str(&format!("{k:?}="));
                canonical_value(&t[k], out);
            }
            out.push('}');
        }
    }
}

fn canonical_text(
    profile: &str,
    params: &Table,
    groups: &[SweepGroup],
    checks: &[CheckSpec],
) -> String {
    let mut s = format!("profile={profile:?}\nparameters=");
    canonical_value(&Value::Table(params.clone()), &mut s);
    s.push('\n');
    for g in groups {
        s.push_str(&format!("sweep.{:?}=", g.name));
        for (k, vals) in &g.keys {
            s.push_str(&format!("{k:?}:"));
            canonical_value(&Value::Array(vals.clone()), &mut s);
            s.push(';');
        }
        s.push('\n');
    }
    for c in checks {
        let v = Value::try_from(c).expect("checks serialise");
        s.push_str("check=");
        canonical_value(&v, &mut s);
        s.push('\n');
    }
    s
}

/// FNV-1a, 64 bit (Fowler, Noll & Vo): a small stable hash for provenance fingerprints.
pub fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

#[cfg(test)]
mod tests {
    use super::*;

    const SPEC: &str = r#"
question = "q"
[parameters]
kernel = "poly6"
h = 2.0
[parameters.lattice]
n = 4
[ranges]
h = "(0, 10]"
"lattice.n" = "[1, 8]"
[sweep.g]
h = [1.0, 2.0]
[profiles.quick]
estimated_runtime_s = 1.0
parameters = { lattice = { n = 2 } }
sweep.g = { h = [3.0] }
[profiles.full]
estimated_runtime_s = 10.0
[[checks]]
name = "c"
metric = "m"
rule = "<="
target = 1.0
why = "because"
reference = "analytic: none"
"#;

    fn spec() -> StudySpec {
        StudySpec::parse(Path::new("studies/x.toml"), SPEC).unwrap()
    }

    #[test]
    fn profiles_and_overrides() {
        let s = spec();
        let full = s.resolve("full", &[], Path::new("reference")).unwrap();
        assert_eq!(full.cases.len(), 2);
        let quick = s.resolve("quick", &[], Path::new("reference")).unwrap();
        assert_eq!(quick.cases.len(), 1);
        assert_eq!(quick.cases[0].label, "group=g;h=3");
        assert_eq!(quick.parameters["lattice"]["n"], Value::Integer(2));
        let o = [
            Override::parse("h=5").unwrap(),
            Override::parse("kernel=spiky").unwrap(),
        ];
        let r = s.resolve("full", &o, Path::new("reference")).unwrap();
        assert_eq!(r.cases.len(), 1, "a --set pins a swept key");
        assert_eq!(r.cases[0].params["h"], Value::Float(5.0));
        assert_eq!(r.cases[0].params["kernel"], Value::String("spiky".into()));
        assert_ne!(r.hash, full.hash);
        let o = [Override::parse("sweep.g.h=[1, 2, 3]").unwrap()];
        assert_eq!(
            s.resolve("full", &o, Path::new("reference"))
                .unwrap()
                .cases
                .len(),
            3
        );
    }

    #[test]
    fn a_profile_can_skip_a_group() {
        let text = SPEC.replace(
            "[profiles.full]\nestimated_runtime_s = 10.0\n",
            "[profiles.full]\nestimated_runtime_s = 10.0\nskip = [\"g\"]\n",
        );
        let s = StudySpec::parse(Path::new("studies/x.toml"), &text).unwrap();
        let full = s.resolve("full", &[], Path::new("reference")).unwrap();
        assert!(
            full.cases.iter().all(|c| c.group != "g"),
            "{:?}",
            full.cases
        );
        let bad = text.replace("skip = [\"g\"]", "skip = [\"zz\"]");
        let e = StudySpec::parse(Path::new("studies/x.toml"), &bad).unwrap_err();
        assert_eq!(e.key.as_deref(), Some("profiles.full.skip"), "{e}");
    }

    #[test]
    fn set_sweep_keeps_only_the_named_groups() {
        let text = SPEC.replace("[profiles.quick]", "[sweep.k]\nh = [7.0]\n[profiles.quick]");
        let s = StudySpec::parse(Path::new("studies/x.toml"), &text).unwrap();
        let resolve = |raw: &[&str]| {
            let o: Vec<Override> = raw.iter().map(|r| Override::parse(r).unwrap()).collect();
            s.resolve("full", &o, Path::new("reference"))
        };
        assert_eq!(resolve(&[]).unwrap().cases.len(), 3);
        let labels = |o: &[&str]| -> Vec<String> {
            let r = resolve(o).unwrap();
            r.cases.iter().map(|c| c.label.clone()).collect()
        };
        assert_eq!(labels(&["sweep=k"]), ["group=k;h=7"]);
        assert_eq!(labels(&["sweep=[\"k\"]"]), ["group=k;h=7"]);
        // The group selection comes first, whatever the order on the command line.
        assert_eq!(labels(&["sweep.k.h=[9]", "sweep=k"]), ["group=k;h=9"]);
        let e = resolve(&["sweep.g.h=[9]", "sweep=k"]).unwrap_err();
        assert!(e.to_string().contains("no sweep group `g`"), "{e}");
        assert_eq!(resolve(&["sweep=g,k"]).unwrap().cases.len(), 3);
        let e = resolve(&["sweep=g,zz"]).unwrap_err();
        assert_eq!(e.key.as_deref(), Some("sweep"), "{e}");
        assert!(
            e.to_string().contains("no sweep group `zz`; groups: g, k"),
            "{e}"
        );
        let skipping = text.replace(
            "[profiles.full]\nestimated_runtime_s = 10.0\n",
            "[profiles.full]\nestimated_runtime_s = 10.0\nskip = [\"g\"]\n",
        );
        let s = StudySpec::parse(Path::new("studies/x.toml"), &skipping).unwrap();
        let e = s
            .resolve(
                "full",
                &[Override::parse("sweep=g").unwrap()],
                Path::new("reference"),
            )
            .unwrap_err();
        assert!(e.to_string().contains("skipped by this profile"), "{e}");
    }

    #[test]
    fn a_check_can_be_judged_by_some_profiles_only() {
        let text = SPEC.replace(
            "reference = \"analytic: none\"\n",
            "reference = \"analytic: none\"\nprofiles = [\"full\"]\n",
        );
        let s = StudySpec::parse(Path::new("studies/x.toml"), &text).unwrap();
        let full = s.resolve("full", &[], Path::new("reference")).unwrap();
        let quick = s.resolve("quick", &[], Path::new("reference")).unwrap();
        assert_eq!(full.checks.len(), 1);
        assert!(quick.checks.is_empty());
        let plain = spec()
            .resolve("quick", &[], Path::new("reference"))
            .unwrap();
        assert_eq!(plain.checks.len(), 1);
        let bad = text.replace("profiles = [\"full\"]", "profiles = [\"fast\"]");
        let e = StudySpec::parse(Path::new("studies/x.toml"), &bad).unwrap_err();
        assert_eq!(e.key.as_deref(), Some("checks[0] (c).profiles"), "{e}");
    }

    #[test]
    fn bad_overrides_name_the_key() {
        let s = spec();
        for (o, key) in [
            ("nope=1", "nope"),
            ("h=\"x\"", "h"),
            ("lattice.n=1.5", "lattice.n"),
            ("sweep.zz.h=[1.0]", "sweep.zz.h"),
            ("sweep.g.h=[\"a\"]", "sweep.g.h"),
        ] {
            let e = s
                .resolve(
                    "quick",
                    &[Override::parse(o).unwrap()],
                    Path::new("reference"),
                )
                .unwrap_err();
            assert_eq!(e.key.as_deref(), Some(key), "{o}: {e}");
            assert!(e.to_string().contains("studies/x.toml"), "{e}");
        }
    }

    #[test]
    fn malformed_specs_are_rejected_with_the_key() {
        let p = Path::new("studies/x.toml");
        for (bad, needle) in [
            (SPEC.replace("question", "questio"), "questio"),
            (
                SPEC.replace("[profiles.full]\nestimated_runtime_s = 10.0\n", ""),
                "profiles.full",
            ),
            (
                SPEC.replace("n = 2 }", "m = 2 }"),
                "profiles.quick.parameters.lattice.m",
            ),
            (
                SPEC.replace("reference = \"analytic: none\"", "reference = \"ghia\""),
                "reference",
            ),
            (SPEC.replace("rule = \"<=\"", "rule = \"<\""), "rule"),
            (
                SPEC.replace("h = [1.0, 2.0]", "hh = [1.0, 2.0]"),
                "sweep.g.hh",
            ),
        ] {
            let e = StudySpec::parse(p, &bad).unwrap_err();
            assert!(
                e.to_string().contains(needle),
                "expected `{needle}` in: {e}"
            );
        }
    }

    #[test]
    fn fnv_reference_values() {
        assert_eq!(fnv1a(b""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(fnv1a(b"a"), 0xaf63_dc4c_8601_ec8c);
    }
}
