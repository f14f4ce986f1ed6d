//! Continuous single-input single-output LTI systems from transfer functions, in
//! controllable canonical state space, integrated with classical RK4.
//!
//! `G(s) = (b_m s^m + ... + b_0) / (a_n s^n + ... + a_0)`, coefficients in descending powers
//! of `s`, proper (`m <= n`). RK4 evaluates the input at the step's start, middle and end, so
//! a smooth input is integrated to fourth order and a held (ZOH) input exactly as such.

use crate::SimError;

/// A transfer function, coefficients in descending powers of `s`.
#[derive(Debug, Clone, PartialEq)]
pub struct TransferFunction {
    /// Numerator coefficients.
    pub num: Vec<f64>,
    /// Denominator coefficients.
    pub den: Vec<f64>,
}

impl TransferFunction {
    /// Builds and checks a transfer function; `key` names it in errors.
    pub fn new(num: Vec<f64>, den: Vec<f64>, key: &str) -> Result<Self, SimError> {
        let num = strip_leading_zeros(num);
        let den = strip_leading_zeros(den);
        if num.iter().chain(den.iter()).any(|c| !c.is_finite()) {
            return Err(SimError::scenario(key, "coefficients must be finite"));
        }
        if den.is_empty() {
            return Err(SimError::scenario(
                format!("{key}.den"),
                "the denominator must have a non-zero coefficient",
            ));
        }
        if num.len() > den.len() {
            return Err(SimError::scenario(
                format!("{key}.num"),
                "improper transfer function: numerator degree exceeds denominator degree",
            ));
        }
        Ok(Self { num, den })
    }

    /// Degree of the denominator (the system order).
    pub fn order(&self) -> usize {
        self.den.len() - 1
    }
}

fn strip_leading_zeros(mut c: Vec<f64>) -> Vec<f64> {
    while c.first() == Some(&0.0) {
        c.remove(0);
    }
    c
}

/// A continuous LTI system in controllable canonical form:
/// `x' = A x + B u`, `y = C x + D u`, with `x = [w, w', ..., w^(n-1)]` and
/// `a_n w^(n) + ... + a_0 w = u`.
#[derive(Debug, Clone, PartialEq)]
pub struct Lti {
    /// Monic denominator coefficients a_0/a_n, ..., a_{n-1}/a_n (ascending).
    a: Vec<f64>,
    /// Output weights on the state (ascending powers), after removing the direct term.
    c: Vec<f64>,
    /// Direct feedthrough.
    d: f64,
    /// Input weight 1 / a_n.
    gain: f64,
    x: Vec<f64>,
    k: [Vec<f64>; 4],
    tmp: Vec<f64>,
}

impl Lti {
    /// The realisation of `tf`, at rest.
    pub fn new(tf: &TransferFunction) -> Self {
        let n = tf.order();
        let an = tf.den[0];
        // w = u / D(s): w^(n) = (u - sum_i a_i w^(i)) / a_n; monic a'_i = a_i / a_n ascending.
        let a: Vec<f64> = (0..n).map(|i| tf.den[n - i] / an).collect();
        // y = N(s) w = sum_i b_i w^(i), numerator padded to n + 1 ascending coefficients.
        let mut b = vec![0.0; n + 1];
        for (i, &coef) in tf.num.iter().rev().enumerate() {
            b[i] = coef;
        }
        let gain = 1.0 / an;
        // Substituting w^(n) gives y = sum_{i<n} (b_i - b_n a'_i) x_i + b_n gain u.
        let d = b[n] * gain;
        let c: Vec<f64> = (0..n).map(|i| b[i] - b[n] * a[i]).collect();
        Self {
            a,
            c,
            d,
            gain,
            x: vec![0.0; n],
            k: [vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]],
            tmp: vec![0.0; n],
        }
    }

    /// System order.
    pub fn order(&self) -> usize {
        self.x.len()
    }

    /// State vector `[w, w', ...]`.
    pub fn state(&self) -> &[f64] {
        &self.x
    }

    /// Overwrites the state (e.g. to start away from rest).
    pub fn set_state(&mut self, x: &[f64]) {
        self.x.copy_from_slice(x);
    }

    /// Highest derivative `w^(n)` for the given state and input.
    fn top_derivative(a: &[f64], gain: f64, x: &[f64], u: f64) -> f64 {
        let mut s = gain * u;
        for (ai, xi) in a.iter().zip(x) {
            s -= ai * xi;
        }
        s
    }

    fn derivative(a: &[f64], gain: f64, x: &[f64], u: f64, out: &mut [f64]) {
        let n = x.len();
        for i in 0..n.saturating_sub(1) {
            out[i] = x[i + 1];
        }
        if n > 0 {
            out[n - 1] = Self::top_derivative(a, gain, x, u);
        }
    }

    /// Output `y = C x + D u` for input `u`.
    pub fn output(&self, u: f64) -> f64 {
        let mut y = self.d * u;
        for (ci, xi) in self.c.iter().zip(&self.x) {
            y += ci * xi;
        }
        y
    }

    /// `w^(n)` now, for input `u` (the n-th derivative of the canonical variable).
    pub fn top(&self, u: f64) -> f64 {
        Self::top_derivative(&self.a, self.gain, &self.x, u)
    }

    /// One RK4 step of length `h` (s) with input `u(tau)` for tau in [0, h].
    pub fn step(&mut self, h: f64, u: impl Fn(f64) -> f64) {
        let n = self.x.len();
        if n == 0 {
            return;
        }
        let (u0, um, u1) = (u(0.0), u(0.5 * h), u(h));
        let [k1, k2, k3, k4] = &mut self.k;
        Self::derivative(&self.a, self.gain, &self.x, u0, k1);
        for i in 0..n {
            self.tmp[i] = self.x[i] + 0.5 * h * k1[i];
        }
        Self::derivative(&self.a, self.gain, &self.tmp, um, k2);
        for i in 0..n {
            self.tmp[i] = self.x[i] + 0.5 * h * k2[i];
        }
        Self::derivative(&self.a, self.gain, &self.tmp, um, k3);
        for i in 0..n {
            self.tmp[i] = self.x[i] + h * k3[i];
        }
        Self::derivative(&self.a, self.gain, &self.tmp, u1, k4);
        for i in 0..n {
            self.x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_order_step_response_matches_the_closed_form() {
        // 1/(2s+2): y(t) = 0.5 (1 - e^{-t}) for a unit step.
        let tf = TransferFunction::new(vec![1.0], vec![2.0, 2.0], "g").unwrap();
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
        let tf = TransferFunction::new(vec![1.0, 3.0], vec![1.0, 3.0, 2.0], "g").unwrap();
        let mut g = Lti::new(&tf);
        for _ in 0..1500 {
            g.step(1e-3, |_| 1.0);
        }
        let t = 1.5f64;
        let exact = 1.5 - 2.0 * (-t).exp() + 0.5 * (-2.0 * t).exp();
        assert!((g.output(1.0) - exact).abs() < 1e-10);
        // Biproper: (2s + 1)/(s + 1) = 2 - 1/(s+1); at rest y = 2u.
        let tf = TransferFunction::new(vec![2.0, 1.0], vec![1.0, 1.0], "g").unwrap();
        assert_eq!(Lti::new(&tf).output(1.0), 2.0);
    }

    #[test]
    fn sinusoidal_input_is_fourth_order_accurate() {
        // 1/(s+8) driven by sin(t): steady amplitude 1/sqrt(65).
        let tf = TransferFunction::new(vec![1.0], vec![1.0, 8.0], "g").unwrap();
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
        let e = TransferFunction::new(vec![1.0, 0.0, 0.0], vec![1.0, 1.0], "master").unwrap_err();
        assert_eq!(e.key().as_deref(), Some("master.num"));
        let e = TransferFunction::new(vec![1.0], vec![0.0], "limb").unwrap_err();
        assert_eq!(e.key().as_deref(), Some("limb.den"));
    }
}
