//! Receiver-side validation: nothing malformed, foreign, stale, duplicated or non-finite
//! reaches a controller, and every rejection is counted.

use super::{PROTOCOL_VERSION, Wire};

/// Why a received message was rejected.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reject {
    /// The header's protocol version is not [`PROTOCOL_VERSION`].
    WrongVersion(u32),
    /// The header's kind does not match the payload type.
    WrongKind(u32),
    /// The header's session id is not this session's.
    WrongSession,
    /// A different publisher epoch while the current source is still alive.
    ForeignSource,
    /// A structural field is out of range (names the field).
    Malformed(&'static str),
    /// The sequence number is older than the newest accepted one.
    Stale {
        /// Newest accepted sequence number.
        newest: u64,
        /// Received sequence number.
        got: u64,
    },
    /// The sequence number equals the newest accepted one.
    Duplicate(u64),
    /// A floating-point field is NaN or infinite.
    NonFinite,
    /// The sequence number jumps further ahead of the newest accepted one than the source
    /// could have sent since (see [`Validator::max_advance`]): a forged or corrupted header.
    SequenceJump {
        /// Newest accepted sequence number.
        newest: u64,
        /// Received sequence number.
        got: u64,
    },
}

impl core::fmt::Display for Reject {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Reject::WrongVersion(v) => {
                write!(f, "protocol version {v}, expected {PROTOCOL_VERSION}")
            }
            Reject::WrongKind(k) => write!(f, "message kind {k} does not match the service"),
            Reject::WrongSession => write!(f, "message of another session"),
            Reject::ForeignSource => write!(f, "second live source on the service"),
            Reject::Malformed(field) => write!(f, "malformed field `{field}`"),
            Reject::Stale { newest, got } => write!(f, "stale sequence {got} (newest {newest})"),
            Reject::Duplicate(s) => write!(f, "duplicated sequence {s}"),
            Reject::NonFinite => write!(f, "non-finite value"),
            Reject::SequenceJump { newest, got } => {
                write!(f, "sequence jump to {got} (newest {newest})")
            }
        }
    }
}

impl core::error::Error for Reject {}

/// Counters of one receiver. `Copy`, for telemetry and summaries.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub struct RejectCounters {
    /// Accepted messages.
    pub accepted: u64,
    /// Rejected for a wrong protocol version.
    pub wrong_version: u64,
    /// Rejected as stale.
    pub stale: u64,
    /// Rejected as duplicates.
    pub duplicate: u64,
    /// Rejected for non-finite values.
    pub non_finite: u64,
    /// Rejected for a wrong kind or session, or a malformed field.
    pub malformed: u64,
    /// Sequence numbers skipped between accepted messages (lost upstream).
    pub gaps: u64,
    /// Rejected: a second live source (another publisher epoch) on the service.
    #[serde(default)]
    pub foreign: u64,
    /// Rejected: a sequence number further ahead than the source could have reached
    /// ([`Reject::SequenceJump`]).
    #[serde(default)]
    pub jumped: u64,
}

impl RejectCounters {
    /// Total rejected.
    pub fn rejected(&self) -> u64 {
        self.wrong_version
            + self.stale
            + self.duplicate
            + self.non_finite
            + self.malformed
            + self.foreign
            + self.jumped
    }

    /// Sum of two counter sets.
    pub fn add(&self, o: &RejectCounters) -> RejectCounters {
        RejectCounters {
            accepted: self.accepted + o.accepted,
            wrong_version: self.wrong_version + o.wrong_version,
            stale: self.stale + o.stale,
            duplicate: self.duplicate + o.duplicate,
            non_finite: self.non_finite + o.non_finite,
            malformed: self.malformed + o.malformed,
            gaps: self.gaps + o.gaps,
            foreign: self.foreign + o.foreign,
            jumped: self.jumped + o.jumped,
        }
    }
}

/// Fastest message rate any source of the protocol publishes at (Hz): the bound on how far
/// a sequence can advance per second ([`Validator::max_advance`]). Loops run at up to
/// 10 kHz; twice that leaves room for bursts.
pub const MAX_SOURCE_RATE_HZ: u64 = 20_000;
/// Sequence advance always allowed, however little time passed (messages): covers a burst
/// drained in one iteration and a subscriber buffer's worth of overflow.
pub const SEQUENCE_SLACK: u64 = 4096;

/// Validates messages of one service (one expected source) for one session.
///
/// A new publisher epoch (a restarted source) is accepted, and its sequence restarts,
/// only once the current source has been silent for `source_timeout_ns`; before that a
/// second source is rejected as [`Reject::ForeignSource`].
///
/// A sequence number may advance past the newest accepted one by at most
/// [`Validator::max_advance`] (what a source at [`MAX_SOURCE_RATE_HZ`] could have sent since
/// the last accepted message, plus [`SEQUENCE_SLACK`]); a larger jump is rejected as
/// [`Reject::SequenceJump`] and does not move the newest sequence, so a forged packet with a
/// huge sequence number cannot make the real stream look stale.
#[derive(Debug, Clone, Copy)]
pub struct Validator {
    session_id: u64,
    source_timeout_ns: u64,
    epoch: Option<u64>,
    newest_seq: u64,
    last_accept_ns: u64,
    counters: RejectCounters,
}

impl Validator {
    /// A validator for `session_id`; `source_timeout_ns` as above.
    pub fn new(session_id: u64, source_timeout_ns: u64) -> Self {
        Self {
            session_id,
            source_timeout_ns,
            epoch: None,
            newest_seq: 0,
            last_accept_ns: 0,
            counters: RejectCounters::default(),
        }
    }

    /// Checks `msg` received at `now_ns`; counts the outcome.
    pub fn check<T: Wire>(&mut self, msg: &T, now_ns: u64) -> Result<(), Reject> {
        let r = self.classify(msg, now_ns);
        let c = &mut self.counters;
        match r {
            Ok(()) => c.accepted += 1,
            Err(Reject::WrongVersion(_)) => c.wrong_version += 1,
            Err(Reject::Stale { .. }) => c.stale += 1,
            Err(Reject::Duplicate(_)) => c.duplicate += 1,
            Err(Reject::NonFinite) => c.non_finite += 1,
            Err(Reject::ForeignSource) => c.foreign += 1,
            Err(Reject::SequenceJump { .. }) => c.jumped += 1,
            Err(_) => c.malformed += 1,
        }
        r
    }

    fn classify<T: Wire>(&mut self, msg: &T, now_ns: u64) -> Result<(), Reject> {
        let h = msg.header();
        if h.version != PROTOCOL_VERSION {
            return Err(Reject::WrongVersion(h.version));
        }
        if h.kind != T::KIND {
            return Err(Reject::WrongKind(h.kind));
        }
        if h.session_id != self.session_id {
            return Err(Reject::WrongSession);
        }
        if let Some(field) = msg.malformed() {
            return Err(Reject::Malformed(field));
        }
        if !msg.all_finite() {
            return Err(Reject::NonFinite);
        }
        match self.epoch {
            Some(e) if e == h.epoch => {
                if h.seq == self.newest_seq {
                    return Err(Reject::Duplicate(h.seq));
                }
                if h.seq < self.newest_seq {
                    return Err(Reject::Stale {
                        newest: self.newest_seq,
                        got: h.seq,
                    });
                }
                if h.seq - self.newest_seq > self.max_advance(now_ns) {
                    return Err(Reject::SequenceJump {
                        newest: self.newest_seq,
                        got: h.seq,
                    });
                }
                self.counters.gaps += h.seq - self.newest_seq - 1;
            }
            Some(_) if now_ns.saturating_sub(self.last_accept_ns) < self.source_timeout_ns => {
                return Err(Reject::ForeignSource);
            }
            _ => {
                self.epoch = Some(h.epoch);
            }
        }
        self.newest_seq = h.seq;
        self.last_accept_ns = now_ns;
        Ok(())
    }

    /// The largest sequence advance accepted at `now_ns`: [`SEQUENCE_SLACK`] plus
    /// [`MAX_SOURCE_RATE_HZ`] times the time since the last accepted message.
    pub fn max_advance(&self, now_ns: u64) -> u64 {
        let dt = now_ns.saturating_sub(self.last_accept_ns);
        let by_time = (u128::from(dt) * u128::from(MAX_SOURCE_RATE_HZ) / 1_000_000_000) as u64;
        SEQUENCE_SLACK.saturating_add(by_time)
    }

    /// The counters so far.
    pub fn counters(&self) -> RejectCounters {
        self.counters
    }

    /// Time of the last accepted message (ns), 0 before any.
    pub fn last_accept_ns(&self) -> u64 {
        self.last_accept_ns
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wire::{DeviceState, Header, SitePacket, kind, packet_channel};

    const SID: u64 = 42;

    fn packet(seq: u64) -> SitePacket {
        SitePacket {
            header: Header {
                version: PROTOCOL_VERSION,
                kind: kind::SITE_PACKET,
                session_id: SID,
                epoch: 7,
                seq,
                stamp_ns: 1,
                reserved: 0,
            },
            dof: 1,
            channel: packet_channel::FORCE,
            ..Default::default()
        }
    }

    #[test]
    fn receiver_accepts_in_order_and_counts_gaps() {
        let mut v = Validator::new(SID, 1_000);
        for s in [0, 1, 2, 5, 6] {
            v.check(&packet(s), 10).unwrap();
        }
        assert_eq!(v.counters().accepted, 5);
        assert_eq!(v.counters().gaps, 2);
    }

    #[test]
    fn receiver_rejects_and_counts_every_bad_message() {
        let mut v = Validator::new(SID, 1_000);
        v.check(&packet(10), 0).unwrap();
        let mut p = packet(11);
        p.header.version = PROTOCOL_VERSION + 1;
        assert_eq!(
            v.check(&p, 0),
            Err(Reject::WrongVersion(PROTOCOL_VERSION + 1))
        );
        assert_eq!(
            v.check(&packet(9), 0),
            Err(Reject::Stale { newest: 10, got: 9 })
        );
        assert_eq!(v.check(&packet(10), 0), Err(Reject::Duplicate(10)));
        let mut p = packet(11);
        p.force[0] = f64::NAN;
        assert_eq!(v.check(&p, 0), Err(Reject::NonFinite));
        let mut p = packet(11);
        p.velocity[5] = f64::INFINITY;
        assert_eq!(v.check(&p, 0), Err(Reject::NonFinite));
        let mut p = packet(11);
        p.dof = 7;
        assert_eq!(v.check(&p, 0), Err(Reject::Malformed("dof")));
        let mut p = packet(11);
        p.header.session_id = 1;
        assert_eq!(v.check(&p, 0), Err(Reject::WrongSession));
        let mut p = packet(11);
        p.header.kind = kind::DEVICE_STATE;
        assert_eq!(v.check(&p, 0), Err(Reject::WrongKind(kind::DEVICE_STATE)));
        let c = v.counters();
        assert_eq!(c.accepted, 1);
        assert_eq!(c.wrong_version, 1);
        assert_eq!(c.stale, 1);
        assert_eq!(c.duplicate, 1);
        assert_eq!(c.non_finite, 2);
        assert_eq!(c.malformed, 3);
        assert_eq!(c.rejected(), 8);
        // A rejected message does not advance the sequence: 11 is still accepted.
        v.check(&packet(11), 0).unwrap();
    }

    /// Issue 16, defect 2: five packets with the live epoch and sequence 2^63 made every
    /// later real packet stale. The jump is rejected and counted; the real stream goes on.
    #[test]
    fn a_sequence_jump_is_rejected_and_the_real_stream_recovers() {
        let ms = 1_000_000;
        let mut v = Validator::new(SID, 50 * ms);
        for s in 0..100 {
            v.check(&packet(s), s * ms).unwrap();
        }
        for _ in 0..5 {
            assert_eq!(
                v.check(&packet(1 << 63), 100 * ms),
                Err(Reject::SequenceJump {
                    newest: 99,
                    got: 1 << 63
                })
            );
        }
        for s in 100..200 {
            v.check(&packet(s), s * ms).unwrap();
        }
        let c = v.counters();
        assert_eq!((c.accepted, c.jumped, c.stale, c.gaps), (200, 5, 0, 0));
        assert_eq!(c.rejected(), 5);
        // A source that was silent (stopped) for 10 s may come back 10 000 ahead at 1 kHz.
        v.check(&packet(10_199), 10_199 * ms).unwrap();
        assert_eq!(v.counters().gaps, 9_999);
        // A bound that ignored time would refuse it; one that ignored the slack would refuse
        // a drained burst: both are pinned here.
        assert!(v.max_advance(10_199 * ms) >= SEQUENCE_SLACK);
        assert!(v.max_advance(10_199 * ms + 1_000 * ms) >= 20_000);
    }

    #[test]
    fn restarted_source_is_accepted_only_after_the_old_one_fell_silent() {
        let mut v = Validator::new(SID, 1_000);
        v.check(&packet(100), 0).unwrap();
        let mut p = packet(0);
        p.header.epoch = 8;
        assert_eq!(v.check(&p, 500), Err(Reject::ForeignSource));
        v.check(&p, 1_500).unwrap();
        v.check(&packet(1), 1_600).unwrap_err(); // old epoch now foreign
    }

    #[test]
    fn payload_bytes_round_trip_through_cdr() {
        let mut s = DeviceState {
            dof: 1,
            ..Default::default()
        };
        s.xdot[0] = 1.5;
        s.header.seq = 9;
        let mut buf = Vec::new();
        s.to_cdr(&mut buf);
        assert_eq!(buf.len(), 4 + core::mem::size_of::<DeviceState>());
        assert_eq!(DeviceState::from_cdr(&buf), Some(s));
        assert_eq!(DeviceState::from_cdr(&buf[1..]), None);
        // Each field line carries its doc comment (meaning and unit) as a `#` comment.
        assert!(
            DeviceState::ros2msg_schema().contains("float64[6] xdot  # Handle velocity (m/s).\n")
        );
        assert!(DeviceState::ros2msg_schema().contains("MSG: telerehab_msgs/WireHeader\n"));
    }
}
