//! `telerehab log`: subscribes to every state, command, packet, telemetry and event
//! service of a session and writes one MCAP file: chunked, zstd-compressed, chunk and data
//! CRCs on, header profile `ros2` ([`PROFILE`]), one `ros2msg` schema per payload type
//! (each field with its meaning and unit as a `#` comment) with `cdr` messages (the
//! payload bytes, see [`crate::wire`]), decodable to named fields by the official mcap
//! readers, ROS 2 tools and Foxglove.
//!
//! The loggers' subscribers hold two seconds of messages and the logger drains them every
//! [`POLL_MS`] ms, sleeping in between; the publishing loops never wait for it. Every chunk
//! is closed and flushed at least every [`FLUSH_MS`] ms, and after every flush the file on
//! disk is a complete MCAP file ([`sink`]), so after a crash (even SIGKILL) the official
//! readers' default path reads everything up to the last flushed chunk. Gaps in each publisher's sequence
//! are detected and written to the file's `telerehab.gaps` metadata and the stats.

pub mod read;
pub mod sink;

use std::collections::BTreeMap;
use std::fs::File;
use std::path::{Path, PathBuf};

use clap::Args;
use mcap::records::{MessageHeader, Metadata};
use serde::{Deserialize, Serialize};

use crate::transport::{self, ServiceNames, TransportError, WireSubscriber, clock, shutdown};
use crate::wire::{
    ControllerTelemetry, DeviceCommand, DeviceState, PROTOCOL_VERSION, SitePacket, WatchdogEvent,
    Wire, session_id,
};

/// The MCAP writer of the log: non-seeking, over the [`sink::CrashSafeFile`].
pub type LogWriter = mcap::Writer<mcap::write::NoSeek<sink::CrashSafeFile>>;

/// Poll period of the subscribers (ms).
pub const POLL_MS: u64 = 2;
/// Longest time a message waits in an open chunk (ms).
pub const FLUSH_MS: u64 = 200;
/// Target uncompressed chunk size (bytes).
pub const CHUNK_SIZE: u64 = 512 * 1024;
/// The file's header profile: MCAP's well-known `ros2` profile (`ros2msg` schemas, `cdr`
/// messages, `offered_qos_profiles` channel metadata), so ROS 2 tools and Foxglove read the
/// file as a ROS 2 recording.
pub const PROFILE: &str = "ros2";
/// The `offered_qos_profiles` channel metadata of the `ros2` profile (rosbag2's YAML):
/// keep last (the subscribers' buffer, [`transport::SUBSCRIBER_BUFFER`] messages),
/// reliable, volatile, no deadline or lifespan, automatic liveliness. The transport is
/// iceoryx2 shared memory, not DDS; this describes its behaviour to ROS tools.
pub fn offered_qos_profiles() -> String {
    let never = "\n    sec: 9223372036\n    nsec: 854775807";
    format!(
        "- history: 1\n  depth: {}\n  reliability: 1\n  durability: 2\n  deadline:{never}\n  \
         lifespan:{never}\n  liveliness: 1\n  liveliness_lease_duration:{never}\n  \
         avoid_ros_namespace_conventions: false\n",
        transport::SUBSCRIBER_BUFFER
    )
}

/// Why the logger stopped: names the service or the file.
#[derive(Debug)]
pub enum LogError {
    /// A service could not be opened or received from.
    Transport(TransportError),
    /// A file or directory (the log's directory, the log, the ready file) could not be
    /// created or written.
    Io {
        /// The file or directory.
        path: PathBuf,
        /// The operating system's reason.
        source: std::io::Error,
    },
    /// The MCAP writer failed on the log file.
    Mcap {
        /// The log file.
        path: PathBuf,
        /// The mcap writer's reason.
        source: mcap::McapError,
    },
    /// Another logger of the session runs (its pid named).
    Claim(transport::claim::ClaimError),
    /// The stats file (`--stats`) could not be written.
    Stats {
        /// The stats file.
        path: PathBuf,
        /// The reason.
        source: std::io::Error,
    },
}

impl core::fmt::Display for LogError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            LogError::Transport(e) => e.fmt(f),
            LogError::Claim(e) => e.fmt(f),
            LogError::Io { path, source } => write!(f, "{}: {source}", path.display()),
            LogError::Mcap { path, source } => write!(f, "{}: {source}", path.display()),
            LogError::Stats { path, source } => write!(f, "writing {}: {source}", path.display()),
        }
    }
}

impl std::error::Error for LogError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            LogError::Transport(e) => Some(e),
            LogError::Claim(e) => Some(e),
            LogError::Io { source, .. } | LogError::Stats { source, .. } => Some(source),
            LogError::Mcap { source, .. } => Some(source),
        }
    }
}

impl From<TransportError> for LogError {
    fn from(e: TransportError) -> Self {
        LogError::Transport(e)
    }
}

fn io_error(path: &Path) -> impl Fn(std::io::Error) -> LogError + '_ {
    move |source| LogError::Io {
        path: path.to_path_buf(),
        source,
    }
}

fn mcap_error(path: &Path) -> impl Fn(mcap::McapError) -> LogError + '_ {
    move |source| LogError::Mcap {
        path: path.to_path_buf(),
        source,
    }
}

/// Log a session to MCAP.
#[derive(Debug, Clone, Args)]
pub struct LogArgs {
    /// Session name.
    #[arg(long, default_value = "default")]
    pub session: String,
    /// Output MCAP file.
    #[arg(long, default_value = "session.mcap")]
    pub out: PathBuf,
    /// Sites that have a device (their state and command services are logged).
    #[arg(long = "device-site", default_values_t = vec!["patient".to_string()])]
    pub device_sites: Vec<String>,
    /// Write stats JSON here on exit.
    #[arg(long)]
    pub stats: Option<String>,
    /// Create this file once every subscriber is connected.
    #[arg(long)]
    pub ready_file: Option<PathBuf>,
}

/// Accounting of one publisher (epoch) on one channel.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct SourceReport {
    /// Messages logged.
    pub logged: u64,
    /// Sequence numbers missing (including those before the first logged message).
    pub gaps: u64,
    /// Messages whose sequence did not advance (duplicates, stale injections).
    pub out_of_order: u64,
    /// Messages whose sequence jumped further ahead than the source could have reached
    /// (forged headers, see [`crate::wire::Validator::max_advance`]); logged, not counted
    /// as gaps.
    pub jumped: u64,
    /// Highest in-order sequence number logged.
    pub last_seq: u64,
}

/// Largest number of publishers (epochs) tracked per channel; messages of further ones are
/// logged and counted in [`ChannelReport::untracked`].
pub const MAX_SOURCES: usize = 64;

/// Per-channel accounting.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ChannelReport {
    /// Messages logged.
    pub logged: u64,
    /// Sequence numbers missing (including those before the first logged message), summed
    /// over the sources: each publisher epoch has its own sequence.
    pub gaps: u64,
    /// Messages whose sequence did not advance (duplicates, stale injections).
    pub out_of_order: u64,
    /// Publisher epochs seen (restarts, foreign publishers).
    pub sources: u64,
    /// First missing ranges `[from, to)` (at most 64 listed).
    pub gap_ranges: Vec<(u64, u64)>,
    /// Messages with implausible sequence jumps (see [`SourceReport::jumped`]).
    #[serde(default)]
    pub jumped: u64,
    /// Messages of publishers beyond the first [`MAX_SOURCES`].
    #[serde(default)]
    pub untracked: u64,
    /// Per publisher epoch.
    #[serde(default)]
    pub by_epoch: BTreeMap<u64, SourceReport>,
}

/// What the logger reports on exit.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct LogStats {
    /// The MCAP file.
    pub path: String,
    /// Per topic.
    pub channels: BTreeMap<String, ChannelReport>,
    /// Total logged.
    pub logged: u64,
    /// Total gaps.
    pub gaps: u64,
}

/// Sequence accounting of one channel: per publisher epoch, so that a foreign or restarted
/// publisher interleaved with the real one never makes the real one's sequence look like a
/// gap (issue 16: one foreign packet gave 2 518 "lost"), and a forged jump never counts as
/// 2^63 lost messages.
#[derive(Debug, Default)]
pub struct GapTracker {
    /// Per epoch: next expected sequence and the stamp of the newest in-order message (ns).
    next: BTreeMap<u64, (u64, u64)>,
    report: ChannelReport,
}

impl GapTracker {
    /// Accounts one message of publisher `epoch` with sequence `seq` sent at `stamp_ns`.
    pub fn see(&mut self, epoch: u64, seq: u64, stamp_ns: u64) {
        let r = &mut self.report;
        r.logged += 1;
        if !self.next.contains_key(&epoch) {
            if self.next.len() >= MAX_SOURCES {
                r.untracked += 1;
                return;
            }
            self.next.insert(epoch, (0, stamp_ns));
            r.sources += 1;
        }
        let Some((next, last_stamp)) = self.next.get_mut(&epoch) else {
            return;
        };
        let src = r.by_epoch.entry(epoch).or_default();
        src.logged += 1;
        if seq < *next {
            r.out_of_order += 1;
            src.out_of_order += 1;
            return;
        }
        let dt = stamp_ns.saturating_sub(*last_stamp);
        let bound = crate::wire::SEQUENCE_SLACK.saturating_add(
            (u128::from(dt) * u128::from(crate::wire::MAX_SOURCE_RATE_HZ) / 1_000_000_000) as u64,
        );
        if seq - *next > bound {
            r.jumped += 1;
            src.jumped += 1;
            return;
        }
        if seq > *next {
            r.gaps += seq - *next;
            src.gaps += seq - *next;
            if r.gap_ranges.len() < 64 {
                r.gap_ranges.push((*next, seq));
            }
        }
        *next = seq + 1;
        *last_stamp = stamp_ns;
        src.last_seq = seq;
    }

    /// The report so far.
    pub fn report(&self) -> &ChannelReport {
        &self.report
    }
}

/// The per-channel accounting of a log file read back (for a logger that died before it
/// wrote its stats): the same [`GapTracker`] over every message's header.
pub fn reports_from_log(log: &read::LogContents) -> BTreeMap<String, ChannelReport> {
    let mut out = BTreeMap::new();
    for (topic, msgs) in &log.topics {
        let mut t = GapTracker::default();
        for m in msgs {
            // CDR encapsulation (4 bytes), then the header: version, kind (u32), session,
            // epoch, seq, stamp (u64).
            let d = &m.data;
            let u64_at = |o: usize| {
                d.get(o..o + 8)
                    .map(|b| u64::from_le_bytes(b.try_into().unwrap_or([0; 8])))
            };
            if let (Some(epoch), Some(seq), Some(stamp)) = (u64_at(20), u64_at(28), u64_at(36)) {
                t.see(epoch, seq, stamp);
            }
        }
        out.insert(topic.clone(), t.report);
    }
    out
}

trait Drain {
    /// Writes every pending message to `w` (the log file `out`).
    fn drain(
        &mut self,
        w: &mut LogWriter,
        out: &Path,
        buf: &mut Vec<u8>,
        mono_to_real: i128,
    ) -> Result<u64, LogError>;
    fn topic(&self) -> &str;
    fn report(&self) -> ChannelReport;
}

struct LogChannel<T: Wire> {
    sub: WireSubscriber<T>,
    channel_id: u16,
    tracker: GapTracker,
}

impl<T: Wire> Drain for LogChannel<T> {
    fn drain(
        &mut self,
        w: &mut LogWriter,
        out: &Path,
        buf: &mut Vec<u8>,
        mono_to_real: i128,
    ) -> Result<u64, LogError> {
        let mut n = 0;
        while let Some(m) = self.sub.receive_raw()? {
            let h = *m.header();
            self.tracker.see(h.epoch, h.seq, h.stamp_ns);
            m.to_cdr(buf);
            let publish = (h.stamp_ns as i128 + mono_to_real).max(0) as u64;
            let header = MessageHeader {
                channel_id: self.channel_id,
                sequence: h.seq as u32,
                log_time: clock::realtime_ns(),
                publish_time: publish,
            };
            w.write_to_known_channel(&header, buf)
                .map_err(mcap_error(out))?;
            n += 1;
        }
        Ok(n)
    }
    fn topic(&self) -> &str {
        self.sub.name()
    }
    fn report(&self) -> ChannelReport {
        self.tracker.report.clone()
    }
}

fn add_channel<T: Wire>(
    node: &iceoryx2::prelude::Node<transport::Ipc>,
    w: &mut LogWriter,
    out: &Path,
    schemas: &mut BTreeMap<&'static str, u16>,
    topic: &str,
    sid: u64,
) -> Result<Box<dyn Drain>, LogError> {
    let schema_id = match schemas.get(T::SCHEMA_NAME) {
        Some(id) => *id,
        None => {
            let id = w
                .add_schema(T::SCHEMA_NAME, "ros2msg", T::ros2msg_schema().as_bytes())
                .map_err(mcap_error(out))?;
            schemas.insert(T::SCHEMA_NAME, id);
            id
        }
    };
    let mut meta = BTreeMap::new();
    meta.insert("protocol_version".to_string(), PROTOCOL_VERSION.to_string());
    meta.insert("payload_type".to_string(), T::SCHEMA_NAME.to_string());
    meta.insert("offered_qos_profiles".to_string(), offered_qos_profiles());
    let channel_id = w
        .add_channel(schema_id, topic, "cdr", &meta)
        .map_err(mcap_error(out))?;
    // The logger only observes: no validation drops anything, everything is logged.
    let sub = WireSubscriber::<T>::new(node, topic, sid, u64::MAX)?;
    Ok(Box::new(LogChannel {
        sub,
        channel_id,
        tracker: GapTracker::default(),
    }))
}

/// Runs the logger until SIGINT/SIGTERM; returns its stats.
pub fn run(args: &LogArgs) -> Result<LogStats, LogError> {
    let names = ServiceNames::new(&args.session);
    let sid = session_id(&args.session);
    // One logger per session on this machine (refused naming the holder's pid).
    let _claim = transport::claim::claim(&args.session, "logger").map_err(LogError::Claim)?;
    let node = transport::node("telerehab-log")?;
    let out = args.out.as_path();
    if let Some(dir) = out.parent()
        && !dir.as_os_str().is_empty()
    {
        std::fs::create_dir_all(dir).map_err(io_error(dir))?;
    }
    let file = File::create(out).map_err(io_error(out))?;
    let opts = mcap::WriteOptions::new()
        .compression(Some(mcap::Compression::Zstd))
        .chunk_size(Some(CHUNK_SIZE))
        .use_chunks(true)
        // Chunks built in memory and written whole: never a placeholder length on disk.
        .disable_seeking(true)
        .calculate_chunk_crcs(true)
        .calculate_data_section_crc(true)
        .calculate_summary_section_crc(true)
        .profile(PROFILE)
        .library(format!("telerehab-io {}", env!("CARGO_PKG_VERSION")));
    let mut w = opts
        .create(mcap::write::NoSeek::new(sink::CrashSafeFile::new(file)))
        .map_err(mcap_error(out))?;
    let mut session_meta = BTreeMap::new();
    session_meta.insert("session".to_string(), args.session.clone());
    session_meta.insert("session_id".to_string(), sid.to_string());
    session_meta.insert("protocol_version".to_string(), PROTOCOL_VERSION.to_string());
    session_meta.insert("services_prefix".to_string(), names.prefix());
    w.write_metadata(&Metadata {
        name: "telerehab.session".to_string(),
        metadata: session_meta,
    })
    .map_err(mcap_error(out))?;

    let mut schemas = BTreeMap::new();
    let mut chans: Vec<Box<dyn Drain>> = Vec::new();
    for (name, k) in names.session_services(&args.device_sites) {
        use crate::wire::kind as K;
        let (node, w, schemas) = (&node, &mut w, &mut schemas);
        chans.push(match k {
            K::DEVICE_STATE => add_channel::<DeviceState>(node, w, out, schemas, &name, sid)?,
            K::DEVICE_COMMAND => add_channel::<DeviceCommand>(node, w, out, schemas, &name, sid)?,
            K::SITE_PACKET => add_channel::<SitePacket>(node, w, out, schemas, &name, sid)?,
            K::CONTROLLER_TELEMETRY => {
                add_channel::<ControllerTelemetry>(node, w, out, schemas, &name, sid)?
            }
            _ => add_channel::<WatchdogEvent>(node, w, out, schemas, &name, sid)?,
        });
    }
    w.flush().map_err(mcap_error(out))?;
    if let Some(ready) = &args.ready_file {
        std::fs::write(ready, b"ready\n").map_err(io_error(ready))?;
    }

    let mono_to_real = clock::realtime_ns() as i128 - clock::monotonic_ns() as i128;
    let mut buf = Vec::with_capacity(1024);
    let period = POLL_MS * 1_000_000;
    let mut schedule = clock::Schedule::new(clock::monotonic_ns(), period);
    let mut last_flush = clock::monotonic_ns();
    let mut pending = 0u64;
    loop {
        let stop = shutdown::requested();
        for c in chans.iter_mut() {
            pending += c.drain(&mut w, out, &mut buf, mono_to_real)?;
        }
        let now = clock::monotonic_ns();
        if pending > 0 && now.saturating_sub(last_flush) >= FLUSH_MS * 1_000_000 {
            w.flush().map_err(mcap_error(out))?;
            last_flush = now;
            pending = 0;
        }
        if stop {
            break;
        }
        clock::sleep_until(schedule.next_deadline(), shutdown::requested);
        schedule.advance(clock::monotonic_ns());
    }

    let mut stats = LogStats {
        path: args.out.display().to_string(),
        ..Default::default()
    };
    let mut gaps_meta = BTreeMap::new();
    for c in &chans {
        let r = c.report();
        stats.logged += r.logged;
        stats.gaps += r.gaps;
        gaps_meta.insert(
            c.topic().to_string(),
            format!(
                "logged={} gaps={} out_of_order={} sources={}",
                r.logged, r.gaps, r.out_of_order, r.sources
            ),
        );
        stats.channels.insert(c.topic().to_string(), r);
    }
    gaps_meta.insert("total_logged".to_string(), stats.logged.to_string());
    gaps_meta.insert("total_gaps".to_string(), stats.gaps.to_string());
    w.write_metadata(&Metadata {
        name: "telerehab.gaps".to_string(),
        metadata: gaps_meta,
    })
    .map_err(mcap_error(out))?;
    w.finish().map_err(mcap_error(out))?;
    w.into_inner()
        .into_inner()
        .finish()
        .map_err(io_error(out))?;
    if let Some(path) = &args.stats {
        let stats_error = |source| LogError::Stats {
            path: PathBuf::from(path),
            source,
        };
        let text = serde_json::to_string_pretty(&stats)
            .map_err(|e| stats_error(std::io::Error::from(e)))?;
        std::fs::write(path, text).map_err(stats_error)?;
    }
    Ok(stats)
}
