//! Loop latency of the passivity family: one `step` of each controller.

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::{SVector, Vector1, Vector2};
use std::hint::black_box;
use telerehab_core::passivity::{Mtdpc, MtdpcConfig, Tdpc, TdpcConfig, WindowedEnergyObserver};

/// A fixed pseudo-random input sequence, so every iteration exercises both branches.
fn inputs<const N: usize>() -> Vec<(SVector<f64, N>, SVector<f64, N>)> {
    (0..1024)
        .map(|k| {
            let x = k as f64 * 0.37;
            (
                SVector::from_fn(|i, _| (x + i as f64).sin()),
                SVector::from_fn(|i, _| 16.0 * (x + i as f64 - 0.4).sin()),
            )
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let in1 = inputs::<1>();
    let in2 = inputs::<2>();
    let mut g = c.benchmark_group("passivity");
    let mut m1 = Mtdpc::<1>::new(MtdpcConfig::new(0.01, 8.05, 1.05, 0.7).unwrap());
    let mut k = 0usize;
    g.bench_function("mtdpc_step_n1", |b| {
        b.iter(|| {
            k = (k + 1) & 1023;
            let (v, f): &(Vector1<f64>, Vector1<f64>) = &in1[k];
            black_box(m1.step(black_box(v), black_box(f)))
        })
    });
    let mut m2 = Mtdpc::<2>::new(MtdpcConfig::new(0.01, 5.56, 0.56, 0.7).unwrap());
    g.bench_function("mtdpc_step_n2", |b| {
        b.iter(|| {
            k = (k + 1) & 1023;
            let (v, f): &(Vector2<f64>, Vector2<f64>) = &in2[k];
            black_box(m2.step(black_box(v), black_box(f)))
        })
    });
    let mut t1 = Tdpc::<1>::new(TdpcConfig::new(0.01).unwrap());
    g.bench_function("tdpc_step_n1", |b| {
        b.iter(|| {
            k = (k + 1) & 1023;
            let (v, f) = &in1[k];
            black_box(t1.step(black_box(v), black_box(f)))
        })
    });
    let mut obs = WindowedEnergyObserver::new(0.01, 0.7).unwrap();
    g.bench_function("observer_step", |b| {
        b.iter(|| {
            k = (k + 1) & 1023;
            let (v, f) = &in1[k];
            black_box(obs.observe(black_box(f[0] * v[0])))
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
