//! The simulated robots of the \[aan\] session, each held by its simulated human, with the
//! values of `aan-levels` (crates/sim/scenarios/aan-levels.toml says why each was chosen).
//!
//! - `aan_patient2`: the planar2 master (rapier plant) held by the spring patient. The
//!   springs have zero rest length and pull toward the circle's centre (0.20, 0.30) m with a
//!   total `K_e = 49.44 N/m` and `b_e = 0.5 N s/m`: 4.4 N at 11 mm inside the 0.1 m circle, the
//!   paper's level-1 force. The arm starts at rest on the circle's start point (0.30, 0.30) m.
//! - `aan_therapist3`: the phantom3 slave (rapier plant, gravity on) at rest at home, held by
//!   the guiding therapist. The hand is off until 50 s; then `F_h = sigma(t) y` with
//!   `tau_h y_dot = -(K_p x_s + K_i int x_s + B xd_s) - y`, `K_p = 20 N/m`,
//!   `K_i = 50 N/(m s)`, `B = 6 N s/m`, `tau_h = 0.1 s`, and `sigma` ramping 0 -> 1 over 1 s.
//!   `x_s` is the tip relative to its home.
//!
//! Both take joint torques. Positions and velocities are the analytic model's, in the model's
//! base frame, from the plant's joint state. The wrench is the human's force on the handle, as
//! the handle's sensor reads it.

use nalgebra::{Vector2, Vector3};
use telerehab_core::robot::{Phantom3, Planar2, RobotModel};

use super::error::SimulatedDeviceError;
use super::registry::DeviceId;
use super::{DeviceOutput, MAX_DOF, SimulatedDevice};
use crate::human2d::StiffEnvironment;
use crate::robot::models::{phantom3_model, planar2_model};
use crate::robot::{Device, MultibodyArm};

/// Circle centre (m, planar2's base frame).
pub const CENTRE: [f64; 2] = [0.20, 0.30];
/// Circle radius (m).
pub const RADIUS: f64 = 0.1;
/// The spring patient's total stiffness `K_e` (N/m).
pub const PATIENT_STIFFNESS: f64 = 49.44;
/// The spring patient's damping `b_e` (N s/m).
pub const PATIENT_DAMPING: f64 = 0.5;
/// When the therapist's hand starts guiding by default (s, device time: `aan-levels`' 50 s).
pub const THERAPIST_START: f64 = 50.0;

/// The guiding therapist's gains (`aan-levels`' `[therapist]`).
const KP: f64 = 20.0;
const KI: f64 = 50.0;
const B: f64 = 6.0;
const LAG: f64 = 0.1;
const RAMP: f64 = 1.0;

enum Human {
    Patient {
        model: Planar2,
        env: StiffEnvironment,
    },
    Therapist {
        model: Phantom3,
        origin: Vector3<f64>,
        start: f64,
        y: Vector2<f64>,
        integral: Vector2<f64>,
    },
}

/// A rapier robot of the \[aan\] session with its human.
pub struct AanDevice {
    arm: MultibodyArm,
    dof: usize,
    human: Human,
    f_h: Vector3<f64>,
}

fn plant(id: DeviceId, d: Device) -> Result<MultibodyArm, SimulatedDeviceError> {
    d.plant().map_err(|e| SimulatedDeviceError::Robot(id, e))
}

impl AanDevice {
    /// `aan_patient2`: planar2 with the spring patient, at rest on the circle's start point.
    pub fn patient() -> Result<Self, SimulatedDeviceError> {
        let id = DeviceId::AanPatient2;
        let mut arm = plant(id, Device::Planar2)?;
        let model = planar2_model().map_err(|e| SimulatedDeviceError::Robot(id, e))?;
        let centre = Vector2::new(CENTRE[0], CENTRE[1]);
        let env = StiffEnvironment::ring(
            centre,
            4,
            PATIENT_STIFFNESS / 4.0,
            0.3,
            0.0,
            PATIENT_DAMPING,
        )
        .map_err(|e| SimulatedDeviceError::Plant(id, e))?;
        // Newton from an elbow-up guess to the start point (centre + (r, 0))
        let start = centre + Vector2::new(RADIUS, 0.0);
        let mut q = Vector2::new(0.3, 0.2);
        for _ in 0..60 {
            if let Some(inv) = model.jacobian(&q).try_inverse() {
                q += inv * (start - model.fk(&q));
            }
        }
        let _ = arm.set_state(q.as_slice(), &[0.0, 0.0]);
        Ok(Self {
            arm,
            dof: 2,
            human: Human::Patient { model, env },
            f_h: Vector3::zeros(),
        })
    }

    /// `aan_therapist3`: phantom3 at home with the guiding therapist (hand off until
    /// [`THERAPIST_START`]).
    pub fn therapist() -> Result<Self, SimulatedDeviceError> {
        Self::therapist_guiding_from(THERAPIST_START)
    }

    /// `aan_therapist3` whose therapist starts guiding at `start` (s of device time, finite
    /// and >= 0; refused by name otherwise).
    pub fn therapist_guiding_from(start: f64) -> Result<Self, SimulatedDeviceError> {
        let id = DeviceId::AanTherapist3;
        if !(start.is_finite() && start >= 0.0) {
            return Err(SimulatedDeviceError::Plant(
                id,
                crate::SimError::scenario("guide_start", format!("{start} s: finite and >= 0")),
            ));
        }
        let arm = plant(id, Device::Phantom3)?;
        let model = phantom3_model().map_err(|e| SimulatedDeviceError::Robot(id, e))?;
        let origin = model.fk(&Vector3::zeros());
        Ok(Self {
            arm,
            dof: 3,
            human: Human::Therapist {
                model,
                origin,
                start,
                y: Vector2::zeros(),
                integral: Vector2::zeros(),
            },
            f_h: Vector3::zeros(),
        })
    }

    /// Task position and velocity (m, m/s, the model's base frame) at the plant's state.
    fn task(&self) -> (Vector3<f64>, Vector3<f64>) {
        let (q, qd) = (self.arm.q(), self.arm.qd());
        match &self.human {
            Human::Patient { model, .. } => {
                let (q, qd) = (Vector2::new(q[0], q[1]), Vector2::new(qd[0], qd[1]));
                let (x, xd) = (model.fk(&q), model.jacobian(&q) * qd);
                (Vector3::new(x.x, x.y, 0.0), Vector3::new(xd.x, xd.y, 0.0))
            }
            Human::Therapist { model, .. } => {
                let q = Vector3::new(q[0], q[1], q[2]);
                let qd = Vector3::new(qd[0], qd[1], qd[2]);
                (model.fk(&q), model.jacobian(&q) * qd)
            }
        }
    }

    /// The human's force on the handle (N) at `t` from the state now; advances the
    /// therapist's lag and integral by `dt`.
    fn human_force(&mut self, t: f64, dt: f64) -> Vector3<f64> {
        let (x, xd) = self.task();
        match &mut self.human {
            Human::Patient { env, .. } => {
                let f = env.force(&Vector2::new(x.x, x.y), &Vector2::new(xd.x, xd.y));
                Vector3::new(f.x, f.y, 0.0)
            }
            Human::Therapist {
                origin,
                start,
                y,
                integral,
                ..
            } => {
                if t < *start {
                    return Vector3::zeros();
                }
                let sigma = ((t - *start) / RAMP).min(1.0);
                let f = *y * sigma;
                let xs = Vector2::new(x.x - origin.x, x.y - origin.y);
                let drive = -(xs * KP + *integral * KI + Vector2::new(xd.x, xd.y) * B);
                *y += (drive - *y) * (dt / LAG);
                *integral += xs * dt;
                Vector3::new(f.x, f.y, 0.0)
            }
        }
    }

    fn step_with(&mut self, t: f64, dt: f64, f_act: &[f64; MAX_DOF], tau: &[f64; MAX_DOF]) {
        let f_h = self.human_force(t, dt);
        self.f_h = f_h;
        let mut f_ext = f_h;
        for (i, f) in f_act.iter().enumerate().take(self.dof) {
            f_ext[i] += f;
        }
        // A refused step (non-finite input) leaves the arm as it was; the state says so.
        let _ = self.arm.step(&tau[..self.dof], f_ext);
    }
}

impl SimulatedDevice for AanDevice {
    fn dof(&self) -> usize {
        self.dof
    }

    fn step(&mut self, t: f64, dt: f64, f_act: &[f64; MAX_DOF]) {
        self.step_with(t, dt, f_act, &[0.0; MAX_DOF]);
    }

    fn supports_joint_torque(&self) -> bool {
        true
    }

    fn step_joint(&mut self, t: f64, dt: f64, tau: &[f64; MAX_DOF]) {
        self.step_with(t, dt, &[0.0; MAX_DOF], tau);
    }

    fn output(&self) -> DeviceOutput {
        let mut o = DeviceOutput::default();
        for (i, (q, qd)) in self.arm.q().iter().zip(self.arm.qd()).enumerate() {
            o.q[i] = *q;
            o.qdot[i] = *qd;
        }
        let (x, xd) = self.task();
        for i in 0..self.dof {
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
    fn the_patient_starts_on_the_circle_and_its_springs_pull_toward_the_centre() {
        let mut d = AanDevice::patient().unwrap();
        let o = d.output();
        assert!((o.x[0] - 0.30).abs() < 1e-9 && (o.x[1] - 0.30).abs() < 1e-9);
        d.step_joint(0.0, 1e-3, &[0.0; MAX_DOF]);
        let o = d.output();
        // K_e r = 4.944 N toward -x at the start point
        assert!(
            (o.wrench[0] + PATIENT_STIFFNESS * RADIUS).abs() < 0.01,
            "{o:?}"
        );
        assert!(o.wrench[1].abs() < 0.01);
        // unheld by torques, the springs move the handle toward the centre
        for k in 1..200 {
            d.step_joint(k as f64 * 1e-3, 1e-3, &[0.0; MAX_DOF]);
        }
        assert!(d.output().x[0] < 0.30 && d.output().xdot[0] < 0.0);
    }

    #[test]
    fn the_therapist_keeps_off_until_the_start_then_guides_toward_home() {
        let mut d = AanDevice::therapist().unwrap();
        let dt = 1e-3;
        // hold the handle 5 mm or more off home along +x (a static pose, not stepped)
        let Human::Therapist { model, origin, .. } = &d.human else {
            unreachable!()
        };
        let q = [0.1, -0.1]
            .map(|a| Vector3::new(0.0, a, 0.0))
            .into_iter()
            .find(|q| model.fk(q).x - origin.x > 5e-3)
            .unwrap();
        d.arm.set_state(q.as_slice(), &[0.0; 3]).unwrap();
        for k in 0..200 {
            assert_eq!(d.human_force(k as f64 * dt, dt), Vector3::zeros());
        }
        // after the start and the 1 s ramp the guide pulls back toward home (-x)
        let mut f = Vector3::zeros();
        for k in 0..1500 {
            f = d.human_force(THERAPIST_START + k as f64 * dt, dt);
        }
        assert!(f.x < -0.1 && f.z == 0.0, "{f}");
    }

    #[test]
    fn the_guidance_start_is_a_parameter_and_a_bad_one_is_refused_by_name() {
        let dt = 1e-3;
        let mut d = AanDevice::therapist_guiding_from(2.0).unwrap();
        let Human::Therapist { model, origin, .. } = &d.human else {
            unreachable!()
        };
        let q = Vector3::new(0.0, 0.1, 0.0);
        let q = if model.fk(&q).x - origin.x > 5e-3 {
            q
        } else {
            Vector3::new(0.0, -0.1, 0.0)
        };
        d.arm.set_state(q.as_slice(), &[0.0; 3]).unwrap();
        assert_eq!(d.human_force(1.999, dt), Vector3::zeros());
        let mut f = Vector3::zeros();
        for k in 0..1500 {
            f = d.human_force(2.0 + k as f64 * dt, dt);
        }
        assert!(f.x < -0.1, "{f}");
        for bad in [-1.0, f64::NAN, f64::INFINITY] {
            let e = AanDevice::therapist_guiding_from(bad).err().unwrap();
            assert!(e.to_string().contains("guide_start"), "{e}");
        }
    }
}
