//! The projection-reflection teleoperation of \[projection\] (sec. II, VI), one DOF.
//!
//! Each controller sample `n` (period `controller_dt`):
//! 1. patient site: measure `v_p` (the output of `Z_p^{-1}` with the force held since the
//!    last sample: causal sampling), filter `f_v = H_s v_p` (eq. 12), take the newest received
//!    therapist force `f_th_hat`, compute `f_r` with the run's law, send `v_p`;
//! 2. therapist site: take the newest received `v_p_hat`; from the contact time on,
//!    `f_th = (Z_th + K_th) v_p_hat` (eq. 10; the therapist's dynamics start at rest at
//!    contact), zero before; send `f_th` back.
//!
//! The patient then advances `controller_dt / physics_dt` RK4 steps of
//! `V_p = Z_p^{-1} (F_p^* - F_r)` (eq. 9) with `f_r` held and `f_p^*` evaluated continuously.
//! The run stops, marked diverged, when `|v_p|` exceeds the divergence speed.

use nalgebra::Vector1;
use telerehab_core::reflection::{AugmentedReflector, PositiveRealFilter, ProjectionReflector};

use crate::SimError;
use crate::human::VoluntarySampler;
use crate::network::{Channel, ChannelStats};
use crate::plant::Lti;
use crate::rng::Rng;
use crate::scenario::{NamedNetwork, ProjectionRun, ProjectionScenario, ReflectionLaw};
use crate::trace::Trace;

/// Trace columns of a projection run, with units.
pub const PROJECTION_COLUMNS: &[(&str, &str)] = &[
    ("t", "s"),
    ("v_p", "m/s"),
    ("x_p", "m"),
    ("f_star", "N"),
    ("f_v", "N"),
    ("f_th", "N"),
    ("f_th_hat", "N"),
    ("f_r", "N"),
    ("ratio", "1"),
    ("coefficient", "1"),
    ("augmented", "bool"),
    ("law_on", "bool"),
];

/// What one run under one network produced.
#[derive(Debug, Clone)]
pub struct ProjectionOutcome {
    /// The run's name.
    pub run: String,
    /// The network's name.
    pub network: String,
    /// Samples at the controller rate (trace name `<run>.<network>`).
    pub trace: Trace,
    /// Time (s) at which the run diverged, if it did.
    pub diverged_at: Option<f64>,
    /// Patient-to-therapist channel counters.
    pub forward: ChannelStats,
    /// Therapist-to-patient channel counters.
    pub backward: ChannelStats,
}

enum Law {
    Direct,
    Scaled(f64),
    Projection(ProjectionReflector<1>),
    Augmented(AugmentedReflector<1>),
}

/// Runs `run` of `s` under `net`.
pub fn run_projection(
    s: &ProjectionScenario,
    run: &ProjectionRun,
    net: &NamedNetwork,
) -> Result<ProjectionOutcome, SimError> {
    let h = s.physics_dt;
    let ratio = s.ratio();
    let steps = (s.duration / h).round() as usize;
    let mut patient = Lti::new(&s.patient_admittance);
    let mut therapist = Lti::new(&s.therapist);
    let mut hs = PositiveRealFilter::<1>::new(s.h_s);
    let mut rng = Rng::new(s.seed);
    let mut forward: Channel<f64> = Channel::new(net.forward.clone(), rng.next_u64());
    let mut backward: Channel<f64> = Channel::new(net.backward.clone(), rng.next_u64());
    let mut law = match run.law {
        ReflectionLaw::Direct => Law::Direct,
        ReflectionLaw::SmallGainDirect { kappa, .. } => Law::Scaled(kappa),
        ReflectionLaw::Projection(c) => Law::Projection(ProjectionReflector::new(c)),
        ReflectionLaw::Augmented(c) => Law::Augmented(AugmentedReflector::new(c)),
    };
    let mut trace = Trace::with_columns(&format!("{}.{}", run.name, net.name), PROJECTION_COLUMNS);
    trace.reserve(steps / ratio + 1);
    let mut f_r = 0.0_f64;
    let mut x_p = 0.0_f64;
    let mut diverged_at = None;
    let dt = s.controller_dt;
    let mut voluntary = VoluntarySampler::new(&s.voluntary, h);

    for k in 0..steps {
        let t = k as f64 * h;
        if k % ratio == 0 {
            let f_star = voluntary.start();
            let v = patient.output(f_star - f_r);
            // Patient site.
            let f_v = hs.step(&Vector1::new(v))[0];
            let f_hat = backward.receive(t).map_or(0.0, |p| p.payload);
            let law_on = run.switch_off_at.is_none_or(|off| t < off);
            let (mut ratio_p, mut coef, mut aug) = (0.0, 0.0, false);
            f_r = if !law_on {
                f_hat
            } else {
                match &mut law {
                    Law::Direct => f_hat,
                    Law::Scaled(kappa) => *kappa * f_hat,
                    Law::Projection(p) => {
                        let out = p.step(&Vector1::new(f_hat), &Vector1::new(f_v))[0];
                        let tel = p.telemetry();
                        (ratio_p, coef) = (tel.ratio, tel.coefficient);
                        out
                    }
                    Law::Augmented(p) => {
                        let out = p.step(&Vector1::new(f_hat), &Vector1::new(f_v))[0];
                        let tel = p.telemetry();
                        (ratio_p, coef, aug) = (tel.ratio, tel.coefficient, tel.augmented);
                        out
                    }
                }
            };
            forward.send(t, v);
            // Therapist site.
            let v_hat = forward.receive(t).map_or(0.0, |p| p.payload);
            let f_th = if t >= s.therapist_start {
                let f = therapist.output(v_hat);
                therapist.step(dt, |_| v_hat);
                f
            } else {
                0.0
            };
            backward.send(t, f_th);
            trace.push(&[
                t,
                v,
                x_p,
                f_star,
                f_v,
                f_th,
                f_hat,
                f_r,
                ratio_p,
                coef,
                f64::from(u8::from(aug)),
                f64::from(u8::from(law_on)),
            ]);
        }
        let (f0, fm, f1) = voluntary.step();
        let v0 = patient.output(f0 - f_r);
        patient.step_with(h, f0 - f_r, fm - f_r, f1 - f_r);
        let v1 = patient.output(f1 - f_r);
        x_p += 0.5 * h * (v0 + v1);
        if !v1.is_finite() || v1.abs() > s.analysis.divergence_speed {
            diverged_at = Some(t + h);
            break;
        }
    }
    Ok(ProjectionOutcome {
        run: run.name.clone(),
        network: net.name.clone(),
        trace,
        diverged_at,
        forward: forward.stats(),
        backward: backward.stats(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::{Scenario, parse};

    #[test]
    fn the_virtual_therapist_waits_for_the_first_therapist_force() {
        let Scenario::Projection(p) = parse(include_str!(
            "../../scenarios/projection-task-inversion.toml"
        ))
        .unwrap() else {
            panic!("not a projection scenario");
        };
        let aug = p.runs.iter().find(|r| r.name == "augmented").unwrap();
        let out = run_projection(&p, aug, &p.networks[0]).unwrap();
        let t = out.trace.column("t").unwrap();
        let a = out.trace.column("augmented").unwrap();
        let f_hat = out.trace.column("f_th_hat").unwrap();
        let f_r = out.trace.column("f_r").unwrap();
        // Contact at 40 s plus the 1 s + 1 s round trip: nothing arrives before 41 s.
        for i in 0..t.len() {
            if f_hat[i] == 0.0 {
                assert_eq!(a[i], 0.0, "t = {}", t[i]);
                assert_eq!(f_r[i], 0.0, "t = {}", t[i]);
            }
        }
        assert!(t.iter().zip(f_hat).all(|(&ti, &f)| ti >= 41.0 || f == 0.0));
        // ... and it does act once the delayed force turns resistive.
        assert!(a.contains(&1.0));
    }

    #[test]
    fn same_scenario_and_seed_give_bit_identical_traces() {
        let Scenario::Projection(p) = parse(include_str!(
            "../../scenarios/projection-task-inversion.toml"
        ))
        .unwrap() else {
            panic!("not a projection scenario");
        };
        let a = run_projection(&p, &p.runs[2], &p.networks[0]).unwrap();
        let b = run_projection(&p, &p.runs[2], &p.networks[0]).unwrap();
        assert_eq!(a.trace.column("f_r"), b.trace.column("f_r"));
        assert_eq!(a.trace.column("v_p"), b.trace.column("v_p"));
    }
}
