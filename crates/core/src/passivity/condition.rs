//! The strong-passivity stability condition, \[mtdpc\] eq. (27):
//! `xi_p + delta_th - xi_r >= 0`. The limb's excess of passivity `xi_p` must cover the
//! therapy terminal's shortage `delta_th <= 0` with the margin `xi_r`.

/// Verdict of condition (27).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StrongPassivity {
    /// `xi_p + delta_th - xi_r` (N s/m); non-negative when the condition holds.
    pub margin: f64,
    /// Whether (27) holds. False for any non-finite argument.
    pub holds: bool,
    /// The smallest limb EOP that would satisfy (27): `xi_r + |delta_th|` (N s/m) when the
    /// terminal is non-passive, `xi_r` otherwise.
    pub required_eop: f64,
}

/// Evaluates condition (27) for limb EOP `xi_p`, terminal index `delta_th` and margin `xi_r`
/// (all N s/m).
pub fn strong_passivity(xi_p: f64, delta_th: f64, xi_r: f64) -> StrongPassivity {
    let margin = xi_p + delta_th - xi_r;
    let shortage = if delta_th < 0.0 { -delta_th } else { 0.0 };
    StrongPassivity {
        margin,
        holds: margin.is_finite() && margin >= 0.0,
        required_eop: xi_r + shortage,
    }
}

/// The force reflection ratio the M-TDPC is expected to reach against a non-passive
/// terminal: `(xi_p - xi_r) / |delta_th|`, clamped to [0, 1] (\[mtdpc\], sec. VII.B).
pub fn predicted_reflection_ratio(xi_p: f64, xi_r: f64, delta_th: f64) -> f64 {
    let d = libm::fabs(delta_th);
    if d.is_nan() || d == 0.0 || !xi_p.is_finite() || !xi_r.is_finite() {
        return 1.0;
    }
    let r = (xi_p - xi_r) / d;
    r.clamp(0.0, 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_one_phases() {
        // Paper: xi_p = 8.05, delta_th = -3.92 (phase 1) and -15.67 (phase 2).
        let p1 = strong_passivity(8.05, -3.92, 1.05);
        assert!(p1.holds);
        assert!((p1.margin - 3.08).abs() < 1e-12);
        let p2 = strong_passivity(8.05, -15.67, 1.05);
        assert!(!p2.holds);
        assert!((p2.required_eop - 16.72).abs() < 1e-12);
        assert!(!strong_passivity(f64::NAN, 0.0, 0.0).holds);
    }

    #[test]
    fn predicted_ratio_of_simulation_two() {
        assert!((predicted_reflection_ratio(8.05, 1.05, -16.0) - 0.4375).abs() < 1e-12);
        assert_eq!(predicted_reflection_ratio(30.0, 1.0, -4.0), 1.0);
    }
}
