//! Rational transfer functions `H(s) = num(s) / den(s)` of order at most
//! [`MAX_ORDER`], stored without allocation.

use core::fmt;

use super::MAX_ORDER;
use super::poly::Poly;

/// Why a list of coefficients does not make a transfer function.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TfError {
    /// No coefficients were given for `num` or `den`.
    Empty(&'static str),
    /// A coefficient of `num` or `den` is NaN or infinite.
    NonFinite(&'static str),
    /// The denominator is identically zero (or, for an inverse, the numerator is).
    ZeroDenominator,
    /// `num` or `den` has a degree above [`MAX_ORDER`].
    OrderTooHigh {
        /// `"num"` or `"den"`.
        which: &'static str,
        /// The degree given.
        degree: usize,
    },
}

impl fmt::Display for TfError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            TfError::Empty(w) => write!(f, "`{w}` has no coefficients"),
            TfError::NonFinite(w) => write!(f, "`{w}` has a NaN or infinite coefficient"),
            TfError::ZeroDenominator => write!(f, "the denominator is identically zero"),
            TfError::OrderTooHigh { which, degree } => write!(
                f,
                "`{which}` has degree {degree}, above the supported maximum {MAX_ORDER}"
            ),
        }
    }
}

impl core::error::Error for TfError {}

/// A real-rational transfer function `num(s) / den(s)`; common factors `s^k` are cancelled
/// at construction, other common factors are kept as given.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TransferFunction {
    num: Poly,
    den: Poly,
}

fn poly_from(which: &'static str, c: &[f64], descending: bool) -> Result<Poly, TfError> {
    if c.is_empty() {
        return Err(TfError::Empty(which));
    }
    if c.iter().any(|x| !x.is_finite()) {
        return Err(TfError::NonFinite(which));
    }
    // Coefficient of s^power, whichever order the list is in.
    let at = |power: usize| {
        if descending {
            c[c.len() - 1 - power]
        } else {
            c[power]
        }
    };
    // Highest-power zeros do not count towards the degree.
    let deg = (0..c.len()).rev().find(|&p| at(p) != 0.0).unwrap_or(0);
    if deg > MAX_ORDER {
        return Err(TfError::OrderTooHigh { which, degree: deg });
    }
    let mut asc = [0.0_f64; MAX_ORDER + 1];
    for (power, slot) in asc.iter_mut().enumerate().take(deg + 1) {
        *slot = at(power);
    }
    Ok(Poly::from_ascending(&asc[..=deg]).unwrap_or(Poly::ZERO))
}

impl TransferFunction {
    /// From coefficients in descending powers of `s` (`[c_m, ..., c_1, c_0]`), the
    /// convention of the CLI and of most control toolboxes.
    pub fn new(num: &[f64], den: &[f64]) -> Result<Self, TfError> {
        Self::from_polys(poly_from("num", num, true)?, poly_from("den", den, true)?)
    }

    /// From coefficients in ascending powers of `s` (`[c_0, c_1, ...]`).
    pub fn from_ascending(num: &[f64], den: &[f64]) -> Result<Self, TfError> {
        Self::from_polys(poly_from("num", num, false)?, poly_from("den", den, false)?)
    }

    /// A constant gain `k`.
    pub fn gain(k: f64) -> Result<Self, TfError> {
        Self::new(&[k], &[1.0])
    }

    fn from_polys(num: Poly, den: Poly) -> Result<Self, TfError> {
        if den.is_zero() {
            return Err(TfError::ZeroDenominator);
        }
        let k = if num.is_zero() {
            0
        } else {
            num.zeros_at_origin().min(den.zeros_at_origin())
        };
        Ok(Self {
            num: num.divide_by_x_pow(k),
            den: den.divide_by_x_pow(k),
        })
    }

    /// `1 / H(s)`; refused when `H` is identically zero.
    pub fn inverse(&self) -> Result<Self, TfError> {
        Self::from_polys(self.den, self.num)
    }

    /// The series connection `self(s) * other(s)`; refused when an order would exceed
    /// [`MAX_ORDER`] (common factors `s^k` cancel first).
    pub fn series(&self, other: &TransferFunction) -> Result<Self, TfError> {
        let too_high = |which, degree| TfError::OrderTooHigh { which, degree };
        let num = self
            .num
            .mul(&other.num)
            .ok_or(too_high("num", self.num.degree() + other.num.degree()))?;
        let den = self
            .den
            .mul(&other.den)
            .ok_or(too_high("den", self.den.degree() + other.den.degree()))?;
        let out = Self::from_polys(num, den)?;
        if out.num.degree() > MAX_ORDER {
            return Err(too_high("num", out.num.degree()));
        }
        if out.den.degree() > MAX_ORDER {
            return Err(too_high("den", out.den.degree()));
        }
        Ok(out)
    }

    /// Numerator polynomial (ascending powers of `s`).
    pub fn num(&self) -> &Poly {
        &self.num
    }

    /// Denominator polynomial (ascending powers of `s`).
    pub fn den(&self) -> &Poly {
        &self.den
    }

    /// `deg den - deg num`: negative for an improper transfer function. The zero transfer
    /// function counts as strictly proper.
    pub fn relative_degree(&self) -> isize {
        if self.num.is_zero() {
            return self.den.degree() as isize + 1;
        }
        self.den.degree() as isize - self.num.degree() as isize
    }

    /// True when `deg num <= deg den`.
    pub fn is_proper(&self) -> bool {
        self.relative_degree() >= 0
    }

    /// Order (degree of the denominator).
    pub fn order(&self) -> usize {
        self.den.degree()
    }

    /// The frequency response `H(j omega)` as `(re, im)`; `(inf, inf)` at a pole.
    pub fn eval_jw(&self, omega: f64) -> (f64, f64) {
        self.eval(0.0, omega)
    }

    /// `H(re + j im)` as `(re, im)`.
    pub fn eval(&self, re: f64, im: f64) -> (f64, f64) {
        let (nr, ni) = self.num.eval_complex(re, im);
        let (dr, di) = self.den.eval_complex(re, im);
        let d2 = dr * dr + di * di;
        if d2 == 0.0 {
            return (f64::INFINITY, f64::INFINITY);
        }
        ((nr * dr + ni * di) / d2, (ni * dr - nr * di) / d2)
    }

    /// `|H(j omega)|`.
    pub fn magnitude_jw(&self, omega: f64) -> f64 {
        let (r, i) = self.eval_jw(omega);
        libm::hypot(r, i)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn descending_coefficients_are_read_highest_power_first() {
        // (2 s + 3) / (s^2 + 4 s + 5), given with a leading zero in num.
        let h = TransferFunction::new(&[0.0, 2.0, 3.0], &[1.0, 4.0, 5.0]).unwrap();
        assert_eq!(h.num().coeffs(), &[3.0, 2.0]);
        assert_eq!(h.den().coeffs(), &[5.0, 4.0, 1.0]);
        assert_eq!(h.relative_degree(), 1);
        let (r, i) = h.eval_jw(0.0);
        assert!((r - 0.6).abs() < 1e-15 && i == 0.0);
    }

    #[test]
    fn series_of_the_seeds_therapist_and_patient_admittance_is_minus_five() {
        // (-400 - 25/s) (80 + 5/s)^{-1} = -5 exactly.
        let th = TransferFunction::new(&[-400.0, -25.0], &[1.0, 0.0]).unwrap();
        let zp = TransferFunction::new(&[80.0, 5.0], &[1.0, 0.0]).unwrap();
        let l = th.series(&zp.inverse().unwrap()).unwrap();
        for w in [0.01, 1.0, 100.0] {
            let (r, i) = l.eval_jw(w);
            assert!((r + 5.0).abs() < 1e-12 && i.abs() < 1e-12);
        }
    }

    #[test]
    fn common_powers_of_s_cancel_and_bad_lists_are_refused() {
        let h = TransferFunction::new(&[1.0, 0.0], &[1.0, 2.0, 0.0]).unwrap();
        assert_eq!(h.den().coeffs(), &[2.0, 1.0]);
        assert_eq!(
            TransferFunction::new(&[], &[1.0]),
            Err(TfError::Empty("num"))
        );
        assert_eq!(
            TransferFunction::new(&[1.0], &[f64::NAN]),
            Err(TfError::NonFinite("den"))
        );
        assert_eq!(
            TransferFunction::new(&[1.0], &[0.0, 0.0]),
            Err(TfError::ZeroDenominator)
        );
        assert_eq!(
            TransferFunction::new(&[1.0], &[1.0; 10]),
            Err(TfError::OrderTooHigh {
                which: "den",
                degree: 9
            })
        );
    }
}
