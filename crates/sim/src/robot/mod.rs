//! Robot plants: the shipped URDF devices, URDF loading with element-naming errors, a rapier
//! multibody simulator of each device, a simulated force/torque sensor, and the analytic
//! core models built from the same URDF data.
//!
//! Frames: the URDF base frame is the world frame, z up; the planar devices move in the
//! horizontal x-y plane. Forces are in N, torques in N m, angles in rad.

mod chain;
pub mod ft_sensor;
pub mod models;
pub mod plant;
pub mod urdf;

pub use ft_sensor::{FtSensor, FtSensorConfig};
pub use models::{Device, DeviceError, handle1_model, phantom3_model, planar2_model};
pub use plant::{Integrator, MultibodyArm, PlantError, PlantOptions, StepFlags};
pub use urdf::{ArmDescription, ArmJoint, UrdfError, load_arm, parse_arm};
