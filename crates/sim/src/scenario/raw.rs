//! The file schema exactly as written in TOML (serde), before validation.

use serde::Deserialize;

use super::{default_growth, default_ten};
use crate::human::SineTerm;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawTf {
    pub num: Vec<f64>,
    pub den: Vec<f64>,
}

#[derive(Debug, Deserialize, Default, Clone, Copy, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub(crate) enum RawCompensation {
    None,
    #[default]
    Viscous,
    Ideal,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawMaster {
    pub admittance: RawTf,
    #[serde(default)]
    pub compensation: RawCompensation,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawLimb {
    pub admittance: RawTf,
    /// Extra stiffness (N/m) on top of the admittance.
    #[serde(default)]
    pub stiffness: f64,
}

#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawVoluntary {
    #[serde(default)]
    pub sines: Vec<SineTerm>,
}

#[derive(Debug, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub(crate) enum RawDelay {
    Constant {
        value: f64,
    },
    Sinusoidal {
        mean: f64,
        amplitude: f64,
        omega: f64,
    },
    Sampled {
        points: Vec<[f64; 2]>,
    },
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawChannel {
    pub delay: RawDelay,
    #[serde(default)]
    pub jitter: f64,
    #[serde(default)]
    pub loss: f64,
    #[serde(default)]
    pub reorder: f64,
    #[serde(default)]
    pub reorder_delay: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawNetwork {
    pub forward: RawChannel,
    pub backward: RawChannel,
}

#[derive(Debug, Deserialize, Clone, Copy, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub(crate) enum RawTherapy {
    None,
    Resistive,
    PowerAssistive,
    CoordinationAssistive,
}

#[derive(Debug, Deserialize, Clone)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawGoal {
    pub amplitude: f64,
    pub omega: f64,
    #[serde(default)]
    pub offset: f64,
}

#[derive(Debug, Deserialize, Clone)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawPhase {
    pub name: String,
    pub start: f64,
    pub therapy: RawTherapy,
    #[serde(default)]
    pub gain: f64,
    #[serde(default)]
    pub goal: Option<RawGoal>,
}

#[derive(Debug, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub(crate) enum RawController {
    None {
        #[serde(default)]
        max_force: Option<f64>,
    },
    Tdpc {
        #[serde(default = "one")]
        gamma_w: f64,
        #[serde(default)]
        max_force: Option<f64>,
        #[serde(default)]
        max_damping: Option<f64>,
    },
    Mtdpc {
        xi_p: f64,
        xi_r: f64,
        gamma_w: f64,
        #[serde(default)]
        max_force: Option<f64>,
        #[serde(default)]
        max_damping: Option<f64>,
    },
}

fn one() -> f64 {
    1.0
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawRun {
    pub name: String,
    pub controller: RawController,
    #[serde(default)]
    pub phases: Option<Vec<RawPhase>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawAnalysis {
    #[serde(default = "default_ten")]
    pub settle: f64,
    #[serde(default = "default_ten")]
    pub divergence_speed: f64,
    #[serde(default = "default_ten")]
    pub tail: f64,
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

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawTeleop {
    #[allow(dead_code)]
    pub experiment: String,
    pub name: String,
    #[serde(default)]
    pub description: String,
    pub duration: f64,
    pub physics_dt: f64,
    pub controller_dt: f64,
    #[serde(default)]
    pub seed: u64,
    pub master: RawMaster,
    pub limb: RawLimb,
    #[serde(default)]
    pub voluntary: RawVoluntary,
    pub network: RawNetwork,
    #[serde(default)]
    pub phases: Vec<RawPhase>,
    #[serde(default)]
    pub analysis: RawAnalysis,
    pub runs: Vec<RawRun>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawPerturbation {
    pub components: usize,
    pub f_min: f64,
    pub f_max: f64,
    pub peak: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawTracking {
    pub stiffness: f64,
    pub damping: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawSensor {
    #[serde(default)]
    pub noise: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawEopLimb {
    pub name: String,
    pub admittance: RawTf,
    #[serde(default)]
    pub stiffness: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawRobot {
    pub admittance: RawTf,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawEop {
    #[allow(dead_code)]
    pub experiment: String,
    pub name: String,
    #[serde(default)]
    pub description: String,
    pub duration: f64,
    pub physics_dt: f64,
    #[serde(default)]
    pub seed: u64,
    pub robot: RawRobot,
    pub perturbation: RawPerturbation,
    pub tracking: RawTracking,
    #[serde(default)]
    pub sensor: Option<RawSensor>,
    pub limbs: Vec<RawEopLimb>,
}
