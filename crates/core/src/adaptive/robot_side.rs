//! One robot's sliding-mode robust adaptive law, \[aan\] eqs. (9)/(10) in the regressor form
//! (12)-(14) and the joint torques (A5)/(A6):
//!
//! ```text
//! f   = R_x(xi1, xi2, q, qd) delta_hat + f_ff - gamma_hat tanh(beta eps)    (12)/(13)
//! R_x = J^-T R(J^-1 (xi1 - Jdot J^-1 xi2), J^-1 xi2, q, qd)                 (6)
//! tau = J^T f                                                                (A5)/(A6)
//! ```
//!
//! with `f_ff = -f_pa` on the master (cancels the `+f_pa` of eq. 3) and `f_ff = +f_th` on the
//! slave (cancels the `-f_th` of eq. 4): the robots are position-controlled to their desired
//! trajectories and the humans act only through the reference model. After the torques: the
//! surface's integral, eq. (20) with the projection and eq. (22) with the cap, all forward
//! Euler. A singular Jacobian or a non-finite input gives the damped fallback
//! `tau = -B_safe qd` with every state held.

use nalgebra::{SMatrix, SVector};

use super::adaptation::{ParameterEstimate, RobustGain};
use super::config::AanRobotConfig;
use super::sliding_surface::{SlidingSurface, SurfaceState};
use crate::robot::{KinematicError, RobotModel, checked_jacobian};

/// One robot's telemetry (`Copy`), the last step's values.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotTelemetry<const N: usize> {
    /// Task position `x` (m, relative to the robot's task origin).
    pub x: SVector<f64, N>,
    /// Desired task position `x_des` (m).
    pub x_des: SVector<f64, N>,
    /// Tracking error `x_tilde = x - x_des` (m).
    pub x_tilde: SVector<f64, N>,
    /// Sliding variable `eps` (m/s).
    pub eps: SVector<f64, N>,
    /// Commanded Cartesian force `f` (N).
    pub force: SVector<f64, N>,
    /// Robust gain `gamma_hat` (N) after the step.
    pub gamma_hat: f64,
    /// `|delta_hat - delta_hat(0)|` after the step.
    pub delta_drift: f64,
    /// Number of estimates on a face of their box after the step.
    pub clamped: u32,
    /// The robust gain sits at its cap.
    pub cap_active: bool,
    /// The last step used the damped fallback because the configuration was singular.
    pub singular: bool,
}

impl<const N: usize> RobotTelemetry<N> {
    pub(crate) fn at_rest(gamma: f64) -> Self {
        let z = SVector::zeros();
        Self {
            x: z,
            x_des: z,
            x_tilde: z,
            eps: z,
            force: z,
            gamma_hat: gamma,
            delta_drift: 0.0,
            clamped: 0,
            cap_active: false,
            singular: false,
        }
    }
}

/// Task-space kinematics at one state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TaskState<const N: usize> {
    /// Position (m, robot base frame).
    pub x: SVector<f64, N>,
    /// Velocity `J qd` (m/s).
    pub xd: SVector<f64, N>,
    /// Jacobian.
    pub j: SMatrix<f64, N, N>,
    /// Its inverse.
    pub j_inv: SMatrix<f64, N, N>,
}

/// The Cartesian regressor `R_x` of eq. (6) from a known Jacobian inverse.
pub fn task_regressor<R, const N: usize, const P: usize>(
    model: &R,
    q: &SVector<f64, N>,
    qd: &SVector<f64, N>,
    j_inv: &SMatrix<f64, N, N>,
    xi1: &SVector<f64, N>,
    xi2: &SVector<f64, N>,
) -> SMatrix<f64, N, P>
where
    R: RobotModel<N, P>,
{
    let jd = model.jacobian_dot(q, qd);
    let v = j_inv * xi2;
    let a = j_inv * (xi1 - jd * v);
    j_inv.transpose() * model.regressor(q, qd, &a, &v)
}

/// The controller state of one robot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotSide<R, const N: usize, const P: usize> {
    model: R,
    cfg: AanRobotConfig<P>,
    surface: SlidingSurface<N>,
    est: ParameterEstimate<P>,
    gain: RobustGain,
}

impl<R: RobotModel<N, P>, const N: usize, const P: usize> RobotSide<R, N, P> {
    /// From the structure `model` (kinematics and regressor; its own parameter values are
    /// never read) and the validated gains.
    pub fn new(model: R, cfg: AanRobotConfig<P>) -> Self {
        let p = cfg.params();
        let cap = if p.safeguards {
            p.gamma_max
        } else {
            f64::INFINITY
        };
        Self {
            model,
            surface: SlidingSurface::new(p.b1, p.b2, p.dt),
            est: ParameterEstimate::new(p.delta_hat0, p.psi, p.box_lo, p.box_hi, p.safeguards),
            gain: RobustGain::new(p.gamma0, p.rho, cap),
            cfg,
        }
    }

    /// The model (structure).
    pub fn model(&self) -> &R {
        &self.model
    }
    /// The configuration.
    pub fn config(&self) -> &AanRobotConfig<P> {
        &self.cfg
    }
    /// The parameter estimate.
    pub fn estimate(&self) -> &ParameterEstimate<P> {
        &self.est
    }
    /// Test hook: the estimate, mutable.
    #[cfg(test)]
    pub(crate) fn estimate_mut(&mut self) -> &mut ParameterEstimate<P> {
        &mut self.est
    }
    /// The robust gain (N).
    pub fn gamma(&self) -> f64 {
        self.gain.gamma()
    }
    /// The sliding surface.
    pub fn surface(&self) -> &SlidingSurface<N> {
        &self.surface
    }

    /// Task position, velocity and Jacobian at `(q, qd)`.
    pub fn task_state(
        &self,
        q: &SVector<f64, N>,
        qd: &SVector<f64, N>,
    ) -> Result<TaskState<N>, KinematicError> {
        if !crate::math::all_finite(qd) {
            return Err(KinematicError::NonFiniteInput);
        }
        let (j, j_inv, _) = checked_jacobian::<R, N, P>(&self.model, q)?;
        Ok(TaskState {
            x: self.model.fk(q),
            xd: j * qd,
            j,
            j_inv,
        })
    }

    /// The damped fallback `tau = -B_safe qd` (zero when `qd` is not finite).
    pub fn fallback(&self, qd: &SVector<f64, N>) -> SVector<f64, N> {
        if crate::math::all_finite(qd) {
            -qd * self.cfg.params().b_safe
        } else {
            SVector::zeros()
        }
    }

    /// The law and its updates at one sample: `x`, `xd` relative to the task origin, the
    /// desired trajectory and the feed-forward force `f_ff` (N). Returns the joint torques,
    /// or `None` (nothing updated) when a result is not finite.
    #[allow(clippy::too_many_arguments)]
    pub fn control(
        &mut self,
        q: &SVector<f64, N>,
        qd: &SVector<f64, N>,
        ts: &TaskState<N>,
        x: &SVector<f64, N>,
        x_des: &SVector<f64, N>,
        xd_des: &SVector<f64, N>,
        xdd_des: &SVector<f64, N>,
        f_ff: &SVector<f64, N>,
    ) -> Option<(SVector<f64, N>, RobotTelemetry<N>)> {
        let p = *self.cfg.params();
        let s: SurfaceState<N> = self.surface.evaluate(x, &ts.xd, x_des, xd_des, xdd_des);
        // [aan] eq. (14)
        let (xi1, xi2) = s.xi(p.b3);
        let r = task_regressor::<R, N, P>(&self.model, q, qd, &ts.j_inv, &xi1, &xi2);
        let gamma = self.gain.gamma();
        let sw = s.eps.map(|e| libm::tanh(p.beta_tanh * e));
        // [aan] eqs. (12), (13)
        let f = r * self.est.delta_hat() + f_ff - sw * gamma;
        // [aan] eqs. (A5), (A6)
        let tau = ts.j.transpose() * f;
        if !crate::math::all_finite(&tau) {
            return None;
        }
        self.surface.integrate(&s.x_tilde);
        let clamped = self.est.update(p.dt, &(r.transpose() * s.eps));
        let eps_l1 = s.eps.iter().map(|e| libm::fabs(*e)).sum::<f64>();
        let cap_active = self.gain.update(p.dt, eps_l1);
        Some((
            tau,
            RobotTelemetry {
                x: *x,
                x_des: *x_des,
                x_tilde: s.x_tilde,
                eps: s.eps,
                force: f,
                gamma_hat: self.gain.gamma(),
                delta_drift: self.est.drift(),
                clamped,
                cap_active,
                singular: false,
            },
        ))
    }

    /// Named wrong implementation for the simulator's tests: eq. (20) with its sign flipped
    /// from now on. Only with the `wrong-implementations` feature; without it nothing changes
    /// and the result is `false`.
    pub fn inject_flipped_adaptation(&mut self) -> bool {
        #[cfg(feature = "wrong-implementations")]
        {
            self.est.flip_gain();
            true
        }
        #[cfg(not(feature = "wrong-implementations"))]
        {
            false
        }
    }

    /// Surface, estimates and gain back to their initial values.
    pub fn reset(&mut self) {
        self.surface.reset();
        self.est.reset();
        self.gain.reset();
    }
}
