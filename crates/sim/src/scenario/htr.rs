//! The validated 2-DOF human-in-the-loop tele-rehabilitation scenario (\[mtdpc\] sec. VIII):
//! experiment `"htr2d"`.
//!
//! The file form (`RawHtr`, serde) names the patient's grasp and each phase's therapist
//! intent as snake_case enums, so an unknown value is refused while parsing, at its key
//! (`phases[1].intent`). `HtrScenario::from_raw` turns them into the models' types
//! ([`Grasp`], [`Intent`]) and checks every value. The session runs in `runner/htr.rs`;
//! its report and acceptance lines are in `reproductions/htr.rs`.

use nalgebra::Vector2;
use serde::Deserialize;
use telerehab_core::passivity::MtdpcConfig;

use super::raw::{RawNetwork, channels, check_phase_starts};
use super::{check, check_unique_names};
use crate::SimError;
use crate::human2d::{Grasp, Intent};
use crate::network::ChannelConfig;

/// Network of the scenario: the shared channel piece in each direction (\[mtdpc\] sec. VIII:
/// 80 + 10 sin(pi t / 4) ms each way in the shipped file).
#[derive(Debug, Clone, PartialEq)]
pub struct HtrNetwork {
    /// Patient to therapist (carries the hand velocity).
    pub forward: ChannelConfig,
    /// Therapist to patient (carries the force).
    pub backward: ChannelConfig,
}

/// M-TDPC parameters (\[mtdpc\] sec. VI).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HtrController {
    /// EOP of the relaxed hand (N s/m).
    pub xi_p: f64,
    /// Stability margin (N s/m).
    pub xi_r: f64,
    /// Forgetting factor.
    pub gamma_w: f64,
    /// Force saturation (N), also applied with the controller off.
    pub max_force: f64,
}

/// The therapist and the slave's tracking controller.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HtrTherapist {
    /// Damping of the therapist's hand (N s/m).
    pub hand_damping: f64,
    /// Locked angle of the slave's joint 3 (rad).
    pub q3_locked: f64,
    /// Slave position gain (N/m).
    pub kp: f64,
    /// Slave velocity gain (N s/m).
    pub kv: f64,
    /// F/T sensor noise standard deviation (N).
    pub sensor_noise: f64,
    /// F/T sensor bandwidth (Hz).
    pub sensor_bandwidth: f64,
}

/// The patient.
#[derive(Debug, Clone, PartialEq)]
pub struct HtrPatient {
    /// How firmly the patient holds the handle.
    pub grasp: Grasp,
    /// Scale of the typical anisotropic passive endpoint stiffness of the arm (1).
    pub stiffness_scale: f64,
    /// Targets relative to the robot's home position (m).
    pub targets: Vec<Vector2<f64>>,
    /// Time between target switches (s).
    pub period: f64,
    /// Minimum-jerk movement time (s).
    pub movement_time: f64,
    /// Stiffness of the patient's motor command (N/m).
    pub command_stiffness: f64,
    /// Damping of the patient's motor command (N s/m).
    pub command_damping: f64,
    /// Tremor amplitude (N), 0 for none.
    pub tremor_amplitude: f64,
    /// Tremor frequency (Hz, 3-6).
    pub tremor_frequency: f64,
}

/// A phase of the session, from `start` to `end` (s).
#[derive(Debug, Clone, PartialEq)]
pub struct HtrPhase {
    /// Phase name, a report key (`assistive`, `resistive`, `controller_off`).
    pub name: String,
    /// Start (s).
    pub start: f64,
    /// End (s).
    pub end: f64,
    /// The therapist's intent: [`Intent::Assist`] or [`Intent::Resist`] with its gain
    /// (N s/m).
    pub intent: Intent,
    /// Whether the M-TDPC is on (off: the saturated direct reflection).
    pub controller: bool,
}

/// A validated `htr2d` scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct HtrScenario {
    /// Name.
    pub name: String,
    /// One line.
    pub description: String,
    /// Physics and controller step (s).
    pub dt: f64,
    /// Noise seed.
    pub seed: u64,
    /// Seconds after a phase starts that its statistics skip.
    pub settle: f64,
    /// Network.
    pub network: HtrNetwork,
    /// Controller.
    pub controller: HtrController,
    /// Patient.
    pub patient: HtrPatient,
    /// Therapist.
    pub therapist: HtrTherapist,
    /// Phases in time order, the first starting at 0, none overlapping the next.
    pub phases: Vec<HtrPhase>,
}

/// `patient.grasp` as written.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub(crate) enum RawGrasp {
    Relaxed,
    Rigid,
}

/// `phases[].intent` as written.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub(crate) enum RawIntent {
    Assist,
    Resist,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawHtrPatient {
    pub grasp: RawGrasp,
    pub stiffness_scale: f64,
    pub targets: Vec<[f64; 2]>,
    pub period: f64,
    pub movement_time: f64,
    pub command_stiffness: f64,
    pub command_damping: f64,
    pub tremor_amplitude: f64,
    pub tremor_frequency: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawHtrPhase {
    pub name: String,
    pub start: f64,
    pub end: f64,
    pub intent: RawIntent,
    pub gain: f64,
    pub controller: bool,
}

/// The `htr2d` file schema exactly as written in TOML.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawHtr {
    #[allow(dead_code)]
    pub experiment: String,
    pub name: String,
    pub description: String,
    pub dt: f64,
    pub seed: u64,
    pub settle: f64,
    pub network: RawNetwork,
    pub controller: HtrController,
    pub patient: RawHtrPatient,
    pub therapist: HtrTherapist,
    pub phases: Vec<RawHtrPhase>,
}

impl HtrScenario {
    pub(crate) fn from_raw(raw: RawHtr) -> Result<Self, SimError> {
        let p = raw.patient;
        let patient = HtrPatient {
            grasp: match p.grasp {
                RawGrasp::Relaxed => Grasp::Relaxed,
                RawGrasp::Rigid => Grasp::Rigid,
            },
            stiffness_scale: p.stiffness_scale,
            targets: p.targets.iter().map(|t| Vector2::new(t[0], t[1])).collect(),
            period: p.period,
            movement_time: p.movement_time,
            command_stiffness: p.command_stiffness,
            command_damping: p.command_damping,
            tremor_amplitude: p.tremor_amplitude,
            tremor_frequency: p.tremor_frequency,
        };
        let phases = raw
            .phases
            .into_iter()
            .map(|ph| HtrPhase {
                intent: match ph.intent {
                    RawIntent::Assist => Intent::Assist(ph.gain),
                    RawIntent::Resist => Intent::Resist(ph.gain),
                },
                name: ph.name,
                start: ph.start,
                end: ph.end,
                controller: ph.controller,
            })
            .collect();
        let s = Self {
            name: raw.name,
            description: raw.description,
            dt: raw.dt,
            seed: raw.seed,
            settle: raw.settle,
            network: {
                let (forward, backward) = channels(&raw.network, "network")?;
                HtrNetwork { forward, backward }
            },
            controller: raw.controller,
            patient,
            therapist: raw.therapist,
            phases,
        };
        s.validate()?;
        Ok(s)
    }

    /// Checks the values of a (possibly programmatically built) scenario; errors name the
    /// key.
    pub fn validate(&self) -> Result<(), SimError> {
        check("dt", self.dt, 1e-4, 0.01)?;
        check("settle", self.settle, 0.0, 100.0)?;
        self.network.forward.validate("network.forward")?;
        self.network.backward.validate("network.backward")?;
        check("controller.max_force", self.controller.max_force, 1.0, 1e3)?;
        check(
            "patient.stiffness_scale",
            self.patient.stiffness_scale,
            0.0,
            10.0,
        )?;
        if self.patient.targets.is_empty() {
            return Err(SimError::scenario("patient.targets", "at least one target"));
        }
        for (i, t) in self.patient.targets.iter().enumerate() {
            check(&format!("patient.targets[{i}][0]"), t.x, -0.15, 0.15)?;
            check(&format!("patient.targets[{i}][1]"), t.y, -0.15, 0.15)?;
        }
        check("patient.period", self.patient.period, 0.05, 100.0)?;
        check(
            "patient.movement_time",
            self.patient.movement_time,
            0.01,
            self.patient.period,
        )?;
        // The ranges of `Tremor2d::with`, at this schema's keys.
        check(
            "patient.tremor_amplitude",
            self.patient.tremor_amplitude,
            0.0,
            50.0,
        )?;
        if self.patient.tremor_amplitude > 0.0 {
            check(
                "patient.tremor_frequency",
                self.patient.tremor_frequency,
                3.0,
                6.0,
            )?;
        }
        check("therapist.kp", self.therapist.kp, 0.0, 1e5)?;
        check("therapist.kv", self.therapist.kv, 0.0, 1e4)?;
        check(
            "therapist.sensor_noise",
            self.therapist.sensor_noise,
            0.0,
            10.0,
        )?;
        check(
            "therapist.sensor_bandwidth",
            self.therapist.sensor_bandwidth,
            1.0,
            1e5,
        )?;
        self.check_phases()?;
        self.mtdpc_config()?;
        Ok(())
    }

    /// The phase rules of every schema (at least one phase, the first at 0 s, starts
    /// increasing), plus this schema's own: each phase ends after it starts and before the
    /// next starts, and names (report keys) are unique.
    fn check_phases(&self) -> Result<(), SimError> {
        if self.phases.is_empty() {
            return Err(SimError::scenario("phases", "at least one phase"));
        }
        let starts: Vec<f64> = self.phases.iter().map(|p| p.start).collect();
        check_phase_starts(&starts, "phases", None)?;
        let mut t = 0.0;
        for (i, p) in self.phases.iter().enumerate() {
            check(&format!("phases[{i}].start"), p.start, t, 1e4)?;
            check(&format!("phases[{i}].end"), p.end, p.start + 1e-3, 1e4)?;
            match p.intent {
                Intent::Assist(gain) | Intent::Resist(gain) => {
                    check(&format!("phases[{i}].gain"), gain, 0.0, 1e4)?;
                }
                _ => {
                    return Err(SimError::scenario(
                        format!("phases[{i}].intent"),
                        "assist or resist",
                    ));
                }
            }
            t = p.end;
        }
        check_unique_names(
            self.phases.iter().map(|p| p.name.as_str()),
            "phases",
            "duplicate phase name",
        )
    }

    /// The patient-side M-TDPC of the `[controller]` table at the session's `dt`, with the
    /// force saturation.
    pub fn mtdpc_config(&self) -> Result<MtdpcConfig, SimError> {
        MtdpcConfig::new(
            self.dt,
            self.controller.xi_p,
            self.controller.xi_r,
            self.controller.gamma_w,
        )
        .and_then(|c| c.with_max_force(self.controller.max_force))
        .map_err(SimError::config("controller"))
    }

    /// Total duration (s).
    pub fn duration(&self) -> f64 {
        self.phases.last().map_or(0.0, |p| p.end)
    }
}

#[cfg(test)]
mod tests {
    use crate::human2d::{Grasp, Intent};
    use crate::scenario::{Scenario, parse};

    const HTR: &str = include_str!("../../scenarios/mtdpc-htr.toml");

    fn key_of(text: &str) -> String {
        parse(text).unwrap_err().key().unwrap_or_default()
    }

    #[test]
    fn shipped_scenario_parses_into_the_models_types() {
        let Scenario::Htr2d(h) = parse(HTR).unwrap() else {
            panic!("not an htr2d scenario");
        };
        assert_eq!(h.patient.grasp, Grasp::Relaxed);
        assert_eq!(h.phases.len(), 3);
        assert_eq!(h.phases[0].intent, Intent::Assist(20.0));
        assert_eq!(h.phases[1].intent, Intent::Resist(20.0));
        assert!(!h.phases[2].controller);
        assert_eq!(h.duration(), 60.0);
    }

    #[test]
    fn unknown_enum_values_are_refused_at_their_key() {
        let e = parse(&HTR.replace("grasp = \"relaxed\"", "grasp = \"loose\"")).unwrap_err();
        assert_eq!(e.key().as_deref(), Some("patient.grasp"));
        assert!(e.to_string().contains("relaxed"), "{e}");
        let e = parse(&HTR.replace("intent = \"resist\"", "intent = \"oppose\"")).unwrap_err();
        assert_eq!(e.key().as_deref(), Some("phases[1].intent"));
        assert!(e.to_string().contains("resist"), "{e}");
    }

    #[test]
    fn phases_start_at_zero_in_order_with_unique_names() {
        assert_eq!(
            key_of(&HTR.replace("start = 0.0", "start = 1.0")),
            "phases[0].start"
        );
        assert_eq!(
            key_of(&HTR.replace("start = 40.0", "start = 30.0")),
            "phases[2].start"
        );
        assert_eq!(
            key_of(&HTR.replace("end = 20.0", "end = 0.0")),
            "phases[0].end"
        );
        assert_eq!(
            key_of(&HTR.replace("name = \"controller_off\"", "name = \"assistive\"")),
            "phases[2].name"
        );
        assert_eq!(
            key_of(&HTR.replacen("gain = 20.0", "gain = -1.0", 2)),
            "phases[0].gain"
        );
        assert_eq!(
            key_of(&HTR.replace(
                "gain = 20.0\ncontroller = false",
                "gain = 2e4\ncontroller = false"
            )),
            "phases[2].gain"
        );
    }

    #[test]
    fn errors_name_the_offending_key() {
        assert_eq!(key_of(&HTR.replace("dt = 0.001", "dt = 1.0")), "dt");
        assert_eq!(
            key_of(&HTR.replacen("amplitude = 0.01", "amplitude = 0.5", 1)),
            "network.forward.delay.amplitude"
        );
        assert_eq!(
            key_of(&HTR.replace("gamma_w = 0.7", "gamma_w = 1.5")),
            "controller.gamma_w"
        );
        assert_eq!(
            key_of(&HTR.replace("targets = [[0.05, 0.0]", "targets = [[0.5, 0.0]")),
            "patient.targets[0][0]"
        );
        assert_eq!(
            key_of(
                &HTR.replace("tremor_amplitude = 0.0", "tremor_amplitude = 1.0")
                    .replace("tremor_frequency = 4.0", "tremor_frequency = 10.0")
            ),
            "patient.tremor_frequency"
        );
        assert_eq!(
            key_of(&HTR.replace("kv = 20.0", "kvv = 20.0")),
            "therapist.kvv"
        );
    }
}
