//! The stability conditions of the trilateral mirror-therapy system (\[mirror\] sec. III),
//! per DOF, from the impedances of the three sites and the GVF stiffness range:
//!
//! - circle criterion (21) for the GVF loop, corrected, in the paper's sector and the
//!   dead-zone sector ([`circle_criterion`]);
//! - small gain (24): `||Sigma_1||_1 ||Sigma_2||_1 < 1` with `Sigma_1 = beta_i Xi_1 Xi_7`
//!   at `kappa_max` (eq. 22 corrected: `Z_th,PIL` in `Xi_7`), `Sigma_2 = beta_i Xi_3` (23),
//!   by the certified L1 norm (the verdict uses the enclosures' upper ends); the factor-wise
//!   sufficient test (25')-(27') `||Xi_7||_1, ||Xi_1||_1, ||Xi_3||_1 <= 1`, one strict; and
//!   as diagnostics the printed readings: (25)-(27) read as `sup_w |.| <= 1` (which does not
//!   imply (24)) and (22) as printed (`Z_th,PFL` in `Xi_7`);
//! - the exact LTI check (not in the paper), with `kappa` frozen at either end and no dead
//!   zone: the right-half-plane roots of `1 - L(s) e^{-sT}`, `L = G_T Xi_1 Xi_7`, at the
//!   round-trip delay `T`, and the delay margin ([`delayed`](super::delayed)).
//!
//! Transfer functions (per DOF, `Z = M s^2 + B s + K`):
//! `Xi_1 = Z_des/(Z_th,PFL + Z_des + Z_PFL)` (10), `Xi_7 = kappa/(Z_th,PIL + Z_PIL + kappa)`,
//! `Xi_3 = -G_T`, `G_T = Z_phi/(Z_th,T + Z_phi + Z_T)` (12; the sign does not enter a norm).

use super::circle::{CircleCriterion, circle_criterion};
use super::delayed::{DelayedLoopError, delay_margin, rhp_roots};
use super::hinf::{FrequencyGrid, hinf_norm};
use super::l1::{L1Norm, l1_norm};
use super::tf::{TfError, TransferFunction};
use crate::error::{ConfigError, check_positive, check_range};
use crate::therapy::Impedance;

/// The per-DOF impedances of the three sites and the stiffness range.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrilateralParams {
    /// Therapist's arm `Z_T`.
    pub therapist_arm: Impedance,
    /// Therapist robot's local impedance `Z_th,T`.
    pub therapist_local: Impedance,
    /// Haptic feedback `Z_phi,T`.
    pub feedback: Impedance,
    /// Functional arm `Z_PFL`.
    pub pfl_arm: Impedance,
    /// PFL robot's local impedance `Z_th,PFL`.
    pub pfl_local: Impedance,
    /// PFL coupling `Z_des,PFL`.
    pub pfl_coupling: Impedance,
    /// Impaired arm `Z_PIL` (for an anisotropic limb: one eigen-channel).
    pub pil_arm: Impedance,
    /// PIL robot's local impedance `Z_th,PIL`.
    pub pil_local: Impedance,
    /// Lower GVF stiffness bound (N/m).
    pub kappa_min: f64,
    /// Upper GVF stiffness bound (N/m).
    pub kappa_max: f64,
}

impl TrilateralParams {
    /// Checks the stiffness bounds `0 < kappa_min <= kappa_max` (the impedances are valid
    /// by construction).
    pub fn validate(&self) -> Result<(), ConfigError> {
        check_positive("kappa_min", self.kappa_min)?;
        check_range("kappa_max", self.kappa_max, self.kappa_min, 1e12)?;
        Ok(())
    }

    /// `Xi_7(kappa) = kappa / (Z_th,PIL + Z_PIL + kappa)`.
    pub fn xi7(&self, kappa: f64) -> Result<TransferFunction, TfError> {
        let y = self.pil_local.plus(&self.pil_arm);
        TransferFunction::new(&[kappa], &[y.m, y.b, y.k + kappa])
    }

    /// `Xi_7` as eq. (22) prints it: `kappa / (Z_th,PFL + Z_PIL + kappa)` (a typo).
    pub fn xi7_printed_22(&self, kappa: f64) -> Result<TransferFunction, TfError> {
        let y = self.pfl_local.plus(&self.pil_arm);
        TransferFunction::new(&[kappa], &[y.m, y.b, y.k + kappa])
    }

    /// `Xi_1 = Z_des / (Z_th,PFL + Z_des + Z_PFL)` (10).
    pub fn xi1(&self) -> Result<TransferFunction, TfError> {
        let d = self.pfl_local.plus(&self.pfl_coupling).plus(&self.pfl_arm);
        TransferFunction::new(&self.pfl_coupling.coefficients(), &d.coefficients())
    }

    /// `G_T = Z_phi / (Z_th,T + Z_phi + Z_T)` (`Xi_3 = -G_T`, eq. 12).
    pub fn g_t(&self) -> Result<TransferFunction, TfError> {
        let d = self
            .therapist_local
            .plus(&self.feedback)
            .plus(&self.therapist_arm);
        TransferFunction::new(&self.feedback.coefficients(), &d.coefficients())
    }

    /// The loop gain `L = G_T Xi_1 Xi_7(kappa)` (6th order, strictly proper).
    pub fn loop_gain(&self, kappa: f64) -> Result<TransferFunction, TfError> {
        self.g_t()?.series(&self.xi1()?)?.series(&self.xi7(kappa)?)
    }

    /// `M_Y, B_Y, K_Y` of eq. (21): the PIL robot's local impedance plus the limb's.
    pub fn z_y(&self) -> Impedance {
        self.pil_local.plus(&self.pil_arm)
    }
}

/// The small-gain part of the report.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SmallGainReport {
    /// `||Xi_7||_1` at `kappa_max`.
    pub l1_xi7: L1Norm,
    /// `||Xi_1||_1`.
    pub l1_xi1: L1Norm,
    /// `||Xi_3||_1`.
    pub l1_xi3: L1Norm,
    /// `||Sigma_1||_1 = ||Xi_1 Xi_7||_1` (the norm of the product, eq. 24).
    pub l1_sigma1: L1Norm,
    /// `||Sigma_2||_1 = ||Xi_3||_1`.
    pub l1_sigma2: L1Norm,
    /// `||Sigma_1||_1 ||Sigma_2||_1` (lower ends).
    pub product: f64,
    /// Upper end of the product's enclosure.
    pub product_upper: f64,
    /// (24): `product_upper < 1`.
    pub holds: bool,
    /// (25')-(27'): each factor's L1 norm `<= 1` (upper ends), one `< 1`.
    pub factorwise_holds: bool,
    /// Diagnostic: (25)-(27) as printed, `sup_w |Xi_7|, |Xi_1|, |Xi_3| <= 1` (grid).
    pub printed_25_27_holds: bool,
    /// `||Xi_7||_1` at `kappa_min`.
    pub l1_xi7_kappa_min: L1Norm,
    /// Diagnostic: `||Xi_7||_1` with eq. (22) as printed (`Z_th,PFL` for `Z_th,PIL`).
    pub l1_xi7_printed_22: f64,
    /// `sup_w |Xi_7(jw)|` at `kappa_max` (grid).
    pub hinf_xi7: f64,
    /// Why (24) fails (`None` when it holds).
    pub reason: Option<&'static str>,
}

/// The exact LTI part of the report (kappa frozen, no dead zone).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LtiReport {
    /// `sup_w |L(jw)|` at `kappa_max` (grid).
    pub hinf_loop_kappa_max: f64,
    /// `sup_w |L(jw)|` at `kappa_min` (grid).
    pub hinf_loop_kappa_min: f64,
    /// The round-trip delay the roots are counted at (s).
    pub rtt: f64,
    /// Right-half-plane roots at `rtt`, `kappa_max` (`None` when a root lies on the axis).
    pub rhp_roots_kappa_max: Option<usize>,
    /// Right-half-plane roots at `rtt`, `kappa_min`.
    pub rhp_roots_kappa_min: Option<usize>,
    /// Right-half-plane roots without delay, `kappa_max`.
    pub rhp_roots_no_delay: Option<usize>,
    /// Delay margin (round trip, s) at `kappa_max`; `None`: infinite.
    pub delay_margin_rtt: Option<f64>,
    /// Delay margin (round trip, s) at `kappa_min`; `None`: infinite.
    pub delay_margin_rtt_kappa_min: Option<f64>,
    /// Stable at `rtt` for both frozen ends.
    pub stable_at_rtt: bool,
}

/// Every reading of the trilateral checker; `Copy`, no heap.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrilateralReport {
    /// Circle criterion (21).
    pub circle: CircleCriterion,
    /// Small gain (22)-(27).
    pub small_gain: SmallGainReport,
    /// Exact delayed LTI loop.
    pub lti: LtiReport,
    /// Both of the paper's conditions hold: (21) in the dead-zone sector and (24).
    pub paper_conditions_hold: bool,
}

/// Why the checker could not run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TrilateralError {
    /// A parameter is out of range.
    Config(ConfigError),
    /// A transfer function could not be formed.
    Tf(TfError),
    /// A norm is unbounded (cannot happen with positive impedances; reported, not panicked).
    Unbounded(&'static str),
    /// The delayed-loop test failed.
    Delayed(DelayedLoopError),
}

impl core::fmt::Display for TrilateralError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            TrilateralError::Config(e) => write!(f, "{e}"),
            TrilateralError::Tf(e) => write!(f, "{e}"),
            TrilateralError::Unbounded(w) => write!(f, "{w} has no finite norm"),
            TrilateralError::Delayed(e) => write!(f, "{e}"),
        }
    }
}

impl core::error::Error for TrilateralError {}

impl From<TfError> for TrilateralError {
    fn from(e: TfError) -> Self {
        TrilateralError::Tf(e)
    }
}

fn l1(h: &TransferFunction, what: &'static str) -> Result<L1Norm, TrilateralError> {
    l1_norm(h).map_err(|_| TrilateralError::Unbounded(what))
}

fn hinf(h: &TransferFunction, what: &'static str) -> Result<f64, TrilateralError> {
    hinf_norm(h, FrequencyGrid::default())
        .map(|n| n.peak)
        .map_err(|_| TrilateralError::Unbounded(what))
}

/// The checker: every reading for `p` with the round-trip delay `rtt` (s, >= 0).
pub fn trilateral_check(
    p: &TrilateralParams,
    rtt: f64,
) -> Result<TrilateralReport, TrilateralError> {
    p.validate().map_err(TrilateralError::Config)?;
    check_range("rtt", rtt, 0.0, 1e3).map_err(TrilateralError::Config)?;
    let y = p.z_y();
    let circle = circle_criterion(y.m, y.b, y.k, p.kappa_min, p.kappa_max)
        .map_err(TrilateralError::Config)?;

    let xi7 = p.xi7(p.kappa_max)?;
    let xi1 = p.xi1()?;
    let gt = p.g_t()?;
    let sigma1 = xi1.series(&xi7)?;
    let l1_xi7 = l1(&xi7, "Xi_7")?;
    let l1_xi1 = l1(&xi1, "Xi_1")?;
    let l1_xi3 = l1(&gt, "Xi_3")?;
    let l1_sigma1 = l1(&sigma1, "Sigma_1")?;
    let l1_sigma2 = l1_xi3;
    let product = l1_sigma1.value * l1_sigma2.value;
    let product_upper = l1_sigma1.upper() * l1_sigma2.upper();
    // [mirror] eq. (24), with the strict inequality a small-gain theorem needs.
    let holds = product_upper < 1.0;
    let uppers = [l1_xi7.upper(), l1_xi1.upper(), l1_xi3.upper()];
    let factorwise_holds = uppers.iter().all(|&u| u <= 1.0) && uppers.iter().any(|&u| u < 1.0);
    let hinf_xi7 = hinf(&xi7, "Xi_7")?;
    let printed_25_27_holds =
        hinf_xi7 <= 1.0 && hinf(&xi1, "Xi_1")? <= 1.0 && hinf(&gt, "Xi_3")? <= 1.0;
    let reason = if holds {
        None
    } else if product >= 1.0 {
        Some("||Sigma_1||_1 ||Sigma_2||_1 >= 1 (eq. 24 is only sufficient)")
    } else {
        Some("the product is within its numerical error bound of 1")
    };
    let small_gain = SmallGainReport {
        l1_xi7,
        l1_xi1,
        l1_xi3,
        l1_sigma1,
        l1_sigma2,
        product,
        product_upper,
        holds,
        factorwise_holds,
        printed_25_27_holds,
        l1_xi7_kappa_min: l1(&p.xi7(p.kappa_min)?, "Xi_7")?,
        l1_xi7_printed_22: l1(&p.xi7_printed_22(p.kappa_max)?, "Xi_7 (printed)")?.value,
        hinf_xi7,
        reason,
    };

    let l_max = p.loop_gain(p.kappa_max)?;
    let l_min = p.loop_gain(p.kappa_min)?;
    let roots = |l: &TransferFunction, t: f64| match rhp_roots(l, t) {
        Ok(n) => Ok(Some(n)),
        Err(DelayedLoopError::RootOnAxis(_)) => Ok(None),
        Err(e) => Err(TrilateralError::Delayed(e)),
    };
    let rhp_roots_kappa_max = roots(&l_max, rtt)?;
    let rhp_roots_kappa_min = roots(&l_min, rtt)?;
    let lti = LtiReport {
        hinf_loop_kappa_max: hinf(&l_max, "L")?,
        hinf_loop_kappa_min: hinf(&l_min, "L")?,
        rtt,
        rhp_roots_kappa_max,
        rhp_roots_kappa_min,
        rhp_roots_no_delay: roots(&l_max, 0.0)?,
        delay_margin_rtt: delay_margin(&l_max).map_err(TrilateralError::Delayed)?,
        delay_margin_rtt_kappa_min: delay_margin(&l_min).map_err(TrilateralError::Delayed)?,
        stable_at_rtt: rhp_roots_kappa_max == Some(0) && rhp_roots_kappa_min == Some(0),
    };
    Ok(TrilateralReport {
        circle,
        small_gain,
        lti,
        paper_conditions_hold: circle.dead_zone.holds && holds,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn z(m: f64, b: f64, k: f64) -> Impedance {
        Impedance::mbk(m, b, k).unwrap()
    }

    /// The nominal scenario-1 set with every local, feedback and coupling damping set to `b`
    /// (`None`: the nominal dampings).
    fn set(b: Option<f64>, pfl_arm: Impedance) -> TrilateralParams {
        let d = |nominal: f64| b.unwrap_or(nominal);
        TrilateralParams {
            therapist_arm: z(1.0, 10.0, 300.0),
            therapist_local: z(0.5, d(20.0), 20.0),
            feedback: z(0.1, d(10.0), 150.0),
            pfl_arm,
            pfl_local: z(0.5, d(20.0), 10.0),
            pfl_coupling: z(0.1, d(20.0), 250.0),
            pil_arm: z(1.0, 6.0, 20.0),
            pil_local: z(0.5, d(45.0), 5.0),
            kappa_min: 350.0,
            kappa_max: 400.0,
        }
    }

    fn close(a: f64, b: f64, rel: f64) -> bool {
        (a - b).abs() <= rel * b.abs()
    }

    #[test]
    fn nominal_set_matches_the_reference_numbers() {
        let r = trilateral_check(&set(None, z(1.0, 6.0, 20.0)), 0.2).unwrap();
        let s = r.small_gain;
        assert!(close(s.l1_xi7.value, 0.9412, 5e-4), "{}", s.l1_xi7.value);
        assert!(close(s.l1_xi1.value, 0.8929, 5e-4), "{}", s.l1_xi1.value);
        assert!(close(s.l1_xi3.value, 0.3746, 5e-4), "{}", s.l1_xi3.value);
        assert!(
            close(s.l1_sigma1.value, 0.8403, 5e-4),
            "{}",
            s.l1_sigma1.value
        );
        assert!(close(s.product, 0.3148, 5e-4), "{}", s.product);
        assert!(s.holds && s.factorwise_holds && s.printed_25_27_holds);
        assert!(close(s.l1_xi7_kappa_min.value, 0.9333, 5e-4));
        assert!(
            close(s.l1_xi7_printed_22, 1.2684, 5e-4),
            "{}",
            s.l1_xi7_printed_22
        );
        assert!(close(r.lti.hinf_loop_kappa_max, 0.2682, 5e-3));
        assert_eq!(r.lti.rhp_roots_kappa_max, Some(0));
        assert_eq!(r.lti.delay_margin_rtt, None);
        assert!(r.paper_conditions_hold);
        // The resisting phase-II arm: product 0.1728.
        let r = trilateral_check(&set(None, z(1.0, 20.0, 250.0)), 0.2).unwrap();
        assert!(
            close(r.small_gain.product, 0.1728, 5e-4),
            "{}",
            r.small_gain.product
        );
    }

    #[test]
    fn low_damping_sets_sufficient_not_necessary_and_a_real_delay_margin() {
        // b = 6: (24) fails, yet sup|L| < 1: stable at every delay.
        let r = trilateral_check(&set(Some(6.0), z(1.0, 6.0, 20.0)), 0.2).unwrap();
        assert!(
            close(r.small_gain.product, 1.3283, 5e-4),
            "{}",
            r.small_gain.product
        );
        assert!(!r.small_gain.holds && !r.small_gain.factorwise_holds);
        assert!(!r.small_gain.printed_25_27_holds);
        assert!(
            close(r.lti.hinf_loop_kappa_max, 0.8142, 5e-3),
            "{}",
            r.lti.hinf_loop_kappa_max
        );
        assert!(close(r.lti.hinf_loop_kappa_min, 0.8252, 5e-3));
        assert_eq!(r.lti.delay_margin_rtt, None);
        assert_eq!(r.lti.rhp_roots_kappa_max, Some(0));
        // b = 2: two roots at 0.05 and 0.2 s, none without delay, margin 0.0358 s.
        let p = set(Some(2.0), z(1.0, 6.0, 20.0));
        let r = trilateral_check(&p, 0.2).unwrap();
        assert!(
            close(r.small_gain.product, 3.6289, 5e-4),
            "{}",
            r.small_gain.product
        );
        assert_eq!(r.lti.rhp_roots_no_delay, Some(0));
        assert_eq!(r.lti.rhp_roots_kappa_max, Some(2));
        assert_eq!(r.lti.rhp_roots_kappa_min, Some(2));
        let tc = r.lti.delay_margin_rtt.unwrap();
        assert!(close(tc, 0.03582, 0.02), "{tc}");
        assert_eq!(
            trilateral_check(&p, 0.05).unwrap().lti.rhp_roots_kappa_max,
            Some(2)
        );
        assert_eq!(
            trilateral_check(&p, 0.9 * tc)
                .unwrap()
                .lti
                .rhp_roots_kappa_max,
            Some(0)
        );
        // (21) holds for this set (8 > 1.53) in the paper's sector: only (24) sees it.
        assert!(r.circle.paper.holds && !r.circle.dead_zone.holds && !r.circle.printed_21);
        // b = 3: margin 0.0794 s.
        let r = trilateral_check(&set(Some(3.0), z(1.0, 6.0, 20.0)), 0.2).unwrap();
        assert!(close(r.lti.delay_margin_rtt.unwrap(), 0.07939, 0.02));
        assert_eq!(r.lti.rhp_roots_kappa_max, Some(2));
    }

    #[test]
    fn the_factorwise_and_printed_readings_differ_where_the_specification_says() {
        // Xi_7 = 400/(1.5 s^2 + 35.85 s + 425): sup |.| = 0.941 <= 1, but ||.||_1 = 1.024.
        let h = TransferFunction::new(&[400.0], &[1.5, 35.85, 425.0]).unwrap();
        let sup = hinf_norm(&h, FrequencyGrid::default()).unwrap().peak;
        let n = l1_norm(&h).unwrap().value;
        assert!(
            close(sup, 0.9412, 1e-3) && close(n, 1.0239, 1e-3),
            "{sup} {n}"
        );
        let mut p = set(None, z(1.0, 6.0, 20.0));
        p.pil_local = z(0.5, 29.85, 5.0);
        let r = trilateral_check(&p, 0.2).unwrap();
        assert!(r.small_gain.printed_25_27_holds && !r.small_gain.factorwise_holds);
        assert!(
            r.small_gain.holds,
            "the product still holds: factor-wise is only sufficient"
        );
    }

    #[test]
    fn bad_bounds_are_refused_by_name() {
        let mut p = set(None, z(1.0, 6.0, 20.0));
        p.kappa_max = 100.0;
        match trilateral_check(&p, 0.2) {
            Err(TrilateralError::Config(e)) => assert_eq!(e.parameter(), "kappa_max"),
            other => panic!("{other:?}"),
        }
        let p = set(None, z(1.0, 6.0, 20.0));
        match trilateral_check(&p, -1.0) {
            Err(TrilateralError::Config(e)) => assert_eq!(e.parameter(), "rtt"),
            other => panic!("{other:?}"),
        }
    }
}
