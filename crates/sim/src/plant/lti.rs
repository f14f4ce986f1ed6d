//! Continuous single-input single-output LTI systems from transfer functions, in
//! controllable canonical state space, integrated with classical RK4.
//!
//! `G(s) = (b_m s^m + ... + b_0) / (a_n s^n + ... + a_0)`, coefficients in descending powers
//! of `s`, proper (`m <= n`). RK4 evaluates the input at the step's start, middle and end, so
//! a smooth input is integrated to fourth order and a held (ZOH) input exactly as such.

use telerehab_core::stability::{MAX_ORDER, TfError, TransferFunction};

use crate::SimError;

/// Core's transfer function from coefficients in descending powers of `s`, with the
/// refusals a simulated plant needs; `key` names it in errors (`key.num`, `key.den`).
///
/// Refused: an empty or all-zero numerator or denominator, a NaN or infinite coefficient
/// (at `key`), an order above core's [`MAX_ORDER`] and an improper function (numerator
/// degree above the denominator's, at `key.num`). Leading zeros are dropped; common factors
/// `s^k` cancel (core's rule).
pub fn transfer_function(
    num: &[f64],
    den: &[f64],
    key: &str,
) -> Result<TransferFunction, SimError> {
    let nonzero = |c: &[f64]| c.iter().any(|&x| x != 0.0);
    if num.iter().chain(den).any(|c| !c.is_finite()) {
        return Err(SimError::scenario(key, "coefficients must be finite"));
    }
    if !nonzero(den) {
        return Err(SimError::scenario(
            format!("{key}.den"),
            "the denominator must have a non-zero coefficient",
        ));
    }
    if !nonzero(num) {
        return Err(SimError::scenario(
            format!("{key}.num"),
            "the numerator must have a non-zero coefficient",
        ));
    }
    let tf = TransferFunction::new(num, den).map_err(|e| match e {
        TfError::OrderTooHigh { which, .. } => SimError::scenario(
            format!("{key}.{which}"),
            format!("order above the supported {MAX_ORDER}"),
        ),
        TfError::Empty(which) | TfError::NonFinite(which) => {
            SimError::scenario(format!("{key}.{which}"), e.to_string())
        }
        TfError::ZeroDenominator => SimError::scenario(format!("{key}.den"), e.to_string()),
    })?;
    if !tf.is_proper() {
        return Err(SimError::scenario(
            format!("{key}.num"),
            "improper transfer function: numerator degree exceeds denominator degree",
        ));
    }
    Ok(tf)
}

type State = [f64; MAX_ORDER];

/// A continuous LTI system in controllable canonical form:
/// `x' = A x + B u`, `y = C x + D u`, with `x = [w, w', ..., w^(n-1)]` and
/// `a_n w^(n) + ... + a_0 w = u`. Fixed-size storage: stepping never allocates.
#[derive(Debug, Clone, PartialEq)]
pub struct Lti {
    n: usize,
    /// Monic denominator coefficients a_0/a_n, ..., a_{n-1}/a_n (ascending).
    a: State,
    /// Output weights on the state (ascending powers), after removing the direct term.
    c: State,
    /// Direct feedthrough.
    d: f64,
    /// Input weight 1 / a_n.
    gain: f64,
    x: State,
}

impl Lti {
    /// The realisation of `tf`, at rest. `tf` must be proper (as [`transfer_function`]
    /// checks); numerator terms above the order are ignored.
    pub fn new(tf: &TransferFunction) -> Self {
        debug_assert!(tf.is_proper(), "Lti::new needs a proper transfer function");
        let (num, den) = (tf.num(), tf.den());
        let n = tf.order().min(MAX_ORDER);
        let an = den.coeff(n);
        let mut a = [0.0; MAX_ORDER];
        // w = u / D(s): w^(n) = (u - sum_i a_i w^(i)) / a_n; monic a'_i = a_i / a_n ascending.
        for (i, ai) in a.iter_mut().enumerate().take(n) {
            *ai = den.coeff(i) / an;
        }
        // y = N(s) w = sum_i b_i w^(i), numerator padded to n + 1 ascending coefficients.
        let mut b = [0.0; MAX_ORDER + 1];
        for (i, &coef) in num.coeffs().iter().enumerate().take(n + 1) {
            b[i] = coef;
        }
        let gain = 1.0 / an;
        // Substituting w^(n) gives y = sum_{i<n} (b_i - b_n a'_i) x_i + b_n gain u.
        let d = b[n] * gain;
        let mut c = [0.0; MAX_ORDER];
        for i in 0..n {
            c[i] = b[i] - b[n] * a[i];
        }
        Self {
            n,
            a,
            c,
            d,
            gain,
            x: [0.0; MAX_ORDER],
        }
    }

    /// System order.
    pub fn order(&self) -> usize {
        self.n
    }

    /// State vector `[w, w', ...]`.
    pub fn state(&self) -> &[f64] {
        &self.x[..self.n]
    }

    /// Overwrites the state (e.g. to start away from rest); extra values are ignored.
    pub fn set_state(&mut self, x: &[f64]) {
        for (dst, src) in self.x.iter_mut().zip(x).take(self.n) {
            *dst = *src;
        }
    }

    /// Highest derivative `w^(n)` for state `x` and input `u`.
    #[inline]
    fn top_derivative(&self, x: &State, u: f64) -> f64 {
        let mut s = self.gain * u;
        for (ai, xi) in self.a.iter().zip(x).take(self.n) {
            s -= ai * xi;
        }
        s
    }

    /// Output `y = C x + D u` for input `u`.
    pub fn output(&self, u: f64) -> f64 {
        let mut y = self.d * u;
        for (ci, xi) in self.c.iter().zip(&self.x).take(self.n) {
            y += ci * xi;
        }
        y
    }

    /// `w^(n)` now, for input `u` (the n-th derivative of the canonical variable).
    pub fn top(&self, u: f64) -> f64 {
        self.top_derivative(&self.x, u)
    }

    /// One RK4 step of length `h` (s) with the input at the step's start, middle and end.
    #[inline]
    pub fn step_with(&mut self, h: f64, u0: f64, um: f64, u1: f64) {
        // Monomorphic loops for the common low orders; the general path covers the rest.
        match self.n {
            0 => {}
            1 => self.rk4::<1>(h, u0, um, u1),
            2 => self.rk4::<2>(h, u0, um, u1),
            3 => self.rk4::<3>(h, u0, um, u1),
            4 => self.rk4::<4>(h, u0, um, u1),
            _ => self.rk4::<MAX_ORDER>(h, u0, um, u1),
        }
    }

    /// RK4 over the first `K` state components (`K >= n`; components past `n` stay zero).
    #[inline]
    fn rk4<const K: usize>(&mut self, h: f64, u0: f64, um: f64, u1: f64) {
        let n = self.n;
        let mut x = [0.0; K];
        x.copy_from_slice(&self.x[..K]);
        let (a, gain) = (&self.a, self.gain);
        let f = |x: &[f64; K], u: f64| {
            let mut d = [0.0; K];
            let mut top = gain * u;
            for i in 0..n {
                top -= a[i] * x[i];
            }
            d[..n - 1].copy_from_slice(&x[1..n]);
            d[n - 1] = top;
            d
        };
        let add = |x: &[f64; K], k: &[f64; K], s: f64| {
            let mut o = *x;
            for (oi, ki) in o.iter_mut().zip(k) {
                *oi += s * ki;
            }
            o
        };
        let k1 = f(&x, u0);
        let k2 = f(&add(&x, &k1, 0.5 * h), um);
        let k3 = f(&add(&x, &k2, 0.5 * h), um);
        let k4 = f(&add(&x, &k3, h), u1);
        for i in 0..K {
            x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
        self.x[..K].copy_from_slice(&x);
    }

    /// One RK4 step of length `h` (s) with input `u(tau)` for tau in [0, h].
    pub fn step(&mut self, h: f64, u: impl Fn(f64) -> f64) {
        self.step_with(h, u(0.0), u(0.5 * h), u(h));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_order_step_response_matches_the_closed_form() {
        // 1/(2s+2): y(t) = 0.5 (1 - e^{-t}) for a unit step.
        let tf = transfer_function(&[1.0], &[2.0, 2.0], "g").unwrap();
        let mut g = Lti::new(&tf);
        let h = 1e-3;
        for _ in 0..2000 {
            g.step(h, |_| 1.0);
        }
        let exact = 0.5 * (1.0 - (-2.0f64).exp());
        assert!((g.output(1.0) - exact).abs() < 1e-10);
    }

    #[test]
    fn second_order_with_numerator_and_feedthrough() {
        // (s + 3)/(s^2 + 3 s + 2) = 2/(s+1) - 1/(s+2); unit step: 1.5 - 2e^{-t} + 0.5 e^{-2t}
        let tf = transfer_function(&[1.0, 3.0], &[1.0, 3.0, 2.0], "g").unwrap();
        let mut g = Lti::new(&tf);
        for _ in 0..1500 {
            g.step(1e-3, |_| 1.0);
        }
        let t = 1.5f64;
        let exact = 1.5 - 2.0 * (-t).exp() + 0.5 * (-2.0 * t).exp();
        assert!((g.output(1.0) - exact).abs() < 1e-10);
        // Biproper: (2s + 1)/(s + 1) = 2 - 1/(s+1); at rest y = 2u.
        let tf = transfer_function(&[2.0, 1.0], &[1.0, 1.0], "g").unwrap();
        assert_eq!(Lti::new(&tf).output(1.0), 2.0);
    }

    #[test]
    fn sinusoidal_input_is_fourth_order_accurate() {
        // 1/(s+8) driven by sin(t): steady amplitude 1/sqrt(65).
        let tf = transfer_function(&[1.0], &[1.0, 8.0], "g").unwrap();
        let mut g = Lti::new(&tf);
        let h = 1e-3;
        let mut peak: f64 = 0.0;
        for k in 0..40000 {
            let t0 = k as f64 * h;
            g.step(h, |tau| (t0 + tau).sin());
            if k > 20000 {
                peak = peak.max(g.output(0.0).abs());
            }
        }
        assert!((peak - 1.0 / 65f64.sqrt()).abs() < 1e-6);
    }

    #[test]
    fn improper_or_empty_tf_is_refused_with_its_key() {
        let e = transfer_function(&[1.0, 0.0, 0.0], &[1.0, 1.0], "master").unwrap_err();
        assert_eq!(e.key().as_deref(), Some("master.num"));
        let e = transfer_function(&[1.0], &[0.0], "limb").unwrap_err();
        assert_eq!(e.key().as_deref(), Some("limb.den"));
        for num in [&[][..], &[0.0], &[0.0, 0.0]] {
            let e = transfer_function(num, &[1.0, 8.0], "limb").unwrap_err();
            assert_eq!(e.key().as_deref(), Some("limb.num"));
        }
    }
}
