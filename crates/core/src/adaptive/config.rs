//! Gains and safeguards of one robot's sliding-mode adaptive controller, validated.

use nalgebra::SVector;

use crate::error::{ConfigError, check_positive, check_range};

/// Largest accepted gain of any kind (b1, b2, b3, Psi, rho, beta_tanh, B_safe).
pub const MAX_GAIN: f64 = 1.0e6;

/// Parameters of one robot's controller, as written in a configuration (SI units).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AanRobotParams<const P: usize> {
    /// Sample period (s).
    pub dt: f64,
    /// Surface gain `b1` (1/s), eq. (7).
    pub b1: f64,
    /// Surface integral gain `b2` (1/s^2), eq. (7).
    pub b2: f64,
    /// Sliding-variable damping `b3` (1/s), eq. (14); `b3 dt < 1`.
    pub b3: f64,
    /// Slope of `tanh(beta_tanh eps)`, the smooth `sgn` (s/m; \[aan\] sec. 6.1 uses 150).
    pub beta_tanh: f64,
    /// Diagonal of the adaptation gain `Psi` (>= 0; units of `delta` squared per N m s),
    /// eq. (20).
    pub psi: SVector<f64, P>,
    /// Robust-gain rate `rho` (N s/m, >= 0), eq. (22).
    pub rho: f64,
    /// Initial robust gain `gamma_0` (N, > 0).
    pub gamma0: f64,
    /// Cap of the robust gain `gamma_max` (N, >= gamma_0).
    pub gamma_max: f64,
    /// Lower box ratio (`0 < box_lo <= 1`): `delta_hat` stays in `[box_lo, box_hi] x delta_hat(0)`.
    pub box_lo: f64,
    /// Upper box ratio (`box_hi >= 1`).
    pub box_hi: f64,
    /// Projection and cap on (`true`); `false` runs the paper's laws as printed (study only).
    pub safeguards: bool,
    /// Joint damping of the fallback `tau = -B_safe qd` (N m s/rad, >= 0).
    pub b_safe: f64,
    /// Initial estimate `delta_hat(0)` of the model's parameter vector.
    pub delta_hat0: SVector<f64, P>,
}

impl<const P: usize> AanRobotParams<P> {
    /// Table 2 of \[aan\] for the master (b3 = 240/s, Psi = 42 I, rho = 1.6, gamma_0 = 0.25 N)
    /// with the project's safeguards (box [0.5, 2], gamma_max = 2 N) at 1 ms.
    pub fn paper_master(delta_hat0: SVector<f64, P>) -> Self {
        Self {
            dt: 1e-3,
            b1: 1.6,
            b2: 0.64,
            b3: 240.0,
            beta_tanh: 150.0,
            psi: SVector::repeat(42.0),
            rho: 1.6,
            gamma0: 0.25,
            gamma_max: 2.0,
            box_lo: 0.5,
            box_hi: 2.0,
            safeguards: true,
            b_safe: 0.5,
            delta_hat0,
        }
    }

    /// Table 2 of \[aan\] for the slave (b3 = 70/s, Psi = 15 I, rho = 1.2, gamma_0 = 0.12 N)
    /// with the project's safeguards (box [0.5, 2], gamma_max = 0.4 N) at 1 ms.
    pub fn paper_slave(delta_hat0: SVector<f64, P>) -> Self {
        Self {
            b3: 70.0,
            psi: SVector::repeat(15.0),
            rho: 1.2,
            gamma0: 0.12,
            gamma_max: 0.4,
            b_safe: 0.02,
            ..Self::paper_master(delta_hat0)
        }
    }
}

/// Validated [`AanRobotParams`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AanRobotConfig<const P: usize> {
    p: AanRobotParams<P>,
}

impl<const P: usize> AanRobotConfig<P> {
    /// Checks every parameter; the error names it (`b3`, `psi`, `gamma_max`, ...).
    pub fn new(p: AanRobotParams<P>) -> Result<Self, ConfigError> {
        check_range("dt", check_positive("dt", p.dt)?, 0.0, 1.0)?;
        for (name, v) in [
            ("b1", p.b1),
            ("b2", p.b2),
            ("b3", p.b3),
            ("beta_tanh", p.beta_tanh),
        ] {
            check_range(name, check_positive(name, v)?, 0.0, MAX_GAIN)?;
        }
        // the discrete sliding-variable damping factor 1 - b3 dt stays in (0, 1)
        check_range("b3", p.b3 * p.dt, 0.0, 1.0 - 1e-9).map_err(|_| ConfigError::Invalid {
            name: "b3",
            reason: "b3 dt must be below 1",
        })?;
        for i in 0..P {
            check_range("psi", p.psi[i], 0.0, MAX_GAIN)?;
            check_range("delta_hat0", p.delta_hat0[i], -MAX_GAIN, MAX_GAIN)?;
        }
        check_range("rho", p.rho, 0.0, MAX_GAIN)?;
        check_range("gamma0", check_positive("gamma0", p.gamma0)?, 0.0, MAX_GAIN)?;
        check_range("gamma_max", p.gamma_max, p.gamma0, MAX_GAIN)?;
        check_range("box_lo", check_positive("box_lo", p.box_lo)?, 0.0, 1.0)?;
        check_range("box_hi", p.box_hi, 1.0, MAX_GAIN)?;
        check_range("b_safe", p.b_safe, 0.0, MAX_GAIN)?;
        Ok(Self { p })
    }

    /// The parameters.
    pub fn params(&self) -> &AanRobotParams<P> {
        &self.p
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_bad_parameter_is_refused_by_name() {
        let ok = AanRobotParams::<3>::paper_master(SVector::repeat(1.0));
        assert!(AanRobotConfig::new(ok).is_ok());
        assert!(AanRobotConfig::new(AanRobotParams::paper_slave(ok.delta_hat0)).is_ok());
        let cases: [(AanRobotParams<3>, &str); 9] = [
            (AanRobotParams { b1: 0.0, ..ok }, "b1"),
            (AanRobotParams { b2: -1.0, ..ok }, "b2"),
            (AanRobotParams { b3: 2000.0, ..ok }, "b3"),
            (
                AanRobotParams {
                    beta_tanh: f64::NAN,
                    ..ok
                },
                "beta_tanh",
            ),
            (
                AanRobotParams {
                    psi: SVector::repeat(-1.0),
                    ..ok
                },
                "psi",
            ),
            (AanRobotParams { rho: -0.1, ..ok }, "rho"),
            (AanRobotParams { gamma0: 0.0, ..ok }, "gamma0"),
            (
                AanRobotParams {
                    gamma_max: 0.1,
                    ..ok
                },
                "gamma_max",
            ),
            (AanRobotParams { box_lo: 1.5, ..ok }, "box_lo"),
        ];
        for (p, name) in cases {
            assert_eq!(AanRobotConfig::new(p).unwrap_err().parameter(), name);
        }
        let p = AanRobotParams { box_hi: 0.9, ..ok };
        assert_eq!(AanRobotConfig::new(p).unwrap_err().parameter(), "box_hi");
    }
}
