//! The patient-side stabiliser piece: `controller = { kind = "none" | "tdpc" | "mtdpc",
//! ... }`, used by the teleoperation scenario's runs and by the daemon and session files.

use serde::{Deserialize, Serialize};
use telerehab_core::passivity::{MtdpcConfig, StabiliserConfig, StabilizerLimits, TdpcConfig};

use crate::SimError;

fn one() -> f64 {
    1.0
}

/// A patient-side stabiliser as written. `max_force` (N) and `max_damping` (N s/m) are
/// optional limits (absent: none).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum RawController {
    /// No stabiliser: the received force passes (optionally saturated).
    None {
        /// Force saturation (N).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        max_force: Option<f64>,
    },
    /// The one-port TDPC.
    Tdpc {
        /// Forgetting factor Gamma_w (1: the energy domain).
        #[serde(default = "one")]
        gamma_w: f64,
        /// Force saturation (N).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        max_force: Option<f64>,
        /// Damping saturation (N s/m).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        max_damping: Option<f64>,
    },
    /// The modulated TDPC (\[mtdpc\] sec. VI).
    Mtdpc {
        /// EOP of the relaxed limb xi_p (N s/m).
        xi_p: f64,
        /// Stability margin xi_r (N s/m).
        xi_r: f64,
        /// Forgetting factor Gamma_w.
        gamma_w: f64,
        /// Force saturation (N).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        max_force: Option<f64>,
        /// Damping saturation (N s/m).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        max_damping: Option<f64>,
    },
}

/// The patient-side stabiliser at sample period `dt` (s; the loop that runs it owns it)
/// from its raw table; the core checks every parameter and errors name `key.<parameter>`.
pub fn controller(c: &RawController, dt: f64, key: &str) -> Result<StabiliserConfig, SimError> {
    Ok(match *c {
        RawController::None { max_force } => {
            StabiliserConfig::none(max_force).map_err(SimError::config(key))?
        }
        RawController::Tdpc {
            gamma_w,
            max_force,
            max_damping,
        } => StabiliserConfig::Tdpc(
            TdpcConfig::new(dt)
                .and_then(|c| c.with_gamma_w(gamma_w))
                .and_then(|c| c.with_limits(StabilizerLimits::new(max_force, max_damping)?))
                .map_err(SimError::config(key))?,
        ),
        RawController::Mtdpc {
            xi_p,
            xi_r,
            gamma_w,
            max_force,
            max_damping,
        } => StabiliserConfig::Mtdpc(
            MtdpcConfig::new(dt, xi_p, xi_r, gamma_w)
                .and_then(|c| c.with_limits(StabilizerLimits::new(max_force, max_damping)?))
                .map_err(SimError::config(key))?,
        ),
    })
}
