//! iceoryx2 transport: service names under `telerehab/<session>/...`, one quality of
//! service for every service of a session, typed publishers that stamp the [`Header`] and
//! subscribers that validate what they receive.
//!
//! Publishers never block: services use safe overflow (a full subscriber buffer drops its
//! oldest sample, which the receiver sees as a sequence gap). Subscriber buffers hold
//! [`SUBSCRIBER_BUFFER`] samples, two seconds at 1 kHz, so a logger polling every few
//! milliseconds loses nothing.

pub mod claim;
pub mod clock;
pub mod cpu_latency;
pub mod pooled_rc;
pub mod rt;
pub mod service;
pub mod shutdown;
pub mod wake;

use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;

pub use iceoryx2::node::Node;

use crate::wire::{Header, PROTOCOL_VERSION, Reject, Validator, Wire};

/// The iceoryx2 service flavour: inter-process shared memory whose loans never allocate
/// (see [`service::PooledIpc`]); it interoperates with iceoryx2's `ipc::Service`.
pub type Ipc = service::PooledIpc;

/// An iceoryx2 node of this transport.
pub type IpcNode = Node<Ipc>;

/// iceoryx2's thread-safe inter-process flavour: its ports may be used from several threads
/// (behind a mutex; a loan may allocate, so not for the daemon's loop). It has the same
/// storage, connections and events as [`Ipc`], so both join the same services. The site
/// bridge publishes the peer's samples with it straight from zenoh's callbacks.
pub type ThreadSafeIpc = iceoryx2::service::ipc_threadsafe::Service;

/// Buffer of every subscriber (samples).
pub const SUBSCRIBER_BUFFER: usize = 2048;
/// Largest number of subscribers of one service (daemon, logger, two viewers).
pub const MAX_SUBSCRIBERS: usize = 4;
/// Largest number of publishers of one service (the source and one injector or restarted
/// source while the old one is being cleaned up).
pub const MAX_PUBLISHERS: usize = 2;

/// What the transport was doing when iceoryx2 refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TransportOp {
    /// Checking a node name.
    NodeName,
    /// Creating a node.
    Node,
    /// Checking a service name.
    ServiceName,
    /// Opening or creating a service.
    Service,
    /// Creating a publisher.
    Publisher,
    /// Creating a subscriber.
    Subscriber,
    /// Receiving a sample.
    Receive,
}

impl core::fmt::Display for TransportOp {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            TransportOp::NodeName => "node name",
            TransportOp::Node => "node",
            TransportOp::ServiceName => "service name",
            TransportOp::Service => "service",
            TransportOp::Publisher => "publisher",
            TransportOp::Subscriber => "subscriber",
            TransportOp::Receive => "receive on",
        })
    }
}

/// A transport error: the operation, the node or service name it is about, and iceoryx2's
/// reason. Displayed as ``service `telerehab/s/patient/telemetry`: <reason>``.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TransportError {
    /// What failed.
    pub op: TransportOp,
    /// The node name ([`TransportOp::NodeName`], [`TransportOp::Node`]) or service name.
    pub name: String,
    /// iceoryx2's error, as its debug text.
    pub reason: String,
}

impl core::fmt::Display for TransportError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "{} `{}`: {}", self.op, self.name, self.reason)
    }
}
impl core::error::Error for TransportError {}

fn err(op: TransportOp, name: &str, e: impl core::fmt::Debug) -> TransportError {
    TransportError {
        op,
        name: name.to_string(),
        reason: format!("{e:?}"),
    }
}

/// The service names of one session. `site` is `patient` or `therapist`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ServiceNames {
    session: String,
}

impl ServiceNames {
    /// The names of session `session`.
    pub fn new(session: &str) -> Self {
        Self {
            session: session.to_string(),
        }
    }
    /// The session name.
    pub fn session(&self) -> &str {
        &self.session
    }
    /// `telerehab/<session>`.
    pub fn prefix(&self) -> String {
        format!("telerehab/{}", self.session)
    }
    /// Device state of a site (`DeviceState`).
    pub fn device_state(&self, site: &str) -> String {
        format!("{}/{site}/device/state", self.prefix())
    }
    /// Device command of a site (`DeviceCommand`).
    pub fn device_command(&self, site: &str) -> String {
        format!("{}/{site}/device/command", self.prefix())
    }
    /// Controller telemetry of a site (`ControllerTelemetry`).
    pub fn telemetry(&self, site: &str) -> String {
        format!("{}/{site}/telemetry", self.prefix())
    }
    /// Watchdog and lifecycle events of a site (`WatchdogEvent`).
    pub fn events(&self, site: &str) -> String {
        format!("{}/{site}/events", self.prefix())
    }
    /// Site-to-site packets from `from` to the other site (`SitePacket`).
    pub fn link(&self, from: &str) -> String {
        format!("{}/link/from_{from}", self.prefix())
    }

    /// Every service of a session with devices on `device_sites`, with its payload's
    /// [`kind`](crate::wire::kind), in the order the logger records them and the live view
    /// shows them: per device site its state and command, then per site (patient,
    /// therapist) its link packets, telemetry and events.
    pub fn session_services(&self, device_sites: &[String]) -> Vec<(String, u32)> {
        use crate::wire::kind;
        let mut all = Vec::new();
        for site in device_sites {
            all.push((self.device_state(site), kind::DEVICE_STATE));
            all.push((self.device_command(site), kind::DEVICE_COMMAND));
        }
        for site in ["patient", "therapist"] {
            all.push((self.link(site), kind::SITE_PACKET));
            all.push((self.telemetry(site), kind::CONTROLLER_TELEMETRY));
            all.push((self.events(site), kind::WATCHDOG_EVENT));
        }
        all
    }
}

/// An iceoryx2 node with the process's own signal handling (see [`shutdown`]).
pub fn node(name: &str) -> Result<Node<Ipc>, TransportError> {
    node_of::<Ipc>(name)
}

/// An iceoryx2 node of service flavour `S` (e.g. iceoryx2's `ipc_threadsafe::Service`, whose
/// ports may be used from several threads; it joins the same services as [`Ipc`]), with the
/// process's own signal handling.
pub fn node_of<S: iceoryx2::service::Service>(name: &str) -> Result<Node<S>, TransportError> {
    quiet_iceoryx2_log();
    let node_name = NodeName::new(name).map_err(|e| err(TransportOp::NodeName, name, e))?;
    let node = NodeBuilder::new()
        .name(&node_name)
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<S>()
        .map_err(|e| err(TransportOp::Node, name, e))?;
    // Resources of crashed earlier runs (dead nodes) are removed before we start.
    let _ = node.try_cleanup_dead_nodes();
    Ok(node)
}

/// iceoryx2 logs warnings (e.g. "no config file") to the console; keep only errors.
pub fn quiet_iceoryx2_log() {
    set_log_level(LogLevel::Error);
}

/// Removes the resources of every dead node (crashed processes) of this machine.
/// Returns the number of nodes cleaned: the dead nodes counted before, less those still
/// there after (iceoryx2 already cleans dead nodes when a node is created, so its own
/// count of the explicit cleanup alone said 0 when it had removed them, issue 16).
pub fn cleanup_stale_resources() -> u64 {
    quiet_iceoryx2_log();
    let before = count_dead_nodes() as u64;
    let explicit = match NodeBuilder::new()
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<Ipc>()
    {
        Ok(n) => n.try_cleanup_dead_nodes().cleanups,
        Err(_) => 0,
    };
    let after = count_dead_nodes() as u64;
    before.saturating_sub(after).max(explicit)
}

/// Number of dead nodes (processes that died without cleaning up) on this machine.
pub fn count_dead_nodes() -> usize {
    quiet_iceoryx2_log();
    let mut n = 0;
    let _ = Node::<Ipc>::list(Config::global_config(), |state| {
        if matches!(state, NodeState::Dead(_)) {
            n += 1;
        }
        CallbackProgression::Continue
    });
    n
}

/// Opens (or creates) publish-subscribe service `name` with the session quality of service,
/// for any iceoryx2 service flavour `S` (ours, or a plain `ipc::Service` process).
fn open_service<S: iceoryx2::service::Service, T: Wire>(
    node: &Node<S>,
    name: &str,
) -> Result<iceoryx2::service::port_factory::publish_subscribe::PortFactory<S, T, ()>, TransportError>
{
    let sname: ServiceName = name
        .try_into()
        .map_err(|e| err(TransportOp::ServiceName, name, e))?;
    node.service_builder(&sname)
        .publish_subscribe::<T>()
        .enable_safe_overflow(true)
        .subscriber_max_buffer_size(SUBSCRIBER_BUFFER)
        .subscriber_max_borrowed_samples(2)
        .history_size(0)
        .max_subscribers(MAX_SUBSCRIBERS)
        .max_publishers(MAX_PUBLISHERS)
        .max_nodes(MAX_SUBSCRIBERS + MAX_PUBLISHERS + 2)
        .open_or_create()
        .map_err(|e| err(TransportOp::Service, name, e))
}

/// Why a publish failed: no sample could be loaned, or the send was refused. `Copy` and
/// formatted only on display, so a failing publish in the loop allocates nothing; the
/// publisher counts failures ([`WirePublisher::failed`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PublishError {
    /// The publisher had no free sample to loan.
    Loan,
    /// iceoryx2 refused the send.
    Send,
}

impl core::fmt::Display for PublishError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            PublishError::Loan => "publish: no sample to loan",
            PublishError::Send => "publish: send refused",
        })
    }
}
impl core::error::Error for PublishError {}

/// A typed publisher that stamps every header (version, kind, session, epoch, sequence,
/// send time). `publish` never blocks and never allocates (see [`pooled_rc`]) with the
/// default flavour [`Ipc`]; another flavour `S` (a thread-safe one for a relay) joins the
/// same services.
pub struct WirePublisher<T: Wire, S: iceoryx2::service::Service = Ipc> {
    port: Publisher<S, T, ()>,
    name: String,
    header: Header,
    published: u64,
    failed: u64,
}

impl<T: Wire, S: iceoryx2::service::Service> core::fmt::Debug for WirePublisher<T, S> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("WirePublisher")
            .field("name", &self.name)
            .field("published", &self.published)
            .finish()
    }
}

/// A fresh publisher epoch: pid and start time, so a restarted process differs.
pub fn new_epoch() -> u64 {
    let pid = u64::from(std::process::id());
    (pid << 40) ^ clock::realtime_ns() ^ clock::monotonic_ns().rotate_left(17)
}

impl<T: Wire, S: iceoryx2::service::Service> WirePublisher<T, S> {
    /// Opens (or creates) service `name` and a publisher on it for session `session_id`.
    pub fn new(node: &Node<S>, name: &str, session_id: u64) -> Result<Self, TransportError> {
        let service = open_service::<S, T>(node, name)?;
        let port = service
            .publisher_builder()
            .max_loaned_samples(2)
            .create()
            .map_err(|e| err(TransportOp::Publisher, name, e))?;
        Ok(Self {
            port,
            name: name.to_string(),
            header: Header {
                version: PROTOCOL_VERSION,
                kind: T::KIND,
                session_id,
                epoch: new_epoch(),
                seq: 0,
                stamp_ns: 0,
                reserved: 0,
            },
            published: 0,
            failed: 0,
        })
    }

    /// Publishes `msg` with a stamped header; returns the stamped copy's sequence number.
    pub fn publish(&mut self, msg: &T) -> Result<u64, PublishError> {
        let mut m = *msg;
        self.header.stamp_ns = clock::monotonic_ns();
        *m.header_mut() = self.header;
        self.publish_raw(&m)?;
        let seq = self.header.seq;
        self.header.seq += 1;
        Ok(seq)
    }

    /// Publishes `msg` exactly as given, header included (for tests that inject bad
    /// messages and for relays).
    pub fn publish_raw(&mut self, msg: &T) -> Result<(), PublishError> {
        let Ok(sample) = self.port.loan_uninit() else {
            self.failed += 1;
            return Err(PublishError::Loan);
        };
        let sample = sample.write_payload(*msg);
        match sample.send() {
            Ok(_) => {
                self.published += 1;
                Ok(())
            }
            Err(_) => {
                self.failed += 1;
                Err(PublishError::Send)
            }
        }
    }

    /// The header the next message will carry (before stamping).
    pub fn next_header(&self) -> Header {
        self.header
    }

    /// Messages published so far.
    pub fn published(&self) -> u64 {
        self.published
    }

    /// Failed publish attempts so far.
    pub fn failed(&self) -> u64 {
        self.failed
    }

    /// The service name.
    pub fn name(&self) -> &str {
        &self.name
    }
}

/// A typed subscriber. [`WireSubscriber::receive_valid`] hands out only validated
/// messages; [`WireSubscriber::receive_raw`] hands out everything (the logger).
pub struct WireSubscriber<T: Wire, S: iceoryx2::service::Service = Ipc> {
    port: Subscriber<S, T, ()>,
    name: String,
    validator: Validator,
}

impl<T: Wire, S: iceoryx2::service::Service> core::fmt::Debug for WireSubscriber<T, S> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("WireSubscriber")
            .field("name", &self.name)
            .field("counters", &self.validator.counters())
            .finish()
    }
}

impl<T: Wire, S: iceoryx2::service::Service> WireSubscriber<T, S> {
    /// Opens (or creates) service `name` and a subscriber for session `session_id`; a new
    /// source replaces the current one after `source_timeout_ns` of silence.
    pub fn new(
        node: &Node<S>,
        name: &str,
        session_id: u64,
        source_timeout_ns: u64,
    ) -> Result<Self, TransportError> {
        let service = open_service::<S, T>(node, name)?;
        let port = service
            .subscriber_builder()
            .buffer_size(SUBSCRIBER_BUFFER)
            .create()
            .map_err(|e| err(TransportOp::Subscriber, name, e))?;
        Ok(Self {
            port,
            name: name.to_string(),
            validator: Validator::new(session_id, source_timeout_ns),
        })
    }

    /// The next message as received, without validation.
    pub fn receive_raw(&mut self) -> Result<Option<T>, TransportError> {
        match self.port.receive() {
            Ok(Some(s)) => Ok(Some(*s.payload())),
            Ok(None) => Ok(None),
            Err(e) => Err(err(TransportOp::Receive, &self.name, e)),
        }
    }

    /// The next message that passes validation at `now_ns`; rejected ones are counted and
    /// skipped. `on_reject` sees each rejection (for logging).
    pub fn receive_valid(
        &mut self,
        now_ns: u64,
        mut on_reject: impl FnMut(&T, Reject),
    ) -> Result<Option<T>, TransportError> {
        loop {
            let (m, source) = match self.port.receive() {
                Ok(Some(s)) => (*s.payload(), s.header().publisher_id().value()),
                Ok(None) => return Ok(None),
                Err(e) => return Err(err(TransportOp::Receive, &self.name, e)),
            };
            match self.validator.check_from(&m, Some(source), now_ns) {
                Ok(()) => return Ok(Some(m)),
                Err(r) => on_reject(&m, r),
            }
        }
    }

    /// The validator (counters, last accept time).
    pub fn validator(&self) -> &Validator {
        &self.validator
    }

    /// The service name.
    pub fn name(&self) -> &str {
        &self.name
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wire::{DeviceState, session_id};

    /// A plain iceoryx2 `ipc::Service` process (a vendor driver, another language) and
    /// our pooled flavour share the same services.
    #[test]
    fn plain_iceoryx2_ipc_subscribers_receive_our_samples() {
        let name = format!(
            "telerehab/interop_{}/patient/device/state",
            std::process::id()
        );
        let sid = session_id("interop");
        let ours = node("interop-ours").unwrap();
        let mut publ = WirePublisher::<DeviceState>::new(&ours, &name, sid).unwrap();

        let plain = NodeBuilder::new()
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<ipc::Service>()
            .unwrap();
        // The same quality of service a plain process would ask for.
        let service = open_service::<ipc::Service, DeviceState>(&plain, &name).unwrap();
        let sub = service
            .subscriber_builder()
            .buffer_size(SUBSCRIBER_BUFFER)
            .create()
            .unwrap();

        let mut s = DeviceState {
            dof: 2,
            ..Default::default()
        };
        s.xdot[1] = -0.25;
        let seq = publ.publish(&s).unwrap();
        let got = sub
            .receive()
            .unwrap()
            .expect("sample reached the plain subscriber");
        assert_eq!(got.payload().header.seq, seq);
        assert_eq!(got.payload().header.session_id, sid);
        assert_eq!(got.payload().xdot[1], -0.25);
    }

    #[test]
    fn errors_name_the_operation_and_the_service() {
        let e = err(
            TransportOp::Service,
            "telerehab/s/patient/telemetry",
            "IncompatibleTypes",
        );
        assert_eq!(e.op, TransportOp::Service);
        assert_eq!(e.name, "telerehab/s/patient/telemetry");
        assert_eq!(
            e.to_string(),
            "service `telerehab/s/patient/telemetry`: \"IncompatibleTypes\""
        );
        let e = err(TransportOp::Receive, "t", 3);
        assert_eq!(e.to_string(), "receive on `t`: 3");
    }
}
