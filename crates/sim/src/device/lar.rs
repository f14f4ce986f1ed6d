//! The 1-DOF devices of the \[lar\] teleoperator (its Table I, linear at home), for the
//! daemon's DFR session: `lar_master1`, the therapist's master handle held rigidly by a
//! simulated therapist arm, and `lar_patient1`, the patient's slave handle pushed by a
//! simulated hand. Both are a [`HandlePlant`] in handle coordinates (`p = l theta`, lever
//! `l` = 0.2667 m): the robot's joint inertia and damping seen at the handle (`M / l^2`,
//! `B / l^2`) coupled to the human, RK4 over 10 substeps per 1 ms with the human's force held
//! (the sim's DFR runner's choices). Joint torques `tau` act as the handle force `tau / l`.
//!
//! Sensors as in the simulator's \[lar\] runs: the handle force sensor reads the human's
//! force on the handle (`wrench`) from the state at the end of the last step, plus 0.1 N of
//! white noise; the encoder quantises the joint angle to 2^20 counts per revolution.
//!
//! The therapist arm is the average of \[lar\] Table II (M 1.92 kg, B 55.54 N s/m, K 1454.52
//! N/m) with a voluntary force of 0.3 N RMS (white noise through a 0.5 Hz 2nd-order low-pass):
//! what `telerehab ident impedance` must recover from the session's log. The patient's hand
//! (0.5 kg, 5 N s/m) pushes with raised-cosine pushes of 15-35 N every 2.1-2.9 s.

use telerehab_core::ident::Butterworth2;

use super::{DeviceOutput, MAX_DOF, SimulatedDevice};
use crate::SimError;
use crate::human::Push;
use crate::plant::{Compensation, HandlePlant, MechanicalImpedance};
use crate::rng::Rng;

/// Lever of both handles (m), \[lar\] Table I.
pub const LEVER: f64 = 0.2667;
/// Master joint inertia (kg m^2), \[lar\] Table I.
pub const MASTER_INERTIA: f64 = 0.052;
/// Slave joint inertia (kg m^2) and damping (N m s/rad), \[lar\] Table I.
pub const SLAVE_INERTIA: f64 = 0.086;
/// Slave joint damping (N m s/rad).
pub const SLAVE_DAMPING: f64 = 7.92;
/// The simulated therapist arm: mass (kg), damping (N s/m), stiffness (N/m), \[lar\] Table II.
pub const THERAPIST_ARM: (f64, f64, f64) = (1.92, 55.54, 1454.52);
/// The simulated patient hand: mass (kg), damping (N s/m).
pub const PATIENT_HAND: (f64, f64) = (0.5, 5.0);
/// Force sensor noise, standard deviation (N).
pub const FORCE_NOISE: f64 = 0.1;
/// Encoder counts per revolution.
pub const ENCODER_COUNTS: f64 = 1_048_576.0;
const SUBSTEPS: usize = 10;

/// What drives the human of a [`LarDevice`].
#[derive(Debug, Clone)]
enum Human {
    /// The therapist's voluntary force: white noise through `filter`, scaled by `gain` (N).
    Therapist {
        filter: Butterworth2,
        z: [f64; 2],
        gain: f64,
        f: f64,
    },
    /// The patient's pushes.
    Patient { next: Push, rng: Rng },
}

/// A push of the ranges of the `lar-1dof` scenario, starting at `start` (s).
pub(crate) fn draw_push(rng: &mut Rng, start: f64) -> Push {
    let mut u = |a: f64, b: f64| a + (b - a) * rng.uniform();
    Push {
        start,
        rise: u(0.08, 0.20),
        hold: u(0.2, 0.6),
        fall: u(0.2, 0.4),
        force: u(15.0, 35.0),
    }
}

/// When push `p` ends (s).
pub(crate) fn push_end(p: &Push) -> f64 {
    p.start + p.rise + p.hold + p.fall
}

/// A 1-DOF \[lar\] handle with its simulated human.
#[derive(Debug, Clone)]
pub struct LarDevice {
    plant: HandlePlant,
    human: Human,
    noise: Rng,
    /// Handle force of the last step (N, before noise) and the measured one.
    f_h: f64,
    f_measured: f64,
    u_last: f64,
}

/// The encoder's angle (rad): `theta` quantised to [`ENCODER_COUNTS`] per revolution.
pub(crate) fn quantise(theta: f64) -> f64 {
    let step = 2.0 * std::f64::consts::PI / ENCODER_COUNTS;
    (theta / step).round() * step
}

impl LarDevice {
    /// The therapist's master handle, seeded by `seed` (voluntary force and sensor noise).
    pub fn master(seed: u64) -> Result<Self, SimError> {
        let l2 = LEVER * LEVER;
        let robot = MechanicalImpedance::mass_spring_damper(MASTER_INERTIA / l2, 0.0, 0.0);
        let (m, b, k) = THERAPIST_ARM;
        let arm = MechanicalImpedance::mass_spring_damper(m, b, k);
        let plant = HandlePlant::new(robot, arm, Compensation::None)?;
        let filter = Butterworth2::low_pass(0.5, 1e-3)
            .map_err(|e| SimError::scenario("therapist.voluntary_fc", e.to_string()))?;
        // Unit-variance white noise through the filter has variance sum(h^2) (impulse
        // response h): scale it to 0.3 N RMS.
        let (mut z, mut power) = ([0.0f64; 2], 0.0);
        for k in 0..200_000 {
            let x = if k == 0 { 1.0 } else { 0.0 };
            let y = filter.b[0] * x + z[0];
            z[0] = filter.b[1] * x - filter.a[0] * y + z[1];
            z[1] = filter.b[2] * x - filter.a[1] * y;
            power += y * y;
        }
        let mut rng = Rng::new(seed);
        Ok(Self {
            plant,
            human: Human::Therapist {
                filter,
                z: [0.0; 2],
                gain: 0.3 / power.sqrt(),
                f: 0.0,
            },
            noise: rng.fork(0x4E4F_4953),
            f_h: 0.0,
            f_measured: 0.0,
            u_last: 0.0,
        })
    }

    /// The patient's slave handle, seeded by `seed` (pushes and sensor noise).
    pub fn slave(seed: u64) -> Result<Self, SimError> {
        let l2 = LEVER * LEVER;
        let robot =
            MechanicalImpedance::mass_spring_damper(SLAVE_INERTIA / l2, SLAVE_DAMPING / l2, 0.0);
        let (m, b) = PATIENT_HAND;
        let hand = MechanicalImpedance::mass_spring_damper(m, b, 0.0);
        let plant = HandlePlant::new(robot, hand, Compensation::None)?;
        let mut rng = Rng::new(seed);
        let mut pushes = rng.fork(0x5055_5348);
        let first = 1.0 + 0.5 * pushes.uniform();
        let next = draw_push(&mut pushes, first);
        Ok(Self {
            plant,
            human: Human::Patient { next, rng: pushes },
            noise: rng.fork(0x4E4F_4953),
            f_h: 0.0,
            f_measured: 0.0,
            u_last: 0.0,
        })
    }

    /// The human's voluntary force at `t` (N), advancing its generator to `t`.
    fn voluntary(&mut self, t: f64) -> f64 {
        match &mut self.human {
            Human::Therapist { filter, z, gain, f } => {
                let x = self.noise.normal();
                let y = filter.b[0] * x + z[0];
                z[0] = filter.b[1] * x - filter.a[0] * y + z[1];
                z[1] = filter.b[2] * x - filter.a[1] * y;
                *f = *gain * y;
                *f
            }
            Human::Patient { next, rng } => {
                if t >= push_end(next) {
                    let gap = 2.1 + 0.8 * rng.uniform();
                    *next = draw_push(rng, next.start + gap);
                }
                next.at(t)
            }
        }
    }

    fn advance(&mut self, t: f64, dt: f64, u: f64) {
        let f_star = self.voluntary(t);
        // The sensor reads the state at the end of the last step, before the new force.
        self.f_h = self.plant.sensor_force(self.u_last, f_star);
        self.f_measured = self.f_h + FORCE_NOISE * self.noise.normal();
        let h = dt / SUBSTEPS as f64;
        for _ in 0..SUBSTEPS {
            self.plant.step_with(h, u, f_star, f_star, f_star);
        }
        self.u_last = u;
    }
}

impl SimulatedDevice for LarDevice {
    fn dof(&self) -> usize {
        1
    }

    /// Under a handle force `f_act[0]` (N).
    fn step(&mut self, t: f64, dt: f64, f_act: &[f64; MAX_DOF]) {
        self.advance(t, dt, f_act[0]);
    }

    fn supports_joint_torque(&self) -> bool {
        true
    }

    /// Under a joint torque `tau[0]` (N m), the handle force `tau / l`.
    fn step_joint(&mut self, t: f64, dt: f64, tau: &[f64; MAX_DOF]) {
        self.advance(t, dt, tau[0] / LEVER);
    }

    fn output(&self) -> DeviceOutput {
        let mut o = DeviceOutput::default();
        let theta = quantise(self.plant.position() / LEVER);
        o.q[0] = theta;
        o.qdot[0] = self.plant.velocity() / LEVER;
        o.x[0] = LEVER * theta;
        o.xdot[0] = self.plant.velocity();
        o.wrench[0] = self.f_measured;
        o
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_master_rests_on_the_arm_spring_and_a_torque_moves_it_statically_by_tau_over_l_k() {
        let mut d = LarDevice::master(1).unwrap();
        let tau = [0.5, 0.0, 0.0, 0.0, 0.0, 0.0];
        for k in 0..5000 {
            d.step_joint(k as f64 * 1e-3, 1e-3, &tau);
        }
        // Statics: K p = tau / l (the voluntary force is 0.3 N RMS: +-1 mm at most here).
        let p = d.output().x[0];
        let expect = 0.5 / LEVER / THERAPIST_ARM.2;
        assert!((p - expect).abs() < 0.3e-3, "p {p} m, expected {expect} m");
        // The arm's force on the handle opposes the displacement (sign of `wrench`).
        assert!(d.output().wrench[0] < -1.0, "{:?}", d.output().wrench);
    }

    #[test]
    fn the_patient_pushes_the_free_slave_handle_forward() {
        let mut d = LarDevice::slave(2).unwrap();
        let mut peak: f64 = 0.0;
        for k in 0..4000 {
            d.step(k as f64 * 1e-3, 1e-3, &[0.0; MAX_DOF]);
            peak = peak.max(d.output().wrench[0]);
        }
        assert!(peak > 10.0, "a 15-35 N push reached the sensor: {peak} N");
        assert!(d.output().xdot[0] > 0.0 || d.output().x[0] > 0.05);
    }
}
