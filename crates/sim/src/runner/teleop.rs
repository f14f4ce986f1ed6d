//! The two-site delayed teleoperation of \[mtdpc\] (Fig. 3-4, 7), one DOF.
//!
//! Each controller sample `n` (period `controller_dt`):
//! 1. patient site: measure `v_p`, take the newest received therapist force `f_th_hat`,
//!    stabilise it (`f_th_mod`), command the master `u = c_1 v_p + f_th_mod` (eq. 9, with
//!    the compensation of [`Compensation`](crate::plant::Compensation)), send `v_p`;
//! 2. therapist site: take the newest received velocity `v_p_hat`, compute
//!    `f_th = D_th v_p_hat` (eqs. 6-8) for the phase in force, send it back.
//!
//! The plant then advances `controller_dt / physics_dt` physics steps with `u` held and the
//! patient's voluntary force evaluated continuously. The run stops early, marked diverged,
//! when `|v_p|` exceeds the scenario's divergence speed or stops being finite.

use nalgebra::Vector1;
use telerehab_core::Law;
use telerehab_core::passivity::{PatientStabiliser, PortInput};
use telerehab_core::therapy::{TherapyMode, VirtualTherapist, VirtualTherapistConfig};

use crate::SimError;
use crate::human::VoluntarySampler;
use crate::network::{Channel, ChannelStats};
use crate::plant::HandlePlant;
use crate::rng::Rng;
use crate::scenario::{RunSpec, TeleopScenario};
use crate::trace::Trace;

/// Trace columns of a teleoperation run, with units.
pub const COLUMNS: &[(&str, &str)] = &[
    ("t", "s"),
    ("phase", "index"),
    ("v_p", "m/s"),
    ("x_p", "m"),
    ("f_star", "N"),
    ("f_p", "N"),
    ("f_th", "N"),
    ("f_th_hat", "N"),
    ("f_th_mod", "N"),
    ("alpha", "N s/m"),
    ("lop_obs", "J"),
    ("credited_energy", "J"),
    ("patient_energy", "J"),
];

/// What one run produced.
#[derive(Debug, Clone)]
pub struct RunOutcome {
    /// The run's name.
    pub name: String,
    /// Samples at the controller rate.
    pub trace: Trace,
    /// Time (s) at which the run diverged, if it did.
    pub diverged_at: Option<f64>,
    /// Patient-to-therapist channel counters.
    pub forward: ChannelStats,
    /// Therapist-to-patient channel counters.
    pub backward: ChannelStats,
    /// Smallest credited passivity integral of the stabilised port seen (J).
    pub min_credited_energy: f64,
    /// Smallest energy the patient's voluntary force had put in, `int f_p* v_p dt` (J),
    /// over every physics step.
    pub min_patient_energy: f64,
    /// Largest |v_p| seen at the physics rate (m/s).
    pub peak_speed: f64,
}

/// Index of the phase in force at `t`.
fn phase_index(run: &RunSpec, t: f64) -> usize {
    run.phases.iter().rposition(|p| p.start <= t).unwrap_or(0)
}

/// Runs one run of a scenario.
pub fn run_teleop(s: &TeleopScenario, run: &RunSpec) -> Result<RunOutcome, SimError> {
    s.validate()?;
    let h = s.physics_dt;
    let ratio = s.ratio();
    let steps = (s.duration / h).round() as usize;
    let mut plant = HandlePlant::new(s.master.clone(), s.limb.clone(), s.compensation)?;
    let mut rng = Rng::new(s.seed);
    let mut forward: Channel<f64> = Channel::new(s.forward.clone(), rng.next_u64());
    let mut backward: Channel<f64> = Channel::new(s.backward.clone(), rng.next_u64());
    let mut stabiliser = PatientStabiliser::<1>::new(run.controller);
    let first = &run.phases[0];
    let cfg = VirtualTherapistConfig::new(s.controller_dt, first.mode, first.gain)
        .map_err(SimError::config(format!("runs.{}.phases[0]", run.name)))?;
    let mut therapist = VirtualTherapist::<1>::new(cfg);
    let mut current_phase = 0usize;

    let mut trace = Trace::with_columns(&run.name, COLUMNS);
    trace.reserve(steps / ratio + 1);
    let mut u = 0.0;
    let mut patient_energy = 0.0;
    let mut min_patient_energy = 0.0f64;
    let mut min_credited = 0.0f64;
    let mut peak_speed = 0.0f64;
    let mut diverged_at = None;
    let mut voluntary = VoluntarySampler::new(&s.voluntary, h);

    for k in 0..steps {
        let t = k as f64 * h;
        if k % ratio == 0 {
            let v = plant.velocity();
            // The handle sensor is sampled before the new command (causal sampling).
            let f_star = voluntary.start();
            let f_p = plant.sensor_force(u, f_star);
            // Patient site.
            let f_hat = backward.receive(t).map_or(0.0, |p| p.payload);
            let port = PortInput::new(Vector1::new(v), Vector1::new(f_hat));
            let f_mod = stabiliser.step(&port)[0];
            let tel = stabiliser.telemetry();
            u = plant.compensation_force(v) + f_mod;
            forward.send(t, v);
            // Therapist site.
            let p = phase_index(run, t);
            if p != current_phase {
                let ph = &run.phases[p];
                therapist
                    .set_mode(ph.mode, ph.gain)
                    .map_err(SimError::config(format!("runs.{}.phases[{p}]", run.name)))?;
                current_phase = p;
            }
            let v_hat = forward.receive(t).map_or(0.0, |p| p.payload);
            let goal = run.phases[current_phase].goal.map_or(0.0, |g| g.at(t));
            let f_th = if run.phases[current_phase].mode == TherapyMode::None {
                0.0
            } else {
                therapist.step(&Vector1::new(v_hat), &Vector1::new(goal))[0]
            };
            backward.send(t, f_th);
            min_credited = min_credited.min(tel.credited_energy);
            trace.push(&[
                t,
                current_phase as f64,
                v,
                plant.position(),
                f_star,
                f_p,
                f_th,
                f_hat,
                f_mod,
                tel.alpha,
                tel.observed_energy,
                tel.credited_energy,
                patient_energy,
            ]);
        }
        // Physics (RK4), and the trapezoidal int f* v over the step. f* is sampled on the
        // half-step grid.
        let v0 = plant.velocity();
        let (f0, fm, f1) = voluntary.step();
        plant.step_with(h, u, f0, fm, f1);
        let v1 = plant.velocity();
        patient_energy += 0.5 * h * (f0 * v0 + f1 * v1);
        min_patient_energy = min_patient_energy.min(patient_energy);
        peak_speed = peak_speed.max(v1.abs());
        if !v1.is_finite() || v1.abs() > s.analysis.divergence_speed {
            diverged_at = Some(t + h);
            break;
        }
    }
    Ok(RunOutcome {
        name: run.name.clone(),
        trace,
        diverged_at,
        forward: forward.stats(),
        backward: backward.stats(),
        min_credited_energy: min_credited,
        min_patient_energy,
        peak_speed: if peak_speed.is_finite() {
            peak_speed
        } else {
            f64::MAX
        },
    })
}
