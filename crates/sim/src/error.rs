//! Errors of the simulator: each names what was wrong and where.

use std::fmt;

/// An error of the simulator.
#[derive(Debug, Clone, PartialEq)]
pub enum SimError {
    /// A scenario key is missing, unknown, mistyped or out of range. `key` is the dotted
    /// path in the file (`runs[1].controller.gamma_w`).
    Scenario {
        /// Dotted path of the key.
        key: String,
        /// What is wrong with it.
        message: String,
    },
    /// A scenario file could not be read.
    Io {
        /// The file.
        path: String,
        /// The operating system's message.
        message: String,
    },
    /// No reproduction of that name.
    UnknownReproduction(String),
    /// A controller refused its configuration (the core's error, with the scenario key).
    Config {
        /// Dotted path of the scenario table that built the controller.
        key: String,
        /// The core's error.
        error: telerehab_core::ConfigError,
    },
}

impl SimError {
    /// A scenario error at `key`.
    pub fn scenario(key: impl Into<String>, message: impl Into<String>) -> Self {
        SimError::Scenario {
            key: key.into(),
            message: message.into(),
        }
    }

    /// Wraps a controller's refusal as [`SimError::Config`] at `key`, for `map_err`.
    pub fn config(key: impl Into<String>) -> impl FnOnce(telerehab_core::ConfigError) -> SimError {
        let key = key.into();
        move |error| SimError::Config { key, error }
    }

    /// The scenario key (or parameter) the error is about, if any.
    pub fn key(&self) -> Option<String> {
        match self {
            SimError::Scenario { key, .. } => Some(key.clone()),
            SimError::Config { key, error } => Some(format!("{key}.{}", error.parameter())),
            _ => None,
        }
    }
}

impl fmt::Display for SimError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SimError::Scenario { key, message } => write!(f, "scenario key `{key}`: {message}"),
            SimError::Io { path, message } => write!(f, "cannot read `{path}`: {message}"),
            SimError::UnknownReproduction(name) => write!(
                f,
                "unknown reproduction `{name}` (see `telerehab list` for the available ones)"
            ),
            SimError::Config { key, error } => {
                write!(f, "scenario key `{key}.{}`: {error}", error.parameter())
            }
        }
    }
}

impl std::error::Error for SimError {}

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
