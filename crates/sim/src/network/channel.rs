//! One direction of the link: packets in flight with their arrival times.

use super::delay::DelayProfile;
use crate::SimError;
use crate::rng::Rng;

/// A packet: payload, send time (s) and sequence number.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Packet<T> {
    /// Sequence number, from 0 in send order.
    pub seq: u64,
    /// Send time (s).
    pub sent_at: f64,
    /// Arrival time (s).
    pub arrives_at: f64,
    /// The sample carried.
    pub payload: T,
}

/// Impairments of one direction.
#[derive(Debug, Clone, PartialEq)]
pub struct ChannelConfig {
    /// One-way delay profile.
    pub delay: DelayProfile,
    /// Extra delay uniform in [0, jitter] (s) per packet.
    pub jitter: f64,
    /// Probability that a packet is lost, in [0, 1).
    pub loss: f64,
    /// Probability that a packet is held back by `reorder_delay` more (s).
    pub reorder: f64,
    /// The hold-back of a reordered packet (s).
    pub reorder_delay: f64,
}

impl ChannelConfig {
    /// A lossless channel with the given delay.
    pub fn with_delay(delay: DelayProfile) -> Self {
        Self {
            delay,
            jitter: 0.0,
            loss: 0.0,
            reorder: 0.0,
            reorder_delay: 0.0,
        }
    }

    /// Checks every field; `key` names the channel in errors.
    pub fn validate(&self, key: &str) -> Result<(), SimError> {
        self.delay.validate(&format!("{key}.delay"))?;
        // The scenario's shared range check, with the key under this channel.
        let check = |name: &str, v: f64, lo: f64, hi: f64| {
            crate::error::check(&format!("{key}.{name}"), v, lo, hi).map(|_| ())
        };
        check("jitter", self.jitter, 0.0, 10.0)?;
        check("loss", self.loss, 0.0, 0.99)?;
        check("reorder", self.reorder, 0.0, 1.0)?;
        check("reorder_delay", self.reorder_delay, 0.0, 10.0)?;
        Ok(())
    }
}

/// Counters of one direction.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ChannelStats {
    /// Packets sent.
    pub sent: u64,
    /// Packets dropped by the loss model.
    pub lost: u64,
    /// Packets that arrived after a newer one and were discarded.
    pub stale: u64,
    /// Packets that arrived in time (not lost, not stale).
    pub delivered: u64,
}

/// One direction of the network. The receiver keeps the newest arrived sample.
#[derive(Debug, Clone)]
pub struct Channel<T: Copy> {
    config: ChannelConfig,
    rng: Rng,
    in_flight: Vec<Packet<T>>,
    next_seq: u64,
    newest: Option<Packet<T>>,
    stats: ChannelStats,
}

impl<T: Copy> Channel<T> {
    /// A channel with its own seeded random stream.
    pub fn new(config: ChannelConfig, seed: u64) -> Self {
        Self {
            config,
            rng: Rng::new(seed),
            in_flight: Vec::new(),
            next_seq: 0,
            newest: None,
            stats: ChannelStats::default(),
        }
    }

    /// Sends `payload` at time `t` (s).
    pub fn send(&mut self, t: f64, payload: T) {
        let seq = self.next_seq;
        self.next_seq += 1;
        self.stats.sent += 1;
        // Draw every random number for every packet so that the streams do not depend on
        // which impairments are enabled.
        let lost = self.rng.uniform() < self.config.loss;
        let jitter = self.rng.uniform() * self.config.jitter;
        let reordered = self.rng.uniform() < self.config.reorder;
        if lost {
            self.stats.lost += 1;
            return;
        }
        let mut delay = self.config.delay.at(t) + jitter;
        if reordered {
            delay += self.config.reorder_delay;
        }
        self.in_flight.push(Packet {
            seq,
            sent_at: t,
            arrives_at: t + delay.max(0.0),
            payload,
        });
    }

    /// Delivers everything that has arrived by `t` (s) and returns the newest sample held.
    ///
    /// A packet older than the sample already held when it arrives is stale: discarded and
    /// counted. Several packets arriving between two calls are not stale among themselves:
    /// the newest of them is kept.
    pub fn receive(&mut self, t: f64) -> Option<Packet<T>> {
        let held = self.newest.map(|p| p.seq);
        let mut i = 0;
        while i < self.in_flight.len() {
            if self.in_flight[i].arrives_at <= t {
                let p = self.in_flight.swap_remove(i);
                if held.is_some_and(|h| p.seq < h) {
                    self.stats.stale += 1;
                } else {
                    self.stats.delivered += 1;
                    if self.newest.is_none_or(|n| p.seq > n.seq) {
                        self.newest = Some(p);
                    }
                }
            } else {
                i += 1;
            }
        }
        self.newest
    }

    /// Counters so far.
    pub fn stats(&self) -> ChannelStats {
        self.stats
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constant_delay_delivers_in_order_after_the_delay() {
        let mut c = Channel::new(ChannelConfig::with_delay(DelayProfile::Constant(0.05)), 1);
        for k in 0..10 {
            c.send(k as f64 * 0.01, k);
        }
        assert_eq!(c.receive(0.049), None);
        assert_eq!(c.receive(0.05).unwrap().payload, 0);
        let p = c.receive(0.095).unwrap();
        assert_eq!(p.payload, 4);
        assert!((p.sent_at - 0.04).abs() < 1e-12);
    }

    #[test]
    fn receiver_keeps_the_newest_and_counts_stale_packets() {
        let cfg = ChannelConfig {
            delay: DelayProfile::Constant(0.0),
            jitter: 0.2,
            loss: 0.0,
            reorder: 0.0,
            reorder_delay: 0.0,
        };
        let mut c = Channel::new(cfg, 3);
        for k in 0..200u64 {
            c.send(k as f64 * 0.01, k);
        }
        let mut last = 0;
        for k in 0..300 {
            if let Some(p) = c.receive(k as f64 * 0.01) {
                assert!(p.payload >= last, "newest sample went back in time");
                last = p.payload;
            }
        }
        let s = c.stats();
        assert!(
            s.stale > 0,
            "jitter of 20 periods must reorder some packets"
        );
        assert_eq!(s.stale + s.delivered, 200);
    }

    #[test]
    fn loss_rate_is_close_to_the_configured_probability_and_seeded() {
        let cfg = ChannelConfig {
            loss: 0.3,
            ..ChannelConfig::with_delay(DelayProfile::Constant(0.01))
        };
        let mut a = Channel::new(cfg.clone(), 9);
        let mut b = Channel::new(cfg, 9);
        for k in 0..10000 {
            a.send(k as f64, ());
            b.send(k as f64, ());
        }
        assert_eq!(a.stats(), b.stats());
        let rate = a.stats().lost as f64 / 10000.0;
        assert!((rate - 0.3).abs() < 0.02);
    }
}
