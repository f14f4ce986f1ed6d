//! The campaign's faults that are messages: forged site packets of every reject class,
//! sequence jumps, floods of the link service and forged device commands, published by the
//! campaign process itself on the session's services (as any process on the machine can).

use std::time::{Duration, Instant};

use serde_json::{Value, json};

use crate::transport::{self, ServiceNames, WirePublisher, WireSubscriber, clock};
use crate::wire::{DeviceCommand, SitePacket, command_mode, packet_channel, session_id};

/// The force a forged site packet carries (N): never a real therapist's force, so a forged
/// packet that reached the controller would show in its telemetry.
pub const FORGED_FORCE: f64 = 25.0;

/// The campaign's bookkeeping mark in `header.reserved` of every forged message ("FORGED"
/// in ASCII): the receivers ignore the field, the campaign uses it to tell its own forgeries
/// (which copy the live epoch) from the live stream when it reads the link and the log.
pub const FORGED_MARK: u64 = 0x4445_4752_4f46;

/// The reject classes of a forged site packet, as the receiver counts them
/// (`peer_rx.<counter>`).
pub const CLASSES: [(&str, &str); 9] = [
    ("wrong_version", "wrong_version"),
    ("wrong_kind", "malformed"),
    ("wrong_session", "malformed"),
    ("malformed_dof", "malformed"),
    ("non_finite", "non_finite"),
    ("stale", "stale"),
    ("duplicate", "duplicate"),
    ("foreign_epoch", "foreign"),
    ("sequence_jump", "jumped"),
];

/// A publisher of forged packets on the therapist's link of session `name`, with a
/// subscriber that reads the live stream (its epoch and sequence are on the wire).
pub struct Forger {
    link: WirePublisher<SitePacket>,
    watch: WireSubscriber<SitePacket>,
    commands: WirePublisher<DeviceCommand>,
    watch_commands: WireSubscriber<DeviceCommand>,
    last: Option<SitePacket>,
    last_command: Option<DeviceCommand>,
}

impl Forger {
    /// Opens the ports (before the session starts, so that nothing is missed).
    pub fn new(node: &transport::IpcNode, name: &str) -> Result<Self, String> {
        let names = ServiceNames::new(name);
        let sid = session_id(name);
        let e = |e: transport::TransportError| e.to_string();
        Ok(Self {
            link: WirePublisher::new(node, &names.link("therapist"), sid).map_err(e)?,
            watch: WireSubscriber::new(node, &names.link("therapist"), sid, 1).map_err(e)?,
            commands: WirePublisher::new(node, &names.device_command("patient"), sid).map_err(e)?,
            watch_commands: WireSubscriber::new(node, &names.device_command("patient"), sid, 1)
                .map_err(e)?,
            last: None,
            last_command: None,
        })
    }

    /// Reads the live streams; true once a live packet was seen.
    pub fn drain(&mut self) -> bool {
        while let Ok(Some(p)) = self.watch.receive_raw() {
            if p.header.epoch != self.link.next_header().epoch && p.header.reserved != FORGED_MARK {
                self.last = Some(p);
            }
        }
        while let Ok(Some(c)) = self.watch_commands.receive_raw() {
            if c.header.epoch != self.commands.next_header().epoch
                && c.header.reserved != FORGED_MARK
            {
                self.last_command = Some(c);
            }
        }
        self.last.is_some()
    }

    /// Waits (bounded) until the live therapist stream is seen.
    pub fn wait_live(&mut self, limit: Duration) -> bool {
        let until = Instant::now() + limit;
        while Instant::now() < until {
            if self.drain() {
                return true;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        false
    }

    /// Publishes `n` forged packets of class `class` (one of [`CLASSES`]), one per
    /// millisecond; returns how many were sent.
    pub fn forge(&mut self, class: &str, n: u64) -> u64 {
        let mut sent = 0;
        for _ in 0..n {
            self.drain();
            let Some(live) = self.last else { break };
            let mut p = live;
            p.force[0] = FORGED_FORCE;
            p.header.stamp_ns = clock::monotonic_ns();
            p.header.reserved = FORGED_MARK;
            match class {
                "wrong_version" => p.header.version = 99,
                "wrong_kind" => p.header.kind = crate::wire::kind::DEVICE_COMMAND,
                "wrong_session" => p.header.session_id ^= 1,
                "malformed_dof" => p.dof = 9,
                "non_finite" => p.force[0] = f64::NAN,
                "stale" => p.header.seq = live.header.seq.saturating_sub(20),
                // The newest sequence: a duplicate (or stale, if a newer one arrived in
                // between; the class total is what is checked).
                "duplicate" => {}
                "foreign_epoch" => {}
                _ => p.header.seq = (1 << 63) + sent,
            }
            if class == "foreign_epoch" {
                // A second source: its own epoch, its own sequence.
                let mut h = self.link.next_header();
                h.seq = sent;
                h.stamp_ns = clock::monotonic_ns();
                h.reserved = FORGED_MARK;
                p.header = h;
            }
            if self.link.publish_raw(&p).is_ok() {
                sent += 1;
            }
            std::thread::sleep(Duration::from_millis(1));
        }
        sent
    }

    /// Floods the link with packets of a new epoch as fast as it can for `dur`; returns
    /// how many were sent.
    pub fn flood(&mut self, dur: Duration) -> u64 {
        let mut p = SitePacket {
            dof: 1,
            channel: packet_channel::FORCE,
            ..Default::default()
        };
        p.force[0] = FORGED_FORCE;
        let mut h = self.link.next_header();
        h.reserved = FORGED_MARK;
        let until = Instant::now() + dur;
        let mut sent = 0;
        while Instant::now() < until {
            for _ in 0..64 {
                h.seq = 1_000_000 + sent;
                h.stamp_ns = clock::monotonic_ns();
                p.header = h;
                if self.link.publish_raw(&p).is_ok() {
                    sent += 1;
                }
            }
        }
        sent
    }

    /// Forged device commands with the daemon's live epoch and the next sequence number:
    /// `n` of `force` N (every tenth NaN), one per millisecond. Returns (over-force sent,
    /// non-finite sent).
    pub fn forge_commands(&mut self, n: u64, force: f64) -> (u64, u64) {
        let (mut over, mut nan) = (0, 0);
        for i in 0..n {
            self.drain();
            let Some(live) = self.last_command else { break };
            let mut c = live;
            c.mode = command_mode::CARTESIAN_FORCE;
            c.header.seq = live.header.seq + 1;
            c.header.stamp_ns = clock::monotonic_ns();
            c.header.reserved = FORGED_MARK;
            let is_nan = i % 10 == 9;
            c.value[0] = if is_nan { f64::NAN } else { force };
            if self.commands.publish_raw(&c).is_ok() {
                if is_nan {
                    nan += 1;
                } else {
                    over += 1;
                }
            }
            std::thread::sleep(Duration::from_millis(1));
        }
        (over, nan)
    }
}

/// The expected receiver counters after forging `sent` packets per class (counter name ->
/// count), for comparison with `peer_rx`.
pub fn expected_counters(sent: &[(&str, u64)]) -> Value {
    let mut m = serde_json::Map::new();
    for (class, n) in sent {
        let counter = CLASSES
            .iter()
            .find(|(c, _)| c == class)
            .map_or("malformed", |(_, k)| k);
        let e = m.entry(counter.to_string()).or_insert(json!(0));
        *e = json!(e.as_u64().unwrap_or(0) + n);
    }
    Value::Object(m)
}
