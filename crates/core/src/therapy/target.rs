//! The moving target of \[aan\] sec. 6.1: a circle travelled at constant speed after a
//! smooth start, with its normal-tangential frame in closed form.
//!
//! `x_tar = c + r (cos th, sin th)`; the angular rate ramps from rest,
//! `|th_dot| = w (1 - cos(pi t / T_r)) / 2` for `t < T_r`, then `w = V / r`, so the desired
//! velocity has no step. The frame: `n = -(cos th, sin th)` (toward the centre),
//! `t = s (-sin th, cos th)` with `s = +1` counter-clockwise, `-1` clockwise,
//! `Om = |th_dot|`, `Om_dot = d|th_dot|/dt`.

use nalgebra::Vector2;

use super::mapping::TargetFrame;
use crate::error::{ConfigError, check_positive, check_range};

/// Direction of travel.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TravelDirection {
    /// Counter-clockwise (positive angle rate).
    CounterClockwise,
    /// Clockwise.
    Clockwise,
}

impl TravelDirection {
    fn sign(self) -> f64 {
        match self {
            TravelDirection::CounterClockwise => 1.0,
            TravelDirection::Clockwise => -1.0,
        }
    }
}

/// A circular target with a speed ramp.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CircleTarget {
    centre: Vector2<f64>,
    radius: f64,
    w: f64,
    th0: f64,
    dir: TravelDirection,
    ramp: f64,
}

impl CircleTarget {
    /// `centre` (m), `radius` (m), tangential `speed` (m/s), start angle `th0` (rad),
    /// direction, and the ramp time `ramp` (s, >= 0; 0 starts at full speed).
    pub fn new(
        centre: Vector2<f64>,
        radius: f64,
        speed: f64,
        th0: f64,
        dir: TravelDirection,
        ramp: f64,
    ) -> Result<Self, ConfigError> {
        check_range("centre", centre.x, -100.0, 100.0)?;
        check_range("centre", centre.y, -100.0, 100.0)?;
        check_range("radius", check_positive("radius", radius)?, 0.0, 100.0)?;
        check_range("speed", speed, 0.0, 100.0)?;
        check_range("th0", th0, -100.0, 100.0)?;
        check_range("ramp", ramp, 0.0, 1e4)?;
        Ok(Self {
            centre,
            radius,
            w: speed / radius,
            th0,
            dir,
            ramp,
        })
    }

    /// Angular rate after the ramp `w = V / r` (rad/s).
    pub fn omega(&self) -> f64 {
        self.w
    }

    /// Radius (m).
    pub fn radius(&self) -> f64 {
        self.radius
    }

    /// Centre (m).
    pub fn centre(&self) -> Vector2<f64> {
        self.centre
    }

    /// Angle travelled (rad, unsigned), `|th_dot|` and its derivative at `t` (s).
    fn profile(&self, t: f64) -> (f64, f64, f64) {
        let (w, tr) = (self.w, self.ramp);
        let t = t.max(0.0);
        if t < tr {
            let a = core::f64::consts::PI / tr;
            let s = libm::sin(a * t);
            (
                0.5 * w * (t - s / a),
                0.5 * w * (1.0 - libm::cos(a * t)),
                0.5 * w * a * s,
            )
        } else {
            (0.5 * w * tr + w * (t - tr), w, 0.0)
        }
    }

    /// The target and its frame at time `t` (s).
    pub fn frame(&self, t: f64) -> TargetFrame {
        let sg = self.dir.sign();
        let (phi, om, om_dot) = self.profile(t);
        let th = self.th0 + sg * phi;
        let (s, c) = libm::sincos(th);
        let (thd, thdd) = (sg * om, sg * om_dot);
        let r = self.radius;
        let radial = Vector2::new(c, s);
        let tang = Vector2::new(-s, c);
        TargetFrame {
            x: self.centre + radial * r,
            xd: tang * (r * thd),
            xdd: tang * (r * thdd) - radial * (r * thd * thd),
            n: -radial,
            t: tang * sg,
            om,
            om_dot,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_frame_is_the_derivative_of_the_path_in_both_directions() {
        for dir in [
            TravelDirection::CounterClockwise,
            TravelDirection::Clockwise,
        ] {
            let c = CircleTarget::new(Vector2::new(0.2, 0.3), 0.1, 0.05, 0.3, dir, 5.0).unwrap();
            let h = 1e-5;
            for t in [0.5, 2.5, 4.9, 5.1, 9.0] {
                let (f, p, m) = (c.frame(t), c.frame(t + h), c.frame(t - h));
                assert!(((p.x - m.x) / (2.0 * h) - f.xd).norm() < 1e-8);
                assert!(((p.xd - m.xd) / (2.0 * h) - f.xdd).norm() < 1e-6);
                // dt/dt = Om n, dn/dt = -Om t
                assert!(((p.t - m.t) / (2.0 * h) - f.n * f.om).norm() < 1e-7);
                assert!(((p.n - m.n) / (2.0 * h) + f.t * f.om).norm() < 1e-7);
                assert!(((p.om - m.om) / (2.0 * h) - f.om_dot).abs() < 1e-6);
                // t along the travel, n toward the centre
                assert!(f.t.dot(&f.xd) >= 0.0);
                assert!(f.n.dot(&(c.centre() - f.x)) > 0.0);
            }
            let f = c.frame(20.0);
            assert!((f.xd.norm() - 0.05).abs() < 1e-12 && f.xdd.norm() > 0.0);
            assert_eq!(c.frame(0.0).xd, Vector2::zeros());
        }
    }
}
