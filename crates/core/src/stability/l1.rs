//! The L1 norm of a proper rational transfer function, `||H||_1 = |D| + int_0^inf |h(t)| dt`
//! (\[projection\], the norm of eq. (15); `D` is the direct feed-through, the weight of the Dirac
//! impulse in the impulse response). It is the induced L_inf -> L_inf gain of the system.
//!
//! Method (no allocation, order at most [`MAX_ORDER`]):
//! 1. BIBO check by Routh-Hurwitz: improper, integrating (pole at `s = 0`), marginal or
//!    unstable systems have no finite L1 norm and give [`Unbounded`].
//! 2. Time scaling `s = R sigma` with `R` Fujiwara's bound on the pole moduli (the L1 norm is
//!    invariant under time scaling), then a controllable canonical realisation
//!    `(A, B, C, D)`.
//! 3. The impulse response is `h(t) = C e^{At} B`; its integral over a sampling interval is
//!    exact: `C Gamma x_k` with `Gamma = int_0^dt e^{A tau} d tau`, `x_k = e^{A t_k} B`. On an
//!    interval where `h` keeps its sign, `int |h| = |int h|`. `h` provably keeps its sign on
//!    `[t_k, t_k + dt]` when `|h(t_k)| > dt |C A x_k| + dt^2/2 ||C A^2|| G ||x_k||` (Taylor
//!    with the exact slope; `G` bounds `||e^{A tau}||` for `tau <= dt`); intervals that fail
//!    the test are bisected (down to 2^-20 of the step), and what remains contributes at
//!    most `int |h|` over it, bounded the same way, to the error.
//! 4. The tail: `e^{At}` is tracked until `rho = ||e^{AT}||_F <= 1/2` first holds; from then
//!    on `sup_t ||e^{At}|| <= S` (the sup over `[0, T]`, since `e^{At} = e^{A tau} Psi^j` with
//!    `Psi = e^{AT}`) and `int_0^inf ||e^{At}|| dt <= L = S T / (1 - rho)`, so the tail after
//!    any later `t'` is at most `||C|| L ||x(t')||`. The step doubles after quiet stretches
//!    (no possible sign change for 128 steps).
//!
//! The result is a certified enclosure, up to floating-point rounding:
//! `value <= ||H||_1 <= value + error_bound`.
//!
//! Limitation: the sign-change test bounds `h''` through `||x||`, which mixes modes, so the
//! step cannot grow much beyond the fastest time scale. Very stiff systems (pole moduli
//! spread by more than about 1e4) exhaust [`L1Options::max_steps`]; the enclosure stays
//! valid but wide (`error_bound` large or infinite).

use core::fmt;

use super::MAX_ORDER;
use super::poly::{Hurwitz, Poly};
use super::tf::TransferFunction;

/// Why a transfer function has no finite L1 norm.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Unbounded {
    /// More zeros than poles: the impulse response contains derivatives of the impulse.
    Improper,
    /// A pole at `s = 0`: an integrator (e.g. `H_s = 35 + 2/s`); its impulse response tends
    /// to a non-zero constant.
    PoleAtOrigin,
    /// Poles in the open right half-plane (the count from the Routh array).
    UnstablePoles(usize),
    /// Poles on the imaginary axis (undamped oscillation) or a degenerate Routh array.
    ImaginaryAxisPoles,
}

impl fmt::Display for Unbounded {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Unbounded::Improper => write!(f, "improper (more zeros than poles)"),
            Unbounded::PoleAtOrigin => write!(f, "pole at s = 0 (integrator)"),
            Unbounded::UnstablePoles(k) => write!(f, "{k} pole(s) in the right half-plane"),
            Unbounded::ImaginaryAxisPoles => write!(f, "pole(s) on the imaginary axis"),
        }
    }
}

impl core::error::Error for Unbounded {}

/// A certified L1 norm: the true norm lies in `[value, value + error_bound]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct L1Norm {
    /// Lower bound (and estimate) of the norm.
    pub value: f64,
    /// Width of the enclosure; `f64::INFINITY` when the step budget ran out before the tail
    /// could be bounded.
    pub error_bound: f64,
    /// Sampling steps taken (a measure of the work).
    pub steps: usize,
}

impl L1Norm {
    /// Upper end of the enclosure.
    pub fn upper(&self) -> f64 {
        self.value + self.error_bound
    }
}

/// Accuracy and work limits of [`l1_norm_with`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct L1Options {
    /// Stop when `error_bound <= rel_tol * value` (relative tolerance, > 0).
    pub rel_tol: f64,
    /// Largest number of sampling steps.
    pub max_steps: usize,
}

impl Default for L1Options {
    fn default() -> Self {
        Self {
            rel_tol: 1e-9,
            max_steps: 1 << 20,
        }
    }
}

/// BIBO stability of `h`: `Ok(())` when the L1 norm is finite.
pub fn bibo_stable(h: &TransferFunction) -> Result<(), Unbounded> {
    if h.num().is_zero() {
        return Ok(());
    }
    if !h.is_proper() {
        return Err(Unbounded::Improper);
    }
    match h.den().hurwitz() {
        Hurwitz::Strict => Ok(()),
        Hurwitz::RootAtOrigin => Err(Unbounded::PoleAtOrigin),
        Hurwitz::RightHalfPlane(k) => Err(Unbounded::UnstablePoles(k)),
        Hurwitz::Degenerate => Err(Unbounded::ImaginaryAxisPoles),
    }
}

/// The L1 norm with the default options (relative tolerance 1e-9).
pub fn l1_norm(h: &TransferFunction) -> Result<L1Norm, Unbounded> {
    l1_norm_with(h, L1Options::default())
}

type Mat = [[f64; MAX_ORDER]; MAX_ORDER];
type Vec = [f64; MAX_ORDER];
const ZM: Mat = [[0.0; MAX_ORDER]; MAX_ORDER];
/// Bisection depth for intervals where the impulse response may change sign.
const LEVELS: usize = 20;
/// Initial step in normalised time (pole moduli <= 1 after scaling).
const DT0: f64 = 0.1;
/// Steps without a possible sign change before the step doubles.
const EPOCH: usize = 128;

fn mat_mul(a: &Mat, b: &Mat, n: usize) -> Mat {
    let mut c = ZM;
    for i in 0..n {
        for k in 0..n {
            let aik = a[i][k];
            if aik == 0.0 {
                continue;
            }
            for j in 0..n {
                c[i][j] += aik * b[k][j];
            }
        }
    }
    c
}

fn mat_vec(a: &Mat, x: &Vec, n: usize) -> Vec {
    let mut y = [0.0; MAX_ORDER];
    for i in 0..n {
        let mut s = 0.0;
        for j in 0..n {
            s += a[i][j] * x[j];
        }
        y[i] = s;
    }
    y
}

fn row_mat(r: &Vec, a: &Mat, n: usize) -> Vec {
    let mut y = [0.0; MAX_ORDER];
    for j in 0..n {
        let mut s = 0.0;
        for i in 0..n {
            s += r[i] * a[i][j];
        }
        y[j] = s;
    }
    y
}

fn dot(a: &Vec, b: &Vec, n: usize) -> f64 {
    let mut s = 0.0;
    for i in 0..n {
        s += a[i] * b[i];
    }
    s
}

fn vnorm(a: &Vec, n: usize) -> f64 {
    libm::sqrt(dot(a, a, n))
}

fn frob(a: &Mat, n: usize) -> f64 {
    let mut s = 0.0;
    for row in a.iter().take(n) {
        for x in row.iter().take(n) {
            s += x * x;
        }
    }
    libm::sqrt(s)
}

fn add(a: &Mat, b: &Mat, n: usize) -> Mat {
    let mut c = ZM;
    for i in 0..n {
        for j in 0..n {
            c[i][j] = a[i][j] + b[i][j];
        }
    }
    c
}

/// `(e^{Ah}, int_0^h e^{A tau} d tau)` by scaling and squaring: a 16-term Taylor series at
/// `h / 2^k` with `||A h|| / 2^k <= 1/2`, then `Phi(2h) = Phi(h)^2`,
/// `Gamma(2h) = Gamma(h) + Phi(h) Gamma(h)`.
fn expm(a: &Mat, n: usize, h: f64) -> (Mat, Mat) {
    let norm = frob(a, n) * h;
    let mut k = 0u32;
    while norm / f64::from(1u32 << k) > 0.5 && k < 30 {
        k += 1;
    }
    let hs = h / f64::from(1u32 << k);
    let mut phi = ZM;
    let mut gam = ZM;
    let mut term = ZM; // (A hs)^j / j!
    for i in 0..n {
        term[i][i] = 1.0;
        phi[i][i] = 1.0;
        gam[i][i] = hs;
    }
    let mut ah = ZM;
    for i in 0..n {
        for j in 0..n {
            ah[i][j] = a[i][j] * hs;
        }
    }
    for j in 1..=16usize {
        term = mat_mul(&term, &ah, n);
        let inv = 1.0 / j as f64;
        for row in term.iter_mut().take(n) {
            for x in row.iter_mut().take(n) {
                *x *= inv;
            }
        }
        // Gamma = hs sum (A hs)^j / (j+1)!
        let g = hs / (j as f64 + 1.0);
        for r in 0..n {
            for c in 0..n {
                phi[r][c] += term[r][c];
                gam[r][c] += g * term[r][c];
            }
        }
    }
    for _ in 0..k {
        gam = add(&gam, &mat_mul(&phi, &gam, n), n);
        phi = mat_mul(&phi, &phi, n);
    }
    (phi, gam)
}

struct Work {
    n: usize,
    c: Vec,
    /// Row `C A` (so that `h'(t) = C A x(t)`).
    c_a: Vec,
    /// `||C A^2||`, bounding `|h''|` through `||x||`.
    c_a2_norm: f64,
    /// Transition matrices for steps dt / 2^l.
    phi: [Mat; LEVELS + 1],
    /// Rows C Gamma_l.
    c_gam: [Vec; LEVELS + 1],
    /// Bounds of sup ||e^{A tau}||_2 over tau <= dt / 2^l.
    g: [f64; LEVELS + 1],
    dt: f64,
}

impl Work {
    fn level_dt(&self, l: usize) -> f64 {
        self.dt / (1u64 << l) as f64
    }

    /// `(|h(t_k)|, bound of |h(t_k + tau) - h(t_k)| over tau <= dt_l)`: Taylor with the exact
    /// slope `h' = C A x` and `|h''| <= ||C A^2|| G ||x||`.
    fn deviation(&self, x: &Vec, l: usize) -> (f64, f64) {
        let n = self.n;
        let h = libm::fabs(dot(&self.c, x, n));
        let slope = libm::fabs(dot(&self.c_a, x, n));
        let dtl = self.level_dt(l);
        let curv = self.c_a2_norm * self.g[l] * vnorm(x, n);
        (h, dtl * slope + 0.5 * dtl * dtl * curv)
    }

    /// Level 0: `(lower bound, error, whether the interval had to be bisected)`.
    fn first_level(&self, x: &Vec) -> (f64, f64, bool) {
        let (h, dev) = self.deviation(x, 0);
        if h > dev {
            return (libm::fabs(dot(&self.c_gam[0], x, self.n)), 0.0, false);
        }
        let (s, e) = self.interval(x, 0);
        (s, e, true)
    }

    /// `(lower bound of int |h|, error)` over one interval of level `l` starting at state x.
    /// `h` keeps its sign when `|h(t_k)|` exceeds its possible deviation; otherwise the
    /// interval is bisected, and at the last level `int |h| - |int h| <= int |h| <=
    /// dt_l (|h(t_k)| + deviation)` is charged to the error.
    fn interval(&self, x: &Vec, l: usize) -> (f64, f64) {
        let n = self.n;
        let (h, dev) = self.deviation(x, l);
        let exact = libm::fabs(dot(&self.c_gam[l], x, n));
        if h > dev {
            return (exact, 0.0);
        }
        if l == LEVELS {
            return (exact, self.level_dt(l) * (h + dev));
        }
        let (s1, e1) = self.interval(x, l + 1);
        let mid = mat_vec(&self.phi[l + 1], x, n);
        let (s2, e2) = self.interval(&mid, l + 1);
        (s1 + s2, e1 + e2)
    }
}

/// The L1 norm with explicit options. See the module docs for the method and the bound.
pub fn l1_norm_with(h: &TransferFunction, opts: L1Options) -> Result<L1Norm, Unbounded> {
    bibo_stable(h)?;
    let num = *h.num();
    let den = *h.den();
    if num.is_zero() {
        return Ok(L1Norm {
            value: 0.0,
            error_bound: 0.0,
            steps: 0,
        });
    }
    let n = den.degree();
    if n == 0 {
        return Ok(L1Norm {
            value: libm::fabs(num.coeff(0) / den.coeff(0)),
            error_bound: 0.0,
            steps: 0,
        });
    }
    // Normalise the time scale so that every pole has modulus <= 1.
    let r = den.root_bound();
    let den = den.scale_argument(r);
    let num = num.scale_argument(r);
    let lead = den.leading();
    let den = den.scale(1.0 / lead);
    let num = num.scale(1.0 / lead);
    let d_through = num.coeff(n);
    let b_strict: Poly = num.add_scaled(&den, -d_through);

    let mut a = ZM;
    for (i, row) in a.iter_mut().enumerate().take(n - 1) {
        row[i + 1] = 1.0;
    }
    for (j, x) in a[n - 1].iter_mut().enumerate().take(n) {
        *x = -den.coeff(j);
    }
    let mut c = [0.0; MAX_ORDER];
    for (j, cj) in c.iter_mut().enumerate().take(n) {
        *cj = b_strict.coeff(j);
    }
    let c_norm = vnorm(&c, n);
    if c_norm == 0.0 {
        return Ok(L1Norm {
            value: libm::fabs(d_through),
            error_bound: 0.0,
            steps: 0,
        });
    }
    let a_norm = frob(&a, n);
    let c_a = row_mat(&c, &a, n);
    let c_a2_norm = vnorm(&row_mat(&c_a, &a, n), n);

    // Level table from the finest step up by squaring.
    let mut work = Work {
        n,
        c,
        c_a,
        c_a2_norm,
        phi: [ZM; LEVELS + 1],
        c_gam: [[0.0; MAX_ORDER]; LEVELS + 1],
        g: [0.0; LEVELS + 1],
        dt: DT0,
    };
    // Each level by its own scaling and squaring: deriving the coarse levels from the fine
    // ones would lose digits (e^{Ah} - I is tiny at the finest level).
    let mut gam0 = ZM;
    for l in 0..=LEVELS {
        let (phi, gam) = expm(&a, n, work.level_dt(l));
        work.phi[l] = phi;
        work.c_gam[l] = row_mat(&c, &gam, n);
        work.g[l] = libm::exp(a_norm * work.level_dt(l));
        if l == 0 {
            gam0 = gam;
        }
    }

    // e^{At}, tracked only until ||e^{AT}||_F <= 1/2 first holds (time T); then
    // sup_t ||e^{At}|| <= S := sup_{[0,T]} ||e^{At}|| for all t (e^{At} = e^{A tau} Psi^j with
    // Psi = e^{AT}), and int_0^inf ||e^{At}|| dt <= S T / (1 - ||Psi||) =: L, so the tail
    // after any later time t' is at most ||C|| L ||x(t')||: the state vector suffices.
    let mut m = ZM;
    for (i, row) in m.iter_mut().enumerate().take(n) {
        row[i] = 1.0;
    }
    let mut x = [0.0; MAX_ORDER];
    x[n - 1] = 1.0; // B
    let mut s_max = frob(&m, n);
    let mut frozen: Option<(f64, f64)> = None; // (S, L)
    let mut value = 0.0_f64;
    let mut err = 0.0_f64;
    let mut t = 0.0_f64;
    let mut steps = 0usize;
    let mut epoch_steps = 0usize;
    let mut epoch_clean = true;
    let abs_d = libm::fabs(d_through);
    loop {
        let (s, e, recursed) = work.first_level(&x);
        epoch_clean &= !recursed;
        value += s;
        err += e;
        x = mat_vec(&work.phi[0], &x, n);
        t += work.dt;
        steps += 1;
        epoch_steps += 1;
        let sup = match frozen {
            Some((s_all, _)) => s_all,
            None => {
                m = mat_mul(&work.phi[0], &m, n);
                let nm = frob(&m, n);
                s_max = s_max.max(nm);
                // sup_{tau in [0, t]} ||e^{A tau}||_2 <= s_max * g[0].
                let sup = s_max * work.g[0];
                if nm <= 0.5 {
                    frozen = Some((sup, sup * t / (1.0 - nm)));
                }
                sup
            }
        };
        let xn = vnorm(&x, n);
        let tail = frozen.map_or(f64::INFINITY, |(_, l)| c_norm * l * xn);
        let total = value + abs_d;
        if err + tail <= opts.rel_tol * total || xn == 0.0 {
            return Ok(L1Norm {
                value: total,
                error_bound: err + if xn == 0.0 { 0.0 } else { tail },
                steps,
            });
        }
        if steps >= opts.max_steps {
            return Ok(L1Norm {
                value: total,
                error_bound: err + tail,
                steps,
            });
        }
        if epoch_steps >= EPOCH {
            if epoch_clean {
                // Double the step: shift the level table, square level 0.
                let new_gam0 = add(&gam0, &mat_mul(&work.phi[0], &gam0, n), n);
                let new_phi0 = mat_mul(&work.phi[0], &work.phi[0], n);
                for l in (1..=LEVELS).rev() {
                    work.phi[l] = work.phi[l - 1];
                    work.c_gam[l] = work.c_gam[l - 1];
                    work.g[l] = work.g[l - 1];
                }
                work.phi[0] = new_phi0;
                gam0 = new_gam0;
                work.c_gam[0] = row_mat(&c, &gam0, n);
                work.dt *= 2.0;
                // The new step is shorter than the time covered, so `sup` bounds it too.
                work.g[0] = libm::exp(a_norm * work.dt).min(sup);
            }
            epoch_steps = 0;
            epoch_clean = true;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tf(num: &[f64], den: &[f64]) -> TransferFunction {
        TransferFunction::new(num, den).unwrap()
    }

    fn assert_encloses(r: L1Norm, exact: f64) {
        assert!(r.error_bound.is_finite(), "{r:?}");
        assert!(r.error_bound <= 1e-6 * exact.max(1e-12), "{r:?}");
        assert!(
            r.value <= exact * (1.0 + 1e-9) + 1e-15 && exact <= r.upper() * (1.0 + 1e-9) + 1e-15,
            "{r:?} does not enclose {exact}"
        );
    }

    #[test]
    fn first_order_low_pass_has_l1_norm_k_over_a() {
        // k / (s + a): h = k e^{-a t}, ||h||_1 = k / a.
        for (k, a) in [(1.0, 1.0), (3.0, 0.5), (2.0, 1000.0), (-4.0, 1.0 / 16.0)] {
            let r = l1_norm(&tf(&[k], &[1.0, a])).unwrap();
            assert_encloses(r, libm::fabs(k) / a);
        }
    }

    #[test]
    fn feedthrough_counts_as_the_impulse_weight() {
        // Z_p^{-1} for Z_p = 80 + 5/s: s / (80 s + 5) = 1/80 - (1/1280) / (s + 1/16);
        // ||.||_1 = 1/80 + 16/1280 = 1/40 (the seed's patient, sec. VI).
        let r = l1_norm(&tf(&[1.0, 0.0], &[80.0, 5.0])).unwrap();
        assert_encloses(r, 1.0 / 40.0);
        // A static gain.
        assert_encloses(l1_norm(&tf(&[35.0], &[1.0])).unwrap(), 35.0);
    }

    #[test]
    fn overdamped_second_order_with_a_sign_change_matches_closed_form() {
        // (s - 1) / ((s + 1)(s + 2)) : h = -2 e^{-t} + 3 e^{-2t}, zero at t0 = ln(3/2).
        let r = l1_norm(&tf(&[1.0, -1.0], &[1.0, 3.0, 2.0])).unwrap();
        let t0 = libm::log(1.5);
        // int_0^t0 h = [2e^{-t} - 1.5 e^{-2t}]_0^t0 = 2e^{-t0} - 1.5e^{-2t0} - 0.5
        let p = 2.0 * libm::exp(-t0) - 1.5 * libm::exp(-2.0 * t0) - 0.5;
        let total = -2.0 + 1.5; // int_0^inf h = -2 + 3/2
        let exact = p + (p - total);
        assert_encloses(r, exact);
        // Without a sign change: 1 / ((s+1)(s+2)) has ||h||_1 = H(0) = 1/2.
        assert_encloses(l1_norm(&tf(&[1.0], &[1.0, 3.0, 2.0])).unwrap(), 0.5);
    }

    #[test]
    fn underdamped_second_order_matches_closed_form() {
        // w^2 / (s^2 + 2 z w s + w^2): h = (w / sqrt(1-z^2)) e^{-z w t} sin(wd t).
        // The lobes between zeros k pi / wd alternate in sign and shrink by e^{-q},
        // q = pi z / sqrt(1 - z^2); the first has area (w^2 / wd) wd (1 + e^{-q}) / w^2, so
        // ||h||_1 = (1 + e^{-q}) / (1 - e^{-q}) = coth(q / 2).
        for (z, w) in [(0.1, 1.0), (0.3, 5.0), (0.7, 0.2)] {
            let r = l1_norm(&tf(&[w * w], &[1.0, 2.0 * z * w, w * w])).unwrap();
            let q = core::f64::consts::PI * z / libm::sqrt(1.0 - z * z);
            let exact = 1.0 / libm::tanh(q / 2.0);
            assert_encloses(r, exact);
        }
    }

    #[test]
    fn integrators_unstable_improper_and_marginal_systems_are_unbounded() {
        // H_s = 35 + 2/s = (35 s + 2) / s.
        assert_eq!(
            l1_norm(&tf(&[35.0, 2.0], &[1.0, 0.0])),
            Err(Unbounded::PoleAtOrigin)
        );
        assert_eq!(
            l1_norm(&tf(&[1.0], &[1.0, -1.0])),
            Err(Unbounded::UnstablePoles(1))
        );
        assert_eq!(l1_norm(&tf(&[1.0, 0.0], &[1.0])), Err(Unbounded::Improper));
        assert_eq!(
            l1_norm(&tf(&[1.0], &[1.0, 0.0, 1.0])),
            Err(Unbounded::ImaginaryAxisPoles)
        );
        // s / s cancels: a gain of 1.
        assert_encloses(l1_norm(&tf(&[1.0, 0.0], &[1.0, 0.0])).unwrap(), 1.0);
    }

    #[test]
    fn separated_poles_are_handled_within_the_step_budget() {
        // 1 / ((s + 10)(s + 0.01)): non-negative impulse response, ||h||_1 = H(0) = 10.
        let r = l1_norm(&tf(&[1.0], &[1.0, 10.01, 0.1])).unwrap();
        assert_encloses(r, 10.0);
        assert!(r.steps < L1Options::default().max_steps);
    }

    #[test]
    fn a_too_stiff_system_still_gets_a_valid_but_wide_enclosure() {
        // Poles 1000 and 0.01 (ratio 1e5): the step budget runs out first.
        let r = l1_norm(&tf(&[1.0], &[1.0, 1000.01, 10.0])).unwrap();
        assert_eq!(r.steps, L1Options::default().max_steps);
        assert!(r.value <= 0.1 && 0.1 <= r.upper(), "{r:?}");
    }

    #[test]
    fn fourth_order_cascade_equals_product_of_positive_factors() {
        // A cascade of non-negative impulse responses has ||h||_1 = H(0).
        // 1 / ((s+1)(s+2)(s+3)(s+4)) = 1 / (s^4 + 10 s^3 + 35 s^2 + 50 s + 24)
        let r = l1_norm(&tf(&[1.0], &[1.0, 10.0, 35.0, 50.0, 24.0])).unwrap();
        assert_encloses(r, 1.0 / 24.0);
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(64))]
        #[test]
        fn second_order_enclosures_contain_the_closed_form(
            z in 0.05..0.95f64, lw in -2.0..2.0f64, k in -10.0..10.0f64
        ) {
            let w = libm::pow(10.0, lw);
            let r = l1_norm(&tf(&[k * w * w], &[1.0, 2.0 * z * w, w * w])).unwrap();
            let q = core::f64::consts::PI * z / libm::sqrt(1.0 - z * z);
            let exact = libm::fabs(k) / libm::tanh(q / 2.0);
            proptest::prop_assert!(r.value <= exact * (1.0 + 1e-9) + 1e-12, "{:?} {}", r, exact);
            proptest::prop_assert!(exact <= r.upper() * (1.0 + 1e-9) + 1e-12, "{:?} {}", r, exact);
            proptest::prop_assert!(r.error_bound <= 1e-8 * exact.max(1e-12));
        }
    }
}
