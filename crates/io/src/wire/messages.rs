//! The payload types. Field order keeps every field naturally aligned (no padding).

use iceoryx2::prelude::ZeroCopySend;

use super::{MAX_DOF, kind, wire_message};

/// Bits of [`DeviceState::status`].
pub mod device_status {
    /// The device is running and applying commands.
    pub const OK: u32 = 1;
    /// No valid command arrived within the device's own timeout: it applies zero force.
    pub const COMMAND_STALE: u32 = 1 << 1;
    /// The device refused a command (non-finite or out of range).
    pub const COMMAND_REJECTED: u32 = 1 << 2;
    /// The device latched its own safe state after repeated refused commands: zero
    /// feedforward force, safe damping, until the device restarts.
    pub const SAFE_STATE: u32 = 1 << 3;
    /// The applied force was rate-limited or saturated by the device's own limits this step.
    pub const FORCE_LIMITED: u32 = 1 << 4;
}

/// Values of [`DeviceCommand::mode`].
pub mod command_mode {
    /// No output (zero force/torque).
    pub const IDLE: u32 = 0;
    /// `value` holds joint torques (N*m or N for prismatic joints).
    pub const JOINT_TORQUE: u32 = 1;
    /// `value` holds a Cartesian force/torque at the handle (N, N*m).
    pub const CARTESIAN_FORCE: u32 = 2;
}

/// Values of [`SitePacket::channel`].
pub mod packet_channel {
    /// Patient to therapist: the patient's hand velocity (two-channel architecture).
    pub const VELOCITY: u32 = 1;
    /// Therapist to patient: the therapist's force.
    pub const FORCE: u32 = 2;
    /// Either way: the sender's full state (position, velocity and force), for the site laws
    /// that exchange it (`crate::daemon::law`).
    pub const STATE: u32 = 3;
}

/// Values of [`ControllerTelemetry::role`] and [`WatchdogEvent::role`].
pub mod role {
    /// Patient site.
    pub const PATIENT: u32 = 1;
    /// Therapist site.
    pub const THERAPIST: u32 = 2;
}

/// Values of [`ControllerTelemetry::state`].
pub mod controller_state {
    /// Waiting for the first device state and peer packet.
    pub const WAITING: u32 = 0;
    /// Normal operation.
    pub const RUNNING: u32 = 1;
    /// Watchdog tripped: the force is being ramped to zero (or is zero), damping held.
    pub const SAFE: u32 = 2;
    /// Inputs are back: the force is ramped up from zero to the controller's output.
    pub const RECOVERING: u32 = 3;
}

/// Bits of [`ControllerTelemetry::watchdog`].
pub mod watchdog_flags {
    /// The device has been silent longer than its timeout.
    pub const DEVICE_SILENT: u32 = 1;
    /// The peer has been silent longer than its timeout.
    pub const PEER_SILENT: u32 = 1 << 1;
    /// The device reports a fault: its latched safe state, or an applied force above the
    /// daemon's limit.
    pub const DEVICE_FAULT: u32 = 1 << 2;
    /// With `DEVICE_SILENT`: the device did not fall silent, its states were rejected as
    /// non-finite (a failed sensor) since its last valid one.
    pub const DEVICE_NON_FINITE: u32 = 1 << 3;
}

/// Values of [`WatchdogEvent::event`].
pub mod event_kind {
    /// The watchdog tripped (see `watchdog` bits for the cause).
    pub const TRIPPED: u32 = 1;
    /// The force reached zero after the ramp.
    pub const SAFE_REACHED: u32 = 2;
    /// Both inputs are back; the ramp-up started.
    pub const RECOVERING: u32 = 3;
    /// The ramp-up finished: normal operation.
    pub const RECOVERED: u32 = 4;
    /// The daemon started its loop.
    pub const STARTED: u32 = 5;
    /// The daemon stopped (SIGINT/SIGTERM).
    pub const STOPPED: u32 = 6;
    /// A phase's therapy mode was refused: the therapist fell back to no therapy (zero
    /// force) for that phase.
    pub const MODE_REFUSED: u32 = 7;
    /// A received message was rejected as a takeover attempt: a sequence jump (forged
    /// header) or a second live source on a service. Raised at most once per second.
    pub const INTRUSION: u32 = 8;
}

wire_message! {
    /// State of a device, published by the device process at its own clock.
    pub struct DeviceState: kind = kind::DEVICE_STATE, schema = "telerehab_msgs/msg/DeviceState" {
        /// Number of used slots.
        pub dof: u32,
        /// Status bits ([`device_status`]).
        pub status: u32,
        /// Joint positions (rad or m).
        pub q: [f64; MAX_DOF],
        /// Joint velocities (rad/s or m/s).
        pub qdot: [f64; MAX_DOF],
        /// Handle position (m).
        pub x: [f64; MAX_DOF],
        /// Handle velocity (m/s).
        pub xdot: [f64; MAX_DOF],
        /// Force/torque the human applies at the handle (N, N*m), as a handle sensor reads it.
        pub wrench: [f64; MAX_DOF],
        /// Force/torque the device actually applied this step (N, N*m).
        pub applied: [f64; MAX_DOF],
        /// Device (simulation) time (s).
        pub device_time: f64,
        /// Sequence number of the last command applied (`u64::MAX` before the first).
        pub command_seq: u64,
        /// Round trip of the last command: its `state_stamp_ns` echo to now (ns).
        pub round_trip_ns: u64,
    }
    malformed(s) {
        if s.dof as usize > MAX_DOF { Some("dof") } else { None }
    }
}

wire_message! {
    /// Command to a device, published by the daemon of the device's site.
    pub struct DeviceCommand: kind = kind::DEVICE_COMMAND, schema = "telerehab_msgs/msg/DeviceCommand" {
        /// Number of used slots.
        pub dof: u32,
        /// Mode ([`command_mode`]).
        pub mode: u32,
        /// Joint torques or Cartesian force (N, N*m), per `mode`.
        pub value: [f64; MAX_DOF],
        /// Viscous damping the device applies locally, `-damping * velocity` (N*s/m).
        pub damping: [f64; MAX_DOF],
        /// Sequence number of the device state this command answers.
        pub state_seq: u64,
        /// Send stamp of that device state (ns), echoed for round-trip measurement.
        pub state_stamp_ns: u64,
        /// Controller state ([`controller_state`]).
        pub controller_state: u32,
        /// Reserved, zero.
        pub reserved: u32,
    }
    malformed(s) {
        if s.dof as usize > MAX_DOF {
            Some("dof")
        } else if s.mode > command_mode::CARTESIAN_FORCE {
            Some("mode")
        } else {
            None
        }
    }
}

wire_message! {
    /// Site-to-site packet: the signals of the bilateral architecture.
    pub struct SitePacket: kind = kind::SITE_PACKET, schema = "telerehab_msgs/msg/SitePacket" {
        /// Number of used slots.
        pub dof: u32,
        /// Which signal this packet carries ([`packet_channel`]).
        pub channel: u32,
        /// Velocity (m/s).
        pub velocity: [f64; MAX_DOF],
        /// Force (N).
        pub force: [f64; MAX_DOF],
        /// Energy, for laws that transmit it (J); zero otherwise.
        pub energy: f64,
        /// Sender's site time since its loop started (s).
        pub site_time: f64,
        /// Position (m, or rad for joint-space laws), for [`packet_channel::STATE`].
        pub position: [f64; MAX_DOF],
        /// A setpoint the sender asks the peer's law to apply (its unit is the law's, e.g.
        /// the guidance fixture's stiffness in N/m); meaningful only when `command_seq > 0`.
        pub command: f64,
        /// Number of the sender's latest command: 0 = none; it increases by one with every
        /// new command, so that the receiver applies (and counts) each command once.
        pub command_seq: u64,
    }
    malformed(s) {
        if s.dof as usize > MAX_DOF {
            Some("dof")
        } else if !matches!(
            s.channel,
            packet_channel::VELOCITY | packet_channel::FORCE | packet_channel::STATE
        ) {
            Some("channel")
        } else {
            None
        }
    }
}

wire_message! {
    /// Telemetry of one daemon iteration: loop timing, watchdog, controller internals.
    pub struct ControllerTelemetry: kind = kind::CONTROLLER_TELEMETRY, schema = "telerehab_msgs/msg/ControllerTelemetry" {
        /// Role ([`role`]).
        pub role: u32,
        /// Controller state ([`controller_state`]).
        pub state: u32,
        /// Watchdog bits ([`watchdog_flags`]).
        pub watchdog: u32,
        /// Core fault bits of this step.
        pub fault: u32,
        /// Loop iteration.
        pub iteration: u64,
        /// Time of this iteration (ns, monotonic), the clock of the watchdog.
        pub loop_ns: u64,
        /// Session time (s).
        pub site_time: f64,
        /// Wake-up lateness of this iteration (ns).
        pub lateness_ns: i64,
        /// Overruns so far (iterations late by more than half a period).
        pub overruns: u64,
        /// Local velocity used by the controller (m/s).
        pub velocity: [f64; MAX_DOF],
        /// Received force (patient: f_th_hat) or computed force (therapist: f_th) (N).
        pub force_in: [f64; MAX_DOF],
        /// Force commanded to the device (patient: f_th_mod after the watchdog) or sent (N).
        pub force_out: [f64; MAX_DOF],
        /// Observed energy LOP_obs (J).
        pub observed_energy: f64,
        /// Injected damping alpha (N*s/m).
        pub alpha: f64,
        /// Limb credit xi_p - xi_r (N*s/m).
        pub credit: f64,
        /// Credited passivity integral (J).
        pub credited_energy: f64,
        /// Carried energy deficit (J).
        pub carried_deficit: f64,
        /// Virtual therapist gain D_th.
        pub therapist_gain: f64,
        /// The fraction of the controller's output that reaches the device, in [0, 1] (1 =
        /// it passes; the watchdog's ramps).
        pub output_scale: f64,
        /// Damping commanded to the device (N*s/m).
        pub device_damping: f64,
        /// Emulated one-way delay of the last released peer packet (s).
        pub peer_delay: f64,
        /// Arrival (release) time of the last peer packet (ns, monotonic); 0 before any.
        pub last_peer_ns: u64,
        /// Arrival time of the last device state (ns, monotonic); 0 before any.
        pub last_device_ns: u64,
        /// Messages accepted from the peer and the device.
        pub accepted: u64,
        /// Rejected: wrong protocol version.
        pub rejected_version: u64,
        /// Rejected: stale sequence number.
        pub rejected_stale: u64,
        /// Rejected: duplicated sequence number.
        pub rejected_duplicate: u64,
        /// Rejected: non-finite value.
        pub rejected_non_finite: u64,
        /// Rejected: wrong kind, session, source (a second live publisher), sequence jump or
        /// malformed field.
        pub rejected_malformed: u64,
        /// Packets dropped by the emulated network (loss) or overtaken (reordering).
        pub network_dropped: u64,
        /// Watchdog trips so far.
        pub watchdog_events: u64,
    }
    malformed(_s) { None }
}

wire_message! {
    /// A watchdog or lifecycle event of a daemon.
    pub struct WatchdogEvent: kind = kind::WATCHDOG_EVENT, schema = "telerehab_msgs/msg/WatchdogEvent" {
        /// Role ([`role`]).
        pub role: u32,
        /// Event ([`event_kind`]).
        pub event: u32,
        /// Watchdog bits at the event ([`watchdog_flags`]).
        pub watchdog: u32,
        /// Reserved, zero.
        pub reserved: u32,
        /// Site time (s).
        pub site_time: f64,
        /// Silence of the device at the event (s).
        pub device_silence: f64,
        /// Silence of the peer at the event (s).
        pub peer_silence: f64,
        /// Force command norm at the event (N).
        pub force: f64,
    }
    malformed(_s) { None }
}
