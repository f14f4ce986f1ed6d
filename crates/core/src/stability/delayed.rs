//! The exact test of a delayed positive-feedback loop `x = L(s) e^{-sT} x` (not in
//! \[mirror\]; it says whether a failed small-gain condition is real): the characteristic
//! function `F(s) = 1 - L(s) e^{-sT}` for a stable, strictly proper `L` and a delay `T >= 0`
//! (s).
//!
//! - [`rhp_roots`]: the number of roots of `F` in `Re s > 0` by the argument principle along
//!   the imaginary axis. `F` has no poles there and tends to 1 on the large right
//!   half-circle, so the count is `-Delta arg F(jw) / pi` over `w` in `[0, inf)` (conjugate
//!   symmetry halves the contour). The phase is unwrapped with an adaptive step (at most 0.2
//!   rad of phase per step, the delay's rotation `w T` included) up to `1e3` times the pole
//!   bound of `L`, where `|L|` is negligible.
//! - [`delay_margin`]: the smallest `T` at which a root reaches the axis,
//!   `T_c = min over w with |L(jw)| = 1 of (arg L(jw) mod 2 pi)/w`; `None` (infinite) when
//!   `|L(jw)| < 1` everywhere: stable for every delay if stable at `T = 0`. Crossings are
//!   found on a fixed logarithmic grid (20 000 points from `1e-4` to `1e3` times the pole
//!   bound) and refined by bisection: a grid method.

use core::f64::consts::PI;
use core::fmt;

use super::l1::{Unbounded, bibo_stable};
use super::tf::TransferFunction;

/// Why the delayed-loop test does not apply.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum DelayedLoopError {
    /// `L` is not stable (its L1 norm is unbounded for this reason).
    Unstable(Unbounded),
    /// `L` is not strictly proper: `F` does not tend to 1 at high frequency.
    NotStrictlyProper,
    /// The delay is negative or not finite.
    BadDelay,
    /// A root lies on (or numerically at) the imaginary axis, at this frequency (rad/s).
    RootOnAxis(f64),
}

impl fmt::Display for DelayedLoopError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            DelayedLoopError::Unstable(u) => write!(f, "L is not stable: {u}"),
            DelayedLoopError::NotStrictlyProper => write!(f, "L is not strictly proper"),
            DelayedLoopError::BadDelay => write!(f, "the delay must be finite and >= 0"),
            DelayedLoopError::RootOnAxis(w) => {
                write!(
                    f,
                    "a root of 1 - L e^(-sT) lies on the imaginary axis at w = {w} rad/s"
                )
            }
        }
    }
}

impl core::error::Error for DelayedLoopError {}

fn check(l: &TransferFunction) -> Result<f64, DelayedLoopError> {
    bibo_stable(l).map_err(DelayedLoopError::Unstable)?;
    if l.relative_degree() < 1 {
        return Err(DelayedLoopError::NotStrictlyProper);
    }
    Ok(l.den().root_bound().max(1e-6))
}

/// `F(jw) = 1 - L(jw) e^{-jwT}` as `(re, im)`.
fn f_at(l: &TransferFunction, w: f64, t: f64) -> (f64, f64) {
    let (lr, li) = l.eval_jw(w);
    let (c, s) = (libm::cos(w * t), libm::sin(w * t));
    // L e^{-jwT} = (lr + j li)(c - j s)
    (1.0 - (lr * c + li * s), -(li * c - lr * s))
}

/// Roots of `1 - L(s) e^{-sT}` in the open right half-plane (`l` stable and strictly
/// proper, `delay` = `T` >= 0 in s).
pub fn rhp_roots(l: &TransferFunction, delay: f64) -> Result<usize, DelayedLoopError> {
    let bound = check(l)?;
    if !delay.is_finite() || delay < 0.0 {
        return Err(DelayedLoopError::BadDelay);
    }
    let w_end = 1e3 * bound;
    let max_phase = 0.2;
    let mut w = 0.0_f64;
    let mut fz = f_at(l, 0.0, delay);
    let scale = 1.0 + l.magnitude_jw(0.0);
    if libm::hypot(fz.0, fz.1) <= 1e-12 * scale {
        return Err(DelayedLoopError::RootOnAxis(0.0));
    }
    let mut total = 0.0_f64;
    let mut h = 1e-6 * bound;
    let h_min = 1e-12 * bound;
    while w < w_end {
        // The delay term rotates by h T per step: keep it below the phase limit.
        let mut step = h;
        if delay > 0.0 {
            step = step.min(max_phase / delay);
        }
        step = step.min(w_end - w).max(h_min);
        let next = f_at(l, w + step, delay);
        // Principal increment of arg F between the two samples.
        let inc = libm::atan2(fz.0 * next.1 - fz.1 * next.0, fz.0 * next.0 + fz.1 * next.1);
        if libm::fabs(inc) > max_phase && step > h_min {
            h = step * 0.5;
            continue;
        }
        if libm::hypot(next.0, next.1) <= 1e-12 * scale {
            return Err(DelayedLoopError::RootOnAxis(w + step));
        }
        total += inc;
        w += step;
        fz = next;
        // Grow the step, at most 5 % of the frequency per step.
        h = (step * 2.0).min(0.05 * w.max(bound * 1e-6));
    }
    let z = -total / PI;
    let n = libm::round(z);
    if n < 0.0 {
        // Numerically impossible for an analytic F; report as a root on the axis.
        return Err(DelayedLoopError::RootOnAxis(f64::NAN));
    }
    Ok(n as usize)
}

/// Smallest round-trip delay `T_c` (s) at which `1 - L(s) e^{-sT}` has a root on the
/// imaginary axis; `None` when `|L(jw)| < 1` at every frequency (no finite delay margin).
/// Meaningful when the loop is stable at `T = 0` ([`rhp_roots`]`(l, 0) == 0`).
pub fn delay_margin(l: &TransferFunction) -> Result<Option<f64>, DelayedLoopError> {
    let bound = check(l)?;
    let (lo, hi) = (libm::log(1e-4 * bound), libm::log(1e3 * bound));
    const POINTS: usize = 20_000;
    let at = |i: usize| libm::exp(lo + (hi - lo) * i as f64 / (POINTS - 1) as f64);
    let g = |w: f64| l.magnitude_jw(w) - 1.0;
    let mut best: Option<f64> = None;
    let consider = |w: f64, best: &mut Option<f64>| {
        let (re, im) = l.eval_jw(w);
        let mut theta = libm::atan2(im, re);
        if theta < 0.0 {
            theta += 2.0 * PI;
        }
        let t = theta / w;
        if best.is_none_or(|b| t < b) {
            *best = Some(t);
        }
    };
    let mut w0 = at(0);
    let mut g0 = g(w0);
    for i in 1..POINTS {
        let w1 = at(i);
        let g1 = g(w1);
        if (g0 < 0.0) != (g1 < 0.0) {
            // Bisection in log frequency.
            let (mut a, mut b) = (libm::log(w0), libm::log(w1));
            let ga = g0 < 0.0;
            for _ in 0..80 {
                let m = 0.5 * (a + b);
                if (g(libm::exp(m)) < 0.0) == ga {
                    a = m;
                } else {
                    b = m;
                }
            }
            consider(libm::exp(0.5 * (a + b)), &mut best);
        }
        w0 = w1;
        g0 = g1;
    }
    Ok(best)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tf(num: &[f64], den: &[f64]) -> TransferFunction {
        TransferFunction::new(num, den).unwrap()
    }

    #[test]
    fn without_delay_the_count_is_that_of_the_closed_loop_polynomial() {
        // 1 - k/(s+1) = (s + 1 - k)/(s + 1): one RHP root for k > 1, none below.
        assert_eq!(rhp_roots(&tf(&[2.0], &[1.0, 1.0]), 0.0), Ok(1));
        assert_eq!(rhp_roots(&tf(&[0.5], &[1.0, 1.0]), 0.0), Ok(0));
        // 1 - k/(s^2 + 0.2 s + 1): roots of s^2 + 0.2 s + 1 - k; k = -3 gives s^2+0.2s+4
        // (stable), a positive-feedback gain k = 1.5 gives one real RHP root.
        assert_eq!(rhp_roots(&tf(&[-3.0], &[1.0, 0.2, 1.0]), 0.0), Ok(0));
        assert_eq!(rhp_roots(&tf(&[1.5], &[1.0, 0.2, 1.0]), 0.0), Ok(1));
    }

    #[test]
    fn a_delayed_negative_feedback_gain_loses_stability_at_the_known_margin() {
        // L = -k/(s+1), k = 2: 1 + 2 e^{-sT}/(s+1). |L| = 1 at w = sqrt(3); arg L = pi -
        // atan(sqrt 3) = 2 pi/3, so T_c = (2 pi/3)/sqrt(3) = 1.2092 s.
        let l = tf(&[-2.0], &[1.0, 1.0]);
        let tc = delay_margin(&l).unwrap().unwrap();
        assert!((tc - 2.0 * PI / 3.0 / 3f64.sqrt()).abs() < 1e-6, "{tc}");
        assert_eq!(rhp_roots(&l, 0.0), Ok(0));
        assert_eq!(rhp_roots(&l, 0.9 * tc), Ok(0));
        assert_eq!(rhp_roots(&l, 1.1 * tc), Ok(2));
        assert_eq!(rhp_roots(&l, 3.0 * tc), Ok(2));
        // A wrong sign convention (the loop read as negative feedback, the phase shifted by
        // pi) gives another margin, (5 pi/3)/sqrt(3) = 3.02 s, for a loop that is in fact
        // unstable without delay.
        let flipped = tf(&[2.0], &[1.0, 1.0]);
        let wrong = delay_margin(&flipped).unwrap().unwrap();
        assert!((wrong - 5.0 * PI / 3.0 / 3f64.sqrt()).abs() < 1e-6);
        assert_eq!(rhp_roots(&flipped, 0.0), Ok(1));
    }

    #[test]
    fn a_gain_below_one_everywhere_has_no_finite_margin() {
        let l = tf(&[0.5], &[1.0, 0.3, 1.0]);
        assert!(l.magnitude_jw(1.0) > 1.0);
        let small = tf(&[0.2], &[1.0, 2.0, 1.0]);
        assert_eq!(delay_margin(&small), Ok(None));
        assert_eq!(rhp_roots(&small, 10.0), Ok(0));
        assert!(matches!(
            rhp_roots(&tf(&[1.0, 0.0], &[1.0, 1.0]), 0.1),
            Err(DelayedLoopError::NotStrictlyProper)
        ));
        assert!(matches!(
            rhp_roots(&tf(&[1.0], &[1.0, -1.0]), 0.1),
            Err(DelayedLoopError::Unstable(_))
        ));
    }
}
