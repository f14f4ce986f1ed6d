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

#[cfg(test)]
mod tests {
    use super::*;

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
