//! The MCAP logger under failure: killed with SIGKILL mid-session, its file still yields
//! every message of its complete chunks to the mcap crate's reader.

mod io_common;

use std::time::Duration;

use io_common::*;
use telerehab_io::logger::read::{read_log, read_truncated};
use telerehab_io::transport::ServiceNames;
use telerehab_io::wire::{ControllerTelemetry, DeviceState};

#[test]
fn a_logger_killed_with_sigkill_leaves_every_complete_chunk_readable() {
    let name = unique("logkill");
    let out = out_dir(&name);
    let run = Guard::spawn(&mut session_cmd(&name, &out, 4.0, &[]));
    let logger = session_pid(&out, "logger");
    std::thread::sleep(Duration::from_millis(2000));
    assert!(send_signal(logger, Signal::Kill));
    let o = run.wait_output(Duration::from_secs(90));
    // Issue 16, defect 6: the logger's death fails the session (exit 1, after the summary).
    assert_eq!(
        o.status.code(),
        Some(1),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let path = std::path::PathBuf::from(v["log_path"].as_str().unwrap());

    // Issue 16, defect 4: the file has no summary, but it is a valid MCAP file (a footer
    // after every flush): the default reader reads it ...
    let full = read_log(&path).unwrap();
    // ... as the linear reader (chunk CRCs checked) yields every complete chunk's messages.
    let log = read_truncated(&path).unwrap();
    let names = ServiceNames::new(&name);
    let tele: Vec<ControllerTelemetry> = log.decode(&names.telemetry("patient")).unwrap();
    let states: Vec<DeviceState> = log.decode(&names.device_state("patient")).unwrap();
    let full_tele: Vec<ControllerTelemetry> = full.decode(&names.telemetry("patient")).unwrap();
    assert_eq!(full_tele.len(), tele.len());
    // About one second of 1 kHz data at least (chunks close every 200 ms).
    assert!(tele.len() > 500, "telemetry {}", tele.len());
    assert!(states.len() > 500, "states {}", states.len());
    // Complete chunks hold a contiguous prefix of each publisher's sequence.
    for (i, t) in tele.iter().enumerate() {
        assert_eq!(t.header.seq, i as u64);
    }
    for (i, s) in states.iter().enumerate() {
        assert_eq!(s.header.seq, i as u64);
    }
    assert!(
        v["early_exits"]
            .as_array()
            .unwrap()
            .iter()
            .any(|e| e.as_str().unwrap().contains("logger"))
    );
}

/// The file a logger writes (run alone, no session: its services exist, nothing publishes)
/// has the `ros2` header profile, `ros2msg` schemas whose fields carry their units as `#`
/// comments, and the `offered_qos_profiles` channel metadata of that profile.
#[test]
fn the_log_has_the_ros2_profile_and_units_in_its_schemas() {
    let name = unique("logprofile");
    let out = out_dir(&name);
    std::fs::create_dir_all(&out).unwrap();
    let path = out.join("profile.mcap");
    let ready = out.join("logger.ready");
    let logger = Guard::spawn(
        std::process::Command::new(telerehab())
            .args(["log", "--session", &name, "--out"])
            .arg(&path)
            .arg("--ready-file")
            .arg(&ready)
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::piped()),
    );
    let until = std::time::Instant::now() + Duration::from_secs(30);
    while !ready.exists() {
        assert!(std::time::Instant::now() < until, "logger not ready");
        std::thread::sleep(Duration::from_millis(20));
    }
    logger.signal(Signal::Terminate);
    let o = logger.wait_output(Duration::from_secs(30));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));

    let bytes = std::fs::read(&path).unwrap();
    let header = mcap::read::LinearReader::new(&bytes)
        .unwrap()
        .find_map(|r| match r.unwrap() {
            mcap::records::Record::Header(h) => Some(h),
            _ => None,
        })
        .expect("a header record");
    assert_eq!(header.profile, "ros2");
    assert_eq!(header.profile, telerehab_io::logger::PROFILE);

    let summary = mcap::read::Summary::read(&bytes)
        .unwrap()
        .expect("a summary");
    let schemas: std::collections::BTreeMap<String, String> = summary
        .schemas
        .values()
        .map(|s| {
            assert_eq!(s.encoding, "ros2msg");
            (s.name.clone(), String::from_utf8(s.data.to_vec()).unwrap())
        })
        .collect();
    let state = &schemas["telerehab_msgs/msg/DeviceState"];
    assert!(
        state.contains("float64[6] xdot  # Handle velocity (m/s).\n"),
        "{state}"
    );
    assert!(
        state
            .contains("float64[6] wrench  # Force/torque the human applies at the handle (N, N*m)"),
        "{state}"
    );
    assert!(
        state.contains("uint64 stamp_ns  # Send time (ns"),
        "{state}"
    );
    let tele = &schemas["telerehab_msgs/msg/ControllerTelemetry"];
    assert!(
        tele.contains("alpha  # Injected damping alpha (N*s/m)."),
        "{tele}"
    );
    // Every field line of every schema carries a comment.
    for (name, text) in &schemas {
        for line in text.lines() {
            let l = line.trim();
            if l.is_empty() || l.starts_with('=') || l.starts_with("MSG:") || l.starts_with('#') {
                continue;
            }
            if l.starts_with("telerehab_msgs/WireHeader header") {
                continue;
            }
            assert!(l.contains("  # "), "{name}: `{l}` without a comment");
        }
    }
    assert!(!summary.channels.is_empty());
    for c in summary.channels.values() {
        assert_eq!(c.message_encoding, "cdr");
        assert!(
            c.metadata["offered_qos_profiles"].contains("depth: "),
            "{}",
            c.topic
        );
    }
    let _ = std::fs::remove_dir_all(&out);
}
