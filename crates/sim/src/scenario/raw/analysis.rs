//! The analysis keys: the bounded/diverged verdict (`divergence_speed` m/s, `tail` s,
//! `growth`) shared by the teleoperation and projection schemas, and the teleoperation's
//! `[analysis]` table (`settle` s on top).

use serde::Deserialize;

use crate::SimError;
use crate::scenario::check;
use crate::scenario::teleop::Analysis;

/// Default of the `settle`, `divergence_speed` and `tail` keys (s, m/s, s).
pub(crate) fn default_ten() -> f64 {
    10.0
}

/// Default of the `analysis.growth` key.
pub(crate) fn default_growth() -> f64 {
    1.5
}

/// The teleoperation schema's `[analysis]` table.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawAnalysis {
    /// Seconds after a phase switch left out of the per-phase statistics.
    #[serde(default = "default_ten")]
    pub settle: f64,
    /// Speed (m/s) beyond which a run counts as diverged.
    #[serde(default = "default_ten")]
    pub divergence_speed: f64,
    /// Length (s) of the end windows of the bounded verdict.
    #[serde(default = "default_ten")]
    pub tail: f64,
    /// Envelope growth that counts as diverging.
    #[serde(default = "default_growth")]
    pub growth: f64,
}

impl Default for RawAnalysis {
    fn default() -> Self {
        Self {
            settle: default_ten(),
            divergence_speed: default_ten(),
            tail: default_ten(),
            growth: default_growth(),
        }
    }
}

/// The bounded/diverged verdict keys under `analysis.`.
pub(crate) fn check_verdict(divergence_speed: f64, tail: f64, growth: f64) -> Result<(), SimError> {
    check("analysis.divergence_speed", divergence_speed, 1e-6, 1e6)?;
    check("analysis.tail", tail, 1e-3, 1e6)?;
    check("analysis.growth", growth, 1.0, 1e6)?;
    Ok(())
}

/// The teleoperation analysis of its raw table (checked by the scenario's `validate`).
pub(crate) fn analysis(a: &RawAnalysis) -> Analysis {
    Analysis {
        settle: a.settle,
        divergence_speed: a.divergence_speed,
        tail: a.tail,
        growth: a.growth,
    }
}
