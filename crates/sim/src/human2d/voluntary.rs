//! Voluntary force profiles of the patient in 2-D.

use nalgebra::Vector2;

/// A minimum-jerk movement from `from` to `to` starting at `start` and lasting `duration`
/// (Flash and Hogan 1985): `x(s) = from + (to - from)(10 s^3 - 15 s^4 + 6 s^5)`, `s = (t -
/// start) / duration` clamped to [0, 1].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MinimumJerk {
    /// Start point (m).
    pub from: Vector2<f64>,
    /// End point (m).
    pub to: Vector2<f64>,
    /// Start time (s).
    pub start: f64,
    /// Duration (s), positive.
    pub duration: f64,
}

impl MinimumJerk {
    /// Reference position (m) and velocity (m/s) at time `t`.
    pub fn at(&self, t: f64) -> (Vector2<f64>, Vector2<f64>) {
        let s = ((t - self.start) / self.duration).clamp(0.0, 1.0);
        let shape = s * s * s * (10.0 - 15.0 * s + 6.0 * s * s);
        let moving = (0.0..1.0).contains(&s) && t >= self.start;
        let rate = if moving {
            30.0 * s * s * (1.0 - s) * (1.0 - s) / self.duration
        } else {
            0.0
        };
        let d = self.to - self.from;
        (self.from + d * shape, d * rate)
    }
}

/// How the patient's voluntary force is generated.
#[derive(Debug, Clone, PartialEq)]
pub enum Voluntary2d {
    /// No voluntary effort (a relaxed limb).
    None,
    /// Sum of sinusoids per axis: `(amplitude (N), omega (rad/s), phase (rad))`.
    Sines {
        /// Terms of the x component.
        x: Vec<(f64, f64, f64)>,
        /// Terms of the y component.
        y: Vec<(f64, f64, f64)>,
    },
    /// Reaching: the patient's motor command pulls the hand along a minimum-jerk reference,
    /// `f = K (x_ref - x) + B (v_ref - v)` (a simple equilibrium-point controller).
    Reach {
        /// The reference movement.
        path: MinimumJerk,
        /// Command stiffness (N/m).
        stiffness: f64,
        /// Command damping (N s/m).
        damping: f64,
    },
    /// Targets switching every `period` seconds; each switch starts a minimum-jerk movement
    /// of `movement_time` from the previous target to the next (cyclic list).
    SwitchingTargets {
        /// Target positions (m), visited in order, cyclically.
        targets: Vec<Vector2<f64>>,
        /// Time between switches (s).
        period: f64,
        /// Duration of each minimum-jerk movement (s), at most `period`.
        movement_time: f64,
        /// Command stiffness (N/m).
        stiffness: f64,
        /// Command damping (N s/m).
        damping: f64,
    },
}

impl Voluntary2d {
    /// The current target (m) of a reaching profile, if any.
    pub fn target(&self, t: f64) -> Option<Vector2<f64>> {
        match self {
            Voluntary2d::Reach { path, .. } => Some(path.to),
            Voluntary2d::SwitchingTargets {
                targets, period, ..
            } if !targets.is_empty() => {
                let k = (t.max(0.0) / period).floor() as usize;
                Some(targets[k % targets.len()])
            }
            _ => None,
        }
    }

    /// The reference position and velocity at `t`, if the profile has one.
    pub fn reference(&self, t: f64) -> Option<(Vector2<f64>, Vector2<f64>)> {
        match self {
            Voluntary2d::Reach { path, .. } => Some(path.at(t)),
            Voluntary2d::SwitchingTargets {
                targets,
                period,
                movement_time,
                ..
            } if !targets.is_empty() => {
                let k = (t.max(0.0) / period).floor() as usize;
                let n = targets.len();
                let path = MinimumJerk {
                    from: targets[(k + n - 1) % n],
                    to: targets[k % n],
                    start: k as f64 * period,
                    duration: *movement_time,
                };
                Some(path.at(t))
            }
            _ => None,
        }
    }

    /// The voluntary force (N) at time `t` for a hand at `x` (m) moving at `v` (m/s).
    pub fn force(&self, t: f64, x: &Vector2<f64>, v: &Vector2<f64>) -> Vector2<f64> {
        let sines = |terms: &[(f64, f64, f64)]| -> f64 {
            terms.iter().map(|(a, w, p)| a * (w * t + p).sin()).sum()
        };
        match self {
            Voluntary2d::None => Vector2::zeros(),
            Voluntary2d::Sines { x: tx, y: ty } => Vector2::new(sines(tx), sines(ty)),
            Voluntary2d::Reach {
                stiffness, damping, ..
            }
            | Voluntary2d::SwitchingTargets {
                stiffness, damping, ..
            } => match self.reference(t) {
                Some((xr, vr)) => (xr - x) * *stiffness + (vr - v) * *damping,
                None => Vector2::zeros(),
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn minimum_jerk_starts_and_ends_at_rest_and_peaks_at_1_875_mean_speed() {
        let p = MinimumJerk {
            from: Vector2::zeros(),
            to: Vector2::new(0.1, 0.0),
            start: 1.0,
            duration: 0.5,
        };
        assert_eq!(p.at(0.5), (Vector2::zeros(), Vector2::zeros()));
        let (x_end, v_end) = p.at(1.5);
        assert!((x_end.x - 0.1).abs() < 1e-15 && v_end.x == 0.0);
        let (x_mid, v_mid) = p.at(1.25);
        assert!((x_mid.x - 0.05).abs() < 1e-15);
        // Peak speed of a minimum-jerk profile is 1.875 x the mean speed.
        assert!((v_mid.x - 1.875 * 0.1 / 0.5).abs() < 1e-12);
    }

    #[test]
    fn switching_targets_cycle_every_period() {
        let v = Voluntary2d::SwitchingTargets {
            targets: vec![Vector2::new(0.05, 0.0), Vector2::new(-0.05, 0.0)],
            period: 1.0,
            movement_time: 0.6,
            stiffness: 100.0,
            damping: 10.0,
        };
        assert_eq!(v.target(0.5), Some(Vector2::new(0.05, 0.0)));
        assert_eq!(v.target(1.5), Some(Vector2::new(-0.05, 0.0)));
        assert_eq!(v.target(2.2), Some(Vector2::new(0.05, 0.0)));
        // At the start of a period the reference is at the previous target, at rest.
        let (x, vel) = v.reference(1.0).unwrap();
        assert!((x - Vector2::new(0.05, 0.0)).norm() < 1e-12 && vel.norm() < 1e-12);
        // The force pulls toward the reference.
        let f = v.force(1.9, &Vector2::zeros(), &Vector2::zeros());
        assert!(f.x < 0.0);
    }
}
