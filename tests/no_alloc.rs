//! A counting global allocator proves that no controller's `step` allocates after
//! construction.

mod common;

use common::bytes_allocated_by;
use nalgebra::{SVector, Vector1, Vector2};
use telerehab_core::passivity::{
    EopEstimator, Mtdpc, MtdpcConfig, SopEstimator, Tdpc, TdpcConfig, WindowedEnergyObserver,
};
use telerehab_core::therapy::{TherapyMode, VirtualTherapist, VirtualTherapistConfig};

fn inputs<const N: usize>(k: usize) -> (SVector<f64, N>, SVector<f64, N>) {
    let x = k as f64 * 0.01;
    let v = SVector::<f64, N>::from_fn(|i, _| (x + i as f64).sin());
    let f = SVector::<f64, N>::from_fn(|i, _| 20.0 * (x + i as f64 - 0.3).sin());
    (v, f)
}

#[test]
fn the_counter_sees_an_allocation() {
    let n = bytes_allocated_by(|| {
        let v: Vec<u8> = Vec::with_capacity(64);
        std::hint::black_box(v);
    });
    assert!(n >= 64);
}

#[test]
fn passivity_controllers_allocate_nothing_per_step() {
    let mut m1 = Mtdpc::<1>::new(MtdpcConfig::new(0.01, 8.05, 1.05, 0.7).unwrap());
    let mut m2 = Mtdpc::<2>::new(
        MtdpcConfig::new(0.01, 5.56, 0.56, 0.7)
            .unwrap()
            .with_max_force(30.0)
            .unwrap(),
    );
    let mut t1 = Tdpc::<1>::new(TdpcConfig::new(0.01).unwrap());
    let mut obs = WindowedEnergyObserver::new(0.7, 0.01).unwrap();
    let mut eop = EopEstimator::new();
    let mut sop = SopEstimator::new();
    let bytes = bytes_allocated_by(|| {
        for k in 0..10_000 {
            let (v1, f1) = inputs::<1>(k);
            let (v2, f2) = inputs::<2>(k);
            std::hint::black_box(m1.step(&v1, &f1));
            std::hint::black_box(m2.step(&v2, &f2));
            std::hint::black_box(t1.step(&v1, &f1));
            std::hint::black_box(m1.telemetry());
            std::hint::black_box(obs.observe(f1[0] * v1[0]));
            eop.push(&f1, &v1, 0.01);
            sop.push(&f2, &v2, 0.01);
            // Non-finite input takes the fault path: no allocation there either.
            std::hint::black_box(m1.step(&Vector1::new(f64::NAN), &f1));
            std::hint::black_box(m2.step(&v2, &Vector2::new(f64::INFINITY, 0.0)));
        }
    });
    assert_eq!(bytes, 0, "controller steps allocated {bytes} bytes");
}

#[test]
fn virtual_therapists_allocate_nothing_per_step() {
    let mut t = VirtualTherapist::<2>::new(
        VirtualTherapistConfig::new(0.01, TherapyMode::CoordinationAssistive, 40.0).unwrap(),
    );
    let bytes = bytes_allocated_by(|| {
        for k in 0..10_000 {
            let (v, g) = inputs::<2>(k);
            std::hint::black_box(t.step(&v, &g));
            if k == 5000 {
                t.set_mode(TherapyMode::Resistive, -16.0).unwrap();
            }
        }
    });
    assert_eq!(bytes, 0);
}
