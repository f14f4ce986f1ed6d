//! How each site's robot renders its surface in the mirror session: ideally (the
//! reproductions' plant: robot and limb share the target ODE's acceleration) or by
//! admittance control on a robot (spec "robot mode", optional, not asserted by the bands).
//!
//! Robot mode per site and sample `k`: the controller reads the handle force sensor, whose
//! newest sample is the force of the previous step `F_h,k-1` (optionally through a
//! first-order low-pass of cut-off `f_c`), computes the target ODE's acceleration
//! `a_k = (F_meas,k + F_s)/M_r` (the core's surface) and the robot's inner motion loop
//! (computed torque with the handle force compensated) is taken as ideal: the handle, and the
//! hand on it, move with `a_k`. The hand's force on the handle is then
//! `F_h,k = F*_h - M_h a_k - B_h v - K_h (x - x_0)` (eq. 9), which the sensor delivers at
//! `k + 1`. Without the filter the inertial part recurs as `a_k = -(M_h/M_r) a_{k-1} + ...`: a
//! rendered mass below the hand's (`M_r < M_h`, every site of the section-5 parameters)
//! oscillates at half the sampling rate with growing amplitude. The low-pass of factor
//! `alpha = exp(-2 pi f_c dt)` turns that pole into `alpha - (1 - alpha) M_h/M_r`, positive and
//! inside the unit circle for `alpha > (M_h/M_r - 1)/(M_h/M_r + 1)` (no alternation for
//! `alpha > M_h/(M_h + M_r)`).

use nalgebra::Vector2;
use telerehab_core::therapy::Surface;

type V2 = Vector2<f64>;

/// Robot-mode parameters (every site alike).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotRendering {
    /// Cut-off of the first-order low-pass on the measured handle force (Hz); `None`: the
    /// raw sample of the previous step.
    pub force_filter_hz: Option<f64>,
}

/// How the sites' robots render their surfaces.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Rendering {
    /// Robot and limb share the target ODE's acceleration (the reproductions' plant).
    #[default]
    Ideal,
    /// Admittance control with the measured handle force one sample late (module docs).
    Robot(RobotRendering),
}

/// One site's admittance controller: the force sensor (one sample late, optionally
/// filtered) and the target ODE's acceleration.
#[derive(Debug, Clone, Copy)]
pub(super) struct AdmittanceSite {
    /// Filtered sensor value the next step reads (N); `None` before the first sample.
    measured: Option<V2>,
    /// Low-pass factor per step (0: no filter).
    alpha: f64,
}

impl AdmittanceSite {
    pub(super) fn new(r: &RobotRendering, dt: f64) -> Self {
        let alpha = match r.force_filter_hz {
            Some(fc) => (-2.0 * core::f64::consts::PI * fc * dt).exp(),
            None => 0.0,
        };
        Self {
            measured: None,
            alpha,
        }
    }

    /// One sample: the surface `s`, the hand's mass `m_h` (kg) and its force on the handle
    /// without inertia `f_hand` (N). Returns the commanded (= the handle's) acceleration
    /// (m/s^2). Before the first sample the sensor reads the hand's static force.
    pub(super) fn step(&mut self, s: &Surface<2>, m_h: f64, f_hand: V2) -> V2 {
        let f_meas = self.measured.unwrap_or(f_hand);
        let a = (f_meas + s.force) / s.mass;
        // The hand moves with the handle: its force on the handle, read at the next step.
        let f_h = f_hand - a * m_h;
        self.measured = Some(f_meas * self.alpha + f_h * (1.0 - self.alpha));
        a
    }
}
