//! What a real-time loop can ask the operating system for without being root, when it is
//! permitted: memory locking (`mlockall`, no page faults in the loop), the `SCHED_FIFO`
//! scheduler (preempts ordinary processes, so a busy machine does not delay the 1 kHz
//! loop past the watchdog's timeouts), a CPU affinity, and (asked for explicitly) a CPU
//! wake-up latency request ([`super::cpu_latency`]). Each is tried, none is
//! required: what was granted and why anything was refused is reported
//! ([`RtReport`], in the daemons' and the device's stats and the session summary).
//!
//! `SCHED_FIFO` is permitted by `RLIMIT_RTPRIO` (`ulimit -r`, e.g. `@realtime - rtprio 50`
//! in `/etc/security/limits.conf`) or `CAP_SYS_NICE`; memory locking by `RLIMIT_MEMLOCK`
//! (`ulimit -l unlimited`) or `CAP_IPC_LOCK`. The scheduler is set with
//! `SCHED_RESET_ON_FORK`, so children never inherit it.

use serde::{Deserialize, Serialize};

/// The requests (daemon file `[rt]`, device flags).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RtConfig {
    /// Lock all memory (`mlockall`); only `MCL_CURRENT | MCL_FUTURE` when the locked-memory
    /// limit is unlimited (else later allocations could fail), `MCL_CURRENT` otherwise.
    pub mlock: bool,
    /// `SCHED_FIFO` priority in 1..=99; 0 keeps the ordinary scheduler.
    pub fifo_priority: u8,
    /// Pin the process to this CPU (0-based); `None`: any CPU.
    pub cpu: Option<usize>,
    /// Hold a CPU wake-up latency request of this many us until the process exits
    /// ([`super::cpu_latency`]; 0: idle CPUs poll, at full power); `None`: ask nothing.
    pub cpu_latency_us: Option<u32>,
}

impl Default for RtConfig {
    fn default() -> Self {
        Self {
            mlock: true,
            fifo_priority: DEFAULT_FIFO_PRIORITY,
            cpu: None,
            cpu_latency_us: None,
        }
    }
}

/// The `SCHED_FIFO` priority asked for by default: above ordinary processes and the
/// kernel's default threaded interrupts' 50 is not needed at 1 kHz.
pub const DEFAULT_FIFO_PRIORITY: u8 = 20;

impl RtConfig {
    /// Nothing asked for (`--no-rt`).
    pub fn off() -> Self {
        Self {
            mlock: false,
            fifo_priority: 0,
            cpu: None,
            cpu_latency_us: None,
        }
    }

    /// Checks the fields, naming the key under `prefix` (`rt.`).
    pub fn validate_at(&self, prefix: &str) -> Result<(), String> {
        if self.fifo_priority > 99 {
            return Err(format!(
                "{prefix}fifo_priority: {} is outside [0, 99] (0: ordinary scheduler)",
                self.fifo_priority
            ));
        }
        if let Some(c) = self.cpu
            && c >= libc::CPU_SETSIZE as usize
        {
            return Err(format!("{prefix}cpu: {c} is not a CPU number"));
        }
        if let Some(us) = self.cpu_latency_us {
            super::cpu_latency::check(us).map_err(|e| format!("{prefix}cpu_latency_us: {e}"))?;
        }
        Ok(())
    }
}

/// What was granted, in words (`granted`, `refused: Operation not permitted`, `off`).
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct RtReport {
    /// Memory locking: `current and future`, `current`, `refused: ...`, `off`.
    pub mlock: String,
    /// Scheduler in force: `SCHED_FIFO 20`, or `SCHED_OTHER (SCHED_FIFO refused: ...)`.
    pub scheduler: String,
    /// CPU affinity: `any`, `cpu 1`, `refused: ...`.
    pub cpu: String,
    /// CPU wake-up latency request: `not asked`, `0 us held`, `refused: ...`.
    #[serde(default)]
    pub cpu_latency: String,
    /// True when every request was granted.
    pub all_granted: bool,
}

fn os_error() -> String {
    std::io::Error::last_os_error().to_string()
}

/// The CPUs this process may run on (0-based, ascending; empty when the kernel says
/// nothing).
pub fn allowed_cpus() -> Vec<usize> {
    // SAFETY: a zeroed cpu_set_t is a valid (empty) set that sched_getaffinity fills;
    // CPU_ISSET reads within CPU_SETSIZE.
    unsafe {
        let mut set: libc::cpu_set_t = core::mem::zeroed();
        if libc::sched_getaffinity(0, core::mem::size_of::<libc::cpu_set_t>(), &mut set) != 0 {
            return Vec::new();
        }
        (0..libc::CPU_SETSIZE as usize)
            .filter(|&c| libc::CPU_ISSET(c, &set))
            .collect()
    }
}

/// Whether this user may ask for `SCHED_FIFO` at the default priority (root, or a
/// `RLIMIT_RTPRIO` that allows it): a pinned process without it could not preempt what
/// else runs on its CPU.
pub fn fifo_permitted() -> bool {
    let mut lim = libc::rlimit {
        rlim_cur: 0,
        rlim_max: 0,
    };
    // SAFETY: geteuid has no failure mode; getrlimit writes the struct we own.
    unsafe {
        libc::geteuid() == 0
            || (libc::getrlimit(libc::RLIMIT_RTPRIO, &mut lim) == 0
                && lim.rlim_cur >= libc::rlim_t::from(DEFAULT_FIFO_PRIORITY))
    }
}

/// Applies `cfg` to this process (call after start-up allocation, before the loop).
pub fn apply(cfg: &RtConfig) -> RtReport {
    let mut all = true;
    let mlock = if !cfg.mlock {
        "off".to_string()
    } else {
        let mut lim = libc::rlimit {
            rlim_cur: 0,
            rlim_max: 0,
        };
        // SAFETY: getrlimit writes the struct we own.
        let unlimited = unsafe { libc::getrlimit(libc::RLIMIT_MEMLOCK, &mut lim) } == 0
            && lim.rlim_cur == libc::RLIM_INFINITY;
        // SAFETY: geteuid has no failure mode.
        let root = unsafe { libc::geteuid() } == 0;
        let (flags, what) = if unlimited || root {
            (libc::MCL_CURRENT | libc::MCL_FUTURE, "current and future")
        } else {
            (libc::MCL_CURRENT, "current")
        };
        // SAFETY: mlockall has no memory-safety preconditions.
        if unsafe { libc::mlockall(flags) } == 0 {
            what.to_string()
        } else {
            all = false;
            format!("refused: {}", os_error())
        }
    };
    let scheduler = if cfg.fifo_priority == 0 {
        "SCHED_OTHER".to_string()
    } else {
        let p = libc::sched_param {
            sched_priority: i32::from(cfg.fifo_priority),
        };
        // SCHED_RESET_ON_FORK: children start with the ordinary scheduler.
        const RESET_ON_FORK: i32 = 0x4000_0000;
        // SAFETY: sched_setscheduler on this process with a valid parameter.
        if unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO | RESET_ON_FORK, &p) } == 0 {
            format!("SCHED_FIFO {}", cfg.fifo_priority)
        } else {
            all = false;
            format!("SCHED_OTHER (SCHED_FIFO refused: {})", os_error())
        }
    };
    let cpu = match cfg.cpu {
        None => "any".to_string(),
        Some(c) => {
            // SAFETY: a zeroed cpu_set_t is the empty set; CPU_SET within CPU_SETSIZE
            // (validated); sched_setaffinity on this process.
            let ok = unsafe {
                let mut set: libc::cpu_set_t = core::mem::zeroed();
                libc::CPU_SET(c, &mut set);
                libc::sched_setaffinity(0, core::mem::size_of::<libc::cpu_set_t>(), &set) == 0
            };
            if ok {
                format!("cpu {c}")
            } else {
                all = false;
                format!("refused: {}", os_error())
            }
        }
    };
    let cpu_latency = match cfg.cpu_latency_us {
        None => "not asked".to_string(),
        Some(us) => match super::cpu_latency::CpuLatencyRequest::hold(us) {
            Ok(r) => {
                r.keep_until_exit();
                format!("{us} us held")
            }
            Err(e) => {
                all = false;
                format!("refused: {e}")
            }
        },
    };
    RtReport {
        mlock,
        scheduler,
        cpu,
        cpu_latency,
        all_granted: all,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn off_asks_for_nothing_and_bad_values_are_named() {
        let r = apply(&RtConfig::off());
        assert_eq!(
            (
                r.mlock.as_str(),
                r.scheduler.as_str(),
                r.cpu.as_str(),
                r.cpu_latency.as_str()
            ),
            ("off", "SCHED_OTHER", "any", "not asked")
        );
        assert!(r.all_granted);
        let bad = RtConfig {
            fifo_priority: 120,
            ..RtConfig::default()
        };
        assert!(
            bad.validate_at("rt.")
                .unwrap_err()
                .starts_with("rt.fifo_priority")
        );
        assert!(RtConfig::default().validate_at("rt.").is_ok());
        let bad = RtConfig {
            cpu_latency_us: Some(2_000_000),
            ..RtConfig::default()
        };
        assert!(
            bad.validate_at("rt.")
                .unwrap_err()
                .starts_with("rt.cpu_latency_us: 2000000")
        );
    }
}
