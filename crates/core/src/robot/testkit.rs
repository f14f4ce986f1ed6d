//! Checks shared by the robot models' tests: each asserts one property that makes a model
//! right (Property 1 and 2 of \[aan\], derivatives against finite differences, energy).

use nalgebra::{SMatrix, SVector};

use super::{RobotModel, cartesian_dynamics, cartesian_regressor};

const H: f64 = 1.0e-6;
/// Dexterity above which the Cartesian identities are checked numerically.
const WELL_CONDITIONED: f64 = 0.02;

fn assert_close<const R: usize, const C: usize>(
    what: &str,
    a: &SMatrix<f64, R, C>,
    b: &SMatrix<f64, R, C>,
    tol: f64,
) {
    let scale = 1.0 + a.amax().max(b.amax());
    let err = (a - b).amax();
    assert!(
        err <= tol * scale,
        "{what}: error {err:e} > {tol:e} * {scale}\n a = {a}\n b = {b}"
    );
}

/// `S + S^T == 0` relative to the magnitude `scale` of the terms that make `S`.
fn assert_skew<const N: usize>(what: &str, s: &SMatrix<f64, N, N>, scale: f64, tol: f64) {
    let err = (s + s.transpose()).amax();
    assert!(
        err <= tol * (1.0 + scale),
        "{what}: |S + S^T| = {err:e} > {tol:e} * (1 + {scale})\n S = {s}"
    );
}

/// `R(xi1, xi2, q, qd) delta == M xi1 + C xi2 + G + F` to 1e-9 (relative to the magnitude).
pub fn regressor_identity<R: RobotModel<N, P>, const N: usize, const P: usize>(
    m: &R,
    q: &SVector<f64, N>,
    qd: &SVector<f64, N>,
    xi1: &SVector<f64, N>,
    xi2: &SVector<f64, N>,
) {
    let lhs = m.regressor(q, qd, xi1, xi2) * m.parameters();
    let rhs = m.mass_matrix(q) * xi1 + m.coriolis(q, qd) * xi2 + m.gravity(q) + m.friction(qd);
    assert_close("joint regressor identity", &lhs, &rhs, 1e-9);
}

/// The same identity in Cartesian space, eq. (6) with eq. (A4).
pub fn cartesian_regressor_identity<R: RobotModel<N, P>, const N: usize, const P: usize>(
    m: &R,
    q: &SVector<f64, N>,
    qd: &SVector<f64, N>,
    xi1: &SVector<f64, N>,
    xi2: &SVector<f64, N>,
) {
    let (Ok(cd), Ok(rx)) = (
        cartesian_dynamics(m, q, qd),
        cartesian_regressor(m, q, qd, xi1, xi2),
    ) else {
        return; // singular states are checked elsewhere
    };
    if cd.dexterity < WELL_CONDITIONED {
        return;
    }
    let lhs = rx * m.parameters();
    let rhs = cd.m_x * xi1 + cd.c_x * xi2 + cd.g_x + cd.f_x;
    assert_close("Cartesian regressor identity", &lhs, &rhs, 1e-9);
}

/// `J` against central differences of the forward kinematics.
pub fn jacobian_matches_fd<R: RobotModel<N, P>, const N: usize, const P: usize>(
    m: &R,
    q: &SVector<f64, N>,
) {
    let mut fd = SMatrix::<f64, N, N>::zeros();
    for k in 0..N {
        let mut e = SVector::<f64, N>::zeros();
        e[k] = H;
        fd.set_column(k, &((m.fk(&(q + e)) - m.fk(&(q - e))) / (2.0 * H)));
    }
    assert_close("Jacobian vs finite differences", &m.jacobian(q), &fd, 1e-7);
}

/// `Jdot` against the central difference of `J` along `qd`.
pub fn jacobian_dot_matches_fd<R: RobotModel<N, P>, const N: usize, const P: usize>(
    m: &R,
    q: &SVector<f64, N>,
    qd: &SVector<f64, N>,
) {
    let fd = (m.jacobian(&(q + qd * H)) - m.jacobian(&(q - qd * H))) / (2.0 * H);
    assert_close(
        "Jdot vs finite differences",
        &m.jacobian_dot(q, qd),
        &fd,
        1e-7,
    );
}

fn mdot_fd<R: RobotModel<N, P>, const N: usize, const P: usize>(
    m: &R,
    q: &SVector<f64, N>,
    qd: &SVector<f64, N>,
) -> SMatrix<f64, N, N> {
    (m.mass_matrix(&(q + qd * H)) - m.mass_matrix(&(q - qd * H))) / (2.0 * H)
}

/// Property 2 in joint space: `Mdot - 2C` skew-symmetric, `M` symmetric positive definite.
pub fn property2_joint<R: RobotModel<N, P>, const N: usize, const P: usize>(
    m: &R,
    q: &SVector<f64, N>,
    qd: &SVector<f64, N>,
) {
    let mm = m.mass_matrix(q);
    assert_close("M symmetric", &mm, &mm.transpose(), 1e-14);
    assert!(mm.cholesky().is_some(), "M not positive definite at {q}");
    let mdot = mdot_fd(m, q, qd);
    let c = m.coriolis(q, qd);
    let s = mdot - c * 2.0;
    let scale = mdot.amax() + 2.0 * c.amax();
    assert_skew("Mdot - 2C skew", &s, scale, 1e-7);
}

/// Property 2 in Cartesian space with `C_x` of eq. (A4).
pub fn property2_cartesian<R: RobotModel<N, P>, const N: usize, const P: usize>(
    m: &R,
    q: &SVector<f64, N>,
    qd: &SVector<f64, N>,
) {
    let (Ok(cd), Ok(cp), Ok(cm)) = (
        cartesian_dynamics(m, q, qd),
        cartesian_dynamics(m, &(q + qd * H), qd),
        cartesian_dynamics(m, &(q - qd * H), qd),
    ) else {
        return;
    };
    if cd.dexterity < WELL_CONDITIONED {
        return; // finite differences of M_x ~ 1/det^2 lose their accuracy here
    }
    let mxdot = (cp.m_x - cm.m_x) / (2.0 * H);
    let s = mxdot - cd.c_x * 2.0;
    assert_close("Mx symmetric", &cd.m_x, &cd.m_x.transpose(), 1e-9);
    let scale = mxdot.amax() + 2.0 * cd.c_x.amax();
    assert_skew("Mxdot - 2Cx skew", &s, scale, 1e-6);
}

/// Lagrange's equations, independently of the Christoffel code:
/// `C qd = Mdot qd - d(qd^T M qd / 2)/dq` and `G = dV/dq`.
pub fn lagrange_consistency<R: RobotModel<N, P>, const N: usize, const P: usize>(
    m: &R,
    q: &SVector<f64, N>,
    qd: &SVector<f64, N>,
) {
    let mut dt_dq = SVector::<f64, N>::zeros();
    let mut dv_dq = SVector::<f64, N>::zeros();
    for k in 0..N {
        let mut e = SVector::<f64, N>::zeros();
        e[k] = H;
        dt_dq[k] = (m.kinetic_energy(&(q + e), qd) - m.kinetic_energy(&(q - e), qd)) / (2.0 * H);
        dv_dq[k] = (m.potential_energy(&(q + e)) - m.potential_energy(&(q - e))) / (2.0 * H);
    }
    let cqd = mdot_fd(m, q, qd) * qd - dt_dq;
    assert_close("C qd from Lagrange", &(m.coriolis(q, qd) * qd), &cqd, 1e-7);
    assert_close("G = dV/dq", &m.gravity(q), &dv_dq, 1e-7);
}

/// All of the above at one state.
pub fn check_all<R: RobotModel<N, P>, const N: usize, const P: usize>(
    m: &R,
    q: &SVector<f64, N>,
    qd: &SVector<f64, N>,
    xi1: &SVector<f64, N>,
    xi2: &SVector<f64, N>,
) {
    regressor_identity(m, q, qd, xi1, xi2);
    cartesian_regressor_identity(m, q, qd, xi1, xi2);
    jacobian_matches_fd(m, q);
    jacobian_dot_matches_fd(m, q, qd);
    property2_joint(m, q, qd);
    property2_cartesian(m, q, qd);
    lagrange_consistency(m, q, qd);
}
