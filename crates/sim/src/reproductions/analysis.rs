//! Generic per-run, per-phase metrics of a teleoperation scenario.
//!
//! Keys (dots are nesting; `<run>` and `<phase>` are the names in the scenario):
//! `frr.<run>.<phase>`, `mean_abs_v.<run>.<phase>`, `peak_abs_v.<run>.<phase>`,
//! `sop.<run>.<phase>` (N s/m, of the delivered therapy), `bounded.<run>`,
//! `diverged_at.<run>` (s or null), `min_credited_energy.<run>` (J),
//! `min_patient_energy.<run>` (J), `packets.<run>.<forward|backward>.<sent|lost|stale>`.
//! Per-phase statistics use `[start + settle, end)` with `end` the next phase's start, the
//! run's end, or the time it diverged.

use crate::SimError;
use crate::metrics::{self, Window};
use crate::report::Report;
use crate::runner::{RunOutcome, run_teleop};
use crate::scenario::{RunSpec, TeleopScenario};

/// The analysed window of phase `i` of `run` (settle applied), and its raw bounds.
pub fn phase_window(s: &TeleopScenario, run: &RunSpec, out: &RunOutcome, i: usize) -> Window {
    let (start, end) = phase_bounds(s, run, out, i);
    Window::new((start + s.analysis.settle).min(end), end)
}

/// `[start, end)` of phase `i`, cut at divergence.
pub fn phase_bounds(s: &TeleopScenario, run: &RunSpec, out: &RunOutcome, i: usize) -> (f64, f64) {
    let start = run.phases[i].start;
    let mut end = run.phases.get(i + 1).map_or(s.duration, |p| p.start);
    if let Some(d) = out.diverged_at {
        end = end.min(d);
    }
    (start, end.max(start))
}

/// Column `name` of a run's trace (the runner always writes every column).
pub fn col<'a>(out: &'a RunOutcome, name: &str) -> &'a [f64] {
    out.trace.column(name).unwrap_or(&[])
}

/// Whether a run stayed bounded (see [`metrics::bounded`]).
pub fn run_bounded(s: &TeleopScenario, out: &RunOutcome) -> bool {
    let end = out.diverged_at.unwrap_or(s.duration);
    metrics::bounded(
        col(out, "t"),
        col(out, "v_p"),
        end,
        out.diverged_at.is_some(),
        s.analysis.tail,
        s.analysis.growth,
    )
}

/// Runs every run of the scenario.
pub fn run_all(s: &TeleopScenario) -> Result<Vec<RunOutcome>, SimError> {
    s.runs.iter().map(|r| run_teleop(s, r)).collect()
}

/// Writes the generic metrics of one run into `report`.
pub fn add_run_metrics(report: &mut Report, s: &TeleopScenario, run: &RunSpec, out: &RunOutcome) {
    let t = col(out, "t");
    let v = col(out, "v_p");
    let f_mod = col(out, "f_th_mod");
    let f_th = col(out, "f_th");
    let f_port: Vec<f64> = f_mod.iter().map(|f| -f).collect();
    let r = &run.name;
    for (i, ph) in run.phases.iter().enumerate() {
        let w = phase_window(s, run, out, i);
        let (start, end) = phase_bounds(s, run, out, i);
        let p = &ph.name;
        report.set_opt(
            &format!("frr.{r}.{p}"),
            metrics::force_reflection_ratio(t, f_mod, f_th, w),
        );
        report.set_opt(&format!("mean_abs_v.{r}.{p}"), metrics::mean_abs(t, v, w));
        report.set_opt(&format!("peak_abs_v.{r}.{p}"), metrics::peak_abs(t, v, w));
        report.set_opt(
            &format!("sop.{r}.{p}"),
            metrics::passivity_index(t, &f_port, v, Window::new(start, end)),
        );
    }
    report.set(&format!("bounded.{r}"), run_bounded(s, out));
    report.set_opt(&format!("diverged_at.{r}"), out.diverged_at);
    report.set(&format!("min_credited_energy.{r}"), out.min_credited_energy);
    report.set(&format!("min_patient_energy.{r}"), out.min_patient_energy);
    for (dir, st) in [("forward", out.forward), ("backward", out.backward)] {
        report.set(&format!("packets.{r}.{dir}.sent"), st.sent);
        report.set(&format!("packets.{r}.{dir}.lost"), st.lost);
        report.set(&format!("packets.{r}.{dir}.stale"), st.stale);
    }
}

/// The generic report of a teleoperation scenario.
pub fn teleop_report(s: &TeleopScenario) -> Result<Report, SimError> {
    let outs = run_all(s)?;
    let mut report = Report::new(&s.name);
    for (run, out) in s.runs.iter().zip(&outs) {
        add_run_metrics(&mut report, s, run, out);
    }
    report.traces = outs.into_iter().map(|o| o.trace).collect();
    Ok(report)
}
