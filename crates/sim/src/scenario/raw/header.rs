//! The header of the time-stepped schemas: `experiment`, `name`, `description`,
//! `duration` (s), `physics_dt` (s), `controller_dt` (s), `seed`. Each schema struct lists
//! these keys itself (serde cannot flatten with `deny_unknown_fields`); their rules are
//! here, in one place.

use crate::SimError;
use crate::scenario::check;

/// The header rules of the time-stepped schemas: `duration` (s), `physics_dt` (s), and a
/// `controller_dt` (s) that is an integer multiple of `physics_dt`.
pub(crate) fn check_timing(
    duration: f64,
    physics_dt: f64,
    controller_dt: f64,
) -> Result<(), SimError> {
    check("duration", duration, 1e-6, 1e6)?;
    check("physics_dt", physics_dt, 1e-6, 0.1)?;
    check("controller_dt", controller_dt, physics_dt, 1.0)?;
    let r = controller_dt / physics_dt;
    if (r - r.round()).abs() > 1e-6 {
        return Err(SimError::scenario(
            "controller_dt",
            "must be an integer multiple of physics_dt",
        ));
    }
    Ok(())
}

/// Physics steps per controller sample.
pub(crate) fn steps_per_sample(physics_dt: f64, controller_dt: f64) -> usize {
    (controller_dt / physics_dt).round() as usize
}
