//! Kernel evaluation throughput: value + gradient per call, isotropic against ellipsoidal
//! (a = 1.5, oblique axis), per dimension, for the cubic spline (the workbench default for
//! smoothing) and the spiky kernel (Müller's pressure kernel). The ratio of the two is the
//! per-evaluation cost of eSPH's shapes; neighbour-search cost is measured in `step`.

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use esph::kernel::{Kernel, KernelKind};
use esph::math::Vector;
use esph::rng::SplitMix64;
use esph::smoothing::{Ellipsoid, Isotropic, KernelShape, shaped_value_gradient};
use std::hint::black_box;

const N: usize = 4096;

fn offsets<const D: usize>() -> Vec<Vector<D>> {
    let mut g = SplitMix64::new(3);
    (0..N)
        .map(|_| Vector::<D>::from_fn(|_, _| g.range(-0.9, 0.9)))
        .collect()
}

fn sum_over<const D: usize, K: Kernel<D>, S: KernelShape<D>>(
    k: &K,
    s: &S,
    rs: &[Vector<D>],
) -> f64 {
    let mut acc = 0.0;
    for r in rs {
        let (w, g) = shaped_value_gradient(k, s, r);
        acc += w + g[0];
    }
    acc
}

fn bench_dim<const D: usize>(c: &mut Criterion) {
    let rs = offsets::<D>();
    let axis = Vector::<D>::from_fn(|i, _| [0.8, 0.45, -0.39][i]);
    let ell = Ellipsoid::<D>::from_axes(1.5, &axis);
    let mut group = c.benchmark_group(format!("kernel_value_gradient_{D}d"));
    group.throughput(Throughput::Elements(N as u64));
    for kind in [KernelKind::CubicSpline, KernelKind::Spiky] {
        let k = kind.build::<D>(1.0).unwrap();
        group.bench_with_input(BenchmarkId::new("isotropic", kind.name()), &rs, |b, rs| {
            b.iter(|| sum_over(&k, &Isotropic, black_box(rs)))
        });
        group.bench_with_input(
            BenchmarkId::new("ellipsoidal", kind.name()),
            &rs,
            |b, rs| b.iter(|| sum_over(&k, &ell, black_box(rs))),
        );
    }
    group.finish();
}

fn kernels(c: &mut Criterion) {
    bench_dim::<2>(c);
    bench_dim::<3>(c);
}

criterion_group!(benches, kernels);
criterion_main!(benches);
