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
pub mod timing;
pub mod watchdog;

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};
use telerehab_core::math::saturate_norm;
use telerehab_core::passivity::{
    Mtdpc, MtdpcConfig, PassivityTelemetry, StabilizerLimits, Tdpc, TdpcConfig,
};
use telerehab_core::therapy::{TherapyMode, VirtualTherapist, VirtualTherapistConfig};

use crate::transport::{self, ServiceNames, WirePublisher, WireSubscriber, clock, shutdown};
use crate::wire::{
    ControllerTelemetry, DeviceCommand, DeviceState, RejectCounters, SitePacket, WatchdogEvent,
    command_mode, event_kind, packet_channel, role as wire_role, session_id,
};
use axes::Axes;
pub use axes::DAEMON_MAX_DOF;
use config::{ControllerKind, DaemonConfig, MAX_PHASES, PhaseMode, Role};
use netem::DelayLine;
use timing::{LoopTiming, TimingSummary};
use watchdog::Watchdog;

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

/// The patient-side controller on the daemon's [`DAEMON_MAX_DOF`] axes.
enum Controller {
    Mtdpc(Mtdpc<DAEMON_MAX_DOF>),
    Tdpc(Tdpc<DAEMON_MAX_DOF>),
    /// No stabiliser; the received force saturated in norm at `max_force` (N, 0 = none), as
    /// the stabilisers saturate.
    Transparent(f64),
}

impl Controller {
    fn new(cfg: &DaemonConfig) -> Result<Self, String> {
        let dt = 1.0 / cfg.rate_hz;
        let c = &cfg.controller;
        let limits = StabilizerLimits {
            max_force: (c.max_force > 0.0).then_some(c.max_force),
            ..StabilizerLimits::default()
        };
        let named = |e: telerehab_core::ConfigError| format!("controller.{}: {e}", e.parameter());
        Ok(match c.kind {
            ControllerKind::Mtdpc => Controller::Mtdpc(Mtdpc::new(
                MtdpcConfig::new(dt, c.xi_p, c.xi_r, c.gamma_w)
                    .and_then(|m| m.with_limits(limits))
                    .map_err(named)?,
            )),
            ControllerKind::Tdpc => Controller::Tdpc(Tdpc::new(
                TdpcConfig::new(dt)
                    .and_then(|t| t.with_gamma_w(c.gamma_w))
                    .and_then(|t| t.with_limits(limits))
                    .map_err(named)?,
            )),
            ControllerKind::None => Controller::Transparent(c.max_force),
        })
    }

    /// Hand velocity `v` (m/s) and received force `f_hat` (N) in, force to command (N) out.
    fn step(&mut self, v: &Axes, f_hat: &Axes) -> (Axes, PassivityTelemetry) {
        match self {
            Controller::Mtdpc(c) => (c.step(v, f_hat), c.telemetry()),
            Controller::Tdpc(c) => (c.step(v, f_hat), c.telemetry()),
            Controller::Transparent(max) => {
                let f = if *max > 0.0 {
                    saturate_norm(*f_hat, *max).0
                } else {
                    *f_hat
                };
                (f, PassivityTelemetry::default())
            }
        }
    }

    fn reset(&mut self) {
        match self {
            Controller::Mtdpc(c) => c.reset(),
            Controller::Tdpc(c) => c.reset(),
            Controller::Transparent(_) => {}
        }
    }
}

fn therapy_mode(m: PhaseMode) -> TherapyMode {
    match m {
        PhaseMode::None => TherapyMode::None,
        PhaseMode::Resistive => TherapyMode::Resistive,
        PhaseMode::PowerAssistive => TherapyMode::PowerAssistive,
    }
}

/// Runs the daemon until SIGINT/SIGTERM (or [`shutdown::request`]); returns its stats and
/// writes them to `cfg.stats_path` when set.
pub fn run(cfg: &DaemonConfig) -> Result<DaemonStats, String> {
    cfg.validate()?;
    let e = |x: transport::TransportError| x.to_string();
    let names = ServiceNames::new(&cfg.session);
    let sid = session_id(&cfg.session);
    let site = cfg.role.site();
    let peer = cfg.role.peer().site();
    // The device's services: `<device_site>/device/{state,command}` (default: this site);
    // the peer's packets: `link/from_<peer_site>` (default: the other role).
    let device_site = cfg.device_site.as_deref().unwrap_or(site);
    let peer = cfg.peer_site.as_deref().unwrap_or(peer);
    let has_device = cfg.has_device();
    let period_ns = (1e9 / cfg.rate_hz) as u64;
    let dt = 1.0 / cfg.rate_hz;
    let ms = |x: f64| (x * 1e6) as u64;

    let node = transport::node(&format!("telerehabd-{site}")).map_err(e)?;
    let mut state_sub = if has_device {
        Some(
            WireSubscriber::<DeviceState>::new(
                &node,
                &names.device_state(device_site),
                sid,
                ms(cfg.watchdog.device_timeout_ms),
            )
            .map_err(e)?,
        )
    } else {
        None
    };
    let mut cmd_pub = if has_device {
        Some(
            WirePublisher::<DeviceCommand>::new(&node, &names.device_command(device_site), sid)
                .map_err(e)?,
        )
    } else {
        None
    };
    let mut link_pub =
        WirePublisher::<SitePacket>::new(&node, &names.link(site), sid).map_err(e)?;
    let mut link_sub = WireSubscriber::<SitePacket>::new(
        &node,
        &names.link(peer),
        sid,
        ms(cfg.watchdog.peer_timeout_ms),
    )
    .map_err(e)?;
    let mut tele_pub =
        WirePublisher::<ControllerTelemetry>::new(&node, &names.telemetry(site), sid).map_err(e)?;
    let mut event_pub =
        WirePublisher::<WatchdogEvent>::new(&node, &names.events(site), sid).map_err(e)?;

    let mut controller = Controller::new(cfg)?;
    let dof = cfg.dof as usize;
    let mut therapist = VirtualTherapist::<DAEMON_MAX_DOF>::new(
        VirtualTherapistConfig::new(dt, TherapyMode::None, 0.0).map_err(|x| x.to_string())?,
    );
    let mut netem = DelayLine::new(cfg.network);
    let mut wd = Watchdog::new(&cfg.watchdog);
    let mut timing = LoopTiming::new(period_ns);
    let mut events: Vec<EventRecord> = Vec::with_capacity(1024);
    let n_phases = cfg.phases.len().max(1);
    let mut frr_acc = [(0u64, 0.0f64, 0.0f64); MAX_PHASES];
    let role_id = match cfg.role {
        Role::Patient => wire_role::PATIENT,
        Role::Therapist => wire_role::THERAPIST,
    };

    clock::tighten_timer_slack();
    let start_ns = clock::monotonic_ns();
    let t0 = if cfg.t0_ns == 0 { start_ns } else { cfg.t0_ns };
    let site_time = |now: u64| (now as i128 - t0 as i128) as f64 / 1e9;
    let mut schedule = clock::Schedule::new(start_ns, period_ns);

    let mut latest_state = DeviceState::default();
    let mut last_device_ns: Option<u64> = None;
    let mut latest_peer = SitePacket::default();
    let mut last_peer_ns: Option<u64> = None;
    let mut peer_delay = 0.0;
    // Force of the last iteration and the force held at a watchdog trip, per axis (N).
    let mut f_last = Axes::zeros();
    let mut f_hold = Axes::zeros();
    // The `dof` of a device state that did not match `cfg.dof` (stops the loop).
    let mut device_dof_mismatch: Option<u32> = None;
    let mut current_phase = usize::MAX;
    let mut iteration: u64 = 0;

    let send_event = |event_pub: &mut WirePublisher<WatchdogEvent>,
                      events: &mut Vec<EventRecord>,
                      now: u64,
                      event: u32,
                      flags: u32,
                      ldev: Option<u64>,
                      lpeer: Option<u64>,
                      force: f64| {
        let silence = |l: Option<u64>| l.map_or(-1.0, |l| now.saturating_sub(l) as f64 / 1e9);
        let ev = WatchdogEvent {
            role: role_id,
            event,
            watchdog: flags,
            site_time: site_time(now),
            device_silence: silence(ldev),
            peer_silence: silence(lpeer),
            force,
            ..Default::default()
        };
        let _ = event_pub.publish(&ev);
        if events.len() < events.capacity() {
            events.push(EventRecord {
                t: ev.site_time,
                event,
                watchdog: flags,
            });
        }
    };
    send_event(
        &mut event_pub,
        &mut events,
        start_ns,
        event_kind::STARTED,
        0,
        None,
        None,
        0.0,
    );

    while !shutdown::requested() {
        let deadline = schedule.next_deadline();
        if !clock::sleep_until(deadline, shutdown::requested) {
            break;
        }
        let now = clock::monotonic_ns();
        let lateness = now.saturating_sub(deadline);
        timing.record(lateness);
        let t = site_time(now);

        if let Some(sub) = state_sub.as_mut() {
            while let Some(s) = sub.receive_valid(now, |_, _| {}).map_err(e)? {
                if s.dof != cfg.dof {
                    device_dof_mismatch = Some(s.dof);
                    break;
                }
                latest_state = s;
                last_device_ns = Some(now);
            }
        }
        if let Some(d) = device_dof_mismatch {
            eprintln!(
                "telerehabd[{site}]: device publishes dof = {d}, configured dof = {}: stopping",
                cfg.dof
            );
            break;
        }
        while let Some(p) = link_sub.receive_valid(now, |_, _| {}).map_err(e)? {
            // The emulated delay runs from the send stamp (never later than now).
            let sent = p.header.stamp_ns.min(now);
            netem.push(p, sent, site_time(sent));
        }
        if let Some((p, d)) = netem.pop_due(now) {
            latest_peer = p;
            last_peer_ns = Some(now);
            peer_delay = d;
        }

        let w = wd.update(now, has_device, last_device_ns, last_peer_ns);
        if w.event == event_kind::TRIPPED {
            f_hold = f_last;
        }
        if w.reset_controller {
            controller.reset();
        }

        let mut tele = ControllerTelemetry {
            role: role_id,
            state: w.state,
            watchdog: w.flags,
            iteration,
            loop_ns: now,
            site_time: t,
            lateness_ns: lateness as i64,
            overruns: timing.overruns(),
            output_scale: w.scale,
            device_damping: w.damping,
            peer_delay,
            last_peer_ns: last_peer_ns.unwrap_or(0),
            last_device_ns: last_device_ns.unwrap_or(0),
            watchdog_events: wd.trips(),
            ..Default::default()
        };
        let mut packet = SitePacket {
            dof: cfg.dof,
            site_time: t,
            ..Default::default()
        };
        let f_out: Axes;
        match cfg.role {
            Role::Patient => {
                let v = axes::from_wire(&latest_state.xdot, dof);
                let f_hat = axes::from_wire(&latest_peer.force, dof);
                let (f_ctrl, pt) = if w.live {
                    controller.step(&v, &f_hat)
                } else {
                    (Axes::zeros(), PassivityTelemetry::default())
                };
                f_out = if w.live {
                    f_ctrl * w.scale
                } else {
                    f_hold * w.scale
                };
                let mut cmd = DeviceCommand {
                    dof: cfg.dof,
                    mode: command_mode::CARTESIAN_FORCE,
                    state_seq: latest_state.header.seq,
                    state_stamp_ns: latest_state.header.stamp_ns,
                    controller_state: w.state,
                    ..Default::default()
                };
                cmd.value = axes::to_wire(&f_out, dof);
                cmd.damping = axes::to_wire(&Axes::repeat(w.damping), dof);
                if let Some(p) = cmd_pub.as_mut() {
                    let _ = p.publish(&cmd);
                }
                packet.channel = packet_channel::VELOCITY;
                packet.velocity = axes::to_wire(&v, dof);
                tele.velocity = packet.velocity;
                tele.force_in = axes::to_wire(&f_hat, dof);
                tele.observed_energy = pt.observed_energy;
                tele.alpha = pt.alpha;
                tele.credit = pt.credit;
                tele.credited_energy = pt.credited_energy;
                tele.carried_deficit = pt.carried_deficit;
                tele.fault = u32::from(pt.fault.bits());
                if w.state == crate::wire::controller_state::RUNNING {
                    let ph = cfg.phase_at(t).min(n_phases - 1);
                    let a = &mut frr_acc[ph];
                    a.0 += 1;
                    a.1 += axes::norm(&f_hat);
                    a.2 += axes::norm(&f_out);
                }
            }
            Role::Therapist => {
                let ph = cfg.phase_at(t);
                if ph != current_phase {
                    if let Some(p) = cfg.phases.get(ph) {
                        let _ = therapist.set_mode(therapy_mode(p.mode), p.gain);
                    }
                    current_phase = ph;
                }
                let v = axes::from_wire(&latest_peer.velocity, dof);
                let f_th = if w.live {
                    therapist.step(&v, &Axes::zeros())
                } else {
                    Axes::zeros()
                };
                f_out = if w.live {
                    f_th * w.scale
                } else {
                    f_hold * w.scale
                };
                packet.channel = packet_channel::FORCE;
                packet.force = axes::to_wire(&f_out, dof);
                tele.velocity = axes::to_wire(&v, dof);
                tele.force_in = axes::to_wire(&f_th, dof);
                tele.therapist_gain = therapist.telemetry().gain;
                tele.fault = u32::from(therapist.telemetry().fault.bits());
            }
        }
        tele.force_out = axes::to_wire(&f_out, dof);
        let dc = state_sub
            .as_ref()
            .map(|s| s.validator().counters())
            .unwrap_or_default();
        let pc = link_sub.validator().counters();
        let rx = dc.add(&pc);
        let (loss, over, full) = netem.dropped();
        tele.accepted = rx.accepted;
        tele.rejected_version = rx.wrong_version;
        tele.rejected_stale = rx.stale;
        tele.rejected_duplicate = rx.duplicate;
        tele.rejected_non_finite = rx.non_finite;
        tele.rejected_malformed = rx.malformed;
        tele.network_dropped = loss + over + full;
        let _ = link_pub.publish(&packet);
        let _ = tele_pub.publish(&tele);
        if w.event != 0 {
            send_event(
                &mut event_pub,
                &mut events,
                now,
                w.event,
                w.flags,
                last_device_ns,
                last_peer_ns,
                axes::norm(&f_out),
            );
            if w.event == event_kind::TRIPPED {
                let why = match (w.flags & 1 != 0, w.flags & 2 != 0) {
                    (true, true) => "device and peer silent",
                    (true, false) => "device silent",
                    _ => "peer silent",
                };
                eprintln!(
                    "telerehabd[{site}]: watchdog: {why} at t={t:.3} s: safe state (force ramped to zero, damping held)"
                );
            } else if w.event == event_kind::RECOVERED {
                eprintln!("telerehabd[{site}]: watchdog: recovered at t={t:.3} s");
            }
        }
        f_last = f_out;
        iteration += 1;
        schedule.advance(clock::monotonic_ns());
    }

    // Stop: command zero force with the safe damping, say so, let observers drain.
    let now = clock::monotonic_ns();
    if let Some(p) = cmd_pub.as_mut() {
        let mut cmd = DeviceCommand {
            dof: cfg.dof,
            mode: command_mode::IDLE,
            controller_state: crate::wire::controller_state::SAFE,
            ..Default::default()
        };
        cmd.damping = axes::to_wire(&Axes::repeat(cfg.watchdog.safe_damping), dof);
        let _ = p.publish(&cmd);
    }
    send_event(
        &mut event_pub,
        &mut events,
        now,
        event_kind::STOPPED,
        0,
        last_device_ns,
        last_peer_ns,
        0.0,
    );
    std::thread::sleep(std::time::Duration::from_millis(LINGER_MS));
    if let Some(d) = device_dof_mismatch {
        return Err(format!(
            "dof: the device on `{}` publishes dof = {d}, but this daemon is configured with \
             dof = {}; set `dof` (or the session's `robot`) to match the device",
            names.device_state(device_site),
            cfg.dof
        ));
    }

    let mut published = BTreeMap::new();
    published.insert(link_pub.name().to_string(), link_pub.published());
    published.insert(tele_pub.name().to_string(), tele_pub.published());
    published.insert(event_pub.name().to_string(), event_pub.published());
    if let Some(p) = cmd_pub.as_ref() {
        published.insert(p.name().to_string(), p.published());
    }
    let frr = if cfg.role == Role::Patient {
        (0..n_phases)
            .map(|i| {
                let (n, fr, fc) = frr_acc[i];
                let nf = n.max(1) as f64;
                PhaseFrr {
                    phase: cfg
                        .phases
                        .get(i)
                        .map_or_else(|| "all".to_string(), |p| p.name.clone()),
                    samples: n,
                    mean_f_received: fr / nf,
                    mean_f_commanded: fc / nf,
                    frr: if fr > 0.0 { fc / fr } else { 0.0 },
                }
            })
            .collect()
    } else {
        Vec::new()
    };
    let (loss, over, full) = netem.dropped();
    let stats = DaemonStats {
        role: cfg.role,
        timing: timing.summary(),
        skipped_deadlines: schedule.skipped(),
        watchdog_events: wd.trips(),
        events,
        published,
        device_rx: state_sub
            .as_ref()
            .map(|s| s.validator().counters())
            .unwrap_or_default(),
        peer_rx: link_sub.validator().counters(),
        network_dropped: [loss, over, full],
        network_coalesced: netem.coalesced(),
        frr,
    };
    if let Some(path) = &cfg.stats_path {
        let text = serde_json::to_string_pretty(&stats).map_err(|x| x.to_string())?;
        std::fs::write(path, text).map_err(|x| format!("writing {path}: {x}"))?;
    }
    Ok(stats)
}
