//! The nonlinear disturbance observer (NDOB) of \[lar\] appendix, eqs. (A.1)-(A.8), in the
//! discrete form of the \[lar\] spec sec. 6.4.
//!
//! Conventions: the robot model `M^_s theta'' + N^_s = tau_s + tau_p + tau_d` (eqs. 33-36),
//! `u = tau_s + tau_p` the total applied torque (N m; `tau_p = J_s^T f_p` measured), `tau_d`
//! the lumped disturbance (model errors, friction).
//!
//! Continuous (A.1): `z' = -L z + L (N^ - u - Y theta')`, `tau^_d = z + Y theta'`,
//! `L = Y M^^-1`, `Y = y I`, `y = (zeta + 2 beta sigma2) / 2` (A.8), so that
//! `tau^_d' = L (tau_d - tau^_d)` (A.2).
//!
//! Discrete ([`Discretisation::ZohExact`], default): with `E = expm(-L dt)`,
//! `Y_d = (I - E) M^ / dt`, `w_k` the backward-difference velocity and
//! `tbar_k-1 = (u_k-1 + u_k-2) / 2`:
//! `z_k = E z_k-1 + (I - E)(N^ - tbar_k-1 - Y_d w_k-1)`, `tau^_d,k = z_k + Y_d w_k`. It is exact
//! for a rigid body under zero-order-held torque with sampled angles (a perfect model and no
//! disturbance estimate zero) and tends to (A.1) as `dt -> 0`.
//! [`Discretisation::Naive`] (for comparison only): forward Euler of (A.1) with `Y` itself,
//! `z_k = z_k-1 + dt L (N^ - u_k-1 - Y w_k-1 - z_k-1)`; it invents a disturbance on a perfect
//! model at 1 kHz.
//!
//! Use per sample: [`Ndob::estimate`] (before the torque is computed), then [`Ndob::applied`]
//! with the total torque `u_k` that was applied.

use nalgebra::{SMatrix, SVector};

use crate::error::{ConfigError, check_positive, check_range};

/// How (A.1) is discretised.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Discretisation {
    /// The spec's sec. 6.4 form (exact for a rigid body under ZOH torque).
    #[default]
    ZohExact,
    /// Forward Euler of (A.1) with `Y` over the last interval.
    Naive,
}

/// Validated observer parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NdobConfig {
    y: f64,
    dt: f64,
    discretisation: Discretisation,
}

impl NdobConfig {
    /// `y` the gain of `Y = y I` (kg m^2/s, > 0) and the sample period `dt` (s).
    pub fn new(y: f64, dt: f64) -> Result<Self, ConfigError> {
        check_positive("y", y)?;
        check_range("y", y, 0.0, 1e9)?;
        check_positive("dt", dt)?;
        Ok(Self {
            y,
            dt,
            discretisation: Discretisation::ZohExact,
        })
    }

    /// From the bounds of (A.7)-(A.8): `zeta >= ||dM^/dt||`, `beta` the convergence rate
    /// (1/s), `sigma2 >= lambda_max(M^)`: `y = (zeta + 2 beta sigma2) / 2`.
    pub fn from_bounds(zeta: f64, beta: f64, sigma2: f64, dt: f64) -> Result<Self, ConfigError> {
        check_range("zeta", zeta, 0.0, 1e9)?;
        check_positive("beta", beta)?;
        check_positive("sigma2", sigma2)?;
        // [lar] eq. (A.8)
        Self::new((zeta + 2.0 * beta * sigma2) / 2.0, dt)
    }

    /// The same observer with another discretisation.
    pub fn with_discretisation(mut self, d: Discretisation) -> Self {
        self.discretisation = d;
        self
    }

    /// The gain `y`.
    pub fn y(&self) -> f64 {
        self.y
    }
    /// The sample period (s).
    pub fn dt(&self) -> f64 {
        self.dt
    }
}

/// `expm(a)` by scaling and squaring with a degree-12 Taylor series (small `N`, no heap).
pub fn expm<const N: usize>(a: &SMatrix<f64, N, N>) -> SMatrix<f64, N, N> {
    let mut norm: f64 = 0.0;
    for j in 0..N {
        let mut s = 0.0;
        for i in 0..N {
            s += libm::fabs(a[(i, j)]);
        }
        norm = norm.max(s);
    }
    let squarings = squarings(norm);
    // `libm::pow(2.0, squarings as f64)`, which is exact for these exponents (test
    // `the_integer_squarings_give_the_bits_of_the_libm_ones`): the power of two built from
    // its exponent bits (issue 17: pow, log2 and ceil were a quarter of a replay step).
    let b = a / f64::from_bits((1023 + u64::from(squarings)) << 52);
    let mut term = SMatrix::<f64, N, N>::identity();
    let mut sum = term;
    for k in 1..=12 {
        term = term * b / k as f64;
        sum += term;
    }
    for _ in 0..squarings {
        sum = sum * sum;
    }
    sum
}

/// The squarings of [`expm`] for the 1-norm `norm`: `min(ceil(log2(norm / 0.5)), 60)` for
/// `norm > 0.5`, else 0, as libm computes it. `x = norm / 0.5 = 2^e (1 + f)`: an exact power
/// of two has the exact logarithm `e`; for `f >= 2^-40` the logarithm lies at least
/// `1.3e-12` above `e` and below `e + 1`, far outside libm's rounding error, so its ceiling
/// is `e + 1`; `e >= 60` saturates. Only `0 < f < 2^-40` still asks libm.
#[inline]
fn squarings(norm: f64) -> u32 {
    // NaN and norms up to 0.5: no squaring (the former `if norm > 0.5`).
    if norm.partial_cmp(&0.5) != Some(core::cmp::Ordering::Greater) {
        return 0;
    }
    let x = norm / 0.5;
    let bits = x.to_bits();
    // x > 1 (a normal number or +inf): the biased exponent is >= 1023.
    let e = (bits >> 52) as i64 - 1023;
    let f = bits & ((1u64 << 52) - 1);
    if e >= 60 {
        60
    } else if f == 0 {
        e as u32
    } else if f >= 1 << 12 {
        e as u32 + 1
    } else {
        squarings_libm(norm)
    }
}

/// [`squarings`] by libm's logarithm (the former code).
#[cold]
#[inline(never)]
fn squarings_libm(norm: f64) -> u32 {
    let mut squarings = 0u32;
    if norm > 0.5 {
        squarings = (libm::ceil(libm::log2(norm / 0.5)) as u32).min(60);
    }
    squarings
}

/// The observer's state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ndob<const N: usize> {
    cfg: NdobConfig,
    z: SVector<f64, N>,
    w_prev: SVector<f64, N>,
    u1: SVector<f64, N>,
    u2: SVector<f64, N>,
    started: bool,
    tau_hat: SVector<f64, N>,
}

impl<const N: usize> Ndob<N> {
    /// A fresh observer (estimate 0).
    pub fn new(cfg: NdobConfig) -> Self {
        Self {
            cfg,
            z: SVector::zeros(),
            w_prev: SVector::zeros(),
            u1: SVector::zeros(),
            u2: SVector::zeros(),
            started: false,
            tau_hat: SVector::zeros(),
        }
    }

    /// The configuration.
    pub fn config(&self) -> &NdobConfig {
        &self.cfg
    }

    /// The last estimate `tau^_d` (N m).
    pub fn estimate_value(&self) -> SVector<f64, N> {
        self.tau_hat
    }

    /// `E = expm(-L dt)` and `Y_d` for the model inertia `m_hat`; `None` when `m_hat` is singular.
    fn discrete(
        &self,
        m_hat: &SMatrix<f64, N, N>,
    ) -> Option<(SMatrix<f64, N, N>, SMatrix<f64, N, N>)> {
        let m_inv = m_hat.try_inverse()?;
        // [lar] eq. (A.4)-(A.5): L = Y M^^-1
        let l = m_inv * self.cfg.y;
        let e = expm(&(-l * self.cfg.dt));
        let y_d = (SMatrix::<f64, N, N>::identity() - e) * m_hat / self.cfg.dt;
        Some((e, y_d))
    }

    /// The estimate `tau^_d,k` (N m) from the model inertia `m_hat` (kg m^2), the model's
    /// `n_hat` (N m) and the backward-difference joint velocity `w` (rad/s) of this sample.
    /// Returns `None` (and keeps the state) for non-finite input or a singular `m_hat`.
    pub fn estimate(
        &mut self,
        m_hat: &SMatrix<f64, N, N>,
        n_hat: &SVector<f64, N>,
        w: &SVector<f64, N>,
    ) -> Option<SVector<f64, N>> {
        let finite = m_hat
            .iter()
            .chain(n_hat.iter())
            .chain(w.iter())
            .all(|x| x.is_finite());
        if !finite {
            return None;
        }
        let eye = SMatrix::<f64, N, N>::identity();
        match self.cfg.discretisation {
            Discretisation::ZohExact => {
                let (e, y_d) = self.discrete(m_hat)?;
                if !self.started {
                    self.z = -(y_d * w);
                    self.started = true;
                } else {
                    let tbar = (self.u1 + self.u2) * 0.5;
                    // [lar] spec eq. of sec. 6.4
                    self.z = e * self.z + (eye - e) * (n_hat - tbar - y_d * self.w_prev);
                }
                self.tau_hat = self.z + y_d * w;
            }
            Discretisation::Naive => {
                let m_inv = m_hat.try_inverse()?;
                let y = self.cfg.y;
                if !self.started {
                    self.z = -(w * y);
                    self.started = true;
                } else {
                    // forward Euler of (A.1) over the last interval: its velocity and torque
                    let l = m_inv * y;
                    self.z += l * (n_hat - self.u1 - self.w_prev * y - self.z) * self.cfg.dt;
                }
                self.tau_hat = self.z + w * y;
            }
        }
        self.w_prev = *w;
        Some(self.tau_hat)
    }

    /// Records the total torque `u_k = tau_s + J^T f_p` (N m) applied after the last estimate.
    /// Non-finite torque is recorded as zero.
    pub fn applied(&mut self, u: &SVector<f64, N>) {
        let u = if u.iter().all(|x| x.is_finite()) {
            *u
        } else {
            SVector::zeros()
        };
        self.u2 = self.u1;
        self.u1 = u;
    }

    /// Back to a fresh observer.
    pub fn reset(&mut self) {
        *self = Self::new(self.cfg);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix1, Matrix2, Vector1, Vector2};

    /// A rigid body `M theta'' = u + d` under zero-order-held `u + d`, exactly integrated.
    struct Rigid<const N: usize> {
        m_inv: SMatrix<f64, N, N>,
        theta: SVector<f64, N>,
        omega: SVector<f64, N>,
    }
    impl<const N: usize> Rigid<N> {
        fn step(&mut self, torque: SVector<f64, N>, dt: f64) {
            let a = self.m_inv * torque;
            self.theta += self.omega * dt + a * (0.5 * dt * dt);
            self.omega += a * dt;
        }
    }

    #[test]
    fn expm_of_a_diagonal_and_a_rotation() {
        let e = expm(&Matrix2::new(-3.0, 0.0, 0.0, 0.5));
        assert!((e[(0, 0)] - libm::exp(-3.0)).abs() < 1e-13);
        assert!((e[(1, 1)] - libm::exp(0.5)).abs() < 1e-13);
        let r = expm(&Matrix2::new(0.0, -2.0, 2.0, 0.0));
        assert!((r[(0, 0)] - libm::cos(2.0)).abs() < 1e-12);
        assert!((r[(1, 0)] - libm::sin(2.0)).abs() < 1e-12);
    }

    #[test]
    fn perfect_model_without_disturbance_estimates_zero() {
        let dt = 1e-3;
        let m = Matrix2::new(1.35, 0.086, 0.086, 0.086);
        let cfg = NdobConfig::from_bounds(10.0, 50.0, 10.0, dt).unwrap();
        let mut ob = Ndob::<2>::new(cfg);
        let mut body = Rigid {
            m_inv: m.try_inverse().unwrap(),
            theta: Vector2::zeros(),
            omega: Vector2::zeros(),
        };
        let mut prev = body.theta;
        let mut worst: f64 = 0.0;
        for k in 0..3000 {
            let w = (body.theta - prev) / dt;
            let t = k as f64 * dt;
            let est = ob.estimate(&m, &Vector2::zeros(), &w).unwrap();
            if k > 1 {
                worst = worst.max(est.amax());
            }
            let u = Vector2::new(3.0 * libm::sin(7.0 * t), -2.0 * libm::cos(3.0 * t) + 1.0);
            ob.applied(&u);
            prev = body.theta;
            body.step(u, dt);
        }
        assert!(worst < 1e-9, "{worst}");
    }

    #[test]
    fn a_constant_disturbance_is_estimated_within_one_percent_after_5_over_beta() {
        let dt = 1e-3;
        let beta = 100.0;
        let m = 0.15;
        let cfg = NdobConfig::from_bounds(0.0, beta, m, dt).unwrap();
        let mut ob = Ndob::<1>::new(cfg);
        let mut body = Rigid {
            m_inv: Matrix1::new(1.0 / m),
            theta: Vector1::zeros(),
            omega: Vector1::zeros(),
        };
        let mut prev = body.theta;
        let d = 9.0;
        let k_on = 100;
        let k_check = k_on + libm::ceil(5.0 / beta / dt) as usize;
        for k in 0..=k_check {
            let w = (body.theta - prev) / dt;
            let est = ob
                .estimate(&Matrix1::new(m), &Vector1::zeros(), &w)
                .unwrap();
            // Cancel the estimate (as the law does) so the body stays near rest.
            let u = -est;
            ob.applied(&u);
            prev = body.theta;
            let dist = if k >= k_on { d } else { 0.0 };
            body.step(u + Vector1::new(dist), dt);
            if k == k_check {
                assert!((est[0] / d - 1.0).abs() < 0.01, "{}", est[0]);
            }
        }
    }

    #[test]
    fn sign_error_in_the_torque_makes_the_estimate_wrong() {
        // Wrong implementation: recording -u instead of u. The estimate is then 2u, not 0.
        let dt = 1e-3;
        let m = 0.15;
        let mut ob = Ndob::<1>::new(NdobConfig::from_bounds(0.0, 1050.0, m, dt).unwrap());
        let mut body = Rigid {
            m_inv: Matrix1::new(1.0 / m),
            theta: Vector1::zeros(),
            omega: Vector1::zeros(),
        };
        let mut prev = body.theta;
        let mut est = Vector1::zeros();
        for _ in 0..200 {
            let w = (body.theta - prev) / dt;
            est = ob
                .estimate(&Matrix1::new(m), &Vector1::zeros(), &w)
                .unwrap();
            let u = Vector1::new(1.0);
            ob.applied(&(-u));
            prev = body.theta;
            body.step(u, dt);
        }
        assert!((est[0] - 2.0).abs() < 1e-6, "{}", est[0]);
    }

    #[test]
    fn bad_input_and_config() {
        let mut ob = Ndob::<1>::new(NdobConfig::new(157.5, 1e-3).unwrap());
        assert!(
            ob.estimate(
                &Matrix1::new(0.15),
                &Vector1::zeros(),
                &Vector1::new(f64::NAN)
            )
            .is_none()
        );
        assert!(
            ob.estimate(&Matrix1::new(0.0), &Vector1::zeros(), &Vector1::zeros())
                .is_none()
        );
        assert!(NdobConfig::new(-1.0, 1e-3).is_err());
        assert_eq!(
            NdobConfig::from_bounds(0.0, 1050.0, 0.15, 1e-3)
                .unwrap()
                .y(),
            157.5
        );
    }

    /// Issue 17's integer squarings of `expm` against libm's `ceil(log2(.))` and `pow(2, .)`
    /// (the former code): every exponent from 2^-2 to 2^70 with mantissas at and around the
    /// 2^-40 threshold, the smallest and largest, pseudo-random ones, NaN, infinities and
    /// zero; and the scale factor `pow(2, s)` for every `s <= 60`. Fails, e.g., with the
    /// threshold at `f >= 1` (x = 2^4 (1 + 2^-52): libm's log2 rounds to 4, not above it).
    #[test]
    fn the_integer_squarings_give_the_bits_of_the_libm_ones() {
        for s in 0..=60u32 {
            assert_eq!(
                libm::pow(2.0, s as f64).to_bits(),
                f64::from_bits((1023 + u64::from(s)) << 52).to_bits(),
                "2^{s}"
            );
        }
        let mut x = 0x2545_f491_4f6c_dd1d_u64;
        let mut rnd = move || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            x
        };
        let check = |norm: f64| {
            assert_eq!(squarings(norm), squarings_libm(norm), "{norm:e}");
        };
        for &v in &[
            0.0,
            -0.0,
            0.5,
            -1.0,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::MAX,
        ] {
            check(v);
        }
        for e in -2i64..=70 {
            let base = ((e + 1023) as u64) << 52;
            let at = |m: u64| check(f64::from_bits(base | (m & ((1 << 52) - 1))));
            for m in [0u64, 1, 2, 3, (1 << 52) - 1, (1 << 52) - 2] {
                at(m);
            }
            for k in 0..64u64 {
                for m in [(1 << 12) - 1 - k, (1 << 12) + k, 1 + k, k << 40] {
                    at(m);
                }
            }
            for _ in 0..2000 {
                let r = rnd();
                at(r);
                at(r & ((1 << 14) - 1));
            }
        }
        for _ in 0..200_000 {
            check(f64::from_bits(rnd() & !(1 << 63)));
        }
    }
}

#[cfg(test)]
mod naive_tests {
    use super::*;
    use nalgebra::{Matrix1, Vector1};

    #[test]
    fn the_naive_form_invents_a_disturbance_on_a_perfect_model() {
        let dt = 1e-3;
        let m = 0.15;
        let exact = NdobConfig::from_bounds(0.0, 1050.0, m, dt).unwrap();
        let naive = exact.with_discretisation(Discretisation::Naive);
        let (mut a, mut b) = (Ndob::<1>::new(exact), Ndob::<1>::new(naive));
        let (mut th, mut w, mut prev) = (0.0f64, 0.0f64, 0.0f64);
        let (mut ea, mut eb) = (0.0f64, 0.0f64);
        for k in 0..500 {
            let wq = (th - prev) / dt;
            let ta = a
                .estimate(&Matrix1::new(m), &Vector1::zeros(), &Vector1::new(wq))
                .unwrap();
            let tb = b
                .estimate(&Matrix1::new(m), &Vector1::zeros(), &Vector1::new(wq))
                .unwrap();
            ea = ea.max(ta[0].abs());
            eb = eb.max(tb[0].abs());
            let u = (k as f64 * 0.02).sin();
            a.applied(&Vector1::new(u));
            b.applied(&Vector1::new(u));
            prev = th;
            th += w * dt + u / m * dt * dt / 2.0;
            w += u / m * dt;
        }
        assert!(ea < 1e-9, "{ea}");
        assert!(eb > 1e-3, "{eb}");
    }
}
