//! The live view's side of the session: one iceoryx2 subscriber per service the MCAP logger
//! logs (same topics, same `ros2msg` schemas, same CDR bytes), drained every [`POLL_MS`] ms
//! into the viewers' outboxes. The publishing loops never wait for it: the services use safe
//! overflow ([`crate::transport`]), so a feed that falls behind by more than a subscriber
//! buffer loses the oldest samples, and those show as sequence gaps in its stats.

use crate::transport::{ServiceNames, TransportError, WireSubscriber, clock};
use crate::wire::{
    ControllerTelemetry, DeviceCommand, DeviceState, SitePacket, WatchdogEvent, Wire,
};

use super::protocol::ChannelInfo;

/// Poll period of the feed (ms).
pub const POLL_MS: u64 = 2;

/// One service, type-erased: drains its pending messages.
pub trait Source {
    /// Hands every pending message to `sink` as `(stamp_ns since the Unix epoch, CDR
    /// bytes)`; returns how many.
    fn drain(
        &mut self,
        mono_to_real: i128,
        buf: &mut Vec<u8>,
        sink: &mut dyn FnMut(u64, &[u8]),
    ) -> Result<u64, TransportError>;
    /// Sequence numbers skipped after the first message of each publisher epoch.
    fn gaps(&self) -> u64;
}

struct Sub<T: Wire> {
    sub: WireSubscriber<T>,
    epoch: Option<u64>,
    next: u64,
    gaps: u64,
}

impl<T: Wire> Source for Sub<T> {
    fn drain(
        &mut self,
        mono_to_real: i128,
        buf: &mut Vec<u8>,
        sink: &mut dyn FnMut(u64, &[u8]),
    ) -> Result<u64, TransportError> {
        let mut n = 0;
        while let Some(m) = self.sub.receive_raw()? {
            let h = *m.header();
            if self.epoch == Some(h.epoch) {
                if h.seq > self.next {
                    self.gaps += h.seq - self.next;
                }
            } else {
                self.epoch = Some(h.epoch);
            }
            self.next = self.next.max(h.seq + 1);
            // The sender's stamp on the wall clock: the MCAP log's `publish_time`.
            let stamp = (h.stamp_ns as i128 + mono_to_real).max(0) as u64;
            m.to_cdr(buf);
            sink(stamp, buf);
            n += 1;
        }
        Ok(n)
    }
    fn gaps(&self) -> u64 {
        self.gaps
    }
}

fn sub<T: Wire>(
    node: &crate::transport::IpcNode,
    topic: String,
    sid: u64,
    id: u32,
    channels: &mut Vec<ChannelInfo>,
) -> Result<Box<dyn Source>, TransportError> {
    // The live view only observes: nothing is validated away, as in the logger.
    let s = WireSubscriber::<T>::new(node, &topic, sid, u64::MAX)?;
    channels.push(ChannelInfo {
        id,
        topic,
        schema_name: T::SCHEMA_NAME.to_string(),
        schema: T::ros2msg_schema(),
    });
    Ok(Box::new(Sub {
        sub: s,
        epoch: None,
        next: 0,
        gaps: 0,
    }))
}

/// The sources of a session and their advertised channels, in the same order.
pub type Opened = (Vec<Box<dyn Source>>, Vec<ChannelInfo>);

/// The session's services as the MCAP logger lists them: per device site its state and
/// command, per site its link packets, telemetry and events. Returns the sources and their
/// channels (ids from 1, in the same order).
pub fn open(
    node: &crate::transport::IpcNode,
    session: &str,
    device_sites: &[String],
) -> Result<Opened, TransportError> {
    let names = ServiceNames::new(session);
    let sid = crate::wire::session_id(session);
    let mut sources = Vec::new();
    let mut channels = Vec::new();
    let mut next_id = 1u32;
    let mut take = || {
        let i = next_id;
        next_id += 1;
        i
    };
    for (name, k) in names.session_services(device_sites) {
        use crate::wire::kind as K;
        let id = take();
        let ch = &mut channels;
        sources.push(match k {
            K::DEVICE_STATE => sub::<DeviceState>(node, name, sid, id, ch)?,
            K::DEVICE_COMMAND => sub::<DeviceCommand>(node, name, sid, id, ch)?,
            K::SITE_PACKET => sub::<SitePacket>(node, name, sid, id, ch)?,
            K::CONTROLLER_TELEMETRY => sub::<ControllerTelemetry>(node, name, sid, id, ch)?,
            _ => sub::<WatchdogEvent>(node, name, sid, id, ch)?,
        });
    }
    Ok((sources, channels))
}

/// Offset from the monotonic clock (the headers' stamps) to the wall clock (ns).
pub fn mono_to_real() -> i128 {
    clock::realtime_ns() as i128 - clock::monotonic_ns() as i128
}
