//! `telerehab link bench`: the added latency of the bridge pair across two network namespaces
//! (iceoryx2 -> zenoh -> iceoryx2 and back), against a plain UDP echo across the same veth,
//! in the same run. A measurement command, not a test: it prints one JSON object.
//!
//! It makes the two sites ([`crate::netns`]), this run's certificates and both bridges as
//! `telerehab link session` does, then runs `echo --udp` at the therapist site and `probe
//! --udp` at the patient site (link packets at `--rate` through both bridges, then as many
//! UDP datagrams), then the one-machine path the link replaces (probe and echo on one
//! iceoryx2 root), then zenoh alone between the sites over the same link configuration
//! (`zping`, no iceoryx2, no bridges), and removes everything again.

use std::time::Duration;

use clap::Args;
use serde_json::{Value, json};
use telerehab_io::cli::exit;
use telerehab_io::transport::shutdown;

use crate::netns::{self, Sites};
use crate::session::{BridgeOptions, LinkTransport, Proc, start_bridges, start_pair};
use crate::zconfig::DEFAULT_LEASE_MS;

/// `telerehab link bench`.
#[derive(Debug, Clone, Args)]
pub struct BenchArgs {
    /// Probe rate (Hz).
    #[arg(long, default_value_t = 1000.0)]
    pub rate: f64,
    /// Number of probes (each for the link, then as many for UDP).
    #[arg(long, default_value_t = 5000)]
    pub count: u64,
    /// Working directory (certificates, logs); default a new one under $TMPDIR.
    #[arg(long)]
    pub out: Option<std::path::PathBuf>,
    /// Both sites on loopback (no namespaces).
    #[arg(long)]
    pub loopback: bool,
    /// The bridges' fallback poll period of their iceoryx2 services (us), as `bridge
    /// --poll-us`.
    #[arg(long, default_value_t = crate::bridge::DEFAULT_POLL_US)]
    pub poll_us: u64,
    /// The bridges' link protocol (mutual TLS 1.3 either way).
    #[arg(long, value_enum, default_value_t = LinkTransport::Quic)]
    pub link_transport: LinkTransport,
    /// Hold a CPU wake-up latency request (us, 0..=1000000) during the whole run, for the
    /// link and the baselines alike (PM QoS, /dev/cpu_dma_latency; root). 0: idle CPUs
    /// poll instead of halting, which removes a virtual machine's cost of waking a halted
    /// vCPU from every hand-over between threads. The report says what was in force.
    #[arg(long, value_name = "US", value_parser = telerehab_io::transport::cpu_latency::flag_parser())]
    pub cpu_latency_us: Option<u32>,
}

/// Runs the benchmark; returns its report.
pub fn run(a: &BenchArgs) -> Result<Value, String> {
    use telerehab_io::transport::cpu_latency;
    shutdown::install();
    // Held until this function returns: the whole measurement, nothing after it.
    let request = cpu_latency::hold_flag(a.cpu_latency_us)?;
    let cpu_idle = json!({
        "asked_us": a.cpu_latency_us,
        "in_force_us": cpu_latency::in_force_us(),
        "idle_policy": cpu_latency::idle_policy(),
    });
    netns::cleanup_stale();
    let out = a.out.clone().unwrap_or_else(|| {
        std::env::temp_dir().join(format!("telerehab-link-bench-{}", std::process::id()))
    });
    let (mut sites, why) = Sites::create(&out.join("sites"), a.loopback)?;
    let name = format!("bench{}", std::process::id());
    let r = measure(a, &sites, &name, &out);
    sites.remove();
    let mut v = r?;
    v["mode"] = json!(if sites.netns {
        "two network namespaces (veth)"
    } else {
        "loopback"
    });
    v["no_namespaces_because"] = json!(why);
    v["cpu_idle"] = cpu_idle;
    drop(request);
    Ok(v)
}

fn measure(
    a: &BenchArgs,
    sites: &Sites,
    name: &str,
    out: &std::path::Path,
) -> Result<Value, String> {
    let (mut pb, mut tb, endpoint) = start_bridges(
        sites,
        name,
        out,
        &BridgeOptions {
            lease_ms: DEFAULT_LEASE_MS,
            port: 7447,
            transport: a.link_transport,
            insecure: false,
            observer: None,
            poll_us: Some(a.poll_us),
        },
    )?;
    let me = std::env::current_exe().map_err(|e| e.to_string())?;
    let port: u16 = endpoint
        .rsplit(':')
        .next()
        .and_then(|p| p.parse().ok())
        .unwrap_or(7447);
    let udp = format!("{}:{}", sites.therapist.addr, port + 1);
    let s = |x: &str| x.to_string();
    let mut echo = Proc::start(
        &sites.therapist,
        "echo",
        &me,
        &[
            s("echo"),
            s("--session"),
            s(name),
            s("--site"),
            s("therapist"),
            s("--udp"),
            udp.clone(),
        ],
    )?;
    std::thread::sleep(Duration::from_millis(500));
    let mut probe = Proc::start(
        &sites.patient,
        "probe",
        &me,
        &[
            s("probe"),
            s("--session"),
            s(name),
            s("--site"),
            s("patient"),
            s("--rate"),
            a.rate.to_string(),
            s("--count"),
            a.count.to_string(),
            s("--udp"),
            udp,
        ],
    )?;
    // The link, then as many UDP datagrams: twice the probes.
    let report = report_of(&mut probe, &mut echo, a, 2.0, "the probe");
    pb.signal(libc::SIGINT);
    tb.signal(libc::SIGINT);
    pb.reap(Duration::from_secs(10));
    tb.reap(Duration::from_secs(10));
    let report = report?;
    let local = iceoryx2_alone(a, sites, name)?;
    let zenoh = zenoh_alone(a, sites, name, out, port)?;
    let (l, u, z, i) = (
        &report["link"],
        &report["udp"],
        &zenoh["zenoh"],
        &local["link"],
    );
    let ratio = |x: &Value, y: &Value, k: &str| {
        let (a, b) = (
            x["one_way_estimate_us"][k].as_f64(),
            y["one_way_estimate_us"][k].as_f64(),
        );
        match (a, b) {
            (Some(a), Some(b)) if b > 0.0 => json!(a / b),
            _ => Value::Null,
        }
    };
    let both =
        |x: &Value, y: &Value| json!({ "p50": ratio(x, y, "p50"), "p99": ratio(x, y, "p99") });
    let minus = |x: &Value, y: &Value, k: &str| match (
        x["one_way_estimate_us"][k].as_f64(),
        y["one_way_estimate_us"][k].as_f64(),
    ) {
        (Some(a), Some(b)) => Some(a - b),
        _ => None,
    };
    let added = |k: &str| json!(minus(l, z, k));
    // What the link adds to a session: the pair's one-way less the one-machine path it
    // replaces (the probe and the echo on one iceoryx2 root), against a UDP hop.
    let over_local = |k: &str| json!(minus(l, i, k));
    let over_local_ratio = |k: &str| match (minus(l, i, k), u["one_way_estimate_us"][k].as_f64()) {
        (Some(a), Some(b)) if b > 0.0 => json!(a / b),
        _ => Value::Null,
    };
    Ok(json!({
        "rate_hz": a.rate,
        "count": a.count,
        "endpoint": endpoint,
        "bridge_pair": l,
        "udp": u,
        "zenoh_alone": z,
        "ratio_one_way_estimate": both(l, u),
        "ratio_zenoh_alone_to_udp": both(z, u),
        "ratio_bridge_pair_to_zenoh_alone": both(l, z),
        "bridges_add_over_zenoh_us": { "p50": added("p50"), "p99": added("p99") },
        "iceoryx2_alone": i,
        "link_adds_over_one_machine_us": { "p50": over_local("p50"), "p99": over_local("p99") },
        "ratio_link_adds_to_udp": { "p50": over_local_ratio("p50"), "p99": over_local_ratio("p99") },
        "bridges": { "patient": pb.json(), "therapist": tb.json() },
    }))
}

/// The one-machine path the link replaces, measured right after the bridges: the probe and
/// the echo on the patient site's iceoryx2 root (another session name, no bridge, no
/// socket), as two daemons of one machine talk.
fn iceoryx2_alone(a: &BenchArgs, sites: &Sites, name: &str) -> Result<Value, String> {
    let me = std::env::current_exe().map_err(|e| e.to_string())?;
    let local = format!("{name}local");
    let s = |x: &str| x.to_string();
    let args = |site: &str| vec![s("--session"), local.clone(), s("--site"), s(site)];
    let mut echo = Proc::start(
        &sites.patient,
        "echo-local",
        &me,
        &[vec![s("echo")], args("therapist")].concat(),
    )?;
    std::thread::sleep(Duration::from_millis(300));
    let mut probe = Proc::start(
        &sites.patient,
        "probe-local",
        &me,
        &[
            vec![s("probe")],
            args("patient"),
            vec![
                s("--rate"),
                a.rate.to_string(),
                s("--count"),
                a.count.to_string(),
            ],
        ]
        .concat(),
    )?;
    report_of(&mut probe, &mut echo, a, 1.0, "the one-machine probe")
}

/// Lets `prober` run (its `a.count` probes `rounds` times over, plus 30 s), stops `echo`,
/// and returns the prober's report; names `what` when there is none.
fn report_of(
    prober: &mut Proc,
    echo: &mut Proc,
    a: &BenchArgs,
    rounds: f64,
    what: &str,
) -> Result<Value, String> {
    run_to_end(
        prober,
        Duration::from_secs_f64(rounds * a.count as f64 / a.rate + 30.0),
    );
    echo.signal(libc::SIGINT);
    echo.reap(Duration::from_secs(5));
    let report = prober.json();
    if report.is_null() {
        return Err(format!(
            "{what} gave no report: {}",
            telerehab_io::cli::first_line(&prober.stderr())
        ));
    }
    Ok(report)
}

/// zenoh's own round trip between the two sites over the same link configuration
/// (`telerehab link zping`, two ports above the bridges'), measured right after them.
fn zenoh_alone(
    a: &BenchArgs,
    sites: &Sites,
    name: &str,
    out: &std::path::Path,
    port: u16,
) -> Result<Value, String> {
    let (rate, count) = (a.rate.to_string(), a.count.to_string());
    let (mut ping, mut pong, _) = start_pair(
        sites,
        name,
        out,
        &BridgeOptions {
            lease_ms: DEFAULT_LEASE_MS,
            port: port + 2,
            transport: a.link_transport,
            insecure: false,
            observer: None,
            poll_us: Some(a.poll_us),
        },
        "zping",
        &|site| {
            let mut v = vec!["zping".to_string()];
            if site.name == crate::site::THERAPIST {
                v.push("--pong".into());
            } else {
                v.extend([
                    "--rate".into(),
                    rate.clone(),
                    "--count".into(),
                    count.clone(),
                ]);
            }
            v
        },
    )?;
    report_of(&mut ping, &mut pong, a, 1.0, "zping")
}

/// Lets `p` run until it exits, `budget` passes or an interrupt, then reaps it.
fn run_to_end(p: &mut Proc, budget: Duration) {
    let t0 = std::time::Instant::now();
    while !p.done() && t0.elapsed() < budget && !shutdown::requested() {
        std::thread::sleep(Duration::from_millis(20));
    }
    p.reap(Duration::from_secs(1));
}

/// CLI entry; returns the exit code.
pub fn cli_run(a: &BenchArgs) -> i32 {
    if let Err(e) = crate::cli::check_rate(a.rate) {
        eprintln!("telerehab link: error: {e}");
        return exit::USAGE;
    }
    match run(a) {
        Ok(v) => {
            println!("{v}");
            exit::OK
        }
        Err(e) => {
            eprintln!(
                "telerehab link: error: {}",
                telerehab_io::cli::first_line(&e)
            );
            exit::RUNTIME
        }
    }
}
