//! The 1-DOF LTI device (`lti1`): the [`HandlePlant`] of the master robot and the patient's
//! limb, driven by the patient's [`VoluntaryForce`].

use super::{DeviceOutput, MAX_DOF, SimulatedDevice};
use crate::SimError;
use crate::human::VoluntaryForce;
use crate::plant::{Compensation, HandlePlant, MechanicalImpedance, transfer_function};

/// A [`HandlePlant`] (no local compensation) held by a simulated patient pushing with a
/// voluntary force; one slot: handle position, velocity and the hand's force on the handle.
#[derive(Debug, Clone)]
pub struct LtiDevice {
    handle: HandlePlant,
    voluntary: VoluntaryForce,
    /// The force the hand applies to the handle after the last step (N).
    f_h: f64,
}

impl LtiDevice {
    /// `handle` driven by `voluntary`, at rest.
    pub fn new(handle: HandlePlant, voluntary: VoluntaryForce) -> Self {
        Self {
            handle,
            voluntary,
            f_h: 0.0,
        }
    }

    /// The plant of \[mtdpc\] Table I: master `V/F = 1/(2s + 2)`, limb `V/F = 1/(s + 8)`,
    /// the voluntary force `voluntary` (N).
    pub fn paper(voluntary: VoluntaryForce) -> Result<Self, SimError> {
        let admittance = |den: &[f64], key: &str| {
            MechanicalImpedance::from_admittance(&transfer_function(&[1.0], den, key)?, key)
        };
        let master = admittance(&[2.0, 2.0], "master.admittance")?;
        let limb = admittance(&[1.0, 8.0], "limb.admittance")?;
        let handle = HandlePlant::new(master, limb, Compensation::None)?;
        Ok(Self::new(handle, voluntary))
    }

    /// The coupled plant.
    pub fn handle(&self) -> &HandlePlant {
        &self.handle
    }

    /// The voluntary force.
    pub fn voluntary(&self) -> &VoluntaryForce {
        &self.voluntary
    }
}

impl SimulatedDevice for LtiDevice {
    fn dof(&self) -> usize {
        1
    }

    /// RK4 of the handle plant with the actuator force held over the step (zero-order
    /// hold) and the voluntary force evaluated at the step's start, middle and end.
    fn step(&mut self, t: f64, dt: f64, f_act: &[f64; MAX_DOF]) {
        let u = f_act[0];
        let voluntary = &self.voluntary;
        self.handle.step(dt, u, |tau| voluntary.at(t + tau));
        // [mtdpc] eq. (2): the handle sensor reads f_p = f_p* - P_p(s) x.
        self.f_h = self.handle.sensor_force(u, self.voluntary.at(t + dt));
    }

    fn output(&self) -> DeviceOutput {
        let mut o = DeviceOutput::default();
        let (x, v) = (self.handle.position(), self.handle.velocity());
        o.q[0] = x;
        o.qdot[0] = v;
        o.x[0] = x;
        o.xdot[0] = v;
        o.wrench[0] = self.f_h;
        o
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn free_plant_matches_the_closed_form_step_response() {
        // No voluntary force, constant actuator force 10 N: v(t) = 1 - exp(-10 t / 3).
        let mut p = LtiDevice::paper(VoluntaryForce::None).unwrap();
        let dt = 1e-3;
        let f = [10.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        for k in 0..1000 {
            p.step(k as f64 * dt, dt, &f);
        }
        let v = p.output().xdot[0];
        let exact = 1.0 - (-10.0f64 / 3.0).exp();
        assert!((v - exact).abs() < 1e-9, "v = {v}, exact = {exact}");
        // Steady hand force: f_h = -8 v - v' (no voluntary force).
        let o = p.output();
        assert!(o.wrench[0] < 0.0);
        let a = 10.0 * (-10.0f64 / 3.0).exp() / 3.0;
        assert!(
            (o.wrench[0] + 8.0 * exact + a).abs() < 1e-6,
            "{}",
            o.wrench[0]
        );
    }

    #[test]
    fn the_hand_pushes_with_the_table_one_force() {
        // At rest with no actuator force, the first step's hand force is about f_p*(dt).
        let mut p = LtiDevice::paper(VoluntaryForce::table_one()).unwrap();
        let dt = 1e-3;
        p.step(0.0, dt, &[0.0; MAX_DOF]);
        let f_star = VoluntaryForce::table_one().at(dt);
        assert!(f_star != 0.0);
        // f_h = f* - (v' + 8 v) with v' = f*/3 near rest.
        assert!((p.output().wrench[0] - 2.0 / 3.0 * f_star).abs() < 1e-2 * f_star.abs());
        assert!(p.output().xdot[1..].iter().all(|v| *v == 0.0));
    }
}
