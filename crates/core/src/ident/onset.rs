//! Absorbed power and debounced perturbation onsets (\[lar\] eq. 26, Fig. 3).
//!
//! `P_k = -f_k v_k` (W) is the power the therapist's arm absorbs (positive when the robot pushes
//! the arm around). An onset is an index `k` with `P_k-1 <= p_on < P_k` that starts a run
//! `P > p_on` (samples `k .. j-1`) whose energy `sum P dt >= e_min`, at least `t_ref` after the
//! previous accepted onset; scanning resumes at `j`. The paper's literal rule is `p_on = 0`,
//! `e_min = 0`, `t_ref = 0`; the defaults debounce noise and drift (spec choice).

use crate::error::{ConfigError, check_positive, check_range};

/// Onset detector parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OnsetConfig {
    /// Power threshold (W); 0 is the paper's rule.
    pub p_on: f64,
    /// Minimum energy of the run that starts at the onset (J).
    pub e_min: f64,
    /// Refractory time after an accepted onset (s).
    pub t_ref: f64,
}

impl OnsetConfig {
    /// The defaults: `p_on = 1 mW`, `e_min = 5 mJ`, `t_ref = 1 s`.
    pub const DEFAULT: OnsetConfig = OnsetConfig {
        p_on: 1e-3,
        e_min: 5e-3,
        t_ref: 1.0,
    };

    /// Validates the parameters (each finite and >= 0).
    pub fn new(p_on: f64, e_min: f64, t_ref: f64) -> Result<Self, ConfigError> {
        check_range("p_on", p_on, 0.0, f64::INFINITY)?;
        check_range("e_min", e_min, 0.0, f64::INFINITY)?;
        check_range("t_ref", t_ref, 0.0, f64::INFINITY)?;
        Ok(Self { p_on, e_min, t_ref })
    }
}

impl Default for OnsetConfig {
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// `out_k = -f_k v_k` (W), eq. (26). Returns false when the lengths differ.
pub fn absorbed_power(f: &[f64], v: &[f64], out: &mut [f64]) -> bool {
    if f.len() != v.len() || out.len() != f.len() {
        return false;
    }
    for ((o, &fk), &vk) in out.iter_mut().zip(f).zip(v) {
        *o = -fk * vk;
    }
    true
}

/// Finds the onsets in `power` (W, sampled every `dt` s) and writes their indices, ascending, to
/// `out`. Returns `(written, found)`: `found > written` when `out` was too short. Non-finite
/// power samples count as below the threshold.
pub fn detect_onsets(
    power: &[f64],
    dt: f64,
    cfg: &OnsetConfig,
    out: &mut [usize],
) -> Result<(usize, usize), ConfigError> {
    check_positive("dt", dt)?;
    let above = |x: f64| x.is_finite() && x > cfg.p_on;
    let n = power.len();
    let refractory = cfg.t_ref / dt;
    let mut last: Option<usize> = None;
    let (mut written, mut found) = (0, 0);
    let mut k = 1;
    while k < n {
        let prev_below = !above(power[k - 1]);
        if !(prev_below && above(power[k])) {
            k += 1;
            continue;
        }
        // The run k .. j-1 above the threshold and its energy.
        let mut j = k;
        let mut energy = 0.0;
        while j < n && above(power[j]) {
            energy += power[j] * dt;
            j += 1;
        }
        let rested = last.is_none_or(|l| (k - l) as f64 >= refractory - 1e-9);
        if energy >= cfg.e_min && rested {
            if written < out.len() {
                out[written] = k;
                written += 1;
            }
            found += 1;
            last = Some(k);
        }
        k = j.max(k + 1);
    }
    Ok((written, found))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A power profile with a raised-cosine bump of `peak` W over `len` samples at `start`.
    fn bump(p: &mut [f64], start: usize, len: usize, peak: f64) {
        for i in 0..len {
            let x = (i as f64 + 0.5) / len as f64;
            p[start + i] += peak * 0.5 * (1.0 - libm::cos(2.0 * core::f64::consts::PI * x));
        }
    }

    #[test]
    fn finds_a_run_above_e_min_and_ignores_a_small_one() {
        let dt = 1e-3;
        let mut p = [0.0; 6000];
        bump(&mut p, 500, 100, 0.5); // 25 mJ
        bump(&mut p, 2000, 100, 0.05); // 2.5 mJ < e_min: ignored
        bump(&mut p, 4000, 100, 0.5);
        let mut out = [0usize; 8];
        let (w, f) = detect_onsets(&p, dt, &OnsetConfig::DEFAULT, &mut out).unwrap();
        assert_eq!((w, f), (2, 2));
        // The first sample above 1 mW, a few samples into the bump.
        assert!(out[0] >= 500 && out[0] < 510, "{}", out[0]);
        assert!(out[1] >= 4000 && out[1] < 4010);
    }

    #[test]
    fn a_second_run_within_t_ref_is_ignored() {
        let dt = 1e-3;
        let mut p = [0.0; 4000];
        bump(&mut p, 500, 100, 0.5);
        bump(&mut p, 1200, 100, 0.5); // 0.7 s later: inside t_ref = 1 s
        bump(&mut p, 2600, 100, 0.5);
        let mut out = [0usize; 8];
        let (w, _) = detect_onsets(&p, dt, &OnsetConfig::DEFAULT, &mut out).unwrap();
        assert_eq!(w, 2);
        assert!(out[1] >= 2600);
    }

    #[test]
    fn p_on_zero_is_the_papers_rule() {
        // Every sign change to positive is an onset with p_on = e_min = t_ref = 0.
        let p = [-1.0, 0.5, 0.2, -0.1, 0.0, 0.3, -2.0, 1.0];
        let mut out = [0usize; 8];
        let cfg = OnsetConfig::new(0.0, 0.0, 0.0).unwrap();
        let (w, _) = detect_onsets(&p, 1e-3, &cfg, &mut out).unwrap();
        assert_eq!(&out[..w], &[1, 5, 7]);
    }

    #[test]
    fn drift_and_noise_below_the_threshold_give_no_onset() {
        let mut p = [0.0; 5000];
        let mut s = 12345u64;
        for (k, x) in p.iter_mut().enumerate() {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let u = (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
            *x = 0.8e-3 * u + 0.1e-3 * libm::sin(k as f64 * 1e-3);
        }
        let mut out = [0usize; 4];
        let (w, f) = detect_onsets(&p, 1e-3, &OnsetConfig::DEFAULT, &mut out).unwrap();
        assert_eq!((w, f), (0, 0));
    }

    #[test]
    fn too_short_output_reports_the_count_and_nan_is_below() {
        let mut p = [0.0; 8000];
        for s in [500, 2500, 4500, 6500] {
            bump(&mut p, s, 100, 0.5);
        }
        p[3000] = f64::NAN;
        let mut out = [0usize; 2];
        let (w, f) = detect_onsets(&p, 1e-3, &OnsetConfig::DEFAULT, &mut out).unwrap();
        assert_eq!((w, f), (2, 4));
        assert!(detect_onsets(&p, 0.0, &OnsetConfig::DEFAULT, &mut out).is_err());
    }

    #[test]
    fn power_sign_is_minus_f_v() {
        // The robot pushes the arm (hand force opposes the motion): absorbed power positive.
        let mut out = [0.0; 1];
        absorbed_power(&[-2.0], &[0.1], &mut out);
        assert!(out[0] > 0.0);
    }
}
