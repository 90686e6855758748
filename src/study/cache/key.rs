//! The key of a case: everything that decides its result, written as canonical text, and the
//! FNV-1a 128 hash of that text, which names the case on the command line and in the cache.
//!
//! A case's result is decided by what [`Study::run_case`](crate::study::Study::run_case) is
//! given, and the key holds all of it:
//!
//! - the study id and the case's sweep group, label and swept values;
//! - its resolved parameters (profile and `--set` overrides applied, keys sorted, floats in
//!   round-trip form; [`canonical_value`]), with the method library entries of
//!   `[parameters.methods]` reduced to the one the case runs (`method = "<id>"`): a flow
//!   case builds only that entry ([`crate::harness::decode`] validates the others, which the
//!   validation phase does for every case anyway), so an edit to one method re-runs only
//!   the cases that run it;
//! - the contents of the study's reference files (its `[[references]]`, every file a case
//!   may read), as their FNV-1a 128 hashes;
//! - the binary: [`build_id`], a hash of the source files and of the compiler and profile
//!   that built it (see `build.rs`), so a rebuilt binary with any other source, committed or
//!   not, never reuses an older binary's results.
//!
//! Not in the key, because they do not change a result: the thread count (results do not
//! depend on it), the spec's checks and summary (evaluated afresh on every report), the
//! budget, the project's location and the case's position in the sweep.
//!
//! Entry points: [`CaseKey`], [`case_keys`], [`parse_case_id`], [`build_id`], [`fnv1a_128`].

use crate::study::InputError;
use crate::study::spec::{ResolvedSpec, canonical_value};
use toml::{Table, Value};

/// The first line of every key text; a change to what a key holds changes it.
pub const KEY_FORMAT: &str = "esph case key 1";

/// The binary's build identity: `<FNV-1a 128 of the sources and compiler>-<profile>`.
pub fn build_id() -> &'static str {
    concat!(env!("ESPH_BUILD_ID"), "-", env!("ESPH_BUILD_PROFILE"))
}

/// FNV-1a, 128 bit (Fowler, Noll & Vo): stable across runs, machines and Rust versions
/// (unlike std's randomised hasher).
pub fn fnv1a_128(bytes: &[u8]) -> u128 {
    let mut h: u128 = 0x6c62_272e_07bb_0142_62b8_2175_6295_c58d;
    for &b in bytes {
        h ^= b as u128;
        h = h.wrapping_mul(0x0000_0000_0100_0000_0000_0000_0000_013b);
    }
    h
}

/// One case's key.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct CaseKey {
    /// The study id.
    pub study: String,
    /// The case label.
    pub label: String,
    /// [`fnv1a_128`] of `text`, 32 hex digits.
    pub hash: String,
    /// The canonical text of everything that decides the case.
    pub text: String,
}

impl CaseKey {
    /// The key as printed by `esph cases` and taken by `esph run --case`: `<study>/<hash>`.
    pub fn id(&self) -> String {
        format!("{}/{}", self.study, self.hash)
    }
}

/// The keys of every case of a resolved spec, in case order. Reads the reference files; an
/// unreadable one is an error naming its `[[references]]` entry.
pub fn case_keys(spec: &ResolvedSpec) -> Result<Vec<CaseKey>, InputError> {
    let mut references = Vec::new();
    for (i, r) in spec.references.iter().enumerate() {
        let path = spec.reference_dir.join(&r.file);
        let bytes = std::fs::read(&path).map_err(|e| {
            InputError::key(
                &spec.file,
                format!("references[{i}].file"),
                format!("reference `{}`: {}: {e}", r.id, path.display()),
            )
        })?;
        references.push((r.file.clone(), fnv1a_128(&bytes)));
    }
    references.sort();
    let mut refs = String::new();
    for (file, h) in &references {
        refs.push_str(&format!("reference {file:?} {h:032x}\n"));
    }
    Ok(spec
        .cases
        .iter()
        .map(|case| {
            let mut text = format!(
                "{KEY_FORMAT}\nbuild {}\nstudy {:?}\ngroup {:?}\nlabel {:?}\n",
                build_id(),
                spec.id,
                case.group,
                case.label
            );
            for (path, v) in &case.swept {
                text.push_str(&format!("swept {path:?}="));
                canonical_value(v, &mut text);
                text.push('\n');
            }
            text.push_str("parameters ");
            canonical_value(&Value::Table(key_parameters(&case.params)), &mut text);
            text.push('\n');
            text.push_str(&refs);
            CaseKey {
                study: spec.id.clone(),
                label: case.label.clone(),
                hash: format!("{:032x}", fnv1a_128(text.as_bytes())),
                text,
            }
        })
        .collect())
}

/// The parameters a case's result depends on: all of them, except that a `methods` table of
/// library entries keeps only the entry `method` names (the one the case builds).
pub fn key_parameters(params: &Table) -> Table {
    let mut p = params.clone();
    if let (Some(Value::String(id)), Some(Value::Table(methods))) =
        (params.get("method"), params.get("methods"))
        && let Some(entry) = methods.get(id)
    {
        let mut only = Table::new();
        only.insert(id.clone(), entry.clone());
        p.insert("methods".into(), Value::Table(only));
    }
    p
}

/// Splits a key given on the command line, `<study>/<32 hex digits>`, into its study and hash.
pub fn parse_case_id(id: &str) -> Result<(&str, &str), String> {
    id.split_once('/')
        .filter(|(study, hash)| {
            !study.is_empty()
                && hash.len() == 32
                && hash
                    .chars()
                    .all(|c| c.is_ascii_hexdigit() && !c.is_uppercase())
        })
        .ok_or_else(|| {
            format!("--case {id}: expected a key `<study>/<32 hex digits>` as `esph cases` prints")
        })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::study::spec::StudySpec;
    use std::path::Path;

    const SPEC: &str = r#"
question = "q"
[parameters]
kernel = "poly6"
h = 2.0
method = "sph"
[parameters.methods]
sph = {}
esph = {}
[ranges]
h = "(0, 10]"
[sweep.g]
h = [1.0, 2.0]
[sweep.m]
method = ["esph"]
[profiles.quick]
estimated_runtime_s = 1.0
[profiles.full]
estimated_runtime_s = 10.0
"#;

    /// The keys of `text` parsed as `studies/x.toml` (its method entries from the real
    /// library, `studies/methods.toml`).
    fn keys(text: &str, sets: &[&str]) -> Vec<CaseKey> {
        let spec = StudySpec::parse(Path::new("studies/x.toml"), text).unwrap();
        let o: Vec<_> = sets
            .iter()
            .map(|s| crate::study::overrides::Override::parse(s).unwrap())
            .collect();
        case_keys(
            &spec
                .resolve("quick", &o, Path::new("no-reference"))
                .unwrap(),
        )
        .unwrap()
    }

    #[test]
    fn fnv_128_reference_values() {
        assert_eq!(fnv1a_128(b""), 0x6c62_272e_07bb_0142_62b8_2175_6295_c58d);
        assert_eq!(fnv1a_128(b"a"), 0xd228_cb69_6f1a_8caf_7891_2b70_4e4a_8964);
        assert_eq!(
            fnv1a_128(b"foobar"),
            0x343e_1662_793c_64bf_6f0d_3597_ba44_6f18
        );
    }

    #[test]
    fn a_key_changes_with_what_decides_its_case_only() {
        let base = keys(SPEC, &[]);
        assert_eq!(base.len(), 3);
        assert_eq!(base, keys(SPEC, &[]), "keys are stable");
        let labels: Vec<_> = base.iter().map(|k| k.label.as_str()).collect();
        assert_eq!(
            labels,
            ["group=g;h=1", "group=g;h=2", "group=m;method=esph"]
        );
        // One swept value changed: only its case changes.
        let one = keys(&SPEC.replace("h = [1.0, 2.0]", "h = [1.0, 3.0]"), &[]);
        assert_eq!(one[0], base[0]);
        assert_ne!(one[1].hash, base[1].hash);
        assert_eq!(one[2], base[2]);
        // An edit to method `esph` touches the case running it, not those running `sph`.
        let b = keys(&SPEC.replace("esph = {}", "esph = { a_max = 1.7 }"), &[]);
        assert_eq!(b[..2], base[..2]);
        assert_ne!(b[2].hash, base[2].hash);
        // A parameter every case reads changes every key.
        let k = keys(SPEC, &["kernel=spiky"]);
        assert!(k.iter().zip(&base).all(|(a, b)| a.hash != b.hash));
        // Checks do not decide a case.
        let checked = format!(
            "{SPEC}[[checks]]\nname = \"c\"\nmetric = \"m\"\nrule = \"<=\"\ntarget = 1.0\n\
             why = \"w\"\nreference = \"analytic: none\"\n"
        );
        assert_eq!(keys(&checked, &[]), base);
        for k in &base {
            assert!(k.text.contains(build_id()), "{}", k.text);
            assert_eq!(parse_case_id(&k.id()).unwrap(), ("x", k.hash.as_str()));
        }
    }

    #[test]
    fn key_parameters_keep_the_method_run() {
        let spec = StudySpec::parse(Path::new("studies/x.toml"), SPEC).unwrap();
        let p = key_parameters(&spec.parameters);
        let methods = p["methods"].as_table().unwrap();
        assert_eq!(methods.keys().collect::<Vec<_>>(), ["sph"]);
        assert_eq!(p["kernel"], spec.parameters["kernel"]);
    }

    #[test]
    fn bad_case_ids_are_refused() {
        for bad in [
            "x",
            "x/abc",
            "/0123456789abcdef0123456789abcdef",
            "x/0123456789ABCDEF0123456789ABCDEF",
            "x/0123456789abcdef0123456789abcdeg",
        ] {
            assert!(parse_case_id(bad).is_err(), "{bad}");
        }
    }
}
