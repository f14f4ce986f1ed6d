//! Sliding surface and reference velocity, \[aan\] eqs. (7), (8) and (14).
//!
//! With `x_tilde = x - x_des` (m):
//!
//! ```text
//! eps      = xd_tilde + b1 x_tilde + b2 int x_tilde                   (7)
//! xd_ref   = xd_des - b1 x_tilde - b2 int x_tilde,  eps = xd - xd_ref  (8)
//! xdd_ref  = xdd_des - b1 xd_tilde - b2 x_tilde                       (d/dt of 8)
//! xi1 = xdd_ref - b3 eps,  xi2 = xd_ref                                (14)
//! ```
//!
//! With `b2 = (b1 / 2)^2` the surface `s^2 + b1 s + b2` is critically damped; the integral
//! removes constant errors. The integral is advanced by forward Euler after the control step.

use nalgebra::SVector;

/// The surface's quantities at one sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfaceState<const N: usize> {
    /// Position error `x_tilde = x - x_des` (m).
    pub x_tilde: SVector<f64, N>,
    /// Velocity error `xd_tilde` (m/s).
    pub xd_tilde: SVector<f64, N>,
    /// Sliding variable `eps` (m/s), eq. (7).
    pub eps: SVector<f64, N>,
    /// Reference velocity `xd_ref` (m/s), eq. (8).
    pub xd_ref: SVector<f64, N>,
    /// Reference acceleration `xdd_ref` (m/s^2).
    pub xdd_ref: SVector<f64, N>,
}

impl<const N: usize> SurfaceState<N> {
    /// The regressor's arguments of eq. (14): `(xi1, xi2) = (xdd_ref - b3 eps, xd_ref)`.
    pub fn xi(&self, b3: f64) -> (SVector<f64, N>, SVector<f64, N>) {
        (self.xdd_ref - self.eps * b3, self.xd_ref)
    }
}

/// The sliding surface with its integral state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SlidingSurface<const N: usize> {
    b1: f64,
    b2: f64,
    dt: f64,
    integral: SVector<f64, N>,
}

impl<const N: usize> SlidingSurface<N> {
    /// Gains `b1` (1/s), `b2` (1/s^2) and the sample period `dt` (s), already validated by
    /// [`crate::adaptive::AanRobotConfig`].
    pub fn new(b1: f64, b2: f64, dt: f64) -> Self {
        Self {
            b1,
            b2,
            dt,
            integral: SVector::zeros(),
        }
    }

    /// Evaluates eqs. (7), (8) and `xdd_ref` at the measured `x, xd` and desired
    /// `x_des, xd_des, xdd_des`.
    pub fn evaluate(
        &self,
        x: &SVector<f64, N>,
        xd: &SVector<f64, N>,
        x_des: &SVector<f64, N>,
        xd_des: &SVector<f64, N>,
        xdd_des: &SVector<f64, N>,
    ) -> SurfaceState<N> {
        let x_tilde = x - x_des;
        let xd_tilde = xd - xd_des;
        // [aan] eq. (8)
        let xd_ref = xd_des - x_tilde * self.b1 - self.integral * self.b2;
        // time derivative of eq. (8)
        let xdd_ref = xdd_des - xd_tilde * self.b1 - x_tilde * self.b2;
        // [aan] eq. (7)
        let eps = xd_tilde + x_tilde * self.b1 + self.integral * self.b2;
        SurfaceState {
            x_tilde,
            xd_tilde,
            eps,
            xd_ref,
            xdd_ref,
        }
    }

    /// Forward-Euler step of `int x_tilde`.
    pub fn integrate(&mut self, x_tilde: &SVector<f64, N>) {
        self.integral += x_tilde * self.dt;
    }

    /// `int x_tilde` (m s).
    pub fn integral(&self) -> &SVector<f64, N> {
        &self.integral
    }

    /// Integral back to zero.
    pub fn reset(&mut self) {
        self.integral = SVector::zeros();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector2;

    #[test]
    fn eps_is_xd_minus_xd_ref_and_xdd_ref_is_its_derivative() {
        let mut s = SlidingSurface::<2>::new(1.6, 0.64, 1e-3);
        s.integrate(&Vector2::new(0.3, -0.2));
        let (x, xd) = (Vector2::new(0.11, 0.2), Vector2::new(0.5, -0.1));
        let (xr, xdr, xddr) = (
            Vector2::new(0.1, 0.21),
            Vector2::new(0.45, 0.0),
            Vector2::new(1.0, 2.0),
        );
        let st = s.evaluate(&x, &xd, &xr, &xdr, &xddr);
        assert!((st.eps - (xd - st.xd_ref)).norm() < 1e-15);
        // eps = xd_tilde + b1 x_tilde + b2 int: a sign error on any term shows here
        let expect = (xd - xdr) + (x - xr) * 1.6 + Vector2::new(0.3, -0.2) * 1e-3 * 0.64;
        assert!((st.eps - expect).norm() < 1e-15);
        // d/dt xd_ref along a trajectory, by finite differences of a smooth pair
        let h = 1e-6;
        let traj = |t: f64| {
            (
                Vector2::new(libm::sin(t), libm::cos(2.0 * t)),
                Vector2::new(libm::cos(t), -2.0 * libm::sin(2.0 * t)),
            )
        };
        let des = |t: f64| {
            (
                Vector2::new(0.5 * t * t, t),
                Vector2::new(t, 1.0),
                Vector2::new(1.0, 0.0),
            )
        };
        let t = 0.4;
        let ev = |t: f64, integral: Vector2<f64>| {
            let mut s2 = SlidingSurface::<2>::new(1.6, 0.64, 1e-3);
            s2.integral = integral;
            let (x, xd) = traj(t);
            let (a, b, c) = des(t);
            s2.evaluate(&x, &xd, &a, &b, &c)
        };
        let i0 = Vector2::new(0.01, 0.02);
        let st0 = ev(t, i0);
        let ip = i0 + st0.x_tilde * h;
        let im = i0 - st0.x_tilde * h;
        let fd = (ev(t + h, ip).xd_ref - ev(t - h, im).xd_ref) / (2.0 * h);
        assert!((fd - st0.xdd_ref).norm() < 1e-6, "{fd} {}", st0.xdd_ref);
    }
}
