//! Counting the link handshakes that failed, from zenoh's own diagnostics.
//!
//! zenoh (1.10.2) refuses a peer without a valid certificate inside its link acceptor and
//! offers no counter or callback for it: all that is left of a refusal is a `tracing` event
//! (QUIC: `QUIC acceptor failed: ...` at WARN from `zenoh_link_commons`; TLS over TCP: `Can
//! not accept TLS connection: ...` at DEBUG from `zenoh_link_tls`). [`init`] installs the
//! process's tracing subscriber (zenoh's log lines on stderr, filtered by `RUST_LOG`,
//! default `error`) with a layer that counts those two events by reason, whatever
//! `RUST_LOG` says. The count includes handshakes that failed for other reasons (a peer
//! that timed out mid-handshake); the reasons say which.

use std::collections::BTreeMap;
use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};

use tracing::field::{Field, Visit};
use tracing_subscriber::filter::{EnvFilter, Targets};
use tracing_subscriber::layer::{Context, Layer, SubscriberExt};
use tracing_subscriber::util::SubscriberInitExt;

/// Handshakes that failed since [`init`].
static FAILED: AtomicU64 = AtomicU64::new(0);
/// Their reasons (at most [`MAX_REASONS`] distinct, each at most 160 characters).
static REASONS: Mutex<BTreeMap<String, u64>> = Mutex::new(BTreeMap::new());
const MAX_REASONS: usize = 16;

/// The message prefixes of a failed handshake, per protocol.
const PREFIXES: [&str; 2] = ["QUIC acceptor failed", "Can not accept TLS connection"];

/// Handshakes that failed so far, and how many per reason.
pub fn failed() -> (u64, BTreeMap<String, u64>) {
    let reasons = REASONS.lock().map(|r| r.clone()).unwrap_or_default();
    (FAILED.load(Ordering::Relaxed), reasons)
}

/// Whether `message` reports a failed handshake; its reason if so.
pub fn reason_of(message: &str) -> Option<&str> {
    PREFIXES
        .iter()
        .find_map(|p| message.strip_prefix(p))
        .map(|r| r.trim_start_matches([':', ' ']))
}

/// Counts one failed handshake with its reason.
fn record(reason: &str) {
    FAILED.fetch_add(1, Ordering::Relaxed);
    // zenoh's errors end with their source location (` at /path/...`): not a reason.
    let reason = reason.split(" at /").next().unwrap_or(reason);
    let short: String = reason.chars().take(160).collect();
    if let Ok(mut r) = REASONS.lock()
        && (r.contains_key(&short) || r.len() < MAX_REASONS)
    {
        *r.entry(short).or_default() += 1;
    }
}

struct Message(String);

impl Visit for Message {
    fn record_debug(&mut self, field: &Field, value: &dyn core::fmt::Debug) {
        if field.name() == "message" {
            self.0 = format!("{value:?}");
        }
    }
    fn record_str(&mut self, field: &Field, value: &str) {
        if field.name() == "message" {
            self.0 = value.to_string();
        }
    }
}

struct Counter;

impl<S: tracing::Subscriber> Layer<S> for Counter {
    fn on_event(&self, event: &tracing::Event<'_>, _: Context<'_, S>) {
        let mut m = Message(String::new());
        event.record(&mut m);
        if let Some(r) = reason_of(&m.0) {
            record(r);
        }
    }
}

/// Installs the tracing subscriber: zenoh's diagnostics on stderr (`RUST_LOG`, default
/// `error`) and the handshake counter. A second call does nothing.
pub fn init() {
    let log = tracing_subscriber::fmt::layer()
        .with_writer(std::io::stderr)
        .with_target(true)
        .with_filter(EnvFilter::try_from_default_env().unwrap_or_else(|_| EnvFilter::new("error")));
    let counter = Counter.with_filter(
        Targets::new()
            .with_target("zenoh_link_commons", tracing::Level::WARN)
            .with_target("zenoh_link_tls", tracing::Level::DEBUG),
    );
    let _ = tracing_subscriber::registry()
        .with(log)
        .with(counter)
        .try_init();
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_two_refusal_messages_are_recognised_and_others_are_not() {
        assert_eq!(
            reason_of("QUIC acceptor failed: TransportError(peer sent no certificates)"),
            Some("TransportError(peer sent no certificates)")
        );
        assert_eq!(
            reason_of("Can not accept TLS connection: invalid peer certificate: UnknownIssuer"),
            Some("invalid peer certificate: UnknownIssuer")
        );
        assert_eq!(reason_of("Accepted TLS connection on 10.0.0.1"), None);
        assert_eq!(reason_of("Gossip is disabled"), None);
    }

    #[test]
    fn an_event_of_a_refusal_is_counted_by_reason() {
        let before = failed().0;
        let sub =
            tracing_subscriber::registry().with(Counter.with_filter(
                Targets::new().with_target("zenoh_link_commons", tracing::Level::WARN),
            ));
        tracing::subscriber::with_default(sub, || {
            tracing::warn!(target: "zenoh_link_commons::quic::unicast", "QUIC acceptor failed: {}", "bad cert at /src/x.rs:1");
            // Another crate's warning, and a refusal below the counter's level: not counted.
            tracing::warn!(target: "zenoh::net", "QUIC acceptor failed: {}", "elsewhere");
            tracing::debug!(target: "zenoh_link_commons::quic::unicast", "QUIC acceptor failed: quiet");
        });
        let (n, reasons) = failed();
        assert_eq!(n - before, 1);
        assert!(
            reasons.get("bad cert").copied().unwrap_or(0) >= 1,
            "{reasons:?}"
        );
        assert!(!reasons.contains_key("elsewhere"));
    }
}
