//! Build script: the build identity of the binary, which the case cache keys every result on
//! (`src/study/cache/key.rs`).
//!
//! `ESPH_BUILD_ID` is the FNV-1a 128 hash of the path and contents of every file under
//! `src/`, of `Cargo.toml`, `Cargo.lock` and this file (in sorted path order),
//! and of the compiler and what it was asked to do: the Cargo profile, optimisation level,
//! debug setting, target, target features, flags and `rustc -vV`. It hashes the sources
//! themselves, not the git revision: an uncommitted edit gives another id, so a dirty work
//! tree never reuses the results of a clean one (or of another dirty one).
//! `ESPH_BUILD_PROFILE` is the Cargo profile (`release` or `debug`).

use std::path::{Path, PathBuf};

/// FNV-1a, 128 bit (Fowler, Noll & Vo), as in `src/study/cache/key.rs`.
fn fnv1a_128(h: &mut u128, bytes: &[u8]) {
    for &b in bytes {
        *h ^= b as u128;
        *h = h.wrapping_mul(0x0000_0000_0100_0000_0000_0000_0000_013b);
    }
}

/// Every file under `dir`, recursively.
fn files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let p = e.path();
        if p.is_dir() {
            files(&p, out);
        } else {
            out.push(p);
        }
    }
}

fn main() {
    let root = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").expect("set by cargo"));
    let mut paths = Vec::new();
    files(&root.join("src"), &mut paths);
    println!("cargo:rerun-if-changed=src");
    for file in ["Cargo.toml", "Cargo.lock", "build.rs"] {
        paths.push(root.join(file));
        println!("cargo:rerun-if-changed={file}");
    }
    let mut rel: Vec<(String, PathBuf)> = paths
        .into_iter()
        .map(|p| {
            let r = p.strip_prefix(&root).unwrap_or(&p).to_string_lossy();
            (r.replace('\\', "/"), p)
        })
        .collect();
    rel.sort();
    let mut h: u128 = 0x6c62_272e_07bb_0142_62b8_2175_6295_c58d;
    for (name, path) in &rel {
        let contents = std::fs::read(path).unwrap_or_default();
        fnv1a_128(&mut h, name.as_bytes());
        fnv1a_128(&mut h, &[0]);
        fnv1a_128(&mut h, &(contents.len() as u64).to_le_bytes());
        fnv1a_128(&mut h, &contents);
    }
    let rustc = std::env::var("RUSTC").unwrap_or_else(|_| "rustc".into());
    let version = std::process::Command::new(&rustc)
        .arg("-vV")
        .output()
        .map(|o| String::from_utf8_lossy(&o.stdout).into_owned())
        .unwrap_or_default();
    let profile = std::env::var("PROFILE").unwrap_or_default();
    for var in [
        "PROFILE",
        "OPT_LEVEL",
        "DEBUG",
        "TARGET",
        "CARGO_CFG_TARGET_FEATURE",
        "CARGO_ENCODED_RUSTFLAGS",
    ] {
        let value = std::env::var(var).unwrap_or_default();
        fnv1a_128(&mut h, format!("{var}={value}\n").as_bytes());
    }
    fnv1a_128(&mut h, version.as_bytes());
    println!("cargo:rustc-env=ESPH_BUILD_ID={h:032x}");
    println!("cargo:rustc-env=ESPH_BUILD_PROFILE={profile}");
}
