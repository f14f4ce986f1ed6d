//! The patient's voluntary force `f_p*(t)` (N), eq. (2) of \[mtdpc\].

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
    /// The profile of \[mtdpc\] Table I: `f_p*(t) = 2 (sin 0.5t + sin t - sin 1.5t - sin 2t)`
    /// (N, t in s), the simulated patient of the shipped scenarios and devices.
    pub fn table_one() -> Self {
        let sine = |amplitude, omega| SineTerm {
            amplitude,
            omega,
            phase: 0.0,
        };
        VoluntaryForce::Sines(vec![
            sine(2.0, 0.5),
            sine(2.0, 1.0),
            sine(-2.0, 1.5),
            sine(-2.0, 2.0),
        ])
    }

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

/// One sinusoid of a [`VoluntarySampler`]: its phasor and rotations.
#[derive(Debug, Clone, Copy)]
struct Phasor {
    amplitude: f64,
    omega: f64,
    phase: f64,
    /// cos and sin of `omega t + phase` at the current step's start.
    cos: f64,
    sin: f64,
    /// cos and sin of `omega h / 2`.
    half: (f64, f64),
    /// cos and sin of `omega h`.
    full: (f64, f64),
}

/// Samples a [`VoluntaryForce`] over fixed steps `h` without calling `sin` per sample:
/// each sinusoid is a phasor rotated by `omega h` per step and re-anchored to the exact value
/// every [`VoluntarySampler::RESYNC`] steps, so rounding cannot drift. Each step yields the
/// force at its start, middle and end (what RK4 needs).
#[derive(Debug, Clone)]
pub struct VoluntarySampler {
    terms: Vec<Phasor>,
    h: f64,
    k: u64,
}

impl VoluntarySampler {
    /// Steps between exact re-anchoring.
    pub const RESYNC: u64 = 1024;

    /// A sampler of `f` with step `h` (s), positioned at `t = 0`.
    pub fn new(f: &VoluntaryForce, h: f64) -> Self {
        let terms: &[SineTerm] = match f {
            VoluntaryForce::None => &[],
            VoluntaryForce::Sines(ts) => ts,
        };
        let cs = |x: f64| (x.cos(), x.sin());
        Self {
            terms: terms
                .iter()
                .map(|t| Phasor {
                    amplitude: t.amplitude,
                    omega: t.omega,
                    phase: t.phase,
                    cos: t.phase.cos(),
                    sin: t.phase.sin(),
                    half: cs(0.5 * t.omega * h),
                    full: cs(t.omega * h),
                })
                .collect(),
            h,
            k: 0,
        }
    }

    /// The force at the current step's start (N).
    #[inline]
    pub fn start(&self) -> f64 {
        self.terms.iter().map(|p| p.amplitude * p.sin).sum()
    }

    /// The force at the current step's start, middle and end (N), then moves to the next
    /// step.
    #[inline]
    pub fn step(&mut self) -> (f64, f64, f64) {
        let (mut f0, mut fm, mut f1) = (0.0, 0.0, 0.0);
        for p in &mut self.terms {
            let (c, s) = (p.cos, p.sin);
            f0 += p.amplitude * s;
            fm += p.amplitude * (s * p.half.0 + c * p.half.1);
            let (nc, ns) = (c * p.full.0 - s * p.full.1, s * p.full.0 + c * p.full.1);
            f1 += p.amplitude * ns;
            p.cos = nc;
            p.sin = ns;
        }
        self.k += 1;
        if self.k.is_multiple_of(Self::RESYNC) {
            let t = self.k as f64 * self.h;
            for p in &mut self.terms {
                (p.sin, p.cos) = (p.omega * t + p.phase).sin_cos();
            }
        }
        (f0, fm, f1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_one_profile() {
        let listed = VoluntaryForce::Sines(vec![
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
        let f = VoluntaryForce::table_one();
        assert_eq!(f, listed);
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
        let h = 0.001;
        let mut s = VoluntarySampler::new(&f, h);
        let mut worst: f64 = 0.0;
        for k in 0..200_000u64 {
            let t = k as f64 * h;
            worst = worst.max((s.start() - f.at(t)).abs());
            let (f0, fm, f1) = s.step();
            worst = worst.max((f0 - f.at(t)).abs());
            worst = worst.max((fm - f.at(t + 0.5 * h)).abs());
            worst = worst.max((f1 - f.at(t + h)).abs());
        }
        assert!(worst < 1e-10, "worst error {worst}");
    }
}
