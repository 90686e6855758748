//! A [`Document`] as HTML: the section of one study (or of the summary) in `index.html`.
//!
//! Self-contained: every figure is embedded as a `data:` URI (the smaller of its SVG and
//! PNG — vector line figures stay SVG, dense field pictures travel as PNG) and links to its
//! files; tables scroll inside their own box so the page never gets wider than the window; no
//! script. The study's results text ([`Block::Markdown`]) is the only Markdown read here; it
//! is turned into HTML by a converter for the subset studies write (headings, paragraphs,
//! pipe tables, lists, quotes, fenced code, images, links, `code`, **bold**, *emphasis*).
//!
//! Entry points: [`section`], [`Links`], [`escape`], [`base64`].

use super::document::{Block, Document, FigureRef, Table, Tone};
use std::fmt::Write;
use std::path::Path;

/// How links and images of a section are resolved.
pub struct Links<'a> {
    /// The directory the document's files are in (images are read from it).
    pub dir: &'a Path,
    /// The prefix that makes a file name relative to `index.html` (`dam-break/`).
    pub prefix: &'a str,
}

/// Escapes text for HTML content and attribute values.
pub fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            _ => out.push(c),
        }
    }
    out
}

/// Standard base64 (RFC 4648 §4) with padding.
pub fn base64(bytes: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for chunk in bytes.chunks(3) {
        let b = [
            chunk[0],
            *chunk.get(1).unwrap_or(&0),
            *chunk.get(2).unwrap_or(&0),
        ];
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        for k in 0..4 {
            if k <= chunk.len() {
                out.push(A[((n >> (18 - 6 * k)) & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

impl Links<'_> {
    /// Whether `target` is a relative path (not a URL, an anchor, an absolute path or data).
    fn relative(target: &str) -> bool {
        !(target.contains("://")
            || target.starts_with('#')
            || target.starts_with('/')
            || target.starts_with("data:"))
    }

    /// Whether `target` is a file of this report (relative, and not out of its directory).
    fn local(target: &str) -> bool {
        Self::relative(target) && !target.split('/').any(|p| p == "..")
    }

    /// A link target relative to `index.html`: the prefix joined to a relative path, with
    /// each `../` taking back one directory of the prefix (the VTK series of a report,
    /// `../vtk/<study>/…`, is `vtk/<study>/…` from `index.html`).
    fn href(&self, target: &str) -> String {
        if !Self::relative(target) {
            return target.to_string();
        }
        let mut dirs: Vec<&str> = self.prefix.split('/').filter(|d| !d.is_empty()).collect();
        let mut rest = target;
        while let Some(r) = rest.strip_prefix("../") {
            if dirs.pop().is_none() {
                return target.to_string();
            }
            rest = r;
        }
        dirs.iter().map(|d| format!("{d}/")).collect::<String>() + rest
    }

    /// The image `src` as a `data:` URI (the smaller of an SVG and its PNG twin), or the
    /// file's path when it cannot be read — which the browser then shows as broken.
    fn image(&self, src: &str) -> String {
        if !Self::local(src) {
            return src.to_string();
        }
        let path = self.dir.join(src);
        let twin = src
            .strip_suffix(".svg")
            .map(|stem| self.dir.join(format!("{stem}.png")));
        let size = |p: &Path| std::fs::metadata(p).map(|m| m.len()).ok();
        let chosen = match (&twin, size(&path)) {
            (Some(png), Some(svg_len)) if size(png).is_some_and(|l| l < svg_len) => png.clone(),
            _ => path,
        };
        let mime = match chosen.extension().and_then(|e| e.to_str()) {
            Some("svg") => "image/svg+xml",
            Some("png") => "image/png",
            Some("jpg" | "jpeg") => "image/jpeg",
            _ => return self.href(src),
        };
        match std::fs::read(&chosen) {
            Ok(bytes) => format!("data:{mime};base64,{}", base64(&bytes)),
            Err(_) => self.href(src),
        }
    }
}

/// Inline Markdown (`` `code` ``, `**bold**`, `*emphasis*`, `[links](x)`, `![images](x)`) as HTML.
pub fn inline(s: &str, links: &Links<'_>) -> String {
    let c: Vec<char> = s.chars().collect();
    let mut out = String::new();
    let (mut bold, mut em) = (false, false);
    let find = |from: usize, pat: &str| -> Option<usize> {
        let p: Vec<char> = pat.chars().collect();
        (from..c.len().saturating_sub(p.len() - 1)).find(|&k| c[k..k + p.len()] == p[..])
    };
    let text = |a: usize, b: usize| c[a..b].iter().collect::<String>();
    let mut i = 0;
    while i < c.len() {
        match c[i] {
            '\\' if i + 1 < c.len() => {
                out.push_str(&escape(&c[i + 1].to_string()));
                i += 2;
            }
            '`' => match find(i + 1, "`") {
                Some(j) => {
                    let _ = write!(out, "<code>{}</code>", escape(&text(i + 1, j)));
                    i = j + 1;
                }
                None => {
                    out.push('`');
                    i += 1;
                }
            },
            '!' if c.get(i + 1) == Some(&'[') => {
                match find(i + 2, "](").and_then(|m| find(m + 2, ")").map(|e| (m, e))) {
                    Some((m, e)) => {
                        let (alt, src) = (text(i + 2, m), text(m + 2, e));
                        let _ = write!(
                            out,
                            "<a href=\"{}\"><img src=\"{}\" alt=\"{}\"></a>",
                            escape(&links.href(&src)),
                            links.image(&src),
                            escape(&alt)
                        );
                        i = e + 1;
                    }
                    None => {
                        out.push('!');
                        i += 1;
                    }
                }
            }
            '[' => match find(i + 1, "](").and_then(|m| find(m + 2, ")").map(|e| (m, e))) {
                Some((m, e)) => {
                    let _ = write!(
                        out,
                        "<a href=\"{}\">{}</a>",
                        escape(&links.href(&text(m + 2, e))),
                        inline(&text(i + 1, m), links)
                    );
                    i = e + 1;
                }
                None => {
                    out.push('[');
                    i += 1;
                }
            },
            '*' if c.get(i + 1) == Some(&'*') => {
                if bold || find(i + 2, "**").is_some() {
                    out.push_str(if bold { "</strong>" } else { "<strong>" });
                    bold = !bold;
                } else {
                    out.push_str("**");
                }
                i += 2;
            }
            '*' => {
                let opens = !em
                    && c.get(i + 1).is_some_and(|n| !n.is_whitespace())
                    && (i + 1..c.len()).any(|k| {
                        c[k] == '*' && c.get(k + 1) != Some(&'*') && !c[k - 1].is_whitespace()
                    });
                if em || opens {
                    out.push_str(if em { "</em>" } else { "<em>" });
                    em = !em;
                } else {
                    out.push('*');
                }
                i += 1;
            }
            ch => {
                out.push_str(&escape(&ch.to_string()));
                i += 1;
            }
        }
    }
    if em {
        out.push_str("</em>");
    }
    if bold {
        out.push_str("</strong>");
    }
    out
}

/// Cells with more text than these are `long` and `longer`: the page's style gives them a
/// minimum width, so a table of justifications scrolls sideways instead of wrapping every
/// row into a narrow, very tall column.
const LONG_CELL: [usize; 2] = [120, 360];

/// The cell's `class` attribute: its tone, and `long` or `longer` for a long text.
fn cell_class(t: Tone, text: &str) -> String {
    let tone = match t {
        Tone::Plain => None,
        Tone::Pass => Some("pass"),
        Tone::Fail => Some("fail"),
        Tone::Open => Some("open"),
    };
    let n = text.chars().count();
    let long = if n > LONG_CELL[1] {
        Some("longer")
    } else {
        (n > LONG_CELL[0]).then_some("long")
    };
    let classes: Vec<&str> = tone.into_iter().chain(long).collect();
    if classes.is_empty() {
        String::new()
    } else {
        format!(" class=\"{}\"", classes.join(" "))
    }
}

fn table(out: &mut String, t: &Table, links: &Links<'_>) {
    out.push_str("<div class=\"table\"><table>\n<thead><tr>");
    for h in &t.header {
        let _ = write!(out, "<th>{}</th>", inline(h, links));
    }
    out.push_str("</tr></thead>\n<tbody>\n");
    for r in &t.rows {
        out.push_str("<tr>");
        for c in r {
            let _ = write!(
                out,
                "<td{}>{}</td>",
                cell_class(c.tone, &c.text),
                inline(&c.text, links)
            );
        }
        out.push_str("</tr>\n");
    }
    out.push_str("</tbody></table></div>\n");
}

fn figure(out: &mut String, f: &FigureRef, links: &Links<'_>) {
    let mut files = Vec::new();
    if let Some(d) = &f.data {
        files.push(format!(
            "data: <a href=\"{}\">{}</a>",
            escape(&links.href(d)),
            escape(d)
        ));
    }
    files.push(format!(
        "<a href=\"{}\">SVG</a>",
        escape(&links.href(&f.svg))
    ));
    files.push(format!(
        "<a href=\"{}\">PNG</a>",
        escape(&links.href(&f.png))
    ));
    let _ = write!(
        out,
        "<figure><a href=\"{}\"><img src=\"{}\" alt=\"{}\"></a>\n<figcaption><em>{}</em> — {}{}</figcaption></figure>\n",
        escape(&links.href(&f.svg)),
        links.image(&f.svg),
        escape(&f.title),
        inline(&f.title, links),
        files.join(" · "),
        if f.note.trim().is_empty() {
            String::new()
        } else {
            format!(" {}", inline(f.note.trim(), links))
        }
    );
}

/// Splits a pipe-table row into its cells (`\|` is a literal bar).
fn row_cells(line: &str) -> Vec<String> {
    let mut cells = vec![String::new()];
    let mut chars = line.trim().chars().peekable();
    while let Some(ch) = chars.next() {
        match ch {
            '\\' if chars.peek() == Some(&'|') => {
                cells.last_mut().expect("one cell").push_str("\\|");
                chars.next();
            }
            '|' => cells.push(String::new()),
            _ => cells.last_mut().expect("one cell").push(ch),
        }
    }
    if line.trim().starts_with('|') {
        cells.remove(0);
    }
    if line.trim().ends_with('|') && !line.trim().ends_with("\\|") {
        cells.pop();
    }
    cells.into_iter().map(|c| c.trim().to_string()).collect()
}

fn is_separator(line: &str) -> bool {
    let t = line.trim();
    t.starts_with('|') && t.contains("---") && t.chars().all(|c| matches!(c, '|' | '-' | ':' | ' '))
}

fn starts_block(line: &str) -> bool {
    let t = line.trim_start();
    t.starts_with('#')
        || t.starts_with('|')
        || t.starts_with("```")
        || t.starts_with("- ")
        || t.starts_with("> ")
}

/// The Markdown subset studies write, as HTML (headings shifted down by `shift`).
pub fn markdown(md: &str, links: &Links<'_>, shift: u8) -> String {
    let lines: Vec<&str> = md.lines().collect();
    let mut out = String::new();
    let mut i = 0;
    while i < lines.len() {
        let line = lines[i];
        let t = line.trim();
        if t.is_empty() {
            i += 1;
        } else if let Some(lang) = t.strip_prefix("```") {
            let mut j = i + 1;
            let mut code = String::new();
            while j < lines.len() && !lines[j].trim().starts_with("```") {
                code.push_str(lines[j]);
                code.push('\n');
                j += 1;
            }
            let _ = writeln!(
                out,
                "<pre><code class=\"{}\">{}</code></pre>",
                escape(lang.trim()),
                escape(&code)
            );
            i = j + 1;
        } else if t.starts_with('#') {
            let level = t.chars().take_while(|&c| c == '#').count().min(6) as u8;
            let h = (level + shift).min(6);
            let _ = writeln!(
                out,
                "<h{h}>{}</h{h}>",
                inline(t[level as usize..].trim(), links)
            );
            i += 1;
        } else if t.starts_with('|') && i + 1 < lines.len() && is_separator(lines[i + 1]) {
            let mut tab = Table {
                header: row_cells(t),
                rows: Vec::new(),
            };
            let mut j = i + 2;
            while j < lines.len() && lines[j].trim().starts_with('|') {
                tab.rows
                    .push(row_cells(lines[j]).into_iter().map(Into::into).collect());
                j += 1;
            }
            table(&mut out, &tab, links);
            i = j;
        } else if t.starts_with("> ") {
            let mut text = String::new();
            while i < lines.len() && lines[i].trim().starts_with('>') {
                text.push_str(lines[i].trim().trim_start_matches('>').trim());
                text.push(' ');
                i += 1;
            }
            let _ = writeln!(
                out,
                "<blockquote>{}</blockquote>",
                inline(text.trim(), links)
            );
        } else if t.starts_with("- ") || t.starts_with("* ") {
            out.push_str("<ul>\n");
            while i < lines.len() {
                let l = lines[i].trim();
                if l.starts_with("- ") || l.starts_with("* ") {
                    let mut item = l[2..].to_string();
                    i += 1;
                    while i < lines.len()
                        && lines[i].starts_with("  ")
                        && !lines[i].trim().is_empty()
                        && !lines[i].trim().starts_with("- ")
                    {
                        item.push(' ');
                        item.push_str(lines[i].trim());
                        i += 1;
                    }
                    let _ = writeln!(out, "<li>{}</li>", inline(&item, links));
                } else {
                    break;
                }
            }
            out.push_str("</ul>\n");
        } else {
            let mut text = t.to_string();
            i += 1;
            while i < lines.len() && !lines[i].trim().is_empty() && !starts_block(lines[i]) {
                text.push(' ');
                text.push_str(lines[i].trim());
                i += 1;
            }
            let class =
                if text.starts_with("![") && text.ends_with(')') && !text[2..].contains("![") {
                    " class=\"picture\""
                } else {
                    ""
                };
            let _ = writeln!(out, "<p{class}>{}</p>", inline(&text, links));
        }
    }
    out
}

/// `d` as HTML, headings shifted down by `shift` levels (a study's `#` title becomes `h2`).
pub fn document(d: &Document, links: &Links<'_>, shift: u8) -> String {
    let mut out = String::new();
    for b in &d.blocks {
        match b {
            Block::Heading(level, text) => {
                let h = (level + shift).min(6);
                let _ = writeln!(out, "<h{h}>{}</h{h}>", inline(text, links));
            }
            Block::Paragraph(text) => {
                let _ = writeln!(out, "<p>{}</p>", inline(text.trim(), links));
            }
            Block::Quote(text) => {
                let _ = writeln!(
                    out,
                    "<blockquote class=\"question\">{}</blockquote>",
                    inline(text.trim(), links)
                );
            }
            Block::Bullets(items) => {
                out.push_str("<ul>\n");
                for it in items {
                    let _ = writeln!(out, "<li>{}</li>", inline(it.trim(), links));
                }
                out.push_str("</ul>\n");
            }
            Block::Table(t) => table(&mut out, t, links),
            Block::Figure(f) => figure(&mut out, f, links),
            Block::Code(lang, text) => {
                let _ = writeln!(
                    out,
                    "<details><summary>{}</summary><pre><code>{}</code></pre></details>",
                    escape(lang),
                    escape(text)
                );
            }
            Block::Markdown(md) => out.push_str(&markdown(md, links, shift)),
        }
    }
    out
}

/// One `<section id="…">` of `index.html`: `d` with a line of links to `files` (names in
/// `links.dir`) at its end. `tone` styles the section's border (pass, fail).
pub fn section(id: &str, d: &Document, links: &Links<'_>, files: &[String], tone: Tone) -> String {
    let mut out = format!(
        "<section id=\"{}\"{}>\n",
        escape(id),
        match tone {
            Tone::Pass => " class=\"study pass\"",
            Tone::Fail => " class=\"study fail\"",
            _ => " class=\"study\"",
        }
    );
    out.push_str(&document(d, links, 1));
    if !files.is_empty() {
        out.push_str("<p class=\"files\">Files: ");
        let items: Vec<String> = files
            .iter()
            .map(|f| format!("<a href=\"{}\">{}</a>", escape(&links.href(f)), escape(f)))
            .collect();
        out.push_str(&items.join(" · "));
        out.push_str("</p>\n");
    }
    out.push_str("</section>\n");
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn links() -> Links<'static> {
        Links {
            dir: Path::new("/nonexistent"),
            prefix: "study/",
        }
    }

    #[test]
    fn base64_matches_rfc_4648_vectors() {
        for (plain, coded) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ] {
            assert_eq!(base64(plain.as_bytes()), coded);
        }
    }

    #[test]
    fn inline_markdown() {
        let l = links();
        assert_eq!(
            inline("a `x<y` **b** *c* [d](series_d.csv) 2 * 3 <i>", &l),
            "a <code>x&lt;y</code> <strong>b</strong> <em>c</em> \
             <a href=\"study/series_d.csv\">d</a> 2 * 3 &lt;i&gt;"
        );
        // An image whose file is missing keeps its path, so the browser shows it broken.
        assert!(inline("![p](p.svg)", &l).contains("src=\"study/p.svg\""));
        assert!(inline("[x](https://doi.org/1)", &l).contains("href=\"https://doi.org/1\""));
        // A VTK series beside the report directories.
        assert!(inline("[v](../vtk/study/c.pvd)", &l).contains("href=\"vtk/study/c.pvd\""));
    }

    #[test]
    fn markdown_subset() {
        let html = markdown(
            "### Title\n\nline one\nline two\n\n| a | b \\| c |\n| --- | --- |\n| 1 | 2 |\n\n- item\n  more\n- two\n\n```toml\nx = 1\n```\n",
            &links(),
            1,
        );
        assert!(html.contains("<h4>Title</h4>"), "{html}");
        assert!(html.contains("<p>line one line two</p>"));
        assert!(html.contains("<th>b | c</th>") && html.contains("<td>2</td>"));
        assert!(html.contains("<li>item more</li>") && html.contains("<li>two</li>"));
        assert!(html.contains("<code class=\"toml\">x = 1\n</code>"));
    }
}
