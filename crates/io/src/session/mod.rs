//! `telerehab session SESSION.toml` (or `--sim`): starts the simulated device, both site
//! daemons and the logger as child processes (the `device`, `daemon` and `log` subcommands
//! of its own executable, see [`child_executable`]), runs for the configured time with a progress
//! line, stops everything and prints a summary (`--json`: one object).
//!
//! Children never outlive the session: each is started with `PR_SET_PDEATHSIG` (SIGTERM
//! when the session dies, also by SIGKILL) and gets SIGTERM, then SIGKILL after a grace
//! period, when the session ends or is interrupted (SIGINT/SIGTERM). Stale shared memory
//! of crashed earlier runs is removed before the start.

pub mod config;

use std::collections::BTreeMap;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use clap::Args;
use serde_json::{Value, json};

use crate::daemon::DaemonStats;
use crate::daemon::config::Role;
use crate::device::DeviceStats;
use crate::logger::LogStats;
use crate::transport::{self, clock, shutdown};
pub use config::{DEFAULT_SESSION, SessionConfig, default_out_dir};

/// Run a simulated therapy session.
#[derive(Debug, Clone, Args)]
pub struct SessionArgs {
    /// Session file (TOML); omit with `--sim`.
    pub file: Option<PathBuf>,
    /// Use the shipped default session.
    #[arg(long)]
    pub sim: bool,
    /// Run time (s), in [0.001, 86400] (default: the file's `session.duration`; 30 s for
    /// --sim). Phases starting at or after it never run (a warning names them).
    #[arg(long, value_name = "SECONDS", allow_negative_numbers = true)]
    pub duration: Option<f64>,
    /// Output directory (default: the file's `out_dir`, else a new directory
    /// `$TMPDIR/telerehab/session-<name>-<pid>`, printed at the end).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Override the session name (services `telerehab/<name>/...`).
    #[arg(long)]
    pub name: Option<String>,
    /// Run without the MCAP logger.
    #[arg(long)]
    pub no_logger: bool,
    /// Ask for no real-time privileges. By default the device and both daemons lock their
    /// memory and ask for SCHED_FIFO (granted with `ulimit -r` / CAP_SYS_NICE; the summary's
    /// `rt` says what was granted). The trade-off of the watchdog's timeouts: the device
    /// timeout (`patient.watchdog.device_timeout`, 5 ms) bounds how long a stalled device
    /// can go unnoticed, but a loop delayed longer by a busy machine trips it too (therapy
    /// interrupted, safe); SCHED_FIFO removes most such delays, a longer timeout trades
    /// reaction time for fewer trips.
    #[arg(long)]
    pub no_rt: bool,
    /// Hold a CPU wake-up latency request (us, 0..=1000000) while the daemons run (PM QoS,
    /// /dev/cpu_dma_latency; root): idle CPUs wake within it; 0 makes them poll instead of
    /// halting, at full power, which on a virtual machine removes the cost of waking a
    /// halted vCPU from each hand-over between processes (`session.cpu_latency_us`).
    #[arg(long, value_name = "US", value_parser = crate::transport::cpu_latency::flag_parser())]
    pub cpu_latency_us: Option<u32>,
    /// Print the summary as one JSON object.
    #[arg(long)]
    pub json: bool,
    /// Print the shipped default session file and exit.
    #[arg(long)]
    pub print_default: bool,
    /// Serve the session live over the Foxglove WebSocket protocol on ADDR (default
    /// 127.0.0.1:8765; in Foxglove: Open connection > Foxglove WebSocket). Slow viewers
    /// lose samples (counted in the summary); the session never waits for them.
    #[arg(long, value_name = "ADDR", num_args = 0..=1,
          default_missing_value = crate::live::DEFAULT_ADDR)]
    pub live: Option<String>,
    /// The site link (default: the file's `session.link`, else `local`): `local` shares
    /// this machine's iceoryx2; `zenoh` runs each site in its own network namespace (veth
    /// pair, own iceoryx2 root) with a bridge per site over mutual TLS (the `telerehab-link`
    /// binary; loopback where namespaces cannot be made); `zenoh-loopback` the same on
    /// loopback without namespaces.
    #[arg(long, value_name = "MODE", value_parser = config::LINK_MODES)]
    pub link: Option<String>,
    /// Run only this site's part: its devices, its daemon and its own logger (a linked
    /// session: `telerehab-link session` starts one per site; on two hosts each runs its
    /// own beside its bridge, see the README's "Sites on different machines").
    #[arg(long, value_name = "SITE", value_parser = ["patient", "therapist"])]
    pub site: Option<String>,
    /// The shared start time on CLOCK_MONOTONIC (ns; set by `telerehab-link session`).
    #[arg(long, hide = true)]
    pub t0_ns: Option<u64>,
    /// Wait for the shared start time in this file (set by `telerehab-link session`, which
    /// writes it when both sites' parts are ready).
    #[arg(long, hide = true, conflicts_with = "t0_ns")]
    pub t0_file: Option<PathBuf>,
}

/// The executable a session starts its children with (as its `device`, `daemon` and `log`
/// subcommands): `$TELEREHABD` when set and not empty (an override, e.g. a deployed
/// `telerehabd`), else this process's own executable, so `telerehab` alone runs a session.
pub fn child_executable() -> Result<PathBuf, String> {
    if let Some(p) = std::env::var_os("TELEREHABD").filter(|p| !p.is_empty()) {
        return Ok(PathBuf::from(p));
    }
    std::env::current_exe()
        .map_err(|e| format!("cannot locate this executable to start the session's processes: {e}"))
}

/// Time a session keeps running after a child died, beyond the watchdog's bound (timeout +
/// ramp), before it stops the others (s).
pub const FAIL_MARGIN_S: f64 = 0.25;

/// A child process of the session.
struct Proc {
    name: String,
    child: Child,
    /// Exit code; for a death by signal `128 + signal`, as a shell reports it.
    exited: Option<i32>,
    /// The signal that ended it, if one did.
    signal: Option<i32>,
}

/// The process name of a simulated device: `device` for the patient's first (its stats
/// are `device.json`, as with one device), `device-<site>` for every other.
fn device_process(d: &crate::session::config::SessionDevice) -> String {
    if d.role == Role::Patient && d.site == "patient" {
        "device".into()
    } else {
        format!("device-{}", d.site)
    }
}

/// The name of signal `sig` (`SIGKILL`), or its number.
pub fn signal_name(sig: i32) -> String {
    match sig {
        libc::SIGHUP => "SIGHUP".into(),
        libc::SIGINT => "SIGINT".into(),
        libc::SIGQUIT => "SIGQUIT".into(),
        libc::SIGILL => "SIGILL".into(),
        libc::SIGABRT => "SIGABRT".into(),
        libc::SIGBUS => "SIGBUS".into(),
        libc::SIGFPE => "SIGFPE".into(),
        libc::SIGKILL => "SIGKILL".into(),
        libc::SIGSEGV => "SIGSEGV".into(),
        libc::SIGPIPE => "SIGPIPE".into(),
        libc::SIGTERM => "SIGTERM".into(),
        _ => format!("signal {sig}"),
    }
}

fn record_exit(p: &mut Proc, st: std::process::ExitStatus) {
    use std::os::unix::process::ExitStatusExt;
    p.signal = st.signal();
    p.exited = Some(st.code().unwrap_or_else(|| 128 + st.signal().unwrap_or(0)));
}

fn spawn(bin: &Path, name: &str, args: &[String], out_dir: &Path) -> Result<Proc, String> {
    let log =
        std::fs::File::create(out_dir.join(format!("{name}.log"))).map_err(|e| e.to_string())?;
    let log2 = log.try_clone().map_err(|e| e.to_string())?;
    let mut cmd = Command::new(bin);
    cmd.args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::from(log))
        .stderr(Stdio::from(log2));
    shutdown::tie_child_to_us(&mut cmd);
    let child = cmd.spawn().map_err(|e| format!("starting {name}: {e}"))?;
    Ok(Proc {
        name: name.to_string(),
        child,
        exited: None,
        signal: None,
    })
}

fn signal(p: &Proc, sig: i32) {
    if p.exited.is_none() {
        // SAFETY: kill on our own child's pid.
        unsafe {
            libc::kill(p.child.id() as i32, sig);
        }
    }
}

fn poll(p: &mut Proc) -> bool {
    if p.exited.is_some() {
        return true;
    }
    if let Ok(Some(st)) = p.child.try_wait() {
        record_exit(p, st);
        return true;
    }
    false
}

/// Polls `found` every 5 ms until it gives an answer (the value, or why the wait failed),
/// for at most `limit_s` seconds; fails if the logger (`logger`, when there is one; its
/// output in `log`) exits meanwhile, on an interrupt, or at the limit. `what` names the wait
/// in the errors.
fn wait_beside_logger<T>(
    mut logger: Option<&mut Proc>,
    log: &Path,
    limit_s: u64,
    what: &str,
    mut found: impl FnMut() -> Option<Result<T, String>>,
) -> Result<T, String> {
    let until = Instant::now() + Duration::from_secs(limit_s);
    loop {
        if let Some(answer) = found() {
            return answer;
        }
        if logger.as_deref_mut().is_some_and(poll) {
            return Err(format!(
                "the logger exited while waiting for {what} (see {})",
                log.display()
            ));
        }
        if shutdown::requested() {
            return Err(format!("interrupted while waiting for {what}"));
        }
        if Instant::now() > until {
            return Err(format!("no sign of {what} within {limit_s} s"));
        }
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// Sends SIGTERM, waits up to `grace`, then SIGKILL and reaps.
fn stop(procs: &mut [&mut Proc], grace: Duration) {
    for p in procs.iter() {
        signal(p, libc::SIGTERM);
    }
    let until = Instant::now() + grace;
    while Instant::now() < until {
        if procs.iter_mut().all(|p| poll(p)) {
            return;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    for p in procs.iter_mut() {
        if !poll(p) {
            signal(p, libc::SIGKILL);
            match p.child.wait() {
                Ok(st) => record_exit(p, st),
                Err(_) => {
                    p.exited = Some(128 + libc::SIGKILL);
                    p.signal = Some(libc::SIGKILL);
                }
            }
        }
    }
}

fn read_json<T: serde::de::DeserializeOwned>(path: &Path) -> Option<T> {
    std::fs::read_to_string(path)
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok())
}

/// Runs a session and returns its summary (the `--json` object).
pub fn run(cfg: &SessionConfig, json_progress: bool) -> Result<Value, String> {
    run_with_live(cfg, json_progress, None)
}

/// [`run`], with the live view ([`crate::live`]) on `live` when given; the summary's
/// `live` object has its stats (`null` without).
pub fn run_with_live(
    cfg: &SessionConfig,
    json_progress: bool,
    live: Option<std::net::SocketAddr>,
) -> Result<Value, String> {
    cfg.validate()?;
    let bin = child_executable()?;
    let out = cfg.out_dir();
    std::fs::create_dir_all(&out).map_err(|e| {
        format!(
            "cannot create the output directory `{}`: {e}",
            out.display()
        )
    })?;
    let name = cfg.session.name.clone();
    // One session per name on this machine: a second one is refused before it starts
    // anything, with the holder's pid (its children claim their own parts).
    let _claim = transport::claim::claim(&name, "session").map_err(|e| e.to_string())?;
    let cleaned = transport::cleanup_stale_resources();

    // The live view subscribes before any publisher starts.
    let live = match live {
        Some(addr) => Some(start_live(
            &name,
            cfg.devices().into_iter().map(|d| d.site).collect(),
            addr,
        )?),
        None => None,
    };
    let mut procs: Vec<Proc> = Vec::new();
    let result = run_inner(cfg, &bin, &out, &name, &mut procs, json_progress, live);
    // Whatever happened, no child outlives us.
    let mut refs: Vec<&mut Proc> = procs.iter_mut().collect();
    stop(&mut refs, Duration::from_secs(3));
    let mut summary = result?;
    summary["stale_nodes_cleaned"] = json!(cleaned);
    Ok(summary)
}

/// Starts the live view of session `name` on `addr` and says where it is.
fn start_live(
    name: &str,
    device_sites: Vec<String>,
    addr: std::net::SocketAddr,
) -> Result<crate::live::LiveServer, String> {
    let opts = crate::live::LiveOptions {
        session: name.to_string(),
        device_sites,
        addr,
    };
    let server = crate::live::LiveServer::start(&opts).map_err(|e| format!("--live: {e}"))?;
    eprintln!(
        "session {name}: live view on {} (Foxglove: Open connection > Foxglove WebSocket)",
        server.url()
    );
    Ok(server)
}

fn run_inner(
    cfg: &SessionConfig,
    bin: &Path,
    out: &Path,
    name: &str,
    procs: &mut Vec<Proc>,
    quiet: bool,
    live: Option<crate::live::LiveServer>,
) -> Result<Value, String> {
    let s = |p: &Path| p.display().to_string();
    let log_path = out.join(format!("{name}.mcap"));
    let ready = out.join("logger.ready");
    let _ = std::fs::remove_file(&ready);
    let _ = std::fs::remove_file(out.join("part.ready"));
    // A site's part of a linked session runs only that site's devices and daemon.
    let devices: Vec<_> = cfg
        .devices()
        .into_iter()
        .filter(|d| cfg.part.only.is_none_or(|r| r == d.role))
        .collect();
    let roles: Vec<Role> = [Role::Patient, Role::Therapist]
        .into_iter()
        .filter(|r| cfg.part.only.is_none_or(|o| o == *r))
        .collect();
    for f in ["logger.json", "patient.json", "therapist.json"]
        .into_iter()
        .map(String::from)
        .chain(
            devices
                .iter()
                .map(|d| format!("{}.json", device_process(d))),
        )
    {
        let _ = std::fs::remove_file(out.join(f));
    }
    if cfg.session.logger {
        let mut args: Vec<String> = vec![
            "log".into(),
            "--session".into(),
            name.into(),
            "--out".into(),
            s(&log_path),
            "--stats".into(),
            s(&out.join("logger.json")),
            "--ready-file".into(),
            s(&ready),
        ];
        for d in &devices {
            args.push("--device-site".into());
            args.push(d.site.clone());
        }
        procs.push(spawn(bin, "logger", &args, out)?);
        let log = out.join("logger.log");
        wait_beside_logger(
            procs.first_mut(),
            &log,
            20,
            "the logger's readiness",
            || ready.exists().then_some(Ok(())),
        )?;
    }
    let t0 = match (&cfg.part.t0_file, cfg.part.t0_ns) {
        (Some(f), _) => {
            let r = out.join("part.ready");
            std::fs::write(&r, b"ready\n").map_err(|e| format!("writing {}: {e}", s(&r)))?;
            let log = out.join("logger.log");
            wait_beside_logger(
                procs.first_mut(),
                &log,
                config::T0_FILE_WAIT_S,
                "the start time",
                || {
                    std::fs::read_to_string(f).ok().map(|text| {
                        text.trim().parse::<u64>().map_err(|e| {
                            format!("--t0-file {}: not a start time in ns ({e})", f.display())
                        })
                    })
                },
            )?
        }
        (None, Some(t)) => t,
        (None, None) => clock::monotonic_ns() + 200_000_000,
    };
    for role in [Role::Patient, Role::Therapist] {
        let mut d = cfg.daemon(role, t0);
        d.stats_path = Some(s(&out.join(format!("{}.json", role.site()))));
        let text = toml::to_string(&d).map_err(|e| e.to_string())?;
        std::fs::write(out.join(format!("{}.toml", role.site())), text)
            .map_err(|e| e.to_string())?;
    }
    for d in &devices {
        let pname = device_process(d);
        let site = if d.role == Role::Patient {
            &cfg.patient
        } else {
            &cfg.therapist
        };
        // The device's own force limit: its site controller's (defence in depth).
        let limit = match &site.law {
            Some(l) => l.max_command(),
            None if d.role == Role::Patient => {
                crate::daemon::site::controller_max_force(&cfg.patient.controller)
            }
            None => None,
        };
        let mut device_args: Vec<String> = vec![
            "device".into(),
            "--sim".into(),
            d.robot.clone(),
            "--session".into(),
            name.into(),
            "--site".into(),
            d.site.clone(),
            "--rate".into(),
            cfg.session.rate.to_string(),
            "--stats".into(),
            s(&out.join(format!("{pname}.json"))),
            "--max-force".into(),
            limit
                .unwrap_or(crate::device::guard::DeviceLimits::default().max_force)
                .to_string(),
        ];
        // Real-time privileges as the daemons get them.
        if !cfg.session.rt {
            device_args.push("--no-rt".into());
        }
        // On the loops' CPU, beside its daemon (`session.pin_loops`).
        if let Some(c) = cfg.loops_cpu() {
            device_args.extend(["--cpu".into(), c.to_string()]);
        }
        if let Some(t) = d.guide_start {
            device_args.extend(["--guide-start".into(), t.to_string()]);
        }
        for f in &d.inject_non_finite {
            device_args.extend(["--inject-non-finite".into(), f.to_arg()]);
        }
        procs.push(spawn(bin, &pname, &device_args, out)?);
    }
    for role in roles {
        let pname = if role == Role::Patient {
            "patient"
        } else {
            "therapist"
        };
        procs.push(spawn(
            bin,
            pname,
            &[
                "daemon".into(),
                "--config".into(),
                s(&out.join(format!("{}.toml", role.site()))),
            ],
            out,
        )?);
    }
    let pids: BTreeMap<&str, u32> = procs
        .iter()
        .map(|p| (p.name.as_str(), p.child.id()))
        .collect();
    std::fs::write(
        out.join("pids.json"),
        serde_json::to_string(&pids).unwrap_or_default(),
    )
    .map_err(|e| e.to_string())?;

    // Run until t0 + duration, with a progress line.
    let end = t0 + (cfg.session.duration * 1e9) as u64;
    let tty = std::io::stderr().is_terminal();
    let mut next_progress = clock::monotonic_ns();
    let mut early: Vec<String> = Vec::new();
    let mut failure: Option<Value> = None;
    let mut fail_stop: Option<u64> = None;
    let wd = &cfg.patient.watchdog;
    let grace_ns = crate::daemon::watchdog::ns(
        wd.device_timeout.max(wd.peer_timeout) + wd.ramp + FAIL_MARGIN_S,
    );
    loop {
        let now = clock::monotonic_ns();
        if now >= end || shutdown::requested() {
            break;
        }
        // A child that dies fails the session: the others are stopped at once (the
        // daemons command zero force with the safe damping as they stop).
        for p in procs.iter_mut() {
            if p.exited.is_none() && poll(p) {
                let code = p.exited.unwrap_or(-1);
                let t = (now as f64 - t0 as f64) / 1e9;
                let how = match p.signal {
                    Some(sig) => format!("was killed by {} ({sig})", signal_name(sig)),
                    None => format!("exited early with {code}"),
                };
                early.push(format!("{} {how}", p.name));
                if failure.is_none() {
                    failure = Some(json!({
                        "process": p.name,
                        "exit_code": code,
                        "signal": p.signal,
                        "signal_name": p.signal.map(signal_name),
                        "t": t,
                        "message": format!(
                            "{} {how} at t = {t:.3} s: session stopped (see {})",
                            p.name,
                            s(&out.join(format!("{}.log", p.name)))
                        ),
                    }));
                }
            }
        }
        // ... after the safe state: the watchdog's bound and a margin, so that the daemons
        // reach it and the log records it.
        if failure.is_some() {
            let stop_at = *fail_stop.get_or_insert(now + grace_ns);
            if now >= stop_at {
                break;
            }
        }
        if now >= next_progress && !quiet {
            let t = (now as f64 - t0 as f64) / 1e9;
            let running = procs.iter().filter(|p| p.exited.is_none()).count();
            let line = format!(
                "session {name}: {:>6.1} / {:.1} s, {running} processes",
                t.max(0.0),
                cfg.session.duration
            );
            if tty {
                eprint!("\r{line}");
            } else {
                eprintln!("{line}");
            }
            next_progress = now + if tty { 200_000_000 } else { 1_000_000_000 };
        }
        clock::sleep_until((now + 20_000_000).min(end), shutdown::requested);
    }
    if tty && !quiet {
        eprintln!();
    }
    let interrupted = shutdown::requested();

    // Stop the publishers first (they linger so the logger drains), then the logger.
    {
        let mut pubs: Vec<&mut Proc> = procs.iter_mut().filter(|p| p.name != "logger").collect();
        stop(&mut pubs, Duration::from_secs(3));
    }
    {
        let mut lg: Vec<&mut Proc> = procs.iter_mut().filter(|p| p.name == "logger").collect();
        stop(&mut lg, Duration::from_secs(10));
    }
    let live = live.map(crate::live::LiveServer::stop);

    let patient: Option<DaemonStats> = read_json(&out.join("patient.json"));
    let therapist: Option<DaemonStats> = read_json(&out.join("therapist.json"));
    let device_stats: BTreeMap<String, Option<DeviceStats>> = devices
        .iter()
        .map(|d| {
            let p = device_process(d);
            let st = read_json(&out.join(format!("{p}.json")));
            (p, st)
        })
        .collect();
    let device: Option<DeviceStats> = device_stats.get("device").cloned().flatten();
    let all_devices: Vec<&DeviceStats> = device_stats.values().flatten().collect();
    let logger: Option<LogStats> = read_json(&out.join("logger.json"));
    let daemons: Vec<&DaemonStats> = patient.iter().chain(therapist.iter()).collect();
    let fmax = |f: &dyn Fn(&DaemonStats) -> f64| daemons.iter().map(|d| f(d)).fold(0.0, f64::max);
    let acct = account(
        cfg.session.logger,
        &log_path,
        &daemons,
        &all_devices,
        devices.len(),
        logger.as_ref(),
    );
    // An overrun is an iteration late by more than half a period, or a deadline skipped
    // altogether after a longer stall.
    let iterations: u64 = daemons.iter().map(|d| d.timing.iterations).sum();
    let skipped: u64 = daemons.iter().map(|d| d.skipped_deadlines).sum();
    let overruns: u64 = daemons.iter().map(|d| d.timing.overruns).sum::<u64>() + skipped;
    let deadlines = iterations + skipped;
    let exits: BTreeMap<&str, Option<i32>> =
        procs.iter().map(|p| (p.name.as_str(), p.exited)).collect();
    let signals: BTreeMap<&str, Option<i32>> =
        procs.iter().map(|p| (p.name.as_str(), p.signal)).collect();
    let events = notable_events(&[
        ("patient", patient.as_ref()),
        ("therapist", therapist.as_ref()),
    ]);
    let summary = json!({
        "session": name,
        "duration_s": cfg.session.duration,
        "interrupted": interrupted,
        "jitter_us": {
            "p50": fmax(&|d| d.timing.p50),
            "p99": fmax(&|d| d.timing.p99),
            "max": fmax(&|d| d.timing.max),
        },
        "overruns": overruns,
        "skipped_deadlines": skipped,
        "overrun_fraction": if deadlines > 0 { overruns as f64 / deadlines as f64 } else { 0.0 },
        "loop_iterations": iterations,
        // issue 17: the device-measured state -> command round trip (us).
        "loop": {
            "device_rtt_p50_us": device.as_ref().map(|d| d.round_trip_p50_us),
            "device_rtt_p99_us": device.as_ref().map(|d| d.round_trip_p99_us),
        },
        "watchdog_events": daemons.iter().map(|d| d.watchdog_events).sum::<u64>(),
        "events": events,
        "cut_phases": cfg.cut_phases().iter().map(|(n, t)| json!({"phase": n, "start": t})).collect::<Vec<_>>(),
        "out_dir": s(out),
        "messages": acct,
        "log_path": if cfg.session.logger { Value::from(s(&log_path)) } else { Value::Null },
        "frr": patient.as_ref().map(|p| serde_json::to_value(&p.frr).unwrap_or_default()).unwrap_or_default(),
        "processes": {
            "patient": patient,
            "therapist": therapist,
            "device": device,
            "logger": logger,
        },
        "devices": device_stats,
        "rt": {
            "device": device.as_ref().map(|d| d.rt.clone()),
            "patient": patient.as_ref().map(|d| d.rt.clone()),
            "therapist": therapist.as_ref().map(|d| d.rt.clone()),
        },
        "exit_codes": exits,
        "signals": signals,
        "early_exits": early,
        "live": live,
        "failed": failure,
    });
    std::fs::write(
        out.join("summary.json"),
        serde_json::to_string_pretty(&summary).unwrap_or_default(),
    )
    .map_err(|e| e.to_string())?;
    Ok(summary)
}

/// The message accounting of a session (the summary's `messages`), in counts of messages:
///
/// - `published`: sent by the session's own publishers (device, both daemons);
/// - `logged`: of those, in the log (from the logger's stats, or read back from the file
///   when the logger died before writing them: `from_file` is then true);
/// - `lost`: of those, missing from the log between logged ones (sequence gaps of the
///   session's own publishers: dropped on the way);
/// - `unrecorded`: of those, never reached the log otherwise (published while no logger
///   ran, e.g. after it died), so that `published = logged + lost + unrecorded`;
/// - `foreign`: messages in the log that are not the session's own (other publishers,
///   forged sequence numbers), not part of the sum above;
/// - `rejected`: messages the receivers (daemons, device) refused, any source;
/// - `gaps`: the old name of `lost`; `published_complete`: every publisher's stats were
///   read (else `published` counts only those that reported).
pub fn account(
    logger_on: bool,
    log_path: &Path,
    daemons: &[&DaemonStats],
    devices: &[&DeviceStats],
    expected_devices: usize,
    logger: Option<&LogStats>,
) -> Value {
    let mut own: BTreeMap<&str, u64> = BTreeMap::new();
    let mut published: u64 = 0;
    let mut rejected: u64 = 0;
    for d in daemons {
        published += d.published.values().sum::<u64>();
        own.extend(d.epochs.iter().map(|(k, v)| (k.as_str(), *v)));
        rejected += d.device_rx.rejected() + d.peer_rx.rejected();
    }
    for d in devices {
        published += d.published.values().sum::<u64>();
        own.extend(d.epochs.iter().map(|(k, v)| (k.as_str(), *v)));
        rejected += d.command_rx.rejected();
    }
    let published_complete = daemons.len() == 2 && devices.len() == expected_devices;
    let mut from_file = false;
    let reports = match logger {
        Some(l) => Some(l.channels.clone()),
        None if logger_on && log_path.exists() => {
            from_file = true;
            crate::logger::read::read_log(log_path)
                .or_else(|_| crate::logger::read::read_truncated(log_path))
                .ok()
                .map(|l| crate::logger::reports_from_log(&l))
        }
        None => None,
    };
    let (mut logged, mut lost, mut foreign, mut total) = (0u64, 0u64, 0u64, 0u64);
    for (topic, r) in reports.iter().flatten() {
        total += r.logged;
        foreign += r.untracked;
        for (epoch, src) in &r.by_epoch {
            if own.get(topic.as_str()) == Some(epoch) {
                // Forged copies of our epoch (out of order, jumped) are not ours.
                logged += src.logged - src.out_of_order - src.jumped;
                foreign += src.out_of_order + src.jumped;
                lost += src.gaps;
            } else {
                foreign += src.logged;
            }
        }
    }
    let unrecorded = published.saturating_sub(logged + lost);
    json!({
        "published": published,
        "logged": logged,
        "lost": lost,
        "unrecorded": unrecorded,
        "foreign": foreign,
        "rejected": rejected,
        "logged_total": total,
        "gaps": lost,
        "from_file": from_file,
        "published_complete": published_complete,
    })
}

/// The events of both daemons worth a reader's attention ([`EventRecord::notable`]: trips,
/// the force reaching zero, recoveries, refused modes), by time: `{site, t, event, reason,
/// watchdog, device_silence, peer_silence}` (s).
///
/// [`EventRecord::notable`]: crate::daemon::EventRecord::notable
pub fn notable_events(sites: &[(&str, Option<&DaemonStats>)]) -> Vec<Value> {
    let mut all: Vec<(&str, &crate::daemon::EventRecord)> = sites
        .iter()
        .filter_map(|(site, d)| d.map(|d| (*site, d)))
        .flat_map(|(site, d)| {
            d.events
                .iter()
                .filter(|e| e.notable())
                .map(move |e| (site, e))
        })
        .collect();
    all.sort_by(|a, b| a.1.t.total_cmp(&b.1.t));
    all.into_iter()
        .map(|(site, e)| {
            json!({
                "site": site,
                "t": e.t,
                "event": e.name,
                "reason": e.reason,
                "watchdog": e.watchdog,
                "device_silence": e.device_silence,
                "peer_silence": e.peer_silence,
            })
        })
        .collect()
}

/// Events listed in the text summary (all are in `summary.json` and `--json`).
const EVENTS_SHOWN: usize = 20;

/// A number of the summary with `digits` decimals, `-` for `null` (never ran, 0/0).
fn num(v: &Value, digits: usize) -> String {
    v.as_f64()
        .map_or_else(|| "-".to_string(), |x| format!("{x:.digits$}"))
}

/// The human-readable summary.
pub fn format_summary(v: &Value) -> String {
    let mut s = String::new();
    let g = |p: &str| v.pointer(p).cloned().unwrap_or(Value::Null);
    s.push_str(&format!(
        "session {}: {} s\n",
        g("/session").as_str().unwrap_or("?"),
        g("/duration_s")
    ));
    s.push_str(&format!(
        "  loop jitter p50 {} us, p99 {} us, max {} us; overruns {} ({} skipped) of {} iterations\n",
        g("/jitter_us/p50"),
        g("/jitter_us/p99"),
        g("/jitter_us/max"),
        g("/overruns"),
        g("/skipped_deadlines"),
        g("/loop_iterations")
    ));
    let events = v.get("events").and_then(Value::as_array);
    if let Some(rt) = v.get("rt").and_then(Value::as_object) {
        let part = |k: &str| {
            rt.get(k).filter(|r| !r.is_null()).map_or_else(
                || format!("{k} -"),
                |r| {
                    let latency = match r["cpu_latency"].as_str() {
                        None | Some("") | Some("not asked") => String::new(),
                        Some(l) => format!(", CPU latency {l}"),
                    };
                    format!(
                        "{k} {}, mlock {}{latency}",
                        r["scheduler"].as_str().unwrap_or("?"),
                        r["mlock"].as_str().unwrap_or("?")
                    )
                },
            )
        };
        s.push_str(&format!(
            "  real time: {}; {}; {}\n",
            part("device"),
            part("patient"),
            part("therapist")
        ));
    }
    s.push_str(&format!(
        "  watchdog trips {}, events {}\n",
        g("/watchdog_events"),
        events.map_or(0, Vec::len)
    ));
    for e in events.into_iter().flatten().take(EVENTS_SHOWN) {
        s.push_str(&format!(
            "    t = {} s  {:<9}  {:<12}  {}\n",
            num(&e["t"], 3),
            e["site"].as_str().unwrap_or("?"),
            e["event"].as_str().unwrap_or("?"),
            e["reason"].as_str().unwrap_or("")
        ));
    }
    if let Some(n) = events.map(Vec::len).filter(|n| *n > EVENTS_SHOWN) {
        s.push_str(&format!(
            "    ... {} more in summary.json\n",
            n - EVENTS_SHOWN
        ));
    }
    s.push_str(&format!(
        "  messages published {}, logged {}, lost {}, unrecorded {}; foreign {}, rejected {}\n",
        g("/messages/published"),
        g("/messages/logged"),
        g("/messages/lost"),
        g("/messages/unrecorded"),
        g("/messages/foreign"),
        g("/messages/rejected")
    ));
    if let Some(frr) = v.get("frr").and_then(Value::as_array) {
        for p in frr {
            s.push_str(&format!(
                "  phase {:<10} FRR {} (mean |f_th_hat| {} N, mean |f_th_mod| {} N, {} samples)\n",
                p["phase"].as_str().unwrap_or("?"),
                num(&p["frr"], 3),
                num(&p["mean_f_received"], 3),
                num(&p["mean_f_commanded"], 3),
                p["samples"]
            ));
        }
    }
    if let Some(l) = v
        .get("live")
        .and_then(|l| serde_json::from_value::<crate::live::LiveStats>(l.clone()).ok())
    {
        s.push_str(&format!("  {}\n", crate::live::summary_line(&l)));
    }
    match g("/log_path").as_str() {
        Some(l) => s.push_str(&format!("  log {l}\n")),
        None => s.push_str("  log none (--no-logger)\n"),
    }
    if let Some(o) = g("/out_dir").as_str() {
        s.push_str(&format!("  output {o}\n"));
    }
    s
}

/// Reads the session file (or the shipped one for `--sim`) and applies the flags; an
/// error is `(exit code, one-line message)`, naming the flag or the file key as written.
pub fn load(args: &SessionArgs) -> Result<SessionConfig, (i32, String)> {
    use crate::cli::exit;
    let mut cfg = match (&args.file, args.sim) {
        (Some(f), _) => {
            let text = std::fs::read_to_string(f)
                .map_err(|e| (exit::INPUT, format!("cannot read `{}`: {e}", f.display())))?;
            let base = f.parent().unwrap_or(std::path::Path::new("."));
            SessionConfig::from_toml_in(&text, base)
                .map_err(|e| (exit::INPUT, format!("{}: {e}", f.display())))?
        }
        (None, true) => SessionConfig::default_sim(),
        (None, false) => {
            return Err((
                exit::USAGE,
                "give a SESSION.toml or --sim (see --help)".to_string(),
            ));
        }
    };
    let usage = |e: String| (exit::USAGE, e);
    if let Some(d) = args.duration {
        if !(d.is_finite() && (1e-3..=86_400.0).contains(&d)) {
            return Err(usage(format!(
                "--duration: {d} s is outside [0.001, 86400] s"
            )));
        }
        cfg.session.duration = d;
    }
    if let Some(o) = &args.out {
        cfg.session.out_dir = Some(o.clone());
    }
    if let Some(n) = &args.name {
        crate::daemon::config::check_name("--name", n).map_err(usage)?;
        cfg.session.name = n.clone();
    } else if args.file.is_none() {
        // `--sim` without `--name`: a name of this user and run, so that two runs (or two
        // users) on one machine never share services.
        cfg.session.name = default_sim_name();
    }
    if args.no_logger {
        cfg.session.logger = false;
    }
    if args.no_rt {
        cfg.session.rt = false;
    }
    if let Some(us) = args.cpu_latency_us {
        cfg.session.cpu_latency_us = Some(us);
    }
    if let Some(l) = &args.link {
        cfg.session.link = Some(l.clone());
    }
    cfg.part.only = match args.site.as_deref() {
        Some("patient") => Some(Role::Patient),
        Some("therapist") => Some(Role::Therapist),
        Some(other) => return Err(usage(format!("--site `{other}`"))),
        None => None,
    };
    cfg.part.t0_ns = args.t0_ns;
    cfg.part.t0_file = args.t0_file.clone();
    // Anything else the flags broke (they are checked above; this is a backstop).
    cfg.validate().map_err(usage)?;
    Ok(cfg)
}

/// The session name of `--sim` without `--name`: `sim-<user>-<pid>` (the user from `$USER`,
/// else the uid; characters outside `[A-Za-z0-9_-]` dropped).
pub fn default_sim_name() -> String {
    let user = std::env::var("USER")
        .ok()
        .map(|u| {
            u.chars()
                .filter(|c| c.is_ascii_alphanumeric() || *c == '_' || *c == '-')
                .collect::<String>()
        })
        .filter(|u| !u.is_empty())
        // SAFETY: getuid has no failure mode.
        .unwrap_or_else(|| format!("uid{}", unsafe { libc::getuid() }));
    format!("sim-{user}-{}", std::process::id())
}

/// The warning for phases that `duration` cuts off, if any.
pub fn cut_warning(cfg: &SessionConfig) -> Option<String> {
    let cut = cfg.cut_phases();
    if cut.is_empty() {
        return None;
    }
    let list: Vec<String> = cut
        .iter()
        .map(|(n, t)| format!("`{n}` (starts at {t} s)"))
        .collect();
    let (n, s) = (cut.len(), if cut.len() == 1 { "" } else { "s" });
    Some(format!(
        "the duration {} s cuts off {n} phase{s}, never run (FRR null): {}",
        cfg.session.duration,
        list.join(", ")
    ))
}

/// CLI entry; returns the exit code ([`crate::cli::exit`]: 2 bad flags, 3 bad session
/// file, 1 run-time failure), printing one `telerehab: error: ...` line on failure.
pub fn cli_run(args: &SessionArgs) -> i32 {
    use crate::cli::{exit, fail, warn};
    if args.print_default {
        print!("{DEFAULT_SESSION}");
        return exit::OK;
    }
    let live = match args
        .live
        .as_deref()
        .map(crate::live::parse_addr)
        .transpose()
    {
        Ok(a) => a,
        Err(e) => return fail(exit::USAGE, &format!("--live: {e}")),
    };
    let cfg = match load(args) {
        Ok(c) => c,
        Err((code, e)) => return fail(code, &e),
    };
    // Over the site link, `telerehab-link session` runs the two sites (each as a part of
    // this command with --site).
    if cfg.part.only.is_none() && cfg.session.link.as_deref().is_some_and(|l| l != "local") {
        let forwarded: Vec<std::ffi::OsString> = std::env::args_os()
            .skip_while(|a| a != "session")
            .skip(1)
            .collect();
        let mut argv = vec![std::ffi::OsString::from("session")];
        argv.extend(forwarded);
        return crate::cli::link_exec(&argv);
    }
    if let Some(w) = cut_warning(&cfg) {
        warn(&w);
    }
    shutdown::install();
    match run_with_live(&cfg, args.json, live) {
        Ok(v) => {
            if args.json {
                println!("{v}");
            } else {
                print!("{}", format_summary(&v));
            }
            // A child's death fails the session (after the summary, one clear line).
            match v["failed"]["message"].as_str() {
                Some(m) => fail(exit::RUNTIME, &format!("session: {m}")),
                None => exit::OK,
            }
        }
        Err(e) => fail(exit::RUNTIME, &e),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args(extra: &[&str]) -> SessionArgs {
        #[derive(clap::Parser)]
        struct P {
            #[command(flatten)]
            a: SessionArgs,
        }
        let mut v = vec!["session"];
        v.extend_from_slice(extra);
        <P as clap::Parser>::try_parse_from(v).unwrap().a
    }

    #[test]
    fn flags_are_named_as_written_and_get_the_usage_code() {
        let (code, e) = load(&args(&["--sim", "--duration", "0"])).unwrap_err();
        assert_eq!(code, crate::cli::exit::USAGE);
        assert!(
            e.starts_with("--duration") && !e.contains("session."),
            "{e}"
        );
        let (code, e) = load(&args(&["--sim", "--name", "a b"])).unwrap_err();
        assert_eq!(code, crate::cli::exit::USAGE);
        assert!(e.starts_with("--name"), "{e}");
        let (code, _) = load(&args(&[])).unwrap_err();
        assert_eq!(code, crate::cli::exit::USAGE);
        let (code, e) = load(&args(&["/nonexistent/s.toml"])).unwrap_err();
        assert_eq!(code, crate::cli::exit::INPUT);
        assert!(e.contains("cannot read `/nonexistent/s.toml`"), "{e}");
        let c = load(&args(&["--sim", "--duration", "3"])).unwrap();
        assert_eq!(c.session.duration, 3.0);
        // Issue 16, defect 1: two plain `--sim` runs both used the name `sim`.
        assert_eq!(c.session.name, default_sim_name());
        assert!(
            c.session
                .name
                .ends_with(&format!("-{}", std::process::id()))
        );
        assert_ne!(c.session.name, "sim");
        let w = cut_warning(&c).unwrap();
        assert!(w.contains("`resistive`") && w.contains("`assistive`") && !w.contains('\n'));
        assert!(cut_warning(&load(&args(&["--sim"])).unwrap()).is_none());
    }

    #[test]
    fn a_bad_file_key_is_one_line_with_the_input_code() {
        let dir = std::env::temp_dir().join(format!("telerehab-sess-unit-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("bad.toml");
        for (from, to, key) in [
            ("ramp = 0.01", "ramp = \"x\"", "patient.watchdog.ramp"),
            ("seed = 0 ", "sed = 0 ", "sed"),
            ("[session]", "[session", "line 3"),
        ] {
            std::fs::write(&f, DEFAULT_SESSION.replace(from, to)).unwrap();
            let (code, e) = load(&args(&[f.to_str().unwrap()])).unwrap_err();
            assert_eq!(code, crate::cli::exit::INPUT, "{e}");
            assert!(e.contains(key) && !e.contains('\n'), "{key}: {e}");
        }
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn help_shows_the_defaults() {
        let cmd = SessionArgs::augment_args(clap::Command::new("session"));
        let mut cmd = cmd.after_help(crate::cli::SESSION_AFTER_HELP);
        let help = cmd.render_long_help().to_string();
        assert!(help.contains("30 s"), "{help}");
        assert!(
            help.contains("$TMPDIR/telerehab/session-<name>-<pid>"),
            "{help}"
        );
        assert!(help.contains("Exit status"), "{help}");
    }

    #[test]
    fn the_summary_lists_events_and_prints_a_dash_for_no_frr() {
        let v = json!({
            "session": "s", "duration_s": 3.0,
            "watchdog_events": 1,
            "events": [{"site": "patient", "t": 1.25, "event": "tripped",
                        "reason": "peer silent longer than watchdog.peer_timeout"}],
            "frr": [
                {"phase": "rest", "frr": null, "mean_f_received": 0.0, "mean_f_commanded": 0.0, "samples": 10},
                {"phase": "late", "frr": null, "mean_f_received": null, "mean_f_commanded": null, "samples": 0},
                {"phase": "assist", "frr": 0.5, "mean_f_received": 1.0, "mean_f_commanded": 0.5, "samples": 10},
            ],
            "log_path": "/x/s.mcap",
            "out_dir": "/x",
        });
        let text = format_summary(&v);
        assert!(
            text.contains("t = 1.250 s  patient    tripped       peer silent longer than watchdog.peer_timeout"),
            "{text}"
        );
        assert!(
            text.contains("phase rest       FRR - (mean |f_th_hat| 0.000 N"),
            "{text}"
        );
        assert!(
            text.contains("phase late       FRR - (mean |f_th_hat| - N"),
            "{text}"
        );
        assert!(text.contains("FRR 0.500"), "{text}");
        assert!(!text.contains("FRR 0.000"), "{text}");
        assert!(text.contains("  output /x"), "{text}");
    }
}
