//! The mirror of \[mirror\] eq. (1): `x_des,PIL(t) = beta x_PFL(t)`, `beta = diag(beta_1 ..
//! beta_n)` with every `beta_i` in {-1, +1}, and the therapist's command as the functional
//! limb receives it, `x*_T(t) = beta x_T(t - tau2)` (text after eq. 4). The impaired limb thus
//! receives `beta beta x_T = x_T`: the therapist's direction.
//!
//! Conventions of the trilateral family (\[mirror\] sec. II): positions are those of each
//! handle relative to the centre of its own workspace, in the body frame of its user (x
//! lateral, y anterior); two arms mirror each other across the sagittal plane, so
//! `beta = diag(-1, +1)` in that frame. Velocities and accelerations map like positions.

use nalgebra::SVector;

use crate::error::ConfigError;

const NAMES: [&str; 8] = [
    "beta[0]", "beta[1]", "beta[2]", "beta[3]", "beta[4]", "beta[5]", "beta[6]", "beta[7]",
];

/// A validated mirroring matrix `beta` (diagonal, entries +-1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MirrorMap<const N: usize> {
    beta: SVector<f64, N>,
}

impl<const N: usize> MirrorMap<N> {
    /// `beta = diag(beta)`; every entry must be exactly -1 or +1, else
    /// `ConfigError::OutOfRange` naming `beta[i]`.
    pub fn new(beta: [f64; N]) -> Result<Self, ConfigError> {
        for (i, &b) in beta.iter().enumerate() {
            let name = NAMES.get(i).copied().unwrap_or("beta");
            if !b.is_finite() {
                return Err(ConfigError::NonFinite(name));
            }
            if b != 1.0 && b != -1.0 {
                return Err(ConfigError::OutOfRange {
                    name,
                    value: b,
                    min: -1.0,
                    max: 1.0,
                });
            }
        }
        Ok(Self {
            beta: SVector::from_column_slice(&beta),
        })
    }

    /// No mirroring, `beta = I`.
    pub fn identity() -> Self {
        Self {
            beta: SVector::repeat(1.0),
        }
    }

    /// The diagonal of `beta`.
    pub fn beta(&self) -> SVector<f64, N> {
        self.beta
    }

    /// `beta y` for any vector (position, velocity, acceleration); `beta` is its own inverse.
    #[inline]
    pub fn apply(&self, y: &SVector<f64, N>) -> SVector<f64, N> {
        self.beta.component_mul(y)
    }

    /// \[mirror\] eq. (1): the impaired limb's desired position `x_des,PIL = beta x_PFL` (m).
    #[inline]
    pub fn desired(&self, x_pfl: &SVector<f64, N>) -> SVector<f64, N> {
        self.apply(x_pfl)
    }

    /// The therapist's command at the functional limb, `x*_T = beta x_T(t - tau2)` (m; also
    /// for the velocity and the acceleration).
    #[inline]
    pub fn command(&self, x_t_received: &SVector<f64, N>) -> SVector<f64, N> {
        self.apply(x_t_received)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector2;

    #[test]
    fn entries_other_than_plus_minus_one_are_refused_by_index() {
        assert!(MirrorMap::<2>::new([-1.0, 1.0]).is_ok());
        let e = MirrorMap::<2>::new([-1.0, 0.5]).unwrap_err();
        assert_eq!(e.parameter(), "beta[1]");
        let e = MirrorMap::<3>::new([0.0, 1.0, 1.0]).unwrap_err();
        assert_eq!(e.parameter(), "beta[0]");
        assert_eq!(
            MirrorMap::<2>::new([1.0, f64::NAN]).unwrap_err(),
            ConfigError::NonFinite("beta[1]")
        );
        assert!(MirrorMap::<2>::new([-2.0, 1.0]).is_err());
    }

    #[test]
    fn a_pure_lateral_translation_is_reflected_and_the_double_mirror_is_the_identity() {
        // Sign test by a pure translation: the functional hand moves right (+x lateral) by
        // 2 cm and forward by 1 cm; the impaired hand's target moves left by 2 cm, forward 1 cm.
        let m = MirrorMap::<2>::new([-1.0, 1.0]).unwrap();
        let x_pfl = Vector2::new(0.02, 0.01);
        assert_eq!(m.desired(&x_pfl), Vector2::new(-0.02, 0.01));
        // The therapist's command reaches the PFL mirrored and the PIL un-mirrored.
        let x_t = Vector2::new(0.03, -0.04);
        let x_star = m.command(&x_t);
        assert_eq!(x_star, Vector2::new(-0.03, -0.04));
        assert_eq!(m.desired(&x_star), x_t);
        // A wrong map (beta = I) would leave the lateral axis unreflected: the test sees it.
        assert_ne!(
            MirrorMap::<2>::identity().desired(&x_pfl),
            m.desired(&x_pfl)
        );
    }
}
