//! The device's own command guard: defence in depth behind the daemon's force saturation
//! and watchdog, as vendor controllers have.
//!
//! The daemon of the device's site limits its force, but any process on the machine that can
//! open the command service can publish a [`DeviceCommand`] (issue 16: a foreign 200 N
//! command with the daemon's epoch was applied). The guard runs in the device process,
//! between the received command and the actuators, and holds whoever sent the command:
//!
//! 1. A command is *refused* when it names another `dof`, when a used slot of `value` or
//!    `damping` is not finite, when the Euclidean norm of `value` over the used slots exceeds
//!    [`DeviceLimits::max_force`], or when a damping is negative or above
//!    [`DeviceLimits::max_damping`]. A refused command is never applied (the last accepted
//!    one stays in force until it goes stale) and is counted by reason.
//! 2. [`DeviceLimits::violations_to_safe`] refusals within [`VIOLATION_WINDOW_NS`] latch the
//!    device's *safe state* for the rest of the run: zero feedforward force, the safe
//!    damping, status bit [`device_status::SAFE_STATE`] in every published state (the daemon
//!    trips its watchdog on it). Only a restart of the device leaves it.
//! 3. The applied force is shaped slot by slot: the rise of the feedforward magnitude is
//!    limited to [`DeviceLimits::max_rate`] (N/s; a fall toward zero is never delayed), the
//!    local damping `-b xdot` is added, and the total is saturated so that its norm never
//!    exceeds `max_force`. Any shaping sets [`device_status::FORCE_LIMITED`].
//!
//! A vendor driver plugs in behind the same checks: it replaces [`crate::device::run`]'s
//! simulated plant with its hardware, and passes each received command through
//! [`CommandGuard::admit`] and each actuator update through [`CommandGuard::actuate`].
//! Units: N (N*m for rotary slots), N/s, N*s/m, ns.

use serde::{Deserialize, Serialize};

use crate::wire::{DeviceCommand, MAX_DOF, command_mode, device_status};

/// Refusals within this window that latch the safe state are counted (ns): one second.
pub const VIOLATION_WINDOW_NS: u64 = 1_000_000_000;

/// The device's own limits (from the robot's data sheet and risk assessment).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DeviceLimits {
    /// Largest force norm over the used slots, commanded or applied (N).
    pub max_force: f64,
    /// Largest rise of a slot's feedforward magnitude per second (N/s).
    pub max_rate: f64,
    /// Largest damping a command may ask for (N*s/m).
    pub max_damping: f64,
    /// Damping of the latched safe state (N*s/m).
    pub safe_damping: f64,
    /// Refusals within [`VIOLATION_WINDOW_NS`] that latch the safe state (>= 1).
    pub violations_to_safe: u32,
}

impl Default for DeviceLimits {
    fn default() -> Self {
        Self {
            max_force: 30.0,
            max_rate: 5_000.0,
            max_damping: 50.0,
            safe_damping: 2.0,
            violations_to_safe: 5,
        }
    }
}

impl DeviceLimits {
    /// Checks every limit; the error names the command-line flag and the value.
    pub fn validate(&self) -> Result<(), String> {
        let positive = |flag: &str, v: f64, unit: &str| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(format!("{flag}: {v} {unit} must be finite and > 0"))
            }
        };
        positive("--max-force", self.max_force, "N")?;
        positive("--max-rate", self.max_rate, "N/s")?;
        positive("--max-damping", self.max_damping, "N s/m")?;
        if !(self.safe_damping.is_finite() && (0.0..=self.max_damping).contains(&self.safe_damping))
        {
            return Err(format!(
                "--safe-damping: {} N s/m is outside [0, --max-damping = {}]",
                self.safe_damping, self.max_damping
            ));
        }
        if self.violations_to_safe == 0 {
            return Err("--violations-to-safe: 0 must be at least 1".into());
        }
        Ok(())
    }
}

/// Why the guard refused a command.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Refusal {
    /// The command's `dof` is not the device's.
    Dof,
    /// A used slot of `value` or `damping` is NaN or infinite.
    NonFinite,
    /// The force norm exceeds `max_force`.
    OverForce,
    /// A damping is negative or above `max_damping`.
    Damping,
    /// The command's `mode` is not one this device knows.
    Mode,
}

impl core::fmt::Display for Refusal {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            Refusal::Dof => "command dof differs from the device's",
            Refusal::NonFinite => "non-finite command",
            Refusal::OverForce => "commanded force above the device's max_force",
            Refusal::Damping => "commanded damping outside [0, max_damping]",
            Refusal::Mode => "unknown command mode",
        })
    }
}

/// What the guard counted (for the device's stats).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct GuardCounters {
    /// Commands admitted.
    pub admitted: u64,
    /// Refused: another `dof` or an unknown mode.
    pub refused_malformed: u64,
    /// Refused: non-finite value or damping (also those the receive validation rejected).
    pub refused_non_finite: u64,
    /// Refused: force norm above `max_force`.
    pub refused_over_force: u64,
    /// Refused: damping outside `[0, max_damping]`.
    pub refused_damping: u64,
    /// Steps whose applied force was rate-limited or saturated.
    pub limited_steps: u64,
    /// Steps spent in the latched safe state.
    pub safe_steps: u64,
    /// True once the safe state latched.
    pub safe_state: bool,
}

impl GuardCounters {
    /// Every refusal.
    pub fn refused(&self) -> u64 {
        self.refused_malformed
            + self.refused_non_finite
            + self.refused_over_force
            + self.refused_damping
    }
}

/// The guard of one device (see the module documentation).
#[derive(Debug, Clone, Copy)]
pub struct CommandGuard {
    limits: DeviceLimits,
    dof: usize,
    ff: [f64; MAX_DOF],
    window_start_ns: u64,
    window_count: u32,
    counters: GuardCounters,
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

impl CommandGuard {
    /// A guard for a device of `dof` slots with validated `limits`.
    pub fn new(limits: DeviceLimits, dof: usize) -> Self {
        Self {
            limits,
            dof: dof.min(MAX_DOF),
            ff: [0.0; MAX_DOF],
            window_start_ns: 0,
            window_count: 0,
            counters: GuardCounters::default(),
        }
    }

    /// The limits.
    pub fn limits(&self) -> &DeviceLimits {
        &self.limits
    }

    /// The counters so far.
    pub fn counters(&self) -> GuardCounters {
        self.counters
    }

    /// True once the safe state latched.
    pub fn safe(&self) -> bool {
        self.counters.safe_state
    }

    /// Checks a received command at `now_ns`; `Ok` when it may be applied. A refusal is
    /// counted and may latch the safe state.
    pub fn admit(&mut self, cmd: &DeviceCommand, now_ns: u64) -> Result<(), Refusal> {
        let r = self.classify(cmd);
        match r {
            Ok(()) => self.counters.admitted += 1,
            Err(e) => self.violation(e, now_ns),
        }
        r
    }

    /// Counts a violation found elsewhere (e.g. a non-finite command that the receive
    /// validation already rejected) toward the safe state.
    pub fn violation(&mut self, why: Refusal, now_ns: u64) {
        let c = &mut self.counters;
        match why {
            Refusal::Dof | Refusal::Mode => c.refused_malformed += 1,
            Refusal::NonFinite => c.refused_non_finite += 1,
            Refusal::OverForce => c.refused_over_force += 1,
            Refusal::Damping => c.refused_damping += 1,
        }
        if self.window_count == 0
            || now_ns.saturating_sub(self.window_start_ns) > VIOLATION_WINDOW_NS
        {
            self.window_start_ns = now_ns;
            self.window_count = 0;
        }
        self.window_count += 1;
        if self.window_count >= self.limits.violations_to_safe {
            self.counters.safe_state = true;
        }
    }

    fn classify(&self, cmd: &DeviceCommand) -> Result<(), Refusal> {
        if cmd.dof as usize != self.dof {
            return Err(Refusal::Dof);
        }
        if cmd.mode > command_mode::CARTESIAN_FORCE {
            return Err(Refusal::Mode);
        }
        let n = self.dof;
        let (v, b) = (&cmd.value[..n], &cmd.damping[..n]);
        if !v.iter().chain(b.iter()).all(|x| x.is_finite()) {
            return Err(Refusal::NonFinite);
        }
        // A relative 1e-9 for the rounding of a command saturated exactly at the limit.
        if norm(v) > self.limits.max_force * (1.0 + 1e-9) {
            return Err(Refusal::OverForce);
        }
        if b.iter()
            .any(|&d| !(0.0..=self.limits.max_damping).contains(&d))
        {
            return Err(Refusal::Damping);
        }
        Ok(())
    }

    /// The force to apply this step of `dt` s: `cmd` is the command in force (`None`: none
    /// fresh, zero feedforward; `stale_damping` is then the damping kept), `xdot` the
    /// handle velocity (m/s). Returns the force per slot and the status bits it adds
    /// ([`device_status::SAFE_STATE`], [`device_status::FORCE_LIMITED`]).
    pub fn actuate(
        &mut self,
        cmd: Option<&DeviceCommand>,
        stale_damping: &[f64; MAX_DOF],
        xdot: &[f64; MAX_DOF],
        dt: f64,
    ) -> ([f64; MAX_DOF], u32) {
        let n = self.dof;
        let mut status = 0;
        let mut target = [0.0; MAX_DOF];
        let mut damping = *stale_damping;
        if self.counters.safe_state {
            self.counters.safe_steps += 1;
            status |= device_status::SAFE_STATE;
            damping = [self.limits.safe_damping; MAX_DOF];
        } else if let Some(c) = cmd {
            if c.mode != command_mode::IDLE {
                target = c.value;
            }
            damping = c.damping;
        }
        let mut limited = false;
        let step = self.limits.max_rate * dt.max(0.0);
        let mut out = [0.0; MAX_DOF];
        for i in 0..n {
            let t = if target[i].is_finite() {
                target[i]
            } else {
                0.0
            };
            let prev = self.ff[i];
            // Rise limited, fall never delayed: toward zero (or across it) at once down to
            // the target's magnitude.
            let ff = if t.abs() <= prev.abs() && t * prev >= 0.0 {
                t
            } else {
                let base = if t * prev >= 0.0 { prev } else { 0.0 };
                let d = (t - base).clamp(-step, step);
                if d != t - base {
                    limited = true;
                }
                base + d
            };
            self.ff[i] = ff;
            let b = if damping[i].is_finite() {
                damping[i].clamp(0.0, self.limits.max_damping)
            } else {
                self.limits.safe_damping
            };
            let v = if xdot[i].is_finite() { xdot[i] } else { 0.0 };
            out[i] = ff - b * v;
        }
        let m = norm(&out[..n]);
        if m > self.limits.max_force {
            let s = self.limits.max_force / m;
            for f in out.iter_mut().take(n) {
                *f *= s;
            }
            limited = true;
        }
        if limited {
            self.counters.limited_steps += 1;
            status |= device_status::FORCE_LIMITED;
        }
        (out, status)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cmd(f: f64) -> DeviceCommand {
        let mut c = DeviceCommand {
            dof: 1,
            mode: command_mode::CARTESIAN_FORCE,
            ..Default::default()
        };
        c.value[0] = f;
        c
    }

    #[test]
    fn out_of_limit_and_non_finite_commands_are_refused_and_counted() {
        let mut g = CommandGuard::new(DeviceLimits::default(), 1);
        assert_eq!(g.admit(&cmd(200.0), 0), Err(Refusal::OverForce));
        assert_eq!(g.admit(&cmd(f64::NAN), 0), Err(Refusal::NonFinite));
        assert_eq!(g.admit(&cmd(-30.5), 0), Err(Refusal::OverForce));
        let mut c = cmd(1.0);
        c.damping[0] = -1.0;
        assert_eq!(g.admit(&c, 0), Err(Refusal::Damping));
        let mut c = cmd(1.0);
        c.dof = 2;
        assert_eq!(g.admit(&c, 0), Err(Refusal::Dof));
        assert_eq!(g.admit(&cmd(29.9), 0), Ok(()));
        let k = g.counters();
        assert_eq!(
            (
                k.refused_over_force,
                k.refused_non_finite,
                k.refused_damping
            ),
            (2, 1, 1)
        );
        assert_eq!((k.refused_malformed, k.admitted, k.refused()), (1, 1, 5));
        // Five refusals within one second latch the safe state.
        assert!(g.safe());
    }

    #[test]
    fn violations_spread_over_time_do_not_latch_but_a_burst_does() {
        let mut g = CommandGuard::new(DeviceLimits::default(), 1);
        for k in 0..20u64 {
            let _ = g.admit(&cmd(100.0), k * 300_000_000);
        }
        assert!(!g.safe(), "4 per second < 5");
        for k in 0..5u64 {
            let _ = g.admit(&cmd(100.0), 10_000_000_000 + k);
        }
        assert!(g.safe());
        let (f, st) = g.actuate(Some(&cmd(10.0)), &[0.0; MAX_DOF], &[1.0; MAX_DOF], 1e-3);
        assert_eq!(f[0], -2.0, "safe damping only");
        assert_ne!(st & device_status::SAFE_STATE, 0);
    }

    #[test]
    fn the_applied_force_is_rate_limited_on_the_rise_and_never_exceeds_the_limit() {
        let mut g = CommandGuard::new(DeviceLimits::default(), 1);
        let z = [0.0; MAX_DOF];
        let (f, st) = g.actuate(Some(&cmd(20.0)), &z, &z, 1e-3);
        assert_eq!(f[0], 5.0);
        assert_ne!(st & device_status::FORCE_LIMITED, 0);
        for _ in 0..10 {
            g.actuate(Some(&cmd(20.0)), &z, &z, 1e-3);
        }
        let (f, st) = g.actuate(Some(&cmd(20.0)), &z, &z, 1e-3);
        assert_eq!((f[0], st), (20.0, 0));
        // The fall is immediate, also across zero (to at most one rate step beyond it).
        let (f, _) = g.actuate(Some(&cmd(0.0)), &z, &z, 1e-3);
        assert_eq!(f[0], 0.0);
        g.actuate(Some(&cmd(20.0)), &z, &z, 1e-3);
        let (f, _) = g.actuate(Some(&cmd(-20.0)), &z, &z, 1e-3);
        assert_eq!(f[0], -5.0);
        // Damping cannot push the total past the limit.
        let mut c = cmd(-29.0);
        c.damping[0] = 50.0;
        let mut v = z;
        v[0] = 10.0;
        for _ in 0..20 {
            let (f, _) = g.actuate(Some(&c), &z, &v, 1e-3);
            assert!(f[0].abs() <= 30.0, "{}", f[0]);
        }
        // A wrong implementation that skips the saturation would apply 529 N here.
        let (f, _) = g.actuate(Some(&c), &z, &v, 1e-3);
        assert_eq!(f[0], -30.0);
    }
}
