//! Augmented projection-based reflection, \[projection\] eqs. (16) (resistive) and (17)
//! (assistive): where the projection cancels the therapist's force because the delay turned
//! it into the opposite therapy, a local, delay-free virtual therapist of gain
//! `beta in [0, 1]` substitutes `+beta f_v` (resistive) or `-beta f_v` (assistive).
//!
//! `sign(0)` is read so that the virtual therapist does not act while no therapist force
//! arrives (a zero or an orthogonal `f_th_hat` gives a zero ratio): it acts only when the
//! received force has the *wrong* sign for the therapy.

use nalgebra::SVector;

use super::projection::reflect_into;
use super::{ReflectionTelemetry, Therapy};
use crate::error::{ConfigError, check_positive, check_range};

/// Validated parameters of eqs. (16)/(17).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AugmentedConfig {
    therapy: Therapy,
    epsilon: f64,
    beta: f64,
}

impl AugmentedConfig {
    /// `epsilon` (N^2, > 0) the denominator floor; `beta` in `[0, 1]` the virtual
    /// therapist's gain (`beta = 0` is the plain projection).
    pub fn new(therapy: Therapy, epsilon: f64, beta: f64) -> Result<Self, ConfigError> {
        check_positive("epsilon", epsilon)?;
        check_range("beta", beta, 0.0, 1.0)?;
        Ok(Self {
            therapy,
            epsilon,
            beta,
        })
    }
    /// Therapy type.
    pub fn therapy(&self) -> Therapy {
        self.therapy
    }
    /// Denominator floor (N^2).
    pub fn epsilon(&self) -> f64 {
        self.epsilon
    }
    /// Virtual-therapist gain.
    pub fn beta(&self) -> f64 {
        self.beta
    }
}

/// Augmented projection-based reflection on an N-DOF port.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AugmentedReflector<const N: usize> {
    config: AugmentedConfig,
    telemetry: ReflectionTelemetry,
}

impl<const N: usize> AugmentedReflector<N> {
    /// Builds the law.
    pub fn new(config: AugmentedConfig) -> Self {
        Self {
            config,
            telemetry: ReflectionTelemetry::default(),
        }
    }

    /// One sample: received therapist force `f_th_hat` (N) and `f_v = H_s v_p` (N) in,
    /// reflected force `f_r` (N) out. Non-finite input: `f_r = 0` and a fault flag.
    #[inline]
    pub fn step(&mut self, f_th_hat: &SVector<f64, N>, f_v: &SVector<f64, N>) -> SVector<f64, N> {
        let c = &self.config;
        reflect_into(
            c.therapy,
            c.epsilon,
            c.beta,
            f_th_hat,
            f_v,
            &mut self.telemetry,
        )
    }

    /// Telemetry of the last step.
    pub fn telemetry(&self) -> ReflectionTelemetry {
        self.telemetry
    }

    /// The configuration.
    pub fn config(&self) -> &AugmentedConfig {
        &self.config
    }
}

super::reflection_law!(AugmentedReflector);

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::{max_abs, norm};
    use nalgebra::{Vector1, Vector3};
    use proptest::prelude::*;

    fn law(t: Therapy, beta: f64) -> AugmentedReflector<3> {
        AugmentedReflector::new(AugmentedConfig::new(t, 1e-6, beta).unwrap())
    }

    #[test]
    fn assistive_augmentation_replaces_a_cancelled_resistive_force_with_minus_beta_f_v() {
        let mut r = AugmentedReflector::<1>::new(
            AugmentedConfig::new(Therapy::Assistive, 1e-6, 0.6).unwrap(),
        );
        let f_v = Vector1::new(10.0);
        // Assistive therapist force passes as in eq. (14); no augmentation.
        assert_eq!(r.step(&Vector1::new(-4.0), &f_v), Vector1::new(-4.0));
        assert!(!r.telemetry().augmented);
        // Task-inverted (resistive) force: cancelled, replaced by -beta f_v (eq. 17).
        assert_eq!(r.step(&Vector1::new(3.0), &f_v), Vector1::new(-6.0));
        assert!(r.telemetry().augmented);
        assert_eq!(r.telemetry().coefficient, -0.6);
    }

    #[test]
    fn resistive_augmentation_replaces_a_cancelled_assistive_force_with_beta_f_v() {
        let mut r = law(Therapy::Resistive, 0.5);
        let f_v = Vector3::new(0.0, 4.0, 0.0);
        assert_eq!(r.step(&Vector3::new(0.0, -1.0, 0.0), &f_v), f_v * 0.5);
        assert!(r.telemetry().augmented);
        assert_eq!(r.step(&Vector3::new(0.0, 1.0, 0.0), &f_v), f_v * 0.25);
        assert!(!r.telemetry().augmented);
    }

    #[test]
    fn the_virtual_therapist_is_silent_while_no_therapist_force_arrives() {
        for t in [Therapy::Resistive, Therapy::Assistive] {
            let mut r = law(t, 1.0);
            let f_v = Vector3::new(1.0, -2.0, 3.0);
            assert_eq!(r.step(&Vector3::zeros(), &f_v), Vector3::zeros());
            assert!(!r.telemetry().augmented);
            // An orthogonal force has no component to reflect either.
            assert_eq!(r.step(&Vector3::new(2.0, 1.0, 0.0), &f_v), Vector3::zeros());
            assert!(!r.telemetry().augmented);
        }
    }

    #[test]
    fn beta_is_validated_by_name() {
        assert_eq!(
            AugmentedConfig::new(Therapy::Assistive, 1e-6, 1.5)
                .unwrap_err()
                .parameter(),
            "beta"
        );
        assert!(AugmentedConfig::new(Therapy::Assistive, 1e-6, -0.1).is_err());
        assert!(AugmentedConfig::new(Therapy::Assistive, 1e-6, 1.0).is_ok());
    }

    fn component() -> impl Strategy<Value = f64> {
        prop_oneof![-1e3..1e3f64, prop::num::f64::NORMAL, Just(0.0)]
    }

    fn vec3() -> impl Strategy<Value = Vector3<f64>> {
        (component(), component(), component()).prop_map(|(a, b, c)| Vector3::new(a, b, c))
    }

    fn norm_ratio(a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
        let s = max_abs(a).max(max_abs(b));
        if s == 0.0 {
            return 0.0;
        }
        let nb = norm(&(b / s));
        if nb == 0.0 { 0.0 } else { norm(&(a / s)) / nb }
    }

    proptest! {
        #[test]
        fn augmented_laws_keep_their_sign_and_the_one_plus_beta_bound(
            f_th in vec3(), f_v in vec3(), eps in 1e-12..10.0f64, beta in 0.0..=1.0f64
        ) {
            for t in [Therapy::Resistive, Therapy::Assistive] {
                let mut r = AugmentedReflector::<3>::new(AugmentedConfig::new(t, eps, beta).unwrap());
                let f_r = r.step(&f_th, &f_v);
                prop_assert!(f_r.iter().all(|x| x.is_finite()));
                match t {
                    Therapy::Resistive => prop_assert!(f_r.dot(&f_v) >= 0.0),
                    Therapy::Assistive => prop_assert!(f_r.dot(&f_v) <= 0.0),
                }
                let k = norm_ratio(&f_r, &f_v);
                // The seed's bound (1 + beta) |f_v|, and the sharper |f_r| <= |f_v|.
                prop_assert!(k <= (1.0 + beta) * (1.0 + 1e-15));
                prop_assert!(k <= 1.0 + 1e-15);
                if f_th == Vector3::zeros() {
                    prop_assert!(!r.telemetry().augmented);
                    prop_assert_eq!(f_r, Vector3::zeros());
                }
            }
        }
    }
}
