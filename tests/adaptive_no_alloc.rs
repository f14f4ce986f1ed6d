//! A counting global allocator proves that the assist-as-needed laws of \[aan\]
//! (`telerehab_core::adaptive` master and slave, the reference impedance, the mappings, the
//! circle target) allocate nothing per step, with good, non-finite and singular input.

mod common;

use common::bytes_allocated_by;
use nalgebra::{Vector2, Vector3};
use telerehab_core::Law;
use telerehab_core::adaptive::{
    AanMaster, AanRobotConfig, AanRobotParams, AanSlave, MasterInput, SlaveInput, SlaveToMaster,
};
use telerehab_core::robot::{Phantom3, Phantom3Params, Planar2, Planar2Params, RobotModel};
use telerehab_core::therapy::{
    CircleTarget, DeviationMap, ReferenceImpedanceConfig, TravelDirection,
};

#[test]
fn aan_master_and_slave_steps_allocate_nothing() {
    let m = Planar2::new(Planar2Params::rehab_robot()).unwrap();
    let s = Phantom3::new(Phantom3Params::premium_like()).unwrap();
    let imp = ReferenceImpedanceConfig::new(1e-3, 1.78, 37.33, 400.0, 4.0).unwrap();
    let mut master = AanMaster::new(
        m,
        AanRobotConfig::new(AanRobotParams::paper_master(m.parameters())).unwrap(),
        imp,
        DeviationMap::NormalTangential,
    );
    let mut slave = AanSlave::new(
        s,
        AanRobotConfig::new(AanRobotParams::paper_slave(s.parameters())).unwrap(),
        s.fk(&Vector3::zeros()),
        3.0,
        DeviationMap::NormalTangential,
    )
    .unwrap();
    let c = CircleTarget::new(
        Vector2::new(0.2, 0.3),
        0.1,
        0.05,
        0.0,
        TravelDirection::Clockwise,
        5.0,
    )
    .unwrap();
    let n = bytes_allocated_by(|| {
        for k in 0..300 {
            let t = k as f64 * 1e-3;
            let bad = if k % 50 == 7 { f64::NAN } else { 0.0 };
            let q2 = if k % 50 == 9 {
                Vector2::new(0.1, std::f64::consts::FRAC_PI_2)
            } else {
                Vector2::new(0.4 + 0.01 * t, 0.3)
            };
            let out = master.step(&MasterInput {
                q: q2,
                qd: Vector2::new(0.01, -0.02),
                f_pa: Vector2::new(1.0 + bad, -2.0),
                from_slave: SlaveToMaster {
                    f_th: Vector2::new(0.1, 0.0),
                },
                target: c.frame(t),
            });
            let so = slave.step(&SlaveInput {
                q: Vector3::new(0.01 * t, 0.1, 0.0),
                qd: Vector3::new(0.0, 0.01, bad),
                f_h: Vector3::new(0.2, 0.0, 0.0),
                from_master: out.to_slave,
            });
            std::hint::black_box((out, so, master.telemetry(), slave.telemetry()));
        }
    });
    assert_eq!(n, 0, "{n} bytes allocated");
}
