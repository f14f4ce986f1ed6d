//! The wrong implementations of \[aan\]'s specification bug table as full simulations. Each test
//! runs one run of a shortened reproduction, once as shipped and once with the bug injected
//! (`AanRun::wrong`, test only). It asserts that the acceptance line the table names passes
//! without the bug and fails with it.
//!
//! The shortened timeline keeps every window's meaning. The ramp ends at 5 s, pre is [7, 11.5) s,
//! the therapist starts at 12 s, post is [18, 25) s, early [0, 10) s and late [18, 25) s. The
//! shipped runs put the therapist at 50 s. The acceptance functions are the reproductions' own.
//! Lines of the runs that are not simulated here fail on missing keys and are not looked at.

use std::sync::OnceLock;

use telerehab_sim::reproductions::{self, Check, find};
use telerehab_sim::scenario::{AanScenario, AanWrong, Scenario};

fn shortened(name: &str, run: &str, wrong: Option<AanWrong>) -> AanScenario {
    let Scenario::Aan(s) = find(name).unwrap().load().unwrap() else {
        panic!("{name} is an aan scenario")
    };
    let mut s = *s;
    s.duration = 25.0;
    s.therapist.start = 12.0;
    s.windows.pre = [7.0, 11.5];
    s.windows.post = [18.0, 25.0];
    s.windows.early = [0.0, 10.0];
    s.windows.late = [18.0, 25.0];
    s.windows.tremor_pre = [6.0, 11.5];
    s.windows.tremor_post = [16.0, 25.0];
    s.runs.retain(|r| r.name == run);
    assert_eq!(s.runs.len(), 1, "{name} has a run {run}");
    s.runs[0].wrong = wrong;
    s
}

fn checks(name: &str, run: &str, wrong: Option<AanWrong>) -> Vec<Check> {
    let s = shortened(name, run, wrong);
    let report = reproductions::run_scenario(&Scenario::Aan(Box::new(s))).unwrap();
    (find(name).unwrap().accept)(&report)
}

fn line<'a>(c: &'a [Check], prefix: &str) -> &'a Check {
    c.iter()
        .find(|c| c.line.starts_with(prefix))
        .unwrap_or_else(|| panic!("no acceptance line starts with {prefix:?}"))
}

/// The shipped runs, once per test binary (each is one 25 s simulation).
fn control(name: &'static str, run: &'static str) -> &'static [Check] {
    static LEVEL1: OnceLock<Vec<Check>> = OnceLock::new();
    static NT: OnceLock<Vec<Check>> = OnceLock::new();
    static REFLECT: OnceLock<Vec<Check>> = OnceLock::new();
    let cell = match run {
        "level1" => &LEVEL1,
        "nt" => &NT,
        "reflect" => &REFLECT,
        _ => panic!("no control for {run}"),
    };
    cell.get_or_init(|| checks(name, run, None))
}

/// `wrong` makes every line starting with one of `lines` fail, and the shipped run passes them.
fn caught(name: &'static str, run: &'static str, wrong: AanWrong, lines: &[&str]) {
    let ok = control(name, run);
    let bad = checks(name, run, Some(wrong));
    for prefix in lines {
        let (good, wrong_line) = (line(ok, prefix), line(&bad, prefix));
        println!("shipped: {}\n{wrong:?}: {}", good.line, wrong_line.line);
        assert!(good.passed, "the shipped run fails {:?}", good.line);
        assert!(
            !wrong_line.passed,
            "{wrong:?} is not caught by {:?}",
            wrong_line.line
        );
    }
}

#[test]
fn the_therapist_force_with_the_wrong_sign_in_eq_2_is_unbounded() {
    // +alpha_f f_th in (2): the therapist's corrective loop is positive feedback
    caught(
        "aan-levels",
        "level1",
        AanWrong::TherapistSign,
        &["level1: bounded"],
    );
}

#[test]
fn no_patient_feed_forward_in_eq_9_breaks_the_deviation_relation_and_the_tracking() {
    caught(
        "aan-levels",
        "level1",
        AanWrong::NoPatientFeedForward,
        &[
            "level1.dev_mean_mm",
            "level1.k_dev_over_fpa",
            "level1: rms_xm_late_mm",
        ],
    );
}

#[test]
fn the_adaptation_law_20_with_its_sign_flipped_is_unbounded() {
    caught(
        "aan-levels",
        "level1",
        AanWrong::AdaptationSign,
        &["level1: bounded"],
    );
}

#[test]
fn the_nt_slave_without_the_frame_rotation_terms_fails_the_early_error_bands() {
    caught(
        "aan-nt-mapping",
        "nt",
        AanWrong::NoFrameRotation,
        &["nt.rms_xs_early_mm"],
    );
}

#[test]
fn the_nt_therapist_force_unmapped_in_eq_2_is_unbounded() {
    caught(
        "aan-nt-mapping",
        "nt",
        AanWrong::UnmappedForce,
        &["nt: bounded"],
    );
}

#[test]
fn the_slave_without_the_master_acceleration_of_eq_11_fails_the_tremor_error_band() {
    caught(
        "aan-tremor",
        "reflect",
        AanWrong::NoMasterAcceleration,
        &["reflect.trem_slave_err_ratio"],
    );
}
