//! Every reproduction's acceptance lines (docs/reproductions.md) hold.

use telerehab_sim::reproductions::{self, find};

fn assert_accepted(name: &str) {
    let report = reproductions::reproduce(name).expect("reproduction runs");
    let checks = report
        .acceptance
        .as_deref()
        .expect("a reproduction's report carries its acceptance lines");
    for c in checks {
        println!("[{}] {}", if c.passed { "ok" } else { "FAIL" }, c.line);
    }
    println!("{}", serde_json::to_string_pretty(&report.metrics).unwrap());
    assert!(!checks.is_empty());
    // The lines are the reproduction's own, checked against this report.
    assert_eq!(checks, (find(name).unwrap().accept)(&report).as_slice());
    let failed: Vec<_> = checks.iter().filter(|c| !c.passed).collect();
    assert!(
        failed.is_empty(),
        "{name}: failed acceptance lines: {failed:#?}"
    );
    assert_eq!(report.accepted(), Some(true));
    assert_eq!(report.name, name);
}

#[test]
fn a_plain_scenario_run_has_no_acceptance_lines() {
    let r = find("mtdpc-eop").unwrap();
    let report = reproductions::run_scenario(&r.load().unwrap()).unwrap();
    assert_eq!(report.acceptance, None);
    assert!(report.to_json().get("acceptance").is_none());
}

#[test]
fn mtdpc_eop_acceptance() {
    assert_accepted("mtdpc-eop");
}

#[test]
fn mtdpc_sim1_acceptance() {
    assert_accepted("mtdpc-sim1");
}

#[test]
fn mtdpc_sim2_acceptance() {
    assert_accepted("mtdpc-sim2");
}

#[test]
fn mtdpc_sim3_acceptance() {
    assert_accepted("mtdpc-sim3");
}

#[test]
fn mtdpc_htr_acceptance() {
    assert_accepted("mtdpc-htr");
}

#[test]
fn projection_experiment_acceptance() {
    assert_accepted("projection-experiment");
}

#[test]
fn projection_task_inversion_acceptance() {
    assert_accepted("projection-task-inversion");
}
