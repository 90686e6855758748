//! Scratch projects for the tests that drive the binary: the checkout's root, a flat copy of
//! one of its folders, and the binary run in a directory with `CI` set or removed.
//!
//! Entry points: [`root`], [`Scratch`], [`scratch_project`], [`copy_dir`], [`esph_ci`],
//! [`text`], [`read`].

use std::ops::Deref;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The checkout the tests were built from.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Copies the files (not the subfolders) of `from` into `to`, creating it.
pub fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let p = e.unwrap().path();
        if p.is_file() {
            std::fs::copy(&p, to.join(p.file_name().unwrap())).unwrap();
        }
    }
}

/// Runs the binary in `cwd` with `CI` set to `ci`, or removed.
pub fn esph_ci(cwd: &Path, ci: Option<&str>, args: &[&str]) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_esph"));
    c.current_dir(cwd).args(args);
    match ci {
        Some(v) => c.env("CI", v),
        None => c.env_remove("CI"),
    };
    c.output().expect("binary runs")
}

/// A run's exit status, stdout and stderr, for assertion messages.
pub fn text(o: &Output) -> String {
    format!(
        "status {:?}\nstdout:\n{}\nstderr:\n{}",
        o.status.code(),
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// The text of a file the test expects to exist (a panic names the file).
pub fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// A scratch directory `<tmp>/esph-<name>-<pid>`, created empty and removed when dropped,
/// unless the thread is panicking: a failing test keeps its files and names them on stderr.
#[derive(Debug)]
pub struct Scratch(PathBuf);

impl Scratch {
    /// `<tmp>/esph-<name>-<pid>`, emptied and created.
    pub fn new(name: &str) -> Self {
        let d = std::env::temp_dir().join(format!("esph-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        Scratch(d)
    }
}

impl Deref for Scratch {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.0
    }
}

impl AsRef<Path> for Scratch {
    fn as_ref(&self) -> &Path {
        &self.0
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        if std::thread::panicking() {
            eprintln!("kept the failing test's files in {}", self.0.display());
        } else {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}

/// A [`Scratch`] project `<tmp>/esph-<prefix>-<name>-<pid>` holding copies of the real
/// `studies/` and `reference/`.
pub fn scratch_project(prefix: &str, name: &str) -> Scratch {
    let d = Scratch::new(&format!("{prefix}-{name}"));
    copy_dir(&root().join("studies"), &d.join("studies"));
    copy_dir(&root().join("reference"), &d.join("reference"));
    d
}

/// Replaces the first `from` in the file at `path` by `to` (which must be there).
pub fn edit(path: &Path, from: &str, to: &str) {
    let t = std::fs::read_to_string(path).unwrap();
    assert!(t.contains(from), "{}: no `{from}`", path.display());
    std::fs::write(path, t.replacen(from, to, 1)).unwrap();
}
