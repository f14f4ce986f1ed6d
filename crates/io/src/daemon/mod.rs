//! `telerehabd`: the controller daemon of one site.
//!
//! The loop runs on absolute deadlines (`clock_nanosleep(TIMER_ABSTIME)`) at the configured
//! rate, never blocks and does not allocate after start-up: it drains the device-state and
//! peer subscribers (validated: nothing rejected reaches a controller), passes peer packets
//! through the emulated network, runs the watchdog and the controller, publishes the device
//! command, the packet to the peer, the telemetry and any event. Telemetry leaves over
//! iceoryx2 (non-blocking, safe overflow); the logger is another process.
//!
//! Patient site (two-channel architecture, seed 000): sends its hand velocity `v_p`,
//! receives the therapist force `f_th_hat`, commands `f_th_mod = controller(v_p, f_th_hat)`.
//! Therapist site: a virtual therapist turns the received velocity into `f_th` per phase.
//!
//! Both run on `dof` Cartesian axes (1 to [`DAEMON_MAX_DOF`] = 3: x, y, z): the controllers
//! are `N = 3` instances of the core's laws, fed zeros on the unused axes, which are
//! commanded zero (see [`axes`]). Velocities, forces and telemetry carry every used axis;
//! the watchdog's safe state (force ramped to zero, damping held) applies to all of them.
//!
//! A device whose published `dof` differs from the configured `dof` is refused: the first
//! such device state stops the loop before it reaches a controller, the device gets the
//! safe stop command, and [`run`] returns an error naming `dof` (the process exits with 1).

pub mod axes;
pub mod cli;
pub mod config;
pub mod netem;
pub mod site;
pub mod timing;
pub mod watchdog;

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::transport::{clock, shutdown};
use crate::wire::RejectCounters;
pub use axes::DAEMON_MAX_DOF;
use config::{DaemonConfig, Role};
use site::{Next, Site};
use timing::TimingSummary;

/// Time the ports stay open after the loop stopped, so observers drain the last messages.
pub const LINGER_MS: u64 = 150;

/// Force reflection of one phase: FRR = mean ||f_th_mod|| / mean ||f_th_hat|| (seed 000
/// Table II), with `||.||` the Euclidean norm across the `dof` axes (the absolute value for
/// `dof = 1`), over the iterations in normal operation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PhaseFrr {
    /// Phase name.
    pub phase: String,
    /// Iterations counted.
    pub samples: u64,
    /// mean ||f_th_hat|| (N).
    pub mean_f_received: f64,
    /// mean ||f_th_mod|| (N).
    pub mean_f_commanded: f64,
    /// FRR (NaN-free: 0 when nothing was received).
    pub frr: f64,
}

/// One event in the stats.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EventRecord {
    /// Site time (s).
    pub t: f64,
    /// Event kind (see `wire::event_kind`).
    pub event: u32,
    /// Watchdog bits.
    pub watchdog: u32,
}

/// What a daemon reports on exit (written as JSON to `stats_path`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DaemonStats {
    /// Role.
    pub role: Role,
    /// Loop timing.
    pub timing: TimingSummary,
    /// Deadlines skipped after long overruns.
    pub skipped_deadlines: u64,
    /// Watchdog trips.
    pub watchdog_events: u64,
    /// Events (trips, recoveries).
    pub events: Vec<EventRecord>,
    /// Messages published per service.
    pub published: BTreeMap<String, u64>,
    /// Publish attempts that failed (no sample to loan, or send refused), all services.
    #[serde(default)]
    pub publish_failed: u64,
    /// Device-state receiver counters.
    pub device_rx: RejectCounters,
    /// Peer-packet receiver counters.
    pub peer_rx: RejectCounters,
    /// Emulated network drops: loss, overtaken, line full.
    pub network_dropped: [u64; 3],
    /// Packets superseded by a newer one due in the same iteration.
    pub network_coalesced: u64,
    /// Force reflection per phase (patient site).
    pub frr: Vec<PhaseFrr>,
}

/// Runs the daemon until SIGINT/SIGTERM (or [`shutdown::request`]) on absolute deadlines at
/// `cfg.rate` (Hz); returns its stats and writes them to `cfg.stats_path` when set.
pub fn run(cfg: &DaemonConfig) -> Result<DaemonStats, String> {
    clock::tighten_timer_slack();
    let start_ns = clock::monotonic_ns();
    let mut site = Site::open(cfg, start_ns)?;
    let period_ns = (1e9 / cfg.rate) as u64;
    let mut schedule = clock::Schedule::new(start_ns, period_ns);
    while !shutdown::requested() {
        let deadline = schedule.next_deadline();
        if !clock::sleep_until(deadline, shutdown::requested) {
            break;
        }
        let now = clock::monotonic_ns();
        if let Next::DeviceDofMismatch(d) = site.iterate(now, now.saturating_sub(deadline))? {
            eprintln!(
                "telerehabd[{}]: device publishes dof = {d}, configured dof = {}: stopping",
                cfg.role.site(),
                cfg.dof
            );
            break;
        }
        schedule.advance(clock::monotonic_ns());
    }
    let stats = site.finish(clock::monotonic_ns(), schedule.skipped())?;
    if let Some(path) = &cfg.stats_path {
        let text = serde_json::to_string_pretty(&stats).map_err(|x| x.to_string())?;
        std::fs::write(path, text).map_err(|x| format!("writing {path}: {x}"))?;
    }
    Ok(stats)
}
