//! The benched paper laws and their inputs: one step of each law of \[aan\], \[lar\] and
//! \[mirror\] as `benches/aan.rs`, `benches/lar.rs`, `benches/mirror.rs`, the `laws` group of
//! `benches/peers.rs` and the flop counter (`examples/count_flops.rs`) run it, so that all of
//! them step the same law on the same inputs.
//!
//! Each function returns the law and a cycle of 8 inputs (step `k` takes input `k & 7`).

use nalgebra::{Matrix1, Matrix2, SVector, Vector1, Vector2, Vector3};
use telerehab_core::adaptive::{
    AanMaster, AanRobotConfig, AanRobotParams, AanSlave, MasterInput, MasterToSlave, SlaveInput,
    SlaveToMaster,
};
use telerehab_core::control::dfr::{Dfr, DfrConfig, DfrInput};
use telerehab_core::control::ndob::{Discretisation, NdobConfig};
use telerehab_core::control::replay_impedance::{ReplayConfig, ReplayImpedance, ReplayInput};
use telerehab_core::robot::{Handle1, Handle1Params, Phantom3, Planar2, RobotModel};
use telerehab_core::therapy::{
    CircleTarget, DeviationMap, GuidanceFixture, GvfConfig, ReferenceImpedanceConfig, TargetFrame,
    TravelDirection,
};
use telerehab_sim::robot::{phantom3_model, planar2_model};
use telerehab_sim::runner::aan::off_by;
use telerehab_sim::runner::lar::PlanarSlaveModel;

/// Newton inverse kinematics of the bench's start points.
fn ik<R: RobotModel<N, P>, const N: usize, const P: usize>(
    m: &R,
    x: &SVector<f64, N>,
    q0: SVector<f64, N>,
) -> SVector<f64, N> {
    let mut q = q0;
    for _ in 0..60 {
        q += m.jacobian(&q).try_inverse().unwrap() * (x - m.fk(&q));
    }
    q
}

/// Eight samples along the \[aan\] bench's circle (centre (0.2, 0.3) m, radius 0.1 m).
fn aan_frames() -> [TargetFrame; 8] {
    let target = CircleTarget::new(
        Vector2::new(0.2, 0.3),
        0.1,
        0.05,
        0.0,
        TravelDirection::CounterClockwise,
        5.0,
    )
    .unwrap();
    core::array::from_fn(|k| target.frame(6.0 + 0.7 * k as f64))
}

/// The \[aan\] master on `planar2` (N = 2, P = 10), its parameter estimate 30 % off, and its
/// inputs: the master 11 mm inside the circle (level 1's deviation).
pub fn aan_master() -> (AanMaster<Planar2, 10>, [MasterInput; 8]) {
    let mm = planar2_model().unwrap();
    let frames = aan_frames();
    let inputs: [MasterInput; 8] = core::array::from_fn(|k| {
        let f = frames[k];
        let x = f.x + f.n * 0.011;
        MasterInput {
            q: ik(&mm, &x, Vector2::new(0.3, 0.2)),
            qd: Vector2::new(0.05, -0.1 + 0.02 * k as f64),
            f_pa: f.n * 4.4,
            from_slave: SlaveToMaster {
                f_th: Vector2::new(0.1, -0.05 * k as f64),
            },
            target: f,
        }
    });
    let imp = ReferenceImpedanceConfig::new(1e-3, 1.78, 37.33, 400.0, 4.0).unwrap();
    let pm = AanRobotParams::paper_master(off_by(mm.parameters(), 0.3));
    let master = AanMaster::new(
        mm,
        AanRobotConfig::new(pm).unwrap(),
        imp,
        DeviationMap::Cartesian,
    );
    (master, inputs)
}

/// The \[aan\] slave on `phantom3` (N = 3, P = 15), its parameter estimate 30 % off, and its
/// inputs (small joint motions around home, the master's samples along the circle).
pub fn aan_slave() -> (AanSlave<Phantom3, 3, 15>, [SlaveInput<3>; 8]) {
    let sm = phantom3_model().unwrap();
    let frames = aan_frames();
    let inputs: [SlaveInput<3>; 8] = core::array::from_fn(|k| {
        let f = frames[k];
        let s = k as f64 - 3.5;
        SlaveInput {
            q: Vector3::new(0.02 * s, -0.01 * s, 0.015 * s),
            qd: Vector3::new(0.01, -0.02 * s, 0.005),
            f_h: Vector3::new(0.2, -0.1, 0.0),
            from_master: MasterToSlave {
                x_m: f.x + f.n * 0.011,
                xd_m: f.xd,
                e_dd: Vector2::new(0.01, -0.02),
                target: f,
            },
        }
    });
    let mut ps = AanRobotParams::paper_slave(off_by(sm.parameters(), 0.3));
    ps.gamma_max = 0.2;
    let origin = sm.fk(&Vector3::zeros());
    let slave = AanSlave::new(
        sm,
        AanRobotConfig::new(ps).unwrap(),
        origin,
        3.0,
        DeviationMap::Cartesian,
    )
    .unwrap();
    (slave, inputs)
}

/// The \[lar\] 1-DOF replay impedance control with the NDOB (sec. V.A: the consistent `Z_d`
/// of Table I, `M^` 0.15 kg m^2, beta 1050, zeta 0, exact ZOH), dt 1 ms, and its inputs.
pub fn replay_ndob_n1() -> (ReplayImpedance<1, 3, Handle1>, [ReplayInput<1>; 8]) {
    let dt = 1e-3;
    let ob = NdobConfig::from_bounds(0.0, 1050.0, 0.15, dt)
        .unwrap()
        .with_discretisation(Discretisation::ZohExact);
    let cfg = ReplayConfig::new(
        Matrix1::new(4.2),
        Matrix1::new(107.78),
        Matrix1::new(2505.59),
        dt,
        5.0,
        Vector1::zeros(),
        Some(ob),
    )
    .unwrap();
    let model = Handle1::new(Handle1Params {
        lever: 0.2667,
        inertia: 0.15,
        damping: 0.0,
        coulomb: 0.0,
        v_coulomb: 0.01,
        min_dexterity: 1e-3,
    })
    .unwrap();
    let inputs: [ReplayInput<1>; 8] = core::array::from_fn(|k| ReplayInput {
        theta: Vector1::new(1e-3 * k as f64),
        f_p: Vector1::new(2.0 + 0.3 * k as f64),
    });
    (ReplayImpedance::new(cfg, model), inputs)
}

/// The \[lar\] 2-DOF replay impedance control with the NDOB (sec. V.B: `M^_s` of eq. (61),
/// (zeta, beta, sigma2) = (10, 50, 10)), dt 1 ms, and its inputs.
pub fn replay_ndob_n2() -> (ReplayImpedance<2, 3, PlanarSlaveModel>, [ReplayInput<2>; 8]) {
    let dt = 1e-3;
    let m_s = Matrix2::new(1.35, 0.086, 0.086, 0.086);
    let ob = NdobConfig::from_bounds(10.0, 50.0, 10.0, dt).unwrap();
    let cfg = ReplayConfig::new(
        Matrix2::from_diagonal(&Vector2::new(13.89, 4.9)),
        Matrix2::from_diagonal(&Vector2::new(93.35, 46.97)),
        Matrix2::from_diagonal(&Vector2::new(3126.9, 366.7)),
        dt,
        5.0,
        Vector2::zeros(),
        Some(ob),
    )
    .unwrap();
    let law = ReplayImpedance::new(
        cfg,
        PlanarSlaveModel {
            l: [0.254, 0.2667],
            m_hat: m_s,
        },
    );
    let inputs: [ReplayInput<2>; 8] = core::array::from_fn(|k| ReplayInput {
        theta: Vector2::new(1e-3 * k as f64, -5e-4 * k as f64),
        f_p: Vector2::new(2.0 + 0.3 * k as f64, -1.0),
    });
    (law, inputs)
}

/// Eight DFR samples of `N` joints: small master/slave angles and velocities that differ
/// (so the PD acts), a patient force, and the master Jacobian `j_m`.
fn dfr_inputs<const N: usize>(j_m: nalgebra::SMatrix<f64, N, N>) -> [DfrInput<N>; 8] {
    core::array::from_fn(|k| {
        let s = k as f64 - 3.5;
        DfrInput {
            theta_m: SVector::from_fn(|i, _| 0.01 * s + 0.002 * i as f64),
            omega_m: SVector::from_fn(|i, _| 0.05 - 0.01 * s * (i + 1) as f64),
            theta_s: SVector::from_fn(|i, _| 0.009 * s - 0.001 * i as f64),
            omega_s: SVector::from_fn(|i, _| 0.04 - 0.012 * s + 0.003 * i as f64),
            f_p: SVector::from_fn(|i, _| 2.0 + 0.3 * s - i as f64),
            j_m,
        }
    })
}

/// The \[lar\] 1-DOF DFR teleoperator (`lar-1dof`: K_f 0.5, K_p 1285.03 N m/rad, K_v 36.72
/// N m s/rad, Q = 1, J_m = l_m = 0.2667 m) and its inputs.
pub fn dfr_n1() -> (Dfr<1>, [DfrInput<1>; 8]) {
    let cfg = DfrConfig::new(
        Vector1::new(0.5),
        Vector1::new(1285.03),
        Vector1::new(36.72),
        Matrix1::new(1.0),
    )
    .unwrap();
    (Dfr::new(cfg), dfr_inputs(Matrix1::new(0.2667)))
}

/// The \[lar\] 2-DOF DFR teleoperator (the planar pair, sec. V.B: K_f 0.3, K_p (4629.5,
/// 1468.61), K_v (57.87, 18.36), Q = [1 0; -1 1], J_m = diag(-0.254, 0.2667)) and its inputs.
pub fn dfr_n2() -> (Dfr<2>, [DfrInput<2>; 8]) {
    let cfg = DfrConfig::new(
        Vector2::new(0.3, 0.3),
        Vector2::new(4629.5, 1468.61),
        Vector2::new(57.87, 18.36),
        Matrix2::new(1.0, 0.0, -1.0, 1.0),
    )
    .unwrap();
    (
        Dfr::new(cfg),
        dfr_inputs(Matrix2::new(-0.254, 0.0, 0.0, 0.2667)),
    )
}

/// One GVF bench input `(x_des, x)` (m).
pub type GvfInput = (Vector2<f64>, Vector2<f64>);

/// The \[mirror\] GVF (2 DOF, tolerance 5 mm, stiffness 350..400 N/m) and its inputs
/// `(x_des, x)` (m); the bench requests 375 N/m.
pub fn gvf_n2() -> (GuidanceFixture<2>, [GvfInput; 8]) {
    let inputs: [GvfInput; 8] = core::array::from_fn(|k| {
        let s = k as f64;
        (
            Vector2::new(0.01 * s, -0.005 * s),
            Vector2::new(0.012 * s - 0.02, 0.004),
        )
    });
    (
        GuidanceFixture::<2>::new(GvfConfig::new(0.005, 350.0, 400.0).unwrap()),
        inputs,
    )
}

/// The stiffness the GVF bench requests (N/m).
pub const GVF_KAPPA_REQUEST: f64 = 375.0;
