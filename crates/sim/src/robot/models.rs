//! The shipped robots (`crates/sim/robots/*.urdf`) and the analytic core models built from
//! the same URDF data, so that the rapier plant and the controllers' models can be compared.

use nalgebra::{Isometry3, Vector3};
use telerehab_core::robot::{
    DEFAULT_MIN_DEXTERITY, Handle1, Handle1Params, Phantom3, Phantom3Params, Planar2, Planar2Params,
};

use super::plant::{MultibodyArm, PlantError, PlantOptions};
use super::urdf::{ArmDescription, UrdfError, parse_arm};

/// A robot shipped with the crate.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Device {
    /// The 2-DOF planar rehabilitation robot (patient side), `planar2.urdf`.
    Planar2,
    /// The 3-DOF Phantom-like device (therapist side), `phantom3.urdf`.
    Phantom3,
    /// The 1-DOF rotary handle of \[lar\], `handle1.urdf`.
    Handle1,
}

impl Device {
    /// Every shipped device.
    pub const ALL: [Device; 3] = [Device::Planar2, Device::Phantom3, Device::Handle1];

    /// Short name (`planar2`, `phantom3`, `handle1`).
    pub fn name(self) -> &'static str {
        match self {
            Device::Planar2 => "planar2",
            Device::Phantom3 => "phantom3",
            Device::Handle1 => "handle1",
        }
    }

    /// The device called `name`.
    pub fn from_name(name: &str) -> Option<Device> {
        Device::ALL.into_iter().find(|d| d.name() == name)
    }

    /// The URDF text (embedded in the binary).
    pub fn urdf(self) -> &'static str {
        match self {
            Device::Planar2 => include_str!("../../robots/planar2.urdf"),
            Device::Phantom3 => include_str!("../../robots/phantom3.urdf"),
            Device::Handle1 => include_str!("../../robots/handle1.urdf"),
        }
    }

    /// Reflected rotor inertia per joint (kg m^2): not a URDF element; values and reasons
    /// in the URDF files' comments.
    pub fn armature(self) -> Vec<f64> {
        match self {
            Device::Planar2 => vec![0.0161, 0.0161],
            Device::Phantom3 => vec![1.5e-4; 3],
            Device::Handle1 => vec![0.0],
        }
    }

    /// Gravity (m/s^2, world frame, z up).
    pub fn gravity(self) -> [f64; 3] {
        [0.0, 0.0, -9.81]
    }

    /// The checked description, with optional locked joints.
    pub fn description(self, lock: &[(&str, f64)]) -> Result<ArmDescription, UrdfError> {
        parse_arm(self.urdf(), lock)
    }

    /// Default plant options for this device (armature included, 1 kHz).
    pub fn plant_options(self) -> PlantOptions {
        PlantOptions {
            armature: self.armature(),
            gravity: self.gravity(),
            ..PlantOptions::default()
        }
    }

    /// The rapier plant with default options.
    pub fn plant(self) -> Result<MultibodyArm, DeviceError> {
        let desc = self.description(&[])?;
        Ok(MultibodyArm::new(&desc, self.plant_options())?)
    }
}

/// Errors building a device.
#[derive(Debug, Clone, PartialEq)]
pub enum DeviceError {
    /// The URDF was refused.
    Urdf(UrdfError),
    /// The plant was refused.
    Plant(PlantError),
    /// The analytic model refused the parameters.
    Model(telerehab_core::ConfigError),
}

impl std::fmt::Display for DeviceError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            DeviceError::Urdf(e) => e.fmt(f),
            DeviceError::Plant(e) => e.fmt(f),
            DeviceError::Model(e) => write!(f, "robot model: {e}"),
        }
    }
}

impl std::error::Error for DeviceError {}

impl From<UrdfError> for DeviceError {
    fn from(e: UrdfError) -> Self {
        DeviceError::Urdf(e)
    }
}
impl From<PlantError> for DeviceError {
    fn from(e: PlantError) -> Self {
        DeviceError::Plant(e)
    }
}
impl From<telerehab_core::ConfigError> for DeviceError {
    fn from(e: telerehab_core::ConfigError) -> Self {
        DeviceError::Model(e)
    }
}

const TOL: f64 = 1e-12;

fn structure(desc: &ArmDescription, what: &str) -> UrdfError {
    UrdfError::Element {
        kind: "robot",
        name: desc.name.clone(),
        message: format!("does not have the structure of the analytic model: {what}"),
    }
}

fn near(a: &Vector3<f64>, b: &Vector3<f64>) -> bool {
    (a - b).amax() <= TOL
}

fn pure_translation(iso: &Isometry3<f64>) -> Option<Vector3<f64>> {
    (iso.rotation.angle() <= TOL).then_some(iso.translation.vector)
}

/// The analytic planar 2-DOF model from a URDF description (structure of `planar2.urdf`:
/// vertical axes, link 1 along +y, link 2 along +x at `q = 0`, COMs on the links).
pub fn planar2_params(
    desc: &ArmDescription,
    armature: [f64; 2],
    v_coulomb: f64,
) -> Result<Planar2Params, UrdfError> {
    let [j1, j2] = desc.joints.as_slice() else {
        return Err(structure(desc, "two joints expected"));
    };
    let z = Vector3::z();
    if !near(&j1.axis, &z) || !near(&j2.axis, &z) {
        return Err(structure(desc, "joint axes must be +z"));
    }
    let o1 = pure_translation(&j1.origin).ok_or_else(|| structure(desc, "joint1 rotated"))?;
    let o2 = pure_translation(&j2.origin).ok_or_else(|| structure(desc, "joint2 rotated"))?;
    let ee =
        pure_translation(&desc.end_effector).ok_or_else(|| structure(desc, "handle rotated"))?;
    if !near(&o1, &Vector3::zeros()) || o2.x.abs() > TOL || o2.z.abs() > TOL || o2.y <= 0.0 {
        return Err(structure(desc, "link 1 must lie along +y"));
    }
    if ee.y.abs() > TOL || ee.z.abs() > TOL || ee.x <= 0.0 {
        return Err(structure(desc, "link 2 must lie along +x"));
    }
    if j1.com.x.abs() > TOL || j2.com.y.abs() > TOL {
        return Err(structure(desc, "COMs must lie on the links"));
    }
    Ok(Planar2Params {
        length: [o2.y, ee.x],
        mass: [j1.mass, j2.mass],
        com: [j1.com.y, j2.com.x],
        inertia: [j1.inertia[(2, 2)], j2.inertia[(2, 2)]],
        armature,
        damping: [j1.damping, j2.damping],
        coulomb: [j1.friction, j2.friction],
        v_coulomb,
        gravity: [0.0, 0.0],
        min_dexterity: DEFAULT_MIN_DEXTERITY,
    })
}

/// The analytic Phantom-like model from a URDF description (structure of `phantom3.urdf`).
pub fn phantom3_params(
    desc: &ArmDescription,
    armature: [f64; 3],
    v_coulomb: f64,
    gravity: f64,
) -> Result<Phantom3Params, UrdfError> {
    let [j1, j2, j3] = desc.joints.as_slice() else {
        return Err(structure(desc, "three joints expected"));
    };
    let pitch = -Vector3::y();
    if !near(&j1.axis, &Vector3::z()) || !near(&j2.axis, &pitch) || !near(&j3.axis, &pitch) {
        return Err(structure(desc, "axes must be +z, -y, -y"));
    }
    let o2 = pure_translation(&j2.origin).ok_or_else(|| structure(desc, "joint2 rotated"))?;
    let o3 = pure_translation(&j3.origin).ok_or_else(|| structure(desc, "joint3 rotated"))?;
    let ee =
        pure_translation(&desc.end_effector).ok_or_else(|| structure(desc, "stylus rotated"))?;
    if !near(&o2, &Vector3::zeros()) || o3.y.abs() > TOL || o3.z.abs() > TOL || o3.x <= 0.0 {
        return Err(structure(
            desc,
            "upper arm must lie along +x from the yaw axis",
        ));
    }
    if ee.x.abs() > TOL || ee.y.abs() > TOL || ee.z >= 0.0 {
        return Err(structure(desc, "forearm must point along -z"));
    }
    if !near(&j1.com, &Vector3::zeros()) {
        return Err(structure(desc, "turret COM must be on the yaw axis"));
    }
    let (i2, i3) = (j2.inertia, j3.inertia);
    Ok(Phantom3Params {
        length: [o3.x, -ee.z],
        turret_inertia: j1.inertia[(2, 2)],
        mass: [j2.mass, j3.mass],
        com: [j2.com.x, -j3.com.z],
        // [along the link, about the pitch axis, third axis]
        inertia: [
            [i2[(0, 0)], i2[(1, 1)], i2[(2, 2)]],
            [i3[(2, 2)], i3[(1, 1)], i3[(0, 0)]],
        ],
        armature,
        damping: [j1.damping, j2.damping, j3.damping],
        coulomb: [j1.friction, j2.friction, j3.friction],
        v_coulomb,
        gravity,
        min_dexterity: DEFAULT_MIN_DEXTERITY,
    })
}

/// The analytic handle model from a URDF description (structure of `handle1.urdf`).
pub fn handle1_params(
    desc: &ArmDescription,
    armature: f64,
    v_coulomb: f64,
) -> Result<Handle1Params, UrdfError> {
    let [j] = desc.joints.as_slice() else {
        return Err(structure(desc, "one joint expected"));
    };
    let ee =
        pure_translation(&desc.end_effector).ok_or_else(|| structure(desc, "handle rotated"))?;
    if !near(&j.axis, &Vector3::z()) || ee.y.abs() > TOL || ee.x <= 0.0 {
        return Err(structure(
            desc,
            "vertical axis and a lever along +x expected",
        ));
    }
    let r2 = j.com.x * j.com.x + j.com.y * j.com.y;
    Ok(Handle1Params {
        lever: ee.x,
        inertia: j.inertia[(2, 2)] + j.mass * r2 + armature,
        damping: j.damping,
        coulomb: j.friction,
        v_coulomb,
        min_dexterity: DEFAULT_MIN_DEXTERITY,
    })
}

/// The shipped planar robot's analytic model (armature and friction as in the plant).
pub fn planar2_model() -> Result<Planar2, DeviceError> {
    let d = Device::Planar2;
    let a = d.armature();
    let p = planar2_params(&d.description(&[])?, [a[0], a[1]], 0.01)?;
    Ok(Planar2::new(p)?)
}

/// The shipped Phantom-like device's analytic model.
pub fn phantom3_model() -> Result<Phantom3, DeviceError> {
    let d = Device::Phantom3;
    let a = d.armature();
    let p = phantom3_params(&d.description(&[])?, [a[0], a[1], a[2]], 0.01, 9.81)?;
    Ok(Phantom3::new(p)?)
}

/// The shipped handle's analytic model.
pub fn handle1_model() -> Result<Handle1, DeviceError> {
    let d = Device::Handle1;
    let p = handle1_params(&d.description(&[])?, d.armature()[0], 0.01)?;
    Ok(Handle1::new(p)?)
}
