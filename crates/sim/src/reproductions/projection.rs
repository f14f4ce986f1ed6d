//! Reproductions of \[projection\] (projection-based force reflection): `projection-experiment`
//! and `projection-task-inversion`. Acceptance lines are docs/reproductions.md's.
//!
//! Generic keys of a projection scenario (`<run>` and `<net>` are the scenario's names):
//! - `ratio.<run>.<net>`: mean |v_p| over `analysis.after` / mean |v_p| over
//!   `analysis.before`;
//! - `opposing_share.<run>.<net>`: share of the samples from `analysis.opposing_from` on
//!   during which the reflected force opposes the patient's velocity, `f_r v_p > 0` (the
//!   patient feels `-f_r`, eq. 9);
//! - `force_ratio.<run>.<net>`: mean |f_r| / mean |f_th| over the same samples (`f_th` at
//!   the therapist's site);
//! - `bounded.<run>.<net>`, `diverged_at.<run>.<net>` (s or null);
//! - `beta`: the augmented run's virtual-therapist gain; `baseline_gain`: the small-gain
//!   baseline's `kappa`; `small_gain.{product,verdict,reason}`: eq. (15) for `H_s`, `Z_p`.

use telerehab_core::stability::{Verdict, small_gain};

use super::{Check, flag, num};
use crate::SimError;
use crate::metrics::{self, Window};
use crate::report::Report;
use crate::runner::{ProjectionOutcome, run_projection};
use crate::scenario::{ProjectionScenario, ReflectionLaw, Scenario};

fn projection_scenario<'a>(
    s: &'a Scenario,
    name: &str,
) -> Result<&'a ProjectionScenario, SimError> {
    match s {
        Scenario::Projection(p) => Ok(p),
        _ => Err(SimError::scenario(
            "experiment",
            format!("{name} needs a \"projection\" scenario"),
        )),
    }
}

fn col<'a>(out: &'a ProjectionOutcome, name: &str) -> &'a [f64] {
    out.trace.column(name).unwrap_or(&[])
}

/// Share of samples in `w` with `f_r v_p > 0`.
pub fn opposing_share(t: &[f64], f_r: &[f64], v: &[f64], w: Window) -> Option<f64> {
    let (mut n, mut k) = (0usize, 0usize);
    for i in w.indices(t) {
        n += 1;
        if f_r[i] * v[i] > 0.0 {
            k += 1;
        }
    }
    (n > 0).then(|| k as f64 / n as f64)
}

fn end_of(s: &ProjectionScenario, out: &ProjectionOutcome) -> f64 {
    out.diverged_at.unwrap_or(s.duration)
}

fn bounded(s: &ProjectionScenario, out: &ProjectionOutcome) -> bool {
    metrics::bounded(
        col(out, "t"),
        col(out, "v_p"),
        end_of(s, out),
        out.diverged_at.is_some(),
        s.analysis.tail,
        s.analysis.growth,
    )
}

/// Runs every run under every network, in scenario order (networks outer).
pub fn run_all(s: &ProjectionScenario) -> Result<Vec<ProjectionOutcome>, SimError> {
    let mut outs = Vec::new();
    for net in &s.networks {
        for run in &s.runs {
            outs.push(run_projection(s, run, net)?);
        }
    }
    Ok(outs)
}

fn add_small_gain(report: &mut Report, s: &ProjectionScenario) {
    let sg = small_gain(s.h_s.transfer_function(), &s.patient_impedance);
    report.set_opt("small_gain.product", sg.product);
    match sg.verdict {
        Verdict::Stable => {
            report.set("small_gain.verdict", "stable");
            report.set("small_gain.reason", serde_json::Value::Null);
        }
        Verdict::NotProvable(r) => {
            report.set("small_gain.verdict", "not_provable");
            report.set("small_gain.reason", r.to_string());
        }
    }
}

/// The generic report of a projection scenario (see the module docs for the keys).
pub fn projection_report(s: &ProjectionScenario) -> Result<Report, SimError> {
    let outs = run_all(s)?;
    let mut report = Report::new(&s.name);
    let a = s.analysis;
    for out in &outs {
        let (r, n) = (&out.run, &out.network);
        let t = col(out, "t");
        let v = col(out, "v_p");
        let f_r = col(out, "f_r");
        let f_th = col(out, "f_th");
        let end = end_of(s, out);
        let before = metrics::mean_abs(t, v, Window::new(a.before.0, a.before.1));
        let after = metrics::mean_abs(t, v, Window::new(a.after.0, a.after.1.min(end)));
        let ratio = match (before, after) {
            (Some(b), Some(x)) if b > 1e-12 && out.diverged_at.is_none() => Some(x / b),
            _ => None,
        };
        report.set_opt(&format!("ratio.{r}.{n}"), ratio);
        let w = Window::new(a.opposing_from, end + 1e-9);
        report.set_opt(
            &format!("opposing_share.{r}.{n}"),
            opposing_share(t, f_r, v, w),
        );
        report.set_opt(
            &format!("force_ratio.{r}.{n}"),
            metrics::force_reflection_ratio(t, f_r, f_th, w),
        );
        report.set(&format!("bounded.{r}.{n}"), bounded(s, out));
        report.set_opt(&format!("diverged_at.{r}.{n}"), out.diverged_at);
    }
    for run in &s.runs {
        match run.law {
            ReflectionLaw::Augmented(c) => report.set("beta", c.beta()),
            ReflectionLaw::SmallGainDirect { kappa, gamma } => {
                report.set("baseline_gain", kappa);
                report.set("baseline_loop_gain", gamma);
            }
            _ => {}
        }
    }
    add_small_gain(&mut report, s);
    report.traces = outs.into_iter().map(|o| o.trace).collect();
    Ok(report)
}

/// `projection-task-inversion`: the generic report.
pub fn task_inversion(s: &Scenario) -> Result<Report, SimError> {
    projection_report(projection_scenario(s, "projection-task-inversion")?)
}

/// The two delay readings of docs/reproductions.md.
pub const TASK_INVERSION_DELAYS: [&str; 2] = ["rtt_2s", "oneway_2s"];

/// Acceptance of `projection-task-inversion`, for both delays.
pub fn accept_task_inversion(r: &Report) -> Vec<Check> {
    let mut checks = Vec::new();
    for d in TASK_INVERSION_DELAYS {
        let g = |k: &str, alg: &str| num(r, &format!("{k}.{alg}.{d}"));
        let (rb, ob) = (g("ratio", "baseline"), g("opposing_share", "baseline"));
        checks.push(Check::new(
            rb < 1.0 && ob > 0.30,
            format!(
                "{d}: baseline task inversion: ratio {rb:.3} < 1, opposing share {:.1} % > 30 %",
                100.0 * ob
            ),
        ));
        let (rp, op) = (g("ratio", "projection"), g("opposing_share", "projection"));
        checks.push(Check::new(
            op < 0.05 && rp >= 0.95,
            format!(
                "{d}: projection opposing share {:.2} % < 5 %, ratio {rp:.3} >= 0.95",
                100.0 * op
            ),
        ));
        let ra = g("ratio", "augmented");
        checks.push(Check::new(
            ra >= rp + 0.05,
            format!("{d}: augmented ratio {ra:.3} >= projection {rp:.3} + 0.05"),
        ));
        let all = ["baseline", "projection", "augmented"]
            .iter()
            .all(|a| flag(r, &format!("bounded.{a}.{d}")));
        checks.push(Check::new(all, format!("{d}: all three bounded")));
    }
    checks
}

/// `projection-experiment`: the projection on throughout (`projection_on`) and switched off
/// after 5 s (`switch_off`), under the scenario's single network.
pub fn experiment(s: &Scenario) -> Result<Report, SimError> {
    let p = projection_scenario(s, "projection-experiment")?;
    let net = p
        .networks
        .first()
        .ok_or_else(|| SimError::scenario("networks", "one network is needed"))?;
    let find = |name: &str| {
        p.runs
            .iter()
            .find(|r| r.name == name)
            .ok_or_else(|| SimError::scenario("runs", format!("a run named `{name}` is needed")))
    };
    let on_run = find("projection_on")?;
    let off_run = find("switch_off")?;
    let on = run_projection(p, on_run, net)?;
    let off = run_projection(p, off_run, net)?;
    let mut report = Report::new(&p.name);
    let t = col(&on, "t");
    let v = col(&on, "v_p");
    let f_r = col(&on, "f_r");
    let f_hat = col(&on, "f_th_hat");
    let w = Window::new(p.analysis.opposing_from, end_of(p, &on) + 1e-9);
    report.set("bounded.projection_on", bounded(p, &on));
    report.set_opt("opposing_share.projection_on", opposing_share(t, f_r, v, w));
    // Fig. 1 (right): whenever the delayed therapist force opposes the patient's velocity
    // (f_th_hat v_p > 0: it would resist), nothing is reflected.
    let (mut n_opp, mut max_opp) = (0usize, 0.0_f64);
    for i in 0..t.len() {
        if t[i] >= w.start && f_hat[i] * v[i] > 0.0 {
            n_opp += 1;
            max_opp = max_opp.max(f_r[i].abs());
        }
    }
    report.set("opposing_samples.projection_on", n_opp as f64);
    report.set("max_abs_f_r_while_opposing.projection_on", max_opp);
    report.set_opt(
        "force_ratio.projection_on",
        metrics::force_reflection_ratio(t, f_r, col(&on, "f_th"), w),
    );
    let off_at = off_run.switch_off_at.unwrap_or(f64::INFINITY);
    let diverged_after_off = match off.diverged_at {
        Some(d) => d > off_at,
        None => !bounded(p, &off),
    };
    report.set("diverged_after_off", diverged_after_off);
    report.set_opt("diverged_at.switch_off", off.diverged_at);
    report.set("switch_off_at", off_at);
    // Boundedness of the switched run while the projection was still on.
    let t2 = col(&off, "t");
    let v2 = col(&off, "v_p");
    report.set_opt(
        "peak_abs_v.switch_off.before_off",
        metrics::peak_abs(t2, v2, Window::new(0.0, off_at)),
    );
    report.set_opt(
        "peak_abs_v.projection_on",
        metrics::peak_abs(t, v, Window::new(0.0, p.duration)),
    );
    add_small_gain(&mut report, p);
    report.traces = vec![on.trace, off.trace];
    Ok(report)
}

/// Acceptance of `projection-experiment`.
pub fn accept_experiment(r: &Report) -> Vec<Check> {
    let n_opp = num(r, "opposing_samples.projection_on");
    let max_opp = num(r, "max_abs_f_r_while_opposing.projection_on");
    vec![
        Check::new(
            flag(r, "bounded.projection_on"),
            format!(
                "bounded while the projection is on (peak |v| {:.3} m/s)",
                num(r, "peak_abs_v.projection_on")
            ),
        ),
        Check::new(
            n_opp > 0.0 && max_opp == 0.0,
            format!(
                "reflected force zero whenever the delayed therapist force opposes the \
                 velocity ({n_opp} samples, max |f_r| {max_opp} N)"
            ),
        ),
        Check::new(
            num(r, "opposing_share.projection_on") == 0.0,
            format!(
                "reflected force never opposes the velocity (share {:.3})",
                num(r, "opposing_share.projection_on")
            ),
        ),
        Check::new(
            flag(r, "diverged_after_off"),
            format!(
                "divergent after the projection is switched off at {} s ({})",
                num(r, "switch_off_at"),
                r.number("diverged_at.switch_off")
                    .map_or("bounded".to_string(), |t| format!("diverged at {t} s"))
            ),
        ),
    ]
}
