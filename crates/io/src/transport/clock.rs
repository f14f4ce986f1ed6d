//! Monotonic time and absolute-deadline sleeping (`clock_nanosleep(TIMER_ABSTIME)`): no
//! process busy-waits; each sleeps to its next deadline.

/// `CLOCK_MONOTONIC` now, in ns. Shared by all processes of the machine.
pub fn monotonic_ns() -> u64 {
    clock_ns(libc::CLOCK_MONOTONIC)
}

/// `CLOCK_REALTIME` now, in ns since the Unix epoch.
pub fn realtime_ns() -> u64 {
    clock_ns(libc::CLOCK_REALTIME)
}

fn clock_ns(clock: libc::clockid_t) -> u64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: valid pointer to a timespec; the clocks used always exist on Linux.
    unsafe {
        libc::clock_gettime(clock, &mut ts);
    }
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

/// Sets this thread's timer slack to 1 ns (the default 50 us would make every absolute-
/// deadline wake-up up to 50 us late). Not a real-time priority: the scheduling class and
/// nice value are unchanged.
pub fn tighten_timer_slack() {
    // SAFETY: prctl(PR_SET_TIMERSLACK) with a plain integer argument.
    unsafe {
        libc::prctl(libc::PR_SET_TIMERSLACK, 1 as libc::c_ulong, 0, 0, 0);
    }
}

/// Sleeps until the monotonic time `deadline_ns`. Returns early (false) when a signal
/// interrupted the sleep and `interrupted()` says to stop; otherwise resumes the sleep.
pub fn sleep_until(deadline_ns: u64, interrupted: impl Fn() -> bool) -> bool {
    let ts = libc::timespec {
        tv_sec: (deadline_ns / 1_000_000_000) as libc::time_t,
        tv_nsec: (deadline_ns % 1_000_000_000) as libc::c_long,
    };
    loop {
        // SAFETY: valid timespec; a null remainder is allowed with TIMER_ABSTIME.
        let r = unsafe {
            libc::clock_nanosleep(
                libc::CLOCK_MONOTONIC,
                libc::TIMER_ABSTIME,
                &ts,
                core::ptr::null_mut(),
            )
        };
        if r == 0 {
            return true;
        }
        if r == libc::EINTR {
            if interrupted() {
                return false;
            }
            continue;
        }
        return true;
    }
}

/// A periodic schedule of absolute deadlines. When an iteration ends after its next
/// deadline by a whole period or more, the missed deadlines are skipped (and counted), so
/// the loop never runs a burst of catch-up iterations.
#[derive(Debug, Clone, Copy)]
pub struct Schedule {
    period_ns: u64,
    start_ns: u64,
    next_ns: u64,
    skipped: u64,
}

impl Schedule {
    /// A schedule whose first deadline is one period after `start_ns`.
    pub fn new(start_ns: u64, period_ns: u64) -> Self {
        Self {
            period_ns,
            start_ns,
            next_ns: start_ns + period_ns,
            skipped: 0,
        }
    }

    /// The next deadline (ns).
    pub fn next_deadline(&self) -> u64 {
        self.next_ns
    }

    /// Start time (ns).
    pub fn start(&self) -> u64 {
        self.start_ns
    }

    /// Period (ns).
    pub fn period(&self) -> u64 {
        self.period_ns
    }

    /// Advances to the following deadline, skipping those already passed at `now_ns`.
    pub fn advance(&mut self, now_ns: u64) {
        self.next_ns += self.period_ns;
        if now_ns >= self.next_ns + self.period_ns {
            let missed = (now_ns - self.next_ns) / self.period_ns;
            self.next_ns += missed * self.period_ns;
            self.skipped += missed;
        }
    }

    /// Deadlines skipped so far.
    pub fn skipped(&self) -> u64 {
        self.skipped
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn schedule_skips_missed_deadlines_instead_of_bursting() {
        let mut s = Schedule::new(0, 1_000);
        assert_eq!(s.next_deadline(), 1_000);
        s.advance(1_100);
        assert_eq!(s.next_deadline(), 2_000);
        s.advance(5_500);
        assert_eq!(s.next_deadline(), 5_000);
        assert_eq!(s.skipped(), 2);
    }

    #[test]
    fn sleep_until_a_past_deadline_returns_at_once() {
        let now = monotonic_ns();
        assert!(sleep_until(now.saturating_sub(1_000_000), || false));
        assert!(monotonic_ns() >= now);
    }
}
