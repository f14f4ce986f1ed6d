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
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let path = std::path::PathBuf::from(v["log_path"].as_str().unwrap());

    // The file has no summary or footer: the indexed reader refuses it ...
    assert!(read_log(&path).is_err());
    // ... the linear reader (chunk CRCs checked) yields every complete chunk's messages.
    let log = read_truncated(&path).unwrap();
    let names = ServiceNames::new(&name);
    let tele: Vec<ControllerTelemetry> = log.decode(&names.telemetry("patient")).unwrap();
    let states: Vec<DeviceState> = log.decode(&names.device_state("patient")).unwrap();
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
