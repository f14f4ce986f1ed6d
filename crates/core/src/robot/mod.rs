//! Robot models: kinematics, joint-space and Cartesian-space dynamics, and the
//! linear-in-parameters regressor of the shipped rehabilitation devices.
//!
//! Conventions (\[aan\] sec. 3 and appendix; \[lar\] sec. II):
//! - Joint space, eq. (A1): `M(q) qdd + C(q, qd) qd + G(q) + F(qd) = tau + tau_ext`, with
//!   `tau` the motor torques (N m) and `tau_ext = J^T f_ext` the torques of the force `f_ext`
//!   (N) that the human applies at the end effector (\[lar\] eqs. 5-6).
//! - `C` is built from the Christoffel symbols of `M`, so `Mdot - 2 C` is skew-symmetric
//!   (Property 2).
//! - Friction is viscous plus smoothed Coulomb, per joint:
//!   `F_i(qd) = b_i qd_i + fc_i tanh(qd_i / v_c)`, with the smoothing velocity `v_c` (rad/s)
//!   a model parameter (\[aan\] replaces sgn() by tanh() in its experiments too).
//! - Task space, eqs. (3) and (A3)-(A4): `x = Omega(q)`, `xd = J qd`,
//!   `xdd = J qdd + Jdot qd`, `M_x = J^-T M J^-1`, `C_x = J^-T (C - M J^-1 Jdot) J^-1`,
//!   `G_x = J^-T G`, `F_x = J^-T F`. The Jacobian is square (N task coordinates for N joints).
//! - Property 1, eq. (6): `M xi_1 + C xi_2 + G + F = R(xi_1, xi_2, q, qd) delta` in joint
//!   space; in Cartesian space `R_x = J^-T R(J^-1 (xi_1 - Jdot J^-1 xi_2), J^-1 xi_2, q, qd)`
//!   with the same parameter vector `delta`, documented by each model.
//! - Near a singular configuration the Cartesian transforms return
//!   [`KinematicError::Singular`] instead of a meaningless (or NaN) result. The test is the
//!   dexterity `|det J| / L^N` with `L` the model's reach, compared with a configurable
//!   minimum.
//!
//! Every function here is O(1), allocation-free and panic-free; the joint-space functions are
//! plain arithmetic (a NaN input gives NaN output), the Cartesian ones check their input.

pub mod handle1;
pub mod phantom3;
pub mod planar2;

pub use handle1::{Handle1, Handle1Params};
pub use phantom3::{Phantom3, Phantom3Locked, Phantom3Params};
pub use planar2::{Planar2, Planar2Params};

use nalgebra::{SMatrix, SVector};

/// Default minimum dexterity `|det J| / L^N` below which a configuration counts as singular.
pub const DEFAULT_MIN_DEXTERITY: f64 = 1.0e-3;

/// Why a Cartesian-space quantity could not be computed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum KinematicError {
    /// The configuration is at or too near a singularity (dexterity below the minimum).
    Singular {
        /// The dexterity `|det J| / L^N` found (dimensionless, 0 at a singularity).
        dexterity: f64,
        /// The model's minimum.
        min: f64,
    },
    /// A joint position, velocity or task-space argument was NaN or infinite.
    NonFiniteInput,
}

impl core::fmt::Display for KinematicError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match *self {
            KinematicError::Singular { dexterity, min } => write!(
                f,
                "configuration is singular: dexterity {dexterity:.3e} below the minimum {min:.3e}"
            ),
            KinematicError::NonFiniteInput => write!(f, "non-finite joint state or argument"),
        }
    }
}

impl core::error::Error for KinematicError {}

/// A rigid manipulator with `N` joints, `N` task coordinates and `P` dynamic parameters.
pub trait RobotModel<const N: usize, const P: usize> {
    /// Forward kinematics `x = Omega(q)` (m), eq. (A3).
    fn fk(&self, q: &SVector<f64, N>) -> SVector<f64, N>;
    /// Jacobian `J = dOmega/dq` (m/rad), eq. (A3).
    fn jacobian(&self, q: &SVector<f64, N>) -> SMatrix<f64, N, N>;
    /// Time derivative of the Jacobian along `qd` (m/(rad s)).
    fn jacobian_dot(&self, q: &SVector<f64, N>, qd: &SVector<f64, N>) -> SMatrix<f64, N, N>;
    /// Joint-space inertia matrix `M(q)` (kg m^2), including the motors' armature.
    fn mass_matrix(&self, q: &SVector<f64, N>) -> SMatrix<f64, N, N>;
    /// Coriolis and centrifugal matrix `C(q, qd)` (Christoffel form, Property 2).
    fn coriolis(&self, q: &SVector<f64, N>, qd: &SVector<f64, N>) -> SMatrix<f64, N, N>;
    /// Gravity torques `G(q) = dV/dq` (N m).
    fn gravity(&self, q: &SVector<f64, N>) -> SVector<f64, N>;
    /// Potential energy `V(q)` (J), zero at the configuration where the COMs are at height 0.
    fn potential_energy(&self, q: &SVector<f64, N>) -> f64;
    /// Joint friction torques `F(qd)` (N m), opposing motion when subtracted from the torque.
    fn friction(&self, qd: &SVector<f64, N>) -> SVector<f64, N>;
    /// Joint-space regressor of Property 1, eq. (6):
    /// `R(xi1, xi2, q, qd) delta = M(q) xi1 + C(q, qd) xi2 + G(q) + F(qd)`.
    fn regressor(
        &self,
        q: &SVector<f64, N>,
        qd: &SVector<f64, N>,
        xi1: &SVector<f64, N>,
        xi2: &SVector<f64, N>,
    ) -> SMatrix<f64, N, P>;
    /// The parameter vector `delta` of [`RobotModel::regressor`], documented by each model.
    fn parameters(&self) -> SVector<f64, P>;
    /// Characteristic length `L` (m) of the dexterity test (the reach).
    fn reach(&self) -> f64;
    /// Minimum dexterity `|det J| / L^N` accepted by the Cartesian transforms.
    fn min_dexterity(&self) -> f64 {
        DEFAULT_MIN_DEXTERITY
    }

    /// Inverse dynamics `M qdd + C qd + G + F` (N m): the torque that produces `qdd`.
    fn inverse_dynamics(
        &self,
        q: &SVector<f64, N>,
        qd: &SVector<f64, N>,
        qdd: &SVector<f64, N>,
    ) -> SVector<f64, N> {
        self.mass_matrix(q) * qdd + self.coriolis(q, qd) * qd + self.gravity(q) + self.friction(qd)
    }

    /// Forward dynamics: joint accelerations (rad/s^2) under the total joint torque `tau`
    /// (motors plus `J^T f_ext`), eq. (A1). `None` when `M(q)` is not positive definite
    /// (only with a non-finite state).
    fn forward_dynamics(
        &self,
        q: &SVector<f64, N>,
        qd: &SVector<f64, N>,
        tau: &SVector<f64, N>,
    ) -> Option<SVector<f64, N>> {
        let rhs = tau - self.coriolis(q, qd) * qd - self.gravity(q) - self.friction(qd);
        let chol = self.mass_matrix(q).cholesky()?;
        Some(chol.solve(&rhs))
    }

    /// Kinetic energy `qd^T M qd / 2` (J).
    fn kinetic_energy(&self, q: &SVector<f64, N>, qd: &SVector<f64, N>) -> f64 {
        0.5 * qd.dot(&(self.mass_matrix(q) * qd))
    }
}

/// Cartesian-space dynamics at one state, eq. (3) with eq. (A4).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CartesianDynamics<const N: usize> {
    /// End-effector position `x = Omega(q)` (m).
    pub x: SVector<f64, N>,
    /// End-effector velocity `xd = J qd` (m/s).
    pub xd: SVector<f64, N>,
    /// Jacobian at `q`.
    pub jacobian: SMatrix<f64, N, N>,
    /// Inverse Jacobian at `q`.
    pub jacobian_inv: SMatrix<f64, N, N>,
    /// Cartesian inertia `M_x = J^-T M J^-1` (kg).
    pub m_x: SMatrix<f64, N, N>,
    /// Cartesian Coriolis matrix `C_x = J^-T (C - M J^-1 Jdot) J^-1` (kg/s).
    pub c_x: SMatrix<f64, N, N>,
    /// Cartesian gravity force `G_x = J^-T G` (N).
    pub g_x: SVector<f64, N>,
    /// Cartesian friction force `F_x = J^-T F` (N).
    pub f_x: SVector<f64, N>,
    /// Dexterity `|det J| / L^N` of this configuration.
    pub dexterity: f64,
}

/// Dexterity `|det J| / L^N`: dimensionless, 0 at a singularity.
pub fn dexterity<const N: usize>(j: &SMatrix<f64, N, N>, reach: f64) -> f64 {
    dexterity_of_det::<N>(det_and_inverse(j).0, reach)
}

/// `|det J| / L^N` from the determinant.
fn dexterity_of_det<const N: usize>(det: f64, reach: f64) -> f64 {
    let mut ln = 1.0;
    for _ in 0..N {
        ln *= reach;
    }
    libm::fabs(det) / ln
}

/// Determinant and inverse by Gauss-Jordan elimination with partial pivoting (no
/// allocation, any const size); the inverse is `None` when a pivot is exactly zero.
pub fn det_and_inverse<const N: usize>(
    j: &SMatrix<f64, N, N>,
) -> (f64, Option<SMatrix<f64, N, N>>) {
    let mut a = *j;
    let mut inv = SMatrix::<f64, N, N>::identity();
    let mut det = 1.0;
    for col in 0..N {
        let mut piv = col;
        for row in col + 1..N {
            if libm::fabs(a[(row, col)]) > libm::fabs(a[(piv, col)]) {
                piv = row;
            }
        }
        let p = a[(piv, col)];
        if p == 0.0 || !p.is_finite() {
            return (if p.is_finite() { 0.0 } else { f64::NAN }, None);
        }
        if piv != col {
            a.swap_rows(piv, col);
            inv.swap_rows(piv, col);
            det = -det;
        }
        det *= p;
        let r = 1.0 / p;
        for k in 0..N {
            a[(col, k)] *= r;
            inv[(col, k)] *= r;
        }
        for row in 0..N {
            if row != col {
                let f = a[(row, col)];
                if f != 0.0 {
                    for k in 0..N {
                        a[(row, k)] -= f * a[(col, k)];
                        inv[(row, k)] -= f * inv[(col, k)];
                    }
                }
            }
        }
    }
    (det, Some(inv))
}

fn all_finite_state<const N: usize>(a: &SVector<f64, N>, b: &SVector<f64, N>) -> bool {
    crate::math::all_finite(a) && crate::math::all_finite(b)
}

/// Jacobian and its inverse at `q`, or the reason they cannot be used.
pub fn checked_jacobian<R, const N: usize, const P: usize>(
    model: &R,
    q: &SVector<f64, N>,
) -> Result<(SMatrix<f64, N, N>, SMatrix<f64, N, N>, f64), KinematicError>
where
    R: RobotModel<N, P> + ?Sized,
{
    if !crate::math::all_finite(q) {
        return Err(KinematicError::NonFiniteInput);
    }
    let j = model.jacobian(q);
    let (det, inv) = det_and_inverse(&j);
    let d = dexterity_of_det::<N>(det, model.reach());
    let min = model.min_dexterity();
    if !d.is_finite() || d < min {
        return Err(KinematicError::Singular { dexterity: d, min });
    }
    match inv {
        Some(inv) if inv.iter().all(|v| v.is_finite()) => Ok((j, inv, d)),
        _ => Err(KinematicError::Singular { dexterity: d, min }),
    }
}

/// Cartesian-space `M_x, C_x, G_x, F_x` at the state `(q, qd)`, eq. (A4).
pub fn cartesian_dynamics<R, const N: usize, const P: usize>(
    model: &R,
    q: &SVector<f64, N>,
    qd: &SVector<f64, N>,
) -> Result<CartesianDynamics<N>, KinematicError>
where
    R: RobotModel<N, P> + ?Sized,
{
    if !all_finite_state(q, qd) {
        return Err(KinematicError::NonFiniteInput);
    }
    let (j, j_inv, d) = checked_jacobian(model, q)?;
    let j_inv_t = j_inv.transpose();
    let m = model.mass_matrix(q);
    let c = model.coriolis(q, qd);
    let jd = model.jacobian_dot(q, qd);
    // eq. (A4), [aan]
    let m_x = j_inv_t * m * j_inv;
    let c_x = j_inv_t * (c - m * j_inv * jd) * j_inv;
    let g_x = j_inv_t * model.gravity(q);
    let f_x = j_inv_t * model.friction(qd);
    Ok(CartesianDynamics {
        x: model.fk(q),
        xd: j * qd,
        jacobian: j,
        jacobian_inv: j_inv,
        m_x,
        c_x,
        g_x,
        f_x,
        dexterity: d,
    })
}

/// Cartesian-space regressor of Property 1, eq. (6):
/// `R_x(xi1, xi2, q, qd) delta = M_x xi1 + C_x xi2 + G_x + F_x`, with the joint-space
/// parameter vector `delta` ([`RobotModel::parameters`]).
pub fn cartesian_regressor<R, const N: usize, const P: usize>(
    model: &R,
    q: &SVector<f64, N>,
    qd: &SVector<f64, N>,
    xi1: &SVector<f64, N>,
    xi2: &SVector<f64, N>,
) -> Result<SMatrix<f64, N, P>, KinematicError>
where
    R: RobotModel<N, P> + ?Sized,
{
    if !all_finite_state(q, qd) || !all_finite_state(xi1, xi2) {
        return Err(KinematicError::NonFiniteInput);
    }
    let (_, j_inv, _) = checked_jacobian(model, q)?;
    let jd = model.jacobian_dot(q, qd);
    // Substituting eq. (A4) into eq. (6): joint-space arguments of the same regressor.
    let v = j_inv * xi2;
    let a = j_inv * (xi1 - jd * v);
    Ok(j_inv.transpose() * model.regressor(q, qd, &a, &v))
}

/// Joint torques `J^T f` (N m) of an end-effector force `f` (N), \[lar\] eqs. (5)-(6).
pub fn joint_torques_of_force<R, const N: usize, const P: usize>(
    model: &R,
    q: &SVector<f64, N>,
    f: &SVector<f64, N>,
) -> SVector<f64, N>
where
    R: RobotModel<N, P> + ?Sized,
{
    model.jacobian(q).transpose() * f
}

/// `C(q, qd) v` from the Christoffel symbols of an inertia matrix whose partial derivatives
/// are `dm[k] = dM/dq_k`: `(C v)_i = sum_jk (dM_ij/dq_k + dM_ik/dq_j - dM_jk/dq_i) qd_k v_j / 2`.
pub fn christoffel_matrix<const N: usize>(
    dm: &[SMatrix<f64, N, N>; N],
    qd: &SVector<f64, N>,
) -> SMatrix<f64, N, N> {
    let mut c = SMatrix::<f64, N, N>::zeros();
    for i in 0..N {
        for j in 0..N {
            let mut s = 0.0;
            for k in 0..N {
                s += 0.5 * (dm[k][(i, j)] + dm[j][(i, k)] - dm[i][(j, k)]) * qd[k];
            }
            c[(i, j)] = s;
        }
    }
    c
}

/// Smoothed sign `tanh(x / eps)` used by the Coulomb friction model.
#[inline]
pub fn smooth_sign(x: f64, eps: f64) -> f64 {
    libm::tanh(x / eps)
}

/// The joint friction shared by the models: viscous plus smoothed Coulomb,
/// `tau_f,i = b_i qd_i + f_c,i tanh(qd_i / v_c)` (N*m or N per joint).
#[inline]
pub(crate) fn joint_friction<const N: usize>(
    damping: &[f64; N],
    coulomb: &[f64; N],
    v_coulomb: f64,
    qd: &SVector<f64, N>,
) -> SVector<f64, N> {
    SVector::from_fn(|i, _| damping[i] * qd[i] + coulomb[i] * smooth_sign(qd[i], v_coulomb))
}

/// Validates the friction parameters shared by the models.
pub(crate) fn check_friction(
    damping: &[f64],
    coulomb: &[f64],
    v_coulomb: f64,
) -> Result<(), crate::ConfigError> {
    for &b in damping {
        crate::error::check_range("damping", b, 0.0, 1.0e4)?;
    }
    for &f in coulomb {
        crate::error::check_range("coulomb", f, 0.0, 1.0e4)?;
    }
    crate::error::check_positive("v_coulomb", v_coulomb)?;
    Ok(())
}

#[cfg(test)]
pub(crate) mod testkit;
