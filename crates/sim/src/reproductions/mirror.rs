//! Reproductions of \[mirror\] (therapist-in-the-loop mirror therapy): `mirror-til`
//! (scenario 1, Figs. 8-10), `mirror-gvf` (scenario 2, Figs. 11-13) and `mirror-stability`
//! (sec. III: conditions (21), (24)-(27) and the exact delayed loop against simulation).
//! Keys and acceptance lines are docs/reproductions.md's; every line starts with its
//! number (`til 4: ...`) so a test can name the line a wrong implementation fails.

use nalgebra::{Matrix2, Vector2};
use telerehab_core::stability::{TrilateralParams, TrilateralReport, rhp_roots, trilateral_check};
use telerehab_core::therapy::{DeadZone, Impedance};

use super::{Check, flag, num};
use crate::SimError;
use crate::report::Report;
use crate::runner::mirror::{
    LoopStiffness, MirrorOutcome, MirrorSim, Stiffness, run_gvf_loop, run_mirror,
};
use crate::scenario::{MirrorKind, MirrorScenario, PilLimb, Scenario, StiffnessProfile};
use crate::trace::Trace;

type V2 = Vector2<f64>;

fn mirror_scenario<'a>(
    s: &'a Scenario,
    kind: MirrorKind,
    name: &str,
) -> Result<&'a MirrorScenario, SimError> {
    match s {
        Scenario::Mirror(m) if m.kind == kind => Ok(m),
        _ => Err(SimError::scenario(
            "kind",
            format!("{name} needs a \"mirror\" scenario of kind {kind:?}"),
        )),
    }
}

// ---------------------------------------------------------------- statistics on windows

/// Sample indices of `[a, b)` (s), clipped to the run.
fn window(out: &MirrorOutcome, a: f64, b: f64) -> std::ops::Range<usize> {
    let dt = if out.t.len() > 1 {
        out.t[1] - out.t[0]
    } else {
        1.0
    };
    let lo = ((a / dt).round() as usize).min(out.t.len());
    let hi = ((b / dt).round() as usize).min(out.t.len());
    lo..hi.max(lo)
}

fn mean2(x: &[V2]) -> V2 {
    x.iter().fold(V2::zeros(), |s, v| s + v) / x.len().max(1) as f64
}

/// RMS distance from the centroid (m).
fn amplitude(x: &[V2]) -> f64 {
    let c = mean2(x);
    (x.iter().map(|v| (v - c).norm_squared()).sum::<f64>() / x.len().max(1) as f64).sqrt()
}

fn corr(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len()).max(1) as f64;
    let ma = a.iter().sum::<f64>() / n;
    let mb = b.iter().sum::<f64>() / n;
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for (x, y) in a.iter().zip(b) {
        sab += (x - ma) * (y - mb);
        saa += (x - ma) * (x - ma);
        sbb += (y - mb) * (y - mb);
    }
    sab / (saa * sbb).sqrt()
}

fn axis(x: &[V2], i: usize) -> Vec<f64> {
    x.iter().map(|v| v[i]).collect()
}

fn ptp(x: &[f64]) -> f64 {
    let (lo, hi) = x
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &v| {
            (l.min(v), h.max(v))
        });
    hi - lo
}

/// Signed shoelace area of the sampled path about its centroid (m^2; counter-clockwise > 0).
fn shoelace(x: &[V2]) -> f64 {
    let c = mean2(x);
    x.windows(2)
        .map(|w| {
            let (p, q) = (w[0] - c, w[1] - c);
            p.x * q.y - q.x * p.y
        })
        .sum::<f64>()
        * 0.5
}

fn rms_norm(x: impl Iterator<Item = f64>) -> f64 {
    let (mut s, mut n) = (0.0, 0usize);
    for v in x {
        s += v * v;
        n += 1;
    }
    (s / n.max(1) as f64).sqrt()
}

/// Least-squares `A` with `y - mean y = A (x - mean x)`.
fn linear_map(x: &[V2], y: &[V2]) -> Matrix2<f64> {
    let (mx, my) = (mean2(x), mean2(y));
    let mut sxx = Matrix2::zeros();
    let mut syx = Matrix2::zeros();
    for (a, b) in x.iter().zip(y) {
        let (a, b) = (a - mx, b - my);
        sxx += a * a.transpose();
        syx += b * a.transpose();
    }
    syx * sxx.try_inverse().unwrap_or(Matrix2::from_element(f64::NAN))
}

fn angle_deg(a: &V2, b: &V2) -> f64 {
    (a.dot(b) / (a.norm() * b.norm()))
        .clamp(-1.0, 1.0)
        .acos()
        .to_degrees()
}

fn gvf_keys(report: &mut Report, s: &MirrorScenario, out: &MirrorOutcome) {
    let n = out.f_gvf.len().max(1) as f64;
    let off = out
        .f_gvf
        .iter()
        .filter(|f| f.x == 0.0 && f.y == 0.0)
        .count() as f64
        / n;
    let in_dz = out
        .f_gvf
        .iter()
        .zip(&out.e_norm)
        .filter(|(_, e)| **e <= s.gvf.radius)
        .map(|(f, _)| f.norm())
        .fold(0.0_f64, f64::max);
    report.set("gvf.off_share", off);
    report.set("gvf.max_force_in_dead_zone", in_dz);
    let (lo, hi) = kappa_seen(out);
    report.set("kappa.min_seen", lo);
    report.set("kappa.max_seen", hi);
    report.set("bounded", out.diverged_at.is_none());
    report.set_opt("diverged_at", out.diverged_at);
}

fn kappa_seen(out: &MirrorOutcome) -> (f64, f64) {
    out.kappa
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &k| {
            (l.min(k), h.max(k))
        })
}

/// The session's trace at 100 Hz: `t, x/y of T, PFL, PIL, x_des, e, F_GVF, kappa, clamped,
/// F_phi,T` and the received packets' positions.
fn trace(name: &str, out: &MirrorOutcome) -> Trace {
    let mut tr = Trace::with_columns(
        name,
        &[
            ("t", "s"),
            ("x_t", "m"),
            ("y_t", "m"),
            ("x_pfl", "m"),
            ("y_pfl", "m"),
            ("x_pil", "m"),
            ("y_pil", "m"),
            ("x_des", "m"),
            ("y_des", "m"),
            ("e", "m"),
            ("fx_gvf", "N"),
            ("fy_gvf", "N"),
            ("kappa", "N/m"),
            ("clamped", "bool"),
            ("fx_phi", "N"),
            ("fy_phi", "N"),
            ("x_t_recv", "m"),
            ("y_t_recv", "m"),
            ("x_pil_recv", "m"),
            ("y_pil_recv", "m"),
        ],
    );
    for i in (0..out.t.len()).step_by(10) {
        tr.push(&[
            out.t[i],
            out.x_t[i].x,
            out.x_t[i].y,
            out.x_pfl[i].x,
            out.x_pfl[i].y,
            out.x_pil[i].x,
            out.x_pil[i].y,
            out.x_des[i].x,
            out.x_des[i].y,
            out.e_norm[i],
            out.f_gvf[i].x,
            out.f_gvf[i].y,
            out.kappa[i],
            f64::from(u8::from(out.clamped[i])),
            out.f_phi[i].x,
            out.f_phi[i].y,
            out.x_t_recv[i].x,
            out.x_t_recv[i].y,
            out.x_pil_recv[i].x,
            out.x_pil_recv[i].y,
        ]);
    }
    tr
}

// ---------------------------------------------------------------- mirror-til

/// `mirror-til`: runs scenario 1 and computes its keys.
pub fn til(s: &Scenario) -> Result<Report, SimError> {
    let m = mirror_scenario(s, MirrorKind::Til, "mirror-til")?;
    til_report(m, &MirrorSim::from_scenario(m))
}

/// The `mirror-til` keys of the session `sim` (the scenario's, or a modified one).
pub fn til_report(s: &MirrorScenario, sim: &MirrorSim) -> Result<Report, SimError> {
    let out = run_mirror(sim)?;
    let mut r = Report::new(&s.name);
    gvf_keys(&mut r, s, &out);
    let beta = sim.pil_mirror.beta();
    let names = ["phase1", "phase2"];
    let mut amp = [[0.0; 3]; 2];
    let mut force = [[0.0; 2]; 2];
    let side = s.square.move_time + s.square.hold_time;
    for (p, w) in s.windows.iter().take(2).enumerate() {
        let ph = names[p];
        let ix = window(&out, w[0], w[1]);
        let (xt, xf, xp) = (
            &out.x_t[ix.clone()],
            &out.x_pfl[ix.clone()],
            &out.x_pil[ix.clone()],
        );
        let (at, af, ap) = (amplitude(xt), amplitude(xf), amplitude(xp));
        amp[p] = [at, af, ap];
        r.set(&format!("amplitude.tct.{ph}"), at);
        r.set(&format!("amplitude.pfl.{ph}"), af);
        r.set(&format!("amplitude.pil.{ph}"), ap);
        r.set(&format!("ratio.pil_tct.{ph}"), ap / at);
        r.set(&format!("ratio.pfl_tct.{ph}"), af / at);
        r.set(&format!("ratio.pil_pfl.{ph}"), ap / af);
        for (i, a) in ["x", "y"].iter().enumerate() {
            let (t_i, f_i, p_i) = (axis(xt, i), axis(xf, i), axis(xp, i));
            r.set(
                &format!("axis_ratio.pfl_tct.{a}.{ph}"),
                ptp(&f_i) / ptp(&t_i),
            );
            r.set(&format!("mirror.corr.{a}.{ph}"), corr(&p_i, &f_i));
            r.set(&format!("direction.pil_tct.{a}.{ph}"), corr(&p_i, &t_i));
            if i == 0 {
                r.set(&format!("direction.pfl_tct.x.{ph}"), corr(&f_i, &t_i));
            }
        }
        let mirror_err = rms_norm(
            xp.iter()
                .zip(xf)
                .map(|(p, f)| (p - beta.component_mul(f)).norm()),
        );
        r.set(&format!("mirror.rms_error.{ph}"), mirror_err);
        let area_t = shoelace(xt);
        r.set(&format!("orientation.pil.{ph}"), shoelace(xp) / area_t);
        r.set(&format!("orientation.pfl.{ph}"), shoelace(xf) / area_t);
        let fphi = &out.f_phi[ix.clone()];
        let f_rms = rms_norm(fphi.iter().map(|f| f.norm()));
        // Mean |F_phi,T| over the last 0.5 s of each corner hold inside the window.
        let (mut hold_sum, mut hold_n) = (0.0, 0usize);
        let radial = fphi
            .iter()
            .zip(xt)
            .map(|(f, x)| {
                if x.norm() > 0.0 {
                    f.dot(x) / x.norm()
                } else {
                    0.0
                }
            })
            .sum::<f64>()
            / fphi.len().max(1) as f64;
        for i in ix.clone() {
            let t = out.t[i];
            let in_side = t - (t / side).floor() * side;
            if in_side >= side - 0.5 && in_side < side {
                hold_sum += out.f_phi[i].norm();
                hold_n += 1;
            }
        }
        let hold = hold_sum / hold_n.max(1) as f64;
        force[p] = [f_rms, hold];
        r.set(&format!("therapist_force.rms.{ph}"), f_rms);
        r.set(&format!("therapist_force.hold.{ph}"), hold);
        r.set(&format!("therapist_force.radial.{ph}"), radial);
    }
    r.set("modification.pil", amp[1][2] / amp[0][2]);
    r.set("modification.pfl", amp[1][1] / amp[0][1]);
    r.set("therapist_force.ratio.rms", force[1][0] / force[0][0]);
    r.set("therapist_force.ratio.hold", force[1][1] / force[0][1]);
    r.set("parameters.static_gain_pfl.phase1", static_gain(sim, false));
    r.set("parameters.static_gain_pfl.phase2", static_gain(sim, true));
    r.set("parameters.radius", s.gvf.radius);
    r.traces.push(trace("til", &out));
    Ok(r)
}

/// `K_des / (K_th,PFL + K_des + K_PFL)`: the share of the TCT the PFL passes statically.
fn static_gain(sim: &MirrorSim, resisting: bool) -> f64 {
    let arm = match (resisting, sim.pfl_resisting) {
        (true, Some((_, z))) => z,
        _ => sim.pfl_arm,
    };
    sim.pfl_coupling.k / (sim.pfl_local.k + sim.pfl_coupling.k + arm.k)
}

fn line(tag: &str, ok: bool, text: String) -> Check {
    Check::new(ok, format!("{tag}: {text}"))
}

/// The acceptance lines of `mirror-til`.
pub fn accept_til(r: &Report) -> Vec<Check> {
    let n = |k: &str| num(r, k);
    let ph = ["phase1", "phase2"];
    let radius = n("parameters.radius");
    let mut c = Vec::new();
    let (klo, khi) = (n("kappa.min_seen"), n("kappa.max_seen"));
    c.push(line(
        "til 1",
        flag(r, "bounded") && klo >= 350.0 && khi <= 400.0,
        format!(
            "bounded ({}) and kappa seen [{klo:.4}, {khi:.4}] within [350, 400] N/m",
            flag(r, "bounded")
        ),
    ));
    let mut ok2 = true;
    let mut t2 = String::new();
    for p in ph {
        let (cx, cy) = (
            n(&format!("mirror.corr.x.{p}")),
            n(&format!("mirror.corr.y.{p}")),
        );
        let e = n(&format!("mirror.rms_error.{p}"));
        let (opfl, opil) = (
            n(&format!("orientation.pfl.{p}")),
            n(&format!("orientation.pil.{p}")),
        );
        ok2 &= cx <= -0.98
            && cy >= 0.98
            && e >= 0.8 * radius
            && e <= 1.3 * radius
            && opfl < 0.0
            && opil > 0.0;
        t2 += &format!(
            "{p}: corr x {cx:.4} <= -0.98, y {cy:.4} >= 0.98, rms error {:.2} mm in [0.8, 1.3] R, orientation pfl {opfl:.3} < 0 < pil {opil:.3}; ",
            e * 1e3
        );
    }
    c.push(line("til 2", ok2, format!("mirror held: {t2}")));
    let mut ok3 = true;
    let mut t3 = String::new();
    for p in ph {
        let (dx, dy) = (
            n(&format!("direction.pil_tct.x.{p}")),
            n(&format!("direction.pil_tct.y.{p}")),
        );
        let fx = n(&format!("direction.pfl_tct.x.{p}"));
        ok3 &= dx >= 0.95 && dy >= 0.95 && fx <= -0.95;
        t3 += &format!("{p}: pil/tct x {dx:.4}, y {dy:.4} >= 0.95, pfl/tct x {fx:.4} <= -0.95; ");
    }
    c.push(line(
        "til 3",
        ok3,
        format!("PIL in the therapist's direction: {t3}"),
    ));
    let mut ok4 = true;
    let mut t4 = String::new();
    for (p, band) in ph.iter().zip([(0.88, 0.95), (0.76, 0.87)]) {
        let g = n(&format!("parameters.static_gain_pfl.{p}"));
        let rp = n(&format!("ratio.pfl_tct.{p}"));
        let (ax, ay) = (
            n(&format!("axis_ratio.pfl_tct.x.{p}")),
            n(&format!("axis_ratio.pfl_tct.y.{p}")),
        );
        let rpp = n(&format!("ratio.pil_pfl.{p}"));
        ok4 &= (rp - g).abs() <= 0.03 && (ax - ay).abs() <= 0.01 && rpp >= band.0 && rpp <= band.1;
        t4 += &format!(
            "{p}: pfl/tct {rp:.4} within 0.03 of {g:.4}, axis x {ax:.4} = y {ay:.4} within 0.01, pil/pfl {rpp:.4} in [{}, {}]; ",
            band.0, band.1
        );
    }
    c.push(line("til 4", ok4, format!("amplitudes: {t4}")));
    let (mp, mi) = (n("modification.pfl"), n("modification.pil"));
    c.push(line(
        "til 5",
        (0.42..=0.52).contains(&mp) && mi >= mp - 0.10 && mi <= mp + 0.02,
        format!(
            "modification pfl {mp:.4} in [0.42, 0.52], pil {mi:.4} in [pfl - 0.10, pfl + 0.02]"
        ),
    ));
    let (rh, rr) = (
        n("therapist_force.ratio.hold"),
        n("therapist_force.ratio.rms"),
    );
    let (r2, r1) = (
        n("therapist_force.radial.phase2"),
        n("therapist_force.radial.phase1"),
    );
    let h2 = n("therapist_force.hold.phase2");
    c.push(line(
        "til 6",
        rh >= 2.0 && rr >= 1.5 && r2 <= -3.0 && r1 < 0.0 && (4.0..=5.4).contains(&h2),
        format!(
            "therapist feels the resistance: ratio hold {rh:.3} >= 2, rms {rr:.3} >= 1.5, radial phase2 {r2:.3} <= -3 N, phase1 {r1:.3} < 0, hold phase2 {h2:.3} in [4.0, 5.4] N"
        ),
    ));
    let (fz, off) = (n("gvf.max_force_in_dead_zone"), n("gvf.off_share"));
    c.push(line(
        "til 7",
        fz == 0.0 && (0.35..=0.55).contains(&off),
        format!("dead zone: max force inside {fz:.4} N == 0, off share {off:.4} in [0.35, 0.55]"),
    ));
    c
}

// ---------------------------------------------------------------- mirror-gvf

/// `mirror-gvf`: the scheduled run and the adaptive run.
pub fn gvf(s: &Scenario) -> Result<Report, SimError> {
    let m = mirror_scenario(s, MirrorKind::Gvf, "mirror-gvf")?;
    let sim = MirrorSim::from_scenario(m);
    let gamma = m
        .gvf
        .adaptive_gamma
        .ok_or_else(|| SimError::scenario("gvf.adaptive_gamma", "missing for mirror-gvf"))?;
    let adaptive = MirrorSim {
        stiffness: Stiffness::Adaptive(gamma),
        ..sim.clone()
    };
    gvf_report(m, &sim, &adaptive)
}

fn loop_stats(s: &MirrorScenario, out: &MirrorOutcome, w: [f64; 2]) -> serde_json::Value {
    let ix = window(out, w[0], w[1]);
    let xp = &out.x_pil[ix.clone()];
    let xd = &out.x_des[ix.clone()];
    let xt = &out.x_t_recv[ix.clone()];
    let err = |y: &[V2]| rms_norm(xp.iter().zip(y).map(|(a, b)| (a - b).norm()));
    let a = linear_map(xd, xp);
    let side = angle_deg(&(a * V2::x()), &V2::x()).max(angle_deg(&(a * V2::y()), &V2::y()));
    let _ = s;
    let k = &out.kappa[ix.clone()];
    let num = |x: f64| {
        if x.is_finite() {
            serde_json::Value::from(x)
        } else {
            serde_json::Value::Null
        }
    };
    serde_json::json!({
        "kappa_start": num(k.first().copied().unwrap_or(f64::NAN)),
        "kappa_end": num(k.last().copied().unwrap_or(f64::NAN)),
        "gain_des": num(amplitude(xp) / amplitude(xd)),
        "gain_tct": num(amplitude(xp) / amplitude(xt)),
        "err_des": num(err(xd)),
        "err_tct": num(err(xt)),
        "side_angle": num(side),
        "offset": num((mean2(xp) - mean2(xd)).norm()),
    })
}

/// The `mirror-gvf` keys of a scheduled session and an adaptive one.
pub fn gvf_report(
    s: &MirrorScenario,
    sim: &MirrorSim,
    adaptive: &MirrorSim,
) -> Result<Report, SimError> {
    let out = run_mirror(sim)?;
    let mut r = Report::new(&s.name);
    gvf_keys(&mut r, s, &out);
    let loops: Vec<_> = s.windows.iter().map(|w| loop_stats(s, &out, *w)).collect();
    let e = |j: usize| {
        loops
            .get(j)
            .and_then(|l| l["err_des"].as_f64())
            .unwrap_or(f64::NAN)
    };
    r.set("err_ratio", e(loops.len().saturating_sub(1)) / e(1));
    r.set("loops", serde_json::Value::Array(loops));
    r.traces.push(trace("gvf", &out));
    let ad = run_mirror(adaptive)?;
    let (lo, hi) = kappa_seen(&ad);
    r.set("adaptive.kappa_min_seen", lo);
    r.set("adaptive.kappa_max_seen", hi);
    let reached = ad
        .kappa
        .iter()
        .position(|&k| k >= sim.kappa[1])
        .map(|i| ad.t[i]);
    r.set_opt("adaptive.kappa_reached_max_at", reached);
    let last = s.windows.last().copied().unwrap_or([0.0, s.duration]);
    r.set(
        "adaptive.err_des_last",
        loop_stats(s, &ad, last)["err_des"]
            .as_f64()
            .unwrap_or(f64::NAN),
    );
    r.set("adaptive.bounded", ad.diverged_at.is_none());
    r.set("parameters.kappa_max", sim.kappa[1]);
    r.set("parameters.kappa_min", sim.kappa[0]);
    r.traces.push(trace("gvf_adaptive", &ad));
    Ok(r)
}

/// The acceptance lines of `mirror-gvf`.
pub fn accept_gvf(r: &Report) -> Vec<Check> {
    let n = |k: &str| num(r, k);
    let lp = |j: usize, k: &str| {
        r.get("loops")
            .and_then(|l| l.get(j))
            .and_then(|l| l[k].as_f64())
            .unwrap_or(f64::NAN)
    };
    let (kmin, kmax) = (n("parameters.kappa_min"), n("parameters.kappa_max"));
    let mut c = Vec::new();
    let (klo, khi) = (n("kappa.min_seen"), n("kappa.max_seen"));
    c.push(line(
        "gvf 1",
        flag(r, "bounded") && klo >= kmin && khi <= kmax,
        format!(
            "bounded ({}), kappa seen [{klo:.4}, {khi:.4}] within [{kmin}, {kmax}] N/m",
            flag(r, "bounded")
        ),
    ));
    let (g0, g1, e0) = (lp(0, "gain_des"), lp(1, "gain_des"), lp(0, "err_des"));
    c.push(line(
        "gvf 2",
        g0 <= 0.2 && g1 <= 0.45 && e0 >= 0.03,
        format!("no following at low assistance: loop 0 gain {g0:.4} <= 0.2, loop 1 gain {g1:.4} <= 0.45, loop 0 error {:.2} mm >= 30 mm", e0 * 1e3),
    ));
    let mut mono = true;
    for j in 0..9 {
        mono &= lp(j + 1, "err_des") <= 1.02 * lp(j, "err_des")
            && lp(j + 1, "gain_des") >= lp(j, "gain_des") - 0.005;
    }
    let er = n("err_ratio");
    c.push(line(
        "gvf 3",
        mono && er <= 0.3,
        format!("tracking improves as kappa rises: monotone over loops 0-9 ({mono}), err ratio loop 9 / loop 1 {er:.4} <= 0.3"),
    ));
    let mut ok4 = true;
    let mut t4 = String::new();
    for j in 7..10 {
        let (g, e, gt) = (lp(j, "gain_des"), lp(j, "err_des"), lp(j, "gain_tct"));
        ok4 &= (0.86..=0.93).contains(&g)
            && (0.005..=0.0075).contains(&e)
            && (0.76..=0.84).contains(&gt);
        t4 += &format!(
            "loop {j}: gain {g:.4}, err {:.2} mm, gain/tct {gt:.4}; ",
            e * 1e3
        );
    }
    c.push(line("gvf 4", ok4, format!("full assistance (gain in [0.86, 0.93], err in [5.0, 7.5] mm, gain/tct in [0.76, 0.84]): {t4}")));
    let (a1, a9, o0, o9) = (
        lp(1, "side_angle"),
        lp(9, "side_angle"),
        lp(0, "offset"),
        lp(9, "offset"),
    );
    c.push(line(
        "gvf 5",
        a1 >= 20.0 && a9 <= 7.0 && o0 >= 0.004 && o9 <= 0.0015,
        format!(
            "asymmetry corrected: side angle loop 1 {a1:.2} >= 20 deg, loop 9 {a9:.2} <= 7 deg; offset loop 0 {:.2} >= 4 mm, loop 9 {:.2} <= 1.5 mm",
            o0 * 1e3,
            o9 * 1e3
        ),
    ));
    let (fz, off) = (n("gvf.max_force_in_dead_zone"), n("gvf.off_share"));
    c.push(line(
        "gvf 6",
        fz == 0.0 && (0.03..=0.10).contains(&off),
        format!("dead zone: max force inside {fz:.4} N == 0, off share {off:.4} in [0.03, 0.10]"),
    ));
    let (amin, amax, at, ae) = (
        n("adaptive.kappa_min_seen"),
        n("adaptive.kappa_max_seen"),
        n("adaptive.kappa_reached_max_at"),
        n("adaptive.err_des_last"),
    );
    let e9 = lp(9, "err_des");
    c.push(line(
        "gvf 7",
        amax <= kmax && amin >= kmin && at <= 32.0 && (ae - e9).abs() <= 0.1 * e9,
        format!(
            "bounded stiffness under adaptation: kappa seen [{amin:.4}, {amax:.4}] within [{kmin}, {kmax}], max reached at {at:.2} s <= 32 s, last-loop error {:.3} mm within 10 % of the scheduled {:.3} mm",
            ae * 1e3,
            e9 * 1e3
        ),
    ));
    c
}

// ---------------------------------------------------------------- mirror-stability

/// A parameter set of `mirror-stability`.
#[derive(Debug, Clone, PartialEq)]
pub struct StabilitySet {
    /// Key (`nominal_s1_relaxed`, `lowdamp_b2`, ...).
    pub name: String,
    /// Per-DOF parameters.
    pub params: TrilateralParams,
    /// Whether it is simulated as scenario 1 (the s1-based sets), with `b` when low-damped.
    pub s1_damping: Option<Option<f64>>,
}

fn with_b(z: Impedance, b: Option<f64>) -> Impedance {
    Impedance {
        b: b.unwrap_or(z.b),
        ..z
    }
}

/// The sets of the stability reproduction, from the scenario.
pub fn stability_sets(s: &MirrorScenario) -> Result<Vec<StabilitySet>, SimError> {
    let st = s
        .stability
        .as_ref()
        .ok_or_else(|| SimError::scenario("stability", "missing"))?;
    let PilLimb::Arm(pil_arm) = s.pil_limb else {
        return Err(SimError::scenario(
            "impaired.limb",
            "mirror-stability needs limb = \"arm\"",
        ));
    };
    let base = |b: Option<f64>, pfl_arm: Impedance| TrilateralParams {
        therapist_arm: s.therapist_arm,
        therapist_local: with_b(s.therapist_local, b),
        feedback: with_b(s.feedback, b),
        pfl_arm,
        pfl_local: with_b(s.pfl_local, b),
        pfl_coupling: with_b(s.pfl_coupling, b),
        pil_arm,
        pil_local: with_b(s.pil_local, b),
        kappa_min: s.gvf.kappa_min,
        kappa_max: s.gvf.kappa_max,
    };
    let mut sets = vec![StabilitySet {
        name: "nominal_s1_relaxed".into(),
        params: base(None, s.pfl_arm),
        s1_damping: Some(None),
    }];
    if let Some((_, z)) = s.pfl_resisting {
        sets.push(StabilitySet {
            name: "nominal_s1_resisting".into(),
            params: base(None, z),
            s1_damping: None,
        });
    }
    let a = &st.array;
    let mut ks = a.k_eigen;
    ks.sort_by(f64::total_cmp);
    for k in ks {
        let arm =
            Impedance::mbk(a.mass, a.damping, k).map_err(SimError::config("stability.array"))?;
        let mut p = base(None, s.pfl_arm);
        p.pil_arm = arm;
        p.kappa_min = st.array_kappa[0];
        p.kappa_max = st.array_kappa[1];
        sets.push(StabilitySet {
            name: format!("nominal_s2_k{}", k.round()),
            params: p,
            s1_damping: None,
        });
    }
    for &b in &st.lowdamp {
        sets.push(StabilitySet {
            name: format!("lowdamp_b{}", fmt_key(b)),
            params: base(Some(b), s.pfl_arm),
            s1_damping: Some(Some(b)),
        });
    }
    Ok(sets)
}

/// `0.05` -> `0_05`, `2` -> `2`.
fn fmt_key(x: f64) -> String {
    let s = format!("{x}");
    s.replace('.', "_")
}

/// The scenario-1 session with every damping of the set (`b`), the relaxed PFL throughout,
/// `duration` s, round trip `rtt` split evenly, with or without the dead zone.
pub fn s1_session(
    s: &MirrorScenario,
    b: Option<f64>,
    duration: f64,
    rtt: f64,
    dead_zone: Option<DeadZone>,
) -> MirrorSim {
    let mut sim = MirrorSim::from_scenario(s);
    sim.duration = duration;
    sim.tau1 = rtt / 2.0;
    sim.tau2 = rtt / 2.0;
    sim.pfl_resisting = None;
    sim.therapist_local = with_b(s.therapist_local, b);
    sim.feedback = with_b(s.feedback, b);
    sim.pfl_local = with_b(s.pfl_local, b);
    sim.pfl_coupling = with_b(s.pfl_coupling, b);
    sim.pil_local = with_b(s.pil_local, b);
    match dead_zone {
        Some(dz) => sim.dead_zone = dz,
        None => sim.radius = 0.0,
    }
    sim
}

/// The per-DOF sets of any mirror scenario: those of `mirror-stability` when it has a
/// `[stability]` table, else the relaxed (and resisting) functional arm with a passive impaired
/// arm, or one set per eigen-channel of a spring array; kappa from the GVF bounds.
pub fn scenario_sets(s: &MirrorScenario) -> Result<Vec<(String, TrilateralParams)>, SimError> {
    if s.stability.is_some() {
        return Ok(stability_sets(s)?
            .into_iter()
            .map(|x| (x.name, x.params))
            .collect());
    }
    let base = |pfl_arm: Impedance, pil_arm: Impedance| TrilateralParams {
        therapist_arm: s.therapist_arm,
        therapist_local: s.therapist_local,
        feedback: s.feedback,
        pfl_arm,
        pfl_local: s.pfl_local,
        pfl_coupling: s.pfl_coupling,
        pil_arm,
        pil_local: s.pil_local,
        kappa_min: s.gvf.kappa_min,
        kappa_max: s.gvf.kappa_max,
    };
    let mut out = Vec::new();
    match s.pil_limb {
        PilLimb::Arm(pil) => {
            out.push(("relaxed".to_string(), base(s.pfl_arm, pil)));
            if let Some((_, z)) = s.pfl_resisting {
                out.push(("resisting".to_string(), base(z, pil)));
            }
        }
        PilLimb::SpringArray(a) => {
            let mut ks = a.k_eigen;
            ks.sort_by(f64::total_cmp);
            for k in ks {
                let pil = Impedance::mbk(a.mass, a.damping, k)
                    .map_err(SimError::config("impaired.spring_array"))?;
                out.push((format!("channel_k{}", k.round()), base(s.pfl_arm, pil)));
            }
        }
    }
    Ok(out)
}

/// `{"paper", "dead_zone": {"sector", "b_y", "b_required", "margin", "holds"},
/// "printed_21", "holds", "reading"}` for eq. (21): `holds` is the verdict of the chosen
/// reading (`dead_zone` or the paper's sector); the object of `telerehab stability circle
/// --json` and of Python's `circle_criterion`.
pub fn circle_json(
    c: &telerehab_core::stability::CircleCriterion,
    dead_zone: bool,
) -> serde_json::Value {
    let reading = |r: telerehab_core::stability::CircleReading| {
        serde_json::json!({
            "sector": [r.sector_min, r.sector_max],
            "b_y": r.b_y,
            "b_required": r.b_required,
            "margin": r.margin,
            "holds": r.holds,
        })
    };
    serde_json::json!({
        "paper": reading(c.paper),
        "dead_zone": reading(c.dead_zone),
        "printed_21": c.printed_21,
        "holds": if dead_zone { c.dead_zone.holds } else { c.paper.holds },
        "reading": if dead_zone { "dead_zone" } else { "paper" },
    })
}

/// The checker's readings as JSON, with the keys of a `mirror-stability` set:
/// `circle.<paper|dead_zone>.<b_y|b_required|holds>`, `circle.printed_21`, `small_gain.*`,
/// `lti.*` (`lti.rhp_roots_kappa_max` / `_kappa_min` at `lti.rtt`).
pub fn checker_json(c: &TrilateralReport) -> serde_json::Value {
    let mut r = Report::new("");
    set_checker(&mut r, "", c);
    let opt = |x: Option<usize>| x.map_or(serde_json::Value::Null, serde_json::Value::from);
    r.set("lti.rtt", c.lti.rtt);
    r.set("lti.rhp_roots_kappa_max", opt(c.lti.rhp_roots_kappa_max));
    r.set(
        "lti.rhp_roots_kappa_min_at_rtt",
        opt(c.lti.rhp_roots_kappa_min),
    );
    r.set_opt(
        "lti.delay_margin_rtt_kappa_min",
        c.lti.delay_margin_rtt_kappa_min,
    );
    r.set("lti.stable_at_rtt", c.lti.stable_at_rtt);
    r.set("paper_conditions_hold", c.paper_conditions_hold);
    r.set("small_gain.product_upper", c.small_gain.product_upper);
    for (reading, v) in [("paper", c.circle.paper), ("dead_zone", c.circle.dead_zone)] {
        r.set(&format!("circle.{reading}.margin"), v.margin);
    }
    r.metrics
}

fn set_checker(r: &mut Report, name: &str, c: &TrilateralReport) {
    let k = |x: &str| {
        if name.is_empty() {
            x.to_string()
        } else {
            format!("{name}.{x}")
        }
    };
    for (reading, v) in [("paper", c.circle.paper), ("dead_zone", c.circle.dead_zone)] {
        r.set(&k(&format!("circle.{reading}.b_y")), v.b_y);
        r.set(&k(&format!("circle.{reading}.b_required")), v.b_required);
        r.set(&k(&format!("circle.{reading}.holds")), v.holds);
    }
    r.set(&k("circle.printed_21"), c.circle.printed_21);
    let s = &c.small_gain;
    r.set(&k("small_gain.l1_xi7"), s.l1_xi7.value);
    r.set(&k("small_gain.l1_xi1"), s.l1_xi1.value);
    r.set(&k("small_gain.l1_xi3"), s.l1_xi3.value);
    r.set(&k("small_gain.l1_sigma1"), s.l1_sigma1.value);
    r.set(&k("small_gain.l1_sigma2"), s.l1_sigma2.value);
    r.set(&k("small_gain.product"), s.product);
    r.set(&k("small_gain.holds"), s.holds);
    r.set(&k("small_gain.factorwise_holds"), s.factorwise_holds);
    r.set(&k("small_gain.printed_25_27_holds"), s.printed_25_27_holds);
    r.set(&k("small_gain.l1_xi7_kappa_min"), s.l1_xi7_kappa_min.value);
    r.set(&k("small_gain.l1_xi7_printed_22"), s.l1_xi7_printed_22);
    r.set(
        &k("small_gain.reason"),
        s.reason
            .map_or(serde_json::Value::Null, serde_json::Value::from),
    );
    r.set(&k("lti.hinf_loop_kappa_max"), c.lti.hinf_loop_kappa_max);
    r.set(&k("lti.hinf_loop_kappa_min"), c.lti.hinf_loop_kappa_min);
    r.set_opt(&k("lti.delay_margin_rtt"), c.lti.delay_margin_rtt);
    r.set(
        &k("lti.rhp_roots_kappa_min.rtt_0_2"),
        c.lti
            .rhp_roots_kappa_min
            .map_or(serde_json::Value::Null, serde_json::Value::from),
    );
}

/// `mirror-stability`: the checker on every set, the simulations and the GVF-loop runs.
pub fn stability(s: &Scenario) -> Result<Report, SimError> {
    let m = mirror_scenario(s, MirrorKind::Stability, "mirror-stability")?;
    let st = m
        .stability
        .as_ref()
        .ok_or_else(|| SimError::scenario("stability", "missing"))?;
    let rtt = m.tau1 + m.tau2;
    let mut r = Report::new(&m.name);
    let err = |e: telerehab_core::stability::TrilateralError| {
        SimError::scenario("stability", e.to_string())
    };
    for set in stability_sets(m)? {
        let c = trilateral_check(&set.params, rtt).map_err(err)?;
        set_checker(&mut r, &set.name, &c);
        let l = set
            .params
            .loop_gain(set.params.kappa_max)
            .map_err(|e| SimError::scenario("stability", e.to_string()))?;
        for &t in &st.rtts {
            let n = rhp_roots(&l, t).ok();
            r.set(
                &format!("{}.lti.rhp_roots.rtt_{}", set.name, fmt_key(t)),
                n.map_or(serde_json::Value::Null, serde_json::Value::from),
            );
        }
        if let Some(b) = set.s1_damping {
            for (key, dz) in [("dead_zone", Some(DeadZone::Hard)), ("no_dead_zone", None)] {
                let out = run_mirror(&s1_session(m, b, st.sim_duration, rtt, dz))?;
                r.set(
                    &format!("{}.sim.{key}.bounded", set.name),
                    out.diverged_at.is_none(),
                );
                r.set_opt(
                    &format!("{}.sim.{key}.diverged_at", set.name),
                    out.diverged_at,
                );
            }
        }
    }
    // The b = 2 set (the last low-damped one) at the short round trip, and the sweep.
    if let Some(&b) = st.lowdamp.iter().find(|&&b| b == 2.0).or(st.lowdamp.last()) {
        let name = format!("lowdamp_b{}", fmt_key(b));
        let out = run_mirror(&s1_session(
            m,
            Some(b),
            st.sim_duration,
            st.short_rtt,
            Some(DeadZone::Hard),
        ))?;
        r.set(
            &format!("sim_{name}_rtt_{}.bounded", fmt_key(st.short_rtt)),
            out.diverged_at.is_none(),
        );
        let out = run_mirror(&s1_session(m, Some(b), st.sim_duration, st.short_rtt, None))?;
        r.set(
            &format!(
                "sim_{name}_rtt_{}.no_dead_zone_bounded",
                fmt_key(st.short_rtt)
            ),
            out.diverged_at.is_none(),
        );
        for &t in &st.rtt_sweep {
            for (key, dz) in [("dead_zone", Some(DeadZone::Hard)), ("no_dead_zone", None)] {
                let out = run_mirror(&s1_session(m, Some(b), st.sim_duration, t, dz))?;
                r.set_opt(
                    &format!("sweep_{name}.{key}.rtt_{}.diverged_at", fmt_key(t)),
                    out.diverged_at,
                );
            }
        }
    }
    // b = 3 with the soft dead zone (reported).
    if st.lowdamp.contains(&3.0) {
        let out = run_mirror(&s1_session(
            m,
            Some(3.0),
            st.sim_duration,
            rtt,
            Some(DeadZone::Soft),
        ))?;
        r.set_opt("lowdamp_b3.sim.soft_dead_zone.diverged_at", out.diverged_at);
    }
    // The GVF loop alone.
    let a = &st.array;
    for &b_y in &st.gvf_loop_b_y {
        let local = Impedance::mbk(m.pil_local.m, b_y - a.damping, m.pil_local.k)
            .map_err(SimError::config("stability.gvf_loop.b_y"))?;
        for range in &st.gvf_loop_kappa {
            let key = format!(
                "gvf_loop.b_y_{}.k{}_{}",
                fmt_key(b_y),
                fmt_key(range[0]),
                fmt_key(range[1])
            );
            // The worst channel of (21): the smallest eigen-stiffness.
            let k_y = local.k + a.k_eigen[0].min(a.k_eigen[1]);
            let c = telerehab_core::stability::circle_criterion(
                m.pil_local.m + a.mass,
                b_y,
                k_y,
                range[0],
                range[1],
            )
            .map_err(SimError::config("stability.gvf_loop"))?;
            r.set(&format!("{key}.circle_holds"), c.paper.holds);
            r.set(&format!("{key}.circle_dead_zone_holds"), c.dead_zone.holds);
            r.set(&format!("{key}.b_required"), c.paper.b_required);
            let run = |stiff| {
                run_gvf_loop(
                    local,
                    a,
                    m.gvf.radius,
                    *range,
                    stiff,
                    st.gvf_loop_duration,
                    st.gvf_loop_offset,
                    st.gvf_loop_last,
                    m.dt,
                )
            };
            let adv = run(LoopStiffness::Adversarial)?;
            let slow = run(LoopStiffness::Profile(StiffnessProfile::Rise {
                start: 1.0,
                end: 400.0,
                rise_time: 110.0,
            }))?;
            r.set(&format!("{key}.adversarial_growth"), adv);
            r.set(
                &format!("{key}.adversarial_bounded"),
                adv.is_finite() && adv < 1.0,
            );
            r.set(&format!("{key}.slow_growth"), slow);
        }
    }
    // Printed (25) read pointwise does not imply (24): the specification's counterexample.
    let cx = telerehab_core::stability::TransferFunction::new(&[400.0], &[1.5, 35.85, 425.0])
        .map_err(|e| SimError::scenario("stability", e.to_string()))?;
    let hinf = telerehab_core::stability::hinf_norm(&cx, Default::default()).map(|h| h.peak);
    let l1 = telerehab_core::stability::l1_norm(&cx).map(|n| n.value);
    r.set_opt("counterexample_25.hinf", hinf.ok());
    r.set_opt("counterexample_25.l1", l1.ok());
    r.set("rtt", rtt);
    Ok(r)
}

/// Section 8's reference values (spec): per set, product (24), `l1_xi7`, `l1_xi1`,
/// `l1_xi3`, `l1_sigma1`, `hinf_loop_kappa_max`, `hinf_loop_kappa_min`,
/// `circle.paper.b_required`, `circle.dead_zone.b_required`, `l1_xi7_kappa_min`.
const REFERENCE: [(&str, [f64; 10]); 7] = [
    (
        "nominal_s1_relaxed",
        [
            0.3148, 0.9412, 0.8929, 0.3746, 0.8403, 0.2682, 0.2660, 1.532, 19.13, 0.9333,
        ],
    ),
    (
        "nominal_s1_resisting",
        [
            0.1728, 0.9412, 0.4902, 0.3746, 0.4614, 0.1472, 0.1460, 1.532, 19.13, 0.9333,
        ],
    ),
    (
        "nominal_s2_k15",
        [
            0.3185, 0.9524, 0.8929, 0.3746, 0.8503, 0.2714, 0.0136, 15.91, 16.02, 0.0476,
        ],
    ),
    (
        "nominal_s2_k60",
        [
            0.2877, 0.8602, 0.8929, 0.3746, 0.7680, 0.2451, 0.0043, 13.44, 13.5, 0.0152,
        ],
    ),
    (
        "lowdamp_b6",
        [
            1.3283, 2.5686, 1.4069, 0.5420, 2.4509, 0.8142, 0.8252, 1.532, 19.13, 2.3987,
        ],
    ),
    (
        "lowdamp_b3",
        [
            2.6464, 3.3968, 1.9868, 0.6528, 4.0541, 1.5207, 1.6018, 1.532, 19.13, 3.1686,
        ],
    ),
    (
        "lowdamp_b2",
        [
            3.6289, 3.8131, 2.3462, 0.7218, 5.0277, 2.0236, 2.1784, 1.532, 19.13, 3.5558,
        ],
    ),
];
const REFERENCE_KEYS: [&str; 10] = [
    "small_gain.product",
    "small_gain.l1_xi7",
    "small_gain.l1_xi1",
    "small_gain.l1_xi3",
    "small_gain.l1_sigma1",
    "lti.hinf_loop_kappa_max",
    "lti.hinf_loop_kappa_min",
    "circle.paper.b_required",
    "circle.dead_zone.b_required",
    "small_gain.l1_xi7_kappa_min",
];
/// Reference verdicts: (21) paper, (21) dead zone, printed (21), (24), (25')-(27'),
/// printed (25)-(27), roots at rtt 0 / 0.05 / 0.2, roots at kappa_min rtt 0.2.
const VERDICTS: [(&str, [bool; 6], [u64; 4]); 7] = [
    (
        "nominal_s1_relaxed",
        [true, true, true, true, true, true],
        [0, 0, 0, 0],
    ),
    (
        "nominal_s1_resisting",
        [true, true, true, true, true, true],
        [0, 0, 0, 0],
    ),
    (
        "nominal_s2_k15",
        [true, true, true, true, true, true],
        [0, 0, 0, 0],
    ),
    (
        "nominal_s2_k60",
        [true, true, true, true, true, true],
        [0, 0, 0, 0],
    ),
    (
        "lowdamp_b6",
        [true, false, true, false, false, false],
        [0, 0, 0, 0],
    ),
    (
        "lowdamp_b3",
        [true, false, true, false, false, false],
        [0, 0, 2, 2],
    ),
    (
        "lowdamp_b2",
        [true, false, false, false, false, false],
        [0, 2, 2, 2],
    ),
];

/// The acceptance lines of `mirror-stability`.
pub fn accept_stability(r: &Report) -> Vec<Check> {
    let n = |k: &str| num(r, k);
    let f = |k: &str| flag(r, k);
    let int = |k: &str| r.get(k).and_then(|v| v.as_u64());
    let mut c = Vec::new();
    // 1. Analytic numbers and verdicts.
    let mut worst = (0.0_f64, String::new());
    for (set, vals) in REFERENCE {
        for (key, reference) in REFERENCE_KEYS.iter().zip(vals) {
            let v = n(&format!("{set}.{key}"));
            // 0.5 %, or half a unit of the reference's 4th decimal for tiny values.
            let dev = (v - reference).abs() / (0.005 * reference.abs()).max(0.5e-4);
            if dev.is_nan() || dev > worst.0 {
                worst = (
                    if dev.is_nan() { f64::INFINITY } else { dev },
                    format!("{set}.{key} = {v:.5} (ref {reference})"),
                );
            }
        }
    }
    let mut verdicts_ok = true;
    let mut bad = Vec::new();
    for (set, flags, roots) in VERDICTS {
        let got = [
            f(&format!("{set}.circle.paper.holds")),
            f(&format!("{set}.circle.dead_zone.holds")),
            f(&format!("{set}.circle.printed_21")),
            f(&format!("{set}.small_gain.holds")),
            f(&format!("{set}.small_gain.factorwise_holds")),
            f(&format!("{set}.small_gain.printed_25_27_holds")),
        ];
        let got_roots = [
            int(&format!("{set}.lti.rhp_roots.rtt_0")),
            int(&format!("{set}.lti.rhp_roots.rtt_0_05")),
            int(&format!("{set}.lti.rhp_roots.rtt_0_2")),
            int(&format!("{set}.lti.rhp_roots_kappa_min.rtt_0_2")),
        ];
        if got != flags || got_roots.iter().zip(roots).any(|(g, w)| *g != Some(w)) {
            verdicts_ok = false;
            bad.push(set);
        }
    }
    let (cx_h, cx_l) = (n("counterexample_25.hinf"), n("counterexample_25.l1"));
    let cx_ok = cx_h <= 1.0
        && cx_l > 1.0
        && (cx_h - 0.9412).abs() <= 0.005 * 0.9412
        && (cx_l - 1.0239).abs() <= 0.005 * 1.0239;
    let m3 = n("lowdamp_b3.lti.delay_margin_rtt");
    let m2 = n("lowdamp_b2.lti.delay_margin_rtt");
    let margins_ok =
        (m3 - 0.07939).abs() <= 0.02 * 0.07939 && (m2 - 0.03582).abs() <= 0.02 * 0.03582;
    c.push(line(
        "stability 1",
        worst.0 <= 1.0 && verdicts_ok && margins_ok && cx_ok,
        format!(
            "analytic numbers within 0.5 % of the reference (worst: {}, {:.2} of the tolerance), verdicts identical (differ: {bad:?}), delay margins b3 {m3:.5} s (ref 0.07939), b2 {m2:.5} s (ref 0.03582) within 2 %; printed (25) not sufficient: sup {cx_h:.4} <= 1 < L1 {cx_l:.4} (ref 0.9412, 1.0239)",
            worst.1, worst.0
        ),
    ));
    // 2. Nominal sets.
    let nominal = [
        "nominal_s1_relaxed",
        "nominal_s1_resisting",
        "nominal_s2_k15",
        "nominal_s2_k60",
    ];
    let mut ok2 = true;
    let mut t2 = String::new();
    for set in nominal {
        let p = n(&format!("{set}.small_gain.product"));
        let ok = f(&format!("{set}.circle.paper.holds"))
            && f(&format!("{set}.circle.dead_zone.holds"))
            && p < 1.0
            && int(&format!("{set}.lti.rhp_roots.rtt_0_2")) == Some(0)
            && r.get(&format!("{set}.lti.delay_margin_rtt")) == Some(&serde_json::Value::Null);
        ok2 &= ok;
        t2 += &format!("{set} product {p:.4}; ");
    }
    let sim_ok = f("nominal_s1_relaxed.sim.dead_zone.bounded")
        && f("nominal_s1_relaxed.sim.no_dead_zone.bounded");
    c.push(line(
        "stability 2",
        ok2 && sim_ok,
        format!("nominal sets: (21) both readings, (24) < 1, no RHP root at 0.2 s, infinite margin: {t2}simulations bounded ({sim_ok})"),
    ));
    // 3. b = 6: sufficient, not necessary.
    let s6 = "lowdamp_b6";
    let (p6, h6, h6m) = (
        n(&format!("{s6}.small_gain.product")),
        n(&format!("{s6}.lti.hinf_loop_kappa_max")),
        n(&format!("{s6}.lti.hinf_loop_kappa_min")),
    );
    let ok3 = !f(&format!("{s6}.small_gain.holds"))
        && !f(&format!("{s6}.small_gain.factorwise_holds"))
        && h6 < 1.0
        && h6m < 1.0
        && r.get(&format!("{s6}.lti.delay_margin_rtt")) == Some(&serde_json::Value::Null)
        && f(&format!("{s6}.sim.dead_zone.bounded"))
        && f(&format!("{s6}.sim.no_dead_zone.bounded"));
    c.push(line(
        "stability 3",
        ok3,
        format!("lowdamp_b6: (24) fails ({p6:.4}) and (25')-(27') fail, yet sup|L| {h6:.4} / {h6m:.4} < 1, infinite margin, simulations bounded with and without dead zone"),
    ));
    // 4. b = 2: a real delay margin.
    let s2 = "lowdamp_b2";
    let p2 = n(&format!("{s2}.small_gain.product"));
    let d_dz = n(&format!("{s2}.sim.dead_zone.diverged_at"));
    let d_no = n(&format!("{s2}.sim.no_dead_zone.diverged_at"));
    let short = f("sim_lowdamp_b2_rtt_0_02.bounded");
    let ok4 = !f(&format!("{s2}.small_gain.holds"))
        && int(&format!("{s2}.lti.rhp_roots.rtt_0")) == Some(0)
        && int(&format!("{s2}.lti.rhp_roots.rtt_0_05")) == Some(2)
        && int(&format!("{s2}.lti.rhp_roots.rtt_0_2")) == Some(2)
        && (m2 - 0.03582).abs() <= 0.02 * 0.03582
        && d_dz <= 30.0
        && d_no <= 30.0
        && short
        && f(&format!("{s2}.circle.paper.holds"));
    c.push(line(
        "stability 4",
        ok4,
        format!("lowdamp_b2: (24) fails ({p2:.4}); roots 0 / 2 / 2 at RTT 0 / 0.05 / 0.2 s; margin {m2:.5} s; diverges at {d_dz:.3} s (dead zone) and {d_no:.3} s (none) <= 30 s; bounded at RTT 0.02 s ({short}); (21) holds in the paper's sector"),
    ));
    // 5. Circle criterion against the GVF loop.
    let g = |b: &str, k: &str, x: &str| format!("gvf_loop.b_y_{b}.{k}.{x}");
    let ok5 = f(&g("47", "k350_400", "circle_holds"))
        && f(&g("47", "k1_400", "circle_holds"))
        && n(&g("47", "k350_400", "adversarial_growth")) < 1.0
        && n(&g("47", "k1_400", "adversarial_growth")) < 1.0
        && f(&g("3", "k350_400", "circle_holds"))
        && n(&g("3", "k350_400", "adversarial_growth")) < 1.0
        && !f(&g("3", "k1_400", "circle_holds"))
        && !f(&g("3", "k1_400", "adversarial_bounded"))
        && n(&g("3", "k1_400", "slow_growth")) < 1.0;
    c.push(line(
        "stability 5",
        ok5,
        format!(
            "circle criterion vs the GVF loop: B_Y = 47 holds for [350, 400] (needs {:.3}) and [1, 400] (needs {:.3}), adversarial growth {:.3e} / {:.3e} < 1; B_Y = 3 holds for [350, 400] (growth {:.3e}), fails for [1, 400] and the adversarial run diverges (growth {:?}), the slow profile decays ({:.3e})",
            n(&g("47", "k350_400", "b_required")),
            n(&g("47", "k1_400", "b_required")),
            n(&g("47", "k350_400", "adversarial_growth")),
            n(&g("47", "k1_400", "adversarial_growth")),
            n(&g("3", "k350_400", "adversarial_growth")),
            r.get(&g("3", "k1_400", "adversarial_growth")),
            n(&g("3", "k1_400", "slow_growth")),
        ),
    ));
    // 6. No set for which (21) and (24) hold diverges.
    let mut ok6 = true;
    for (set, _) in REFERENCE {
        let both = f(&format!("{set}.circle.paper.holds")) && f(&format!("{set}.small_gain.holds"));
        for key in ["dead_zone", "no_dead_zone"] {
            if both && r.get(&format!("{set}.sim.{key}.bounded")).is_some() {
                ok6 &= f(&format!("{set}.sim.{key}.bounded"));
            }
        }
    }
    c.push(line(
        "stability 6",
        ok6,
        "no set for which (21) and (24) both hold diverges".to_string(),
    ));
    c
}
