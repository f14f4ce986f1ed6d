//! The validated projection-reflection scenario (\[projection\], sec. VI): experiment
//! `"projection"`.
//!
//! The patient site closes eq. (9), `V_p = Z_p^{-1} (F_p^* - F_r)` (the master's own
//! dynamics are cancelled by eq. (7)); the therapist site closes eq. (10),
//! `F_th = (Z_th + K_th) V_p_hat` from the therapist's contact time on. Each run picks a
//! reflection law for `F_r`; every run is repeated for every network of the scenario.

use serde::Deserialize;
use telerehab_core::reflection::{
    AugmentedConfig, PositiveRealFilterConfig, ProjectionConfig, Therapy,
};
use telerehab_core::stability::{FrequencyGrid, TransferFunction as CoreTf, hinf_norm};

use super::raw::analysis::{check_verdict, default_growth, default_ten};
use super::raw::header::{check_timing, steps_per_sample};
use super::raw::{RawChannel, RawTf, channel};
use super::{check, check_unique_names, voluntary};
use crate::SimError;
use crate::human::{SineTerm, VoluntaryForce};
use crate::network::ChannelConfig;
use crate::plant::transfer_function;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawPatient {
    pub impedance: RawTf,
    #[serde(default)]
    pub voluntary: Vec<SineTerm>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawTherapist {
    pub impedance: RawTf,
    #[serde(default)]
    pub start: f64,
}

#[derive(Debug, Deserialize, Clone, Copy)]
#[serde(rename_all = "snake_case")]
pub(crate) enum RawTherapyKind {
    Resistive,
    Assistive,
}

fn default_epsilon() -> f64 {
    1e-6
}

#[derive(Debug, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub(crate) enum RawLaw {
    Direct,
    SmallGainDirect {
        gamma: f64,
    },
    Projection {
        therapy: RawTherapyKind,
        #[serde(default = "default_epsilon")]
        epsilon: f64,
    },
    Augmented {
        therapy: RawTherapyKind,
        #[serde(default = "default_epsilon")]
        epsilon: f64,
        beta: f64,
    },
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawProjectionRun {
    pub name: String,
    pub law: RawLaw,
    #[serde(default)]
    pub switch_off_at: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawNamedNetwork {
    pub name: String,
    pub forward: RawChannel,
    pub backward: RawChannel,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawProjectionAnalysis {
    pub before: [f64; 2],
    pub after: [f64; 2],
    pub opposing_from: f64,
    #[serde(default = "default_ten")]
    pub divergence_speed: f64,
    #[serde(default = "default_ten")]
    pub tail: f64,
    #[serde(default = "default_growth")]
    pub growth: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawProjection {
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
    pub patient: RawPatient,
    pub therapist: RawTherapist,
    pub h_s: RawTf,
    pub networks: Vec<RawNamedNetwork>,
    pub analysis: RawProjectionAnalysis,
    pub runs: Vec<RawProjectionRun>,
}

/// The reflection law of a run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ReflectionLaw {
    /// `f_r = f_th_hat` (eq. 7 with transparency), no stabilisation.
    Direct,
    /// The small-gain baseline: `f_r = kappa f_th_hat` with
    /// `kappa = gamma / ||Z_p^{-1} (Z_th + K_th)||_inf`, so that the loop through the
    /// therapist has H-infinity gain `gamma < 1` for any delay.
    SmallGainDirect {
        /// Loop gain `gamma` in (0, 1).
        gamma: f64,
        /// The resulting scaling `kappa`.
        kappa: f64,
    },
    /// Eq. (13) or (14).
    Projection(ProjectionConfig),
    /// Eq. (16) or (17).
    Augmented(AugmentedConfig),
}

/// One run: a law, optionally replaced by direct reflection after `switch_off_at`.
#[derive(Debug, Clone, PartialEq)]
pub struct ProjectionRun {
    /// Run name (a metrics key).
    pub name: String,
    /// The law.
    pub law: ReflectionLaw,
    /// Time (s) after which the law is switched off (direct reflection).
    pub switch_off_at: Option<f64>,
}

/// A network condition under which every run is repeated.
#[derive(Debug, Clone, PartialEq)]
pub struct NamedNetwork {
    /// Name (a metrics key: `rtt_2s`).
    pub name: String,
    /// Patient to therapist (carries v_p).
    pub forward: ChannelConfig,
    /// Therapist to patient (carries f_th).
    pub backward: ChannelConfig,
}

/// Analysis windows.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProjectionAnalysis {
    /// Reference window for mean |v| (s).
    pub before: (f64, f64),
    /// Compared window for mean |v| (s).
    pub after: (f64, f64),
    /// Start (s) of the opposing-share and force-ratio statistics.
    pub opposing_from: f64,
    /// Speed (m/s) beyond which a run counts as diverged and stops.
    pub divergence_speed: f64,
    /// Length (s) of the end windows of the bounded verdict.
    pub tail: f64,
    /// Envelope growth that counts as diverging.
    pub growth: f64,
}

/// A validated projection scenario.
#[derive(Debug, Clone)]
pub struct ProjectionScenario {
    /// Name.
    pub name: String,
    /// What it reproduces.
    pub description: String,
    /// Duration (s).
    pub duration: f64,
    /// Physics step (s).
    pub physics_dt: f64,
    /// Controller sample period (s), a multiple of the physics step.
    pub controller_dt: f64,
    /// Seed of every random stream.
    pub seed: u64,
    /// Patient admittance `Z_p^{-1}` (velocity / force).
    pub patient_admittance: CoreTf,
    /// Patient impedance `Z_p` as given.
    pub patient_impedance: CoreTf,
    /// The patient's voluntary force `f_p^*`.
    pub voluntary: VoluntaryForce,
    /// Therapist `Z_th + K_th` (force / velocity).
    pub therapist: CoreTf,
    /// When the therapist starts interacting (s); zero force before.
    pub therapist_start: f64,
    /// `H_s` of eq. (12), discretised at the controller rate.
    pub h_s: PositiveRealFilterConfig,
    /// Network conditions.
    pub networks: Vec<NamedNetwork>,
    /// Analysis windows.
    pub analysis: ProjectionAnalysis,
    /// Runs.
    pub runs: Vec<ProjectionRun>,
}

fn core_tf(tf: &RawTf, key: &str) -> Result<CoreTf, SimError> {
    CoreTf::new(&tf.num, &tf.den).map_err(|e| SimError::scenario(key, e.to_string()))
}

fn therapy(t: RawTherapyKind) -> Therapy {
    match t {
        RawTherapyKind::Resistive => Therapy::Resistive,
        RawTherapyKind::Assistive => Therapy::Assistive,
    }
}

impl ProjectionScenario {
    /// Physics steps per controller sample.
    pub fn ratio(&self) -> usize {
        steps_per_sample(self.physics_dt, self.controller_dt)
    }

    pub(crate) fn from_raw(raw: RawProjection) -> Result<Self, SimError> {
        check_timing(raw.duration, raw.physics_dt, raw.controller_dt)?;
        let (duration, physics_dt, controller_dt) =
            (raw.duration, raw.physics_dt, raw.controller_dt);
        let zp = core_tf(&raw.patient.impedance, "patient.impedance")?;
        // Z_p^{-1}: swap numerator and denominator.
        let patient_admittance = transfer_function(
            &raw.patient.impedance.den,
            &raw.patient.impedance.num,
            "patient.impedance",
        )
        .map_err(|_| {
            SimError::scenario(
                "patient.impedance",
                "Z_p^{-1} must be proper (Z_p may not have more poles than zeros)",
            )
        })?;
        let voluntary = voluntary(&raw.patient.voluntary, "patient.voluntary")?;
        let th_core = core_tf(&raw.therapist.impedance, "therapist.impedance")?;
        let therapist = transfer_function(
            &raw.therapist.impedance.num,
            &raw.therapist.impedance.den,
            "therapist.impedance",
        )?;
        let therapist_start = check("therapist.start", raw.therapist.start, 0.0, 1e6)?;
        let hs = core_tf(&raw.h_s, "h_s")?;
        let h_s = PositiveRealFilterConfig::from_transfer_function(controller_dt, hs)
            .map_err(|e| SimError::scenario("h_s", e.to_string()))?;
        if raw.networks.is_empty() {
            return Err(SimError::scenario(
                "networks",
                "at least one [[networks]] entry is needed",
            ));
        }
        check_unique_names(
            raw.networks.iter().map(|n| n.name.as_str()),
            "networks",
            "duplicate name",
        )?;
        let mut networks = Vec::new();
        for (i, n) in raw.networks.iter().enumerate() {
            let key = format!("networks[{i}]");
            networks.push(NamedNetwork {
                name: n.name.clone(),
                forward: channel(&n.forward, &format!("{key}.forward"))?,
                backward: channel(&n.backward, &format!("{key}.backward"))?,
            });
        }
        let a = &raw.analysis;
        let window = |k: &str, w: [f64; 2]| -> Result<(f64, f64), SimError> {
            check(&format!("analysis.{k}[0]"), w[0], 0.0, duration)?;
            check(&format!("analysis.{k}[1]"), w[1], w[0], duration + 1e-9)?;
            Ok((w[0], w[1]))
        };
        let analysis = ProjectionAnalysis {
            before: window("before", a.before)?,
            after: window("after", a.after)?,
            opposing_from: check("analysis.opposing_from", a.opposing_from, 0.0, duration)?,
            divergence_speed: a.divergence_speed,
            tail: a.tail,
            growth: a.growth,
        };
        check_verdict(a.divergence_speed, a.tail, a.growth)?;
        if raw.runs.is_empty() {
            return Err(SimError::scenario(
                "runs",
                "at least one [[runs]] entry is needed",
            ));
        }
        check_unique_names(
            raw.runs.iter().map(|r| r.name.as_str()),
            "runs",
            "duplicate run name",
        )?;
        let mut runs = Vec::new();
        for (i, r) in raw.runs.iter().enumerate() {
            let key = format!("runs[{i}].law");
            let law = match r.law {
                RawLaw::Direct => ReflectionLaw::Direct,
                RawLaw::SmallGainDirect { gamma } => {
                    let gamma = check(&format!("{key}.gamma"), gamma, 1e-9, 1.0 - 1e-9)?;
                    let loop_tf = zp
                        .inverse()
                        .and_then(|zi| zi.series(&th_core))
                        .map_err(|e| SimError::scenario(&key, e.to_string()))?;
                    let g = hinf_norm(&loop_tf, FrequencyGrid::default()).map_err(|e| {
                        SimError::scenario(
                            &key,
                            format!("Z_p^-1 (Z_th + K_th) has no finite H-inf norm: {e}"),
                        )
                    })?;
                    ReflectionLaw::SmallGainDirect {
                        gamma,
                        kappa: gamma / g.peak.max(1e-300),
                    }
                }
                RawLaw::Projection {
                    therapy: t,
                    epsilon,
                } => ReflectionLaw::Projection(
                    ProjectionConfig::new(therapy(t), epsilon).map_err(SimError::config(&key))?,
                ),
                RawLaw::Augmented {
                    therapy: t,
                    epsilon,
                    beta,
                } => ReflectionLaw::Augmented(
                    AugmentedConfig::new(therapy(t), epsilon, beta)
                        .map_err(SimError::config(&key))?,
                ),
            };
            if let Some(s) = r.switch_off_at {
                check(&format!("runs[{i}].switch_off_at"), s, 0.0, 1e6)?;
            }
            runs.push(ProjectionRun {
                name: r.name.clone(),
                law,
                switch_off_at: r.switch_off_at,
            });
        }
        Ok(Self {
            name: raw.name,
            description: raw.description,
            duration,
            physics_dt,
            controller_dt,
            seed: raw.seed,
            patient_admittance,
            patient_impedance: zp,
            voluntary,
            therapist,
            therapist_start,
            h_s,
            networks,
            analysis,
            runs,
        })
    }
}

#[cfg(test)]
mod tests {
    use crate::scenario::{Scenario, parse};

    const TASK: &str = include_str!("../../scenarios/projection-task-inversion.toml");

    fn key_of(text: &str) -> String {
        parse(text).unwrap_err().key().unwrap_or_default()
    }

    #[test]
    fn shipped_scenario_parses_with_the_small_gain_baseline_kappa_0_18() {
        let Scenario::Projection(p) = parse(TASK).unwrap() else {
            panic!("not a projection scenario");
        };
        assert_eq!(p.networks.len(), 2);
        match p.runs[0].law {
            super::ReflectionLaw::SmallGainDirect { gamma, kappa } => {
                assert_eq!(gamma, 0.9);
                assert!((kappa - 0.18).abs() < 1e-12, "{kappa}");
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn errors_name_the_offending_key() {
        assert_eq!(
            key_of(&TASK.replace("beta = 0.5", "beta = 1.5")),
            "runs[2].law.beta"
        );
        assert_eq!(
            key_of(&TASK.replace("epsilon = 1e-6, beta", "epsilon = -1.0, beta")),
            "runs[2].law.epsilon"
        );
        // A non-positive-real H_s is refused by the core's check.
        let bad = TASK.replace("num = [35.0, 2.0]", "num = [-35.0, 2.0]");
        let e = parse(&bad).unwrap_err();
        assert_eq!(e.key().as_deref(), Some("h_s"));
        assert!(e.to_string().contains("positive real"), "{e}");
        assert_eq!(
            key_of(&TASK.replace("gamma = 0.9", "gamma = 1.2")),
            "runs[0].law.gamma"
        );
        assert_eq!(
            key_of(&TASK.replace("opposing_from = 60.0", "opposing_from = 600.0")),
            "analysis.opposing_from"
        );
        assert_eq!(
            key_of(&TASK.replace("duration = ", "duration = -")),
            "duration"
        );
        assert_eq!(
            key_of(&TASK.replace("amplitude = 60.0", "amplitude = 6e4")),
            "patient.voluntary[0].amplitude"
        );
        assert_eq!(
            key_of(&TASK.replace("tail = 20.0", "tail = 0.0")),
            "analysis.tail"
        );
        assert_eq!(
            key_of(&TASK.replace("name = \"oneway_2s\"", "name = \"rtt_2s\"")),
            "networks[1].name"
        );
        assert_eq!(
            key_of(&TASK.replace("name = \"augmented\"", "name = \"projection\"")),
            "runs[2].name"
        );
        assert!(
            key_of(&TASK.replace("kind = \"projection\"", "kind = \"magic\"")).contains("runs")
        );
    }
}
