//! The assist-as-needed reference impedance model, \[aan\] eqs. (1), (2) and (11).
//!
//! Conventions (\[aan\] sec. 3, after eq. 4; the `adaptive` family's module doc):
//! - `f_pa` (N) is the force the patient applies to the master's handle;
//! - `f_th` (N) is the force the slave applies to the therapist; the therapist applies
//!   `F_h = -f_th` to the slave's handle (what a handle sensor reads);
//! - the model's input is `f_pa - alpha_f f_th,Map = f_pa + alpha_f F_h,Map`: a push by
//!   either person moves the admitted deviation in the direction of the push.
//!
//! The state is the admitted deviation `e = x_des_m - x_tar` (m) and its rate:
//!
//! ```text
//! m_des e_dd + c_des e_d + k_des e = f_pa - alpha_f f_th,Map        [aan] eq. (2)
//! x_des_m = x_tar + e,  xd_des_m = xd_tar + e_d,  xdd_des_m = xdd_tar + e_dd   (eq. 11)
//! ```
//!
//! integrated by semi-implicit Euler (`e_d += dt e_dd; e += dt e_d`), the deviation and not
//! `x_des_m`, so the target's acceleration never enters the integrator. With positive
//! `(k, c, m)` the model is a stable second-order low-pass `1 / (m s^2 + c s + k)` from force
//! to deviation: a natural frequency `sqrt(k / m)` below the 3-6 Hz tremor band filters the
//! tremor out of both robots' motion, one above it reflects the tremor to the therapist
//! (\[aan\] sec. 2.4).

use nalgebra::SVector;

use crate::error::{ConfigError, check_positive, check_range};

/// Largest accepted impedance parameter (N/m, N s/m, kg) and scaling factor.
pub const MAX_IMPEDANCE: f64 = 1.0e6;

/// Validated parameters of the reference impedance model (per axis, diagonal).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReferenceImpedanceConfig<const N: usize> {
    dt: f64,
    m: SVector<f64, N>,
    c: SVector<f64, N>,
    k: SVector<f64, N>,
    alpha_f: f64,
}

impl<const N: usize> ReferenceImpedanceConfig<N> {
    /// Isotropic model: `m` (kg), `c` (N s/m), `k` (N/m) on every axis, the therapist's force
    /// scale `alpha_f` (1, eq. 1) and the sample period `dt` (s). Each must be finite and
    /// positive; the error names `m_des`, `c_des`, `k_des`, `alpha_f` or `dt`.
    pub fn new(dt: f64, m: f64, c: f64, k: f64, alpha_f: f64) -> Result<Self, ConfigError> {
        Self::diagonal(
            dt,
            SVector::repeat(m),
            SVector::repeat(c),
            SVector::repeat(k),
            alpha_f,
        )
    }

    /// Diagonal model (one `m, c, k` per axis, \[aan\] sec. 2.1 allows diagonal SPD matrices).
    pub fn diagonal(
        dt: f64,
        m: SVector<f64, N>,
        c: SVector<f64, N>,
        k: SVector<f64, N>,
        alpha_f: f64,
    ) -> Result<Self, ConfigError> {
        check_range("dt", check_positive("dt", dt)?, 0.0, 1.0)?;
        for i in 0..N {
            check_range("m_des", check_positive("m_des", m[i])?, 0.0, MAX_IMPEDANCE)?;
            check_range("c_des", check_positive("c_des", c[i])?, 0.0, MAX_IMPEDANCE)?;
            check_range("k_des", check_positive("k_des", k[i])?, 0.0, MAX_IMPEDANCE)?;
        }
        check_range(
            "alpha_f",
            check_positive("alpha_f", alpha_f)?,
            0.0,
            MAX_IMPEDANCE,
        )?;
        Ok(Self {
            dt,
            m,
            c,
            k,
            alpha_f,
        })
    }

    /// Sample period (s).
    pub fn dt(&self) -> f64 {
        self.dt
    }
    /// Desired mass per axis (kg).
    pub fn m(&self) -> &SVector<f64, N> {
        &self.m
    }
    /// Desired damping per axis (N s/m).
    pub fn c(&self) -> &SVector<f64, N> {
        &self.c
    }
    /// Desired stiffness per axis (N/m).
    pub fn k(&self) -> &SVector<f64, N> {
        &self.k
    }
    /// Therapist force scale `alpha_f` (1).
    pub fn alpha_f(&self) -> f64 {
        self.alpha_f
    }

    /// Magnitude of the continuous transfer `|1 / (k - m w^2 + i c w)|` (m/N) of axis `axis`
    /// at the angular frequency `omega` (rad/s): the deviation per newton of a sinusoidal
    /// force, the tremor gain of \[aan\] sec. 2.4.
    pub fn gain_at(&self, axis: usize, omega: f64) -> f64 {
        let i = axis.min(N.saturating_sub(1));
        let re = self.k[i] - self.m[i] * omega * omega;
        let im = self.c[i] * omega;
        1.0 / libm::sqrt(re * re + im * im)
    }
}

/// The model's state after one step: the master's desired trajectory (eq. 2, 11).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImpedanceState<const N: usize> {
    /// Admitted deviation `e = x_des_m - x_tar` (m).
    pub e: SVector<f64, N>,
    /// Its rate `e_d` (m/s).
    pub e_d: SVector<f64, N>,
    /// Its acceleration `e_dd` from eq. (2) at the current state and forces (m/s^2).
    pub e_dd: SVector<f64, N>,
}

/// The desired trajectory of the master (m, m/s, m/s^2).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DesiredTrajectory<const N: usize> {
    /// Position `x_des` (m).
    pub x: SVector<f64, N>,
    /// Velocity `xd_des` (m/s).
    pub xd: SVector<f64, N>,
    /// Acceleration `xdd_des` (m/s^2).
    pub xdd: SVector<f64, N>,
}

/// The reference impedance model of \[aan\] eq. (2).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReferenceImpedance<const N: usize> {
    cfg: ReferenceImpedanceConfig<N>,
    e: SVector<f64, N>,
    e_d: SVector<f64, N>,
    e_dd: SVector<f64, N>,
}

impl<const N: usize> ReferenceImpedance<N> {
    /// At rest, `e = e_d = 0`.
    pub fn new(cfg: ReferenceImpedanceConfig<N>) -> Self {
        Self {
            cfg,
            e: SVector::zeros(),
            e_d: SVector::zeros(),
            e_dd: SVector::zeros(),
        }
    }

    /// The configuration.
    pub fn config(&self) -> &ReferenceImpedanceConfig<N> {
        &self.cfg
    }

    /// The model's input force `f_pa - alpha_f f_th,Map` (N), eq. (2)'s right side.
    pub fn input_force(
        &self,
        f_pa: &SVector<f64, N>,
        f_th_map: &SVector<f64, N>,
    ) -> SVector<f64, N> {
        f_pa - f_th_map * self.cfg.alpha_f
    }

    /// Evaluates eq. (2) at the current state with the patient's force `f_pa` and the mapped
    /// therapist force `f_th_map` (N) and returns the desired trajectory around the target
    /// `(x_tar, xd_tar, xdd_tar)` (eq. 11). Does not advance the state: call
    /// [`ReferenceImpedance::advance`] after the control step (\[aan\] sec. 2.9 order).
    pub fn evaluate(
        &mut self,
        f_pa: &SVector<f64, N>,
        f_th_map: &SVector<f64, N>,
        x_tar: &SVector<f64, N>,
        xd_tar: &SVector<f64, N>,
        xdd_tar: &SVector<f64, N>,
    ) -> DesiredTrajectory<N> {
        let f = self.input_force(f_pa, f_th_map);
        // [aan] eq. (2) solved for e_dd
        self.e_dd = SVector::from_fn(|i, _| {
            (f[i] - self.cfg.c[i] * self.e_d[i] - self.cfg.k[i] * self.e[i]) / self.cfg.m[i]
        });
        // [aan] eq. (11) and the definition e = x_des_m - x_tar
        DesiredTrajectory {
            x: x_tar + self.e,
            xd: xd_tar + self.e_d,
            xdd: xdd_tar + self.e_dd,
        }
    }

    /// Semi-implicit Euler step with the `e_dd` of the last [`ReferenceImpedance::evaluate`].
    pub fn advance(&mut self) {
        self.e_d += self.e_dd * self.cfg.dt;
        self.e += self.e_d * self.cfg.dt;
    }

    /// Evaluate then advance: one sample of the model on its own (tests, analysis).
    pub fn step(
        &mut self,
        f_pa: &SVector<f64, N>,
        f_th_map: &SVector<f64, N>,
        x_tar: &SVector<f64, N>,
        xd_tar: &SVector<f64, N>,
        xdd_tar: &SVector<f64, N>,
    ) -> DesiredTrajectory<N> {
        let d = self.evaluate(f_pa, f_th_map, x_tar, xd_tar, xdd_tar);
        self.advance();
        d
    }

    /// The state (deviation, rate, last acceleration).
    pub fn state(&self) -> ImpedanceState<N> {
        ImpedanceState {
            e: self.e,
            e_d: self.e_d,
            e_dd: self.e_dd,
        }
    }

    /// Back to rest.
    pub fn reset(&mut self) {
        self.e = SVector::zeros();
        self.e_d = SVector::zeros();
        self.e_dd = SVector::zeros();
    }
}

/// Steady deviation of the model on a circle of radius `r` (m) travelled at `w` (rad/s,
/// positive for either direction) with a spring patient `f_pa = -K_e (x_m - c) - b_e xd_m`
/// that holds the handle (the closed form of the \[aan\] reproductions): the deviation rotates with the target as
/// `E u(t)` (u the outward radial unit vector),
/// `E = -(K_e + i w b_e) r / (k + K_e - m w^2 + i w (c + b_e))`. Returns `(Re E, Im E)` (m):
/// the outward part and the part ahead of the target.
pub fn circle_steady_deviation(
    k: f64,
    c: f64,
    m: f64,
    k_e: f64,
    b_e: f64,
    r: f64,
    w: f64,
) -> (f64, f64) {
    // numerator a + ib = -(K_e + i w b_e) r, denominator p + iq
    let (a, b) = (-k_e * r, -w * b_e * r);
    let (p, q) = (k + k_e - m * w * w, w * (c + b_e));
    let den = p * p + q * q;
    ((a * p + b * q) / den, (b * p - a * q) / den)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector2;

    fn z() -> Vector2<f64> {
        Vector2::zeros()
    }

    /// Table 1 level 1, Table 3 level 1, the reflection set of \[aan\] sec. 6.
    const SETS: [(f64, f64, f64); 3] = [
        (400.0, 37.33, 1.78),
        (200.0, 140.0, 50.0),
        (100.0, 3.5, 0.0625),
    ];

    #[test]
    fn a_step_force_settles_at_f_over_k_with_the_overshoot_of_zeta_0_7() {
        // zeta = 0.7: overshoot exp(-pi zeta / sqrt(1 - zeta^2)) = 4.60 %
        let (k, m) = (400.0, 1.778);
        let c = 2.0 * 0.7 * libm::sqrt(k * m);
        let cfg = ReferenceImpedanceConfig::<2>::new(1e-3, m, c, k, 4.0).unwrap();
        let mut z_ = ReferenceImpedance::new(cfg);
        let f = Vector2::new(4.4, -2.0);
        let mut peak: f64 = 0.0;
        for _ in 0..5000 {
            let d = z_.step(&f, &z(), &z(), &z(), &z());
            peak = peak.max(d.x.x);
        }
        let e = z_.state().e;
        assert!(
            (e.x - 4.4 / k).abs() < 1e-7 && (e.y + 2.0 / k).abs() < 1e-7,
            "{e}"
        );
        let overshoot = peak / (4.4 / k) - 1.0;
        assert!((overshoot - 0.046).abs() < 0.004, "overshoot {overshoot}");
    }

    #[test]
    fn the_discrete_transfer_at_5_hz_matches_the_continuous_one_within_1_percent() {
        let w = 2.0 * core::f64::consts::PI * 5.0;
        for (k, c, m) in SETS {
            let cfg = ReferenceImpedanceConfig::<2>::new(1e-3, m, c, k, 4.0).unwrap();
            let mut z_ = ReferenceImpedance::new(cfg);
            // 1 N sine along x; amplitude from the last 10 periods after 40 s of settling
            let n = 50_000;
            let (mut s, mut co, mut count) = (0.0, 0.0, 0.0);
            for i in 0..n {
                let t = i as f64 * 1e-3;
                let f = Vector2::new(libm::sin(w * t), 0.0);
                let d = z_.step(&f, &z(), &z(), &z(), &z());
                if t >= 48.0 {
                    // the state after the step belongs to t + dt
                    let tt = t + 1e-3;
                    s += d.x.x * libm::sin(w * tt);
                    co += d.x.x * libm::cos(w * tt);
                    count += 1.0;
                }
            }
            let amp = 2.0 * libm::sqrt(s * s + co * co) / count;
            let exact = cfg.gain_at(0, w);
            assert!((amp / exact - 1.0).abs() < 0.01, "k {k}: {amp} vs {exact}");
        }
    }

    #[test]
    fn non_positive_or_non_finite_parameters_are_refused_by_name() {
        let ok = (1e-3, 1.0, 1.0, 1.0, 1.0);
        let cases = [
            ((ok.0, 0.0, ok.2, ok.3, ok.4), "m_des"),
            ((ok.0, ok.1, -1.0, ok.3, ok.4), "c_des"),
            ((ok.0, ok.1, ok.2, f64::NAN, ok.4), "k_des"),
            ((ok.0, ok.1, ok.2, ok.3, 0.0), "alpha_f"),
            ((f64::INFINITY, ok.1, ok.2, ok.3, ok.4), "dt"),
        ];
        for ((dt, m, c, k, a), name) in cases {
            let e = ReferenceImpedanceConfig::<2>::new(dt, m, c, k, a).unwrap_err();
            assert_eq!(e.parameter(), name);
        }
    }

    #[test]
    fn a_therapist_force_enters_with_minus_alpha_f() {
        // f_th is the force ON the therapist; -alpha_f f_th pushes the deviation the other way.
        let cfg = ReferenceImpedanceConfig::<2>::new(1e-3, 1.0, 40.0, 400.0, 4.0).unwrap();
        let mut m = ReferenceImpedance::new(cfg);
        for _ in 0..3000 {
            m.step(&z(), &Vector2::new(-1.0, 0.0), &z(), &z(), &z());
        }
        assert!(
            (m.state().e.x - 4.0 / 400.0).abs() < 1e-8,
            "{}",
            m.state().e
        );
    }

    #[test]
    fn the_circle_closed_form_is_f_over_k_for_a_slow_target() {
        let (re, im) = circle_steady_deviation(400.0, 37.33, 1.78, 49.44, 0.5, 0.1, 0.5);
        let mag = libm::sqrt(re * re + im * im);
        // 11.00 mm inward, 0.41 mm ahead (spec's reference numbers)
        assert!((mag * 1e3 - 11.00).abs() < 0.01, "{mag}");
        assert!(
            re < 0.0 && im > 0.0 && (im * 1e3 - 0.407).abs() < 0.005,
            "{re} {im}"
        );
    }
}
