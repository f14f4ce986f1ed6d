//! A counting global allocator proves that the \[lar\] laws of `telerehab_core::control` and the
//! identifier of `telerehab_core::ident` allocate nothing per step (the identifier's scratch is
//! the caller's).

mod common;

use common::bytes_allocated_by;
use nalgebra::{Complex, Matrix1, Matrix2, Vector1, Vector2};
use telerehab_core::Law;
use telerehab_core::control::dfr::{Dfr, DfrConfig, DfrInput};
use telerehab_core::control::hybrid::{Convention, DfrLinear, Mbk};
use telerehab_core::control::ndob::{Ndob, NdobConfig};
use telerehab_core::control::replay_impedance::{ReplayConfig, ReplayImpedance, ReplayInput};
use telerehab_core::ident::{IdentConfig, IdentScratch, identify_axis};
use telerehab_core::robot::{Handle1, Handle1Params};

#[test]
fn the_counter_sees_an_allocation() {
    assert!(bytes_allocated_by(|| drop(std::hint::black_box(vec![0u8; 64]))) >= 64);
}

#[test]
fn lar_laws_allocate_nothing() {
    let mut dfr = Dfr::new(
        DfrConfig::new(
            Vector2::new(0.3, 0.3),
            Vector2::new(4629.5, 1468.61),
            Vector2::new(57.87, 18.36),
            Matrix2::new(1.0, 0.0, -1.0, 1.0),
        )
        .unwrap(),
    );
    let mut ndob = Ndob::<2>::new(NdobConfig::from_bounds(10.0, 50.0, 10.0, 1e-3).unwrap());
    let model = Handle1::new(Handle1Params {
        lever: 0.2667,
        inertia: 0.15,
        ..Handle1Params::screwdriver_handle()
    })
    .unwrap();
    let cfg = ReplayConfig::new(
        Matrix1::new(4.2),
        Matrix1::new(107.8),
        Matrix1::new(2505.6),
        1e-3,
        1.0,
        Vector1::zeros(),
        Some(NdobConfig::from_bounds(0.0, 1050.0, 0.15, 1e-3).unwrap()),
    )
    .unwrap();
    let mut replay = ReplayImpedance::new(cfg, model);
    let lin = DfrLinear::<2>::lar_planar();
    let th = Mbk::diagonal(
        Vector2::new(3.379, 0.518),
        Vector2::new(25.15, 12.96),
        Vector2::new(980.552, 112.617),
    );
    let m = Matrix2::new(1.35, 0.086, 0.086, 0.086);
    let n = bytes_allocated_by(|| {
        for k in 0..500 {
            let s = k as f64 * 1e-3;
            let x = Vector2::new(s.sin(), 0.5 * s.cos());
            let nan = if k % 100 == 7 { f64::NAN } else { 0.0 };
            std::hint::black_box(dfr.step(&DfrInput {
                theta_m: x,
                omega_m: x,
                theta_s: x * 0.9,
                omega_s: x,
                f_p: x * (10.0 + nan),
                j_m: Matrix2::identity(),
            }));
            std::hint::black_box(ndob.estimate(&m, &Vector2::zeros(), &x));
            ndob.applied(&x);
            std::hint::black_box(replay.step(&ReplayInput {
                theta: Vector1::new(0.05 * s.sin() + nan),
                f_p: Vector1::new(20.0 * s),
            }));
            if k % 100 == 0 {
                let _ = std::hint::black_box(lin.displayed_impedance(
                    &th,
                    Complex::new(0.0, 1.0 + s),
                    Convention::Consistent,
                ));
            }
        }
        let _ = std::hint::black_box(lin.fit_low_frequency(&th, Convention::AsPrinted, 1.0));
    });
    assert_eq!(n, 0, "{n} bytes allocated");
}

#[test]
fn the_identifier_allocates_nothing_beyond_its_scratch() {
    let len = 6000;
    let p: Vec<f64> = (0..len)
        .map(|k| {
            let t = (k % 2500) as f64 * 1e-3;
            if t > 0.5 {
                0.01 * (-(t - 0.5) * 5.0).exp() * (t - 0.5).sin()
            } else {
                0.0
            }
        })
        .collect();
    let f: Vec<f64> = p.iter().map(|x| -1000.0 * x).collect();
    let (mut a, mut b, mut c, mut d, mut e) = (
        vec![0.0; len],
        vec![0.0; len],
        vec![0.0; len],
        vec![0.0; len],
        vec![0.0; len],
    );
    let mut onsets = vec![0usize; 16];
    let cfg = IdentConfig::paper(1e-3).unwrap();
    let n = bytes_allocated_by(|| {
        let mut s = IdentScratch {
            p: &mut a,
            f: &mut b,
            v: &mut c,
            a: &mut d,
            power: &mut e,
            onsets: &mut onsets,
        };
        let _ = std::hint::black_box(identify_axis(&p, &f, &cfg, &mut s));
    });
    assert_eq!(n, 0, "{n} bytes allocated");
}
