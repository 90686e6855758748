//! CSV writers and readers for `metrics.csv`, `checks.csv`, `provenance.csv` and
//! `series_<name>.csv` (the csv crate does the quoting; numbers are written by [`fmt_num`] so
//! they round-trip, and read back bit for bit).
//!
//! Entry points: [`write_table`], [`table_text`], [`write_metrics`], [`read_metrics`], [`write_checks`], [`read_checks`],
//! [`write_provenance`], [`read_provenance`], [`write_series`].

use super::fmt_num;
use crate::study::check::CheckRow;
use crate::study::{Metric, Series};
use std::path::Path;

fn writer(path: &Path) -> Result<csv::Writer<std::fs::File>, String> {
    csv::Writer::from_path(path).map_err(|e| format!("{}: {e}", path.display()))
}

fn finish(mut w: csv::Writer<std::fs::File>, path: &Path) -> Result<(), String> {
    w.flush().map_err(|e| format!("{}: {e}", path.display()))
}

/// A CSV file of one `header` record and then `rows` (the csv crate does the quoting; the
/// caller writes numbers with [`fmt_num`]).
pub fn write_table<R, F>(path: &Path, header: &[&str], rows: R) -> Result<(), String>
where
    R: IntoIterator<Item = Vec<F>>,
    F: AsRef<[u8]>,
{
    let text = table_text(header, rows)?;
    std::fs::write(path, text).map_err(|e| format!("{}: {e}", path.display()))
}

/// The text [`write_table`] writes.
pub fn table_text<R, F>(header: &[&str], rows: R) -> Result<String, String>
where
    R: IntoIterator<Item = Vec<F>>,
    F: AsRef<[u8]>,
{
    let mut w = csv::Writer::from_writer(Vec::new());
    let e = |e: csv::Error| e.to_string();
    w.write_record(header).map_err(e)?;
    for row in rows {
        w.write_record(row).map_err(e)?;
    }
    let bytes = w.into_inner().map_err(|e| e.to_string())?;
    String::from_utf8(bytes).map_err(|e| e.to_string())
}

/// `case,metric,value`.
pub fn write_metrics(path: &Path, metrics: &[Metric]) -> Result<(), String> {
    let mut w = writer(path)?;
    let e = |e: csv::Error| format!("{}: {e}", path.display());
    w.write_record(["case", "metric", "value"]).map_err(e)?;
    for m in metrics {
        w.write_record([m.case.as_str(), m.name.as_str(), &fmt_num(m.value)])
            .map_err(e)?;
    }
    finish(w, path)
}

/// Reads a `metrics.csv` written by [`write_metrics`] (header `case,metric,value`).
pub fn read_metrics(path: &Path) -> Result<Vec<Metric>, String> {
    let at = |e: &dyn std::fmt::Display| format!("{}: {e}", path.display());
    let mut r = csv::Reader::from_path(path).map_err(|e| at(&e))?;
    let headers = r.headers().map_err(|e| at(&e))?.clone();
    if headers.iter().collect::<Vec<_>>() != ["case", "metric", "value"] {
        return Err(at(&format!(
            "header is `{}`, expected `case,metric,value`",
            headers.iter().collect::<Vec<_>>().join(",")
        )));
    }
    let mut out = Vec::new();
    for (i, rec) in r.records().enumerate() {
        let rec = rec.map_err(|e| at(&e))?;
        let value = rec[2]
            .parse::<f64>()
            .map_err(|e| at(&format!("line {}: value `{}`: {e}", i + 2, &rec[2])))?;
        out.push(Metric {
            case: rec[0].to_string(),
            name: rec[1].to_string(),
            value,
        });
    }
    Ok(out)
}

/// `key,value` rows: how a report was produced, for tools that must not parse `report.md`
/// (the baseline diff checks the profile and overrides; the summary shows the revision).
pub fn write_provenance(path: &Path, rows: &[(&str, String)]) -> Result<(), String> {
    let mut w = writer(path)?;
    let e = |e: csv::Error| format!("{}: {e}", path.display());
    w.write_record(["key", "value"]).map_err(e)?;
    for (k, v) in rows {
        w.write_record([*k, v.as_str()]).map_err(e)?;
    }
    finish(w, path)
}

/// Reads a `provenance.csv` into `(key, value)` pairs.
pub fn read_provenance(path: &Path) -> Result<Vec<(String, String)>, String> {
    let at = |e: &dyn std::fmt::Display| format!("{}: {e}", path.display());
    let mut r = csv::Reader::from_path(path).map_err(|e| at(&e))?;
    let mut out = Vec::new();
    for rec in r.records() {
        let rec = rec.map_err(|e| at(&e))?;
        if rec.len() != 2 {
            return Err(at(&"expected `key,value` rows"));
        }
        out.push((rec[0].to_string(), rec[1].to_string()));
    }
    Ok(out)
}

/// The columns of `checks.csv`, also the report's checks table.
pub const CHECK_COLUMNS: [&str; 7] = [
    "check",
    "case",
    "value",
    "rule",
    "target",
    "verdict",
    "reference",
];

/// `check,case,value,rule,target,verdict,reference`.
pub fn write_checks(path: &Path, rows: &[CheckRow]) -> Result<(), String> {
    let mut w = writer(path)?;
    let e = |e: csv::Error| format!("{}: {e}", path.display());
    w.write_record(CHECK_COLUMNS).map_err(e)?;
    for r in rows {
        w.write_record([
            r.check.as_str(),
            r.case.as_str(),
            &fmt_num(r.value),
            r.rule.as_str(),
            &fmt_num(r.target),
            r.verdict(),
            r.reference.as_str(),
        ])
        .map_err(e)?;
    }
    finish(w, path)
}

/// `case,<columns…>`.
pub fn write_series(path: &Path, s: &Series) -> Result<(), String> {
    let mut w = writer(path)?;
    let e = |e: csv::Error| format!("{}: {e}", path.display());
    let mut header = vec!["case".to_string()];
    header.extend(s.columns.iter().cloned());
    w.write_record(&header).map_err(e)?;
    for (case, row) in &s.rows {
        let mut rec = vec![case.clone()];
        rec.extend(row.iter().map(|v| fmt_num(*v)));
        w.write_record(&rec).map_err(e)?;
    }
    finish(w, path)
}

/// (pass, fail, inconclusive) counts of an existing `checks.csv`.
pub fn read_checks(path: &Path) -> Result<(usize, usize, usize), String> {
    let mut r = csv::Reader::from_path(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let headers = r
        .headers()
        .map_err(|e| format!("{}: {e}", path.display()))?
        .clone();
    let col = headers
        .iter()
        .position(|h| h == "verdict")
        .ok_or_else(|| format!("{}: no `verdict` column", path.display()))?;
    let (mut pass, mut fail, mut inconclusive) = (0, 0, 0);
    for rec in r.records() {
        let rec = rec.map_err(|e| format!("{}: {e}", path.display()))?;
        match rec.get(col) {
            Some("pass") => pass += 1,
            Some("inconclusive") => inconclusive += 1,
            _ => fail += 1,
        }
    }
    Ok((pass, fail, inconclusive))
}
