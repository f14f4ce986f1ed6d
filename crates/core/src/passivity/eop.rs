//! Streaming estimators of excess and shortage of passivity (\[mtdpc\], sec. V-VI).
//!
//! Both are ratios of two passivity integrals over a record:
//! - EOP of the limb's reaction admittance Sigma_3 (output passivity, eqs. 25, 31):
//!   `xi_p = int f_react . v_p / int v_p . v_p`, from an identification record in which the
//!   patient is relaxed and applies no voluntary force, so `f_react = f_p` is measured.
//! - SOP of the therapy terminal Sigma_1 (input passivity, eq. 24, its twin):
//!   `delta_th = int f_p . v_p / int v_p . v_p`, with `f_p` the force into the terminal
//!   (`-f_th_delivered` under transparency, eq. 11).
//!
//! Non-finite samples are skipped and counted.

use nalgebra::SVector;

/// Below this `int |v|^2` (m^2/s) there is no motion to estimate from.
pub const MIN_EXCITATION: f64 = 1e-12;

/// Running passivity integrals `int f . v dt` (J) and `int v . v dt` (m^2/s).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PassivityIntegrals {
    /// `int f . v dt` (J).
    pub energy: f64,
    /// `int v . v dt` (m^2/s).
    pub excitation: f64,
    /// Number of samples used.
    pub samples: u64,
    /// Number of samples skipped because they were not finite.
    pub skipped: u64,
}

impl PassivityIntegrals {
    /// Adds one sample of force `f` (N) and velocity `v` (m/s) held for `dt` (s).
    #[inline]
    pub fn push<const N: usize>(&mut self, f: &SVector<f64, N>, v: &SVector<f64, N>, dt: f64) {
        let e = f.dot(v) * dt;
        let x = v.dot(v) * dt;
        if e.is_finite() && x.is_finite() && dt.is_finite() && dt > 0.0 {
            self.energy += e;
            self.excitation += x;
            self.samples += 1;
        } else {
            self.skipped += 1;
        }
    }

    /// `int f.v / int v.v` (N s/m), or `None` without excitation.
    pub fn ratio(&self) -> Option<f64> {
        if self.excitation > MIN_EXCITATION {
            Some(self.energy / self.excitation)
        } else {
            None
        }
    }
}

/// EOP of a limb from a relaxed identification record, eq. (31).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EopEstimator {
    integrals: PassivityIntegrals,
}

impl EopEstimator {
    /// An empty estimator.
    pub fn new() -> Self {
        Self::default()
    }
    /// Adds a sample: reaction force `f_react` (N) the limb applies against the robot's
    /// motion, i.e. the measured handle force with no voluntary effort, and `v_p` (m/s).
    #[inline]
    pub fn push<const N: usize>(
        &mut self,
        f_react: &SVector<f64, N>,
        v_p: &SVector<f64, N>,
        dt: f64,
    ) {
        self.integrals.push(f_react, v_p, dt);
    }
    /// `xi_p` (N s/m), eq. (31); `None` before any motion.
    pub fn estimate(&self) -> Option<f64> {
        self.integrals.ratio()
    }
    /// The integrals behind the estimate.
    pub fn integrals(&self) -> PassivityIntegrals {
        self.integrals
    }
}

/// SOP (or EOP, if positive) of the therapy terminal, eq. (24).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SopEstimator {
    integrals: PassivityIntegrals,
}

impl SopEstimator {
    /// An empty estimator.
    pub fn new() -> Self {
        Self::default()
    }
    /// Adds a sample: `f_p` (N), the force the patient applies to the terminal (under
    /// transparency minus the delivered therapist force), and `v_p` (m/s).
    #[inline]
    pub fn push<const N: usize>(&mut self, f_p: &SVector<f64, N>, v_p: &SVector<f64, N>, dt: f64) {
        self.integrals.push(f_p, v_p, dt);
    }
    /// `delta_th` (N s/m): negative for a non-passive (assistive or delayed) terminal.
    pub fn estimate(&self) -> Option<f64> {
        self.integrals.ratio()
    }
    /// The integrals behind the estimate.
    pub fn integrals(&self) -> PassivityIntegrals {
        self.integrals
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector1;

    #[test]
    fn pure_damper_gives_its_damping_exactly() {
        let mut e = EopEstimator::new();
        for k in 0..1000 {
            let v = libm::sin(k as f64 * 0.01) + 0.3;
            e.push(&Vector1::new(8.0 * v), &Vector1::new(v), 0.001);
        }
        assert!((e.estimate().unwrap() - 8.0).abs() < 1e-12);
    }

    #[test]
    fn assistive_terminal_has_a_negative_index() {
        let mut s = SopEstimator::new();
        // f_p = -f_th = -4 v: a power-assistive therapist of gain 4 without delay.
        for k in 0..100 {
            let v = libm::cos(k as f64 * 0.1);
            s.push(&Vector1::new(-4.0 * v), &Vector1::new(v), 0.01);
        }
        assert!((s.estimate().unwrap() + 4.0).abs() < 1e-12);
    }

    #[test]
    fn no_motion_gives_no_estimate_and_nan_is_skipped() {
        let mut e = EopEstimator::new();
        assert_eq!(e.estimate(), None);
        e.push(&Vector1::new(f64::NAN), &Vector1::new(1.0), 0.01);
        assert_eq!(e.integrals().skipped, 1);
        assert_eq!(e.estimate(), None);
    }
}
