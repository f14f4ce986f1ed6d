//! Network emulation between the two sites: time-varying delay, jitter, loss and
//! reordering, seeded and deterministic. Packets carry their send time and a sequence
//! number; the receiver holds the newest sample (highest sequence number) that has arrived.

pub mod channel;
pub mod delay;

pub use channel::{Channel, ChannelConfig, ChannelStats, Packet};
pub use delay::DelayProfile;
