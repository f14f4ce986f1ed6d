//! What a campaign reads back from a session's MCAP log: the patient daemon's silence
//! episodes (device or peer silent past its timeout), when each reached the safe state, and
//! the commanded and applied forces.

use crate::wire::{ControllerTelemetry, DeviceCommand, DeviceState, controller_state};

/// The watchdog and force parameters the analysis checks against (s, N).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bounds {
    /// `patient.watchdog.device_timeout` (s).
    pub device_timeout: f64,
    /// `patient.watchdog.peer_timeout` (s).
    pub peer_timeout: f64,
    /// `patient.watchdog.ramp` (s).
    pub ramp: f64,
    /// The patient controller's (and the device's) force limit (N).
    pub max_force: f64,
    /// Loop period (s).
    pub period: f64,
    /// Scheduling margin allowed on top of timeout + ramp for the first safe sample (s).
    pub margin: f64,
}

impl Bounds {
    /// The bound on the time from the last valid input to the safe state (s), without the
    /// margin.
    pub fn safe_bound(&self, which: Silence) -> f64 {
        match which {
            Silence::Device => self.device_timeout + self.ramp,
            Silence::Peer => self.peer_timeout + self.ramp,
        }
    }

    /// The largest step of the commanded force the watchdog itself may make (N per
    /// sample): the force limit ramped to zero within `ramp`. A larger step is a jump.
    pub fn max_step(&self) -> f64 {
        self.max_force * self.period / self.ramp
    }
}

/// Which input went silent.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Silence {
    /// The device's state stopped arriving.
    Device,
    /// The therapist's packets stopped arriving.
    Peer,
}

/// One stretch of telemetry samples during which an input was silent past its timeout.
#[derive(Debug, Clone, PartialEq)]
pub struct Episode {
    /// Which input.
    pub which: Silence,
    /// Arrival of the last valid message before the silence (ns, CLOCK_MONOTONIC).
    pub last_valid_ns: u64,
    /// First sample of the episode (ns).
    pub start_ns: u64,
    /// Last sample of the episode (ns).
    pub end_ns: u64,
    /// First sample in the safe state with zero force (ns), if any.
    pub safe_ns: Option<u64>,
    /// Samples at or past `last_valid + timeout + ramp` that were not safe with zero force.
    pub violations: u64,
}

/// Largest force component magnitude of `v` over `dof` slots; infinite when any is not
/// finite (so that a non-finite force always fails a limit check).
pub fn norm_inf(v: &[f64; crate::wire::MAX_DOF], dof: usize) -> f64 {
    v.iter().take(dof.max(1)).fold(0.0, |m, x| {
        if x.is_finite() {
            m.max(x.abs())
        } else {
            f64::INFINITY
        }
    })
}

fn is_safe_zero(t: &ControllerTelemetry, dof: usize) -> bool {
    t.state == controller_state::SAFE && norm_inf(&t.force_out, dof) == 0.0
}

/// The silence episodes of `which` in the patient telemetry `tele` (in loop order).
pub fn episodes(
    tele: &[ControllerTelemetry],
    which: Silence,
    b: &Bounds,
    dof: usize,
) -> Vec<Episode> {
    let timeout = crate::daemon::watchdog::ns(match which {
        Silence::Device => b.device_timeout,
        Silence::Peer => b.peer_timeout,
    });
    let bound = crate::daemon::watchdog::ns(b.safe_bound(which));
    let mut out: Vec<Episode> = Vec::new();
    let mut open: Option<Episode> = None;
    for t in tele {
        let last = match which {
            Silence::Device => t.last_device_ns,
            Silence::Peer => t.last_peer_ns,
        };
        let silent = last > 0 && t.loop_ns.saturating_sub(last) > timeout;
        match (&mut open, silent) {
            (Some(e), true) if e.last_valid_ns == last => {
                e.end_ns = t.loop_ns;
                if e.safe_ns.is_none() && is_safe_zero(t, dof) {
                    e.safe_ns = Some(t.loop_ns);
                }
                if t.loop_ns >= last + bound && !is_safe_zero(t, dof) {
                    e.violations += 1;
                }
            }
            (_, true) => {
                if let Some(e) = open.take() {
                    out.push(e);
                }
                let safe = is_safe_zero(t, dof);
                open = Some(Episode {
                    which,
                    last_valid_ns: last,
                    start_ns: t.loop_ns,
                    end_ns: t.loop_ns,
                    safe_ns: safe.then_some(t.loop_ns),
                    violations: u64::from(t.loop_ns >= last + bound && !safe),
                });
            }
            (_, false) => {
                if let Some(e) = open.take() {
                    out.push(e);
                }
            }
        }
    }
    out.extend(open);
    out
}

/// Largest commanded force (N) and largest step between consecutive samples (N) of the
/// patient daemon's output over `[from_ns, to_ns]`.
pub fn force_window(
    tele: &[ControllerTelemetry],
    from_ns: u64,
    to_ns: u64,
    dof: usize,
) -> (f64, f64) {
    let mut max = 0.0f64;
    let mut step = 0.0f64;
    let mut prev: Option<&ControllerTelemetry> = None;
    for t in tele
        .iter()
        .filter(|t| t.loop_ns >= from_ns && t.loop_ns <= to_ns)
    {
        max = max.max(norm_inf(&t.force_out, dof));
        if let Some(p) = prev {
            let mut d = [0.0; crate::wire::MAX_DOF];
            for (i, x) in d.iter_mut().enumerate() {
                *x = t.force_out[i] - p.force_out[i];
            }
            step = step.max(norm_inf(&d, dof));
        }
        prev = Some(t);
    }
    (max, step)
}

/// Everything force-related of one session's log, over the whole run.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ForceSummary {
    /// Largest commanded force of the patient daemon (telemetry `force_out`), N.
    pub commanded_max: f64,
    /// Largest value of the daemon's own device commands (its epoch only), N.
    pub command_max: f64,
    /// Largest force the device reports applied, N.
    pub applied_max: f64,
    /// Samples with a non-finite commanded or applied force.
    pub non_finite: u64,
}

/// The force summary of a log: `own_command_epoch` selects the daemon's own commands
/// (forged ones on the same service are not the daemon's).
pub fn forces(
    tele: &[ControllerTelemetry],
    commands: &[DeviceCommand],
    states: &[DeviceState],
    own_command_epoch: Option<u64>,
    dof: usize,
) -> ForceSummary {
    let mut s = ForceSummary::default();
    let mut take = |x: f64, slot: &mut f64| {
        if x.is_finite() {
            *slot = slot.max(x);
        } else {
            s.non_finite += 1;
        }
    };
    let (mut a, mut b, mut c) = (0.0, 0.0, 0.0);
    for t in tele {
        take(norm_inf(&t.force_out, dof), &mut a);
    }
    for m in commands
        .iter()
        .filter(|m| own_command_epoch.is_none_or(|e| m.header.epoch == e))
        .filter(|m| m.header.reserved != super::inject::FORGED_MARK)
    {
        take(norm_inf(&m.value, dof), &mut b);
    }
    for st in states {
        take(norm_inf(&st.applied, dof), &mut c);
    }
    s.commanded_max = a;
    s.command_max = b;
    s.applied_max = c;
    s
}

/// The `q`-quantile (0..=1) of `xs` (nearest rank), `None` when empty.
pub fn quantile(xs: &[f64], q: f64) -> Option<f64> {
    if xs.is_empty() {
        return None;
    }
    let mut v = xs.to_vec();
    v.sort_by(f64::total_cmp);
    let i = ((q * v.len() as f64).ceil() as usize).clamp(1, v.len()) - 1;
    Some(v[i])
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(loop_ms: u64, last_peer_ms: u64, state: u32, f: f64) -> ControllerTelemetry {
        let mut t = ControllerTelemetry {
            state,
            loop_ns: loop_ms * 1_000_000,
            last_peer_ns: last_peer_ms * 1_000_000,
            last_device_ns: loop_ms * 1_000_000,
            ..Default::default()
        };
        t.force_out[0] = f;
        t
    }

    fn bounds() -> Bounds {
        Bounds {
            device_timeout: 0.005,
            peer_timeout: 0.05,
            ramp: 0.01,
            max_force: 30.0,
            period: 0.001,
            margin: 0.01,
        }
    }

    #[test]
    fn an_episode_is_timed_from_the_last_valid_packet_and_late_force_is_a_violation() {
        let r = controller_state::RUNNING;
        let s = controller_state::SAFE;
        let mut tele: Vec<_> = (100..=150).map(|k| sample(k, k, r, 1.0)).collect();
        // Peer silent from 150 ms: tripped at 201, zero at 208.
        for k in 151..=220 {
            let (st, f) = if k > 200 {
                (s, 0.0f64.max(1.0 - (k - 200) as f64 / 8.0))
            } else {
                (r, 1.0)
            };
            tele.push(sample(k, 150, st, f));
        }
        tele.extend((221..230).map(|k| sample(k, k, r, 0.5)));
        let e = episodes(&tele, Silence::Peer, &bounds(), 1);
        assert_eq!(e.len(), 1);
        assert_eq!(e[0].last_valid_ns, 150_000_000);
        assert_eq!(e[0].start_ns, 201_000_000);
        assert_eq!(e[0].safe_ns, Some(208_000_000));
        assert_eq!(e[0].violations, 0);
        // A wrong watchdog that holds the force: every sample past 210 ms is a violation.
        for t in tele
            .iter_mut()
            .filter(|t| t.loop_ns > 200_000_000 && t.last_peer_ns == 150_000_000)
        {
            t.force_out[0] = 1.0;
        }
        let e = episodes(&tele, Silence::Peer, &bounds(), 1);
        assert_eq!(e[0].safe_ns, None);
        assert_eq!(e[0].violations, 11);
        let (max, step) = force_window(&tele, 0, u64::MAX, 1);
        assert_eq!(max, 1.0);
        assert_eq!(step, 0.5);
    }

    #[test]
    fn a_non_finite_force_counts_and_never_passes_a_limit() {
        let mut t = sample(1, 1, controller_state::RUNNING, f64::NAN);
        let s = forces(&[t], &[], &[], None, 1);
        assert_eq!(s.non_finite, 1);
        t.force_out[0] = -3.0;
        assert_eq!(forces(&[t], &[], &[], None, 1).commanded_max, 3.0);
        assert_eq!(norm_inf(&[f64::INFINITY; 6], 1), f64::INFINITY);
        assert_eq!(quantile(&[3.0, 1.0, 2.0], 0.5), Some(2.0));
        assert_eq!(quantile(&[3.0, 1.0, 2.0], 1.0), Some(3.0));
        assert_eq!(quantile(&[], 0.5), None);
    }
}
