//! Loop latency of the assist-as-needed laws of \[aan\]: one master step (planar2, N = 2,
//! P = 10) and one slave step (phantom3, N = 3, P = 15), each with its Cartesian regressor,
//! and one simulated second of `aan-levels` (level 1: both rapier plants, both controllers,
//! the humans and the disturbances at 1 kHz).

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use telerehab::paper_laws;
use telerehab_core::Law;
use telerehab_sim::reproductions::find;
use telerehab_sim::robot::Integrator;
use telerehab_sim::runner::aan::{simulate_run, simulate_run_with};
use telerehab_sim::scenario::Scenario;

fn laws(c: &mut Criterion) {
    // The set-ups are shared with benches/peers.rs and the flop counter (telerehab::paper_laws).
    let (mut master, master_in) = paper_laws::aan_master();
    let mut k = 0usize;
    c.bench_function("aan_master_step_planar2_n2", |b| {
        b.iter(|| {
            let i = &master_in[k & 7];
            k = k.wrapping_add(1);
            black_box(master.step(black_box(i)))
        })
    });
    let (mut slave, slave_in) = paper_laws::aan_slave();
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
