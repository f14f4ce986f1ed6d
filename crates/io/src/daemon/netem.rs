//! Network emulation on the receive side of a site link: every packet that arrives over
//! iceoryx2 is held until its emulated arrival time, its send stamp plus `delay(t) +
//! jitter` (plus `reorder_delay` with probability `reorder`), or dropped with probability
//! `loss`. The impairments are the simulator's: a [`ChannelConfig`] (its
//! [`DelayProfile`], the scenarios' parametrisation in seconds) and its seeded [`Rng`],
//! drawn per packet exactly as `telerehab_sim::network::Channel::send` draws them. The receiver keeps the newest packet; an
//! older one released after a newer one was delivered (reordered by jitter) is overtaken,
//! and several due in the same iteration are coalesced to the newest; both are counted.
//! Seeded, fixed capacity, no allocation after construction.

pub use telerehab_sim::network::{ChannelConfig, DelayProfile};
use telerehab_sim::rng::Rng;

use crate::wire::SitePacket;

/// Where the emulated delay of a received packet runs from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DelayFrom {
    /// The packet's send stamp (never later than now): the emulated delay replaces the
    /// transport's. Both sites must share a clock (one machine, or hosts synchronised by
    /// PTP).
    #[default]
    SendStamp,
    /// The local arrival time: the emulated delay is added to the real network's. For sites
    /// whose clocks differ (two hosts without a common clock), where a send stamp read on
    /// the receiver's clock means nothing.
    Arrival,
}

impl DelayFrom {
    /// The local time (ns) the emulated delay of a packet stamped `stamp_ns` that arrives at
    /// `now_ns` runs from.
    pub fn origin(self, stamp_ns: u64, now_ns: u64) -> u64 {
        match self {
            DelayFrom::SendStamp => stamp_ns.min(now_ns),
            DelayFrom::Arrival => now_ns,
        }
    }
}

/// Capacity of the delay line (packets): 1 s at 1 kHz.
pub const DELAY_LINE_CAPACITY: usize = 1024;

/// A held packet and the delay it was given (s).
#[derive(Debug, Clone, Copy, Default)]
struct Held {
    delay_s: f64,
    packet: SitePacket,
}

/// Marks a free slot in [`DelayLine`]'s release times.
const FREE: u64 = u64::MAX;

/// Whether `a` is newer than `b`: by sequence number within one publisher epoch; across
/// epochs (a restarted peer starts at sequence 0 again) by send stamp.
fn newer(a: &SitePacket, b: &SitePacket) -> bool {
    if a.header.epoch == b.header.epoch {
        a.header.seq > b.header.seq
    } else {
        a.header.stamp_ns > b.header.stamp_ns
    }
}

/// The delay line of one link direction. The release times live in their own compact
/// array (scanned every iteration); the packets beside them are touched only when due.
#[derive(Debug, Clone)]
pub struct DelayLine {
    cfg: ChannelConfig,
    release_ns: Box<[u64]>,
    held: Box<[Held]>,
    live: usize,
    rng: Rng,
    newest: Option<SitePacket>,
    dropped_loss: u64,
    dropped_overtaken: u64,
    coalesced: u64,
    dropped_full: u64,
}

impl DelayLine {
    /// A delay line with the impairments `cfg` (validated by the caller, e.g.
    /// [`super::config::link`]) and the random stream of `seed`.
    pub fn new(cfg: ChannelConfig, seed: u64) -> Self {
        Self {
            cfg,
            release_ns: vec![FREE; DELAY_LINE_CAPACITY].into_boxed_slice(),
            held: vec![Held::default(); DELAY_LINE_CAPACITY].into_boxed_slice(),
            live: 0,
            rng: Rng::new(seed),
            newest: None,
            dropped_loss: 0,
            dropped_overtaken: 0,
            coalesced: 0,
            dropped_full: 0,
        }
    }

    /// A packet sent at `sent_ns` (site time `t` s) arrived over the transport.
    pub fn push(&mut self, packet: SitePacket, sent_ns: u64, t: f64) {
        // Every random number for every packet, in sim's order (loss, jitter, reorder), so
        // the stream does not depend on which impairments are enabled.
        let lost = self.rng.uniform() < self.cfg.loss;
        let jitter = self.rng.uniform() * self.cfg.jitter;
        let reordered = self.rng.uniform() < self.cfg.reorder;
        if lost {
            self.dropped_loss += 1;
            return;
        }
        let mut delay_s = self.cfg.delay.at(t) + jitter;
        if reordered {
            delay_s += self.cfg.reorder_delay;
        }
        let delay_s = delay_s.max(0.0);
        // Saturating, and below FREE, so a slot in use is never taken for a free one.
        let release_ns = sent_ns.saturating_add((delay_s * 1e9) as u64).min(FREE - 1);
        match self.release_ns.iter().position(|&r| r == FREE) {
            Some(i) => {
                self.release_ns[i] = release_ns;
                self.held[i] = Held { delay_s, packet };
                self.live += 1;
            }
            None => self.dropped_full += 1,
        }
    }

    /// The newest packet whose emulated arrival is due at `now_ns`, with its delay (s).
    /// Due packets older than one already delivered are dropped as overtaken: by sequence
    /// number within a publisher epoch, by send stamp across epochs (a restarted peer).
    pub fn pop_due(&mut self, now_ns: u64) -> Option<(SitePacket, f64)> {
        if self.live == 0 {
            return None;
        }
        let mut best: Option<Held> = None;
        for i in 0..self.release_ns.len() {
            if self.release_ns[i] > now_ns {
                continue; // not due, or free
            }
            self.release_ns[i] = FREE;
            self.live -= 1;
            let h = self.held[i];
            if self.newest.is_some_and(|n| !newer(&h.packet, &n)) {
                self.dropped_overtaken += 1;
                continue;
            }
            match best {
                Some(b) if !newer(&h.packet, &b.packet) => self.coalesced += 1,
                Some(_) => {
                    self.coalesced += 1;
                    best = Some(h);
                }
                None => best = Some(h),
            }
        }
        let b = best?;
        self.newest = Some(b.packet);
        Some((b.packet, b.delay_s))
    }

    /// Packets dropped: (loss, overtaken, line full).
    pub fn dropped(&self) -> (u64, u64, u64) {
        (self.dropped_loss, self.dropped_overtaken, self.dropped_full)
    }

    /// Packets due in the same iteration as a newer one (superseded, not lost to the law:
    /// the receiver holds the newest sample).
    pub fn coalesced(&self) -> u64 {
        self.coalesced
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// With clocks that differ, a send stamp is meaningless on the receiver: a sender whose
    /// clock is 10 s behind would have every packet released at once (no emulated delay at
    /// all). From the arrival time the emulated delay holds whatever the sender's clock.
    #[test]
    fn the_emulated_delay_runs_from_the_arrival_when_the_clocks_differ() {
        let now = 20_000_000_000u64;
        let behind = now - 10_000_000_000; // the sender's clock, 10 s behind
        let ahead = now + 10_000_000_000;
        assert_eq!(DelayFrom::SendStamp.origin(behind, now), behind);
        assert_eq!(
            DelayFrom::SendStamp.origin(ahead, now),
            now,
            "never later than now"
        );
        for stamp in [behind, ahead, now] {
            assert_eq!(DelayFrom::Arrival.origin(stamp, now), now);
        }
        // Through the delay line: 80 ms emulated, a sender 10 s behind.
        let cfg = ChannelConfig::with_delay(DelayProfile::Constant(0.08));
        let mut stamped = DelayLine::new(cfg.clone(), 1);
        stamped.push(
            SitePacket::default(),
            DelayFrom::SendStamp.origin(behind, now),
            0.0,
        );
        assert!(
            stamped.pop_due(now).is_some(),
            "from the stamp: no delay at all"
        );
        let mut arrived = DelayLine::new(cfg, 1);
        arrived.push(
            SitePacket::default(),
            DelayFrom::Arrival.origin(behind, now),
            0.0,
        );
        assert!(
            arrived.pop_due(now + 80_000_000 - 1).is_none(),
            "released early"
        );
        assert!(arrived.pop_due(now + 80_000_000).is_some());
    }

    fn p(seq: u64) -> SitePacket {
        let mut p = SitePacket::default();
        p.header.seq = seq;
        p
    }

    #[test]
    fn constant_delay_releases_each_packet_after_the_delay() {
        let cfg = ChannelConfig::with_delay(DelayProfile::Constant(0.08));
        let mut d = DelayLine::new(cfg, 1);
        d.push(p(0), 0, 0.0);
        assert!(d.pop_due(79_000_000).is_none());
        let (got, delay) = d.pop_due(80_000_000).unwrap();
        assert_eq!(got.header.seq, 0);
        assert!((delay - 0.08).abs() < 1e-12);
    }

    #[test]
    fn reordered_packets_are_overtaken_and_counted() {
        let cfg = ChannelConfig::with_delay(DelayProfile::Constant(0.001));
        let mut d = DelayLine::new(cfg, 1);
        d.push(p(1), 0, 0.0);
        d.push(p(0), 0, 0.0);
        let (got, _) = d.pop_due(2_000_000).unwrap();
        assert_eq!(got.header.seq, 1);
        assert_eq!(d.coalesced(), 1);
        d.push(p(0), 3_000_000, 0.0);
        assert!(d.pop_due(10_000_000).is_none());
        assert_eq!(d.dropped().1, 1);
    }

    #[test]
    fn a_restarted_peer_is_delivered_although_its_sequence_starts_again() {
        let cfg = ChannelConfig::with_delay(DelayProfile::Constant(0.001));
        let mut d = DelayLine::new(cfg, 1);
        let mut old = p(5_000);
        old.header.epoch = 1;
        old.header.stamp_ns = 10;
        d.push(old, 0, 0.0);
        assert_eq!(d.pop_due(2_000_000).unwrap().0.header.seq, 5_000);
        // The restarted publisher: a new epoch, sequence 0, a later send stamp.
        let mut new = p(0);
        new.header.epoch = 2;
        new.header.stamp_ns = 3_000_000;
        d.push(new, 3_000_000, 0.0);
        let (got, _) = d.pop_due(5_000_000).expect("the new source is delivered");
        assert_eq!((got.header.epoch, got.header.seq), (2, 0));
        // A straggler of the old epoch sent before the restart is overtaken.
        let mut late = p(5_001);
        late.header.epoch = 1;
        late.header.stamp_ns = 20;
        d.push(late, 5_000_000, 0.0);
        assert!(d.pop_due(7_000_000).is_none());
        assert_eq!(d.dropped().1, 1);
    }

    #[test]
    fn loss_is_seeded_and_close_to_its_probability() {
        let cfg = ChannelConfig {
            loss: 0.2,
            ..ChannelConfig::with_delay(DelayProfile::Constant(0.0))
        };
        let mut d = DelayLine::new(cfg.clone(), 5);
        for i in 0..10_000 {
            d.push(p(i), i * 1_000_000, 0.0);
            d.pop_due(i * 1_000_000);
        }
        let lost = d.dropped().0;
        assert!((1_800..2_200).contains(&lost), "lost {lost}");
        let mut d2 = DelayLine::new(cfg, 5);
        for i in 0..10_000 {
            d2.push(p(i), i * 1_000_000, 0.0);
            d2.pop_due(i * 1_000_000);
        }
        assert_eq!(d2.dropped().0, lost);
    }

    #[test]
    fn refuses_bad_parameters_by_name() {
        let bad = crate::daemon::config::DaemonConfig::from_toml(
            "session = \"n\"\nrole = \"patient\"\n[network]\ndelay = { kind = \"constant\", value = 0.0 }\nloss = 1.5\n",
        )
        .unwrap_err();
        assert!(bad.contains("network.loss"), "{bad}");
    }

    #[test]
    fn the_sinusoidal_delay_is_the_scenarios_profile() {
        // [mtdpc] Table I: 80 + 10 sin(pi t / 4) ms, in the scenarios' units (s, rad/s).
        let cfg = ChannelConfig::with_delay(DelayProfile::Sinusoidal {
            mean: 0.08,
            amplitude: 0.01,
            omega: std::f64::consts::PI / 4.0,
        });
        let mut d = DelayLine::new(cfg, 1);
        d.push(p(0), 2_000_000_000, 2.0);
        let (_, delay) = d.pop_due(2_090_000_001).unwrap();
        assert!((delay - 0.09).abs() < 1e-15, "{delay}");
    }
}
