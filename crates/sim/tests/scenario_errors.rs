//! Scenario files are validated on load; every error names its key.

use telerehab_sim::scenario::{Scenario, parse};

const SIM2: &str = include_str!("../scenarios/mtdpc-sim2.toml");

fn key_of(text: &str) -> String {
    parse(text)
        .expect_err("must be refused")
        .key()
        .unwrap_or_default()
}

#[test]
fn every_shipped_scenario_loads() {
    for text in [
        SIM2,
        include_str!("../scenarios/mtdpc-sim1.toml"),
        include_str!("../scenarios/mtdpc-sim3.toml"),
        include_str!("../scenarios/mtdpc-eop.toml"),
    ] {
        parse(text).unwrap();
    }
    assert!(matches!(parse(SIM2).unwrap(), Scenario::Teleoperation(_)));
}

#[test]
fn unknown_keys_are_errors_at_every_level() {
    assert_eq!(
        key_of(&SIM2.replace("seed = 0", "seed = 0\nsede = 1")),
        "sede"
    );
    let e = parse(&SIM2.replace("seed = 0", "seed = 0\nsede = 1")).unwrap_err();
    assert!(e.to_string().contains("sede"));
    assert_eq!(
        key_of(&SIM2.replace(
            "compensation = \"viscous\"",
            "compensation = \"viscous\"\nmass = 2"
        )),
        "master.mass"
    );
    assert_eq!(
        key_of(&SIM2.replace("[network.forward]", "[network.forward]\nlatency = 1")),
        "network.forward.latency"
    );
}

#[test]
fn bad_values_name_their_key() {
    assert_eq!(
        key_of(&SIM2.replace("controller_dt = 0.01", "controller_dt = 0.0105")),
        "controller_dt"
    );
    assert_eq!(
        key_of(&SIM2.replace("gain = -16.0", "gain = 16.0")),
        "phases[1].gain"
    );
    assert_eq!(
        key_of(&SIM2.replace("start = 60.0", "start = 130.0")),
        "phases[2].start"
    );
    assert_eq!(
        key_of(&SIM2.replace(
            "kind = \"sinusoidal\", mean = 0.08",
            "kind = \"sinusoidal\", mean = 0.005"
        )),
        "network.forward.delay.amplitude"
    );
    assert_eq!(
        key_of(&SIM2.replace("kind = \"sinusoidal\"", "kind = \"warp\"")),
        "network.backward.delay.kind"
    );
    assert_eq!(
        key_of(&SIM2.replace("den = [1.0, 8.0]", "den = [1.0, -8.0]")),
        "limb.admittance"
    );
    assert_eq!(
        key_of(&SIM2.replace(
            "num = [1.0], den = [1.0, 8.0]",
            "num = [0.0], den = [1.0, 8.0]"
        )),
        "limb.admittance.num"
    );
    // The header, voluntary-force, verdict and run-name rules shared with the projection
    // schema (scenario/mod.rs).
    assert_eq!(
        key_of(&SIM2.replace("physics_dt = 0.001 ", "physics_dt = 0.5 ")),
        "physics_dt"
    );
    assert_eq!(
        key_of(&SIM2.replace(
            "amplitude = -2.0, omega = 2.0",
            "amplitude = -2e5, omega = 2.0"
        )),
        "voluntary.sines[3].amplitude"
    );
    assert_eq!(
        key_of(&SIM2.replace("divergence_speed = 10.0", "divergence_speed = 0.0")),
        "analysis.divergence_speed"
    );
    assert_eq!(
        key_of(&SIM2.replace("name = \"tdpc\"", "name = \"mtdpc\"")),
        "runs[1].name"
    );
    assert_eq!(
        key_of(&SIM2.replace("experiment = \"teleoperation\"", "")),
        "experiment"
    );
    assert_eq!(
        key_of(&SIM2.replace("xi_r = 1.05", "xi_r = -1.0")),
        "runs[0].controller.xi_r"
    );
}

#[test]
fn phase_rules_are_the_shared_ones() {
    // A phase starting at or after the duration never runs: refused by the key written.
    assert_eq!(
        key_of(&SIM2.replace("start = 120.0", "start = 180.0")),
        "phases[2].start"
    );
    assert_eq!(
        key_of(&SIM2.replace("start = 0.0", "start = 1.0")),
        "phases[0].start"
    );
    // The core's gain limit |gain| <= 1e5, and NaN reported as not finite.
    assert_eq!(
        key_of(&SIM2.replace("gain = 16.0", "gain = 2e5")),
        "phases[2].gain"
    );
    let e = parse(&SIM2.replace("gain = 16.0", "gain = nan")).unwrap_err();
    assert!(e.to_string().contains("must be finite"), "{e}");
}
