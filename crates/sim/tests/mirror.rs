//! The \[mirror\] reproductions: every acceptance line holds, and each of the specification's
//! wrong implementations fails the line that names it (docs/reproductions.md, "Wrong
//! implementations").

use telerehab_core::therapy::{DeadZone, MirrorMap};
use telerehab_sim::Report;
use telerehab_sim::reproductions::mirror::{
    accept_gvf, accept_stability, accept_til, gvf_report, til_report,
};
use telerehab_sim::reproductions::{self, Check, find};
use telerehab_sim::runner::mirror::{MirrorSim, Stiffness, Wrong};
use telerehab_sim::scenario::{MirrorScenario, Scenario, parse};

fn assert_accepted(name: &str) -> Report {
    let report = reproductions::reproduce(name).expect("reproduction runs");
    let checks = report.acceptance.clone().expect("acceptance lines");
    for c in &checks {
        println!("[{}] {}", if c.passed { "ok" } else { "FAIL" }, c.line);
    }
    assert!(!checks.is_empty());
    assert_eq!(checks, (find(name).unwrap().accept)(&report));
    let failed: Vec<_> = checks.iter().filter(|c| !c.passed).collect();
    assert!(
        failed.is_empty(),
        "{name}: failed acceptance lines: {failed:#?}"
    );
    assert_eq!(report.name, name);
    report
}

fn scenario(name: &str) -> MirrorScenario {
    match find(name).unwrap().load().unwrap() {
        Scenario::Mirror(m) => *m,
        _ => panic!("{name} is a mirror scenario"),
    }
}

/// The tags (`til 2`, ...) of the failing lines.
fn failing(checks: &[Check]) -> Vec<String> {
    checks
        .iter()
        .filter(|c| !c.passed)
        .map(|c| c.line.split(':').next().unwrap().to_string())
        .collect()
}

fn til_with(f: impl FnOnce(&mut MirrorSim)) -> Vec<String> {
    let s = scenario("mirror-til");
    let mut sim = MirrorSim::from_scenario(&s);
    f(&mut sim);
    let r = til_report(&s, &sim).unwrap();
    failing(&accept_til(&r))
}

fn has(failed: &[String], tags: &[&str]) -> bool {
    tags.iter().all(|t| failed.iter().any(|f| f == t))
}

#[test]
fn mirror_til_acceptance() {
    let r = assert_accepted("mirror-til");
    let t = r.trace("til").unwrap();
    for c in [
        "t",
        "x_t",
        "x_pfl",
        "x_pil",
        "x_des",
        "e",
        "fx_gvf",
        "kappa",
        "clamped",
        "fx_phi",
        "x_t_recv",
        "x_pil_recv",
    ] {
        assert!(t.column(c).is_some(), "trace column {c}");
    }
}

#[test]
fn mirror_gvf_acceptance() {
    assert_accepted("mirror-gvf");
}

#[test]
fn mirror_stability_acceptance() {
    assert_accepted("mirror-stability");
}

#[test]
fn no_mirror_fails_til_2() {
    let f = til_with(|s| {
        s.pfl_mirror = MirrorMap::identity();
        s.pil_mirror = MirrorMap::identity();
    });
    assert!(has(&f, &["til 2"]), "{f:?}");
}

#[test]
fn mirror_only_in_eq1_fails_til_2_3_6() {
    let f = til_with(|s| s.pfl_mirror = MirrorMap::identity());
    assert!(has(&f, &["til 2", "til 3", "til 6"]), "{f:?}");
}

#[test]
fn mirror_only_in_the_command_fails_til_2_3() {
    let f = til_with(|s| s.pil_mirror = MirrorMap::identity());
    assert!(has(&f, &["til 2", "til 3"]), "{f:?}");
}

#[test]
fn no_dead_zone_fails_til_7_and_gvf_6() {
    let f = til_with(|s| s.radius = 0.0);
    assert!(has(&f, &["til 7"]), "{f:?}");
    let s = scenario("mirror-gvf");
    let mut sim = MirrorSim::from_scenario(&s);
    sim.radius = 0.0;
    let ad = MirrorSim {
        stiffness: Stiffness::Adaptive(5000.0),
        ..sim.clone()
    };
    let r = gvf_report(&s, &sim, &ad).unwrap();
    let f = failing(&accept_gvf(&r));
    assert!(has(&f, &["gvf 6"]), "{f:?}");
}

#[test]
fn a_continuous_dead_zone_fails_til_2_4_7() {
    let f = til_with(|s| s.dead_zone = DeadZone::Soft);
    assert!(has(&f, &["til 2", "til 4", "til 7"]), "{f:?}");
}

#[test]
fn unprojected_stiffness_fails_gvf_7() {
    let s = scenario("mirror-gvf");
    let sim = MirrorSim::from_scenario(&s);
    // The same law without the projection's upper bound (kappa_max out of reach).
    let mut ad = MirrorSim {
        stiffness: Stiffness::Adaptive(5000.0),
        ..sim.clone()
    };
    ad.kappa[1] = 1e12;
    let r = gvf_report(&s, &sim, &ad).unwrap();
    let f = failing(&accept_gvf(&r));
    assert!(has(&f, &["gvf 7"]), "{f:?}");
    assert!(r.number("adaptive.kappa_max_seen").unwrap() > 600.0);
}

#[test]
fn eq6_as_printed_fails_til_4() {
    let f = til_with(|s| {
        s.wrong = Wrong {
            eq6_as_printed: true,
            ..Wrong::default()
        }
    });
    assert!(has(&f, &["til 4"]), "{f:?}");
}

#[test]
fn a_reversed_feedback_sign_fails_til_6() {
    let f = til_with(|s| {
        s.wrong = Wrong {
            feedback_sign_reversed: true,
            ..Wrong::default()
        }
    });
    assert!(has(&f, &["til 6"]), "{f:?}");
}

#[test]
fn printed_eqs_21_22_and_25_fail_stability_1() {
    let r = reproductions::reproduce("mirror-stability").unwrap();
    let line1 = |r: &Report| {
        failing(&accept_stability(r))
            .iter()
            .any(|t| t == "stability 1")
    };
    assert!(!line1(&r));
    // (22) as printed: Z_th,PFL in Xi_7.
    let mut w = r.clone();
    let printed = r
        .number("nominal_s1_relaxed.small_gain.l1_xi7_printed_22")
        .unwrap();
    assert!((printed - 1.2684).abs() < 1e-3, "{printed}");
    w.set("nominal_s1_relaxed.small_gain.l1_xi7", printed);
    assert!(line1(&w));
    // (21) as printed: its verdict replaces the corrected one.
    let mut w = r.clone();
    for set in [
        "lowdamp_b2",
        "lowdamp_b3",
        "lowdamp_b6",
        "nominal_s1_relaxed",
    ] {
        let p = r.flag(&format!("{set}.circle.printed_21")).unwrap();
        w.set(&format!("{set}.circle.paper.holds"), p);
    }
    assert!(line1(&w));
    // (25)-(27) read as sup norms: the sup replaces the L1 norm of the counterexample.
    let mut w = r.clone();
    w.set(
        "counterexample_25.l1",
        r.number("counterexample_25.hinf").unwrap(),
    );
    assert!(line1(&w));
}

#[test]
fn scenario_errors_name_the_key() {
    let text = find("mirror-til").unwrap().scenario;
    let bad = text.replace("beta = [-1.0, 1.0]", "beta = [-1.0, 0.5]");
    assert_eq!(parse(&bad).unwrap_err().key().as_deref(), Some("beta[1]"));
    let bad = text.replace("arm = [1.0, 10.0, 300.0]", "arm = [0.0, 10.0, 300.0]");
    assert_eq!(
        parse(&bad).unwrap_err().key().as_deref(),
        Some("therapist.arm.m")
    );
    let bad = text.replace("kappa_max = 400.0", "kappa_max = 300.0");
    assert_eq!(
        parse(&bad).unwrap_err().key().as_deref(),
        Some("gvf.kappa_max")
    );
    let bad = text.replace("radius = 0.005", "radius = 0.005\nspeed = 1.0");
    assert!(parse(&bad).unwrap_err().key().unwrap().contains("gvf"));
}
