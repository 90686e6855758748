//! Study reports: the stable files other tools and CI read.
//!
//! For each study, `DIR/<id>/` holds `report.md` (question, set-up, methods, checks with
//! verdicts and references, results, figures, provenance, resolved parameters),
//! `metrics.csv` (`case,metric,value`), `checks.csv`
//! (`check,case,value,rule,target,verdict,reference`), `provenance.csv` (`key,value`: revision,
//! profile, spec hash, overrides), `series_<name>.csv` (`case,<columns with units>`) and
//! `fig_<name>.svg` / `.png`, pictures `<name>.svg` / `.png`, and `section.html` (the study's
//! section of `DIR/index.html`, from the same [`document::Document`] as `report.md`);
//! `DIR/index.md` and `DIR/index.html` list every study with its checks summary. The formats
//! are described for users in `reports/README.md`.
//!
//! Entry points: [`write_study`] (all files of one study into a directory), [`index::write_index`],
//! [`plot::Figure`], [`Provenance`], [`fmt_num`], [`fmt_sig`].

pub mod csv_out;
pub mod document;
pub mod html;
pub mod index;
pub mod markdown;
pub mod plot;

use crate::study::cache::CaseOrigin;
use crate::study::check::CheckRow;
use crate::study::spec::ResolvedSpec;
use crate::study::{Case, CaseOutput, Metric, Series, Summary};
use std::path::Path;

/// Where and how a report was produced.
#[derive(Clone, Debug, PartialEq)]
pub struct Provenance {
    /// `git rev-parse HEAD` (with `-dirty` when the work tree differs), or `unknown`.
    pub git_revision: String,
    /// UTC date and time, ISO 8601.
    pub date_utc: String,
    /// Rayon threads used.
    pub threads: usize,
    /// Wall time of the whole study, seconds.
    pub wall_s: f64,
    /// Crate version.
    pub version: String,
    /// The binary's build identity, which case cache keys hold
    /// ([`crate::study::cache::build_id`]).
    pub build: String,
    /// The project root the specs and references were read from.
    pub root: String,
}

/// Everything a report is written from.
pub struct StudyReport<'a> {
    /// Resolved spec (profile, hash, overrides).
    pub spec: &'a ResolvedSpec,
    /// Cases in order.
    pub cases: &'a [Case],
    /// Outputs in case order.
    pub outputs: &'a [CaseOutput],
    /// Each case's key and whether its output was reused from the cache, in case order.
    pub origins: &'a [CaseOrigin],
    /// The case cache directory, when the run used one.
    pub cache_dir: Option<&'a Path>,
    /// The study's summary.
    pub summary: &'a Summary,
    /// Every metric (case metrics including `wall_s`, then derived metrics).
    pub metrics: &'a [Metric],
    /// Evaluated checks.
    pub checks: &'a [CheckRow],
    /// Provenance.
    pub provenance: &'a Provenance,
}

/// A number in shortest round-trip form, in exponent notation when very small or large.
pub fn fmt_num(v: f64) -> String {
    let a = v.abs();
    if v == 0.0 || !v.is_finite() || (1e-4..1e15).contains(&a) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

/// A number to `digits` significant digits, for tables meant to be read (CSV files keep
/// [`fmt_num`]'s full precision).
pub fn fmt_sig(v: f64, digits: usize) -> String {
    let a = v.abs();
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    if (1e-3..1e4).contains(&a) {
        let decimals = (digits as i32 - 1 - a.log10().floor() as i32).max(0) as usize;
        format!("{v:.decimals$}")
    } else {
        format!("{v:.prec$e}", prec = digits.saturating_sub(1))
    }
}

/// Merges series of the same name (case outputs in order, then the summary's, then each
/// figure's data) into one table each.
pub fn merged_series(outputs: &[CaseOutput], summary: &Summary) -> Result<Vec<Series>, String> {
    let mut merged: Vec<Series> = Vec::new();
    let figure_series: Vec<Series> = summary.figures.iter().map(|f| f.series()).collect();
    let all = outputs
        .iter()
        .flat_map(|o| o.series.iter())
        .chain(summary.series.iter())
        .chain(figure_series.iter());
    for s in all {
        if s.name.is_empty()
            || !s
                .name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
        {
            return Err(format!("series name `{}` must be [A-Za-z0-9_-]+", s.name));
        }
        if let Some((case, row)) = s.rows.iter().find(|(_, r)| r.len() != s.columns.len()) {
            return Err(format!(
                "series `{}`: row for case `{case}` has {} values for {} columns",
                s.name,
                row.len(),
                s.columns.len()
            ));
        }
        match merged.iter_mut().find(|m| m.name == s.name) {
            Some(m) if m.columns == s.columns => m.rows.extend(s.rows.iter().cloned()),
            Some(m) => {
                return Err(format!(
                    "series `{}` has columns {:?} and {:?} (a figure and a series may not share a name)",
                    s.name, m.columns, s.columns
                ));
            }
            None => merged.push(s.clone()),
        }
    }
    Ok(merged)
}

/// The rows of `provenance.csv`: the same facts as the report's provenance table.
fn provenance_rows(r: &StudyReport<'_>) -> Vec<(&'static str, String)> {
    let p = r.provenance;
    vec![
        ("study", r.spec.id.clone()),
        ("profile", r.spec.profile.clone()),
        ("overrides", r.spec.overrides.join("; ")),
        ("spec_hash", r.spec.hash.clone()),
        ("git_revision", p.git_revision.clone()),
        ("version", p.version.clone()),
        ("build", p.build.clone()),
        ("root", p.root.clone()),
        ("date_utc", p.date_utc.clone()),
        ("threads", p.threads.to_string()),
        ("wall_s", fmt_num(p.wall_s)),
        (
            "cached_cases",
            r.origins.iter().filter(|o| o.cached).count().to_string(),
        ),
    ]
}

/// Writes every file of one study report into `dir` (which must exist and be empty).
pub fn write_study(dir: &Path, r: &StudyReport<'_>) -> Result<(), String> {
    csv_out::write_metrics(&dir.join("metrics.csv"), r.metrics)?;
    csv_out::write_checks(&dir.join("checks.csv"), r.checks)?;
    csv_out::write_provenance(&dir.join("provenance.csv"), &provenance_rows(r))?;
    for s in merged_series(r.outputs, r.summary)? {
        csv_out::write_series(&dir.join(format!("series_{}.csv", s.name)), &s)?;
    }
    for f in &r.summary.figures {
        f.render_svg(&dir.join(format!("fig_{}.svg", f.name)))?;
        f.render_png(&dir.join(format!("fig_{}.png", f.name)))?;
    }
    let mut written = std::collections::BTreeSet::new();
    let mut claim = |name: String| -> Result<std::path::PathBuf, String> {
        let ok = !name.is_empty()
            && !name.starts_with('.')
            && name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.'));
        if !ok {
            return Err(format!("report file name `{name}` must be [A-Za-z0-9_.-]+"));
        }
        let path = dir.join(&name);
        if !written.insert(name.clone()) || path.exists() {
            return Err(format!("report file `{name}` is written twice"));
        }
        Ok(path)
    };
    for h in &r.summary.heat_maps {
        h.write_csv(&claim(format!("series_{}.csv", h.name))?)?;
        h.render_svg(&claim(format!("fig_{}.svg", h.name))?)?;
        h.render_png(&claim(format!("fig_{}.png", h.name))?)?;
    }
    let pictures = r.outputs.iter().flat_map(|o| o.pictures.iter());
    for p in pictures.chain(&r.summary.pictures) {
        p.render_svg(&claim(p.svg_file())?)?;
        p.render_png(&claim(p.png_file())?)?;
    }
    let case_files = r.outputs.iter().flat_map(|o| o.files.iter());
    for (name, contents) in case_files.chain(&r.summary.files) {
        let path = claim(name.clone())?;
        std::fs::write(path, contents).map_err(|e| format!("{name}: {e}"))?;
    }
    let doc = markdown::document(r);
    std::fs::write(dir.join("report.md"), doc.markdown()).map_err(|e| format!("report.md: {e}"))?;
    let mut files: Vec<String> = std::fs::read_dir(dir)
        .map_err(|e| format!("{}: {e}", dir.display()))?
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".csv"))
        .collect();
    files.sort();
    files.insert(0, "report.md".into());
    let prefix = format!("{}/", r.spec.id);
    let links = html::Links {
        dir,
        prefix: &prefix,
    };
    // A study with a failed check is red; one whose checks pass except inconclusive ones
    // is open, as in the index's contents table.
    let tone = if r.checks.iter().any(|c| c.failed()) {
        document::Tone::Fail
    } else if r.checks.iter().all(|c| c.pass) {
        document::Tone::Pass
    } else {
        document::Tone::Open
    };
    let section = html::section(&format!("study-{}", r.spec.id), &doc, &links, &files, tone);
    std::fs::write(dir.join(index::SECTION_FILE), section)
        .map_err(|e| format!("{}: {e}", index::SECTION_FILE))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_round_trip() {
        for v in [0.0, 1.5, 1e-12, -3.25e-7, 123456.0, 2e20, 0.1] {
            assert_eq!(fmt_num(v).parse::<f64>().unwrap(), v);
        }
        assert_eq!(fmt_num(1e-12), "1e-12");
        assert_eq!(fmt_num(0.25), "0.25");
        assert_eq!(fmt_num(f64::NAN), "NaN");
        assert_eq!(fmt_sig(0.012345, 3), "0.0123");
        assert_eq!(fmt_sig(1.5e-14, 2), "1.5e-14");
        assert_eq!(fmt_sig(123.456, 3), "123");
    }
}
