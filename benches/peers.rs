//! The Rust side of `scripts/bench-peers`: what is compared with the peers and the scaling
//! tables (criterion medians; the script reads `target/criterion/*/new/estimates.json`).
//!
//! Measured in the benchmark thread's CPU time (`CLOCK_THREAD_CPUTIME_ID`), not wall time:
//! on a shared machine the wall clock also counts the time the thread waits for a core, and
//! the MuJoCo side is measured the same way (`time.thread_time`). Everything here is
//! single-threaded compute.
//!
//! - `laws/<name>`: one step of each core law, the inputs and laws of `benches/passivity.rs`
//!   and `benches/reflection.rs`; `htr/one_simulated_second` as in `benches/robot.rs` (all
//!   from `telerehab::bench_inputs`, the shared test-support crate).
//! - `plant/<robot>`: one rapier step of each shipped robot with the MuJoCo side's inputs
//!   (constant joint torques from the same moving initial state, reset every 20 000 steps as
//!   MuJoCo's rollout is), so the ratio to `mj_step` compares the same work.
//! - `laws/<paper law>`: one step of the laws of \[aan\], \[lar\] and \[mirror\] with the
//!   inputs of `benches/aan.rs`, `benches/lar.rs` and `benches/mirror.rs`
//!   (`telerehab::paper_laws`).
//! - `floor/fma_<k>`: `k` dependent fused multiply-adds (`2 k` flops) on an input read the way
//!   the law benches read theirs: the "flop floor" of a law of `2 k` flops on this machine;
//!   one `k = ceil(flops / 2)` per law of `benches/law_flops.json` (`scripts/count-flops`).
//! - `closed_loop/dof<n>`: one simulated second (1 kHz) of a closed loop on a rapier robot of
//!   `n` joints (`handle1`, `planar2`, `phantom3`): the patient's hand (a voluntary force and
//!   a limb damping), an M-TDPC on the end-effector port, a 50 ms delayed channel each way and
//!   a virtual therapist (a spring-damper on the delayed velocity's integral) at the far end.
//!   `dof2` is the "2-DOF closed loop"; `sites<s>` steps `s` such planar2 loops.
//! - `plant_option/<robot>_<euler|rk4>`: the option the issue asks to measure, a fixed-step
//!   ODE integrator on reduced coordinates: `qdd = M(q)^-1 (tau - C qd - G - friction)` from
//!   the analytic core model built from the same URDF (the model the rapier-vs-analytic tests
//!   compare with), semi-implicit Euler or classic RK4, same inputs and resets as `plant/`.
//! - `l1/order<n>`: the certified L1 norm of an `n`-th order system with lightly damped poles.

use std::hint::black_box;
use std::time::Duration;

use criterion::measurement::{Measurement, ValueFormatter};
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use nalgebra::{Vector1, Vector2};
use telerehab::bench_inputs::{
    PlantInputs, augmented, htr_scenario, moving_plant, moving_plant_with, mtdpc_n1, mtdpc_n2,
    observer, plant_inputs, port_inputs, projection, reflection_inputs, tdpc_n1,
};
use telerehab::paper_laws;
use telerehab_core::Law;
use telerehab_sim::runner::HtrSim;

/// The calling thread's CPU time.
struct ThreadCpu;

fn thread_cpu_now() -> Duration {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: a valid clock id and a valid out-pointer.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    if rc != 0 {
        return Duration::ZERO;
    }
    Duration::new(ts.tv_sec as u64, ts.tv_nsec as u32)
}

struct NsFormatter;
impl ValueFormatter for NsFormatter {
    fn scale_values(&self, _typical: f64, _values: &mut [f64]) -> &'static str {
        "ns"
    }
    fn scale_throughputs(
        &self,
        _typical: f64,
        _throughput: &Throughput,
        _values: &mut [f64],
    ) -> &'static str {
        "ns"
    }
    fn scale_for_machines(&self, _values: &mut [f64]) -> &'static str {
        "ns"
    }
}

impl Measurement for ThreadCpu {
    type Intermediate = Duration;
    type Value = Duration;
    fn start(&self) -> Duration {
        thread_cpu_now()
    }
    fn end(&self, i: Duration) -> Duration {
        thread_cpu_now().saturating_sub(i)
    }
    fn add(&self, a: &Duration, b: &Duration) -> Duration {
        *a + *b
    }
    fn zero(&self) -> Duration {
        Duration::ZERO
    }
    fn to_f64(&self, v: &Duration) -> f64 {
        v.as_nanos() as f64
    }
    fn formatter(&self) -> &dyn ValueFormatter {
        &NsFormatter
    }
}

type C = Criterion<ThreadCpu>;
use nalgebra::{SVector, Vector3};
use telerehab_core::passivity::{Mtdpc, MtdpcConfig};
use telerehab_core::robot::RobotModel;
use telerehab_core::stability::{TransferFunction, l1_norm};
use telerehab_sim::network::{Channel, ChannelConfig, DelayProfile};
use telerehab_sim::robot::{
    Device, Integrator, MultibodyArm, handle1_model, phantom3_model, planar2_model,
};

/// Steps per rollout, as on the MuJoCo side.
const ROLLOUT: u64 = 20_000;

fn plant(c: &mut C) {
    plant_group(c, "plant", None);
    // rapier's pipeline, the plant's integrator before issue 17, in the same run.
    plant_group(c, "plant_rapier", Some(Integrator::Rapier));
}

fn plant_group(c: &mut C, name: &str, integrator: Option<Integrator>) {
    let mut g = c.benchmark_group(name);
    for d in Device::ALL {
        let mut arm = match integrator {
            Some(i) => moving_plant_with(d, i),
            None => moving_plant(d),
        };
        let PlantInputs { q0, qd0, tau } = plant_inputs(d);
        g.bench_function(d.name(), |b| {
            b.iter_custom(|iters| {
                let mut total = Duration::ZERO;
                let mut left = iters;
                while left > 0 {
                    let n = left.min(ROLLOUT);
                    arm.set_state(&q0, &qd0).unwrap();
                    let t0 = thread_cpu_now();
                    for _ in 0..n {
                        black_box(arm.step(black_box(&tau), Vector3::zeros()).unwrap());
                    }
                    total += thread_cpu_now().saturating_sub(t0);
                    left -= n;
                }
                total
            })
        });
    }
    g.finish();
}

/// Joint accelerations of the reduced-coordinate model (rad/s^2).
fn qdd<M: RobotModel<N, P>, const N: usize, const P: usize>(
    m: &M,
    q: &SVector<f64, N>,
    qd: &SVector<f64, N>,
    tau: &SVector<f64, N>,
) -> SVector<f64, N> {
    let rhs = tau - m.coriolis(q, qd) * qd - m.gravity(q) - m.friction(qd);
    m.mass_matrix(q)
        .cholesky()
        .map_or(SVector::zeros(), |c| c.solve(&rhs))
}

fn option_step<M: RobotModel<N, P>, const N: usize, const P: usize>(
    m: &M,
    rk4: bool,
    x: &mut (SVector<f64, N>, SVector<f64, N>),
    tau: &SVector<f64, N>,
) {
    let h = 1e-3;
    let (q, qd) = *x;
    if rk4 {
        let k1 = (qd, qdd(m, &q, &qd, tau));
        let (q2, v2) = (q + k1.0 * (h / 2.0), qd + k1.1 * (h / 2.0));
        let k2 = (v2, qdd(m, &q2, &v2, tau));
        let (q3, v3) = (q + k2.0 * (h / 2.0), qd + k2.1 * (h / 2.0));
        let k3 = (v3, qdd(m, &q3, &v3, tau));
        let (q4, v4) = (q + k3.0 * h, qd + k3.1 * h);
        let k4 = (v4, qdd(m, &q4, &v4, tau));
        x.0 = q + (k1.0 + k2.0 * 2.0 + k3.0 * 2.0 + k4.0) * (h / 6.0);
        x.1 = qd + (k1.1 + k2.1 * 2.0 + k3.1 * 2.0 + k4.1) * (h / 6.0);
    } else {
        x.1 = qd + qdd(m, &q, &qd, tau) * h;
        x.0 = q + x.1 * h;
    }
}

fn option_bench<M: RobotModel<N, P>, const N: usize, const P: usize>(
    g: &mut criterion::BenchmarkGroup<'_, ThreadCpu>,
    name: &str,
    m: &M,
    d: Device,
) {
    let PlantInputs { q0, qd0, tau } = plant_inputs(d);
    let (q0, qd0) = (
        SVector::<f64, N>::from_column_slice(&q0),
        SVector::<f64, N>::from_column_slice(&qd0),
    );
    let tau = SVector::<f64, N>::from_column_slice(&tau);
    for rk4 in [false, true] {
        let id = format!("{name}_{}", if rk4 { "rk4" } else { "euler" });
        g.bench_function(id, |b| {
            b.iter_custom(|iters| {
                let mut total = Duration::ZERO;
                let mut left = iters;
                while left > 0 {
                    let n = left.min(ROLLOUT);
                    let mut x = (q0, qd0);
                    let t0 = thread_cpu_now();
                    for _ in 0..n {
                        option_step(m, rk4, &mut x, black_box(&tau));
                    }
                    black_box(x);
                    total += thread_cpu_now().saturating_sub(t0);
                    left -= n;
                }
                total
            })
        });
    }
}

fn plant_option(c: &mut C) {
    let mut g = c.benchmark_group("plant_option");
    option_bench(
        &mut g,
        "planar2",
        &planar2_model().unwrap(),
        Device::Planar2,
    );
    option_bench(
        &mut g,
        "phantom3",
        &phantom3_model().unwrap(),
        Device::Phantom3,
    );
    option_bench(
        &mut g,
        "handle1",
        &handle1_model().unwrap(),
        Device::Handle1,
    );
    g.finish();
}

/// `K` dependent FMAs (`vfmadd` on x86-64 with FMA, else a multiply and an add).
#[inline(never)]
fn fma_chain<const K: usize>(x: f64, a: f64, b: f64) -> f64 {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("fma") {
            // SAFETY: the FMA feature was detected at run time.
            return unsafe { fma_chain_x86::<K>(x, a, b) };
        }
    }
    let mut v = x;
    for _ in 0..K {
        v = v * a + b;
    }
    v
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "fma")]
fn fma_chain_x86<const K: usize>(x: f64, a: f64, b: f64) -> f64 {
    use std::arch::x86_64::{_mm_cvtsd_f64, _mm_fmadd_sd, _mm_set_sd};
    let (mut v, va, vb) = (_mm_set_sd(x), _mm_set_sd(a), _mm_set_sd(b));
    for _ in 0..K {
        v = _mm_fmadd_sd(v, va, vb);
    }
    _mm_cvtsd_f64(v)
}

/// `k` dependent FMAs, `k` read at run time (the long floors of the paper laws; the loop's
/// counter runs beside the FMA latency chain).
#[inline(never)]
fn fma_chain_n(k: usize, x: f64, a: f64, b: f64) -> f64 {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("fma") {
            // SAFETY: the FMA feature was detected at run time.
            return unsafe { fma_chain_n_x86(k, x, a, b) };
        }
    }
    let mut v = x;
    for _ in 0..k {
        v = v * a + b;
    }
    v
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "fma")]
fn fma_chain_n_x86(k: usize, x: f64, a: f64, b: f64) -> f64 {
    use std::arch::x86_64::{_mm_cvtsd_f64, _mm_fmadd_sd, _mm_set_sd};
    let (mut v, va, vb) = (_mm_set_sd(x), _mm_set_sd(a), _mm_set_sd(b));
    for _ in 0..k {
        v = _mm_fmadd_sd(v, va, vb);
    }
    _mm_cvtsd_f64(v)
}

/// The FMA counts of the floors: the fixed chains, then `ceil(flops / 2)` of every law in
/// `benches/law_flops.json` (written by `scripts/count-flops`) that no fixed chain covers.
const FIXED_CHAINS: [usize; 9] = [1, 3, 4, 5, 8, 10, 11, 13, 15];

fn law_chains() -> Vec<usize> {
    let v: serde_json::Value =
        serde_json::from_str(include_str!("law_flops.json")).expect("benches/law_flops.json");
    let mut ks: Vec<usize> = v["laws"]
        .as_object()
        .map(|m| {
            m.values()
                .filter_map(|r| r["flops"].as_u64())
                .map(|f| f.div_ceil(2) as usize)
                .filter(|k| !FIXED_CHAINS.contains(k))
                .collect()
        })
        .unwrap_or_default();
    ks.sort_unstable();
    ks.dedup();
    ks
}

fn floor(c: &mut C) {
    let xs: Vec<f64> = (0..1024).map(|k| (k as f64 * 0.37).sin()).collect();
    let mut k = 0usize;
    let mut g = c.benchmark_group("floor");
    macro_rules! chain {
        ($($n:literal),*) => {$(
            g.bench_function(concat!("fma_", $n), |b| {
                b.iter(|| {
                    k = (k + 1) & 1023;
                    black_box(fma_chain::<$n>(black_box(xs[k]), black_box(0.999), black_box(1e-3)))
                })
            });
        )*};
    }
    // Floors of the laws' flop counts (benches/law_flops.json); keep in step with FIXED_CHAINS.
    chain!(1, 3, 4, 5, 8, 10, 11, 13, 15);
    for n in law_chains() {
        g.bench_function(format!("fma_{n}"), |b| {
            b.iter(|| {
                k = (k + 1) & 1023;
                black_box(fma_chain_n(
                    black_box(n),
                    black_box(xs[k]),
                    black_box(0.999),
                    black_box(1e-3),
                ))
            })
        });
    }
    g.finish();
}

/// One closed loop on a rapier robot with `N` joints (see the module comment).
struct ClosedLoop<const N: usize> {
    arm: MultibodyArm,
    law: Mtdpc<N>,
    to_therapist: Channel<SVector<f64, N>>,
    to_patient: Channel<SVector<f64, N>>,
    /// Cartesian axis of each port slot (`handle1` moves along y).
    axes: [usize; N],
    x_hat: SVector<f64, N>,
    k: u64,
}

const DT: f64 = 1e-3;

impl<const N: usize> ClosedLoop<N> {
    fn new(d: Device, axes: [usize; N], seed: u64) -> Self {
        let arm = d.plant().unwrap();
        assert_eq!(arm.ndofs(), N);
        let cfg = MtdpcConfig::new(DT, 5.56, 0.56, 0.7)
            .unwrap()
            .with_max_force(30.0)
            .unwrap();
        let ch = || ChannelConfig::with_delay(DelayProfile::Constant(0.05));
        Self {
            arm,
            law: Mtdpc::new(cfg),
            to_therapist: Channel::new(ch(), seed),
            to_patient: Channel::new(ch(), seed ^ 0xa7),
            axes,
            x_hat: SVector::zeros(),
            k: 0,
        }
    }

    fn step(&mut self) {
        let t = self.k as f64 * DT;
        let xd = self.arm.xd();
        let v_p = SVector::<f64, N>::from_fn(|i, _| xd[self.axes[i]]);
        let f_th_hat = self
            .to_patient
            .receive(t)
            .map_or(SVector::zeros(), |p| p.payload);
        let f_mod = self.law.step(&v_p, &f_th_hat);
        // The patient's hand: a 0.5 Hz voluntary push along the first slot and 8 N s/m.
        let mut f_ext = Vector3::zeros();
        for i in 0..N {
            f_ext[self.axes[i]] = f_mod[i] - 8.0 * v_p[i];
        }
        f_ext[self.axes[0]] += 5.0 * (std::f64::consts::TAU * 0.5 * t).sin();
        let tau = [0.0; 3];
        self.arm.step(&tau[..N], f_ext).unwrap();
        self.to_therapist.send(t, v_p);
        // The virtual therapist: a spring-damper on the delayed motion.
        let v_hat = self
            .to_therapist
            .receive(t)
            .map_or(SVector::zeros(), |p| p.payload);
        self.x_hat += v_hat * DT;
        self.to_patient.send(t, -self.x_hat * 200.0 - v_hat * 10.0);
        self.k += 1;
    }
}

fn second<const N: usize>(loops: &mut [ClosedLoop<N>]) {
    for _ in 0..1000 {
        for l in loops.iter_mut() {
            l.step();
        }
    }
}

fn closed_loop(c: &mut C) {
    let mut g = c.benchmark_group("closed_loop");
    g.sample_size(10);
    g.bench_function("dof1", |b| {
        b.iter_batched_ref(
            || vec![ClosedLoop::<1>::new(Device::Handle1, [1], 1)],
            |l| second(l),
            criterion::BatchSize::LargeInput,
        )
    });
    g.bench_function("dof2", |b| {
        b.iter_batched_ref(
            || vec![ClosedLoop::<2>::new(Device::Planar2, [0, 1], 1)],
            |l| second(l),
            criterion::BatchSize::LargeInput,
        )
    });
    g.bench_function("dof3", |b| {
        b.iter_batched_ref(
            || vec![ClosedLoop::<3>::new(Device::Phantom3, [0, 1, 2], 1)],
            |l| second(l),
            criterion::BatchSize::LargeInput,
        )
    });
    for sites in [1usize, 2, 4, 8] {
        g.bench_function(format!("sites{sites}"), |b| {
            b.iter_batched_ref(
                || {
                    (0..sites)
                        .map(|s| ClosedLoop::<2>::new(Device::Planar2, [0, 1], s as u64))
                        .collect::<Vec<_>>()
                },
                |l| second(l),
                criterion::BatchSize::LargeInput,
            )
        });
    }
    g.finish();
}

/// Descending coefficients of `a * b`.
fn mul(a: &[f64], b: &[f64]) -> Vec<f64> {
    let mut r = vec![0.0; a.len() + b.len() - 1];
    for (i, x) in a.iter().enumerate() {
        for (j, y) in b.iter().enumerate() {
            r[i + j] += x * y;
        }
    }
    r
}

/// `(s - 1) / den(s)`: `n / 2` pairs with zeta = 0.1 at 1, 2, .. rad/s and, for odd `n`, a
/// real pole at -1.
fn system(n: usize) -> TransferFunction {
    let mut den = vec![1.0];
    for k in 1..=n / 2 {
        let w = k as f64;
        den = mul(&den, &[1.0, 0.2 * w, w * w]);
    }
    if n % 2 == 1 {
        den = mul(&den, &[1.0, 1.0]);
    }
    TransferFunction::new(&[1.0, -1.0], &den).unwrap()
}

fn l1(c: &mut C) {
    let mut g = c.benchmark_group("l1");
    g.sample_size(10);
    for n in 2..=8 {
        let h = system(n);
        g.bench_function(format!("order{n}"), |b| {
            b.iter(|| black_box(l1_norm(black_box(&h))))
        });
    }
    g.finish();
}

/// A row of the `laws` group: one step of a [`Law`] on its 8 bench inputs (`k & 7`).
///
/// The output is handed to `black_box` by reference, where the step left it: by value, a
/// 16-byte output struct (`DfrOutput<1>`) was copied by the harness with two 8-byte stores
/// and one 16-byte reload, a store-forwarding stall of the harness, not of the law (issue 17).
fn law_row<L: Law>(
    g: &mut criterion::BenchmarkGroup<'_, ThreadCpu>,
    name: &str,
    (mut law, inputs): (L, [L::Input; 8]),
) {
    let mut k = 0usize;
    g.bench_function(name, |b| {
        b.iter(|| {
            let i = &inputs[k & 7];
            k = k.wrapping_add(1);
            let out = law.step(black_box(i));
            black_box(&out);
        })
    });
}

/// The `laws` group. The reflection and GVF rows hand their law's output to `black_box` by
/// reference, as [`law_row`] does (issue 17): by value, the reflection laws' 24-byte
/// `SVector<3>` was copied by the harness through three stack slots each iteration (8- and
/// 16-byte stores and reloads, about a third of `augmented_n3`'s samples; the 16-byte
/// vectors of N = 1 and the GVF twice), a cost of the bench loop, not of the law. The
/// passivity rows return one `f64` in a register and the observer an `f64`, as the floor's.
fn laws(c: &mut C) {
    let in1 = port_inputs::<1>();
    let in2 = port_inputs::<2>();
    let mut g = c.benchmark_group("laws");
    let mut k = 0usize;
    let mut m1 = mtdpc_n1();
    g.bench_function("mtdpc_n1", |b| {
        b.iter(|| {
            k = (k + 1) & 1023;
            let (v, f): &(Vector1<f64>, Vector1<f64>) = &in1[k];
            black_box(m1.step(black_box(v), black_box(f)))
        })
    });
    let mut m2 = mtdpc_n2();
    g.bench_function("mtdpc_n2", |b| {
        b.iter(|| {
            k = (k + 1) & 1023;
            let (v, f): &(Vector2<f64>, Vector2<f64>) = &in2[k];
            black_box(m2.step(black_box(v), black_box(f)))
        })
    });
    let mut t1 = tdpc_n1();
    g.bench_function("tdpc_n1", |b| {
        b.iter(|| {
            k = (k + 1) & 1023;
            let (v, f) = &in1[k];
            black_box(t1.step(black_box(v), black_box(f)))
        })
    });
    let mut obs = observer();
    g.bench_function("observer", |b| {
        b.iter(|| {
            k = (k + 1) & 1023;
            let (v, f) = &in1[k];
            black_box(obs.observe(black_box(f[0] * v[0])))
        })
    });
    let r1in = reflection_inputs::<1>();
    let r3in = reflection_inputs::<3>();
    let mut r1 = projection::<1>();
    g.bench_function("projection_n1", |b| {
        b.iter(|| {
            let (f_th, f_v) = &r1in[k & 7];
            k = k.wrapping_add(1);
            let out = r1.step(black_box(f_th), black_box(f_v));
            black_box(&out);
        })
    });
    let mut r3 = projection::<3>();
    g.bench_function("projection_n3", |b| {
        b.iter(|| {
            let (f_th, f_v) = &r3in[k & 7];
            k = k.wrapping_add(1);
            let out = r3.step(black_box(f_th), black_box(f_v));
            black_box(&out);
        })
    });
    let mut a1 = augmented::<1>();
    g.bench_function("augmented_n1", |b| {
        b.iter(|| {
            let (f_th, f_v) = &r1in[k & 7];
            k = k.wrapping_add(1);
            let out = a1.step(black_box(f_th), black_box(f_v));
            black_box(&out);
        })
    });
    let mut a3 = augmented::<3>();
    g.bench_function("augmented_n3", |b| {
        b.iter(|| {
            let (f_th, f_v) = &r3in[k & 7];
            k = k.wrapping_add(1);
            let out = a3.step(black_box(f_th), black_box(f_v));
            black_box(&out);
        })
    });
    // The laws of the paper issues, on the inputs of benches/aan.rs, lar.rs and mirror.rs.
    law_row(&mut g, "aan_master_n2", paper_laws::aan_master());
    law_row(&mut g, "aan_slave_n3", paper_laws::aan_slave());
    law_row(&mut g, "replay_ndob_n1", paper_laws::replay_ndob_n1());
    law_row(&mut g, "replay_ndob_n2", paper_laws::replay_ndob_n2());
    law_row(&mut g, "dfr_n1", paper_laws::dfr_n1());
    law_row(&mut g, "dfr_n2", paper_laws::dfr_n2());
    let (mut gvf, gin) = paper_laws::gvf_n2();
    g.bench_function("gvf_n2", |b| {
        b.iter(|| {
            let (xd, x) = &gin[k & 7];
            k = k.wrapping_add(1);
            let out = gvf.step(black_box(xd), black_box(x), paper_laws::GVF_KAPPA_REQUEST);
            black_box(&out);
        })
    });
    g.finish();
}

fn htr(c: &mut C) {
    let s = htr_scenario();
    let steps = (1.0 / s.dt).round() as usize;
    let mut g = c.benchmark_group("htr");
    g.sample_size(10);
    g.bench_function("one_simulated_second", |b| {
        b.iter_batched(
            || HtrSim::new(&s).unwrap(),
            |mut sim| {
                for _ in 0..steps {
                    black_box(sim.step().unwrap());
                }
                sim
            },
            criterion::BatchSize::LargeInput,
        )
    });
    g.finish();
}

fn config() -> C {
    Criterion::default().with_measurement(ThreadCpu)
}

criterion_group! {
    name = benches;
    config = config();
    targets = laws, floor, plant, plant_option, htr, closed_loop, l1
}
criterion_main!(benches);
