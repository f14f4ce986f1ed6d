//! Positive realness of a rational transfer function (\[projection\], sec. II: `H(s)` is positive
//! real when it is analytic in `Re s > 0` and `Re H(j omega) >= 0`; passivity of an LTI
//! system is equivalent to it). For real-rational `H = n / d` the test used is the standard
//! one: no poles in `Re s > 0`; poles on the imaginary axis simple with positive residue;
//! `Re H(j omega) >= 0` for every `omega`.
//!
//! `Re H(j omega) |d(j omega)|^2 = P(omega^2)` with `P(x) = E_n E_d + x O_n O_d`, where
//! `n(j omega) = E_n(omega^2) + j omega O_n(omega^2)` (likewise for `d`). `P >= 0` on
//! `[0, inf)` is checked exactly at its critical points (real roots of `P'`), at `x = 0` and
//! at infinity, with a relative rounding tolerance of `1e-10`.
//!
//! Supported imaginary-axis poles: a simple pole at `s = 0` (an integrator, as in the seed's
//! `H_s = 35 + 2/s`) and at infinity (relative degree -1). Other undamped poles `s = +-j w`
//! are refused as [`NotPositiveReal::ImaginaryAxisPoles`] (lossless networks are positive
//! real but make no sense as a reflection filter).

use core::fmt;

use super::poly::{Hurwitz, POLY_CAP, Poly};
use super::tf::TransferFunction;

/// Relative tolerance for rounding in the sign tests.
const TOL: f64 = 1e-10;

/// Why a transfer function is not (or not accepted as) positive real.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum NotPositiveReal {
    /// Poles in the open right half-plane (count from the Routh array).
    RightHalfPlanePoles(usize),
    /// Poles on the imaginary axis other than a simple one at `s = 0`.
    ImaginaryAxisPoles,
    /// A multiple pole at `s = 0`.
    MultiplePoleAtOrigin,
    /// The pole at `s = 0` has a negative residue (e.g. `-2/s`).
    NegativeResidueAtOrigin,
    /// `|deg num - deg den| > 1`.
    RelativeDegree(isize),
    /// Relative degree -1 with a negative leading ratio (a negative mass).
    NegativeResidueAtInfinity,
    /// `Re H(j omega) < 0` at this frequency (rad/s; infinity for the high-frequency limit).
    NegativeRealPart {
        /// Frequency (rad/s).
        omega: f64,
        /// `Re H(j omega)` there (or the sign of the limit).
        re: f64,
    },
}

impl fmt::Display for NotPositiveReal {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            NotPositiveReal::RightHalfPlanePoles(k) => {
                write!(f, "{k} pole(s) in the right half-plane")
            }
            NotPositiveReal::ImaginaryAxisPoles => {
                write!(
                    f,
                    "poles on the imaginary axis other than a simple pole at s = 0"
                )
            }
            NotPositiveReal::MultiplePoleAtOrigin => write!(f, "multiple pole at s = 0"),
            NotPositiveReal::NegativeResidueAtOrigin => {
                write!(f, "the pole at s = 0 has a negative residue")
            }
            NotPositiveReal::RelativeDegree(r) => {
                write!(f, "relative degree {r}, outside [-1, 1]")
            }
            NotPositiveReal::NegativeResidueAtInfinity => {
                write!(f, "the pole at infinity has a negative residue")
            }
            NotPositiveReal::NegativeRealPart { omega, re } => {
                write!(f, "Re H(j w) = {re} < 0 at w = {omega} rad/s")
            }
        }
    }
}

impl core::error::Error for NotPositiveReal {}

/// Even and odd parts in `x = omega^2`: `p(j w) = E(w^2) + j w O(w^2)`.
fn even_odd(p: &Poly) -> (Poly, Poly) {
    let mut e = [0.0; POLY_CAP];
    let mut o = [0.0; POLY_CAP];
    let (mut ne, mut no) = (0usize, 0usize);
    for i in 0..=p.degree() {
        let k = i / 2;
        let sign = if k % 2 == 0 { 1.0 } else { -1.0 };
        if i % 2 == 0 {
            e[k] = sign * p.coeff(i);
            ne = k + 1;
        } else {
            o[k] = sign * p.coeff(i);
            no = k + 1;
        }
    }
    (
        Poly::from_ascending(&e[..ne.max(1)]).unwrap_or(Poly::ZERO),
        Poly::from_ascending(&o[..no.max(1)]).unwrap_or(Poly::ZERO),
    )
}

fn abs_poly(p: &Poly) -> Poly {
    let mut c = [0.0; POLY_CAP];
    for (i, ci) in c.iter_mut().enumerate().take(p.degree() + 1) {
        *ci = libm::fabs(p.coeff(i));
    }
    Poly::from_ascending(&c[..=p.degree()]).unwrap_or(Poly::ZERO)
}

/// `(P, |P|)`: `Re H(j w) |d(j w)|^2 = P(w^2)` and the same with absolute coefficients.
fn real_part_poly(h: &TransferFunction) -> (Poly, Poly) {
    let (en, on) = even_odd(h.num());
    let (ed, od) = even_odd(h.den());
    let x = Poly::from_ascending(&[0.0, 1.0]).unwrap_or(Poly::ZERO);
    let mul = |a: &Poly, b: &Poly| a.mul(b).unwrap_or(Poly::ZERO);
    let p = mul(&en, &ed).add_scaled(&mul(&x, &mul(&on, &od)), 1.0);
    let pa = mul(&abs_poly(&en), &abs_poly(&ed))
        .add_scaled(&mul(&x, &mul(&abs_poly(&on), &abs_poly(&od))), 1.0);
    (p, pa)
}

/// `Ok(())` when `h` is positive real (see the module docs for the exact test).
pub fn check_positive_real(h: &TransferFunction) -> Result<(), NotPositiveReal> {
    let num = h.num();
    let den = h.den();
    if num.is_zero() {
        return Ok(());
    }
    let rel = h.relative_degree();
    if !(-1..=1).contains(&rel) {
        return Err(NotPositiveReal::RelativeDegree(rel));
    }
    if rel == -1 && num.leading() / den.leading() <= 0.0 {
        return Err(NotPositiveReal::NegativeResidueAtInfinity);
    }
    let at_origin = den.zeros_at_origin();
    if at_origin > 1 {
        return Err(NotPositiveReal::MultiplePoleAtOrigin);
    }
    let d1 = den.divide_by_x_pow(at_origin);
    match d1.hurwitz() {
        Hurwitz::Strict => {}
        Hurwitz::RootAtOrigin => return Err(NotPositiveReal::MultiplePoleAtOrigin),
        Hurwitz::RightHalfPlane(k) => return Err(NotPositiveReal::RightHalfPlanePoles(k)),
        Hurwitz::Degenerate => return Err(NotPositiveReal::ImaginaryAxisPoles),
    }
    if at_origin == 1 && num.coeff(0) / d1.coeff(0) <= 0.0 {
        return Err(NotPositiveReal::NegativeResidueAtOrigin);
    }
    let (p, pa) = real_part_poly(h);
    let re_at = |x: f64| {
        let w = libm::sqrt(x);
        h.eval_jw(w).0
    };
    // High-frequency behaviour: the highest significant coefficient must be positive.
    for k in (0..=pa.degree()).rev() {
        let c = p.coeff(k);
        if libm::fabs(c) > TOL * pa.coeff(k) {
            if c < 0.0 {
                return Err(NotPositiveReal::NegativeRealPart {
                    omega: f64::INFINITY,
                    re: -1.0,
                });
            }
            break;
        }
    }
    // Low-frequency behaviour and every interior minimum.
    let mut crit = [0.0; POLY_CAP];
    let dp = p.derivative();
    let hi = 2.0 * dp.root_bound() + 1.0;
    let nc = dp.real_roots(0.0, hi, &mut crit);
    let mut lowest = (0.0_f64, f64::INFINITY);
    for &x in core::iter::once(&0.0).chain(crit[..nc].iter()) {
        let v = p.eval(x);
        let scale = pa.eval(x);
        if v < -TOL * scale && v < lowest.1 {
            lowest = (x, v);
        }
    }
    if lowest.1 < 0.0 {
        let omega = libm::sqrt(lowest.0);
        return Err(NotPositiveReal::NegativeRealPart {
            omega,
            re: re_at(lowest.0),
        });
    }
    Ok(())
}

/// True when `h` is positive real.
pub fn is_positive_real(h: &TransferFunction) -> bool {
    check_positive_real(h).is_ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tf(num: &[f64], den: &[f64]) -> TransferFunction {
        TransferFunction::new(num, den).unwrap()
    }

    #[test]
    fn the_seeds_filters_and_passive_impedances_are_positive_real() {
        assert!(is_positive_real(&tf(&[10.0], &[1.0]))); // H_s = 10 N s/m
        assert!(is_positive_real(&tf(&[35.0, 2.0], &[1.0, 0.0]))); // 35 + 2/s
        assert!(is_positive_real(&tf(&[80.0, 5.0], &[1.0, 0.0]))); // Z_p = 80 + 5/s
        assert!(is_positive_real(&tf(&[2.0, 30.0, 400.0], &[1.0, 0.0]))); // 2s + 30 + 400/s
        assert!(is_positive_real(&tf(&[1.0], &[1.0, 1.0]))); // 1/(s+1)
        assert!(is_positive_real(&tf(&[1.0, 2.0], &[1.0, 1.0]))); // lead-lag (s+2)/(s+1)
        assert!(is_positive_real(&tf(&[1.0, 1.0], &[1.0, 2.0]))); // (s+1)/(s+2)
    }

    #[test]
    fn active_lagging_and_unstable_transfer_functions_are_refused_with_the_reason() {
        // The assistive therapist -400 - 25/s is negative real.
        assert_eq!(
            check_positive_real(&tf(&[-400.0, -25.0], &[1.0, 0.0])),
            Err(NotPositiveReal::NegativeResidueAtOrigin)
        );
        assert!(matches!(
            check_positive_real(&tf(&[-40.0], &[1.0])),
            Err(NotPositiveReal::NegativeRealPart { .. })
        ));
        // 1/(s+1)^2 has relative degree 2 (phase down to -180 degrees).
        assert_eq!(
            check_positive_real(&tf(&[1.0], &[1.0, 2.0, 1.0])),
            Err(NotPositiveReal::RelativeDegree(2))
        );
        // (s^2 + 0.1 s + 4)/(s^2 + s + 1): Re H(jw) (...) = x^2 - 4.9 x + 4 < 0 near x = 2.45.
        match check_positive_real(&tf(&[1.0, 0.1, 4.0], &[1.0, 1.0, 1.0])) {
            Err(NotPositiveReal::NegativeRealPart { omega, re }) => {
                assert!(
                    (omega * omega - 2.45).abs() < 1e-9 && re < 0.0,
                    "{omega} {re}"
                );
            }
            other => panic!("{other:?}"),
        }
        assert_eq!(
            check_positive_real(&tf(&[1.0], &[1.0, -1.0])),
            Err(NotPositiveReal::RightHalfPlanePoles(1))
        );
        assert_eq!(
            check_positive_real(&tf(&[1.0, 1.0], &[1.0, 0.0, 0.0])),
            Err(NotPositiveReal::MultiplePoleAtOrigin)
        );
        assert_eq!(
            check_positive_real(&tf(&[1.0], &[1.0, 0.0, 4.0])),
            Err(NotPositiveReal::RelativeDegree(2))
        );
        assert_eq!(
            check_positive_real(&tf(&[1.0, 0.0], &[1.0, 0.0, 4.0])),
            Err(NotPositiveReal::ImaginaryAxisPoles)
        );
        // (s - 1)/(s + 1): all-pass with Re < 0 at low frequency.
        assert!(matches!(
            check_positive_real(&tf(&[1.0, -1.0], &[1.0, 1.0])),
            Err(NotPositiveReal::NegativeRealPart { .. })
        ));
    }

    #[test]
    fn the_real_part_polynomial_matches_the_frequency_response() {
        let h = tf(&[1.0, 3.0, 2.0], &[2.0, 5.0, 1.0]);
        let (p, _) = real_part_poly(&h);
        for w in [0.0, 0.3, 1.0, 7.0] {
            let (dr, di) = h.den().eval_complex(0.0, w);
            let re = h.eval_jw(w).0 * (dr * dr + di * di);
            assert!((re - p.eval(w * w)).abs() < 1e-9 * (1.0 + re.abs()));
        }
    }
}
