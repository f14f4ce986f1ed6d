//! Latency probes across the link (for the benchmark and the namespace tests, not for
//! therapy): `probe` publishes link packets at a fixed rate on this site's iceoryx2 link
//! service and times the echoes that `echo` (on the other site) sends back on the peer's
//! link service, through both bridges. A plain UDP echo over the same network path gives the
//! raw hop to compare with.
//!
//! The sites need not share a clock: the round trip is measured on the probe's clock alone
//! and the one-way latency is reported as an estimate (half the round trip). When both ends
//! do share `CLOCK_MONOTONIC` (two network namespaces of one machine), the echo's arrival
//! stamp also gives the measured one-way latency, reported separately under its own name.

use std::net::{SocketAddr, UdpSocket};
use std::time::Duration;

use telerehab_io::transport::wake::{Wake, WakeListener, WakeNotifier};
use telerehab_io::transport::{self, WirePublisher, WireSubscriber, clock};
use telerehab_io::wire::{RejectCounters, SitePacket, Validator, packet_channel, session_id};

use crate::site::LinkEnd;

/// Percentiles of a set of latencies (us).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Percentiles {
    /// Median (us).
    pub p50: f64,
    /// 99th percentile (us).
    pub p99: f64,
    /// Largest (us).
    pub max: f64,
    /// Number of samples.
    pub n: usize,
}

impl Percentiles {
    /// The percentiles of `v` (ns), in us; zeros when empty.
    pub fn of_ns(v: &mut [u64]) -> Self {
        if v.is_empty() {
            return Self {
                p50: 0.0,
                p99: 0.0,
                max: 0.0,
                n: 0,
            };
        }
        v.sort_unstable();
        let at = |q: f64| v[((v.len() - 1) as f64 * q).round() as usize] as f64 / 1e3;
        Self {
            p50: at(0.5),
            p99: at(0.99),
            max: at(1.0),
            n: v.len(),
        }
    }
}

/// What one probe run measured.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ProbeReport {
    /// Probes sent.
    pub sent: u64,
    /// Echoes received.
    pub echoed: u64,
    /// Probes without an echo by the end of the run.
    pub lost: u64,
    /// Round trip on the probe's own clock (us).
    pub rtt_us: Percentiles,
    /// One-way estimate, half the round trip (us): valid whatever the clocks.
    pub one_way_estimate_us: Percentiles,
    /// One-way latency from the echo's arrival stamp (us): meaningful only when both ends
    /// share one clock (namespaces of one machine); `None` for the UDP probe.
    pub one_way_shared_clock_us: Option<Percentiles>,
    /// The echoes as the daemons' validator sees them (session, epoch, sequence): a link
    /// that rewrote, lost, duplicated or reordered packets shows here.
    pub validator: RejectCounters,
    /// Sequence of the last probe echoed (recovery after a cut).
    pub last_echoed_seq: u64,
    /// Longest time without an echo while probes were being sent (ms).
    pub max_silence_ms: f64,
}

impl ProbeReport {
    /// The report of `sent` probes whose echoes came back after the round trips `rtt` (ns);
    /// the one-way estimate is half of each.
    pub fn of_round_trips(sent: u64, mut rtt: Vec<u64>) -> Self {
        let echoed = rtt.len() as u64;
        let mut half: Vec<u64> = rtt.iter().map(|r| r / 2).collect();
        Self {
            sent,
            echoed,
            lost: sent.saturating_sub(echoed),
            rtt_us: Percentiles::of_ns(&mut rtt),
            one_way_estimate_us: Percentiles::of_ns(&mut half),
            one_way_shared_clock_us: None,
            validator: RejectCounters::default(),
            last_echoed_seq: echoed.saturating_sub(1),
            max_silence_ms: 0.0,
        }
    }
}

// Echo payload layout: velocity[0] = probe sequence, velocity[1] = probe send stamp (ns),
// velocity[2] = echo arrival stamp (ns, the echo's clock). f64 holds integers below 2^53
// exactly (104 days of nanoseconds).

/// Sends `count` probes from site `end.site()`, `burst` back to back at each tick of
/// `rate_hz` (one wake-up of the bridge per tick), and times the echoes; waits `drain`
/// after the last one. Stops early when `stop()` is true.
pub fn probe(
    end: &LinkEnd,
    rate_hz: f64,
    count: u64,
    burst: u64,
    drain: Duration,
    stop: &dyn Fn() -> bool,
) -> Result<ProbeReport, String> {
    clock::tighten_timer_slack();
    let n = end.names();
    let sid = session_id(n.session());
    let node = transport::node("telerehab-link-probe").map_err(|e| e.to_string())?;
    let mut out = WirePublisher::<SitePacket>::new(&node, &n.link(end.site()), sid)
        .map_err(|e| e.to_string())?;
    let mut back = WireSubscriber::<SitePacket>::new(&node, &n.link(end.peer()), sid, u64::MAX)
        .map_err(|e| e.to_string())?;
    // As a daemon: wake the bridge after each probe; be woken by it for each echo.
    let mut out_wake = WakeNotifier::new(&node, &n.link(end.site())).map_err(|e| e.to_string())?;
    let back_wake = WakeListener::new(&node, &n.link(end.peer())).map_err(|e| e.to_string())?;
    let period = (1e9 / rate_hz) as u64;
    let mut rtt = Vec::with_capacity(count as usize);
    let mut one_way = Vec::with_capacity(count as usize);
    let mut validator = Validator::new(sid, u64::MAX);
    let mut last_echoed_seq = 0u64;
    let mut sent = 0u64;
    let start = clock::monotonic_ns();
    let mut last_echo_ns = start;
    let mut max_silence_ns = 0u64;
    let mut next = start;
    let mut end_ns = u64::MAX;
    while !stop() {
        let now = clock::monotonic_ns();
        if sent < count && now >= next {
            for _ in 0..burst.max(1).min(count - sent) {
                let p = SitePacket {
                    dof: 1,
                    channel: packet_channel::VELOCITY,
                    velocity: [sent as f64, 0.0, 0.0, 0.0, 0.0, 0.0],
                    ..Default::default()
                };
                let _ = out.publish(&p);
                sent += 1;
            }
            out_wake.notify();
            next += period;
            if sent == count {
                end_ns = now + drain.as_nanos() as u64;
            }
        }
        while let Some(e) = back.receive_raw().map_err(|e| e.to_string())? {
            let t = clock::monotonic_ns();
            let _ = validator.check(&e, t);
            max_silence_ns = max_silence_ns.max(t - last_echo_ns);
            last_echo_ns = t;
            last_echoed_seq = e.velocity[0] as u64;
            let stamp = e.velocity[1] as u64;
            let arrived = e.velocity[2] as u64;
            if stamp >= start && stamp <= t {
                rtt.push(t - stamp);
                one_way.push(arrived.saturating_sub(stamp));
            }
        }
        if sent < count {
            max_silence_ns = max_silence_ns.max(now.saturating_sub(last_echo_ns));
        }
        if now >= end_ns {
            break;
        }
        let deadline = if sent < count { next } else { end_ns };
        if back_wake.wait_until(deadline, stop) == Wake::Interrupted {
            break;
        }
    }
    Ok(ProbeReport {
        one_way_shared_clock_us: Some(Percentiles::of_ns(&mut one_way)),
        validator: validator.counters(),
        last_echoed_seq,
        max_silence_ms: max_silence_ns as f64 / 1e6,
        ..ProbeReport::of_round_trips(sent, rtt)
    })
}

/// What an echo did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EchoCount {
    /// Probes echoed.
    pub echoed: u64,
    /// Probes whose header sequence differed from the sequence in their payload.
    pub header_mismatches: u64,
}

/// Echoes every probe arriving at site `end.site()` (from the peer) back to the peer, until
/// `stop()`.
pub fn echo(end: &LinkEnd, stop: &dyn Fn() -> bool) -> Result<EchoCount, String> {
    clock::tighten_timer_slack();
    let n = end.names();
    let sid = session_id(n.session());
    let node = transport::node("telerehab-link-echo").map_err(|e| e.to_string())?;
    let mut inb = WireSubscriber::<SitePacket>::new(&node, &n.link(end.peer()), sid, u64::MAX)
        .map_err(|e| e.to_string())?;
    let mut out = WirePublisher::<SitePacket>::new(&node, &n.link(end.site()), sid)
        .map_err(|e| e.to_string())?;
    let mut out_wake = WakeNotifier::new(&node, &n.link(end.site())).map_err(|e| e.to_string())?;
    let in_wake = WakeListener::new(&node, &n.link(end.peer())).map_err(|e| e.to_string())?;
    let mut c = EchoCount {
        echoed: 0,
        header_mismatches: 0,
    };
    while !stop() {
        while let Some(p) = inb.receive_raw().map_err(|e| e.to_string())? {
            let t = clock::monotonic_ns();
            if p.header.seq != p.velocity[0] as u64 {
                c.header_mismatches += 1;
            }
            let mut e = p;
            e.velocity[1] = p.header.stamp_ns as f64;
            e.velocity[2] = t as f64;
            let _ = out.publish(&e);
            out_wake.notify();
            c.echoed += 1;
        }
        // Woken by the bridge for each probe; 20 ms at most (to see `stop`).
        if in_wake.wait_until(clock::monotonic_ns() + 20_000_000, stop) == Wake::Interrupted {
            break;
        }
    }
    Ok(c)
}

/// Size of a UDP probe: one link packet.
const UDP_SIZE: usize = core::mem::size_of::<SitePacket>();

/// A UDP echo on `bind` (one datagram back per datagram in), until `stop()`.
pub fn udp_echo(bind: SocketAddr, stop: &dyn Fn() -> bool) -> Result<u64, String> {
    let s = UdpSocket::bind(bind).map_err(|e| format!("--udp `{bind}`: {e}"))?;
    s.set_read_timeout(Some(Duration::from_millis(20)))
        .map_err(|e| e.to_string())?;
    let mut buf = [0u8; 2048];
    let mut n = 0;
    while !stop() {
        if let Ok((len, from)) = s.recv_from(&mut buf) {
            let _ = s.send_to(&buf[..len], from);
            n += 1;
        }
    }
    Ok(n)
}

/// Sends `count` UDP probes of one link packet's size at `rate_hz` to `to` and times the
/// echoes (blocking receive: the raw hop at its best).
pub fn udp_probe(to: SocketAddr, rate_hz: f64, count: u64) -> Result<ProbeReport, String> {
    clock::tighten_timer_slack();
    let bind: SocketAddr = if to.is_ipv4() {
        "0.0.0.0:0".parse().unwrap_or(to)
    } else {
        "[::]:0".parse().unwrap_or(to)
    };
    let s = UdpSocket::bind(bind).map_err(|e| e.to_string())?;
    s.connect(to).map_err(|e| format!("--udp `{to}`: {e}"))?;
    let period = (1e9 / rate_hz) as u64;
    let mut rtt = Vec::with_capacity(count as usize);
    let mut buf = [0u8; UDP_SIZE];
    let mut next = clock::monotonic_ns();
    for i in 0..count {
        let mut msg = [0u8; UDP_SIZE];
        let t0 = clock::monotonic_ns();
        msg[..8].copy_from_slice(&i.to_le_bytes());
        msg[8..16].copy_from_slice(&t0.to_le_bytes());
        let _ = s.send(&msg);
        next += period;
        loop {
            let now = clock::monotonic_ns();
            if now >= next {
                break;
            }
            let _ = s.set_read_timeout(Some(Duration::from_nanos((next - now).max(1_000))));
            match s.recv(&mut buf) {
                Ok(len) if len >= 16 => {
                    let t = clock::monotonic_ns();
                    let stamp = u64::from_le_bytes(buf[8..16].try_into().unwrap_or([0; 8]));
                    if stamp <= t {
                        rtt.push(t - stamp);
                    }
                }
                _ => {}
            }
        }
        clock::sleep_until(next, || false);
    }
    Ok(ProbeReport::of_round_trips(count, rtt))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_of_known_samples() {
        let mut v: Vec<u64> = (1..=100).map(|i| i * 1000).collect();
        let p = Percentiles::of_ns(&mut v);
        assert_eq!(p.n, 100);
        assert_eq!(p.max, 100.0);
        assert!(
            (p.p50 - 50.0).abs() <= 1.0 && (p.p99 - 99.0).abs() <= 1.0,
            "{p:?}"
        );
        assert_eq!(Percentiles::of_ns(&mut []).n, 0);
    }
}
