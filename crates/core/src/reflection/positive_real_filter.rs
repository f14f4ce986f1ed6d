//! The filter `f_v = H_s(s) v_p` of \[projection\], eq. (12), as a discrete filter applied to each
//! degree of freedom. `H_s` must be positive real (refused with [`HsError::NotPositiveReal`]
//! otherwise) and proper; it is discretised by the bilinear (Tustin) map
//! `s = (2 / dt) (z - 1) / (z + 1)`, which maps the closed left half-plane onto the closed
//! unit disc and `j omega` onto the unit circle, so a positive-real `H_s` stays positive
//! real (passive) in discrete time: `Re H_d(e^{j theta}) = Re H_s(j w') >= 0`.
//!
//! Forms: a static gain `k` (N s/m), gain plus integral `k_p + k_i / s` (the seed's
//! `35 + 2/s`; the integral is the trapezoidal rule), and a general proper rational form up
//! to order [`MAX_FILTER_ORDER`].

use core::fmt;

use nalgebra::SVector;

use crate::Fault;
use crate::error::{ConfigError, check_positive, check_range};
use crate::math::all_finite;
use crate::stability::{NotPositiveReal, TfError, TransferFunction, check_positive_real};

/// Largest order of a general `H_s`.
pub const MAX_FILTER_ORDER: usize = 4;

/// Largest accepted filter gain magnitude (N s/m, N/m).
const MAX_GAIN: f64 = 1.0e6;

/// Why an `H_s` was refused.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum HsError {
    /// A scalar parameter (`dt`, `k`, `k_p`, `k_i`) is out of range.
    Config(ConfigError),
    /// The coefficient lists do not form a transfer function.
    TransferFunction(TfError),
    /// `H_s` is not positive real, with the reason.
    NotPositiveReal(NotPositiveReal),
    /// `H_s` is improper (more zeros than poles); it cannot be realised as a causal filter.
    Improper,
    /// The order exceeds [`MAX_FILTER_ORDER`].
    OrderTooHigh(usize),
}

impl fmt::Display for HsError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            HsError::Config(e) => write!(f, "{e}"),
            HsError::TransferFunction(e) => write!(f, "H_s: {e}"),
            HsError::NotPositiveReal(e) => write!(f, "H_s is not positive real: {e}"),
            HsError::Improper => write!(f, "H_s is improper"),
            HsError::OrderTooHigh(n) => {
                write!(f, "H_s has order {n}, above the maximum {MAX_FILTER_ORDER}")
            }
        }
    }
}

impl core::error::Error for HsError {}

impl From<ConfigError> for HsError {
    fn from(e: ConfigError) -> Self {
        HsError::Config(e)
    }
}

/// A validated, discretised positive-real `H_s`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PositiveRealFilterConfig {
    dt: f64,
    hs: TransferFunction,
    order: usize,
    /// Numerator in powers of z^-1, normalised by the denominator's constant term.
    b: [f64; MAX_FILTER_ORDER + 1],
    /// Denominator in powers of z^-1, `a[0] = 1`.
    a: [f64; MAX_FILTER_ORDER + 1],
}

/// Coefficients of `(1 - q)^i (1 + q)^(n - i)` in powers of `q`.
fn tustin_basis(i: usize, n: usize) -> [f64; MAX_FILTER_ORDER + 1] {
    let mut c = [0.0; MAX_FILTER_ORDER + 1];
    c[0] = 1.0;
    for k in 0..n {
        let sign = if k < i { -1.0 } else { 1.0 };
        // multiply by (1 + sign q); the product so far has degree k
        for j in (1..=k + 1).rev() {
            c[j] += sign * c[j - 1];
        }
    }
    c
}

impl PositiveRealFilterConfig {
    /// `H_s = k` (N s/m, `k > 0`), e.g. the seed's `H_s = 10 N s/m` (sec. VI).
    pub fn static_gain(dt: f64, k: f64) -> Result<Self, HsError> {
        check_range("k", k, f64::MIN_POSITIVE, MAX_GAIN)?;
        Self::rational(dt, &[k], &[1.0])
    }

    /// `H_s = k_p + k_i / s` (N s/m and N/m, both `>= 0`, not both zero), e.g. `35 + 2/s`.
    pub fn gain_integral(dt: f64, k_p: f64, k_i: f64) -> Result<Self, HsError> {
        check_range("k_p", k_p, 0.0, MAX_GAIN)?;
        check_range("k_i", k_i, 0.0, MAX_GAIN)?;
        if k_p == 0.0 && k_i == 0.0 {
            return Err(HsError::Config(ConfigError::Invalid {
                name: "k_p",
                reason: "k_p and k_i are both zero",
            }));
        }
        Self::rational(dt, &[k_p, k_i], &[1.0, 0.0])
    }

    /// A general proper positive-real `H_s = num(s) / den(s)`, coefficients in descending
    /// powers of `s`, order at most [`MAX_FILTER_ORDER`].
    pub fn rational(dt: f64, num: &[f64], den: &[f64]) -> Result<Self, HsError> {
        let hs = TransferFunction::new(num, den).map_err(HsError::TransferFunction)?;
        Self::from_transfer_function(dt, hs)
    }

    /// From a [`TransferFunction`].
    pub fn from_transfer_function(dt: f64, hs: TransferFunction) -> Result<Self, HsError> {
        check_positive("dt", dt)?;
        check_positive_real(&hs).map_err(HsError::NotPositiveReal)?;
        if !hs.is_proper() {
            return Err(HsError::Improper);
        }
        let n = hs.order();
        if n > MAX_FILTER_ORDER {
            return Err(HsError::OrderTooHigh(n));
        }
        // eq. (12) discretised: multiply num and den by (1 + q)^n after s = K (1-q)/(1+q).
        let k = 2.0 / dt;
        let mut b = [0.0; MAX_FILTER_ORDER + 1];
        let mut a = [0.0; MAX_FILTER_ORDER + 1];
        let mut ki = 1.0;
        for i in 0..=n {
            let basis = tustin_basis(i, n);
            for j in 0..=n {
                b[j] += hs.num().coeff(i) * ki * basis[j];
                a[j] += hs.den().coeff(i) * ki * basis[j];
            }
            ki *= k;
        }
        let a0 = a[0];
        if a0 == 0.0 || !a0.is_finite() {
            return Err(HsError::NotPositiveReal(
                NotPositiveReal::ImaginaryAxisPoles,
            ));
        }
        for j in 0..=n {
            b[j] /= a0;
            a[j] /= a0;
        }
        if b.iter().chain(a.iter()).any(|x| !x.is_finite()) {
            return Err(HsError::Config(ConfigError::Invalid {
                name: "dt",
                reason: "the discretised filter has non-finite coefficients",
            }));
        }
        Ok(Self {
            dt,
            hs,
            order: n,
            b,
            a,
        })
    }

    /// Sample period (s).
    pub fn dt(&self) -> f64 {
        self.dt
    }
    /// The continuous-time `H_s`.
    pub fn transfer_function(&self) -> &TransferFunction {
        &self.hs
    }
    /// Order of the filter.
    pub fn order(&self) -> usize {
        self.order
    }
    /// Discrete numerator and denominator in powers of `z^-1` (`a[0] = 1`).
    pub fn discrete(&self) -> (&[f64], &[f64]) {
        (&self.b[..=self.order], &self.a[..=self.order])
    }
}

/// `f_v = H_s v_p` per degree of freedom (transposed direct form II), O(order) per step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PositiveRealFilter<const N: usize> {
    config: PositiveRealFilterConfig,
    state: [SVector<f64, N>; MAX_FILTER_ORDER],
    fault: Fault,
}

impl<const N: usize> PositiveRealFilter<N> {
    /// The filter at rest.
    pub fn new(config: PositiveRealFilterConfig) -> Self {
        Self {
            config,
            state: [SVector::zeros(); MAX_FILTER_ORDER],
            fault: Fault::NONE,
        }
    }

    /// One sample: patient velocity `v_p` (m/s) in, `f_v` (N) out. A non-finite `v_p` gives
    /// `f_v = 0`, leaves the state untouched and raises a fault.
    #[inline]
    pub fn step(&mut self, v_p: &SVector<f64, N>) -> SVector<f64, N> {
        if !all_finite(v_p) {
            self.fault = Fault::NON_FINITE_INPUT;
            return SVector::zeros();
        }
        self.fault = Fault::NONE;
        let n = self.config.order;
        let (b, a) = (&self.config.b, &self.config.a);
        if n == 0 {
            return v_p * b[0];
        }
        let y = v_p * b[0] + self.state[0];
        for j in 1..n {
            self.state[j - 1] = v_p * b[j] - y * a[j] + self.state[j];
        }
        self.state[n - 1] = v_p * b[n] - y * a[n];
        y
    }

    /// Fault flags of the last step.
    pub fn fault(&self) -> Fault {
        self.fault
    }

    /// The configuration.
    pub fn config(&self) -> &PositiveRealFilterConfig {
        &self.config
    }

    /// Back to rest.
    pub fn reset(&mut self) {
        self.state = [SVector::zeros(); MAX_FILTER_ORDER];
        self.fault = Fault::NONE;
    }
}

/// The `H_s` filter as a law: `v_p` (m/s) in, `f_v` (N) out; its telemetry is its fault.
impl<const N: usize> crate::law::Law for PositiveRealFilter<N> {
    type Input = SVector<f64, N>;
    type Output = SVector<f64, N>;
    type Telemetry = Fault;

    #[inline]
    fn step(&mut self, v_p: &SVector<f64, N>) -> SVector<f64, N> {
        PositiveRealFilter::step(self, v_p)
    }
    fn telemetry(&self) -> Fault {
        self.fault
    }
    fn fault(&self) -> Fault {
        self.fault
    }
    fn reset(&mut self) {
        PositiveRealFilter::reset(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Vector1, Vector2};

    #[test]
    fn static_gain_scales_the_velocity() {
        let mut f = PositiveRealFilter::<2>::new(
            PositiveRealFilterConfig::static_gain(0.001, 10.0).unwrap(),
        );
        assert_eq!(f.step(&Vector2::new(0.5, -1.0)), Vector2::new(5.0, -10.0));
    }

    #[test]
    fn gain_plus_integral_is_35_v_plus_2_times_the_trapezoidal_position() {
        let dt = 0.01;
        let mut f = PositiveRealFilter::<1>::new(
            PositiveRealFilterConfig::gain_integral(dt, 35.0, 2.0).unwrap(),
        );
        let mut x = 0.0;
        let mut v_prev = 0.0;
        for k in 0..500 {
            let v = libm::sin(0.7 * k as f64 * dt);
            x += 0.5 * (v + v_prev) * dt;
            v_prev = v;
            let y = f.step(&Vector1::new(v))[0];
            assert!((y - (35.0 * v + 2.0 * x)).abs() < 1e-9, "{k}: {y}");
        }
    }

    #[test]
    fn first_order_lag_matches_its_step_response() {
        // H_s = 10 (s + 2) / (s + 1) = 10 + 10 / (s + 1): step response 10 + 10 (1 - e^{-t}).
        let dt = 1e-3;
        let mut f = PositiveRealFilter::<1>::new(
            PositiveRealFilterConfig::rational(dt, &[10.0, 20.0], &[1.0, 1.0]).unwrap(),
        );
        let mut y = 0.0;
        for _ in 0..2000 {
            y = f.step(&Vector1::new(1.0))[0];
        }
        // The 2000th output is at t = 1.999 s; the trapezoidal rule sees the step as a ramp
        // jump at -dt/2 (it averages the samples 0 and 1 over the first interval).
        let t = 1.999 + 0.5 * dt;
        let exact = 10.0 + 10.0 * (1.0 - libm::exp(-t));
        assert!((y - exact).abs() < 1e-5, "{y} vs {exact}");
    }

    #[test]
    fn discrete_filter_stays_passive_for_a_random_velocity() {
        // Positive realness in discrete time: sum f_v . v_p >= 0 from rest, for any input.
        let mut f = PositiveRealFilter::<1>::new(
            PositiveRealFilterConfig::rational(0.01, &[1.0, 3.0, 1.0], &[1.0, 0.5, 2.0]).unwrap(),
        );
        let mut energy = 0.0;
        let mut seed = 12345u64;
        for _ in 0..20000 {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let v = ((seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0;
            energy += f.step(&Vector1::new(v))[0] * v;
            assert!(energy >= -1e-9, "{energy}");
        }
    }

    #[test]
    fn non_positive_real_or_improper_h_s_is_refused_with_a_typed_error() {
        assert!(matches!(
            PositiveRealFilterConfig::rational(0.01, &[1.0], &[1.0, 2.0, 1.0]),
            Err(HsError::NotPositiveReal(NotPositiveReal::RelativeDegree(2)))
        ));
        assert!(matches!(
            PositiveRealFilterConfig::rational(0.01, &[-400.0, -25.0], &[1.0, 0.0]),
            Err(HsError::NotPositiveReal(_))
        ));
        assert!(matches!(
            PositiveRealFilterConfig::rational(0.01, &[1.0, -1.0], &[1.0, 1.0]),
            Err(HsError::NotPositiveReal(
                NotPositiveReal::NegativeRealPart { .. }
            ))
        ));
        assert_eq!(
            PositiveRealFilterConfig::rational(0.01, &[1.0, 2.0], &[1.0]),
            Err(HsError::Improper)
        );
        assert!(matches!(
            PositiveRealFilterConfig::static_gain(0.01, -10.0),
            Err(HsError::Config(ConfigError::OutOfRange { name: "k", .. }))
        ));
        assert!(matches!(
            PositiveRealFilterConfig::gain_integral(0.0, 35.0, 2.0),
            Err(HsError::Config(ConfigError::OutOfRange { name: "dt", .. }))
        ));
    }

    #[test]
    fn non_finite_velocity_gives_zero_and_keeps_the_state() {
        let mut f = PositiveRealFilter::<1>::new(
            PositiveRealFilterConfig::gain_integral(0.1, 0.0, 1.0).unwrap(),
        );
        f.step(&Vector1::new(1.0));
        assert_eq!(f.step(&Vector1::new(f64::NAN)), Vector1::new(0.0));
        assert_eq!(f.fault(), Fault::NON_FINITE_INPUT);
        // Trapezoid: 0.05 after the first sample, then 0.05 + 0.1 with v = 1 again.
        assert!((f.step(&Vector1::new(1.0))[0] - 0.15).abs() < 1e-12);
        assert!(f.fault().is_none());
    }

    proptest::proptest! {
        #[test]
        fn random_first_order_positive_real_filters_stay_passive(
            b1 in 0.0..50.0f64, b0 in 0.01..50.0f64, a0 in 0.0..20.0f64,
            dt in 1e-4..0.05f64, seed in 0u64..1000
        ) {
            // (b1 s + b0) / (s + a0), all coefficients >= 0: positive real.
            let cfg = PositiveRealFilterConfig::rational(dt, &[b1, b0], &[1.0, a0]).unwrap();
            let mut f = PositiveRealFilter::<1>::new(cfg);
            let mut s = seed;
            let mut energy = 0.0;
            let mut scale = 0.0;
            for _ in 0..2000 {
                s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                let v = ((s >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0;
                let y = f.step(&Vector1::new(v))[0];
                energy += y * v;
                scale += libm::fabs(y * v);
                proptest::prop_assert!(y.is_finite());
                proptest::prop_assert!(energy >= -1e-9 * (1.0 + scale), "{}", energy);
            }
        }
    }
}
