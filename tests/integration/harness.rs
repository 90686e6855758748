//! The flow harness through its public API: every entry of the method library builds with
//! the physics of its family, SPH equals eSPH with gain 0 bit for bit when both come from
//! the library, wall pressure probes leave the flow untouched and read the hydrostatic
//! pressure of a resting column.

use crate::project::read;
use esph::harness::{MethodEntry, Physics, PressureProbe, ResolvedMethod};
use esph::method::{RunConfig, Simulation};
use esph::scene::{Scene, couette, dam_break, hydrostatic_tank};
use esph::study::methods::{LIBRARY_FILE, MethodLibrary};
use std::path::PathBuf;
use toml::Value;

fn library() -> MethodLibrary {
    MethodLibrary::load(
        &PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("studies")
            .join(LIBRARY_FILE),
    )
    .unwrap_or_else(|e| panic!("{e}"))
}

fn entry(id: &str, overrides: &str) -> MethodEntry {
    let lib = library();
    let Some(Value::Table(t)) = lib.entries.get(id) else {
        panic!("no `{id}` in the library")
    };
    let mut t = t.clone();
    esph::study::methods::merge(&mut t, &toml::from_str(overrides).unwrap());
    MethodEntry::parse(id, &t).unwrap_or_else(|e| panic!("{id}: {e}"))
}

const INVISCID: Physics = Physics {
    nu: None,
    c0: 20.0,
    reference_speed: 2.0,
};

#[test]
fn every_library_entry_builds_with_viscous_or_inviscid_physics() {
    let lib = library();
    assert!(lib.ids().len() >= 10);
    for id in lib.ids() {
        let e = entry(id, "");
        let viscous = Physics {
            nu: Some(0.01),
            ..INVISCID
        };
        let ok: Vec<ResolvedMethod> = [INVISCID, viscous]
            .iter()
            .filter_map(|p| e.resolve::<2>(p, 0.05).ok())
            .collect();
        assert_eq!(
            ok.len(),
            1,
            "{id}: exactly one of viscous / inviscid physics applies"
        );
        assert!(ok[0].support_over_dx >= 2.0, "{id}");
        assert!(!ok[0].description.is_empty());
        // The solver accepts the completed spec (its own checks: density diffusion needs
        // continuity density, walls as thick as the kernels reach, the terms' ranges) and
        // takes a few steps with it: a viscous entry in a Couette channel (a confined flow),
        // an inviscid one in a dam break (a free surface).
        let r = &ok[0];
        let (dx, layers) = (0.1, r.wall_layers_needed());
        let scene = if e.resolve::<2>(&viscous, dx).is_ok() {
            couette::<2>(2.0, 1.0, dx, r.h(dx), layers, 1000.0, 1.0)
        } else {
            dam_break::<2>(1.0, 2.0, 4.0, 3.0, dx, r.h(dx), layers, 1000.0, 9.81)
        };
        let mut sim = Simulation::new(r.method, scene, r.run_config(RunConfig::default()))
            .unwrap_or_else(|e| panic!("{id}: the solver refuses the entry: {e}"));
        let out = sim.run(1.0, 5, |_, _| {});
        assert!(out.is_completed(), "{id}: {out:?}");
    }
}

fn dam(method: &ResolvedMethod, dx: f64) -> Scene<2> {
    let layers = method.wall_layers_needed().max(3);
    dam_break::<2>(1.0, 2.0, 4.0, 3.0, dx, method.h(dx), layers, 1000.0, 9.81)
}

fn bits(sim: &Simulation<2>) -> Vec<(u32, [u64; 4])> {
    let p = sim.particles();
    let mut v: Vec<_> = (0..p.n_fluid())
        .map(|i| {
            let x = p.x[i];
            let u = p.v[i];
            (p.id[i], [x[0], x[1], u[0], u[1]].map(f64::to_bits))
        })
        .collect();
    v.sort();
    v
}

#[test]
fn library_sph_equals_library_esph_with_gain_zero_bit_for_bit() {
    let sph = entry("sph", "").resolve::<2>(&INVISCID, 0.1).unwrap();
    let esph = entry("esph", "gain = 0.0")
        .resolve::<2>(&INVISCID, 0.1)
        .unwrap();
    let config = sph.run_config(RunConfig::default());
    assert_eq!(config, esph.run_config(RunConfig::default()));
    let mut a = Simulation::new(sph.method, dam(&sph, 0.1), config).unwrap();
    let mut b = Simulation::new(esph.method, dam(&esph, 0.1), config).unwrap();
    assert!(matches!(b, Simulation::Esph(_)));
    let (oa, ob) = (a.run(1.0, 120, |_, _| {}), b.run(1.0, 120, |_, _| {}));
    assert_eq!(oa, ob);
    assert!(a.diagnostics().speed_max > 0.5, "the column must be moving");
    assert_eq!(bits(&a), bits(&b));
}

#[test]
fn pressure_probes_leave_the_flow_untouched() {
    let m = entry("esph_gain100", "")
        .resolve::<2>(&INVISCID, 0.1)
        .unwrap();
    let config = m.run_config(RunConfig::default());
    let plain = dam(&m, 0.1);
    let mut probed = plain.clone();
    let probes = [
        PressureProbe {
            name: "far".into(),
            x: 4.0,
            y: 0.1,
            reference: None,
        },
        PressureProbe {
            name: "back".into(),
            x: 0.0,
            y: 0.1,
            reference: None,
        },
    ];
    let _ = esph::harness::WallPressure::new(&mut probed, &probes, 0.01);
    assert_eq!(probed.particles.n_probe(), 2);
    let mut a = Simulation::new(m.method, plain, config).unwrap();
    let mut b = Simulation::new(m.method, probed, config).unwrap();
    a.run(1.0, 150, |_, _| {});
    b.run(1.0, 150, |_, _| {});
    assert_eq!(bits(&a), bits(&b));
    assert_eq!(a.diagnostics(), b.diagnostics());
}

#[test]
fn a_probe_at_the_foot_of_a_settled_column_reads_rho_g_depth() {
    let m = entry("sph_wendland", "")
        .resolve::<2>(
            &Physics {
                nu: None,
                c0: 10.0 * (0.5f64).sqrt(),
                reference_speed: 0.5f64.sqrt(),
            },
            0.025,
        )
        .unwrap();
    let (depth, g, rho0) = (0.5, 1.0, 1000.0);
    let mut scene = hydrostatic_tank::<2>(1.0, depth, 0.7, 0.025, m.h(0.025), 4, rho0, g);
    let probe = PressureProbe {
        name: "foot".into(),
        x: 0.5,
        y: 0.0,
        reference: None,
    };
    // The hydrostatic value the probe should read: the Shepard mean of ρg(H − y) over the
    // fluid lattice within h of the probe (a half-disc against the bed), i.e. 1 − ȳ/H.
    let h = m.h(0.025);
    let w = esph::kernel::KernelKind::WendlandC2.build::<2>(h).unwrap();
    let fluid = &scene.particles.x[..scene.particles.n_fluid()];
    let (mut sw, mut swy) = (0.0, 0.0);
    for x in fluid {
        let r = ((x[0] - probe.x).powi(2) + (x[1] - probe.y).powi(2)).sqrt();
        if r < h {
            let wk = esph::kernel::Kernel::value(&w, r);
            sw += wk;
            swy += wk * x[1];
        }
    }
    let expected = 1.0 - swy / sw / depth;
    let first = scene.particles.len();
    let _ = esph::harness::WallPressure::new(&mut scene, std::slice::from_ref(&probe), 0.1);
    let config = m.run_config(RunConfig {
        gravity_ramp: Some(1.0),
        ..RunConfig::default()
    });
    let mut sim = Simulation::new(m.method, scene, config).unwrap();
    assert!(sim.run(3.0, u64::MAX, |_, _| {}).is_completed());
    let p = sim.particles().p[first] / (rho0 * g * depth);
    // 3 % of ρgH: the hydrostatic study's tolerance for the settled profile (the discrete
    // gradient moment of Wendland C2 and the settling residue give 0.5–1.5 %).
    assert!(
        (p - expected).abs() < 0.03,
        "p/(ρgH) = {p}, hydrostatic Shepard mean {expected}"
    );
}

/// The README's comparison with measured pressures, at a coarse resolution, with VTK output:
/// `esph run dam-break` in the Buchner 2002 tank (another size than Martin & Moyce's, so
/// the front checks find no reference and fail, as the README says).
#[test]
fn a_dam_break_in_another_tank_writes_its_wall_pressure_and_vtk_series() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let out = std::env::temp_dir().join(format!("esph-buchner-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let run = std::process::Command::new(env!("CARGO_BIN_EXE_esph"))
        .current_dir(&root)
        .args([
            "run",
            "dam-break",
            "--jobs",
            "2",
            "--set",
            "column.width=1.2",
            "--set",
            "column.height=0.6",
            "--set",
            "tank.length=3.22",
            "--set",
            "tank.height=2.0",
            "--set",
            "t_end_front_scale=3.0",
            "--set",
            "pressure.probes=[{name=\"P1\", x=3.22, y=0.16, reference=\"buchner_2002_p1\"}, {name=\"P2\", x=3.22, y=0.584, reference=\"buchner_2002_p2\"}]",
            "--set",
            "sweep.convergence.method=[\"sph\"]",
            "--set",
            "sweep.convergence.resolution=[30]",
            "--set",
            "sweep.modern.resolution=[30]",
            // The test reads the probes and the VTK series, not the comparison: one modern
            // method is enough (eSPH-δ⁺ at 2× its cost would only lengthen the test).
            "--set",
            "sweep.modern.method=[\"delta_plus_sph\"]",
            // The best-against-best replicas are statistics for the claims: one case each.
            "--set",
            "sweep.best_coarse.method=[\"delta_sph\"]",
            "--set",
            "sweep.best_coarse.replica=[1]",
            "--set",
            "sweep.best_coarse.resolution=[30]",
            "--set",
            "sweep.best_fine.method=[\"delta_sph\"]",
            "--set",
            "sweep.best_fine.replica=[1]",
            "--vtk-every",
            "0.25",
            "--out",
        ])
        .arg(&out)
        .output()
        .expect("binary runs");
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert_eq!(run.status.code(), Some(1), "{stdout}");
    assert!(
        stdout.contains("FAIL front_rms_sph_finest_quick"),
        "{stdout}"
    );
    let dir = out.join("dam-break");
    let series = read(&dir.join("series_pressure.csv"));
    assert!(series.starts_with("case,t,probe,p\n"), "{series}");
    let probes: std::collections::BTreeSet<&str> = series
        .lines()
        .skip(1)
        .filter_map(|l| l.split(',').nth(2))
        .collect();
    assert_eq!(probes.into_iter().collect::<Vec<_>>(), ["1", "2"]);
    let metrics = read(&dir.join("metrics.csv"));
    let value = |name: &str| -> f64 {
        metrics
            .lines()
            .find(|l| l.split(',').nth(1) == Some(name))
            .and_then(|l| l.rsplit(',').next())
            .and_then(|v| v.parse().ok())
            .unwrap_or_else(|| panic!("no metric {name}:\n{metrics}"))
    };
    // The front reaches the far wall at t·sqrt(g/H) ≈ 2.4 (Buchner): P1 is hit before the end.
    let (peak, impact) = (value("p_peak.P1"), value("impact_t.P1"));
    assert!(peak > 0.1 * 1000.0 * 9.81 * 0.6, "peak {peak} Pa");
    assert!(impact > 0.0 && impact < 3.0 / (0.5f64.sqrt() * (9.81f64 / 1.2).sqrt()));
    let figure = read(&dir.join("series_wall_pressure_P1.csv"));
    assert!(figure.contains("measured (buchner_2002_p1)"), "{figure}");
    let report = read(&dir.join("report.md"));
    for needle in [
        "### Wall pressure",
        "## Methods as run",
        "## Particle data (VTK)",
    ] {
        assert!(report.contains(needle), "report.md lacks `{needle}`");
    }
    let slug = "group_convergence_method_sph_resolution_30";
    let pvd = out
        .join("vtk/dam-break")
        .join(slug)
        .join(format!("{slug}.pvd"));
    assert!(report.contains(&format!("../vtk/dam-break/{slug}/{slug}.pvd")));
    // index.html, one directory up, links the same series.
    let index = read(&out.join("index.html"));
    assert!(index.contains(&format!("href=\"vtk/dam-break/{slug}/{slug}.pvd\"")));
    let frames = read(&pvd).matches("<DataSet").count();
    assert!(frames >= 3, "{frames} frames");
    let last = esph::vtk::read_vtu(&pvd.with_file_name(format!("{slug}_00001.vtu"))).unwrap();
    for array in [
        "position", "velocity", "density", "pressure", "a", "b", "axis",
    ] {
        assert!(last.arrays.contains_key(array), "frame lacks `{array}`");
    }
    std::fs::remove_dir_all(&out).unwrap();
}
