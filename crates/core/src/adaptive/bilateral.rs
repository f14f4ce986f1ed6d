//! What the two sites exchange (\[aan\] sec. 4: the master sends the patient's state and the
//! model's acceleration, the slave the therapist's force). The paper assumes no delay.

use nalgebra::{SVector, Vector2};

use crate::therapy::TargetFrame;

/// Master to slave, once per sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MasterToSlave {
    /// Master position `x_m` (m, master frame).
    pub x_m: Vector2<f64>,
    /// Master velocity `xd_m` (m/s).
    pub xd_m: Vector2<f64>,
    /// The model's acceleration `e_dd` (m/s^2), the estimate of `xdd_m - xdd_tar` (eq. 11).
    pub e_dd: Vector2<f64>,
    /// The target and its frame.
    pub target: TargetFrame,
}

impl MasterToSlave {
    /// A message with the master at the target and at rest.
    pub fn at_rest(target: TargetFrame) -> Self {
        Self {
            x_m: target.x,
            xd_m: target.xd,
            e_dd: Vector2::zeros(),
            target,
        }
    }

    /// True when every field is finite.
    pub fn is_finite(&self) -> bool {
        [self.x_m, self.xd_m, self.e_dd]
            .iter()
            .all(|v| v.iter().all(|c| c.is_finite()))
            && self.target.is_finite()
    }
}

/// Slave to master, once per sample.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SlaveToMaster {
    /// `f_th` (N, slave x-y): the force the slave applies to the therapist.
    pub f_th: Vector2<f64>,
}

/// `f_th = -F_h`: the force on the therapist from the force `F_h` (N) the therapist applies to
/// the slave's handle (what its sensor reads), x-y components (\[aan\] sec. 3, after eq. 4).
pub fn therapist_force_from_handle<const N: usize>(f_h: &SVector<f64, N>) -> Vector2<f64> {
    let x = if N > 0 { f_h[0] } else { 0.0 };
    let y = if N > 1 { f_h[1] } else { 0.0 };
    -Vector2::new(x, y)
}
