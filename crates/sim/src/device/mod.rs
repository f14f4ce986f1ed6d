//! Simulated devices: a robot (or the LTI handle plant) with its simulated human, behind
//! one trait, so the daemon's device process runs any of them like a hardware driver.
//!
//! Each device is named once in the [`DeviceId`] registry; [`by_name`] builds the simulated
//! ones with the patient's voluntary force of \[mtdpc\] Table I.

pub mod aan;
pub mod error;
pub mod lar;
pub mod lar_replay;
pub mod lti;
pub mod mirror;
pub mod rapier;
pub mod registry;

pub use error::SimulatedDeviceError;
pub use lti::LtiDevice;
pub use rapier::RapierDevice;
pub use registry::DeviceId;

use crate::human::VoluntaryForce;

/// Output slots of a simulated device (the most joints a device may have).
pub const MAX_DOF: usize = 6;

/// What a simulated device reports after a step (first `dof` slots used, the rest zero).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DeviceOutput {
    /// Joint positions (m or rad).
    pub q: [f64; MAX_DOF],
    /// Joint velocities (m/s or rad/s).
    pub qdot: [f64; MAX_DOF],
    /// Handle position per slot (m).
    pub x: [f64; MAX_DOF],
    /// Handle velocity per slot (m/s).
    pub xdot: [f64; MAX_DOF],
    /// Force the human applies to the handle per slot (N).
    pub wrench: [f64; MAX_DOF],
}

/// A simulated device with its simulated human, advanced at a fixed physics step.
pub trait SimulatedDevice: Send {
    /// Degrees of freedom (<= [`MAX_DOF`]).
    fn dof(&self) -> usize;
    /// Advances by `dt` (s) from simulation time `t` (s) under the actuator force `f_act`
    /// (N per slot, applied at the handle).
    fn step(&mut self, t: f64, dt: f64, f_act: &[f64; MAX_DOF]);
    /// The current output.
    fn output(&self) -> DeviceOutput;

    /// Whether the device takes joint torques ([`Self::step_joint`]).
    fn supports_joint_torque(&self) -> bool {
        false
    }

    /// Advances by `dt` (s) from `t` (s) under joint torques `tau` (N m, or N for a
    /// prismatic joint, per joint). A device without joint actuation
    /// ([`Self::supports_joint_torque`] false) applies no actuation.
    fn step_joint(&mut self, t: f64, dt: f64, tau: &[f64; MAX_DOF]) {
        let _ = tau;
        self.step(t, dt, &[0.0; MAX_DOF]);
    }
}

/// Builds the simulated device `name` (a [`DeviceId`] name or alias) with the voluntary
/// force of \[mtdpc\] Table I.
pub fn by_name(name: &str) -> Result<Box<dyn SimulatedDevice>, SimulatedDeviceError> {
    let id = simulated(name)?;
    let voluntary = VoluntaryForce::table_one();
    Ok(match id {
        DeviceId::Lti1 => {
            Box::new(LtiDevice::paper(voluntary).map_err(|e| SimulatedDeviceError::Plant(id, e))?)
        }
        DeviceId::LarMaster1 => {
            Box::new(lar::LarDevice::master(1).map_err(|e| SimulatedDeviceError::Plant(id, e))?)
        }
        DeviceId::LarPatient1 => {
            Box::new(lar::LarDevice::slave(2).map_err(|e| SimulatedDeviceError::Plant(id, e))?)
        }
        DeviceId::LarReplay1 => Box::new(lar_replay::LarReplayDevice::new(3)),
        DeviceId::MirrorTherapist => Box::new(mirror::MirrorDevice::new(
            id,
            mirror::MirrorHand::therapist(),
        )?),
        DeviceId::MirrorFunctional => Box::new(mirror::MirrorDevice::new(
            id,
            mirror::MirrorHand::functional(),
        )?),
        DeviceId::MirrorImpaired => Box::new(mirror::MirrorDevice::new(
            id,
            mirror::MirrorHand::impaired(),
        )?),
        DeviceId::AanPatient2 => Box::new(aan::AanDevice::patient()?),
        DeviceId::AanTherapist3 => Box::new(aan::AanDevice::therapist()?),
        _ => Box::new(RapierDevice::new(id, voluntary)?),
    })
}

/// The registered device `name` if it has a simulation, without building it.
pub fn simulated(name: &str) -> Result<DeviceId, SimulatedDeviceError> {
    let id = DeviceId::from_name(name).ok_or_else(|| SimulatedDeviceError::Unknown(name.into()))?;
    if !id.is_simulated() {
        return Err(SimulatedDeviceError::NotSimulated(id));
    }
    Ok(id)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rapier_robots_move_under_the_simulated_hand() {
        // Slot 0 is the drive axis of every robot (y of the world for handle1).
        for (name, axis) in [("handle1", 0), ("planar2", 0)] {
            let mut p = by_name(name).unwrap();
            let f = [0.0; MAX_DOF];
            let mut peak = 0.0f64;
            for k in 0..2000 {
                p.step(k as f64 * 1e-3, 1e-3, &f);
                let o = p.output();
                assert!(o.xdot.iter().all(|v| v.is_finite()));
                peak = peak.max(o.xdot[axis].abs());
            }
            assert!(peak > 1e-3, "{name}: peak handle speed {peak} m/s");
        }
    }

    #[test]
    fn a_slot_zero_command_moves_the_handle_along_slot_zero() {
        // A steady +5 N in slot 0 with the hand's voluntary force cancelled out by
        // comparison: the handle ends up faster along slot 0 (positive) than without it.
        for name in ["handle1", "planar2", "phantom3"] {
            let run = |f0: f64| {
                let mut p = by_name(name).unwrap();
                let mut f = [0.0; MAX_DOF];
                f[0] = f0;
                for k in 0..300 {
                    p.step(k as f64 * 1e-3, 1e-3, &f);
                }
                p.output()
            };
            let (pushed, free) = (run(5.0), run(0.0));
            assert!(
                pushed.xdot[0] - free.xdot[0] > 1e-3,
                "{name}: slot-0 speed {} with 5 N vs {} without",
                pushed.xdot[0],
                free.xdot[0]
            );
            let dof = by_name(name).unwrap().dof();
            assert!(
                pushed.xdot[dof..].iter().all(|v| *v == 0.0),
                "{name}: unused slots"
            );
        }
    }

    #[test]
    fn the_registry_dof_matches_the_built_devices() {
        for id in DeviceId::ALL.into_iter().filter(|d| d.is_simulated()) {
            assert_eq!(id.dof(), by_name(id.name()).unwrap().dof(), "{}", id.name());
        }
        let locked = DeviceId::Phantom3Locked;
        let desc = locked
            .robot()
            .unwrap()
            .description(&[("joint3", 0.0)])
            .unwrap();
        assert_eq!(desc.joints.len(), locked.dof());
    }

    #[test]
    fn unknown_or_unsimulated_devices_are_refused_by_name() {
        assert!(by_name("lti1").is_ok());
        assert!(by_name("lti").is_ok());
        let e = by_name("planar9").err().unwrap().to_string();
        assert!(e.contains("planar9") && e.contains("lti1"), "{e}");
        let e = by_name("phantom3_locked").err().unwrap().to_string();
        assert!(e.contains("phantom3_locked"), "{e}");
    }
}
