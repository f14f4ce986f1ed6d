//! Robot models and plants: the 2-DOF robot's M, C, G and regressor (target <= 150 ns), one
//! rapier step of the 2-DOF robot, one step of each robot with each plant integrator
//! (rapier's pipeline, the own Euler and RK4), and one simulated second of `mtdpc-htr` (both
//! plants, the patient and therapist models, the delayed channels and the M-TDPC; target
//! <= 10 ms) with the default integrator and with rapier's.

use criterion::{BatchSize, Criterion, criterion_group, criterion_main};
use nalgebra::{Vector2, Vector3};
use std::hint::black_box;
use telerehab::bench_inputs::{htr_scenario, moving_plant_with, plant_inputs};
use telerehab_core::robot::RobotModel;
use telerehab_sim::robot::{Device, Integrator, planar2_model};
use telerehab_sim::runner::HtrSim;

fn models(c: &mut Criterion) {
    let m = planar2_model().unwrap();
    let q = Vector2::new(0.3, -0.4);
    let qd = Vector2::new(0.5, 1.0);
    let a = Vector2::new(2.0, -1.0);
    let v = Vector2::new(0.4, 0.9);
    let mut g = c.benchmark_group("planar2");
    g.bench_function("m_c_g_and_regressor", |b| {
        b.iter(|| {
            let (q, qd) = (black_box(&q), black_box(&qd));
            let mm = m.mass_matrix(q);
            let cc = m.coriolis(q, qd);
            let gg = m.gravity(q);
            let r = m.regressor(q, qd, black_box(&a), black_box(&v));
            black_box((mm, cc, gg, r))
        })
    });
    g.bench_function("regressor", |b| {
        b.iter(|| black_box(m.regressor(black_box(&q), black_box(&qd), &a, &v)))
    });
    g.bench_function("cartesian_dynamics", |b| {
        b.iter(|| {
            black_box(telerehab_core::robot::cartesian_dynamics(
                &m,
                black_box(&q),
                black_box(&qd),
            ))
        })
    });
    g.finish();
}

fn rapier(c: &mut Criterion) {
    let mut arm = moving_plant_with(Device::Planar2, Integrator::Rapier);
    let tau = plant_inputs(Device::Planar2).tau;
    let mut g = c.benchmark_group("rapier");
    g.bench_function("planar2_step_1khz", |b| {
        b.iter(|| {
            arm.step(black_box(&tau), black_box(Vector3::new(1.0, 0.5, 0.0)))
                .unwrap()
        })
    });
    g.finish();
}

/// One 1 kHz step of each shipped robot with each integrator, side by side.
fn plant_integrators(c: &mut Criterion) {
    let mut g = c.benchmark_group("plant_step");
    for d in Device::ALL {
        for integrator in [Integrator::Rapier, Integrator::Euler, Integrator::Rk4] {
            let mut arm = moving_plant_with(d, integrator);
            let tau = plant_inputs(d).tau;
            let id = format!("{}/{}", d.name(), format!("{integrator:?}").to_lowercase());
            g.bench_function(id, |b| {
                b.iter(|| {
                    arm.step(black_box(&tau), black_box(Vector3::new(1.0, 0.5, 0.0)))
                        .unwrap()
                })
            });
        }
    }
    g.finish();
}

fn htr_second(c: &mut Criterion) {
    let s = htr_scenario();
    let steps = (1.0 / s.dt).round() as usize;
    let mut g = c.benchmark_group("mtdpc_htr");
    g.sample_size(20);
    g.bench_function("one_simulated_second", |b| {
        b.iter_batched(
            || HtrSim::new(&s).unwrap(),
            |mut sim| {
                for _ in 0..steps {
                    black_box(sim.step().unwrap());
                }
                sim
            },
            BatchSize::LargeInput,
        )
    });
    // The same second with both plants on rapier's pipeline (the default before issue 17).
    g.bench_function("one_simulated_second_rapier", |b| {
        b.iter_batched(
            || HtrSim::with_integrator(&s, Integrator::Rapier).unwrap(),
            |mut sim| {
                for _ in 0..steps {
                    black_box(sim.step().unwrap());
                }
                sim
            },
            BatchSize::LargeInput,
        )
    });
    g.finish();
}

criterion_group!(benches, models, rapier, plant_integrators, htr_second);
criterion_main!(benches);
