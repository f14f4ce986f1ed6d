//! \[lar\] learn phase in real processes: the shipped DFR session
//! (`crates/io/sessions/lar-dfr.toml`) runs the two joint-torque site laws on the simulated
//! 1-DOF handles, the patient's pushes move the slave, the master reflects them into the
//! therapist's arm, and `telerehab ident impedance`, run offline on the MCAP log's
//! therapist-device states only (handle position and the handle force sensor), recovers the simulated arm's M, B, K
//! within `lar-1dof`'s per-session band (15 %).

mod io_common;

use std::time::Duration;

use io_common::*;
use telerehab_io::logger::read::read_log;
use telerehab_io::transport::ServiceNames;
use telerehab_io::wire::{DeviceCommand, DeviceState, command_mode, controller_state};
use telerehab_sim::device::lar::THERAPIST_ARM;

const SESSION: &str = include_str!("../sessions/lar-dfr.toml");

#[test]
fn a_dfr_session_log_gives_back_the_therapists_impedance() {
    let name = unique("dfr");
    let out = out_dir(&name);
    // Timeouts widened for this shared 2-core machine: what is tested is the law and the
    // identification, not the watchdog's timing (io_watchdog.rs).
    let text = SESSION
        .replace("device_timeout = 0.005", "device_timeout = 0.25")
        .replace("peer_timeout = 0.05", "peer_timeout = 0.5");
    assert_eq!(text.matches("device_timeout = 0.25").count(), 2);
    let file = out.join("dfr.toml");
    std::fs::write(&file, text).unwrap();
    let run = Guard::spawn(&mut session_file_cmd(Some(&file), &name, &out, 25.0, &[]));
    let o = run.wait_output(Duration::from_secs(180));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("one JSON object");
    assert_eq!(v["messages"]["lost"], 0, "{v}");
    assert_eq!(v["messages"]["published"], v["messages"]["logged"], "{v}");
    assert_eq!(v["watchdog_events"], 0, "{v}");

    let log = read_log(std::path::Path::new(v["log_path"].as_str().unwrap())).unwrap();
    let names = ServiceNames::new(&name);
    let th: Vec<DeviceState> = log.decode(&names.device_state("therapist")).unwrap();
    let pa: Vec<DeviceState> = log.decode(&names.device_state("patient")).unwrap();
    assert!(
        th.len() > 20_000 && pa.len() > 20_000,
        "{} {}",
        th.len(),
        pa.len()
    );

    // The slave follows the master: their angles agree to a fraction of the motion.
    let peak = pa.iter().map(|s| s.q[0].abs()).fold(0.0, f64::max);
    assert!(peak > 0.01, "the pushes moved the slave: {peak} rad");
    let cmds: Vec<DeviceCommand> = log.decode(&names.device_command("therapist")).unwrap();
    assert!(
        cmds.iter()
            .filter(|c| c.controller_state == controller_state::RUNNING)
            .all(|c| c.mode == command_mode::JOINT_TORQUE && c.value[0].abs() <= 10.0)
    );

    // Identification from the log alone, the way a lab runs it on its own recording:
    // `telerehab ident impedance LOG --site therapist --json` reads the therapist device's
    // handle position and force sensor only.
    let id = std::process::Command::new(telerehab())
        .args([
            "ident",
            "impedance",
            v["log_path"].as_str().unwrap(),
            "--site",
            "therapist",
            "--json",
        ])
        .output()
        .unwrap();
    assert!(
        id.status.success(),
        "{}",
        String::from_utf8_lossy(&id.stderr)
    );
    let r: serde_json::Value = serde_json::from_slice(&id.stdout).expect("one JSON object");
    let (m, b, k) = (
        r["m"].as_f64().unwrap(),
        r["b"].as_f64().unwrap(),
        r["k"].as_f64().unwrap(),
    );
    let (m0, b0, k0) = THERAPIST_ARM;
    let rel = |x: f64, y: f64| (x - y) / y;
    eprintln!(
        "identified M {m:.3} kg, B {b:.2} N s/m, K {k:.1} N/m ({:+.1}, {:+.1}, {:+.1} %)",
        100.0 * rel(m, m0),
        100.0 * rel(b, b0),
        100.0 * rel(k, k0)
    );
    // `lar-1dof`'s per-session band.
    for (x, y, what) in [(m, m0, "M"), (b, b0, "B"), (k, k0, "K")] {
        assert!(rel(x, y).abs() <= 0.15, "{what}: {x} vs {y}: {r}");
    }
}
