//! The linked session (`telerehab-link session`, which `telerehab session --link zenoh`
//! runs) with real processes: per site a device (patient), a daemon and a logger, in two
//! network namespaces with their own iceoryx2 roots, and the two bridges over mutual TLS.
//! Without root the command says so and runs the two-process loopback mode; the tests then
//! check the same (the cut test needs the namespaces and says it skipped).
//!
//! Numbers (round trip, one way) are printed, never asserted; the assertions are the
//! session's behaviour: exact accounting and at most 1 in 1000 packets lost on a healthy
//! link, the patient-side port kept passive by
//! M-TDPC over the link, the safe state after a cut within the watchdog's bound, and a
//! recovery by itself along the ramp.

mod sites;

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use serde_json::Value;
use telerehab_io::logger::read::read_log;
use telerehab_io::transport::ServiceNames;
use telerehab_io::wire::{ControllerTelemetry, controller_state};

const BIN: &str = env!("CARGO_BIN_EXE_telerehab-link");
/// One linked session at a time (each runs 2 bridges, 2 daemons, a device and 2 loggers).
static ONE_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn out_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!(
        "telerehab-link-session-{tag}-{}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn name(tag: &str) -> String {
    format!("lk{tag}{}", std::process::id())
}

/// Runs `telerehab-link session --sim ... --json`; returns the summary and stderr.
fn session(tag: &str, extra: &[&str]) -> (Value, String, PathBuf) {
    let out = out_dir(tag);
    let n = name(tag);
    let o = Command::new(BIN)
        .args(["session", "--sim", "--json", "--name", &n, "--out"])
        .arg(&out)
        .args(extra)
        // TELEREHAB_LINK_TEST_TRANSPORT=tls: zenoh's TLS-over-TCP link instead of QUIC;
        // TELEREHAB_LINK_TEST_INSECURE=1: plain tcp/ (diagnosis only).
        .args(["--link-transport", sites::protocol()])
        .args(std::env::var_os("TELEREHAB_LINK_TEST_INSECURE").map(|_| "--insecure"))
        .stdin(Stdio::null())
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(o.status.success(), "{stderr}");
    let v: Value = serde_json::from_str(String::from_utf8_lossy(&o.stdout).trim())
        .unwrap_or_else(|e| panic!("{e}: {}", String::from_utf8_lossy(&o.stdout)));
    (v, stderr, out)
}

/// One direction of a healthy link: the accounting is exact (`lost = published -
/// delivered`, each lost packet a gap in the receiver's log), nothing is lost on the link
/// unless a stall delayed packets beyond what zenoh's queue holds, and at most 1 in 1000
/// packets is missing at the receiver. A VM stall of a few tens of ms on these shared
/// machines overflows zenoh's drop-on-congestion queue (a stale sample is dropped by
/// design; a 60 s run here lost 3 of 376 736), so such a run may lose within the budget. A link that resets (the TLS-over-TCP
/// defect: 10-60 packets every 0.1-1 s) or a bridge that drops a kind of packet fails.
/// The longest delay (ms) a packet can see before zenoh's queue of the link packets drops one
/// (16 samples at 1 kHz, less a millisecond of margin).
const STALL_THE_QUEUE_HOLDS_MS: f64 = 15.0;

fn crossed_within_budget(dir: &str, d: &Value) {
    let (published, delivered, lost) = (n(&d["published"]), n(&d["delivered"]), n(&d["lost"]));
    eprintln!(
        "{dir}: published {published}, delivered {delivered}, logged at the peer {}, \
         gaps at the peer {} at {}",
        d["logged_at_peer"], d["gaps_at_peer"], d["gap_ranges_at_peer"]
    );
    assert_eq!(lost, published - delivered, "{dir}: {d}");
    let budget = published / 1000;
    assert!(lost <= budget, "{dir}: {lost} lost on the link: {d}");
    // zenoh drops a sample only when its queue (16 samples, 16 ms at 1 kHz) stayed full for
    // its 1 ms wait: then the packets queued before the drop arrived at least ~15 ms late.
    // Without such a stall the link is healthy and must lose nothing.
    let slowest_ms = d["one_way_shared_clock_us"]["max"]
        .as_f64()
        .map(|us| us / 1000.0);
    if let Some(ms) = slowest_ms
        && ms < STALL_THE_QUEUE_HOLDS_MS
    {
        assert_eq!(
            lost, 0,
            "{dir}: lost on a link whose slowest packet took {ms} ms: {d}"
        );
    }
    let missing = published - n(&d["logged_at_peer"]).min(published);
    assert!(
        missing <= budget && n(&d["gaps_at_peer"]) <= budget,
        "{dir}: {missing} missing from the peer's log: {d}"
    );
}

fn n(v: &Value) -> u64 {
    v.as_u64().unwrap_or_else(|| panic!("not a count: {v}"))
}

/// The namespaces and mounts of process `pid` (`trl<pid>x...`) that still exist.
fn leftovers(pid: u32) -> Vec<String> {
    let tag = format!("trl{pid}x");
    let mut left: Vec<String> = std::fs::read_dir("/run/netns")
        .into_iter()
        .flatten()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with(&tag))
        .collect();
    left.extend(
        std::fs::read_to_string("/proc/self/mountinfo")
            .unwrap_or_default()
            .lines()
            .filter(|l| l.contains(&format!("mnt-{tag}")))
            .map(str::to_string),
    );
    left
}

fn patient_telemetry(v: &Value, session: &str) -> Vec<ControllerTelemetry> {
    let log = read_log(Path::new(v["log_paths"]["patient"].as_str().unwrap())).unwrap();
    log.decode(&ServiceNames::new(session).telemetry("patient"))
        .unwrap()
}

/// Over QUIC (the default). `TELEREHAB_LINK_TEST_TRANSPORT=tls` runs it over zenoh 1.10.2's
/// TLS-over-TCP link instead, which fails here: that link resets every 0.1-1 s under the
/// session's two 1 kHz directions ("TX task failed: handshake not complete"), losing 10-60
/// packets each time (its receive and transmit tasks share one rustls stream).
#[test]
fn a_linked_session_stabilises_over_the_link_within_its_loss_budget() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    // 8 s: the rest phase and 3 s of the resistive one (D_th = -16 N s/m: an active
    // therapist that the stabiliser has to hold passive across the 80 ms delay).
    let (v, stderr, out) = session("healthy", &["--duration", "8"]);
    let mode = v["link"]["mode"].as_str().unwrap().to_string();
    eprintln!("mode: {mode}\n{stderr}");
    if mode == "loopback" {
        assert!(
            stderr.contains("two-process loopback mode"),
            "the fallback says so: {stderr}"
        );
    }
    eprintln!("link: {}", v["link"]);
    eprintln!("messages: {}", v["messages"]);
    assert!(v["failed"].is_null(), "{}", v["failed"]);
    // Both daemons ran and published at 1 kHz; each direction crossed completely.
    for dir in ["patient_to_therapist", "therapist_to_patient"] {
        let d = &v["link"][dir];
        assert!(n(&d["link_packets_published"]) > 7000, "{dir}: {d}");
        crossed_within_budget(dir, d);
    }
    // The session's accounting counts the link and the receiving sites' logs too.
    let m = &v["messages"];
    assert_eq!(
        n(&m["lost"]),
        n(&m["lost_local"]) + n(&m["lost_link"]),
        "{m}"
    );
    assert!(n(&m["lost"]) <= n(&m["published"]) / 1000, "{m}");
    assert_eq!(
        n(&m["foreign"]),
        0,
        "the peer's packets are the session's own: {m}"
    );
    assert!(m["published_complete"].as_bool().unwrap(), "{m}");
    assert_eq!(n(&m["published"]), n(&m["logged"]), "{m}");
    // No watchdog trip on a healthy link (the start-up wait is not one).
    assert!(
        v["events"]
            .as_array()
            .unwrap()
            .iter()
            .all(|e| e["event"] != "tripped" || e["t"].as_f64().unwrap() < 0.5),
        "{}",
        v["events"]
    );
    // Each daemon wakes its bridge after publishing: most link packets leave on a wake-up,
    // not at the bridge's 1 ms fallback deadline (a daemon that never notified leaves
    // them all to it).
    for site in ["patient", "therapist"] {
        let b = &v["link"]["bridges"][site];
        let (woken, fallback) = (n(&b["link_sent_on_wake"]), n(&b["link_sent_on_fallback"]));
        assert!(woken > 0 && fallback < woken, "{site}: {b}");
    }
    // No reconnection on a healthy link.
    assert_eq!(n(&v["link"]["reconnections"]), 0, "{}", v["link"]);
    // FRR per phase, from the patient site.
    let frr = v["frr"].as_array().unwrap();
    assert!(
        n(&frr[0]["samples"]) > 0 && n(&frr[1]["samples"]) > 0,
        "{frr:?}"
    );

    // M-TDPC over the link: the patient-side port's credited passivity integral never goes
    // negative ([mtdpc] eq. (27) with the limb credit), and the stabiliser did work (it
    // injected damping against the active therapist); the hand stays bounded.
    let tele = patient_telemetry(&v, &name("healthy"));
    let running: Vec<&ControllerTelemetry> = tele
        .iter()
        .filter(|t| t.state == controller_state::RUNNING)
        .collect();
    assert!(running.len() > 5000, "{} running samples", running.len());
    let min_credited = running
        .iter()
        .map(|t| t.credited_energy)
        .fold(f64::INFINITY, f64::min);
    let max_alpha = running.iter().map(|t| t.alpha).fold(0.0, f64::max);
    let max_v = running
        .iter()
        .map(|t| t.velocity[0].abs())
        .fold(0.0, f64::max);
    let max_f = running
        .iter()
        .map(|t| t.force_out[0].abs())
        .fold(0.0, f64::max);
    eprintln!(
        "patient port: min credited energy {min_credited:.3e} J, max alpha {max_alpha:.3} N s/m, \
         max |v| {max_v:.4} m/s, max |f_th_mod| {max_f:.3} N"
    );
    assert!(min_credited >= -1e-9, "credited energy {min_credited} J");
    assert!(max_alpha > 0.0, "the stabiliser never acted");
    assert!(max_f <= 30.0 + 1e-9, "force {max_f} N above max_force");
    assert!(max_v.is_finite() && max_v < 1.0, "|v| {max_v} m/s");
    let _ = std::fs::remove_dir_all(out);
}

/// The two-process loopback mode (`--link zenoh-loopback`; what a non-root user gets): both
/// sites in this network stack, kept apart by iceoryx2 prefixes, bridged on 127.0.0.1; the
/// command says so, and each direction crosses within the loss budget.
#[test]
fn the_loopback_mode_says_so_and_crosses_within_its_loss_budget() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let (v, stderr, out) = session("loop", &["--duration", "4", "--link", "zenoh-loopback"]);
    assert_eq!(v["link"]["mode"], "loopback", "{}", v["link"]);
    assert!(stderr.contains("two-process loopback mode"), "{stderr}");
    assert!(
        v["link"]["endpoint"]
            .as_str()
            .unwrap()
            .contains("127.0.0.1"),
        "{}",
        v["link"]
    );
    for dir in ["patient_to_therapist", "therapist_to_patient"] {
        let d = &v["link"][dir];
        assert!(n(&d["link_packets_published"]) > 3000, "{dir}: {d}");
        crossed_within_budget(dir, d);
    }
    assert!(v["failed"].is_null(), "{}", v["failed"]);
    let _ = std::fs::remove_dir_all(out);
}

/// The patient's events of kind `event` at or after `t` (s).
fn first_after<'a>(events: &'a [Value], event: &str, t: f64) -> Option<&'a Value> {
    events
        .iter()
        .find(|e| e["site"] == "patient" && e["event"] == event && e["t"].as_f64().unwrap() >= t)
}

/// Over QUIC (the default; see the healthy-link test for `TELEREHAB_LINK_TEST_TRANSPORT`).
#[test]
fn a_cut_link_reaches_the_safe_state_and_recovers_by_itself_along_the_ramp() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    if !telerehab_link::netns::is_root() {
        eprintln!("NOTE: skipped: cutting the link needs the two network namespaces (root)");
        return;
    }
    let (v, stderr, out) = session(
        "cut",
        &["--duration", "12", "--cut", "3:0.2", "--cut", "7:1"],
    );
    eprintln!("{stderr}\nlink: {}\nevents: {}", v["link"], v["events"]);
    let cfg = telerehab_io::session::SessionConfig::default_sim();
    let wd = &cfg.patient.watchdog;
    let period = 1.0 / cfg.session.rate;
    // The emulated delay's largest value: packets that arrived before the cut are still
    // released to the controller until then (the silence starts at the last release).
    let tau_max = 0.09;
    let events = v["events"].as_array().unwrap().clone();
    let cuts = v["link"]["cuts"].as_array().unwrap();
    assert_eq!(cuts.len(), 4, "{cuts:?}");
    let tele = patient_telemetry(&v, &name("cut"));
    for pair in cuts.chunks(2) {
        let (down, up) = (
            pair[0]["t"].as_f64().unwrap(),
            pair[1]["t"].as_f64().unwrap(),
        );
        assert!(pair[0]["ok"] == true && pair[1]["ok"] == true, "{pair:?}");
        let trip = first_after(&events, "tripped", down).expect("a trip after the cut");
        let safe = first_after(&events, "safe_reached", down).expect("the safe state");
        let back = first_after(&events, "recovered", up).expect("a recovery by itself");
        let (tt, ts, tb) = (
            trip["t"].as_f64().unwrap(),
            safe["t"].as_f64().unwrap(),
            back["t"].as_f64().unwrap(),
        );
        eprintln!(
            "cut {:.1} s: trip after {:.1} ms (peer silence {:.1} ms), safe after {:.1} ms, \
             recovered {:.1} ms after the link came back",
            up - down,
            (tt - down) * 1e3,
            trip["peer_silence"].as_f64().unwrap() * 1e3,
            (ts - down) * 1e3,
            (tb - up) * 1e3
        );
        assert!(trip["reason"].as_str().unwrap().contains("peer"), "{trip}");
        // The watchdog's bound: silent for peer_timeout, then the ramp down.
        let silence = trip["peer_silence"].as_f64().unwrap();
        assert!(silence <= wd.peer_timeout + 3.0 * period, "{trip}");
        assert!(
            ts - tt <= wd.ramp + 3.0 * period,
            "safe {ts} s, trip {tt} s"
        );
        assert!(
            ts - down <= tau_max + wd.peer_timeout + wd.ramp + 0.02,
            "safe state {} ms after the cut",
            (ts - down) * 1e3
        );
        assert!(
            tt > down && tb > up,
            "trip {tt}, cut {down}, recovered {tb}"
        );
        // Recovery along the ramp: the output scale rises at most 1/ramp per second, so
        // the commanded force never jumps.
        let (from, to) = (up, tb + 0.1);
        let window: Vec<&ControllerTelemetry> = tele
            .iter()
            .filter(|t| t.site_time >= from && t.site_time <= to)
            .collect();
        assert!(window.len() > 10);
        let mut max_step = 0.0f64;
        for w in window.windows(2) {
            let dt = (w[1].site_time - w[0].site_time).max(0.0);
            let ds = w[1].output_scale - w[0].output_scale;
            assert!(
                ds <= dt / wd.ramp + 1e-6,
                "output scale jumped by {ds} in {dt} s at t = {} s",
                w[1].site_time
            );
            max_step = max_step.max((w[1].force_out[0] - w[0].force_out[0]).abs());
        }
        eprintln!("  largest force step in the recovery: {max_step:.4} N");
    }
    // The session ended running, and the link's accounting adds up: per direction lost =
    // published - delivered, and the session's `lost_link` is their sum. (QUIC retransmits
    // what a cut shorter than the lease held back, so it may well be 0: late, not lost.)
    let last = tele.last().unwrap();
    assert_eq!(last.state, controller_state::RUNNING, "{last:?}");
    let mut lost = 0;
    for dir in ["patient_to_therapist", "therapist_to_patient"] {
        let d = &v["link"][dir];
        assert_eq!(
            n(&d["lost"]),
            n(&d["published"]) - n(&d["delivered"]),
            "{dir}: {d}"
        );
        lost += n(&d["lost"]);
    }
    assert_eq!(n(&v["messages"]["lost_link"]), lost, "{}", v["messages"]);
    let _ = std::fs::remove_dir_all(out);
}

/// SIGINT or SIGTERM in the middle of a linked session: the command stops both sites,
/// prints its summary and removes its namespaces and mounts; no process outlives it.
#[test]
fn an_interrupted_linked_session_leaves_nothing_behind() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    for (sig, tag) in [(libc::SIGINT, "int"), (libc::SIGTERM, "term")] {
        let out = out_dir(tag);
        let nm = name(tag);
        let child = Command::new(BIN)
            .args([
                "session",
                "--sim",
                "--json",
                "--duration",
                "60",
                "--name",
                &nm,
                "--out",
            ])
            .arg(&out)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let pid = child.id();
        // Wait until both sites' processes run (their pid files exist).
        let pids_file = |site: &str| out.join("sites").join(site).join("session/pids.json");
        let t0 = Instant::now();
        while !(pids_file("patient").exists() && pids_file("therapist").exists()) {
            assert!(
                t0.elapsed() < Duration::from_secs(60),
                "the sites never started"
            );
            std::thread::sleep(Duration::from_millis(50));
        }
        std::thread::sleep(Duration::from_millis(1500));
        let mut pids: Vec<u32> = Vec::new();
        for site in ["patient", "therapist"] {
            let p: Value =
                serde_json::from_str(&std::fs::read_to_string(pids_file(site)).unwrap()).unwrap();
            pids.extend(
                p.as_object()
                    .unwrap()
                    .values()
                    .map(|x| x.as_u64().unwrap() as u32),
            );
        }
        let netns = telerehab_link::netns::is_root();
        if netns {
            assert!(
                !leftovers(pid).is_empty(),
                "the namespaces exist while it runs"
            );
        }
        // SAFETY: kill on our own child.
        unsafe { libc::kill(pid as i32, sig) };
        let o = child.wait_with_output().unwrap();
        let stdout = String::from_utf8_lossy(&o.stdout);
        let v: Value = serde_json::from_str(stdout.trim()).unwrap_or(Value::Null);
        assert_eq!(
            v["interrupted"],
            true,
            "{tag}: {stdout} {}",
            String::from_utf8_lossy(&o.stderr)
        );
        assert!(
            leftovers(pid).is_empty(),
            "{tag}: left {:?}",
            leftovers(pid)
        );
        std::thread::sleep(Duration::from_millis(200));
        for p in pids {
            // SAFETY: signal 0 only checks existence.
            let alive = unsafe { libc::kill(p as i32, 0) == 0 };
            assert!(!alive, "{tag}: process {p} outlived the session");
        }
        let _ = std::fs::remove_dir_all(out);
    }
}
