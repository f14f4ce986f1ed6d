//! The device registry: every device name the simulator, the daemon's device process and
//! the Python bindings accept, defined once.

use crate::robot::Device;

/// A registered device. The shipped URDF robots ([`Device`]) appear here with the devices
/// derived from them (`phantom3_locked`) and the 1-DOF LTI plant (`lti1`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum DeviceId {
    /// The 2-DOF planar rehabilitation robot, `planar2.urdf` (handle axes x, y).
    Planar2,
    /// The 3-DOF Phantom-like device, `phantom3.urdf` (handle axes x, y, z).
    Phantom3,
    /// The Phantom-like device with joint 3 locked at an angle `q3` (rad): an analytic
    /// model only (the bindings' kinematics), no simulated device.
    Phantom3Locked,
    /// The 1-DOF rotary handle of \[lar\], `handle1.urdf` (drive axis y).
    Handle1,
    /// The 1-DOF LTI plant of \[mtdpc\] Table I: master `V/F = 1/(2s + 2)` held by the limb
    /// `V/F = 1/(s + 8)`; no URDF and no kinematic model.
    Lti1,
    /// The \[lar\] master handle (1 DOF, linear at home) held by a simulated therapist arm
    /// ([`super::lar`]); no kinematic model.
    LarMaster1,
    /// The \[lar\] slave handle (1 DOF, linear at home) pushed by a simulated patient hand
    /// ([`super::lar`]); no kinematic model.
    LarPatient1,
    /// The \[lar\] standalone robot (1 DOF) with ~9 N m of stiction, pushed by a simulated
    /// patient hand ([`super::lar_replay`]); no kinematic model.
    LarReplay1,
    /// \[mirror\]: `planar2` held by a therapist drawing the intended squares.
    MirrorTherapist,
    /// \[mirror\]: `planar2` held by the patient's relaxed functional arm.
    MirrorFunctional,
    /// \[mirror\]: `planar2` held by the patient's passive impaired arm.
    MirrorImpaired,
    /// The \[aan\] master: planar2 held by the spring patient ([`super::aan`]).
    AanPatient2,
    /// The \[aan\] slave: phantom3 held by the guiding therapist ([`super::aan`]).
    AanTherapist3,
}

impl DeviceId {
    /// Every registered device, in the order the bindings list them (`lti1` last).
    pub const ALL: [DeviceId; 13] = [
        DeviceId::Planar2,
        DeviceId::Phantom3,
        DeviceId::Phantom3Locked,
        DeviceId::Handle1,
        DeviceId::Lti1,
        DeviceId::LarMaster1,
        DeviceId::LarPatient1,
        DeviceId::LarReplay1,
        DeviceId::MirrorTherapist,
        DeviceId::MirrorFunctional,
        DeviceId::MirrorImpaired,
        DeviceId::AanPatient2,
        DeviceId::AanTherapist3,
    ];

    /// The registered name (`planar2`, `phantom3`, `phantom3_locked`, `handle1`, `lti1`).
    pub fn name(self) -> &'static str {
        match self {
            DeviceId::Planar2 => "planar2",
            DeviceId::Phantom3 => "phantom3",
            DeviceId::Phantom3Locked => "phantom3_locked",
            DeviceId::Handle1 => "handle1",
            DeviceId::Lti1 => "lti1",
            DeviceId::LarMaster1 => "lar_master1",
            DeviceId::LarPatient1 => "lar_patient1",
            DeviceId::LarReplay1 => "lar_replay1",
            DeviceId::MirrorTherapist => "mirror_therapist",
            DeviceId::MirrorFunctional => "mirror_functional",
            DeviceId::MirrorImpaired => "mirror_impaired",
            DeviceId::AanPatient2 => "aan_patient2",
            DeviceId::AanTherapist3 => "aan_therapist3",
        }
    }

    /// The device called `name`; `lti` and `1dof` are accepted for `lti1`.
    pub fn from_name(name: &str) -> Option<DeviceId> {
        let name = match name {
            "lti" | "1dof" => "lti1",
            n => n,
        };
        DeviceId::ALL.into_iter().find(|d| d.name() == name)
    }

    /// Degrees of freedom (joints; the slots a simulated device publishes).
    pub fn dof(self) -> usize {
        match self {
            DeviceId::Planar2 | DeviceId::Phantom3Locked | DeviceId::AanPatient2 => 2,
            DeviceId::MirrorTherapist | DeviceId::MirrorFunctional | DeviceId::MirrorImpaired => 2,
            DeviceId::Phantom3 | DeviceId::AanTherapist3 => 3,
            DeviceId::Handle1 | DeviceId::Lti1 | DeviceId::LarMaster1 | DeviceId::LarPatient1 => 1,
            DeviceId::LarReplay1 => 1,
        }
    }

    /// The shipped URDF robot the device is built from, if any.
    pub fn robot(self) -> Option<Device> {
        match self {
            DeviceId::Planar2 => Some(Device::Planar2),
            DeviceId::MirrorTherapist | DeviceId::MirrorFunctional | DeviceId::MirrorImpaired => {
                Some(Device::Planar2)
            }
            DeviceId::Phantom3 | DeviceId::Phantom3Locked => Some(Device::Phantom3),
            DeviceId::Handle1 => Some(Device::Handle1),
            DeviceId::Lti1
            | DeviceId::LarMaster1
            | DeviceId::LarPatient1
            | DeviceId::LarReplay1
            | DeviceId::AanPatient2
            | DeviceId::AanTherapist3 => None,
        }
    }

    /// True when [`super::by_name`] builds a simulated device for it (all but
    /// `phantom3_locked`).
    pub fn is_simulated(self) -> bool {
        !matches!(self, DeviceId::Phantom3Locked)
    }

    /// True when core has an analytic kinematic model of it (all but `lti1`; the mirror
    /// session's devices are `planar2` with a simulated human: use `planar2`'s model).
    pub fn has_model(self) -> bool {
        !matches!(
            self,
            DeviceId::Lti1
                | DeviceId::LarMaster1
                | DeviceId::LarPatient1
                | DeviceId::LarReplay1
                | DeviceId::MirrorTherapist
                | DeviceId::MirrorFunctional
                | DeviceId::MirrorImpaired
                | DeviceId::AanPatient2
                | DeviceId::AanTherapist3
        )
    }

    /// The names of the devices for which `keep` holds, in registry order.
    pub fn names_where(keep: impl Fn(DeviceId) -> bool) -> Vec<&'static str> {
        DeviceId::ALL
            .into_iter()
            .filter(|&d| keep(d))
            .map(DeviceId::name)
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_aliases_resolve() {
        for d in DeviceId::ALL {
            assert_eq!(DeviceId::from_name(d.name()), Some(d));
        }
        assert_eq!(DeviceId::from_name("lti"), Some(DeviceId::Lti1));
        assert_eq!(DeviceId::from_name("1dof"), Some(DeviceId::Lti1));
        assert_eq!(DeviceId::from_name("planar9"), None);
    }

    #[test]
    fn every_shipped_robot_is_registered() {
        for r in Device::ALL {
            assert_eq!(
                DeviceId::from_name(r.name()).and_then(DeviceId::robot),
                Some(r)
            );
        }
        assert_eq!(
            DeviceId::names_where(DeviceId::has_model),
            ["planar2", "phantom3", "phantom3_locked", "handle1"]
        );
    }
}
