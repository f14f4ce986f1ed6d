//! The DFR teleoperator's hybrid matrix (\[lar\] eqs. 21-25) and the displayed impedance `Z_d`
//! (eq. 45) in both readings, with its fit `M_d s + B_d + K_d / s` (eq. 49).
//!
//! Conventions (\[lar\] spec sec. 2, 3.3, 5):
//! - `[F_th; -P_s'] = [[H11, H12], [H21, H22]] [P_m'; F_p]` (eq. 21), with `F_th` the hand's
//!   force on the therapist-side handle and `F_p` the patient's force on the patient-side end
//!   effector, Cartesian, at the linearisation pose.
//! - `H11 = J_m^-T Z_m J_m^-1` (22), `H12 = -K_f` (23),
//!   `H21 = -A J_s Z_s^-1 K_s Q J_m^-1` (24, derived), `H22 = -A J_s Z_s^-1 J_s^T` (25, with the
//!   printed last factor `J_s^-1` corrected to `J_s^T`), `A = (J_s Z_s^-1 K_s J_s^-1 + I)^-1`,
//!   `K_s = diag(K_v + K_p / s)` (eq. 11), `Z_m = M_m s + B_m`, `Z_s = M_s s + B_s` (joint space).
//! - Therapist arm (13): `F_th = F*_th - Z_th P_m'`, `Z_th = diag(M s + B + K / s)`.
//! - Displayed impedance, passive convention (37): `F_p = Z_d P_s'`.
//!   [`Convention::Consistent`] (default): `Z_d = [H21 (Z_th + H11)^-1 H12 - H22]^-1`, which
//!   follows from (13), (21) and (37) and matches a direct simulation of the teleoperator.
//!   [`Convention::AsPrinted`]: `Z_d = [H21 (Z_th - H11)^-1 H12 + H22]^-1`, eq. (45) as printed;
//!   it reproduces the paper's (49) but subtracts the robots' own terms (the master inertia from
//!   the arm's, the slave servo's compliance from the therapist's).
//! - The fit (49) is the low-frequency expansion `s Z_d(s) = K_d + B_d s + M_d s^2 + O(s^3)`,
//!   coefficients by the Cauchy integral on `|s| = r` (64 points), element-wise; a band-limited
//!   complex least squares on `s = j w` is the option.
//!
//! Everything is stack-only (`N` is small: 1 or 2, at most 3).

use nalgebra::{Complex, SMatrix, SVector};

use crate::error::{ConfigError, check_range};

type C = Complex<f64>;
type CMat<const N: usize> = SMatrix<C, N, N>;

/// Number of points of the Cauchy integral of the low-frequency fit.
pub const CAUCHY_POINTS: usize = 64;

/// Which reading of eq. (45).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Convention {
    /// `Z_d = [H21 (Z_th + H11)^-1 H12 - H22]^-1` (consistent with (13) and (37); default).
    #[default]
    Consistent,
    /// `Z_d = [H21 (Z_th - H11)^-1 H12 + H22]^-1` (eq. 45 as printed).
    AsPrinted,
}

/// The linearised DFR teleoperator (joint space at the linearisation pose).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DfrLinear<const N: usize> {
    /// Master Jacobian `J_m` (m/rad).
    pub j_m: SMatrix<f64, N, N>,
    /// Slave Jacobian `J_s` (m/rad).
    pub j_s: SMatrix<f64, N, N>,
    /// Joint map `Q` (slave reference `Q theta_m`).
    pub q: SMatrix<f64, N, N>,
    /// Force-reflection gains `K_f` (diagonal).
    pub k_f: SVector<f64, N>,
    /// Slave position gains `K_p` (N m/rad).
    pub k_p: SVector<f64, N>,
    /// Slave velocity gains `K_v` (N m s/rad).
    pub k_v: SVector<f64, N>,
    /// Master inertia `M_m` (kg m^2).
    pub m_m: SMatrix<f64, N, N>,
    /// Master damping `B_m` (N m s/rad).
    pub b_m: SMatrix<f64, N, N>,
    /// Slave inertia `M_s` (kg m^2).
    pub m_s: SMatrix<f64, N, N>,
    /// Slave damping `B_s` (N m s/rad).
    pub b_s: SMatrix<f64, N, N>,
}

/// A diagonal mass-spring-damper per Cartesian axis: the therapist's `Z_th` or a fit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mbk<const N: usize> {
    /// Mass (kg).
    pub m: SMatrix<f64, N, N>,
    /// Damping (N s/m).
    pub b: SMatrix<f64, N, N>,
    /// Stiffness (N/m).
    pub k: SMatrix<f64, N, N>,
}

impl<const N: usize> Mbk<N> {
    /// The diagonal impedance `diag(m_i s + b_i + k_i / s)`.
    pub fn diagonal(m: SVector<f64, N>, b: SVector<f64, N>, k: SVector<f64, N>) -> Self {
        Self {
            m: SMatrix::from_diagonal(&m),
            b: SMatrix::from_diagonal(&b),
            k: SMatrix::from_diagonal(&k),
        }
    }

    /// `M s + B + K / s` at complex `s`.
    pub fn at(&self, s: C) -> CMat<N> {
        let mut z = CMat::<N>::zeros();
        for i in 0..N {
            for j in 0..N {
                z[(i, j)] = s * self.m[(i, j)]
                    + C::new(self.b[(i, j)], 0.0)
                    + C::new(self.k[(i, j)], 0.0) / s;
            }
        }
        z
    }
}

/// The four blocks of the hybrid matrix at one `s`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hybrid<const N: usize> {
    /// `H11 = J_m^-T Z_m J_m^-1` (N s/m).
    pub h11: CMat<N>,
    /// `H12 = -K_f`.
    pub h12: CMat<N>,
    /// `H21 = -A J_s Z_s^-1 K_s Q J_m^-1`.
    pub h21: CMat<N>,
    /// `H22 = -A J_s Z_s^-1 J_s^T` (m/(N s)).
    pub h22: CMat<N>,
}

/// Why `Z_d` or its fit could not be computed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ZdError {
    /// A matrix to invert is singular at `s` (e.g. the printed reading at its pole).
    Singular {
        /// Real part of `s` (1/s).
        re: f64,
        /// Imaginary part of `s` (rad/s).
        im: f64,
    },
    /// `s Z_d` is not analytic in `|s| <= r`: the low-frequency coefficients change by
    /// `change` (relative) between `r` and `r / 2`.
    NotAnalytic {
        /// The relative change.
        change: f64,
    },
    /// An argument is out of range.
    Config(ConfigError),
}

impl core::fmt::Display for ZdError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match *self {
            ZdError::Singular { re, im } => {
                write!(f, "singular matrix in Z_d at s = {re} + {im} j")
            }
            ZdError::NotAnalytic { change } => write!(
                f,
                "s Z_d(s) has a singularity near s = 0: the low-frequency fit changes by {change:.2e} between radii"
            ),
            ZdError::Config(e) => write!(f, "{e}"),
        }
    }
}

impl core::error::Error for ZdError {}

fn cplx<const N: usize>(a: &SMatrix<f64, N, N>) -> CMat<N> {
    a.map(|x| C::new(x, 0.0))
}

fn inv<const N: usize>(a: CMat<N>, s: C) -> Result<CMat<N>, ZdError> {
    let singular = ZdError::Singular { re: s.re, im: s.im };
    let out = a.try_inverse().ok_or(singular)?;
    if out.iter().all(|z| z.re.is_finite() && z.im.is_finite()) {
        Ok(out)
    } else {
        Err(singular)
    }
}

impl<const N: usize> DfrLinear<N> {
    /// The hybrid matrix (21)-(25) at `s` (1/s, complex).
    pub fn hybrid(&self, s: C) -> Result<Hybrid<N>, ZdError> {
        let jm_inv = inv(cplx(&self.j_m), s)?;
        let js = cplx(&self.j_s);
        let js_inv = inv(js, s)?;
        let z_m = cplx(&self.m_m) * s + cplx(&self.b_m);
        let z_s = cplx(&self.m_s) * s + cplx(&self.b_s);
        let zs_inv = inv(z_s, s)?;
        let mut k_s = CMat::<N>::zeros();
        let mut k_f = CMat::<N>::zeros();
        for i in 0..N {
            k_s[(i, i)] = C::new(self.k_v[i], 0.0) + C::new(self.k_p[i], 0.0) / s;
            k_f[(i, i)] = C::new(self.k_f[i], 0.0);
        }
        let eye = CMat::<N>::identity();
        // [lar] eq. (22)
        let h11 = jm_inv.transpose() * z_m * jm_inv;
        // [lar] eq. (23)
        let h12 = -k_f;
        let a = inv(js * zs_inv * k_s * js_inv + eye, s)?;
        // [lar] eq. (24), derived from (20)
        let h21 = -(a * js * zs_inv * k_s * cplx(&self.q) * jm_inv);
        // [lar] eq. (25) with the last factor J_s^T
        let h22 = -(a * js * zs_inv * js.transpose());
        Ok(Hybrid { h11, h12, h21, h22 })
    }

    /// The displayed impedance `Z_d(s)` (N s/m) for the therapist `z_th` (eq. 45, see
    /// [`Convention`]).
    pub fn displayed_impedance(
        &self,
        z_th: &Mbk<N>,
        s: C,
        convention: Convention,
    ) -> Result<CMat<N>, ZdError> {
        let h = self.hybrid(s)?;
        let zt = z_th.at(s);
        let inner = match convention {
            Convention::Consistent => h.h21 * inv(zt + h.h11, s)? * h.h12 - h.h22,
            Convention::AsPrinted => h.h21 * inv(zt - h.h11, s)? * h.h12 + h.h22,
        };
        inv(inner, s)
    }

    /// Low-frequency coefficients of `s Z_d(s)` on the circle `|s| = r` (rad/s).
    fn cauchy(&self, z_th: &Mbk<N>, convention: Convention, r: f64) -> Result<Mbk<N>, ZdError> {
        let mut c = [CMat::<N>::zeros(); 3];
        for p in 0..CAUCHY_POINTS {
            let phi = 2.0 * core::f64::consts::PI * p as f64 / CAUCHY_POINTS as f64;
            let e = C::new(libm::cos(phi), libm::sin(phi));
            let s = e * r;
            let g = self.displayed_impedance(z_th, s, convention)? * s;
            let mut w = C::new(1.0, 0.0);
            let e_conj = e.conj();
            for ck in c.iter_mut() {
                *ck += g * w;
                w *= e_conj;
            }
        }
        let n = CAUCHY_POINTS as f64;
        Ok(Mbk {
            k: c[0].map(|z| z.re / n),
            b: c[1].map(|z| z.re / (n * r)),
            m: c[2].map(|z| z.re / (n * r * r)),
        })
    }

    /// The fit (49) `Z_d ~ M_d s + B_d + K_d / s` by the low-frequency expansion on `|s| = r`
    /// (rad/s; 1 is the default), checked against `r / 2`: when any coefficient changes by more
    /// than 1e-9 relative (to the largest entry of its matrix), a singularity lies near s = 0
    /// and the result is [`ZdError::NotAnalytic`].
    pub fn fit_low_frequency(
        &self,
        z_th: &Mbk<N>,
        convention: Convention,
        r: f64,
    ) -> Result<Mbk<N>, ZdError> {
        check_range("r", r, 1e-6, 1e3).map_err(ZdError::Config)?;
        let a = self.cauchy(z_th, convention, r)?;
        let b = self.cauchy(z_th, convention, 0.5 * r)?;
        let mut change: f64 = 0.0;
        for (x, y) in [(&a.m, &b.m), (&a.b, &b.b), (&a.k, &b.k)] {
            let scale = x.iter().fold(0.0f64, |m, v| m.max(libm::fabs(*v)));
            let d = (x - y).iter().fold(0.0f64, |m, v| m.max(libm::fabs(*v)));
            change = change.max(if scale > 0.0 { d / scale } else { d });
        }
        if change.is_nan() || change > 1e-9 {
            return Err(ZdError::NotAnalytic { change });
        }
        Ok(a)
    }

    /// The option of (49): element-wise complex least squares of `M s + B + K / s` on
    /// `s = j w`, `w` log-spaced over `[w_min, w_max]` rad/s with `points` points (>= 3).
    pub fn fit_band(
        &self,
        z_th: &Mbk<N>,
        convention: Convention,
        w_min: f64,
        w_max: f64,
        points: usize,
    ) -> Result<Mbk<N>, ZdError> {
        check_range("w_min", w_min, 1e-9, 1e9).map_err(ZdError::Config)?;
        check_range("w_max", w_max, w_min, 1e9).map_err(ZdError::Config)?;
        check_range("points", points as f64, 3.0, 1e6).map_err(ZdError::Config)?;
        // Re Z = B; Im Z = w M - K / w: LS in (M, K) with normal equations.
        let mut re_sum = SMatrix::<f64, N, N>::zeros();
        let (mut sww, mut s11, mut s1) = (0.0, 0.0, 0.0); // sum w^2, sum 1/w^2, sum (w)(-1/w) = -n
        let mut rhs_m = SMatrix::<f64, N, N>::zeros();
        let mut rhs_k = SMatrix::<f64, N, N>::zeros();
        let ratio = w_max / w_min;
        for p in 0..points {
            let w = w_min * libm::pow(ratio, p as f64 / (points - 1) as f64);
            let z = self.displayed_impedance(z_th, C::new(0.0, w), convention)?;
            re_sum += z.map(|v| v.re);
            let im = z.map(|v| v.im);
            sww += w * w;
            s11 += 1.0 / (w * w);
            s1 -= 1.0;
            rhs_m += im * w;
            rhs_k -= im / w;
        }
        // [[sww, s1], [s1, s11]] [M; K] = [rhs_m; rhs_k]
        let det = sww * s11 - s1 * s1;
        if det.is_nan() || det <= 0.0 {
            return Err(ZdError::Config(ConfigError::Invalid {
                name: "points",
                reason: "the frequency grid does not determine M and K",
            }));
        }
        Ok(Mbk {
            b: re_sum / points as f64,
            m: (rhs_m * s11 - rhs_k * s1) / det,
            k: (rhs_k * sww - rhs_m * s1) / det,
        })
    }
}

impl DfrLinear<1> {
    /// The 1-DOF configuration of \[lar\] sec. V.A, Table I, at home (`J = l`, `Q = 1`,
    /// `Z_m = M_m s`, `Z_s = M_s s + B_s`; `l = 0.2667 m`, `K_p = 1285.03`, `K_v = 36.72`).
    pub fn lar_table1() -> Self {
        let m1 = |x: f64| SMatrix::<f64, 1, 1>::new(x);
        Self {
            j_m: m1(0.2667),
            j_s: m1(0.2667),
            q: m1(1.0),
            k_f: SVector::<f64, 1>::new(0.5),
            k_p: SVector::<f64, 1>::new(1285.03),
            k_v: SVector::<f64, 1>::new(36.72),
            m_m: m1(0.052),
            b_m: m1(0.0),
            m_s: m1(0.086),
            b_s: m1(7.92),
        }
    }
}

impl DfrLinear<2> {
    /// The 2-DOF configuration of \[lar\] sec. V.B at home: `J_m(0)`, `J_s(0)`, `Q` (54), the
    /// gains, and the identified plants (60), (61).
    pub fn lar_planar() -> Self {
        use nalgebra::{Matrix2, Vector2};
        Self {
            j_m: Matrix2::new(-0.254, 0.0, 0.0, 0.2667),
            j_s: Matrix2::new(-0.254, 0.0, 0.2667, 0.2667),
            q: Matrix2::new(1.0, 0.0, -1.0, 1.0),
            k_f: Vector2::new(0.3, 0.3),
            k_p: Vector2::new(4629.50, 1468.61),
            k_v: Vector2::new(57.87, 18.36),
            m_m: Matrix2::new(0.0556, 0.0077, 0.0077, 0.0687),
            b_m: Matrix2::new(0.0942, 0.0, 0.0, 0.0731),
            m_s: Matrix2::new(1.35, 0.086, 0.086, 0.086),
            b_s: Matrix2::new(15.3, 0.0, 0.0, 9.5),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Vector1, Vector2};

    fn table2() -> Mbk<1> {
        Mbk::diagonal(
            Vector1::new(1.92),
            Vector1::new(55.54),
            Vector1::new(1454.52),
        )
    }

    fn ab(z: C) -> f64 {
        libm::hypot(z.re, z.im)
    }

    fn rel(a: f64, b: f64) -> f64 {
        libm::fabs(a / b - 1.0)
    }

    #[test]
    fn hybrid_1dof_equals_the_closed_forms() {
        let d = DfrLinear::<1>::lar_table1();
        let (l, kf, kp, kv, mm, ms, bs) = (0.2667, 0.5, 1285.03, 36.72, 0.052, 0.086, 7.92);
        for s in [C::new(0.3, 1.7), C::new(-0.2, 40.0), C::new(5.0, -0.1)] {
            let h = d.hybrid(s).unwrap();
            let zs = s * ms + bs;
            let ks = C::new(kv, 0.0) + C::new(kp, 0.0) / s;
            let want11 = s * mm / (l * l);
            let want21 = -ks / (zs + ks); // l_s / l_m = 1
            let want22 = -(l * l) / (zs + ks);
            assert!(ab(h.h11[(0, 0)] - want11) < 1e-12 * ab(want11));
            assert!(ab(h.h12[(0, 0)] + kf) < 1e-15);
            assert!(ab(h.h21[(0, 0)] - want21) < 1e-12 * ab(want21));
            assert!(ab(h.h22[(0, 0)] - want22) < 1e-12 * ab(want22));
            // Closed forms of Z_d (spec 5.1).
            let zt = table2().at(s)[(0, 0)];
            let zc = (zs + ks) * (zt + want11) / (ks * kf + (zt + want11) * l * l);
            let zp = (zs + ks) * (zt - want11) / (ks * kf - (zt - want11) * l * l);
            let gc = d
                .displayed_impedance(&table2(), s, Convention::Consistent)
                .unwrap();
            let gp = d
                .displayed_impedance(&table2(), s, Convention::AsPrinted)
                .unwrap();
            assert!(ab(gc[(0, 0)] - zc) < 1e-12 * ab(zc));
            assert!(ab(gp[(0, 0)] - zp) < 1e-12 * ab(zp));
        }
    }

    #[test]
    fn low_frequency_fit_reproduces_eq_49_and_the_static_stiffness() {
        let d = DfrLinear::<1>::lar_table1();
        let p = d
            .fit_low_frequency(&table2(), Convention::AsPrinted, 1.0)
            .unwrap();
        // Paper (49): 3.89, 160.14, 3467.36.
        assert!(rel(p.k[(0, 0)], 3467.36) < 2e-4, "{}", p.k[(0, 0)]);
        assert!(rel(p.b[(0, 0)], 160.14) < 5e-3, "{}", p.b[(0, 0)]);
        assert!(rel(p.m[(0, 0)], 3.89) < 2e-2, "{}", p.m[(0, 0)]);
        let c = d
            .fit_low_frequency(&table2(), Convention::Consistent, 1.0)
            .unwrap();
        // Static check: K_d = 1 / (K_f / K + l^2 / K_p).
        let kd = 1.0 / (0.5 / 1454.52 + 0.2667 * 0.2667 / 1285.03);
        assert!(rel(c.k[(0, 0)], kd) < 1e-9, "{} {kd}", c.k[(0, 0)]);
        assert!(c.m[(0, 0)] > 0.0 && c.b[(0, 0)] > 0.0);
        let kp = 1.0 / (0.5 / 1454.52 - 0.2667 * 0.2667 / 1285.03);
        assert!(rel(p.k[(0, 0)], kp) < 1e-9);
    }

    #[test]
    fn a_wrong_h22_factor_changes_the_static_stiffness() {
        // Wrong implementation (25) as printed, J_s^-1 instead of J_s^T: compute Z_d with
        // H22 scaled by 1 / l^2 by hand and show the static stiffness leaves the closed form.
        let d = DfrLinear::<1>::lar_table1();
        let s = C::new(1e-4, 0.0);
        let h = d.hybrid(s).unwrap();
        let zt = table2().at(s);
        let l = 0.2667;
        let h22_wrong = h.h22 * C::new(1.0 / (l * l), 0.0);
        let good = (h.h21 * (zt + h.h11).try_inverse().unwrap() * h.h12 - h.h22)
            .try_inverse()
            .unwrap();
        let bad = (h.h21 * (zt + h.h11).try_inverse().unwrap() * h.h12 - h22_wrong)
            .try_inverse()
            .unwrap();
        let kd = 1.0 / (0.5 / 1454.52 + l * l / 1285.03);
        assert!(rel((good * s)[(0, 0)].re, kd) < 1e-3);
        assert!(rel((bad * s)[(0, 0)].re, kd) > 0.3);
    }

    #[test]
    fn the_printed_pole_is_an_error_not_inf() {
        let d = DfrLinear::<1>::lar_table1();
        // K at the printed pole K_f K_p / l^2.
        let k = 0.5 * 1285.03 / (0.2667 * 0.2667);
        let th = Mbk::diagonal(Vector1::new(1.92), Vector1::new(55.54), Vector1::new(k));
        assert!(
            d.fit_low_frequency(&th, Convention::AsPrinted, 1.0)
                .is_err()
        );
        assert!(
            d.fit_low_frequency(&th, Convention::Consistent, 1.0)
                .is_ok()
        );
    }

    #[test]
    fn band_fit_is_close_to_the_low_frequency_fit() {
        let d = DfrLinear::<1>::lar_table1();
        let b = d
            .fit_band(&table2(), Convention::AsPrinted, 0.01, 20.0, 200)
            .unwrap();
        // Spec 5.3: (3.911, 159.429, 3467.357).
        assert!(rel(b.k[(0, 0)], 3467.357) < 1e-3, "{}", b.k[(0, 0)]);
        assert!(rel(b.b[(0, 0)], 159.429) < 1e-2, "{}", b.b[(0, 0)]);
    }

    #[test]
    fn two_dof_consistent_fit_matches_the_reference() {
        let d = DfrLinear::<2>::lar_planar();
        let th = Mbk::diagonal(
            Vector2::new(3.379, 0.518),
            Vector2::new(25.15, 12.96),
            Vector2::new(980.552, 112.617),
        );
        let c = d
            .fit_low_frequency(&th, Convention::Consistent, 1.0)
            .unwrap();
        // Spec 5.3 (reference): K_d diag (3126.9, 366.7), off-diagonal 16.8.
        assert!(libm::fabs(c.k[(0, 0)] - 3126.9) < 0.5, "{}", c.k);
        assert!(libm::fabs(c.k[(1, 1)] - 366.7) < 0.5, "{}", c.k);
        assert!(libm::fabs(libm::fabs(c.k[(0, 1)]) - 16.8) < 0.5, "{}", c.k);
    }
}
