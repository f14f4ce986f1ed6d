//! Every reproduction's acceptance lines (REPRODUCTIONS.md) hold.

use telerehab_sim::reproductions::{self, find};

fn assert_accepted(name: &str) {
    let report = reproductions::reproduce(name).expect("reproduction runs");
    let checks = (find(name).unwrap().accept)(&report);
    for c in &checks {
        println!("[{}] {}", if c.passed { "ok" } else { "FAIL" }, c.line);
    }
    println!("{}", serde_json::to_string_pretty(&report.metrics).unwrap());
    assert!(!checks.is_empty());
    let failed: Vec<_> = checks.iter().filter(|c| !c.passed).collect();
    assert!(
        failed.is_empty(),
        "{name}: failed acceptance lines: {failed:#?}"
    );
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
