//! The identification of one Cartesian axis (\[lar\] sec. III, Fig. 4; N-DOF per axis, eqs. 29-32).
//!
//! 1. Zero-phase pre-filter of `p` and `f`, central differences for `p'`, `p''`
//!    ([`prefilter`](super::prefilter)).
//! 2. Absorbed power and debounced onsets ([`onset`](super::onset)); onsets whose longest window
//!    runs past the record are dropped from `Nb_tot`.
//! 3. For each onset, one pass of a streaming least squares of eq. (27) over the longest window,
//!    read out at each of the window ends `T_w in {t_min, t_min + t_step, ...}` (both ends
//!    included); `Nb_pos(T_w)` counts the fits with `M, B, K > 0`, `VAF_avg(T_w)` is their mean
//!    VAF.
//! 4. Feasible windows have `Nb_pos >= 1` and `VAF_avg > vaf_min`; `T_w*` is the feasible one
//!    with the largest `Nb_pos`, the smallest on ties; the axis' impedance is the mean (and
//!    sample SD) of the all-positive fits at `T_w*`.
//!
//! N-DOF: run [`identify_axis`] on each axis' `p_i`, `f_i` and assemble diagonal M, B, K (the
//! off-diagonal terms are not identified, the paper's stated limitation).

use super::least_squares::{MbkAccumulator, MbkFit};
use super::onset::{OnsetConfig, absorbed_power, detect_onsets};
use super::prefilter::{Butterworth2, central_difference, filtfilt};
use super::vaf::vaf;
use crate::error::{ConfigError, check_positive, check_range};

/// Capacity of the window table: 100-1000 ms in 10 ms steps.
pub const MAX_WINDOWS: usize = 91;

/// Identification parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IdentConfig {
    /// Sample period (s).
    pub dt: f64,
    /// Pre-filter cut-off (Hz); `None`: no pre-filter (raw differences).
    pub fc: Option<f64>,
    /// Onset detector.
    pub onset: OnsetConfig,
    /// Shortest window (s).
    pub t_w_min: f64,
    /// Window step (s).
    pub t_w_step: f64,
    /// Number of windows, `1..=MAX_WINDOWS`.
    pub n_windows: usize,
    /// Feasibility threshold on the mean VAF (%).
    pub vaf_min: f64,
}

impl IdentConfig {
    /// The paper's search (100-1000 ms, 10 ms steps, VAF > 95 %) with the spec's pre-filter
    /// (20 Hz) and onset defaults, at sample period `dt` (s).
    pub fn paper(dt: f64) -> Result<Self, ConfigError> {
        Self {
            dt,
            fc: Some(20.0),
            onset: OnsetConfig::DEFAULT,
            t_w_min: 0.1,
            t_w_step: 0.01,
            n_windows: MAX_WINDOWS,
            vaf_min: 95.0,
        }
        .validated()
    }

    /// Checks every field; the error names it.
    pub fn validated(self) -> Result<Self, ConfigError> {
        check_positive("dt", self.dt)?;
        if let Some(fc) = self.fc {
            Butterworth2::low_pass(fc, self.dt)?;
        }
        OnsetConfig::new(self.onset.p_on, self.onset.e_min, self.onset.t_ref)?;
        check_positive("t_w_min", self.t_w_min)?;
        check_range("t_w_step", self.t_w_step, 0.0, f64::INFINITY)?;
        check_range("n_windows", self.n_windows as f64, 1.0, MAX_WINDOWS as f64)?;
        check_range("vaf_min", self.vaf_min, -f64::INFINITY, 100.0)?;
        if self.window_samples(0) < 3 {
            return Err(ConfigError::Invalid {
                name: "t_w_min",
                reason: "the shortest window must span at least 3 samples",
            });
        }
        Ok(self)
    }

    /// Window `j`'s length (s).
    pub fn window(&self, j: usize) -> f64 {
        self.t_w_min + j as f64 * self.t_w_step
    }

    /// Window `j`'s length in sample intervals (`T_w / dt`, rounded).
    pub fn window_samples(&self, j: usize) -> usize {
        libm::round(self.window(j) / self.dt) as usize
    }
}

/// One row of the window table.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct WindowRow {
    /// Window length (s).
    pub t_w: f64,
    /// Number of all-positive fits.
    pub nb_pos: usize,
    /// Mean VAF of the all-positive fits (%), NaN when there are none.
    pub vaf_avg: f64,
    /// Mean `[M, B, K]` of the all-positive fits.
    pub mean: [f64; 3],
    /// Sample SD of `[M, B, K]` over the all-positive fits (0 for one fit).
    pub sd: [f64; 3],
}

/// The result for one axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AxisIdentification {
    /// Onsets found (all of them, including those dropped for running past the record).
    pub onsets: usize,
    /// Onsets whose longest window fits in the record (`Nb_tot`).
    pub nb_tot: usize,
    /// The window table, `n_windows` rows used.
    pub table: [WindowRow; MAX_WINDOWS],
    /// Rows used in `table`.
    pub n_windows: usize,
    /// Index of `T_w*` in `table`.
    pub chosen: usize,
}

impl AxisIdentification {
    /// The row of `T_w*`.
    pub fn best(&self) -> &WindowRow {
        &self.table[self.chosen]
    }
    /// The identified `[M (kg), B (N s/m), K (N/m)]`.
    pub fn theta(&self) -> [f64; 3] {
        self.best().mean
    }
}

/// Why an identification failed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum IdentError {
    /// A configuration field is invalid.
    Config(ConfigError),
    /// The slices' lengths differ (each must be the record's length; `onsets` at least 1).
    LengthMismatch,
    /// No onset whose longest window fits in the record.
    NoOnset,
    /// No window is feasible; the best row seen (largest `Nb_pos`, then VAF).
    NoFeasibleWindow {
        /// Its window length (s).
        t_w: f64,
        /// Its all-positive count.
        nb_pos: usize,
        /// Its mean VAF (%).
        vaf_avg: f64,
    },
}

impl From<ConfigError> for IdentError {
    fn from(e: ConfigError) -> Self {
        IdentError::Config(e)
    }
}

impl core::fmt::Display for IdentError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match *self {
            IdentError::Config(e) => write!(f, "{e}"),
            IdentError::LengthMismatch => write!(
                f,
                "position, force and scratch slices must have the record's length"
            ),
            IdentError::NoOnset => write!(f, "no perturbation onset with a complete window"),
            IdentError::NoFeasibleWindow {
                t_w,
                nb_pos,
                vaf_avg,
            } => write!(
                f,
                "no feasible window (Nb_pos >= 1 and VAF_avg > threshold); best: T_w = {:.0} ms, Nb_pos = {nb_pos}, VAF_avg = {vaf_avg:.1} %",
                t_w * 1e3
            ),
        }
    }
}

impl core::error::Error for IdentError {}

/// Scratch of the record's length (every slice) and room for the onset indices.
#[derive(Debug)]
pub struct IdentScratch<'a> {
    /// Filtered position (m) on return.
    pub p: &'a mut [f64],
    /// Filtered force (N) on return.
    pub f: &'a mut [f64],
    /// Velocity (m/s) on return.
    pub v: &'a mut [f64],
    /// Acceleration (m/s^2) on return.
    pub a: &'a mut [f64],
    /// Absorbed power (W) on return.
    pub power: &'a mut [f64],
    /// Onset indices (ascending) on return; as many as fit.
    pub onsets: &'a mut [usize],
}

/// Chooses `T_w*` in a window table: the feasible row (`nb_pos >= 1`, `vaf_avg > vaf_min`)
/// with the largest `nb_pos`, the first (shortest) on ties.
pub fn choose_window(rows: &[WindowRow], vaf_min: f64) -> Result<usize, IdentError> {
    let mut best: Option<usize> = None;
    for (j, r) in rows.iter().enumerate() {
        let feasible = r.nb_pos >= 1 && r.vaf_avg > vaf_min;
        if feasible && best.is_none_or(|b| r.nb_pos > rows[b].nb_pos) {
            best = Some(j);
        }
    }
    best.ok_or_else(|| {
        let mut seen = WindowRow {
            vaf_avg: f64::NAN,
            ..WindowRow::default()
        };
        for r in rows {
            let better = r.nb_pos > seen.nb_pos
                || (r.nb_pos == seen.nb_pos && r.vaf_avg > seen.vaf_avg)
                || (seen.vaf_avg.is_nan() && r.vaf_avg.is_finite());
            if better {
                seen = *r;
            }
        }
        IdentError::NoFeasibleWindow {
            t_w: seen.t_w,
            nb_pos: seen.nb_pos,
            vaf_avg: seen.vaf_avg,
        }
    })
}

/// The fit of eq. (27) of one push: onset index `kp` and window `w` samples, over the filtered
/// position `p` (m), velocity `v` (m/s), acceleration `a` (m/s^2) and force `f` (N) that
/// [`identify_axis`] leaves in its [`IdentScratch`]. The same sums in the same order as the
/// window search, so `fit_window(.., kp, cfg.window_samples(chosen))` is the fit that entered
/// row `chosen`'s mean. `None` when the slices' lengths differ, the window runs past them,
/// or the normal matrix is singular.
pub fn fit_window(
    p: &[f64],
    v: &[f64],
    a: &[f64],
    f: &[f64],
    kp: usize,
    w: usize,
) -> Option<MbkFit> {
    let n = p.len();
    if v.len() != n || a.len() != n || f.len() != n || kp.checked_add(w)? >= n {
        return None;
    }
    let mut acc = MbkAccumulator::new();
    let (p0, v0, a0, f0) = (p[kp], v[kp], a[kp], f[kp]);
    for k in kp..=kp + w {
        // [lar] eq. (27): M dp'' + B dp' + K dp = -df
        acc.add([a[k] - a0, v[k] - v0, p[k] - p0], -(f[k] - f0));
    }
    acc.solve()
}

/// Identifies one axis from its measured position `p` (m) and handle force `f` (N) (see the
/// module). The scratch slices must have the record's length.
pub fn identify_axis(
    p: &[f64],
    f: &[f64],
    cfg: &IdentConfig,
    s: &mut IdentScratch<'_>,
) -> Result<AxisIdentification, IdentError> {
    let cfg = cfg.validated()?;
    let n = p.len();
    let lens = [
        f.len(),
        s.p.len(),
        s.f.len(),
        s.v.len(),
        s.a.len(),
        s.power.len(),
    ];
    if lens.iter().any(|&l| l != n) || s.onsets.is_empty() || n < 3 {
        return Err(IdentError::LengthMismatch);
    }
    match cfg.fc {
        Some(fc) => {
            let filter = Butterworth2::low_pass(fc, cfg.dt)?;
            filtfilt(&filter, p, s.p);
            filtfilt(&filter, f, s.f);
        }
        None => {
            s.p.copy_from_slice(p);
            s.f.copy_from_slice(f);
        }
    }
    central_difference(s.p, cfg.dt, s.v);
    central_difference(s.v, cfg.dt, s.a);
    absorbed_power(s.f, s.v, s.power);
    let (written, found) = detect_onsets(s.power, cfg.dt, &cfg.onset, s.onsets)?;

    let w_max = cfg.window_samples(cfg.n_windows - 1);
    let mut sum = [[0.0f64; 3]; MAX_WINDOWS];
    let mut sum2 = [[0.0f64; 3]; MAX_WINDOWS];
    let mut vaf_sum = [0.0f64; MAX_WINDOWS];
    let mut nb_pos = [0usize; MAX_WINDOWS];
    let mut nb_tot = 0;
    for &kp in s.onsets[..written].iter() {
        if kp + w_max >= n {
            continue; // the longest window runs past the record
        }
        nb_tot += 1;
        let mut acc = MbkAccumulator::new();
        let (p0, v0, a0, f0) = (s.p[kp], s.v[kp], s.a[kp], s.f[kp]);
        let mut j = 0;
        for k in kp..=kp + w_max {
            // [lar] eq. (27): M dp'' + B dp' + K dp = -df
            acc.add([s.a[k] - a0, s.v[k] - v0, s.p[k] - p0], -(s.f[k] - f0));
            while j < cfg.n_windows && k - kp == cfg.window_samples(j) {
                if let Some(fit) = acc.solve()
                    && fit.all_positive()
                {
                    let q = vaf(&fit);
                    if q.is_finite() {
                        nb_pos[j] += 1;
                        vaf_sum[j] += q;
                        for i in 0..3 {
                            sum[j][i] += fit.theta[i];
                            sum2[j][i] += fit.theta[i] * fit.theta[i];
                        }
                    }
                }
                j += 1;
            }
        }
    }
    if nb_tot == 0 {
        return Err(IdentError::NoOnset);
    }
    let mut table = [WindowRow::default(); MAX_WINDOWS];
    for (j, row) in table.iter_mut().enumerate().take(cfg.n_windows) {
        let c = nb_pos[j] as f64;
        row.t_w = cfg.window(j);
        row.nb_pos = nb_pos[j];
        row.vaf_avg = if nb_pos[j] > 0 {
            vaf_sum[j] / c
        } else {
            f64::NAN
        };
        for i in 0..3 {
            let m = if nb_pos[j] > 0 {
                sum[j][i] / c
            } else {
                f64::NAN
            };
            row.mean[i] = m;
            row.sd[i] = if nb_pos[j] > 1 {
                libm::sqrt(((sum2[j][i] - c * m * m) / (c - 1.0)).max(0.0))
            } else {
                0.0
            };
        }
    }
    let chosen = choose_window(&table[..cfg.n_windows], cfg.vaf_min)?;
    Ok(AxisIdentification {
        onsets: found,
        nb_tot,
        table,
        n_windows: cfg.n_windows,
        chosen,
    })
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use std::vec;
    use std::vec::Vec;

    fn row(t_w: f64, nb_pos: usize, vaf_avg: f64) -> WindowRow {
        WindowRow {
            t_w,
            nb_pos,
            vaf_avg,
            ..WindowRow::default()
        }
    }

    #[test]
    fn the_search_picks_the_shortest_of_the_ties() {
        let rows = [
            row(0.1, 3, 90.0), // infeasible: VAF
            row(0.11, 5, 97.0),
            row(0.12, 5, 99.0),
            row(0.13, 4, 99.5),
        ];
        assert_eq!(choose_window(&rows, 95.0), Ok(1));
        // Wrong implementation "best VAF" would pick row 3: guard the rule.
        assert_ne!(choose_window(&rows, 95.0), Ok(3));
        let bad = [
            row(0.1, 3, 90.0),
            row(0.11, 4, 95.0),
            row(0.12, 0, f64::NAN),
        ];
        assert_eq!(
            choose_window(&bad, 95.0),
            Err(IdentError::NoFeasibleWindow {
                t_w: 0.11,
                nb_pos: 4,
                vaf_avg: 95.0
            })
        );
    }

    /// A continuous-time arm `M x'' + B x' + K x = -f_robot` pushed by a smooth force pulse
    /// every 2.5 s, integrated by RK4 at 0.1 ms and sampled at 1 kHz. Returns `(p, f_th)`, where
    /// `f_th = -(M x'' + B x' + K x)` is the hand's force on the handle.
    fn arm_record(m: f64, b: f64, k: f64, seconds: f64) -> (Vec<f64>, Vec<f64>) {
        use crate::ident::test_arm::MassSpringDamper;
        let push = |t: f64| -> f64 {
            let tp = t % 2.5;
            if (0.5..1.1).contains(&tp) {
                let x = (tp - 0.5) / 0.6;
                20.0 * libm::sin(core::f64::consts::PI * x).powi(2)
            } else {
                0.0
            }
        };
        let n = (seconds * 1000.0) as usize;
        let mut arm = MassSpringDamper::new(m, b, k);
        let sub = 10;
        let h = 1e-3 / sub as f64;
        let mut p = Vec::with_capacity(n);
        let mut f = Vec::with_capacity(n);
        let mut t = 0.0;
        for _ in 0..n {
            let a = arm.acceleration(push(t), arm.x, arm.v);
            p.push(arm.x);
            f.push(-(m * a + b * arm.v + k * arm.x));
            for _ in 0..sub {
                arm.step(t, h, push);
                t += h;
            }
        }
        (p, f)
    }

    fn run(p: &[f64], f: &[f64], cfg: &IdentConfig) -> Result<AxisIdentification, IdentError> {
        let n = p.len();
        let (mut a, mut b, mut c, mut d, mut e) = (
            vec![0.0; n],
            vec![0.0; n],
            vec![0.0; n],
            vec![0.0; n],
            vec![0.0; n],
        );
        let mut onsets = vec![0usize; 64];
        let mut s = IdentScratch {
            p: &mut a,
            f: &mut b,
            v: &mut c,
            a: &mut d,
            power: &mut e,
            onsets: &mut onsets,
        };
        identify_axis(p, f, cfg, &mut s)
    }

    #[test]
    fn exact_recovery_from_a_smooth_continuous_time_arm() {
        let (p, f) = arm_record(1.92, 55.54, 1454.52, 12.0);
        let cfg = IdentConfig::paper(1e-3).unwrap();
        let id = run(&p, &f, &cfg).unwrap();
        assert_eq!(id.nb_tot, 5);
        let best = id.best();
        assert_eq!(best.nb_pos, 5);
        assert!(best.vaf_avg > 99.99, "{}", best.vaf_avg);
        let th = id.theta();
        for (got, want) in th.iter().zip([1.92, 55.54, 1454.52]) {
            assert!((got / want - 1.0).abs() < 1e-3, "{th:?}");
        }
    }

    #[test]
    fn the_per_push_fits_are_the_ones_the_window_mean_is_made_of() {
        let (p, f) = arm_record(1.92, 55.54, 1454.52, 12.0);
        let cfg = IdentConfig::paper(1e-3).unwrap();
        let n = p.len();
        let (mut a, mut b, mut c, mut d, mut e) = (
            vec![0.0; n],
            vec![0.0; n],
            vec![0.0; n],
            vec![0.0; n],
            vec![0.0; n],
        );
        let mut onsets = vec![0usize; 64];
        let mut s = IdentScratch {
            p: &mut a,
            f: &mut b,
            v: &mut c,
            a: &mut d,
            power: &mut e,
            onsets: &mut onsets,
        };
        let id = identify_axis(&p, &f, &cfg, &mut s).unwrap();
        let w = cfg.window_samples(id.chosen);
        let w_max = cfg.window_samples(cfg.n_windows - 1);
        let mut sum = [0.0; 3];
        let mut count = 0;
        for &kp in s.onsets[..id.onsets].iter().filter(|&&kp| kp + w_max < n) {
            let fit = fit_window(s.p, s.v, s.a, s.f, kp, w).unwrap();
            if fit.all_positive() {
                count += 1;
                for (acc, th) in sum.iter_mut().zip(fit.theta) {
                    *acc += th;
                }
            }
        }
        assert_eq!(count, id.best().nb_pos);
        for (i, (total, want)) in sum.iter().zip(id.best().mean).enumerate() {
            let mean = total / count as f64;
            assert!((mean - want).abs() <= 1e-12 * mean.abs(), "{i}");
        }
        // A window past the record or mismatched slices: no fit, no panic.
        assert!(fit_window(s.p, s.v, s.a, s.f, n - 5, 10).is_none());
        assert!(fit_window(&s.p[..10], s.v, s.a, s.f, 0, 5).is_none());
        assert!(fit_window(s.p, s.v, s.a, s.f, usize::MAX, 5).is_none());
    }

    #[test]
    fn a_reversed_sign_of_eq_27_finds_no_feasible_window() {
        // Wrong implementation: y = +df. The fit is the negated impedance, never all-positive.
        let (p, f) = arm_record(1.92, 55.54, 1454.52, 12.0);
        let neg: Vec<f64> = f.iter().map(|x| -x).collect();
        let cfg = IdentConfig::paper(1e-3).unwrap();
        // Negating f also negates the absorbed power: the onsets move to the release phase.
        match run(&p, &neg, &cfg) {
            Err(IdentError::NoFeasibleWindow { .. }) | Err(IdentError::NoOnset) => {}
            other => panic!("sign error not caught: {other:?}"),
        }
    }

    #[test]
    fn mismatched_lengths_and_bad_config_are_errors() {
        let (p, f) = arm_record(1.0, 20.0, 500.0, 3.0);
        let cfg = IdentConfig::paper(1e-3).unwrap();
        assert_eq!(run(&p, &f[..10], &cfg), Err(IdentError::LengthMismatch));
        let bad = IdentConfig {
            n_windows: 200,
            ..cfg
        };
        assert!(matches!(run(&p, &f, &bad), Err(IdentError::Config(_))));
    }
}
