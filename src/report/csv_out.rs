//! CSV writers for `metrics.csv`, `checks.csv` and `series_<name>.csv` (the csv crate does
//! the quoting; numbers are written by [`fmt_num`] so they round-trip).
//!
//! Entry points: [`write_metrics`], [`write_checks`], [`write_series`], [`read_checks`].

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

/// `check,case,value,rule,target,verdict,reference`.
pub fn write_checks(path: &Path, rows: &[CheckRow]) -> Result<(), String> {
    let mut w = writer(path)?;
    let e = |e: csv::Error| format!("{}: {e}", path.display());
    w.write_record([
        "check",
        "case",
        "value",
        "rule",
        "target",
        "verdict",
        "reference",
    ])
    .map_err(e)?;
    for r in rows {
        w.write_record([
            r.check.as_str(),
            r.case.as_str(),
            &fmt_num(r.value),
            r.rule.as_str(),
            &fmt_num(r.target),
            if r.pass { "pass" } else { "fail" },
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

/// (pass, fail) counts of an existing `checks.csv`.
pub fn read_checks(path: &Path) -> Result<(usize, usize), String> {
    let mut r = csv::Reader::from_path(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let headers = r
        .headers()
        .map_err(|e| format!("{}: {e}", path.display()))?
        .clone();
    let col = headers
        .iter()
        .position(|h| h == "verdict")
        .ok_or_else(|| format!("{}: no `verdict` column", path.display()))?;
    let (mut pass, mut fail) = (0, 0);
    for rec in r.records() {
        let rec = rec.map_err(|e| format!("{}: {e}", path.display()))?;
        match rec.get(col) {
            Some("pass") => pass += 1,
            _ => fail += 1,
        }
    }
    Ok((pass, fail))
}
