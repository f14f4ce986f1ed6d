//! The reflection laws' steps, the H_s filter and the stability functions (\[projection\])
//! allocate nothing: a counting global allocator armed around the calls.

mod common;

use common::bytes_allocated_by;
use nalgebra::{SVector, Vector1, Vector3};
use telerehab_core::reflection::{
    AugmentedConfig, AugmentedReflector, PositiveRealFilter, PositiveRealFilterConfig,
    ProjectionConfig, ProjectionReflector, Therapy,
};
use telerehab_core::stability::{
    FrequencyGrid, TransferFunction, check_positive_real, hinf_norm, l1_norm, small_gain,
};

fn sample<const N: usize>(k: usize) -> (SVector<f64, N>, SVector<f64, N>) {
    let x = k as f64 * 0.013;
    (
        SVector::from_fn(|i, _| 30.0 * (x + i as f64 - 1.0).sin()),
        SVector::from_fn(|i, _| (x + i as f64).cos()),
    )
}

#[test]
fn counting_allocator_counts() {
    assert!(bytes_allocated_by(|| drop(std::hint::black_box(vec![0u8; 32]))) >= 32);
}

#[test]
fn reflection_steps_and_the_h_s_filter_allocate_nothing() {
    let mut p1 =
        ProjectionReflector::<1>::new(ProjectionConfig::new(Therapy::Assistive, 1e-6).unwrap());
    let mut p3 =
        ProjectionReflector::<3>::new(ProjectionConfig::new(Therapy::Resistive, 1e-6).unwrap());
    let mut a3 =
        AugmentedReflector::<3>::new(AugmentedConfig::new(Therapy::Assistive, 1e-6, 0.5).unwrap());
    let mut hs = PositiveRealFilter::<3>::new(
        PositiveRealFilterConfig::rational(0.01, &[35.0, 2.0], &[1.0, 0.0]).unwrap(),
    );
    let bytes = bytes_allocated_by(|| {
        for k in 0..10_000 {
            let (f1, v1): (Vector1<f64>, Vector1<f64>) = sample(k);
            let (f3, v3): (Vector3<f64>, Vector3<f64>) = sample(k);
            let f_v = hs.step(&v3);
            std::hint::black_box(p1.step(&f1, &(v1 * 10.0)));
            std::hint::black_box(p3.step(&f3, &f_v));
            std::hint::black_box(a3.step(&f3, &f_v));
        }
        // The refused-input path too.
        std::hint::black_box(p3.step(&Vector3::new(f64::NAN, 0.0, 0.0), &Vector3::zeros()));
        std::hint::black_box(hs.step(&Vector3::new(f64::INFINITY, 0.0, 0.0)));
    });
    assert_eq!(bytes, 0);
}

#[test]
fn stability_functions_allocate_nothing() {
    let hs = TransferFunction::new(&[35.0, 2.0], &[1.0, 0.0]).unwrap();
    let zp = TransferFunction::new(&[80.0, 5.0], &[1.0, 0.0]).unwrap();
    let h4 = TransferFunction::new(&[1.0, -1.0], &[1.0, 3.4, 7.2, 12.8, 8.0]).unwrap();
    let bytes = bytes_allocated_by(|| {
        std::hint::black_box(l1_norm(&h4).unwrap());
        std::hint::black_box(small_gain(&hs, &zp));
        assert!(std::hint::black_box(check_positive_real(&hs)).is_ok());
        std::hint::black_box(hinf_norm(&h4, FrequencyGrid::default()).unwrap());
    });
    assert_eq!(bytes, 0);
}
