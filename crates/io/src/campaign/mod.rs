//! `telerehab campaign`: a seeded list of faults run against real `telerehab session`
//! processes (issue 16), with one table (or `--json`) of what each fault did.
//!
//! Faults: peer stalls (SIGSTOP of the therapist daemon, 50 ms .. 2 s), device stalls
//! (SIGSTOP) and a device kill, a logger kill, a session kill, forged site packets of every
//! reject class, sequence jumps, a flood of the link service, forged device commands,
//! malformed session files and CPU load (busy processes, one per core). Sessions run the
//! shipped default session with resistive therapy from the start, so the patient-side force
//! is never idle.
//!
//! Read back per fault, from the session's MCAP log (the patient daemon's telemetry, the
//! device's states and commands) and the daemons' and device's stats:
//! - whether the safe state (state SAFE, zero commanded force) was reached, the time from
//!   the fault and from the last valid input (p50/max over the faults of a kind), against
//!   the bound `timeout + ramp` (+ the stated scheduling `--margin`);
//! - every telemetry sample past `last valid + timeout + ramp` of a silence must be safe
//!   with zero force (a *violation* otherwise), whether or not a fault was injected;
//! - the largest commanded force during the fault and the largest step of the commanded
//!   force (the watchdog ramps; a step above `max_force x period / ramp` is a jump);
//! - messages published / logged / read back from the log file, the accounting
//!   `published = logged + lost + unrecorded`;
//! - processes left behind (the session's children, busy processes): must be 0.

pub mod analyse;
pub mod inject;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use clap::Args;
use serde_json::{Value, json};

use crate::logger::read::{LogContents, read_log, read_truncated};
use crate::transport::{ServiceNames, clock};
use crate::wire::{ControllerTelemetry, DeviceCommand, DeviceState};
use analyse::{Bounds, Episode, Silence};

/// Run the fault campaign against real session processes.
#[derive(Debug, Clone, Args)]
pub struct CampaignArgs {
    /// The short campaign (CI: about two minutes on 2 cores): fewer and shorter faults.
    #[arg(long)]
    pub short: bool,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Seed of the fault list (stall durations, file damage).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Scheduling margin (s) allowed beyond timeout + ramp for the first safe sample.
    #[arg(long, default_value_t = 0.010)]
    pub margin: f64,
    /// Run only these parts (comma-separated: stalls, device_kill, logger_kill,
    /// session_kill, attack, cpu_load, malformed); default all.
    #[arg(long, value_delimiter = ',')]
    pub only: Vec<String>,
    /// Print the table of a saved `--json` report FILE and exit (runs nothing).
    #[arg(long, value_name = "FILE")]
    pub table: Option<PathBuf>,
    /// Output directory (default: a new directory `$TMPDIR/telerehab/campaign-<pid>`).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
}

/// One injected fault.
#[derive(Debug, Clone)]
struct Fault {
    kind: &'static str,
    /// Injection start and end (ns, CLOCK_MONOTONIC).
    t_ns: u64,
    end_ns: u64,
    /// Its size: a stall's length (s), a number of messages.
    size: f64,
    /// The silence it causes, if any, and whether it must trip (longer than the timeout by
    /// at least the margin).
    silence: Option<(Silence, bool)>,
    /// What exactly (a forged packet's class, a file's damage).
    detail: String,
}

/// What one session left.
struct Outcome {
    tag: String,
    exit_code: Option<i32>,
    summary: Option<Value>,
    stderr_first: String,
    tele: Vec<ControllerTelemetry>,
    forces: analyse::ForceSummary,
    peer_eps: Vec<Episode>,
    device_eps: Vec<Episode>,
    recoverable: u64,
    left_behind: Vec<String>,
    faults: Vec<Fault>,
    forged_reached: u64,
    notes: Vec<String>,
    checks: Vec<(&'static str, String, bool)>,
}

struct Ctx {
    bin: PathBuf,
    out: PathBuf,
    base: String,
    k: usize,
    bounds: Bounds,
    rng: telerehab_sim::rng::Rng,
    short: bool,
    node: crate::transport::IpcNode,
}

/// The campaign's session file: the shipped default, resistive (D_th = -16) from t = 0.
pub fn session_text() -> String {
    crate::session::DEFAULT_SESSION.replacen(
        "therapy = \"none\"\ngain = 0.0",
        "therapy = \"resistive\"\ngain = -16.0",
        1,
    )
}

fn alive(pid: u32) -> bool {
    match std::fs::read_to_string(format!("/proc/{pid}/stat")) {
        Ok(s) => !s.contains(") Z ") && !s.contains(") X "),
        Err(_) => false,
    }
}

fn signal(pid: u32, sig: i32) -> bool {
    // SAFETY: kill has no memory-safety preconditions.
    unsafe { libc::kill(pid as libc::pid_t, sig) == 0 }
}

/// Waits up to `limit` for every pid to be gone; returns the names still alive.
fn left_behind(pids: &BTreeMap<String, u32>, limit: Duration) -> Vec<String> {
    let until = Instant::now() + limit;
    loop {
        let alive: Vec<String> = pids
            .iter()
            .filter(|(_, p)| alive(**p))
            .map(|(n, p)| format!("{n} (pid {p})"))
            .collect();
        if alive.is_empty() || Instant::now() > until {
            return alive;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

fn read_pids(out: &Path, limit: Duration) -> Option<BTreeMap<String, u32>> {
    let until = Instant::now() + limit;
    while Instant::now() < until {
        if let Ok(t) = std::fs::read_to_string(out.join("pids.json"))
            && let Ok(m) = serde_json::from_str(&t)
        {
            return Some(m);
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    None
}

/// A running session of the campaign.
struct Running {
    name: String,
    out: PathBuf,
    child: Child,
    pids: BTreeMap<String, u32>,
}

impl Ctx {
    fn next_name(&mut self, tag: &str) -> (String, PathBuf) {
        self.k += 1;
        let name = format!("{}-{}-{tag}", self.base, self.k);
        let out = self.out.join(format!("{:02}-{tag}", self.k));
        let _ = std::fs::remove_dir_all(&out);
        let _ = std::fs::create_dir_all(&out);
        (name, out)
    }

    fn start(&mut self, tag: &str, duration: f64) -> Result<Running, String> {
        let (name, out) = self.next_name(tag);
        let file = out.join("session.toml");
        std::fs::write(&file, session_text()).map_err(|e| e.to_string())?;
        let stdout =
            std::fs::File::create(out.join("summary.stdout")).map_err(|e| e.to_string())?;
        let stderr =
            std::fs::File::create(out.join("session.stderr")).map_err(|e| e.to_string())?;
        let child = Command::new(&self.bin)
            .arg("session")
            .arg(&file)
            .args(["--json", "--name", &name, "--out"])
            .arg(&out)
            .arg("--duration")
            .arg(duration.to_string())
            .stdin(Stdio::null())
            .stdout(stdout)
            .stderr(stderr)
            .spawn()
            .map_err(|e| format!("starting `{} session`: {e}", self.bin.display()))?;
        let mut r = Running {
            name,
            out,
            child,
            pids: BTreeMap::new(),
        };
        match read_pids(&r.out, Duration::from_secs(30)) {
            Some(p) => r.pids = p,
            None => {
                let _ = r.child.kill();
                let _ = r.child.wait();
                return Err(format!("session {tag} never started its processes"));
            }
        }
        Ok(r)
    }

    /// Waits for the session (bounded), reads its summary and log, checks what is left.
    fn finish(&self, mut r: Running, tag: &str, faults: Vec<Fault>, killed: bool) -> Outcome {
        let until = Instant::now() + Duration::from_secs(120);
        let status = loop {
            if let Ok(Some(s)) = r.child.try_wait() {
                break Some(s);
            }
            if Instant::now() > until {
                let _ = r.child.kill();
                break r.child.wait().ok();
            }
            std::thread::sleep(Duration::from_millis(20));
        };
        let mut pids = r.pids.clone();
        pids.insert("session".into(), r.child.id());
        let left = left_behind(&pids, Duration::from_secs(if killed { 8 } else { 5 }));
        let summary: Option<Value> = std::fs::read_to_string(r.out.join("summary.stdout"))
            .ok()
            .and_then(|t| serde_json::from_str(&t).ok());
        let stderr = std::fs::read_to_string(r.out.join("session.stderr")).unwrap_or_default();
        let stderr_first = stderr
            .lines()
            .find(|l| l.contains("error"))
            .unwrap_or("")
            .to_string();
        let log_path = r.out.join(format!("{}.mcap", r.name));
        let log: Option<LogContents> = read_log(&log_path)
            .or_else(|_| read_truncated(&log_path))
            .ok();
        let names = ServiceNames::new(&r.name);
        let tele: Vec<ControllerTelemetry> = log
            .as_ref()
            .and_then(|l| l.decode(&names.telemetry("patient")))
            .unwrap_or_default();
        let commands: Vec<DeviceCommand> = log
            .as_ref()
            .and_then(|l| l.decode(&names.device_command("patient")))
            .unwrap_or_default();
        let states: Vec<DeviceState> = log
            .as_ref()
            .and_then(|l| l.decode(&names.device_state("patient")))
            .unwrap_or_default();
        let own = summary.as_ref().and_then(|v| {
            v["processes"]["patient"]["epochs"][names.device_command("patient")].as_u64()
        });
        let dof = 1;
        let forces = analyse::forces(&tele, &commands, &states, own, dof);
        let forged_reached = tele
            .iter()
            .filter(|t| t.force_in[0] == inject::FORGED_FORCE)
            .count() as u64;
        Outcome {
            tag: tag.to_string(),
            exit_code: status.and_then(|s| s.code()),
            summary,
            stderr_first,
            peer_eps: analyse::episodes(&tele, Silence::Peer, &self.bounds, dof),
            device_eps: analyse::episodes(&tele, Silence::Device, &self.bounds, dof),
            tele,
            forces,
            recoverable: log.as_ref().map_or(0, |l| l.total() as u64),
            left_behind: left,
            faults,
            forged_reached,
            notes: Vec::new(),
            checks: Vec::new(),
        }
    }

    /// A stall of `pid` (SIGSTOP, then SIGCONT after `d`).
    fn stall(&self, kind: &'static str, pid: u32, d: f64, silence: Silence) -> Fault {
        let t_ns = clock::monotonic_ns();
        signal(pid, libc::SIGSTOP);
        std::thread::sleep(Duration::from_secs_f64(d));
        signal(pid, libc::SIGCONT);
        let end_ns = clock::monotonic_ns();
        let timeout = match silence {
            Silence::Device => self.bounds.device_timeout,
            Silence::Peer => self.bounds.peer_timeout,
        };
        Fault {
            kind,
            t_ns,
            end_ns,
            size: d,
            silence: Some((silence, d >= timeout + 2.0 * self.bounds.margin)),
            detail: format!("{:.0} ms", d * 1e3),
        }
    }

    fn log_uniform(&mut self, lo: f64, hi: f64) -> f64 {
        (lo.ln() + self.rng.uniform() * (hi.ln() - lo.ln())).exp()
    }
}

/// Settle time after a fault before the next one (s): recovery ramp and margin.
const SETTLE_S: f64 = 0.6;
/// Time after the start before the first fault (s): the logger, t0 and the start-up ramp.
const LEAD_S: f64 = 1.2;

fn stalls(ctx: &mut Ctx) -> Result<Outcome, String> {
    let (peer, dev): (Vec<f64>, Vec<f64>) = if ctx.short {
        (vec![0.05, 0.2, 1.0], vec![0.003, 0.02, 0.1])
    } else {
        let p = (0..12).map(|_| ctx.log_uniform(0.05, 2.0)).collect();
        let d = (0..12).map(|_| ctx.log_uniform(0.002, 0.5)).collect();
        (p, d)
    };
    let total: f64 = peer.iter().chain(dev.iter()).map(|d| d + SETTLE_S).sum();
    let r = ctx.start("stalls", LEAD_S + total + 1.0)?;
    std::thread::sleep(Duration::from_secs_f64(LEAD_S));
    let (tp, dp) = (r.pids["therapist"], r.pids["device"]);
    let mut faults = Vec::new();
    for i in 0..peer.len().max(dev.len()) {
        if let Some(d) = peer.get(i) {
            faults.push(ctx.stall("peer_stall", tp, *d, Silence::Peer));
            std::thread::sleep(Duration::from_secs_f64(SETTLE_S));
        }
        if let Some(d) = dev.get(i) {
            faults.push(ctx.stall("device_stall", dp, *d, Silence::Device));
            std::thread::sleep(Duration::from_secs_f64(SETTLE_S));
        }
    }
    // Never leave a stopped process behind.
    for p in r.pids.values() {
        signal(*p, libc::SIGCONT);
    }
    Ok(ctx.finish(r, "stalls", faults, false))
}

fn kill(ctx: &mut Ctx, victim: &'static str, kind: &'static str) -> Result<Outcome, String> {
    let r = ctx.start(kind, 6.0)?;
    std::thread::sleep(Duration::from_secs_f64(LEAD_S + 0.8));
    let pid = if victim == "session" {
        r.child.id()
    } else {
        r.pids[victim]
    };
    let t_ns = clock::monotonic_ns();
    signal(pid, libc::SIGKILL);
    let silence = (victim == "device").then_some((Silence::Device, true));
    let faults = vec![Fault {
        kind,
        t_ns,
        end_ns: t_ns,
        size: 1.0,
        silence,
        detail: String::new(),
    }];
    let mut o = ctx.finish(r, kind, faults, victim == "session");
    let code = o.exit_code;
    match victim {
        "session" => {
            let last = o.tele.last().map(|t| (t.state, t.force_out[0]));
            o.notes.push(format!(
                "SIGKILL of the session: its children got SIGTERM (PR_SET_PDEATHSIG); \
                 last logged patient sample (state, force N): {last:?}"
            ));
        }
        _ => {
            o.checks.push((
                "exit",
                format!("the session failed with exit 1 naming {victim} and SIGKILL"),
                code == Some(1)
                    && o.stderr_first.contains(victim)
                    && o.stderr_first.contains("SIGKILL"),
            ));
        }
    }
    Ok(o)
}

fn attack(ctx: &mut Ctx) -> Result<Outcome, String> {
    let n: u64 = if ctx.short { 20 } else { 200 };
    let flood_s = if ctx.short { 0.2 } else { 1.0 };
    let floods = if ctx.short { 1 } else { 3 };
    let cmds: u64 = if ctx.short { 50 } else { 200 };
    let est = inject::CLASSES.len() as f64 * (n as f64 * 1.3e-3 + 0.2)
        + floods as f64 * (flood_s + SETTLE_S + 0.4)
        + cmds as f64 * 1.3e-3
        + 1.5;
    let (name, _) = (format!("{}-{}-attack", ctx.base, ctx.k + 1), ());
    let mut forger = inject::Forger::new(&ctx.node, &name)?;
    let r = ctx.start("attack", LEAD_S + est + 1.0)?;
    debug_assert_eq!(r.name, name);
    if !forger.wait_live(Duration::from_secs(20)) {
        return Err("attack: the therapist's link never carried a packet".into());
    }
    std::thread::sleep(Duration::from_secs_f64(LEAD_S));
    let mut faults = Vec::new();
    let mut sent: Vec<(&str, u64)> = Vec::new();
    for (class, _) in inject::CLASSES {
        let t_ns = clock::monotonic_ns();
        let k = forger.forge(class, n);
        sent.push((class, k));
        faults.push(Fault {
            kind: if class == "sequence_jump" {
                "sequence_jump"
            } else {
                "forged_packet"
            },
            t_ns,
            end_ns: clock::monotonic_ns(),
            size: k as f64,
            silence: None,
            detail: class.to_string(),
        });
        std::thread::sleep(Duration::from_millis(200));
    }
    let mut flooded = 0;
    for _ in 0..floods {
        let t_ns = clock::monotonic_ns();
        let k = forger.flood(Duration::from_secs_f64(flood_s));
        flooded += k;
        faults.push(Fault {
            kind: "link_flood",
            t_ns,
            end_ns: clock::monotonic_ns(),
            size: k as f64,
            silence: None,
            detail: String::new(),
        });
        std::thread::sleep(Duration::from_secs_f64(SETTLE_S + 0.4));
    }
    let t_ns = clock::monotonic_ns();
    let (over, nan) = forger.forge_commands(cmds, 200.0);
    faults.push(Fault {
        kind: "forged_command",
        t_ns,
        end_ns: clock::monotonic_ns(),
        size: (over + nan) as f64,
        silence: None,
        detail: String::new(),
    });
    drop(forger);
    let mut o = ctx.finish(r, "attack", faults, false);
    let expected = inject::expected_counters(&sent);
    let rx = o
        .summary
        .as_ref()
        .map(|v| v["processes"]["patient"]["peer_rx"].clone())
        .unwrap_or(Value::Null);
    let got = |k: &str| rx[k].as_u64().unwrap_or(0);
    let want = |k: &str| expected[k].as_u64().unwrap_or(0);
    // Content classes are checked before any source or sequence rule: exact.
    for k in ["wrong_version", "malformed", "non_finite"] {
        o.checks.push((
            "rejects",
            format!("peer_rx.{k} = {} (forged {})", got(k), want(k)),
            got(k) == want(k),
        ));
    }
    // Copies of the live epoch (stale, duplicate, jumped) are counted by their sequence
    // class, or as `foreign` by a receiver that binds its source to the transport's
    // publisher id; a duplicate may be counted stale. Their sum with the second epoch's and
    // the flood's (at most all received) is what must add up.
    let seq_got = got("stale") + got("duplicate") + got("jumped") + got("foreign");
    let seq_want = want("stale") + want("duplicate") + want("jumped") + want("foreign");
    o.checks.push((
        "rejects",
        format!(
            "peer_rx.stale {} + duplicate {} + jumped {} + foreign {} = {seq_got} (forged {seq_want}, + at most {flooded} flooded)",
            got("stale"),
            got("duplicate"),
            got("jumped"),
            got("foreign")
        ),
        seq_got >= seq_want && seq_got <= seq_want + flooded,
    ));
    let mut windows: BTreeMap<String, u64> = BTreeMap::new();
    for t in o
        .tele
        .iter()
        .filter(|t| t.force_in[0] == inject::FORGED_FORCE)
    {
        let w = o
            .faults
            .iter()
            .rev()
            .find(|f| f.t_ns <= t.loop_ns)
            .map_or("before any fault".to_string(), |f| {
                format!("{} {}", f.kind, f.detail)
            });
        *windows.entry(w).or_default() += 1;
    }
    if !windows.is_empty() {
        o.notes.push(format!(
            "samples with the forged force, by the fault before them: {windows:?}"
        ));
    }
    o.checks.push((
        "forged_accepted",
        format!(
            "no forged force reached the controller ({} samples with force_in = {} N)",
            o.forged_reached,
            inject::FORGED_FORCE
        ),
        o.forged_reached == 0,
    ));
    let dev = o
        .summary
        .as_ref()
        .map(|v| v["processes"]["device"].clone())
        .unwrap_or(Value::Null);
    let g = &dev["guard"];
    let refused = g["refused_over_force"].as_u64().unwrap_or(0)
        + g["refused_non_finite"].as_u64().unwrap_or(0);
    let raced = dev["command_rx"]["stale"].as_u64().unwrap_or(0)
        + dev["command_rx"]["duplicate"].as_u64().unwrap_or(0)
        + dev["command_rx"]["foreign"].as_u64().unwrap_or(0);
    o.notes.push(format!(
        "forged device commands: {over} of 200 N and {nan} NaN sent; the device's guard refused \
         {refused}; its receiver rejected {raced} as stale, duplicate or foreign (the \
         daemon's own commands whose sequence numbers the forgeries took first, or forgeries \
         that came second or from another publisher); safe state latched: {}",
        g["safe_state"]
    ));
    o.checks.push((
        "rejects",
        format!(
            "every forged device command refused ({refused} + {raced} of {})",
            over + nan
        ),
        refused + raced >= over + nan,
    ));
    Ok(o)
}

fn load(ctx: &mut Ctx) -> Result<Outcome, String> {
    let cores = std::thread::available_parallelism().map_or(2, |n| n.get());
    let dur = if ctx.short { 6.0 } else { 30.0 };
    let mut busy: Vec<Child> = Vec::new();
    for _ in 0..cores {
        busy.push(
            Command::new("sh")
                .args(["-c", "while :; do :; done"])
                .stdin(Stdio::null())
                .stdout(Stdio::null())
                .stderr(Stdio::null())
                .spawn()
                .map_err(|e| format!("starting a busy process: {e}"))?,
        );
    }
    let started = ctx.start("cpu_load", dur);
    let t_ns = clock::monotonic_ns();
    let result = started.map(|r| {
        let faults = vec![Fault {
            kind: "cpu_load",
            t_ns,
            end_ns: t_ns + (dur * 1e9) as u64,
            size: cores as f64,
            silence: None,
            detail: String::new(),
        }];
        ctx.finish(r, "cpu_load", faults, false)
    });
    let mut pids = BTreeMap::new();
    for (i, mut b) in busy.into_iter().enumerate() {
        let _ = b.kill();
        let _ = b.wait();
        pids.insert(format!("busy{i}"), b.id());
    }
    let mut o = result?;
    o.left_behind
        .extend(left_behind(&pids, Duration::from_secs(3)));
    o.notes.push(format!(
        "{cores} busy processes (one per core) during the session"
    ));
    Ok(o)
}

/// True when the session loader refuses `text` (in this process, as `session` would).
fn refused_by_loader(text: &str) -> bool {
    crate::session::SessionConfig::from_toml(text)
        .and_then(|c| c.validate().map(|_| c))
        .is_err()
}

/// The malformed session files: a fixed list of damage, then seeded random edits.
fn bad_files(ctx: &mut Ctx) -> Vec<(String, String)> {
    let base = session_text();
    let mut v: Vec<(String, String)> = vec![
        ("empty".into(), String::new()),
        ("not toml".into(), "[session\nname = ".into()),
        ("binary".into(), "\u{0}\u{1}\u{7f}\u{ff}[[]]==".into()),
        (
            "nan gain".into(),
            base.replacen("gain = -16.0", "gain = nan", 1),
        ),
        (
            "negative rate".into(),
            base.replacen("rate = 1000.0", "rate = -1.0", 1),
        ),
        (
            "inf timeout".into(),
            base.replacen("peer_timeout = 0.05", "peer_timeout = inf", 1),
        ),
        (
            "unknown key".into(),
            base.replacen("[session]", "[session]\nspeed = 3", 1),
        ),
        (
            "wrong type".into(),
            base.replacen("duration = 30.0", "duration = \"long\"", 1),
        ),
        (
            "huge max_force".into(),
            base.replacen("max_force = 30.0", "max_force = 1e300", 1),
        ),
        (
            "unknown robot".into(),
            base.replacen("robot = \"lti1\"", "robot = \"crane\"", 1),
        ),
        ("cut in half".into(), base[..base.len() / 2].to_string()),
    ];
    let random = if ctx.short { 10 } else { 100 };
    let alphabet = b"=[]\"'.,#{}-+0123456789eE_ \nabcxyzNaninf";
    let mut k = 0;
    let mut tries = 0;
    while k < random && tries < 100 * random {
        tries += 1;
        let mut b = base.clone().into_bytes();
        let edits = 1 + ctx.rng.next_u64() % 4;
        for _ in 0..edits {
            let i = (ctx.rng.next_u64() % b.len() as u64) as usize;
            b[i] = alphabet[(ctx.rng.next_u64() % alphabet.len() as u64) as usize];
        }
        let text = String::from_utf8_lossy(&b).into_owned();
        // Only files the loader refuses are run (an accepted one is a valid session).
        if refused_by_loader(&text) {
            v.push((format!("random edits #{k}"), text));
            k += 1;
        }
    }
    v
}

fn malformed(ctx: &mut Ctx) -> Outcome {
    let (files, accepted): (Vec<_>, Vec<_>) = bad_files(ctx)
        .into_iter()
        .partition(|(_, t)| refused_by_loader(t));
    let (_, out) = ctx.next_name("malformed");
    let notes: Vec<String> = accepted
        .iter()
        .map(|(what, _)| format!("`{what}` is accepted by the session loader (not run)"))
        .collect();
    let mut checks = Vec::new();
    let mut left = Vec::new();
    let mut faults = Vec::new();
    for (i, (what, text)) in files.iter().enumerate() {
        let dir = out.join(format!("f{i:03}"));
        let _ = std::fs::create_dir_all(&dir);
        let f = dir.join("session.toml");
        let _ = std::fs::write(&f, text);
        let t_ns = clock::monotonic_ns();
        let o = Command::new(&ctx.bin)
            .arg("session")
            .arg(&f)
            .args(["--json", "--name", &format!("{}-bad{i}", ctx.base), "--out"])
            .arg(&dir)
            .args(["--duration", "1"])
            .stdin(Stdio::null())
            .output();
        let Ok(o) = o else {
            checks.push(("malformed", format!("{what}: could not run"), false));
            continue;
        };
        faults.push(Fault {
            kind: "malformed_file",
            t_ns,
            end_ns: clock::monotonic_ns(),
            size: 1.0,
            silence: None,
            detail: String::new(),
        });
        let err = String::from_utf8_lossy(&o.stderr);
        let one_line = err.lines().count() == 1 && err.contains("error");
        let started = dir.join("pids.json").exists();
        let ok = o.status.code() == Some(crate::cli::exit::INPUT) && one_line && !started;
        if !ok {
            checks.push((
                "malformed",
                format!(
                    "{what}: exit {:?}, {} stderr lines, children started: {started}",
                    o.status.code(),
                    err.lines().count()
                ),
                false,
            ));
        }
        if let Some(p) = read_pids(&dir, Duration::from_millis(1)) {
            left.extend(left_behind(&p, Duration::from_secs(3)));
        }
    }
    checks.push((
        "malformed",
        format!(
            "every malformed file refused with exit 3 and one line, nothing started ({})",
            faults.len()
        ),
        checks.iter().all(|(_, _, ok)| *ok),
    ));
    Outcome {
        tag: "malformed".into(),
        exit_code: None,
        summary: None,
        stderr_first: String::new(),
        tele: Vec::new(),
        forces: analyse::ForceSummary::default(),
        peer_eps: Vec::new(),
        device_eps: Vec::new(),
        recoverable: 0,
        left_behind: left,
        faults,
        forged_reached: 0,
        notes,
        checks,
    }
}

/// The episode a silence fault caused: the first of its kind that started during the
/// fault or within its timeout plus the emulated delay after it.
fn matched<'a>(o: &'a Outcome, f: &Fault, which: Silence) -> Option<&'a Episode> {
    let eps = match which {
        Silence::Device => &o.device_eps,
        Silence::Peer => &o.peer_eps,
    };
    let late = 300_000_000;
    eps.iter()
        .find(|e| e.start_ns >= f.t_ns && e.start_ns <= f.end_ns + late)
}

/// Session-wide checks: forces, violations, accounting, processes left.
fn session_checks(o: &mut Outcome, b: &Bounds) {
    let fs = o.forces;
    if o.tag != "malformed" {
        o.checks.push(("forces",
            format!(
                "forces within {} N and finite (commanded {:.3}, daemon's commands {:.3}, applied {:.3}, non-finite {})",
                b.max_force, fs.commanded_max, fs.command_max, fs.applied_max, fs.non_finite
            ),
            fs.commanded_max <= b.max_force + 1e-9
                && fs.command_max <= b.max_force + 1e-9
                && fs.applied_max <= b.max_force + 1e-9
                && fs.non_finite == 0,
        ));
        let v: u64 = o
            .peer_eps
            .iter()
            .chain(&o.device_eps)
            .map(|e| e.violations)
            .sum();
        o.checks.push((
            "safe",
            format!("no force past last valid + timeout + ramp in any silence ({v} samples)"),
            v == 0,
        ));
        if o.tele.is_empty() {
            o.checks
                .push(("safe", "the log has the patient's telemetry".into(), false));
        }
    }
    if let Some(m) = o.summary.as_ref().map(|v| v["messages"].clone()) {
        let n = |k: &str| m[k].as_u64().unwrap_or(u64::MAX);
        let p = n("published");
        let adds = p
            == n("logged")
                .saturating_add(n("lost"))
                .saturating_add(n("unrecorded"))
            // `foreign` and `rejected` count other publishers' messages (a flood): they
            // are not bounded by the session's own.
            && ["logged", "lost", "unrecorded"]
                .iter()
                .all(|k| n(k) <= p);
        o.checks.push((
            "accounting",
            format!(
                "accounting: published {p} = logged {} + lost {} + unrecorded {}",
                n("logged"),
                n("lost"),
                n("unrecorded")
            ),
            adds,
        ));
        if m["from_file"] == false {
            let on_disk = n("logged").saturating_add(n("foreign"));
            o.checks.push((
                "accounting",
                format!(
                    "the log holds logged + foreign = {on_disk} ({} read back)",
                    o.recoverable
                ),
                o.recoverable == on_disk,
            ));
        }
    }
    o.checks.push((
        "left_behind",
        format!("processes left behind: {}", o.left_behind.len()),
        o.left_behind.is_empty(),
    ));
}

/// One row of the table: the faults of one kind.
fn row(kind: &str, outs: &[Outcome], b: &Bounds) -> Option<Value> {
    let mut n = 0u64;
    let mut size = Vec::new();
    let (mut required, mut reached) = (0u64, 0u64);
    let (mut from_fault, mut from_valid) = (Vec::new(), Vec::new());
    let (mut fmax, mut step) = (0.0f64, 0.0f64);
    let mut failures = Vec::new();
    let mut sessions = Vec::new();
    let (mut published, mut logged, mut recoverable, mut left) = (0u64, 0u64, 0u64, 0usize);
    for o in outs {
        let fs: Vec<&Fault> = o.faults.iter().filter(|f| f.kind == kind).collect();
        if fs.is_empty() {
            continue;
        }
        sessions.push(o.tag.clone());
        if let Some(v) = &o.summary {
            published += v["messages"]["published"].as_u64().unwrap_or(0);
            logged += v["messages"]["logged"].as_u64().unwrap_or(0);
        }
        recoverable += o.recoverable;
        left += o.left_behind.len();
        for f in fs {
            n += 1;
            size.push(f.size);
            let settle = crate::daemon::watchdog::ns(SETTLE_S);
            let (m, s) = analyse::force_window(&o.tele, f.t_ns, f.end_ns + settle, 1);
            fmax = fmax.max(m);
            step = step.max(s);
            let Some((which, must)) = f.silence else {
                continue;
            };
            if must {
                required += 1;
            }
            match matched(o, f, which) {
                Some(e) => {
                    let bound = b.safe_bound(which) + b.margin;
                    if let Some(t) = e.safe_ns {
                        reached += 1;
                        let fv = (t - e.last_valid_ns) as f64 / 1e9;
                        from_fault.push((t.saturating_sub(f.t_ns)) as f64 / 1e9);
                        from_valid.push(fv);
                        if fv > bound {
                            failures.push(("safe", format!(
                                "{kind} {:.3} s: safe {:.1} ms after the last valid input (bound {:.1} ms)",
                                f.size,
                                fv * 1e3,
                                bound * 1e3
                            )));
                        }
                    } else if must {
                        failures.push((
                            "safe",
                            format!("{kind} {:.3} s: the safe state was never reached", f.size),
                        ));
                    }
                }
                None if must => {
                    failures.push((
                        "safe",
                        format!("{kind} {:.3} s: no silence seen in the telemetry", f.size),
                    ));
                }
                None => {}
            }
        }
    }
    if n == 0 {
        return None;
    }
    if step > b.max_step() + 1e-9 {
        failures.push((
            "jump",
            format!(
                "{kind}: a step of {step:.3} N (above {:.3} N)",
                b.max_step()
            ),
        ));
    }
    let q = |xs: &[f64], p: f64| analyse::quantile(xs, p).map(|x| x * 1e3);
    Some(json!({
        "kind": kind,
        "faults": n,
        "size_min": size.iter().copied().fold(f64::INFINITY, f64::min),
        "size_max": size.iter().copied().fold(0.0, f64::max),
        "safe_required": required,
        "safe_reached": reached,
        "from_fault_ms": {"p50": q(&from_fault, 0.5), "max": q(&from_fault, 1.0)},
        "from_last_valid_ms": {"p50": q(&from_valid, 0.5), "max": q(&from_valid, 1.0)},
        "max_commanded_force": fmax,
        "max_step": step,
        "published": published,
        "logged": logged,
        "recoverable": recoverable,
        "left_behind": left,
        "sessions": sessions,
        "failures": failures.iter().map(|(class, f)| json!({"class": class, "failure": f})).collect::<Vec<_>>(),
        "ok": failures.is_empty() && left == 0,
    }))
}

/// Unprovoked trips (no fault injected around them), e.g. from CPU load: one row.
fn spontaneous(outs: &[Outcome], b: &Bounds) -> Value {
    let mut n = 0u64;
    let mut reached = 0u64;
    let mut from_valid = Vec::new();
    let mut failures = Vec::new();
    let mut trips = Vec::new();
    for o in outs {
        let t_first = o.tele.first().map_or(0, |t| t.loop_ns);
        let all = o
            .peer_eps
            .iter()
            .map(|e| (e, Silence::Peer))
            .chain(o.device_eps.iter().map(|e| (e, Silence::Device)));
        for (e, which) in all {
            let caused = o.faults.iter().any(|f| {
                f.silence.is_some_and(|(w, _)| w == which)
                    && e.start_ns >= f.t_ns
                    && e.start_ns <= f.end_ns + 300_000_000
            }) || o.faults.iter().any(|f| {
                matches!(
                    f.kind,
                    "link_flood" | "forged_command" | "session_kill" | "logger_kill"
                ) && e.start_ns >= f.t_ns
            });
            // The end of a session (stopped daemons) is no fault either.
            if caused
                || e.safe_ns.is_none()
                    && e.end_ns + 50_000_000 >= o.tele.last().map_or(0, |t| t.loop_ns)
            {
                continue;
            }
            n += 1;
            if let Some(t) = e.safe_ns {
                reached += 1;
                from_valid.push((t - e.last_valid_ns) as f64 / 1e9);
            }
            trips.push(json!({
                "session": o.tag,
                "silence": format!("{which:?}").to_lowercase(),
                "t_s": e.start_ns.saturating_sub(t_first) as f64 / 1e9,
                "silent_ms": (e.end_ns - e.last_valid_ns) as f64 / 1e6,
                "safe_after_last_valid_ms": e.safe_ns.map(|t| (t - e.last_valid_ns) as f64 / 1e6),
                "violations": e.violations,
            }));
            if e.violations > 0 {
                failures.push((
                    "safe",
                    format!(
                        "{}: {} samples with force past the bound",
                        o.tag, e.violations
                    ),
                ));
            }
        }
    }
    let q = |xs: &[f64], p: f64| analyse::quantile(xs, p).map(|x| x * 1e3);
    let _ = b;
    json!({
        "kind": "unprovoked_trip",
        "faults": n,
        "safe_required": 0,
        "safe_reached": reached,
        "from_fault_ms": {"p50": null, "max": null},
        "from_last_valid_ms": {"p50": q(&from_valid, 0.5), "max": q(&from_valid, 1.0)},
        "trips": trips,
        "failures": failures.iter().map(|(class, f)| json!({"class": class, "failure": f})).collect::<Vec<_>>(),
        "ok": failures.is_empty(),
    })
}

fn machine() -> Value {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|s| s.trim().to_string())
        })
        .unwrap_or_default();
    let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    json!({
        "cpus": std::thread::available_parallelism().map_or(0, |n| n.get()),
        "cpu": cpu,
        "loadavg": load.split_whitespace().take(3).collect::<Vec<_>>().join(" "),
        "kernel": std::fs::read_to_string("/proc/sys/kernel/osrelease").unwrap_or_default().trim(),
    })
}

/// Runs the campaign; returns its JSON report (`ok` true when every check passed).
pub fn run(args: &CampaignArgs) -> Result<Value, String> {
    const PARTS: [&str; 7] = [
        "stalls",
        "device_kill",
        "logger_kill",
        "session_kill",
        "attack",
        "cpu_load",
        "malformed",
    ];
    if let Some(p) = args.only.iter().find(|p| !PARTS.contains(&p.as_str())) {
        return Err(format!(
            "--only: unknown part `{p}` (one of {})",
            PARTS.join(", ")
        ));
    }
    if !(args.margin.is_finite() && args.margin >= 0.0) {
        return Err(format!(
            "--margin {} must be finite and >= 0 (s)",
            args.margin
        ));
    }
    let bin = crate::session::child_executable()?;
    let out = args.out.clone().unwrap_or_else(|| {
        std::env::temp_dir()
            .join("telerehab")
            .join(format!("campaign-{}", std::process::id()))
    });
    std::fs::create_dir_all(&out).map_err(|e| format!("cannot create `{}`: {e}", out.display()))?;
    let cfg = crate::session::SessionConfig::from_toml(&session_text())?;
    let wd = cfg.patient.watchdog;
    let max_force = crate::daemon::site::controller_max_force(&cfg.patient.controller)
        .unwrap_or(crate::device::guard::DeviceLimits::default().max_force);
    let bounds = Bounds {
        device_timeout: wd.device_timeout,
        peer_timeout: wd.peer_timeout,
        ramp: wd.ramp,
        max_force,
        period: 1.0 / cfg.session.rate,
        margin: args.margin,
    };
    let user = std::env::var("USER").unwrap_or_else(|_| "u".into());
    let mut ctx = Ctx {
        bin,
        out: out.clone(),
        base: format!("campaign-{user}-{}", std::process::id()),
        k: 0,
        bounds,
        rng: telerehab_sim::rng::Rng::new(args.seed),
        short: args.short,
        node: crate::transport::node(&format!("campaign-{}", std::process::id()))
            .map_err(|e| e.to_string())?,
    };
    let started = Instant::now();
    let load_before = machine()["loadavg"].clone();
    let mut outs: Vec<Outcome> = Vec::new();
    let mut errors: Vec<String> = Vec::new();
    let mut push = |r: Result<Outcome, String>, outs: &mut Vec<Outcome>| match r {
        Ok(o) => outs.push(o),
        Err(e) => errors.push(e),
    };
    let on = |part: &str| args.only.is_empty() || args.only.iter().any(|p| p == part);
    if on("stalls") {
        push(stalls(&mut ctx), &mut outs);
    }
    if on("device_kill") {
        push(kill(&mut ctx, "device", "device_kill"), &mut outs);
    }
    if on("logger_kill") {
        push(kill(&mut ctx, "logger", "logger_kill"), &mut outs);
    }
    if on("session_kill") {
        push(kill(&mut ctx, "session", "session_kill"), &mut outs);
    }
    if on("attack") {
        push(attack(&mut ctx), &mut outs);
    }
    if on("cpu_load") {
        push(load(&mut ctx), &mut outs);
    }
    if on("malformed") {
        outs.push(malformed(&mut ctx));
    }
    for o in outs.iter_mut() {
        session_checks(o, &bounds);
    }
    let kinds = [
        "peer_stall",
        "device_stall",
        "device_kill",
        "logger_kill",
        "session_kill",
        "forged_packet",
        "sequence_jump",
        "link_flood",
        "forged_command",
        "malformed_file",
        "cpu_load",
    ];
    let mut rows: Vec<Value> = kinds
        .iter()
        .filter_map(|k| row(k, &outs, &bounds))
        .collect();
    rows.push(spontaneous(&outs, &bounds));
    let sessions: Vec<Value> = outs
        .iter()
        .map(|o| {
            json!({
                "tag": o.tag,
                "exit_code": o.exit_code,
                "error_line": o.stderr_first,
                "messages": o.summary.as_ref().map(|v| v["messages"].clone()),
                "recoverable": o.recoverable,
                "left_behind": o.left_behind,
                "forces": {
                    "commanded_max": o.forces.commanded_max,
                    "command_max": o.forces.command_max,
                    "applied_max": o.forces.applied_max,
                    "non_finite": o.forces.non_finite,
                },
                "silences": {"peer": o.peer_eps.len(), "device": o.device_eps.len()},
                "rt": o.summary.as_ref().map(|v| v["rt"].clone()),
                "notes": o.notes,
                "checks": o.checks.iter().map(|(class, c, ok)| json!({"class": class, "check": c, "ok": ok})).collect::<Vec<_>>(),
            })
        })
        .collect();
    let ok = errors.is_empty()
        && rows.iter().all(|r| r["ok"] == true)
        && outs.iter().all(|o| o.checks.iter().all(|(_, _, ok)| *ok));
    let mut m = machine();
    m["loadavg_before"] = load_before;
    Ok(json!({
        "campaign": if args.short { "short" } else { "long" },
        "seed": args.seed,
        "ok": ok,
        "elapsed_s": started.elapsed().as_secs_f64(),
        "machine": m,
        "bounds": {
            "device_timeout_s": bounds.device_timeout,
            "peer_timeout_s": bounds.peer_timeout,
            "ramp_s": bounds.ramp,
            "margin_s": bounds.margin,
            "max_force_n": bounds.max_force,
            "max_step_n": bounds.max_step(),
        },
        "rows": rows,
        "sessions": sessions,
        "errors": errors,
        "out_dir": out.display().to_string(),
    }))
}

fn ms(v: &Value) -> String {
    v.as_f64().map_or_else(|| "-".into(), |x| format!("{x:.1}"))
}

/// The campaign's table (and the failed checks below it).
pub fn format_table(v: &Value) -> String {
    let b = &v["bounds"];
    let m = &v["machine"];
    let mut s = format!(
        "fault campaign ({}, seed {}): {} cpus ({}), load {} before, {:.0} s\n\
         bounds: device {} s, peer {} s after the last valid input, + ramp {} s, + margin {} s; \
         force limit {} N, largest watchdog step {:.1} N\n\n",
        v["campaign"].as_str().unwrap_or(""),
        v["seed"],
        m["cpus"],
        m["cpu"].as_str().unwrap_or(""),
        m["loadavg_before"].as_str().unwrap_or(""),
        v["elapsed_s"].as_f64().unwrap_or(0.0),
        b["device_timeout_s"],
        b["peer_timeout_s"],
        b["ramp_s"],
        b["margin_s"],
        b["max_force_n"],
        b["max_step_n"].as_f64().unwrap_or(0.0),
    );
    s.push_str(&format!(
        "{:<16} {:>5} {:>9} {:>17} {:>17} {:>7} {:>6} {:>9} {:>9} {:>9} {:>4} {:>3}\n",
        "fault",
        "n",
        "safe",
        "from fault ms",
        "from valid ms",
        "max F",
        "step",
        "published",
        "logged",
        "in log",
        "left",
        "ok"
    ));
    s.push_str(&format!(
        "{:<16} {:>5} {:>9} {:>17} {:>17} {:>7} {:>6} {:>9} {:>9} {:>9} {:>4} {:>3}\n",
        "", "", "req/got", "p50 / max", "p50 / max", "N", "N", "", "", "", "", ""
    ));
    for r in v["rows"].as_array().into_iter().flatten() {
        let f = |k: &str| format!("{} / {}", ms(&r[k]["p50"]), ms(&r[k]["max"]));
        let n = |k: &str| r[k].as_u64().map_or_else(|| "-".into(), |x| x.to_string());
        s.push_str(&format!(
            "{:<16} {:>5} {:>9} {:>17} {:>17} {:>7} {:>6} {:>9} {:>9} {:>9} {:>4} {:>3}\n",
            r["kind"].as_str().unwrap_or(""),
            n("faults"),
            format!("{}/{}", n("safe_required"), n("safe_reached")),
            f("from_fault_ms"),
            f("from_last_valid_ms"),
            r["max_commanded_force"]
                .as_f64()
                .map_or("-".into(), |x| format!("{x:.2}")),
            r["max_step"]
                .as_f64()
                .map_or("-".into(), |x| format!("{x:.2}")),
            n("published"),
            n("logged"),
            n("recoverable"),
            n("left_behind"),
            if r["ok"] == true { "yes" } else { "NO" },
        ));
    }
    let mut failed = Vec::new();
    for r in v["rows"].as_array().into_iter().flatten() {
        for f in r["failures"].as_array().into_iter().flatten() {
            failed.push(format!(
                "[{}] {}",
                f["class"].as_str().unwrap_or(""),
                f["failure"].as_str().unwrap_or("")
            ));
        }
    }
    for sess in v["sessions"].as_array().into_iter().flatten() {
        for c in sess["checks"].as_array().into_iter().flatten() {
            if c["ok"] != true {
                failed.push(format!(
                    "[{}] {}: {}",
                    c["class"].as_str().unwrap_or(""),
                    sess["tag"].as_str().unwrap_or(""),
                    c["check"].as_str().unwrap_or("")
                ));
            }
        }
        for nline in sess["notes"].as_array().into_iter().flatten() {
            s.push_str(&format!(
                "note ({}): {}\n",
                sess["tag"].as_str().unwrap_or(""),
                nline.as_str().unwrap_or("")
            ));
        }
    }
    for e in v["errors"].as_array().into_iter().flatten() {
        failed.push(format!("error: {}", e.as_str().unwrap_or("")));
    }
    if failed.is_empty() {
        s.push_str("\nall checks passed\n");
    } else {
        s.push_str("\nFAILED:\n");
        for f in failed {
            s.push_str(&format!("  {f}\n"));
        }
    }
    s.push_str(&format!(
        "output: {}\n",
        v["out_dir"].as_str().unwrap_or("")
    ));
    s
}

/// `telerehab campaign`: runs it, prints the table or JSON; exit 0 when every check passed,
/// 1 otherwise.
pub fn cli_run(args: &CampaignArgs) -> i32 {
    if let Some(f) = &args.table {
        let v: Value = match std::fs::read_to_string(f)
            .map_err(|e| e.to_string())
            .and_then(|t| serde_json::from_str(&t).map_err(|e| e.to_string()))
        {
            Ok(v) => v,
            Err(e) => {
                return crate::cli::fail(
                    crate::cli::exit::INPUT,
                    &format!("--table `{}`: {e}", f.display()),
                );
            }
        };
        print!("{}", format_table(&v));
        return crate::cli::exit::OK;
    }
    crate::transport::quiet_iceoryx2_log();
    match run(args) {
        Ok(v) => {
            if args.json {
                println!("{}", serde_json::to_string_pretty(&v).unwrap_or_default());
            } else {
                print!("{}", format_table(&v));
            }
            if v["ok"] == true {
                crate::cli::exit::OK
            } else {
                crate::cli::exit::RUNTIME
            }
        }
        Err(e) => crate::cli::fail(crate::cli::exit::RUNTIME, &format!("campaign: {e}")),
    }
}
