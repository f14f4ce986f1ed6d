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
            } => {
                write!(f, "parameter `{name}` = {} ", Readable(value))?;
                match (min, max) {
                    (f64::MIN_POSITIVE, f64::INFINITY) => write!(f, "must be > 0"),
                    (min, f64::INFINITY) => write!(f, "must be >= {}", Readable(min)),
                    (f64::NEG_INFINITY, max) => write!(f, "must be <= {}", Readable(max)),
                    (min, max) => write!(
                        f,
                        "is outside its allowed range [{}, {}]",
                        Readable(min),
                        Readable(max)
                    ),
                }
            }
            ConfigError::Invalid { name, reason } => {
                write!(f, "parameter `{name}` is invalid: {reason}")
            }
        }
    }
}

impl core::error::Error for ConfigError {}

/// A number as a person reads it: plain decimals between 1e-4 and 1e6, scientific notation
/// outside (never the 300-digit expansion of `f64::MIN_POSITIVE`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Readable(pub f64);

impl fmt::Display for Readable {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let x = self.0;
        let a = libm::fabs(x);
        if !x.is_finite() || x == 0.0 || (1e-4..1e6).contains(&a) {
            write!(f, "{x}")
        } else {
            write!(f, "{x:e}")
        }
    }
}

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

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use std::format;

    #[test]
    fn bounds_print_as_a_person_reads_them() {
        let e = check_positive("dt", 0.0).unwrap_err();
        assert_eq!(format!("{e}"), "parameter `dt` = 0 must be > 0");
        let e = check_range("gain", 2e5, -1e5, 1e5).unwrap_err();
        assert_eq!(
            format!("{e}"),
            "parameter `gain` = 200000 is outside its allowed range [-100000, 100000]"
        );
        let e = check_range("gain", 2e7, -1e7, 1e7).unwrap_err();
        assert_eq!(
            format!("{e}"),
            "parameter `gain` = 2e7 is outside its allowed range [-1e7, 1e7]"
        );
        let e = check_range("k", -1.0, 0.0, f64::INFINITY).unwrap_err();
        assert_eq!(format!("{e}"), "parameter `k` = -1 must be >= 0");
        let e = check_range("x", 0.5, 1.0, 2.5).unwrap_err();
        assert_eq!(
            format!("{e}"),
            "parameter `x` = 0.5 is outside its allowed range [1, 2.5]"
        );
        // Never the 300-digit expansion of the smallest positive number.
        assert!(format!("{}", Readable(f64::MIN_POSITIVE)).len() < 30);
    }

    #[test]
    fn a_nan_is_reported_as_not_finite_not_as_out_of_range() {
        assert_eq!(
            check_range("gain", f64::NAN, -1e5, 0.0),
            Err(ConfigError::NonFinite("gain"))
        );
    }
}
