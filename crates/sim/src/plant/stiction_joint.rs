//! The \[lar\] standalone robot's joint: a 1-DOF rotary joint with a lever `l` (plate travel
//! `p = l sin theta`), a hand on the plate outside the force sensor, viscous friction and
//! Stribeck friction with Karnopp sticking (\[lar\] spec sec. 6.5: the "stiction in the order
//! of 9 N m" of the paper's robot).
//!
//! - Joint inertia `I + m_h J^2` and viscous friction `B_s + b_h J^2` with `J = l cos theta`
//!   (the hand's mass `m_h` and damping `b_h` seen at the joint).
//! - Friction `sign(w) [F_c + (F_s - F_c) exp(-(w/v_s)^2)]` (N m). Karnopp: at `w = 0` the
//!   joint sticks while the applied torque is at most `F_s`; a velocity that would cross zero
//!   within a substep stops there.
//! - Semi-implicit Euler over `substeps` per sample, the torque and the hand's force held.
//! - The force sensor reads the hand's force on the plate from the state at the end of the
//!   last interval (before the new torque), without noise (the caller adds it).
//!
//! The sim's `lar-replay` reproduction ([`crate::runner::lar::ReplayPlant`]) and the daemon's
//! simulated device `lar_replay1` ([`crate::device::lar_replay`]) both step this model.

/// Parameters of a [`StictionJoint`] (SI units).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StictionJointParams {
    /// Lever (m): plate travel `l sin theta`.
    pub l: f64,
    /// Joint inertia without the hand (kg m^2).
    pub inertia: f64,
    /// Viscous friction (N m s/rad).
    pub b_s: f64,
    /// Hand mass (kg) and damping (N s/m), on the plate outside the sensor.
    pub hand: [f64; 2],
    /// Breakaway (static) friction `F_s` (N m).
    pub f_s: f64,
    /// Coulomb friction `F_c` (N m).
    pub f_c: f64,
    /// Stribeck velocity `v_s` (rad/s).
    pub v_s: f64,
    /// Semi-implicit Euler substeps per sample.
    pub substeps: usize,
}

/// The joint's state and model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StictionJoint {
    p: StictionJointParams,
    th: f64,
    w: f64,
    a_last: f64,
    stuck: bool,
}

impl StictionJoint {
    /// The joint at rest at `theta = 0`, stuck.
    pub fn new(p: StictionJointParams) -> Self {
        Self {
            p,
            th: 0.0,
            w: 0.0,
            a_last: 0.0,
            stuck: true,
        }
    }

    /// The parameters.
    pub fn params(&self) -> &StictionJointParams {
        &self.p
    }

    /// Joint angle (rad).
    pub fn angle(&self) -> f64 {
        self.th
    }

    /// Joint velocity (rad/s).
    pub fn velocity(&self) -> f64 {
        self.w
    }

    /// Plate travel `l sin theta` (m).
    pub fn travel(&self) -> f64 {
        self.p.l * self.th.sin()
    }

    /// Plate velocity `l cos theta w` (m/s).
    pub fn plate_velocity(&self) -> f64 {
        self.p.l * self.th.cos() * self.w
    }

    /// True while the joint sticks (at the end of the last substep).
    pub fn stuck(&self) -> bool {
        self.stuck
    }

    /// The hand's force through the sensor (N), noise-free, when the patient applies `fs`
    /// (N): `fs - (m_h p'' + b_h p')` from the state at the end of the last interval.
    pub fn sensor_force(&self, fs: f64) -> f64 {
        let [hm, hb] = self.p.hand;
        let (th, w) = (self.th, self.w);
        let j = self.p.l * th.cos();
        let jd = -self.p.l * th.sin() * w;
        let p_dd = j * self.a_last + jd * w;
        fs - (hm * p_dd + hb * j * w)
    }

    /// Advances by `dt` (s) under the joint torque `tau` (N m) and the patient's force `fs`
    /// (N), both held.
    pub fn step(&mut self, tau: f64, fs: f64, dt: f64) {
        let p = self.p;
        let [hm, hb] = p.hand;
        let sub = p.substeps;
        let h = dt / sub as f64;
        let (mut th, mut w, mut a_last, mut stuck) = (self.th, self.w, self.a_last, self.stuck);
        for _ in 0..sub {
            let j = p.l * th.cos();
            let jd = -p.l * th.sin() * w;
            let i_eff = p.inertia + hm * j * j;
            let applied = tau + j * fs - hm * j * jd * w - (p.b_s + hb * j * j) * w;
            if w == 0.0 && applied.abs() <= p.f_s {
                stuck = true;
                a_last = 0.0;
                continue;
            }
            stuck = false;
            let dir = if w != 0.0 {
                w.signum()
            } else {
                applied.signum()
            };
            let fr = dir * (p.f_c + (p.f_s - p.f_c) * (-(w / p.v_s).powi(2)).exp());
            let a = (applied - fr) / i_eff;
            let w_new = w + h * a;
            if w != 0.0 && w_new.signum() != w.signum() {
                // Crossing zero within the step: stop there (Karnopp).
                a_last = -w / h;
                w = 0.0;
            } else {
                a_last = a;
                w = w_new;
            }
            th += h * w;
        }
        self.th = th;
        self.w = w;
        self.a_last = a_last;
        self.stuck = stuck;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn joint() -> StictionJoint {
        StictionJoint::new(StictionJointParams {
            l: 0.2667,
            inertia: 0.086,
            b_s: 7.92,
            hand: [0.5, 5.0],
            f_s: 9.0,
            f_c: 6.0,
            v_s: 0.05,
            substeps: 5,
        })
    }

    #[test]
    fn it_sticks_below_the_breakaway_torque_and_slips_above_it() {
        let mut j = joint();
        // 8.9 N m through the joint: below F_s = 9 N m, it never moves.
        for _ in 0..2000 {
            j.step(8.9, 0.0, 1e-3);
        }
        assert_eq!(j.angle(), 0.0);
        assert!(j.stuck());
        // The patient's 34 N at the plate is 9.07 N m: it breaks away.
        for _ in 0..200 {
            j.step(0.0, 34.0, 1e-3);
        }
        assert!(j.angle() > 0.0 && !j.stuck(), "{}", j.angle());
    }

    #[test]
    fn a_released_joint_stops_dead_and_sticks_again() {
        let mut j = joint();
        for _ in 0..100 {
            j.step(15.0, 0.0, 1e-3);
        }
        assert!(j.velocity() > 0.0);
        let mut reversed = false;
        for _ in 0..2000 {
            j.step(0.0, 0.0, 1e-3);
            reversed |= j.velocity() < 0.0;
        }
        // Friction never drives the joint backwards (the wrong Karnopp sign would).
        assert!(!reversed);
        assert_eq!(j.velocity(), 0.0);
        assert!(j.stuck());
    }

    #[test]
    fn the_sensor_reads_the_hand_force_minus_the_hands_inertia_and_damping() {
        let mut j = joint();
        assert_eq!(j.sensor_force(20.0), 20.0);
        for _ in 0..50 {
            j.step(20.0, 0.0, 1e-3);
        }
        // Accelerating forward: the hand's inertia and damping take some of the push.
        assert!(j.sensor_force(20.0) < 20.0);
    }
}
