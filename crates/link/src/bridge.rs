//! The bridge of one site: iceoryx2 services <-> zenoh key expressions of the same names.
//!
//! Outbound (this site's direction): a task on zenoh's worker thread ([`crate::outbound`]),
//! woken by the site's daemon, drains the site's iceoryx2 subscribers and puts each sample,
//! byte for byte, on the zenoh key of the same name with real-time settings (express: never batched; priority real-time for the link packets;
//! congestion control drop: a stale sample is worthless and must not block the bridge).
//! Inbound (the peer's direction): zenoh delivers samples to callbacks that publish them,
//! header unchanged, on the local iceoryx2 services from zenoh's own receive thread (the
//! ports are of iceoryx2's thread-safe flavour, which joins the same services; no hand-over
//! to another thread, whose wake-up cost 30-60 us here). The daemons see
//! the same iceoryx2 services as on one machine; their loops never touch zenoh.
//!
//! The bridge checks every sample's size, protocol version, kind and session id before
//! forwarding it (either way) and counts what it drops; epoch and sequence stay the
//! receiving daemon's business (its validator), so a restarted peer is seen as one.

use std::collections::BTreeMap;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex, PoisonError, mpsc};
use std::time::Duration;

use telerehab_io::transport::wake::WakeNotifier;
use telerehab_io::transport::{self, WirePublisher, clock};
use telerehab_io::wire::{
    ControllerTelemetry, PROTOCOL_VERSION, SitePacket, WatchdogEvent, Wire, session_id,
};
use zenoh::Wait;
use zenoh::qos::{CongestionControl, Priority};

use crate::probe::Percentiles;
use crate::zconfig::LinkOptions;

/// A bridge failure; names the service, key or endpoint.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BridgeError(pub String);

impl core::fmt::Display for BridgeError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(&self.0)
    }
}
impl core::error::Error for BridgeError {}

/// Why the bridge dropped a sample instead of forwarding it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Refusal {
    /// Not exactly the payload's size.
    Size,
    /// Another protocol version.
    Version,
    /// Another message kind than the service's.
    Kind,
    /// Another session.
    Session,
}

/// Checks a sample before it crosses the link: size, version, kind and session id.
pub fn admit<T: Wire>(bytes: &[u8], session: u64) -> Result<T, Refusal> {
    let m = T::from_bytes(bytes).ok_or(Refusal::Size)?;
    let h = m.header();
    if h.version != PROTOCOL_VERSION {
        Err(Refusal::Version)
    } else if h.kind != T::KIND {
        Err(Refusal::Kind)
    } else if h.session_id != session {
        Err(Refusal::Session)
    } else {
        Ok(m)
    }
}

/// Counters of a running bridge, shared by its threads.
#[derive(Debug, Default)]
pub struct Counters {
    /// Samples put on zenoh, per key (outbound order of [`crate::site::LinkEnd::outbound`]).
    pub sent: [AtomicU64; 3],
    /// Samples published on iceoryx2, per key (inbound order).
    pub received: [AtomicU64; 3],
    /// Outbound samples dropped by [`admit`].
    pub dropped_out: AtomicU64,
    /// Inbound samples dropped by [`admit`].
    pub dropped_in: AtomicU64,
    /// zenoh puts that failed.
    pub put_failed: AtomicU64,
    /// iceoryx2 publishes that failed.
    pub publish_failed: AtomicU64,
    /// Times the peer connected.
    pub peer_up: AtomicU64,
    /// Times the peer went away.
    pub peer_down: AtomicU64,
    /// Pings sent.
    pub pings_sent: AtomicU64,
    /// Round trips of the echoed pings (ns).
    pub rtt_ns: Mutex<Vec<u64>>,
    /// One-way latencies of the peer's link packets from their stamps (ns).
    pub one_way_ns: Mutex<Vec<u64>>,
    /// This site's link packets: send stamp to zenoh put returned (ns, this site's clock).
    pub outbound_ns: Mutex<Vec<u64>>,
    /// This site's link packets forwarded right after the daemon's wake-up, and those
    /// found only at the fallback deadline.
    pub link_sent_on_wake: AtomicU64,
    /// See `link_sent_on_wake`.
    pub link_sent_on_fallback: AtomicU64,
    /// The peer's link packets: zenoh callback to iceoryx2 publish returned (ns).
    pub inbound_ns: Mutex<Vec<u64>>,
}

/// What a bridge did, for its summary (`--json` at exit).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Summary {
    /// Session name.
    pub session: String,
    /// Local site.
    pub site: String,
    /// Samples forwarded to the peer, per key.
    pub sent: BTreeMap<String, u64>,
    /// Samples forwarded from the peer, per key.
    pub received: BTreeMap<String, u64>,
    /// Outbound samples dropped (wrong size, version, kind or session).
    pub dropped_out: u64,
    /// Inbound samples dropped (wrong size, version, kind or session).
    pub dropped_in: u64,
    /// Failed zenoh puts.
    pub put_failed: u64,
    /// Failed iceoryx2 publishes.
    pub publish_failed: u64,
    /// Times the peer connected.
    pub peer_up: u64,
    /// Times the peer went away.
    pub peer_down: u64,
    /// Reconnections: times the peer connected after the first.
    pub reconnections: u64,
    /// Round trip of the bridges' own pings (every [`PING_PERIOD_MS`] ms, echoed by the
    /// peer bridge), on this bridge's clock alone (us): what the link adds both ways.
    pub rtt_us: Percentiles,
    /// Pings sent; those without an echo were lost (or in flight at the end).
    pub pings_sent: u64,
    /// One-way latency of the peer's link packets, daemon to this bridge, from their send
    /// stamps (us): only with `shared_clock` (both sites on one machine's clock).
    pub one_way_shared_clock_us: Option<Percentiles>,
    /// Time this bridge held this site's link packets: from the daemon's send stamp to the
    /// zenoh put returned (us; one site's clock, valid between hosts): the poll period, the
    /// hand-over to zenoh.
    pub outbound_us: Percentiles,
    /// Time this bridge held the peer's link packets: from zenoh's callback entered to the
    /// iceoryx2 publish returned (us), on zenoh's receive thread.
    pub inbound_us: Percentiles,
    /// This site's link packets forwarded right after a wake-up by the publisher (an
    /// iceoryx2 event), ...
    pub link_sent_on_wake: u64,
    /// ... and those found only at the fallback deadline ([`BridgeSettings::poll`]) or at
    /// the bridge's own periodic checks: a publisher that does not notify.
    pub link_sent_on_fallback: u64,
    /// The zenoh session's close did not finish within its bounded wait.
    pub close_timed_out: bool,
    /// Link handshakes that failed at this bridge: peers refused for their certificate (or
    /// for none), and handshakes that broke off ([`crate::refusals`]).
    pub handshakes_failed: u64,
    /// The same, per reason as zenoh words it.
    pub handshake_failure_reasons: std::collections::BTreeMap<String, u64>,
}

/// Closes `session` on a thread of its own; false when that takes longer than `limit`.
fn close_within(session: zenoh::Session, limit: Duration) -> bool {
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        let _ = session.close().wait();
        let _ = tx.send(());
    });
    rx.recv_timeout(limit).is_ok()
}

/// Latency samples kept per series (about 17 min at 1 kHz): a bridge runs for hours, and
/// an unbounded series would grow by 8 bytes a packet; the percentiles are of the first ones.
pub const MAX_LATENCY_SAMPLES: usize = 1 << 20;

/// Appends `x` (ns) to a latency series unless it holds [`MAX_LATENCY_SAMPLES`] already.
pub(crate) fn record(v: &Mutex<Vec<u64>>, x: u64) {
    if let Ok(mut v) = v.lock()
        && v.len() < MAX_LATENCY_SAMPLES
    {
        v.push(x);
    }
}

fn percentiles(v: &Mutex<Vec<u64>>) -> Percentiles {
    Percentiles::of_ns(&mut v.lock().map(|v| v.clone()).unwrap_or_default())
}

/// Default [`BridgeSettings::poll`] (us).
pub const DEFAULT_POLL_US: u64 = 1000;

/// Period of the bridges' round-trip pings (ms).
pub const PING_PERIOD_MS: u64 = 10;

/// A change of the link, reported while the bridge runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LinkEvent {
    /// The zenoh session is open (listening and/or connecting).
    Open,
    /// The number of connected peers changed to this.
    Peers(usize),
}

/// Bridge settings besides the zenoh configuration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BridgeSettings {
    /// Longest wait of the outbound side between two looks at its iceoryx2 subscribers. The
    /// site's daemon wakes it as soon as it published (an iceoryx2 event on the link
    /// service's name); this period is the fallback for a publisher that does not notify
    /// (at tokio's 1 ms timer granularity).
    pub poll: Duration,
    /// Both sites share this machine's CLOCK_MONOTONIC (namespaces of one machine): the
    /// one-way latency of the peer's packets is measured from their send stamps.
    pub shared_clock: bool,
    /// Send the round-trip pings ([`PING_PERIOD_MS`]). Off by default: with them on, the
    /// TLS link of zenoh 1.10.2 was reset every 0.1-0.5 s on this machine ("TX task failed:
    /// handshake not complete" in zenoh's debug log), with or without express and at any
    /// priority; without them it held.
    pub pings: bool,
}

impl Default for BridgeSettings {
    fn default() -> Self {
        Self {
            poll: Duration::from_micros(DEFAULT_POLL_US),
            shared_clock: false,
            pings: false,
        }
    }
}

pub(crate) fn be(e: impl core::fmt::Display) -> BridgeError {
    BridgeError(e.to_string())
}

/// Runs the bridge until `stop()` returns true; `on_event` sees link changes. Returns the
/// summary.
pub fn run(
    opts: &LinkOptions,
    settings: BridgeSettings,
    stop: &(dyn Fn() -> bool + Sync),
    on_event: &mut dyn FnMut(LinkEvent),
) -> Result<Summary, BridgeError> {
    opts.check().map_err(be)?;
    let config = opts.to_zenoh().map_err(be)?;
    let session = zenoh::open(config)
        .wait()
        .map_err(|e| BridgeError(format!("opening the zenoh session: {e}")))?;
    on_event(LinkEvent::Open);
    let end = &opts.end;
    let out_keys = end.outbound(opts.forwarded);
    let in_keys = end.inbound(opts.forwarded);
    let sid = session_id(end.names().session());
    let counters = Arc::new(Counters::default());

    // Inbound: zenoh callbacks publish on iceoryx2 themselves (thread-safe ports).
    let inbound = Arc::new(Mutex::new(Inbound::open(end.site(), &in_keys, sid)?));
    let mut subscribers = Vec::new();
    for (i, key) in in_keys.iter().enumerate() {
        let inbound = inbound.clone();
        let c = counters.clone();
        let shared_clock = settings.shared_clock;
        let sub = session
            .declare_subscriber(key.as_str())
            .callback(move |sample| {
                let t_cb = clock::monotonic_ns();
                let bytes = sample.payload().to_bytes();
                let mut ports = inbound.lock().unwrap_or_else(PoisonError::into_inner);
                ports.deliver(i, &bytes, sid, &c, shared_clock, t_cb);
            })
            .wait()
            .map_err(|e| BridgeError(format!("zenoh subscriber `{key}`: {e}")))?;
        subscribers.push(sub);
    }
    // The round-trip pings: the peer's pings are handed to the bridge's own thread, which
    // echoes them (a put from inside a zenoh callback, on zenoh's receive task,
    // broke the TLS link here: "TX task failed: handshake not complete", a reconnection every
    // 0.1-0.5 s); our own come back on the peer's pong key.
    let ping = PingKeys::of(end);
    let (pong_tx, pong_rx) = mpsc::sync_channel::<Vec<u8>>(64);
    subscribers.push(
        session
            .declare_subscriber(ping.their_ping.as_str())
            .callback(move |sample| {
                let _ = pong_tx.try_send(sample.payload().to_bytes().into_owned());
            })
            .wait()
            .map_err(|e| BridgeError(format!("zenoh subscriber `{}`: {e}", ping.their_ping)))?,
    );
    {
        let c = counters.clone();
        subscribers.push(
            session
                .declare_subscriber(ping.their_pong.as_str())
                .callback(move |sample| {
                    let b = sample.payload().to_bytes();
                    if b.len() == 8 {
                        let sent = u64::from_le_bytes(b[..8].try_into().unwrap_or_default());
                        let rtt = clock::monotonic_ns().saturating_sub(sent);
                        record(&c.rtt_ns, rtt);
                    }
                })
                .wait()
                .map_err(|e| BridgeError(format!("zenoh subscriber `{}`: {e}", ping.their_pong)))?,
        );
    }

    let result = supervise(
        opts, &session, &out_keys, sid, settings, &counters, &pong_rx, stop, on_event,
    );
    // No callback runs after its subscriber is undeclared; the ports go after them.
    drop(subscribers);
    drop(inbound);
    // The summary does not wait for zenoh: a close that hangs (seen once after a
    // reconnection) must not lose it. The close gets a bounded wait; the process exits
    // after it either way.
    let close_timed_out = !close_within(session, Duration::from_secs(3));
    if close_timed_out {
        eprintln!("telerehab link: the zenoh session did not close within 3 s; exiting anyway");
    }
    result?;
    let load = |a: &AtomicU64| a.load(Ordering::Relaxed);
    let (handshakes_failed, handshake_failure_reasons) = crate::refusals::failed();
    Ok(Summary {
        close_timed_out,
        handshakes_failed,
        handshake_failure_reasons,
        session: end.names().session().to_string(),
        site: end.site().to_string(),
        sent: out_keys
            .iter()
            .enumerate()
            .map(|(i, k)| (k.clone(), load(&counters.sent[i])))
            .collect(),
        received: in_keys
            .iter()
            .enumerate()
            .map(|(i, k)| (k.clone(), load(&counters.received[i])))
            .collect(),
        dropped_out: load(&counters.dropped_out),
        dropped_in: load(&counters.dropped_in),
        put_failed: load(&counters.put_failed),
        publish_failed: load(&counters.publish_failed),
        peer_up: load(&counters.peer_up),
        peer_down: load(&counters.peer_down),
        reconnections: load(&counters.peer_up).saturating_sub(1),
        rtt_us: percentiles(&counters.rtt_ns),
        pings_sent: load(&counters.pings_sent),
        outbound_us: percentiles(&counters.outbound_ns),
        link_sent_on_wake: load(&counters.link_sent_on_wake),
        link_sent_on_fallback: load(&counters.link_sent_on_fallback),
        inbound_us: percentiles(&counters.inbound_ns),
        one_way_shared_clock_us: settings
            .shared_clock
            .then(|| percentiles(&counters.one_way_ns)),
    })
}

/// The key expressions of the bridges' round-trip pings, for one site.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PingKeys {
    /// Where this bridge puts its pings.
    pub our_ping: String,
    /// Where this bridge echoes the peer's pings.
    pub our_pong: String,
    /// The peer's pings.
    pub their_ping: String,
    /// The peer's echoes of our pings.
    pub their_pong: String,
}

impl PingKeys {
    /// The keys of `end`: `telerehab/<session>/link/ping/from_<site>` and
    /// `.../link/pong/from_<site>`.
    pub fn of(end: &crate::site::LinkEnd) -> Self {
        let k =
            |what: &str, site: &str| format!("{}/link/{what}/from_{site}", end.names().prefix());
        Self {
            our_ping: k("ping", end.site()),
            our_pong: k("pong", end.site()),
            their_ping: k("ping", end.peer()),
            their_pong: k("pong", end.peer()),
        }
    }
}

/// The bridge's own thread while the outbound task ([`crate::outbound`]) forwards this
/// site's samples: the pings and their echoes, the peer count, the stop request.
#[allow(clippy::too_many_arguments)]
fn supervise(
    opts: &LinkOptions,
    session: &zenoh::Session,
    keys: &[String],
    sid: u64,
    settings: BridgeSettings,
    c: &Arc<Counters>,
    pongs: &mpsc::Receiver<Vec<u8>>,
    stop: &(dyn Fn() -> bool + Sync),
    on_event: &mut dyn FnMut(LinkEvent),
) -> Result<(), BridgeError> {
    let mut task = crate::outbound::start(opts, session, keys, sid, settings.poll, c.clone())?;
    let ping_keys = PingKeys::of(&opts.end);
    let publisher = |key: &str| {
        session
            .declare_publisher(key.to_string())
            .express(false)
            .priority(Priority::Data)
            .congestion_control(CongestionControl::Drop)
            .wait()
            .map_err(|e| BridgeError(format!("zenoh publisher `{key}`: {e}")))
    };
    let ping = publisher(&ping_keys.our_ping)?;
    let pong = publisher(&ping_keys.our_pong)?;
    let mut next_ping = 0u64;
    let mut peers = 0usize;
    let mut next_check = 0u64;
    let mut failed = None;
    while !stop() {
        if let Some(e) = task.failed() {
            failed = Some(e);
            break;
        }
        let now = clock::monotonic_ns();
        if settings.pings && peers > 0 && now >= next_ping {
            next_ping = now + PING_PERIOD_MS * 1_000_000;
            if ping.put(now.to_le_bytes().to_vec()).wait().is_ok() {
                c.pings_sent.fetch_add(1, Ordering::Relaxed);
            }
        }
        if now >= next_check {
            next_check = now + PEER_CHECK_MS * 1_000_000;
            let p = session.info().peers_zid().wait().count();
            if p != peers {
                if p > peers {
                    c.peer_up.fetch_add((p - peers) as u64, Ordering::Relaxed);
                } else {
                    c.peer_down.fetch_add((peers - p) as u64, Ordering::Relaxed);
                }
                peers = p;
                on_event(LinkEvent::Peers(p));
            }
        }
        let mut deadline = next_check;
        if settings.pings && peers > 0 {
            deadline = deadline.min(next_ping);
        }
        // Sleeps until the next check, or echoes the peer's pings as they come.
        let left = deadline.saturating_sub(clock::monotonic_ns());
        if let Ok(b) = pongs.recv_timeout(Duration::from_nanos(left)) {
            let _ = pong.put(b).wait();
        }
    }
    let ended = task.stop(Duration::from_secs(2));
    match failed {
        Some(e) => Err(e),
        None => ended,
    }
}

/// Period of the bridge's look at the number of connected peers (ms), which is also the
/// longest it takes to see a stop request.
pub const PEER_CHECK_MS: u64 = 20;

/// The iceoryx2 side of one inbound key.
enum InPort {
    Link(WirePublisher<SitePacket, Relay>),
    Events(WirePublisher<WatchdogEvent, Relay>),
    Telemetry(WirePublisher<ControllerTelemetry, Relay>),
}

fn forward<T: Wire>(
    p: &mut WirePublisher<T, Relay>,
    bytes: &[u8],
    sid: u64,
    c: &Counters,
    i: usize,
    one_way: bool,
) {
    match admit::<T>(bytes, sid) {
        // The header crosses unchanged: the daemon validates epoch and sequence.
        Ok(m) => match p.publish_raw(&m) {
            Ok(()) if one_way => {
                c.received[i].fetch_add(1, Ordering::Relaxed);
                let ow = clock::monotonic_ns().saturating_sub(m.header().stamp_ns);
                record(&c.one_way_ns, ow);
            }
            Ok(()) => {
                c.received[i].fetch_add(1, Ordering::Relaxed);
            }
            Err(_) => {
                c.publish_failed.fetch_add(1, Ordering::Relaxed);
            }
        },
        Err(_) => {
            c.dropped_in.fetch_add(1, Ordering::Relaxed);
        }
    }
}

/// The inbound ports' flavour ([`transport::ThreadSafeIpc`]): they are used from zenoh's
/// callbacks, which may run on any of zenoh's receive threads; the daemon's subscribers see
/// the same services.
type Relay = transport::ThreadSafeIpc;

/// The inbound side: the local publishers of the peer's keys (inbound order) and the
/// wake-ups of whoever waits on the peer's link service.
struct Inbound {
    ports: Vec<InPort>,
    wakes: Vec<WakeNotifier<Relay>>,
    // Last: ports go before their node.
    _node: transport::Node<Relay>,
}

impl Inbound {
    fn open(site: &str, keys: &[String], sid: u64) -> Result<Self, BridgeError> {
        let node = transport::node_of::<Relay>(&format!("telerehab-link-in-{site}")).map_err(be)?;
        // Wakes a waiter on the peer's link service (a tool such as `echo`; the daemon is
        // clocked by its device and reads the peer's packets at its next iteration).
        let mut wakes = Vec::new();
        for key in keys.iter().filter(|k| k.contains("/link/")) {
            wakes.push(WakeNotifier::new(&node, key).map_err(be)?);
        }
        let mut ports = Vec::new();
        for key in keys {
            ports.push(if key.contains("/link/") {
                InPort::Link(WirePublisher::new(&node, key, sid).map_err(be)?)
            } else if key.ends_with("/events") {
                InPort::Events(WirePublisher::new(&node, key, sid).map_err(be)?)
            } else {
                InPort::Telemetry(WirePublisher::new(&node, key, sid).map_err(be)?)
            });
        }
        Ok(Self {
            ports,
            wakes,
            _node: node,
        })
    }

    /// Publishes the peer's sample `bytes` of inbound key `i` (entered zenoh's callback at
    /// `t_cb`, monotonic ns).
    fn deliver(
        &mut self,
        i: usize,
        bytes: &[u8],
        sid: u64,
        c: &Counters,
        one_way: bool,
        t_cb: u64,
    ) {
        match self.ports.get_mut(i) {
            Some(InPort::Link(p)) => {
                forward(p, bytes, sid, c, i, one_way);
                self.wakes.iter_mut().for_each(WakeNotifier::notify);
                record(&c.inbound_ns, clock::monotonic_ns().saturating_sub(t_cb));
            }
            Some(InPort::Events(p)) => forward(p, bytes, sid, c, i, false),
            Some(InPort::Telemetry(p)) => forward(p, bytes, sid, c, i, false),
            None => {
                c.dropped_in.fetch_add(1, Ordering::Relaxed);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use telerehab_io::wire::{Header, kind};

    fn packet(sid: u64) -> SitePacket {
        SitePacket {
            header: Header {
                version: PROTOCOL_VERSION,
                kind: kind::SITE_PACKET,
                session_id: sid,
                epoch: 7,
                seq: 41,
                stamp_ns: 123_456_789,
                reserved: 0,
            },
            dof: 1,
            ..Default::default()
        }
    }

    #[test]
    fn admit_keeps_the_header_and_drops_foreign_samples() {
        let sid = session_id("s");
        let p = packet(sid);
        let got = admit::<SitePacket>(p.as_bytes(), sid).unwrap();
        assert_eq!(
            got.header, p.header,
            "epoch, sequence and stamp cross unchanged"
        );
        assert_eq!(
            admit::<SitePacket>(p.as_bytes(), session_id("other")),
            Err(Refusal::Session)
        );
        assert_eq!(
            admit::<SitePacket>(&p.as_bytes()[1..], sid),
            Err(Refusal::Size)
        );
        let mut v = p;
        v.header.version = 9;
        assert_eq!(
            admit::<SitePacket>(v.as_bytes(), sid),
            Err(Refusal::Version)
        );
        // A watchdog event of the same size would still carry the wrong kind.
        let mut k = p;
        k.header.kind = kind::WATCHDOG_EVENT;
        assert_eq!(admit::<SitePacket>(k.as_bytes(), sid), Err(Refusal::Kind));
    }
}
