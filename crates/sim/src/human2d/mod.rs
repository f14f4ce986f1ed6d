//! Humans in 2-D (the horizontal x-y plane of the planar devices).
//!
//! Sign convention: every model returns the force (N) that the human applies *to the
//! handle* of the device it holds, from the handle's position (m) and velocity (m/s). The
//! power the human delivers to the device is `f . v`.
//!
//! - [`PatientArm2d`]: the patient's arm as an anisotropic Cartesian mass-spring-damper whose
//!   hand is coupled to the handle by a grasp (relaxed or rigid), driven by a voluntary force
//!   profile ([`Voluntary2d`]: sinusoids, minimum-jerk target reaching, switching targets)
//!   plus an additive tremor ([`Tremor2d`], 3-6 Hz).
//! - [`StiffEnvironment`]: a "patient" made of springs pulling the handle to a centre
//!   (\[aan\] sec. 6.1).
//! - [`Therapist2d`]: a therapist's hand impedance plus an intent (assist, resist, guide to a
//!   target).

pub mod environment;
pub mod patient;
pub mod square;
pub mod therapist;
pub mod tremor;
pub mod voluntary;

pub use environment::StiffEnvironment;
pub use patient::{Grasp, PatientArm2d, PatientParams};
pub use square::{Square, square_reference};
pub use therapist::{Intent, Therapist2d};
pub use tremor::Tremor2d;
pub use voluntary::{MinimumJerk, Voluntary2d};

use nalgebra::Matrix2;

/// A symmetric 2x2 matrix with principal values `major` along the direction `angle` (rad,
/// from +x) and `minor` across it: an anisotropic stiffness, damping or mass.
pub fn anisotropic(major: f64, minor: f64, angle: f64) -> Matrix2<f64> {
    let (s, c) = angle.sin_cos();
    let r = Matrix2::new(c, -s, s, c);
    r * Matrix2::new(major, 0.0, 0.0, minor) * r.transpose()
}

fn check_spd(key: &str, m: &Matrix2<f64>, allow_zero: bool) -> Result<(), crate::SimError> {
    let finite = m.iter().all(|v| v.is_finite());
    let sym = (m[(0, 1)] - m[(1, 0)]).abs() <= 1e-12 * (1.0 + m.amax());
    let eig = m.symmetric_eigenvalues();
    let ok = if allow_zero {
        eig.iter().all(|e| *e >= 0.0)
    } else {
        eig.iter().all(|e| *e > 0.0)
    };
    if finite && sym && ok {
        Ok(())
    } else {
        Err(crate::SimError::scenario(
            key,
            "must be a finite symmetric positive (semi)definite matrix",
        ))
    }
}
