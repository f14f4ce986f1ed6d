//! The "stiff environment" patient of \[aan\] sec. 6.1: springs between fixed anchors and
//! the handle pull it toward a centre, like a patient who cannot leave a rest posture.

use nalgebra::Vector2;

use crate::SimError;

/// A set of linear springs from anchors to the handle, plus a small damping.
#[derive(Debug, Clone, PartialEq)]
pub struct StiffEnvironment {
    springs: Vec<(Vector2<f64>, f64, f64)>,
    damping: f64,
}

impl StiffEnvironment {
    /// `n` identical springs of stiffness `k` (N/m) and rest length `rest` (m) anchored on a
    /// circle of radius `radius` (m) around `centre`; `damping` (N s/m).
    pub fn ring(
        centre: Vector2<f64>,
        n: usize,
        k: f64,
        radius: f64,
        rest: f64,
        damping: f64,
    ) -> Result<Self, SimError> {
        if n < 2 {
            return Err(SimError::scenario(
                "environment.springs",
                "at least 2 springs",
            ));
        }
        crate::error::check("environment.k", k, 0.0, 1e6)?;
        crate::error::check("environment.radius", radius, 1e-3, 10.0)?;
        crate::error::check("environment.rest", rest, 0.0, radius)?;
        crate::error::check("environment.damping", damping, 0.0, 1e4)?;
        let springs = (0..n)
            .map(|i| {
                let a = 2.0 * std::f64::consts::PI * i as f64 / n as f64;
                (centre + Vector2::new(a.cos(), a.sin()) * radius, k, rest)
            })
            .collect();
        Ok(Self { springs, damping })
    }

    /// \[aan\] sec. 6.1 / docs/reproductions.md `aan-levels`: pulls ~4.4 N toward the centre at
    /// 0.1 m from it (four zero-rest-length springs of 11 N/m: 44 N/m in total).
    pub fn seed003(centre: Vector2<f64>) -> Self {
        Self::ring(centre, 4, 11.0, 0.3, 0.0, 0.5).expect("valid preset")
    }

    /// Force (N) on the handle at `x` (m) moving at `v` (m/s).
    pub fn force(&self, x: &Vector2<f64>, v: &Vector2<f64>) -> Vector2<f64> {
        let mut f = -v * self.damping;
        for (anchor, k, rest) in &self.springs {
            let d = anchor - x;
            let len = d.norm();
            if len > 1e-12 {
                f += d * (k * (len - rest) / len);
            }
        }
        f
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pulls_4_4_newton_toward_the_centre_at_10_cm() {
        let env = StiffEnvironment::seed003(Vector2::new(0.2, 0.3));
        let f = env.force(&Vector2::new(0.3, 0.3), &Vector2::zeros());
        assert!((f.x + 4.4).abs() < 1e-9 && f.y.abs() < 1e-9, "{f}");
        assert!(env.force(&Vector2::new(0.2, 0.3), &Vector2::zeros()).norm() < 1e-12);
    }
}
