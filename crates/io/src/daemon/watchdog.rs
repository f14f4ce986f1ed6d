//! The watchdog of a site: device silent longer than `device_timeout` or peer silent
//! longer than `peer_timeout` drives the command to the safe state: the force is ramped
//! linearly from its last value to zero within `ramp`, and the safe damping is held. The
//! ramp is timed from the moment the timeout expired (last arrival + timeout), not from
//! the iteration that noticed it, so the force is zero no later than last arrival +
//! timeout + ramp even when the loop itself was delayed. When
//! both inputs are back (and the ramp has reached zero) the force is ramped up from zero
//! to the controller's output over `recover`, so it never jumps.

use telerehab_core::ConfigError;
use telerehab_core::error::check_positive;

use crate::wire::{controller_state, event_kind, watchdog_flags};

/// Watchdog parameters (s, N s/m).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WatchdogConfig {
    /// Device silence that trips the watchdog (s).
    pub device_timeout: f64,
    /// Peer silence that trips the watchdog (s).
    pub peer_timeout: f64,
    /// Ramp of the force to zero (s).
    pub ramp: f64,
    /// Ramp back up after recovery (s).
    pub recover: f64,
    /// Damping held by the device in the safe state (N*s/m).
    pub safe_damping: f64,
}

impl Default for WatchdogConfig {
    fn default() -> Self {
        Self {
            device_timeout: 0.005,
            peer_timeout: 0.05,
            ramp: 0.01,
            recover: 0.1,
            safe_damping: 2.0,
        }
    }
}

impl WatchdogConfig {
    /// Checks every field, naming the bad one (`watchdog.ramp`, ...).
    pub fn validate(&self) -> Result<(), String> {
        self.validate_at("")
    }

    /// [`Self::validate`] with the keys under `prefix` (`patient.` names
    /// `patient.watchdog.ramp`).
    pub fn validate_at(&self, prefix: &str) -> Result<(), String> {
        let key = |k: &str| format!("{prefix}watchdog.{k}");
        let named = |e: ConfigError| {
            e.to_string()
                .replace("`watchdog.", &format!("`{prefix}watchdog."))
        };
        check_positive("watchdog.device_timeout", self.device_timeout).map_err(named)?;
        check_positive("watchdog.peer_timeout", self.peer_timeout).map_err(named)?;
        check_positive("watchdog.ramp", self.ramp).map_err(named)?;
        check_positive("watchdog.recover", self.recover).map_err(named)?;
        // Any finite damping >= 0; the bound is not printed as f64::MAX's 309 digits.
        if !(self.safe_damping.is_finite() && self.safe_damping >= 0.0) {
            return Err(format!(
                "parameter `{}` = {} must be finite and >= 0 (N s/m)",
                key("safe_damping"),
                self.safe_damping
            ));
        }
        Ok(())
    }
}

/// A duration in seconds as whole nanoseconds (rounded, so `0.005` s is exactly 5 ms).
pub fn ns(seconds: f64) -> u64 {
    (seconds * 1e9).round() as u64
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Mode {
    Waiting,
    Running,
    Safe { since_ns: u64 },
    Recovering { since_ns: u64 },
}

/// What the watchdog decided for one iteration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WatchdogOutput {
    /// Scale applied to the force in [0, 1]. In the safe state it multiplies the force
    /// held at the trip; otherwise the controller's live output.
    pub scale: f64,
    /// True while the controller's live output is used (running, recovering).
    pub live: bool,
    /// The fraction of the controller's output that reaches the device, in [0, 1]: `scale`
    /// while live; in the safe state the fraction held at the trip times `scale` (so a trip
    /// during the ramp back up continues from where that ramp was, never from 1). This is the
    /// telemetry's `output_scale`.
    pub applied_scale: f64,
    /// Damping to command (N*s/m).
    pub damping: f64,
    /// Controller state ([`controller_state`]).
    pub state: u32,
    /// Watchdog bits ([`watchdog_flags`]).
    pub flags: u32,
    /// Event raised this iteration ([`event_kind`]), 0 for none.
    pub event: u32,
    /// True on the iteration the controller should be reset (entering recovery).
    pub reset_controller: bool,
}

/// The watchdog state machine.
#[derive(Debug, Clone, Copy)]
pub struct Watchdog {
    device_timeout_ns: u64,
    peer_timeout_ns: u64,
    ramp_ns: u64,
    recover_ns: u64,
    safe_damping: f64,
    mode: Mode,
    scale: f64,
    /// The applied fraction of the last iteration ([`WatchdogOutput::applied_scale`]).
    applied: f64,
    /// The applied fraction held at the last trip.
    held: f64,
    trips: u64,
}

impl Watchdog {
    /// A watchdog from validated parameters, waiting for its first inputs.
    pub fn new(cfg: &WatchdogConfig) -> Self {
        Self {
            device_timeout_ns: ns(cfg.device_timeout),
            peer_timeout_ns: ns(cfg.peer_timeout),
            ramp_ns: ns(cfg.ramp).max(1),
            recover_ns: ns(cfg.recover).max(1),
            safe_damping: cfg.safe_damping,
            mode: Mode::Waiting,
            scale: 0.0,
            applied: 0.0,
            held: 0.0,
            trips: 0,
        }
    }

    /// Trips so far.
    pub fn trips(&self) -> u64 {
        self.trips
    }

    /// One iteration at `now_ns`, with the arrival times of the last device state and peer
    /// packet (`None`: never; `device` is `None` also when the site has no device and
    /// `has_device` is false).
    pub fn update(
        &mut self,
        now_ns: u64,
        has_device: bool,
        last_device_ns: Option<u64>,
        last_peer_ns: Option<u64>,
    ) -> WatchdogOutput {
        self.update_with_fault(now_ns, has_device, last_device_ns, last_peer_ns, false)
    }

    /// [`Self::update`] with `device_fault`: the device reports a fault (its latched safe
    /// state, or an applied force above what this daemon could have caused), which trips the
    /// watchdog like a silence ([`watchdog_flags::DEVICE_FAULT`]) and keeps it safe while it
    /// lasts.
    pub fn update_with_fault(
        &mut self,
        now_ns: u64,
        has_device: bool,
        last_device_ns: Option<u64>,
        last_peer_ns: Option<u64>,
        device_fault: bool,
    ) -> WatchdogOutput {
        let silent = |last: Option<u64>, timeout: u64| match last {
            None => true,
            Some(t) => now_ns.saturating_sub(t) > timeout,
        };
        let mut flags = 0;
        if has_device && silent(last_device_ns, self.device_timeout_ns) {
            flags |= watchdog_flags::DEVICE_SILENT;
        }
        if silent(last_peer_ns, self.peer_timeout_ns) {
            flags |= watchdog_flags::PEER_SILENT;
        }
        if has_device && device_fault {
            flags |= watchdog_flags::DEVICE_FAULT;
        }
        let healthy = flags == 0;
        let mut event = 0;
        let mut reset_controller = false;
        match self.mode {
            Mode::Waiting => {
                if healthy {
                    self.mode = Mode::Recovering { since_ns: now_ns };
                    reset_controller = true;
                    event = event_kind::RECOVERING;
                }
            }
            Mode::Running | Mode::Recovering { .. } => {
                if !healthy {
                    // The caller holds the force it last commanded and ramps it down.
                    self.trip(self.expiry(now_ns, has_device, last_device_ns, last_peer_ns));
                    event = event_kind::TRIPPED;
                }
            }
            Mode::Safe { .. } => {}
        }
        // Compute the scale of this iteration.
        let (scale, live, damping, state) = match self.mode {
            Mode::Waiting => (0.0, false, self.safe_damping, controller_state::WAITING),
            Mode::Running => (1.0, true, 0.0, controller_state::RUNNING),
            Mode::Recovering { since_ns } => {
                let s = (now_ns.saturating_sub(since_ns) as f64 / self.recover_ns as f64).min(1.0);
                if s >= 1.0 {
                    self.mode = Mode::Running;
                    event = event_kind::RECOVERED;
                    (1.0, true, 0.0, controller_state::RUNNING)
                } else {
                    (
                        s,
                        true,
                        (1.0 - s) * self.safe_damping,
                        controller_state::RECOVERING,
                    )
                }
            }
            Mode::Safe { since_ns } => {
                let r = now_ns.saturating_sub(since_ns) as f64 / self.ramp_ns as f64;
                let s = (1.0 - r).max(0.0);
                if s == 0.0 && self.scale > 0.0 && event == 0 {
                    event = event_kind::SAFE_REACHED;
                }
                if s == 0.0 && healthy && event == 0 {
                    self.mode = Mode::Recovering { since_ns: now_ns };
                    reset_controller = true;
                    event = event_kind::RECOVERING;
                }
                (s, false, self.safe_damping, controller_state::SAFE)
            }
        };
        self.scale = scale;
        self.applied = if live { scale } else { self.held * scale };
        WatchdogOutput {
            scale,
            live,
            applied_scale: self.applied,
            damping,
            state,
            flags,
            event,
            reset_controller,
        }
    }

    /// When the first expired timeout expired (<= now).
    fn expiry(
        &self,
        now_ns: u64,
        has_device: bool,
        last_device_ns: Option<u64>,
        last_peer_ns: Option<u64>,
    ) -> u64 {
        let mut t = now_ns;
        if has_device && let Some(l) = last_device_ns {
            let e = l + self.device_timeout_ns;
            if e < now_ns {
                t = t.min(e);
            }
        }
        if let Some(l) = last_peer_ns {
            let e = l + self.peer_timeout_ns;
            if e < now_ns {
                t = t.min(e);
            }
        }
        t
    }

    fn trip(&mut self, now_ns: u64) {
        self.held = self.applied;
        self.mode = Mode::Safe { since_ns: now_ns };
        self.trips += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: u64 = 1_000_000;

    /// A trip while the ramp back up is at `s`: the applied fraction continues down from `s`
    /// (never jumps to the held value's factor 1), and stays continuous within one ramp
    /// step. Reporting `scale` instead (the named wrong telemetry) jumps from 0.5 to 1.
    #[test]
    fn a_trip_during_the_ramp_up_continues_the_applied_fraction_from_where_it_was() {
        let cfg = WatchdogConfig::default();
        let mut w = Watchdog::new(&cfg);
        let step = 1.0 / (cfg.ramp / 1e-3);
        let mut t = 0;
        w.update(t, true, Some(t), Some(t));
        // Half way up the recovery ramp.
        let half = ns(cfg.recover) / 2;
        let mut last = 0.0;
        while t < half {
            t += MS;
            last = w.update(t, true, Some(t), Some(t)).applied_scale;
        }
        assert!((last - 0.5).abs() < 0.02, "{last}");
        // The peer falls silent (the ramp up goes on until the timeout), then trips.
        let silent_from = t;
        let mut prev = last;
        let mut saw_trip = false;
        for _ in 0..200 {
            t += MS;
            let o = w.update(t, true, Some(t), Some(silent_from));
            saw_trip |= o.event == event_kind::TRIPPED;
            if saw_trip {
                assert!(!o.live);
                assert!(
                    o.applied_scale <= prev + 1e-12 && o.applied_scale >= prev - step - 1e-9,
                    "applied fraction {prev} -> {} at {t}: not a continuous ramp down",
                    o.applied_scale
                );
            }
            prev = o.applied_scale;
        }
        assert!(saw_trip);
        assert_eq!(prev, 0.0);
    }

    #[test]
    fn peer_silence_ramps_the_force_to_zero_within_the_ramp_and_recovers_smoothly() {
        let mut w = Watchdog::new(&WatchdogConfig::default());
        // Start: both present -> recovering, ramp up over 100 ms.
        let o = w.update(0, true, Some(0), Some(0));
        assert_eq!(o.state, controller_state::RECOVERING);
        assert_eq!(o.scale, 0.0);
        let mut t = 0;
        while t < 120 * MS {
            t += MS;
            w.update(t, true, Some(t), Some(t));
        }
        assert_eq!(
            w.update(t, true, Some(t), Some(t)).state,
            controller_state::RUNNING
        );
        // Peer goes silent at t; the watchdog trips after 50 ms.
        let last_peer = t;
        let mut tripped_at = None;
        let mut zero_at = None;
        let mut prev_scale = 1.0;
        for _ in 0..200 {
            t += MS;
            let o = w.update(t, true, Some(t), Some(last_peer));
            if o.event == event_kind::TRIPPED {
                tripped_at = Some(t);
            }
            if tripped_at.is_some() && o.scale == 0.0 && zero_at.is_none() {
                zero_at = Some(t);
            }
            assert!(o.scale <= prev_scale + 1e-12);
            prev_scale = o.scale;
        }
        let tripped_at = tripped_at.unwrap();
        assert!(tripped_at - last_peer <= 51 * MS);
        assert!(zero_at.unwrap() - last_peer <= 60 * MS);
        assert_eq!(w.trips(), 1);
        // Peer back: recovery from zero, monotone ramp up, no jump.
        let mut prev = 0.0;
        for _ in 0..150 {
            t += MS;
            let o = w.update(t, true, Some(t), Some(t));
            assert!(
                o.scale >= prev && o.scale - prev <= 0.011,
                "jump {prev} -> {}",
                o.scale
            );
            prev = o.scale;
        }
        assert_eq!(prev, 1.0);
    }

    #[test]
    fn a_late_detection_still_reaches_zero_by_timeout_plus_ramp() {
        let mut w = Watchdog::new(&WatchdogConfig::default());
        let mut t = 0;
        for _ in 0..200 {
            t += MS;
            w.update(t, true, Some(t), Some(t));
        }
        let last = t;
        // The loop stalls: the next iteration runs 58 ms after the last peer packet.
        let o = w.update(last + 58 * MS, true, Some(last + 58 * MS), Some(last));
        assert_eq!(o.event, event_kind::TRIPPED);
        assert!((o.scale - 0.2).abs() < 1e-9, "scale {}", o.scale);
        let o = w.update(last + 60 * MS, true, Some(last + 60 * MS), Some(last));
        assert_eq!(o.scale, 0.0);
    }

    #[test]
    fn device_silence_trips_after_its_own_timeout() {
        let mut w = Watchdog::new(&WatchdogConfig::default());
        let mut t = 0;
        for _ in 0..200 {
            t += MS;
            w.update(t, true, Some(t), Some(t));
        }
        let last = t;
        let mut o = w.update(t, true, Some(last), Some(t));
        while o.event != event_kind::TRIPPED {
            t += MS;
            o = w.update(t, true, Some(last), Some(t));
        }
        assert!(o.flags & watchdog_flags::DEVICE_SILENT != 0);
        assert!(t - last <= 6 * MS);
        assert_eq!(o.damping, 2.0);
    }
}
