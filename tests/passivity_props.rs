//! Property tests of the invariants that make the system safe (issue: foundation, sec. 6).

use nalgebra::Vector1;
use proptest::prelude::*;
use telerehab_core::passivity::{Mtdpc, MtdpcConfig, StabiliserConfig, Tdpc, TdpcConfig};
use telerehab_core::therapy::TherapyMode;
use telerehab_sim::human::{SineTerm, VoluntaryForce};
use telerehab_sim::network::{ChannelConfig, DelayProfile};
use telerehab_sim::plant::{Compensation, MechanicalImpedance};
use telerehab_sim::runner::run_teleop;
use telerehab_sim::scenario::{Analysis, PhaseSpec, RunSpec, TeleopScenario};

fn channel() -> impl Strategy<Value = ChannelConfig> {
    (
        0.0..0.5f64,
        0.0..0.05f64,
        0.0..0.5f64,
        0.0..1.0f64,
        0.0..0.1f64,
        0u8..3,
    )
        .prop_map(|(mean, jitter, loss, w, amp, kind)| {
            let delay = match kind {
                0 => DelayProfile::Constant(mean),
                1 => DelayProfile::Sinusoidal {
                    mean: mean.max(amp),
                    amplitude: amp,
                    omega: w * 3.0,
                },
                _ => DelayProfile::Sampled(vec![(0.0, mean), (5.0, amp * 5.0), (10.0, mean)]),
            };
            ChannelConfig {
                delay,
                jitter,
                loss,
                reorder: 0.0,
                reorder_delay: 0.0,
            }
        })
}

fn voluntary() -> impl Strategy<Value = VoluntaryForce> {
    prop::collection::vec((-5.0..5.0f64, 0.2..6.0f64, 0.0..6.3f64), 1..4).prop_map(|t| {
        VoluntaryForce::Sines(
            t.into_iter()
                .map(|(amplitude, omega, phase)| SineTerm {
                    amplitude,
                    omega,
                    phase,
                })
                .collect(),
        )
    })
}

/// Two phases: no therapy, then a therapist of gain in [-50, 50] from t = 2 s.
fn phases(gain: f64) -> Vec<PhaseSpec> {
    let mode = if gain < 0.0 {
        TherapyMode::Resistive
    } else {
        TherapyMode::PowerAssistive
    };
    vec![
        PhaseSpec {
            name: "none".into(),
            start: 0.0,
            mode: TherapyMode::None,
            gain: 0.0,
            goal: None,
        },
        PhaseSpec {
            name: "therapy".into(),
            start: 2.0,
            mode,
            gain,
            goal: None,
        },
    ]
}

#[allow(clippy::too_many_arguments)]
fn scenario(
    forward: ChannelConfig,
    backward: ChannelConfig,
    f: VoluntaryForce,
    limb_damping: f64,
    compensation: Compensation,
    controller_dt: f64,
    duration: f64,
    run: RunSpec,
) -> TeleopScenario {
    TeleopScenario {
        name: "prop".into(),
        description: String::new(),
        duration,
        physics_dt: 0.001,
        controller_dt,
        seed: 11,
        master: MechanicalImpedance::mass_spring_damper(2.0, 2.0, 0.0),
        compensation,
        limb: MechanicalImpedance::mass_spring_damper(1.0, limb_damping, 0.0),
        voluntary: f,
        forward,
        backward,
        analysis: Analysis {
            settle: 0.0,
            divergence_speed: 1.0e3,
            tail: 1.0,
            growth: 1.5,
        },
        runs: vec![run],
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, .. ProptestConfig::default() })]

    /// The credited passivity integral of the stabilised port (appendix, eq. 44 with the
    /// limb credit) never goes below zero, for M-TDPC with any Gamma_w and for TDPC.
    #[test]
    fn credited_passivity_integral_stays_non_negative(
        fwd in channel(), bwd in channel(), f in voluntary(),
        gain in -50.0..50.0f64, gamma_w in 0.0..=1.0f64, xi_p in 0.0..20.0f64,
        xi_r in 0.0..2.0f64, use_tdpc in any::<bool>(),
    ) {
        let controller = if use_tdpc {
            StabiliserConfig::Tdpc(TdpcConfig::new(0.01).unwrap().with_gamma_w(gamma_w).unwrap())
        } else {
            StabiliserConfig::Mtdpc(MtdpcConfig::new(0.01, xi_p, xi_r, gamma_w).unwrap())
        };
        let run = RunSpec { name: "r".into(), controller, phases: phases(gain) };
        let s = scenario(fwd, bwd, f, 8.0, Compensation::Viscous, 0.01, 12.0, run.clone());
        let out = run_teleop(&s, &run).unwrap();
        prop_assert!(out.min_credited_energy >= -1e-9, "min {}", out.min_credited_energy);
        let e = out.trace.column("credited_energy").unwrap();
        prop_assert!(e.iter().all(|x| x.is_finite() && *x >= -1e-9));
    }

    /// With the controller at the physics rate and a limb whose damping is at least 10 %
    /// above the credit xi_p - xi_r, the whole interconnection seen from the patient's
    /// voluntary force is passive at every sample, and bounded.
    #[test]
    fn interconnection_is_passive_from_the_voluntary_force(
        fwd in channel(), bwd in channel(), f in voluntary(),
        gain in -50.0..50.0f64, gamma_w in 0.0..=1.0f64, xi_p in 0.0..20.0f64,
        xi_r in 0.0..2.0f64, extra in 1.1..3.0f64,
    ) {
        let credit = (xi_p - xi_r).max(0.0);
        let limb_damping = (extra * credit).max(0.5);
        let controller =
            StabiliserConfig::Mtdpc(MtdpcConfig::new(0.001, xi_p, xi_r, gamma_w).unwrap());
        let run = RunSpec { name: "r".into(), controller, phases: phases(gain) };
        let s = scenario(fwd, bwd, f, limb_damping, Compensation::Ideal, 0.001, 10.0, run.clone());
        let out = run_teleop(&s, &run).unwrap();
        prop_assert!(out.diverged_at.is_none());
        prop_assert!(out.min_patient_energy >= -1e-6, "int f* v dt reached {}", out.min_patient_energy);
        prop_assert!(out.peak_speed < 50.0, "peak speed {}", out.peak_speed);
    }

    /// Outputs are finite for any input, NaN and infinities included.
    #[test]
    fn outputs_are_finite_for_any_input(
        seq in prop::collection::vec(
            (prop_oneof![any::<f64>(), Just(f64::NAN), Just(f64::INFINITY), -1e3..1e3f64],
             prop_oneof![any::<f64>(), Just(f64::NEG_INFINITY), -1e4..1e4f64]),
            1..200),
        gamma_w in 0.0..=1.0f64,
    ) {
        let mut m = Mtdpc::<1>::new(MtdpcConfig::new(0.01, 8.05, 1.05, gamma_w).unwrap());
        let mut t = Tdpc::<1>::new(TdpcConfig::new(0.01).unwrap().with_gamma_w(gamma_w).unwrap());
        for (v, f) in seq {
            let (v, f) = (Vector1::new(v), Vector1::new(f));
            let a = m.step(&v, &f);
            let b = t.step(&v, &f);
            prop_assert!(a[0].is_finite() && b[0].is_finite());
            let tel = m.telemetry();
            prop_assert!(tel.alpha.is_finite() && tel.observed_energy.is_finite());
            prop_assert!(tel.credited_energy.is_finite());
        }
    }
}

#[test]
fn same_scenario_and_seed_give_bit_identical_traces() {
    let lossy = ChannelConfig {
        delay: DelayProfile::Constant(0.08),
        jitter: 0.02,
        loss: 0.2,
        reorder: 0.1,
        reorder_delay: 0.05,
    };
    let run = RunSpec {
        name: "r".into(),
        controller: StabiliserConfig::Mtdpc(MtdpcConfig::new(0.01, 8.05, 1.05, 0.7).unwrap()),
        phases: phases(16.0),
    };
    let f = VoluntaryForce::Sines(vec![SineTerm {
        amplitude: 2.0,
        omega: 1.0,
        phase: 0.0,
    }]);
    let s = scenario(
        lossy.clone(),
        lossy,
        f,
        8.0,
        Compensation::Viscous,
        0.01,
        20.0,
        run.clone(),
    );
    let a = run_teleop(&s, &run).unwrap();
    let b = run_teleop(&s, &run).unwrap();
    assert!(
        a.forward.lost > 0 && a.backward.stale > 0,
        "impairments were exercised"
    );
    for (ca, cb) in a.trace.columns.iter().zip(&b.trace.columns) {
        let bits_a: Vec<u64> = ca.data.iter().map(|x| x.to_bits()).collect();
        let bits_b: Vec<u64> = cb.data.iter().map(|x| x.to_bits()).collect();
        assert_eq!(bits_a, bits_b, "column {}", ca.name);
    }
    // A different seed changes the loss pattern.
    let mut s2 = s.clone();
    s2.seed = 12;
    let c = run_teleop(&s2, &run).unwrap();
    assert_ne!(a.forward.lost, c.forward.lost);
}

#[test]
fn over_crediting_a_soft_limb_breaks_passivity() {
    // The same check as above fails when the credit xi_p - xi_r exceeds the limb's real
    // damping: the M-TDPC then lets through energy the limb cannot absorb.
    let delay = ChannelConfig::with_delay(DelayProfile::Constant(0.08));
    let run = RunSpec {
        name: "r".into(),
        controller: StabiliserConfig::Mtdpc(MtdpcConfig::new(0.001, 20.0, 0.0, 1.0).unwrap()),
        phases: phases(40.0),
    };
    let f = VoluntaryForce::Sines(vec![SineTerm {
        amplitude: 2.0,
        omega: 1.0,
        phase: 0.0,
    }]);
    let s = scenario(
        delay.clone(),
        delay,
        f,
        2.0,
        Compensation::Ideal,
        0.001,
        10.0,
        run.clone(),
    );
    let out = run_teleop(&s, &run).unwrap();
    assert!(
        out.min_patient_energy < -1e-3 || out.diverged_at.is_some(),
        "min energy {}",
        out.min_patient_energy
    );
}
