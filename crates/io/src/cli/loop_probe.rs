//! `telerehab loop-probe`: the machine's own timing floor. A loop that does nothing but
//! sleep to absolute deadlines (`clock_nanosleep(TIMER_ABSTIME)`, the daemon's
//! [`Schedule`](clock::Schedule) and [`LoopTiming`], 1 ns timer slack), so a session's jitter can be read
//! against what the scheduler alone gives on the same machine at the same time.

use serde::Serialize;

use telerehab_core::error::Readable;

use crate::cli::CliError;
use crate::cli::output::number;
use crate::daemon::timing::{LoopTiming, TimingSummary};
use crate::transport::{clock, shutdown};

/// Result of a probe run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ProbeReport {
    /// Loop rate (Hz).
    pub rate_hz: f64,
    /// Duration asked for (s).
    pub duration_s: f64,
    /// Wake-up lateness (us), iterations and overruns (late > half a period).
    pub jitter_us: TimingSummary,
    /// Deadlines of the window skipped after stalls longer than a period.
    pub skipped_deadlines: u64,
    /// (overruns + skipped) / (iterations + skipped).
    pub overrun_fraction: f64,
}

/// Runs the empty periodic loop at `rate_hz` for `duration_s` seconds (or until
/// SIGINT/SIGTERM).
pub fn probe(rate_hz: f64, duration_s: f64) -> Result<ProbeReport, CliError> {
    if !(rate_hz.is_finite() && (1.0..=100_000.0).contains(&rate_hz)) {
        return Err(CliError::usage(format!(
            "--rate: {} Hz is outside [1, 100000]",
            Readable(rate_hz)
        )));
    }
    if !(duration_s.is_finite() && duration_s > 0.0 && duration_s <= 86_400.0) {
        return Err(CliError::usage(format!(
            "--duration: {} s is outside (0, 86400]",
            Readable(duration_s)
        )));
    }
    shutdown::install();
    clock::tighten_timer_slack();
    let period_ns = (1e9 / rate_hz) as u64;
    let start = clock::monotonic_ns();
    let end = start + (duration_s * 1e9) as u64;
    let mut schedule = clock::Schedule::new(start, period_ns);
    let mut timing = LoopTiming::new(period_ns);
    while !shutdown::requested() {
        let deadline = schedule.next_deadline();
        if deadline > end || !clock::sleep_until(deadline, shutdown::requested) {
            break;
        }
        let now = clock::monotonic_ns();
        timing.record(now.saturating_sub(deadline));
        schedule.advance(now);
    }
    let s = timing.summary();
    // Deadlines of the window passed so far (ran or skipped); a stall at the end does not
    // count deadlines beyond the window.
    let passed = (schedule.next_deadline().saturating_sub(1).min(end) - start) / period_ns;
    let skipped = passed.saturating_sub(s.iterations);
    let total = (s.iterations + skipped).max(1) as f64;
    Ok(ProbeReport {
        rate_hz,
        duration_s,
        jitter_us: s,
        skipped_deadlines: skipped,
        overrun_fraction: (s.overruns + skipped) as f64 / total,
    })
}

/// The text (or one JSON object) `telerehab loop-probe` prints.
pub fn render(r: &ProbeReport, json: bool) -> String {
    if json {
        return serde_json::to_string(r).unwrap_or_default();
    }
    let j = &r.jitter_us;
    format!(
        "empty loop at {} Hz for {} s: wake-up lateness p50 {} us, p99 {} us, max {} us; \
         overruns (late > half a period) {} of {} iterations, {} deadlines skipped ({} %)",
        number(r.rate_hz),
        number(r.duration_s),
        number(j.p50),
        number(j.p99),
        number(j.max),
        j.overruns,
        j.iterations,
        r.skipped_deadlines,
        number(100.0 * r.overrun_fraction)
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_short_probe_counts_every_deadline() {
        let r = probe(1000.0, 0.2).unwrap();
        // Every deadline of the 0.2 s is either an iteration or a skipped one.
        let n = r.jitter_us.iterations + r.skipped_deadlines;
        assert_eq!(n, 200, "deadlines in 0.2 s at 1 kHz");
        assert!(r.overrun_fraction >= 0.0 && r.overrun_fraction <= 1.0);
        assert!(render(&r, true).contains("\"p99\""));
    }

    #[test]
    fn bad_parameters_name_the_flag() {
        assert!(probe(0.0, 1.0).unwrap_err().message.contains("--rate"));
        assert!(
            probe(1000.0, f64::NAN)
                .unwrap_err()
                .message
                .contains("--duration")
        );
    }
}
