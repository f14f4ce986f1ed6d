//! The outbound side of a bridge: this site's iceoryx2 samples, put on zenoh from zenoh's own
//! worker thread.
//!
//! A task on zenoh's receive runtime (the one worker every zenoh runtime of the link's
//! processes hands over to, [`crate::zconfig::ZENOH_RUNTIME_LAYOUT`]) waits for the site
//! daemon's notification on the listener's file descriptor, drains the site's subscribers and
//! puts each admitted sample on zenoh. zenoh's transmit task then runs on the same thread
//! right after: a put from a thread of our own woke that worker first, one more hand-over
//! between sleeping threads per packet (each one costs a halted vCPU's wake-up on a VM).
//! A fallback deadline ([`crate::bridge::BridgeSettings::poll`], at tokio's 1 ms timer
//! granularity) catches a publisher that does not notify.
//!
//! The ports are of iceoryx2's thread-safe flavour, so the task may own them on zenoh's
//! runtime; they join the same services as the daemon's.

use std::os::fd::{AsRawFd, RawFd};
use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::time::Duration;

use telerehab_io::transport::wake::WakeListener;
use telerehab_io::transport::{self, Node, ThreadSafeIpc, WireSubscriber, clock};
use telerehab_io::wire::{ControllerTelemetry, SitePacket, WatchdogEvent, Wire};
use tokio::io::Interest;
use tokio::io::unix::AsyncFd;
use tokio::sync::Notify;
use zenoh::Wait;
use zenoh::qos::{CongestionControl, Priority};

use crate::bridge::{BridgeError, Counters, admit, be, record};
use crate::zconfig::LinkOptions;

/// The iceoryx2 side of one outbound key.
enum OutPort {
    Link(WireSubscriber<SitePacket, ThreadSafeIpc>),
    Events(WireSubscriber<WatchdogEvent, ThreadSafeIpc>),
    Telemetry(WireSubscriber<ControllerTelemetry, ThreadSafeIpc>),
}

/// Everything the task owns: the node outlives the ports (field order = drop order).
struct Outbound {
    ports: Vec<OutPort>,
    pubs: Vec<zenoh::pubsub::Publisher<'static>>,
    wake: WakeListener<ThreadSafeIpc>,
    _node: Node<ThreadSafeIpc>,
    sid: u64,
    counters: Arc<Counters>,
    poll: Duration,
}

/// The listener's descriptor for tokio's reactor; owned by the listener, never closed here.
struct ListenerFd(RawFd);

impl AsRawFd for ListenerFd {
    fn as_raw_fd(&self) -> RawFd {
        self.0
    }
}

/// The running task: asked to stop with [`OutboundTask::stop`], which waits (bounded) until
/// it has dropped its ports.
pub struct OutboundTask {
    stop: Arc<Notify>,
    done: std::sync::mpsc::Receiver<Result<(), BridgeError>>,
    ended: Option<Result<(), BridgeError>>,
}

impl OutboundTask {
    /// The task's failure, once it has ended with one (an iceoryx2 receive that failed).
    pub fn failed(&mut self) -> Option<BridgeError> {
        if self.ended.is_none() {
            self.ended = self.done.try_recv().ok();
        }
        self.ended.clone().and_then(Result::err)
    }

    /// Stops the task and waits (at most `limit`) until it has dropped its ports: its
    /// result, or an error when it did not end in time.
    pub fn stop(mut self, limit: Duration) -> Result<(), BridgeError> {
        // A permit is kept when the task is not waiting right now: no stop is lost.
        self.stop.notify_one();
        match self.ended.take() {
            Some(r) => r,
            None => self.done.recv_timeout(limit).unwrap_or_else(|_| {
                Err(BridgeError(format!(
                    "the outbound task did not end within {} ms",
                    limit.as_millis()
                )))
            }),
        }
    }
}

/// Opens this site's outbound ports and zenoh publishers for `keys` and starts the task on
/// zenoh's receive runtime.
pub fn start(
    opts: &LinkOptions,
    session: &zenoh::Session,
    keys: &[String],
    sid: u64,
    poll: Duration,
    counters: Arc<Counters>,
) -> Result<OutboundTask, BridgeError> {
    let node =
        transport::node_of::<ThreadSafeIpc>(&format!("telerehab-link-out-{}", opts.end.site()))
            .map_err(be)?;
    let n = opts.end.names();
    let site = opts.end.site();
    let timeout = u64::MAX; // raw receive: no source switching
    let mut ports = Vec::new();
    let mut pubs = Vec::new();
    for key in keys {
        let (port, prio) = if *key == n.link(site) {
            (
                OutPort::Link(WireSubscriber::new(&node, key, sid, timeout).map_err(be)?),
                Priority::RealTime,
            )
        } else if *key == n.events(site) {
            (
                OutPort::Events(WireSubscriber::new(&node, key, sid, timeout).map_err(be)?),
                Priority::InteractiveHigh,
            )
        } else {
            (
                OutPort::Telemetry(WireSubscriber::new(&node, key, sid, timeout).map_err(be)?),
                Priority::Data,
            )
        };
        let p = session
            .declare_publisher(key.clone())
            .express(true)
            .priority(prio)
            .congestion_control(CongestionControl::Drop)
            .wait()
            .map_err(|e| BridgeError(format!("zenoh publisher `{key}`: {e}")))?;
        ports.push(port);
        pubs.push(p);
    }
    // Woken by the site's daemon after each publication.
    let wake = WakeListener::<ThreadSafeIpc>::new(&node, &n.link(site)).map_err(be)?;
    let out = Outbound {
        ports,
        pubs,
        wake,
        _node: node,
        sid,
        counters,
        poll,
    };
    let stop = Arc::new(Notify::new());
    let (done_tx, done) = std::sync::mpsc::channel();
    let s = stop.clone();
    zenoh_runtime::ZRuntime::RX.spawn(async move {
        let r = out.run(&s).await;
        let _ = done_tx.send(r);
    });
    Ok(OutboundTask {
        stop,
        done,
        ended: None,
    })
}

impl Outbound {
    /// Until `stop`, or until a receive fails (its error).
    async fn run(mut self, stop: &Notify) -> Result<(), BridgeError> {
        // SAFETY: the descriptor is the listener's, which `self` owns and closes only when
        // dropped, after `fd` (dropped at the end of this function); it always returns the
        // same descriptor.
        let fd = unsafe {
            AsyncFd::register_with_interest(ListenerFd(self.wake.fd()), Interest::READABLE)
        }
        .map_err(|e| e.to_string());
        if let Err(e) = &fd {
            eprintln!(
                "telerehab link: the outbound side cannot wait on its iceoryx2 event ({e}); \
                 it looks every {} us instead",
                self.poll.as_micros()
            );
        }
        let mut woken = false;
        let mut result = Ok(());
        loop {
            if let Err(e) = self.drain_all(woken).await {
                result = Err(e);
                break;
            }
            let wait = async {
                match &fd {
                    Ok(fd) => match tokio::time::timeout(self.poll, fd.readable()).await {
                        Ok(Ok(mut ready)) => {
                            // Cleared before the notifications are taken: one that comes
                            // after is a new edge, seen at the next wait.
                            ready.clear_ready();
                            self.wake.consume();
                            true
                        }
                        Ok(Err(_)) => {
                            tokio::time::sleep(self.poll).await;
                            false
                        }
                        Err(_) => false,
                    },
                    Err(_) => {
                        tokio::time::sleep(self.poll).await;
                        false
                    }
                }
            };
            tokio::select! {
                w = wait => woken = w,
                _ = stop.notified() => break,
            }
        }
        // The reactor lets go of the descriptor before the listener closes it.
        drop(fd);
        result
    }

    /// Drains every port, [`BURST`] samples per port at a time, letting zenoh's transmit
    /// task (on this same thread) send between the bursts: a put that found zenoh's queue
    /// full would wait for it (1 ms) on the very thread that empties it, and then drop.
    async fn drain_all(&mut self, woken: bool) -> Result<(), BridgeError> {
        loop {
            let mut more = false;
            let (sid, c) = (self.sid, &*self.counters);
            for (i, port) in self.ports.iter_mut().enumerate() {
                let p = &self.pubs[i];
                let put = |b: &[u8]| match p.put(b.to_vec()).wait() {
                    Ok(()) => {
                        c.sent[i].fetch_add(1, Ordering::Relaxed);
                    }
                    Err(_) => {
                        c.put_failed.fetch_add(1, Ordering::Relaxed);
                    }
                };
                more |= match port {
                    OutPort::Link(s) => drain(s, sid, put, c, Some(woken))?,
                    OutPort::Events(s) => drain(s, sid, put, c, None)?,
                    OutPort::Telemetry(s) => drain(s, sid, put, c, None)?,
                };
            }
            if !more {
                return Ok(());
            }
            tokio::task::yield_now().await;
        }
    }
}

/// Samples a port puts before the task lets zenoh's transmit task run: well under the 16
/// batches of zenoh's queue of the link packets.
pub const BURST: usize = 4;

/// Puts up to [`BURST`] pending samples of `sub` that pass [`admit`] (counts the rest);
/// true when there may be more. For the link packets (`link = Some(woken)`) also how long
/// each waited and what woke the bridge.
fn drain<T: Wire>(
    sub: &mut WireSubscriber<T, ThreadSafeIpc>,
    sid: u64,
    mut put: impl FnMut(&[u8]),
    c: &Counters,
    link: Option<bool>,
) -> Result<bool, BridgeError> {
    for _ in 0..BURST {
        let Some(m) = sub.receive_raw().map_err(be)? else {
            return Ok(false);
        };
        match admit::<T>(m.as_bytes(), sid) {
            Ok(m) => {
                put(m.as_bytes());
                if let Some(woken) = link {
                    record(
                        &c.outbound_ns,
                        clock::monotonic_ns().saturating_sub(m.header().stamp_ns),
                    );
                    let n = if woken {
                        &c.link_sent_on_wake
                    } else {
                        &c.link_sent_on_fallback
                    };
                    n.fetch_add(1, Ordering::Relaxed);
                }
            }
            Err(_) => {
                c.dropped_out.fetch_add(1, Ordering::Relaxed);
            }
        }
    }
    Ok(true)
}
