//! A whole simulated M-TDPC session in real processes over real iceoryx2 shared memory,
//! logged to a real MCAP file read back with the mcap crate.

mod io_common;

use std::time::Duration;

use io_common::*;
use telerehab_io::logger::read::read_log;
use telerehab_io::transport::ServiceNames;
use telerehab_io::wire::{ControllerTelemetry, DeviceState, SitePacket, Wire};

#[test]
fn a_five_second_mtdpc_session_logs_every_message_with_zero_gaps() {
    let name = unique("sess");
    let out = out_dir(&name);
    let run = Guard::spawn(&mut session_cmd(&name, &out, 5.0, &[]));
    let o = run.wait_output(Duration::from_secs(90));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("one JSON object");
    for key in [
        "/jitter_us/p50",
        "/jitter_us/p99",
        "/jitter_us/max",
        "/overruns",
        "/loop_iterations",
        "/watchdog_events",
        "/messages/published",
        "/messages/logged",
        "/messages/lost",
        "/log_path",
    ] {
        assert!(v.pointer(key).is_some(), "summary lacks {key}: {v}");
    }
    let published = v["messages"]["published"].as_u64().unwrap();
    let logged = v["messages"]["logged"].as_u64().unwrap();
    assert!(v["messages"]["published_complete"].as_bool().unwrap());
    assert!(published > 10_000, "published {published}");
    assert_eq!(published, logged);
    assert_eq!(v["messages"]["lost"], 0);
    assert_eq!(v["messages"]["gaps"], 0);
    assert!(v["loop_iterations"].as_u64().unwrap() > 0);

    // The file: every message, named schemas, contiguous sequences, gap metadata.
    let log = read_log(std::path::Path::new(v["log_path"].as_str().unwrap())).unwrap();
    assert_eq!(log.total() as u64, logged);
    let gaps = &log.metadata["telerehab.gaps"];
    assert_eq!(gaps["total_gaps"], "0");
    assert_eq!(gaps["total_logged"], logged.to_string());
    let names = ServiceNames::new(&name);
    let tele: Vec<ControllerTelemetry> = log.decode(&names.telemetry("patient")).unwrap();
    assert!(tele.len() > 1000);
    for (i, t) in tele.iter().enumerate() {
        assert_eq!(t.header.seq, i as u64);
        assert!(t.all_finite());
    }
    let states: Vec<DeviceState> = log.decode(&names.device_state("patient")).unwrap();
    assert!(states.len() > 1000);
    assert!(states.iter().all(|s| s.dof == 1 && s.xdot[0].is_finite()));
    let packets: Vec<SitePacket> = log.decode(&names.link("therapist")).unwrap();
    assert!(!packets.is_empty());
    let m = &log.topics[&names.device_state("patient")][0];
    assert_eq!(m.schema, "telerehab_msgs/msg/DeviceState");
    // The patient moved: the simulated limb's voluntary force drives the device.
    assert!(states.iter().any(|s| s.xdot[0].abs() > 1e-3));
    // The file is self-describing: decoding by its own schema texts gives named columns.
    let cols = telerehab_io::logger::read::read_columns(std::path::Path::new(
        v["log_path"].as_str().unwrap(),
    ))
    .unwrap();
    let tc = &cols[&names.telemetry("patient")];
    assert_eq!(tc["header.seq"].len(), tele.len());
    for (i, t) in tele.iter().enumerate() {
        assert_eq!(tc["force_out[0]"][i], t.force_out[0]);
        assert_eq!(tc["alpha"][i], t.alpha);
    }
    assert_eq!(
        cols[&names.device_state("patient")]["xdot[0]"].len(),
        states.len()
    );
}

#[test]
fn children_never_outlive_an_interrupted_or_killed_session() {
    for (sig, tag) in [(Signal::Interrupt, "int"), (Signal::Kill, "kill")] {
        let name = unique(&format!("outlive_{tag}"));
        let out = out_dir(&name);
        let run = Guard::spawn(&mut session_cmd(&name, &out, 30.0, &[]));
        let pids: Vec<u32> = ["logger", "device", "patient", "therapist"]
            .iter()
            .map(|n| session_pid(&out, n))
            .collect();
        std::thread::sleep(Duration::from_millis(800));
        assert!(pids.iter().all(|p| alive(*p)));
        run.signal(sig);
        let o = run.wait_output(Duration::from_secs(30));
        if sig == Signal::Interrupt {
            assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
            let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
            assert_eq!(v["interrupted"], true);
        }
        // Every child is gone (bounded wait: SIGTERM via PDEATHSIG, then their linger).
        let until = std::time::Instant::now() + Duration::from_secs(10);
        while pids.iter().any(|p| alive(*p)) && std::time::Instant::now() < until {
            std::thread::sleep(Duration::from_millis(20));
        }
        for p in &pids {
            assert!(!alive(*p), "child {p} outlived the session ({tag})");
        }
    }
}

/// Issue 11: a `--duration` shorter than the phases warns in one line, the phases that never
/// ran (and the one without therapy, 0/0) have FRR `null`, nothing tripped so no event is
/// listed, and the start-up ramp prints no `recovered`.
#[test]
fn a_short_duration_warns_and_reports_no_frr_for_phases_that_never_ran() {
    let name = unique("sess_short");
    let out = out_dir(&name);
    let run = Guard::spawn(&mut session_cmd(&name, &out, 1.0, &["--no-logger"]));
    let o = run.wait_output(Duration::from_secs(60));
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{stderr}");
    let warnings: Vec<&str> = stderr.lines().filter(|l| l.contains("warning")).collect();
    assert_eq!(warnings.len(), 1, "{stderr}");
    assert!(
        warnings[0].starts_with("telerehab")
            && warnings[0].contains("`resistive`")
            && warnings[0].contains("`assistive`"),
        "{stderr}"
    );
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("one JSON object");
    let frr = v["frr"].as_array().unwrap();
    assert_eq!(frr.len(), 3, "{v}");
    for p in frr {
        assert!(
            p["frr"].is_null(),
            "rest has no therapy, the others never ran: {p}"
        );
    }
    assert!(frr[0]["samples"].as_u64().unwrap() > 0);
    assert_eq!(frr[1]["samples"], 0);
    assert!(frr[1]["mean_f_received"].is_null());
    assert_eq!(v["cut_phases"].as_array().unwrap().len(), 2);
    // The start-up ramp is no event; a loaded machine may trip for real (device stalls),
    // then each listed recovery follows a listed trip and is the only `recovered` printed.
    let events = v["events"].as_array().unwrap();
    let named = |n: &str| events.iter().filter(|e| e["event"] == n).count();
    for start_up in ["started", "engaging", "engaged", "stopped"] {
        assert_eq!(named(start_up), 0, "{v}");
    }
    let patient_events: Vec<_> = events.iter().filter(|e| e["site"] == "patient").collect();
    if let Some(first) = patient_events.first() {
        assert_eq!(first["event"], "tripped", "{v}");
        assert!(!first["reason"].as_str().unwrap().is_empty());
    }
    assert_eq!(v["out_dir"], out.display().to_string());
    let patient = std::fs::read_to_string(out.join("patient.log")).unwrap();
    let recovered = patient_events
        .iter()
        .filter(|e| e["event"] == "recovered")
        .count();
    assert_eq!(
        patient.matches("recovered at").count(),
        recovered,
        "{patient}\n{v}"
    );
    let text = telerehab_io::session::format_summary(&v);
    assert!(text.contains("phase resistive  FRR - "), "{text}");
}
