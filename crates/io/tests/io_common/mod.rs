//! Shared helpers of the multi-process io tests: the `telerehabd` binary, unique session
//! names, bounded waits, children that are always killed.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

pub use telerehab_io::transport::shutdown::{Signal, send_signal};

/// The `telerehabd` binary of this build (cargo builds it before the integration tests).
pub fn telerehabd() -> PathBuf {
    PathBuf::from(env!("CARGO_BIN_EXE_telerehabd"))
}

/// The `telerehab` binary of this build.
pub fn telerehab() -> PathBuf {
    PathBuf::from(env!("CARGO_BIN_EXE_telerehab"))
}

/// A session name unique to this test and process.
pub fn unique(tag: &str) -> String {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .subsec_nanos();
    format!("{tag}_{}_{}", std::process::id(), nanos % 1_000_000)
}

/// A fresh output directory under the target dir.
pub fn out_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join("telerehab-io-tests").join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A simulated `lti1` patient-side device of session `name` (output discarded).
pub fn spawn_device(name: &str) -> Guard {
    Guard::spawn(
        Command::new(telerehabd())
            .args([
                "device",
                "--sim",
                "lti1",
                "--session",
                name,
                "--site",
                "patient",
            ])
            .stdout(Stdio::null())
            .stderr(Stdio::null()),
    )
}

/// A daemon run from the file `config`, its stderr piped (for [`Guard::wait_output`]).
pub fn spawn_daemon(config: &Path) -> Guard {
    Guard::spawn(
        Command::new(telerehabd())
            .arg("--config")
            .arg(config)
            .stdout(Stdio::null())
            .stderr(Stdio::piped()),
    )
}

/// A child that is killed (SIGTERM, then SIGKILL) when dropped.
pub struct Guard(pub Option<Child>);

impl Guard {
    pub fn spawn(cmd: &mut Command) -> Guard {
        Guard(Some(cmd.spawn().expect("spawn")))
    }
    pub fn id(&self) -> u32 {
        self.0.as_ref().unwrap().id()
    }
    pub fn signal(&self, sig: Signal) {
        if let Some(c) = &self.0 {
            send_signal(c.id(), sig);
        }
    }
    /// Waits up to `limit`; kills and panics when it takes longer.
    pub fn wait_output(mut self, limit: Duration) -> Output {
        let mut c = self.0.take().unwrap();
        let until = Instant::now() + limit;
        loop {
            if c.try_wait().unwrap().is_some() {
                return c.wait_with_output().unwrap();
            }
            if Instant::now() > until {
                let _ = c.kill();
                let out = c.wait_with_output().unwrap();
                panic!(
                    "process exceeded {limit:?}; stderr:\n{}",
                    String::from_utf8_lossy(&out.stderr)
                );
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }
}

impl Drop for Guard {
    fn drop(&mut self) {
        if let Some(mut c) = self.0.take() {
            send_signal(c.id(), Signal::Terminate);
            let until = Instant::now() + Duration::from_secs(3);
            while Instant::now() < until {
                if let Ok(Some(_)) = c.try_wait() {
                    return;
                }
                std::thread::sleep(Duration::from_millis(10));
            }
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

/// `telerehabd session --sim` with a unique name, in `out`, for `duration` s.
pub fn session_cmd(name: &str, out: &Path, duration: f64, extra: &[&str]) -> Command {
    session_file_cmd(None, name, out, duration, extra)
}

/// The shipped session with resistive therapy (D_th = -16) from the start, so the
/// patient-side force is non-zero at once; written to `out/session.toml`.
pub fn resistive_session_file(out: &Path) -> PathBuf {
    let text = telerehab_io::session::DEFAULT_SESSION.replacen(
        "therapy = \"none\"\ngain = 0.0",
        "therapy = \"resistive\"\ngain = -16.0",
        1,
    );
    assert_ne!(text, telerehab_io::session::DEFAULT_SESSION);
    let p = out.join("session.toml");
    std::fs::write(&p, text).unwrap();
    p
}

/// `telerehabd session FILE` (or `--sim` without a file).
pub fn session_file_cmd(
    file: Option<&Path>,
    name: &str,
    out: &Path,
    duration: f64,
    extra: &[&str],
) -> Command {
    let mut cmd = Command::new(telerehabd());
    cmd.arg("session");
    match file {
        Some(f) => cmd.arg(f),
        None => cmd.arg("--sim"),
    };
    cmd.args(["--json", "--name", name])
        .arg("--out")
        .arg(out)
        .arg("--duration")
        .arg(duration.to_string())
        .args(extra)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    cmd
}

/// Waits until `path` exists (bounded).
pub fn wait_for_file(path: &Path, limit: Duration) -> bool {
    let until = Instant::now() + limit;
    while Instant::now() < until {
        if path.exists() {
            return true;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    false
}

/// The pid of a child of a session, from its `pids.json`.
pub fn session_pid(out: &Path, name: &str) -> u32 {
    assert!(wait_for_file(
        &out.join("pids.json"),
        Duration::from_secs(30)
    ));
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("pids.json")).unwrap()).unwrap();
    v[name].as_u64().unwrap() as u32
}

/// True while process `pid` exists (and is not a zombie of ours).
pub fn alive(pid: u32) -> bool {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat"));
    match stat {
        Ok(s) => !s.contains(") Z "),
        Err(_) => false,
    }
}

/// A session file whose two `[*.watchdog]` tables hold the shipped timeouts (device 5 ms,
/// peer 50 ms; the patient's first), widened for this shared 2-core machine: device 0.25 s
/// at both sites, the patient's peer 0.1 s (below a 0.4 s stall of the therapist, so that
/// it trips), the therapist's peer 0.5 s. What such tests check is a law's loop and its safe
/// state, not the watchdog's timing (io_watchdog.rs).
pub fn widened_timeouts(text: &str) -> String {
    let out = text
        .replacen(
            "device_timeout = 0.005\npeer_timeout = 0.05\nramp",
            "device_timeout = 0.25\npeer_timeout = 0.1\nramp",
            1,
        )
        .replacen(
            "device_timeout = 0.005\npeer_timeout = 0.05\n",
            "device_timeout = 0.25\npeer_timeout = 0.5\n",
            1,
        );
    assert_eq!(out.matches("device_timeout = 0.25").count(), 2, "{out}");
    out
}

/// Stops process `pid` (SIGSTOP) for `stall`, then lets it go on (SIGCONT).
pub fn stall(pid: u32, stall: Duration) {
    // SAFETY: signals to a child of our own session.
    assert_eq!(unsafe { libc::kill(pid as i32, libc::SIGSTOP) }, 0);
    std::thread::sleep(stall);
    assert_eq!(unsafe { libc::kill(pid as i32, libc::SIGCONT) }, 0);
}

/// Runs session file `file` for `duration` s, stops process `stalled` (a name of the
/// session's `pids.json`) for `stall_for` once `stall_at` has passed (None: no stall), and
/// returns the summary JSON of a successful run (at most `limit` of wall time).
pub fn run_session_file(
    file: &Path,
    name: &str,
    out: &Path,
    duration: f64,
    stall_of: Option<(&str, Duration, Duration)>,
    limit: Duration,
) -> serde_json::Value {
    let run = Guard::spawn(&mut session_file_cmd(Some(file), name, out, duration, &[]));
    if let Some((process, at, stall_for)) = stall_of {
        let pid = session_pid(out, process);
        std::thread::sleep(at);
        stall(pid, stall_for);
    }
    let o = run.wait_output(limit);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).expect("one JSON object")
}

/// The first run of SAFE commands in `cmds` and where it starts; `why` names what should
/// have tripped the watchdog.
pub fn first_safe_window<'a>(
    cmds: &'a [telerehab_io::wire::DeviceCommand],
    why: &str,
) -> (usize, Vec<&'a telerehab_io::wire::DeviceCommand>) {
    use telerehab_io::wire::controller_state::SAFE;
    let first = cmds
        .iter()
        .position(|c| c.controller_state == SAFE)
        .unwrap_or_else(|| panic!("{why} tripped the patient's watchdog"));
    let safe = cmds[first..]
        .iter()
        .take_while(|c| c.controller_state == SAFE)
        .collect();
    (first, safe)
}

/// Asserts that process `process` of summary `v` recorded the watchdog event `event`.
pub fn assert_event(v: &serde_json::Value, process: &str, event: &str) {
    let events = &v["processes"][process]["events"];
    assert!(
        events
            .as_array()
            .is_some_and(|a| a.iter().any(|e| e["name"] == event)),
        "no `{event}` event of `{process}`: {events}"
    );
}

/// A session run whose child `victim` (a name of `pids.json`) was killed (SIGKILL).
pub struct KilledRun {
    /// The session's exit code (1: a child's death fails the session).
    pub code: Option<i32>,
    /// The summary JSON (printed before the failure).
    pub summary: serde_json::Value,
    /// The session's stderr.
    pub stderr: String,
    /// `CLOCK_MONOTONIC` (ns, the telemetry's `loop_ns` clock) just before the signal.
    pub kill_ns: u64,
}

/// Runs session file `file` for `duration` s, kills its child `victim` with SIGKILL once
/// `before_kill` returns (called when the child has started), and waits for the session's
/// end (at most `limit`).
pub fn run_session_file_killing(
    file: &Path,
    name: &str,
    out: &Path,
    duration: f64,
    victim: &str,
    before_kill: impl FnOnce(),
    limit: Duration,
) -> KilledRun {
    let run = Guard::spawn(&mut session_file_cmd(Some(file), name, out, duration, &[]));
    let pid = session_pid(out, victim);
    before_kill();
    let kill_ns = telerehab_io::transport::clock::monotonic_ns();
    assert!(send_signal(pid, Signal::Kill), "{victim} already gone");
    let o = run.wait_output(limit);
    let stderr = String::from_utf8_lossy(&o.stderr).into_owned();
    let summary = serde_json::from_slice(&o.stdout)
        .unwrap_or_else(|e| panic!("no summary ({e}); stderr:\n{stderr}"));
    KilledRun {
        code: o.status.code(),
        summary,
        stderr,
        kill_ns,
    }
}
