//! Fixed-capacity real polynomials: evaluation (real and complex), derivative, product,
//! the Routh-Hurwitz test and real-root isolation. No allocation; coefficients ascending.

/// Capacity of a [`Poly`] (coefficients), enough for the product of two polynomials of the
/// maximum transfer-function order ([`super::MAX_ORDER`]).
pub const POLY_CAP: usize = 2 * super::MAX_ORDER + 1;

/// A real polynomial `c[0] + c[1] x + ... + c[deg] x^deg` with a fixed capacity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Poly {
    c: [f64; POLY_CAP],
    deg: usize,
}

impl Poly {
    /// The zero polynomial.
    pub const ZERO: Poly = Poly {
        c: [0.0; POLY_CAP],
        deg: 0,
    };

    /// From ascending coefficients (`c[i]` multiplies `x^i`); trailing (highest-power) exact
    /// zeros are dropped. Returns `None` when there are more than [`POLY_CAP`] coefficients.
    pub fn from_ascending(c: &[f64]) -> Option<Poly> {
        if c.len() > POLY_CAP {
            return None;
        }
        let mut p = Poly::ZERO;
        p.c[..c.len()].copy_from_slice(c);
        p.deg = c.len().saturating_sub(1);
        p.trim();
        Some(p)
    }

    fn trim(&mut self) {
        while self.deg > 0 && self.c[self.deg] == 0.0 {
            self.deg -= 1;
        }
    }

    /// Degree (0 for constants, including the zero polynomial).
    pub fn degree(&self) -> usize {
        self.deg
    }

    /// Ascending coefficients up to the degree.
    pub fn coeffs(&self) -> &[f64] {
        &self.c[..=self.deg]
    }

    /// Coefficient of `x^i` (zero beyond the degree).
    pub fn coeff(&self, i: usize) -> f64 {
        if i <= self.deg { self.c[i] } else { 0.0 }
    }

    /// Leading coefficient.
    pub fn leading(&self) -> f64 {
        self.c[self.deg]
    }

    /// True for the zero polynomial.
    pub fn is_zero(&self) -> bool {
        self.deg == 0 && self.c[0] == 0.0
    }

    /// Value at a real `x` (Horner).
    pub fn eval(&self, x: f64) -> f64 {
        let mut acc = 0.0;
        for i in (0..=self.deg).rev() {
            acc = acc * x + self.c[i];
        }
        acc
    }

    /// Sum of `|c_i| |x|^i`: the scale against which a rounding tolerance is taken.
    pub fn abs_eval(&self, x: f64) -> f64 {
        let ax = libm::fabs(x);
        let mut acc = 0.0;
        for i in (0..=self.deg).rev() {
            acc = acc * ax + libm::fabs(self.c[i]);
        }
        acc
    }

    /// Value at the complex point `re + j im`, as `(re, im)`.
    pub fn eval_complex(&self, re: f64, im: f64) -> (f64, f64) {
        let (mut ar, mut ai) = (0.0, 0.0);
        for i in (0..=self.deg).rev() {
            let nr = ar * re - ai * im + self.c[i];
            let ni = ar * im + ai * re;
            ar = nr;
            ai = ni;
        }
        (ar, ai)
    }

    /// The derivative.
    pub fn derivative(&self) -> Poly {
        let mut d = Poly::ZERO;
        if self.deg == 0 {
            return d;
        }
        for i in 1..=self.deg {
            d.c[i - 1] = self.c[i] * i as f64;
        }
        d.deg = self.deg - 1;
        d.trim();
        d
    }

    /// The product, or `None` when the degree would exceed the capacity.
    pub fn mul(&self, other: &Poly) -> Option<Poly> {
        if self.deg + other.deg >= POLY_CAP {
            return None;
        }
        let mut p = Poly::ZERO;
        for i in 0..=self.deg {
            for j in 0..=other.deg {
                p.c[i + j] += self.c[i] * other.c[j];
            }
        }
        p.deg = self.deg + other.deg;
        p.trim();
        Some(p)
    }

    /// `self + k * other`.
    pub fn add_scaled(&self, other: &Poly, k: f64) -> Poly {
        let mut p = *self;
        let deg = self.deg.max(other.deg);
        for i in 0..=other.deg {
            p.c[i] += k * other.c[i];
        }
        p.deg = deg;
        p.trim();
        p
    }

    /// `x * self` (degree + 1), or `None` when full.
    pub fn shift_up(&self) -> Option<Poly> {
        if self.deg + 1 >= POLY_CAP {
            return None;
        }
        let mut p = Poly::ZERO;
        if self.is_zero() {
            return Some(p);
        }
        p.c[1..=self.deg + 1].copy_from_slice(&self.c[..=self.deg]);
        p.deg = self.deg + 1;
        Some(p)
    }

    /// Every coefficient multiplied by `k`.
    pub fn scale(&self, k: f64) -> Poly {
        let mut p = *self;
        for c in p.c.iter_mut() {
            *c *= k;
        }
        p.trim();
        p
    }

    /// The polynomial in `x = r y`: coefficient `i` multiplied by `r^i`.
    pub fn scale_argument(&self, r: f64) -> Poly {
        let mut p = *self;
        let mut ri = 1.0;
        for i in 0..=self.deg {
            p.c[i] *= ri;
            ri *= r;
        }
        p
    }

    /// Number of roots at `x = 0` (lowest exact-zero coefficients); 0 for the zero polynomial.
    pub fn zeros_at_origin(&self) -> usize {
        if self.is_zero() {
            return 0;
        }
        let mut k = 0;
        while k < self.deg && self.c[k] == 0.0 {
            k += 1;
        }
        k
    }

    /// Divides by `x^k` (drops the `k` lowest coefficients, which the caller knows are zero).
    pub fn divide_by_x_pow(&self, k: usize) -> Poly {
        if k == 0 {
            return *self;
        }
        let mut p = Poly::ZERO;
        if k > self.deg {
            return p;
        }
        let n = self.deg - k;
        p.c[..=n].copy_from_slice(&self.c[k..=self.deg]);
        p.deg = n;
        p
    }

    /// Fujiwara's bound: every complex root has modulus at most this (0 for constants).
    pub fn root_bound(&self) -> f64 {
        if self.deg == 0 {
            return 0.0;
        }
        let n = self.deg;
        let an = self.c[n];
        let mut b = 0.0_f64;
        for i in 1..=n {
            let mut a = libm::fabs(self.c[n - i] / an);
            if i == n {
                a *= 0.5;
            }
            let r = libm::pow(a, 1.0 / i as f64);
            if r > b {
                b = r;
            }
        }
        2.0 * b
    }

    /// Routh-Hurwitz classification of the roots. Coefficients within `1e-12` (relative to
    /// the row's largest entry) of zero in the first column count as zero, i.e. as a root on
    /// the imaginary axis or a degenerate case, never as strictly stable.
    pub fn hurwitz(&self) -> Hurwitz {
        let n = self.deg;
        if n == 0 {
            return Hurwitz::Strict;
        }
        if self.c[0] == 0.0 {
            return Hurwitz::RootAtOrigin;
        }
        // Rows of the Routh array in descending powers: r0 = [a_n, a_{n-2}, ...],
        // r1 = [a_{n-1}, a_{n-3}, ...].
        const W: usize = POLY_CAP / 2 + 2;
        let mut r0 = [0.0_f64; W];
        let mut r1 = [0.0_f64; W];
        for (j, slot) in r0.iter_mut().enumerate() {
            let k = 2 * j;
            if k <= n {
                *slot = self.c[n - k];
            }
        }
        for (j, slot) in r1.iter_mut().enumerate() {
            let k = 2 * j + 1;
            if k <= n {
                *slot = self.c[n - k];
            }
        }
        let mut sign_changes = 0usize;
        let mut prev_sign = r0[0] > 0.0;
        for _row in 1..=n {
            let scale = r1.iter().fold(0.0_f64, |m, x| m.max(libm::fabs(*x)));
            let scale0 = r0.iter().fold(0.0_f64, |m, x| m.max(libm::fabs(*x)));
            if libm::fabs(r1[0]) <= 1e-12 * scale.max(scale0) {
                return Hurwitz::Degenerate;
            }
            let sign = r1[0] > 0.0;
            if sign != prev_sign {
                sign_changes += 1;
            }
            prev_sign = sign;
            let mut next = [0.0_f64; W];
            for j in 0..W - 1 {
                next[j] = (r1[0] * r0[j + 1] - r0[0] * r1[j + 1]) / r1[0];
            }
            r0 = r1;
            r1 = next;
        }
        if sign_changes == 0 {
            Hurwitz::Strict
        } else {
            Hurwitz::RightHalfPlane(sign_changes)
        }
    }

    /// The real roots in `[lo, hi]`, written to `out` in increasing order; returns how many.
    /// Isolation by the roots of the derivative (recursively), then bisection to full
    /// precision. Multiple roots are reported once when the polynomial touches zero there
    /// only within rounding (a double root may be missed; callers that need a minimum use
    /// the critical points, i.e. the roots of the derivative).
    pub fn real_roots(&self, lo: f64, hi: f64, out: &mut [f64; POLY_CAP]) -> usize {
        if self.deg == 0 || lo.partial_cmp(&hi).is_none_or(|o| o.is_gt()) {
            return 0;
        }
        if self.deg == 1 {
            let r = -self.c[0] / self.c[1];
            if r >= lo && r <= hi {
                out[0] = r;
                return 1;
            }
            return 0;
        }
        let mut crit = [0.0; POLY_CAP];
        let nc = self.derivative().real_roots(lo, hi, &mut crit);
        let mut pts = [0.0; POLY_CAP + 2];
        pts[0] = lo;
        pts[1..=nc].copy_from_slice(&crit[..nc]);
        pts[nc + 1] = hi;
        let mut count = 0;
        for w in 0..=nc {
            let (mut a, mut b) = (pts[w], pts[w + 1]);
            let (mut fa, fb) = (self.eval(a), self.eval(b));
            if fa == 0.0 {
                if count == 0 || out[count - 1] != a {
                    out[count] = a;
                    count += 1;
                }
                continue;
            }
            if fb == 0.0 {
                if w == nc {
                    out[count] = b;
                    count += 1;
                }
                continue;
            }
            if (fa > 0.0) == (fb > 0.0) {
                continue;
            }
            for _ in 0..200 {
                let m = 0.5 * (a + b);
                if m <= a || m >= b {
                    break;
                }
                let fm = self.eval(m);
                if fm == 0.0 {
                    a = m;
                    b = m;
                    break;
                }
                if (fm > 0.0) == (fa > 0.0) {
                    a = m;
                    fa = fm;
                } else {
                    b = m;
                }
            }
            out[count] = 0.5 * (a + b);
            count += 1;
        }
        count
    }
}

/// Where the roots of a polynomial lie, by the Routh-Hurwitz test.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Hurwitz {
    /// Every root has a strictly negative real part.
    Strict,
    /// `x = 0` is a root.
    RootAtOrigin,
    /// This many roots (counted by sign changes) in the open right half-plane.
    RightHalfPlane(usize),
    /// A zero in the first column of the Routh array: roots on the imaginary axis (or a
    /// degenerate right-half-plane configuration). Not strictly stable in any case.
    Degenerate,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(c: &[f64]) -> Poly {
        Poly::from_ascending(c).unwrap()
    }

    #[test]
    fn routh_hurwitz_classifies_stable_unstable_and_axis_roots() {
        // (s+1)(s+2)(s+3) = s^3 + 6 s^2 + 11 s + 6
        assert_eq!(p(&[6.0, 11.0, 6.0, 1.0]).hurwitz(), Hurwitz::Strict);
        // (s-1)(s+2) = s^2 + s - 2
        assert_eq!(p(&[-2.0, 1.0, 1.0]).hurwitz(), Hurwitz::RightHalfPlane(1));
        // s^2 + 1
        assert_eq!(p(&[1.0, 0.0, 1.0]).hurwitz(), Hurwitz::Degenerate);
        // s (s + 1)
        assert_eq!(p(&[0.0, 1.0, 1.0]).hurwitz(), Hurwitz::RootAtOrigin);
        // (s^2 - 2 s + 5)(s + 3) = s^3 + s^2 - s + 15: two RHP roots
        assert_eq!(
            p(&[15.0, -1.0, 1.0, 1.0]).hurwitz(),
            Hurwitz::RightHalfPlane(2)
        );
        // (s^2 - s + 4)(s + 1) = s^3 + 3 s + 4: a zero coefficient, degenerate
        assert_eq!(p(&[4.0, 3.0, 0.0, 1.0]).hurwitz(), Hurwitz::Degenerate);
    }

    #[test]
    fn real_roots_of_a_quartic_are_found_in_order() {
        // (x-1)(x-2)(x-3)(x+4)
        let q = p(&[1.0, -2.0])
            .mul(&p(&[-2.0, 1.0]))
            .unwrap()
            .mul(&p(&[-3.0, 1.0]))
            .unwrap()
            .mul(&p(&[4.0, 1.0]))
            .unwrap();
        let mut out = [0.0; POLY_CAP];
        let n = q.real_roots(-10.0, 10.0, &mut out);
        assert_eq!(n, 4);
        for (r, e) in out[..4].iter().zip([-4.0, 0.5, 2.0, 3.0]) {
            // the first factor is 1 - 2x: root 0.5
            assert!((r - e).abs() < 1e-12, "{r} vs {e}");
        }
    }

    #[test]
    fn fujiwara_bound_contains_every_root() {
        // roots 1000 and 0.01
        let q = p(&[10.0, -1000.01, 1.0]);
        assert!(q.root_bound() >= 1000.0);
        assert!(q.root_bound() < 4000.0);
    }
}
