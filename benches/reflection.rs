//! Loop latency of the projection-based reflection laws (\[projection\], eqs. (13)-(17)) and of
//! the L1 norm used by the small-gain test (eq. (15)).

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::{Vector1, Vector3};
use telerehab_core::reflection::{
    AugmentedConfig, AugmentedReflector, ProjectionConfig, ProjectionReflector, Therapy,
};
use telerehab_core::stability::{TransferFunction, l1_norm};

use telerehab::bench_inputs::reflection_inputs as inputs;

fn projection(c: &mut Criterion) {
    let cfg = ProjectionConfig::new(Therapy::Assistive, 1e-6).unwrap();
    let mut r1 = ProjectionReflector::<1>::new(cfg);
    let in1 = inputs::<1>();
    let mut k = 0usize;
    c.bench_function("projection_step_n1", |b| {
        b.iter(|| {
            let (f_th, f_v): &(Vector1<f64>, Vector1<f64>) = &in1[k & 7];
            k = k.wrapping_add(1);
            black_box(r1.step(black_box(f_th), black_box(f_v)))
        })
    });
    let mut r3 = ProjectionReflector::<3>::new(cfg);
    let in3 = inputs::<3>();
    c.bench_function("projection_step_n3", |b| {
        b.iter(|| {
            let (f_th, f_v): &(Vector3<f64>, Vector3<f64>) = &in3[k & 7];
            k = k.wrapping_add(1);
            black_box(r3.step(black_box(f_th), black_box(f_v)))
        })
    });
    let mut a3 =
        AugmentedReflector::<3>::new(AugmentedConfig::new(Therapy::Assistive, 1e-6, 0.6).unwrap());
    c.bench_function("augmented_step_n3", |b| {
        b.iter(|| {
            let (f_th, f_v) = &in3[k & 7];
            k = k.wrapping_add(1);
            black_box(a3.step(black_box(f_th), black_box(f_v)))
        })
    });
    let mut a1 =
        AugmentedReflector::<1>::new(AugmentedConfig::new(Therapy::Assistive, 1e-6, 0.6).unwrap());
    c.bench_function("augmented_step_n1", |b| {
        b.iter(|| {
            let (f_th, f_v) = &in1[k & 7];
            k = k.wrapping_add(1);
            black_box(a1.step(black_box(f_th), black_box(f_v)))
        })
    });
}

fn l1(c: &mut Criterion) {
    // A 4th-order system with a lightly damped pair (zeta = 0.1) and a real pair, so that the
    // impulse response changes sign many times: (s - 1) / ((s^2 + 0.4 s + 4)(s^2 + 3 s + 2)).
    let den = [1.0, 3.4, 7.2, 12.8, 8.0];
    let h = TransferFunction::new(&[1.0, -1.0], &den).unwrap();
    c.bench_function("l1_norm_order4", |b| {
        b.iter(|| black_box(l1_norm(black_box(&h))))
    });
}

criterion_group!(benches, projection, l1);
criterion_main!(benches);
