//! The validated two-site teleoperation scenario.

use telerehab_core::passivity::{MtdpcConfig, StabilizerLimits, TdpcConfig};
use telerehab_core::therapy::TherapyMode;

use super::raw::{
    RawAnalysis, RawChannel, RawCompensation, RawController, RawDelay, RawPhase, RawTeleop, RawTf,
    RawTherapy,
};
use super::{check, check_timing, check_unique_names, check_verdict, steps_per_sample, voluntary};
use crate::SimError;
use crate::human::VoluntaryForce;
use crate::network::{ChannelConfig, DelayProfile};
use crate::plant::{Compensation, MechanicalImpedance, transfer_function};

/// A goal trajectory for coordination assistance: `offset + amplitude sin(omega t)` (m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GoalSpec {
    /// Amplitude (m).
    pub amplitude: f64,
    /// Angular frequency (rad/s).
    pub omega: f64,
    /// Offset (m).
    pub offset: f64,
}

impl GoalSpec {
    /// The goal position at `t` (s).
    pub fn at(&self, t: f64) -> f64 {
        self.offset + self.amplitude * (self.omega * t).sin()
    }
}

/// One therapy phase, from `start` (s) to the next phase's start.
#[derive(Debug, Clone, PartialEq)]
pub struct PhaseSpec {
    /// Phase name (a metrics key: `none`, `resistive`, `assistive`, ...).
    pub name: String,
    /// Start time (s).
    pub start: f64,
    /// The therapy delivered.
    pub mode: TherapyMode,
    /// The therapist's gain D_th (N s/m; N/m for coordination).
    pub gain: f64,
    /// Goal of coordination assistance.
    pub goal: Option<GoalSpec>,
}

/// The patient-side stabiliser of a run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ControllerSpec {
    /// No stabiliser: the received force is reflected as is (optionally saturated, N).
    None {
        /// Force saturation (N).
        max_force: Option<f64>,
    },
    /// One-port TDPC.
    Tdpc(TdpcConfig),
    /// M-TDPC.
    Mtdpc(MtdpcConfig),
}

/// One run of a scenario: a controller and its phases.
#[derive(Debug, Clone, PartialEq)]
pub struct RunSpec {
    /// Run name (a metrics key: `mtdpc`, `tdpc`, `phase1`, ...).
    pub name: String,
    /// The patient-side stabiliser.
    pub controller: ControllerSpec,
    /// Phases in time order, the first starting at 0.
    pub phases: Vec<PhaseSpec>,
}

/// How runs are analysed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Analysis {
    /// Seconds after each phase switch left out of the per-phase statistics (the switch
    /// transient; seed 000 excludes it from Table II).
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
            check_phases(&format!("runs[{i}].phases"), &run.phases)?;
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
        let shared_phases = raw
            .phases
            .iter()
            .enumerate()
            .map(|(i, p)| phase(p, &format!("phases[{i}]")))
            .collect::<Result<Vec<_>, _>>()?;
        check_unique_names(
            raw.runs.iter().map(|r| r.name.as_str()),
            "runs",
            "duplicate run name",
        )?;
        let mut runs = Vec::new();
        for (i, r) in raw.runs.iter().enumerate() {
            let key = format!("runs[{i}]");
            let phases = match &r.phases {
                Some(ps) => ps
                    .iter()
                    .enumerate()
                    .map(|(j, p)| phase(p, &format!("{key}.phases[{j}]")))
                    .collect::<Result<Vec<_>, _>>()?,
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
            forward: channel(&raw.network.forward, "network.forward")?,
            backward: channel(&raw.network.backward, "network.backward")?,
            analysis: analysis(&raw.analysis),
            runs,
        };
        s.validate()?;
        Ok(s)
    }
}

fn check_phases(key: &str, phases: &[PhaseSpec]) -> Result<(), SimError> {
    match phases.first() {
        None => return Err(SimError::scenario(key, "at least one phase is needed")),
        Some(p) if p.start != 0.0 => {
            return Err(SimError::scenario(
                format!("{key}[0].start"),
                "the first phase must start at 0 s",
            ));
        }
        _ => {}
    }
    for (i, w) in phases.windows(2).enumerate() {
        if w[1].start <= w[0].start {
            return Err(SimError::scenario(
                format!("{key}[{}].start", i + 1),
                "phase starts must increase",
            ));
        }
    }
    Ok(())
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

fn phase(p: &RawPhase, key: &str) -> Result<PhaseSpec, SimError> {
    let mode = match p.therapy {
        RawTherapy::None => TherapyMode::None,
        RawTherapy::Resistive => TherapyMode::Resistive,
        RawTherapy::PowerAssistive => TherapyMode::PowerAssistive,
        RawTherapy::CoordinationAssistive => TherapyMode::CoordinationAssistive,
    };
    check(&format!("{key}.start"), p.start, 0.0, 1e6)?;
    mode.check_gain(p.gain).map_err(SimError::config(key))?;
    let goal = match &p.goal {
        Some(g) => Some(GoalSpec {
            amplitude: check(&format!("{key}.goal.amplitude"), g.amplitude, -10.0, 10.0)?,
            omega: check(&format!("{key}.goal.omega"), g.omega, -1e3, 1e3)?,
            offset: check(&format!("{key}.goal.offset"), g.offset, -10.0, 10.0)?,
        }),
        None => None,
    };
    if mode == TherapyMode::CoordinationAssistive && goal.is_none() {
        return Err(SimError::scenario(
            format!("{key}.goal"),
            "coordination assistance needs a goal = { amplitude, omega }",
        ));
    }
    Ok(PhaseSpec {
        name: p.name.clone(),
        start: p.start,
        mode,
        gain: p.gain,
        goal,
    })
}

fn limits(max_force: Option<f64>, max_damping: Option<f64>) -> StabilizerLimits {
    StabilizerLimits {
        max_force,
        max_damping,
        ..StabilizerLimits::default()
    }
}

fn controller(c: &RawController, dt: f64, key: &str) -> Result<ControllerSpec, SimError> {
    Ok(match *c {
        RawController::None { max_force } => {
            limits(max_force, None)
                .validate()
                .map_err(SimError::config(key))?;
            ControllerSpec::None { max_force }
        }
        RawController::Tdpc {
            gamma_w,
            max_force,
            max_damping,
        } => ControllerSpec::Tdpc(
            TdpcConfig::new(dt)
                .and_then(|c| c.with_gamma_w(gamma_w))
                .and_then(|c| c.with_limits(limits(max_force, max_damping)))
                .map_err(SimError::config(key))?,
        ),
        RawController::Mtdpc {
            xi_p,
            xi_r,
            gamma_w,
            max_force,
            max_damping,
        } => ControllerSpec::Mtdpc(
            MtdpcConfig::new(dt, xi_p, xi_r, gamma_w)
                .and_then(|c| c.with_limits(limits(max_force, max_damping)))
                .map_err(SimError::config(key))?,
        ),
    })
}

pub(crate) fn channel(c: &RawChannel, key: &str) -> Result<ChannelConfig, SimError> {
    let delay = match &c.delay {
        RawDelay::Constant { value } => DelayProfile::Constant(*value),
        RawDelay::Sinusoidal {
            mean,
            amplitude,
            omega,
        } => DelayProfile::Sinusoidal {
            mean: *mean,
            amplitude: *amplitude,
            omega: *omega,
        },
        RawDelay::Sampled { points } => {
            DelayProfile::Sampled(points.iter().map(|p| (p[0], p[1])).collect())
        }
    };
    let cfg = ChannelConfig {
        delay,
        jitter: c.jitter,
        loss: c.loss,
        reorder: c.reorder,
        reorder_delay: c.reorder_delay,
    };
    cfg.validate(key)?;
    Ok(cfg)
}

fn analysis(a: &RawAnalysis) -> Analysis {
    Analysis {
        settle: a.settle,
        divergence_speed: a.divergence_speed,
        tail: a.tail,
        growth: a.growth,
    }
}
