//! Mapping of Rust errors to the exception classes of `telerehab.errors`.

use pyo3::prelude::*;
use telerehab_core::ConfigError;
use telerehab_sim::SimError;

/// Builds `telerehab.errors.<class>(message, key)`.
pub fn raise(py: Python<'_>, class: &str, message: String, key: Option<String>) -> PyErr {
    let built = py
        .import("telerehab.errors")
        .and_then(|m| m.getattr(class))
        .and_then(|c| c.call1((message, key)));
    match built {
        Ok(obj) => PyErr::from_value(obj),
        Err(e) => e,
    }
}

/// A simulator error as its Python class.
pub fn sim_error(py: Python<'_>, e: SimError) -> PyErr {
    let class = match &e {
        SimError::Scenario { .. } => "ScenarioError",
        SimError::Config { .. } => "ConfigError",
        SimError::Io { .. } => "TelerehabIOError",
        SimError::UnknownReproduction(_) => "UnknownReproductionError",
    };
    raise(py, class, e.to_string(), e.key())
}

/// A core configuration error as `ConfigError` with the parameter as its key.
pub fn config_error(py: Python<'_>, e: ConfigError) -> PyErr {
    raise(
        py,
        "ConfigError",
        e.to_string(),
        Some(e.parameter().to_string()),
    )
}

/// A wrong array shape or dtype as `ArrayError`, naming the argument.
pub fn array_error(py: Python<'_>, arg: &str, message: String) -> PyErr {
    raise(py, "ArrayError", message, Some(arg.to_string()))
}
