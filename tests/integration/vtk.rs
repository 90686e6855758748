//! VTK round trip on a real eSPH run: frames written during a dam break with stretched kernels
//! are read back from the `.pvd` series and every array equals the particle state it was
//! written from, bit for bit (positions, velocity, density, pressure, a, b, the kernel axis,
//! kind, id).

use esph::bench::{bench_config, bench_method, bench_scene};
use esph::math::Vector;
use esph::method::Simulation;
use esph::particles::{Kind, Particles};
use esph::smoothing::Stretch;
use esph::smoothing::stretch::short_axis;
use esph::vtk::{SnapshotWriter, kernel_axis, read_pvd, read_vtu};

fn padded(v: &[Vector<2>]) -> Vec<f64> {
    v.iter().flat_map(|x| [x[0], x[1], 0.0]).collect()
}

#[test]
fn an_esph_dam_break_round_trips_through_the_vtk_series() {
    let dir = std::env::temp_dir().join(format!("esph-vtk-roundtrip-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let stretch = Stretch {
        gain: 400.0,
        a_max: 1.8,
    };
    let mut sim = Simulation::new(
        bench_method(Some(stretch)),
        bench_scene(0.1),
        bench_config(),
    )
    .expect("bench scene");
    let mut writer = SnapshotWriter::new(&dir, "esph").unwrap();
    let mut written: Vec<Particles<2>> = Vec::new();
    for step in 1..=1000 {
        sim.step().expect("stable");
        if step % 250 == 0 {
            writer.write(sim.time(), sim.particles()).unwrap();
            written.push(sim.particles().clone());
        }
    }
    let series = read_pvd(&writer.pvd_path()).unwrap();
    assert_eq!(series.len(), 4);
    assert_eq!(series, writer.frames());
    assert!(series.windows(2).all(|w| w[0].0 < w[1].0));
    let mut stretched_total = 0;
    for ((_, file), p) in series.iter().zip(&written) {
        let f = read_vtu(&dir.join(file)).unwrap();
        let n = p.len();
        assert_eq!(f.n_points, n);
        let array = |name: &str, comps: usize| -> &Vec<f64> {
            let (c, v) = &f.arrays[name];
            assert_eq!(*c, comps, "{name}");
            v
        };
        assert_eq!(array("position", 3), &padded(&p.x));
        assert_eq!(array("velocity", 3), &padded(&p.v));
        assert_eq!(array("density", 1), &p.rho);
        assert_eq!(array("pressure", 1), &p.p);
        assert_eq!(array("a", 1), &p.a);
        let b: Vec<f64> = p.a.iter().map(|&a| short_axis::<2>(a)).collect();
        assert_eq!(array("b", 1), &b);
        let axes: Vec<Vector<2>> = (0..n).map(|i| kernel_axis(p.a[i], &p.v[i])).collect();
        assert_eq!(array("axis", 3), &padded(&axes));
        let kinds: Vec<f64> = (0..n)
            .map(|i| match p.kind(i) {
                Kind::Fluid => 0.0,
                Kind::Wall => 1.0,
                Kind::Probe => 2.0,
            })
            .collect();
        assert_eq!(array("kind", 1), &kinds);
        let ids: Vec<f64> = p.id.iter().map(|&i| f64::from(i)).collect();
        assert_eq!(array("id", 1), &ids);
        // The kernels really stretch, and each stretched kernel's axis has length a along v.
        let stretched: Vec<usize> = (0..p.n_fluid()).filter(|&i| p.a[i] > 1.01).collect();
        stretched_total += stretched.len();
        for i in stretched {
            assert!((axes[i].norm() - p.a[i]).abs() <= 1e-12 * p.a[i]);
            assert!(axes[i].dot(&p.v[i]) > 0.0);
        }
    }
    assert!(
        stretched_total > 0,
        "no kernel stretched: the test tests nothing"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
