//! Parameter adaptation with projection, \[aan\] eq. (20), and robust-gain adaptation with a
//! cap, eq. (22).
//!
//! ```text
//! delta_hat <- clamp(delta_hat - dt Psi R_x^T eps, [lo, hi])      (20) + projection
//! gamma_hat <- min(gamma_max, gamma_hat + dt rho |eps|_1)          (22) + cap
//! ```
//!
//! `Psi` is diagonal (its entries `>= 0`), so `Psi^T = Psi`. The box is
//! `[lo_i, hi_i] = [box_lo, box_hi] x delta_hat_i(0)`, ordered when the nominal value is
//! negative; a parameter that is zero in the nominal model stays zero. For a diagonal `Psi`
//! and a box that contains the true `delta` the clamp never increases
//! `delta_tilde^T Psi^-1 delta_tilde`, so the Lyapunov argument survives it.

use nalgebra::SVector;

/// The parameter estimate `delta_hat` with its box.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ParameterEstimate<const P: usize> {
    initial: SVector<f64, P>,
    delta_hat: SVector<f64, P>,
    psi: SVector<f64, P>,
    lo: SVector<f64, P>,
    hi: SVector<f64, P>,
    project: bool,
}

impl<const P: usize> ParameterEstimate<P> {
    /// Starts at `delta_hat0` with the diagonal gains `psi` and the box ratios
    /// `box_lo <= 1 <= box_hi`; `project = false` turns the clamp off (study only).
    pub fn new(
        delta_hat0: SVector<f64, P>,
        psi: SVector<f64, P>,
        box_lo: f64,
        box_hi: f64,
        project: bool,
    ) -> Self {
        let a = delta_hat0 * box_lo;
        let b = delta_hat0 * box_hi;
        Self {
            initial: delta_hat0,
            delta_hat: delta_hat0,
            psi,
            lo: a.zip_map(&b, f64::min),
            hi: a.zip_map(&b, f64::max),
            project,
        }
    }

    /// One Euler step of eq. (20) with `g = R_x^T eps`, then the projection. Returns the
    /// number of components on a face of the box after the step.
    pub fn update(&mut self, dt: f64, g: &SVector<f64, P>) -> u32 {
        // [aan] eq. (20): delta_hat_dot = -Psi R_x^T eps
        let mut on_face = 0;
        for i in 0..P {
            let mut v = self.delta_hat[i] - dt * self.psi[i] * g[i];
            if self.project {
                if v <= self.lo[i] {
                    v = self.lo[i];
                    on_face += 1;
                } else if v >= self.hi[i] {
                    v = self.hi[i];
                    on_face += 1;
                }
            }
            self.delta_hat[i] = v;
        }
        on_face
    }

    /// The estimate `delta_hat`.
    pub fn delta_hat(&self) -> &SVector<f64, P> {
        &self.delta_hat
    }

    /// The initial estimate `delta_hat(0)`.
    pub fn initial(&self) -> &SVector<f64, P> {
        &self.initial
    }

    /// The box `(lo, hi)`.
    pub fn bounds(&self) -> (&SVector<f64, P>, &SVector<f64, P>) {
        (&self.lo, &self.hi)
    }

    /// True when every component lies in its box (always, with the projection on).
    pub fn in_box(&self) -> bool {
        (0..P).all(|i| self.delta_hat[i] >= self.lo[i] && self.delta_hat[i] <= self.hi[i])
    }

    /// `|delta_hat - delta_hat(0)|` (Euclidean, in the parameters' mixed SI units).
    pub fn drift(&self) -> f64 {
        crate::math::norm(&(self.delta_hat - self.initial))
    }

    /// Back to `delta_hat(0)`.
    pub fn reset(&mut self) {
        self.delta_hat = self.initial;
    }

    /// Test hook for a named wrong implementation: the adaptation with the sign flipped.
    #[cfg(any(test, feature = "wrong-implementations"))]
    pub(crate) fn flip_gain(&mut self) {
        self.psi = -self.psi;
    }
}

/// The robust gain `gamma_hat` (N) of the switching term, eq. (22), with its cap.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobustGain {
    gamma0: f64,
    gamma: f64,
    rho: f64,
    cap: f64,
}

impl RobustGain {
    /// `gamma_hat(0) = gamma0 > 0` (N), rate `rho >= 0` (N s/m), cap `gamma_max` (N; infinite
    /// turns the cap off).
    pub fn new(gamma0: f64, rho: f64, gamma_max: f64) -> Self {
        Self {
            gamma0,
            gamma: gamma0,
            rho,
            cap: gamma_max,
        }
    }

    /// One Euler step of eq. (22) with `|eps|_1` (m/s); returns true when the cap holds it.
    pub fn update(&mut self, dt: f64, eps_l1: f64) -> bool {
        // [aan] eq. (22): gamma_hat_dot = rho |eps|_1 (>= 0: the gain never decreases)
        let g = self.gamma + dt * self.rho * eps_l1;
        if g >= self.cap {
            self.gamma = self.cap;
            true
        } else {
            self.gamma = g;
            false
        }
    }

    /// `gamma_hat` (N).
    pub fn gamma(&self) -> f64 {
        self.gamma
    }

    /// Back to `gamma0`.
    pub fn reset(&mut self) {
        self.gamma = self.gamma0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::SVector;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn estimates_never_leave_their_box(
            d0 in proptest::collection::vec(-1.0f64..1.0, 5),
            steps in proptest::collection::vec(proptest::collection::vec(-1e3f64..1e3, 5), 1..60),
        ) {
            let mut d = SVector::<f64, 5>::from_iterator(d0.iter().copied());
            d[2] = 0.0; // a zero parameter stays zero
            let mut est = ParameterEstimate::new(d, SVector::repeat(42.0), 0.5, 2.0, true);
            for g in &steps {
                est.update(1e-3, &SVector::from_iterator(g.iter().copied()));
                prop_assert!(est.in_box());
                prop_assert_eq!(est.delta_hat()[2], 0.0);
            }
        }

        #[test]
        fn the_robust_gain_is_non_decreasing_and_capped(
            eps in proptest::collection::vec(0.0f64..10.0, 1..200),
        ) {
            let mut g = RobustGain::new(0.25, 1.6, 2.0);
            let mut last = g.gamma();
            for e in eps {
                g.update(1e-3, e);
                prop_assert!(g.gamma() >= last && g.gamma() <= 2.0);
                last = g.gamma();
            }
        }
    }

    #[test]
    fn the_adaptation_moves_against_the_gradient() {
        // Named wrong implementation: `+ dt Psi R^T eps` would move up here.
        let mut est = ParameterEstimate::new(
            SVector::<f64, 2>::new(1.0, -1.0),
            SVector::repeat(10.0),
            0.5,
            2.0,
            true,
        );
        est.update(1e-3, &SVector::<f64, 2>::new(1.0, 1.0));
        assert!((est.delta_hat()[0] - 0.99).abs() < 1e-12);
        assert!((est.delta_hat()[1] + 1.01).abs() < 1e-12);
        // a negative nominal value gets the ordered box [-2, -0.5]
        let (lo, hi) = est.bounds();
        assert_eq!((lo[1], hi[1]), (-2.0, -0.5));
        let n = est.update(1.0, &SVector::<f64, 2>::new(1.0, 1.0));
        assert_eq!(n, 2);
        assert_eq!(*est.delta_hat(), SVector::<f64, 2>::new(0.5, -2.0));
    }

    #[test]
    fn without_projection_the_estimate_leaves_the_box() {
        let mut est = ParameterEstimate::new(
            SVector::<f64, 1>::new(1.0),
            SVector::repeat(10.0),
            0.5,
            2.0,
            false,
        );
        est.update(1.0, &SVector::<f64, 1>::new(1.0));
        assert!(!est.in_box());
    }
}
