//! `mtdpc-htr`: \[mtdpc\] sec. VIII, the human-in-the-loop tele-rehabilitation experiment as
//! a 2-DOF simulation: the report of the session and its acceptance lines.
//!
//! The session (both rapier plants, the patient and therapist models, the two-channel link
//! with 80 + 10 sin(pi t / 4) ms each way, the patient-side M-TDPC) is
//! [`crate::runner::htr`]; its schema is [`crate::scenario::HtrScenario`]. The M-TDPC of
//! the shipped scenario (N = 2, `xi_p = 5.56`, `xi_r = 0.56`, `Gamma_w = 0.7`, 30 N
//! saturation) runs in the assistive and resistive phases; in the last phase it is off (the
//! 30 N saturation stays). Per phase the report gives the mean and peak hand speed, the
//! saturated share and the mean injected damping, skipping the first `settle` seconds.
//!
//! Choices the paper leaves open are in `scenarios/mtdpc-htr.toml`, with their reasons.

use super::{Check, flag, num};
use crate::SimError;
use crate::report::Report;
use crate::runner::htr::{HtrSample, simulate, trace};
use crate::scenario::Scenario;

/// Largest hand speed (m/s) that still counts as bounded.
const DIVERGENCE_SPEED: f64 = 1.0;

/// `mtdpc-htr`: runs the session and reports the paper's numbers.
pub fn run(s: &Scenario) -> Result<Report, SimError> {
    let Scenario::Htr2d(h) = s else {
        return Err(SimError::scenario(
            "experiment",
            "mtdpc-htr needs an htr2d scenario",
        ));
    };
    let samples = simulate(h)?;
    let mut report = Report::new(&h.name);
    let mut bounded_on = true;
    let mut max_force: f64 = 0.0;
    for p in &h.phases {
        let window: Vec<&HtrSample> = samples
            .iter()
            .filter(|s| s.t >= p.start + h.settle && s.t < p.end)
            .collect();
        let n = window.len().max(1) as f64;
        let mean_v = window.iter().map(|s| s.v_p.norm()).sum::<f64>() / n;
        let peak_v = window.iter().map(|s| s.v_p.norm()).fold(0.0, f64::max);
        let sat = window.iter().filter(|s| s.saturated).count() as f64 / n;
        let all = samples.iter().filter(|s| s.t >= p.start && s.t < p.end);
        let finite = all.clone().all(|s| s.v_p.iter().all(|v| v.is_finite()));
        let bounded = finite && peak_v <= DIVERGENCE_SPEED;
        report.set(&format!("mean_abs_v.{}", p.name), mean_v);
        report.set(&format!("peak_v.{}", p.name), peak_v);
        report.set(&format!("saturated_share.{}", p.name), sat);
        report.set(
            &format!("mean_alpha.{}", p.name),
            window.iter().map(|s| s.alpha).sum::<f64>() / n,
        );
        if p.controller {
            bounded_on &= bounded;
        } else {
            let late: Vec<&&HtrSample> = window.iter().filter(|s| s.t >= p.end - 5.0).collect();
            let late_v = late.iter().map(|s| s.v_p.norm()).sum::<f64>() / late.len().max(1) as f64;
            report.set(
                "diverged_or_saturated.controller_off",
                !bounded || sat > 0.05 || late_v > 3.0 * mean_v.max(1e-9),
            );
        }
        max_force = max_force.max(all.map(|s| s.f_mod.norm()).fold(0.0, f64::max));
    }
    report.set("bounded.controller_on", bounded_on);
    report.set("max_force", max_force);
    report.set("parameters.xi_p", h.controller.xi_p);
    report.set("parameters.xi_r", h.controller.xi_r);
    report.set("parameters.gamma_w", h.controller.gamma_w);
    report.set("parameters.max_force", h.controller.max_force);
    report.set("paper.mean_abs_v.assistive", 0.2095);
    report.set("paper.mean_abs_v.resistive", 0.043);
    report.traces.push(trace(&samples));
    Ok(report)
}

/// The acceptance lines of docs/reproductions.md `mtdpc-htr`.
pub fn accept(r: &Report) -> Vec<Check> {
    let a = num(r, "mean_abs_v.assistive");
    let res = num(r, "mean_abs_v.resistive");
    let off = flag(r, "diverged_or_saturated.controller_off");
    let on = flag(r, "bounded.controller_on");
    let fmax = num(r, "max_force");
    vec![
        Check::new(
            a > 3.0 * res,
            format!(
                "assistive mean |v| {a:.4} m/s > 3 x resistive {res:.4} m/s (paper 0.2095 vs 0.043)"
            ),
        ),
        Check::new(
            on,
            "bounded with the controller (assistive and resistive phases)",
        ),
        Check::new(
            off,
            "divergent or saturating oscillation without the controller",
        ),
        Check::new(
            fmax <= num(r, "parameters.max_force").max(30.0) + 1e-9,
            format!("reflected force within the 30 N saturation: max {fmax:.2} N"),
        ),
    ]
}
