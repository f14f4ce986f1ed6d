//! The validated two-site teleoperation scenario.

use serde::Deserialize;
use telerehab_core::passivity::StabiliserConfig;

use super::raw::analysis::{RawAnalysis, analysis, check_verdict};
use super::raw::header::{check_timing, steps_per_sample};
use super::raw::{
    PhaseSpec, RawController, RawNetwork, RawPhase, RawTf, channels, check_phase_order, controller,
    phases,
};
use super::{check, check_unique_names, voluntary};
use crate::SimError;
use crate::human::{SineTerm, VoluntaryForce};
use crate::network::ChannelConfig;
use crate::plant::{Compensation, MechanicalImpedance, transfer_function};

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
#[serde(deny_unknown_fields)]
pub(crate) struct RawRun {
    pub name: String,
    pub controller: RawController,
    #[serde(default)]
    pub phases: Option<Vec<RawPhase>>,
}

/// The teleoperation schema as written: the header keys ([`super::raw::header`]), the
/// models, the shared network, phases and analysis pieces, and the runs.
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

/// One run of a scenario: a controller and its phases.
#[derive(Debug, Clone, PartialEq)]
pub struct RunSpec {
    /// Run name (a metrics key: `mtdpc`, `tdpc`, `phase1`, ...).
    pub name: String,
    /// The patient-side stabiliser.
    pub controller: StabiliserConfig,
    /// Phases in time order, the first starting at 0.
    pub phases: Vec<PhaseSpec>,
}

/// How runs are analysed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Analysis {
    /// Seconds after each phase switch left out of the per-phase statistics (the switch
    /// transient; \[mtdpc\] excludes it from Table II).
    pub settle: f64,
    /// Speed (m/s) beyond which a run counts as diverged and stops.
    pub divergence_speed: f64,
    /// Length (s) of the end windows compared by the bounded verdict.
    pub tail: f64,
    /// Envelope growth over the last `tail` seconds that counts as diverging.
    pub growth: f64,
}

/// A validated teleoperation scenario.
#[derive(Debug, Clone)]
pub struct TeleopScenario {
    /// Name.
    pub name: String,
    /// What it reproduces, for humans.
    pub description: String,
    /// Duration (s).
    pub duration: f64,
    /// Physics step (s).
    pub physics_dt: f64,
    /// Controller sample period (s), an integer multiple of the physics step.
    pub controller_dt: f64,
    /// Seed of every random stream.
    pub seed: u64,
    /// The master robot's impedance.
    pub master: MechanicalImpedance,
    /// How the master compensates its own dynamics.
    pub compensation: Compensation,
    /// The patient's limb impedance.
    pub limb: MechanicalImpedance,
    /// The patient's voluntary force.
    pub voluntary: VoluntaryForce,
    /// Patient to therapist channel (carries v_p).
    pub forward: ChannelConfig,
    /// Therapist to patient channel (carries f_th).
    pub backward: ChannelConfig,
    /// Analysis settings.
    pub analysis: Analysis,
    /// The runs.
    pub runs: Vec<RunSpec>,
}

impl TeleopScenario {
    /// Physics steps per controller sample.
    pub fn ratio(&self) -> usize {
        steps_per_sample(self.physics_dt, self.controller_dt)
    }

    /// Checks the cross-field rules of a programmatically built scenario.
    pub fn validate(&self) -> Result<(), SimError> {
        check_timing(self.duration, self.physics_dt, self.controller_dt)?;
        self.forward.validate("network.forward")?;
        self.backward.validate("network.backward")?;
        check("analysis.settle", self.analysis.settle, 0.0, 1e6)?;
        let a = &self.analysis;
        check_verdict(a.divergence_speed, a.tail, a.growth)?;
        if self.runs.is_empty() {
            return Err(SimError::scenario(
                "runs",
                "at least one [[runs]] entry is needed",
            ));
        }
        for (i, run) in self.runs.iter().enumerate() {
            let key = format!("runs[{i}].phases");
            if run.phases.is_empty() {
                return Err(SimError::scenario(key, "at least one phase is needed"));
            }
            check_phase_order(&run.phases, &key, Some(self.duration))?;
        }
        Ok(())
    }

    pub(crate) fn from_raw(raw: RawTeleop) -> Result<Self, SimError> {
        check_timing(raw.duration, raw.physics_dt, raw.controller_dt)?;
        let (physics_dt, controller_dt) = (raw.physics_dt, raw.controller_dt);
        let master = impedance(&raw.master.admittance, 0.0, "master.admittance")?;
        let stiffness = check("limb.stiffness", raw.limb.stiffness, 0.0, 1e7)?;
        let limb = impedance(&raw.limb.admittance, stiffness, "limb.admittance")?;
        let voluntary = voluntary(&raw.voluntary.sines, "voluntary.sines")?;
        let compensation = match raw.master.compensation {
            RawCompensation::None => Compensation::None,
            RawCompensation::Viscous => Compensation::Viscous,
            RawCompensation::Ideal => Compensation::Ideal,
        };
        let shared_phases = phases(&raw.phases, "phases", Some(raw.duration))?;
        check_unique_names(
            raw.runs.iter().map(|r| r.name.as_str()),
            "runs",
            "duplicate run name",
        )?;
        let mut runs = Vec::new();
        for (i, r) in raw.runs.iter().enumerate() {
            let key = format!("runs[{i}]");
            let phases = match &r.phases {
                Some(ps) => phases(ps, &format!("{key}.phases"), Some(raw.duration))?,
                None => shared_phases.clone(),
            };
            if phases.is_empty() {
                return Err(SimError::scenario(
                    format!("{key}.phases"),
                    "no phases: give [[phases]] or runs[].phases",
                ));
            }
            runs.push(RunSpec {
                name: r.name.clone(),
                controller: controller(&r.controller, controller_dt, &format!("{key}.controller"))?,
                phases,
            });
        }
        let (forward, backward) = channels(&raw.network, "network")?;
        let s = Self {
            name: raw.name,
            description: raw.description,
            duration: raw.duration,
            physics_dt,
            controller_dt,
            seed: raw.seed,
            master,
            compensation,
            limb,
            voluntary,
            forward,
            backward,
            analysis: analysis(&raw.analysis),
            runs,
        };
        s.validate()?;
        Ok(s)
    }
}

pub(crate) fn impedance(
    tf: &RawTf,
    stiffness: f64,
    key: &str,
) -> Result<MechanicalImpedance, SimError> {
    let tf = transfer_function(&tf.num, &tf.den, key)?;
    let mut imp = MechanicalImpedance::from_admittance(&tf, key)?;
    imp.coefficients[0] += stiffness;
    Ok(imp)
}
