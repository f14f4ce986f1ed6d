//! `telerehab link zping`: zenoh's own round trip over the bridges' link configuration (same
//! protocol, mutual TLS, access control and real-time QoS: express, priority real-time, drop
//! on congestion), without iceoryx2 and without the bridges. `telerehab link bench` runs it
//! after the bridge pair, so that one run separates what zenoh costs from what the bridges
//! add on top of it.
//!
//! The patient side puts a link-packet-sized payload (sequence, send stamp) on its ping key
//! at a fixed rate; the therapist side (`--pong`) puts each one back on its pong key from
//! inside zenoh's subscriber callback (zenoh's own ping-pong pattern); the patient side times
//! the echoes on its own clock and reports half the round trip as the one-way estimate.

use std::sync::{Arc, Mutex};
use std::time::Duration;

use clap::Args;
use telerehab_io::transport::clock;
use telerehab_io::wire::SitePacket;
use zenoh::Wait;
use zenoh::qos::{CongestionControl, Priority};

use crate::bridge::PingKeys;
use crate::cli::BridgeArgs;
use crate::probe::ProbeReport;
use crate::zconfig::LinkOptions;

/// `telerehab link zping`.
#[derive(Debug, Clone, Args)]
pub struct ZpingArgs {
    /// The link, as for `bridge` (its `--telemetry`, `--poll-us`, `--pings` and
    /// `--shared-clock` do nothing here).
    #[command(flatten)]
    pub link: BridgeArgs,
    /// Echo the peer's pings (the other site) instead of sending them; runs until
    /// SIGINT/SIGTERM.
    #[arg(long)]
    pub pong: bool,
    /// Ping rate (Hz).
    #[arg(long, default_value_t = 1000.0)]
    pub rate: f64,
    /// Number of pings.
    #[arg(long, default_value_t = 5000)]
    pub count: u64,
}

/// Bytes of a ping: a link packet's, so that zenoh carries what the bridges carry.
const PING_BYTES: usize = core::mem::size_of::<SitePacket>();

fn express(s: &zenoh::Session, key: &str) -> Result<zenoh::pubsub::Publisher<'static>, String> {
    s.declare_publisher(key.to_string())
        .express(true)
        .priority(Priority::RealTime)
        .congestion_control(CongestionControl::Drop)
        .wait()
        .map_err(|e| format!("zenoh publisher `{key}`: {e}"))
}

/// Waits until the session sees a peer (or `stop`, or 30 s); says so on stderr.
fn wait_for_peer(s: &zenoh::Session, stop: &dyn Fn() -> bool) -> Result<(), String> {
    let t0 = std::time::Instant::now();
    while s.info().peers_zid().wait().count() == 0 {
        if stop() || t0.elapsed() > Duration::from_secs(30) {
            return Err("no peer within 30 s".into());
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    eprintln!("telerehab link: peers connected: 1");
    Ok(())
}

fn open(opts: &LinkOptions) -> Result<zenoh::Session, String> {
    opts.check().map_err(|e| e.0)?;
    let s = zenoh::open(opts.to_zenoh().map_err(|e| e.0)?)
        .wait()
        .map_err(|e| format!("opening the zenoh session: {e}"))?;
    eprintln!(
        "telerehab link: {} site of session `{}`: zenoh open (listen {:?}, connect {:?})",
        opts.end.site(),
        opts.end.names().session(),
        opts.listen,
        opts.connect
    );
    Ok(s)
}

/// The echo side: puts every ping of the peer back from zenoh's callback until `stop`;
/// returns the number echoed.
pub fn pong(opts: &LinkOptions, stop: &dyn Fn() -> bool) -> Result<u64, String> {
    let s = open(opts)?;
    let keys = PingKeys::of(&opts.end);
    let publisher = express(&s, &keys.our_pong)?;
    let echoed = Arc::new(std::sync::atomic::AtomicU64::new(0));
    let n = echoed.clone();
    let _sub = s
        .declare_subscriber(keys.their_ping.as_str())
        .callback(move |sample| {
            let b = sample.payload().to_bytes();
            if publisher.put(b.into_owned()).wait().is_ok() {
                n.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            }
        })
        .wait()
        .map_err(|e| format!("zenoh subscriber `{}`: {e}", keys.their_ping))?;
    wait_for_peer(&s, stop)?;
    while !stop() {
        std::thread::sleep(Duration::from_millis(20));
    }
    drop(_sub);
    let _ = s.close().wait();
    Ok(echoed.load(std::sync::atomic::Ordering::Relaxed))
}

/// The ping side: `count` pings at `rate_hz` after a 0.5 s warm-up, then 0.5 s for the
/// last echoes.
pub fn ping(
    opts: &LinkOptions,
    rate_hz: f64,
    count: u64,
    stop: &dyn Fn() -> bool,
) -> Result<ProbeReport, String> {
    clock::tighten_timer_slack();
    let s = open(opts)?;
    let keys = PingKeys::of(&opts.end);
    let publisher = express(&s, &keys.our_ping)?;
    let rtt: Arc<Mutex<Vec<u64>>> = Arc::new(Mutex::new(Vec::with_capacity(count as usize)));
    let r = rtt.clone();
    let sub = s
        .declare_subscriber(keys.their_pong.as_str())
        .callback(move |sample| {
            let b = sample.payload().to_bytes();
            if b.len() == PING_BYTES {
                let t = clock::monotonic_ns();
                let stamp = u64::from_le_bytes(b[8..16].try_into().unwrap_or([0; 8]));
                if stamp > 0
                    && stamp <= t
                    && let Ok(mut v) = r.lock()
                {
                    v.push(t - stamp);
                }
            }
        })
        .wait()
        .map_err(|e| format!("zenoh subscriber `{}`: {e}", keys.their_pong))?;
    wait_for_peer(&s, stop)?;
    let period = (1e9 / rate_hz) as u64;
    let mut next = clock::monotonic_ns() + 500_000_000;
    clock::sleep_until(next, stop);
    let mut sent = 0u64;
    for i in 0..count {
        if stop() {
            break;
        }
        let mut msg = vec![0u8; PING_BYTES];
        msg[..8].copy_from_slice(&i.to_le_bytes());
        msg[8..16].copy_from_slice(&clock::monotonic_ns().to_le_bytes());
        if publisher.put(msg).wait().is_ok() {
            sent += 1;
        }
        next += period;
        clock::sleep_until(next, stop);
    }
    clock::sleep_until(clock::monotonic_ns() + 500_000_000, stop);
    drop(sub);
    let _ = s.close().wait();
    let rtt = rtt.lock().map(|v| v.clone()).unwrap_or_default();
    Ok(ProbeReport::of_round_trips(sent, rtt))
}
