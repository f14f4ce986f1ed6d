//! EOP identification (\[mtdpc\], sec. VI.A, Remark 6): the robot imposes a multisine
//! position perturbation on a relaxed limb (no voluntary force) and the EOP is estimated
//! from the measured handle force and velocity by eq. (31).
//!
//! The perturbation's frequencies lie on the record's frequency grid (multiples of 1/T), so
//! the record holds whole periods and the stored-energy terms of the limb (`m v^2 / 2`,
//! `k x^2 / 2`) cancel between start and end; the robot starts on the trajectory. Phases
//! follow Schroeder's rule to keep the peak low; the sum is scaled to the stated peak.

use nalgebra::Vector1;
use telerehab_core::passivity::EopEstimator;

use crate::SimError;
use crate::plant::{Compensation, HandlePlant};
use crate::rng::Rng;
use crate::scenario::{EopScenario, LimbSpec, Perturbation};
use crate::trace::Trace;

/// Trace columns of an identification run.
pub const COLUMNS: &[(&str, &str)] = &[
    ("t", "s"),
    ("x_d", "m"),
    ("x_p", "m"),
    ("v_p", "m/s"),
    ("f_p", "N"),
];

/// The multisine: frequencies (Hz), phases (rad) and common amplitude (m).
#[derive(Debug, Clone, PartialEq)]
pub struct Multisine {
    /// Frequencies (Hz).
    pub freqs: Vec<f64>,
    /// Phases (rad).
    pub phases: Vec<f64>,
    /// Amplitude of each component (m).
    pub amplitude: f64,
}

impl Multisine {
    /// The perturbation of `p` over a record of `duration` seconds.
    pub fn new(p: &Perturbation, duration: f64) -> Self {
        let k = p.components;
        let df = 1.0 / duration;
        let mut freqs: Vec<f64> = (0..k)
            .map(|i| {
                let f = if k == 1 {
                    p.f_min
                } else {
                    p.f_min + (p.f_max - p.f_min) * i as f64 / (k - 1) as f64
                };
                ((f / df).round().max(1.0)) * df
            })
            .collect();
        freqs.dedup();
        let n = freqs.len() as f64;
        let phases = (0..freqs.len())
            .map(|i| -std::f64::consts::PI * (i as f64) * (i as f64 + 1.0) / n)
            .collect();
        let mut m = Multisine {
            freqs,
            phases,
            amplitude: 1.0,
        };
        let samples = 20000;
        let peak = (0..samples)
            .map(|i| m.position(duration * i as f64 / samples as f64).abs())
            .fold(0.0, f64::max);
        m.amplitude = p.peak / peak;
        m
    }

    fn sum(&self, t: f64, derivative: u32) -> f64 {
        let tau = 2.0 * std::f64::consts::PI;
        self.freqs
            .iter()
            .zip(&self.phases)
            .map(|(&f, &ph)| {
                let w = tau * f;
                let arg = w * t + ph;
                match derivative {
                    0 => arg.sin(),
                    1 => w * arg.cos(),
                    _ => -w * w * arg.sin(),
                }
            })
            .sum::<f64>()
            * self.amplitude
    }

    /// Position (m).
    pub fn position(&self, t: f64) -> f64 {
        self.sum(t, 0)
    }
    /// Velocity (m/s).
    pub fn velocity(&self, t: f64) -> f64 {
        self.sum(t, 1)
    }
    /// Acceleration (m/s^2).
    pub fn acceleration(&self, t: f64) -> f64 {
        self.sum(t, 2)
    }
}

/// What the identification of one limb produced.
#[derive(Debug, Clone)]
pub struct IdentificationOutcome {
    /// Limb name.
    pub name: String,
    /// EOP estimate by eq. (31) (N s/m).
    pub eop: Option<f64>,
    /// The simulated limb's true damping (N s/m).
    pub true_damping: f64,
    /// RMS position-tracking error of the robot (m).
    pub tracking_rms: f64,
    /// The record.
    pub trace: Trace,
}

/// Identifies one limb.
pub fn run_identification(
    s: &EopScenario,
    limb: &LimbSpec,
) -> Result<IdentificationOutcome, SimError> {
    let h = s.physics_dt;
    let steps = (s.duration / h).round() as usize;
    let sine = Multisine::new(&s.perturbation, s.duration);
    let mut plant = HandlePlant::new(s.robot.clone(), limb.impedance.clone(), Compensation::None)?;
    plant.set_motion(sine.position(0.0), sine.velocity(0.0));
    let mut rng = Rng::new(s.seed);
    let (kp, kd) = s.tracking;
    let mut est = EopEstimator::new();
    let mut trace = Trace::with_columns(&limb.name, COLUMNS);
    let decimate = ((0.01 / h).round() as usize).max(1);
    let mut err2 = 0.0;
    let mut u_held = 0.0;
    for k in 0..steps {
        let t = k as f64 * h;
        let (xd, vd, ad) = (sine.position(t), sine.velocity(t), sine.acceleration(t));
        let (x, v) = (plant.position(), plant.velocity());
        // The sensor is sampled before the new command is computed, so it sees the plant
        // under the command held since the last sample (causal sampling).
        // Measured handle force: the patient applies f_p = -f_react (no voluntary force).
        let f_p = plant.sensor_force(u_held, 0.0) + s.sensor_noise * rng.normal();
        // PD tracking plus the robot's own inverse dynamics as feedforward; the limb is
        // unknown to the robot.
        let u = kp * (xd - x) + kd * (vd - v) + s.robot.force(&[xd, vd, ad]);
        // eq. (31): f_react = -f_p during identification.
        est.push(&Vector1::new(-f_p), &Vector1::new(v), h);
        err2 += (xd - x) * (xd - x);
        if k % decimate == 0 {
            trace.push(&[t, xd, x, v, f_p]);
        }
        plant.step(h, u, |_| 0.0);
        u_held = u;
    }
    Ok(IdentificationOutcome {
        name: limb.name.clone(),
        eop: est.estimate(),
        true_damping: limb.impedance.damping(),
        tracking_rms: (err2 / steps.max(1) as f64).sqrt(),
        trace,
    })
}
