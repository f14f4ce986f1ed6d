//! Network emulation on the receive side of a site link: every packet that arrives over
//! iceoryx2 is held until its emulated arrival time, its send stamp plus `delay(t) +
//! jitter`, or dropped with probability `loss`. The receiver keeps the newest packet; an
//! older one released after a newer one was delivered (reordered by jitter) is overtaken,
//! and several due in the same iteration are coalesced to the newest; both are counted.
//! Seeded, fixed capacity, no allocation after construction.

use telerehab_core::ConfigError;
use telerehab_core::error::{check_positive, check_range};

use crate::wire::SitePacket;

/// Emulation parameters (all times in seconds).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NetworkConfig {
    /// Mean one-way delay (ms).
    pub delay_ms: f64,
    /// Amplitude of the sinusoidal delay variation (ms): `delay + amp sin(2 pi t / period)`.
    pub delay_amplitude_ms: f64,
    /// Period of the delay variation (s). Seed 000: 80 + 10 sin(pi t / 4) ms has period 8 s.
    pub delay_period_s: f64,
    /// Uniform random extra delay in [0, jitter] (ms).
    pub jitter_ms: f64,
    /// Loss probability in [0, 1].
    pub loss: f64,
    /// RNG seed.
    pub seed: u64,
}

impl Default for NetworkConfig {
    fn default() -> Self {
        Self {
            delay_ms: 0.0,
            delay_amplitude_ms: 0.0,
            delay_period_s: 8.0,
            jitter_ms: 0.0,
            loss: 0.0,
            seed: 1,
        }
    }
}

impl NetworkConfig {
    /// Checks every field, naming the bad one.
    pub fn validate(&self) -> Result<(), String> {
        let named = |e: ConfigError| e.to_string();
        let ms = f64::MAX;
        check_range("network.delay_ms", self.delay_ms, 0.0, ms).map_err(named)?;
        check_range(
            "network.delay_amplitude_ms",
            self.delay_amplitude_ms,
            0.0,
            self.delay_ms,
        )
        .map_err(|e| format!("{e} (it must not exceed network.delay_ms)"))?;
        check_positive("network.delay_period_s", self.delay_period_s).map_err(named)?;
        check_range("network.jitter_ms", self.jitter_ms, 0.0, ms).map_err(named)?;
        check_range("network.loss", self.loss, 0.0, 1.0).map_err(named)?;
        let max_ms = self.delay_ms + self.delay_amplitude_ms + self.jitter_ms;
        if max_ms > 900.0 {
            return Err("network: delay + amplitude + jitter must stay below 900 ms".into());
        }
        Ok(())
    }

    /// One-way delay at site time `t` (s), without jitter.
    pub fn delay_s(&self, t: f64) -> f64 {
        (self.delay_ms
            + self.delay_amplitude_ms
                * (2.0 * core::f64::consts::PI * t / self.delay_period_s).sin())
            / 1_000.0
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
    cfg: NetworkConfig,
    release_ns: Box<[u64]>,
    held: Box<[Held]>,
    live: usize,
    rng: u64,
    newest: Option<SitePacket>,
    dropped_loss: u64,
    dropped_overtaken: u64,
    coalesced: u64,
    dropped_full: u64,
}

impl DelayLine {
    /// A delay line with parameters `cfg` (validated by the caller).
    pub fn new(cfg: NetworkConfig) -> Self {
        Self {
            cfg,
            release_ns: vec![FREE; DELAY_LINE_CAPACITY].into_boxed_slice(),
            held: vec![Held::default(); DELAY_LINE_CAPACITY].into_boxed_slice(),
            live: 0,
            rng: cfg.seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1,
            newest: None,
            dropped_loss: 0,
            dropped_overtaken: 0,
            coalesced: 0,
            dropped_full: 0,
        }
    }

    fn uniform(&mut self) -> f64 {
        // xorshift64*
        let mut x = self.rng;
        x ^= x >> 12;
        x ^= x << 25;
        x ^= x >> 27;
        self.rng = x;
        (x.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
    }

    /// A packet sent at `sent_ns` (site time `t` s) arrived over the transport.
    pub fn push(&mut self, packet: SitePacket, sent_ns: u64, t: f64) {
        if self.cfg.loss > 0.0 && self.uniform() < self.cfg.loss {
            self.dropped_loss += 1;
            return;
        }
        let jitter = if self.cfg.jitter_ms > 0.0 {
            self.uniform() * self.cfg.jitter_ms / 1_000.0
        } else {
            0.0
        };
        let delay_s = (self.cfg.delay_s(t) + jitter).max(0.0);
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

    fn p(seq: u64) -> SitePacket {
        let mut p = SitePacket::default();
        p.header.seq = seq;
        p
    }

    #[test]
    fn constant_delay_releases_each_packet_after_the_delay() {
        let cfg = NetworkConfig {
            delay_ms: 80.0,
            ..Default::default()
        };
        let mut d = DelayLine::new(cfg);
        d.push(p(0), 0, 0.0);
        assert!(d.pop_due(79_000_000).is_none());
        let (got, delay) = d.pop_due(80_000_000).unwrap();
        assert_eq!(got.header.seq, 0);
        assert!((delay - 0.08).abs() < 1e-12);
    }

    #[test]
    fn reordered_packets_are_overtaken_and_counted() {
        let cfg = NetworkConfig {
            delay_ms: 1.0,
            ..Default::default()
        };
        let mut d = DelayLine::new(cfg);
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
        let cfg = NetworkConfig {
            delay_ms: 1.0,
            ..Default::default()
        };
        let mut d = DelayLine::new(cfg);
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
        let cfg = NetworkConfig {
            loss: 0.2,
            seed: 5,
            ..Default::default()
        };
        let mut d = DelayLine::new(cfg);
        for i in 0..10_000 {
            d.push(p(i), i * 1_000_000, 0.0);
            d.pop_due(i * 1_000_000);
        }
        let lost = d.dropped().0;
        assert!((1_800..2_200).contains(&lost), "lost {lost}");
        let mut d2 = DelayLine::new(cfg);
        for i in 0..10_000 {
            d2.push(p(i), i * 1_000_000, 0.0);
            d2.pop_due(i * 1_000_000);
        }
        assert_eq!(d2.dropped().0, lost);
    }

    #[test]
    fn refuses_bad_parameters_by_name() {
        let bad = NetworkConfig {
            loss: 1.5,
            ..Default::default()
        };
        assert!(bad.validate().unwrap_err().contains("network.loss"));
    }
}
