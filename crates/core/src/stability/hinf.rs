//! The H-infinity norm `sup_w |H(j w)|` of a stable transfer function, estimated on a
//! logarithmic frequency grid refined by golden-section search around the largest sample.
//! The estimate is a lower bound of the true norm (it is a maximum over sampled
//! frequencies); lightly damped peaks narrower than the grid spacing may be underestimated.

use super::l1::{Unbounded, bibo_stable};
use super::tf::TransferFunction;
use crate::error::{ConfigError, check_positive};

/// A logarithmic frequency grid `[w_min, w_max]` (rad/s) with `points` samples.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrequencyGrid {
    w_min: f64,
    w_max: f64,
    points: usize,
}

impl FrequencyGrid {
    /// Validated grid: `0 < w_min < w_max`, `points >= 2`.
    pub fn new(w_min: f64, w_max: f64, points: usize) -> Result<Self, ConfigError> {
        check_positive("w_min", w_min)?;
        check_positive("w_max", w_max)?;
        if w_max <= w_min {
            return Err(ConfigError::OutOfRange {
                name: "w_max",
                value: w_max,
                min: w_min,
                max: f64::INFINITY,
            });
        }
        if points < 2 {
            return Err(ConfigError::OutOfRange {
                name: "points",
                value: points as f64,
                min: 2.0,
                max: f64::INFINITY,
            });
        }
        Ok(Self {
            w_min,
            w_max,
            points,
        })
    }

    /// The grid's frequencies (rad/s), increasing.
    pub fn points(&self) -> impl Iterator<Item = f64> + '_ {
        (0..self.points).map(|i| self.at(i))
    }

    fn at(&self, i: usize) -> f64 {
        let u = i as f64 / (self.points - 1) as f64;
        self.w_min * libm::pow(self.w_max / self.w_min, u)
    }
}

impl Default for FrequencyGrid {
    /// 1e-4 to 1e5 rad/s, 2000 points.
    fn default() -> Self {
        Self {
            w_min: 1e-4,
            w_max: 1e5,
            points: 2000,
        }
    }
}

/// The estimated H-infinity norm and where it is reached.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HinfNorm {
    /// `max |H(j w)|` over the samples (a lower bound of the norm).
    pub peak: f64,
    /// Frequency of the peak (rad/s): 0 for DC, infinity for the high-frequency limit.
    pub omega: f64,
}

/// H-infinity norm on `grid`, also sampling `w = 0` and `w -> inf`; refused (with the
/// reason) when `h` is not stable or not proper.
pub fn hinf_norm(h: &TransferFunction, grid: FrequencyGrid) -> Result<HinfNorm, Unbounded> {
    bibo_stable(h)?;
    let mut best = HinfNorm {
        peak: h.magnitude_jw(0.0),
        omega: 0.0,
    };
    if h.relative_degree() == 0 {
        let d = libm::fabs(h.num().leading() / h.den().leading());
        if d > best.peak {
            best = HinfNorm {
                peak: d,
                omega: f64::INFINITY,
            };
        }
    }
    let mut best_i = usize::MAX;
    for i in 0..grid.points {
        let w = grid.at(i);
        let m = h.magnitude_jw(w);
        if m > best.peak {
            best = HinfNorm { peak: m, omega: w };
            best_i = i;
        }
    }
    if best_i != usize::MAX {
        // Golden-section refinement in log frequency between the neighbours.
        let lo = libm::log(grid.at(best_i.saturating_sub(1)));
        let hi = libm::log(grid.at((best_i + 1).min(grid.points - 1)));
        let f = |u: f64| h.magnitude_jw(libm::exp(u));
        let g = 0.618_033_988_749_895;
        let (mut a, mut b) = (lo, hi);
        let mut c = b - g * (b - a);
        let mut d = a + g * (b - a);
        let (mut fc, mut fd) = (f(c), f(d));
        for _ in 0..60 {
            if fc > fd {
                b = d;
                d = c;
                fd = fc;
                c = b - g * (b - a);
                fc = f(c);
            } else {
                a = c;
                c = d;
                fc = fd;
                d = a + g * (b - a);
                fd = f(d);
            }
        }
        for (u, m) in [(c, fc), (d, fd)] {
            if m > best.peak {
                best = HinfNorm {
                    peak: m,
                    omega: libm::exp(u),
                };
            }
        }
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
    fn resonant_peak_matches_closed_form() {
        // w^2/(s^2 + 2 z w s + w^2): peak 1/(2 z sqrt(1 - z^2)) at w sqrt(1 - 2 z^2).
        let (z, w) = (0.05, 3.0);
        let r = hinf_norm(
            &tf(&[w * w], &[1.0, 2.0 * z * w, w * w]),
            FrequencyGrid::default(),
        )
        .unwrap();
        let exact = 1.0 / (2.0 * z * libm::sqrt(1.0 - z * z));
        assert!((r.peak - exact).abs() < 1e-9 * exact, "{r:?}");
        assert!((r.omega - w * libm::sqrt(1.0 - 2.0 * z * z)).abs() < 1e-4);
    }

    #[test]
    fn low_pass_peaks_at_dc_and_high_pass_at_infinity() {
        let r = hinf_norm(&tf(&[2.0], &[1.0, 4.0]), FrequencyGrid::default()).unwrap();
        assert_eq!((r.peak, r.omega), (0.5, 0.0));
        let r = hinf_norm(&tf(&[3.0, 0.0], &[1.0, 4.0]), FrequencyGrid::default()).unwrap();
        assert_eq!((r.peak, r.omega), (3.0, f64::INFINITY));
        assert_eq!(
            hinf_norm(&tf(&[35.0, 2.0], &[1.0, 0.0]), FrequencyGrid::default()),
            Err(Unbounded::PoleAtOrigin)
        );
        assert!(FrequencyGrid::new(1.0, 0.5, 10).is_err());
    }
}
