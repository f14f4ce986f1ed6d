//! The live view: a session's telemetry served over the Foxglove WebSocket protocol
//! (`foxglove.websocket.v1`), so Foxglove (**Open connection > Foxglove WebSocket**,
//! `ws://127.0.0.1:8765`) plots it while the session runs, with the same topics, `ros2msg`
//! schemas and CDR messages as the session's MCAP log (see [`crate::logger`]).
//!
//! Nothing here is on a real-time path. The server is three kinds of ordinary threads in
//! the process that starts it (the session's orchestrator, or a daemon run with `--live`):
//!
//! - the **feed** ([`feed`]) subscribes to every service of the session over iceoryx2, like
//!   the logger, and every [`feed::POLL_MS`] ms copies the messages of each viewer's
//!   subscribed channels into that viewer's outbox; iceoryx2's safe overflow means the
//!   publishing loops never wait for it;
//! - the **acceptor** takes connections (at most [`MAX_VIEWERS`] at a time);
//! - one thread per **viewer** ([`viewer`]) moves frames from its outbox to its
//!   non-blocking socket. A viewer that reads too slowly (or not at all) loses the oldest
//!   frames of its outbox; they are counted ([`LiveStats::dropped`]) and reported in the
//!   session's summary. No viewer can slow the feed, another viewer or the session.
//!
//! The server has no authentication: it listens on the loopback address unless told
//! otherwise.

pub mod feed;
pub mod outbox;
pub mod protocol;
#[allow(unsafe_code)]
mod socket;
pub mod viewer;

use std::net::{SocketAddr, TcpListener, ToSocketAddrs};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, OnceLock};
use std::thread::JoinHandle;
use std::time::Duration;

use serde::{Deserialize, Serialize};

use crate::transport;
use crate::wire::{PROTOCOL_VERSION, session_id};
pub use viewer::ViewerStats;

/// The default address of the live view.
pub const DEFAULT_ADDR: &str = "127.0.0.1:8765";
/// Most viewers connected at a time; more are refused (counted).
pub const MAX_VIEWERS: usize = 8;

/// What to serve and where.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LiveOptions {
    /// Session name (services `telerehab/<session>/...`).
    pub session: String,
    /// Sites with a device (their state and command are served), as for the logger.
    pub device_sites: Vec<String>,
    /// Address to listen on (port 0: any free port, see [`LiveServer::local_addr`]).
    pub addr: SocketAddr,
}

/// Why the live view could not start; names the flag's value or the service.
#[derive(Debug)]
pub enum LiveError {
    /// The address is not `HOST:PORT`.
    Address {
        /// The address as written.
        addr: String,
        /// Why.
        reason: String,
    },
    /// Listening on the address failed (e.g. in use).
    Listen {
        /// The address.
        addr: SocketAddr,
        /// The operating system's reason.
        source: std::io::Error,
    },
    /// The session's services could not be subscribed to.
    Transport(String),
}

impl core::fmt::Display for LiveError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            LiveError::Address { addr, reason } => {
                write!(f, "`{addr}` is not an address HOST:PORT ({reason})")
            }
            LiveError::Listen { addr, source } => write!(f, "cannot listen on {addr}: {source}"),
            LiveError::Transport(e) => write!(f, "live view: {e}"),
        }
    }
}

impl std::error::Error for LiveError {}

/// Resolves `HOST:PORT` (`127.0.0.1:8765`, `localhost:9000`, `[::1]:8765`) to its first
/// address.
pub fn parse_addr(addr: &str) -> Result<SocketAddr, LiveError> {
    let err = |reason: String| LiveError::Address {
        addr: addr.to_string(),
        reason,
    };
    addr.to_socket_addrs()
        .map_err(|e| err(e.to_string()))?
        .next()
        .ok_or_else(|| err("it resolves to no address".to_string()))
}

/// What the live view did, for the session's summary.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct LiveStats {
    /// The URL viewers connect to (`ws://HOST:PORT`).
    pub url: String,
    /// Viewers that connected (handshake done).
    pub viewers: u64,
    /// Connections refused (more than [`MAX_VIEWERS`] at a time).
    pub refused: u64,
    /// Messages the feed took from the session's services.
    pub received: u64,
    /// Messages the feed itself missed (sequence gaps after each publisher's first
    /// message; 0 unless the feed thread stalled for a subscriber buffer's length).
    pub gaps: u64,
    /// Frames handed to viewers' sockets, all viewers.
    pub sent: u64,
    /// Frames dropped because a viewer did not keep up, all viewers (the session never
    /// waits for a viewer; its own messages and log are not affected).
    pub dropped: u64,
    /// Per viewer, in the order they left.
    pub per_viewer: Vec<ViewerStats>,
    /// Why the feed stopped early, if it did.
    pub error: Option<String>,
}

/// State shared by the feed, the acceptor and the viewers.
pub struct Shared {
    /// Stop the acceptor and the viewers (after their grace).
    stop: AtomicBool,
    /// Stop the feed.
    feed_stop: AtomicBool,
    /// `serverInfo`, `advertise`, number of channels.
    hello: OnceLock<(String, String, u32)>,
    viewers: Mutex<Vec<Arc<viewer::Viewer>>>,
    finished: Mutex<Vec<ViewerStats>>,
    accepted: AtomicU64,
    refused: AtomicU64,
}

impl core::fmt::Debug for Shared {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("Shared")
            .field("stop", &self.stop)
            .field("accepted", &self.accepted)
            .finish()
    }
}

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

impl Shared {
    fn hello(&self) -> (String, String, u32) {
        self.hello.get().cloned().unwrap_or_default()
    }
    fn add_viewer(&self, v: Arc<viewer::Viewer>) {
        lock(&self.viewers).push(v);
        self.accepted.fetch_add(1, Ordering::Relaxed);
    }
    fn remove_viewer(&self, v: &Arc<viewer::Viewer>) {
        lock(&self.viewers).retain(|x| !Arc::ptr_eq(x, v));
    }
}

/// What the feed thread counted.
#[derive(Debug, Default)]
struct FeedCounts {
    received: u64,
    gaps: u64,
    error: Option<String>,
}

/// A running live view; [`LiveServer::stop`] (or dropping it) stops it.
#[derive(Debug)]
pub struct LiveServer {
    shared: Arc<Shared>,
    addr: SocketAddr,
    feed: Option<JoinHandle<FeedCounts>>,
    acceptor: Option<JoinHandle<()>>,
}

fn run_feed(
    shared: Arc<Shared>,
    session: String,
    device_sites: Vec<String>,
    ready: std::sync::mpsc::SyncSender<Result<Vec<protocol::ChannelInfo>, String>>,
) -> FeedCounts {
    let opened = transport::node("telerehab-live")
        .and_then(|node| feed::open(&node, &session, &device_sites).map(|s| (node, s)));
    let (_node, (mut sources, channels)) = match opened {
        Ok(x) => x,
        Err(e) => {
            let _ = ready.send(Err(e.to_string()));
            return FeedCounts::default();
        }
    };
    let _ = ready.send(Ok(channels));
    let mut counts = FeedCounts::default();
    let m2r = feed::mono_to_real();
    let mut buf = Vec::with_capacity(1024);
    let mut snapshot: Vec<Arc<viewer::Viewer>> = Vec::new();
    let period = Duration::from_millis(feed::POLL_MS);
    loop {
        // Read the flag first: the last pass after it drains everything published before.
        let stop = shared.feed_stop.load(Ordering::Relaxed);
        snapshot.clear();
        snapshot.extend(lock(&shared.viewers).iter().cloned());
        for (i, s) in sources.iter_mut().enumerate() {
            let chan = i as u32 + 1;
            let mut sink = |stamp: u64, cdr: &[u8]| {
                for v in &snapshot {
                    let mut st = v.lock();
                    if let Some(&sub) = st.subs.get(&chan) {
                        st.outbox.push(protocol::message_data(sub, stamp, cdr));
                    }
                }
            };
            match s.drain(m2r, &mut buf, &mut sink) {
                Ok(n) => counts.received += n,
                Err(e) => {
                    counts.error = Some(e.to_string());
                    counts.gaps = sources.iter().map(|s| s.gaps()).sum();
                    return counts;
                }
            }
        }
        for v in &snapshot {
            v.wake.notify_one();
        }
        if stop {
            break;
        }
        std::thread::sleep(period);
    }
    counts.gaps = sources.iter().map(|s| s.gaps()).sum();
    counts
}

fn run_acceptor(listener: TcpListener, shared: Arc<Shared>) {
    let mut handles: Vec<JoinHandle<()>> = Vec::new();
    while !shared.stop.load(Ordering::Relaxed) {
        handles.retain(|h| !h.is_finished());
        match listener.accept() {
            Ok((stream, _)) => {
                if handles.len() >= MAX_VIEWERS {
                    shared.refused.fetch_add(1, Ordering::Relaxed);
                    drop(stream);
                    continue;
                }
                let sh = shared.clone();
                let spawned = std::thread::Builder::new()
                    .name("live-viewer".into())
                    .spawn(move || {
                        if let Some(s) = viewer::serve(stream, sh.clone()) {
                            lock(&sh.finished).push(s);
                        }
                    });
                match spawned {
                    Ok(h) => handles.push(h),
                    Err(_) => {
                        shared.refused.fetch_add(1, Ordering::Relaxed);
                    }
                }
            }
            Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {
                std::thread::sleep(Duration::from_millis(10));
            }
            Err(_) => std::thread::sleep(Duration::from_millis(10)),
        }
    }
    for h in handles {
        let _ = h.join();
    }
}

impl LiveServer {
    /// Listens on `opts.addr`, subscribes to the session's services and starts serving.
    /// Returns once the subscribers exist, so nothing published after is missed.
    pub fn start(opts: &LiveOptions) -> Result<LiveServer, LiveError> {
        let listener = TcpListener::bind(opts.addr).map_err(|source| LiveError::Listen {
            addr: opts.addr,
            source,
        })?;
        let addr = listener.local_addr().map_err(|source| LiveError::Listen {
            addr: opts.addr,
            source,
        })?;
        listener
            .set_nonblocking(true)
            .map_err(|source| LiveError::Listen { addr, source })?;
        let shared = Arc::new(Shared {
            stop: AtomicBool::new(false),
            feed_stop: AtomicBool::new(false),
            hello: OnceLock::new(),
            viewers: Mutex::new(Vec::new()),
            finished: Mutex::new(Vec::new()),
            accepted: AtomicU64::new(0),
            refused: AtomicU64::new(0),
        });
        let (tx, rx) = std::sync::mpsc::sync_channel(1);
        let (sh, session, sites) = (
            shared.clone(),
            opts.session.clone(),
            opts.device_sites.clone(),
        );
        let feed = std::thread::Builder::new()
            .name("live-feed".into())
            .spawn(move || run_feed(sh, session, sites, tx))
            .map_err(|e| LiveError::Transport(format!("cannot start the feed thread: {e}")))?;
        let channels = match rx.recv() {
            Ok(Ok(c)) => c,
            Ok(Err(e)) => {
                let _ = feed.join();
                return Err(LiveError::Transport(e));
            }
            Err(_) => {
                let _ = feed.join();
                return Err(LiveError::Transport("the feed thread failed".into()));
            }
        };
        let name = format!("telerehab {} ({})", env!("CARGO_PKG_VERSION"), opts.session);
        let _ = shared.hello.set((
            protocol::server_info(
                &name,
                &opts.session,
                session_id(&opts.session),
                PROTOCOL_VERSION,
            ),
            protocol::advertise(&channels),
            channels.len() as u32,
        ));
        let sh = shared.clone();
        let acceptor = std::thread::Builder::new()
            .name("live-accept".into())
            .spawn(move || run_acceptor(listener, sh));
        let acceptor = match acceptor {
            Ok(h) => h,
            Err(e) => {
                shared.feed_stop.store(true, Ordering::Relaxed);
                let _ = feed.join();
                return Err(LiveError::Transport(format!(
                    "cannot start the acceptor thread: {e}"
                )));
            }
        };
        Ok(LiveServer {
            shared,
            addr,
            feed: Some(feed),
            acceptor: Some(acceptor),
        })
    }

    /// The address it listens on.
    pub fn local_addr(&self) -> SocketAddr {
        self.addr
    }

    /// `ws://HOST:PORT`.
    pub fn url(&self) -> String {
        format!("ws://{}", self.addr)
    }

    /// Viewers connected now.
    pub fn viewers_connected(&self) -> usize {
        lock(&self.shared.viewers).len()
    }

    fn shut_down(&mut self) -> FeedCounts {
        // The feed first (its last pass queues everything published so far), then the
        // viewers (which send what is queued, for a short grace) and the acceptor.
        self.shared.feed_stop.store(true, Ordering::Relaxed);
        let counts = self
            .feed
            .take()
            .and_then(|h| h.join().ok())
            .unwrap_or_default();
        self.shared.stop.store(true, Ordering::Relaxed);
        if let Some(h) = self.acceptor.take() {
            let _ = h.join();
        }
        counts
    }

    /// Stops serving (the viewers are disconnected) and returns the stats.
    pub fn stop(mut self) -> LiveStats {
        let counts = self.shut_down();
        let per_viewer = std::mem::take(&mut *lock(&self.shared.finished));
        LiveStats {
            url: self.url(),
            viewers: self.shared.accepted.load(Ordering::Relaxed),
            refused: self.shared.refused.load(Ordering::Relaxed),
            received: counts.received,
            gaps: counts.gaps,
            sent: per_viewer.iter().map(|v| v.sent).sum(),
            dropped: per_viewer.iter().map(|v| v.dropped).sum(),
            per_viewer,
            error: counts.error,
        }
    }
}

impl Drop for LiveServer {
    fn drop(&mut self) {
        if self.feed.is_some() || self.acceptor.is_some() {
            self.shut_down();
        }
    }
}

/// One line for a summary: `live view ws://...: N viewers, sent, dropped`.
pub fn summary_line(s: &LiveStats) -> String {
    let plural = if s.viewers == 1 { "" } else { "s" };
    let mut line = format!(
        "live view {}: {} viewer{plural}, {} frames sent, {} dropped (slow viewers lose samples, the session does not wait)",
        s.url, s.viewers, s.sent, s.dropped
    );
    if s.gaps > 0 {
        line.push_str(&format!(", {} missed by the feed", s.gaps));
    }
    if s.refused > 0 {
        line.push_str(&format!(", {} connections refused", s.refused));
    }
    if let Some(e) = &s.error {
        line.push_str(&format!(", stopped early: {e}"));
    }
    line
}
