//! `telerehab session --link zenoh` (`telerehab-link session`): a whole simulated session with
//! the patient site and the therapist site in two network namespaces joined by a veth pair,
//! each with its own iceoryx2 root ([`crate::netns`]), and a bridge per site over mutual TLS
//! with certificates generated for the run.
//!
//! Each site runs its part of the session as `telerehab session ... --site <site>` (its
//! devices, its daemon and its own logger, the same code as on one machine) from a start time
//! shared by both parts; this process starts and stops the bridges and both parts, cuts the
//! link when asked (`--cut T:D`), removes the namespaces (also after SIGINT/SIGTERM, and
//! those of a killed earlier run) and merges the two parts' summaries with the link's
//! figures: per direction published / forwarded / delivered / lost, the bridges' round trip
//! and reconnections. The summary's `messages.lost` counts the link too.

use std::path::{Path, PathBuf};
use std::process::{Child, Stdio};
use std::time::{Duration, Instant};

use clap::Args;
use serde_json::{Value, json};
use telerehab_io::cli::exit;
use telerehab_io::session::{SessionArgs, SessionConfig};
use telerehab_io::transport::{ServiceNames, clock, shutdown};

use crate::certs;
use crate::netns::{self, Site, Sites};
use crate::site::{PATIENT, THERAPIST};
use crate::zconfig::DEFAULT_LEASE_MS;

/// `telerehab-link session`: the options of `telerehab session`, and the link's own.
#[derive(Debug, Clone, Args)]
pub struct LinkSessionArgs {
    /// The session (as `telerehab session`).
    #[command(flatten)]
    pub session: SessionArgs,
    /// Cut the link (the patient's veth end down) at T s after the start for D s, e.g.
    /// `--cut 10:0.2` (repeatable; needs the namespaces).
    #[arg(long, value_name = "T:D")]
    pub cut: Vec<String>,
    /// Link lease (ms): a link silent this long is closed and reconnected.
    #[arg(long, default_value_t = DEFAULT_LEASE_MS)]
    pub lease_ms: u64,
    /// The therapist bridge's TLS port.
    #[arg(long, default_value_t = 7447)]
    pub port: u16,
    /// The bridges' link protocol, both with mutual TLS 1.3 and the run's certificates:
    /// quic (the default) or tls (TLS over TCP; zenoh 1.10.2's TLS link resets under two
    /// 1 kHz directions here, see the README).
    #[arg(long, value_enum, default_value_t = LinkTransport::Quic)]
    pub link_transport: LinkTransport,
    /// Bridges over plain TCP without TLS (a warning; for diagnosing the link only).
    #[arg(long)]
    pub insecure: bool,
    /// Admit a remote observer (a clinic dashboard) with this certificate common name at
    /// the therapist's bridge, which then also forwards its site's telemetry. The run makes
    /// the observer's certificate and writes where to connect to `<out>/observer.json`
    /// (endpoint, network namespace, certificate files, key expressions); see
    /// `python/examples/zenoh_observer.py`.
    #[arg(long, value_name = "NAME")]
    pub observer: Option<String>,
}

/// How [`start_bridges`] starts the two bridges.
#[derive(Debug, Clone, Copy)]
pub(crate) struct BridgeOptions<'a> {
    /// Link lease (ms).
    pub lease_ms: u64,
    /// The therapist bridge's port (namespace mode; a free port on loopback).
    pub port: u16,
    /// The link protocol.
    pub transport: LinkTransport,
    /// Plain TCP instead (`--insecure`).
    pub insecure: bool,
    /// An observer's common name to admit at the therapist's bridge.
    pub observer: Option<&'a str>,
    /// The bridges' poll period of their iceoryx2 services (us); `None`: the bridge's default.
    pub poll_us: Option<u64>,
}

/// The zenoh link protocol between the two bridges.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum LinkTransport {
    /// QUIC over UDP: TLS 1.3 inside QUIC, separate send and receive streams.
    Quic,
    /// TLS over TCP.
    Tls,
}

impl LinkTransport {
    /// The zenoh locator prefix (`quic`, `tls`), or `tcp` when `insecure`.
    pub fn protocol(self, insecure: bool) -> &'static str {
        match (insecure, self) {
            (true, _) => "tcp",
            (false, LinkTransport::Quic) => "quic",
            (false, LinkTransport::Tls) => "tls",
        }
    }
}

/// A cut of the link: start (s after t0) and duration (s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cut {
    /// Start, s after the session's t0.
    pub at: f64,
    /// Duration (s).
    pub duration: f64,
}

/// Parses `T:D`; the error names the flag.
pub fn parse_cut(s: &str) -> Result<Cut, String> {
    let bad = || format!("--cut `{s}`: expected START:DURATION in s, e.g. 10:0.2");
    let (a, d) = s.split_once(':').ok_or_else(bad)?;
    let at: f64 = a.trim().parse().map_err(|_| bad())?;
    let duration: f64 = d.trim().parse().map_err(|_| bad())?;
    if !(at.is_finite() && duration.is_finite() && at >= 0.0 && duration > 0.0) {
        return Err(bad());
    }
    Ok(Cut { at, duration })
}

/// A process of the linked session (a bridge, or a site's part of the session).
pub(crate) struct Proc {
    name: String,
    child: Child,
    out: PathBuf,
    err: PathBuf,
    exit: Option<i32>,
}

impl Proc {
    pub(crate) fn start(
        site: &Site,
        name: &str,
        program: &Path,
        args: &[String],
    ) -> Result<Proc, String> {
        let out = site.dir.join(format!("{name}.out"));
        let err = site.dir.join(format!("{name}.err"));
        let f = |p: &Path| std::fs::File::create(p).map_err(|e| format!("`{}`: {e}", p.display()));
        let mut cmd = site.command(program);
        cmd.args(args)
            .stdin(Stdio::null())
            .stdout(f(&out)?)
            .stderr(f(&err)?);
        shutdown::tie_child_to_us(&mut cmd);
        let child = cmd
            .spawn()
            .map_err(|e| format!("starting {name} ({}): {e}", program.display()))?;
        Ok(Proc {
            name: name.to_string(),
            child,
            out,
            err,
            exit: None,
        })
    }

    pub(crate) fn stderr(&self) -> String {
        std::fs::read_to_string(&self.err).unwrap_or_default()
    }

    pub(crate) fn done(&mut self) -> bool {
        if self.exit.is_none()
            && let Ok(Some(st)) = self.child.try_wait()
        {
            use std::os::unix::process::ExitStatusExt;
            self.exit = Some(st.code().unwrap_or_else(|| 128 + st.signal().unwrap_or(0)));
        }
        self.exit.is_some()
    }

    pub(crate) fn signal(&mut self, sig: i32) {
        if !self.done() {
            // SAFETY: kill on our own child's pid (nsenter execs the program in place).
            unsafe { libc::kill(self.child.id() as i32, sig) };
        }
    }

    /// Waits up to `grace` for the exit, then SIGKILL.
    pub(crate) fn reap(&mut self, grace: Duration) {
        let until = Instant::now() + grace;
        while !self.done() && Instant::now() < until {
            std::thread::sleep(Duration::from_millis(10));
        }
        if !self.done() {
            self.signal(libc::SIGKILL);
            let _ = self.child.wait();
            self.exit = Some(128 + libc::SIGKILL);
        }
    }

    /// The JSON object on the last line of stdout that holds one.
    pub(crate) fn json(&self) -> Value {
        last_json(&std::fs::read_to_string(&self.out).unwrap_or_default())
    }
}

impl Drop for Proc {
    fn drop(&mut self) {
        self.signal(libc::SIGTERM);
        self.reap(Duration::from_secs(5));
    }
}

/// The JSON object on the last line of `text` that holds one.
pub fn last_json(text: &str) -> Value {
    text.lines()
        .rev()
        .filter_map(|l| l.find('{').map(|i| &l[i..]))
        .find_map(|l| serde_json::from_str::<Value>(l).ok())
        .unwrap_or(Value::Null)
}

/// The executable of each site's part (`site-part`, and its `daemon`, `device` and `log`):
/// this one, which carries them (`$TELEREHABD` still overrides the part's children).
fn part_bin() -> Result<PathBuf, String> {
    std::env::current_exe().map_err(|e| format!("cannot locate this executable: {e}"))
}

/// Waits until `p`'s stderr contains `needle`; an error after `timeout`, on a stop request
/// or when `p` exits.
pub(crate) fn wait_for(p: &mut Proc, needle: &str, timeout: Duration) -> Result<(), String> {
    let t0 = Instant::now();
    loop {
        if p.stderr().contains(needle) {
            return Ok(());
        }
        if p.done() {
            return Err(format!(
                "{} exited early: {}",
                p.name,
                telerehab_io::cli::first_line(&p.stderr())
            ));
        }
        if shutdown::requested() {
            return Err("interrupted".into());
        }
        if t0.elapsed() > timeout {
            return Err(format!("{}: no `{needle}` within {timeout:?}", p.name));
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Waits until both parts are ready (each wrote `part.ready` in its session directory), then
/// writes the shared start time, 0.3 s ahead, to `t0_file` (atomically) and returns it.
/// Fails if a part exits first, on an interrupt, or after
/// [`telerehab_io::session::config::T0_FILE_WAIT_S`].
fn start_when_ready(
    t0_file: &Path,
    sites: &Sites,
    pp: &mut Proc,
    tp: &mut Proc,
) -> Result<u64, String> {
    let wait = telerehab_io::session::config::T0_FILE_WAIT_S;
    let until = std::time::Instant::now() + Duration::from_secs(wait);
    let ready = |s: &Site| s.dir.join("session").join("part.ready").exists();
    while !(ready(&sites.patient) && ready(&sites.therapist)) {
        for p in [&mut *pp, &mut *tp] {
            if p.done() {
                return Err(format!("the {} part exited before the start", p.name));
            }
        }
        if telerehab_io::transport::shutdown::requested() {
            return Err("interrupted before the start".into());
        }
        if std::time::Instant::now() > until {
            return Err(format!("the sites' parts were not ready within {wait} s"));
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    let t0 = clock::monotonic_ns() + 300_000_000;
    let tmp = t0_file.with_extension("tmp");
    std::fs::write(&tmp, format!("{t0}\n"))
        .and_then(|()| std::fs::rename(&tmp, t0_file))
        .map_err(|e| format!("writing {}: {e}", t0_file.display()))?;
    Ok(t0)
}

/// Runs the linked session; returns the merged summary.
pub fn run(a: &LinkSessionArgs) -> Result<Value, (i32, String)> {
    let rt = |e: String| (exit::RUNTIME, e);
    if a.session.site.is_some() || a.session.t0_ns.is_some() || a.session.t0_file.is_some() {
        return Err((
            exit::USAGE,
            "--site/--t0-ns/--t0-file: set by this command for each site's part".into(),
        ));
    }
    if a.session.live.is_some() {
        return Err((
            exit::USAGE,
            "--live: not over the site link (each site has its own network stack)".into(),
        ));
    }
    let cuts: Vec<Cut> = a
        .cut
        .iter()
        .map(|c| parse_cut(c))
        .collect::<Result<_, _>>()
        .map_err(|e| (exit::USAGE, e))?;
    if a.insecure {
        eprintln!(
            "telerehab link session: warning: --insecure: the bridges use plain TCP, \
             unauthenticated and unencrypted (diagnosis only)"
        );
    }
    let cfg: SessionConfig = telerehab_io::session::load(&a.session)?;
    let loopback = cfg.session.link.as_deref() == Some("zenoh-loopback");
    shutdown::install();
    let stale = netns::cleanup_stale();
    let name = cfg.session.name.clone();
    let out = cfg.out_dir();
    std::fs::create_dir_all(&out)
        .map_err(|e| rt(format!("cannot create `{}`: {e}", out.display())))?;
    let (mut sites, why) = Sites::create(&out.join("sites"), loopback).map_err(rt)?;
    if let Some(why) = &why {
        eprintln!(
            "telerehab link session: {why}: both sites run on loopback in this network stack, \
             kept apart by iceoryx2 prefixes (two-process loopback mode)"
        );
    }
    if !cuts.is_empty() && !sites.netns {
        return Err((
            exit::USAGE,
            "--cut: cutting the link needs the two network namespaces (root)".into(),
        ));
    }
    let result = run_sites(a, &cfg, &name, &out, &sites, &cuts);
    sites.remove();
    let mut v = result?;
    v["link"]["mode"] = json!(if sites.netns {
        "two network namespaces (veth)"
    } else {
        "loopback"
    });
    v["link"]["no_namespaces_because"] = json!(why);
    v["link"]["stale_namespaces_removed"] = json!(stale);
    std::fs::write(
        out.join("summary.json"),
        serde_json::to_string_pretty(&v).unwrap_or_default(),
    )
    .map_err(|e| rt(e.to_string()))?;
    Ok(v)
}

fn free_port() -> u16 {
    std::net::UdpSocket::bind("127.0.0.1:0")
        .and_then(|s| std::net::TcpListener::bind(("127.0.0.1", s.local_addr()?.port())))
        .and_then(|l| l.local_addr())
        .map(|a| a.port())
        .unwrap_or(27447)
}

/// Generates this run's certificates (a CA and one per site, for both addresses) under
/// `out/certs` and starts both bridges (the therapist listens on `port`, or a free port on
/// loopback); returns them once each sees its peer, and the endpoint.
pub(crate) fn start_bridges(
    sites: &Sites,
    name: &str,
    out: &Path,
    o: &BridgeOptions<'_>,
) -> Result<(Proc, Proc, String), String> {
    start_pair(sites, name, out, o, "bridge", &|_| vec!["bridge".into()])
}

/// As [`start_bridges`], for any pair of this binary's link processes that take the
/// bridge's flags: `head(site)` is the subcommand and its own flags, `label` names the
/// processes' output files in each site's directory.
pub(crate) fn start_pair(
    sites: &Sites,
    name: &str,
    out: &Path,
    o: &BridgeOptions<'_>,
    label: &str,
    head: &dyn Fn(&Site) -> Vec<String>,
) -> Result<(Proc, Proc, String), String> {
    let BridgeOptions {
        lease_ms,
        port,
        transport,
        insecure,
        observer,
        poll_us,
    } = *o;
    let cert_dir = out.join("certs");
    let ca = certs::ca(&cert_dir).map_err(|e| e.0)?;
    let sans = vec![
        sites.therapist.addr.clone(),
        sites.patient.addr.clone(),
        "localhost".to_string(),
    ];
    for site in [PATIENT, THERAPIST] {
        certs::site(&cert_dir, &format!("{site}.{name}"), &sans, &ca).map_err(|e| e.0)?;
    }
    if let Some(o) = observer {
        certs::site(&cert_dir, o, &sans, &ca).map_err(|e| e.0)?;
    }
    let port = if sites.netns { port } else { free_port() };
    let proto = transport.protocol(insecure);
    let endpoint = format!("{proto}/{}:{port}", sites.therapist.addr);
    let me = std::env::current_exe().map_err(|e| e.to_string())?;
    let bridge = |site: &Site| -> Result<Proc, String> {
        let cn = format!("{}.{name}", site.name);
        let file = |f: String| cert_dir.join(f).display().to_string();
        let mut args: Vec<String> = head(site);
        args.extend([
            "--session".into(),
            name.into(),
            "--site".into(),
            site.name.into(),
        ]);
        if insecure {
            args.push("--insecure".into());
        } else {
            args.extend([
                "--ca".into(),
                file("ca.pem".into()),
                "--cert".into(),
                file(format!("{cn}.pem")),
                "--key".into(),
                file(format!("{cn}.key")),
            ]);
        }
        if let (Some(o), true) = (observer, site.name == THERAPIST) {
            args.extend(["--observer-cn".into(), o.into(), "--telemetry".into()]);
        }
        if let Some(us) = poll_us {
            args.extend(["--poll-us".into(), us.to_string()]);
        }
        args.extend([
            "--lease-ms".into(),
            lease_ms.to_string(),
            "--json".into(),
            // One machine's clock: the one-way latency is measured too.
            "--shared-clock".into(),
            if site.name == THERAPIST {
                "--listen"
            } else {
                "--connect"
            }
            .into(),
            endpoint.clone(),
        ]);
        Proc::start(site, label, &me, &args)
    };
    let up = Duration::from_secs(30);
    let mut tb = bridge(&sites.therapist)?;
    wait_for(&mut tb, "zenoh open", up)?;
    let mut pb = bridge(&sites.patient)?;
    wait_for(&mut pb, "peers connected: 1", up)?;
    wait_for(&mut tb, "peers connected: 1", up)?;
    Ok((pb, tb, endpoint))
}

/// Writes `<out>/observer.json`: where the observer `cn` connects (the therapist bridge's
/// endpoint, inside the therapist's network namespace when there is one), its certificate
/// files and the key expressions it may subscribe to.
fn write_observer_file(
    out: &Path,
    name: &str,
    cn: &str,
    endpoint: &str,
    sites: &Sites,
) -> Result<(), String> {
    let certs = out.join("certs");
    let n = ServiceNames::new(name);
    let f = |x: String| certs.join(x).display().to_string();
    let v = json!({
        "session": name,
        "site": THERAPIST,
        "endpoint": endpoint,
        "netns": sites.therapist.netns,
        "ca": f("ca.pem".into()),
        "cert": f(format!("{cn}.pem")),
        "key": f(format!("{cn}.key")),
        "telemetry": n.telemetry(THERAPIST),
        "events": n.events(THERAPIST),
    });
    let p = out.join("observer.json");
    let tmp = out.join("observer.json.tmp");
    std::fs::write(&tmp, format!("{v:#}\n"))
        .and_then(|()| std::fs::rename(&tmp, &p))
        .map_err(|e| format!("cannot write `{}`: {e}", p.display()))?;
    eprintln!(
        "telerehab link session {name}: observer `{cn}` may connect to {endpoint}{}: {}",
        sites
            .therapist
            .netns
            .as_deref()
            .map(|ns| format!(" (network namespace {ns})"))
            .unwrap_or_default(),
        p.display()
    );
    Ok(())
}

fn run_sites(
    a: &LinkSessionArgs,
    cfg: &SessionConfig,
    name: &str,
    out: &Path,
    sites: &Sites,
    cuts: &[Cut],
) -> Result<Value, (i32, String)> {
    let rt = |e: String| (exit::RUNTIME, e);
    let (mut pb, mut tb, endpoint) = start_bridges(
        sites,
        name,
        out,
        &BridgeOptions {
            lease_ms: a.lease_ms,
            port: a.port,
            transport: a.link_transport,
            insecure: a.insecure,
            observer: a.observer.as_deref(),
            poll_us: None,
        },
    )
    .map_err(rt)?;
    if let Some(o) = &a.observer {
        write_observer_file(out, name, o, &endpoint, sites).map_err(rt)?;
    }

    // Both parts start at one t0 (one machine's CLOCK_MONOTONIC; on two hosts each site
    // starts at its own), chosen when both are ready (their loggers listen), so that
    // neither site publishes before the other's logger can see it.
    let t0_file = out.join("t0");
    let _ = std::fs::remove_file(&t0_file);
    let bin = part_bin().map_err(rt)?;
    let part = |site: &Site| -> Result<Proc, String> {
        let mut args: Vec<String> = vec!["site-part".into()];
        match &a.session.file {
            Some(f) => args.push(
                std::path::absolute(f)
                    .unwrap_or_else(|_| f.clone())
                    .display()
                    .to_string(),
            ),
            None => args.push("--sim".into()),
        }
        args.extend([
            "--name".into(),
            name.into(),
            "--duration".into(),
            cfg.session.duration.to_string(),
            "--out".into(),
            site.dir.join("session").display().to_string(),
            "--site".into(),
            site.name.into(),
            "--t0-file".into(),
            std::path::absolute(&t0_file)
                .unwrap_or_else(|_| t0_file.clone())
                .display()
                .to_string(),
            "--json".into(),
        ]);
        if !cfg.session.logger {
            args.push("--no-logger".into());
        }
        if !cfg.session.rt {
            args.push("--no-rt".into());
        }
        // Held by each part's daemon: the request is the machine's, the bridges' too.
        if let Some(us) = cfg.session.cpu_latency_us {
            args.extend(["--cpu-latency-us".into(), us.to_string()]);
        }
        Proc::start(site, "session", &bin, &args)
    };
    for site in [&sites.patient, &sites.therapist] {
        let _ = std::fs::remove_file(site.dir.join("session").join("part.ready"));
    }
    let mut tp = part(&sites.therapist).map_err(rt)?;
    let mut pp = part(&sites.patient).map_err(rt)?;
    let t0 = start_when_ready(&t0_file, sites, &mut pp, &mut tp).map_err(rt)?;
    eprintln!(
        "telerehab link session {name}: {} s, patient {} <-> therapist {} over {endpoint}; \
         output {}",
        cfg.session.duration,
        sites.patient.netns.as_deref().unwrap_or("loopback"),
        sites.therapist.netns.as_deref().unwrap_or("loopback"),
        out.display()
    );

    // Run until both parts end; cut the link on schedule; pass an interrupt on.
    let mut cut_log: Vec<Value> = Vec::new();
    let mut pending: Vec<(f64, bool, usize)> = cuts
        .iter()
        .enumerate()
        .flat_map(|(i, c)| [(c.at, false, i), (c.at + c.duration, true, i)])
        .collect();
    pending.sort_by(|x, y| x.0.total_cmp(&y.0));
    let mut switch = if cuts.is_empty() {
        None
    } else {
        Some(sites.link_switch().map_err(rt)?)
    };
    let hard_end = t0 + ((cfg.session.duration + 30.0) * 1e9) as u64;
    let mut interrupted = false;
    let mut bridge_died: Option<String> = None;
    while !(pp.done() && tp.done()) {
        let now = clock::monotonic_ns();
        let t = (now as f64 - t0 as f64) / 1e9;
        while let Some(&(at, up, i)) = pending.first()
            && t >= at
        {
            pending.remove(0);
            let r = match switch.as_mut() {
                Some(sw) => sw.set(up),
                None => sites.link_up(up),
            };
            let when = (clock::monotonic_ns() as f64 - t0 as f64) / 1e9;
            cut_log.push(
                json!({"cut": i, "link_up": up, "t": when, "t_scheduled": at,
                                "ok": r.is_ok(), "error": r.err()}),
            );
        }
        if (shutdown::requested() || now > hard_end) && !interrupted {
            interrupted = shutdown::requested();
            pp.signal(libc::SIGTERM);
            tp.signal(libc::SIGTERM);
        }
        for (site, b) in [(PATIENT, &mut pb), (THERAPIST, &mut tb)] {
            if bridge_died.is_none() && b.done() {
                bridge_died = Some(format!(
                    "{site} bridge exited early ({:?}): {}",
                    b.exit,
                    telerehab_io::cli::first_line(&b.stderr())
                ));
            }
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    drop(switch);
    if !pending.is_empty() || cut_log.iter().any(|c| c["link_up"] == false) {
        let _ = sites.link_up(true);
    }
    // The bridges last: everything the parts published has crossed.
    std::thread::sleep(Duration::from_millis(200));
    for b in [&mut pb, &mut tb] {
        b.signal(libc::SIGINT);
    }
    pb.reap(Duration::from_secs(10));
    tb.reap(Duration::from_secs(10));
    let (ps, ts) = (pp.json(), tp.json());
    if ps.is_null() || ts.is_null() {
        return Err(rt(format!(
            "a site's part gave no summary (patient: {}; therapist: {})",
            telerehab_io::cli::first_line(&pp.stderr()),
            telerehab_io::cli::first_line(&tp.stderr())
        )));
    }
    let mut v = merge(
        name,
        &ps,
        &ts,
        &pb.json(),
        &tb.json(),
        &ServiceNames::new(name),
    );
    v["interrupted"] = json!(interrupted || v["interrupted"] == true);
    v["out_dir"] = json!(out.display().to_string());
    v["link"]["endpoint"] = json!(endpoint);
    v["link"]["cuts"] = json!(cut_log);
    v["link"]["bridge_failed"] = json!(bridge_died);
    // A bridge without a summary is said so (its counts in `link.*` are then the logs').
    let missing: Vec<&str> = [(PATIENT, &pb), (THERAPIST, &tb)]
        .into_iter()
        .filter(|(_, b)| b.json().is_null())
        .map(|(site, _)| site)
        .collect();
    if !missing.is_empty() {
        eprintln!(
            "telerehab link session {name}: warning: no summary from the {} bridge(s); \
             the link's counts come from the receiving logs",
            missing.join(" and ")
        );
    }
    v["link"]["bridges_without_summary"] = json!(missing);
    v["exit_codes"]["patient-bridge"] = json!(pb.exit);
    v["exit_codes"]["therapist-bridge"] = json!(tb.exit);
    v["exit_codes"]["patient-part"] = json!(pp.exit);
    v["exit_codes"]["therapist-part"] = json!(tp.exit);
    Ok(v)
}

fn u(v: &Value) -> u64 {
    v.as_u64().unwrap_or(0)
}

/// What crossed the link in one direction, from the sender's daemon stats, both bridges'
/// summaries and the receiver's log.
fn direction(
    from: &str,
    sender: &Value,
    receiver: &Value,
    out_bridge: &Value,
    in_bridge: &Value,
    names: &ServiceNames,
) -> Value {
    let topics = [names.link(from), names.events(from)];
    let daemon = &sender["processes"][from];
    let published: u64 = topics.iter().map(|t| u(&daemon["published"][t])).sum();
    // A bridge that gave no summary (killed at the end): its counts are unknown, not 0.
    let forwarded = (!out_bridge.is_null()).then(|| {
        topics
            .iter()
            .map(|t| u(&out_bridge["sent"][t]))
            .sum::<u64>()
    });
    let delivered_by_bridge = (!in_bridge.is_null()).then(|| {
        topics
            .iter()
            .map(|t| u(&in_bridge["received"][t]))
            .sum::<u64>()
    });
    let (mut logged, mut gaps) = (0, 0);
    let mut ranges: Vec<Value> = Vec::new();
    for t in &topics {
        let epoch = daemon["epochs"][t].as_u64().map(|e| e.to_string());
        if let Some(src) = epoch.and_then(|e| {
            receiver["processes"]["logger"]["channels"][t]["by_epoch"]
                .get(&e)
                .cloned()
        }) {
            logged += u(&src["logged"]);
            gaps += u(&src["gaps"]);
            if u(&src["gaps"]) > 0 {
                // Where they were (the channel's first 64 gaps, `[next expected, seen]`).
                let r = &receiver["processes"]["logger"]["channels"][t]["gap_ranges"];
                ranges.push(json!({"topic": t, "ranges": r}));
            }
        }
    }
    // Without the receiving bridge's count, the receiver's log says what arrived.
    let delivered = delivered_by_bridge.unwrap_or(logged);
    json!({
        "published": published,
        "forwarded": forwarded,
        "delivered": delivered,
        "delivered_from": if delivered_by_bridge.is_some() { "bridge" } else { "peer log" },
        // Published by the sender's daemon and never delivered by the receiver's bridge:
        // lost on the link (zenoh, or the bridges' iceoryx2 ends).
        "lost": published.saturating_sub(delivered),
        "logged_at_peer": logged,
        // Sequence gaps in the receiver's log (lost on the link or on the receiving site),
        // and where.
        "gaps_at_peer": gaps,
        "gap_ranges_at_peer": ranges,
        "link_packets_published": u(&daemon["published"][&topics[0]]),
        "link_packets_delivered": u(&in_bridge["received"][&topics[0]]),
        "one_way_shared_clock_us": in_bridge["one_way_shared_clock_us"],
    })
}

/// The merged summary of the two parts (`p`, `t`) and the bridges (`pb`, `tb`).
pub fn merge(name: &str, p: &Value, t: &Value, pb: &Value, tb: &Value, n: &ServiceNames) -> Value {
    let pt = direction(PATIENT, p, t, pb, tb, n);
    let tp = direction(THERAPIST, t, p, tb, pb, n);
    let link_lost = u(&pt["lost"]) + u(&tp["lost"]);
    let link_logged = u(&pt["logged_at_peer"]) + u(&tp["logged_at_peer"]);
    let sum = |k: &str| u(&p["messages"][k]) + u(&t["messages"][k]);
    // The sites' own messages missing from their own logs, and the peer's packets missing
    // from the receiving site's log after its bridge delivered them.
    // A gap in the receiver's log is lost on the link (already in `lost`) or at the
    // receiving site; a packet delivered and never logged is lost there or came after its
    // logger stopped (unrecorded). Each difference bounds the site's losses from above.
    let in_log = |d: &Value| {
        let gaps = u(&d["gaps_at_peer"]).saturating_sub(u(&d["lost"]));
        gaps.min(u(&d["delivered"]).saturating_sub(u(&d["logged_at_peer"])))
    };
    let peer_log_lost = in_log(&pt) + in_log(&tp);
    let local_lost = sum("lost") + peer_log_lost;
    let messages = json!({
        "published": sum("published"),
        "logged": sum("logged"),
        // Lost at either site (sequence gaps in its log, of its own messages and of the
        // peer's) plus lost on the link.
        "lost": local_lost + link_lost,
        "lost_local": local_lost,
        "lost_in_peer_log": peer_log_lost,
        "lost_link": link_lost,
        "unrecorded": sum("unrecorded"),
        // The peer's packets in a site's log are the session's own, not foreign.
        "foreign": sum("foreign").saturating_sub(link_logged),
        "rejected": sum("rejected"),
        "gaps": local_lost + link_lost,
        "from_file": p["messages"]["from_file"] == true || t["messages"]["from_file"] == true,
        "published_complete": !p["processes"]["patient"].is_null()
            && !t["processes"]["therapist"].is_null(),
    });
    let fmax = |k: &str| {
        p["jitter_us"][k]
            .as_f64()
            .unwrap_or(0.0)
            .max(t["jitter_us"][k].as_f64().unwrap_or(0.0))
    };
    let add = |k: &str| u(&p[k]) + u(&t[k]);
    let iterations = add("loop_iterations");
    let skipped = add("skipped_deadlines");
    let overruns = add("overruns");
    let mut events: Vec<Value> = p["events"]
        .as_array()
        .into_iter()
        .chain(t["events"].as_array())
        .flatten()
        .cloned()
        .collect();
    events.sort_by(|a, b| {
        a["t"]
            .as_f64()
            .unwrap_or(0.0)
            .total_cmp(&b["t"].as_f64().unwrap_or(0.0))
    });
    let mut exit_codes = serde_json::Map::new();
    let mut devices = serde_json::Map::new();
    let mut early = Vec::new();
    for (site, s) in [(PATIENT, p), (THERAPIST, t)] {
        for (k, v) in s["exit_codes"].as_object().into_iter().flatten() {
            exit_codes.insert(format!("{site}/{k}"), v.clone());
        }
        for (k, v) in s["devices"].as_object().into_iter().flatten() {
            devices.insert(k.clone(), v.clone());
        }
        for e in s["early_exits"].as_array().into_iter().flatten() {
            early.push(json!(format!("{site}: {}", e.as_str().unwrap_or("?"))));
        }
    }
    let bridge = |b: &Value| {
        json!({
            "rtt_us": b["rtt_us"],
            "pings_sent": b["pings_sent"],
            "peer_up": b["peer_up"],
            "peer_down": b["peer_down"],
            "reconnections": b["reconnections"],
            "dropped_in": b["dropped_in"],
            "dropped_out": b["dropped_out"],
            "put_failed": b["put_failed"],
            "publish_failed": b["publish_failed"],
            "outbound_us": b["outbound_us"],
            "inbound_us": b["inbound_us"],
            "link_sent_on_wake": b["link_sent_on_wake"],
            "link_sent_on_fallback": b["link_sent_on_fallback"],
            "handshakes_failed": b["handshakes_failed"],
            "handshake_failure_reasons": b["handshake_failure_reasons"],
        })
    };
    json!({
        "session": name,
        "duration_s": p["duration_s"],
        "interrupted": p["interrupted"] == true || t["interrupted"] == true,
        "jitter_us": { "p50": fmax("p50"), "p99": fmax("p99"), "max": fmax("max") },
        "overruns": overruns,
        "skipped_deadlines": skipped,
        "overrun_fraction": if iterations + skipped > 0 {
            overruns as f64 / (iterations + skipped) as f64 } else { 0.0 },
        "loop_iterations": iterations,
        "loop": p["loop"],
        "watchdog_events": add("watchdog_events"),
        "events": events,
        "cut_phases": p["cut_phases"],
        "messages": messages,
        "log_path": p["log_path"],
        "log_paths": { "patient": p["log_path"], "therapist": t["log_path"] },
        "frr": p["frr"],
        "processes": {
            "patient": p["processes"]["patient"],
            "therapist": t["processes"]["therapist"],
            "device": p["processes"]["device"],
            "logger": p["processes"]["logger"],
            "therapist_logger": t["processes"]["logger"],
        },
        "devices": devices,
        "rt": {
            "device": p["rt"]["device"],
            "patient": p["rt"]["patient"],
            "therapist": t["rt"]["therapist"],
        },
        "exit_codes": exit_codes,
        "early_exits": early,
        "live": Value::Null,
        "failed": if p["failed"].is_null() { t["failed"].clone() } else { p["failed"].clone() },
        "link": {
            "patient_to_therapist": pt,
            "therapist_to_patient": tp,
            "bridges": { "patient": bridge(pb), "therapist": bridge(tb) },
            "rtt_us": pb["rtt_us"],
            // One machine's clock: the round trip as the sum of the two one-way medians and
            // 99th percentiles of the daemons' packets (an upper bound for the p99).
            "rtt_from_one_way_us": {
                "p50": pt["one_way_shared_clock_us"]["p50"].as_f64().zip(tp["one_way_shared_clock_us"]["p50"].as_f64()).map(|(a, b)| a + b),
                "p99": pt["one_way_shared_clock_us"]["p99"].as_f64().zip(tp["one_way_shared_clock_us"]["p99"].as_f64()).map(|(a, b)| a + b),
            },
            "reconnections": u(&pb["reconnections"]).max(u(&tb["reconnections"])),
        },
    })
}

fn num(v: &Value) -> String {
    v.as_f64().map_or_else(|| "-".into(), |x| format!("{x:.0}"))
}

/// The text summary: the single-machine session's, then the link's lines.
pub fn format_summary(v: &Value) -> String {
    let mut s = telerehab_io::session::format_summary(v);
    let l = &v["link"];
    s.push_str(&format!(
        "  link {} ({}); lost on the link {}, reconnections {}, round trip (sum of the one-way) p50 {} us, p99 {} us\n",
        l["mode"].as_str().unwrap_or("?"),
        l["endpoint"].as_str().unwrap_or("?"),
        v["messages"]["lost_link"],
        l["reconnections"],
        num(&l["rtt_from_one_way_us"]["p50"]),
        num(&l["rtt_from_one_way_us"]["p99"])
    ));
    for (k, label) in [
        ("patient_to_therapist", "patient -> therapist"),
        ("therapist_to_patient", "therapist -> patient"),
    ] {
        let d = &l[k];
        s.push_str(&format!(
            "    {label}: published {}, forwarded {}, delivered {}, lost {}; one way p50 {} us, p99 {} us\n",
            d["published"],
            d["forwarded"],
            d["delivered"],
            d["lost"],
            d["one_way_shared_clock_us"]["p50"],
            d["one_way_shared_clock_us"]["p99"]
        ));
    }
    s
}

/// CLI entry; returns the exit code.
pub fn cli_run(a: &LinkSessionArgs) -> i32 {
    let fail = |code: i32, m: &str| {
        eprintln!("telerehab: error: {}", telerehab_io::cli::first_line(m));
        code
    };
    match run(a) {
        Ok(v) => {
            if a.session.json {
                println!("{v}");
            } else {
                print!("{}", format_summary(&v));
            }
            if let Some(m) = v["failed"]["message"].as_str() {
                return fail(exit::RUNTIME, &format!("session: {m}"));
            }
            if let Some(m) = v["link"]["bridge_failed"].as_str() {
                return fail(exit::RUNTIME, m);
            }
            exit::OK
        }
        Err((code, m)) => fail(code, &m),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cuts_parse_and_bad_ones_name_the_flag() {
        assert_eq!(
            parse_cut("10:0.2").unwrap(),
            Cut {
                at: 10.0,
                duration: 0.2
            }
        );
        for bad in ["10", "a:1", "1:0", "-1:1", "1:inf"] {
            assert!(parse_cut(bad).unwrap_err().starts_with("--cut"), "{bad}");
        }
    }

    #[test]
    fn the_link_counts_in_messages_lost_and_the_peers_packets_are_not_foreign() {
        let n = ServiceNames::new("s");
        let (lp, lt) = (n.link("patient"), n.link("therapist"));
        let (ep, et) = (n.events("patient"), n.events("therapist"));
        let part = |site: &str, own: &str, own_ev: &str, peer: &str, peer_epoch: u64| {
            json!({
                "duration_s": 1.0,
                "messages": {"published": 1000, "logged": 1000, "lost": 0, "unrecorded": 0,
                             "foreign": 990, "rejected": 0},
                "processes": {
                    site: {"published": {own: 1000, own_ev: 0},
                           "epochs": {own: if site == "patient" {1} else {2}}},
                    "logger": {"channels": {peer: {"by_epoch": {
                        peer_epoch.to_string(): {"logged": 990, "gaps": 10}}}}},
                },
            })
        };
        let p = part("patient", &lp, &ep, &lt, 2);
        let t = part("therapist", &lt, &et, &lp, 1);
        let pb = json!({"sent": {&lp: 1000, &ep: 0}, "received": {&lt: 990, &et: 0}});
        let tb = json!({"sent": {&lt: 1000, &et: 0}, "received": {&lp: 990, &ep: 0}});
        let v = merge("s", &p, &t, &pb, &tb, &n);
        assert_eq!(v["link"]["patient_to_therapist"]["lost"], 10);
        assert_eq!(v["link"]["therapist_to_patient"]["lost"], 10);
        assert_eq!(v["messages"]["lost"], 20, "{v}");
        assert_eq!(v["messages"]["foreign"], 0, "{v}");
        assert_eq!(v["messages"]["published"], 2000);
        // A merge that forgot the link (only the sites' own gaps) would say 0 lost.
        assert_ne!(v["messages"]["lost"], v["messages"]["lost_local"]);
        assert_eq!(v["messages"]["lost_in_peer_log"], 0, "{v}");

        // One packet the therapist's bridge delivered and the patient's log misses: lost
        // at the patient site, counted once (not again for the link's own 10).
        let mut p = p;
        p["processes"]["logger"]["channels"][&lt]["by_epoch"]["2"] =
            json!({"logged": 989, "gaps": 11});
        let v = merge("s", &p, &t, &pb, &tb, &n);
        assert_eq!(v["messages"]["lost_in_peer_log"], 1, "{v}");
        assert_eq!(v["messages"]["lost"], 21, "{v}");
        assert_eq!(v["link"]["therapist_to_patient"]["gaps_at_peer"], 11);

        // The patient's bridge gave no summary: what it forwarded is unknown (not 0), and
        // what reached the patient is what the patient's log holds, not "all lost".
        let v = merge("s", &p, &t, &Value::Null, &tb, &n);
        let tp = &v["link"]["therapist_to_patient"];
        assert_eq!(tp["delivered_from"], "peer log", "{tp}");
        assert_eq!(tp["delivered"], 989, "{tp}");
        assert_eq!(tp["lost"], 11, "{tp}");
        assert!(v["link"]["patient_to_therapist"]["forwarded"].is_null());
        assert_eq!(v["link"]["patient_to_therapist"]["delivered"], 990);
    }
}
