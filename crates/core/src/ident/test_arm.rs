//! Test support (compiled for tests only): the continuous-time mass-spring-damper every core
//! test of this family integrates, `M x'' + B x' + K x = u(t)`, by classical RK4.

/// The mass-spring-damper `m x'' + b x' + k x = u(t)` (kg, N s/m, N/m; u in N).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct MassSpringDamper {
    pub m: f64,
    pub b: f64,
    pub k: f64,
    /// Position (m).
    pub x: f64,
    /// Velocity (m/s).
    pub v: f64,
}

impl MassSpringDamper {
    /// At rest at the origin.
    pub fn new(m: f64, b: f64, k: f64) -> Self {
        Self {
            m,
            b,
            k,
            x: 0.0,
            v: 0.0,
        }
    }

    /// Acceleration (m/s^2) at state `(x, v)` under force `u` (N).
    pub fn acceleration(&self, u: f64, x: f64, v: f64) -> f64 {
        (u - self.b * v - self.k * x) / self.m
    }

    /// One RK4 step of `h` s from time `t` under the force `u(t)` (evaluated at the step's
    /// start, middle and end).
    pub fn step(&mut self, t: f64, h: f64, u: impl Fn(f64) -> f64) {
        let (x, v) = (self.x, self.v);
        let acc = |t: f64, x: f64, v: f64| self.acceleration(u(t), x, v);
        let k1 = (v, acc(t, x, v));
        let k2 = (
            v + 0.5 * h * k1.1,
            acc(t + 0.5 * h, x + 0.5 * h * k1.0, v + 0.5 * h * k1.1),
        );
        let k3 = (
            v + 0.5 * h * k2.1,
            acc(t + 0.5 * h, x + 0.5 * h * k2.0, v + 0.5 * h * k2.1),
        );
        let k4 = (v + h * k3.1, acc(t + h, x + h * k3.0, v + h * k3.1));
        self.x = x + h / 6.0 * (k1.0 + 2.0 * k2.0 + 2.0 * k3.0 + k4.0);
        self.v = v + h / 6.0 * (k1.1 + 2.0 * k2.1 + 2.0 * k3.1 + k4.1);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_free_oscillation_keeps_its_energy_and_a_constant_force_settles_at_u_over_k() {
        // Undamped: energy conserved to RK4's order at 0.1 ms over one second.
        let mut a = MassSpringDamper::new(2.0, 0.0, 800.0);
        a.x = 0.01;
        let e0 = 0.5 * 800.0 * 0.01f64 * 0.01;
        for i in 0..10_000 {
            a.step(i as f64 * 1e-4, 1e-4, |_| 0.0);
        }
        let e1 = 0.5 * 2.0 * a.v * a.v + 0.5 * 800.0 * a.x * a.x;
        assert!((e1 / e0 - 1.0).abs() < 1e-9, "{e1} vs {e0}");
        // Damped under 10 N: x -> 10 / K.
        let mut d = MassSpringDamper::new(2.0, 80.0, 800.0);
        for i in 0..50_000 {
            d.step(i as f64 * 1e-4, 1e-4, |_| 10.0);
        }
        assert!((d.x - 10.0 / 800.0).abs() < 1e-12, "{}", d.x);
        // A flipped damping sign would grow instead: guard the sign.
        assert!(d.acceleration(0.0, 0.0, 1.0) < 0.0);
    }
}
