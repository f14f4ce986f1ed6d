//! The daemon runs the core controllers on 3 Cartesian axes and feeds zeros on the axes a
//! site does not use (`crates/io/src/daemon/axes.rs`). This proves that is sound: on an
//! `N = 3` M-TDPC, TDPC or virtual therapist, zero-input axes give exactly zero output and
//! no fault, and the used axes give exactly the output and telemetry of an `N = dof`
//! controller fed the same samples.

use nalgebra::SVector;
use proptest::prelude::*;
use telerehab_core::Fault;
use telerehab_core::passivity::{Mtdpc, MtdpcConfig, Tdpc, TdpcConfig};
use telerehab_core::therapy::{TherapyMode, VirtualTherapist, VirtualTherapistConfig};

/// One sample: hand velocity (m/s) and received force (N) on 3 axes.
type Sample = ([f64; 3], [f64; 3]);

/// The first `D` axes of `a`.
fn head<const D: usize>(a: &[f64; 3]) -> SVector<f64, D> {
    SVector::from_fn(|i, _| a[i])
}

/// The first `D` axes of `a`, zeros on the others.
fn padded<const D: usize>(a: &[f64; 3]) -> SVector<f64, 3> {
    SVector::from_fn(|i, _| if i < D { a[i] } else { 0.0 })
}

/// Refused-input faults (the ones a zero axis must never raise).
fn refused(f: Fault) -> bool {
    f.contains(Fault::NON_FINITE_INPUT) || f.contains(Fault::INPUT_OUT_OF_RANGE)
}

fn mtdpc_and_tdpc_match<const D: usize>(samples: &[Sample], max_force: Option<f64>) {
    let dt = 1e-3;
    let mut m = MtdpcConfig::new(dt, 8.05, 1.05, 0.7).unwrap();
    let mut t = TdpcConfig::new(dt).unwrap().with_gamma_w(0.7).unwrap();
    if let Some(f) = max_force {
        m = m.with_max_force(f).unwrap();
        t = t
            .with_limits(telerehab_core::passivity::StabilizerLimits {
                max_force: Some(f),
                ..Default::default()
            })
            .unwrap();
    }
    let (mut m3, mut md) = (Mtdpc::<3>::new(m), Mtdpc::<D>::new(m));
    let (mut t3, mut td) = (Tdpc::<3>::new(t), Tdpc::<D>::new(t));
    for (k, (v, f)) in samples.iter().enumerate() {
        let out3 = m3.step(&padded::<D>(v), &padded::<D>(f));
        let outd = md.step(&head::<D>(v), &head::<D>(f));
        let tout3 = t3.step(&padded::<D>(v), &padded::<D>(f));
        let toutd = td.step(&head::<D>(v), &head::<D>(f));
        for i in 0..3 {
            if i < D {
                assert_eq!(out3[i], outd[i], "mtdpc sample {k} axis {i}");
                assert_eq!(tout3[i], toutd[i], "tdpc sample {k} axis {i}");
            } else {
                assert_eq!(out3[i], 0.0, "mtdpc sample {k} unused axis {i}");
                assert_eq!(tout3[i], 0.0, "tdpc sample {k} unused axis {i}");
            }
        }
        assert_eq!(m3.telemetry(), md.telemetry(), "mtdpc telemetry {k}");
        assert_eq!(t3.telemetry(), td.telemetry(), "tdpc telemetry {k}");
        assert!(!refused(m3.telemetry().fault) && !refused(t3.telemetry().fault));
    }
}

fn therapist_matches<const D: usize>(samples: &[Sample], mode: TherapyMode, gain: f64) {
    let cfg = VirtualTherapistConfig::new(1e-3, mode, gain).unwrap();
    let (mut a3, mut ad) = (
        VirtualTherapist::<3>::new(cfg),
        VirtualTherapist::<D>::new(cfg),
    );
    for (k, (v, goal)) in samples.iter().enumerate() {
        let out3 = a3.step(&padded::<D>(v), &padded::<D>(goal));
        let outd = ad.step(&head::<D>(v), &head::<D>(goal));
        for i in 0..3 {
            if i < D {
                assert_eq!(out3[i], outd[i], "therapist {mode:?} sample {k} axis {i}");
            } else {
                assert_eq!(
                    out3[i], 0.0,
                    "therapist {mode:?} sample {k} unused axis {i}"
                );
            }
        }
        assert_eq!(a3.telemetry().fault, Fault::NONE);
    }
}

fn samples() -> impl Strategy<Value = Vec<Sample>> {
    prop::collection::vec(
        (
            prop::array::uniform3(-2.0..2.0f64),
            prop::array::uniform3(-60.0..60.0f64),
        ),
        1..400,
    )
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn zero_inputs_on_unused_axes_give_zero_output_and_the_dof_controller_on_the_others(
        s in samples(),
        saturate in any::<bool>(),
    ) {
        let max_force = saturate.then_some(30.0);
        mtdpc_and_tdpc_match::<1>(&s, max_force);
        mtdpc_and_tdpc_match::<2>(&s, max_force);
        mtdpc_and_tdpc_match::<3>(&s, max_force);
        for (mode, gain) in [
            (TherapyMode::Resistive, -16.0),
            (TherapyMode::PowerAssistive, 16.0),
            (TherapyMode::CoordinationAssistive, 5.0),
            (TherapyMode::None, 0.0),
        ] {
            let goals: Vec<Sample> = s.iter().map(|(v, f)| (*v, [f[0] / 60.0, f[1] / 60.0, f[2] / 60.0])).collect();
            therapist_matches::<1>(&goals, mode, gain);
            therapist_matches::<2>(&goals, mode, gain);
        }
    }
}

#[test]
fn all_zero_inputs_give_zero_output_and_no_fault_at_all() {
    let dt = 1e-3;
    let mut m = Mtdpc::<3>::new(
        MtdpcConfig::new(dt, 8.05, 1.05, 0.7)
            .unwrap()
            .with_max_force(30.0)
            .unwrap(),
    );
    let mut t = Tdpc::<3>::new(TdpcConfig::new(dt).unwrap());
    let mut vt = VirtualTherapist::<3>::new(
        VirtualTherapistConfig::new(dt, TherapyMode::Resistive, -16.0).unwrap(),
    );
    let z = SVector::<f64, 3>::zeros();
    for _ in 0..1000 {
        assert_eq!(m.step(&z, &z), z);
        assert_eq!(m.telemetry().fault, Fault::NONE);
        assert_eq!(m.telemetry().alpha, 0.0);
        assert_eq!(t.step(&z, &z), z);
        assert_eq!(t.telemetry().fault, Fault::NONE);
        assert_eq!(vt.step(&z, &z), z);
        assert_eq!(vt.telemetry().fault, Fault::NONE);
    }
}
