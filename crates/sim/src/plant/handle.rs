//! The patient's hand on the master robot's handle: the master's admittance and the limb's
//! admittance share one velocity (rigid grasp), \[mtdpc\] eqs. (1)-(3).
//!
//! Both are *mechanical impedances* acting on the handle position `x`: the force to move the
//! master is `P_m(s) x`, the limb's reaction is `f_react = P_p(s) x`. An admittance
//! `V/F = c / d(s)` (e.g. the paper's 1/(2s+2)) is the impedance `P(s) = s d(s) / c`; an
//! admittance `V/F = c s / d(s)` (a limb with stiffness) is `P(s) = d(s) / c`.
//!
//! Dynamics: `P_m(s) x = u + f_p` (master, eq. 1) and `f_p = f_p* - P_p(s) x` (limb, eq. 2),
//! so `(P_m + P_p)(s) x = u + f_p*`. The handle's force sensor reads `f_p`.

use telerehab_core::stability::TransferFunction;

use super::lti::{Lti, transfer_function};
use crate::SimError;

/// A mechanical impedance as a position polynomial, ascending coefficients:
/// `force = (p_0 + p_1 s + p_2 s^2 + ...) x` (N, with x in m).
#[derive(Debug, Clone, PartialEq)]
pub struct MechanicalImpedance {
    /// Ascending coefficients: stiffness (N/m), damping (N s/m), mass (kg), ...
    pub coefficients: Vec<f64>,
}

impl MechanicalImpedance {
    /// Mass-spring-damper `m s^2 + b s + k`.
    pub fn mass_spring_damper(mass: f64, damping: f64, stiffness: f64) -> Self {
        Self {
            coefficients: vec![stiffness, damping, mass],
        }
    }

    /// From an admittance transfer function velocity/force of the form `c/d(s)` or
    /// `c s/d(s)`; `key` names it in errors. [`transfer_function`] has already refused
    /// a zero numerator, so `c` is non-zero.
    pub fn from_admittance(tf: &TransferFunction, key: &str) -> Result<Self, SimError> {
        let (num, den) = (tf.num().coeffs(), tf.den().coeffs());
        // Ascending: `[c]` is c/d(s), `[0, c]` is c s/d(s).
        let velocity_poly: Vec<f64> = match num {
            [c] => {
                let c = *c;
                // P(s) = s d(s) / c: ascending = [0, d_0/c, d_1/c, ...]
                let mut p = vec![0.0];
                p.extend(den.iter().map(|d| d / c));
                p
            }
            [0.0, c] => den.iter().map(|d| d / c).collect(),
            _ => {
                return Err(SimError::scenario(
                    format!("{key}.num"),
                    "a mechanical admittance must have the form c/d(s) or c*s/d(s) \
                     (numerator [c] or [c, 0])",
                ));
            }
        };
        let imp = Self {
            coefficients: trim(velocity_poly),
        };
        if imp.coefficients.len() < 2 || imp.coefficients.iter().any(|&x| x < 0.0) {
            return Err(SimError::scenario(
                key,
                "the impedance must be passive: non-negative mass, damping and stiffness",
            ));
        }
        Ok(imp)
    }

    /// The viscous coefficient (N s/m).
    pub fn damping(&self) -> f64 {
        self.coefficients.get(1).copied().unwrap_or(0.0)
    }

    /// The mass (kg).
    pub fn mass(&self) -> f64 {
        self.coefficients.get(2).copied().unwrap_or(0.0)
    }

    /// Force `P(s) x` from the derivatives `[x, x', x'', ...]`.
    pub fn force(&self, derivatives: &[f64]) -> f64 {
        self.coefficients
            .iter()
            .zip(derivatives)
            .map(|(p, d)| p * d)
            .sum()
    }

    fn add(&self, other: &Self) -> Self {
        let n = self.coefficients.len().max(other.coefficients.len());
        let c = (0..n)
            .map(|i| {
                self.coefficients.get(i).copied().unwrap_or(0.0)
                    + other.coefficients.get(i).copied().unwrap_or(0.0)
            })
            .collect();
        Self {
            coefficients: trim(c),
        }
    }
}

fn trim(mut c: Vec<f64>) -> Vec<f64> {
    while c.len() > 1 && c.last() == Some(&0.0) {
        c.pop();
    }
    c
}

/// How the master's local controller compensates its own dynamics (the `c_1 = z_m` term of
/// eq. 9).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Compensation {
    /// No compensation: the master's full admittance stays in the loop.
    None,
    /// The viscous part is cancelled by sampled velocity feedback at the controller rate;
    /// the master's inertia stays in the loop (its acceleration is not measured).
    Viscous,
    /// The master's dynamics are cancelled exactly (transparency (11) holds exactly).
    Ideal,
}

/// The coupled master + limb plant, force in, handle motion out.
#[derive(Debug, Clone)]
pub struct HandlePlant {
    master: MechanicalImpedance,
    limb: MechanicalImpedance,
    compensation: Compensation,
    lti: Lti,
    /// Scratch for the derivatives [x, x', ..., x^(n)].
    derivatives: Vec<f64>,
}

impl HandlePlant {
    /// Couples `master` and `limb` rigidly.
    pub fn new(
        master: MechanicalImpedance,
        limb: MechanicalImpedance,
        compensation: Compensation,
    ) -> Result<Self, SimError> {
        let total = match compensation {
            Compensation::Ideal => limb.clone(),
            _ => master.add(&limb),
        };
        if total.coefficients.len() < 2 || total.coefficients.last() == Some(&0.0) {
            return Err(SimError::scenario(
                "limb",
                "the coupled plant has no dynamics",
            ));
        }
        // 1/P(s) with P in descending powers.
        let den: Vec<f64> = total.coefficients.iter().rev().copied().collect();
        let tf = transfer_function(&[1.0], &den, "plant")?;
        let lti = Lti::new(&tf);
        let n = lti.order();
        Ok(Self {
            master,
            limb,
            compensation,
            lti,
            derivatives: vec![0.0; n + 1],
        })
    }

    /// The compensation mode.
    pub fn compensation(&self) -> Compensation {
        self.compensation
    }

    /// The master's impedance.
    pub fn master(&self) -> &MechanicalImpedance {
        &self.master
    }

    /// The limb's impedance.
    pub fn limb(&self) -> &MechanicalImpedance {
        &self.limb
    }

    /// The local compensation force for a sampled velocity `v` (N): the cancelled viscous
    /// term for [`Compensation::Viscous`], zero otherwise.
    pub fn compensation_force(&self, v: f64) -> f64 {
        match self.compensation {
            Compensation::Viscous => self.master.damping() * v,
            _ => 0.0,
        }
    }

    /// Handle position (m).
    pub fn position(&self) -> f64 {
        self.lti.state()[0]
    }

    /// Handle velocity (m/s).
    pub fn velocity(&self) -> f64 {
        self.lti.state().get(1).copied().unwrap_or(0.0)
    }

    /// Places the handle at position `x` (m) moving at `v` (m/s), higher derivatives zero.
    pub fn set_motion(&mut self, x: f64, v: f64) {
        let mut state = vec![0.0; self.lti.order()];
        state[0] = x;
        if state.len() > 1 {
            state[1] = v;
        }
        self.lti.set_state(&state);
    }

    /// Advances by `h` (s) under the held actuator force `u` (N) and the voluntary force
    /// `f_star(tau)` (N) over the step.
    pub fn step(&mut self, h: f64, u: f64, f_star: impl Fn(f64) -> f64) {
        self.lti.step(h, |tau| u + f_star(tau));
    }

    /// Advances by `h` (s) under the held actuator force `u` (N) with the voluntary force
    /// given at the step's start, middle and end (N).
    #[inline]
    pub fn step_with(&mut self, h: f64, u: f64, f_start: f64, f_mid: f64, f_end: f64) {
        self.lti.step_with(h, u + f_start, u + f_mid, u + f_end);
    }

    /// The limb's reaction force `P_p(s) x` (N) under total input `u + f_star` now.
    pub fn reaction_force(&mut self, u: f64, f_star: f64) -> f64 {
        let n = self.lti.order();
        self.derivatives[..n].copy_from_slice(self.lti.state());
        self.derivatives[n] = self.lti.top(u + f_star);
        self.limb.force(&self.derivatives)
    }

    /// The handle sensor's force `f_p = f_p* - f_react` (N), eq. (2).
    pub fn sensor_force(&mut self, u: f64, f_star: f64) -> f64 {
        f_star - self.reaction_force(u, f_star)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn paper_plant(c: Compensation) -> HandlePlant {
        let m = MechanicalImpedance::from_admittance(
            &transfer_function(&[1.0], &[2.0, 2.0], "master").unwrap(),
            "master",
        )
        .unwrap();
        let p = MechanicalImpedance::from_admittance(
            &transfer_function(&[1.0], &[1.0, 8.0], "limb").unwrap(),
            "limb",
        )
        .unwrap();
        HandlePlant::new(m, p, c).unwrap()
    }

    #[test]
    fn admittances_become_the_papers_impedances() {
        let p = paper_plant(Compensation::None);
        assert_eq!(p.master().coefficients, vec![0.0, 2.0, 2.0]);
        assert_eq!(p.limb().coefficients, vec![0.0, 8.0, 1.0]);
        assert_eq!(p.compensation_force(1.0), 0.0);
        let p = paper_plant(Compensation::Viscous);
        assert_eq!(p.compensation_force(0.5), 1.0);
    }

    #[test]
    fn steady_state_velocity_under_constant_force() {
        // (3s + 10) v = F: v -> F / 10.
        let mut p = paper_plant(Compensation::None);
        for _ in 0..20000 {
            p.step(1e-3, 1.0, |_| 0.0);
        }
        assert!((p.velocity() - 0.1).abs() < 1e-9);
        // Sensor: f_p = f* - (s + 8) v = -0.8 N with f* = 0 and v = 0.1 steady.
        assert!((p.sensor_force(1.0, 0.0) + 0.8).abs() < 1e-9);
    }

    #[test]
    fn ideal_compensation_leaves_only_the_limb() {
        let mut p = paper_plant(Compensation::Ideal);
        for _ in 0..10000 {
            p.step(1e-3, 0.0, |_| 1.0);
        }
        assert!((p.velocity() - 1.0 / 8.0).abs() < 1e-9);
        // Transparency: the sensor reads minus the actuator force (here u = 0).
        assert!(p.sensor_force(0.0, 1.0).abs() < 1e-9);
    }

    #[test]
    fn non_mechanical_admittance_is_refused_naming_the_key() {
        let tf = transfer_function(&[1.0, 2.0], &[1.0, 3.0], "limb.admittance").unwrap();
        let e = MechanicalImpedance::from_admittance(&tf, "limb.admittance").unwrap_err();
        assert_eq!(e.key().as_deref(), Some("limb.admittance.num"));
        let tf = transfer_function(&[1.0], &[1.0, -8.0], "limb.admittance").unwrap();
        assert!(MechanicalImpedance::from_admittance(&tf, "limb.admittance").is_err());
    }
}
