//! The `telerehab link` command line (the `telerehab-link` binary): `bridge`, `certs`, the
//! latency probes `probe`, `echo` and `zping`, and the `session` and `bench` runners.

use std::path::PathBuf;
use std::time::Duration;

use clap::{Args, Parser, Subcommand};
use telerehab_io::cli::{EXIT_CODES_HELP, exit};
use telerehab_io::transport::shutdown;

use crate::bridge::{self, BridgeSettings, LinkEvent};
use crate::certs;
use crate::probe;
use crate::site::{Forwarded, LinkEnd, PATIENT, THERAPIST};
use crate::zconfig::{DEFAULT_LEASE_MS, DEFAULT_RETRY_MS, LinkOptions, Security, TlsFiles};

/// telerehab link: the site link between two machines, over zenoh with mutual TLS
///
/// One `bridge` per site forwards the session's site-link services (link packets, events,
/// optionally telemetry) between the site's iceoryx2 services and zenoh. `certs` makes a
/// clinic CA and the site certificates. `probe` and `echo` measure the link's latency through
/// the bridges, `zping` zenoh's own without them, `bench` all of them against UDP.
///
/// zenoh runs on one thread in these processes (every zenoh runtime handed over to one
/// receive worker: no thread hand-over on a sample's path); a `ZENOH_RUNTIME` set in the
/// environment (zenoh's RON syntax) replaces that layout.
#[derive(Debug, Parser)]
#[command(name = "telerehab link", version, verbatim_doc_comment, after_help = EXIT_CODES_HELP)]
pub struct Cli {
    /// The subcommand.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run the bridge of one site until SIGINT/SIGTERM.
    #[command(after_help = EXIT_CODES_HELP)]
    Bridge(BridgeArgs),
    /// Create a clinic CA (or reuse the one in --out) and site certificates signed by it.
    #[command(after_help = EXIT_CODES_HELP)]
    Certs(CertsArgs),
    /// Send link packets at a fixed rate and time the echoes of the other site's `echo`.
    #[command(after_help = EXIT_CODES_HELP)]
    Probe(ProbeArgs),
    /// Echo the peer's probe packets back (run on the other site than `probe`).
    #[command(after_help = EXIT_CODES_HELP)]
    Echo(EchoArgs),
    /// A whole simulated session with the two sites in two network namespaces (each with
    /// its own iceoryx2 root) bridged over mutual TLS: `telerehab session --link zenoh`.
    #[command(after_help = EXIT_CODES_HELP)]
    Session(crate::session::LinkSessionArgs),
    /// Measure the bridge pair's latency across two network namespaces against a plain UDP
    /// echo across the same veth (one JSON object).
    #[command(after_help = EXIT_CODES_HELP)]
    Bench(crate::bench::BenchArgs),
    /// zenoh's own round trip over the bridges' link configuration, without iceoryx2 or the
    /// bridges (`--pong` on the other site); `bench` runs it after the bridge pair.
    #[command(after_help = EXIT_CODES_HELP)]
    Zping(crate::zping::ZpingArgs),
}

/// The session and the local site.
#[derive(Debug, Clone, Args)]
pub struct SiteArgs {
    /// Session name (the daemons' `session`).
    #[arg(long)]
    pub session: String,
    /// The local site: patient or therapist.
    #[arg(long)]
    pub site: String,
}

/// `telerehab link bridge`.
#[derive(Debug, Clone, Args)]
pub struct BridgeArgs {
    /// The session and the local site.
    #[command(flatten)]
    pub site: SiteArgs,
    /// Listen on this endpoint, e.g. tls/0.0.0.0:7447 (repeatable).
    #[arg(long)]
    pub listen: Vec<String>,
    /// Connect to this endpoint, e.g. tls/clinic.example.org:7447 (repeatable; retried).
    #[arg(long)]
    pub connect: Vec<String>,
    /// The clinic CA certificate (PEM).
    #[arg(long)]
    pub ca: Option<PathBuf>,
    /// This site's certificate (PEM), signed by the CA.
    #[arg(long)]
    pub cert: Option<PathBuf>,
    /// This site's private key (PEM).
    #[arg(long)]
    pub key: Option<PathBuf>,
    /// Accepted common name of the peer's certificate (repeatable); default
    /// `<peer site>.<session>`.
    #[arg(long)]
    pub peer_cn: Vec<String>,
    /// Common name of a remote observer (dashboard) allowed to subscribe to this site's
    /// events and telemetry (repeatable).
    #[arg(long)]
    pub observer_cn: Vec<String>,
    /// Forward this site's telemetry too.
    #[arg(long)]
    pub telemetry: bool,
    /// Plain TCP without authentication or encryption (tcp/ endpoints). Tests only.
    #[arg(long)]
    pub insecure: bool,
    /// Link lease (ms): a silent link is dropped after this long, then reconnected.
    #[arg(long, default_value_t = DEFAULT_LEASE_MS)]
    pub lease_ms: u64,
    /// Longest wait (us) between two looks at the local iceoryx2 services: the site's
    /// daemon wakes the bridge when it publishes, this is the fallback for publishers that
    /// do not notify (rounded up to tokio's 1 ms timer granularity).
    #[arg(long, default_value_t = bridge::DEFAULT_POLL_US)]
    pub poll_us: u64,
    /// Both sites share this machine's clock (namespaces of one machine): also measure the
    /// peer's packets' one-way latency from their send stamps.
    #[arg(long)]
    pub shared_clock: bool,
    /// Measure the round trip with pings echoed by the peer bridge every 10 ms (`rtt_us`).
    /// Experimental: with zenoh 1.10.2 they made the TLS link reset repeatedly here.
    #[arg(long)]
    pub pings: bool,
    /// Hold a CPU wake-up latency request (us, 0..=1000000) while the bridge runs (PM QoS,
    /// /dev/cpu_dma_latency; root): idle CPUs wake within it. 0 makes them poll instead of
    /// halting, at full power: on a virtual machine that removes the cost of waking a
    /// halted vCPU (tens of us) from each of the link's hand-overs between threads.
    #[arg(long, value_name = "US", value_parser = telerehab_io::transport::cpu_latency::flag_parser())]
    pub cpu_latency_us: Option<u32>,
    /// Print the summary as one JSON object on stdout at exit.
    #[arg(long)]
    pub json: bool,
}

/// `telerehab link certs`.
#[derive(Debug, Clone, Args)]
pub struct CertsArgs {
    /// Output directory; a CA already there (ca.pem, ca.key) is reused.
    #[arg(long)]
    pub out: PathBuf,
    /// Session name: makes `patient.<session>` and `therapist.<session>` certificates.
    #[arg(long, required_unless_present = "name")]
    pub session: Option<String>,
    /// Common name of a certificate to make instead (repeatable), e.g. an observer's.
    #[arg(long)]
    pub name: Vec<String>,
    /// Host name or IP address the certificates are valid for (repeatable): what the
    /// connecting site's --connect names. Default: localhost and 127.0.0.1.
    #[arg(long)]
    pub san: Vec<String>,
}

/// `telerehab link probe`.
#[derive(Debug, Clone, Args)]
pub struct ProbeArgs {
    /// The session and the local site.
    #[command(flatten)]
    pub site: SiteArgs,
    /// Probe rate (Hz).
    #[arg(long, default_value_t = 1000.0)]
    pub rate: f64,
    /// Number of probes.
    #[arg(long, default_value_t = 5000)]
    pub count: u64,
    /// Probes published back to back at each tick, with one wake-up of the bridge after
    /// them (1..=1000), as a daemon catching up after a stall would: the bridge must carry
    /// the burst whole.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..=1000))]
    pub burst: u64,
    /// Also probe a UDP echo at this address (`telerehab link echo --udp` on the other
    /// site), after the link probe: the raw network hop for comparison.
    #[arg(long)]
    pub udp: Option<std::net::SocketAddr>,
}

/// `telerehab link echo`.
#[derive(Debug, Clone, Args)]
pub struct EchoArgs {
    /// The session and the local site.
    #[command(flatten)]
    pub site: SiteArgs,
    /// Also run a UDP echo bound to this address.
    #[arg(long)]
    pub udp: Option<std::net::SocketAddr>,
}

/// `--rate` of the probes: finite, above 0 and at most 20 kHz.
pub fn check_rate(rate: f64) -> Result<(), String> {
    if rate.is_finite() && rate > 0.0 && rate <= 20_000.0 {
        Ok(())
    } else {
        Err(format!("--rate {rate}: expected 0 < rate <= 20000 Hz"))
    }
}

fn fail(code: i32, msg: &str) -> i32 {
    eprintln!(
        "telerehab link: error: {}",
        telerehab_io::cli::first_line(msg)
    );
    code
}

impl BridgeArgs {
    /// The link options these flags describe; a usage error names the flag.
    pub fn options(&self) -> Result<LinkOptions, String> {
        let end = LinkEnd::new(&self.site.session, &self.site.site)?;
        let security = if self.insecure {
            if self.ca.is_some() || self.cert.is_some() || self.key.is_some() {
                return Err("--insecure: no --ca, --cert or --key with a plaintext link".into());
            }
            Security::Insecure
        } else {
            let need = |p: &Option<PathBuf>, flag: &str| {
                p.clone()
                    .ok_or_else(|| format!("{flag}: required for a TLS link (or --insecure)"))
            };
            let peer_common_names = if self.peer_cn.is_empty() {
                vec![end.common_name(end.peer())]
            } else {
                self.peer_cn.clone()
            };
            Security::Tls {
                files: TlsFiles {
                    ca: need(&self.ca, "--ca")?,
                    cert: need(&self.cert, "--cert")?,
                    key: need(&self.key, "--key")?,
                },
                peer_common_names,
                observer_common_names: self.observer_cn.clone(),
            }
        };
        Ok(LinkOptions {
            end,
            listen: self.listen.clone(),
            connect: self.connect.clone(),
            security,
            forwarded: Forwarded {
                telemetry: self.telemetry,
            },
            lease_ms: self.lease_ms,
            retry_ms: DEFAULT_RETRY_MS,
        })
    }
}

/// Runs a parsed command; returns the exit code.
pub fn run(cli: &Cli) -> i32 {
    match &cli.command {
        Command::Bridge(a) => run_bridge(a),
        Command::Certs(a) => run_certs(a),
        Command::Probe(a) => run_probe(a),
        Command::Echo(a) => run_echo(a),
        Command::Session(a) => crate::session::cli_run(a),
        Command::Bench(a) => crate::bench::cli_run(a),
        Command::Zping(a) => run_zping(a),
    }
}

fn run_bridge(a: &BridgeArgs) -> i32 {
    let opts = match a.options() {
        Ok(o) => o,
        Err(e) => return fail(exit::USAGE, &e),
    };
    if let Err(e) = opts.check() {
        return fail(exit::USAGE, &e.0);
    }
    if a.insecure {
        eprintln!(
            "telerehab link: warning: --insecure: the link is plain TCP, unauthenticated and \
             unencrypted; anyone on the network can read and inject packets"
        );
    }
    // zenoh's own diagnostics (closed links, ...) on stderr, RUST_LOG=debug for more; the
    // refused handshakes counted whatever RUST_LOG says.
    crate::refusals::init();
    shutdown::install();
    // Held for the bridge's run; the kernel drops it when the process exits.
    let _cpu_latency = match telerehab_io::transport::cpu_latency::hold_flag(a.cpu_latency_us) {
        Ok(r) => r,
        Err(e) => return fail(exit::RUNTIME, &e),
    };
    let settings = BridgeSettings {
        poll: Duration::from_micros(a.poll_us.max(1)),
        shared_clock: a.shared_clock,
        pings: a.pings,
    };
    let mut on_event = |e: LinkEvent| match e {
        LinkEvent::Open => eprintln!(
            "telerehab link: {} site of session `{}`: zenoh open (listen {:?}, connect {:?})",
            opts.end.site(),
            opts.end.names().session(),
            opts.listen,
            opts.connect
        ),
        LinkEvent::Peers(n) => eprintln!("telerehab link: peers connected: {n}"),
    };
    match bridge::run(&opts, settings, &shutdown::requested, &mut on_event) {
        Ok(s) => {
            if a.json {
                println!("{}", serde_json::to_string(&s).unwrap_or_default());
            } else {
                eprintln!(
                    "telerehab link: sent {:?}, received {:?}, dropped {} out / {} in",
                    s.sent, s.received, s.dropped_out, s.dropped_in
                );
            }
            exit::OK
        }
        Err(e) => fail(exit::RUNTIME, &e.0),
    }
}

fn run_zping(a: &crate::zping::ZpingArgs) -> i32 {
    if let Err(e) = check_rate(a.rate) {
        return fail(exit::USAGE, &e);
    }
    let opts = match a.link.options() {
        Ok(o) => o,
        Err(e) => return fail(exit::USAGE, &e),
    };
    if a.link.insecure {
        eprintln!("telerehab link: warning: --insecure: plain TCP, unauthenticated");
    }
    crate::refusals::init();
    shutdown::install();
    if a.pong {
        match crate::zping::pong(&opts, &shutdown::requested) {
            Ok(n) => {
                eprintln!("telerehab link zping --pong: {n} echoed");
                exit::OK
            }
            Err(e) => fail(exit::RUNTIME, &e),
        }
    } else {
        match crate::zping::ping(&opts, a.rate, a.count, &shutdown::requested) {
            Ok(r) => {
                println!("{}", serde_json::json!({ "rate_hz": a.rate, "zenoh": r }));
                exit::OK
            }
            Err(e) => fail(exit::RUNTIME, &e),
        }
    }
}

fn run_certs(a: &CertsArgs) -> i32 {
    let names = if !a.name.is_empty() {
        a.name.clone()
    } else {
        let s = a.session.clone().unwrap_or_default();
        match LinkEnd::new(&s, PATIENT) {
            Ok(end) => vec![end.common_name(PATIENT), end.common_name(THERAPIST)],
            Err(e) => return fail(exit::USAGE, &e),
        }
    };
    let sans = if a.san.is_empty() {
        vec!["localhost".to_string(), "127.0.0.1".to_string()]
    } else {
        a.san.clone()
    };
    let ca = match certs::ca(&a.out) {
        Ok(c) => c,
        Err(e) => return fail(exit::RUNTIME, &e.0),
    };
    for n in &names {
        match certs::site(&a.out, n, &sans, &ca) {
            Ok(w) => println!("{}: {} {}", w.name, w.cert.display(), w.key.display()),
            Err(e) => return fail(exit::RUNTIME, &e.0),
        }
    }
    println!("ca: {}", a.out.join("ca.pem").display());
    exit::OK
}

fn run_probe(a: &ProbeArgs) -> i32 {
    let end = match LinkEnd::new(&a.site.session, &a.site.site) {
        Ok(e) => e,
        Err(e) => return fail(exit::USAGE, &e),
    };
    if let Err(e) = check_rate(a.rate) {
        return fail(exit::USAGE, &e);
    }
    shutdown::install();
    let link = match probe::probe(
        &end,
        a.rate,
        a.count,
        a.burst,
        Duration::from_millis(500),
        &shutdown::requested,
    ) {
        Ok(r) => r,
        Err(e) => return fail(exit::RUNTIME, &e),
    };
    let udp = match a.udp {
        Some(to) => match probe::udp_probe(to, a.rate, a.count) {
            Ok(r) => Some(r),
            Err(e) => return fail(exit::RUNTIME, &e),
        },
        None => None,
    };
    println!(
        "{}",
        serde_json::json!({ "rate_hz": a.rate, "link": link, "udp": udp })
    );
    exit::OK
}

fn run_echo(a: &EchoArgs) -> i32 {
    let end = match LinkEnd::new(&a.site.session, &a.site.site) {
        Ok(e) => e,
        Err(e) => return fail(exit::USAGE, &e),
    };
    shutdown::install();
    let udp = a
        .udp
        .map(|bind| std::thread::spawn(move || probe::udp_echo(bind, &shutdown::requested)));
    let r = probe::echo(&end, &shutdown::requested);
    if let Some(h) = udp {
        match h.join() {
            Ok(Err(e)) => return fail(exit::RUNTIME, &e),
            Err(_) => return fail(exit::RUNTIME, "udp echo thread panicked"),
            Ok(Ok(_)) => {}
        }
    }
    match r {
        Ok(c) => {
            eprintln!(
                "telerehab link echo: {} echoed, {} header mismatches",
                c.echoed, c.header_mismatches
            );
            exit::OK
        }
        Err(e) => fail(exit::RUNTIME, &e),
    }
}
