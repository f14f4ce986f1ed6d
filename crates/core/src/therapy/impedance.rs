//! A mechanical impedance `Z(s) = M s^2 + B s + K` (\[mirror\] sec. II): mass `M` (kg),
//! damping `B` (N s/m) and stiffness `K` (N/m), the same on every DOF. The robots' local
//! surfaces, the couplings and the limbs of the trilateral mirror-therapy system are all
//! written as such triples.

use crate::error::{ConfigError, check_positive};

/// A validated impedance triple; \[mirror\] eq. (16) requires every entry `> 0`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Impedance {
    /// Mass `M` (kg).
    pub m: f64,
    /// Damping `B` (N s/m).
    pub b: f64,
    /// Stiffness `K` (N/m).
    pub k: f64,
}

impl Impedance {
    /// `(M, B, K)`, each finite and `> 0` (\[mirror\] eq. 16); the error names `name.m`,
    /// `name.b` or `name.k` through `names`.
    pub fn new(m: f64, b: f64, k: f64, names: [&'static str; 3]) -> Result<Self, ConfigError> {
        Ok(Self {
            m: check_positive(names[0], m)?,
            b: check_positive(names[1], b)?,
            k: check_positive(names[2], k)?,
        })
    }

    /// `(M, B, K)` with the generic parameter names `m`, `b`, `k`.
    pub fn mbk(m: f64, b: f64, k: f64) -> Result<Self, ConfigError> {
        Self::new(m, b, k, ["m", "b", "k"])
    }

    /// `Z(s)` as coefficients in descending powers of `s`: `[M, B, K]`.
    pub fn coefficients(&self) -> [f64; 3] {
        [self.m, self.b, self.k]
    }

    /// Entry-wise sum (impedances in parallel on one handle add).
    pub fn plus(&self, other: &Impedance) -> Impedance {
        Impedance {
            m: self.m + other.m,
            b: self.b + other.b,
            k: self.k + other.k,
        }
    }
}
