//! A CPU wake-up latency request (Linux PM QoS, `/dev/cpu_dma_latency`). While a process
//! holds one, the kernel keeps every idle CPU in idle states that wake within the asked
//! time. Asking for 0 us makes an idle CPU poll instead of halting.
//!
//! Why a site asks for it: on a virtual machine, a halted vCPU costs tens of microseconds to
//! wake, once per hand-over between sleeping threads. A link packet crosses several of
//! them (daemon -> bridge -> zenoh -> socket -> zenoh -> bridge -> daemon). Real-time test
//! tools (`cyclictest`) hold the same request by default.
//!
//! The cost: an idle CPU spins, so the machine draws full power while the request is held.
//! Nothing asks for it by default. The request lasts while its file stays open, and the
//! kernel drops it when the process exits, crashes included.

use std::io::{Read, Write};

/// The PM QoS device of the CPU wake-up latency.
pub const DEVICE: &str = "/dev/cpu_dma_latency";

/// The largest request accepted (us): 1 s. Larger values ask for nothing useful.
pub const MAX_US: u32 = 1_000_000;

/// Checks a request's value (us): at most [`MAX_US`]. The error says the value and the
/// bound; callers prefix the key or flag.
pub fn check(us: u32) -> Result<(), String> {
    if us > MAX_US {
        Err(format!("{us} is above {MAX_US} (1 s)"))
    } else {
        Ok(())
    }
}

/// The parser of every `--cpu-latency-us` flag: 0..=[`MAX_US`].
pub fn flag_parser() -> clap::builder::RangedI64ValueParser<u32> {
    clap::value_parser!(u32).range(0..=i64::from(MAX_US))
}

/// Holds the request of a `--cpu-latency-us` flag, if given; the error names the flag.
pub fn hold_flag(us: Option<u32>) -> Result<Option<CpuLatencyRequest>, String> {
    us.map(CpuLatencyRequest::hold)
        .transpose()
        .map_err(|e| format!("--cpu-latency-us: {e}"))
}

/// A held request. Dropping it releases the request.
#[derive(Debug)]
pub struct CpuLatencyRequest {
    file: std::fs::File,
    us: u32,
}

impl CpuLatencyRequest {
    /// Asks that idle CPUs wake within `us` microseconds, until the request is dropped.
    /// Errors name the device and why (no such device; permission: root or write access
    /// to the device is needed), or the value above [`MAX_US`].
    pub fn hold(us: u32) -> Result<Self, String> {
        check(us).map_err(|e| format!("CPU latency request: {e}"))?;
        let mut file = std::fs::OpenOptions::new()
            .write(true)
            .open(DEVICE)
            .map_err(|e| format!("CPU latency request: {DEVICE}: {e}"))?;
        // The device takes a native-endian 32-bit value (us).
        file.write_all(&(us as i32).to_ne_bytes())
            .map_err(|e| format!("CPU latency request: writing {DEVICE}: {e}"))?;
        Ok(Self { file, us })
    }

    /// The latency asked for (us).
    pub fn us(&self) -> u32 {
        self.us
    }

    /// Keeps the request until this process exits (the kernel releases it then).
    pub fn keep_until_exit(self) {
        core::mem::forget(self.file);
    }
}

/// The wake-up latency the kernel keeps now, over every request of every process (us;
/// 2 000 000 000 when nobody asks). `None` when the device cannot be read.
pub fn in_force_us() -> Option<i64> {
    let mut b = [0u8; 4];
    std::fs::File::open(DEVICE)
        .and_then(|mut f| f.read_exact(&mut b))
        .ok()?;
    Some(i64::from(i32::from_ne_bytes(b)))
}

/// The cpuidle driver and governor, and the haltpoll guest's poll window if any, in words
/// (`haltpoll / haltpoll, guest_halt_poll_ns 0`): what an idle CPU does, for a report.
pub fn idle_policy() -> String {
    let read = |p: &str| {
        std::fs::read_to_string(p)
            .map(|s| s.trim().to_string())
            .unwrap_or_else(|_| "?".to_string())
    };
    let mut s = format!(
        "{} / {}",
        read("/sys/devices/system/cpu/cpuidle/current_driver"),
        read("/sys/devices/system/cpu/cpuidle/current_governor")
    );
    let poll = "/sys/module/haltpoll/parameters/guest_halt_poll_ns";
    if std::path::Path::new(poll).exists() {
        s.push_str(&format!(", guest_halt_poll_ns {}", read(poll)));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_value_above_the_limit_is_refused_and_named() {
        let e = CpuLatencyRequest::hold(MAX_US + 1).unwrap_err();
        assert!(e.contains("1000001 is above 1000000"), "{e}");
    }

    /// The request is in force while held and gone after the drop (as root; otherwise the
    /// refusal names the device). A request that outlived its drop fails.
    #[test]
    fn a_held_request_is_in_force_until_dropped() {
        const ASKED: u32 = 123;
        let before = in_force_us();
        match CpuLatencyRequest::hold(ASKED) {
            Ok(r) => {
                let before = before.unwrap();
                if before <= i64::from(ASKED) {
                    eprintln!("skipped: another process holds {before} us");
                    return;
                }
                assert_eq!(r.us(), ASKED);
                assert_eq!(in_force_us(), Some(i64::from(ASKED)));
                drop(r);
                assert_eq!(in_force_us(), Some(before));
            }
            Err(e) => {
                assert!(e.contains(DEVICE), "{e}");
                eprintln!("skipped (no access): {e}");
            }
        }
    }
}
