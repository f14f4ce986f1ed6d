//! A simulated force/torque sensor at the handle: the interaction force passed through a
//! first-order low-pass (the sensor's bandwidth), plus a constant bias and white Gaussian
//! noise, sampled at the physics rate. Seeded: same seed, same readings.

use nalgebra::Vector3;

use crate::rng::Rng;

/// Sensor characteristics.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FtSensorConfig {
    /// Constant bias added to every reading (N).
    pub bias: [f64; 3],
    /// Standard deviation of the white noise per axis (N).
    pub noise_std: f64,
    /// -3 dB bandwidth (Hz); `None` for an ideal (infinitely fast) sensor.
    pub bandwidth_hz: Option<f64>,
    /// Noise seed.
    pub seed: u64,
}

impl Default for FtSensorConfig {
    /// An ideal sensor: no bias, no noise, no lag.
    fn default() -> Self {
        Self {
            bias: [0.0; 3],
            noise_std: 0.0,
            bandwidth_hz: None,
            seed: 0,
        }
    }
}

impl FtSensorConfig {
    /// An ATI-Gamma-like sensor: 0.05 N noise (its resolution is 1/40 N..1/20 N), a 0.1 N
    /// bias and a 500 Hz bandwidth (the DAQ's filtered rate at 1 kHz sampling).
    pub fn ati_gamma_like(seed: u64) -> Self {
        Self {
            bias: [0.1, -0.1, 0.05],
            noise_std: 0.05,
            bandwidth_hz: Some(500.0),
            seed,
        }
    }
}

/// The sensor's state.
#[derive(Debug, Clone)]
pub struct FtSensor {
    config: FtSensorConfig,
    filtered: Vector3<f64>,
    rng: Rng,
    started: bool,
}

impl FtSensor {
    /// A sensor at rest (its filter starts at the first sample).
    pub fn new(config: FtSensorConfig) -> Self {
        Self {
            rng: Rng::new(config.seed),
            config,
            filtered: Vector3::zeros(),
            started: false,
        }
    }

    /// One reading of the true interaction force `f` (N) after `dt` seconds.
    pub fn read(&mut self, f: &Vector3<f64>, dt: f64) -> Vector3<f64> {
        let f = if f.iter().all(|v| v.is_finite()) {
            *f
        } else {
            self.filtered
        };
        match self.config.bandwidth_hz {
            Some(bw) if self.started => {
                // Exact discretisation of the first-order lag tau = 1 / (2 pi bw).
                let a = (-2.0 * std::f64::consts::PI * bw * dt).exp();
                self.filtered = self.filtered * a + f * (1.0 - a);
            }
            _ => self.filtered = f,
        }
        self.started = true;
        let mut out = self.filtered + Vector3::from(self.config.bias);
        if self.config.noise_std > 0.0 {
            for v in out.iter_mut() {
                *v += self.config.noise_std * self.rng.normal();
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ideal_sensor_reads_the_force() {
        let mut s = FtSensor::new(FtSensorConfig::default());
        let f = Vector3::new(1.0, -2.0, 0.5);
        assert_eq!(s.read(&f, 1e-3), f);
    }

    #[test]
    fn lagged_sensor_reaches_63_percent_after_one_time_constant() {
        let cfg = FtSensorConfig {
            bandwidth_hz: Some(10.0),
            ..FtSensorConfig::default()
        };
        let mut s = FtSensor::new(cfg);
        s.read(&Vector3::zeros(), 1e-3);
        let tau = 1.0 / (2.0 * std::f64::consts::PI * 10.0);
        let steps = (tau / 1e-3).round() as usize;
        let mut r = Vector3::zeros();
        for _ in 0..steps {
            r = s.read(&Vector3::new(1.0, 0.0, 0.0), 1e-3);
        }
        assert!((r.x - 0.632).abs() < 0.02, "{}", r.x);
    }

    #[test]
    fn noisy_biased_sensor_averages_to_force_plus_bias() {
        let mut s = FtSensor::new(FtSensorConfig::ati_gamma_like(7));
        let f = Vector3::new(3.0, 0.0, -1.0);
        let mut sum = Vector3::zeros();
        let n = 20_000;
        for _ in 0..n {
            sum += s.read(&f, 1e-3);
        }
        let mean = sum / n as f64;
        let expected = f + Vector3::new(0.1, -0.1, 0.05);
        assert!((mean - expected).amax() < 5e-3, "{mean}");
    }
}
