//! The rapier robots (`planar2`, `phantom3`, `handle1`) held by a simple simulated hand.

use nalgebra::Vector3;

use super::error::SimulatedDeviceError;
use super::registry::DeviceId;
use super::{DeviceOutput, MAX_DOF, SimulatedDevice};
use crate::human::VoluntaryForce;
use crate::robot::MultibodyArm;

/// A rapier multibody arm held by a simulated hand: the voluntary force along the robot's
/// drive axis (y for the revolute `handle1`, whose lever points along x; x otherwise) plus
/// a limb damping of [`RapierDevice::LIMB_DAMPING`] on the handle velocity, applied at the
/// end effector. The device's command is a Cartesian force at the handle, applied there too
/// (equivalent to the joint torques `J^T f`).
///
/// Output slot `i` of `x`, `xdot`, `wrench` and of the command is Cartesian axis `axes[i]`:
/// the drive axis first, so a 1-DOF device's slot 0 is the direction its handle moves
/// (y for `handle1`); `planar2` uses (x, y), `phantom3` (x, y, z).
pub struct RapierDevice {
    arm: MultibodyArm,
    dof: usize,
    axes: [usize; 3],
    voluntary: VoluntaryForce,
    /// The hand's force on the handle per Cartesian axis (N).
    f_h: [f64; 3],
}

impl RapierDevice {
    /// Limb damping of the simulated hand (N s/m).
    pub const LIMB_DAMPING: f64 = 8.0;

    /// The shipped robot of `id` (default plant options, 1 kHz physics), held by a hand
    /// pushing with `voluntary` (N).
    pub fn new(id: DeviceId, voluntary: VoluntaryForce) -> Result<Self, SimulatedDeviceError> {
        let robot = match (id.robot(), id.is_simulated()) {
            (Some(r), true) => r,
            _ => return Err(SimulatedDeviceError::NotSimulated(id)),
        };
        let arm = robot
            .plant()
            .map_err(|e| SimulatedDeviceError::Robot(id, e))?;
        let dof = arm.ndofs();
        // Slot order: the drive axis, then the others (only the first `dof` are used).
        let axes = if id == DeviceId::Handle1 {
            [1, 0, 2]
        } else {
            [0, 1, 2]
        };
        if dof > MAX_DOF || dof > axes.len() {
            return Err(SimulatedDeviceError::TooManyJoints(id, dof));
        }
        Ok(Self {
            arm,
            dof,
            axes,
            voluntary,
            f_h: [0.0; 3],
        })
    }

    /// The arm.
    pub fn arm(&self) -> &MultibodyArm {
        &self.arm
    }
}

impl SimulatedDevice for RapierDevice {
    fn dof(&self) -> usize {
        self.dof
    }

    /// One rapier step (the arm's own physics step; `dt` is not used) with the hand's
    /// force from the velocity at the step's start and the voluntary force at `t`.
    fn step(&mut self, t: f64, _dt: f64, f_act: &[f64; MAX_DOF]) {
        self.step_with(t, f_act, &[0.0; MAX_DOF]);
    }

    fn supports_joint_torque(&self) -> bool {
        true
    }

    /// [`Self::step`] with joint torques `tau` (N m or N per joint) instead of a handle force.
    fn step_joint(&mut self, t: f64, _dt: f64, tau: &[f64; MAX_DOF]) {
        self.step_with(t, &[0.0; MAX_DOF], tau);
    }

    fn output(&self) -> DeviceOutput {
        self.output_now()
    }
}

impl RapierDevice {
    /// One step under the handle force `f_act` (N per slot) and joint torques `tau`.
    fn step_with(&mut self, t: f64, f_act: &[f64; MAX_DOF], tau: &[f64; MAX_DOF]) {
        let xd = self.arm.xd();
        let mut f_h = [
            -Self::LIMB_DAMPING * xd[0],
            -Self::LIMB_DAMPING * xd[1],
            -Self::LIMB_DAMPING * xd[2],
        ];
        f_h[self.axes[0]] += self.voluntary.at(t);
        self.f_h = f_h;
        let mut f_ext = Vector3::new(f_h[0], f_h[1], f_h[2]);
        for (slot, &axis) in self.axes.iter().enumerate().take(self.dof) {
            f_ext[axis] += f_act[slot];
        }
        // A refused step (non-finite input) leaves the arm as it was; the state says so.
        let _ = self.arm.step(&tau[..self.dof], f_ext);
    }

    fn output_now(&self) -> DeviceOutput {
        let mut o = DeviceOutput::default();
        for (i, (q, qd)) in self.arm.q().iter().zip(self.arm.qd().iter()).enumerate() {
            o.q[i] = *q;
            o.qdot[i] = *qd;
        }
        let (x, xd) = (self.arm.x(), self.arm.xd());
        for (slot, &axis) in self.axes.iter().enumerate().take(self.dof) {
            o.x[slot] = x[axis];
            o.xdot[slot] = xd[axis];
            o.wrench[slot] = self.f_h[axis];
        }
        o
    }
}
