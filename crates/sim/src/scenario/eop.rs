//! The validated EOP-identification scenario (\[mtdpc\], sec. VI.A, Remark 6).

use serde::Deserialize;

use super::check;
use super::raw::RawTf;
use super::teleop::impedance;
use crate::SimError;
use crate::plant::MechanicalImpedance;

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

/// The multisine position perturbation the robot imposes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Perturbation {
    /// Number of sinusoids.
    pub components: usize,
    /// Lowest frequency (Hz).
    pub f_min: f64,
    /// Highest frequency (Hz).
    pub f_max: f64,
    /// Peak displacement (m).
    pub peak: f64,
}

/// A limb to identify.
#[derive(Debug, Clone, PartialEq)]
pub struct LimbSpec {
    /// Name (a metrics key: `relaxed`, `rigid`).
    pub name: String,
    /// Its impedance.
    pub impedance: MechanicalImpedance,
}

/// A validated EOP-identification scenario.
#[derive(Debug, Clone)]
pub struct EopScenario {
    /// Name.
    pub name: String,
    /// Description.
    pub description: String,
    /// Record length (s).
    pub duration: f64,
    /// Physics and controller step (s).
    pub physics_dt: f64,
    /// Seed of the sensor noise.
    pub seed: u64,
    /// The robot's impedance.
    pub robot: MechanicalImpedance,
    /// The perturbation.
    pub perturbation: Perturbation,
    /// Position-tracking PD gains: stiffness (N/m), damping (N s/m).
    pub tracking: (f64, f64),
    /// Force-sensor noise standard deviation (N).
    pub sensor_noise: f64,
    /// The limbs.
    pub limbs: Vec<LimbSpec>,
}

impl EopScenario {
    pub(crate) fn from_raw(raw: RawEop) -> Result<Self, SimError> {
        let duration = check("duration", raw.duration, 1.0, 1e5)?;
        let physics_dt = check("physics_dt", raw.physics_dt, 1e-6, 0.01)?;
        let p = &raw.perturbation;
        if p.components == 0 || p.components > 100 {
            return Err(SimError::scenario(
                "perturbation.components",
                "must be in [1, 100]",
            ));
        }
        let f_min = check("perturbation.f_min", p.f_min, 1.0 / duration, 100.0)?;
        let f_max = check("perturbation.f_max", p.f_max, f_min, 0.1 / physics_dt)?;
        let peak = check("perturbation.peak", p.peak, 1e-6, 1.0)?;
        let mut limbs = Vec::new();
        for (i, l) in raw.limbs.iter().enumerate() {
            let key = format!("limbs[{i}]");
            let k = check(&format!("{key}.stiffness"), l.stiffness, 0.0, 1e7)?;
            limbs.push(LimbSpec {
                name: l.name.clone(),
                impedance: impedance(&l.admittance, k, &format!("{key}.admittance"))?,
            });
        }
        if limbs.is_empty() {
            return Err(SimError::scenario(
                "limbs",
                "at least one [[limbs]] entry is needed",
            ));
        }
        Ok(Self {
            name: raw.name,
            description: raw.description,
            duration,
            physics_dt,
            seed: raw.seed,
            robot: impedance(&raw.robot.admittance, 0.0, "robot.admittance")?,
            perturbation: Perturbation {
                components: p.components,
                f_min,
                f_max,
                peak,
            },
            tracking: (
                check("tracking.stiffness", raw.tracking.stiffness, 0.0, 1e8)?,
                check("tracking.damping", raw.tracking.damping, 0.0, 1e6)?,
            ),
            sensor_noise: check(
                "sensor.noise",
                raw.sensor.as_ref().map_or(0.0, |s| s.noise),
                0.0,
                1e3,
            )?,
            limbs,
        })
    }
}
