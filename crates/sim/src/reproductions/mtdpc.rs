//! Reproductions of \[mtdpc\] (M-TDPC): `mtdpc-eop`, `mtdpc-sim1`, `mtdpc-sim2`,
//! `mtdpc-sim3`. Acceptance lines are docs/reproductions.md's.

use telerehab_core::passivity::{StabiliserConfig, predicted_reflection_ratio, strong_passivity};

use super::analysis::{add_run_metrics, col, phase_bounds, run_all, run_bounded};
use super::{Check, flag, num};
use crate::SimError;
use crate::metrics::{self, Window};
use crate::report::Report;
use crate::runner::run_identification;
use crate::scenario::{self, LimbSpec, Scenario, TeleopScenario};

/// Stability margin xi_r used to evaluate condition (27) in sim1 (N s/m); the paper gives
/// none for sim1, so it takes sim2's 1.05.
pub const SIM1_XI_R: f64 = 1.05;

fn teleop<'a>(s: &'a Scenario, name: &str) -> Result<&'a TeleopScenario, SimError> {
    match s {
        Scenario::Teleoperation(t) => Ok(t),
        _ => Err(SimError::scenario(
            "experiment",
            format!("{name} needs a \"teleoperation\" scenario"),
        )),
    }
}

/// `mtdpc-eop`: EOP of each limb by eq. (31) and the limb's true damping.
pub fn eop(s: &Scenario) -> Result<Report, SimError> {
    let Scenario::EopIdentification(e) = s else {
        return Err(SimError::scenario(
            "experiment",
            "mtdpc-eop needs an \"eop_identification\" scenario",
        ));
    };
    let mut report = Report::new(&e.name);
    for limb in &e.limbs {
        let out = run_identification(e, limb)?;
        report.set_opt(&format!("eop.{}", limb.name), out.eop);
        report.set(&format!("true_damping.{}", limb.name), out.true_damping);
        report.set(&format!("tracking_rms.{}", limb.name), out.tracking_rms);
        report.traces.push(out.trace);
    }
    Ok(report)
}

/// Acceptance of `mtdpc-eop`.
pub fn accept_eop(r: &Report) -> Vec<Check> {
    let mut checks = Vec::new();
    for limb in ["relaxed", "rigid"] {
        let (e, b) = (
            num(r, &format!("eop.{limb}")),
            num(r, &format!("true_damping.{limb}")),
        );
        checks.push(Check::new(
            ((e - b) / b).abs() <= 0.03,
            format!("{limb}: EOP {e:.4} within 3 % of the damping {b} N s/m"),
        ));
    }
    let (relaxed, rigid) = (num(r, "eop.relaxed"), num(r, "eop.rigid"));
    checks.push(Check::new(
        rigid > relaxed,
        format!("rigid grasp EOP {rigid:.3} > relaxed {relaxed:.3}"),
    ));
    checks
}

/// The EOP of `limb` identified with the shipped `mtdpc-eop` procedure.
fn identify_eop(limb: &crate::plant::MechanicalImpedance) -> Result<f64, SimError> {
    let Scenario::EopIdentification(mut e) =
        scenario::parse(include_str!("../../scenarios/mtdpc-eop.toml"))?
    else {
        return Err(SimError::scenario(
            "experiment",
            "mtdpc-eop is not an identification",
        ));
    };
    e.limbs = vec![LimbSpec {
        name: "relaxed".into(),
        impedance: limb.clone(),
    }];
    let out = run_identification(&e, &e.limbs[0])?;
    out.eop
        .ok_or_else(|| SimError::scenario("limbs", "identification record without motion"))
}

/// `mtdpc-sim1`: SOP per phase, EOP, condition (27), boundedness.
pub fn sim1(s: &Scenario) -> Result<Report, SimError> {
    let t = teleop(s, "mtdpc-sim1")?;
    let outs = run_all(t)?;
    let eop = identify_eop(&t.limb)?;
    let mut report = Report::new(&t.name);
    report.set("eop", eop);
    report.set("xi_r", SIM1_XI_R);
    for (run, out) in t.runs.iter().zip(&outs) {
        let last = run.phases.len() - 1;
        let (start, end) = phase_bounds(t, run, out, last);
        let tt = col(out, "t");
        let v = col(out, "v_p");
        let f_port: Vec<f64> = col(out, "f_th_mod").iter().map(|f| -f).collect();
        // SOP of the delivered therapy over the whole therapy phase (eq. 24).
        let sop = metrics::passivity_index(tt, &f_port, v, Window::new(start, end));
        let r = &run.name;
        report.set_opt(&format!("sop.{r}"), sop);
        report.set(&format!("therapist_gain.{r}"), run.phases[last].gain);
        let cond = strong_passivity(eop, sop.unwrap_or(f64::NAN), SIM1_XI_R);
        report.set(&format!("condition_holds.{r}"), cond.holds);
        report.set(&format!("condition_margin.{r}"), cond.margin);
        report.set(&format!("bounded.{r}"), run_bounded(t, out));
        report.set_opt(&format!("diverged_at.{r}"), out.diverged_at);
        let settle = t.analysis.settle;
        report.set_opt(
            &format!("mean_abs_v.{r}.before"),
            metrics::mean_abs(tt, v, Window::new(settle.min(start), start)),
        );
        report.set_opt(
            &format!("mean_abs_v.{r}.during"),
            metrics::mean_abs(tt, v, Window::new((start + settle).min(end), end)),
        );
    }
    report.traces = outs.into_iter().map(|o| o.trace).collect();
    Ok(report)
}

/// Acceptance of `mtdpc-sim1`.
pub fn accept_sim1(r: &Report) -> Vec<Check> {
    let sop1 = num(r, "sop.phase1");
    let d1 = num(r, "therapist_gain.phase1");
    let (before, during) = (
        num(r, "mean_abs_v.phase1.before"),
        num(r, "mean_abs_v.phase1.during"),
    );
    vec![
        Check::new(
            (sop1 + d1).abs() <= 0.1 * d1.abs(),
            format!("phase 1 SOP {sop1:.3} within 10 % of -D_th = {:.1}", -d1),
        ),
        Check::new(
            !flag(r, "condition_holds.phase2"),
            format!(
                "phase 2 SOP {:.3} violates (27) (margin {:.3})",
                num(r, "sop.phase2"),
                num(r, "condition_margin.phase2")
            ),
        ),
        Check::new(
            flag(r, "bounded.phase1") && during > before,
            format!("phase 1 bounded, mean |v| {during:.4} > {before:.4} m/s before t = 30 s"),
        ),
        Check::new(!flag(r, "bounded.phase2"), "phase 2 diverges"),
        Check::new(
            flag(r, "condition_holds.phase1") == flag(r, "bounded.phase1")
                && flag(r, "condition_holds.phase2") == flag(r, "bounded.phase2"),
            "condition (27) agrees with the simulation in both phases",
        ),
    ]
}

/// The M-TDPC run's limb credit and the assistive phase's gain, from the scenario.
fn sim2_prediction(t: &TeleopScenario) -> Option<f64> {
    let run = t.runs.iter().find(|r| r.name == "mtdpc")?;
    let StabiliserConfig::Mtdpc(c) = run.controller else {
        return None;
    };
    let assist = run.phases.iter().find(|p| p.name == "assistive")?;
    Some(predicted_reflection_ratio(c.xi_p(), c.xi_r(), assist.gain))
}

/// `mtdpc-sim2`: FRR and mean |v| per phase and controller (generic keys) plus the
/// predicted assistive FRR `(xi_p - xi_r)/|delta_th|` with `|delta_th| = D_th`.
pub fn sim2(s: &Scenario) -> Result<Report, SimError> {
    let t = teleop(s, "mtdpc-sim2")?;
    let outs = run_all(t)?;
    let mut report = Report::new(&t.name);
    for (run, out) in t.runs.iter().zip(&outs) {
        add_run_metrics(&mut report, t, run, out);
    }
    report.set_opt("predicted_assistive_frr", sim2_prediction(t));
    report.traces = outs.into_iter().map(|o| o.trace).collect();
    Ok(report)
}

/// Acceptance of `mtdpc-sim2`.
pub fn accept_sim2(r: &Report) -> Vec<Check> {
    let frr = |c: &str, p: &str| num(r, &format!("frr.{c}.{p}"));
    let v = |c: &str, p: &str| num(r, &format!("mean_abs_v.{c}.{p}"));
    let pred = num(r, "predicted_assistive_frr");
    let tdpc_ratio = v("tdpc", "assistive") / v("tdpc", "none");
    vec![
        Check::new(
            frr("mtdpc", "resistive") >= 0.9 && frr("tdpc", "resistive") >= 0.9,
            format!(
                "resistive FRR >= 90 %: M-TDPC {:.2} %, TDPC {:.2} %",
                100.0 * frr("mtdpc", "resistive"),
                100.0 * frr("tdpc", "resistive")
            ),
        ),
        Check::new(
            (frr("mtdpc", "assistive") - pred).abs() <= 0.04,
            format!(
                "M-TDPC assistive FRR {:.2} % within 4 points of {:.2} %",
                100.0 * frr("mtdpc", "assistive"),
                100.0 * pred
            ),
        ),
        Check::new(
            frr("tdpc", "assistive") < 0.10,
            format!(
                "TDPC assistive FRR {:.2} % < 10 %",
                100.0 * frr("tdpc", "assistive")
            ),
        ),
        Check::new(
            flag(r, "bounded.mtdpc") && flag(r, "bounded.tdpc"),
            "both bounded",
        ),
        Check::new(
            v("mtdpc", "assistive") >= 1.5 * v("mtdpc", "none"),
            format!(
                "M-TDPC assistive mean |v| {:.4} >= 1.5 x no-therapy {:.4} m/s",
                v("mtdpc", "assistive"),
                v("mtdpc", "none")
            ),
        ),
        Check::new(
            (tdpc_ratio - 1.0).abs() <= 0.2,
            format!("TDPC assistive mean |v| within 20 % of no-therapy (ratio {tdpc_ratio:.3})"),
        ),
    ]
}

/// `mtdpc-sim3`: overshoot of |v| after the switch to assistance, per Gamma_w.
pub fn sim3(s: &Scenario) -> Result<Report, SimError> {
    let t = teleop(s, "mtdpc-sim3")?;
    let outs = run_all(t)?;
    let mut report = Report::new(&t.name);
    for (run, out) in t.runs.iter().zip(&outs) {
        add_run_metrics(&mut report, t, run, out);
        let Some(i) = run.phases.iter().position(|p| p.name == "assistive") else {
            continue;
        };
        let (start, end) = phase_bounds(t, run, out, i);
        let split = (start + t.analysis.settle).min(end);
        let (tt, v) = (col(out, "t"), col(out, "v_p"));
        let after = metrics::peak_abs(tt, v, Window::new(start, split));
        let steady = metrics::peak_abs(tt, v, Window::new(split, end));
        report.set_opt(
            &format!("overshoot.{}", run.name),
            metrics::overshoot(after, steady),
        );
        report.set_opt(&format!("peak_after_switch.{}", run.name), after);
        report.set_opt(&format!("peak_steady.{}", run.name), steady);
    }
    report.traces = outs.into_iter().map(|o| o.trace).collect();
    Ok(report)
}

/// Acceptance of `mtdpc-sim3`.
pub fn accept_sim3(r: &Report) -> Vec<Check> {
    let (o1, o7) = (
        num(r, "overshoot.gamma_w_1"),
        num(r, "overshoot.gamma_w_0_7"),
    );
    vec![
        Check::new(
            o1 > 1.0,
            format!("overshoot with Gamma_w = 1: {:.1} % > 100 %", 100.0 * o1),
        ),
        Check::new(
            o7 < 0.3,
            format!("overshoot with Gamma_w = 0.7: {:.1} % < 30 %", 100.0 * o7),
        ),
    ]
}
