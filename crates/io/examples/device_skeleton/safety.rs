//! The device-side safety of the device skeleton: pure functions, no I/O, no clock, so they
//! can be tested without a robot (`crates/io/tests/device_skeleton.rs`).
//!
//! These checks run in the device process, after the daemon and independent of it: the
//! daemon has its own watchdog and force saturation, but only the device can guarantee what
//! reaches the motors, also when the daemon is gone or sends something wrong.
//!
//! Order per slot and step: command checked (else zero force), feedforward from the command,
//! local damping `-b * xdot`, force limit, rate-of-change limit. See docs/devices.md.

use telerehab_io::wire::{DeviceCommand, MAX_DOF, command_mode, controller_state, device_status};

/// The device's own limits (set them from the robot's data sheet and risk assessment).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// Largest force magnitude ever written to a slot (N, or N*m for a rotary slot).
    pub max_force: f64,
    /// Largest rise of a slot's force magnitude per second (N/s). A fall toward zero is
    /// never delayed.
    pub max_rate: f64,
    /// Largest damping taken from a command (N*s/m); larger values are clamped to it.
    pub max_damping: f64,
    /// Damping applied while no fresh, valid command is available (N*s/m); 0 gives plain
    /// zero force.
    pub stale_damping: f64,
    /// The device watchdog: a command that arrived longer ago than this is stale (ns).
    pub command_timeout_ns: u64,
}

impl Limits {
    /// Checks every limit; the error names the command-line flag.
    pub fn validate(&self) -> Result<(), String> {
        let positive = |flag: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(format!("{flag} must be finite and > 0, got {v}"))
            }
        };
        positive("--max-force", self.max_force)?;
        positive("--max-rate", self.max_rate)?;
        positive("--max-damping", self.max_damping)?;
        if !(self.stale_damping.is_finite()
            && (0.0..=self.max_damping).contains(&self.stale_damping))
        {
            return Err(format!(
                "--stale-damping must be in [0, --max-damping = {}], got {}",
                self.max_damping, self.stale_damping
            ));
        }
        if self.command_timeout_ns == 0 {
            return Err("--command-timeout-ms must be > 0".into());
        }
        Ok(())
    }
}

/// Force limit: `f` saturated to `[-max, max]`; a NaN gives 0.
pub fn limit_force(f: f64, max: f64) -> f64 {
    if f.is_nan() { 0.0 } else { f.clamp(-max, max) }
}

/// Rate-of-change limit, from the force written last step `prev` toward `target` (N): the
/// magnitude may fall at once (a change of sign first releases to zero), and may rise by at
/// most `max_step` (N) per step.
pub fn limit_rate(prev: f64, target: f64, max_step: f64) -> f64 {
    let from = if prev * target <= 0.0 { 0.0 } else { prev };
    if target.abs() <= from.abs() {
        target
    } else {
        from + (target - from).clamp(-max_step, max_step)
    }
}

/// The device watchdog: true when a command arrived (`last_ns`, arrival time) and is at most
/// `timeout_ns` old at `now_ns` (all `CLOCK_MONOTONIC` ns).
pub fn command_fresh(last_ns: Option<u64>, now_ns: u64, timeout_ns: u64) -> bool {
    last_ns.is_some_and(|t| now_ns.saturating_sub(t) <= timeout_ns)
}

/// Why this device cannot apply `cmd` (names the field), `None` when it can. The transport
/// already refused wrong versions, sessions, `dof > 6`, unknown modes and non-finite values;
/// this adds what only the device knows: its `dof`, the modes it implements (this skeleton
/// takes Cartesian forces only), and no negative damping.
pub fn check_command(cmd: &DeviceCommand, dof: usize) -> Option<&'static str> {
    if cmd.dof as usize != dof {
        return Some("dof");
    }
    if cmd.mode != command_mode::IDLE && cmd.mode != command_mode::CARTESIAN_FORCE {
        return Some("mode");
    }
    if cmd.controller_state > controller_state::RECOVERING {
        return Some("controller_state");
    }
    if !cmd.value.iter().all(|v| v.is_finite()) {
        return Some("value");
    }
    if !cmd.damping.iter().all(|b| b.is_finite() && *b >= 0.0) {
        return Some("damping");
    }
    None
}

/// What to write to the actuators this step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Output {
    /// Force per slot (N or N*m; slots `dof..` are zero). Goes to `DeviceState::applied`.
    pub force: [f64; MAX_DOF],
    /// Status bits for `DeviceState::status` ([`device_status`]).
    pub status: u32,
}

/// The force to write for one step of `dt` seconds.
///
/// `cmd` is the last command received (`None` before the first), `fresh` the watchdog's
/// verdict on it ([`command_fresh`]), `xdot` the handle velocity just read (m/s), `prev`
/// the force written last step. A stale, missing or unusable command gives zero feedforward
/// and the `stale_damping`; `mode = IDLE` gives the command's damping only.
pub fn actuator_force(
    cmd: Option<&DeviceCommand>,
    fresh: bool,
    xdot: &[f64; MAX_DOF],
    prev: &[f64; MAX_DOF],
    dof: usize,
    dt: f64,
    limits: &Limits,
) -> Output {
    let mut status = device_status::OK;
    let usable = match cmd {
        Some(c) if fresh => match check_command(c, dof) {
            None => Some(c),
            Some(_) => {
                status |= device_status::COMMAND_REJECTED;
                None
            }
        },
        _ => {
            status |= device_status::COMMAND_STALE;
            None
        }
    };
    let mut force = [0.0; MAX_DOF];
    for i in 0..dof.min(MAX_DOF) {
        let (feedforward, damping) = match usable {
            Some(c) if c.mode == command_mode::CARTESIAN_FORCE => (c.value[i], c.damping[i]),
            Some(c) => (0.0, c.damping[i]), // IDLE: no force, damping only
            None => (0.0, limits.stale_damping),
        };
        let b = damping.min(limits.max_damping);
        // A broken velocity reading must not turn damping into a force.
        let v = if xdot[i].is_finite() { xdot[i] } else { 0.0 };
        let target = limit_force(feedforward - b * v, limits.max_force);
        force[i] = limit_rate(prev[i], target, limits.max_rate * dt);
    }
    Output { force, status }
}
