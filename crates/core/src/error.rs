//! Configuration errors: every parameter that cannot be right is refused at construction,
//! and the error names the parameter.

use core::fmt;

/// Why a configuration was refused. Each variant carries the parameter's name.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ConfigError {
    /// The parameter is NaN or infinite.
    NonFinite(&'static str),
    /// The parameter lies outside its allowed range `[min, max]`.
    OutOfRange {
        /// Parameter name, as in the configuration.
        name: &'static str,
        /// The refused value.
        value: f64,
        /// Smallest allowed value.
        min: f64,
        /// Largest allowed value.
        max: f64,
    },
    /// The parameter is structurally invalid (e.g. a filter that is not positive real).
    Invalid {
        /// Parameter name, as in the configuration.
        name: &'static str,
        /// Why it is invalid.
        reason: &'static str,
    },
}

impl ConfigError {
    /// Name of the offending parameter.
    pub fn parameter(&self) -> &'static str {
        match *self {
            ConfigError::NonFinite(name) => name,
            ConfigError::OutOfRange { name, .. } => name,
            ConfigError::Invalid { name, .. } => name,
        }
    }
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            ConfigError::NonFinite(name) => write!(f, "parameter `{name}` must be finite"),
            ConfigError::OutOfRange {
                name,
                value,
                min,
                max,
            } => write!(
                f,
                "parameter `{name}` = {value} is outside its allowed range [{min}, {max}]"
            ),
            ConfigError::Invalid { name, reason } => {
                write!(f, "parameter `{name}` is invalid: {reason}")
            }
        }
    }
}

impl core::error::Error for ConfigError {}

/// Checks that `value` is finite and within `[min, max]`.
pub fn check_range(name: &'static str, value: f64, min: f64, max: f64) -> Result<f64, ConfigError> {
    if !value.is_finite() {
        return Err(ConfigError::NonFinite(name));
    }
    if value < min || value > max {
        return Err(ConfigError::OutOfRange {
            name,
            value,
            min,
            max,
        });
    }
    Ok(value)
}

/// Checks that `value` is finite and strictly positive.
pub fn check_positive(name: &'static str, value: f64) -> Result<f64, ConfigError> {
    if !value.is_finite() {
        return Err(ConfigError::NonFinite(name));
    }
    if value <= 0.0 {
        return Err(ConfigError::OutOfRange {
            name,
            value,
            min: f64::MIN_POSITIVE,
            max: f64::INFINITY,
        });
    }
    Ok(value)
}
