//! Issue 16: safety under faults and attack, in real processes on loopback shared memory.
//! Each test names the defect it pins; each failed on the main of 2026-12-16 before the
//! fixes (docs/safety.md). The tests read the stats as JSON so that they compile against
//! that main too.

mod io_common;

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use io_common::*;
use telerehab_io::transport::{self, ServiceNames, WirePublisher, WireSubscriber};
use telerehab_io::wire::{
    ControllerTelemetry, DeviceCommand, DeviceState, SitePacket, command_mode, packet_channel,
    session_id,
};

fn json(path: &Path) -> serde_json::Value {
    assert!(
        wait_for_file(path, Duration::from_secs(20)),
        "{}",
        path.display()
    );
    // The file may be in the middle of being written: retry until it parses.
    let until = Instant::now() + Duration::from_secs(5);
    loop {
        if let Ok(v) = serde_json::from_str(&std::fs::read_to_string(path).unwrap_or_default()) {
            return v;
        }
        assert!(Instant::now() < until, "{} never parsed", path.display());
        std::thread::sleep(Duration::from_millis(50));
    }
}

fn device_cmd(name: &str, stats: &Path) -> Command {
    let mut c = Command::new(telerehabd());
    c.args([
        "device",
        "--sim",
        "lti1",
        "--session",
        name,
        "--site",
        "patient",
    ])
    .arg("--stats")
    .arg(stats)
    .stdout(Stdio::null())
    .stderr(Stdio::piped());
    c
}

/// Defect 3: a foreign process publishes 200 N (and NaN) device commands. The device
/// refuses them by its own limit (30 N), never applies more, counts the refusals and
/// latches its safe state; the hand stays slow.
#[test]
fn the_device_refuses_foreign_out_of_limit_commands_and_latches_its_safe_state() {
    let name = unique("devguard");
    let out = out_dir(&name);
    let names = ServiceNames::new(&name);
    let sid = session_id(&name);
    let node = transport::node("io-safety-devguard").unwrap();
    let mut states =
        WireSubscriber::<DeviceState>::new(&node, &names.device_state("patient"), sid, 1).unwrap();
    let mut forger =
        WirePublisher::<DeviceCommand>::new(&node, &names.device_command("patient"), sid).unwrap();
    let stats = out.join("device.json");
    let device = Guard::spawn(&mut device_cmd(&name, &stats));
    std::thread::sleep(Duration::from_millis(700));

    let mut seen = Vec::new();
    for i in 0..400u64 {
        let mut c = DeviceCommand {
            dof: 1,
            mode: command_mode::CARTESIAN_FORCE,
            ..Default::default()
        };
        c.value[0] = if i % 10 == 9 { f64::NAN } else { 200.0 };
        let _ = forger.publish(&c);
        std::thread::sleep(Duration::from_millis(1));
        while let Some(s) = states.receive_raw().unwrap() {
            seen.push(s);
        }
    }
    std::thread::sleep(Duration::from_millis(50));
    while let Some(s) = states.receive_raw().unwrap() {
        seen.push(s);
    }
    device.signal(Signal::Terminate);
    let o = device.wait_output(Duration::from_secs(20));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(seen.len() > 200, "states {}", seen.len());

    let max_applied = seen.iter().map(|s| s.applied[0].abs()).fold(0.0, f64::max);
    let max_speed = seen.iter().map(|s| s.xdot[0].abs()).fold(0.0, f64::max);
    assert!(max_applied <= 30.0, "applied {max_applied} N");
    // 200 N on the 1/(2s+2) master gave 13.9 m/s; nothing was applied here.
    assert!(max_speed < 0.5, "hand speed {max_speed} m/s");
    // Refused (bit 2) and latched safe (bit 3) are published in the state.
    assert!(seen.iter().any(|s| s.status & (1 << 2) != 0));
    assert!(seen.last().unwrap().status & (1 << 3) != 0);
    let v = json(&stats);
    let g = &v["guard"];
    assert!(g["refused_over_force"].as_u64().unwrap_or(0) >= 300, "{v}");
    assert!(g["refused_non_finite"].as_u64().unwrap_or(0) >= 30, "{v}");
    assert_eq!(g["safe_state"], true, "{v}");
    assert_eq!(g["admitted"], 0, "{v}");
    assert!(v["max_applied"].as_f64().unwrap() <= 30.0, "{v}");
}

fn patient_config(out: &Path, name: &str) -> std::path::PathBuf {
    let stats_path = out.join("patient.json");
    let cfg = format!(
        "session = \"{name}\"\nrole = \"patient\"\nstats_path = \"{}\"\n[controller]\nkind = \"mtdpc\"\nxi_p = 8.05\nxi_r = 1.05\ngamma_w = 0.7\nmax_force = 30.0\n",
        stats_path.display()
    );
    let p = out.join("patient.toml");
    std::fs::write(&p, cfg).unwrap();
    p
}

/// Defect 2: five packets with the live epoch and sequence 2^63 made every later real packet
/// stale (the watchdog then tripped, "peer silent", while packets kept arriving). The jump
/// is rejected and counted, an `intrusion` event is recorded, and the real stream keeps
/// reaching the controller without a trip.
#[test]
fn a_sequence_jump_is_rejected_and_the_real_peer_keeps_control() {
    let name = unique("seqjump");
    let out = out_dir(&name);
    let names = ServiceNames::new(&name);
    let sid = session_id(&name);
    let node = transport::node("io-safety-seqjump").unwrap();
    let mut tele =
        WireSubscriber::<ControllerTelemetry>::new(&node, &names.telemetry("patient"), sid, 1)
            .unwrap();
    let mut peer = WirePublisher::<SitePacket>::new(&node, &names.link("therapist"), sid).unwrap();
    let cfg = patient_config(&out, &name);
    let device = spawn_device(&name);
    let daemon = spawn_daemon(&cfg);
    std::thread::sleep(Duration::from_millis(700));

    let mut telemetry = Vec::new();
    let mut template = SitePacket {
        dof: 1,
        channel: packet_channel::FORCE,
        ..Default::default()
    };
    template.force[0] = 2.0;
    for i in 0..1500u64 {
        let _ = peer.publish(&template);
        if i == 700 {
            // The forger copies the live epoch (it is on the wire) and jumps far ahead.
            let mut f = template;
            f.header = peer.next_header();
            f.header.seq = 1 << 63;
            f.header.stamp_ns = transport::clock::monotonic_ns();
            f.force[0] = 25.0;
            for _ in 0..5 {
                f.header.seq += 1;
                peer.publish_raw(&f).unwrap();
            }
        }
        std::thread::sleep(Duration::from_millis(1));
        while let Some(t) = tele.receive_raw().unwrap() {
            telemetry.push(t);
        }
    }
    daemon.signal(Signal::Terminate);
    let o = daemon.wait_output(Duration::from_secs(20));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    drop(device);
    let v = json(&out.join("patient.json"));
    let rx = &v["peer_rx"];
    assert_eq!(rx["accepted"], 1500, "{v}");
    assert_eq!(rx["stale"], 0, "{v}");
    assert_eq!(rx["jumped"], 5, "{v}");
    assert!(
        v["events"]
            .as_array()
            .unwrap()
            .iter()
            .any(|e| e["name"] == "intrusion"),
        "{v}"
    );
    // The forged 25 N never reached the controller, and after the forgery the real 2 N
    // still did: no trip on peer silence.
    assert!(telemetry.iter().all(|t| t.force_in[0] != 25.0));
    let late: Vec<_> = telemetry.iter().rev().take(300).collect();
    assert!(
        late.iter().all(|t| t.force_in[0] == 2.0),
        "real stream lost"
    );
    // No trip on peer silence (device-silent trips from CPU load are not the point here).
    assert!(
        v["events"]
            .as_array()
            .unwrap()
            .iter()
            .all(|e| e["name"] != "tripped" || e["watchdog"].as_u64().unwrap() & 2 == 0),
        "{v}"
    );
}

/// Defect 1: a second daemon (and a second session) under a name in use refuses to start,
/// with one line naming the holder's pid; the first one runs on undisturbed.
#[test]
fn a_second_holder_of_a_session_name_is_refused_naming_the_first_ones_pid() {
    let name = unique("dupname");
    let out = out_dir(&name);
    let cfg = patient_config(&out, &name);
    let first = spawn_daemon(&cfg);
    std::thread::sleep(Duration::from_millis(700));
    let second = spawn_daemon(&cfg);
    let o = second.wait_output(Duration::from_secs(20));
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    let lines: Vec<&str> = err.lines().collect();
    assert_eq!(lines.len(), 1, "{err}");
    assert!(
        lines[0].contains(&format!("pid {}", first.id())) && lines[0].contains(&name),
        "{err}"
    );
    assert!(alive(first.id()));
    drop(first);

    // Two sessions of one name: the second is refused before it starts anything.
    let sname = unique("dupsess");
    let out_a = out_dir(&format!("{sname}_a"));
    let out_b = out_dir(&format!("{sname}_b"));
    let a = Guard::spawn(&mut session_cmd(&sname, &out_a, 6.0, &["--no-logger"]));
    let _ = session_pid(&out_a, "patient");
    let b = Guard::spawn(&mut session_cmd(&sname, &out_b, 2.0, &["--no-logger"]));
    let o = b.wait_output(Duration::from_secs(30));
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains(&format!("pid {}", a.id())), "{err}");
    assert!(
        !out_b.join("pids.json").exists(),
        "the second session started children"
    );
    let o = a.wait_output(Duration::from_secs(60));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    // Undisturbed: no second source on any of its services (trips from CPU load may
    // happen on a busy machine and are not the point here).
    let p = &v["processes"];
    assert_eq!(p["patient"]["peer_rx"]["foreign"], 0, "{v}");
    assert_eq!(p["patient"]["device_rx"]["foreign"], 0, "{v}");
    assert_eq!(p["device"]["command_rx"]["foreign"], 0, "{v}");
    assert_eq!(p["therapist"]["peer_rx"]["foreign"], 0, "{v}");
}

/// Defect 6: a device killed mid-session left the session running to its end with exit 0
/// and `exit_codes.device = -1`. The session ends after the safe state with exit code 1,
/// one line naming the process and the signal, and the signal in the summary.
#[test]
fn a_killed_device_fails_the_session_with_its_signal() {
    let name = unique("devkill");
    let out = out_dir(&name);
    let file = resistive_session_file(&out);
    let started = Instant::now();
    let run = Guard::spawn(&mut session_file_cmd(Some(&file), &name, &out, 20.0, &[]));
    let pid = session_pid(&out, "device");
    std::thread::sleep(Duration::from_millis(1500));
    assert!(send_signal(pid, Signal::Kill));
    let o = run.wait_output(Duration::from_secs(60));
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        started.elapsed() < Duration::from_secs(15),
        "the session ran on to its end"
    );
    let line = err
        .lines()
        .find(|l| l.contains("error"))
        .unwrap_or_else(|| panic!("no error line: {err}"));
    assert!(
        line.contains("device") && line.contains("SIGKILL"),
        "{line}"
    );
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["signals"]["device"], 9, "{v}");
    assert_eq!(v["failed"]["process"], "device", "{v}");
    assert_ne!(v["exit_codes"]["device"], -1, "{v}");
    // The patient daemon reached its safe state before the session stopped it.
    assert!(
        v["events"]
            .as_array()
            .unwrap()
            .iter()
            .any(|e| e["site"] == "patient" && e["event"] == "safe_reached"),
        "{v}"
    );
}

/// A Python interpreter with the official `mcap` package: `$TELEREHAB_PYTHON`, else the
/// project's `.venv` (made by `scripts/test-all.sh`).
fn python_with_mcap() -> Option<std::path::PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let candidates = [
        std::env::var_os("TELEREHAB_PYTHON").map(std::path::PathBuf::from),
        Some(root.join(".venv/bin/python")),
    ];
    candidates.into_iter().flatten().find(|p| {
        Command::new(p)
            .args(["-c", "import mcap.reader"])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .status()
            .is_ok_and(|s| s.success())
    })
}

/// Defects 4 and 5, and 6 for the logger: a session whose logger is killed with SIGKILL,
/// after one foreign packet and five forged sequence jumps on the therapist's link.
///
/// - 4: the crashed log reads by the default path of the mcap crate (`MessageStream`,
///   `read_log`) and of the official Python reader (`make_reader(f).iter_messages()`);
///   on main it raised `RecordLengthLimitExceeded` (a placeholder chunk length on disk).
/// - 5: `published = logged + lost + unrecorded`, nothing exceeds `published`, the logged
///   count is what is on disk, the foreign and forged messages are `foreign`, not `lost`
///   (on main: lost = everything published, 2 518 for one foreign packet, ~9.2e18 for a
///   jump).
#[test]
fn a_killed_logger_leaves_a_readable_log_and_the_accounting_adds_up() {
    let name = unique("acct");
    let out = out_dir(&name);
    let file = resistive_session_file(&out);
    let names = ServiceNames::new(&name);
    let sid = session_id(&name);
    let node = transport::node("io-safety-acct").unwrap();
    let mut watch =
        WireSubscriber::<SitePacket>::new(&node, &names.link("therapist"), sid, 1).unwrap();
    let run = Guard::spawn(&mut session_file_cmd(Some(&file), &name, &out, 20.0, &[]));
    let logger = session_pid(&out, "logger");
    // The live epoch of the therapist's link, as any process on the machine can read it.
    let until = Instant::now() + Duration::from_secs(20);
    let live = loop {
        if let Some(p) = watch.receive_raw().unwrap() {
            break p;
        }
        assert!(Instant::now() < until, "the therapist never published");
        std::thread::sleep(Duration::from_millis(5));
    };
    std::thread::sleep(Duration::from_millis(1000));
    let mut inj = WirePublisher::<SitePacket>::new(&node, &names.link("therapist"), sid).unwrap();
    let mut foreign = SitePacket {
        dof: 1,
        channel: packet_channel::FORCE,
        ..Default::default()
    };
    foreign.force[0] = 1.0;
    inj.publish(&foreign).unwrap();
    let mut forged = live;
    forged.header.seq = 1 << 63;
    for _ in 0..5 {
        forged.header.seq += 1;
        forged.header.stamp_ns = transport::clock::monotonic_ns();
        inj.publish_raw(&forged).unwrap();
    }
    std::thread::sleep(Duration::from_millis(1000));
    assert!(send_signal(logger, Signal::Kill));
    let o = run.wait_output(Duration::from_secs(90));
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(
        o.status.code(),
        Some(1),
        "the logger's death fails the session: {err}"
    );
    assert!(err.contains("logger") && err.contains("SIGKILL"), "{err}");
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let m = &v["messages"];
    let n = |k: &str| m[k].as_u64().unwrap_or_else(|| panic!("messages.{k}: {v}"));
    let published = n("published");
    assert!(published > 1000, "{m}");
    for k in ["logged", "lost", "unrecorded", "foreign", "rejected"] {
        assert!(n(k) <= published, "{k} exceeds published: {m}");
    }
    assert_eq!(published, n("logged") + n("lost") + n("unrecorded"), "{m}");
    assert!(n("logged") > 1000 && n("unrecorded") > 0, "{m}");
    assert_eq!(n("lost"), 0, "nothing was lost on the way: {m}");
    assert_eq!(n("foreign"), 6, "one foreign packet, five forged: {m}");
    assert!(n("rejected") >= 6, "{m}");

    // The crashed log, by the default paths.
    let path = std::path::PathBuf::from(v["log_path"].as_str().unwrap());
    let log = telerehab_io::logger::read::read_log(&path).expect("default reader");
    let on_disk: u64 = log.topics.values().map(|t| t.len() as u64).sum();
    assert_eq!(on_disk, n("logged") + n("foreign"), "{m}");
    match python_with_mcap() {
        Some(py) => {
            let script = "import sys\nfrom mcap.reader import make_reader\n\
                          with open(sys.argv[1], 'rb') as f:\n    \
                          print(sum(1 for _ in make_reader(f).iter_messages()))\n";
            let o = Command::new(py)
                .args(["-c", script])
                .arg(&path)
                .output()
                .unwrap();
            assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
            let count: u64 = String::from_utf8_lossy(&o.stdout).trim().parse().unwrap();
            assert_eq!(count, on_disk);
        }
        None => eprintln!("no Python with `mcap` (set TELEREHAB_PYTHON): Rust reader only"),
    }
}

/// Defect 8: error messages name the key as written in the session file, without 309-digit
/// bounds (`patient: key `rate`` and `[0, 1.7976931348623157e308]` on main).
#[test]
fn session_file_errors_name_the_session_keys_without_huge_bounds() {
    let out = out_dir(&unique("errkeys"));
    let default = telerehab_io::session::DEFAULT_SESSION;
    for (from, to, want) in [
        ("rate = 1000.0 ", "rate = -5.0 ", "`session.rate`"),
        (
            "ramp = 0.01",
            "ramp = 0.01\nsafe_damping = -1.0",
            "`patient.watchdog.safe_damping`",
        ),
        ("ramp = 0.01", "ramp = -0.01", "`patient.watchdog.ramp`"),
    ] {
        let text = default.replacen(from, to, 1);
        assert_ne!(text, default, "{from}");
        let f = out.join("bad.toml");
        std::fs::write(&f, text).unwrap();
        let o = Command::new(telerehab())
            .arg("session")
            .arg(&f)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(3), "{err}");
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(err.contains(want), "{want}: {err}");
        assert!(
            !err.contains("patient: key") && !err.contains("e308"),
            "{err}"
        );
    }
}

/// Defect 8: `stale_nodes_cleaned` counts the stale nodes the session removed.
#[test]
fn the_summary_counts_the_stale_nodes_it_cleaned() {
    let name = unique("stalecount");
    let out = out_dir(&name);
    let stats = out.join("dev.json");
    let dev = Guard::spawn(&mut device_cmd(&name, &stats));
    std::thread::sleep(Duration::from_millis(800));
    dev.signal(Signal::Kill);
    drop(dev);
    let dead = telerehab_io::transport::count_dead_nodes();
    assert!(dead >= 1, "the killed device left no stale node");
    let run = Guard::spawn(&mut session_cmd(
        &name,
        &out.join("new"),
        1.0,
        &["--no-logger"],
    ));
    let o = run.wait_output(Duration::from_secs(60));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(
        v["stale_nodes_cleaned"].as_u64().unwrap() >= 1,
        "{dead} dead nodes before: {}",
        v["stale_nodes_cleaned"]
    );
}

/// The scheduling policy of process `pid` (field 41 of `/proc/PID/stat`: 0 SCHED_OTHER,
/// 1 SCHED_FIFO).
fn policy(pid: u32) -> Option<u64> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    let after = &stat[stat.rfind(')')? + 2..];
    // Fields from 3 on; policy is field 41.
    after.split_whitespace().nth(41 - 3)?.parse().ok()
}

/// Defect 9: the daemons and the device ask for real-time privileges (SCHED_FIFO, memory
/// locking), the summary says what was granted, and what it says is what the processes
/// run with; `--no-rt` asks for nothing. (Trips per minute under load are measured by hand,
/// see the README's safety section: no timing asserts here.)
#[test]
fn the_session_reports_the_real_time_privileges_its_processes_run_with() {
    for (flags, tag) in [(&[][..], "rt"), (&["--no-rt"][..], "nort")] {
        let name = unique(&format!("rtpriv_{tag}"));
        let out = out_dir(&name);
        let mut extra = vec!["--no-logger"];
        extra.extend_from_slice(flags);
        let run = Guard::spawn(&mut session_cmd(&name, &out, 2.0, &extra));
        let pids: Vec<(&str, u32)> = ["device", "patient", "therapist"]
            .iter()
            .map(|n| (*n, session_pid(&out, n)))
            .collect();
        std::thread::sleep(Duration::from_millis(1200));
        let live: Vec<(&str, Option<u64>)> = pids.iter().map(|(n, p)| (*n, policy(*p))).collect();
        let o = run.wait_output(Duration::from_secs(60));
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        for (n, pol) in live {
            let r = &v["rt"][n];
            let sched = r["scheduler"]
                .as_str()
                .unwrap_or_else(|| panic!("rt.{n}: {v}"));
            let mlock = r["mlock"].as_str().unwrap();
            if tag == "nort" {
                assert_eq!((sched, mlock), ("SCHED_OTHER", "off"), "{n}");
                assert_eq!(pol, Some(0), "{n}");
            } else if sched.starts_with("SCHED_FIFO") {
                assert_eq!(pol, Some(1), "{n} reports {sched}");
            } else {
                assert!(sched.contains("refused"), "{n}: {sched}");
                assert_eq!(pol, Some(0), "{n}");
            }
        }
        let text = telerehab_io::session::format_summary(&v);
        assert!(text.contains("real time: device "), "{text}");
    }
}
