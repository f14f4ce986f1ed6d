//! The slave's desired trajectory from the scaled deviation, and the two mappings of
//! \[aan\] sec. 2.2, 2.5 and 4 (Cartesian and normal-tangential).
//!
//! The slave tracks the scaled, mapped deviation of the actual master,
//! `x_des_s = alpha_x Map(d)` with `d = x_m - x_tar` (m), `d_dot = xd_m - xd_tar` and
//! `d_ddot ~ e_dd` (eq. 11, the reference model's acceleration).
//!
//! - Cartesian (sec. 2.5.1): `x_des_s = alpha_x d`, derivatives likewise; `f_th,Map = f_th`.
//! - Normal-tangential (sec. 2.5.2): with the target's frame `T = [n t]` (columns; `t` the
//!   unit tangent along the travel, `n` the unit normal toward the centre of curvature,
//!   `dt/dt = Om n`, `dn/dt = -Om t`, `Om = V kappa >= 0`), `x_des_s = alpha_x T^T d`, i.e.
//!   the slave's +x shows the inward deviation and +y the deviation ahead of the target. Its
//!   velocity and acceleration are the exact derivatives of `alpha_x T^T d`, including the
//!   frame-rotation terms the paper leaves out ("xdd_des_s = alpha_x (xdd_m - xdd_tar)_Map"
//!   misses them: the slave would lag its desired point when the target speeds up). Forces
//!   map back with `T`: `f_th,Map = f_th,x n + f_th,y t` (a collocated pair with `T^T`).
//!
//! For counter-clockwise travel `T` is a symmetric reflection, so a transposition error is
//! invisible there; the tests use both directions.

use nalgebra::Vector2;

/// The moving target and its normal-tangential frame at one instant (master's frame).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TargetFrame {
    /// Target position `x_tar` (m).
    pub x: Vector2<f64>,
    /// Target velocity (m/s).
    pub xd: Vector2<f64>,
    /// Target acceleration (m/s^2).
    pub xdd: Vector2<f64>,
    /// Unit normal toward the centre of curvature.
    pub n: Vector2<f64>,
    /// Unit tangent along the travel.
    pub t: Vector2<f64>,
    /// Frame rotation rate `Om = V kappa >= 0` (rad/s).
    pub om: f64,
    /// Its time derivative (rad/s^2).
    pub om_dot: f64,
}

impl TargetFrame {
    /// A frame at rest at `x` with the normal `n = +x`, tangent `t = +y`.
    pub fn at_rest(x: Vector2<f64>) -> Self {
        Self {
            x,
            xd: Vector2::zeros(),
            xdd: Vector2::zeros(),
            n: Vector2::new(1.0, 0.0),
            t: Vector2::new(0.0, 1.0),
            om: 0.0,
            om_dot: 0.0,
        }
    }

    /// True when every field is finite.
    pub fn is_finite(&self) -> bool {
        let v = [self.x, self.xd, self.xdd, self.n, self.t];
        v.iter().all(|v| v.iter().all(|c| c.is_finite()))
            && self.om.is_finite()
            && self.om_dot.is_finite()
    }
}

/// Which frame the slave shows the deviation in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DeviationMap {
    /// The master's x-y as they are (\[aan\] sec. 2.5.1).
    Cartesian,
    /// The target's normal-tangential frame (\[aan\] sec. 2.5.2, Fig. 3b).
    NormalTangential,
}

/// The slave's desired trajectory (m, m/s, m/s^2, slave coordinates).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SlaveDesired {
    /// `x_des_s` (m).
    pub x: Vector2<f64>,
    /// `xd_des_s` (m/s).
    pub xd: Vector2<f64>,
    /// `xdd_des_s` (m/s^2).
    pub xdd: Vector2<f64>,
}

impl DeviationMap {
    /// The slave's desired trajectory `alpha_x Map(d)` with its first two derivatives, from
    /// the deviation `d` (m), its rate `d_dot` (m/s) and acceleration `d_ddot` (m/s^2, the
    /// model's `e_dd`, eq. 11), in the target frame `f`.
    pub fn slave_desired(
        self,
        alpha_x: f64,
        d: &Vector2<f64>,
        d_dot: &Vector2<f64>,
        d_ddot: &Vector2<f64>,
        f: &TargetFrame,
    ) -> SlaveDesired {
        match self {
            DeviationMap::Cartesian => SlaveDesired {
                x: d * alpha_x,
                xd: d_dot * alpha_x,
                xdd: d_ddot * alpha_x,
            },
            DeviationMap::NormalTangential => {
                let (n, t, om, omd) = (f.n, f.t, f.om, f.om_dot);
                let (dn, dt) = (n.dot(d), t.dot(d));
                let (ndd, tdd) = (n.dot(d_dot), t.dot(d_dot));
                // d/dt (n.d) = n.d_dot - Om t.d ; d/dt (t.d) = t.d_dot + Om n.d
                let xd = Vector2::new(ndd - om * dt, tdd + om * dn);
                let xdd = Vector2::new(
                    n.dot(d_ddot) - 2.0 * om * tdd - om * om * dn - omd * dt,
                    t.dot(d_ddot) + 2.0 * om * ndd - om * om * dt + omd * dn,
                );
                SlaveDesired {
                    x: Vector2::new(dn, dt) * alpha_x,
                    xd: xd * alpha_x,
                    xdd: xdd * alpha_x,
                }
            }
        }
    }

    /// The therapist's force `f_th` (N, slave coordinates) in the master's frame,
    /// `f_th,Map` of eq. (2): `f_th` (Cartesian) or `T f_th = f_th,x n + f_th,y t` (N-T).
    pub fn force_to_master(self, f_th: &Vector2<f64>, f: &TargetFrame) -> Vector2<f64> {
        match self {
            DeviationMap::Cartesian => *f_th,
            DeviationMap::NormalTangential => f.n * f_th.x + f.t * f_th.y,
        }
    }

    /// A master-frame vector in slave coordinates without scaling: `v` or `T^T v`.
    pub fn vector_to_slave(self, v: &Vector2<f64>, f: &TargetFrame) -> Vector2<f64> {
        match self {
            DeviationMap::Cartesian => *v,
            DeviationMap::NormalTangential => Vector2::new(f.n.dot(v), f.t.dot(v)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::target::{CircleTarget, TravelDirection};
    use super::*;

    fn circle(dir: TravelDirection) -> CircleTarget {
        CircleTarget::new(Vector2::new(0.2, 0.3), 0.1, 0.05, 0.0, dir, 5.0).unwrap()
    }

    /// A smooth synthetic deviation and its exact derivatives.
    fn dev(t: f64) -> (Vector2<f64>, Vector2<f64>, Vector2<f64>) {
        let (a, w1, b, w2) = (0.01, 1.3, 0.007, 2.1);
        (
            Vector2::new(a * libm::sin(w1 * t), b * libm::cos(w2 * t) + 0.003),
            Vector2::new(a * w1 * libm::cos(w1 * t), -b * w2 * libm::sin(w2 * t)),
            Vector2::new(
                -a * w1 * w1 * libm::sin(w1 * t),
                -b * w2 * w2 * libm::cos(w2 * t),
            ),
        )
    }

    fn desired(c: &CircleTarget, map: DeviationMap, t: f64) -> SlaveDesired {
        let (d, dd, ddd) = dev(t);
        map.slave_desired(3.0, &d, &dd, &ddd, &c.frame(t))
    }

    #[test]
    fn mapped_derivatives_are_the_finite_differences_of_the_mapped_position_both_directions() {
        let h = 1e-4;
        for dir in [
            TravelDirection::CounterClockwise,
            TravelDirection::Clockwise,
        ] {
            let c = circle(dir);
            for map in [DeviationMap::Cartesian, DeviationMap::NormalTangential] {
                // inside the speed ramp and after it
                for t in [0.7, 2.5, 4.2, 7.3, 11.0] {
                    let s = desired(&c, map, t);
                    let (p, m) = (desired(&c, map, t + h), desired(&c, map, t - h));
                    let fd_v = (p.x - m.x) / (2.0 * h);
                    let fd_a = (p.xd - m.xd) / (2.0 * h);
                    let rel_v = (fd_v - s.xd).norm() / s.xd.norm().max(1e-3);
                    let rel_a = (fd_a - s.xdd).norm() / s.xdd.norm().max(1e-3);
                    assert!(rel_v < 1e-6, "{dir:?} {map:?} t {t}: velocity {rel_v:e}");
                    assert!(
                        rel_a < 1e-6,
                        "{dir:?} {map:?} t {t}: acceleration {rel_a:e}"
                    );
                }
            }
        }
    }

    #[test]
    fn without_the_frame_rotation_terms_the_nt_derivatives_are_wrong() {
        // Named wrong implementation: xd_des_s = alpha_x T^T d_dot (the paper's printed form).
        let c = circle(TravelDirection::Clockwise);
        let t = 8.0;
        let (d, dd, _) = dev(t);
        let f = c.frame(t);
        let right = DeviationMap::NormalTangential
            .slave_desired(3.0, &d, &dd, &Vector2::zeros(), &f)
            .xd;
        let wrong = DeviationMap::NormalTangential.vector_to_slave(&dd, &f) * 3.0;
        let h = 1e-4;
        let fd = (desired(&c, DeviationMap::NormalTangential, t + h).x
            - desired(&c, DeviationMap::NormalTangential, t - h).x)
            / (2.0 * h);
        assert!((fd - right).norm() < 1e-6 * fd.norm().max(1e-3));
        assert!(
            (fd - wrong).norm() > 1e-3 * fd.norm(),
            "the test must see the difference"
        );
    }

    #[test]
    fn inward_deviation_maps_to_plus_x_and_forward_to_plus_y_for_either_direction() {
        for dir in [
            TravelDirection::CounterClockwise,
            TravelDirection::Clockwise,
        ] {
            let c = circle(dir);
            for t in [1.0, 6.0, 9.5] {
                let f = c.frame(t);
                let centre = Vector2::new(0.2, 0.3);
                let inward = (centre - f.x).normalize() * 0.01;
                let forward = f.xd.normalize() * 0.01;
                let z = Vector2::zeros();
                let m = DeviationMap::NormalTangential;
                let a = m.slave_desired(3.0, &inward, &z, &z, &f).x;
                let b = m.slave_desired(3.0, &forward, &z, &z, &f).x;
                assert!((a - Vector2::new(0.03, 0.0)).norm() < 1e-12, "{dir:?} {a}");
                assert!((b - Vector2::new(0.0, 0.03)).norm() < 1e-12, "{dir:?} {b}");
            }
        }
    }

    #[test]
    fn forces_map_with_t_positions_with_t_transposed_and_power_is_kept() {
        for dir in [
            TravelDirection::CounterClockwise,
            TravelDirection::Clockwise,
        ] {
            let c = circle(dir);
            let f = c.frame(7.7);
            let m = DeviationMap::NormalTangential;
            let force = Vector2::new(0.7, -1.9);
            let back = m.vector_to_slave(&m.force_to_master(&force, &f), &f);
            assert!((back - force).norm() < 1e-12);
            // alpha_f (T F_h) . d_dot = alpha_f F_h . (T^T d_dot)
            let d_dot = Vector2::new(0.013, 0.021);
            let lhs = 4.0 * m.force_to_master(&force, &f).dot(&d_dot);
            let rhs = 4.0 * force.dot(&m.vector_to_slave(&d_dot, &f));
            assert!((lhs - rhs).abs() < 1e-15);
        }
    }

    #[test]
    fn a_transposition_error_shows_on_clockwise_travel_only() {
        // Named wrong implementation: positions mapped with T instead of T^T.
        let wrong = |v: &Vector2<f64>, f: &TargetFrame| f.n * v.x + f.t * v.y;
        let d = Vector2::new(0.004, -0.009);
        let ccw = circle(TravelDirection::CounterClockwise).frame(7.7);
        let cw = circle(TravelDirection::Clockwise).frame(7.7);
        let m = DeviationMap::NormalTangential;
        assert!((m.vector_to_slave(&d, &ccw) - wrong(&d, &ccw)).norm() < 1e-15);
        assert!((m.vector_to_slave(&d, &cw) - wrong(&d, &cw)).norm() > 1e-3);
    }
}
