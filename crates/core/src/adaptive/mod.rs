//! Sliding-mode robust adaptive control of a bilateral assist-as-needed tele-rehabilitation
//! system, \[aan\] sec. 3-5 and appendix.
//!
//! The patient holds the master (a planar rehabilitation robot), the therapist the slave (a
//! haptic device). The master tracks the reference impedance model
//! ([`crate::therapy::ReferenceImpedance`], eq. 2) around a moving target; the slave tracks
//! the scaled, mapped deviation of the master ([`crate::therapy::DeviationMap`]). Both run a
//! Cartesian sliding-mode controller with a linear-in-parameters model whose parameters adapt
//! (eq. 20) and a switching term whose gain adapts (eq. 22).
//!
//! # Conventions (tested by energy in the unit tests)
//! - `f_pa` (N): the force the patient applies to the master's handle (its F/T sensor).
//! - `f_th` (N): the force the slave applies to the therapist (\[aan\] sec. 3, after eq. 4).
//!   The therapist applies `F_h = -f_th` to the slave's handle, and a handle sensor reads
//!   `F_h`; [`therapist_force_from_handle`] is the one place that negates it.
//! - Eq. (2)'s right side is therefore `f_pa - alpha_f f_th,Map = f_pa + alpha_f F_h,Map`: a
//!   push by either person moves the admitted deviation in the direction of the push. With
//!   the opposite sign the therapist's corrective loop is positive feedback.
//! - Task frames: the master's is its model's base frame; the slave's task position is
//!   relative to its origin `o_s` (the home tip), `x_s = fk_s(q_s) - o_s`. A 3-DOF slave
//!   holds its third coordinate at 0.
//!
//! # The laws, one file each
//! - [`sliding_surface`]: eqs. (7), (8), `xdd_ref` and the arguments `xi1, xi2` of eq. (14);
//! - [`adaptation`]: eq. (20) with the box projection, eq. (22) with the cap;
//! - [`config`]: the gains and the safeguards, validated;
//! - [`robot_side`]: eqs. (9)/(10) through the Cartesian regressor, (12)-(14), (A5)/(A6);
//! - [`master`] and [`slave`]: [`AanMaster`], [`AanSlave`], the two sites of [`bilateral`].
//!
//! Every model term of eqs. (9), (10) carries a hat (the printed `M_x,m` without one is read
//! as `M_hat_x,m`, as eqs. (12)-(14) and the proof require).
//!
//! # Safeguards (not in the paper)
//! Table 2's adaptation gains on the project's SI parameter vectors make the slave's estimates
//! explode within milliseconds, and with `tanh` in place of `sgn` any residual sliding
//! variable pumps the inertia estimates upward. Hence, unless turned off for study
//! (`safeguards = false`): every estimate is clamped to its box `[lo, hi] x delta_hat(0)`
//! after each step, and the robust gain is capped at `gamma_max`.

pub mod adaptation;
pub mod bilateral;
pub mod config;
pub mod master;
pub mod robot_side;
pub mod slave;
pub mod sliding_surface;

#[cfg(test)]
mod tests;

pub use adaptation::{ParameterEstimate, RobustGain};
pub use bilateral::{MasterToSlave, SlaveToMaster, therapist_force_from_handle};
pub use config::{AanRobotConfig, AanRobotParams};
pub use master::{AanMaster, MasterInput, MasterOutput, MasterTelemetry};
pub use robot_side::RobotTelemetry;
pub use slave::{AanSlave, SlaveInput, SlaveOutput, SlaveTelemetry};
pub use sliding_surface::{SlidingSurface, SurfaceState};
