//! The 2-DOF planar upper-limb rehabilitation robot (patient side; `robots/planar2.urdf`).
//!
//! Kinematics of \[lar\] eq. (56) (serial, relative angles): at `q = 0` link 1 points along
//! +y and link 2 along +x. In the base frame (origin on joint 1)
//! `x = -l1 sin q1 + l2 cos(q1 + q2)`, `y = l1 cos q1 + l2 sin(q1 + q2)`; eq. (56)'s `p_s` is
//! `fk(q) - fk(0)`. The Jacobian is eq. (58); `det J = -l1 l2 cos q2`, singular at
//! `q2 = +-pi/2` (arm stretched or folded). The device's absolute second angle (eq. 55, a
//! parallelogram drive) is `theta_2m = q1 + q2` (eq. 51).
//!
//! Dynamics: links with mass `m_i`, COM at `lc_i` along the link, inertia `I_i` about the COM,
//! armature `Ir_i`; an optional in-plane gravity `g = (g_x, g_y)` (zero for the horizontal
//! device, whose axes are vertical). With `s2 = sin q2`, `c2 = cos q2`:
//! `M11 = d1 + 2 d3 s2`, `M12 = d2 + d3 s2`, `M22 = d4`, `C = d3 c2 [[qd2, qd1+qd2], [-qd1, 0]]`.
//!
//! Parameter vector `delta` (P = 10) of the regressor (Property 1, eq. 6, \[aan\]):
//! 1. `d1 = I1 + m1 lc1^2 + m2 l1^2 + I2 + m2 lc2^2 + Ir1` (kg m^2)
//! 2. `d2 = I2 + m2 lc2^2` (kg m^2)
//! 3. `d3 = m2 l1 lc2` (kg m^2)
//! 4. `d4 = I2 + m2 lc2^2 + Ir2` (kg m^2)
//! 5. `d5 = m1 lc1 + m2 l1` (kg m), first moment (gravity)
//! 6. `d6 = m2 lc2` (kg m), first moment (gravity)
//! 7. and 8. `b1, b2` viscous friction (N m s/rad)
//! 9. and 10. `fc1, fc2` Coulomb friction (N m)

use nalgebra::{Matrix2, SMatrix, SVector, Vector2};

use super::{DEFAULT_MIN_DEXTERITY, RobotModel, check_friction, joint_friction, smooth_sign};
use crate::error::{ConfigError, check_positive, check_range};

/// Physical parameters of the planar 2-DOF robot (SI units).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Planar2Params {
    /// Link lengths `l1, l2` (m).
    pub length: [f64; 2],
    /// Link masses (kg).
    pub mass: [f64; 2],
    /// COM distance from the link's proximal joint, along the link (m).
    pub com: [f64; 2],
    /// Inertia about the COM, about the joint axis (kg m^2).
    pub inertia: [f64; 2],
    /// Reflected rotor inertia added to `M_ii` (kg m^2).
    pub armature: [f64; 2],
    /// Viscous friction (N m s/rad).
    pub damping: [f64; 2],
    /// Coulomb friction (N m).
    pub coulomb: [f64; 2],
    /// Smoothing velocity of the Coulomb friction (rad/s).
    pub v_coulomb: f64,
    /// Gravity acceleration in the plane of motion, base frame (m/s^2); zero when horizontal.
    pub gravity: [f64; 2],
    /// Minimum dexterity of the Cartesian transforms.
    pub min_dexterity: f64,
}

impl Planar2Params {
    /// The shipped device, `robots/planar2.urdf` (values and sources documented there).
    pub fn rehab_robot() -> Self {
        Self {
            length: [0.254, 0.2667],
            mass: [1.5, 1.2],
            com: [0.127, 0.16],
            inertia: [0.00806, 0.0052],
            armature: [0.0161, 0.0161],
            damping: [0.05, 0.05],
            coulomb: [0.02, 0.02],
            v_coulomb: 0.01,
            gravity: [0.0, 0.0],
            min_dexterity: DEFAULT_MIN_DEXTERITY,
        }
    }
}

/// The planar 2-DOF robot model, built from validated parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Planar2 {
    p: Planar2Params,
    d: [f64; 6],
}

impl Planar2 {
    /// Validates the parameters: positive lengths and masses, COM within reach, non-negative
    /// inertias and friction.
    pub fn new(p: Planar2Params) -> Result<Self, ConfigError> {
        for i in 0..2 {
            check_range("length", p.length[i], 1e-3, 10.0)?;
            check_positive("mass", p.mass[i])?;
            check_range("com", p.com[i], 0.0, p.length[i] * 2.0)?;
            check_range("inertia", p.inertia[i], 0.0, 1e3)?;
            check_range("armature", p.armature[i], 0.0, 1e3)?;
            check_range("gravity", p.gravity[i], -100.0, 100.0)?;
        }
        check_friction(&p.damping, &p.coulomb, p.v_coulomb)?;
        check_range("min_dexterity", p.min_dexterity, 0.0, 1.0)?;
        let [l1, _] = p.length;
        let [m1, m2] = p.mass;
        let [lc1, lc2] = p.com;
        let [i1, i2] = p.inertia;
        let d2 = i2 + m2 * lc2 * lc2;
        let d = [
            i1 + m1 * lc1 * lc1 + m2 * l1 * l1 + d2 + p.armature[0],
            d2,
            m2 * l1 * lc2,
            d2 + p.armature[1],
            m1 * lc1 + m2 * l1,
            m2 * lc2,
        ];
        Ok(Self { p, d })
    }

    /// The physical parameters.
    pub fn params(&self) -> &Planar2Params {
        &self.p
    }

    /// Jacobian in the device's absolute angles `(theta_1m, theta_2m)` of a parallelogram
    /// drive, \[lar\] eq. (57), with `theta_2m = q1 + q2` (eq. 51); equals
    /// `J(q) [[1, 0], [-1, 1]]` (the inverse of eq. 54's change of angles).
    pub fn absolute_jacobian(&self, theta: &Vector2<f64>) -> Matrix2<f64> {
        let [l1, l2] = self.p.length;
        let (s1, c1) = libm::sincos(theta[0]);
        let (s2, c2) = libm::sincos(theta[1]);
        Matrix2::new(-l1 * c1, -l2 * s2, -l1 * s1, l2 * c2)
    }
}

impl RobotModel<2, 10> for Planar2 {
    #[inline]
    fn fk(&self, q: &Vector2<f64>) -> Vector2<f64> {
        // eq. (56), [lar], without the home offset
        let [l1, l2] = self.p.length;
        let (s1, c1) = libm::sincos(q[0]);
        let (s12, c12) = libm::sincos(q[0] + q[1]);
        Vector2::new(-l1 * s1 + l2 * c12, l1 * c1 + l2 * s12)
    }

    #[inline]
    fn jacobian(&self, q: &Vector2<f64>) -> Matrix2<f64> {
        // eq. (58), [lar]
        let [l1, l2] = self.p.length;
        let (s1, c1) = libm::sincos(q[0]);
        let (s12, c12) = libm::sincos(q[0] + q[1]);
        Matrix2::new(
            -l1 * c1 - l2 * s12,
            -l2 * s12,
            -l1 * s1 + l2 * c12,
            l2 * c12,
        )
    }

    #[inline]
    fn jacobian_dot(&self, q: &Vector2<f64>, qd: &Vector2<f64>) -> Matrix2<f64> {
        let [l1, l2] = self.p.length;
        let (s1, c1) = libm::sincos(q[0]);
        let (s12, c12) = libm::sincos(q[0] + q[1]);
        let w = qd[0] + qd[1];
        Matrix2::new(
            l1 * s1 * qd[0] - l2 * c12 * w,
            -l2 * c12 * w,
            -l1 * c1 * qd[0] - l2 * s12 * w,
            -l2 * s12 * w,
        )
    }

    #[inline]
    fn mass_matrix(&self, q: &Vector2<f64>) -> Matrix2<f64> {
        let d = &self.d;
        let s2 = libm::sin(q[1]);
        let m12 = d[1] + d[2] * s2;
        Matrix2::new(d[0] + 2.0 * d[2] * s2, m12, m12, d[3])
    }

    #[inline]
    fn coriolis(&self, q: &Vector2<f64>, qd: &Vector2<f64>) -> Matrix2<f64> {
        let h = self.d[2] * libm::cos(q[1]);
        Matrix2::new(h * qd[1], h * (qd[0] + qd[1]), -h * qd[0], 0.0)
    }

    #[inline]
    fn gravity(&self, q: &Vector2<f64>) -> Vector2<f64> {
        let [gx, gy] = self.p.gravity;
        let (s1, c1) = libm::sincos(q[0]);
        let (s12, c12) = libm::sincos(q[0] + q[1]);
        let g2 = self.d[5] * (gx * s12 - gy * c12);
        Vector2::new(self.d[4] * (gx * c1 + gy * s1) + g2, g2)
    }

    fn potential_energy(&self, q: &Vector2<f64>) -> f64 {
        // V = -g . sum m_i p_ci
        let [gx, gy] = self.p.gravity;
        let (s1, c1) = libm::sincos(q[0]);
        let (s12, c12) = libm::sincos(q[0] + q[1]);
        -(self.d[4] * (-gx * s1 + gy * c1) + self.d[5] * (gx * c12 + gy * s12))
    }

    #[inline]
    fn friction(&self, qd: &Vector2<f64>) -> Vector2<f64> {
        joint_friction(&self.p.damping, &self.p.coulomb, self.p.v_coulomb, qd)
    }

    #[inline]
    fn regressor(
        &self,
        q: &Vector2<f64>,
        qd: &Vector2<f64>,
        a: &Vector2<f64>,
        v: &Vector2<f64>,
    ) -> SMatrix<f64, 2, 10> {
        let [gx, gy] = self.p.gravity;
        let (s1, c1) = libm::sincos(q[0]);
        let (s2, c2) = libm::sincos(q[1]);
        let (s12, c12) = libm::sincos(q[0] + q[1]);
        let g12 = gx * s12 - gy * c12;
        let vc = self.p.v_coulomb;
        let mut r = SMatrix::<f64, 2, 10>::zeros();
        // row 1: d1 a1 + d2 a2 + d3 [2 s2 a1 + s2 a2 + c2 (qd2 v1 + (qd1 + qd2) v2)] + gravity
        r[(0, 0)] = a[0];
        r[(0, 1)] = a[1];
        r[(0, 2)] = s2 * (2.0 * a[0] + a[1]) + c2 * (qd[1] * v[0] + (qd[0] + qd[1]) * v[1]);
        r[(0, 4)] = gx * c1 + gy * s1;
        r[(0, 5)] = g12;
        r[(0, 6)] = qd[0];
        r[(0, 8)] = smooth_sign(qd[0], vc);
        // row 2: d2 a1 + d4 a2 + d3 [s2 a1 - c2 qd1 v1] + gravity
        r[(1, 1)] = a[0];
        r[(1, 2)] = s2 * a[0] - c2 * qd[0] * v[0];
        r[(1, 3)] = a[1];
        r[(1, 5)] = g12;
        r[(1, 7)] = qd[1];
        r[(1, 9)] = smooth_sign(qd[1], vc);
        r
    }

    fn parameters(&self) -> SVector<f64, 10> {
        let d = &self.d;
        let p = &self.p;
        SVector::<f64, 10>::from_column_slice(&[
            d[0],
            d[1],
            d[2],
            d[3],
            d[4],
            d[5],
            p.damping[0],
            p.damping[1],
            p.coulomb[0],
            p.coulomb[1],
        ])
    }

    fn reach(&self) -> f64 {
        self.p.length[0] + self.p.length[1]
    }

    fn min_dexterity(&self) -> f64 {
        self.p.min_dexterity
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::{KinematicError, cartesian_dynamics, cartesian_regressor, testkit};
    use proptest::prelude::*;

    fn robot() -> Planar2 {
        Planar2::new(Planar2Params::rehab_robot()).unwrap()
    }

    fn vertical_robot() -> Planar2 {
        let mut p = Planar2Params::rehab_robot();
        p.gravity = [0.0, -9.81];
        Planar2::new(p).unwrap()
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(256))]
        #[test]
        fn model_is_consistent_for_random_states(
            q1 in -3.0..3.0f64, q2 in -3.0..3.0f64,
            qd1 in -5.0..5.0f64, qd2 in -5.0..5.0f64,
            a1 in -20.0..20.0f64, a2 in -20.0..20.0f64,
            v1 in -5.0..5.0f64, v2 in -5.0..5.0f64,
        ) {
            let q = Vector2::new(q1, q2);
            let qd = Vector2::new(qd1, qd2);
            let xi1 = Vector2::new(a1, a2);
            let xi2 = Vector2::new(v1, v2);
            testkit::check_all(&robot(), &q, &qd, &xi1, &xi2);
            testkit::check_all(&vertical_robot(), &q, &qd, &xi1, &xi2);
        }
    }

    #[test]
    fn jacobian_determinant_is_minus_l1_l2_cos_q2() {
        let r = robot();
        for &q2 in &[-1.2, 0.0, 0.4, 1.0] {
            let j = r.jacobian(&Vector2::new(0.3, q2));
            assert!((j.determinant() + 0.254 * 0.2667 * libm::cos(q2)).abs() < 1e-12);
        }
    }

    #[test]
    fn home_matches_eq_56_with_links_perpendicular() {
        let r = robot();
        let x0 = r.fk(&Vector2::zeros());
        assert!((x0 - Vector2::new(0.2667, 0.254)).norm() < 1e-15);
        // eq. (56): p_s = fk(q) - fk(0); eq. (55) with theta_2m = q1 + q2 (eq. 51) agrees.
        let q = Vector2::new(0.2, -0.5);
        let ps = r.fk(&q) - x0;
        let (t1, t2) = (q[0], q[0] + q[1]);
        let pm = Vector2::new(
            -0.254 * libm::sin(t1) + 0.2667 * libm::cos(t2) - 0.2667,
            0.254 * libm::cos(t1) + 0.2667 * libm::sin(t2) - 0.254,
        );
        assert!((ps - pm).norm() < 1e-15);
    }

    #[test]
    fn absolute_angle_jacobian_of_eq_57_is_the_relative_one_reparameterised() {
        let r = robot();
        let q = Vector2::new(0.3, -0.6);
        let theta = Vector2::new(q[0], q[0] + q[1]); // eq. (51)
        let jm = r.absolute_jacobian(&theta);
        // d theta / d q = [[1, 0], [1, 1]]: J_s = J_m [[1, 0], [1, 1]] (eqs. 57, 58).
        let js = jm * Matrix2::new(1.0, 0.0, 1.0, 1.0);
        assert!((js - r.jacobian(&q)).amax() < 1e-15);
    }

    #[test]
    fn inertia_about_joint_2_is_seed_004s_table_i_value() {
        // M22 = m2 lc2^2 + I2 + Ir2 = 0.052 kg m^2 (M_m of Table I, [lar])
        assert!((robot().mass_matrix(&Vector2::zeros())[(1, 1)] - 0.052).abs() < 1e-4);
    }

    #[test]
    fn cartesian_transforms_report_singularity_instead_of_nan() {
        let r = robot();
        let q = Vector2::new(0.1, core::f64::consts::FRAC_PI_2);
        let qd = Vector2::new(0.1, 0.1);
        match cartesian_dynamics(&r, &q, &qd) {
            Err(KinematicError::Singular { dexterity, .. }) => assert!(dexterity < 1e-12),
            other => panic!("expected Singular, got {other:?}"),
        }
        let near = Vector2::new(0.1, core::f64::consts::FRAC_PI_2 - 1e-4);
        assert!(matches!(
            cartesian_regressor(&r, &near, &qd, &qd, &qd),
            Err(KinematicError::Singular { .. })
        ));
        assert_eq!(
            cartesian_dynamics(&r, &Vector2::new(f64::NAN, 0.0), &qd),
            Err(KinematicError::NonFiniteInput)
        );
        // Away from the singularity everything is finite.
        let cd = cartesian_dynamics(&r, &Vector2::new(0.1, 0.3), &qd).unwrap();
        assert!(cd.m_x.iter().all(|v| v.is_finite()));
    }

    #[test]
    fn horizontal_robot_has_no_gravity_and_friction_opposes_motion() {
        let r = robot();
        assert_eq!(r.gravity(&Vector2::new(0.3, 0.7)), Vector2::zeros());
        let f = r.friction(&Vector2::new(0.5, -0.5));
        assert!(f[0] > 0.0 && f[1] < 0.0);
        // Coulomb part saturates to fc well above the smoothing velocity.
        assert!((f[0] - (0.05 * 0.5 + 0.02)).abs() < 1e-9);
    }

    #[test]
    fn refuses_bad_parameters_by_name() {
        let mut p = Planar2Params::rehab_robot();
        p.mass[1] = 0.0;
        assert_eq!(Planar2::new(p).unwrap_err().parameter(), "mass");
        let mut p = Planar2Params::rehab_robot();
        p.length[0] = f64::NAN;
        assert_eq!(Planar2::new(p).unwrap_err().parameter(), "length");
        let mut p = Planar2Params::rehab_robot();
        p.damping[0] = -1.0;
        assert_eq!(Planar2::new(p).unwrap_err().parameter(), "damping");
    }

    #[test]
    fn forward_dynamics_inverts_inverse_dynamics() {
        let r = vertical_robot();
        let q = Vector2::new(0.4, -0.8);
        let qd = Vector2::new(1.0, -2.0);
        let qdd = Vector2::new(3.0, 0.5);
        let tau = r.inverse_dynamics(&q, &qd, &qdd);
        let back = r.forward_dynamics(&q, &qd, &tau).unwrap();
        assert!((back - qdd).norm() < 1e-9);
    }
}
