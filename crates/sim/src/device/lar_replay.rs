//! `lar_replay1`: the \[lar\] standalone robot for the daemon's replay session: the patient's
//! 1-DOF rotary plate with about 9 N m of stiction ([`StictionJoint`], \[lar\] spec sec. 6.5,
//! the parameters of the sim's `lar-replay` reproduction), pushed by a simulated hand.
//!
//! - Joint: inertia 0.086 kg m^2, viscous 7.92 N m s/rad (\[lar\] Table I), Stribeck friction
//!   `F_s` 9 N m, `F_c` 6 N m, `v_s` 0.05 rad/s with Karnopp sticking, 5 substeps per 1 ms;
//!   lever 0.2667 m, plate travel `l sin theta`.
//! - Hand: 0.5 kg, 5 N s/m on the plate outside the force sensor; raised-cosine pushes
//!   ([`crate::human::Push`]) of 15-35 N every 2.1-2.9 s from 1-1.5 s, as `lar_patient1`'s.
//! - Sensors: the force sensor reads the hand's force through it from the state at the end of
//!   the last step, plus 0.1 N of white noise; the encoder has 2^20 counts per revolution.
//!
//! Joint torques `tau` (N m) act on the joint; a Cartesian command `f` (N, at the plate) acts
//! as `l cos theta f`. The device reports the joint angle `q`, its velocity `qdot`, the plate
//! travel `x = l sin q` (m), its velocity, and the measured force (`wrench`, N).

use super::lar::{
    FORCE_NOISE, LEVER, PATIENT_HAND, SLAVE_DAMPING, SLAVE_INERTIA, draw_push, push_end, quantise,
};
use super::{DeviceOutput, MAX_DOF, SimulatedDevice};
use crate::human::Push;
use crate::plant::{StictionJoint, StictionJointParams};
use crate::rng::Rng;

/// Breakaway friction `F_s` (N m), Coulomb `F_c` (N m), Stribeck velocity `v_s` (rad/s).
pub const FRICTION: (f64, f64, f64) = (9.0, 6.0, 0.05);
/// Physics substeps per step (5 kHz at 1 ms).
pub const SUBSTEPS: usize = 5;

/// The joint of `lar_replay1`.
pub fn joint_params() -> StictionJointParams {
    let (f_s, f_c, v_s) = FRICTION;
    StictionJointParams {
        l: LEVER,
        inertia: SLAVE_INERTIA,
        b_s: SLAVE_DAMPING,
        hand: [PATIENT_HAND.0, PATIENT_HAND.1],
        f_s,
        f_c,
        v_s,
        substeps: SUBSTEPS,
    }
}

/// The stiction robot with the patient's hand.
#[derive(Debug, Clone)]
pub struct LarReplayDevice {
    joint: StictionJoint,
    next: Push,
    pushes: Rng,
    noise: Rng,
    f_measured: f64,
    f_star: f64,
}

impl LarReplayDevice {
    /// The robot at rest, its pushes and sensor noise seeded by `seed`.
    pub fn new(seed: u64) -> Self {
        let mut rng = Rng::new(seed);
        let mut pushes = rng.fork(0x5055_5348);
        let first = 1.0 + 0.5 * pushes.uniform();
        let next = draw_push(&mut pushes, first);
        Self {
            joint: StictionJoint::new(joint_params()),
            next,
            pushes,
            noise: rng.fork(0x4E4F_4953),
            f_measured: 0.0,
            f_star: 0.0,
        }
    }

    /// The patient's force at `t` (N), advancing the pushes to `t`.
    fn push_at(&mut self, t: f64) -> f64 {
        if t >= push_end(&self.next) {
            let gap = 2.1 + 0.8 * self.pushes.uniform();
            self.next = draw_push(&mut self.pushes, self.next.start + gap);
        }
        self.next.at(t)
    }

    /// The patient's force applied over the last step (N, before the hand's own dynamics).
    pub fn patient_force(&self) -> f64 {
        self.f_star
    }

    /// The joint model (state and parameters).
    pub fn joint(&self) -> &StictionJoint {
        &self.joint
    }

    fn advance(&mut self, t: f64, dt: f64, tau: f64) {
        let fs = self.push_at(t);
        // The sensor reads the state at the end of the last step, before the new torque.
        self.f_measured = self.joint.sensor_force(fs) + FORCE_NOISE * self.noise.normal();
        let tau = if tau.is_finite() { tau } else { 0.0 };
        self.joint.step(tau, fs, dt);
        self.f_star = fs;
    }
}

impl SimulatedDevice for LarReplayDevice {
    fn dof(&self) -> usize {
        1
    }

    /// Under a plate force `f_act[0]` (N): the joint torque `l cos theta f`.
    fn step(&mut self, t: f64, dt: f64, f_act: &[f64; MAX_DOF]) {
        let tau = LEVER * self.joint.angle().cos() * f_act[0];
        self.advance(t, dt, tau);
    }

    fn supports_joint_torque(&self) -> bool {
        true
    }

    /// Under a joint torque `tau[0]` (N m).
    fn step_joint(&mut self, t: f64, dt: f64, tau: &[f64; MAX_DOF]) {
        self.advance(t, dt, tau[0]);
    }

    fn output(&self) -> DeviceOutput {
        let mut o = DeviceOutput::default();
        let theta = quantise(self.joint.angle());
        o.q[0] = theta;
        o.qdot[0] = self.joint.velocity();
        o.x[0] = LEVER * theta.sin();
        o.xdot[0] = self.joint.plate_velocity();
        o.wrench[0] = self.f_measured;
        o
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn without_a_torque_the_pushes_never_break_the_stiction_but_a_helping_torque_does() {
        // 35 N at the plate is 9.3 N m minus the hand's share: the free robot moves at most
        // at the strongest pushes, and far less than with the torque of the pushes doubled.
        let run = |gain: f64| {
            let mut d = LarReplayDevice::new(3);
            let mut peak: f64 = 0.0;
            for k in 0..12_000 {
                let tau = gain * LEVER * d.patient_force();
                d.step_joint(k as f64 * 1e-3, 1e-3, &[tau, 0.0, 0.0, 0.0, 0.0, 0.0]);
                peak = peak.max(d.output().x[0].abs());
            }
            peak
        };
        let (free, helped) = (run(0.0), run(1.0));
        assert!(helped > 5e-3, "helped travel {helped} m");
        assert!(free < 0.2 * helped, "free {free} m vs helped {helped} m");
    }

    #[test]
    fn the_sensor_sees_the_pushes_and_a_nan_torque_is_no_torque() {
        let mut d = LarReplayDevice::new(4);
        let mut peak: f64 = 0.0;
        for k in 0..4000 {
            d.step_joint(k as f64 * 1e-3, 1e-3, &[f64::NAN, 0.0, 0.0, 0.0, 0.0, 0.0]);
            peak = peak.max(d.output().wrench[0]);
            assert!(d.output().q[0].is_finite());
        }
        assert!(peak > 10.0, "a 15-35 N push reached the sensor: {peak} N");
    }
}
