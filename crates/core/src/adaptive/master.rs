//! The master (patient) site, \[aan\] eqs. (2), (9), (11) with (12), (14), (20), (22).
//!
//! One step (\[aan\] spec sec. 2.9 order): map the received `f_th`; `e_dd` from eq. (2) with
//! the current model state; the law (7)-(9) with `x_des_m = x_tar + e`; the message for the
//! slave; then the integral, eq. (20) with projection, eq. (22) with cap, and the model's
//! semi-implicit Euler step.

use nalgebra::{SVector, Vector2};

use super::bilateral::{MasterToSlave, SlaveToMaster};
use super::config::AanRobotConfig;
use super::robot_side::{RobotSide, RobotTelemetry};
use crate::robot::{KinematicError, RobotModel};
use crate::therapy::{
    DeviationMap, ImpedanceState, ReferenceImpedance, ReferenceImpedanceConfig, TargetFrame,
};
use crate::{Fault, Law};

/// Largest accepted force input (N); beyond it the step takes the fallback.
pub const FORCE_SANITY: f64 = 1.0e4;

/// One sample at the master.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MasterInput {
    /// Joint positions (rad).
    pub q: Vector2<f64>,
    /// Joint velocities (rad/s).
    pub qd: Vector2<f64>,
    /// Patient's force on the handle `f_pa` (N, the master's sensor).
    pub f_pa: Vector2<f64>,
    /// What the slave sent (the therapist force `f_th`).
    pub from_slave: SlaveToMaster,
    /// The target and its frame now.
    pub target: TargetFrame,
}

/// The master's output.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MasterOutput {
    /// Joint torques (N m).
    pub tau: Vector2<f64>,
    /// The message for the slave.
    pub to_slave: MasterToSlave,
}

/// The master's telemetry.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MasterTelemetry {
    /// The controller's side (x, x_des, x_tilde, eps, gamma_hat, drift, clamping).
    pub robot: RobotTelemetry<2>,
    /// The reference model's state (deviation, rate, acceleration) before its step.
    pub impedance: ImpedanceState<2>,
    /// `f_th,Map` (N, master frame).
    pub f_th_map: Vector2<f64>,
}

/// The master's sliding-mode robust adaptive controller around the reference model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AanMaster<R, const P: usize> {
    side: RobotSide<R, 2, P>,
    model: ReferenceImpedance<2>,
    map: DeviationMap,
    last: MasterToSlave,
    tel: MasterTelemetry,
    fault: Fault,
}

impl<R: RobotModel<2, P>, const P: usize> AanMaster<R, P> {
    /// `robot` is the structure (kinematics, regressor); `cfg` its gains and `delta_hat(0)`;
    /// `impedance` the reference model; `map` how the therapist's force is mapped back.
    pub fn new(
        robot: R,
        cfg: AanRobotConfig<P>,
        impedance: ReferenceImpedanceConfig<2>,
        map: DeviationMap,
    ) -> Self {
        let gamma0 = cfg.params().gamma0;
        let rest = TargetFrame::at_rest(Vector2::zeros());
        Self {
            side: RobotSide::new(robot, cfg),
            model: ReferenceImpedance::new(impedance),
            map,
            last: MasterToSlave::at_rest(rest),
            tel: MasterTelemetry {
                robot: RobotTelemetry::at_rest(gamma0),
                impedance: ReferenceImpedance::new(impedance).state(),
                f_th_map: Vector2::zeros(),
            },
            fault: Fault::NONE,
        }
    }

    /// The controller's side (estimates, gain, surface).
    pub fn side(&self) -> &RobotSide<R, 2, P> {
        &self.side
    }
    /// Test hook: the controller's side, mutable.
    #[cfg(test)]
    pub(crate) fn side_mut(&mut self) -> &mut RobotSide<R, 2, P> {
        &mut self.side
    }
    /// Named wrong implementation (tests only): see [`RobotSide::inject_flipped_adaptation`].
    pub fn inject_flipped_adaptation(&mut self) -> bool {
        self.side.inject_flipped_adaptation()
    }
    /// The reference model.
    pub fn impedance(&self) -> &ReferenceImpedance<2> {
        &self.model
    }
    /// The mapping.
    pub fn map(&self) -> DeviationMap {
        self.map
    }

    fn input_fault(i: &MasterInput) -> Fault {
        let mut f = crate::math::check_input(&i.f_pa, FORCE_SANITY);
        f |= crate::math::check_input(&i.from_slave.f_th, FORCE_SANITY);
        if !(crate::math::all_finite(&i.q)
            && crate::math::all_finite(&i.qd)
            && i.target.is_finite())
        {
            f |= Fault::NON_FINITE_INPUT;
        }
        f
    }

    fn fallback(&mut self, qd: &Vector2<f64>, fault: Fault, singular: bool) -> MasterOutput {
        self.fault = fault;
        self.tel.robot.singular = singular;
        MasterOutput {
            tau: self.side.fallback(qd),
            to_slave: self.last,
        }
    }
}

impl<R: RobotModel<2, P>, const P: usize> Law for AanMaster<R, P> {
    type Input = MasterInput;
    type Output = MasterOutput;
    type Telemetry = MasterTelemetry;

    fn step(&mut self, i: &MasterInput) -> MasterOutput {
        let fault = Self::input_fault(i);
        if fault.input_refused() {
            return self.fallback(&i.qd, fault, false);
        }
        let ts = match self.side.task_state(&i.q, &i.qd) {
            Ok(ts) => ts,
            Err(KinematicError::Singular { .. }) => {
                return self.fallback(&i.qd, Fault::INPUT_OUT_OF_RANGE, true);
            }
            Err(KinematicError::NonFiniteInput) => {
                return self.fallback(&i.qd, Fault::NON_FINITE_INPUT, false);
            }
        };
        // f_th,Map, then eq. (2) and (11) at the current model state
        let f_th_map = self.map.force_to_master(&i.from_slave.f_th, &i.target);
        let before = self.model;
        let des = self
            .model
            .evaluate(&i.f_pa, &f_th_map, &i.target.x, &i.target.xd, &i.target.xdd);
        // [aan] eq. (9): the feed-forward -f_pa cancels the +f_pa of eq. (3)
        let ff: SVector<f64, 2> = -i.f_pa;
        let Some((tau, robot)) = self
            .side
            .control(&i.q, &i.qd, &ts, &ts.x, &des.x, &des.xd, &des.xdd, &ff)
        else {
            self.model = before;
            return self.fallback(&i.qd, Fault::NON_FINITE_INPUT, false);
        };
        self.tel = MasterTelemetry {
            robot,
            impedance: self.model.state(),
            f_th_map,
        };
        self.model.advance();
        self.last = MasterToSlave {
            x_m: ts.x,
            xd_m: ts.xd,
            e_dd: self.tel.impedance.e_dd,
            target: i.target,
        };
        self.fault = Fault::NONE;
        MasterOutput {
            tau,
            to_slave: self.last,
        }
    }

    fn telemetry(&self) -> MasterTelemetry {
        self.tel
    }

    fn fault(&self) -> Fault {
        self.fault
    }

    fn reset(&mut self) {
        self.side.reset();
        self.model.reset();
        self.last = MasterToSlave::at_rest(TargetFrame::at_rest(Vector2::zeros()));
        self.tel.robot = RobotTelemetry::at_rest(self.side.gamma());
        self.tel.impedance = self.model.state();
        self.tel.f_th_map = Vector2::zeros();
        self.fault = Fault::NONE;
    }
}
