//! The circle criterion for the guidance-fixture loop of \[mirror\] sec. III (Theorem II,
//! Khalil): the feedback of `Xi_2 = 1/Z_Y` with a gain `xi(t)` in the sector
//! `[xi_1, xi_2]` is absolutely stable, for any time variation of `xi`, if
//! `Z(s) = [1 + xi_2 Xi_2][1 + xi_1 Xi_2]^-1` is strictly positive real (SPR).
//!
//! For `Z_Y = M_Y s^2 + B_Y s + K_Y` (the PIL robot's local impedance plus the limb's:
//! `M_Y = M_th,PIL + M_PIL`, ...), `Z = (Z_Y + xi_2)/(Z_Y + xi_1)` has stable poles and
//! `Z(inf) = 1`, so SPR <=> `Re Z(jw) > 0` for all `w` <=>
//! `(K_Y + xi_1 - M_Y w^2)(K_Y + xi_2 - M_Y w^2) + B_Y^2 w^2 > 0` for all `w >= 0` <=>
//! (the minimum over `w^2` of that quadratic)
//! `B_Y > sqrt(M_Y) (sqrt(K_Y + xi_2) - sqrt(K_Y + xi_1))`: eq. (21) corrected.
//!
//! Two sectors are reported: the paper's `[kappa_min, kappa_max]` (the fixture without a
//! dead zone) and `[0, kappa_max]`, the sector of the fixture with its dead zone (strictly,
//! the one the circle criterion needs). The printed eq. (21),
//! `(1 + kappa)(K_Y + kappa_min) + B_Y^2 w^2 > (1 + kappa) M_Y w^2` with `kappa = kappa_max -
//! kappa_min`, is dimensionally inconsistent; taken for all `w` it demands
//! `B_Y^2 >= (1 + kappa) M_Y` (a verdict that depends on the unit of length). It is reported
//! as a diagnostic only ([`CircleCriterion::printed_21`]).
//!
//! [`check_spr`] is a general SPR test of a proper transfer function, used to cross-check
//! the closed form.

use super::hinf::FrequencyGrid;
use super::poly::Hurwitz;
use super::positive_real::check_positive_real;
use super::tf::{TfError, TransferFunction};
use crate::error::{ConfigError, check_positive, check_range};

/// One reading of eq. (21): the damping there is, the damping it needs, the verdict.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CircleReading {
    /// Lower end of the sector (N/m).
    pub sector_min: f64,
    /// Upper end of the sector (N/m).
    pub sector_max: f64,
    /// `B_Y` (N s/m).
    pub b_y: f64,
    /// `sqrt(M_Y)(sqrt(K_Y + sector_max) - sqrt(K_Y + sector_min))` (N s/m).
    pub b_required: f64,
    /// `b_y - b_required` (N s/m); the criterion holds when it is `> 0`.
    pub margin: f64,
    /// `B_Y > B_required`: `Z` is SPR, the loop is absolutely stable in the sector.
    pub holds: bool,
}

/// Eq. (21) in both sector readings and the printed form.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CircleCriterion {
    /// The paper's sector `[kappa_min, kappa_max]` (a fixture without dead zone).
    pub paper: CircleReading,
    /// The dead-zone sector `[0, kappa_max]`.
    pub dead_zone: CircleReading,
    /// The printed eq. (21) for all `w`: `B_Y^2 >= (1 + kappa_max - kappa_min) M_Y` (SI).
    /// Diagnostic only: dimensionally inconsistent.
    pub printed_21: bool,
}

fn reading(m_y: f64, b_y: f64, k_y: f64, lo: f64, hi: f64) -> CircleReading {
    let b_required = libm::sqrt(m_y) * (libm::sqrt(k_y + hi) - libm::sqrt(k_y + lo));
    CircleReading {
        sector_min: lo,
        sector_max: hi,
        b_y,
        b_required,
        margin: b_y - b_required,
        holds: b_y > b_required,
    }
}

/// \[mirror\] eq. (21), corrected, for `Z_Y = (m_y, b_y, k_y)` (kg, N s/m, N/m; `m_y`,
/// `b_y` > 0, `k_y >= 0`) and the stiffness bounds `0 < kappa_min <= kappa_max` (N/m).
pub fn circle_criterion(
    m_y: f64,
    b_y: f64,
    k_y: f64,
    kappa_min: f64,
    kappa_max: f64,
) -> Result<CircleCriterion, ConfigError> {
    check_positive("m_y", m_y)?;
    check_positive("b_y", b_y)?;
    check_range("k_y", k_y, 0.0, f64::MAX)?;
    check_positive("kappa_min", kappa_min)?;
    check_range("kappa_max", kappa_max, kappa_min, f64::MAX)?;
    Ok(CircleCriterion {
        paper: reading(m_y, b_y, k_y, kappa_min, kappa_max),
        dead_zone: reading(m_y, b_y, k_y, 0.0, kappa_max),
        printed_21: b_y * b_y >= (1.0 + kappa_max - kappa_min) * m_y,
    })
}

/// `Z(s) = (Z_Y + xi_2)/(Z_Y + xi_1)`, the transfer function eq. (21) tests for SPR.
pub fn circle_transfer_function(
    m_y: f64,
    b_y: f64,
    k_y: f64,
    xi_1: f64,
    xi_2: f64,
) -> Result<TransferFunction, TfError> {
    TransferFunction::new(&[m_y, b_y, k_y + xi_2], &[m_y, b_y, k_y + xi_1])
}

/// Result of the SPR test of [`check_spr`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Spr {
    /// Strictly positive real.
    pub holds: bool,
    /// Smallest `Re H(jw)` found (over the grid, `w = 0` and `w -> inf`).
    pub min_re: f64,
    /// Where it was found (rad/s; infinity for the high-frequency limit).
    pub omega_at_min: f64,
    /// Why it fails, `None` when it holds.
    pub reason: Option<&'static str>,
}

/// SPR test of a proper transfer function: poles strictly in the left half-plane, positive
/// real (exact test of [`check_positive_real`]), and `Re H(jw) > 0` strictly on `grid`, at
/// `w = 0` and at `w -> inf` (for a biproper `H`, `D = H(inf) > 0`; for relative degree 1,
/// `lim w^2 Re H(jw) > 0` is not required here: such `H` are reported by the grid only).
pub fn check_spr(h: &TransferFunction, grid: FrequencyGrid) -> Spr {
    let fail = |reason, min_re, omega_at_min| Spr {
        holds: false,
        min_re,
        omega_at_min,
        reason: Some(reason),
    };
    if !h.is_proper() {
        return fail("improper", f64::NAN, f64::NAN);
    }
    if h.den().hurwitz() != Hurwitz::Strict {
        return fail(
            "poles not strictly in the left half-plane",
            f64::NAN,
            f64::NAN,
        );
    }
    let mut min_re = h.eval_jw(0.0).0;
    let mut omega_at_min = 0.0;
    let d = if h.relative_degree() == 0 {
        h.num().leading() / h.den().leading()
    } else {
        0.0
    };
    if h.relative_degree() == 0 && d < min_re {
        min_re = d;
        omega_at_min = f64::INFINITY;
    }
    for w in grid.points() {
        let re = h.eval_jw(w).0;
        if re < min_re {
            min_re = re;
            omega_at_min = w;
        }
    }
    if check_positive_real(h).is_err() {
        return fail("Re H(jw) < 0 at some frequency", min_re, omega_at_min);
    }
    if h.relative_degree() == 0 && d <= 0.0 {
        return fail("D = H(inf) <= 0", min_re, omega_at_min);
    }
    if min_re <= 0.0 {
        return fail("Re H(jw) reaches 0", min_re, omega_at_min);
    }
    Spr {
        holds: true,
        min_re,
        omega_at_min,
        reason: None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid_min(m: f64, b: f64, k: f64, lo: f64, hi: f64) -> f64 {
        // (K + lo - M w^2)(K + hi - M w^2) + B^2 w^2 on a dense grid of w^2.
        (0..200_000)
            .map(|i| {
                let x = i as f64 * 1e-2;
                (k + lo - m * x) * (k + hi - m * x) + b * b * x
            })
            .fold(f64::INFINITY, f64::min)
    }

    #[test]
    fn the_closed_form_agrees_with_a_frequency_grid_and_the_general_spr_test() {
        let grid = FrequencyGrid::new(1e-3, 1e4, 4000).unwrap();
        for &(m, b, k, lo, hi) in &[
            (1.5, 51.0, 25.0, 350.0, 400.0),
            (1.5, 8.0, 25.0, 350.0, 400.0),
            (1.0, 3.0, 20.0, 1.0, 400.0),
            (1.0, 3.0, 20.0, 350.0, 400.0),
            (1.0, 15.0, 20.0, 1.0, 400.0),
            (1.0, 16.5, 20.0, 1.0, 400.0),
        ] {
            let c = circle_criterion(m, b, k, lo, hi).unwrap();
            let by_grid = grid_min(m, b, k, lo, hi) > 0.0;
            assert_eq!(c.paper.holds, by_grid, "{m} {b} {k} [{lo}, {hi}]");
            let z = circle_transfer_function(m, b, k, lo, hi).unwrap();
            assert_eq!(
                check_spr(&z, grid).holds,
                c.paper.holds,
                "{m} {b} {k} [{lo}, {hi}]"
            );
        }
    }

    #[test]
    fn the_specification_numbers_and_the_printed_form() {
        // Nominal scenario 1: B_Y = 51, M_Y = 1.5, K_Y = 25, [350, 400]: needs 1.532.
        let c = circle_criterion(1.5, 51.0, 25.0, 350.0, 400.0).unwrap();
        assert!((c.paper.b_required - 1.532).abs() < 1e-3);
        assert!((c.dead_zone.b_required - 19.13).abs() < 1e-2);
        assert!(c.paper.holds && c.dead_zone.holds && c.printed_21);
        // b = 2: B_Y = 8 > 1.53 holds; the printed form rejects it (8 < 8.75), the dead-zone
        // reading too (8 < 19.13).
        let c = circle_criterion(1.5, 8.0, 25.0, 350.0, 400.0).unwrap();
        assert!(c.paper.holds && !c.dead_zone.holds && !c.printed_21);
        // A wrong closed form with the square roots' order swapped would always "hold":
        let wrong = 1.5f64.sqrt() * ((25.0f64 + 350.0).sqrt() - (25.0f64 + 400.0).sqrt());
        assert!(wrong < 0.0 && c.paper.b_required > 0.0);
        // Scenario 2 channel K_PIL = 15: [1, 400] needs 15.91, dead zone 16.02.
        let c = circle_criterion(1.0, 47.0, 20.0, 1.0, 400.0).unwrap();
        assert!((c.paper.b_required - 15.91).abs() < 1e-2);
        assert!((c.dead_zone.b_required - 16.02).abs() < 1e-2);
        assert_eq!(
            circle_criterion(0.0, 1.0, 1.0, 1.0, 2.0)
                .unwrap_err()
                .parameter(),
            "m_y"
        );
        assert_eq!(
            circle_criterion(1.0, 1.0, 1.0, 3.0, 2.0)
                .unwrap_err()
                .parameter(),
            "kappa_max"
        );
    }

    #[test]
    fn spr_refuses_unstable_and_negative_real_parts() {
        let grid = FrequencyGrid::default();
        let unstable = TransferFunction::new(&[1.0, 1.0], &[1.0, -1.0]).unwrap();
        assert!(!check_spr(&unstable, grid).holds);
        let ok = TransferFunction::new(&[1.0, 2.0], &[1.0, 1.0]).unwrap();
        assert!(check_spr(&ok, grid).holds);
        let neg = TransferFunction::new(&[-1.0, 2.0], &[1.0, 1.0]).unwrap();
        assert!(!check_spr(&neg, grid).holds);
    }
}
