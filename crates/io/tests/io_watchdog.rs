//! The watchdog in real processes: killing the therapist daemon or the device process
//! drives the patient-side command to its safe state, as read back from the MCAP log.

mod io_common;

use std::path::Path;
use std::time::Duration;

use io_common::*;
use telerehab_io::logger::read::read_log;
use telerehab_io::transport::ServiceNames;
use telerehab_io::wire::{
    ControllerTelemetry, WatchdogEvent, controller_state, event_kind, watchdog_flags,
};

/// Runs a resistive session, kills child `victim` after `kill_after`, returns the summary,
/// the log's patient telemetry and events, and the patient daemon's stderr.
fn session_with_kill(
    tag: &str,
    victim: &str,
    kill_after: Duration,
) -> (
    serde_json::Value,
    Vec<ControllerTelemetry>,
    Vec<WatchdogEvent>,
    String,
) {
    let name = unique(tag);
    let out = out_dir(&name);
    let file = resistive_session_file(&out);
    let run = Guard::spawn(&mut session_file_cmd(Some(&file), &name, &out, 4.0, &[]));
    let pid = session_pid(&out, victim);
    std::thread::sleep(kill_after);
    assert!(send_signal(pid, Signal::Kill), "{victim} already gone");
    let o = run.wait_output(Duration::from_secs(90));
    // Issue 16, defect 6: a child's death fails the session (exit 1, after the summary).
    assert_eq!(
        o.status.code(),
        Some(1),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let log = read_log(Path::new(v["log_path"].as_str().unwrap())).unwrap();
    let names = ServiceNames::new(&name);
    let tele = log.decode(&names.telemetry("patient")).unwrap();
    let events = log.decode(&names.events("patient")).unwrap();
    let stderr = std::fs::read_to_string(out.join("patient.log")).unwrap();
    (v, tele, events, stderr)
}

#[test]
fn killing_the_therapist_zeroes_the_patient_force_within_peer_timeout_plus_ramp() {
    let (v, tele, events, stderr) =
        session_with_kill("wd_peer", "therapist", Duration::from_millis(2200));
    // Defaults: peer timeout 50 ms + ramp 10 ms.
    let bound_ns = 60_000_000u64;
    assert!(
        tele.iter()
            .any(|t| t.state == controller_state::RUNNING && t.force_out[0].abs() > 1e-3),
        "the therapy never produced a force"
    );
    let last_peer = tele.iter().map(|t| t.last_peer_ns).max().unwrap();
    assert!(last_peer > 0);
    let after: Vec<&ControllerTelemetry> = tele
        .iter()
        .filter(|t| t.loop_ns >= last_peer + bound_ns)
        .collect();
    assert!(
        after.len() > 100,
        "too few samples after the kill: {}",
        after.len()
    );
    for t in &after {
        assert_eq!(
            t.force_out[0],
            0.0,
            "force {} at +{} ns",
            t.force_out[0],
            t.loop_ns - last_peer
        );
        assert_eq!(t.state, controller_state::SAFE);
        assert!(t.watchdog & watchdog_flags::PEER_SILENT != 0);
        assert!(t.device_damping > 0.0, "damping must be held");
    }
    let tripped = events
        .iter()
        .filter(|e| e.event == event_kind::TRIPPED && e.watchdog & watchdog_flags::PEER_SILENT != 0)
        .count();
    assert!(tripped >= 1, "no peer-silent event logged: {events:?}");
    assert!(events.iter().any(|e| e.event == event_kind::SAFE_REACHED));
    assert!(stderr.contains("peer silent"), "{stderr}");
    assert!(v["watchdog_events"].as_u64().unwrap() >= 1);
    assert!(v["exit_codes"]["therapist"].as_i64().unwrap() != 0);
    // Issue 11: the summary says when, where and why; the start-up ramp is no recovery.
    let listed = v["events"].as_array().unwrap();
    let trip = listed
        .iter()
        .find(|e| e["event"] == "tripped")
        .unwrap_or_else(|| panic!("no trip in the summary: {v}"));
    assert_eq!(trip["site"], "patient");
    assert!(trip["t"].as_f64().unwrap() > 1.0, "{trip}");
    assert!(
        trip["reason"].as_str().unwrap().contains("peer silent"),
        "{trip}"
    );
    assert!(!stderr.contains("recovered"), "{stderr}");
    let text = telerehab_io::session::format_summary(&v);
    assert!(
        text.contains("tripped") && text.contains("peer silent longer than watchdog.peer_timeout"),
        "{text}"
    );
}

#[test]
fn killing_the_device_puts_the_daemon_in_its_safe_state_and_it_says_so() {
    let (_v, tele, events, stderr) =
        session_with_kill("wd_dev", "device", Duration::from_millis(2200));
    let last_dev = tele.iter().map(|t| t.last_device_ns).max().unwrap();
    // Defaults: device timeout 5 ms + ramp 10 ms.
    let after: Vec<&ControllerTelemetry> = tele
        .iter()
        .filter(|t| t.loop_ns >= last_dev + 15_000_000)
        .collect();
    assert!(after.len() > 100);
    for t in &after {
        assert_eq!(t.force_out[0], 0.0);
        assert_eq!(t.state, controller_state::SAFE);
        assert!(t.watchdog & watchdog_flags::DEVICE_SILENT != 0);
    }
    assert!(
        events
            .iter()
            .any(|e| e.event == event_kind::TRIPPED
                && e.watchdog & watchdog_flags::DEVICE_SILENT != 0),
        "{events:?}"
    );
    assert!(stderr.contains("device silent"), "{stderr}");
}
