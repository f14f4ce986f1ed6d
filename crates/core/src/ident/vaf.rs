//! Variance accounted for (\[lar\] eq. 28): `VAF = 100 (1 - var(y - Phi theta) / var(y))` (%).

use super::least_squares::MbkFit;

/// The VAF (%) of a fit over its own samples, population variances in both (the offset of
/// `y` does not matter). NaN when `y` has no variance.
pub fn vaf(fit: &MbkFit) -> f64 {
    let n = fit.n as f64;
    if fit.n == 0 {
        return f64::NAN;
    }
    let var_y = fit.sum_y2 / n - (fit.sum_y / n) * (fit.sum_y / n);
    let var_r = fit.sum_r2 / n - (fit.sum_r / n) * (fit.sum_r / n);
    if var_y.is_nan() || var_y <= 0.0 {
        return f64::NAN;
    }
    100.0 * (1.0 - var_r.max(0.0) / var_y)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vaf_of_exact_and_of_useless_fits() {
        let exact = MbkFit {
            theta: [1.0; 3],
            n: 10,
            sum_r2: 0.0,
            sum_r: 0.0,
            sum_y: 5.0,
            sum_y2: 10.0,
        };
        assert_eq!(vaf(&exact), 100.0);
        // Residual = y minus its mean: VAF 0.
        let useless = MbkFit {
            sum_r2: 7.5,
            sum_r: 0.0,
            ..exact
        };
        assert!(vaf(&useless).abs() < 1e-12);
        // The offset of the residual does not count (a constant residual is no variance).
        let offset = MbkFit {
            sum_r2: 10.0 * 0.25,
            sum_r: 10.0 * 0.5,
            ..exact
        };
        assert!((vaf(&offset) - 100.0).abs() < 1e-12);
    }
}
