//! Why a simulated device could not be built.

use std::fmt;

use super::MAX_DOF;
use super::registry::DeviceId;
use crate::SimError;
use crate::robot::DeviceError;

/// A simulated device could not be built; each variant names the device.
#[derive(Debug, Clone, PartialEq)]
pub enum SimulatedDeviceError {
    /// No registered device has that name.
    Unknown(String),
    /// The device is registered but has no simulation (`phantom3_locked`).
    NotSimulated(DeviceId),
    /// The robot's URDF or rapier plant was refused.
    Robot(DeviceId, DeviceError),
    /// The LTI plant was refused.
    Plant(DeviceId, SimError),
    /// The robot has more joints than the output slots ([`MAX_DOF`]) or than the 3
    /// Cartesian axes of its handle.
    TooManyJoints(DeviceId, usize),
}

impl fmt::Display for SimulatedDeviceError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let available = || DeviceId::names_where(DeviceId::is_simulated).join(", ");
        match self {
            SimulatedDeviceError::Unknown(name) => write!(
                f,
                "unknown simulated robot `{name}` (available: {})",
                available()
            ),
            SimulatedDeviceError::NotSimulated(d) => write!(
                f,
                "`{}` has no simulated device (available: {})",
                d.name(),
                available()
            ),
            SimulatedDeviceError::Robot(d, e) => write!(f, "robot `{}`: {e}", d.name()),
            SimulatedDeviceError::Plant(d, e) => write!(f, "plant `{}`: {e}", d.name()),
            SimulatedDeviceError::TooManyJoints(d, n) => write!(
                f,
                "robot `{}` has {n} joints, more than {} (the output slots) or the 3 \
                 Cartesian axes of its handle",
                d.name(),
                MAX_DOF
            ),
        }
    }
}

impl std::error::Error for SimulatedDeviceError {}
