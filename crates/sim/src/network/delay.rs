//! One-way delay as a function of the send time.

use crate::SimError;

/// One-way delay profile (seconds as a function of the send time in seconds).
#[derive(Debug, Clone, PartialEq)]
pub enum DelayProfile {
    /// A constant delay (s).
    Constant(f64),
    /// `mean + amplitude sin(omega t)` (s), e.g. \[mtdpc\]'s 80 + 10 sin(pi t / 4) ms.
    Sinusoidal {
        /// Mean delay (s).
        mean: f64,
        /// Amplitude (s).
        amplitude: f64,
        /// Angular frequency (rad/s).
        omega: f64,
    },
    /// Piecewise-linear samples `(t, delay)` (s, s), held constant outside the range.
    Sampled(Vec<(f64, f64)>),
}

impl DelayProfile {
    /// Checks the profile; `key` names it in errors. Delays must be finite and non-negative.
    pub fn validate(&self, key: &str) -> Result<(), SimError> {
        let bad = |k: &str, m: &str| Err(SimError::scenario(format!("{key}.{k}"), m));
        match self {
            DelayProfile::Constant(d) => {
                if !d.is_finite() || *d < 0.0 {
                    return bad("value", "delay must be finite and >= 0 s");
                }
            }
            DelayProfile::Sinusoidal {
                mean,
                amplitude,
                omega,
            } => {
                if !mean.is_finite() || !amplitude.is_finite() || !omega.is_finite() {
                    return bad("mean", "mean, amplitude and omega must be finite");
                }
                if mean - amplitude.abs() < 0.0 {
                    return bad("amplitude", "mean - |amplitude| must be >= 0 s");
                }
            }
            DelayProfile::Sampled(points) => {
                if points.is_empty() {
                    return bad("points", "at least one (t, delay) point is needed");
                }
                for w in points.windows(2) {
                    if w[1].0 <= w[0].0 || w[1].0.is_nan() {
                        return bad("points", "times must increase strictly");
                    }
                }
                if points
                    .iter()
                    .any(|&(t, d)| !t.is_finite() || !d.is_finite() || d < 0.0)
                {
                    return bad("points", "times and delays must be finite, delays >= 0 s");
                }
            }
        }
        Ok(())
    }

    /// The largest delay (s) the profile gives: the constant, `mean + |amplitude|`, or the
    /// largest sampled delay (0 for an empty sample list).
    pub fn max(&self) -> f64 {
        match self {
            DelayProfile::Constant(d) => *d,
            DelayProfile::Sinusoidal {
                mean, amplitude, ..
            } => mean + amplitude.abs(),
            DelayProfile::Sampled(points) => points.iter().map(|p| p.1).fold(0.0, f64::max),
        }
    }

    /// The delay (s) of a packet sent at `t` (s).
    pub fn at(&self, t: f64) -> f64 {
        match self {
            DelayProfile::Constant(d) => *d,
            DelayProfile::Sinusoidal {
                mean,
                amplitude,
                omega,
            } => mean + amplitude * (omega * t).sin(),
            DelayProfile::Sampled(points) => {
                let first = points[0];
                if t <= first.0 {
                    return first.1;
                }
                for w in points.windows(2) {
                    let (a, b) = (w[0], w[1]);
                    if t <= b.0 {
                        return a.1 + (b.1 - a.1) * (t - a.0) / (b.0 - a.0);
                    }
                }
                points[points.len() - 1].1
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn papers_sinusoidal_delay() {
        let d = DelayProfile::Sinusoidal {
            mean: 0.08,
            amplitude: 0.01,
            omega: std::f64::consts::PI / 4.0,
        };
        assert!((d.at(2.0) - 0.09).abs() < 1e-15);
        assert!((d.at(6.0) - 0.07).abs() < 1e-15);
        assert!((d.max() - 0.09).abs() < 1e-15);
    }

    #[test]
    fn sampled_interpolates_and_holds() {
        let d = DelayProfile::Sampled(vec![(0.0, 0.1), (1.0, 0.3)]);
        assert!((d.at(0.5) - 0.2).abs() < 1e-15);
        assert_eq!(d.at(-1.0), 0.1);
        assert_eq!(d.at(5.0), 0.3);
        assert!(
            DelayProfile::Sampled(vec![(1.0, 0.1), (0.5, 0.1)])
                .validate("n")
                .is_err()
        );
        assert!(DelayProfile::Constant(-0.1).validate("n").is_err());
    }
}
