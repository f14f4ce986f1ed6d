//! `telerehabd`: the controller daemon of one site.
//!
//! The loop is woken by the device's state (an iceoryx2 event the device sends after each
//! state), with its own absolute-deadline timer at the configured rate as the fallback (no
//! device, a silent device: [`timing::Pacer`]); an iteration never blocks and does not
//! allocate after start-up: it drains the device-state and
//! peer subscribers (validated: nothing rejected reaches a controller), passes peer packets
//! through the emulated network, runs the watchdog and the controller, publishes the device
//! command, the packet to the peer, the telemetry and any event. Telemetry leaves over
//! iceoryx2 (non-blocking, safe overflow); the logger is another process.
//!
//! Patient site (two-channel architecture, \[mtdpc\]): sends its hand velocity `v_p`,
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
pub mod law;
pub mod netem;
pub mod site;
pub mod timing;
pub mod watchdog;

use std::borrow::Cow;
use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::transport::{self, clock, shutdown};
use crate::wire::RejectCounters;
pub use axes::DAEMON_MAX_DOF;
use config::{DaemonConfig, Role};
use site::{Next, Site};
use timing::TimingSummary;

/// Time the ports stay open after the loop stopped, so observers drain the last messages.
pub const LINGER_MS: u64 = 150;

/// Force reflection of one phase: FRR = mean ||f_th_mod|| / mean ||f_th_hat|| (\[mtdpc\]
/// Table II), with `||.||` the Euclidean norm across the `dof` axes (the absolute value for
/// `dof = 1`), over the iterations in normal operation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PhaseFrr {
    /// Phase name.
    pub phase: String,
    /// Iterations counted (0: the phase never ran, e.g. cut off by `--duration`).
    pub samples: u64,
    /// mean ||f_th_hat|| (N); `None` (JSON `null`) when the phase never ran.
    pub mean_f_received: Option<f64>,
    /// mean ||f_th_mod|| (N); `None` (JSON `null`) when the phase never ran.
    pub mean_f_commanded: Option<f64>,
    /// FRR; `None` (JSON `null`) when it is 0/0: the phase never ran, or nothing was
    /// received in it (a phase without therapy).
    pub frr: Option<f64>,
}

impl PhaseFrr {
    /// The FRR of phase `phase` from its accumulators: `samples` iterations, the sums of
    /// ||f_th_hat|| and ||f_th_mod|| (N).
    pub fn from_sums(phase: String, samples: u64, sum_received: f64, sum_commanded: f64) -> Self {
        let ran = samples > 0;
        let n = samples as f64;
        Self {
            phase,
            samples,
            mean_f_received: ran.then(|| sum_received / n),
            mean_f_commanded: ran.then(|| sum_commanded / n),
            frr: (ran && sum_received > 0.0).then(|| sum_commanded / sum_received),
        }
    }
}

/// One event in the stats.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EventRecord {
    /// Site time (s).
    pub t: f64,
    /// Event kind (see `wire::event_kind`).
    pub event: u32,
    /// Watchdog bits.
    pub watchdog: u32,
    /// What happened, one of [`event_text`]'s names (`tripped`, `recovered`, `engaged`,
    /// ...).
    #[serde(default)]
    pub name: Cow<'static, str>,
    /// Why, in words (`peer silent longer than watchdog.peer_timeout`, ...).
    #[serde(default)]
    pub reason: Cow<'static, str>,
    /// Time since the last device state at the event (s; -1: none yet).
    #[serde(default)]
    pub device_silence: f64,
    /// Time since the last peer packet at the event (s; -1: none yet).
    #[serde(default)]
    pub peer_silence: f64,
}

impl EventRecord {
    /// Whether a person reading a session summary should see it: not the loop's start and
    /// stop, nor the start-up ramp (`engaging`, `engaged`), which happen every run.
    pub fn notable(&self) -> bool {
        !matches!(
            self.name.as_ref(),
            "started" | "stopped" | "engaging" | "engaged"
        )
    }
}

/// The name and reason of an event of kind `event` with watchdog bits `flags`, raised
/// after `trips` watchdog trips (counting this one). A ramp-up before any trip is the
/// start-up ramp (`engaging`, `engaged`), not a recovery.
pub fn event_text(event: u32, flags: u32, trips: u64) -> (&'static str, &'static str) {
    use crate::wire::{event_kind as k, watchdog_flags as w};
    match event {
        k::TRIPPED => {
            let device = flags & w::DEVICE_SILENT != 0;
            let peer = flags & w::PEER_SILENT != 0;
            if flags & w::DEVICE_FAULT != 0 {
                return (
                    "tripped",
                    "device fault: the device's safe state, or an applied force above the limit",
                );
            }
            (
                "tripped",
                match (device, peer) {
                    (true, true) => {
                        "device and peer silent (watchdog.device_timeout, watchdog.peer_timeout)"
                    }
                    (true, false) if flags & w::DEVICE_NON_FINITE != 0 => {
                        "device silent longer than watchdog.device_timeout: its states were non-finite (rejected)"
                    }
                    (true, false) => "device silent longer than watchdog.device_timeout",
                    _ => "peer silent longer than watchdog.peer_timeout",
                },
            )
        }
        k::SAFE_REACHED => ("safe_reached", "force ramped to zero, damping held"),
        k::RECOVERING if trips == 0 => ("engaging", "device and peer present: force ramping up"),
        k::RECOVERING => ("recovering", "device and peer back: force ramping up"),
        k::RECOVERED if trips == 0 => ("engaged", "start-up ramp done: normal operation"),
        k::RECOVERED => ("recovered", "ramp-up done: normal operation"),
        k::STARTED => ("started", "loop started"),
        k::STOPPED => ("stopped", "loop stopped"),
        k::MODE_REFUSED => (
            "mode_refused",
            "the phase's therapy mode was refused (the core's gain check): therapy off",
        ),
        k::INTRUSION => (
            "intrusion",
            "rejected a takeover attempt: sequence jump or second live source (see *_rx counters)",
        ),
        _ => ("unknown", "unknown event kind"),
    }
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
    /// Device states that reported a fault (the device's safe state, or an applied force
    /// above what this daemon could cause); each trips the watchdog.
    #[serde(default)]
    pub device_faults: u64,
    /// Publisher epoch per service (to tell this daemon's messages in a log from others').
    #[serde(default)]
    pub epochs: BTreeMap<String, u64>,
    /// Real-time privileges granted (memory locking, scheduler, CPU).
    #[serde(default)]
    pub rt: crate::transport::rt::RtReport,
    /// The site law's counters ([`law::SiteLaw::stats`]); `null` for the built-in laws.
    #[serde(default)]
    pub law: serde_json::Value,
}

/// The device wake-up ports of a daemon's loop (issue 17): a listener on the device's state
/// event service (the device notifies after each state) and a notifier on its command event
/// service (the device takes the command as it arrives). `None` for a site without a device.
struct DeviceWake {
    state: transport::wake::WakeListener,
    command: Vec<transport::wake::WakeNotifier>,
    _node: transport::IpcNode,
}

impl DeviceWake {
    /// The ports on `<device_site>/device/{state,command}` (the site's own device unless
    /// `device_site` names another), on a node of their own.
    fn open(cfg: &DaemonConfig) -> Result<Option<Self>, String> {
        let sites = cfg.device_sites();
        let Some(first) = sites.first() else {
            return Ok(None);
        };
        let e = |x: transport::TransportError| x.to_string();
        let site = cfg.role.site();
        let names = transport::ServiceNames::new(&cfg.session);
        let node = transport::node(&format!("telerehabd-{site}-wake")).map_err(e)?;
        // A site with several devices is paced by its first; every device is told when its
        // command is out.
        let mut command = Vec::with_capacity(sites.len());
        for d in &sites {
            command.push(
                transport::wake::WakeNotifier::new(&node, &names.device_command(d)).map_err(e)?,
            );
        }
        Ok(Some(Self {
            state: transport::wake::WakeListener::new(&node, &names.device_state(first))
                .map_err(e)?,
            command,
            _node: node,
        }))
    }
}

/// Runs the daemon until SIGINT/SIGTERM (or [`shutdown::request`]); returns its stats and
/// writes them to `cfg.stats_path` when set.
///
/// The device is the clock: an iteration starts when the device's state arrives (iceoryx2
/// event, no busy-waiting), so the command computed from state k reaches the device before
/// its step k+1; the daemon's own timer at `cfg.rate` (Hz) is the fallback that keeps a site
/// without a device, or with a silent or non-notifying one, iterating at its rate (the
/// watchdog's time base). See [`timing::Pacer`].
pub fn run(cfg: &DaemonConfig) -> Result<DaemonStats, String> {
    clock::tighten_timer_slack();
    let start_ns = clock::monotonic_ns();
    let mut site = Site::open(cfg, start_ns)?;
    let mut wake = DeviceWake::open(cfg)?;
    let period_ns = (1e9 / cfg.rate) as u64;
    // From the end of the set-up (ports, memory locking), so it counts no skipped deadline.
    let mut pacer = timing::Pacer::new(clock::monotonic_ns(), period_ns, wake.is_some());
    'run: while !shutdown::requested() {
        let woken = loop {
            let until = pacer.wait_until();
            let started = match wake.as_ref() {
                Some(w) => match w.state.wait_until(until, shutdown::requested) {
                    transport::wake::Wake::Event(at) => pacer.on_device(at),
                    transport::wake::Wake::Deadline(now) => pacer.on_deadline(now),
                    transport::wake::Wake::Interrupted => break 'run,
                },
                None => {
                    if !clock::sleep_until(until, shutdown::requested) {
                        break 'run;
                    }
                    pacer.on_deadline(clock::monotonic_ns())
                }
            };
            if let Some(w) = started {
                break w;
            }
        };
        let now = clock::monotonic_ns();
        if let Next::DeviceDofMismatch(d) = site.iterate(now, pacer.lateness(now, woken))? {
            eprintln!(
                "telerehabd[{}]: device publishes dof = {d}, configured dof = {}: stopping",
                cfg.role.site(),
                cfg.dof
            );
            break;
        }
        if let Some(w) = wake.as_mut() {
            for c in w.command.iter_mut() {
                c.notify();
            }
        }
        pacer.iterated(woken, clock::monotonic_ns());
    }
    let stats = site.finish(clock::monotonic_ns(), pacer.skipped())?;
    // The stop command `finish` published is read at the device's next step.
    drop(wake);
    if let Some(path) = &cfg.stats_path {
        let text = serde_json::to_string_pretty(&stats).map_err(|x| x.to_string())?;
        std::fs::write(path, text).map_err(|x| format!("writing {path}: {x}"))?;
    }
    Ok(stats)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::daemon::watchdog::{Watchdog, WatchdogConfig};
    use crate::wire::event_kind;

    const MS: u64 = 1_000_000;

    /// Issue 11: `watchdog: recovered at t=-0.006 s` was printed at every start. The
    /// start-up ramp is `engaging`/`engaged`; `recovered` only follows a trip.
    #[test]
    fn the_start_up_ramp_is_not_a_recovery_and_a_trip_names_its_reason() {
        let mut w = Watchdog::new(&WatchdogConfig::default());
        let mut names = Vec::new();
        let mut t = 0;
        let step = |w: &mut Watchdog, t: u64, peer: u64, names: &mut Vec<_>| {
            let o = w.update(t, true, Some(t), Some(peer));
            if o.event != 0 {
                names.push(event_text(o.event, o.flags, w.trips()));
            }
        };
        for _ in 0..200 {
            t += MS;
            step(&mut w, t, t, &mut names);
        }
        assert_eq!(
            names.iter().map(|n| n.0).collect::<Vec<_>>(),
            ["engaging", "engaged"]
        );
        let last = t;
        for _ in 0..100 {
            t += MS;
            step(&mut w, t, last, &mut names);
        }
        for _ in 0..200 {
            t += MS;
            step(&mut w, t, t, &mut names);
        }
        let got: Vec<_> = names.iter().map(|n| n.0).collect();
        assert_eq!(
            got,
            [
                "engaging",
                "engaged",
                "tripped",
                "safe_reached",
                "recovering",
                "recovered"
            ]
        );
        assert_eq!(names[2].1, "peer silent longer than watchdog.peer_timeout");
        let rec = |name: &'static str| EventRecord {
            t: 0.0,
            event: event_kind::RECOVERED,
            watchdog: 0,
            name: name.into(),
            reason: "".into(),
            device_silence: 0.0,
            peer_silence: 0.0,
        };
        assert!(!rec("engaged").notable() && rec("recovered").notable());
    }

    #[test]
    fn a_phase_that_never_ran_or_had_no_therapy_has_no_frr() {
        let never = PhaseFrr::from_sums("late".into(), 0, 0.0, 0.0);
        assert_eq!(
            (never.frr, never.mean_f_received, never.mean_f_commanded),
            (None, None, None)
        );
        let rest = PhaseFrr::from_sums("rest".into(), 100, 0.0, 0.0);
        assert_eq!(rest.frr, None);
        assert_eq!(rest.mean_f_received, Some(0.0));
        let p = PhaseFrr::from_sums("assist".into(), 4, 2.0, 1.0);
        assert_eq!(p.frr, Some(0.5));
        assert_eq!(p.mean_f_received, Some(0.5));
        let v = serde_json::to_value(&never).unwrap();
        assert!(v["frr"].is_null() && v["mean_f_received"].is_null(), "{v}");
    }
}
