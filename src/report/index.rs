//! `DIR/index.md` and `DIR/index.html`: every registered study, its question and its checks
//! summary (read back from the `checks.csv` on disk, so the index also covers studies run
//! earlier), then the cross-study summary.
//!
//! `index.html` is one self-contained page (figures embedded, no script, no network): the
//! provenance of the reports (revisions, profiles, dates), the summary's section with the
//! claims table first, a table of contents, and one section per study, spliced from the
//! `section.html` each report directory holds (written with its `report.md` from the same
//! [`Document`](super::document::Document)). A registered study without a report gets a
//! section that says so. Both files are written through a temporary file and a rename, and
//! [`write_index`] can be called after every study.
//!
//! Entry points: [`write_index`], [`SECTION_FILE`], [`STYLE`].

use super::csv_out::{read_checks, read_provenance};
use super::html::escape;
use std::collections::BTreeSet;
use std::fmt::Write;
use std::path::Path;

/// The HTML section of a report directory, spliced into `index.html`.
pub const SECTION_FILE: &str = "section.html";

/// The page's style sheet: readable tables that scroll inside their box, figures that shrink
/// to the window, pass/fail colours that also differ in weight (not colour alone).
pub const STYLE: &str = r#"
:root { --ink: #1d1d1f; --muted: #5f6368; --rule: #d9d9de; --pass: #1b7f3b; --fail: #b3261e; --open: #8a5a00; }
* { box-sizing: border-box; }
body { margin: 0; font: 15px/1.5 "DejaVu Sans", "Liberation Sans", Arial, sans-serif; color: var(--ink); background: #f6f6f8; }
main { max-width: 1180px; margin: 0 auto; padding: 1.5rem 1rem 4rem; }
header h1 { margin: 0 0 .3rem; font-size: 1.8rem; }
.provenance { color: var(--muted); margin: 0 0 1rem; overflow-wrap: anywhere; }
section.study { background: #fff; border: 1px solid var(--rule); border-left: 6px solid var(--rule); border-radius: 6px; padding: .5rem 1.2rem 1rem; margin: 1.2rem 0; }
section.study.pass { border-left-color: var(--pass); }
section.study.fail { border-left-color: var(--fail); }
section h2 { margin: .6rem 0 .2rem; font-size: 1.45rem; }
section h3 { margin: 1.2rem 0 .3rem; font-size: 1.15rem; border-bottom: 1px solid var(--rule); }
section h4, section h5, section h6 { margin: 1rem 0 .3rem; font-size: 1rem; }
blockquote { margin: .3rem 0 .8rem; padding: .2rem .8rem; border-left: 3px solid var(--rule); color: var(--muted); font-style: italic; }
p, li { overflow-wrap: anywhere; }
code { font-family: "DejaVu Sans Mono", monospace; font-size: .88em; background: #f0f0f3; padding: 0 .2em; border-radius: 3px; }
pre { overflow-x: auto; background: #f0f0f3; padding: .6rem; border-radius: 4px; }
pre code { background: none; padding: 0; }
div.table { overflow-x: auto; margin: .4rem 0 .8rem; max-width: 100%; }
table { border-collapse: collapse; font-size: .9rem; }
th, td { border: 1px solid var(--rule); padding: .25rem .5rem; text-align: left; vertical-align: top; overflow-wrap: break-word; max-width: 38rem; }
th { background: #f0f0f3; white-space: nowrap; }
td.long { min-width: 24rem; }
td.longer { min-width: 36rem; }
td.pass { color: var(--pass); font-weight: 600; }
td.fail { color: var(--fail); font-weight: 700; background: #fdecea; }
td.open { color: var(--open); font-style: italic; }
figure { display: inline-block; vertical-align: top; width: calc(50% - 1rem); margin: .5rem .4rem; }
figure img, p img, td img { max-width: 100%; height: auto; border: 1px solid var(--rule); background: #fff; }
figcaption { font-size: .85rem; color: var(--muted); overflow-wrap: anywhere; }
p.picture { display: inline-block; vertical-align: top; width: calc(50% - 1rem); margin: .4rem; }
p.files { font-size: .85rem; color: var(--muted); border-top: 1px solid var(--rule); padding-top: .4rem; overflow-wrap: anywhere; }
details summary { cursor: pointer; color: var(--muted); }
nav table { width: 100%; background: #fff; }
@media (max-width: 760px) { figure, p.picture { width: 100%; } }
"#;

/// Writes `dir/index.md` and `dir/index.html` for `(id, question)` pairs.
pub fn write_index(dir: &Path, studies: &[(&str, &str)]) -> Result<(), String> {
    let mut md = String::from(
        "# esph study reports\n\n| study | question | checks | report |\n| --- | --- | --- | --- |\n",
    );
    for (id, question) in studies {
        let (status, link) = match counts(dir, id)? {
            Some(c) => (status_text(c, "**"), format!("[report]({id}/report.md)")),
            None => ("not run".into(), "—".into()),
        };
        let _ = writeln!(
            md,
            "| `{id}` | {} | {status} | {link} |",
            question.replace('|', "\\|")
        );
    }
    let claims = dir.join(crate::summary::SUMMARY_DIR).join("claims.csv");
    if claims.exists() {
        let (s, n, i) = crate::summary::claims::read_counts(&claims)?;
        let _ = writeln!(
            md,
            "\n## Across studies\n\n[Summary](summary/report.md): accuracy versus cost with \
             Pareto fronts, eSPH/SPH cost ratios, and the claims table — {s} supported, {n} not \
             supported, {i} inconclusive."
        );
    }
    md.push_str("\nThe same in one page, with every figure: [index.html](index.html).\n");
    replace(dir, "index.md", md.as_bytes())?;
    replace(dir, "index.html", page(dir, studies)?.as_bytes())
}

/// `(pass, fail)` of a study's `checks.csv`, `None` when it has no report.
fn counts(dir: &Path, id: &str) -> Result<Option<(usize, usize, usize)>, String> {
    let checks = dir.join(id).join("checks.csv");
    if checks.exists() {
        read_checks(&checks).map(Some)
    } else {
        Ok(None)
    }
}

/// The checks summary of `(pass, fail, inconclusive)`: "3/3 pass", "1 fail, 2/3 pass" (the
/// failures between `emphasis` marks), with ", 1 inconclusive" when any are.
fn status_text((pass, fail, inconclusive): (usize, usize, usize), emphasis: &str) -> String {
    let total = pass + fail + inconclusive;
    let mut s = if fail == 0 {
        format!("{pass}/{total} pass")
    } else {
        format!("{emphasis}{fail} fail{emphasis}, {pass}/{total} pass")
    };
    if inconclusive > 0 {
        s.push_str(&format!(", {inconclusive} inconclusive"));
    }
    s
}

/// Writes `dir/name` through a temporary file and a rename.
fn replace(dir: &Path, name: &str, contents: &[u8]) -> Result<(), String> {
    let tmp = dir.join(format!(".{name}.tmp-{}", std::process::id()));
    std::fs::write(&tmp, contents).map_err(|e| format!("{}: {e}", tmp.display()))?;
    std::fs::rename(&tmp, dir.join(name)).map_err(|e| format!("{name}: {e}"))
}

/// The provenance line: the revisions, profiles and dates of the reports on disk.
fn provenance(dir: &Path, studies: &[(&str, &str)]) -> Result<String, String> {
    let (mut revisions, mut profiles, mut dates) =
        (BTreeSet::new(), BTreeSet::new(), BTreeSet::new());
    for (id, _) in studies {
        let p = dir.join(id).join("provenance.csv");
        if !p.exists() {
            continue;
        }
        for (k, v) in read_provenance(&p)? {
            match k.as_str() {
                "git_revision" => revisions.insert(v),
                "profile" => profiles.insert(v),
                "date_utc" => dates.insert(v),
                _ => false,
            };
        }
    }
    let list = |s: &BTreeSet<String>| {
        s.iter()
            .map(|v| format!("<code>{}</code>", escape(v)))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let mut line = format!(
        "Revision {} · profile {} · reports written {} to {} · page written {}.",
        list(&revisions),
        list(&profiles),
        escape(dates.first().map_or("—", String::as_str)),
        escape(dates.last().map_or("—", String::as_str)),
        super::markdown::utc_now()
    );
    if revisions.len() > 1 || profiles.len() > 1 {
        line.push_str(
            " <strong>The reports come from different revisions or profiles: numbers across \
             studies are not from one run.</strong>",
        );
    }
    Ok(line)
}

/// The whole page.
fn page(dir: &Path, studies: &[(&str, &str)]) -> Result<String, String> {
    let mut h = String::from(
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n\
         <meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n\
         <title>esph study reports</title>\n<style>",
    );
    h.push_str(STYLE);
    h.push_str("</style>\n</head>\n<body>\n<main>\n<header>\n<h1>esph study reports</h1>\n");
    let _ = writeln!(
        h,
        "<p class=\"provenance\">{}</p>\n</header>",
        provenance(dir, studies)?
    );
    let summary = dir.join(crate::summary::SUMMARY_DIR).join(SECTION_FILE);
    match std::fs::read_to_string(&summary) {
        Ok(s) => h.push_str(&s),
        Err(_) => h.push_str(
            "<section id=\"summary\" class=\"study\"><h2>Summary across studies</h2>\
             <p>Not written yet: <code>esph run</code> or <code>esph report</code> writes it.</p></section>\n",
        ),
    }
    h.push_str("<nav id=\"contents\"><h2>Studies</h2><div class=\"table\"><table>\n<thead><tr><th>study</th><th>question</th><th>checks</th></tr></thead><tbody>\n");
    for (id, question) in studies {
        let (class, status) = match counts(dir, id)? {
            Some(c @ (_, 0, 0)) => ("pass", status_text(c, "")),
            Some(c @ (_, 0, _)) => ("open", status_text(c, "")),
            Some(c) => ("fail", status_text(c, "")),
            None => ("open", "not run".to_string()),
        };
        let _ = writeln!(
            h,
            "<tr><td><a href=\"#study-{id}\">{id}</a></td><td>{}</td><td class=\"{class}\">{status}</td></tr>",
            escape(question)
        );
    }
    h.push_str("</tbody></table></div></nav>\n");
    for (id, question) in studies {
        match std::fs::read_to_string(dir.join(id).join(SECTION_FILE)) {
            Ok(s) => h.push_str(&s),
            Err(_) => {
                let _ = writeln!(
                    h,
                    "<section id=\"study-{id}\" class=\"study\"><h2>{id}</h2>\
                     <blockquote class=\"question\">{}</blockquote><p>{}</p></section>",
                    escape(question),
                    if dir.join(id).join("checks.csv").exists() {
                        "This report was written before reports had an HTML section: run the study again."
                    } else {
                        "Not run."
                    }
                );
            }
        }
    }
    h.push_str("</main>\n</body>\n</html>\n");
    Ok(h)
}
