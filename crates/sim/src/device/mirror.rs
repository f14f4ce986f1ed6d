//! The simulated robots of the three-site mirror-therapy session of \[mirror\]: a `planar2`
//! held by a therapist who draws the intended squares, by the patient's functional arm, or by
//! the impaired arm (spec section 5's humans, eq. 9).
//!
//! Positions are relative to the handle's position at start (each robot's own workspace
//! origin). The therapist's hand is an impedance `Z_T = (M_T, B_T, K_T)` about a moving
//! equilibrium point on the square (`F = K_T (x_ref - x) + B_T (v_ref - v)`, the square
//! shifted so that its first corner is the start), the limbs passive impedances about the
//! start (`F = -B v - K x`). The hands' masses are not added to the rapier arm (the robot's
//! own inertia carries the motion); their damping and stiffness are.

use nalgebra::{Vector2, Vector3};

use super::error::SimulatedDeviceError;
use super::registry::DeviceId;
use super::{DeviceOutput, MAX_DOF, SimulatedDevice};
use crate::human2d::{Square, square_reference};
use crate::robot::{Device, MultibodyArm};

/// Who holds the handle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum MirrorHand {
    /// The therapist drawing squares: arm damping (N s/m) and stiffness (N/m) about the
    /// moving point.
    Therapist {
        /// The intended square.
        square: Square,
        /// `B_T` (N s/m).
        damping: f64,
        /// `K_T` (N/m).
        stiffness: f64,
    },
    /// A passive arm about the start: damping (N s/m), stiffness (N/m).
    Passive {
        /// `B` (N s/m).
        damping: f64,
        /// `K` (N/m).
        stiffness: f64,
    },
}

impl MirrorHand {
    /// Spec section 5: half side 0.05 m, 3 s minimum-jerk sides, 1 s holds; `Z_T` (10, 300).
    pub fn therapist() -> Self {
        MirrorHand::Therapist {
            square: Square {
                half_side: 0.05,
                move_time: 3.0,
                hold_time: 1.0,
            },
            damping: 10.0,
            stiffness: 300.0,
        }
    }

    /// The relaxed functional arm of phase I, (6, 20).
    pub fn functional() -> Self {
        MirrorHand::Passive {
            damping: 6.0,
            stiffness: 20.0,
        }
    }

    /// The passive impaired arm of scenario 1, (6, 20).
    pub fn impaired() -> Self {
        MirrorHand::Passive {
            damping: 6.0,
            stiffness: 20.0,
        }
    }

    /// The hand's force on the handle (N) at relative position `x` (m), velocity `v` (m/s),
    /// time `t` (s).
    pub fn force(&self, t: f64, x: Vector2<f64>, v: Vector2<f64>) -> Vector2<f64> {
        match *self {
            MirrorHand::Therapist {
                square,
                damping,
                stiffness,
            } => {
                let (r0, _) = square_reference(&square, 0.0);
                let (r, vr) = square_reference(&square, t);
                (r - r0 - x) * stiffness + (vr - v) * damping
            }
            MirrorHand::Passive { damping, stiffness } => -(v * damping) - x * stiffness,
        }
    }
}

/// A `planar2` (rapier) held by one of the mirror session's humans. Slots (x, y); the command
/// is a Cartesian force at the handle (N).
pub struct MirrorDevice {
    arm: MultibodyArm,
    hand: MirrorHand,
    origin: Vector3<f64>,
    f_h: Vector2<f64>,
}

impl MirrorDevice {
    /// The shipped `planar2` held by `hand`.
    pub fn new(id: DeviceId, hand: MirrorHand) -> Result<Self, SimulatedDeviceError> {
        let arm = Device::Planar2
            .plant()
            .map_err(|e| SimulatedDeviceError::Robot(id, e))?;
        let origin = arm.x();
        Ok(Self {
            arm,
            hand,
            origin,
            f_h: Vector2::zeros(),
        })
    }

    fn relative(&self) -> (Vector2<f64>, Vector2<f64>) {
        let (x, xd) = (self.arm.x() - self.origin, self.arm.xd());
        (Vector2::new(x[0], x[1]), Vector2::new(xd[0], xd[1]))
    }
}

impl SimulatedDevice for MirrorDevice {
    fn dof(&self) -> usize {
        2
    }

    /// One rapier step with the hand's force from the state at the step's start.
    fn step(&mut self, t: f64, _dt: f64, f_act: &[f64; MAX_DOF]) {
        let (x, v) = self.relative();
        let f_h = self.hand.force(t, x, v);
        self.f_h = if f_h.iter().all(|f| f.is_finite()) {
            f_h
        } else {
            Vector2::zeros()
        };
        let f_ext = Vector3::new(self.f_h[0] + f_act[0], self.f_h[1] + f_act[1], 0.0);
        let tau = [0.0; 2];
        // A refused step (non-finite command) leaves the arm as it was.
        let _ = self.arm.step(&tau, f_ext);
    }

    fn output(&self) -> DeviceOutput {
        let mut o = DeviceOutput::default();
        for (i, (q, qd)) in self.arm.q().iter().zip(self.arm.qd().iter()).enumerate() {
            o.q[i] = *q;
            o.qdot[i] = *qd;
        }
        let (x, xd) = (self.arm.x(), self.arm.xd());
        for i in 0..2 {
            o.x[i] = x[i];
            o.xdot[i] = xd[i];
            o.wrench[i] = self.f_h[i];
        }
        o
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_therapist_draws_the_square_and_the_passive_arms_hold_still() {
        let mut d = MirrorDevice::new(DeviceId::Planar2, MirrorHand::therapist()).unwrap();
        let f = [0.0; MAX_DOF];
        let x0 = d.output().x;
        // After the first side (3 s move + hold), the hand has moved +2h along x.
        for k in 0..3500 {
            d.step(k as f64 * 1e-3, 1e-3, &f);
        }
        let o = d.output();
        let dx = o.x[0] - x0[0];
        assert!((dx - 0.1).abs() < 0.02, "first side along +x: {dx} m");
        assert!((o.x[1] - x0[1]).abs() < 0.02);
        let mut p = MirrorDevice::new(DeviceId::Planar2, MirrorHand::functional()).unwrap();
        for k in 0..1000 {
            p.step(k as f64 * 1e-3, 1e-3, &f);
        }
        let o = p.output();
        assert!((o.x[0] - x0[0]).abs() < 1e-3 && o.xdot[0].abs() < 1e-3);
    }
}
