//! Loop timing statistics without allocation in the loop: a fixed 1-us histogram of the
//! wake-up lateness, the maximum and the overrun count.

/// Histogram range (us); later wake-ups land in the last bin (the maximum is kept exactly).
pub const HISTOGRAM_US: usize = 20_000;

/// Lateness statistics of a periodic loop.
#[derive(Debug, Clone)]
pub struct LoopTiming {
    bins: Box<[u32]>,
    count: u64,
    max_ns: u64,
    overruns: u64,
    overrun_threshold_ns: u64,
}

/// Summary of a [`LoopTiming`] (us).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct TimingSummary {
    /// Median lateness (us).
    pub p50: f64,
    /// 99th percentile (us).
    pub p99: f64,
    /// Maximum (us).
    pub max: f64,
    /// Iterations.
    pub iterations: u64,
    /// Iterations late by more than half a period.
    pub overruns: u64,
}

impl LoopTiming {
    /// Statistics for a loop of period `period_ns`; an overrun is lateness > period / 2.
    pub fn new(period_ns: u64) -> Self {
        Self {
            bins: vec![0u32; HISTOGRAM_US].into_boxed_slice(),
            count: 0,
            max_ns: 0,
            overruns: 0,
            overrun_threshold_ns: period_ns / 2,
        }
    }

    /// Records one iteration's lateness (ns). O(1), no allocation.
    pub fn record(&mut self, lateness_ns: u64) {
        let bin = ((lateness_ns / 1_000) as usize).min(HISTOGRAM_US - 1);
        self.bins[bin] = self.bins[bin].saturating_add(1);
        self.count += 1;
        self.max_ns = self.max_ns.max(lateness_ns);
        if lateness_ns > self.overrun_threshold_ns {
            self.overruns += 1;
        }
    }

    /// Overruns so far.
    pub fn overruns(&self) -> u64 {
        self.overruns
    }

    /// Iterations so far.
    pub fn count(&self) -> u64 {
        self.count
    }

    /// The `q` quantile (0..1) in us, at 1-us resolution (upper bin edge).
    pub fn quantile_us(&self, q: f64) -> f64 {
        if self.count == 0 {
            return 0.0;
        }
        let target = ((self.count as f64) * q).ceil().max(1.0) as u64;
        let mut acc = 0u64;
        for (i, &n) in self.bins.iter().enumerate() {
            acc += u64::from(n);
            if acc >= target {
                return ((i + 1) as f64).min(self.max_ns as f64 / 1_000.0);
            }
        }
        self.max_ns as f64 / 1_000.0
    }

    /// The summary.
    pub fn summary(&self) -> TimingSummary {
        TimingSummary {
            p50: self.quantile_us(0.5),
            p99: self.quantile_us(0.99),
            max: self.max_ns as f64 / 1_000.0,
            iterations: self.count,
            overruns: self.overruns,
        }
    }
}

/// How an iteration of the daemon's loop was started.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Woken {
    /// By the device's state: a notification that arrived at this monotonic time (ns).
    Device(u64),
    /// By the daemon's own timer (the fallback: no device, a silent or late device, a
    /// device that does not notify).
    Timer,
}

/// The daemon's schedule when the device is the clock (issue 17): an iteration starts when
/// the device's state arrives, and the daemon's own timer is the fallback.
///
/// Every iteration has a reference time `r`: the arrival of the device state that started
/// it (for a state held to the window's opening, that opening), or for a timer iteration the
/// instant its state was due. The next iteration starts at
/// the first device state arriving after `r + period/2` (a state arriving earlier is held
/// until then: it is the next period's), or by the timer at `r + period + grace` when none
/// came: `grace` is half a period when a device can wake the loop, 0 otherwise, and the timer
/// reference then advances by exactly one period. So a device at the daemon's rate runs the
/// daemon one iteration per state, a state up to half a period late still starts its own
/// iteration, and a site without a device, or with a silent one, iterates at its own rate
/// (the watchdog's time base). A state later than half a period is taken as the next
/// period's (the iteration it missed ran on the timer with the previous state, as the
/// timer-driven loop would have). A device faster than the daemon cannot speed it up beyond
/// one iteration per half period, nor beyond its rate on average when a multiple of it.
/// Pure arithmetic on the given times, for tests on a synthetic clock.
#[derive(Debug, Clone, Copy)]
pub struct Pacer {
    period_ns: u64,
    grace_ns: u64,
    reference_ns: u64,
    /// A device state arrived before the window opened.
    held: bool,
    skipped: u64,
}

impl Pacer {
    /// A schedule whose first timer iteration is one period (plus the grace) after
    /// `start_ns`; `device_wakes`: a device can wake the loop (grace of half a period).
    pub fn new(start_ns: u64, period_ns: u64, device_wakes: bool) -> Self {
        Self {
            period_ns,
            grace_ns: if device_wakes { period_ns / 2 } else { 0 },
            reference_ns: start_ns,
            held: false,
            skipped: 0,
        }
    }

    /// From when a device state starts the next iteration (ns).
    pub fn window_open(&self) -> u64 {
        self.reference_ns + self.period_ns / 2
    }

    /// When the timer starts the next iteration if no device state did (ns).
    pub fn fallback(&self) -> u64 {
        self.reference_ns + self.period_ns + self.grace_ns
    }

    /// Until when the loop waits next (ns): the window's opening when a state is held,
    /// else the fallback.
    pub fn wait_until(&self) -> u64 {
        if self.held {
            self.window_open()
        } else {
            self.fallback()
        }
    }

    /// A device state arrived at `at_ns`: whether an iteration starts now (else the state
    /// is held until the window opens).
    pub fn on_device(&mut self, at_ns: u64) -> Option<Woken> {
        if at_ns >= self.window_open() {
            self.held = false;
            return Some(Woken::Device(at_ns));
        }
        self.held = true;
        None
    }

    /// The wait ended at `now_ns` without a device state: whether an iteration starts now
    /// (a held state once the window opened, the timer at the fallback).
    pub fn on_deadline(&mut self, now_ns: u64) -> Option<Woken> {
        if self.held {
            if now_ns >= self.window_open() {
                self.held = false;
                return Some(Woken::Device(now_ns));
            }
            return None;
        }
        (now_ns >= self.fallback()).then_some(Woken::Timer)
    }

    /// The lateness (ns) of an iteration started at `now_ns` by `woken`: after the fallback
    /// for a timer iteration, after one period from the previous reference for a device
    /// iteration (its device's jitter plus our wake-up; 0 when early).
    pub fn lateness(&self, now_ns: u64, woken: Woken) -> u64 {
        match woken {
            Woken::Timer => now_ns.saturating_sub(self.fallback()),
            Woken::Device(_) => now_ns.saturating_sub(self.reference_ns + self.period_ns),
        }
    }

    /// The iteration started by `woken` ended at `end_ns`: the next reference. A timer
    /// iteration that ended a whole period or more after the following fallback skips the
    /// missed ones (counted), so the timer never runs a burst of catch-up iterations.
    pub fn iterated(&mut self, woken: Woken, end_ns: u64) {
        match woken {
            Woken::Device(at) => self.reference_ns = at,
            Woken::Timer => {
                self.reference_ns += self.period_ns;
                let next = self.fallback();
                if end_ns >= next + self.period_ns {
                    let missed = (end_ns - next) / self.period_ns;
                    self.reference_ns += missed * self.period_ns;
                    self.skipped += missed;
                }
            }
        }
    }

    /// Timer deadlines skipped so far.
    pub fn skipped(&self) -> u64 {
        self.skipped
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const P: u64 = 1_000_000;

    /// Drives a pacer with device states at `arrivals` (ns) and returns the iterations'
    /// start times and kinds until `end`.
    fn drive(mut p: Pacer, arrivals: &[u64], end: u64) -> Vec<(u64, Woken)> {
        let mut out = Vec::new();
        let mut next = 0;
        loop {
            let until = p.wait_until();
            let event = arrivals.get(next).copied().filter(|&a| a <= until);
            let woken = match event {
                Some(a) => {
                    next += 1;
                    p.on_device(a).map(|w| (a, w))
                }
                None if until > end => return out,
                None => p.on_deadline(until).map(|w| (until, w)),
            };
            if let Some((now, w)) = woken {
                out.push((now, w));
                p.iterated(w, now);
            }
        }
    }

    #[test]
    fn a_device_at_the_daemon_rate_starts_every_iteration_and_a_silent_one_falls_back_to_the_timer()
    {
        // States every period at 0.3 ms phase, for 10 periods, then silence.
        let arrivals: Vec<u64> = (1..=10).map(|k| k * P + 300_000).collect();
        let it = drive(Pacer::new(0, P, true), &arrivals, 20 * P);
        let device: Vec<u64> = it
            .iter()
            .filter(|(_, w)| matches!(w, Woken::Device(_)))
            .map(|x| x.0)
            .collect();
        assert_eq!(device, arrivals, "one iteration per state, at its arrival");
        // Before the first state, none (it came within the grace); after the last, the
        // timer at the daemon's own rate, half a period after each state's due time.
        let timer: Vec<u64> = it
            .iter()
            .filter(|x| x.1 == Woken::Timer)
            .map(|x| x.0)
            .collect();
        assert_eq!(timer.first(), Some(&(11 * P + 300_000 + P / 2)));
        for w in timer.windows(2) {
            assert_eq!(w[1] - w[0], P);
        }
        // No device: the plain periodic timer.
        let alone = drive(Pacer::new(0, P, false), &[], 5 * P);
        assert_eq!(
            alone.iter().map(|x| x.0).collect::<Vec<_>>(),
            [P, 2 * P, 3 * P, 4 * P, 5 * P]
        );
    }

    #[test]
    fn an_early_state_waits_for_its_window_and_a_faster_device_cannot_speed_the_loop_up() {
        // A state 0.2 ms after the previous iteration is held to half a period.
        let mut p = Pacer::new(0, P, true);
        assert_eq!(p.on_device(P), Some(Woken::Device(P)));
        p.iterated(Woken::Device(P), P + 10_000);
        assert_eq!(p.on_device(P + 200_000), None);
        assert_eq!(p.wait_until(), P + P / 2);
        assert_eq!(p.on_deadline(P + P / 2), Some(Woken::Device(P + P / 2)));
        // A 4 kHz device drives a 1 kHz daemon at most every half period.
        let fast: Vec<u64> = (1..=40).map(|k| k * P / 4).collect();
        let it = drive(Pacer::new(0, P, true), &fast, 10 * P);
        for w in it.windows(2) {
            assert!(w[1].0 - w[0].0 >= P / 2, "{it:?}");
        }
        assert!(it.len() <= 20);
    }

    #[test]
    fn a_late_timer_iteration_skips_the_missed_deadlines() {
        let mut p = Pacer::new(0, P, false);
        assert_eq!(p.on_deadline(P), Some(Woken::Timer));
        assert_eq!(p.lateness(P + 7, Woken::Timer), 7);
        p.iterated(Woken::Timer, 5 * P + P / 2);
        assert_eq!(p.skipped(), 3);
        assert_eq!(p.fallback(), 5 * P);
    }

    #[test]
    fn quantiles_and_overruns_of_a_known_sample() {
        let mut t = LoopTiming::new(1_000_000);
        for i in 0..100u64 {
            t.record(i * 1_000 + 500); // 0.5 .. 99.5 us
        }
        t.record(600_000); // one overrun (> 500 us)
        let s = t.summary();
        assert_eq!(s.iterations, 101);
        assert_eq!(s.overruns, 1);
        assert!((s.p50 - 51.0).abs() <= 1.0, "p50 {}", s.p50);
        assert!((s.p99 - 100.0).abs() <= 1.0, "p99 {}", s.p99);
        assert_eq!(s.max, 600.0);
    }
}
