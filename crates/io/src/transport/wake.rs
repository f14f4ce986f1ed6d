//! Wake-ups between processes: an iceoryx2 event service beside a publish-subscribe service
//! of the same name. A publisher that wants its subscribers woken notifies after it
//! published ([`WakeNotifier::notify`]); a subscriber's loop sleeps in
//! [`WakeListener::wait_until`] until a notification or an absolute deadline, whichever
//! comes first, then drains its subscriber as before. Nothing busy-waits: the listener's
//! file descriptor is waited on with `ppoll`, whose timeout is a high-resolution timer
//! (the thread's timer slack applies, 1 ns after [`super::clock::tighten_timer_slack`]).
//!
//! A notification only says "look now": the data still comes through the validated
//! subscriber, so a notification without a sample (or from another process) costs one
//! empty drain and nothing else. A publisher that does not notify (a plain iceoryx2
//! driver, a test injector) is still read, at the waiter's own deadline.
//!
//! iceoryx2 sends one datagram per idle-to-notified transition only, so a notifier never
//! blocks and never fills the listener's socket, even when nobody waits.

use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::prelude::*;

use super::{Ipc, MAX_PUBLISHERS, MAX_SUBSCRIBERS, TransportError, TransportOp, clock, err};

/// Opens (or creates) event service `name` with the session's limits (the same for every
/// side, so `open_or_create` agrees whoever comes first).
fn open_event<S: iceoryx2::service::Service>(
    node: &Node<S>,
    name: &str,
) -> Result<iceoryx2::service::port_factory::event::PortFactory<S>, TransportError> {
    let sname: ServiceName = name
        .try_into()
        .map_err(|e| err(TransportOp::ServiceName, name, e))?;
    node.service_builder(&sname)
        .event()
        .max_listeners(MAX_SUBSCRIBERS)
        .max_notifiers(MAX_PUBLISHERS)
        .max_nodes(MAX_SUBSCRIBERS + MAX_PUBLISHERS + 2)
        .open_or_create()
        .map_err(|e| err(TransportOp::Service, name, e))
}

/// The notifying side: wakes every [`WakeListener`] of event service `name`. The flavour
/// `S` is [`Ipc`] by default; a thread-safe one (for a relay) notifies the same listeners.
pub struct WakeNotifier<S: iceoryx2::service::Service = Ipc> {
    port: Notifier<S>,
    name: String,
    sent: u64,
    failed: u64,
}

impl<S: iceoryx2::service::Service> core::fmt::Debug for WakeNotifier<S> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("WakeNotifier")
            .field("name", &self.name)
            .field("sent", &self.sent)
            .finish()
    }
}

impl<S: iceoryx2::service::Service> WakeNotifier<S> {
    /// Opens (or creates) event service `name` and a notifier on it.
    pub fn new(node: &Node<S>, name: &str) -> Result<Self, TransportError> {
        let service = open_event(node, name)?;
        let port = service
            .notifier_builder()
            .create()
            .map_err(|e| err(TransportOp::Publisher, name, e))?;
        Ok(Self {
            port,
            name: name.to_string(),
            sent: 0,
            failed: 0,
        })
    }

    /// Wakes the listeners (none: nothing happens). Never blocks; a refused notification
    /// is counted ([`WakeNotifier::failed`]), the waiter then wakes at its own deadline.
    pub fn notify(&mut self) {
        match self.port.notify() {
            Ok(_) => self.sent += 1,
            Err(_) => self.failed += 1,
        }
    }

    /// Notifications sent.
    pub fn sent(&self) -> u64 {
        self.sent
    }

    /// Notifications refused.
    pub fn failed(&self) -> u64 {
        self.failed
    }

    /// The event service name.
    pub fn name(&self) -> &str {
        &self.name
    }
}

/// Why [`WakeListener::wait_until`] returned.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Wake {
    /// A notification arrived, at this monotonic time (ns).
    Event(u64),
    /// The deadline passed without a notification; the monotonic time (ns) after it.
    Deadline(u64),
    /// A signal interrupted the wait and the caller's `interrupted()` said to stop.
    Interrupted,
}

/// The waiting side of event service `name`. The flavour `S` is [`Ipc`] by default; a
/// thread-safe one may be waited on from an async runtime ([`WakeListener::fd`]).
pub struct WakeListener<S: iceoryx2::service::Service = Ipc> {
    port: Listener<S>,
    fd: i32,
    name: String,
}

impl<S: iceoryx2::service::Service> core::fmt::Debug for WakeListener<S> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("WakeListener")
            .field("name", &self.name)
            .finish()
    }
}

impl<S: iceoryx2::service::Service> WakeListener<S>
where
    Listener<S>: FileDescriptorBased,
{
    /// Opens (or creates) event service `name` and a listener on it.
    pub fn new(node: &Node<S>, name: &str) -> Result<Self, TransportError> {
        let service = open_event(node, name)?;
        let port = service
            .listener_builder()
            .create()
            .map_err(|e| err(TransportOp::Subscriber, name, e))?;
        // SAFETY: the descriptor stays owned by the listener, which outlives every use
        // (both are fields of `self`); it is only polled, never closed or read here.
        let fd = unsafe { port.file_descriptor().native_handle() };
        Ok(Self {
            port,
            fd,
            name: name.to_string(),
        })
    }

    /// Sleeps until a notification arrives or the monotonic time `deadline_ns` passes,
    /// whichever is first; consumes the pending notifications. A notification already
    /// pending returns at once; a deadline already past returns at once (after checking for
    /// a pending notification). A signal that interrupts the wait returns
    /// [`Wake::Interrupted`] when `interrupted()` says so, otherwise the wait resumes.
    /// Allocates nothing.
    pub fn wait_until(&self, deadline_ns: u64, interrupted: impl Fn() -> bool) -> Wake {
        loop {
            let now = clock::monotonic_ns();
            let left = deadline_ns.saturating_sub(now);
            let ts = libc::timespec {
                tv_sec: (left / 1_000_000_000) as libc::time_t,
                tv_nsec: (left % 1_000_000_000) as libc::c_long,
            };
            let mut pfd = libc::pollfd {
                fd: self.fd,
                events: libc::POLLIN,
                revents: 0,
            };
            // SAFETY: one valid pollfd, a valid timespec, no signal mask change.
            let r = unsafe { libc::ppoll(&mut pfd, 1, &ts, core::ptr::null()) };
            let after = clock::monotonic_ns();
            if r > 0 {
                self.consume();
                return Wake::Event(after);
            }
            if r == 0 {
                return Wake::Deadline(after);
            }
            if std::io::Error::last_os_error().raw_os_error() == Some(libc::EINTR) {
                if interrupted() {
                    return Wake::Interrupted;
                }
                continue;
            }
            // Any other failure of ppoll: do not spin on it; sleep to the deadline instead.
            if !clock::sleep_until(deadline_ns, &interrupted) {
                return Wake::Interrupted;
            }
            return Wake::Deadline(clock::monotonic_ns());
        }
    }

    /// Takes every pending notification without waiting.
    pub fn consume(&self) {
        let _ = self.port.try_wait(|_| {});
    }

    /// The listener's file descriptor, readable while a notification is pending; owned by
    /// the listener (to be polled only, never read or closed).
    pub fn fd(&self) -> i32 {
        self.fd
    }

    /// The event service name.
    pub fn name(&self) -> &str {
        &self.name
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(tag: &str) -> String {
        format!(
            "telerehab/wake_{tag}_{}/patient/device/state",
            std::process::id()
        )
    }

    #[test]
    fn a_notification_wakes_the_listener_before_its_deadline_and_is_consumed() {
        let n = crate::transport::node("wake-test").unwrap();
        let name = names("notify");
        let listener = WakeListener::new(&n, &name).unwrap();
        let mut notifier = WakeNotifier::new(&n, &name).unwrap();
        let t0 = clock::monotonic_ns();
        // Nothing pending: the deadline (2 ms) is reached, not earlier.
        match listener.wait_until(t0 + 2_000_000, || false) {
            Wake::Deadline(t) => assert!(t >= t0 + 2_000_000),
            w => panic!("expected the deadline, got {w:?}"),
        }
        notifier.notify();
        let t1 = clock::monotonic_ns();
        // A pending notification returns at once, far before a 5 s deadline.
        match listener.wait_until(t1 + 5_000_000_000, || false) {
            Wake::Event(t) => assert!(t < t1 + 5_000_000_000),
            w => panic!("expected the event, got {w:?}"),
        }
        // It was consumed: the next wait runs to its deadline again.
        let t2 = clock::monotonic_ns();
        assert!(matches!(
            listener.wait_until(t2 + 1_000_000, || false),
            Wake::Deadline(_)
        ));
        assert_eq!(notifier.sent(), 1);
        assert_eq!(notifier.failed(), 0);
    }

    #[test]
    fn a_notifier_without_listeners_never_blocks_or_fails() {
        let n = crate::transport::node("wake-test-alone").unwrap();
        let mut notifier = WakeNotifier::new(&n, &names("alone")).unwrap();
        for _ in 0..10_000 {
            notifier.notify();
        }
        assert_eq!(notifier.failed(), 0);
    }
}
