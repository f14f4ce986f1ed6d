//! The 3-DOF Phantom-Premium-like spatial haptic device (therapist side;
//! `robots/phantom3.urdf`), and the same device with joint 3 locked.
//!
//! Kinematics (z up, gravity -z): joint 1 yaw about z; joints 2 and 3 pitch, positive
//! raising. At `q = 0` the upper arm (l1) is horizontal along +x and the forearm (l2) points
//! down, the Phantom's home posture (Cavusoglu et al. 2002, \[aan\] ref. \[56\], with its
//! absolute forearm angle `theta3 = q2 + q3`). With `r = l1 c2 + l2 s23` (horizontal reach):
//! `x = r c1`, `y = r s1`, `z = l1 s2 - l2 c23`; `det J = r l1 l2 cos q3`, singular when the
//! tip is on the yaw axis (`r = 0`) or the forearm is aligned with the upper arm.
//!
//! Dynamics: turret inertia `Izz_0` about the yaw axis; upper arm and forearm with mass
//! `m`, COM at `lc` along the link and principal inertias about the COM `(I_a, I_t, I_n)`:
//! along the link, about the pitch axis, and about the third axis. `M12 = M13 = 0`, and
//! - `M11 = d1 + d2 c2^2 + d3 s23^2 + 2 d4 c2 s23`
//! - `M22 = d5 + d6 + 2 d4 s3`, `M23 = d6 + d4 s3`, `M33 = d6 + d7`
//! - `V = g (d8 s2 - d9 c23)`, `G = (0, g (d8 c2 + d9 s23), g d9 s23)`.
//!
//! Parameter vector `delta` (P = 15) of the regressor (Property 1, eq. 6, \[aan\]):
//! 1. `d1 = Izz_0 + I_a2 + I_a3 + Ir1`
//! 2. `d2 = m2 lc2^2 + I_n2 - I_a2 + m3 l1^2`
//! 3. `d3 = m3 lc3^2 + I_n3 - I_a3`
//! 4. `d4 = m3 l1 lc3`
//! 5. `d5 = m2 lc2^2 + I_t2 + m3 l1^2 + Ir2`
//! 6. `d6 = m3 lc3^2 + I_t3`
//! 7. `d7 = Ir3` (all kg m^2)
//! 8. `d8 = m2 lc2 + m3 l1`, 9. `d9 = m3 lc3` (kg m, first moments)
//! 10. to 12. `b1, b2, b3` viscous friction (N m s/rad)
//! 13. to 15. `fc1, fc2, fc3` Coulomb friction (N m)

use nalgebra::{Matrix2, Matrix3, SMatrix, SVector, Vector2, Vector3};

use super::{
    DEFAULT_MIN_DEXTERITY, RobotModel, check_friction, christoffel_matrix, joint_friction,
    smooth_sign,
};
use crate::error::{ConfigError, check_positive, check_range};

/// Physical parameters of the Phantom-like device (SI units).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Phantom3Params {
    /// Upper arm and forearm lengths `l1, l2` (m).
    pub length: [f64; 2],
    /// Turret inertia about the yaw axis (kg m^2).
    pub turret_inertia: f64,
    /// Upper arm and forearm masses (kg).
    pub mass: [f64; 2],
    /// COM distance along the upper arm and the forearm from their proximal joints (m).
    pub com: [f64; 2],
    /// Principal inertias about the COM `[I_a, I_t, I_n]` of the upper arm and the forearm.
    pub inertia: [[f64; 3]; 2],
    /// Reflected rotor inertia per joint (kg m^2).
    pub armature: [f64; 3],
    /// Viscous friction per joint (N m s/rad).
    pub damping: [f64; 3],
    /// Coulomb friction per joint (N m).
    pub coulomb: [f64; 3],
    /// Smoothing velocity of the Coulomb friction (rad/s).
    pub v_coulomb: f64,
    /// Gravity acceleration magnitude along -z (m/s^2).
    pub gravity: f64,
    /// Minimum dexterity of the Cartesian transforms.
    pub min_dexterity: f64,
}

impl Phantom3Params {
    /// The shipped device, `robots/phantom3.urdf` (values and sources documented there).
    pub fn premium_like() -> Self {
        Self {
            length: [0.215, 0.215],
            turret_inertia: 0.002,
            mass: [0.08, 0.05],
            com: [0.1075, 0.1],
            // [along the link, about the pitch axis, third axis]
            inertia: [
                [0.000002, 0.000308, 0.000308],
                [0.000001, 0.000193, 0.000193],
            ],
            armature: [1.5e-4; 3],
            damping: [0.002; 3],
            coulomb: [0.004; 3],
            v_coulomb: 0.01,
            gravity: 9.81,
            min_dexterity: DEFAULT_MIN_DEXTERITY,
        }
    }
}

/// The 3-DOF model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Phantom3 {
    p: Phantom3Params,
    d: [f64; 9],
}

struct Trig {
    s1: f64,
    c1: f64,
    s2: f64,
    c2: f64,
    s3: f64,
    c3: f64,
    s23: f64,
    c23: f64,
}

impl Trig {
    #[inline]
    fn new(q: &Vector3<f64>) -> Self {
        let (s1, c1) = libm::sincos(q[0]);
        let (s2, c2) = libm::sincos(q[1]);
        let (s3, c3) = libm::sincos(q[2]);
        let (s23, c23) = libm::sincos(q[1] + q[2]);
        Self {
            s1,
            c1,
            s2,
            c2,
            s3,
            c3,
            s23,
            c23,
        }
    }
}

impl Phantom3 {
    /// Validates the parameters.
    pub fn new(p: Phantom3Params) -> Result<Self, ConfigError> {
        for i in 0..2 {
            check_range("length", p.length[i], 1e-3, 10.0)?;
            check_positive("mass", p.mass[i])?;
            check_range("com", p.com[i], 0.0, 2.0 * p.length[i])?;
            for &v in &p.inertia[i] {
                check_range("inertia", v, 0.0, 1e3)?;
            }
        }
        check_range("turret_inertia", p.turret_inertia, 0.0, 1e3)?;
        for &a in &p.armature {
            check_range("armature", a, 0.0, 1e3)?;
        }
        check_friction(&p.damping, &p.coulomb, p.v_coulomb)?;
        check_range("gravity", p.gravity, 0.0, 100.0)?;
        check_range("min_dexterity", p.min_dexterity, 0.0, 1.0)?;
        let l1 = p.length[0];
        let [m2, m3] = p.mass;
        let [lc2, lc3] = p.com;
        let [[ia2, it2, in2], [ia3, it3, in3]] = p.inertia;
        let d = [
            p.turret_inertia + ia2 + ia3 + p.armature[0],
            m2 * lc2 * lc2 + in2 - ia2 + m3 * l1 * l1,
            m3 * lc3 * lc3 + in3 - ia3,
            m3 * l1 * lc3,
            m2 * lc2 * lc2 + it2 + m3 * l1 * l1 + p.armature[1],
            m3 * lc3 * lc3 + it3,
            p.armature[2],
            m2 * lc2 + m3 * l1,
            m3 * lc3,
        ];
        // M11 = yaw inertia + armature + (non-negative link terms): positive definite as long
        // as the first two do not both vanish.
        if p.turret_inertia + p.armature[0] <= 0.0 {
            return Err(ConfigError::Invalid {
                name: "turret_inertia",
                reason: "turret inertia and joint-1 armature cannot both be zero",
            });
        }
        Ok(Self { p, d })
    }

    /// The physical parameters.
    pub fn params(&self) -> &Phantom3Params {
        &self.p
    }

    /// Locks joint 3 at `q3` (rad): the 2-DOF device with horizontal task coordinates.
    pub fn locked(self, q3: f64) -> Result<Phantom3Locked, ConfigError> {
        check_range(
            "q3_locked",
            q3,
            -core::f64::consts::PI,
            core::f64::consts::PI,
        )?;
        Ok(Phantom3Locked { full: self, q3 })
    }

    /// `(r, dr/dq2, dr/dq3, dz/dq3)` at `q`.
    #[inline]
    fn reach_terms(&self, t: &Trig) -> (f64, f64, f64, f64) {
        let [l1, l2] = self.p.length;
        (
            l1 * t.c2 + l2 * t.s23,
            -l1 * t.s2 + l2 * t.c23,
            l2 * t.c23,
            l2 * t.s23,
        )
    }

    /// Inertia basis matrices `M = sum_j d_j B_j` (j = 1..7) and their derivatives by q2, q3.
    fn inertia_basis(t: &Trig) -> ([Matrix3<f64>; 7], [[Matrix3<f64>; 3]; 7]) {
        let z = Matrix3::zeros();
        let one = |i: usize, j: usize| {
            let mut m = Matrix3::zeros();
            m[(i, j)] = 1.0;
            m
        };
        let e11 = one(0, 0);
        let b4 = {
            let mut m = Matrix3::zeros();
            m[(0, 0)] = 2.0 * t.c2 * t.s23;
            m[(1, 1)] = 2.0 * t.s3;
            m[(1, 2)] = t.s3;
            m[(2, 1)] = t.s3;
            m
        };
        let b6 = {
            let mut m = Matrix3::zeros();
            m[(1, 1)] = 1.0;
            m[(1, 2)] = 1.0;
            m[(2, 1)] = 1.0;
            m[(2, 2)] = 1.0;
            m
        };
        let basis = [
            e11,
            e11 * (t.c2 * t.c2),
            e11 * (t.s23 * t.s23),
            b4,
            one(1, 1),
            b6,
            one(2, 2),
        ];
        let d23 = 2.0 * t.s23 * t.c23;
        let db4_2 = e11 * (2.0 * (-t.s2 * t.s23 + t.c2 * t.c23));
        let db4_3 = {
            let mut m = Matrix3::zeros();
            m[(0, 0)] = 2.0 * t.c2 * t.c23;
            m[(1, 1)] = 2.0 * t.c3;
            m[(1, 2)] = t.c3;
            m[(2, 1)] = t.c3;
            m
        };
        let deriv = [
            [z, z, z],
            [z, e11 * (-2.0 * t.c2 * t.s2), z],
            [z, e11 * d23, e11 * d23],
            [z, db4_2, db4_3],
            [z, z, z],
            [z, z, z],
            [z, z, z],
        ];
        (basis, deriv)
    }
}

impl RobotModel<3, 15> for Phantom3 {
    fn fk(&self, q: &Vector3<f64>) -> Vector3<f64> {
        let [l1, l2] = self.p.length;
        let t = Trig::new(q);
        let r = l1 * t.c2 + l2 * t.s23;
        Vector3::new(r * t.c1, r * t.s1, l1 * t.s2 - l2 * t.c23)
    }

    fn jacobian(&self, q: &Vector3<f64>) -> Matrix3<f64> {
        let t = Trig::new(q);
        let (r, r2, r3, z3) = self.reach_terms(&t);
        Matrix3::new(
            -r * t.s1,
            r2 * t.c1,
            r3 * t.c1,
            r * t.c1,
            r2 * t.s1,
            r3 * t.s1,
            0.0,
            r,
            z3,
        )
    }

    fn jacobian_dot(&self, q: &Vector3<f64>, qd: &Vector3<f64>) -> Matrix3<f64> {
        let [l1, l2] = self.p.length;
        let t = Trig::new(q);
        let (r, r2, r3, _) = self.reach_terms(&t);
        let w23 = qd[1] + qd[2];
        let rd = r2 * qd[1] + r3 * qd[2];
        let r2d = -l1 * t.c2 * qd[1] - l2 * t.s23 * w23;
        let r3d = -l2 * t.s23 * w23;
        let z3d = l2 * t.c23 * w23;
        Matrix3::new(
            -rd * t.s1 - r * t.c1 * qd[0],
            r2d * t.c1 - r2 * t.s1 * qd[0],
            r3d * t.c1 - r3 * t.s1 * qd[0],
            rd * t.c1 - r * t.s1 * qd[0],
            r2d * t.s1 + r2 * t.c1 * qd[0],
            r3d * t.s1 + r3 * t.c1 * qd[0],
            0.0,
            rd,
            z3d,
        )
    }

    fn mass_matrix(&self, q: &Vector3<f64>) -> Matrix3<f64> {
        let d = &self.d;
        let t = Trig::new(q);
        let m11 = d[0] + d[1] * t.c2 * t.c2 + d[2] * t.s23 * t.s23 + 2.0 * d[3] * t.c2 * t.s23;
        let m23 = d[5] + d[3] * t.s3;
        Matrix3::new(
            m11,
            0.0,
            0.0,
            0.0,
            d[4] + d[5] + 2.0 * d[3] * t.s3,
            m23,
            0.0,
            m23,
            d[5] + d[6],
        )
    }

    fn coriolis(&self, q: &Vector3<f64>, qd: &Vector3<f64>) -> Matrix3<f64> {
        let t = Trig::new(q);
        let (_, deriv) = Self::inertia_basis(&t);
        let mut dm = [Matrix3::zeros(); 3];
        for (j, dj) in deriv.iter().enumerate() {
            for k in 0..3 {
                dm[k] += dj[k] * self.d[j];
            }
        }
        christoffel_matrix(&dm, qd)
    }

    fn gravity(&self, q: &Vector3<f64>) -> Vector3<f64> {
        let t = Trig::new(q);
        let g = self.p.gravity;
        let g3 = g * self.d[8] * t.s23;
        Vector3::new(0.0, g * self.d[7] * t.c2 + g3, g3)
    }

    fn potential_energy(&self, q: &Vector3<f64>) -> f64 {
        let t = Trig::new(q);
        self.p.gravity * (self.d[7] * t.s2 - self.d[8] * t.c23)
    }

    fn friction(&self, qd: &Vector3<f64>) -> Vector3<f64> {
        joint_friction(&self.p.damping, &self.p.coulomb, self.p.v_coulomb, qd)
    }

    fn regressor(
        &self,
        q: &Vector3<f64>,
        qd: &Vector3<f64>,
        a: &Vector3<f64>,
        v: &Vector3<f64>,
    ) -> SMatrix<f64, 3, 15> {
        let t = Trig::new(q);
        let (basis, deriv) = Self::inertia_basis(&t);
        let mut r = SMatrix::<f64, 3, 15>::zeros();
        for j in 0..7 {
            let col = basis[j] * a + christoffel_matrix(&deriv[j], qd) * v;
            r.set_column(j, &col);
        }
        let g = self.p.gravity;
        r[(1, 7)] = g * t.c2;
        r[(1, 8)] = g * t.s23;
        r[(2, 8)] = g * t.s23;
        for i in 0..3 {
            r[(i, 9 + i)] = qd[i];
            r[(i, 12 + i)] = smooth_sign(qd[i], self.p.v_coulomb);
        }
        r
    }

    fn parameters(&self) -> SVector<f64, 15> {
        let p = &self.p;
        let mut out = SVector::<f64, 15>::zeros();
        for j in 0..9 {
            out[j] = self.d[j];
        }
        for i in 0..3 {
            out[9 + i] = p.damping[i];
            out[12 + i] = p.coulomb[i];
        }
        out
    }

    fn reach(&self) -> f64 {
        self.p.length[0] + self.p.length[1]
    }

    fn min_dexterity(&self) -> f64 {
        self.p.min_dexterity
    }
}

/// The Phantom-like device with joint 3 locked at a fixed angle: 2 joints (yaw `q1`, pitch
/// `q2`) and the horizontal tip position `(x, y)` as task coordinates (the x-y plane in which
/// \[aan\]'s slave works). The tip's height still changes with `q2`. Singular when `r = 0`
/// or `dr/dq2 = 0` (`det J = -r dr/dq2`). The parameter vector is the 3-DOF one (P = 15);
/// the columns of `d7`, `b3` and `fc3` are zero.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Phantom3Locked {
    full: Phantom3,
    q3: f64,
}

impl Phantom3Locked {
    /// The locked joint angle (rad).
    pub fn q3(&self) -> f64 {
        self.q3
    }
    /// The 3-DOF model.
    pub fn full(&self) -> &Phantom3 {
        &self.full
    }
    /// The 3-DOF joint vector of a 2-DOF one.
    pub fn full_q(&self, q: &Vector2<f64>) -> Vector3<f64> {
        Vector3::new(q[0], q[1], self.q3)
    }
    fn lift(v: &Vector2<f64>) -> Vector3<f64> {
        Vector3::new(v[0], v[1], 0.0)
    }
    fn head2(m: &Matrix3<f64>) -> Matrix2<f64> {
        m.fixed_view::<2, 2>(0, 0).into_owned()
    }
}

impl RobotModel<2, 15> for Phantom3Locked {
    fn fk(&self, q: &Vector2<f64>) -> Vector2<f64> {
        self.full.fk(&self.full_q(q)).xy()
    }

    fn jacobian(&self, q: &Vector2<f64>) -> Matrix2<f64> {
        Self::head2(&self.full.jacobian(&self.full_q(q)))
    }

    fn jacobian_dot(&self, q: &Vector2<f64>, qd: &Vector2<f64>) -> Matrix2<f64> {
        Self::head2(&self.full.jacobian_dot(&self.full_q(q), &Self::lift(qd)))
    }

    fn mass_matrix(&self, q: &Vector2<f64>) -> Matrix2<f64> {
        Self::head2(&self.full.mass_matrix(&self.full_q(q)))
    }

    fn coriolis(&self, q: &Vector2<f64>, qd: &Vector2<f64>) -> Matrix2<f64> {
        // With qd3 = 0 the Christoffel symbols of the sub-block are the sub-block's.
        Self::head2(&self.full.coriolis(&self.full_q(q), &Self::lift(qd)))
    }

    fn gravity(&self, q: &Vector2<f64>) -> Vector2<f64> {
        self.full.gravity(&self.full_q(q)).xy()
    }

    fn potential_energy(&self, q: &Vector2<f64>) -> f64 {
        self.full.potential_energy(&self.full_q(q))
    }

    fn friction(&self, qd: &Vector2<f64>) -> Vector2<f64> {
        self.full.friction(&Self::lift(qd)).xy()
    }

    fn regressor(
        &self,
        q: &Vector2<f64>,
        qd: &Vector2<f64>,
        a: &Vector2<f64>,
        v: &Vector2<f64>,
    ) -> SMatrix<f64, 2, 15> {
        let r = self.full.regressor(
            &self.full_q(q),
            &Self::lift(qd),
            &Self::lift(a),
            &Self::lift(v),
        );
        r.fixed_view::<2, 15>(0, 0).into_owned()
    }

    fn parameters(&self) -> SVector<f64, 15> {
        self.full.parameters()
    }

    fn reach(&self) -> f64 {
        self.full.reach()
    }

    fn min_dexterity(&self) -> f64 {
        self.full.min_dexterity()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::{KinematicError, cartesian_dynamics, testkit};
    use proptest::prelude::*;

    fn device() -> Phantom3 {
        Phantom3::new(Phantom3Params::premium_like()).unwrap()
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(256))]
        #[test]
        fn model_is_consistent_for_random_states(
            q in proptest::array::uniform3(-2.0..2.0f64),
            qd in proptest::array::uniform3(-5.0..5.0f64),
            a in proptest::array::uniform3(-20.0..20.0f64),
            v in proptest::array::uniform3(-5.0..5.0f64),
        ) {
            let m = device();
            let (q, qd, a, v) = (Vector3::from(q), Vector3::from(qd), Vector3::from(a), Vector3::from(v));
            testkit::check_all(&m, &q, &qd, &a, &v);
            let locked = m.locked(q[2]).unwrap();
            testkit::check_all(&locked, &q.xy(), &qd.xy(), &a.xy(), &v.xy());
        }
    }

    #[test]
    fn determinant_is_r_l1_l2_cos_q3() {
        let m = device();
        let q = Vector3::new(0.3, 0.2, -0.4);
        let r = 0.215 * libm::cos(0.2) + 0.215 * libm::sin(-0.2);
        let det = m.jacobian(&q).determinant();
        assert!((det - r * 0.215 * 0.215 * libm::cos(-0.4)).abs() < 1e-12);
    }

    #[test]
    fn home_posture_has_upper_arm_horizontal_and_forearm_down() {
        let x = device().fk(&Vector3::zeros());
        assert!((x - Vector3::new(0.215, 0.0, -0.215)).norm() < 1e-15);
    }

    #[test]
    fn locked_device_is_singular_where_radial_reach_is_extremal() {
        let locked = device().locked(0.0).unwrap();
        // r = l1 c2 + l2 s2 is maximal at q2 = pi/4 (l1 = l2): dr/dq2 = 0.
        let q = Vector2::new(0.0, core::f64::consts::FRAC_PI_4);
        assert!(matches!(
            cartesian_dynamics(&locked, &q, &Vector2::zeros()),
            Err(KinematicError::Singular { .. })
        ));
        assert!(cartesian_dynamics(&locked, &Vector2::new(0.0, 0.1), &Vector2::zeros()).is_ok());
    }

    #[test]
    fn gravity_holds_the_arm_down() {
        // At home the upper arm is horizontal: gravity torque on joint 2 is g (m2 lc2 + m3 l1).
        let g = device().gravity(&Vector3::zeros());
        let expected = 9.81 * (0.08 * 0.1075 + 0.05 * 0.215);
        assert!((g[1] - expected).abs() < 1e-12);
        assert_eq!(g[0], 0.0);
    }
}
