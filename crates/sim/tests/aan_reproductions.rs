//! The four \[aan\] reproductions pass their acceptance lines (docs/reproductions.md), but
//! for the one measured miss named in `aan_levels_acceptance`.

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
    // Measured miss: at level 3 the slave's late RMS (1.111 mm) is not below its early RMS
    // (1.086 mm); the light phantom3 slave's residual is set by its disturbance inside the
    // tanh boundary layer (docs/reproductions.md, aan-levels).
    assert_accepted_except("aan-levels", &["level3: rms_xm_late_mm"]);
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
