//! Cache entries on disk: one JSON file per case, `<cache>/<study>/<hash>.json`, holding the
//! key text and the case's [`CaseOutput`] (serialised exactly, [`crate::exact`]).
//!
//! An entry is written to `.<hash>.tmp-<pid>` beside its place and renamed into it, so a
//! reader (another shard, another process) sees a whole entry or none; two processes
//! storing the same key store the same result. An entry is used only when its key text equals
//! the case's, so a hash collision or an entry of another format reads as absent.
//!
//! Entry points: [`entry_path`], [`load`], [`store`].

use super::key::CaseKey;
use crate::study::CaseOutput;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

#[derive(Serialize)]
struct EntryOut<'a> {
    key: &'a str,
    output: &'a CaseOutput,
}

#[derive(Deserialize)]
struct EntryIn {
    key: String,
    output: CaseOutput,
}

/// Where the entry of `key` lives under the cache directory `dir`.
pub fn entry_path(dir: &Path, key: &CaseKey) -> PathBuf {
    dir.join(&key.study).join(format!("{}.json", key.hash))
}

/// The stored output of `key`: `Ok(None)` when there is no entry, or one of another key
/// text; `Err` when the entry exists but cannot be read or parsed (the caller recomputes
/// and overwrites it).
pub fn load(dir: &Path, key: &CaseKey) -> Result<Option<CaseOutput>, String> {
    let path = entry_path(dir, key);
    let text = match std::fs::read_to_string(&path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(format!("{}: {e}", path.display())),
    };
    let entry: EntryIn =
        serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))?;
    Ok((entry.key == key.text).then_some(entry.output))
}

/// Stores `output` as the entry of `key` (atomically: see the module documentation).
pub fn store(dir: &Path, key: &CaseKey, output: &CaseOutput) -> Result<(), String> {
    let path = entry_path(dir, key);
    let parent = path.parent().expect("an entry has a study directory");
    std::fs::create_dir_all(parent).map_err(|e| format!("{}: {e}", parent.display()))?;
    let text = serde_json::to_string(&EntryOut {
        key: &key.text,
        output,
    })
    .map_err(|e| format!("{}: {e}", path.display()))?;
    let tmp = parent.join(format!(".{}.tmp-{}", key.hash, std::process::id()));
    std::fs::write(&tmp, text).map_err(|e| format!("{}: {e}", tmp.display()))?;
    std::fs::rename(&tmp, &path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        format!("{}: {e}", path.display())
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::plot::{Axis, ColourMap, FieldPicture, Layer};
    use crate::study::{CaseStatus, MethodRecord, Series};
    use plotters::style::RGBColor;

    fn key(text: &str) -> CaseKey {
        CaseKey {
            study: "toy".into(),
            label: "group=g;x=1".into(),
            hash: format!("{:032x}", super::super::key::fnv1a_128(text.as_bytes())),
            text: text.into(),
        }
    }

    fn output() -> CaseOutput {
        let mut series = Series::new("s", &["t [s]", "v [1]"]);
        series.push("group=g;x=1", vec![0.1, f64::NAN]);
        series.push("group=g;x=1", vec![f64::INFINITY, -0.0]);
        let mut picture = FieldPicture::new(
            "snap",
            "Snapshot",
            Axis::linear("x", "m"),
            Axis::linear("y", "m"),
        )
        .colour_by("p", "Pa", (0.0, 1.0 / 3.0), ColourMap::Diverging);
        picture.layers = vec![
            Layer::Grid {
                origin: (0.0, -1.5),
                spacing: (0.1, 0.2),
                n: (2, 1),
                values: vec![f64::NAN, 2.0],
            },
            Layer::Solid {
                label: "walls".into(),
                points: vec![(1.0, 2.0)],
                diameter: 0.05,
                colour: RGBColor(1, 2, 3),
            },
            Layer::Lines {
                label: "c".into(),
                lines: vec![vec![(0.0, 0.0), (1e-300, 5e-324)]],
                colour: RGBColor(9, 8, 7),
                dashed: true,
            },
            Layer::Zone {
                label: "z".into(),
                corners: ((0.0, 0.0), (1.0, 1.0)),
            },
        ];
        CaseOutput {
            metrics: vec![
                ("err".into(), 0.1 + 0.2),
                ("nan".into(), f64::from_bits(0xfff8_0000_0000_0001)),
                ("wall_s".into(), 0.25),
            ],
            series: vec![series],
            status: CaseStatus::Unstable {
                t: 1.0 / 7.0,
                step: 42,
                reason: "density error".into(),
            },
            files: vec![("a.txt".into(), "text\n".into())],
            pictures: vec![picture],
            method: Some(MethodRecord {
                id: "sph".into(),
                description: "d".into(),
                toml: "x = 1\n".into(),
            }),
            vtk: Some("../vtk/toy/case.pvd".into()),
        }
    }

    fn bits(o: &CaseOutput) -> Vec<u64> {
        o.metrics.iter().map(|(_, v)| v.to_bits()).collect()
    }

    #[test]
    fn an_entry_round_trips_exactly_and_only_for_its_key() {
        let dir = std::env::temp_dir().join(format!("esph-cache-store-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let k = key("esph case key 1\nlabel a\n");
        assert_eq!(load(&dir, &k).unwrap(), None);
        let out = output();
        store(&dir, &k, &out).unwrap();
        let back = load(&dir, &k).unwrap().expect("stored");
        assert_eq!(bits(&back), bits(&out));
        let row = |o: &CaseOutput, i: usize| -> Vec<u64> {
            o.series[0].rows[i].1.iter().map(|v| v.to_bits()).collect()
        };
        assert_eq!(row(&back, 0), row(&out, 0));
        assert_eq!(row(&back, 1), row(&out, 1));
        // Everything else compares equal (the NaNs are compared by bits above).
        let strip = |mut o: CaseOutput| {
            o.metrics.clear();
            o.series.clear();
            if let Layer::Grid { values, .. } = &mut o.pictures[0].layers[0] {
                values[0] = 0.0;
            }
            o
        };
        assert_eq!(strip(back), strip(out));
        // Another key text under the same hash (a collision) reads as absent.
        let other = CaseKey {
            text: "esph case key 1\nlabel b\n".into(),
            ..k.clone()
        };
        assert_eq!(load(&dir, &other).unwrap(), None);
        // A damaged entry is an error, which the runner reports and recomputes.
        std::fs::write(entry_path(&dir, &k), "{\"key\":").unwrap();
        assert!(load(&dir, &k).is_err());
        let leftovers: Vec<_> = std::fs::read_dir(dir.join("toy"))
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        assert_eq!(leftovers, [format!("{}.json", k.hash)]);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
