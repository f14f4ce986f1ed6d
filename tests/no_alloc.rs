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
    let mut obs = WindowedEnergyObserver::new(0.01, 0.7).unwrap();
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

#[test]
fn every_law_allocates_nothing_through_the_contract() {
    use telerehab_core::Law;
    use telerehab_core::passivity::{PatientStabiliser, PortInput, StabiliserConfig};
    use telerehab_core::reflection::{
        AugmentedConfig, AugmentedReflector, PositiveRealFilter, PositiveRealFilterConfig,
        ProjectionConfig, ProjectionReflector, ReflectionInput, Therapy,
    };
    use telerehab_core::therapy::TherapistInput;

    let m = MtdpcConfig::new(0.01, 8.05, 1.05, 0.7).unwrap();
    let mut laws = [
        PatientStabiliser::<2>::new(StabiliserConfig::Mtdpc(m)),
        PatientStabiliser::<2>::new(StabiliserConfig::Tdpc(TdpcConfig::new(0.01).unwrap())),
        PatientStabiliser::<2>::new(StabiliserConfig::none(Some(30.0)).unwrap()),
    ];
    let mut proj =
        ProjectionReflector::<2>::new(ProjectionConfig::new(Therapy::Assistive, 1e-6).unwrap());
    let mut aug =
        AugmentedReflector::<2>::new(AugmentedConfig::new(Therapy::Resistive, 1e-6, 0.5).unwrap());
    let mut hs = PositiveRealFilter::<2>::new(
        PositiveRealFilterConfig::gain_integral(0.01, 35.0, 2.0).unwrap(),
    );
    let mut vt = VirtualTherapist::<2>::new(
        VirtualTherapistConfig::new(0.01, TherapyMode::PowerAssistive, 16.0).unwrap(),
    );
    let ports: [PortInput<2>; 64] = core::array::from_fn(|k| {
        let (v, f) = inputs::<2>(k);
        PortInput::new(v, if k == 7 { f * f64::NAN } else { f })
    });
    let mut out = [SVector::<f64, 2>::zeros(); 64];
    let bytes = bytes_allocated_by(|| {
        for _ in 0..100 {
            for law in laws.iter_mut() {
                std::hint::black_box(law.run(&ports, &mut out));
                std::hint::black_box(law.telemetry());
                std::hint::black_box(law.fault());
            }
            for (k, p) in ports.iter().enumerate() {
                let f_v = hs.step(&p.v_p);
                let r = ReflectionInput {
                    f_th_hat: p.f_th_hat,
                    f_v,
                };
                std::hint::black_box(Law::step(&mut proj, &r));
                std::hint::black_box(Law::step(&mut aug, &r));
                let t = TherapistInput {
                    v_th: p.v_p,
                    x_goal: SVector::zeros(),
                };
                std::hint::black_box(Law::step(&mut vt, &t));
                if k == 0 {
                    Law::reset(&mut hs);
                }
            }
        }
    });
    assert_eq!(
        bytes, 0,
        "laws allocated {bytes} bytes through the contract"
    );
}
