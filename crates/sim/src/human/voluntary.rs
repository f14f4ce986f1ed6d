//! The patient's voluntary force `f_p*(t)` (N), eq. (2) of seed 000.

/// One sinusoid `amplitude * sin(omega t + phase)`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct SineTerm {
    /// Amplitude (N).
    pub amplitude: f64,
    /// Angular frequency (rad/s).
    pub omega: f64,
    /// Phase (rad).
    #[serde(default)]
    pub phase: f64,
}

/// A voluntary force profile.
#[derive(Debug, Clone, PartialEq)]
pub enum VoluntaryForce {
    /// No voluntary effort (a relaxed patient).
    None,
    /// A sum of sinusoids, e.g. Table I's `2(sin 0.5t + sin t - sin 1.5t - sin 2t)`.
    Sines(Vec<SineTerm>),
}

impl VoluntaryForce {
    /// The force at time `t` (s).
    #[inline]
    pub fn at(&self, t: f64) -> f64 {
        match self {
            VoluntaryForce::None => 0.0,
            VoluntaryForce::Sines(terms) => terms
                .iter()
                .map(|s| s.amplitude * (s.omega * t + s.phase).sin())
                .sum(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_one_profile() {
        let f = VoluntaryForce::Sines(vec![
            SineTerm {
                amplitude: 2.0,
                omega: 0.5,
                phase: 0.0,
            },
            SineTerm {
                amplitude: 2.0,
                omega: 1.0,
                phase: 0.0,
            },
            SineTerm {
                amplitude: -2.0,
                omega: 1.5,
                phase: 0.0,
            },
            SineTerm {
                amplitude: -2.0,
                omega: 2.0,
                phase: 0.0,
            },
        ]);
        let t = 0.7f64;
        let exact = 2.0 * ((0.5 * t).sin() + t.sin() - (1.5 * t).sin() - (2.0 * t).sin());
        assert!((f.at(t) - exact).abs() < 1e-15);
        assert_eq!(f.at(0.0), 0.0);
    }
}
