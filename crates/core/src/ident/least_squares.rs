//! Streaming least squares of `y = phi . theta` with three parameters (\[lar\] eq. 27:
//! `phi = [dp'', dp', dp]`, `y = -df`, `theta = [M, B, K]`).
//!
//! The accumulator keeps `Phi^T Phi` (3x3), `Phi^T y`, `sum y`, `sum y^2`, `sum phi` and `n`, so
//! the fit and its residual statistics can be read at any sample without the data:
//! `sum r^2 = y^T y - 2 theta^T Phi^T y + theta^T Phi^T Phi theta`,
//! `sum r = sum y - theta^T sum phi` (\[lar\] spec sec. 4.7).

use nalgebra::{Matrix3, Vector3};

/// Largest accepted condition number (1-norm) of the column-scaled normal matrix.
pub const MAX_CONDITION: f64 = 1e12;

/// Running sums of one least-squares problem.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MbkAccumulator {
    ata: Matrix3<f64>,
    aty: Vector3<f64>,
    sum_phi: Vector3<f64>,
    sum_y: f64,
    sum_y2: f64,
    n: usize,
}

/// A solved fit with its residual statistics.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MbkFit {
    /// `[M (kg), B (N s/m), K (N/m)]`.
    pub theta: [f64; 3],
    /// Number of samples.
    pub n: usize,
    /// Sum of squared residuals (N^2).
    pub sum_r2: f64,
    /// Sum of residuals (N).
    pub sum_r: f64,
    /// Sum of `y` (N).
    pub sum_y: f64,
    /// Sum of `y^2` (N^2).
    pub sum_y2: f64,
}

impl MbkFit {
    /// True when M, B and K are all > 0.
    pub fn all_positive(&self) -> bool {
        self.theta.iter().all(|&x| x > 0.0)
    }
}

impl Default for MbkAccumulator {
    fn default() -> Self {
        Self::new()
    }
}

impl MbkAccumulator {
    /// Empty sums.
    pub const fn new() -> Self {
        Self {
            ata: Matrix3::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
            aty: Vector3::new(0.0, 0.0, 0.0),
            sum_phi: Vector3::new(0.0, 0.0, 0.0),
            sum_y: 0.0,
            sum_y2: 0.0,
            n: 0,
        }
    }

    /// Adds one sample. Returns false (and adds nothing) for a non-finite sample.
    pub fn add(&mut self, phi: [f64; 3], y: f64) -> bool {
        if !(y.is_finite() && phi.iter().all(|x| x.is_finite())) {
            return false;
        }
        let p = Vector3::from(phi);
        self.ata += p * p.transpose();
        self.aty += p * y;
        self.sum_phi += p;
        self.sum_y += y;
        self.sum_y2 += y * y;
        self.n += 1;
        true
    }

    /// Number of samples added.
    pub fn len(&self) -> usize {
        self.n
    }

    /// True before the first sample.
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// The least-squares solution, or `None` when the normal matrix is singular or its
    /// column-scaled condition number (1-norm) exceeds [`MAX_CONDITION`].
    pub fn solve(&self) -> Option<MbkFit> {
        if self.n < 3 {
            return None;
        }
        // Column scaling D A D with D = diag(1/sqrt(a_ii)).
        let mut d = Vector3::zeros();
        for i in 0..3 {
            let a = self.ata[(i, i)];
            if !(a > 0.0 && a.is_finite()) {
                return None;
            }
            d[i] = 1.0 / libm::sqrt(a);
        }
        let dm = Matrix3::from_diagonal(&d);
        let scaled = dm * self.ata * dm;
        let inv = scaled.try_inverse()?;
        let cond = norm1(&scaled) * norm1(&inv);
        if !(cond.is_finite() && cond <= MAX_CONDITION) {
            return None;
        }
        let theta = dm * inv * (dm * self.aty);
        let sum_r2 = self.sum_y2 - 2.0 * theta.dot(&self.aty) + theta.dot(&(self.ata * theta));
        let sum_r = self.sum_y - theta.dot(&self.sum_phi);
        Some(MbkFit {
            theta: [theta[0], theta[1], theta[2]],
            n: self.n,
            sum_r2: sum_r2.max(0.0),
            sum_r,
            sum_y: self.sum_y,
            sum_y2: self.sum_y2,
        })
    }
}

fn norm1(a: &Matrix3<f64>) -> f64 {
    let mut best: f64 = 0.0;
    for j in 0..3 {
        let s = libm::fabs(a[(0, j)]) + libm::fabs(a[(1, j)]) + libm::fabs(a[(2, j)]);
        best = best.max(s);
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    fn data(k: usize) -> ([f64; 3], f64) {
        let t = k as f64 * 1e-3;
        let phi = [
            libm::sin(7.0 * t),
            libm::cos(3.0 * t) - 1.0,
            t * t + 0.1 * libm::sin(11.0 * t),
        ];
        let y = 1.9 * phi[0] + 55.0 * phi[1] + 1450.0 * phi[2];
        (phi, y)
    }

    #[test]
    fn exact_data_is_recovered_with_zero_residual() {
        let mut acc = MbkAccumulator::new();
        for k in 0..400 {
            let (phi, y) = data(k);
            acc.add(phi, y);
        }
        let fit = acc.solve().unwrap();
        assert!((fit.theta[0] - 1.9).abs() < 1e-6);
        assert!((fit.theta[1] - 55.0).abs() < 1e-6);
        assert!((fit.theta[2] - 1450.0).abs() < 1e-5);
        assert!(fit.sum_r2 < 1e-9 * fit.sum_y2);
    }

    #[test]
    fn streaming_residuals_equal_the_batch_ones() {
        let mut acc = MbkAccumulator::new();
        let mut rows = [([0.0; 3], 0.0); 300];
        for (k, row) in rows.iter_mut().enumerate() {
            let (phi, y) = data(k);
            let noise = 0.3 * libm::sin(k as f64 * 1.7);
            *row = (phi, y + noise);
            acc.add(phi, y + noise);
        }
        let fit = acc.solve().unwrap();
        let (mut r2, mut r1) = (0.0, 0.0);
        for (phi, y) in rows {
            let r = y - (fit.theta[0] * phi[0] + fit.theta[1] * phi[1] + fit.theta[2] * phi[2]);
            r2 += r * r;
            r1 += r;
        }
        assert!(
            (fit.sum_r2 - r2).abs() <= 1e-9 * r2.max(1.0),
            "{} {r2}",
            fit.sum_r2
        );
        assert!((fit.sum_r - r1).abs() <= 1e-9 * fit.sum_y.abs().max(1.0));
    }

    #[test]
    fn collinear_regressors_are_refused() {
        let mut acc = MbkAccumulator::new();
        for k in 0..50 {
            let x = k as f64;
            acc.add([x, 2.0 * x, 1.0], x);
        }
        assert!(acc.solve().is_none());
        assert!(!acc.add([f64::NAN, 0.0, 0.0], 1.0));
        assert!(MbkAccumulator::new().solve().is_none());
    }
}
