//! The \[lar\] simulations: the N-DOF DFR teleoperator with the therapist's arm and the
//! patient's hand (interactive phase), the identifier run on its measured signals, and the
//! 1-DOF standalone replay on a joint with stiction.
//!
//! Models (choices of the \[lar\] spec sec. 3, 6.5, 7.2, stated in the scenario files):
//! - Plants linear in joint space at home (`Z_m = M_m s + B_m`, `Z_s = M_s s + B_s`), Cartesian
//!   positions `p = J theta` with the Jacobians at home: the teleoperator is then exactly the
//!   linear two-port of eqs. (19)-(25), so its measured impedance tests eq. (45).
//! - The therapist's arm is rigidly on the handle: `f_th = f*_th - (M p_m'' + B p_m' + K p_m)`;
//!   the patient's hand (mass, damping) is on the plate outside the sensor:
//!   `f_p = F*_p - (m_h p_s'' + b_h p_s')`. Force sensors sample the state at the end of the
//!   last interval (before the new torque), with white noise.
//! - Encoders quantise the angles; velocities by backward difference; one-sample network
//!   delay each way; torques zero-order held; RK4 substeps within a sample.
//! - Replay joint: the sim's [`StictionJoint`] (inertia `M_s + m_h J^2`, viscous
//!   `B_s + b_h J^2`, Stribeck friction `sign(w) [F_c + (F_s - F_c) exp(-(w/v_s)^2)]` with
//!   Karnopp sticking, semi-implicit Euler substeps; kinematics `p = l sin theta`).

use std::collections::VecDeque;

use nalgebra::{Matrix1, Matrix2, SMatrix, SVector, Vector1, Vector2};
use telerehab_core::Law;
use telerehab_core::control::dfr::{Dfr, DfrConfig};
use telerehab_core::control::hybrid::DfrLinear;
use telerehab_core::control::ndob::{Discretisation, NdobConfig};
use telerehab_core::control::replay_impedance::{ReplayConfig, ReplayImpedance, ReplayInput};
use telerehab_core::ident::{
    AxisIdentification, Butterworth2, IdentConfig, IdentError, IdentScratch, OnsetConfig,
    identify_axis,
};
use telerehab_core::robot::{Handle1, Handle1Params, RobotModel};

use crate::SimError;
use crate::plant::{Lti, StictionJoint, StictionJointParams, transfer_function};
use crate::rng::Rng;
use crate::scenario::{LarIdent, LarPatient, LarReplay};

/// The linear N-DOF teleoperator with its humans.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DfrPlant<const N: usize> {
    /// Master Jacobian at home (m/rad).
    pub j_m: SMatrix<f64, N, N>,
    /// Slave Jacobian at home (m/rad).
    pub j_s: SMatrix<f64, N, N>,
    /// Joint map.
    pub q: SMatrix<f64, N, N>,
    /// Force-reflection gains.
    pub k_f: SVector<f64, N>,
    /// Slave position gains (N m/rad).
    pub k_p: SVector<f64, N>,
    /// Slave velocity gains (N m s/rad).
    pub k_v: SVector<f64, N>,
    /// Master inertia (kg m^2).
    pub m_m: SMatrix<f64, N, N>,
    /// Master damping (N m s/rad).
    pub b_m: SMatrix<f64, N, N>,
    /// Slave inertia (kg m^2).
    pub m_s: SMatrix<f64, N, N>,
    /// Slave damping (N m s/rad).
    pub b_s: SMatrix<f64, N, N>,
    /// Therapist arm mass, damping, stiffness (diagonal, Cartesian).
    pub arm: [SVector<f64, N>; 3],
    /// Patient hand mass and damping (diagonal, Cartesian).
    pub hand: [SVector<f64, N>; 2],
    /// Sample period (s).
    pub dt: f64,
    /// Network delay each way (samples).
    pub delay: usize,
    /// RK4 substeps per sample.
    pub substeps: usize,
    /// Force-sensor noise SD (N).
    pub force_noise: f64,
    /// Encoder counts per revolution (0: none).
    pub encoder_counts: f64,
}

/// What the two sites measured, per sample.
#[derive(Debug, Clone, Default)]
pub struct DfrRecord<const N: usize> {
    /// Time (s).
    pub t: Vec<f64>,
    /// Master position `J_m theta_m` from the encoder (m).
    pub p_m: Vec<SVector<f64, N>>,
    /// Measured hand force on the master handle (N).
    pub f_th: Vec<SVector<f64, N>>,
    /// Slave position `J_s theta_s` from the encoder (m).
    pub p_s: Vec<SVector<f64, N>>,
    /// Measured patient force on the slave (N).
    pub f_p: Vec<SVector<f64, N>>,
}

fn quantise(x: f64, counts: f64) -> f64 {
    if counts > 0.0 {
        let step = 2.0 * std::f64::consts::PI / counts;
        (x / step).round() * step
    } else {
        x
    }
}

fn diag<const N: usize>(v: &SVector<f64, N>) -> SMatrix<f64, N, N> {
    SMatrix::from_diagonal(v)
}

impl<const N: usize> DfrPlant<N> {
    /// Runs the teleoperator with the patient's force `f_star_p[k]` and the therapist's
    /// voluntary force `f_star_th[k]` (N, held over sample k); `rng` draws the sensor noise.
    pub fn run(
        &self,
        f_star_p: &[SVector<f64, N>],
        f_star_th: &[SVector<f64, N>],
        rng: &mut Rng,
    ) -> Result<DfrRecord<N>, SimError> {
        let cfg = DfrConfig::new(self.k_f, self.k_p, self.k_v, self.q)
            .map_err(SimError::config("teleop"))?;
        let mut dfr = Dfr::new(cfg);
        let n = f_star_p.len().min(f_star_th.len());
        let (jm, js) = (self.j_m, self.j_s);
        let [am, ab, ak] = [diag(&self.arm[0]), diag(&self.arm[1]), diag(&self.arm[2])];
        let [hm, hb] = [diag(&self.hand[0]), diag(&self.hand[1])];
        // Joint-space totals: master with the arm, slave with the hand.
        let mm = self.m_m + jm.transpose() * am * jm;
        let bm = self.b_m + jm.transpose() * ab * jm;
        let km = jm.transpose() * ak * jm;
        let ms = self.m_s + js.transpose() * hm * js;
        let bs = self.b_s + js.transpose() * hb * js;
        let mm_inv = mm
            .try_inverse()
            .ok_or_else(|| SimError::scenario("teleop.m_m", "singular master inertia"))?;
        let ms_inv = ms
            .try_inverse()
            .ok_or_else(|| SimError::scenario("teleop.m_s", "singular slave inertia"))?;
        let acc_m = |th: &SVector<f64, N>, w: &SVector<f64, N>, u: &SVector<f64, N>| {
            mm_inv * (u - bm * w - km * th)
        };
        let acc_s = |w: &SVector<f64, N>, u: &SVector<f64, N>| ms_inv * (u - bs * w);
        let z = SVector::<f64, N>::zeros();
        let (mut th_m, mut w_m, mut th_s, mut w_s) = (z, z, z, z);
        let (mut tau_m, mut tau_s) = (z, z);
        let mut prev_qm: Option<SVector<f64, N>> = None;
        let mut prev_qs: Option<SVector<f64, N>> = None;
        let mut to_slave: VecDeque<(SVector<f64, N>, SVector<f64, N>)> = VecDeque::new();
        let mut to_master: VecDeque<SVector<f64, N>> = VecDeque::new();
        for _ in 0..self.delay {
            to_slave.push_back((z, z));
            to_master.push_back(z);
        }
        let mut rec = DfrRecord::<N> {
            t: Vec::with_capacity(n),
            p_m: Vec::with_capacity(n),
            f_th: Vec::with_capacity(n),
            p_s: Vec::with_capacity(n),
            f_p: Vec::with_capacity(n),
        };
        let h = self.dt / self.substeps as f64;
        for k in 0..n {
            let (fth_star, fp_star) = (f_star_th[k], f_star_p[k]);
            // Sensors: the state at the end of the last interval, before the new torque.
            let u_m = tau_m + jm.transpose() * fth_star;
            let a_m = acc_m(&th_m, &w_m, &u_m);
            let (pm, vm, am_c) = (jm * th_m, jm * w_m, jm * a_m);
            let mut f_th = fth_star - (am * am_c + ab * vm + ak * pm);
            let u_s = tau_s + js.transpose() * fp_star;
            let a_s = acc_s(&w_s, &u_s);
            let mut f_p = fp_star - (hm * (js * a_s) + hb * (js * w_s));
            for i in 0..N {
                f_th[i] += self.force_noise * rng.normal();
                f_p[i] += self.force_noise * rng.normal();
            }
            let qm = th_m.map(|x| quantise(x, self.encoder_counts));
            let qs = th_s.map(|x| quantise(x, self.encoder_counts));
            let om = prev_qm.map_or(z, |p| (qm - p) / self.dt);
            let os = prev_qs.map_or(z, |p| (qs - p) / self.dt);
            prev_qm = Some(qm);
            prev_qs = Some(qs);
            rec.t.push(k as f64 * self.dt);
            rec.p_m.push(jm * qm);
            rec.f_th.push(f_th);
            rec.p_s.push(js * qs);
            rec.f_p.push(f_p);
            // Network.
            to_slave.push_back((qm, om));
            to_master.push_back(f_p);
            let (rm, rw) = to_slave.pop_front().unwrap_or((z, z));
            let rf = to_master.pop_front().unwrap_or(z);
            tau_s = dfr.slave_torque(&rm, &rw, &qs, &os);
            tau_m = dfr.master_torque(&jm, &rf);
            // Physics over the sample, torques and human forces held (RK4).
            let u_m = tau_m + jm.transpose() * fth_star;
            let u_s = tau_s + js.transpose() * fp_star;
            for _ in 0..self.substeps {
                let f = |th: &SVector<f64, N>, w: &SVector<f64, N>| (*w, acc_m(th, w, &u_m));
                let (k1x, k1v) = f(&th_m, &w_m);
                let (k2x, k2v) = f(&(th_m + k1x * (h / 2.0)), &(w_m + k1v * (h / 2.0)));
                let (k3x, k3v) = f(&(th_m + k2x * (h / 2.0)), &(w_m + k2v * (h / 2.0)));
                let (k4x, k4v) = f(&(th_m + k3x * h), &(w_m + k3v * h));
                th_m += (k1x + k2x * 2.0 + k3x * 2.0 + k4x) * (h / 6.0);
                w_m += (k1v + k2v * 2.0 + k3v * 2.0 + k4v) * (h / 6.0);
                let g = |w: &SVector<f64, N>| (*w, acc_s(w, &u_s));
                let (k1x, k1v) = g(&w_s);
                let (k2x, k2v) = g(&(w_s + k1v * (h / 2.0)));
                let (k3x, k3v) = g(&(w_s + k2v * (h / 2.0)));
                let (k4x, k4v) = g(&(w_s + k3v * h));
                th_s += (k1x + k2x * 2.0 + k3x * 2.0 + k4x) * (h / 6.0);
                w_s += (k1v + k2v * 2.0 + k3v * 2.0 + k4v) * (h / 6.0);
            }
        }
        Ok(rec)
    }
}

pub use crate::human::Push;

fn draw(rng: &mut Rng, r: [f64; 2]) -> f64 {
    r[0] + (r[1] - r[0]) * rng.uniform()
}

/// The pushes of one session of `duration` s (each ends before the record does).
pub fn pushes(p: &LarPatient, duration: f64, seed: u64) -> Vec<Push> {
    let mut rng = Rng::new(seed).fork(0x5055_5348);
    let mut out = Vec::new();
    let mut t = draw(&mut rng, p.first);
    loop {
        let push = Push {
            start: t,
            rise: draw(&mut rng, p.rise),
            hold: draw(&mut rng, p.hold),
            fall: draw(&mut rng, p.fall),
            force: draw(&mut rng, p.force),
        };
        if push.start + push.rise + push.hold + push.fall >= duration {
            break;
        }
        out.push(push);
        t += draw(&mut rng, p.gap);
    }
    out
}

/// The sum of the pushes, sampled every `dt` for `n` samples.
pub fn push_force(pushes: &[Push], dt: f64, n: usize) -> Vec<f64> {
    (0..n)
        .map(|k| pushes.iter().map(|p| p.at(k as f64 * dt)).sum())
        .collect()
}

/// The therapist's voluntary force: white noise through a 2nd-order Butterworth low-pass at
/// `fc` (Hz), scaled to `rms` (N) over the record.
pub fn voluntary_force(rms: f64, fc: f64, dt: f64, n: usize, seed: u64) -> Vec<f64> {
    if rms == 0.0 || n == 0 {
        return vec![0.0; n];
    }
    let mut rng = Rng::new(seed).fork(0x564F_4C55);
    let Ok(f) = Butterworth2::low_pass(fc, dt) else {
        return vec![0.0; n];
    };
    let (mut z0, mut z1) = (0.0, 0.0);
    let mut out: Vec<f64> = (0..n)
        .map(|_| {
            let x = rng.normal();
            let y = f.b[0] * x + z0;
            z0 = f.b[1] * x - f.a[0] * y + z1;
            z1 = f.b[2] * x - f.a[1] * y;
            y
        })
        .collect();
    let m = out.iter().sum::<f64>() / n as f64;
    let r = (out.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / n as f64).sqrt();
    if r > 0.0 {
        for x in &mut out {
            *x = (*x - m) * rms / r;
        }
    }
    out
}

/// The identifier's configuration from the scenario table.
pub fn ident_config(i: &LarIdent, dt: f64) -> Result<IdentConfig, SimError> {
    let base = IdentConfig::paper(dt).map_err(SimError::config("ident"))?;
    IdentConfig {
        fc: (i.fc > 0.0).then_some(i.fc),
        onset: OnsetConfig::new(i.p_on, i.e_min, i.t_ref).map_err(SimError::config("ident"))?,
        vaf_min: i.vaf_min,
        ..base
    }
    .validated()
    .map_err(SimError::config("ident"))
}

/// One axis identified, with the onset indices.
#[derive(Debug, Clone)]
pub struct AxisResult {
    /// The identification (or why it failed).
    pub result: Result<AxisIdentification, IdentError>,
    /// Onset indices found (as many as fit in 256).
    pub onsets: Vec<usize>,
    /// Absorbed power of the filtered signals (W).
    pub power: Vec<f64>,
}

/// Runs the core identifier on one axis' recorded `p` (m) and `f` (N).
pub fn identify(p: &[f64], f: &[f64], cfg: &IdentConfig) -> AxisResult {
    let n = p.len();
    let (mut a, mut b, mut c, mut d, mut e) = (
        vec![0.0; n],
        vec![0.0; n],
        vec![0.0; n],
        vec![0.0; n],
        vec![0.0; n],
    );
    let mut onsets = vec![0usize; 256];
    let result = {
        let mut s = IdentScratch {
            p: &mut a,
            f: &mut b,
            v: &mut c,
            a: &mut d,
            power: &mut e,
            onsets: &mut onsets,
        };
        identify_axis(p, f, cfg, &mut s)
    };
    let found = match &result {
        Ok(r) => r.onsets.min(256),
        Err(_) => {
            // Count the onsets again for the report.
            let mut out = vec![0usize; 256];
            telerehab_core::ident::detect_onsets(&e, cfg.dt, &cfg.onset, &mut out)
                .map(|(w, _)| w)
                .unwrap_or(0)
        }
    };
    onsets.truncate(found);
    AxisResult {
        result,
        onsets,
        power: e,
    }
}

/// The standalone replay controller of a run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ReplayMode {
    /// The impedance law with the NDOB of the given discretisation.
    Dob(Discretisation),
    /// The impedance law, no disturbance compensation.
    None,
    /// The impedance law plus model compensation `B_s w + F_c sign(w)` instead of the NDOB.
    CoulombViscous,
    /// The law with (43) as printed (no `-J^T f_p`) and the ZOH-exact NDOB: for comparison.
    DobPrinted43,
}

/// The 1-DOF replay robot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReplayPlant {
    /// Lever (m).
    pub l: f64,
    /// Joint inertia without the hand (kg m^2).
    pub inertia: f64,
    /// Viscous friction (N m s/rad).
    pub b_s: f64,
    /// Hand mass (kg) and damping (N s/m), outside the sensor.
    pub hand: [f64; 2],
    /// Stribeck/Karnopp friction.
    pub friction: LarReplay,
    /// Force-sensor noise (N).
    pub force_noise: f64,
    /// Encoder counts per revolution (0: none).
    pub encoder_counts: f64,
    /// Sample period (s).
    pub dt: f64,
}

/// What a replay run recorded, per sample.
#[derive(Debug, Clone, Default)]
pub struct ReplayRecord {
    /// Time (s).
    pub t: Vec<f64>,
    /// Plate travel `l sin theta` (m), true.
    pub p_s: Vec<f64>,
    /// Measured patient force (N).
    pub f_p: Vec<f64>,
    /// Joint torque (N m).
    pub tau_s: Vec<f64>,
    /// Estimated disturbance (N m).
    pub tau_d_hat: Vec<f64>,
    /// 1 while the joint sticks.
    pub stuck: Vec<f64>,
}

impl ReplayPlant {
    /// The stick-slip joint of this robot (\[lar\] spec sec. 6.5).
    pub fn joint_params(&self) -> StictionJointParams {
        let r = &self.friction;
        StictionJointParams {
            l: self.l,
            inertia: self.inertia,
            b_s: self.b_s,
            hand: self.hand,
            f_s: r.f_s,
            f_c: r.f_c,
            v_s: r.v_s,
            substeps: r.substeps,
        }
    }

    /// Runs the replay of `(m_d, b_d, k_d)` with controller `mode` under the patient's force
    /// `f_star[k]` (N, held over sample k).
    pub fn run(
        &self,
        zd: (f64, f64, f64),
        mode: ReplayMode,
        f_star: &[f64],
        rng: &mut Rng,
    ) -> Result<ReplayRecord, SimError> {
        let r = &self.friction;
        let dob = match mode {
            ReplayMode::Dob(d) => Some(
                NdobConfig::from_bounds(r.zeta, r.beta, r.m_hat, self.dt)
                    .map_err(SimError::config("replay"))?
                    .with_discretisation(d),
            ),
            ReplayMode::DobPrinted43 => Some(
                NdobConfig::from_bounds(r.zeta, r.beta, r.m_hat, self.dt)
                    .map_err(SimError::config("replay"))?,
            ),
            _ => None,
        };
        let cfg = ReplayConfig::new(
            Matrix1::new(zd.0),
            Matrix1::new(zd.1),
            Matrix1::new(zd.2),
            self.dt,
            r.fallback_damping,
            Vector1::zeros(),
            dob,
        )
        .map_err(SimError::config("replay"))?;
        let cfg = if mode == ReplayMode::DobPrinted43 {
            cfg.without_force_feedforward()
        } else {
            cfg
        };
        let model = Handle1::new(Handle1Params {
            lever: self.l,
            inertia: r.m_hat,
            damping: 0.0,
            coulomb: 0.0,
            v_coulomb: 0.01,
            min_dexterity: 1e-3,
        })
        .map_err(SimError::config("replay"))?;
        let mut law = ReplayImpedance::new(cfg, model);
        let mut joint = StictionJoint::new(self.joint_params());
        let mut prev_q: Option<f64> = None;
        let mut rec = ReplayRecord::default();
        for (k, &fs) in f_star.iter().enumerate() {
            // Sensor: the hand's force through the sensor at the end of the last interval.
            let f_p = joint.sensor_force(fs) + self.force_noise * rng.normal();
            let q = quantise(joint.angle(), self.encoder_counts);
            let wq = prev_q.map_or(0.0, |p| (q - p) / self.dt);
            prev_q = Some(q);
            let mut tau = law.step(&ReplayInput {
                theta: Vector1::new(q),
                f_p: Vector1::new(f_p),
            })[0];
            if mode == ReplayMode::CoulombViscous {
                tau += self.b_s * wq + r.f_c * wq.signum() * f64::from(wq != 0.0);
            }
            rec.t.push(k as f64 * self.dt);
            rec.p_s.push(joint.travel());
            rec.f_p.push(f_p);
            rec.tau_s.push(tau);
            rec.tau_d_hat.push(law.telemetry().tau_d_hat[0]);
            rec.stuck.push(f64::from(joint.stuck()));
            joint.step(tau, fs, self.dt);
        }
        Ok(rec)
    }
}

/// The ideal response `M_d p'' + B_d p' + K_d p = f(t)` of the target to `f[k]` (linear
/// interpolation between samples; the sim's [`Lti`] plant `1 / (M_d s^2 + B_d s + K_d)`,
/// RK4 with 10 substeps), sampled like `f`. A target that is not a proper second-order
/// system (e.g. `M_d = 0` with `B_d = K_d = 0`) gives NaN samples.
pub fn ideal_response(zd: (f64, f64, f64), f: &[f64], dt: f64) -> Vec<f64> {
    let (m, b, k) = zd;
    let Ok(tf) = transfer_function(&[1.0], &[m, b, k], "zd") else {
        return vec![f64::NAN; f.len()];
    };
    let mut plant = Lti::new(&tf);
    let sub = 10;
    let h = dt / sub as f64;
    let mut out = Vec::with_capacity(f.len());
    for i in 0..f.len() {
        out.push(plant.state()[0]);
        let f0 = f[i];
        let f1 = *f.get(i + 1).unwrap_or(&f0);
        let force = |tau: f64| f0 + (f1 - f0) * tau;
        let dtau = 1.0 / sub as f64;
        for s in 0..sub {
            let t0 = s as f64 / sub as f64;
            plant.step_with(h, force(t0), force(t0 + 0.5 * dtau), force(t0 + dtau));
        }
    }
    out
}

/// The spectral radius of the linearised standalone 1-DOF loop (frictionless, viscous
/// `b_s`, inertia `inertia`, target `zd`, the law with the NDOB of `disc`), estimated from the
/// decay (or growth) of a perturbation of the real law's closed loop: the mean per-sample
/// factor of the state norm over samples 1000-3000 (or up to where it leaves 1e-280..1e280).
pub fn replay_spectral_radius(
    plant: &ReplayPlant,
    zd: (f64, f64, f64),
    disc: Discretisation,
) -> Result<f64, SimError> {
    let r = &plant.friction;
    let dob = NdobConfig::from_bounds(r.zeta, r.beta, r.m_hat, plant.dt)
        .map_err(SimError::config("replay"))?
        .with_discretisation(disc);
    let cfg = ReplayConfig::new(
        Matrix1::new(zd.0),
        Matrix1::new(zd.1),
        Matrix1::new(zd.2),
        plant.dt,
        0.0,
        Vector1::zeros(),
        Some(dob),
    )
    .map_err(SimError::config("replay"))?;
    let model = Handle1::new(Handle1Params {
        lever: plant.l,
        inertia: r.m_hat,
        damping: 0.0,
        coulomb: 0.0,
        v_coulomb: 0.01,
        min_dexterity: 1e-6,
    })
    .map_err(SimError::config("replay"))?;
    let mut law = ReplayImpedance::new(cfg, model);
    // Linear plant: (I) th'' + b th' = tau, exact ZOH; small angles, so sin/cos are linear
    // to 1e-12 relative at the 1e-6 rad perturbation (and it only decays or grows).
    let i_eff = plant.inertia + plant.hand[0] * plant.l * plant.l;
    let b = plant.b_s + plant.hand[1] * plant.l * plant.l;
    let a = b / i_eff;
    let e = (-a * plant.dt).exp();
    let (mut th, mut w) = (1e-9f64, 0.0f64);
    let mut norms = Vec::new();
    for _ in 0..3000 {
        let tau = law.step(&ReplayInput {
            theta: Vector1::new(th),
            f_p: Vector1::new(0.0),
        })[0];
        let wf = tau / b;
        let th_new = th + (w - wf) * (1.0 - e) / a + wf * plant.dt;
        w = wf + (w - wf) * e;
        th = th_new;
        let n = (th * th + (w * plant.dt).powi(2)).sqrt();
        if !(1e-280..1e280).contains(&n) {
            break;
        }
        norms.push(n);
    }
    if norms.len() < 20 {
        return Ok(f64::NAN);
    }
    let last = norms.len() - 1;
    let first = 1000.min(last / 2);
    Ok((norms[last] / norms[first]).powf(1.0 / (last - first) as f64))
}

/// The 2-DOF patient-side robot of \[lar\] sec. V.B as the replay law's model: kinematics (56),
/// Jacobian (58) (relative angles, `p = fk(q) - fk(0)` by the law), the constant mass matrix
/// `M^_s` (61), no Coriolis or gravity (the paper's linearisation at home).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanarSlaveModel {
    /// Link lengths `l_1`, `l_2` (m).
    pub l: [f64; 2],
    /// The constant model inertia (kg m^2).
    pub m_hat: Matrix2<f64>,
}

impl RobotModel<2, 3> for PlanarSlaveModel {
    fn fk(&self, q: &Vector2<f64>) -> Vector2<f64> {
        let [l1, l2] = self.l;
        let a = q[0] + q[1];
        Vector2::new(
            -l1 * q[0].sin() + l2 * a.cos(),
            l1 * q[0].cos() + l2 * a.sin(),
        )
    }
    fn jacobian(&self, q: &Vector2<f64>) -> Matrix2<f64> {
        let [l1, l2] = self.l;
        let a = q[0] + q[1];
        // [lar] eq. (58)
        Matrix2::new(
            -l1 * q[0].cos() - l2 * a.sin(),
            -l2 * a.sin(),
            -l1 * q[0].sin() + l2 * a.cos(),
            l2 * a.cos(),
        )
    }
    fn jacobian_dot(&self, q: &Vector2<f64>, qd: &Vector2<f64>) -> Matrix2<f64> {
        let [l1, l2] = self.l;
        let a = q[0] + q[1];
        let ad = qd[0] + qd[1];
        Matrix2::new(
            l1 * q[0].sin() * qd[0] - l2 * a.cos() * ad,
            -l2 * a.cos() * ad,
            -l1 * q[0].cos() * qd[0] - l2 * a.sin() * ad,
            -l2 * a.sin() * ad,
        )
    }
    fn mass_matrix(&self, _q: &Vector2<f64>) -> Matrix2<f64> {
        self.m_hat
    }
    fn coriolis(&self, _q: &Vector2<f64>, _qd: &Vector2<f64>) -> Matrix2<f64> {
        Matrix2::zeros()
    }
    fn gravity(&self, _q: &Vector2<f64>) -> Vector2<f64> {
        Vector2::zeros()
    }
    fn potential_energy(&self, _q: &Vector2<f64>) -> f64 {
        0.0
    }
    fn friction(&self, _qd: &Vector2<f64>) -> Vector2<f64> {
        Vector2::zeros()
    }
    fn regressor(
        &self,
        _q: &Vector2<f64>,
        _qd: &Vector2<f64>,
        xi1: &Vector2<f64>,
        _xi2: &Vector2<f64>,
    ) -> SMatrix<f64, 2, 3> {
        // delta = [M11, M12, M22]
        SMatrix::<f64, 2, 3>::new(xi1[0], xi1[1], 0.0, 0.0, xi1[0], xi1[1])
    }
    fn parameters(&self) -> SVector<f64, 3> {
        SVector::<f64, 3>::new(self.m_hat[(0, 0)], self.m_hat[(0, 1)], self.m_hat[(1, 1)])
    }
    fn reach(&self) -> f64 {
        self.l[0] + self.l[1]
    }
}

/// The 2-DOF replay robot: joint inertia and viscous friction (61), per-joint Stribeck friction
/// with Karnopp sticking (the constraint torque of a stuck joint is checked against `F_s`), the
/// hand on the plate outside the sensor, kinematics (56).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanarReplayPlant {
    /// Kinematics and the law's model.
    pub model: PlanarSlaveModel,
    /// True joint inertia (kg m^2).
    pub m_s: Matrix2<f64>,
    /// True joint viscous friction (N m s/rad).
    pub b_s: Matrix2<f64>,
    /// Hand mass (kg) and damping (N s/m) per axis.
    pub hand: [f64; 2],
    /// Friction (`f_s`, `f_c`, `v_s`, `substeps` used) per joint.
    pub friction: LarReplay,
    /// NDOB `(zeta, beta, sigma2)`.
    pub ndob: [f64; 3],
    /// Force-sensor noise (N).
    pub force_noise: f64,
    /// Encoder counts per revolution (0: none).
    pub encoder_counts: f64,
    /// Sample period (s).
    pub dt: f64,
}

/// What a 2-DOF replay recorded per sample: travel from home (m) and measured force (N).
#[derive(Debug, Clone, Default)]
pub struct PlanarReplayRecord {
    /// Travel `fk(q) - fk(0)` (m).
    pub p_s: Vec<Vector2<f64>>,
    /// Measured patient force (N).
    pub f_p: Vec<Vector2<f64>>,
}

impl PlanarReplayPlant {
    /// Runs the replay of the diagonal target `zd = (M_d, B_d, K_d)` (per axis), with the NDOB
    /// (`dob`) or without, under the patient's force `f_star[k]` (N).
    pub fn run(
        &self,
        zd: [Vector2<f64>; 3],
        dob: bool,
        f_star: &[Vector2<f64>],
        rng: &mut Rng,
    ) -> Result<PlanarReplayRecord, SimError> {
        let [zeta, beta, sigma2] = self.ndob;
        let ob = if dob {
            Some(
                NdobConfig::from_bounds(zeta, beta, sigma2, self.dt)
                    .map_err(SimError::config("two_dof.ndob"))?,
            )
        } else {
            None
        };
        let cfg = ReplayConfig::new(
            Matrix2::from_diagonal(&zd[0]),
            Matrix2::from_diagonal(&zd[1]),
            Matrix2::from_diagonal(&zd[2]),
            self.dt,
            self.friction.fallback_damping,
            Vector2::zeros(),
            ob,
        )
        .map_err(SimError::config("replay"))?;
        let mut law = ReplayImpedance::new(cfg, self.model);
        let r = &self.friction;
        let hm = Matrix2::from_diagonal(&Vector2::new(self.hand[0], self.hand[0]));
        let hb = Matrix2::from_diagonal(&Vector2::new(self.hand[1], self.hand[1]));
        let sub = r.substeps;
        let h = self.dt / sub as f64;
        let home = self.model.fk(&Vector2::zeros());
        let (mut q, mut w) = (Vector2::<f64>::zeros(), Vector2::<f64>::zeros());
        let mut a_last = Vector2::zeros();
        let mut rec = PlanarReplayRecord::default();
        let fric =
            |wi: f64, dir: f64| dir * (r.f_c + (r.f_s - r.f_c) * (-(wi / r.v_s).powi(2)).exp());
        for fs in f_star {
            let j = self.model.jacobian(&q);
            let jd = self.model.jacobian_dot(&q, &w);
            let p_dd = j * a_last + jd * w;
            let mut f_p = fs - (hm * p_dd + hb * (j * w));
            for i in 0..2 {
                f_p[i] += self.force_noise * rng.normal();
            }
            let qq = q.map(|x| quantise(x, self.encoder_counts));
            let tau = law.step(&ReplayInput { theta: qq, f_p });
            rec.p_s.push(self.model.fk(&q) - home);
            rec.f_p.push(f_p);
            for _ in 0..sub {
                let j = self.model.jacobian(&q);
                let jd = self.model.jacobian_dot(&q, &w);
                let m_eff = self.m_s + j.transpose() * hm * j;
                let applied =
                    tau + j.transpose() * (fs - hm * (jd * w) - hb * (j * w)) - self.b_s * w;
                // Which joints stick: try the stuck set {i : w_i = 0}, release a joint whose
                // constraint torque exceeds F_s.
                let mut stuck = [w[0] == 0.0, w[1] == 0.0];
                let mut acc = Vector2::zeros();
                for _ in 0..3 {
                    let mut fr = Vector2::zeros();
                    for i in 0..2 {
                        if !stuck[i] {
                            let dir = if w[i] != 0.0 {
                                w[i].signum()
                            } else {
                                applied[i].signum()
                            };
                            fr[i] = fric(w[i], dir);
                        }
                    }
                    let rhs = applied - fr;
                    acc = match stuck {
                        [true, true] => Vector2::zeros(),
                        [true, false] => Vector2::new(0.0, rhs[1] / m_eff[(1, 1)]),
                        [false, true] => Vector2::new(rhs[0] / m_eff[(0, 0)], 0.0),
                        [false, false] => {
                            m_eff.try_inverse().map_or(Vector2::zeros(), |mi| mi * rhs)
                        }
                    };
                    // Constraint torque of each stuck joint: what holds it at zero acceleration.
                    let hold = rhs - m_eff * acc;
                    let mut changed = false;
                    for i in 0..2 {
                        if stuck[i] && hold[i].abs() > r.f_s {
                            stuck[i] = false;
                            changed = true;
                        }
                    }
                    if !changed {
                        break;
                    }
                }
                a_last = acc;
                for i in 0..2 {
                    let w_new = w[i] + h * acc[i];
                    if w[i] != 0.0 && w_new.signum() != w[i].signum() {
                        // [lar] spec sec. 6.5, Karnopp: stop there. The joint's acceleration
                        // over this substep is the one that stopped it, and the force sensor
                        // (spec sec. 7.2) reads the hand's force of that motion (as the 1-DOF
                        // StictionJoint does), not of the acceleration friction would have given.
                        a_last[i] = -w[i] / h;
                        w[i] = 0.0;
                    } else {
                        w[i] = w_new;
                    }
                }
                q += w * h;
            }
        }
        Ok(rec)
    }
}

impl PlanarReplayPlant {
    /// The standalone phase of `lar-2dof` (and its tremor variant) as scenario `s` sets it:
    /// the (61) robot `lin` with the scenario's joint friction, the law's model `M^_s` =
    /// (61), the scenario's NDOB, hand, sensors and time step.
    pub fn of_scenario(s: &crate::scenario::LarScenario, lin: &DfrLinear<2>) -> Self {
        Self {
            model: PlanarSlaveModel {
                l: [0.254, 0.2667],
                m_hat: lin.m_s,
            },
            m_s: lin.m_s,
            b_s: lin.b_s,
            hand: [s.patient.m, s.patient.b],
            friction: s.replay,
            ndob: s.two_dof.ndob,
            force_noise: s.sensors.force_noise,
            encoder_counts: s.sensors.encoder_counts,
            dt: s.teleop.dt,
        }
    }
}

/// The replay's patient force of `lar-2dof` (N, per sample of `dt`): the peg-in-hole
/// pushes of the replay's duration and seed, plus the scenario's tremor `a sin(2 pi f t)` on
/// both axes (sec. V.C; nothing when `a = 0`).
pub fn replay_profile(s: &crate::scenario::LarScenario, dt: f64) -> Vec<Vector2<f64>> {
    let d = &s.two_dof;
    let (mut f, _, _) = peg_in_hole(d, &s.patient, d.replay_duration, d.replay_seed, dt);
    add_tremor(d, &mut f, dt);
    f
}

/// Adds the scenario's tremor `a sin(2 pi f t)` (sec. V.C) to both axes of the patient's
/// force `f[k]` at `t = k dt`; nothing without a tremor (`a = 0`).
pub fn add_tremor(d: &crate::scenario::LarTwoDof, f: &mut [Vector2<f64>], dt: f64) {
    if d.tremor_amplitude <= 0.0 {
        return;
    }
    let w = 2.0 * core::f64::consts::PI * d.tremor_hz;
    for (k, v) in f.iter_mut().enumerate() {
        let tremor = d.tremor_amplitude * (w * k as f64 * dt).sin();
        v[0] += tremor;
        v[1] += tremor;
    }
}

/// The peg-in-hole patient force of sec. V.B (per task: three Y wiggles alternating in sign,
/// 1.1 s apart, then an X push), `(force samples, X pushes, Y pushes)`.
pub fn peg_in_hole(
    d: &crate::scenario::LarTwoDof,
    p: &LarPatient,
    duration: f64,
    seed: u64,
    dt: f64,
) -> (Vec<Vector2<f64>>, Vec<Push>, Vec<Push>) {
    let mut rng = Rng::new(seed).fork(0x5045_4748);
    let (mut xs, mut ys) = (Vec::new(), Vec::new());
    let mut t0 = d.first;
    let mut sign = 1.0;
    while t0 + d.task_period <= duration {
        for i in 0..3 {
            ys.push(Push {
                start: t0 + 1.1 * i as f64,
                rise: draw(&mut rng, p.rise),
                hold: draw(&mut rng, d.y_hold),
                fall: draw(&mut rng, d.y_fall),
                force: sign * draw(&mut rng, d.y_force),
            });
            sign = -sign;
        }
        xs.push(Push {
            start: t0 + d.x_push_at,
            rise: draw(&mut rng, p.rise),
            hold: draw(&mut rng, p.hold),
            fall: draw(&mut rng, p.fall),
            force: draw(&mut rng, d.x_force),
        });
        t0 += d.task_period;
    }
    let n = (duration / dt) as usize;
    let fx = push_force(&xs, dt, n);
    let fy = push_force(&ys, dt, n);
    let f = fx
        .iter()
        .zip(&fy)
        .map(|(&a, &b)| Vector2::new(a, b))
        .collect();
    (f, xs, ys)
}

/// The spectral radius of the linearised 2-DOF standalone loop: the law with `M^_s` = the
/// plant's (61) inertia and the NDOB `(zeta, beta, sigma2)` of `disc` on the frictionless
/// linear joints `M_s theta'' + B_s theta' = tau` (RK4, 10 substeps), estimated like
/// [`replay_spectral_radius`] from a 1e-9 rad perturbation.
pub fn planar_spectral_radius(
    plant: &PlanarReplayPlant,
    zd: [Vector2<f64>; 3],
    disc: Discretisation,
) -> Result<f64, SimError> {
    let [zeta, beta, sigma2] = plant.ndob;
    let ob = NdobConfig::from_bounds(zeta, beta, sigma2, plant.dt)
        .map_err(SimError::config("two_dof.ndob"))?
        .with_discretisation(disc);
    let cfg = ReplayConfig::new(
        Matrix2::from_diagonal(&zd[0]),
        Matrix2::from_diagonal(&zd[1]),
        Matrix2::from_diagonal(&zd[2]),
        plant.dt,
        0.0,
        Vector2::zeros(),
        Some(ob),
    )
    .map_err(SimError::config("replay"))?;
    let mut law = ReplayImpedance::new(cfg, plant.model);
    let m_inv = plant
        .m_s
        .try_inverse()
        .ok_or_else(|| SimError::scenario("two_dof", "singular inertia"))?;
    let (mut q, mut w) = (Vector2::new(1e-9, -0.5e-9), Vector2::<f64>::zeros());
    let h = plant.dt / 10.0;
    let mut norms = Vec::new();
    for _ in 0..3000 {
        let tau = law.step(&ReplayInput {
            theta: q,
            f_p: Vector2::zeros(),
        });
        let acc = |w: &Vector2<f64>| m_inv * (tau - plant.b_s * w);
        for _ in 0..10 {
            let (k1x, k1v) = (w, acc(&w));
            let (k2x, k2v) = (w + k1v * (h / 2.0), acc(&(w + k1v * (h / 2.0))));
            let (k3x, k3v) = (w + k2v * (h / 2.0), acc(&(w + k2v * (h / 2.0))));
            let (k4x, k4v) = (w + k3v * h, acc(&(w + k3v * h)));
            q += (k1x + k2x * 2.0 + k3x * 2.0 + k4x) * (h / 6.0);
            w += (k1v + k2v * 2.0 + k3v * 2.0 + k4v) * (h / 6.0);
        }
        let n = (q.norm_squared() + (w * plant.dt).norm_squared()).sqrt();
        if !(1e-280..1e280).contains(&n) {
            break;
        }
        norms.push(n);
    }
    if norms.len() < 20 {
        return Ok(f64::NAN);
    }
    let last = norms.len() - 1;
    let first = 1000.min(last / 2);
    Ok((norms[last] / norms[first]).powf(1.0 / (last - first) as f64))
}
