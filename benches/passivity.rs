//! Loop latency of the passivity family: one `step` of each controller (inputs and laws
//! from `telerehab::bench_inputs`, shared with `benches/peers.rs`).

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::{Vector1, Vector2};
use std::hint::black_box;
use telerehab::bench_inputs::{mtdpc_n1, mtdpc_n2, port_inputs};
use telerehab_core::passivity::{Tdpc, TdpcConfig, WindowedEnergyObserver};

fn bench(c: &mut Criterion) {
    let in1 = port_inputs::<1>();
    let in2 = port_inputs::<2>();
    let mut g = c.benchmark_group("passivity");
    let mut m1 = mtdpc_n1();
    let mut k = 0usize;
    g.bench_function("mtdpc_step_n1", |b| {
        b.iter(|| {
            k = (k + 1) & 1023;
            let (v, f): &(Vector1<f64>, Vector1<f64>) = &in1[k];
            black_box(m1.step(black_box(v), black_box(f)))
        })
    });
    let mut m2 = mtdpc_n2();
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
