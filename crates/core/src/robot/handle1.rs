//! The 1-DOF rotary handle of \[lar\]'s screwdriver task (`robots/handle1.urdf`).
//!
//! Kinematics: the handle at lever `l` moves along y: `p = l sin(theta)`, `J = l cos(theta)`
//! (\[lar\] eq. 47; eq. 48 for the patient side), singular at `theta = +-pi/2`.
//! Dynamics: `I theta_dd + F(theta_d) = tau + J f`, no Coriolis term, no gravity (vertical
//! axis). Parameter vector `delta` (P = 3): `[I (kg m^2), b (N m s/rad), fc (N m)]`.

use nalgebra::{Matrix1, SMatrix, SVector, Vector1, Vector3};

use super::{DEFAULT_MIN_DEXTERITY, RobotModel, check_friction, joint_friction, smooth_sign};
use crate::error::{ConfigError, check_positive, check_range};

/// Physical parameters of the rotary handle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Handle1Params {
    /// Lever from the axis to the handle's centre (m).
    pub lever: f64,
    /// Inertia about the axis, rotor included (kg m^2).
    pub inertia: f64,
    /// Viscous friction (N m s/rad).
    pub damping: f64,
    /// Coulomb friction (N m).
    pub coulomb: f64,
    /// Smoothing velocity of the Coulomb friction (rad/s).
    pub v_coulomb: f64,
    /// Minimum dexterity `|cos theta|` of the Cartesian transforms.
    pub min_dexterity: f64,
}

impl Handle1Params {
    /// The shipped handle: \[lar\] Table I (M_m = 0.052 kg m^2, l_m = 0.267 m).
    pub fn screwdriver_handle() -> Self {
        Self {
            lever: 0.267,
            inertia: 0.052,
            damping: 0.01,
            coulomb: 0.0,
            v_coulomb: 0.01,
            min_dexterity: DEFAULT_MIN_DEXTERITY,
        }
    }
}

/// The 1-DOF model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Handle1 {
    p: Handle1Params,
}

impl Handle1 {
    /// Validates the parameters.
    pub fn new(p: Handle1Params) -> Result<Self, ConfigError> {
        check_range("lever", p.lever, 1e-3, 10.0)?;
        check_positive("inertia", p.inertia)?;
        check_friction(&[p.damping], &[p.coulomb], p.v_coulomb)?;
        check_range("min_dexterity", p.min_dexterity, 0.0, 1.0)?;
        Ok(Self { p })
    }
    /// The physical parameters.
    pub fn params(&self) -> &Handle1Params {
        &self.p
    }
}

impl RobotModel<1, 3> for Handle1 {
    fn fk(&self, q: &Vector1<f64>) -> Vector1<f64> {
        Vector1::new(self.p.lever * libm::sin(q[0]))
    }
    fn jacobian(&self, q: &Vector1<f64>) -> Matrix1<f64> {
        // eq. (47), [lar]
        Matrix1::new(self.p.lever * libm::cos(q[0]))
    }
    fn jacobian_dot(&self, q: &Vector1<f64>, qd: &Vector1<f64>) -> Matrix1<f64> {
        Matrix1::new(-self.p.lever * libm::sin(q[0]) * qd[0])
    }
    fn mass_matrix(&self, _q: &Vector1<f64>) -> Matrix1<f64> {
        Matrix1::new(self.p.inertia)
    }
    fn coriolis(&self, _q: &Vector1<f64>, _qd: &Vector1<f64>) -> Matrix1<f64> {
        Matrix1::zeros()
    }
    fn gravity(&self, _q: &Vector1<f64>) -> Vector1<f64> {
        Vector1::zeros()
    }
    fn potential_energy(&self, _q: &Vector1<f64>) -> f64 {
        0.0
    }
    fn friction(&self, qd: &Vector1<f64>) -> Vector1<f64> {
        joint_friction(&[self.p.damping], &[self.p.coulomb], self.p.v_coulomb, qd)
    }
    fn regressor(
        &self,
        _q: &Vector1<f64>,
        qd: &Vector1<f64>,
        a: &Vector1<f64>,
        _v: &Vector1<f64>,
    ) -> SMatrix<f64, 1, 3> {
        SMatrix::<f64, 1, 3>::new(a[0], qd[0], smooth_sign(qd[0], self.p.v_coulomb))
    }
    fn parameters(&self) -> SVector<f64, 3> {
        Vector3::new(self.p.inertia, self.p.damping, self.p.coulomb)
    }
    fn reach(&self) -> f64 {
        self.p.lever
    }
    fn min_dexterity(&self) -> f64 {
        self.p.min_dexterity
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::{KinematicError, cartesian_dynamics, testkit};
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn model_is_consistent_for_random_states(
            q in -1.5..1.5f64, qd in -5.0..5.0f64, a in -20.0..20.0f64, v in -5.0..5.0f64,
        ) {
            let mut p = Handle1Params::screwdriver_handle();
            p.coulomb = 0.03;
            let m = Handle1::new(p).unwrap();
            testkit::check_all(&m, &Vector1::new(q), &Vector1::new(qd), &Vector1::new(a), &Vector1::new(v));
        }
    }

    #[test]
    fn cartesian_mass_is_inertia_over_lever_squared_at_home() {
        let m = Handle1::new(Handle1Params::screwdriver_handle()).unwrap();
        let cd = cartesian_dynamics(&m, &Vector1::zeros(), &Vector1::zeros()).unwrap();
        assert!((cd.m_x[(0, 0)] - 0.052 / (0.267 * 0.267)).abs() < 1e-12);
        assert!(matches!(
            cartesian_dynamics(
                &m,
                &Vector1::new(core::f64::consts::FRAC_PI_2),
                &Vector1::zeros()
            ),
            Err(KinematicError::Singular { .. })
        ));
    }
}
