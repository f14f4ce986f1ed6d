//! Reproductions of \[lar\] (learn and replay): `lar-displayed-impedance`, `lar-1dof`,
//! `lar-replay`. Acceptance lines are docs/reproductions.md's (the \[lar\] section).
//!
//! The physics is [`crate::runner::lar`]; the identifier sees only each session's measured
//! master position and handle force, never the simulated arm's parameters.

use nalgebra::{Complex, Matrix1, Matrix2, SMatrix, SVector, Vector1, Vector2};
use serde_json::{Value, json};
use telerehab_core::control::hybrid::{Convention, DfrLinear, Mbk};
use telerehab_core::control::ndob::Discretisation;
use telerehab_core::ident::{AxisIdentification, IdentError};

use super::{Check, num};
use crate::SimError;
use crate::report::Report;
use crate::rng::Rng;
use crate::runner::lar::{
    DfrPlant, Push, ReplayMode, ReplayPlant, ideal_response, ident_config, identify, push_force,
    pushes, replay_spectral_radius, voluntary_force,
};
use crate::scenario::{LarScenario, LarStudy, Scenario};
use crate::trace::Trace;

/// The paper's (49).
const PAPER_ZD: (f64, f64, f64) = (3.89, 160.14, 3467.36);

fn lar<'a>(s: &'a Scenario, study: LarStudy, name: &str) -> Result<&'a LarScenario, SimError> {
    match s {
        Scenario::Lar(l) if l.study == study => Ok(l),
        _ => Err(SimError::scenario(
            "study",
            format!("{name} needs a \"lar\" scenario with study = {study:?}"),
        )),
    }
}

/// The 1-DOF linear teleoperator of the scenario (Table I).
fn linear1(s: &LarScenario) -> DfrLinear<1> {
    let t = &s.teleop;
    let m1 = Matrix1::new;
    DfrLinear {
        j_m: m1(t.l_m),
        j_s: m1(t.l_s),
        q: m1(1.0),
        k_f: Vector1::new(t.k_f),
        k_p: Vector1::new(t.k_p),
        k_v: Vector1::new(t.k_v),
        m_m: m1(t.m_m),
        b_m: m1(0.0),
        m_s: m1(t.m_s),
        b_s: m1(t.b_s),
    }
}

fn therapist1(m: f64, b: f64, k: f64) -> Mbk<1> {
    Mbk::diagonal(Vector1::new(m), Vector1::new(b), Vector1::new(k))
}

fn plant_of<const N: usize>(
    lin: &DfrLinear<N>,
    arm: [SVector<f64, N>; 3],
    hand: [SVector<f64, N>; 2],
    s: &LarScenario,
    noisy: bool,
) -> DfrPlant<N> {
    DfrPlant {
        j_m: lin.j_m,
        j_s: lin.j_s,
        q: lin.q,
        k_f: lin.k_f,
        k_p: lin.k_p,
        k_v: lin.k_v,
        m_m: lin.m_m,
        b_m: lin.b_m,
        m_s: lin.m_s,
        b_s: lin.b_s,
        arm,
        hand,
        dt: s.teleop.dt,
        delay: s.teleop.delay,
        substeps: s.teleop.substeps,
        force_noise: if noisy { s.sensors.force_noise } else { 0.0 },
        encoder_counts: if noisy { s.sensors.encoder_counts } else { 0.0 },
    }
}

fn plant1(s: &LarScenario, noisy: bool) -> DfrPlant<1> {
    let h = &s.therapist;
    plant_of(
        &linear1(s),
        [Vector1::new(h.m), Vector1::new(h.b), Vector1::new(h.k)],
        [Vector1::new(s.patient.m), Vector1::new(s.patient.b)],
        s,
        noisy,
    )
}

fn fit(lin: &DfrLinear<1>, th: &Mbk<1>, c: Convention) -> Result<(f64, f64, f64), SimError> {
    let f = lin
        .fit_low_frequency(th, c, 1.0)
        .map_err(|e| SimError::scenario("therapist", e.to_string()))?;
    Ok((f.m[(0, 0)], f.b[(0, 0)], f.k[(0, 0)]))
}

fn set_mbk(r: &mut Report, key: &str, v: (f64, f64, f64)) {
    r.set(&format!("{key}.m"), v.0);
    r.set(&format!("{key}.b"), v.1);
    r.set(&format!("{key}.k"), v.2);
}

fn row_major<const N: usize>(m: &SMatrix<f64, N, N>) -> Value {
    let mut v = Vec::new();
    for i in 0..N {
        for j in 0..N {
            v.push(m[(i, j)]);
        }
    }
    json!(v)
}

fn rel(a: f64, b: f64) -> f64 {
    (a / b - 1.0).abs()
}

/// The DFT coefficient of `x` at `w` rad/s over the samples `from..` (a whole number of periods).
fn dft(x: &[f64], from: usize, w: f64, dt: f64) -> Complex<f64> {
    let mut acc = Complex::new(0.0, 0.0);
    for (k, &v) in x.iter().enumerate().skip(from) {
        let ph = -w * k as f64 * dt;
        acc += Complex::new(ph.cos(), ph.sin()) * v;
    }
    acc
}

// ---------------------------------------------------------------------------------------------
// lar-displayed-impedance

/// Kinematics of sec. V.B: master (55), absolute angles; slave (56), relative angles.
fn p_master(l1: f64, l2: f64, th: Vector2<f64>) -> Vector2<f64> {
    Vector2::new(
        -l1 * th[0].sin() + l2 * th[1].cos() - l2,
        l1 * th[0].cos() + l2 * th[1].sin() - l1,
    )
}
fn p_slave(l1: f64, l2: f64, th: Vector2<f64>) -> Vector2<f64> {
    let a = th[0] + th[1];
    Vector2::new(
        -l1 * th[0].sin() + l2 * a.cos() - l2,
        l1 * th[0].cos() + l2 * a.sin() - l1,
    )
}
fn j_master(l1: f64, l2: f64, th: Vector2<f64>) -> Matrix2<f64> {
    // [lar] eq. (57)
    Matrix2::new(
        -l1 * th[0].cos(),
        -l2 * th[1].sin(),
        -l1 * th[0].sin(),
        l2 * th[1].cos(),
    )
}
fn j_slave(l1: f64, l2: f64, th: Vector2<f64>) -> Matrix2<f64> {
    // [lar] eq. (58)
    let a = th[0] + th[1];
    Matrix2::new(
        -l1 * th[0].cos() - l2 * a.sin(),
        -l2 * a.sin(),
        -l1 * th[0].sin() + l2 * a.cos(),
        l2 * a.cos(),
    )
}

fn raised_step(t: f64, start: f64, rise: f64) -> f64 {
    Push {
        start,
        rise,
        hold: 1e9,
        fall: 1.0,
        force: 1.0,
    }
    .at(t)
}

/// `lar-displayed-impedance`: Z_d in both readings, the paper's (49) and (62)-(67), and the
/// simulated teleoperator's static stiffness and frequency response.
pub fn displayed_impedance(sc: &Scenario) -> Result<Report, SimError> {
    let s = lar(sc, LarStudy::DisplayedImpedance, "lar-displayed-impedance")?;
    let mut r = Report::new(&s.name);
    let lin = linear1(s);
    let h = &s.therapist;
    let th = therapist1(h.m, h.b, h.k);
    let zc = fit(&lin, &th, Convention::Consistent)?;
    let zp = fit(&lin, &th, Convention::AsPrinted)?;
    set_mbk(&mut r, "zd.consistent", zc);
    set_mbk(&mut r, "zd.printed", zp);
    let band = lin
        .fit_band(&th, Convention::AsPrinted, 0.01, 20.0, 200)
        .map_err(|e| SimError::scenario("therapist", e.to_string()))?;
    set_mbk(
        &mut r,
        "zd.printed_band",
        (band.m[(0, 0)], band.b[(0, 0)], band.k[(0, 0)]),
    );
    let band_c = lin
        .fit_band(&th, Convention::Consistent, 0.01, 20.0, 200)
        .map_err(|e| SimError::scenario("therapist", e.to_string()))?;
    set_mbk(
        &mut r,
        "zd.consistent_band",
        (band_c.m[(0, 0)], band_c.b[(0, 0)], band_c.k[(0, 0)]),
    );
    set_mbk(&mut r, "paper.zd", PAPER_ZD);

    // The simulated teleoperator, noise-free, with its 1 ms link delays.
    let plant = plant1(s, false);
    let dt = s.teleop.dt;
    let mut rng = Rng::new(0);
    let n = (8.5 / dt) as usize;
    let fp: Vec<Vector1<f64>> = (0..n)
        .map(|k| Vector1::new(20.0 * raised_step(k as f64 * dt, 0.1, 0.2)))
        .collect();
    let zero = vec![Vector1::zeros(); n];
    let rec = plant.run(&fp, &zero, &mut rng)?;
    let tail = n - (0.5 / dt) as usize;
    let f_mean = rec.f_p[tail..].iter().map(|v| v[0]).sum::<f64>() / (n - tail) as f64;
    let p_mean = rec.p_s[tail..].iter().map(|v| v[0]).sum::<f64>() / (n - tail) as f64;
    r.set("sim.static_stiffness", f_mean / p_mean);
    for (key, hz) in [("hz_0_5", 0.5), ("hz_1", 1.0), ("hz_2", 2.0)] {
        let w = 2.0 * std::f64::consts::PI * hz;
        let n = (16.0 / dt) as usize;
        let fp: Vec<Vector1<f64>> = (0..n)
            .map(|k| Vector1::new(10.0 * (w * k as f64 * dt).sin()))
            .collect();
        let zero = vec![Vector1::zeros(); n];
        let rec = plant.run(&fp, &zero, &mut rng)?;
        let from = n - (8.0 / dt) as usize;
        let f: Vec<f64> = rec.f_p.iter().map(|v| v[0]).collect();
        let p: Vec<f64> = rec.p_s.iter().map(|v| v[0]).collect();
        let jw = Complex::new(0.0, w);
        let z_sim = dft(&f, from, w, dt) / (dft(&p, from, w, dt) * jw);
        let z_c = lin
            .displayed_impedance(&th, jw, Convention::Consistent)
            .map_err(|e| SimError::scenario("therapist", e.to_string()))?[(0, 0)];
        let z_p = lin
            .displayed_impedance(&th, jw, Convention::AsPrinted)
            .map_err(|e| SimError::scenario("therapist", e.to_string()))?[(0, 0)];
        let rc = z_sim / z_c;
        let rp = z_sim / z_p;
        r.set(&format!("sim.{key}.mag_consistent"), rc.norm());
        r.set(
            &format!("sim.{key}.phase_deg_consistent"),
            rc.arg().to_degrees(),
        );
        r.set(&format!("sim.{key}.mag_printed"), rp.norm());
    }

    // 2-DOF, sec. V.B and V.C therapists.
    let lin2 = DfrLinear::<2>::lar_planar();
    let v_b = Mbk::diagonal(
        Vector2::new(3.379, 0.518),
        Vector2::new(25.15, 12.96),
        Vector2::new(980.552, 112.617),
    );
    let v_c = Mbk::diagonal(
        Vector2::new(1.883, 0.182),
        Vector2::new(22.235, 5.847),
        Vector2::new(294.599, 194.156),
    );
    for (key, th2) in [("v_b", &v_b), ("v_c", &v_c)] {
        for (ckey, c) in [
            ("consistent", Convention::Consistent),
            ("printed", Convention::AsPrinted),
        ] {
            match lin2.fit_low_frequency(th2, c, 1.0) {
                Ok(f) => {
                    r.set(&format!("zd2.{key}.{ckey}.m"), row_major(&f.m));
                    r.set(&format!("zd2.{key}.{ckey}.b"), row_major(&f.b));
                    r.set(&format!("zd2.{key}.{ckey}.k"), row_major(&f.k));
                }
                Err(e) => r.set(&format!("zd2.{key}.{ckey}.error"), e.to_string()),
            }
        }
    }
    r.set("paper.zd2.v_b.m", json!([9.77, 1.23]));
    r.set("paper.zd2.v_b.b", json!([180.56, 60.82]));
    r.set("paper.zd2.v_b.k", json!([2316.20, 360.233]));
    r.set("paper.zd2.v_c.m", json!([4.941, 1.871]));
    r.set("paper.zd2.v_c.b", json!([80.524, 82.760]));
    r.set("paper.zd2.v_c.k", json!([911.294, 591.73]));
    // The 2-DOF teleoperator's static stiffness: compliance columns from a 20 N X push and a
    // 5 N Y push (noise-free, linear at home), inverted.
    let p2 = plant_of(
        &lin2,
        [
            Vector2::new(3.379, 0.518),
            Vector2::new(25.15, 12.96),
            Vector2::new(980.552, 112.617),
        ],
        [
            Vector2::new(s.patient.m, s.patient.m),
            Vector2::new(s.patient.b, s.patient.b),
        ],
        s,
        false,
    );
    let mut compliance = Matrix2::zeros();
    for (col, dir) in [
        (0usize, Vector2::new(20.0, 0.0)),
        (1, Vector2::new(0.0, 5.0)),
    ] {
        let n = (10.0 / dt) as usize;
        let fp: Vec<Vector2<f64>> = (0..n)
            .map(|k| dir * raised_step(k as f64 * dt, 0.1, 0.2))
            .collect();
        let zero = vec![Vector2::zeros(); n];
        let rec = p2.run(&fp, &zero, &mut rng)?;
        let tail = n - (0.5 / dt) as usize;
        let mut fm = Vector2::zeros();
        let mut pm = Vector2::zeros();
        for k in tail..n {
            fm += rec.f_p[k];
            pm += rec.p_s[k];
        }
        let mag = fm[col];
        compliance.set_column(col, &(pm / mag));
    }
    match compliance.try_inverse() {
        Some(k) => r.set("sim2.static_stiffness", row_major(&k)),
        None => r.set("sim2.static_stiffness", Value::Null),
    }
    // Kinematic identities of sec. V.B: p_s(Q th) = p_m(th), J_s(Q th) Q = J_m(th).
    let (l1, l2) = (0.254, 0.2667);
    let q = lin2.q;
    let mut rng = Rng::new(54);
    let (mut ep, mut ej) = (0.0f64, 0.0f64);
    for _ in 0..1000 {
        let t = Vector2::new(rng.uniform() * 2.0 - 1.0, rng.uniform() * 2.0 - 1.0) * 1.5;
        let qt = q * t;
        ep = ep.max((p_slave(l1, l2, qt) - p_master(l1, l2, t)).amax());
        ej = ej.max((j_slave(l1, l2, qt) * q - j_master(l1, l2, t)).amax());
    }
    r.set("kinematics.max_position_error", ep);
    r.set("kinematics.max_jacobian_error", ej);
    // The standalone loop's spectral radius (1-DOF, M^ and beta of the scenario).
    let rp = replay_plant(s);
    r.set(
        "dob.spectral_radius.one_dof",
        replay_spectral_radius(&rp, zc, Discretisation::ZohExact)?,
    );
    r.set(
        "dob.spectral_radius_naive.one_dof",
        replay_spectral_radius(&rp, zc, Discretisation::Naive)?,
    );
    // 2-DOF: M^ = (61), the consistent Z_d diagonals of the V.B / V.C therapists, the paper's
    // (zeta, beta, sigma2) of each section.
    for (key, th2, ndob) in [
        ("two_dof_v_b", &v_b, [10.0, 50.0, 10.0]),
        ("two_dof_v_c", &v_c, [3.0, 50.0, 0.5]),
    ] {
        let f = lin2
            .fit_low_frequency(th2, Convention::Consistent, 1.0)
            .map_err(|e| SimError::scenario("therapist", e.to_string()))?;
        let zd = [f.m.diagonal(), f.b.diagonal(), f.k.diagonal()];
        let pp = crate::runner::lar::PlanarReplayPlant {
            model: crate::runner::lar::PlanarSlaveModel {
                l: [0.254, 0.2667],
                m_hat: lin2.m_s,
            },
            m_s: lin2.m_s,
            b_s: lin2.b_s,
            hand: [0.0, 0.0],
            friction: s.replay,
            ndob,
            force_noise: 0.0,
            encoder_counts: 0.0,
            dt,
        };
        r.set(
            &format!("dob.spectral_radius.{key}"),
            crate::runner::lar::planar_spectral_radius(&pp, zd, Discretisation::ZohExact)?,
        );
        r.set(
            &format!("dob.spectral_radius_naive.{key}"),
            crate::runner::lar::planar_spectral_radius(&pp, zd, Discretisation::Naive)?,
        );
    }
    Ok(r)
}

/// Acceptance of `lar-displayed-impedance` (the 2-DOF spectral radii are not computed).
pub fn accept_displayed_impedance(r: &Report) -> Vec<Check> {
    let (pm, pb, pk) = (
        num(r, "zd.printed.m"),
        num(r, "zd.printed.b"),
        num(r, "zd.printed.k"),
    );
    let ck = num(r, "zd.consistent.k");
    let sk = num(r, "sim.static_stiffness");
    let mut checks = vec![
        Check::new(
            rel(pk, 3467.36) <= 2e-4,
            format!("printed K_d {pk:.3} within 0.02 % of the paper's 3467.36"),
        ),
        Check::new(
            rel(pb, 160.14) <= 5e-3,
            format!("printed B_d {pb:.3} within 0.5 % of 160.14"),
        ),
        Check::new(
            rel(pm, 3.89) <= 2e-2,
            format!("printed M_d {pm:.3} within 2 % of 3.89"),
        ),
        Check::new(
            rel(sk, ck) <= 5e-3,
            format!(
                "simulated static stiffness {sk:.2} N/m within 0.5 % of the consistent K_d {ck:.2}"
            ),
        ),
        Check::new(
            sk / pk <= 0.8,
            format!(
                "the printed reading disagrees: simulated / printed = {:.3} <= 0.8",
                sk / pk
            ),
        ),
    ];
    for key in ["hz_0_5", "hz_1", "hz_2"] {
        let m = num(r, &format!("sim.{key}.mag_consistent"));
        let ph = num(r, &format!("sim.{key}.phase_deg_consistent"));
        let mp = num(r, &format!("sim.{key}.mag_printed"));
        checks.push(Check::new(
            (m - 1.0).abs() <= 0.01 && ph.abs() <= 3.0,
            format!("{key}: |Z_sim / Z_consistent| = {m:.4} within 0.01 of 1, phase {ph:.2} deg within 3"),
        ));
        checks.push(Check::new(
            mp <= 0.8,
            format!("{key}: |Z_sim / Z_printed| = {mp:.3} <= 0.8"),
        ));
    }
    // 2-DOF static stiffness vs the consistent K_d, entries above 50 N/m.
    let sim2 = r.get("sim2.static_stiffness").and_then(Value::as_array);
    let kd2 = r.get("zd2.v_b.consistent.k").and_then(Value::as_array);
    let ok2 = match (sim2, kd2) {
        (Some(a), Some(b)) if a.len() == 4 && b.len() == 4 => a.iter().zip(b).all(|(x, y)| {
            let (x, y) = (
                x.as_f64().unwrap_or(f64::NAN),
                y.as_f64().unwrap_or(f64::NAN),
            );
            y.abs() <= 50.0 || rel(x, y) <= 0.01
        }),
        _ => false,
    };
    checks.push(Check::new(
        ok2,
        format!("2-DOF simulated static stiffness {sim2:?} within 1 % of the consistent K_d {kd2:?} (entries above 50 N/m)"),
    ));
    let (ep, ej) = (
        num(r, "kinematics.max_position_error"),
        num(r, "kinematics.max_jacobian_error"),
    );
    checks.push(Check::new(
        ep <= 1e-12 && ej <= 1e-12,
        format!("kinematic identities: position {ep:.1e} m, Jacobian {ej:.1e} <= 1e-12"),
    ));
    let rho = num(r, "dob.spectral_radius.one_dof");
    let rb = num(r, "dob.spectral_radius.two_dof_v_b");
    let rc = num(r, "dob.spectral_radius.two_dof_v_c");
    checks.push(Check::new(
        rho < 1.0 && rb < 1.0 && rc < 1.0,
        format!(
            "standalone loop spectral radius < 1: 1-DOF {rho:.4}, 2-DOF V.B {rb:.4}, V.C {rc:.4}"
        ),
    ));
    checks
}

// ---------------------------------------------------------------------------------------------
// lar-1dof

/// One interactive session, identified.
struct Session {
    pushes: Vec<Push>,
    onsets: Vec<usize>,
    ident: Result<telerehab_core::ident::AxisIdentification, telerehab_core::ident::IdentError>,
    rec_t: Vec<f64>,
    p_m: Vec<f64>,
    f_th: Vec<f64>,
    power: Vec<f64>,
    peak_ps: f64,
}

fn session(
    s: &LarScenario,
    seed: u64,
    duration: f64,
    cfg_fc_off: bool,
) -> Result<Session, SimError> {
    let dt = s.teleop.dt;
    let n = (duration / dt) as usize;
    let ps = pushes(&s.patient, duration, seed);
    let f_star: Vec<Vector1<f64>> = push_force(&ps, dt, n)
        .into_iter()
        .map(Vector1::new)
        .collect();
    let vol: Vec<Vector1<f64>> = voluntary_force(
        s.therapist.voluntary_rms,
        s.therapist.voluntary_fc,
        dt,
        n,
        seed,
    )
    .into_iter()
    .map(Vector1::new)
    .collect();
    let mut rng = Rng::new(seed).fork(0x5345_4E53);
    let rec = plant1(s, true).run(&f_star, &vol, &mut rng)?;
    let p_m: Vec<f64> = rec.p_m.iter().map(|v| v[0]).collect();
    let f_th: Vec<f64> = rec.f_th.iter().map(|v| v[0]).collect();
    let mut icfg = ident_config(&s.ident, dt)?;
    if cfg_fc_off {
        icfg.fc = None;
    }
    let out = identify(&p_m, &f_th, &icfg);
    Ok(Session {
        pushes: ps,
        onsets: out.onsets,
        ident: out.result,
        rec_t: rec.t,
        p_m,
        f_th,
        power: out.power,
        peak_ps: rec.p_s.iter().map(|v| v[0].abs()).fold(0.0, f64::max),
    })
}

/// The per-session, per-axis rows of an identification under `key`: `pushes`, `onsets`,
/// `matched` and the lags (`lag_ms_median`, `lag_ms_max`) of the onsets to the pushes, then
/// `t_w_ms`, `nb_pos`, `nb_tot`, `mean_vaf`, `m`, `b`, `k` of `T_w*`, or `error`. Returns the
/// identification when it succeeded.
fn set_session_metrics<'a>(
    r: &mut Report,
    key: &str,
    pushes: &[Push],
    onsets: &[usize],
    result: &'a Result<AxisIdentification, IdentError>,
    dt: f64,
) -> Option<&'a AxisIdentification> {
    let (matched, lags) = match_onsets(pushes, onsets, dt);
    r.set(&format!("{key}.pushes"), pushes.len());
    r.set(&format!("{key}.onsets"), onsets.len());
    r.set(&format!("{key}.matched"), matched);
    r.set_opt(
        &format!("{key}.lag_ms_median"),
        lags.get(lags.len() / 2).copied(),
    );
    r.set_opt(&format!("{key}.lag_ms_max"), lags.last().copied());
    match result {
        Ok(id) => {
            let b = id.best();
            r.set(&format!("{key}.t_w_ms"), b.t_w * 1e3);
            r.set(&format!("{key}.nb_pos"), b.nb_pos);
            r.set(&format!("{key}.nb_tot"), id.nb_tot);
            r.set(&format!("{key}.mean_vaf"), b.vaf_avg);
            r.set(&format!("{key}.m"), b.mean[0]);
            r.set(&format!("{key}.b"), b.mean[1]);
            r.set(&format!("{key}.k"), b.mean[2]);
            Some(id)
        }
        Err(e) => {
            r.set(&format!("{key}.error"), e.to_string());
            None
        }
    }
}

/// How a replayed travel `p` (m) tracks its `ideal` (m), set under `key`: `rms_mm`, `rel_rms`
/// (RMS error / RMS ideal), `max_err_mm`, `peak_mm`. Returns `(RMS error (m), peak (m))`.
fn set_tracking(r: &mut Report, key: &str, p: &[f64], ideal: &[f64]) -> (f64, f64) {
    let m = p.len() as f64;
    let err2 = p
        .iter()
        .zip(ideal)
        .map(|(a, b)| (a - b).powi(2))
        .sum::<f64>()
        / m;
    let ideal2 = ideal.iter().map(|x| x * x).sum::<f64>() / m;
    let max_err = p
        .iter()
        .zip(ideal)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    let peak = p.iter().map(|x| x.abs()).fold(0.0, f64::max);
    r.set(&format!("{key}.rms_mm"), err2.sqrt() * 1e3);
    r.set(&format!("{key}.rel_rms"), (err2 / ideal2).sqrt());
    r.set(&format!("{key}.max_err_mm"), max_err * 1e3);
    r.set(&format!("{key}.peak_mm"), peak * 1e3);
    (err2.sqrt(), peak)
}

/// Identified `(M, B, K)` of the sessions of the scenario (their mean) and the report rows.
fn sessions_report(s: &LarScenario, r: &mut Report) -> Result<Option<(f64, f64, f64)>, SimError> {
    let dt = s.teleop.dt;
    let mut sum = [0.0; 3];
    let mut all_ok = true;
    for (i, &seed) in s.sessions.seeds.iter().enumerate() {
        let ses = session(s, seed, s.sessions.duration, false)?;
        let key = format!("sessions.{i}");
        r.set(&format!("{key}.seed"), seed);
        r.set(&format!("{key}.peak_ps_mm"), ses.peak_ps * 1e3);
        let mut e = 0.0;
        let mut tr = Trace::with_columns(
            &format!("session{i}"),
            &[
                ("t", "s"),
                ("p_m", "m"),
                ("f_th", "N"),
                ("P_abs", "W"),
                ("E_abs", "J"),
            ],
        );
        for k in 0..ses.rec_t.len() {
            e += ses.power[k] * dt;
            tr.push(&[ses.rec_t[k], ses.p_m[k], ses.f_th[k], ses.power[k], e]);
        }
        r.traces.push(tr);
        match set_session_metrics(r, &key, &ses.pushes, &ses.onsets, &ses.ident, dt) {
            Some(id) => {
                r.set(&format!("{key}.sd"), json!(id.best().sd));
                let mut tw = Trace::with_columns(
                    &format!("session{i}_windows"),
                    &[
                        ("t_w", "s"),
                        ("nb_pos", "1"),
                        ("mean_vaf", "%"),
                        ("m", "kg"),
                        ("b", "N s/m"),
                        ("k", "N/m"),
                    ],
                );
                for row in &id.table[..id.n_windows] {
                    tw.push(&[
                        row.t_w,
                        row.nb_pos as f64,
                        row.vaf_avg,
                        row.mean[0],
                        row.mean[1],
                        row.mean[2],
                    ]);
                }
                r.traces.push(tw);
                for (j, v) in id.best().mean.iter().enumerate() {
                    sum[j] += v;
                }
            }
            None => all_ok = false,
        }
    }
    let n = s.sessions.seeds.len() as f64;
    Ok(all_ok.then(|| (sum[0] / n, sum[1] / n, sum[2] / n)))
}

/// `lar-1dof`: interactive sessions, identification, and the displayed impedance of the
/// identified and of the true therapist.
pub fn one_dof(sc: &Scenario) -> Result<Report, SimError> {
    let s = lar(sc, LarStudy::OneDof, "lar-1dof")?;
    let mut r = Report::new(&s.name);
    let h = &s.therapist;
    let truth = (h.m, h.b, h.k);
    set_mbk(&mut r, "true", truth);
    let lin = linear1(s);
    let zt = fit(&lin, &therapist1(h.m, h.b, h.k), Convention::Consistent)?;
    set_mbk(&mut r, "zd_true", zt);
    if let Some(id) = sessions_report(s, &mut r)? {
        set_mbk(&mut r, "identified", id);
        set_mbk(
            &mut r,
            "identified_error",
            (
                id.0 / truth.0 - 1.0,
                id.1 / truth.1 - 1.0,
                id.2 / truth.2 - 1.0,
            ),
        );
        let zi = fit(&lin, &therapist1(id.0, id.1, id.2), Convention::Consistent)?;
        set_mbk(&mut r, "zd_identified", zi);
        let zip = fit(&lin, &therapist1(id.0, id.1, id.2), Convention::AsPrinted)?;
        set_mbk(&mut r, "zd_identified_printed", zip);
    }
    // A wrong implementation: the same first session without the pre-filter.
    let raw = session(s, s.sessions.seeds[0], s.sessions.duration, true)?;
    if let Ok(id) = raw.ident {
        r.set("no_prefilter.m", id.theta()[0]);
        r.set("no_prefilter.error_m", id.theta()[0] / truth.0 - 1.0);
    }
    r.set("paper.table2.m", json!([1.48, 1.70, 2.61]));
    r.set("paper.table2.b", json!([60.87, 52.48, 53.23]));
    r.set("paper.table2.k", json!([1085.80, 1733.83, 1543.95]));
    r.set("paper.table2.t_w_ms", json!([420, 530, 860]));
    r.set(
        "paper.table2.average",
        json!({"m": 1.92, "b": 55.54, "k": 1454.52}),
    );
    Ok(r)
}

/// Acceptance of `lar-1dof`.
pub fn accept_one_dof(r: &Report) -> Vec<Check> {
    let mut checks = Vec::new();
    let mut i = 0;
    while r.get(&format!("sessions.{i}")).is_some() {
        let k = |x: &str| num(r, &format!("sessions.{i}.{x}"));
        let (pu, on, ma) = (k("pushes"), k("onsets"), k("matched"));
        checks.push(Check::new(
            on == pu && ma >= 0.95 * pu,
            format!("session {i}: onsets {on} == pushes {pu}, matched {ma} >= 95 %"),
        ));
        let (np, nt, vaf, tw) = (k("nb_pos"), k("nb_tot"), k("mean_vaf"), k("t_w_ms"));
        checks.push(Check::new(
            np / nt >= 0.9 && vaf > 95.0 && tw <= 200.0,
            format!(
                "session {i}: Nb_pos/Nb_tot {np}/{nt} >= 0.9, VAF {vaf:.2} > 95, T_w {tw} ms <= 200"
            ),
        ));
        let errs = [
            k("m") / num(r, "true.m") - 1.0,
            k("b") / num(r, "true.b") - 1.0,
            k("k") / num(r, "true.k") - 1.0,
        ];
        checks.push(Check::new(
            errs.iter().all(|e| e.abs() <= 0.15),
            format!(
                "session {i}: M, B, K within 15 % ({:+.1}, {:+.1}, {:+.1} %)",
                errs[0] * 1e2,
                errs[1] * 1e2,
                errs[2] * 1e2
            ),
        ));
        i += 1;
    }
    if i == 0 {
        checks.push(Check::new(false, "no session in the report"));
    }
    let e = [
        num(r, "identified_error.m"),
        num(r, "identified_error.b"),
        num(r, "identified_error.k"),
    ];
    checks.push(Check::new(
        e.iter().all(|x| x.abs() <= 0.10),
        format!(
            "3-session mean within 10 %: M {:+.1}, B {:+.1}, K {:+.1} %",
            e[0] * 1e2,
            e[1] * 1e2,
            e[2] * 1e2
        ),
    ));
    let z = ["m", "b", "k"]
        .map(|x| num(r, &format!("zd_identified.{x}")) / num(r, &format!("zd_true.{x}")) - 1.0);
    checks.push(Check::new(
        z.iter().all(|x| x.abs() <= 0.10),
        format!(
            "Z_d (consistent) of the identified therapist within 10 % of the true one: {:+.1}, {:+.1}, {:+.1} %",
            z[0] * 1e2,
            z[1] * 1e2,
            z[2] * 1e2
        ),
    ));
    checks
}

// ---------------------------------------------------------------------------------------------
// lar-replay

/// The replay robot of a scenario (its stick-slip joint, hand, sensors).
pub fn replay_plant(s: &LarScenario) -> ReplayPlant {
    ReplayPlant {
        l: s.teleop.l_s,
        inertia: s.teleop.m_s,
        b_s: s.teleop.b_s,
        hand: [s.patient.m, s.patient.b],
        friction: s.replay,
        force_noise: s.sensors.force_noise,
        encoder_counts: s.sensors.encoder_counts,
        dt: s.teleop.dt,
    }
}

/// `lar-replay`: the standalone phase with and without the observer, against the ideal
/// response of the target and the interactive phase's travel.
pub fn replay(sc: &Scenario) -> Result<Report, SimError> {
    let s = lar(sc, LarStudy::Replay, "lar-replay")?;
    let mut r = Report::new(&s.name);
    let dt = s.teleop.dt;
    let lin = linear1(s);
    let h = &s.therapist;
    // The identification of lar-1dof's sessions gives the target.
    let mut scratch = Report::new("sessions");
    let id = sessions_report(s, &mut scratch)?
        .ok_or_else(|| SimError::scenario("sessions", "the identification failed"))?;
    set_mbk(&mut r, "identified", id);
    let zd_id = fit(&lin, &therapist1(id.0, id.1, id.2), Convention::Consistent)?;
    let zd_true = fit(&lin, &therapist1(h.m, h.b, h.k), Convention::Consistent)?;
    let zd_printed = fit(&lin, &therapist1(h.m, h.b, h.k), Convention::AsPrinted)?;
    set_mbk(&mut r, "zd.identified", zd_id);
    set_mbk(&mut r, "zd.true", zd_true);
    set_mbk(&mut r, "zd.true_printed", zd_printed);
    let n = (s.replay.duration / dt) as usize;
    let ps = pushes(&s.patient, s.replay.duration, s.replay.seed);
    let f_star = push_force(&ps, dt, n);
    // The interactive phase with the same patient force.
    let fv: Vec<Vector1<f64>> = f_star.iter().map(|&x| Vector1::new(x)).collect();
    let vol: Vec<Vector1<f64>> =
        voluntary_force(h.voluntary_rms, h.voluntary_fc, dt, n, s.replay.seed)
            .into_iter()
            .map(Vector1::new)
            .collect();
    let mut rng = Rng::new(s.replay.seed).fork(1);
    let inter = plant1(s, true).run(&fv, &vol, &mut rng)?;
    let peak_inter = inter.p_s.iter().map(|v| v[0].abs()).fold(0.0, f64::max);
    r.set("replay.peak_interactive_mm", peak_inter * 1e3);
    let plant = replay_plant(s);
    let runs = [
        ("dob", zd_id, ReplayMode::Dob(Discretisation::ZohExact)),
        ("none", zd_id, ReplayMode::None),
        ("coulomb_viscous", zd_id, ReplayMode::CoulombViscous),
        ("dob_naive", zd_id, ReplayMode::Dob(Discretisation::Naive)),
        (
            "dob_true_zd",
            zd_true,
            ReplayMode::Dob(Discretisation::ZohExact),
        ),
        (
            "dob_true_zd_printed",
            zd_printed,
            ReplayMode::Dob(Discretisation::ZohExact),
        ),
    ];
    for (name, zd, mode) in runs {
        let mut rng = Rng::new(s.replay.seed).fork(2);
        let rec = plant.run(zd, mode, &f_star, &mut rng)?;
        let ideal = ideal_response(zd, &rec.f_p, dt);
        let key = format!("replay.{name}");
        let (_, peak) = set_tracking(&mut r, &key, &rec.p_s, &ideal);
        r.set(&format!("{key}.peak_ratio"), peak / peak_inter);
        if name == "dob" || name == "none" {
            let mut tr = Trace::with_columns(
                &format!("replay_{name}"),
                &[
                    ("t", "s"),
                    ("p_s", "m"),
                    ("p_ideal", "m"),
                    ("f_p", "N"),
                    ("tau_s", "N m"),
                    ("tau_d_hat", "N m"),
                    ("stuck", "1"),
                ],
            );
            for (k, ideal_k) in ideal.iter().enumerate() {
                tr.push(&[
                    rec.t[k],
                    rec.p_s[k],
                    *ideal_k,
                    rec.f_p[k],
                    rec.tau_s[k],
                    rec.tau_d_hat[k],
                    rec.stuck[k],
                ]);
            }
            r.traces.push(tr);
        }
    }
    r.set(
        "replay.dob_benefit",
        num(&r, "replay.none.rms_mm") / num(&r, "replay.dob.rms_mm"),
    );
    r.set("paper.rms_mm", 0.655);
    r.set("paper.peak_mm", 12.0);
    Ok(r)
}

/// Acceptance of `lar-replay`.
pub fn accept_replay(r: &Report) -> Vec<Check> {
    let d = |x: &str| num(r, &format!("replay.dob.{x}"));
    let (rms, relr, maxe) = (d("rms_mm"), d("rel_rms"), d("max_err_mm"));
    let none = num(r, "replay.none.rms_mm");
    let cv = num(r, "replay.coulomb_viscous.rms_mm");
    let pr = d("peak_ratio");
    let prt = num(r, "replay.dob_true_zd.peak_ratio");
    let prp = num(r, "replay.dob_true_zd_printed.peak_ratio");
    vec![
        Check::new(
            rms < 1.0 && relr < 0.15 && maxe < 2.0,
            format!(
                "dob: RMS {rms:.3} mm < 1 (paper 0.655), rel {relr:.3} < 0.15, max {maxe:.2} mm < 2"
            ),
        ),
        Check::new(
            none >= 5.0 * rms,
            format!("no DOB {none:.3} mm >= 5 x dob {rms:.3} mm"),
        ),
        Check::new(
            cv >= 3.0 * rms,
            format!("Coulomb + viscous compensation {cv:.3} mm >= 3 x dob"),
        ),
        Check::new(
            (0.9..=1.1).contains(&pr) && (0.9..=1.1).contains(&prt),
            format!("peak travel vs interactive: dob {pr:.3}, dob_true_zd {prt:.3} in [0.9, 1.1]"),
        ),
        Check::new(
            prp < 0.85,
            format!("the printed (45) replays a stiffer therapist: peak ratio {prp:.3} < 0.85"),
        ),
    ]
}

// ---------------------------------------------------------------------------------------------
// lar-2dof

/// Onsets matched to pushes (-20..+60 ms), their lags (ms, sorted).
fn match_onsets(pushes: &[Push], onsets: &[usize], dt: f64) -> (usize, Vec<f64>) {
    let mut lags = Vec::new();
    for p in pushes {
        let best = onsets
            .iter()
            .map(|&k| k as f64 * dt - p.start)
            .filter(|l| (-0.02..=0.06).contains(l))
            .fold(f64::NAN, |a: f64, b| {
                if a.is_nan() || b.abs() < a.abs() {
                    b
                } else {
                    a
                }
            });
        if best.is_finite() {
            lags.push(best * 1e3);
        }
    }
    lags.sort_by(f64::total_cmp);
    (lags.len(), lags)
}

/// `lar-2dof`: three peg-in-hole sessions on the 2-DOF teleoperator (linear at home),
/// identification per axis, `Z_d` (2x2, consistent), and the standalone replay of its
/// diagonals on the (61) robot with per-joint stiction, with and without the NDOB.
pub fn two_dof(sc: &Scenario) -> Result<Report, SimError> {
    let s = lar(sc, LarStudy::TwoDof, "lar-2dof")?;
    let d = &s.two_dof;
    let mut r = Report::new(&s.name);
    let dt = s.teleop.dt;
    let lin = DfrLinear::<2>::lar_planar();
    let arm = [
        Vector2::new(d.therapist_x[0], d.therapist_y[0]),
        Vector2::new(d.therapist_x[1], d.therapist_y[1]),
        Vector2::new(d.therapist_x[2], d.therapist_y[2]),
    ];
    let plant = plant_of(
        &lin,
        arm,
        [
            Vector2::new(s.patient.m, s.patient.m),
            Vector2::new(s.patient.b, s.patient.b),
        ],
        s,
        true,
    );
    let icfg = ident_config(&s.ident, dt)?;
    let mut sums = [[0.0f64; 3]; 2];
    let mut ok = true;
    for (i, &seed) in d.seeds.iter().enumerate() {
        let (mut f_star, xs, ys) =
            crate::runner::lar::peg_in_hole(d, &s.patient, d.duration, seed, dt);
        crate::runner::lar::add_tremor(d, &mut f_star, dt);
        let n = f_star.len();
        let vx = voluntary_force(
            s.therapist.voluntary_rms,
            s.therapist.voluntary_fc,
            dt,
            n,
            seed,
        );
        let vy = voluntary_force(
            s.therapist.voluntary_rms,
            s.therapist.voluntary_fc,
            dt,
            n,
            seed ^ 0xFFFF,
        );
        let vol: Vec<Vector2<f64>> = vx
            .iter()
            .zip(&vy)
            .map(|(&a, &b)| Vector2::new(a, b))
            .collect();
        let mut rng = Rng::new(seed).fork(0x5345_4E53);
        let rec = plant.run(&f_star, &vol, &mut rng)?;
        for (axis, name, pushes) in [(0usize, "x", &xs), (1, "y", &ys)] {
            let p: Vec<f64> = rec.p_m.iter().map(|v| v[axis]).collect();
            let f: Vec<f64> = rec.f_th.iter().map(|v| v[axis]).collect();
            let out = identify(&p, &f, &icfg);
            let key = format!("sessions.{i}.{name}");
            match set_session_metrics(&mut r, &key, pushes, &out.onsets, &out.result, dt) {
                Some(id) => {
                    for (sum, v) in sums[axis].iter_mut().zip(id.best().mean) {
                        *sum += v;
                    }
                }
                None => ok = false,
            }
        }
    }
    if !ok {
        return Ok(r);
    }
    let ns = d.seeds.len() as f64;
    let truth = [d.therapist_x, d.therapist_y];
    let mut id = [[0.0; 3]; 2];
    for axis in 0..2 {
        let name = ["x", "y"][axis];
        for (j, q) in ["m", "b", "k"].iter().enumerate() {
            id[axis][j] = sums[axis][j] / ns;
            r.set(&format!("identified.{name}.{q}"), id[axis][j]);
            r.set(&format!("true.{name}.{q}"), truth[axis][j]);
            r.set(
                &format!("identified_error.{name}.{q}"),
                id[axis][j] / truth[axis][j] - 1.0,
            );
        }
    }
    let th = Mbk::diagonal(
        Vector2::new(id[0][0], id[1][0]),
        Vector2::new(id[0][1], id[1][1]),
        Vector2::new(id[0][2], id[1][2]),
    );
    let z = lin
        .fit_low_frequency(&th, Convention::Consistent, 1.0)
        .map_err(|e| SimError::scenario("two_dof", e.to_string()))?;
    r.set("zd.m", row_major(&z.m));
    r.set("zd.b", row_major(&z.b));
    r.set("zd.k", row_major(&z.k));
    let zd = [z.m.diagonal(), z.b.diagonal(), z.k.diagonal()];
    // Standalone phase.
    let rp = crate::runner::lar::PlanarReplayPlant {
        dt,
        ..crate::runner::lar::PlanarReplayPlant::of_scenario(s, &lin)
    };
    let f_star = crate::runner::lar::replay_profile(s, dt);
    let mut rms = [[0.0f64; 2]; 2];
    for (ri, (name, dob)) in [("dob", true), ("none", false)].into_iter().enumerate() {
        let mut rng = Rng::new(d.replay_seed).fork(2);
        let rec = rp.run(zd, dob, &f_star, &mut rng)?;
        for axis in 0..2 {
            let an = ["x", "y"][axis];
            let f: Vec<f64> = rec.f_p.iter().map(|v| v[axis]).collect();
            let p: Vec<f64> = rec.p_s.iter().map(|v| v[axis]).collect();
            let ideal = ideal_response((zd[0][axis], zd[1][axis], zd[2][axis]), &f, dt);
            rms[ri][axis] = set_tracking(&mut r, &format!("replay.{name}.{an}"), &p, &ideal).0;
        }
    }
    r.set("replay.dob_benefit.x", rms[1][0] / rms[0][0]);
    r.set("replay.dob_benefit.y", rms[1][1] / rms[0][1]);
    if d.tremor_amplitude > 0.0 {
        // [lar] sec. V.C, Fig. 11: the tremor trial.
        r.set("paper.t_w_ms", json!({"x": 170, "y": 240}));
        r.set("paper.identified.x", json!([1.883, 22.235, 294.599]));
        r.set("paper.identified.y", json!([0.182, 5.847, 194.156]));
        r.set("paper.zd.m", json!([4.941, 1.871]));
        r.set("paper.zd.b", json!([80.524, 82.760]));
        r.set("paper.zd.k", json!([911.294, 591.73]));
        r.set("paper.rms_mm", json!({"x": 1.7196, "y": 4.9557}));
        r.set("tremor.amplitude_N", d.tremor_amplitude);
        r.set("tremor.period_ms", 1e3 / d.tremor_hz);
    } else {
        r.set("paper.t_w_ms", json!({"x": 960, "y": 170}));
        r.set("paper.identified.x", json!([3.379, 25.15, 980.552]));
        r.set("paper.identified.y", json!([0.518, 12.96, 112.617]));
        r.set("paper.zd.m", json!([9.77, 1.23]));
        r.set("paper.zd.b", json!([180.56, 60.82]));
        r.set("paper.zd.k", json!([2316.20, 360.233]));
        r.set("paper.rms_mm", json!({"x": 1.1946, "y": 3.2927}));
    }
    Ok(r)
}

/// Acceptance of `lar-2dof` (the replay lines are the spec's provisional ceilings).
pub fn accept_two_dof(r: &Report) -> Vec<Check> {
    let mut checks = Vec::new();
    let mut i = 0;
    while r.get(&format!("sessions.{i}")).is_some() {
        for a in ["x", "y"] {
            let k = |x: &str| num(r, &format!("sessions.{i}.{a}.{x}"));
            let (np, nt, on, pu) = (k("nb_pos"), k("nb_tot"), k("onsets"), k("pushes"));
            checks.push(Check::new(
                np / nt >= 0.9 && on == pu,
                format!(
                    "session {i} {a}: Nb_pos/Nb_tot {np}/{nt} >= 0.9, onsets {on} == pushes {pu}"
                ),
            ));
        }
        i += 1;
    }
    let e = |a: &str, q: &str| num(r, &format!("identified_error.{a}.{q}"));
    checks.push(Check::new(
        e("x", "m").abs() <= 0.10 && e("x", "k").abs() <= 0.15 && e("x", "b").abs() <= 0.35,
        format!(
            "X 3-session mean: M {:+.1} % (10), B {:+.1} % (35), K {:+.1} % (15)",
            e("x", "m") * 1e2,
            e("x", "b") * 1e2,
            e("x", "k") * 1e2
        ),
    ));
    checks.push(Check::new(
        ["m", "b", "k"].iter().all(|q| e("y", q).abs() <= 0.15),
        format!(
            "Y 3-session mean within 15 %: M {:+.1}, B {:+.1}, K {:+.1} %",
            e("y", "m") * 1e2,
            e("y", "b") * 1e2,
            e("y", "k") * 1e2
        ),
    ));
    for a in ["x", "y"] {
        let rel_rms = num(r, &format!("replay.dob.{a}.rel_rms"));
        let benefit = num(r, &format!("replay.dob_benefit.{a}"));
        checks.push(Check::new(
            rel_rms < 0.2 && benefit >= 3.0,
            format!("replay {a} (provisional): dob rel RMS {rel_rms:.3} < 0.2, no-DOB / DOB {benefit:.1} >= 3"),
        ));
    }
    checks
}
