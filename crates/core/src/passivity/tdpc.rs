//! One-port time-domain passivity control (Hannaford and Ryu), as used by \[mtdpc\]'s
//! Simulation II for comparison: an energy observer on the therapy terminal's port and a
//! variable damper on the patient side, with no credit for the patient's limb. Assistive
//! energy is therefore treated as non-passive and damped out.

use nalgebra::SVector;

use super::PassivityTelemetry;
use super::observer::WindowedEnergyObserver;
use super::stabilizer::{PassivityStabilizer, StabilizerLimits};
use crate::error::{ConfigError, check_positive, check_range};

/// Validated one-port TDPC parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TdpcConfig {
    dt: f64,
    gamma_w: f64,
    limits: StabilizerLimits,
}

impl TdpcConfig {
    /// The original energy-domain TDPC (`gamma_w = 1`) at sample period `dt` (s).
    pub fn new(dt: f64) -> Result<Self, ConfigError> {
        check_positive("dt", dt)?;
        Ok(Self {
            dt,
            gamma_w: 1.0,
            limits: StabilizerLimits::default(),
        })
    }

    /// A windowed observer instead (`gamma_w = 0` is the power-domain TDPC).
    pub fn with_gamma_w(mut self, gamma_w: f64) -> Result<Self, ConfigError> {
        self.gamma_w = check_range("gamma_w", gamma_w, 0.0, 1.0)?;
        Ok(self)
    }

    /// Replaces the limits (force saturation, damping bound, input sanity limits).
    pub fn with_limits(mut self, limits: StabilizerLimits) -> Result<Self, ConfigError> {
        limits.validate()?;
        self.limits = limits;
        Ok(self)
    }

    /// Sample period (s).
    pub fn dt(&self) -> f64 {
        self.dt
    }
    /// Forgetting factor.
    pub fn gamma_w(&self) -> f64 {
        self.gamma_w
    }
    /// Limits.
    pub fn limits(&self) -> StabilizerLimits {
        self.limits
    }
}

/// One-port TDPC on an N-DOF port.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tdpc<const N: usize> {
    config: TdpcConfig,
    port: PassivityStabilizer<N>,
}

impl<const N: usize> Tdpc<N> {
    /// Builds the controller at rest.
    pub fn new(config: TdpcConfig) -> Self {
        let observer = WindowedEnergyObserver::from_validated(config.dt, config.gamma_w);
        Self {
            config,
            port: PassivityStabilizer::from_validated(0.0, observer, config.limits),
        }
    }

    /// One sample: hand velocity `v_p` (m/s) and received therapist force `f_th_hat` (N)
    /// in, force reflected to the patient (N) out.
    #[inline]
    pub fn step(&mut self, v_p: &SVector<f64, N>, f_th_hat: &SVector<f64, N>) -> SVector<f64, N> {
        self.port.step(v_p, f_th_hat)
    }

    /// Telemetry of the last step.
    #[inline]
    pub fn telemetry(&self) -> PassivityTelemetry {
        self.port.telemetry()
    }

    /// The configuration.
    pub fn config(&self) -> &TdpcConfig {
        &self.config
    }

    /// Back to rest.
    pub fn reset(&mut self) {
        self.port.reset();
    }
}

super::port_law!(Tdpc);

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector1;

    #[test]
    fn passes_resistive_forces_and_damps_assistive_ones_to_zero_power() {
        let mut c = Tdpc::<1>::new(TdpcConfig::new(0.01).unwrap());
        // Resistive: f_hat opposes v, power into the terminal positive: unchanged.
        let out = c.step(&Vector1::new(0.5), &Vector1::new(-8.0));
        assert_eq!(out[0], -8.0);
        // The stored 0.04 J is spent first by an assistive sample of power -4 W * 0.01 s.
        let out = c.step(&Vector1::new(0.5), &Vector1::new(8.0));
        assert_eq!(out[0], 8.0);
        assert!((c.telemetry().observed_energy - 0.0).abs() < 1e-15);
        // Then assistance is cancelled: alpha = 0.04 / (0.01 * 0.25) = 16, f = 8 - 8 = 0.
        let out = c.step(&Vector1::new(0.5), &Vector1::new(8.0));
        assert!(out[0].abs() < 1e-12);
        assert!((c.telemetry().alpha - 16.0).abs() < 1e-9);
        assert_eq!(c.telemetry().credit, 0.0);
    }

    #[test]
    fn power_domain_tdpc_ignores_stored_energy() {
        let mut c = Tdpc::<1>::new(TdpcConfig::new(0.01).unwrap().with_gamma_w(0.0).unwrap());
        c.step(&Vector1::new(1.0), &Vector1::new(-100.0));
        let out = c.step(&Vector1::new(1.0), &Vector1::new(3.0));
        assert!(out[0].abs() < 1e-12);
    }
}
