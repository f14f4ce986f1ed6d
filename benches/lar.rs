//! Loop latency of the learn-and-replay pieces of \[lar\]: one sample of the identifier's
//! streaming least squares (eq. 27), the full identification of one push (pre-filter, onsets,
//! the window search over 91 windows), one impedance-control step with the NDOB (1 and 2 DOF,
//! eqs. 37-43 with A.1-A.8 in the discrete form), and one simulated second of `lar-replay`.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use telerehab::paper_laws;
use telerehab_core::Law;
use telerehab_core::control::ndob::Discretisation;
use telerehab_core::ident::{IdentConfig, IdentScratch, MbkAccumulator, identify_axis};
use telerehab_sim::reproductions::find;
use telerehab_sim::reproductions::lar::replay_plant;
use telerehab_sim::rng::Rng;
use telerehab_sim::runner::lar::{ReplayMode, push_force, pushes};
use telerehab_sim::scenario::Scenario;

/// One push on the paper's therapist arm (1.92 kg, 55.54 N s/m, 1454.52 N/m): a 2 s record at
/// 1 kHz, the robot's smooth 20 N pulse from 0.5 s (semi-implicit Euler at 0.1 ms).
fn one_push() -> (Vec<f64>, Vec<f64>) {
    let (m, b, k) = (1.92, 55.54, 1454.52);
    let (mut x, mut v) = (0.0f64, 0.0f64);
    let (mut p, mut f) = (Vec::new(), Vec::new());
    for i in 0..2000 {
        for s in 0..10 {
            let t = (i * 10 + s) as f64 * 1e-4;
            let u = if (0.5..1.1).contains(&t) {
                20.0 * (std::f64::consts::PI * (t - 0.5) / 0.6).sin().powi(2)
            } else {
                0.0
            };
            v += 1e-4 * (u - b * v - k * x) / m;
            x += 1e-4 * v;
        }
        let t = i as f64 * 1e-3;
        let u = if (0.5..1.1).contains(&t) {
            20.0 * (std::f64::consts::PI * (t - 0.5) / 0.6).sin().powi(2)
        } else {
            0.0
        };
        p.push(x);
        // The hand's force on the handle: f = -(M x'' + B x' + K x) = -u.
        f.push(-u);
    }
    (p, f)
}

fn ident(c: &mut Criterion) {
    let phis: [([f64; 3], f64); 8] = core::array::from_fn(|k| {
        let s = k as f64;
        ([0.1 * s - 0.3, 0.01 * s, 1e-3 * s], 2.0 - 0.5 * s)
    });
    let mut acc = MbkAccumulator::new();
    let mut k = 0usize;
    c.bench_function("lar_ls_add_sample", |b| {
        b.iter(|| {
            let (phi, y) = phis[k & 7];
            k = k.wrapping_add(1);
            black_box(acc.add(black_box(phi), black_box(y)))
        })
    });
    c.bench_function("lar_ls_solve_with_vaf", |b| {
        b.iter(|| {
            let fit = black_box(&acc).solve();
            black_box(fit.map(|f| telerehab_core::ident::vaf(&f)))
        })
    });
    let (p, f) = one_push();
    let cfg = IdentConfig::paper(1e-3).unwrap();
    let n = p.len();
    let mut bufs = vec![vec![0.0; n]; 5];
    let mut onsets = vec![0usize; 8];
    c.bench_function("lar_identify_one_push_2s", |b| {
        b.iter(|| {
            let [a, bb, cc, d, e] = &mut bufs[..] else {
                unreachable!()
            };
            let mut s = IdentScratch {
                p: a,
                f: bb,
                v: cc,
                a: d,
                power: e,
                onsets: &mut onsets,
            };
            let id = identify_axis(black_box(&p), black_box(&f), &cfg, &mut s).unwrap();
            black_box(id.theta())
        })
    });
}

fn control(c: &mut Criterion) {
    // The set-ups are shared with benches/peers.rs and the flop counter (telerehab::paper_laws).
    let (mut law, in1) = paper_laws::replay_ndob_n1();
    let mut k = 0usize;
    c.bench_function("lar_replay_step_ndob_n1", |b| {
        b.iter(|| {
            let u = law.step(black_box(&in1[k & 7]));
            k = k.wrapping_add(1);
            black_box(u)
        })
    });
    let (mut law2, in2) = paper_laws::replay_ndob_n2();
    c.bench_function("lar_replay_step_ndob_n2", |b| {
        b.iter(|| {
            let u = law2.step(black_box(&in2[k & 7]));
            k = k.wrapping_add(1);
            black_box(u)
        })
    });
}

fn one_second(c: &mut Criterion) {
    let Scenario::Lar(s) = find("lar-replay").unwrap().load().unwrap() else {
        unreachable!("lar-replay is a lar scenario")
    };
    let dt = s.teleop.dt;
    let n = (s.replay.duration / dt) as usize;
    let ps = pushes(&s.patient, s.replay.duration, s.replay.seed);
    let f_star = push_force(&ps, dt, n);
    // The second that starts with the first push.
    let k0 = ((ps[0].start / dt) as usize).min(n.saturating_sub(1000));
    let window = &f_star[k0..k0 + 1000];
    let plant = replay_plant(&s);
    c.bench_function("lar_replay_one_simulated_second", |b| {
        b.iter(|| {
            let mut rng = Rng::new(11);
            let rec = plant
                .run(
                    (4.2, 107.78, 2505.59),
                    ReplayMode::Dob(Discretisation::ZohExact),
                    black_box(window),
                    &mut rng,
                )
                .unwrap();
            black_box(rec.p_s.len())
        })
    });
}

criterion_group!(benches, ident, control, one_second);
criterion_main!(benches);
