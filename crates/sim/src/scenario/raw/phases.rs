//! The phase piece: `[[phases]]` with `name`, `start` (s), `therapy`, `gain` and, for
//! coordination assistance, `goal`. Used by the teleoperation scenario and by the daemon
//! and session files. The phase rules are the same everywhere and live in
//! [`check_phase_order`]: starts strictly increasing, the first at 0, none at or after the
//! duration.

use serde::{Deserialize, Serialize};
use telerehab_core::therapy::TherapyMode;

use crate::SimError;
use crate::scenario::check;

/// The therapy of a phase as written.
#[derive(Debug, Deserialize, Serialize, Clone, Copy, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum RawTherapy {
    /// No therapy: zero force.
    None,
    /// Resistive therapy (gain <= 0).
    Resistive,
    /// Power assistance (gain >= 0).
    PowerAssistive,
    /// Coordination assistance towards `goal` (gain >= 0, N/m).
    CoordinationAssistive,
}

impl RawTherapy {
    /// The core's therapy mode.
    pub fn mode(self) -> TherapyMode {
        match self {
            RawTherapy::None => TherapyMode::None,
            RawTherapy::Resistive => TherapyMode::Resistive,
            RawTherapy::PowerAssistive => TherapyMode::PowerAssistive,
            RawTherapy::CoordinationAssistive => TherapyMode::CoordinationAssistive,
        }
    }
}

/// A goal trajectory as written: `offset + amplitude sin(omega t)`.
#[derive(Debug, Deserialize, Serialize, Clone, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RawGoal {
    /// Amplitude (m).
    pub amplitude: f64,
    /// Angular frequency (rad/s).
    pub omega: f64,
    /// Offset (m).
    #[serde(default)]
    pub offset: f64,
}

/// One `[[phases]]` entry as written.
#[derive(Debug, Deserialize, Serialize, Clone, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RawPhase {
    /// Phase name (a metrics key).
    pub name: String,
    /// Start (s).
    pub start: f64,
    /// Therapy.
    pub therapy: RawTherapy,
    /// The therapist's gain D_th (N s/m; N/m for coordination); default 0.
    #[serde(default)]
    pub gain: f64,
    /// Goal of coordination assistance.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub goal: Option<RawGoal>,
}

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

/// One validated phase; errors name `key.start`, `key.gain` (the core's
/// [`TherapyMode::check_gain`]: sign, `|gain| <= 1e5`, finite) and `key.goal...`.
pub fn phase(p: &RawPhase, key: &str) -> Result<PhaseSpec, SimError> {
    let mode = p.therapy.mode();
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

/// The validated phases of the list at `key` (`phases`, `runs[0].phases`): each by
/// [`phase`] (`key[i]`), then [`check_phase_order`]. An empty list is returned as is (the
/// schema decides whether it needs one).
pub fn phases(
    raw: &[RawPhase],
    key: &str,
    duration: Option<f64>,
) -> Result<Vec<PhaseSpec>, SimError> {
    let specs = raw
        .iter()
        .enumerate()
        .map(|(i, p)| phase(p, &format!("{key}[{i}]")))
        .collect::<Result<Vec<_>, _>>()?;
    check_phase_order(&specs, key, duration)?;
    Ok(specs)
}

/// The phase rules of every schema (over any phase type): see [`check_phase_starts`].
pub fn check_phase_order(
    phases: &[PhaseSpec],
    key: &str,
    duration: Option<f64>,
) -> Result<(), SimError> {
    let starts: Vec<f64> = phases.iter().map(|p| p.start).collect();
    check_phase_starts(&starts, key, duration)
}

/// The phase rules of every schema, on the phases' start times (s): the first phase starts
/// at 0 s, starts increase strictly, and with a `duration` (s) no phase starts at or after
/// it. Errors name `key[i].start`.
pub fn check_phase_starts(
    starts: &[f64],
    key: &str,
    duration: Option<f64>,
) -> Result<(), SimError> {
    if let Some(&first) = starts.first()
        && first != 0.0
    {
        return Err(SimError::scenario(
            format!("{key}[0].start"),
            "the first phase must start at 0 s",
        ));
    }
    for (i, w) in starts.windows(2).enumerate() {
        if w[1] <= w[0] || w[1].is_nan() {
            return Err(SimError::scenario(
                format!("{key}[{}].start", i + 1),
                "phase starts must increase",
            ));
        }
    }
    if let Some(d) = duration
        && let Some((i, start)) = starts.iter().enumerate().find(|(_, s)| **s >= d)
    {
        return Err(SimError::scenario(
            format!("{key}[{i}].start"),
            format!("the phase starts at {start} s, not before the duration ({d} s)"),
        ));
    }
    Ok(())
}
