//! Scenarios as TOML files, validated on load. Every error names the key by its dotted path
//! (`runs[0].controller.gamma_w`); unknown keys are errors.
//!
//! The top-level key `experiment` selects the schema:
//! - `"teleoperation"`: the two-site delayed interconnection of \[mtdpc\] ([`TeleopScenario`]);
//! - `"eop_identification"`: a robot perturbs relaxed limbs to identify their EOP
//!   ([`EopScenario`]);
//! - `"projection"`: projection-based force reflection of \[projection\] ([`ProjectionScenario`]);
//! - `"htr2d"`: the 2-DOF HTR session on the rapier robot plants ([`HtrScenario`]);
//! - `"aan"`: the assist-as-needed sessions of \[aan\] ([`AanScenario`]);
//! - `"lar"`: the learn-and-replay studies of \[lar\] ([`LarScenario`]);
//! - `"mirror"`: the trilateral mirror therapy of \[mirror\] ([`MirrorScenario`]).
//!
//! See `crates/sim/scenarios/*.toml` for commented examples of each.

mod aan;
mod eop;
mod htr;
mod lar;
mod mirror;
pub mod raw;
mod task_inversion;
mod teleop;

pub use aan::{
    AanAnalysis, AanControl, AanDirection, AanMapping, AanPatient, AanRun, AanScenario, AanTarget,
    AanTherapist, AanWindows, AanWrong,
};
pub use eop::{EopScenario, LimbSpec, Perturbation};
pub use htr::{HtrController, HtrNetwork, HtrPatient, HtrPhase, HtrScenario, HtrTherapist};
pub use lar::{
    LarIdent, LarPatient, LarReplay, LarScenario, LarSensors, LarSessions, LarStudy, LarTeleop,
    LarTherapist, LarTwoDof,
};
pub use mirror::{
    GvfSpec, MirrorKind, MirrorScenario, PilLimb, SpringArray, Square, StabilitySpec,
    StiffnessProfile,
};
pub use raw::{GoalSpec, PhaseSpec};
pub use task_inversion::{
    NamedNetwork, ProjectionAnalysis, ProjectionRun, ProjectionScenario, ReflectionLaw,
};
pub use teleop::{Analysis, RunSpec, TeleopScenario};

use crate::SimError;
use crate::human::{SineTerm, VoluntaryForce};

/// A validated scenario.
#[derive(Debug, Clone)]
pub enum Scenario {
    /// Two-site delayed teleoperation with a virtual therapist.
    Teleoperation(TeleopScenario),
    /// EOP identification by perturbation.
    EopIdentification(EopScenario),
    /// 2-DOF human-in-the-loop tele-rehabilitation on the rapier robot plants.
    Htr2d(HtrScenario),
    /// Projection-based force reflection (\[projection\]); boxed, it is the largest variant.
    Projection(Box<ProjectionScenario>),
    /// Assist-as-needed with therapist supervision (\[aan\]); boxed.
    Aan(Box<AanScenario>),
    /// Learn and replay (\[lar\]): DFR teleoperation, identification, replay; boxed.
    Lar(Box<LarScenario>),
    /// Trilateral mirror therapy (\[mirror\]).
    Mirror(Box<MirrorScenario>),
}

impl Scenario {
    /// The scenario's name.
    pub fn name(&self) -> &str {
        match self {
            Scenario::Teleoperation(s) => &s.name,
            Scenario::EopIdentification(s) => &s.name,
            Scenario::Htr2d(s) => &s.name,
            Scenario::Projection(s) => &s.name,
            Scenario::Aan(s) => &s.name,
            Scenario::Lar(s) => &s.name,
            Scenario::Mirror(s) => &s.name,
        }
    }
}

/// Reads and validates a scenario file.
pub fn load_file(path: &std::path::Path) -> Result<Scenario, SimError> {
    let text = std::fs::read_to_string(path).map_err(|e| SimError::Io {
        path: path.display().to_string(),
        message: e.to_string(),
    })?;
    parse(&text)
}

/// Parses and validates scenario text.
pub fn parse(text: &str) -> Result<Scenario, SimError> {
    let table: toml::Table = text.parse().map_err(|e: toml::de::Error| {
        SimError::scenario(syntax_key(&e, text), e.message().to_string())
    })?;
    let experiment = match table.get("experiment") {
        Some(toml::Value::String(s)) => s.clone(),
        Some(_) => return Err(SimError::scenario("experiment", "must be a string")),
        None => {
            return Err(SimError::scenario(
                "experiment",
                format!("missing; one of {}", experiment_list()),
            ));
        }
    };
    let value = toml::Value::Table(table);
    match experiment.as_str() {
        "teleoperation" => Ok(Scenario::Teleoperation(TeleopScenario::from_raw(
            deserialize::<teleop::RawTeleop>(value)?,
        )?)),
        "eop_identification" => Ok(Scenario::EopIdentification(EopScenario::from_raw(
            deserialize::<eop::RawEop>(value)?,
        )?)),
        "htr2d" => Ok(Scenario::Htr2d(HtrScenario::from_raw(deserialize::<
            htr::RawHtr,
        >(value)?)?)),
        "projection" => Ok(Scenario::Projection(Box::new(
            ProjectionScenario::from_raw(deserialize::<task_inversion::RawProjection>(value)?)?,
        ))),
        "aan" => Ok(Scenario::Aan(Box::new(aan::from_value(value)?))),
        "lar" => Ok(Scenario::Lar(Box::new(
            deserialize::<LarScenario>(value)?.validated()?,
        ))),
        "mirror" => Ok(Scenario::Mirror(Box::new(MirrorScenario::from_raw(
            deserialize::<mirror::RawMirror>(value)?,
        )?))),
        other => Err(SimError::scenario(
            "experiment",
            format!("unknown experiment `{other}`; one of {}", experiment_list()),
        )),
    }
}

/// The values of a scenario's `experiment` key, one per schema.
pub const EXPERIMENTS: &[&str] = &[
    "teleoperation",
    "eop_identification",
    "projection",
    "htr2d",
    "aan",
    "lar",
    "mirror",
];

/// `"teleoperation", "eop_identification", ...` for error messages.
fn experiment_list() -> String {
    EXPERIMENTS
        .iter()
        .map(|e| format!("\"{e}\""))
        .collect::<Vec<_>>()
        .join(", ")
}

fn syntax_key(e: &toml::de::Error, text: &str) -> String {
    match e.span() {
        Some(span) => {
            let line = text[..span.start.min(text.len())].matches('\n').count() + 1;
            format!("(TOML syntax, line {line})")
        }
        None => "(TOML syntax)".to_string(),
    }
}

fn deserialize<T: serde::de::DeserializeOwned>(value: toml::Value) -> Result<T, SimError> {
    serde_path_to_error::deserialize(value).map_err(|e| {
        let path = e.path().to_string();
        let key = if path == "." {
            String::from("(top level)")
        } else {
            path
        };
        // The toml error repeats its own (less precise) location on a second line.
        let message = e.inner().to_string();
        let first = message.lines().next().unwrap_or("").trim().to_string();
        SimError::scenario(key, first)
    })
}

/// The voluntary force of the sines listed at `key` (`key[i].amplitude`, ...).
pub(crate) fn voluntary(sines: &[SineTerm], key: &str) -> Result<VoluntaryForce, SimError> {
    for (i, s) in sines.iter().enumerate() {
        let k = format!("{key}[{i}]");
        check(&format!("{k}.amplitude"), s.amplitude, -1e4, 1e4)?;
        check(&format!("{k}.omega"), s.omega, -1e4, 1e4)?;
        check(&format!("{k}.phase"), s.phase, -1e4, 1e4)?;
    }
    Ok(if sines.is_empty() {
        VoluntaryForce::None
    } else {
        VoluntaryForce::Sines(sines.to_vec())
    })
}

/// Refuses the first entry of the list at `key` whose name an earlier entry already has,
/// at `key[i].name`.
pub(crate) fn check_unique_names<'a>(
    names: impl IntoIterator<Item = &'a str>,
    key: &str,
    message: &str,
) -> Result<(), SimError> {
    let mut seen = std::collections::HashSet::new();
    for (i, name) in names.into_iter().enumerate() {
        if !seen.insert(name) {
            return Err(SimError::scenario(format!("{key}[{i}].name"), message));
        }
    }
    Ok(())
}

pub(crate) use crate::error::check;
