//! Time-series baselines: a curve of a report (a dam-break front, a decay history) compared
//! with the accepted curve after a bounded time shift, gated by the ensemble's spread of the
//! same distance. The scalar gate and its ensembles are [`super::baseline`]; this file adds
//! curves to it as one more gated metric per (case, curve).
//!
//! ```toml
//! [[series_baselines]]
//! series = "front"            # the report's series_front.csv
//! x = "T [1]"                 # its time column
//! y = "Z [1]"                 # the column compared
//! cases = "group=convergence" # `key=glob;…` selector (empty: every case of the file)
//! max_shift = 0.05            # the alignment: shifts |s| ≤ max_shift, in units of x
//! abs_tol = 1e-9              # floor of the tolerance, in units of y
//! spread_factor = 6.0         # tolerance ≥ 6 × the ensemble's RMS distance
//! why = "…"
//! ```
//!
//! **The distance** of a curve c from the accepted curve r, [`aligned_distance`]: for each
//! shift s on a grid of [`SHIFTS`] values in [−max_shift, max_shift], the RMS over r's samples
//! tᵢ with tᵢ + s inside c's range of r(tᵢ) − c(tᵢ + s), c linearly interpolated; the
//! distance is the smallest of these (and the shift that gives it). The shift is bounded, so a
//! timing error larger than `max_shift` cannot hide in the alignment: it shows as distance.
//! Fewer than half of r's samples overlapping at every shift gives an infinite distance.
//!
//! **The baseline** of a curve: the accepted curve r is member 0's (the run as specified,
//! [`crate::harness::ensemble`]), stored in `tests/baselines/<id>.<profile>.curves.csv`
//! (`case,series,x_column,y_column,x,y`); its row in the scalar baseline file is the metric
//! `curve.<series>.<y>` with value 0 (r's distance from itself), spread the RMS of the other
//! members' distances from r, and their count. A run's row is its distance from r, gated
//! like any ensemble row: `|d| ≤ max(abs_tol, spread_factor·spread)` is `unchanged`, a larger
//! one `regressed` (a curve has no better side). On the machine that measured it the run
//! is member 0 and its distance exactly 0.
//!
//! Entry points: [`SeriesBaselineSpec`], [`aligned_distance`], [`read_series`],
//! [`ensemble_curves`], [`current_distances`], [`Curve`], [`read_curves`], [`write_curves`].

use super::baseline::{BaselineRow, BaselineSpec, Direction, open_with_header};
use super::check::case_matches;
use super::{InputError, Metric};
use crate::report::fmt_num;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Number of shifts the alignment tries (odd, so that 0 is one of them).
pub const SHIFTS: usize = 81;

/// The header of a curves file.
pub const CURVES_HEADER: [&str; 6] = ["case", "series", "x_column", "y_column", "x", "y"];

/// One `[[series_baselines]]` entry of a study file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SeriesBaselineSpec {
    /// The series name (`series_<name>.csv` in the report).
    pub series: String,
    /// Its time (abscissa) column.
    pub x: String,
    /// The column compared.
    pub y: String,
    /// Case selector `key=glob;…`; empty selects every case of the series.
    #[serde(default)]
    pub cases: String,
    /// Largest time shift of the alignment, in units of `x`.
    pub max_shift: f64,
    /// Floor of the tolerance, in units of `y`.
    pub abs_tol: f64,
    /// Tolerance in ensemble RMS distances.
    pub spread_factor: f64,
    /// Why this curve is gated and why this alignment and tolerance.
    pub why: String,
}

impl SeriesBaselineSpec {
    /// Consistency of the entry itself.
    pub fn validate(&self) -> Result<(), String> {
        if !(self.max_shift.is_finite() && self.max_shift >= 0.0) {
            return Err(format!(
                "`max_shift` = {} must be finite and ≥ 0",
                self.max_shift
            ));
        }
        if !(self.abs_tol.is_finite() && self.abs_tol >= 0.0) {
            return Err(format!(
                "`abs_tol` = {} must be finite and ≥ 0",
                self.abs_tol
            ));
        }
        if !(self.spread_factor.is_finite()
            && self.spread_factor > 0.0
            && self.spread_factor <= 100.0)
        {
            return Err(format!(
                "`spread_factor` = {} must be in (0, 100]",
                self.spread_factor
            ));
        }
        if self.why.trim().is_empty() {
            return Err("`why` must say why this curve, this alignment and this tolerance".into());
        }
        Ok(())
    }

    /// The metric name of this curve's row in the baseline file: `curve.<series>.<y>`.
    pub fn metric(&self) -> String {
        format!("curve.{}.{}", self.series, self.y)
    }

    /// The equivalent scalar entry, which gates the distance metric.
    pub fn as_baseline(&self) -> BaselineSpec {
        BaselineSpec {
            metric: self.metric(),
            cases: String::new(),
            direction: Direction::Neither,
            abs_tol: self.abs_tol,
            rel_tol: 0.0,
            spread_factor: Some(self.spread_factor),
            why: self.why.clone(),
        }
    }
}

/// A curve: `(x, y)` samples in time order.
pub type Points = Vec<(f64, f64)>;

/// The value of `c` at `t` by linear interpolation, `None` outside its range.
fn interpolate(c: &[(f64, f64)], t: f64) -> Option<f64> {
    let (first, last) = (c.first()?, c.last()?);
    if t < first.0 || t > last.0 {
        return None;
    }
    let j = c.partition_point(|p| p.0 < t);
    if j == 0 || c[j].0 == t {
        return Some(c[j].1);
    }
    let (a, b) = (c[j - 1], c[j]);
    Some(a.1 + (b.1 - a.1) * (t - a.0) / (b.0 - a.0))
}

/// The distance of `c` from the reference `r` after the best shift in
/// `[−max_shift, max_shift]` (module doc): `(distance, shift)`.
pub fn aligned_distance(r: &[(f64, f64)], c: &[(f64, f64)], max_shift: f64) -> (f64, f64) {
    let mut best: (f64, f64) = (f64::INFINITY, 0.0);
    let half = (SHIFTS / 2) as f64;
    for k in 0..SHIFTS {
        let s = max_shift * (k as f64 - half) / half;
        let (mut sum, mut n) = (0.0, 0usize);
        for &(t, y) in r {
            if let Some(v) = interpolate(c, t + s) {
                sum += (y - v).powi(2);
                n += 1;
            }
        }
        if 2 * n < r.len() || n == 0 {
            continue;
        }
        let d = (sum / n as f64).sqrt();
        if d < best.0 || (d == best.0 && s.abs() < best.1.abs()) {
            best = (d, s);
        }
    }
    best
}

/// The curves of column `y` against `x` in a report's `series_<name>.csv`, per case (in
/// file order; rows of a case in time order as written).
pub fn read_series(path: &Path, x: &str, y: &str) -> Result<BTreeMap<String, Points>, String> {
    let err = |m: String| format!("{}: {m}", path.display());
    let mut r = csv::Reader::from_path(path).map_err(|e| err(e.to_string()))?;
    let headers = r.headers().map_err(|e| err(e.to_string()))?.clone();
    let col = |name: &str| {
        headers.iter().position(|h| h == name).ok_or_else(|| {
            err(format!(
                "no column `{name}` (columns: {})",
                headers.iter().collect::<Vec<_>>().join(", ")
            ))
        })
    };
    let (ix, iy) = (col(x)?, col(y)?);
    let mut out: BTreeMap<String, Points> = BTreeMap::new();
    for rec in r.records() {
        let rec = rec.map_err(|e| err(e.to_string()))?;
        let num = |i: usize| {
            rec[i]
                .parse::<f64>()
                .map_err(|e| err(format!("`{}`: {e}", &rec[i])))
        };
        let (vx, vy) = (num(ix)?, num(iy)?);
        if vx.is_finite() && vy.is_finite() {
            out.entry(rec[0].to_string()).or_default().push((vx, vy));
        }
    }
    Ok(out)
}

/// An accepted curve.
#[derive(Clone, Debug, PartialEq)]
pub struct Curve {
    /// Case label.
    pub case: String,
    /// Series name.
    pub series: String,
    /// Time column.
    pub x_column: String,
    /// Compared column.
    pub y_column: String,
    /// The samples.
    pub points: Points,
}

/// `tests/baselines/<id>.<profile>.curves.csv` under `dir`.
pub fn curves_path(dir: &Path, study: &str, profile: &str) -> PathBuf {
    dir.join(format!("{study}.{profile}.curves.csv"))
}

/// Reads a curves file; a missing file has no curves.
pub fn read_curves(path: &Path) -> Result<Vec<Curve>, InputError> {
    if !path.exists() {
        return Ok(Vec::new());
    }
    let err = |m: String| InputError::file(path, m);
    let mut r = open_with_header(path, &CURVES_HEADER)?;
    let mut curves: Vec<Curve> = Vec::new();
    for (i, rec) in r.records().enumerate() {
        let rec = rec.map_err(|e| err(format!("line {}: {e}", i + 2)))?;
        let num = |c: usize| {
            rec[c]
                .parse::<f64>()
                .map_err(|e| err(format!("line {}: `{}`: {e}", i + 2, &rec[c])))
        };
        let point = (num(4)?, num(5)?);
        let same = curves.last().is_some_and(|c| {
            c.case == rec[0] && c.series == rec[1] && c.x_column == rec[2] && c.y_column == rec[3]
        });
        match curves.last_mut() {
            Some(c) if same => c.points.push(point),
            _ => curves.push(Curve {
                case: rec[0].to_string(),
                series: rec[1].to_string(),
                x_column: rec[2].to_string(),
                y_column: rec[3].to_string(),
                points: vec![point],
            }),
        }
    }
    Ok(curves)
}

/// Writes a curves file (through a temporary file and a rename).
pub fn write_curves(path: &Path, curves: &[Curve]) -> Result<(), String> {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    }
    let tmp = path.with_extension(format!("tmp-{}", std::process::id()));
    let e = |e: csv::Error| format!("{}: {e}", tmp.display());
    let mut w = csv::Writer::from_path(&tmp).map_err(e)?;
    w.write_record(CURVES_HEADER).map_err(e)?;
    for c in curves {
        for &(x, y) in &c.points {
            w.write_record([
                c.case.as_str(),
                c.series.as_str(),
                c.x_column.as_str(),
                c.y_column.as_str(),
                &fmt_num(x),
                &fmt_num(y),
            ])
            .map_err(e)?;
        }
    }
    w.flush().map_err(|e| format!("{}: {e}", tmp.display()))?;
    drop(w);
    std::fs::rename(&tmp, path).map_err(|e| format!("{}: {e}", path.display()))
}

/// The selected curves of one entry in a report directory, per case.
fn selected(spec: &SeriesBaselineSpec, report: &Path) -> Result<BTreeMap<String, Points>, String> {
    let file = report.join(format!("series_{}.csv", spec.series));
    let mut all = read_series(&file, &spec.x, &spec.y)?;
    all.retain(|case, _| case_matches(&spec.cases, case));
    if all.is_empty() {
        return Err(format!(
            "{}: no case of `{}` matches `{}`",
            file.display(),
            spec.series,
            spec.cases
        ));
    }
    Ok(all)
}

/// The accepted curves and baseline rows an ensemble proposes (`esph baseline ensemble`):
/// `reports[m]` is member m's report directory of the study; member 0's curves become the
/// accepted ones, and each row's spread is the RMS of the other members' distances from
/// them (module doc).
pub fn ensemble_curves(
    specs: &[SeriesBaselineSpec],
    reports: &[PathBuf],
) -> Result<(Vec<Curve>, Vec<BaselineRow>), String> {
    let mut curves = Vec::new();
    let mut rows = Vec::new();
    for spec in specs {
        let members: Vec<BTreeMap<String, Points>> = reports
            .iter()
            .map(|r| selected(spec, r))
            .collect::<Result<_, _>>()?;
        for (case, reference) in &members[0] {
            let mut sum = 0.0;
            for (m, other) in members.iter().enumerate().skip(1) {
                let c = other.get(case).ok_or_else(|| {
                    format!(
                        "member {m} has no `{}` curve for {case}, member 0 has",
                        spec.series
                    )
                })?;
                let (d, _) = aligned_distance(reference, c, spec.max_shift);
                if !d.is_finite() {
                    return Err(format!(
                        "member {m}'s `{}` curve of {case} overlaps member 0's on fewer than \
                         half of its samples at every shift",
                        spec.series
                    ));
                }
                sum += d * d;
            }
            let n = reports.len();
            rows.push(BaselineRow {
                case: case.clone(),
                metric: spec.metric(),
                value: 0.0,
                abs_tol: spec.abs_tol,
                rel_tol: 0.0,
                spread_factor: spec.spread_factor,
                spread: (sum / (n - 1) as f64).sqrt(),
                members: n as u64,
            });
            curves.push(Curve {
                case: case.clone(),
                series: spec.series.clone(),
                x_column: spec.x.clone(),
                y_column: spec.y.clone(),
                points: reference.clone(),
            });
        }
    }
    Ok((curves, rows))
}

/// The distance metrics of a report's curves from the accepted ones (`esph baseline
/// diff`): one [`Metric`] `curve.<series>.<y>` per selected case of the run, NaN for a case
/// without an accepted curve (its row is then `new`, or `regressed` against an accepted row
/// whose curve was deleted). An accepted curve the run no longer produces gives no metric,
/// so its row is `missing`.
pub fn current_distances(
    specs: &[SeriesBaselineSpec],
    report: &Path,
    accepted: &[Curve],
) -> Result<Vec<Metric>, String> {
    let mut out = Vec::new();
    for spec in specs {
        let now = selected(spec, report)?;
        for (case, points) in &now {
            let Some(r) = accepted
                .iter()
                .find(|c| &c.case == case && c.series == spec.series && c.y_column == spec.y)
            else {
                out.push(Metric {
                    case: case.clone(),
                    name: spec.metric(),
                    value: f64::NAN,
                });
                continue;
            };
            out.push(Metric {
                case: case.clone(),
                name: spec.metric(),
                value: aligned_distance(&r.points, points, spec.max_shift).0,
            });
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn curve(f: impl Fn(f64) -> f64, t0: f64, t1: f64, n: usize) -> Points {
        (0..n)
            .map(|i| {
                let t = t0 + (t1 - t0) * i as f64 / (n - 1) as f64;
                (t, f(t))
            })
            .collect()
    }

    #[test]
    fn a_curve_is_at_distance_zero_from_itself_and_a_shift_within_the_bound_is_aligned() {
        let r = curve(|t| (3.0 * t).sin(), 0.0, 2.0, 201);
        assert_eq!(aligned_distance(&r, &r, 0.1), (0.0, 0.0));
        let late = curve(|t| (3.0 * (t - 0.05)).sin(), 0.0, 2.0, 201);
        let (d, s) = aligned_distance(&r, &late, 0.1);
        assert!(d < 2e-3 && (s - 0.05).abs() < 2e-3, "{d} {s}");
        let (unaligned, _) = aligned_distance(&r, &late, 0.0);
        assert!(unaligned > 0.09, "{unaligned}");
        let too_late = curve(|t| (3.0 * (t - 0.3)).sin(), 0.0, 2.0, 201);
        let (d, s) = aligned_distance(&r, &too_late, 0.1);
        assert!(
            d > 0.3 && (s - 0.1).abs() < 1e-12,
            "a timing error past the bound shows: {d} {s}"
        );
    }

    #[test]
    fn an_offset_is_its_rms_and_disjoint_curves_are_infinitely_far() {
        let r = curve(|t| t, 0.0, 1.0, 11);
        let up = curve(|t| t + 0.25, 0.0, 1.0, 11);
        let (d, _) = aligned_distance(&r, &up, 0.0);
        assert!((d - 0.25).abs() < 1e-12, "{d}");
        let elsewhere = curve(|t| t, 5.0, 6.0, 11);
        assert_eq!(aligned_distance(&r, &elsewhere, 0.5).0, f64::INFINITY);
    }

    #[test]
    fn ensembles_and_diffs_of_report_curves() {
        let dir = std::env::temp_dir().join(format!("esph-curves-unit-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let write = |m: usize, offset: f64| {
            let d = dir.join(format!("m{m}"));
            std::fs::create_dir_all(&d).unwrap();
            let mut s = String::from("case,T [1],Z [1]\n");
            for i in 0..=20 {
                let t = i as f64 * 0.1;
                s.push_str(&format!("group=a,{t},{}\n", t * t + offset));
                s.push_str(&format!("group=b,{t},{}\n", t));
            }
            std::fs::write(d.join("series_front.csv"), s).unwrap();
            d
        };
        let reports = vec![write(0, 0.0), write(1, 0.01), write(2, -0.01)];
        let spec = SeriesBaselineSpec {
            series: "front".into(),
            x: "T [1]".into(),
            y: "Z [1]".into(),
            cases: "group=a".into(),
            max_shift: 0.0,
            abs_tol: 0.0,
            spread_factor: 6.0,
            why: "w".into(),
        };
        let (curves, rows) = ensemble_curves(std::slice::from_ref(&spec), &reports).unwrap();
        assert_eq!(curves.len(), 1, "group=b is not selected");
        assert_eq!(rows[0].metric, "curve.front.Z [1]");
        assert!((rows[0].spread - 0.01).abs() < 1e-12, "{}", rows[0].spread);
        assert!((rows[0].tolerance() - 0.06).abs() < 1e-12);
        let file = dir.join("b.quick.curves.csv");
        write_curves(&file, &curves).unwrap();
        assert_eq!(read_curves(&file).unwrap(), curves);
        let far = write(3, 0.1);
        let d = current_distances(std::slice::from_ref(&spec), &far, &curves).unwrap();
        assert_eq!(d.len(), 1);
        assert!((d[0].value - 0.1).abs() < 1e-12, "{}", d[0].value);
        let same = current_distances(std::slice::from_ref(&spec), &reports[0], &curves).unwrap();
        assert_eq!(same[0].value, 0.0);
        let mut bad = spec.clone();
        bad.spread_factor = 0.0;
        assert!(bad.validate().unwrap_err().contains("spread_factor"));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
