//! Headless Chromium for the HTML report tests, driven over the DevTools protocol on a pipe
//! (`--remote-debugging-pipe`: NUL-terminated JSON on file descriptors 3 and 4; the Chrome
//! DevTools Protocol, domains Target, Page, Runtime, Log, Emulation). No WebDriver, no
//! network: a fresh profile directory, background networking off (the flags of the machine
//! notes), and a `file://` page.
//!
//! [`find`] locates a browser (`ESPH_CHROMIUM`, else `chromium`, `chromium-browser`,
//! `google-chrome` on `PATH`); [`inspect`] loads a page at a window size and returns what a
//! reader would notice — broken images, JavaScript errors, the sections present, whether the
//! page is wider than the window — and a screenshot. [`skip`] prints why a test did not run
//! where the test runner does not capture it.

use serde_json::{Value, json};
use std::io::{BufRead, BufReader, Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, ChildStdout, Command, Stdio};
use std::sync::mpsc::{Receiver, RecvTimeoutError, channel};
use std::time::{Duration, Instant};

/// The browser to use, if one can be had.
pub fn find() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("ESPH_CHROMIUM") {
        return Some(PathBuf::from(p));
    }
    let path = std::env::var_os("PATH")?;
    ["chromium", "chromium-browser", "google-chrome"]
        .iter()
        .flat_map(|name| std::env::split_paths(&path).map(move |d| d.join(name)))
        .find(|p| p.is_file())
}

/// Prints `why` a browser test did not run, to the real standard error (the test harness
/// captures `eprintln!` of passing tests, which would make the skip silent).
pub fn skip(why: &str) {
    let _ = writeln!(std::io::stderr(), "\nSKIPPED browser test: {why}\n");
}

/// What the page showed.
#[derive(Debug)]
pub struct Inspection {
    /// `alt` (or the start of `src`) of every image that did not decode.
    pub broken_images: Vec<String>,
    /// Number of images.
    pub images: usize,
    /// Uncaught exceptions and console/log errors.
    pub errors: Vec<String>,
    /// `id` of every `<section>`.
    pub sections: Vec<String>,
    /// Document width and window width, CSS pixels.
    pub widths: (f64, f64),
    /// Elements sticking out of the window (not inside a scrolling box).
    pub too_wide: Vec<String>,
    /// Document height, CSS pixels.
    pub height: f64,
    /// PNG of the window at the top of the page.
    pub screenshot: Vec<u8>,
}

struct Session {
    child: Child,
    to: ChildStdin,
    from: Receiver<Value>,
    next: u64,
    events: Vec<Value>,
    profile: PathBuf,
}

impl Session {
    fn launch(exe: &Path) -> Result<Self, String> {
        let profile = std::env::temp_dir().join(format!(
            "esph-chromium-{}-{}",
            std::process::id(),
            Instant::now().elapsed().as_nanos()
        ));
        std::fs::create_dir_all(&profile).map_err(|e| e.to_string())?;
        let log = std::fs::File::create(profile.join("chromium.log")).map_err(|e| e.to_string())?;
        // The shell moves our pipes to descriptors 3 (commands) and 4 (answers).
        let mut child = Command::new("sh")
            .arg("-c")
            .arg(r#"exec "$0" "$@" 3<&0 4>&1 0</dev/null 1>/dev/null"#)
            .arg(exe)
            .args([
                "--headless",
                "--no-sandbox",
                "--disable-gpu",
                "--disable-quic",
                "--no-first-run",
                "--disable-background-networking",
                "--disable-component-update",
                "--disable-sync",
                "--disable-extensions",
                "--hide-scrollbars",
                "--remote-debugging-pipe",
            ])
            .arg(format!("--user-data-dir={}", profile.display()))
            .arg("about:blank")
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(log)
            .spawn()
            .map_err(|e| format!("{}: {e}", exe.display()))?;
        let to = child.stdin.take().expect("piped");
        let from: ChildStdout = child.stdout.take().expect("piped");
        let (tx, rx) = channel();
        std::thread::spawn(move || {
            let mut r = BufReader::new(from);
            let mut buf = Vec::new();
            while let Ok(n) = r.read_until(0, &mut buf) {
                if n == 0 {
                    break;
                }
                buf.pop_if(|b| *b == 0);
                if let Ok(v) = serde_json::from_slice::<Value>(&buf)
                    && tx.send(v).is_err()
                {
                    break;
                }
                buf.clear();
            }
        });
        Ok(Self {
            child,
            to,
            from: rx,
            next: 0,
            events: Vec::new(),
            profile,
        })
    }

    /// Sends a command and waits for its answer, keeping the events that arrive meanwhile.
    fn call(
        &mut self,
        session: Option<&str>,
        method: &str,
        params: Value,
    ) -> Result<Value, String> {
        self.next += 1;
        let id = self.next;
        let mut msg = json!({ "id": id, "method": method, "params": params });
        if let Some(s) = session {
            msg["sessionId"] = json!(s);
        }
        let mut bytes = serde_json::to_vec(&msg).map_err(|e| e.to_string())?;
        bytes.push(0);
        self.to
            .write_all(&bytes)
            .and_then(|_| self.to.flush())
            .map_err(|e| format!("{method}: browser pipe: {e}{}", self.log_tail()))?;
        let deadline = Instant::now() + Duration::from_secs(120);
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            match self.from.recv_timeout(left) {
                Ok(v) if v["id"].as_u64() == Some(id) => {
                    return match v.get("error") {
                        Some(e) => Err(format!("{method}: {e}")),
                        None => Ok(v["result"].clone()),
                    };
                }
                Ok(v) => self.events.push(v),
                Err(RecvTimeoutError::Timeout) => {
                    return Err(format!("{method}: no answer in 120 s{}", self.log_tail()));
                }
                Err(RecvTimeoutError::Disconnected) => {
                    return Err(format!("{method}: the browser exited{}", self.log_tail()));
                }
            }
        }
    }

    /// Waits for an event of `method`.
    fn wait_for(&mut self, method: &str) -> Result<(), String> {
        if self.events.iter().any(|e| e["method"] == method) {
            return Ok(());
        }
        let deadline = Instant::now() + Duration::from_secs(120);
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            match self.from.recv_timeout(left) {
                Ok(v) => {
                    let done = v["method"] == method;
                    self.events.push(v);
                    if done {
                        return Ok(());
                    }
                }
                Err(_) => return Err(format!("no {method} in 120 s{}", self.log_tail())),
            }
        }
    }

    fn log_tail(&self) -> String {
        let mut s = String::new();
        if let Ok(mut f) = std::fs::File::open(self.profile.join("chromium.log")) {
            let _ = f.read_to_string(&mut s);
        }
        let tail: Vec<&str> = s.lines().rev().take(8).collect();
        if tail.is_empty() {
            String::new()
        } else {
            format!(
                "; browser log:\n{}",
                tail.into_iter().rev().collect::<Vec<_>>().join("\n")
            )
        }
    }
}

impl Drop for Session {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
        let _ = std::fs::remove_dir_all(&self.profile);
    }
}

/// Decodes standard base64.
fn unbase64(s: &str) -> Vec<u8> {
    let val = |c: u8| match c {
        b'A'..=b'Z' => Some(c - b'A'),
        b'a'..=b'z' => Some(c - b'a' + 26),
        b'0'..=b'9' => Some(c - b'0' + 52),
        b'+' => Some(62),
        b'/' => Some(63),
        _ => None,
    };
    let digits: Vec<u8> = s.bytes().filter_map(val).collect();
    let mut out = Vec::with_capacity(digits.len() * 3 / 4);
    for chunk in digits.chunks(4) {
        let n = chunk
            .iter()
            .enumerate()
            .fold(0u32, |n, (k, &d)| n | (u32::from(d) << (18 - 6 * k)));
        for k in 0..chunk.len().saturating_sub(1) {
            out.push((n >> (16 - 8 * k)) as u8);
        }
    }
    out
}

/// What the page reports about itself once loaded (images decoded first).
const PROBE: &str = r#"(async () => {
  const imgs = [...document.images];
  await Promise.all(imgs.map(i => i.decode().catch(() => null)));
  const scrolls = e => { for (let a = e.parentElement; a; a = a.parentElement) {
      const o = getComputedStyle(a).overflowX; if (o === 'auto' || o === 'scroll' || o === 'hidden') return true; }
    return false; };
  const w = window.innerWidth;
  return {
    broken: imgs.filter(i => !i.complete || i.naturalWidth === 0).map(i => i.alt || i.src.slice(0, 60)),
    images: imgs.length,
    sections: [...document.querySelectorAll('section[id]')].map(s => s.id),
    scrollWidth: document.documentElement.scrollWidth,
    innerWidth: w,
    height: document.documentElement.scrollHeight,
    wide: [...document.querySelectorAll('body *')].filter(e => e.getBoundingClientRect().right > w + 1 && !scrolls(e))
      .slice(0, 8).map(e => e.tagName.toLowerCase() + (e.id ? '#' + e.id : '') + (e.className ? '.' + e.className : '')),
  };
})()"#;

/// Loads `page` in a `width × height` window and inspects it.
pub fn inspect(exe: &Path, page: &Path, (width, height): (u32, u32)) -> Result<Inspection, String> {
    let page = page
        .canonicalize()
        .map_err(|e| format!("{}: {e}", page.display()))?;
    let mut b = Session::launch(exe)?;
    let target = b.call(None, "Target.createTarget", json!({ "url": "about:blank" }))?;
    let attached = b.call(
        None,
        "Target.attachToTarget",
        json!({ "targetId": target["targetId"], "flatten": true }),
    )?;
    let sid = attached["sessionId"]
        .as_str()
        .ok_or("no session id")?
        .to_string();
    let s = Some(sid.as_str());
    for domain in ["Page.enable", "Runtime.enable", "Log.enable"] {
        b.call(s, domain, json!({}))?;
    }
    b.call(
        s,
        "Emulation.setDeviceMetricsOverride",
        json!({ "width": width, "height": height, "deviceScaleFactor": 1, "mobile": false }),
    )?;
    b.events.clear();
    let nav = b.call(
        s,
        "Page.navigate",
        json!({ "url": format!("file://{}", page.display()) }),
    )?;
    if let Some(e) = nav.get("errorText").and_then(Value::as_str) {
        return Err(format!("{}: {e}", page.display()));
    }
    b.wait_for("Page.loadEventFired")?;
    let probe = b.call(
        s,
        "Runtime.evaluate",
        json!({ "expression": PROBE, "returnByValue": true, "awaitPromise": true }),
    )?;
    if let Some(e) = probe.get("exceptionDetails") {
        return Err(format!("the probe script failed: {e}"));
    }
    let v = &probe["result"]["value"];
    let shot = b.call(s, "Page.captureScreenshot", json!({ "format": "png" }))?;
    let strings = |k: &str| -> Vec<String> {
        v[k].as_array()
            .map(|a| {
                a.iter()
                    .filter_map(|x| x.as_str().map(String::from))
                    .collect()
            })
            .unwrap_or_default()
    };
    let mut errors = Vec::new();
    for e in &b.events {
        let p = &e["params"];
        match e["method"].as_str() {
            Some("Runtime.exceptionThrown") => errors.push(format!(
                "uncaught: {}",
                p["exceptionDetails"]["exception"]["description"]
                    .as_str()
                    .or(p["exceptionDetails"]["text"].as_str())
                    .unwrap_or("?")
            )),
            Some("Runtime.consoleAPICalled") if p["type"] == "error" => {
                errors.push(format!("console.error: {}", p["args"]))
            }
            Some("Log.entryAdded") if p["entry"]["level"] == "error" => errors.push(format!(
                "log: {} {}",
                p["entry"]["text"].as_str().unwrap_or("?"),
                p["entry"]["url"].as_str().unwrap_or("")
            )),
            _ => {}
        }
    }
    Ok(Inspection {
        broken_images: strings("broken"),
        images: v["images"].as_u64().unwrap_or(0) as usize,
        errors,
        sections: strings("sections"),
        widths: (
            v["scrollWidth"].as_f64().unwrap_or(f64::NAN),
            v["innerWidth"].as_f64().unwrap_or(f64::NAN),
        ),
        too_wide: strings("wide"),
        height: v["height"].as_f64().unwrap_or(f64::NAN),
        screenshot: unbase64(shot["data"].as_str().unwrap_or("")),
    })
}

impl Inspection {
    /// Everything a reader would call broken: broken images, script errors, a page wider
    /// than the window, and missing sections among `expected`.
    pub fn problems(&self, expected: &[String]) -> Vec<String> {
        let mut out = Vec::new();
        for i in &self.broken_images {
            out.push(format!("broken image `{i}`"));
        }
        out.extend(self.errors.iter().map(|e| format!("JavaScript error: {e}")));
        if self.widths.0 > self.widths.1 {
            out.push(format!(
                "page is {} px wide in a {} px window (sticking out: {:?})",
                self.widths.0, self.widths.1, self.too_wide
            ));
        }
        for e in expected {
            if !self.sections.contains(e) {
                out.push(format!("no section `{e}`"));
            }
        }
        if !self.screenshot.starts_with(b"\x89PNG") {
            out.push("the screenshot is not a PNG".into());
        }
        out
    }
}
