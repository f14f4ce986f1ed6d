//! The modelling note of docs/reproductions.md (sim3): whether the master's inertia stays in the
//! loop decides where the observer's stored energy goes.

use telerehab_core::passivity::StabiliserConfig;
use telerehab_sim::metrics::{Window, peak_abs};
use telerehab_sim::plant::Compensation;
use telerehab_sim::reproductions::find;
use telerehab_sim::runner::run_teleop;
use telerehab_sim::scenario::{Scenario, TeleopScenario};

fn sim3() -> TeleopScenario {
    match find("mtdpc-sim3").unwrap().load().unwrap() {
        Scenario::Teleoperation(t) => t,
        _ => unreachable!(),
    }
}

fn at(trace: &telerehab_sim::trace::Trace, name: &str, t: f64) -> f64 {
    let ts = trace.column("t").unwrap();
    let i = ts.iter().position(|&x| x >= t).unwrap();
    trace.column(name).unwrap()[i]
}

#[test]
fn resistive_phase_is_stable_with_the_master_inertia_and_unstable_without() {
    let mut s = sim3();
    let mut run = s.runs[0].clone();
    run.controller = StabiliserConfig::None { max_force: None };
    run.phases.truncate(2); // none, then resistive D_th = -16 to the end
    let with_inertia = run_teleop(&s, &run).unwrap();
    s.compensation = Compensation::Ideal;
    let cancelled = run_teleop(&s, &run).unwrap();
    println!(
        "with inertia diverged {:?}, cancelled {:?}",
        with_inertia.diverged_at, cancelled.diverged_at
    );
    assert!(with_inertia.diverged_at.is_none());
    assert!(cancelled.diverged_at.is_some_and(|t| t > 60.0));
}

#[test]
fn with_the_master_cancelled_the_stored_energy_is_spent_at_60_s_not_at_120_s() {
    let mut s = sim3();
    let run = s
        .runs
        .iter()
        .find(|r| r.name == "gamma_w_1")
        .unwrap()
        .clone();
    let viscous = run_teleop(&s, &run).unwrap();
    s.compensation = Compensation::Ideal;
    let ideal = run_teleop(&s, &run).unwrap();
    let stored_viscous = at(&viscous.trace, "lop_obs", 119.9);
    let stored_ideal = at(&ideal.trace, "lop_obs", 119.9);
    let t = viscous.trace.column("t").unwrap();
    let alpha_ideal = peak_abs(
        t,
        ideal.trace.column("alpha").unwrap(),
        Window::new(60.0, 120.0),
    );
    let alpha_visc = peak_abs(
        t,
        viscous.trace.column("alpha").unwrap(),
        Window::new(60.0, 120.0),
    );
    println!(
        "stored at 120 s: viscous {stored_viscous} J, ideal {stored_ideal} J; peak alpha 60-120: {alpha_visc:?} {alpha_ideal:?}"
    );
    assert!(stored_viscous > 10.0 * stored_ideal.max(1e-6));
    assert!(alpha_ideal.unwrap() > 0.0);
}
