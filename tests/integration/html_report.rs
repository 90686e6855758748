//! The browser check itself: on pages made to be broken it must see each defect — a broken
//! image, a script error, a page wider than the window, a missing section — and on a sound
//! page none. (The quick-suite test in `studies.rs` runs the same check on the real
//! `index.html`.) Skips, saying so, where no Chromium can be had.

use crate::browser;

use std::path::PathBuf;

fn page(dir: &std::path::Path, name: &str, body: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(
        &p,
        format!(
            "<!DOCTYPE html><html><head><meta charset=\"utf-8\"><title>t</title></head><body>{body}</body></html>"
        ),
    )
    .unwrap();
    p
}

#[test]
fn the_browser_check_sees_broken_images_script_errors_overflow_and_missing_sections() {
    let Some(exe) = browser::find() else {
        browser::skip(
            "no Chromium (set ESPH_CHROMIUM, or `apt-get install chromium`; .ci/run installs it)",
        );
        return;
    };
    let dir = std::env::temp_dir().join(format!("esph-html-check-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let svg = esph::report::html::base64(
        br#"<svg xmlns="http://www.w3.org/2000/svg" width="40" height="20"><rect width="40" height="20" fill="teal"/></svg>"#,
    );
    let good = page(
        &dir,
        "good.html",
        &format!(
            "<section id=\"a\"><h2>a</h2><img alt=\"fine\" src=\"data:image/svg+xml;base64,{svg}\">\
             <div style=\"overflow-x:auto\"><table style=\"width:4000px\"><tr><td>wide, in a scrolling box</td></tr></table></div></section>"
        ),
    );
    let bad = page(
        &dir,
        "bad.html",
        "<section id=\"a\"><img alt=\"missing\" src=\"missing.png\">\
         <img alt=\"truncated svg\" src=\"data:image/svg+xml;base64,PHN2Zw==\">\
         <div style=\"width:3000px\">too wide</div><script>notDefined();</script></section>",
    );
    let expected = ["a".to_string(), "b".to_string()];
    let g = browser::inspect(&exe, &good, (1000, 700)).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(g.problems(&expected[..1]), Vec::<String>::new(), "{g:?}");
    assert_eq!(g.images, 1);
    assert!(g.height > 0.0 && g.screenshot.starts_with(b"\x89PNG"));
    let b = browser::inspect(&exe, &bad, (1000, 700)).unwrap_or_else(|e| panic!("{e}"));
    let p = b.problems(&expected);
    for needle in [
        "broken image `missing`",
        "broken image `truncated svg`",
        "JavaScript error: uncaught: ReferenceError: notDefined is not defined",
        "px wide in a 1000 px window",
        "no section `b`",
    ] {
        assert!(
            p.iter().any(|x| x.contains(needle)),
            "`{needle}` not in {p:#?}"
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
