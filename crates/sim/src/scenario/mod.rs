//! Scenarios as TOML files, validated on load. Every error names the key by its dotted path
//! (`runs[0].controller.gamma_w`); unknown keys are errors.
//!
//! The top-level key `experiment` selects the schema:
//! - `"teleoperation"`: the two-site delayed interconnection of seed 000 ([`TeleopScenario`]);
//! - `"eop_identification"`: a robot perturbs relaxed limbs to identify their EOP
//!   ([`EopScenario`]);
//! - `"projection"`: projection-based force reflection of seed 002 ([`ProjectionScenario`]);
//! - `"htr2d"`: the 2-DOF HTR session on the rapier robot plants ([`HtrScenario`]).
//!
//! See `crates/sim/scenarios/*.toml` for commented examples of both.

mod eop;
mod htr;
mod projection;
mod raw;
mod teleop;

pub use eop::{EopScenario, LimbSpec, Perturbation};
pub use htr::{HtrController, HtrNetwork, HtrPatient, HtrPhase, HtrScenario, HtrTherapist};
pub use projection::{
    NamedNetwork, ProjectionAnalysis, ProjectionRun, ProjectionScenario, ReflectionLaw,
};
pub use teleop::{Analysis, GoalSpec, PhaseSpec, RunSpec, TeleopScenario};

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
    /// Projection-based force reflection (seed 002); boxed, it is the largest variant.
    Projection(Box<ProjectionScenario>),
}

impl Scenario {
    /// The scenario's name.
    pub fn name(&self) -> &str {
        match self {
            Scenario::Teleoperation(s) => &s.name,
            Scenario::EopIdentification(s) => &s.name,
            Scenario::Htr2d(s) => &s.name,
            Scenario::Projection(s) => &s.name,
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
                "missing; one of \"teleoperation\", \"eop_identification\", \"projection\", \"htr2d\"",
            ));
        }
    };
    let value = toml::Value::Table(table);
    match experiment.as_str() {
        "teleoperation" => Ok(Scenario::Teleoperation(TeleopScenario::from_raw(
            deserialize::<raw::RawTeleop>(value)?,
        )?)),
        "eop_identification" => Ok(Scenario::EopIdentification(EopScenario::from_raw(
            deserialize::<raw::RawEop>(value)?,
        )?)),
        "htr2d" => Ok(Scenario::Htr2d(HtrScenario::from_raw(deserialize::<
            htr::RawHtr,
        >(value)?)?)),
        "projection" => Ok(Scenario::Projection(Box::new(
            ProjectionScenario::from_raw(deserialize::<projection::RawProjection>(value)?)?,
        ))),
        other => Err(SimError::scenario(
            "experiment",
            format!(
                "unknown experiment `{other}`; one of \"teleoperation\", \"eop_identification\", \"projection\", \"htr2d\""
            ),
        )),
    }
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

/// Default of the divergence speed, tail and settle analysis keys.
fn default_ten() -> f64 {
    10.0
}

/// Default of the `analysis.growth` key.
fn default_growth() -> f64 {
    1.5
}

/// The header rules of the time-stepped schemas: `duration`, `physics_dt`, and a
/// `controller_dt` that is an integer multiple of `physics_dt`.
pub(crate) fn check_timing(
    duration: f64,
    physics_dt: f64,
    controller_dt: f64,
) -> Result<(), SimError> {
    check("duration", duration, 1e-6, 1e6)?;
    check("physics_dt", physics_dt, 1e-6, 0.1)?;
    check("controller_dt", controller_dt, physics_dt, 1.0)?;
    let r = controller_dt / physics_dt;
    if (r - r.round()).abs() > 1e-6 {
        return Err(SimError::scenario(
            "controller_dt",
            "must be an integer multiple of physics_dt",
        ));
    }
    Ok(())
}

/// Physics steps per controller sample.
pub(crate) fn steps_per_sample(physics_dt: f64, controller_dt: f64) -> usize {
    (controller_dt / physics_dt).round() as usize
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

/// The bounded/diverged verdict keys under `analysis.`.
pub(crate) fn check_verdict(divergence_speed: f64, tail: f64, growth: f64) -> Result<(), SimError> {
    check("analysis.divergence_speed", divergence_speed, 1e-6, 1e6)?;
    check("analysis.tail", tail, 1e-3, 1e6)?;
    check("analysis.growth", growth, 1.0, 1e6)?;
    Ok(())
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

/// A finite number within `[lo, hi]`, or an error naming `key`.
pub(crate) fn check(key: &str, v: f64, lo: f64, hi: f64) -> Result<f64, SimError> {
    if !v.is_finite() || v < lo || v > hi {
        Err(SimError::scenario(
            key,
            format!("must be finite and in [{lo}, {hi}], got {v}"),
        ))
    } else {
        Ok(v)
    }
}
