//! A therapist in 2-D: the hand's impedance on the device's handle plus an intent.
//!
//! The force on the handle is `f = f_intent(x, v) - B_h v - K_h (x - x_rest)`; intents
//! (\[mtdpc\] eqs. 6-8 as a human would deliver them):
//! - assist (power-assistive): `f_intent = D v`, pushing along the motion it feels;
//! - resist: `f_intent = -D v`;
//! - guide to a target: `f_intent = K (x_target - x) - B v`.

use nalgebra::{Matrix2, Vector2};

use super::check_spd;
use crate::SimError;

/// What the therapist is trying to do.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Intent {
    /// Hold the handle passively.
    None,
    /// Push along the felt velocity with gain `D` (N s/m, >= 0).
    Assist(f64),
    /// Push against the felt velocity with gain `D` (N s/m, >= 0).
    Resist(f64),
    /// Pull the handle to `target` (m) with stiffness (N/m) and damping (N s/m).
    Guide {
        /// Target position (m).
        target: Vector2<f64>,
        /// Stiffness (N/m).
        stiffness: f64,
        /// Damping (N s/m).
        damping: f64,
    },
}

impl Intent {
    fn validate(&self) -> Result<(), SimError> {
        match *self {
            Intent::None => Ok(()),
            Intent::Assist(d) | Intent::Resist(d) => {
                crate::error::check("therapist.gain", d, 0.0, 1e5).map(|_| ())
            }
            Intent::Guide {
                target,
                stiffness,
                damping,
            } => {
                crate::error::check("therapist.target.x", target.x, -10.0, 10.0)?;
                crate::error::check("therapist.target.y", target.y, -10.0, 10.0)?;
                crate::error::check("therapist.stiffness", stiffness, 0.0, 1e6)?;
                crate::error::check("therapist.damping", damping, 0.0, 1e5)?;
                Ok(())
            }
        }
    }
}

/// The therapist model.
#[derive(Debug, Clone, PartialEq)]
pub struct Therapist2d {
    damping: Matrix2<f64>,
    stiffness: Matrix2<f64>,
    rest: Vector2<f64>,
    intent: Intent,
}

impl Therapist2d {
    /// Hand impedance `damping` (N s/m) and `stiffness` (N/m) about `rest` (m), and an intent.
    pub fn new(
        damping: Matrix2<f64>,
        stiffness: Matrix2<f64>,
        rest: Vector2<f64>,
        intent: Intent,
    ) -> Result<Self, SimError> {
        check_spd("therapist.hand_damping", &damping, true)?;
        check_spd("therapist.hand_stiffness", &stiffness, true)?;
        intent.validate()?;
        Ok(Self {
            damping,
            stiffness,
            rest,
            intent,
        })
    }

    /// A relaxed therapist hand (2 N s/m, no stiffness) with an intent.
    pub fn relaxed(intent: Intent) -> Result<Self, SimError> {
        Self::new(
            Matrix2::identity() * 2.0,
            Matrix2::zeros(),
            Vector2::zeros(),
            intent,
        )
    }

    /// Changes the intent (a new therapy phase).
    pub fn set_intent(&mut self, intent: Intent) -> Result<(), SimError> {
        intent.validate()?;
        self.intent = intent;
        Ok(())
    }

    /// The current intent.
    pub fn intent(&self) -> Intent {
        self.intent
    }

    /// Force (N) on the handle at `x` (m) moving at `v` (m/s).
    pub fn force(&self, x: &Vector2<f64>, v: &Vector2<f64>) -> Vector2<f64> {
        let intent = match self.intent {
            Intent::None => Vector2::zeros(),
            Intent::Assist(d) => v * d,
            Intent::Resist(d) => -v * d,
            Intent::Guide {
                target,
                stiffness,
                damping,
            } => (target - x) * stiffness - v * damping,
        };
        intent - self.damping * v - self.stiffness * (x - self.rest)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn assisting_delivers_power_and_resisting_absorbs_it() {
        let v = Vector2::new(0.1, -0.2);
        let x = Vector2::zeros();
        let a = Therapist2d::relaxed(Intent::Assist(20.0)).unwrap();
        let r = Therapist2d::relaxed(Intent::Resist(20.0)).unwrap();
        assert!(a.force(&x, &v).dot(&v) > 0.0);
        assert!(r.force(&x, &v).dot(&v) < 0.0);
        let g = Therapist2d::relaxed(Intent::Guide {
            target: Vector2::new(0.1, 0.0),
            stiffness: 100.0,
            damping: 0.0,
        })
        .unwrap();
        assert!(g.force(&x, &Vector2::zeros()).x > 0.0);
        assert_eq!(
            Therapist2d::relaxed(Intent::Assist(-1.0))
                .unwrap_err()
                .key()
                .as_deref(),
            Some("therapist.gain")
        );
    }
}
