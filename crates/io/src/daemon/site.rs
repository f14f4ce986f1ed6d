//! One site's controller loop, split from its clock: [`Site::open`] sets up the ports and
//! the controllers (allocating), [`Site::iterate`] is one loop iteration at a given time
//! (no allocation, no blocking), [`Site::finish`] sends the stop command and gathers the
//! stats. [`super::run`] drives it on absolute deadlines; tests drive it on a synthetic
//! clock.

use std::collections::BTreeMap;

use telerehab_core::ConfigError;
use telerehab_core::Law;
use telerehab_core::math::norm;
use telerehab_core::passivity::{PassivityTelemetry, PatientStabiliser, PortInput};
use telerehab_core::therapy::{TherapyMode, VirtualTherapist, VirtualTherapistConfig};

use super::axes::{self, Axes, DAEMON_MAX_DOF};
use super::config::{DaemonConfig, MAX_PHASES, Role};
use super::law::{LawInput, LawOutput, MAX_SITE_DEVICES, SiteLaw};
use super::netem::DelayLine;
use super::timing::LoopTiming;
use super::watchdog::{Watchdog, ns};
use super::{DaemonStats, EventRecord, PhaseFrr, event_text};
use crate::transport::{self, IpcNode, ServiceNames, WirePublisher, WireSubscriber};
use crate::wire::{
    ControllerTelemetry, DeviceCommand, DeviceState, MAX_DOF, SitePacket, WatchdogEvent,
    command_mode, controller_state, event_kind, packet_channel, role as wire_role, session_id,
    watchdog_flags,
};

/// Capacity of the event record kept for the stats (later events are still published).
pub const EVENT_RECORDS: usize = 1024;

/// Sets the therapist's mode for a new phase. A refused mode (the core's gain check; it
/// cannot happen after [`DaemonConfig::validate`], which runs the same check) never leaves
/// the previous phase's mode in place: the therapist falls back to [`TherapyMode::None`]
/// (zero force) and the refusal is returned for the caller to publish.
pub fn apply_phase_mode<const N: usize>(
    therapist: &mut VirtualTherapist<N>,
    mode: TherapyMode,
    gain: f64,
) -> Result<(), ConfigError> {
    therapist.set_mode(mode, gain).inspect_err(|_| {
        // `None` with gain 0 passes every check.
        let fallback = therapist.set_mode(TherapyMode::None, 0.0);
        debug_assert!(fallback.is_ok());
    })
}

/// Writes one line to stderr from the loop without allocating: formatted into a stack
/// buffer (cut at 255 bytes) and written with one `write_all` on the unbuffered stderr.
fn say(args: core::fmt::Arguments<'_>) {
    struct Line {
        buf: [u8; 256],
        len: usize,
    }
    impl core::fmt::Write for Line {
        fn write_str(&mut self, s: &str) -> core::fmt::Result {
            let n = s.len().min(self.buf.len() - 1 - self.len);
            self.buf[self.len..self.len + n].copy_from_slice(&s.as_bytes()[..n]);
            self.len += n;
            Ok(())
        }
    }
    let mut line = Line {
        buf: [0; 256],
        len: 0,
    };
    let _ = core::fmt::write(&mut line, args);
    let _ = std::io::Write::write_all(&mut std::io::stderr(), &line.buf[..line.len]);
}

/// What an iteration asks of the loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Next {
    /// Keep running.
    Continue,
    /// The device publishes this `dof`, not the configured one: stop.
    DeviceDofMismatch(u32),
}

/// One device of a site: its two services and what the loop last heard from it.
struct DevicePort {
    /// Site name of the device's services (`<site>/device/{state,command}`).
    site: String,
    state_sub: WireSubscriber<DeviceState>,
    cmd_pub: WirePublisher<DeviceCommand>,
    latest: DeviceState,
    last_ns: Option<u64>,
}

/// One site's ports, controllers and loop state.
pub struct Site {
    cfg: DaemonConfig,
    names: ServiceNames,
    t0_ns: u64,
    role_id: u32,
    /// The site's devices, in configuration order (none at a therapist site without one).
    devices: Vec<DevicePort>,
    link_pub: WirePublisher<SitePacket>,
    /// Wakes a waiter on the link service (a site bridge) after this site's link packet,
    /// telemetry or an event was published: nobody polls for them.
    link_wake: transport::wake::WakeNotifier,
    link_sub: WireSubscriber<SitePacket>,
    tele_pub: WirePublisher<ControllerTelemetry>,
    event_pub: WirePublisher<WatchdogEvent>,
    /// The patient-side stabiliser on the daemon's [`DAEMON_MAX_DOF`] axes.
    controller: PatientStabiliser<DAEMON_MAX_DOF>,
    therapist: VirtualTherapist<DAEMON_MAX_DOF>,
    /// The configured site law, replacing the role's built-in one ([`super::law`]).
    law: Option<Box<dyn SiteLaw>>,
    law_out: LawOutput,
    /// Commands of the last iteration and those held at a watchdog trip, per device, for a
    /// site law (N or N m).
    law_last: [[f64; MAX_DOF]; MAX_SITE_DEVICES],
    law_hold: [[f64; MAX_DOF]; MAX_SITE_DEVICES],
    /// A peer packet has arrived since the start or the last reset.
    peer_seen: bool,
    netem: DelayLine,
    wd: Watchdog,
    timing: LoopTiming,
    events: Vec<EventRecord>,
    frr_acc: [(u64, f64, f64); MAX_PHASES],
    latest_peer: SitePacket,
    last_peer_ns: Option<u64>,
    peer_delay: f64,
    /// Force of the last iteration and the force held at a watchdog trip, per axis (N).
    f_last: Axes,
    f_hold: Axes,
    /// The devices' non-finite rejections counted at their last valid state: more since
    /// then, while silent, means a failed sensor rather than a silent device.
    non_finite_at_valid: u64,
    device_dof_mismatch: Option<u32>,
    current_phase: usize,
    /// The device reports a fault in its latest state (safe state, applied force above
    /// what this daemon could cause); `device_faults` counts such states.
    device_fault: bool,
    device_faults: u64,
    last_intrusion_ns: Option<u64>,
    /// The force (or, for a joint-torque law, torque) limit of this site's controller
    /// (N or N m), if any.
    max_force: Option<f64>,
    rt: transport::rt::RtReport,
    _node: IpcNode,
    _claim: transport::claim::Claim,
}

/// The force limit (N) of a controller section, if it has one.
pub fn controller_max_force(c: &telerehab_sim::scenario::raw::RawController) -> Option<f64> {
    use telerehab_sim::scenario::raw::RawController as C;
    match *c {
        C::None { max_force } | C::Tdpc { max_force, .. } | C::Mtdpc { max_force, .. } => max_force,
    }
}

/// Whether device state `s` reports a fault to a daemon whose controller is limited to
/// `max_force` (N) and whose watchdog holds at most `max_damping` (N*s/m): the device's
/// latched safe state, or an applied force norm above `max_force + max_damping |xdot|`
/// (more than this daemon's command could have caused).
pub fn device_reports_fault(
    s: &DeviceState,
    dof: usize,
    max_force: Option<f64>,
    max_damping: f64,
) -> bool {
    device_reports_fault_in(
        s,
        dof,
        max_force,
        max_damping,
        command_mode::CARTESIAN_FORCE,
    )
}

/// [`device_reports_fault`] for commands of `mode`: a joint-torque device's damping acts on
/// the joint velocities `qdot`, a Cartesian one's on the handle velocity `xdot`.
pub fn device_reports_fault_in(
    s: &DeviceState,
    dof: usize,
    max_force: Option<f64>,
    max_damping: f64,
    mode: u32,
) -> bool {
    if s.status & crate::wire::device_status::SAFE_STATE != 0 {
        return true;
    }
    let Some(limit) = max_force else {
        return false;
    };
    let n = dof.min(crate::wire::MAX_DOF);
    let sq = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
    let v = if mode == command_mode::JOINT_TORQUE {
        &s.qdot
    } else {
        &s.xdot
    };
    let bound = limit + max_damping * sq(&v[..n]);
    sq(&s.applied[..n]) > bound * (1.0 + 1e-9) + 1e-9
}

impl Site {
    /// Validates `cfg`, opens the site's services and builds its controllers. `start_ns`
    /// (`CLOCK_MONOTONIC`) is the loop's start: the site time origin unless `cfg.t0_ns` is
    /// set, and the time of the `STARTED` event.
    pub fn open(cfg: &DaemonConfig, start_ns: u64) -> Result<Self, String> {
        cfg.validate()?;
        let e = |x: transport::TransportError| x.to_string();
        let names = ServiceNames::new(&cfg.session);
        let sid = session_id(&cfg.session);
        let site = cfg.role.site();
        // The devices' services: `<device site>/device/{state,command}` (default: one
        // device on this site); the peer's packets: `link/from_<peer_site>` (default: the
        // other role).
        let peer = cfg.peer_site.as_deref().unwrap_or(cfg.role.peer().site());

        // One daemon per session and site on this machine (refused naming the holder's pid).
        let claim = transport::claim::claim(&cfg.session, &format!("daemon-{site}"))
            .map_err(|x| x.to_string())?;
        let node = transport::node(&format!("telerehabd-{site}")).map_err(e)?;
        let mut devices = Vec::new();
        for device_site in cfg.device_sites() {
            let timeout = ns(cfg.watchdog.device_timeout);
            let state_sub =
                WireSubscriber::new(&node, &names.device_state(&device_site), sid, timeout)
                    .map_err(e)?;
            let cmd_pub =
                WirePublisher::new(&node, &names.device_command(&device_site), sid).map_err(e)?;
            devices.push(DevicePort {
                site: device_site,
                state_sub,
                cmd_pub,
                latest: DeviceState::default(),
                last_ns: None,
            });
        }
        let law = match &cfg.law {
            Some(l) => Some(l.build("law", cfg.dt(), cfg.dof as usize, devices.len())?),
            None => None,
        };
        let max_force = match &cfg.law {
            Some(l) => l.max_command(),
            None => controller_max_force(&cfg.controller),
        };
        let link_pub = WirePublisher::new(&node, &names.link(site), sid).map_err(e)?;
        let link_wake = transport::wake::WakeNotifier::new(&node, &names.link(site)).map_err(e)?;
        let peer_timeout = ns(cfg.watchdog.peer_timeout);
        let link_sub =
            WireSubscriber::new(&node, &names.link(peer), sid, peer_timeout).map_err(e)?;
        let tele_pub = WirePublisher::new(&node, &names.telemetry(site), sid).map_err(e)?;
        let event_pub = WirePublisher::new(&node, &names.events(site), sid).map_err(e)?;

        let dt = cfg.dt();
        let therapist = VirtualTherapist::new(
            VirtualTherapistConfig::new(dt, TherapyMode::None, 0.0).map_err(|x| x.to_string())?,
        );
        let mut s = Self {
            cfg: cfg.clone(),
            names,
            devices,
            t0_ns: if cfg.t0_ns == 0 { start_ns } else { cfg.t0_ns },
            role_id: match cfg.role {
                Role::Patient => wire_role::PATIENT,
                Role::Therapist => wire_role::THERAPIST,
            },
            link_pub,
            link_wake,
            link_sub,
            tele_pub,
            event_pub,
            controller: PatientStabiliser::new(cfg.stabiliser()?),
            therapist,
            law,
            law_out: LawOutput::default(),
            law_last: [[0.0; MAX_DOF]; MAX_SITE_DEVICES],
            law_hold: [[0.0; MAX_DOF]; MAX_SITE_DEVICES],
            peer_seen: false,
            netem: DelayLine::new(cfg.link()?, cfg.seed),
            wd: Watchdog::new(&cfg.watchdog),
            timing: LoopTiming::new((1e9 / cfg.rate) as u64),
            events: Vec::with_capacity(EVENT_RECORDS),
            frr_acc: [(0, 0.0, 0.0); MAX_PHASES],
            latest_peer: SitePacket::default(),
            last_peer_ns: None,
            peer_delay: 0.0,
            f_last: Axes::zeros(),
            f_hold: Axes::zeros(),
            non_finite_at_valid: 0,
            device_dof_mismatch: None,
            current_phase: usize::MAX,
            device_fault: false,
            device_faults: 0,
            last_intrusion_ns: None,
            max_force,
            // After the start-up allocation: lock memory, ask for SCHED_FIFO, pin.
            rt: transport::rt::apply(&cfg.rt),
            _node: node,
            _claim: claim,
        };
        s.send_event(start_ns, event_kind::STARTED, 0, 0.0);
        Ok(s)
    }

    /// Site time (s) of monotonic time `now_ns`.
    pub fn site_time(&self, now_ns: u64) -> f64 {
        (now_ns as i128 - self.t0_ns as i128) as f64 / 1e9
    }

    /// Iterations run so far (each records its lateness first).
    pub fn iterations(&self) -> u64 {
        self.timing.count()
    }

    /// Loop timing so far.
    pub fn timing(&self) -> &LoopTiming {
        &self.timing
    }

    /// When the site last heard from all of its devices: the oldest of their latest
    /// states' arrival times (`None` until every device has been heard, or without one).
    fn last_device_ns(&self) -> Option<u64> {
        let mut oldest: Option<u64> = None;
        for d in &self.devices {
            let l = d.last_ns?;
            oldest = Some(oldest.map_or(l, |o| o.min(l)));
        }
        oldest
    }

    /// The first device's latest state (a default state without a device).
    fn latest_state(&self) -> DeviceState {
        self.devices.first().map(|d| d.latest).unwrap_or_default()
    }

    fn send_event(&mut self, now: u64, event: u32, flags: u32, force: f64) {
        let silence = |l: Option<u64>| l.map_or(-1.0, |l| now.saturating_sub(l) as f64 / 1e9);
        let last_device_ns = self.last_device_ns();
        let ev = WatchdogEvent {
            role: self.role_id,
            event,
            watchdog: flags,
            site_time: self.site_time(now),
            device_silence: silence(last_device_ns),
            peer_silence: silence(self.last_peer_ns),
            force,
            ..Default::default()
        };
        let _ = self.event_pub.publish(&ev);
        self.link_wake.notify();
        if self.events.len() < self.events.capacity() {
            // Static texts: no allocation in the loop.
            let (name, reason) = event_text(event, flags, self.wd.trips());
            self.events.push(EventRecord {
                t: ev.site_time,
                event,
                watchdog: flags,
                name: name.into(),
                reason: reason.into(),
                device_silence: ev.device_silence,
                peer_silence: ev.peer_silence,
            });
        }
    }

    /// One iteration at `now_ns`, woken `lateness_ns` after its deadline: drain the device
    /// and peer subscribers (validated), pass peer packets through the emulated network, run
    /// the watchdog and the controller, publish command, packet, telemetry and any event.
    /// Allocates nothing and never blocks.
    pub fn iterate(&mut self, now: u64, lateness_ns: u64) -> Result<Next, String> {
        let e = |x: transport::TransportError| x.to_string();
        self.timing.record(lateness_ns);
        let t = self.site_time(now);
        let dof = self.cfg.dof as usize;

        let mut intrusion = false;
        let mut seen = |r: crate::wire::Reject| {
            use crate::wire::Reject as R;
            if matches!(r, R::SequenceJump { .. } | R::ForeignSource) {
                intrusion = true;
            }
        };
        let mode = self
            .law
            .as_ref()
            .map_or(command_mode::CARTESIAN_FORCE, |l| l.mode());
        let mut any_fault = false;
        let mut got_valid = false;
        for d in self.devices.iter_mut() {
            while let Some(s) = d.state_sub.receive_valid(now, |_, r| seen(r)).map_err(e)? {
                if s.dof != self.cfg.dof {
                    self.device_dof_mismatch = Some(s.dof);
                    return Ok(Next::DeviceDofMismatch(s.dof));
                }
                let fault = device_reports_fault_in(
                    &s,
                    dof,
                    self.max_force,
                    self.cfg.watchdog.safe_damping,
                    mode,
                );
                self.device_faults += u64::from(fault);
                d.latest = s;
                d.last_ns = Some(now);
                got_valid = true;
            }
            // A device's latest state decides, as it did with one device.
            any_fault |= device_reports_fault_in(
                &d.latest,
                dof,
                self.max_force,
                self.cfg.watchdog.safe_damping,
                mode,
            ) && d.last_ns.is_some();
        }
        self.device_fault = any_fault;
        while let Some(p) = self
            .link_sub
            .receive_valid(now, |_, r| seen(r))
            .map_err(e)?
        {
            // The emulated delay runs from the send stamp (never later than now), or from
            // the arrival when the sites' clocks differ (`delay_from`).
            let sent = self.cfg.delay_from.origin(p.header.stamp_ns, now);
            let sent_t = self.site_time(sent);
            self.netem.push(p, sent, sent_t);
        }
        if let Some((p, d)) = self.netem.pop_due(now) {
            self.latest_peer = p;
            self.last_peer_ns = Some(now);
            self.peer_delay = d;
            self.peer_seen = true;
        }

        // A takeover attempt (forged sequence, second live source) is an event, at most one
        // per second; every rejection is in the counters.
        if intrusion
            && self
                .last_intrusion_ns
                .is_none_or(|l| now.saturating_sub(l) >= 1_000_000_000)
        {
            self.last_intrusion_ns = Some(now);
            self.send_event(now, event_kind::INTRUSION, 0, 0.0);
            let site = self.cfg.role.site();
            say(format_args!(
                "telerehabd[{site}]: rejected a takeover attempt (sequence jump or second live source) at t={t:.3} s\n"
            ));
        }
        let has_device = !self.devices.is_empty();
        let last_device_ns = self.last_device_ns();
        let mut w = self.wd.update_with_fault(
            now,
            has_device,
            last_device_ns,
            self.last_peer_ns,
            self.device_fault,
        );
        // A device whose states arrive but are all rejected as non-finite looks silent to
        // the watchdog; say which it is, so that a failed sensor is named as one.
        // The devices' receive counters of this iteration (the telemetry reuses them).
        let device_rx = self.device_counters();
        let non_finite = device_rx.non_finite;
        if got_valid {
            self.non_finite_at_valid = non_finite;
        }
        if w.flags & watchdog_flags::DEVICE_SILENT != 0 && non_finite > self.non_finite_at_valid {
            w.flags |= watchdog_flags::DEVICE_NON_FINITE;
        }
        if w.event == event_kind::TRIPPED {
            self.f_hold = self.f_last;
            self.law_hold = self.law_last;
        }
        if w.reset_controller {
            self.controller.reset();
            if let Some(l) = self.law.as_mut() {
                l.reset();
                self.peer_seen = false;
            }
        }

        let mut tele = ControllerTelemetry {
            role: self.role_id,
            state: w.state,
            watchdog: w.flags,
            iteration: self.timing.count() - 1, // recorded above
            loop_ns: now,
            site_time: t,
            lateness_ns: lateness_ns as i64,
            overruns: self.timing.overruns(),
            output_scale: w.applied_scale,
            device_damping: w.damping,
            peer_delay: self.peer_delay,
            last_peer_ns: self.last_peer_ns.unwrap_or(0),
            last_device_ns: last_device_ns.unwrap_or(0),
            watchdog_events: self.wd.trips(),
            ..Default::default()
        };
        let mut packet = SitePacket {
            dof: self.cfg.dof,
            site_time: t,
            ..Default::default()
        };
        let f_out: Axes;
        let latest_state = self.latest_state();
        if self.law.is_some() {
            f_out = self.iterate_law(t, &w, &mut packet, &mut tele);
        } else {
            match self.cfg.role {
                Role::Patient => {
                    let v = axes::from_wire(&latest_state.xdot, dof);
                    let f_hat = axes::from_wire(&self.latest_peer.force, dof);
                    let (f_ctrl, pt) = if w.live {
                        let f = self.controller.step(&PortInput::new(v, f_hat));
                        (f, self.controller.telemetry())
                    } else {
                        (Axes::zeros(), PassivityTelemetry::default())
                    };
                    f_out = if w.live { f_ctrl } else { self.f_hold } * w.scale;
                    let mut cmd = DeviceCommand {
                        dof: self.cfg.dof,
                        mode: command_mode::CARTESIAN_FORCE,
                        state_seq: latest_state.header.seq,
                        state_stamp_ns: latest_state.header.stamp_ns,
                        controller_state: w.state,
                        ..Default::default()
                    };
                    cmd.value = axes::to_wire(&f_out, dof);
                    cmd.damping = axes::to_wire(&Axes::repeat(w.damping), dof);
                    if let Some(d) = self.devices.first_mut() {
                        let _ = d.cmd_pub.publish(&cmd);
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
                    if w.state == controller_state::RUNNING {
                        let n_phases = self.cfg.phases.len().max(1);
                        let a = &mut self.frr_acc[self.cfg.phase_at(t).min(n_phases - 1)];
                        a.0 += 1;
                        a.1 += norm(&f_hat);
                        a.2 += norm(&f_out);
                    }
                }
                Role::Therapist => {
                    let ph = self.cfg.phase_at(t);
                    if ph != self.current_phase {
                        if let Some(p) = self.cfg.phases.get(ph) {
                            let (mode, gain) = (p.therapy.mode(), p.gain);
                            if let Err(err) = apply_phase_mode(&mut self.therapist, mode, gain) {
                                self.send_event(now, event_kind::MODE_REFUSED, 0, 0.0);
                                let site = self.cfg.role.site();
                                say(format_args!(
                                    "telerehabd[{site}]: phase {ph}: {err}: therapy off (zero force)\n"
                                ));
                            }
                        }
                        self.current_phase = ph;
                    }
                    let v = axes::from_wire(&self.latest_peer.velocity, dof);
                    let f_th = if w.live {
                        self.therapist.step(&v, &Axes::zeros())
                    } else {
                        Axes::zeros()
                    };
                    f_out = if w.live { f_th } else { self.f_hold } * w.scale;
                    packet.channel = packet_channel::FORCE;
                    packet.force = axes::to_wire(&f_out, dof);
                    tele.velocity = axes::to_wire(&v, dof);
                    tele.force_in = axes::to_wire(&f_th, dof);
                    tele.therapist_gain = self.therapist.telemetry().gain;
                    tele.fault = u32::from(self.therapist.telemetry().fault.bits());
                }
            }
        }
        tele.force_out = axes::to_wire(&f_out, dof);
        let rx = device_rx.add(&self.link_sub.validator().counters());
        let (loss, over, full) = self.netem.dropped();
        tele.accepted = rx.accepted;
        tele.rejected_version = rx.wrong_version;
        tele.rejected_stale = rx.stale;
        tele.rejected_duplicate = rx.duplicate;
        tele.rejected_non_finite = rx.non_finite;
        tele.rejected_malformed = rx.malformed + rx.foreign + rx.jumped;
        tele.network_dropped = loss + over + full;
        let _ = self.link_pub.publish(&packet);
        let _ = self.tele_pub.publish(&tele);
        self.link_wake.notify();
        if w.event != 0 {
            self.send_event(now, w.event, w.flags, norm(&f_out));
            let site = self.cfg.role.site();
            if w.event == event_kind::TRIPPED {
                let device = w.flags & watchdog_flags::DEVICE_SILENT != 0;
                let peer = w.flags & watchdog_flags::PEER_SILENT != 0;
                let why = match (device, peer) {
                    _ if w.flags & watchdog_flags::DEVICE_FAULT != 0 => "device fault",
                    (true, true) => "device and peer silent",
                    (true, false) if w.flags & watchdog_flags::DEVICE_NON_FINITE != 0 => {
                        "device silent (its states non-finite, rejected)"
                    }
                    (true, false) => "device silent",
                    _ => "peer silent",
                };
                say(format_args!(
                    "telerehabd[{site}]: watchdog: {why} at t={t:.3} s: safe state (force ramped to zero, damping held)\n"
                ));
            } else if w.event == event_kind::RECOVERED && self.wd.trips() > 0 {
                // Before any trip this is the end of the start-up ramp, not a recovery.
                say(format_args!(
                    "telerehabd[{site}]: watchdog: recovered at t={t:.3} s\n"
                ));
            }
        }
        self.f_last = f_out;
        Ok(Next::Continue)
    }

    /// The site law's part of an iteration: run the law while the watchdog lets it
    /// (else hold its last commands), scale the commands by the watchdog's ramp, publish
    /// one command per device with the watchdog's damping, and fill the packet to the peer.
    /// Returns the first device's command on the daemon's axes (for the telemetry).
    fn iterate_law(
        &mut self,
        t: f64,
        w: &super::watchdog::WatchdogOutput,
        packet: &mut SitePacket,
        tele: &mut ControllerTelemetry,
    ) -> Axes {
        let dof = self.cfg.dof as usize;
        let n_dev = self.devices.len().min(MAX_SITE_DEVICES);
        let mut states = [DeviceState::default(); MAX_SITE_DEVICES];
        for (s, d) in states.iter_mut().zip(self.devices.iter()) {
            *s = d.latest;
        }
        self.law_out = LawOutput::default();
        let Some(law) = self.law.as_mut() else {
            return Axes::zeros();
        };
        let mode = law.mode();
        if w.live {
            let input = LawInput {
                t,
                dt: self.cfg.dt(),
                dof,
                devices: &states[..n_dev],
                peer: &self.latest_peer,
                peer_seen: self.peer_seen,
            };
            law.step(&input, &mut self.law_out, tele);
        }
        let commanded = if w.live {
            self.law_out.commands
        } else {
            self.law_hold
        };
        let sent = scaled_commands(&commanded, w.scale, dof);
        let mut first = Axes::zeros();
        for (i, d) in self.devices.iter_mut().enumerate().take(n_dev) {
            let value = sent[i];
            let mut cmd = DeviceCommand {
                dof: self.cfg.dof,
                mode,
                value,
                state_seq: d.latest.header.seq,
                state_stamp_ns: d.latest.header.stamp_ns,
                controller_state: w.state,
                ..Default::default()
            };
            cmd.damping = axes::to_wire(&Axes::repeat(w.damping), dof);
            let _ = d.cmd_pub.publish(&cmd);
            if i == 0 {
                first = axes::from_wire(&value, dof);
            }
        }
        // What was sent, not the law's unscaled commands: a trip during the recovery ramp
        // then ramps down from the torque the device had, as the M-TDPC path holds its
        // (scaled) output; holding the unscaled commands made the first safe command jump
        // from `scale x commands` up to nearly the full commands.
        self.law_last = sent;
        let p = &self.law_out.packet;
        packet.channel = if p.channel == 0 {
            packet_channel::STATE
        } else {
            p.channel
        };
        packet.position = p.position;
        packet.velocity = p.velocity;
        packet.force = p.force;
        packet.energy = p.energy;
        packet.command = p.command;
        packet.command_seq = p.command_seq;
        first
    }

    /// The device-state receivers' counters, summed over the site's devices.
    fn device_counters(&self) -> crate::wire::RejectCounters {
        self.devices
            .iter()
            .fold(crate::wire::RejectCounters::default(), |acc, d| {
                acc.add(&d.state_sub.validator().counters())
            })
    }

    /// Stops at `now_ns`: commands zero force with the safe damping, sends `STOPPED`, keeps
    /// the ports open [`super::LINGER_MS`] so observers drain, and returns the stats (an
    /// error naming `dof` after a device of another `dof`). `skipped_deadlines` comes from
    /// the caller's schedule.
    pub fn finish(mut self, now: u64, skipped_deadlines: u64) -> Result<DaemonStats, String> {
        let dof = self.cfg.dof as usize;
        for d in self.devices.iter_mut() {
            let mut cmd = DeviceCommand {
                dof: self.cfg.dof,
                mode: command_mode::IDLE,
                controller_state: controller_state::SAFE,
                ..Default::default()
            };
            cmd.damping = axes::to_wire(&Axes::repeat(self.cfg.watchdog.safe_damping), dof);
            let _ = d.cmd_pub.publish(&cmd);
        }
        self.send_event(now, event_kind::STOPPED, 0, 0.0);
        std::thread::sleep(std::time::Duration::from_millis(super::LINGER_MS));
        if let Some(d) = self.device_dof_mismatch {
            return Err(format!(
                "dof: the device on `{}` publishes dof = {d}, but this daemon is configured \
                 with dof = {}; set `dof` (or the session's `robot`) to match the device",
                self.devices
                    .iter()
                    .map(|d| self.names.device_state(&d.site))
                    .collect::<Vec<_>>()
                    .join("`, `"),
                self.cfg.dof
            ));
        }

        let mut published = BTreeMap::new();
        let mut epochs = BTreeMap::new();
        for (name, n, epoch) in [
            (
                self.link_pub.name(),
                self.link_pub.published(),
                self.link_pub.next_header().epoch,
            ),
            (
                self.tele_pub.name(),
                self.tele_pub.published(),
                self.tele_pub.next_header().epoch,
            ),
            (
                self.event_pub.name(),
                self.event_pub.published(),
                self.event_pub.next_header().epoch,
            ),
        ] {
            published.insert(name.to_string(), n);
            epochs.insert(name.to_string(), epoch);
        }
        let mut publish_failed =
            self.link_pub.failed() + self.tele_pub.failed() + self.event_pub.failed();
        for d in &self.devices {
            let p = &d.cmd_pub;
            published.insert(p.name().to_string(), p.published());
            epochs.insert(p.name().to_string(), p.next_header().epoch);
            publish_failed += p.failed();
        }
        let frr = if self.cfg.role == Role::Patient {
            (0..self.cfg.phases.len().max(1))
                .map(|i| {
                    let (n, fr, fc) = self.frr_acc[i];
                    let name = self
                        .cfg
                        .phases
                        .get(i)
                        .map_or_else(|| "all".to_string(), |p| p.name.clone());
                    PhaseFrr::from_sums(name, n, fr, fc)
                })
                .collect()
        } else {
            Vec::new()
        };
        let (loss, over, full) = self.netem.dropped();
        let device_rx = self.device_counters();
        Ok(DaemonStats {
            role: self.cfg.role,
            timing: self.timing.summary(),
            skipped_deadlines,
            watchdog_events: self.wd.trips(),
            events: self.events,
            published,
            publish_failed,
            device_rx,
            peer_rx: self.link_sub.validator().counters(),
            network_dropped: [loss, over, full],
            network_coalesced: self.netem.coalesced(),
            frr,
            device_faults: self.device_faults,
            epochs,
            rt: self.rt,
            law: self
                .law
                .as_ref()
                .map_or(serde_json::Value::Null, |l| l.stats()),
        })
    }
}

/// The commands scaled by the watchdog's output scale, on the first `dof` axes.
fn scaled_commands(
    commands: &[[f64; MAX_DOF]; MAX_SITE_DEVICES],
    scale: f64,
    dof: usize,
) -> [[f64; MAX_DOF]; MAX_SITE_DEVICES] {
    let mut out = [[0.0; MAX_DOF]; MAX_SITE_DEVICES];
    for (o, c) in out.iter_mut().zip(commands.iter()) {
        for (v, x) in o.iter_mut().zip(c.iter()).take(dof) {
            *v = x * scale;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::transport::clock;

    #[test]
    fn a_refused_mode_falls_back_to_no_therapy() {
        let cfg = VirtualTherapistConfig::new(1e-3, TherapyMode::Resistive, -16.0).unwrap();
        let mut th = VirtualTherapist::<1>::new(cfg);
        let e = apply_phase_mode(&mut th, TherapyMode::PowerAssistive, 2e5).unwrap_err();
        assert_eq!(e.parameter(), "gain");
        assert_eq!(th.config().mode(), TherapyMode::None);
        assert_eq!(th.config().gain(), 0.0);
        let v = nalgebra::SVector::<f64, 1>::repeat(0.1);
        assert_eq!(th.step(&v, &nalgebra::SVector::zeros())[0], 0.0);
        apply_phase_mode(&mut th, TherapyMode::PowerAssistive, 16.0).unwrap();
        assert_eq!(th.config().gain(), 16.0);
    }

    /// A mode change that fails at run time (validation refuses such a file, so the gain is
    /// forced in past it here) raises `MODE_REFUSED` and switches the therapist off instead
    /// of silently keeping the previous phase's resistance.
    #[test]
    fn a_site_whose_phase_mode_is_refused_records_an_event_and_stops_the_therapy() {
        let session = format!("site_mode_{}", std::process::id());
        let cfg = DaemonConfig::from_toml(&format!(
            "session = \"{session}\"\nrole = \"therapist\"\n\
             [[phases]]\nname = \"resist\"\nstart = 0.0\ntherapy = \"resistive\"\ngain = -16.0\n\
             [[phases]]\nname = \"assist\"\nstart = 0.001\ntherapy = \"power_assistive\"\ngain = 16.0\n"
        ))
        .unwrap();
        let start = clock::monotonic_ns();
        let mut site = Site::open(&cfg, start).unwrap();
        site.cfg.phases[1].gain = 2e5;
        site.iterate(start, 0).unwrap();
        assert_eq!(site.therapist.config().mode(), TherapyMode::Resistive);
        site.iterate(start + 2_000_000, 0).unwrap();
        assert_eq!(site.therapist.config().mode(), TherapyMode::None);
        assert_eq!(site.therapist.config().gain(), 0.0);
        assert!(
            site.events
                .iter()
                .any(|e| e.event == event_kind::MODE_REFUSED && e.t > 0.001)
        );
    }

    /// The law path's hold across a trip during the recovery ramp, with the real watchdog
    /// and the real scaling: the torque sent never rises after the trip. The named wrong
    /// implementation (holding the law's unscaled commands, as before) jumps up.
    #[test]
    fn a_trip_during_the_recovery_ramp_ramps_down_from_what_was_sent() {
        use crate::daemon::watchdog::{Watchdog, WatchdogConfig};
        const MS: u64 = 1_000_000;
        let run = |hold_sent: bool| -> (f64, f64) {
            let mut w = Watchdog::new(&WatchdogConfig::default());
            let law = {
                let mut c = [[0.0; MAX_DOF]; MAX_SITE_DEVICES];
                c[0][0] = 10.0;
                c
            };
            let (mut hold, mut last) = ([[0.0; MAX_DOF]; MAX_SITE_DEVICES], law);
            let mut t = 0;
            let mut last_sent = 0.0;
            let mut worst_rise = f64::NEG_INFINITY;
            let mut tripped = false;
            for k in 0..400 {
                t += MS;
                // healthy for 30 ms (start-up ramp under way), then the peer falls silent.
                let peer = if k < 30 { t } else { 30 * MS };
                let o = w.update(t, true, Some(t), Some(peer));
                if o.event == event_kind::TRIPPED {
                    hold = last;
                    tripped = true;
                }
                let commanded = if o.live { law } else { hold };
                let sent = scaled_commands(&commanded, o.scale, 1);
                last = if hold_sent { sent } else { commanded };
                if tripped {
                    worst_rise = worst_rise.max(sent[0][0] - last_sent);
                }
                last_sent = sent[0][0];
            }
            assert!(tripped, "the silent peer tripped the watchdog");
            (worst_rise, last_sent)
        };
        let (rise, end) = run(true);
        assert!(rise <= 1e-12, "the safe ramp rose by {rise} N m");
        assert_eq!(end, 0.0);
        let (rise_wrong, _) = run(false);
        assert!(
            rise_wrong > 1.0,
            "holding the unscaled commands jumps: {rise_wrong}"
        );
    }
}
