//! Loop latency of the assist-as-needed laws of \[aan\]: one master step (planar2, N = 2,
//! P = 10) and one slave step (phantom3, N = 3, P = 15), each with its Cartesian regressor,
//! and one simulated second of `aan-levels` (level 1: both rapier plants, both controllers,
//! the humans and the disturbances at 1 kHz).

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::{SVector, Vector2, Vector3};
use telerehab_core::Law;
use telerehab_core::adaptive::{
    AanMaster, AanRobotConfig, AanRobotParams, AanSlave, MasterInput, MasterToSlave, SlaveInput,
    SlaveToMaster,
};
use telerehab_core::robot::RobotModel;
use telerehab_core::therapy::{
    CircleTarget, DeviationMap, ReferenceImpedanceConfig, TargetFrame, TravelDirection,
};
use telerehab_sim::reproductions::find;
use telerehab_sim::robot::{Integrator, phantom3_model, planar2_model};
use telerehab_sim::runner::aan::{off_by, simulate_run, simulate_run_with};
use telerehab_sim::scenario::Scenario;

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

fn laws(c: &mut Criterion) {
    let mm = planar2_model().unwrap();
    let sm = phantom3_model().unwrap();
    let target = CircleTarget::new(
        Vector2::new(0.2, 0.3),
        0.1,
        0.05,
        0.0,
        TravelDirection::CounterClockwise,
        5.0,
    )
    .unwrap();
    // eight samples along the circle, the master 11 mm inside it (level 1's deviation)
    let frames: [TargetFrame; 8] = core::array::from_fn(|k| target.frame(6.0 + 0.7 * k as f64));
    let master_in: [MasterInput; 8] = core::array::from_fn(|k| {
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
    let slave_in: [SlaveInput<3>; 8] = core::array::from_fn(|k| {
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
    let imp = ReferenceImpedanceConfig::new(1e-3, 1.78, 37.33, 400.0, 4.0).unwrap();
    let pm = AanRobotParams::paper_master(off_by(mm.parameters(), 0.3));
    let mut master = AanMaster::new(
        mm,
        AanRobotConfig::new(pm).unwrap(),
        imp,
        DeviationMap::Cartesian,
    );
    let mut k = 0usize;
    c.bench_function("aan_master_step_planar2_n2", |b| {
        b.iter(|| {
            let i = &master_in[k & 7];
            k = k.wrapping_add(1);
            black_box(master.step(black_box(i)))
        })
    });
    let mut ps = AanRobotParams::paper_slave(off_by(sm.parameters(), 0.3));
    ps.gamma_max = 0.2;
    let origin = sm.fk(&Vector3::zeros());
    let mut slave = AanSlave::new(
        sm,
        AanRobotConfig::new(ps).unwrap(),
        origin,
        3.0,
        DeviationMap::Cartesian,
    )
    .unwrap();
    c.bench_function("aan_slave_step_phantom3_n3", |b| {
        b.iter(|| {
            let i = &slave_in[k & 7];
            k = k.wrapping_add(1);
            black_box(slave.step(black_box(i)))
        })
    });
}

fn one_second(c: &mut Criterion) {
    let Scenario::Aan(s) = find("aan-levels").unwrap().load().unwrap() else {
        unreachable!("aan-levels is an aan scenario")
    };
    let mut run = s.runs[0].clone();
    run.duration = Some(1.0);
    c.bench_function("aan_levels_one_simulated_second", |b| {
        b.iter(|| black_box(simulate_run(black_box(&s), &run).unwrap().samples.len()))
    });
    // The same second with both plants on rapier's pipeline (the default before issue 17).
    c.bench_function("aan_levels_one_simulated_second_rapier", |b| {
        b.iter(|| {
            black_box(
                simulate_run_with(black_box(&s), &run, Integrator::Rapier)
                    .unwrap()
                    .samples
                    .len(),
            )
        })
    });
}

criterion_group!(benches, laws, one_second);
criterion_main!(benches);
