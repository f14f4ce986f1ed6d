//! Windowed energy observer of the passivity controllers, eq. (40) of \[mtdpc\].
//!
//! `LOP_obs(n) = G_w * LOP_obs(n-1) + [P_L(n) + G_w * alpha(n-1) |v(n-1)|^2] * dT`
//! (the bracket as docs/references.md reads the garbled conversion). `G_w = 1` is the energy-domain
//! observer of eq. (37); `G_w = 0` keeps only the current power packet (power domain).

use crate::error::{ConfigError, check_positive, check_range};

/// Energy observer with forgetting factor `gamma_w` in [0, 1].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WindowedEnergyObserver {
    gamma_w: f64,
    dt: f64,
    /// LOP_obs(n-1) in J.
    lop: f64,
    /// Dissipated power of the previous sample, alpha(n-1) |v(n-1)|^2, in W.
    last_dissipation: f64,
}

impl WindowedEnergyObserver {
    /// A new observer at rest. `dt` is the sample period (s), `gamma_w` the forgetting factor.
    pub fn new(dt: f64, gamma_w: f64) -> Result<Self, ConfigError> {
        check_positive("dt", dt)?;
        check_range("gamma_w", gamma_w, 0.0, 1.0)?;
        Ok(Self {
            gamma_w,
            dt,
            lop: 0.0,
            last_dissipation: 0.0,
        })
    }

    /// An observer from parameters already validated elsewhere (crate-internal).
    pub(crate) const fn from_validated(dt: f64, gamma_w: f64) -> Self {
        Self {
            gamma_w,
            dt,
            lop: 0.0,
            last_dissipation: 0.0,
        }
    }

    /// Advances the observer by one sample with the port power `p_l` (W) of eq. (41) and
    /// returns LOP_obs(n) (J), eq. (40).
    #[inline]
    pub fn observe(&mut self, p_l: f64) -> f64 {
        let g = self.gamma_w;
        // eq. (40), [mtdpc]
        self.lop = g * self.lop + (p_l + g * self.last_dissipation) * self.dt;
        self.lop
    }

    /// Records the power actually dissipated by the damper this sample (W); it enters the
    /// next observation as the `alpha(n-1) |v(n-1)|^2` term of eq. (40).
    #[inline]
    pub fn record_dissipation(&mut self, power: f64) {
        self.last_dissipation = power;
    }

    /// LOP_obs of the last observation (J).
    pub fn observed(&self) -> f64 {
        self.lop
    }

    /// The forgetting factor.
    pub fn gamma_w(&self) -> f64 {
        self.gamma_w
    }

    /// The sample period (s).
    pub const fn dt(&self) -> f64 {
        self.dt
    }

    /// Back to rest (zero stored energy).
    pub fn reset(&mut self) {
        self.lop = 0.0;
        self.last_dissipation = 0.0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gamma_one_is_the_energy_domain_sum_of_eq_37() {
        let mut o = WindowedEnergyObserver::new(0.01, 1.0).unwrap();
        let powers = [1.0, -2.0, 0.5, 3.0];
        let mut sum = 0.0;
        for &p in &powers {
            sum += p * 0.01;
            assert!((o.observe(p) - sum).abs() < 1e-15);
        }
        // With a dissipation recorded, eq. (37) adds alpha(n-1)|v(n-1)|^2 dT.
        o.record_dissipation(4.0);
        assert!((o.observe(0.0) - (sum + 0.04)).abs() < 1e-15);
    }

    #[test]
    fn gamma_zero_keeps_only_the_current_power_packet() {
        let mut o = WindowedEnergyObserver::new(0.01, 0.0).unwrap();
        o.observe(5.0);
        o.record_dissipation(7.0);
        assert_eq!(o.observe(-2.0), -2.0 * 0.01);
    }

    #[test]
    fn intermediate_gamma_forgets_geometrically() {
        // Hand-computed: G = 0.5, dT = 0.1; P = 1, 1, 0 and dissipation 2 after the 2nd.
        let mut o = WindowedEnergyObserver::new(0.1, 0.5).unwrap();
        assert!((o.observe(1.0) - 0.1).abs() < 1e-15);
        assert!((o.observe(1.0) - (0.05 + 0.1)).abs() < 1e-15);
        o.record_dissipation(2.0);
        // 0.5 * 0.15 + (0 + 0.5 * 2) * 0.1 = 0.075 + 0.1
        assert!((o.observe(0.0) - 0.175).abs() < 1e-15);
    }

    #[test]
    fn refuses_gamma_outside_unit_interval_naming_it() {
        let e = WindowedEnergyObserver::new(0.01, 1.5).unwrap_err();
        assert_eq!(e.parameter(), "gamma_w");
        let e = WindowedEnergyObserver::new(0.0, 0.5).unwrap_err();
        assert_eq!(e.parameter(), "dt");
        let e = WindowedEnergyObserver::new(0.01, f64::NAN).unwrap_err();
        assert_eq!(e, ConfigError::NonFinite("gamma_w"));
    }
}
