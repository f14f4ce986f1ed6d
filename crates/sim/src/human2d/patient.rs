//! The patient's arm in 2-D: an anisotropic Cartesian mass-spring-damper (the endpoint
//! impedance of the arm) whose hand holds the handle through a grasp spring-damper.
//!
//! Hand dynamics (semi-implicit Euler at the physics step):
//! `M a_h = f_vol(t) + f_tremor(t) - B v_h - K (x_h - x_rest) - f_grasp`, with the grasp force
//! on the handle `f_grasp = k_g (x_h - x) + b_g (v_h - v)`; `x, v` are the handle's.

use nalgebra::{Matrix2, Vector2};

use super::{Tremor2d, Voluntary2d, anisotropic, check_spd};
use crate::SimError;

/// How firmly the patient holds the handle (\[mtdpc\] Remark 8: the EOP of a hand rises from
/// 5.56 N s/m relaxed to 25.06 N s/m with a rigid grasp).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Grasp {
    /// Relaxed grasp, low co-contraction.
    Relaxed,
    /// Rigid grasp, high co-contraction.
    Rigid,
}

/// Arm and grasp parameters (SI units).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PatientParams {
    /// Endpoint mass of the arm and hand (kg), symmetric positive definite.
    pub mass: Matrix2<f64>,
    /// Endpoint damping (N s/m), symmetric positive semidefinite.
    pub damping: Matrix2<f64>,
    /// Endpoint stiffness (N/m), symmetric positive semidefinite.
    pub stiffness: Matrix2<f64>,
    /// Rest (equilibrium) hand position (m).
    pub rest: Vector2<f64>,
    /// Grasp stiffness between hand and handle (N/m).
    pub grasp_stiffness: f64,
    /// Grasp damping between hand and handle (N s/m).
    pub grasp_damping: f64,
}

impl PatientParams {
    /// Typical adult arm values for a grasp. Stiffness: 300 N/m along the forearm (y, toward
    /// the shoulder) and 120 N/m across it, anisotropy ratio ~2.5 (Mussa-Ivaldi et al. 1985;
    /// Perreault et al. 2004 report 200-700 N/m relaxed); mass 1.5 kg (endpoint mass of
    /// forearm and hand); damping 5.56 N s/m relaxed (\[mtdpc\] sec. VIII, the identified
    /// EOP). Rigid: stiffness x3, damping 25.06 N s/m (\[mtdpc\] Remark 8), a stiffer grasp.
    pub fn typical(grasp: Grasp, rest: Vector2<f64>) -> Self {
        let (k_scale, b, kg, bg) = match grasp {
            Grasp::Relaxed => (1.0, 5.56, 1500.0, 10.0),
            Grasp::Rigid => (3.0, 25.06, 6000.0, 40.0),
        };
        Self {
            mass: Matrix2::identity() * 1.5,
            damping: Matrix2::identity() * b,
            stiffness: anisotropic(
                300.0 * k_scale,
                120.0 * k_scale,
                std::f64::consts::FRAC_PI_2,
            ),
            rest,
            grasp_stiffness: kg,
            grasp_damping: bg,
        }
    }

    fn validate(&self) -> Result<(), SimError> {
        check_spd("patient.mass", &self.mass, false)?;
        check_spd("patient.damping", &self.damping, true)?;
        check_spd("patient.stiffness", &self.stiffness, true)?;
        crate::error::check("patient.rest.x", self.rest.x, -10.0, 10.0)?;
        crate::error::check("patient.rest.y", self.rest.y, -10.0, 10.0)?;
        crate::error::check("patient.grasp_stiffness", self.grasp_stiffness, 1.0, 1e6)?;
        crate::error::check("patient.grasp_damping", self.grasp_damping, 0.0, 1e4)?;
        Ok(())
    }
}

/// The patient: arm, grasp, voluntary force and tremor.
#[derive(Debug, Clone)]
pub struct PatientArm2d {
    params: PatientParams,
    mass_inv: Matrix2<f64>,
    /// Voluntary force profile.
    pub voluntary: Voluntary2d,
    /// Additive tremor.
    pub tremor: Tremor2d,
    x_h: Vector2<f64>,
    v_h: Vector2<f64>,
}

impl PatientArm2d {
    /// A patient whose hand is at rest at `params.rest`.
    pub fn new(
        params: PatientParams,
        voluntary: Voluntary2d,
        tremor: Tremor2d,
    ) -> Result<Self, SimError> {
        params.validate()?;
        let mass_inv = params
            .mass
            .try_inverse()
            .ok_or_else(|| SimError::scenario("patient.mass", "must be invertible"))?;
        Ok(Self {
            x_h: params.rest,
            v_h: Vector2::zeros(),
            params,
            mass_inv,
            voluntary,
            tremor,
        })
    }

    /// Places the hand on the handle (position m, velocity m/s).
    pub fn grasp(&mut self, x: Vector2<f64>, v: Vector2<f64>) {
        self.x_h = x;
        self.v_h = v;
    }

    /// Hand position (m).
    pub fn hand(&self) -> Vector2<f64> {
        self.x_h
    }

    /// Hand velocity (m/s).
    pub fn hand_velocity(&self) -> Vector2<f64> {
        self.v_h
    }

    /// The parameters.
    pub fn params(&self) -> &PatientParams {
        &self.params
    }

    /// One step of `dt` at time `t` with the handle at `x` moving at `v`: returns the force
    /// (N) the hand applies to the handle during this step.
    pub fn step(&mut self, t: f64, dt: f64, x: &Vector2<f64>, v: &Vector2<f64>) -> Vector2<f64> {
        let p = &self.params;
        let f_grasp = (self.x_h - x) * p.grasp_stiffness + (self.v_h - v) * p.grasp_damping;
        if !f_grasp.iter().all(|f| f.is_finite()) {
            // A non-finite handle state: let go rather than propagate it.
            self.grasp(p.rest, Vector2::zeros());
            return Vector2::zeros();
        }
        let f_active = self.voluntary.force(t, &self.x_h, &self.v_h) + self.tremor.force(t);
        let f_passive = -(p.damping * self.v_h) - p.stiffness * (self.x_h - p.rest);
        let a = self.mass_inv * (f_active + f_passive - f_grasp);
        self.v_h += a * dt;
        self.x_h += self.v_h * dt;
        f_grasp
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A handle of mass `m` (kg) driven only by the patient, integrated alongside.
    fn run(patient: &mut PatientArm2d, m: f64, seconds: f64) -> (Vector2<f64>, f64, f64) {
        let dt = 1e-3;
        let mut x = patient.hand();
        let mut v = Vector2::zeros();
        let (mut num, mut den) = (0.0, 0.0);
        for k in 0..(seconds / dt) as usize {
            let t = k as f64 * dt;
            // Perturb the handle with a known force; measure the patient's reaction.
            let f_robot = Vector2::new(3.0 * (2.0 * t).sin() + 2.0 * (7.0 * t).sin(), 0.0);
            let f = patient.step(t, dt, &x, &v);
            v += (f + f_robot) / m * dt;
            x += v * dt;
            num += -f.dot(&v);
            den += v.dot(&v);
        }
        (x, num, den)
    }

    #[test]
    fn relaxed_limb_absorbs_energy_and_rigid_grasp_absorbs_more() {
        let rest = Vector2::new(0.0, 0.4);
        let mut relaxed = PatientArm2d::new(
            PatientParams::typical(Grasp::Relaxed, rest),
            Voluntary2d::None,
            Tremor2d::none(),
        )
        .unwrap();
        let mut rigid = PatientArm2d::new(
            PatientParams::typical(Grasp::Rigid, rest),
            Voluntary2d::None,
            Tremor2d::none(),
        )
        .unwrap();
        let (_, n1, d1) = run(&mut relaxed, 0.5, 30.0);
        let (_, n2, d2) = run(&mut rigid, 0.5, 30.0);
        // int(-f v) / int(v v): the limb's excess of passivity seen at the handle (N s/m).
        let (eop1, eop2) = (n1 / d1, n2 / d2);
        assert!(eop1 > 0.0, "relaxed EOP {eop1}");
        assert!(eop2 > eop1, "rigid {eop2} vs relaxed {eop1}");
    }

    #[test]
    fn reaching_patient_brings_the_handle_to_the_target() {
        let rest = Vector2::new(0.0, 0.4);
        let target = Vector2::new(0.05, 0.45);
        let vol = Voluntary2d::Reach {
            path: super::super::MinimumJerk {
                from: rest,
                to: target,
                start: 0.2,
                duration: 0.8,
            },
            stiffness: 400.0,
            damping: 30.0,
        };
        let mut p = PatientArm2d::new(
            PatientParams::typical(Grasp::Relaxed, rest),
            vol,
            Tremor2d::none(),
        )
        .unwrap();
        // The arm's own stiffness pulls back to rest: the hand settles between rest and
        // target, much closer to the target (400 N/m command vs 120-300 N/m arm).
        let (x, _, _) = run_free(&mut p, 0.5, 3.0);
        assert!((x - target).norm() < 0.5 * (rest - target).norm(), "{x}");
    }

    fn run_free(patient: &mut PatientArm2d, m: f64, seconds: f64) -> (Vector2<f64>, f64, f64) {
        let dt = 1e-3;
        let mut x = patient.hand();
        let mut v = Vector2::zeros();
        for k in 0..(seconds / dt) as usize {
            let f = patient.step(k as f64 * dt, dt, &x, &v);
            v += f / m * dt;
            x += v * dt;
        }
        (x, 0.0, 0.0)
    }

    #[test]
    fn bad_parameters_are_refused_by_key() {
        let mut p = PatientParams::typical(Grasp::Relaxed, Vector2::zeros());
        p.mass = Matrix2::new(1.0, 0.0, 0.0, -1.0);
        let e = PatientArm2d::new(p, Voluntary2d::None, Tremor2d::none()).unwrap_err();
        assert_eq!(e.key().as_deref(), Some("patient.mass"));
    }
}
