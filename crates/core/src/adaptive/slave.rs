//! The slave (therapist) site, \[aan\] eqs. (10), (11) with (13), (14), (20), (22).
//!
//! The slave tracks `x_des_s = alpha_x Map(x_m - x_tar)` with the derivatives of
//! [`DeviationMap::slave_desired`] (the master's acceleration is the model's `e_dd`, eq. 11);
//! its task position is `x_s = fk(q) - o_s`. A slave with more than two task coordinates
//! holds the others at 0 (\[aan\]: the slave "moved in the same x-y plane"). The therapist's
//! measured force is fed forward (`+f_th`, cancelling the `-f_th` of eq. 4).

use nalgebra::{SVector, Vector2};

use super::bilateral::{MasterToSlave, SlaveToMaster, therapist_force_from_handle};
use super::config::AanRobotConfig;
use super::master::FORCE_SANITY;
use super::robot_side::{RobotSide, RobotTelemetry};
use crate::error::{ConfigError, check_positive, check_range};
use crate::robot::{KinematicError, RobotModel};
use crate::therapy::{DeviationMap, SlaveDesired};
use crate::{Fault, Law};

/// One sample at the slave.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SlaveInput<const N: usize> {
    /// Joint positions (rad).
    pub q: SVector<f64, N>,
    /// Joint velocities (rad/s).
    pub qd: SVector<f64, N>,
    /// The force the therapist applies to the handle `F_h` (N, its sensor), `f_th = -F_h`.
    pub f_h: SVector<f64, N>,
    /// What the master sent.
    pub from_master: MasterToSlave,
}

/// The slave's output.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SlaveOutput<const N: usize> {
    /// Joint torques (N m).
    pub tau: SVector<f64, N>,
    /// The message for the master.
    pub to_master: SlaveToMaster,
}

/// The slave's telemetry.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SlaveTelemetry<const N: usize> {
    /// The controller's side (x_s, x_des_s, x_tilde, eps, gamma_hat, drift, clamping).
    pub robot: RobotTelemetry<N>,
    /// The desired trajectory in the plane (slave x-y).
    pub desired: SlaveDesired,
}

/// The slave's sliding-mode robust adaptive controller.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AanSlave<R, const N: usize, const P: usize> {
    side: RobotSide<R, N, P>,
    origin: SVector<f64, N>,
    alpha_x: f64,
    map: DeviationMap,
    tel: SlaveTelemetry<N>,
    fault: Fault,
}

impl<R: RobotModel<N, P>, const N: usize, const P: usize> AanSlave<R, N, P> {
    /// `robot` the structure, `cfg` its gains and `delta_hat(0)`, `origin` the task origin
    /// `o_s` (m, the home tip), `alpha_x` the position scale (> 0, eq. 1), `map` the mapping.
    pub fn new(
        robot: R,
        cfg: AanRobotConfig<P>,
        origin: SVector<f64, N>,
        alpha_x: f64,
        map: DeviationMap,
    ) -> Result<Self, ConfigError> {
        check_range("alpha_x", check_positive("alpha_x", alpha_x)?, 0.0, 1e6)?;
        if N < 2 {
            return Err(ConfigError::Invalid {
                name: "slave",
                reason: "the slave needs at least two task coordinates",
            });
        }
        for i in 0..N {
            check_range("origin", origin[i], -100.0, 100.0)?;
        }
        let gamma0 = cfg.params().gamma0;
        let z = Vector2::zeros();
        Ok(Self {
            side: RobotSide::new(robot, cfg),
            origin,
            alpha_x,
            map,
            tel: SlaveTelemetry {
                robot: RobotTelemetry::at_rest(gamma0),
                desired: SlaveDesired {
                    x: z,
                    xd: z,
                    xdd: z,
                },
            },
            fault: Fault::NONE,
        })
    }

    /// The controller's side (estimates, gain, surface).
    pub fn side(&self) -> &RobotSide<R, N, P> {
        &self.side
    }
    /// Named wrong implementation (tests only): see [`RobotSide::inject_flipped_adaptation`].
    pub fn inject_flipped_adaptation(&mut self) -> bool {
        self.side.inject_flipped_adaptation()
    }
    /// The task origin `o_s` (m).
    pub fn origin(&self) -> &SVector<f64, N> {
        &self.origin
    }

    fn fallback(&mut self, i: &SlaveInput<N>, fault: Fault, singular: bool) -> SlaveOutput<N> {
        self.fault = fault;
        self.tel.robot.singular = singular;
        let f_th = therapist_force_from_handle(&i.f_h);
        SlaveOutput {
            tau: self.side.fallback(&i.qd),
            to_master: SlaveToMaster {
                f_th: if f_th.iter().all(|v| v.is_finite()) {
                    f_th
                } else {
                    Vector2::zeros()
                },
            },
        }
    }
}

fn pad<const N: usize>(v: &Vector2<f64>) -> SVector<f64, N> {
    SVector::from_fn(|i, _| if i < 2 { v[i] } else { 0.0 })
}

impl<R: RobotModel<N, P>, const N: usize, const P: usize> Law for AanSlave<R, N, P> {
    type Input = SlaveInput<N>;
    type Output = SlaveOutput<N>;
    type Telemetry = SlaveTelemetry<N>;

    fn step(&mut self, i: &SlaveInput<N>) -> SlaveOutput<N> {
        let mut fault = crate::math::check_input(&i.f_h, FORCE_SANITY);
        if !(crate::math::all_finite(&i.q)
            && crate::math::all_finite(&i.qd)
            && i.from_master.is_finite())
        {
            fault |= Fault::NON_FINITE_INPUT;
        }
        if fault.input_refused() {
            return self.fallback(i, fault, false);
        }
        let ts = match self.side.task_state(&i.q, &i.qd) {
            Ok(ts) => ts,
            Err(KinematicError::Singular { .. }) => {
                return self.fallback(i, Fault::INPUT_OUT_OF_RANGE, true);
            }
            Err(KinematicError::NonFiniteInput) => {
                return self.fallback(i, Fault::NON_FINITE_INPUT, false);
            }
        };
        let m = &i.from_master;
        let d = m.x_m - m.target.x;
        let d_dot = m.xd_m - m.target.xd;
        // [aan] eq. (11): xdd_m - xdd_tar ~ e_dd
        let des = self
            .map
            .slave_desired(self.alpha_x, &d, &d_dot, &m.e_dd, &m.target);
        let x = ts.x - self.origin;
        let f_th_xy = therapist_force_from_handle(&i.f_h);
        // [aan] eq. (10): f_ff = +f_th = -F_h (all N components)
        let ff = -i.f_h;
        let Some((tau, robot)) = self.side.control(
            &i.q,
            &i.qd,
            &ts,
            &x,
            &pad::<N>(&des.x),
            &pad::<N>(&des.xd),
            &pad::<N>(&des.xdd),
            &ff,
        ) else {
            return self.fallback(i, Fault::NON_FINITE_INPUT, false);
        };
        self.tel = SlaveTelemetry {
            robot,
            desired: des,
        };
        self.fault = Fault::NONE;
        SlaveOutput {
            tau,
            to_master: SlaveToMaster { f_th: f_th_xy },
        }
    }

    fn telemetry(&self) -> SlaveTelemetry<N> {
        self.tel
    }

    fn fault(&self) -> Fault {
        self.fault
    }

    fn reset(&mut self) {
        self.side.reset();
        self.tel.robot = RobotTelemetry::at_rest(self.side.gamma());
        let z = Vector2::zeros();
        self.tel.desired = SlaveDesired {
            x: z,
            xd: z,
            xdd: z,
        };
        self.fault = Fault::NONE;
    }
}
