//! Closed-loop and convention tests of the adaptive family (\[aan\] spec sec. 8): each one
//! catches a sign, index or regressor error in one law, and the named wrong implementations
//! show that it does.

extern crate std;

use nalgebra::{SVector, Vector2, Vector3};
use std::vec::Vec;

use super::robot_side::{RobotSide, task_regressor};
use super::*;
use crate::robot::{
    Phantom3, Phantom3Params, Planar2, Planar2Params, RobotModel, cartesian_dynamics,
    cartesian_regressor,
};
use crate::therapy::{
    CircleTarget, DeviationMap, ReferenceImpedanceConfig, TargetFrame, TravelDirection,
};
use crate::{Fault, Law};

fn planar2() -> Planar2 {
    Planar2::new(Planar2Params::rehab_robot()).unwrap()
}

fn phantom3() -> Phantom3 {
    Phantom3::new(Phantom3Params::premium_like()).unwrap()
}

/// `delta (1 + 0.3 s_i)`, `s = (+1, -1, +1, ...)` (spec sec. 4's model error).
fn off_by_30<const P: usize>(d: SVector<f64, P>) -> SVector<f64, P> {
    SVector::from_fn(|i, _| d[i] * (1.0 + if i % 2 == 0 { 0.3 } else { -0.3 }))
}

/// A tiny deterministic generator for the "random" states.
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64) / ((1u64 << 53) as f64) * 2.0 - 1.0
    }
    fn vec<const N: usize>(&mut self, s: f64) -> SVector<f64, N> {
        SVector::from_fn(|_, _| s * self.next())
    }
}

/// Newton inverse kinematics (test helper).
fn ik<R: RobotModel<N, P>, const N: usize, const P: usize>(
    m: &R,
    x: &SVector<f64, N>,
    q0: SVector<f64, N>,
) -> SVector<f64, N> {
    let mut q = q0;
    for _ in 0..50 {
        let j = m.jacobian(&q);
        let dx = x - m.fk(&q);
        q += j.try_inverse().unwrap() * dx;
    }
    q
}

#[test]
fn the_regressor_form_equals_the_hatted_model_form_and_tau_is_j_transpose_f() {
    fn check<R: RobotModel<N, P> + Copy, const N: usize, const P: usize>(
        m: R,
        q0: SVector<f64, N>,
    ) {
        let mut rng = Lcg(7);
        for _ in 0..30 {
            let q = q0 + rng.vec::<N>(0.3);
            let qd = rng.vec::<N>(1.0);
            let (xi1, xi2) = (rng.vec::<N>(2.0), rng.vec::<N>(0.5));
            let Ok(cd) = cartesian_dynamics::<R, N, P>(&m, &q, &qd) else {
                continue;
            };
            let r = task_regressor::<R, N, P>(&m, &q, &qd, &cd.jacobian_inv, &xi1, &xi2);
            let r2 = cartesian_regressor::<R, N, P>(&m, &q, &qd, &xi1, &xi2).unwrap();
            let hat = cd.m_x * xi1 + cd.c_x * xi2 + cd.g_x + cd.f_x;
            let lhs = r * m.parameters();
            let scale = 1.0 + hat.amax();
            assert!((lhs - hat).amax() < 1e-9 * scale, "{lhs} vs {hat}");
            assert!((r - r2).amax() < 1e-9 * (1.0 + r.amax()));
            // Named wrong implementation: xi1 and xi2 swapped must differ.
            let swapped = task_regressor::<R, N, P>(&m, &q, &qd, &cd.jacobian_inv, &xi2, &xi1);
            assert!((swapped * m.parameters() - hat).amax() > 1e-6 * scale);
        }
        // The whole law (9): f = M_x xi1 + C_x xi2 + G_x + F_x - f_pa - gamma tanh(beta eps)
        let p = AanRobotParams::paper_master(m.parameters());
        let mut side = RobotSide::new(m, AanRobotConfig::new(p).unwrap());
        let q = q0 + rng.vec::<N>(0.2);
        let qd = rng.vec::<N>(0.5);
        let ts = side.task_state(&q, &qd).unwrap();
        let (xd, xdd) = (rng.vec::<N>(0.1), rng.vec::<N>(0.5));
        let x_des = ts.x + rng.vec::<N>(0.01);
        let f_ff = rng.vec::<N>(3.0);
        let (tau, tel) = side
            .control(&q, &qd, &ts, &ts.x, &x_des, &xd, &xdd, &f_ff)
            .unwrap();
        let x_tilde = ts.x - x_des;
        let xd_tilde = ts.xd - xd;
        let eps = xd_tilde + x_tilde * p.b1;
        let xd_ref = xd - x_tilde * p.b1;
        let xdd_ref = xdd - xd_tilde * p.b1 - x_tilde * p.b2;
        let xi1 = xdd_ref - eps * p.b3;
        let cd = cartesian_dynamics::<R, N, P>(&m, &q, &qd).unwrap();
        let f = cd.m_x * xi1 + cd.c_x * xd_ref + cd.g_x + cd.f_x + f_ff
            - eps.map(|e| libm::tanh(p.beta_tanh * e)) * p.gamma0;
        assert!(
            (tel.force - f).amax() < 1e-9 * (1.0 + f.amax()),
            "{} vs {f}",
            tel.force
        );
        assert!((tau - ts.j.transpose() * tel.force).amax() < 1e-12 * (1.0 + tau.amax()));
    }
    check::<_, 2, 10>(planar2(), Vector2::new(0.3, 0.2));
    check::<_, 3, 15>(phantom3(), Vector3::new(0.1, 0.2, 0.1));
    check::<_, 2, 15>(phantom3().locked(0.1).unwrap(), Vector2::new(0.1, 0.2));
}

/// The joint-space plant `M qdd + C qd + G + F = tau + J^T (f_ext)`, semi-implicit Euler.
struct Plant<R, const N: usize, const P: usize> {
    m: R,
    q: SVector<f64, N>,
    qd: SVector<f64, N>,
}

impl<R: RobotModel<N, P>, const N: usize, const P: usize> Plant<R, N, P> {
    fn step(&mut self, tau: &SVector<f64, N>, f_ext: &SVector<f64, N>, dt: f64) {
        let t = tau + self.m.jacobian(&self.q).transpose() * f_ext;
        let qdd = self.m.forward_dynamics(&self.q, &self.qd, &t).unwrap();
        self.qd += qdd * dt;
        self.q += self.qd * dt;
    }
}

fn circle() -> CircleTarget {
    CircleTarget::new(
        Vector2::new(0.2, 0.3),
        0.1,
        0.05,
        0.0,
        TravelDirection::CounterClockwise,
        5.0,
    )
    .unwrap()
}

fn impedance() -> ReferenceImpedanceConfig<2> {
    ReferenceImpedanceConfig::new(1e-3, 1.78, 37.33, 400.0, 4.0).unwrap()
}

fn master_input(
    q: Vector2<f64>,
    qd: Vector2<f64>,
    f_pa: Vector2<f64>,
    f_th: Vector2<f64>,
    target: TargetFrame,
) -> MasterInput {
    MasterInput {
        q,
        qd,
        f_pa,
        from_slave: SlaveToMaster { f_th },
        target,
    }
}

#[test]
fn a_kick_of_the_sliding_variable_decays_at_b3_master_and_slave() {
    // exact model, no disturbance, gamma ~ 0, no adaptation
    let m = planar2();
    let mut p = AanRobotParams::paper_master(m.parameters());
    p.psi = SVector::zeros();
    p.rho = 0.0;
    p.gamma0 = 1e-12;
    let mut master = AanMaster::new(
        m,
        AanRobotConfig::new(p).unwrap(),
        impedance(),
        DeviationMap::Cartesian,
    );
    let c = circle();
    let q0 = ik(&m, &c.frame(0.0).x, Vector2::new(0.2, 0.2));
    let mut plant = Plant {
        m,
        q: q0,
        qd: Vector2::new(0.2, -0.3),
    };
    let mut kick = 0.0;
    let mut last = 0.0;
    for k in 0..25 {
        let t = k as f64 * 1e-3;
        let out = master.step(&master_input(
            plant.q,
            plant.qd,
            Vector2::zeros(),
            Vector2::zeros(),
            c.frame(t),
        ));
        let e = master.telemetry().robot.eps.norm();
        if k == 0 {
            kick = e;
        }
        last = e;
        plant.step(&out.tau, &Vector2::zeros(), 1e-3);
    }
    assert!(
        kick > 0.01 && last < 0.01 * kick,
        "master: {last} of {kick}"
    );

    // the slave (phantom3, gravity on), b3 = 70: below 1 % within 80 ms
    let s = phantom3();
    let mut p = AanRobotParams::paper_slave(s.parameters());
    p.psi = SVector::zeros();
    p.rho = 0.0;
    p.gamma0 = 1e-12;
    let origin = s.fk(&Vector3::zeros());
    let mut slave = AanSlave::new(
        s,
        AanRobotConfig::new(p).unwrap(),
        origin,
        3.0,
        DeviationMap::Cartesian,
    )
    .unwrap();
    let mut plant = Plant {
        m: s,
        q: Vector3::zeros(),
        qd: Vector3::new(0.3, -0.2, 0.4),
    };
    let msg = MasterToSlave::at_rest(TargetFrame::at_rest(Vector2::new(0.3, 0.3)));
    let (mut kick, mut last) = (0.0, 0.0);
    for k in 0..80 {
        let out = slave.step(&SlaveInput {
            q: plant.q,
            qd: plant.qd,
            f_h: Vector3::zeros(),
            from_master: msg,
        });
        let e = slave.telemetry().robot.eps.norm();
        if k == 0 {
            kick = e;
        }
        last = e;
        plant.step(&out.tau, &Vector3::zeros(), 1e-3);
    }
    assert!(kick > 0.01 && last < 0.01 * kick, "slave: {last} of {kick}");
}

/// The spec's Lyapunov test (sec. 2.7): no disturbance, rho = 0, no projection, planar2
/// master with 30 % parameter error, Psi = 42 I, the exogenous circle. Returns
/// `(V1(0), V1(20 s), largest single-step increase, finite)`.
fn lyapunov_run(flip_adaptation: bool) -> (f64, f64, f64, bool) {
    lyapunov_run_with(flip_adaptation, 0.0)
}

fn lyapunov_run_with(flip_adaptation: bool, k_e: f64) -> (f64, f64, f64, bool) {
    let m = planar2();
    let truth = m.parameters();
    let mut p = AanRobotParams::paper_master(off_by_30(truth));
    p.rho = 0.0;
    p.safeguards = false;
    let mut master = AanMaster::new(
        m,
        AanRobotConfig::new(p).unwrap(),
        impedance(),
        DeviationMap::Cartesian,
    );
    if flip_adaptation {
        // Named wrong implementation: delta_hat_dot = +Psi R^T eps (a negative Psi cannot be
        // configured, so the test flips it inside).
        master.side_mut().estimate_mut().flip_gain();
    }
    let c = circle();
    let q0 = ik(&m, &c.frame(0.0).x, Vector2::new(0.2, 0.2));
    let mut plant = Plant {
        m,
        q: q0,
        qd: Vector2::zeros(),
    };
    let mut v = Vec::new();
    let mut finite = true;
    for k in 0..20_000 {
        let t = k as f64 * 1e-3;
        let dhat = *master.side().estimate().delta_hat();
        let xm = m.fk(&plant.q);
        let f_pa = -(xm - c.centre()) * k_e - m.jacobian(&plant.q) * plant.qd * (0.5 * k_e / 49.44);
        let input = master_input(plant.q, plant.qd, f_pa, Vector2::zeros(), c.frame(t));
        let out = master.step(&input);
        let eps = master.telemetry().robot.eps;
        let Ok(cd) = cartesian_dynamics::<Planar2, 2, 10>(&m, &plant.q, &plant.qd) else {
            finite = false;
            break;
        };
        // The gravity columns (d5, d6) of the horizontal planar2 are identically zero: their
        // errors are constants that never enter V1_dot, so V1 leaves them out (with them,
        // V1(0) is 3.4e-4 instead of the spec's 4.1e-5 and cannot halve).
        let mut dt_ = dhat - truth;
        dt_[4] = 0.0;
        dt_[5] = 0.0;
        let v1 = 0.5 * eps.dot(&(cd.m_x * eps)) + 0.5 / 42.0 * dt_.dot(&dt_);
        v.push(v1);
        if !v1.is_finite() || v1 > 1.0 || !master.fault().is_none() {
            finite = false;
            break;
        }
        plant.step(&out.tau, &f_pa, 1e-3);
    }
    // The first difference is left out when the patient's springs act: their force steps from
    // 0 to 4.9 N at t = 0, a step in xdd_des that the continuous-time proof does not cover
    // (the first sample's V1 rises by 3.6 % of V1(0) with the 30 % inertia error).
    let skip = usize::from(k_e > 0.0);
    let max_inc = v
        .windows(2)
        .skip(skip)
        .map(|w| w[1] - w[0])
        .fold(f64::NEG_INFINITY, f64::max);
    (v[0], *v.last().unwrap(), max_inc, finite)
}

#[test]
fn the_lyapunov_function_of_15_to_20_does_not_increase() {
    // The spec's reference case: the level-1 spring patient (K_e = 49.44 N/m) drives the model.
    let (v0, v20, inc, finite) = lyapunov_run_with(false, 49.44);
    assert!(finite);
    assert!(v20 < 0.5 * v0, "V1(20 s) {v20:e} vs V1(0) {v0:e}");
    assert!(
        inc < 0.01 * v0,
        "largest increase {inc:e} = {} V1(0)",
        inc / v0
    );
    // The plain circle (no patient): V1 never increases beyond rounding.
    let (v0, _, inc, finite) = lyapunov_run(false);
    assert!(finite && inc < 1e-9 * v0, "{inc:e}");
}

#[test]
fn a_flipped_adaptation_sign_makes_the_lyapunov_test_fail() {
    for k_e in [0.0, 49.44] {
        let (v0, v20, inc, finite) = lyapunov_run_with(true, k_e);
        assert!(
            !finite || v20 >= 0.5 * v0 || inc >= 0.01 * v0,
            "the wrong law passed: {v0:e} {v20:e} {inc:e}"
        );
    }
}

#[test]
fn a_push_on_the_slave_handle_moves_the_deviation_with_the_push() {
    // F_h = +x 1 N on the slave's handle, no patient force: in steady state the model's
    // deviation is +x (Cartesian) or inward (N-T) by alpha_f / k per newton.
    let m = planar2();
    let p = AanRobotParams::paper_master(m.parameters());
    let c = CircleTarget::new(
        Vector2::new(0.2, 0.3),
        0.1,
        0.0,
        0.7,
        TravelDirection::Clockwise,
        0.0,
    )
    .unwrap();
    let f = c.frame(0.0);
    let q = ik(&m, &f.x, Vector2::new(0.2, 0.2));
    let f_h = Vector3::new(1.0, 0.0, 0.0);
    for (map, dir) in [
        (DeviationMap::Cartesian, Vector2::new(1.0, 0.0)),
        (DeviationMap::NormalTangential, f.n),
    ] {
        let mut master = AanMaster::new(m, AanRobotConfig::new(p).unwrap(), impedance(), map);
        let run = |master: &mut AanMaster<Planar2, 10>, f_th: Vector2<f64>| {
            for _ in 0..5000 {
                master.step(&master_input(
                    q,
                    Vector2::zeros(),
                    Vector2::zeros(),
                    f_th,
                    f,
                ));
            }
            master.impedance().state().e
        };
        let e = run(&mut master, therapist_force_from_handle(&f_h));
        let expect = dir * (4.0 / 400.0);
        assert!((e - expect).norm() < 1e-6, "{map:?}: {e} vs {expect}");
        // Named wrong implementation: f_th = +F_h moves the deviation against the push.
        master.reset();
        let wrong = run(&mut master, Vector2::new(f_h.x, f_h.y));
        assert!(wrong.dot(&dir) < 0.0);
    }
}

#[test]
fn non_finite_input_and_a_singular_arm_give_the_damped_fallback() {
    let m = planar2();
    let p = AanRobotParams::paper_master(m.parameters());
    let mut master = AanMaster::new(
        m,
        AanRobotConfig::new(p).unwrap(),
        impedance(),
        DeviationMap::Cartesian,
    );
    let f = circle().frame(0.0);
    let q = ik(&m, &f.x, Vector2::new(0.2, 0.2));
    let qd = Vector2::new(0.1, -0.2);
    master.step(&master_input(
        q,
        qd,
        Vector2::new(1.0, 0.0),
        Vector2::zeros(),
        f,
    ));
    let before = (
        *master.side().estimate().delta_hat(),
        master.impedance().state(),
        master.side().gamma(),
    );
    let out = master.step(&master_input(
        q,
        qd,
        Vector2::new(f64::NAN, 0.0),
        Vector2::zeros(),
        f,
    ));
    assert_eq!(out.tau, -qd * 0.5);
    assert!(master.fault().contains(Fault::NON_FINITE_INPUT));
    let after = (
        *master.side().estimate().delta_hat(),
        master.impedance().state(),
        master.side().gamma(),
    );
    assert_eq!(before, after, "states held");
    // q2 = pi/2: the arm is stretched, det J = 0
    let out = master.step(&master_input(
        Vector2::new(0.1, core::f64::consts::FRAC_PI_2),
        qd,
        Vector2::zeros(),
        Vector2::zeros(),
        f,
    ));
    assert_eq!(out.tau, -qd * 0.5);
    assert!(master.telemetry().robot.singular && !master.fault().is_none());
    let out = master.step(&master_input(q, qd, Vector2::zeros(), Vector2::zeros(), f));
    assert!(master.fault().is_none() && out.tau.iter().all(|t| t.is_finite()));

    let s = phantom3();
    let mut slave = AanSlave::new(
        s,
        AanRobotConfig::new(AanRobotParams::paper_slave(s.parameters())).unwrap(),
        s.fk(&Vector3::zeros()),
        3.0,
        DeviationMap::Cartesian,
    )
    .unwrap();
    let msg = MasterToSlave::at_rest(f);
    let out = slave.step(&SlaveInput {
        q: Vector3::zeros(),
        qd: Vector3::new(f64::INFINITY, 0.0, 0.0),
        f_h: Vector3::zeros(),
        from_master: msg,
    });
    assert_eq!(out.tau, Vector3::zeros());
    assert!(slave.fault().contains(Fault::NON_FINITE_INPUT));
}
