//! Additive tremor force in the 3-6 Hz band of post-stroke and parkinsonian tremor (\[aan\]
//! sec. 2.4 and 6.2; \[lar\] sec. V.C uses ~3 Hz).

use nalgebra::Vector2;

use crate::SimError;

/// A tremor: a sum of sinusoidal force components, each with its own frequency (3-6 Hz),
/// amplitude (N) and direction.
#[derive(Debug, Clone, PartialEq)]
pub struct Tremor2d {
    components: Vec<(f64, f64, Vector2<f64>, f64)>,
}

impl Tremor2d {
    /// No tremor.
    pub fn none() -> Self {
        Self {
            components: Vec::new(),
        }
    }

    /// One component: `amplitude` (N) at `frequency_hz` (3-6 Hz) along `angle` (rad from +x)
    /// with `phase` (rad).
    pub fn single(
        amplitude: f64,
        frequency_hz: f64,
        angle: f64,
        phase: f64,
    ) -> Result<Self, SimError> {
        Self::none().with(amplitude, frequency_hz, angle, phase)
    }

    /// Adds a component (same arguments as [`Tremor2d::single`]).
    pub fn with(
        mut self,
        amplitude: f64,
        frequency_hz: f64,
        angle: f64,
        phase: f64,
    ) -> Result<Self, SimError> {
        crate::error::check("tremor.frequency", frequency_hz, 3.0, 6.0)?;
        crate::error::check("tremor.amplitude", amplitude, 0.0, 50.0)?;
        crate::error::check("tremor.angle", angle, -10.0, 10.0)?;
        crate::error::check("tremor.phase", phase, -100.0, 100.0)?;
        let (s, c) = angle.sin_cos();
        self.components
            .push((amplitude, frequency_hz, Vector2::new(c, s), phase));
        Ok(self)
    }

    /// The tremor force (N) at time `t` (s).
    pub fn force(&self, t: f64) -> Vector2<f64> {
        self.components
            .iter()
            .map(|(a, f, d, p)| d * (a * (2.0 * std::f64::consts::PI * f * t + p).sin()))
            .sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tremor_outside_3_to_6_hz_is_refused_by_key() {
        let e = Tremor2d::single(1.0, 8.0, 0.0, 0.0).unwrap_err();
        assert_eq!(e.key().as_deref(), Some("tremor.frequency"));
    }

    #[test]
    fn tremor_has_its_period_and_amplitude() {
        let t = Tremor2d::single(2.0, 4.0, std::f64::consts::FRAC_PI_2, 0.0).unwrap();
        let f = t.force(1.0 / 16.0); // quarter period
        assert!(f.x.abs() < 1e-12 && (f.y - 2.0).abs() < 1e-12);
        assert!((t.force(0.25) - t.force(0.0)).norm() < 1e-12);
    }
}
