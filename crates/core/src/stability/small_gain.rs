//! The small-gain condition of \[projection\], eq. (15): the teleoperated rehabilitation system
//! with projection-based reflection (12)-(14) or the augmented laws (16), (17) is bounded and
//! convergent for delays satisfying Assumption 1 if `||H_s||_1 ||Z_p^{-1}||_1 < 1`
//! (Theorems 1 and 2). `Z_p` is the patient's hand impedance of eq. (3).
//!
//! The condition is sufficient only: a product >= 1 means "not provable", never "unstable".
//! The verdict uses the upper ends of the certified L1 enclosures, so `Stable` is never
//! claimed on the strength of a numerical error.

use core::fmt;

use super::l1::{L1Norm, Unbounded, l1_norm};
use super::tf::TransferFunction;

/// Why eq. (15) could not certify stability.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum NotProvable {
    /// `H_s` has no finite L1 norm (e.g. `35 + 2/s`: the integrator).
    HsUnbounded(Unbounded),
    /// `Z_p^{-1}` has no finite L1 norm.
    ZpInverseUnbounded(Unbounded),
    /// `Z_p` is identically zero, so it has no inverse.
    ZpZero,
    /// The product is not below one.
    ProductNotBelowOne,
    /// The product is below one but the numerical enclosure reaches one.
    WithinErrorBound,
}

impl fmt::Display for NotProvable {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            NotProvable::HsUnbounded(u) => write!(f, "||H_s||_1 is unbounded: {u}"),
            NotProvable::ZpInverseUnbounded(u) => write!(f, "||Z_p^-1||_1 is unbounded: {u}"),
            NotProvable::ZpZero => write!(f, "Z_p is identically zero"),
            NotProvable::ProductNotBelowOne => {
                write!(
                    f,
                    "||H_s||_1 ||Z_p^-1||_1 >= 1 (the condition is only sufficient)"
                )
            }
            NotProvable::WithinErrorBound => {
                write!(f, "the product is within its numerical error bound of 1")
            }
        }
    }
}

/// The verdict of eq. (15).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Verdict {
    /// `||H_s||_1 ||Z_p^{-1}||_1 < 1`: bounded and convergent (Theorems 1, 2 of \[projection\]).
    Stable,
    /// Not provable by eq. (15), with the reason.
    NotProvable(NotProvable),
}

/// Result of the small-gain test.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SmallGain {
    /// `||H_s||_1`, when finite.
    pub hs_l1: Option<L1Norm>,
    /// `||Z_p^{-1}||_1`, when finite.
    pub zp_inv_l1: Option<L1Norm>,
    /// The product of the two norms (lower ends of the enclosures), when both are finite.
    pub product: Option<f64>,
    /// Upper end of the product's enclosure.
    pub product_upper: Option<f64>,
    /// Verdict.
    pub verdict: Verdict,
}

impl SmallGain {
    /// True when eq. (15) certifies stability.
    pub fn is_stable(&self) -> bool {
        self.verdict == Verdict::Stable
    }
}

/// Evaluates eq. (15) for the filter `hs` and the patient impedance `zp` (not its inverse).
pub fn small_gain(hs: &TransferFunction, zp: &TransferFunction) -> SmallGain {
    let hs_l1 = l1_norm(hs);
    let zp_inv = zp.inverse();
    let zp_inv_l1 = zp_inv.as_ref().ok().map(l1_norm);
    let mut out = SmallGain {
        hs_l1: hs_l1.ok(),
        zp_inv_l1: zp_inv_l1.and_then(|r| r.ok()),
        product: None,
        product_upper: None,
        verdict: Verdict::Stable,
    };
    let reason = match (hs_l1, zp_inv_l1) {
        (Err(u), _) => Some(NotProvable::HsUnbounded(u)),
        (_, None) => Some(NotProvable::ZpZero),
        (_, Some(Err(u))) => Some(NotProvable::ZpInverseUnbounded(u)),
        (Ok(a), Some(Ok(b))) => {
            let p = a.value * b.value;
            let pu = a.upper() * b.upper();
            out.product = Some(p);
            out.product_upper = Some(pu);
            if p >= 1.0 {
                Some(NotProvable::ProductNotBelowOne)
            } else if pu.is_nan() || pu >= 1.0 {
                Some(NotProvable::WithinErrorBound)
            } else {
                None
            }
        }
    };
    if let Some(r) = reason {
        out.verdict = Verdict::NotProvable(r);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tf(num: &[f64], den: &[f64]) -> TransferFunction {
        TransferFunction::new(num, den).unwrap()
    }

    #[test]
    fn the_seeds_gain_plus_integral_filter_is_not_provable_because_of_the_integrator() {
        let r = small_gain(
            &tf(&[35.0, 2.0], &[1.0, 0.0]),
            &tf(&[80.0, 5.0], &[1.0, 0.0]),
        );
        assert_eq!(
            r.verdict,
            Verdict::NotProvable(NotProvable::HsUnbounded(Unbounded::PoleAtOrigin))
        );
        assert_eq!(r.product, None);
        // ||Z_p^{-1}||_1 is still reported: 1/40.
        assert!((r.zp_inv_l1.unwrap().value - 0.025).abs() < 1e-10);
    }

    #[test]
    fn static_gain_35_with_the_seeds_patient_is_stable_with_product_0_875() {
        // ||35||_1 ||(80 + 5/s)^{-1}||_1 = 35 / 40.
        let r = small_gain(&tf(&[35.0], &[1.0]), &tf(&[80.0, 5.0], &[1.0, 0.0]));
        assert!(r.is_stable());
        assert!((r.product.unwrap() - 0.875).abs() < 1e-9);
    }

    #[test]
    fn a_product_above_one_is_not_provable_rather_than_unstable() {
        let r = small_gain(&tf(&[50.0], &[1.0]), &tf(&[80.0, 5.0], &[1.0, 0.0]));
        assert_eq!(
            r.verdict,
            Verdict::NotProvable(NotProvable::ProductNotBelowOne)
        );
        assert!((r.product.unwrap() - 1.25).abs() < 1e-9, "{r:?}");
        // A pure-spring patient 5/s has Z_p^{-1} = s/5: improper.
        let r = small_gain(&tf(&[1.0], &[1.0]), &tf(&[5.0], &[1.0, 0.0]));
        assert_eq!(
            r.verdict,
            Verdict::NotProvable(NotProvable::ZpInverseUnbounded(Unbounded::Improper))
        );
        let r = small_gain(&tf(&[1.0], &[1.0]), &tf(&[0.0], &[1.0]));
        assert_eq!(r.verdict, Verdict::NotProvable(NotProvable::ZpZero));
    }
}
