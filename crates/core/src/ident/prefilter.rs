//! Pre-processing of the identification (\[lar\] spec choice, the paper does not say): the same
//! zero-phase 2nd-order Butterworth low-pass on position and force, then central differences.
//!
//! [`filtfilt`] follows scipy's `filtfilt` defaults: odd-extension padding of
//! `3 max(len(a), len(b)) = 9` samples at each end and steady-state initial conditions
//! (`lfilter_zi`) scaled by the first sample of each pass. Applying the same linear filter to
//! position and force keeps eq. (27) exact for the filtered signals.

use crate::error::{ConfigError, check_positive};

/// Padding of [`filtfilt`] at each end (samples): `3 max(len(a), len(b))` for a 2nd-order filter.
pub const PAD: usize = 9;

/// A 2nd-order digital filter `b0 + b1 z^-1 + b2 z^-2 / (1 + a1 z^-1 + a2 z^-2)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Butterworth2 {
    /// Numerator `[b0, b1, b2]`.
    pub b: [f64; 3],
    /// Denominator `[a1, a2]` (`a0 = 1`).
    pub a: [f64; 2],
}

impl Butterworth2 {
    /// The 2nd-order Butterworth low-pass with cut-off `fc` (Hz) at sample period `dt` (s),
    /// by the pre-warped bilinear transform (scipy `butter(2, fc, fs=1/dt)`).
    pub fn low_pass(fc: f64, dt: f64) -> Result<Self, ConfigError> {
        check_positive("fc", fc)?;
        check_positive("dt", dt)?;
        if fc * dt >= 0.5 {
            return Err(ConfigError::Invalid {
                name: "fc",
                reason: "must be below the Nyquist frequency 1/(2 dt)",
            });
        }
        let k = libm::tan(core::f64::consts::PI * fc * dt);
        let s2 = core::f64::consts::SQRT_2;
        let norm = 1.0 / (1.0 + s2 * k + k * k);
        let b0 = k * k * norm;
        Ok(Self {
            b: [b0, 2.0 * b0, b0],
            a: [2.0 * (k * k - 1.0) * norm, (1.0 - s2 * k + k * k) * norm],
        })
    }

    /// Steady-state state of the transposed direct form II for a unit input (`lfilter_zi`).
    pub fn zi(&self) -> [f64; 2] {
        let [b0, b1, b2] = self.b;
        let [a1, a2] = self.a;
        let g = (b0 + b1 + b2) / (1.0 + a1 + a2);
        let z1 = b2 - a2 * g;
        [b1 - a1 * g + z1, z1]
    }

    /// One sample of the transposed direct form II with state `z`.
    #[inline]
    fn tick(&self, z: &mut [f64; 2], x: f64) -> f64 {
        let y = self.b[0] * x + z[0];
        z[0] = self.b[1] * x - self.a[0] * y + z[1];
        z[1] = self.b[2] * x - self.a[1] * y;
        y
    }
}

/// Zero-phase filtering `out = filtfilt(x)` (scipy defaults, see the module). `out` must be as
/// long as `x`; records shorter than `PAD + 1` samples are copied unfiltered. Returns false (and
/// leaves `out` untouched) when the lengths differ.
pub fn filtfilt(filter: &Butterworth2, x: &[f64], out: &mut [f64]) -> bool {
    let n = x.len();
    if out.len() != n {
        return false;
    }
    if n <= PAD {
        out.copy_from_slice(x);
        return true;
    }
    // Odd extension: ext[i] for i in 0..n + 2 PAD.
    let ext = |i: usize| -> f64 {
        if i < PAD {
            2.0 * x[0] - x[PAD - i]
        } else if i < PAD + n {
            x[i - PAD]
        } else {
            let j = i - PAD - n; // 0..PAD
            2.0 * x[n - 1] - x[n - 2 - j]
        }
    };
    let zi = filter.zi();
    // Forward pass: head[PAD] | out[n] | tail[PAD].
    let mut head = [0.0; PAD];
    let mut tail = [0.0; PAD];
    let x0 = ext(0);
    let mut z = [zi[0] * x0, zi[1] * x0];
    for (i, h) in head.iter_mut().enumerate() {
        *h = filter.tick(&mut z, ext(i));
    }
    for (i, o) in out.iter_mut().enumerate() {
        *o = filter.tick(&mut z, ext(PAD + i));
    }
    for (i, t) in tail.iter_mut().enumerate() {
        *t = filter.tick(&mut z, ext(PAD + n + i));
    }
    // Backward pass, in place, from the end of the tail.
    let y_last = tail[PAD - 1];
    let mut z = [zi[0] * y_last, zi[1] * y_last];
    for t in tail.iter().rev() {
        filter.tick(&mut z, *t);
    }
    for o in out.iter_mut().rev() {
        *o = filter.tick(&mut z, *o);
    }
    true
}

/// Central differences `out_k = (x_k+1 - x_k-1) / (2 dt)`, one-sided at the two ends. Returns
/// false (and leaves `out` untouched) when the lengths differ, `dt` is not positive or the
/// record has fewer than 2 samples.
pub fn central_difference(x: &[f64], dt: f64, out: &mut [f64]) -> bool {
    let n = x.len();
    if out.len() != n || n < 2 || dt.is_nan() || dt <= 0.0 {
        return false;
    }
    out[0] = (x[1] - x[0]) / dt;
    out[n - 1] = (x[n - 1] - x[n - 2]) / dt;
    for k in 1..n - 1 {
        out[k] = (x[k + 1] - x[k - 1]) / (2.0 * dt);
    }
    true
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use std::vec::Vec;

    #[test]
    fn butterworth_coefficients_match_scipy() {
        // scipy.signal.butter(2, 20, fs=1000)
        let f = Butterworth2::low_pass(20.0, 1e-3).unwrap();
        assert!((f.b[0] - 0.003_621_681_514_928_642).abs() < 1e-15);
        assert!((f.a[0] + 1.822_694_925_196_308_3).abs() < 1e-14);
        assert!((f.a[1] - 0.837_181_651_256_022_7).abs() < 1e-14);
    }

    #[test]
    fn filtfilt_keeps_a_constant_and_a_ramp() {
        let f = Butterworth2::low_pass(20.0, 1e-3).unwrap();
        let x: Vec<f64> = (0..1000).map(|k| 0.3 + 2e-3 * k as f64).collect();
        let mut y = std::vec![0.0; x.len()];
        assert!(filtfilt(&f, &x, &mut y));
        // A ramp passes a zero-phase unit-DC filter unchanged away from the ends.
        for k in 300..700 {
            assert!((x[k] - y[k]).abs() < 1e-9, "{k}");
        }
        let c = [0.7; 50];
        let mut yc = [0.0; 50];
        filtfilt(&f, &c, &mut yc);
        assert!(yc.iter().all(|v| (v - 0.7).abs() < 1e-12));
    }

    #[test]
    fn filtfilt_is_zero_phase() {
        // A 2 Hz sine passes with no lag (a one-way filter lags by ~ 11 ms here).
        let f = Butterworth2::low_pass(20.0, 1e-3).unwrap();
        let w = 2.0 * core::f64::consts::PI * 2.0;
        let x: Vec<f64> = (0..3000).map(|k| libm::sin(w * k as f64 * 1e-3)).collect();
        let mut y = std::vec![0.0; x.len()];
        filtfilt(&f, &x, &mut y);
        for k in 500..2500 {
            assert!((x[k] - y[k]).abs() < 2e-3, "{k}");
        }
        // The wrong implementation (forward pass only) lags by ~ 11 ms.
        let mut z = [0.0; 2];
        let one_way: Vec<f64> = x.iter().map(|&v| f.tick(&mut z, v)).collect();
        assert!((1000..2000).any(|k| (x[k] - one_way[k]).abs() > 0.1));
    }

    #[test]
    fn central_difference_of_a_parabola_is_exact_inside() {
        let dt = 1e-3;
        let x: Vec<f64> = (0..20).map(|k| (k as f64 * dt).powi(2)).collect();
        let mut v = std::vec![0.0; 20];
        assert!(central_difference(&x, dt, &mut v));
        for (k, vk) in v.iter().enumerate().take(19).skip(1) {
            assert!((vk - 2.0 * k as f64 * dt).abs() < 1e-12);
        }
        assert!(!central_difference(&x, 0.0, &mut v));
    }
}
