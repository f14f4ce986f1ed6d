//! Small no_std helpers on fixed-size vectors shared by the control laws.

use nalgebra::SVector;

/// True when every component is finite.
#[inline]
pub fn all_finite<const N: usize>(v: &SVector<f64, N>) -> bool {
    v.iter().all(|x| x.is_finite())
}

/// Largest absolute component (the infinity norm); NaN if any component is NaN.
#[inline]
pub fn max_abs<const N: usize>(v: &SVector<f64, N>) -> f64 {
    let mut m = 0.0_f64;
    for &x in v.iter() {
        if x.is_nan() {
            return f64::NAN;
        }
        let a = libm::fabs(x);
        if a > m {
            m = a;
        }
    }
    m
}

/// Euclidean norm.
#[inline]
pub fn norm<const N: usize>(v: &SVector<f64, N>) -> f64 {
    libm::sqrt(v.dot(v))
}

/// Scales `v` down so that its Euclidean norm is at most `limit` (direction kept).
/// Returns the limited vector and whether it was scaled.
#[inline]
pub fn saturate_norm<const N: usize>(v: SVector<f64, N>, limit: f64) -> (SVector<f64, N>, bool) {
    let n = norm(&v);
    if n > limit && n > 0.0 {
        (v * (limit / n), true)
    } else {
        (v, false)
    }
}

/// Sanity check of an input vector: finite and every component within `limit`.
/// Returns the fault to raise, `Fault::NONE` when the input is usable.
#[inline]
pub fn check_input<const N: usize>(v: &SVector<f64, N>, limit: f64) -> crate::Fault {
    // One comparison per component on the fast path: NaN compares false.
    let mut ok = true;
    for &x in v.iter() {
        ok &= x.abs() <= limit;
    }
    if ok {
        crate::Fault::NONE
    } else if !all_finite(v) {
        crate::Fault::NON_FINITE_INPUT
    } else {
        crate::Fault::INPUT_OUT_OF_RANGE
    }
}
