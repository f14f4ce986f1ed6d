//! The four \[aan\] reproductions pass their acceptance lines (docs/reproductions.md).

use telerehab_sim::reproductions::{self, find};

fn assert_accepted(name: &str) {
    assert_accepted_except(name, &[]);
}

/// Every acceptance line holds except those starting with one of `known` (a measured miss,
/// reported in docs/reproductions.md), which must still fail: when one passes, remove it.
fn assert_accepted_except(name: &str, known: &[&str]) {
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
    assert_eq!(checks, (find(name).unwrap().accept)(&report).as_slice());
    let is_known = |line: &str| known.iter().any(|k| line.starts_with(k));
    let failed: Vec<_> = checks
        .iter()
        .filter(|c| !c.passed && !is_known(&c.line))
        .collect();
    assert!(
        failed.is_empty(),
        "{name}: failed acceptance lines: {failed:#?}"
    );
    for k in known {
        assert!(
            checks.iter().any(|c| c.line.starts_with(k) && !c.passed),
            "{name}: `{k}` passes now; remove it from the known misses"
        );
    }
    assert_eq!(report.name, name);
}

#[test]
fn aan_levels_acceptance() {
    // The specification's "late < early on the slave" is reported (`xs_late_below_early`) and
    // not asserted: at level 3 its sign follows the disturbance's phases
    // (tests/aan_level3_late_early.rs, docs/reproductions.md, aan-levels).
    assert_accepted("aan-levels");
}

#[test]
fn aan_nt_mapping_acceptance() {
    assert_accepted("aan-nt-mapping");
}

#[test]
fn aan_tremor_acceptance() {
    assert_accepted("aan-tremor");
}

#[test]
fn aan_adaptive_robustness_acceptance() {
    assert_accepted("aan-adaptive-robustness");
}
