//! One viewer (a Foxglove client): its WebSocket handshake (subprotocol
//! `foxglove.websocket.v1` required), `serverInfo` and `advertise`, its subscriptions, and
//! the thread that moves frames from its outbox to its socket.
//!
//! The socket is non-blocking: the thread never waits on the viewer. When the kernel buffer
//! is full the frames stay in the outbox, which drops its oldest ones (counted), so a slow
//! viewer sees fresh samples with holes rather than old samples late.

use std::collections::BTreeMap;
use std::io::ErrorKind;
use std::net::{SocketAddr, TcpStream};
use std::sync::atomic::Ordering;
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::time::{Duration, Instant};

use serde::{Deserialize, Serialize};
use tungstenite::handshake::HandshakeError;
use tungstenite::handshake::server::{ErrorResponse, Request, Response};
use tungstenite::protocol::WebSocketConfig;
use tungstenite::{Message, WebSocket};

use super::Shared;
use super::outbox::Outbox;
use super::protocol::{self, ClientOp, StatusLevel};

/// Frames an outbox holds (about 0.2 s of a full session's telemetry).
pub const OUTBOX_FRAMES: usize = 1024;
/// Longest a handshake may take (s).
pub const HANDSHAKE_TIMEOUT_S: u64 = 5;
/// How long a viewer's queued frames may still go out after the session stopped (ms).
pub const STOP_GRACE_MS: u64 = 300;
/// Frames moved to the socket per turn of the loop.
const BATCH: usize = 256;
/// Longest sleep of the loop when there is nothing to do (ms).
const IDLE_MS: u64 = 2;

/// What a viewer got, reported when it leaves (or the server stops).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ViewerStats {
    /// The viewer's address.
    pub peer: String,
    /// Channels it was subscribed to when it left.
    pub subscriptions: usize,
    /// Frames queued for it (messages of its subscribed channels).
    pub queued: u64,
    /// Frames handed to its socket.
    pub sent: u64,
    /// Frames dropped because it did not keep up (or left unsent at the stop).
    pub dropped: u64,
    /// How long it was connected (s).
    pub connected_s: f64,
}

/// A viewer's subscriptions and outbox, shared between the feed and its thread.
#[derive(Debug)]
pub struct ViewerState {
    /// Channel id -> subscription id.
    pub subs: BTreeMap<u32, u32>,
    /// Frames waiting to go out.
    pub outbox: Outbox,
}

/// A connected viewer.
#[derive(Debug)]
pub struct Viewer {
    /// Its address.
    pub peer: SocketAddr,
    /// Subscriptions and outbox.
    pub state: Mutex<ViewerState>,
    /// Signalled when frames were queued.
    pub wake: Condvar,
}

impl Viewer {
    /// The state, also after a panicking holder (the data stays consistent: plain pushes).
    pub fn lock(&self) -> MutexGuard<'_, ViewerState> {
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }
}

fn would_block(e: &tungstenite::Error) -> bool {
    matches!(e, tungstenite::Error::Io(io) if io.kind() == ErrorKind::WouldBlock)
}

/// True when the client's `Sec-WebSocket-Protocol` list offers [`protocol::SUBPROTOCOL`].
fn offers_subprotocol(req: &Request) -> bool {
    req.headers()
        .get_all("Sec-WebSocket-Protocol")
        .iter()
        .filter_map(|v| v.to_str().ok())
        .flat_map(|v| v.split(','))
        .any(|p| p.trim() == protocol::SUBPROTOCOL)
}

fn handshake(stream: TcpStream, shared: &Shared) -> Option<WebSocket<TcpStream>> {
    let config = WebSocketConfig::default()
        .read_buffer_size(16 * 1024)
        .write_buffer_size(16 * 1024)
        .max_write_buffer_size(256 * 1024)
        .max_message_size(Some(1 << 20))
        .max_frame_size(Some(1 << 20));
    let callback = |req: &Request, mut resp: Response| -> Result<Response, ErrorResponse> {
        if !offers_subprotocol(req) {
            let mut e = ErrorResponse::new(Some(format!(
                "this server speaks the Foxglove WebSocket protocol: offer the subprotocol {}\n",
                protocol::SUBPROTOCOL
            )));
            *e.status_mut() = tungstenite::http::StatusCode::BAD_REQUEST;
            return Err(e);
        }
        resp.headers_mut().insert(
            "Sec-WebSocket-Protocol",
            tungstenite::http::HeaderValue::from_static(protocol::SUBPROTOCOL),
        );
        Ok(resp)
    };
    let until = Instant::now() + Duration::from_secs(HANDSHAKE_TIMEOUT_S);
    let mut attempt = tungstenite::accept_hdr_with_config(stream, callback, Some(config));
    loop {
        match attempt {
            Ok(ws) => return Some(ws),
            Err(HandshakeError::Interrupted(mid)) => {
                if Instant::now() > until || shared.stop.load(Ordering::Relaxed) {
                    return None;
                }
                std::thread::sleep(Duration::from_millis(IDLE_MS));
                attempt = mid.handshake();
            }
            Err(HandshakeError::Failure(_)) => return None,
        }
    }
}

/// Answers a client's text frame; returns a `status` reply when it was refused.
fn handle_op(text: &str, viewer: &Viewer, n_channels: u32) -> Option<String> {
    let warn = |m: String| Some(protocol::status(StatusLevel::Warning, &m));
    match protocol::parse_client_op(text) {
        Err(e) => warn(format!("ignored a request: {e}")),
        Ok(ClientOp::Subscribe(pairs)) => {
            let mut st = viewer.lock();
            let mut refused = Vec::new();
            for (sub, chan) in pairs {
                if chan == 0 || chan > n_channels {
                    refused.push(format!("channel {chan} is not advertised"));
                } else if st.subs.values().any(|s| *s == sub) {
                    refused.push(format!("subscription id {sub} is already in use"));
                } else if let std::collections::btree_map::Entry::Vacant(e) = st.subs.entry(chan) {
                    e.insert(sub);
                } else {
                    refused.push(format!("channel {chan} is already subscribed"));
                }
            }
            (!refused.is_empty()).then(|| {
                protocol::status(
                    StatusLevel::Warning,
                    &format!("subscribe: {}", refused.join("; ")),
                )
            })
        }
        Ok(ClientOp::Unsubscribe(ids)) => {
            viewer.lock().subs.retain(|_, s| !ids.contains(s));
            None
        }
        Ok(ClientOp::Unsupported(op)) => warn(format!("operation `{op}` is not supported")),
    }
}

/// Serves one viewer until it leaves or the server stops (plus [`STOP_GRACE_MS`] to send
/// what is queued); returns its stats, `None` when the handshake failed.
pub fn serve(stream: TcpStream, shared: Arc<Shared>) -> Option<ViewerStats> {
    let peer = stream.peer_addr().ok()?;
    stream.set_nonblocking(true).ok()?;
    let _ = stream.set_nodelay(true);
    let _ = super::socket::limit_send_buffer(&stream, super::socket::SEND_BUFFER);
    let mut ws = handshake(stream, &shared)?;
    let (info, adv, n_channels) = shared.hello();
    let connected = Instant::now();
    let viewer = Arc::new(Viewer {
        peer,
        state: Mutex::new(ViewerState {
            subs: BTreeMap::new(),
            outbox: Outbox::new(OUTBOX_FRAMES),
        }),
        wake: Condvar::new(),
    });
    let mut sent = 0u64;
    let mut write_full = 0u64;
    let mut ok = true;
    for text in [info, adv] {
        match ws.write(Message::text(text)) {
            Ok(()) => {}
            Err(e) if would_block(&e) => {}
            Err(_) => ok = false,
        }
    }
    shared.add_viewer(viewer.clone());

    let mut blocked = false;
    let mut batch: Vec<Vec<u8>> = Vec::with_capacity(BATCH);
    let mut grace_until: Option<Instant> = None;
    while ok {
        if grace_until.is_none() && shared.stop.load(Ordering::Relaxed) {
            grace_until = Some(Instant::now() + Duration::from_millis(STOP_GRACE_MS));
        }
        // Frames to send, or a short wait for them.
        {
            let mut st = viewer.lock();
            if let Some(t) = grace_until
                && (Instant::now() >= t || (st.outbox.is_empty() && !blocked))
            {
                break;
            }
            if st.outbox.is_empty() || blocked {
                st = viewer
                    .wake
                    .wait_timeout(st, Duration::from_millis(IDLE_MS))
                    .map(|(g, _)| g)
                    .unwrap_or_else(|e| e.into_inner().0);
            }
            if !blocked {
                st.outbox.take(BATCH, &mut batch);
            }
        }
        if blocked {
            match ws.flush() {
                Ok(()) => blocked = false,
                Err(e) if would_block(&e) => {}
                Err(_) => break,
            }
        }
        let mut frames = batch.drain(..);
        for frame in frames.by_ref() {
            match ws.write(Message::binary(frame)) {
                Ok(()) => sent += 1,
                // Queued in the WebSocket's buffer; the kernel's is full.
                Err(e) if would_block(&e) => {
                    sent += 1;
                    blocked = true;
                }
                Err(tungstenite::Error::WriteBufferFull(_)) => {
                    write_full += 1;
                    blocked = true;
                }
                Err(_) => {
                    ok = false;
                    break;
                }
            }
        }
        // Frames left of the batch when the connection failed.
        write_full += frames.len() as u64;
        drop(frames);
        if ok && !blocked {
            match ws.flush() {
                Ok(()) => {}
                Err(e) if would_block(&e) => blocked = true,
                Err(_) => break,
            }
        }
        // The viewer's requests (and pings, which tungstenite answers).
        loop {
            match ws.read() {
                Ok(Message::Text(t)) => {
                    if let Some(reply) = handle_op(t.as_str(), &viewer, n_channels) {
                        match ws.write(Message::text(reply)) {
                            Ok(()) => {}
                            Err(e) if would_block(&e) => blocked = true,
                            Err(_) => ok = false,
                        }
                    }
                }
                Ok(_) => {}
                Err(e) if would_block(&e) => break,
                Err(_) => {
                    ok = false;
                    break;
                }
            }
        }
    }
    shared.remove_viewer(&viewer);
    let _ = ws.close(None);
    let _ = ws.flush();
    let st = viewer.lock();
    Some(ViewerStats {
        peer: peer.to_string(),
        subscriptions: st.subs.len(),
        queued: st.outbox.pushed(),
        sent,
        // Every queued frame is sent, overflowed, refused by a full buffer or left over.
        dropped: st.outbox.overflowed() + write_full + st.outbox.len() as u64,
        connected_s: connected.elapsed().as_secs_f64(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn viewer() -> Viewer {
        Viewer {
            peer: "127.0.0.1:1".parse().unwrap(),
            state: Mutex::new(ViewerState {
                subs: BTreeMap::new(),
                outbox: Outbox::new(4),
            }),
            wake: Condvar::new(),
        }
    }

    #[test]
    fn subscriptions_follow_the_requests_and_refusals_say_why() {
        let v = viewer();
        let sub = |pairs: &str| format!(r#"{{"op":"subscribe","subscriptions":[{pairs}]}}"#);
        assert_eq!(
            handle_op(
                &sub(r#"{"id":5,"channelId":1},{"id":6,"channelId":2}"#),
                &v,
                3
            ),
            None
        );
        assert_eq!(v.lock().subs, BTreeMap::from([(1, 5), (2, 6)]));
        // Channel 0 and 4 are not advertised (3 channels, ids from 1); id 5 is taken;
        // channel 2 is subscribed already. Nothing changes, each refusal is named.
        for (req, why) in [
            (r#"{"id":7,"channelId":0}"#, "channel 0 is not advertised"),
            (r#"{"id":7,"channelId":4}"#, "channel 4 is not advertised"),
            (
                r#"{"id":5,"channelId":3}"#,
                "subscription id 5 is already in use",
            ),
            (
                r#"{"id":7,"channelId":2}"#,
                "channel 2 is already subscribed",
            ),
        ] {
            let reply = handle_op(&sub(req), &v, 3).expect("a status");
            assert!(
                reply.contains(why) && reply.contains("\"level\":1"),
                "{reply}"
            );
        }
        assert_eq!(v.lock().subs, BTreeMap::from([(1, 5), (2, 6)]));
        assert_eq!(
            handle_op(r#"{"op":"unsubscribe","subscriptionIds":[5,99]}"#, &v, 3),
            None
        );
        assert_eq!(v.lock().subs, BTreeMap::from([(2, 6)]));
        assert!(
            handle_op("not json", &v, 3)
                .unwrap()
                .contains("ignored a request")
        );
    }
}
