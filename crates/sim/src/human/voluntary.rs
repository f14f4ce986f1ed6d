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

/// Samples a [`VoluntaryForce`] on the uniform grid `t_k = k * dt` without calling `sin`
/// per sample: each sinusoid is a phasor rotated by `omega dt` per sample and re-anchored
/// to the exact value every [`VoluntarySampler::RESYNC`] samples, so rounding cannot drift.
#[derive(Debug, Clone)]
pub struct VoluntarySampler {
    /// Per term: amplitude, omega, phase, rotation (cos, sin) and phasor (cos, sin).
    terms: Vec<[f64; 7]>,
    dt: f64,
    k: u64,
}

impl VoluntarySampler {
    /// Samples between exact re-anchoring.
    pub const RESYNC: u64 = 1024;

    /// A sampler of `f` with grid step `dt` (s), positioned at `t = 0`.
    pub fn new(f: &VoluntaryForce, dt: f64) -> Self {
        let terms = match f {
            VoluntaryForce::None => Vec::new(),
            VoluntaryForce::Sines(ts) => ts
                .iter()
                .map(|s| {
                    let (rs, rc) = (s.omega * dt).sin_cos();
                    let (ps, pc) = s.phase.sin_cos();
                    [s.amplitude, s.omega, s.phase, rc, rs, pc, ps]
                })
                .collect(),
        };
        Self { terms, dt, k: 0 }
    }

    /// The force at the current grid point `k * dt` (N).
    #[inline]
    pub fn value(&self) -> f64 {
        self.terms.iter().map(|t| t[0] * t[6]).sum()
    }

    /// Moves to the next grid point.
    #[inline]
    pub fn advance(&mut self) {
        self.k += 1;
        if self.k.is_multiple_of(Self::RESYNC) {
            let t = self.k as f64 * self.dt;
            for term in &mut self.terms {
                let (s, c) = (term[1] * t + term[2]).sin_cos();
                term[5] = c;
                term[6] = s;
            }
        } else {
            for term in &mut self.terms {
                let (c, s) = (term[5], term[6]);
                term[5] = c * term[3] - s * term[4];
                term[6] = s * term[3] + c * term[4];
            }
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

    #[test]
    fn sampler_matches_direct_evaluation_over_long_runs() {
        let f = VoluntaryForce::Sines(vec![
            SineTerm {
                amplitude: 2.0,
                omega: 0.5,
                phase: 0.3,
            },
            SineTerm {
                amplitude: -2.0,
                omega: 2.0,
                phase: 0.0,
            },
        ]);
        let dt = 0.0005;
        let mut s = VoluntarySampler::new(&f, dt);
        let mut worst: f64 = 0.0;
        for k in 0..400_000u64 {
            worst = worst.max((s.value() - f.at(k as f64 * dt)).abs());
            s.advance();
        }
        assert!(worst < 1e-10, "worst error {worst}");
    }
}
