//! Site laws: the plug-in point for a site's controller beyond the two built-in ones (the
//! patient-side stabiliser and the virtual therapist of [`super::site`]).
//!
//! A site law sees, each iteration the watchdog lets it run, the latest state of each of
//! its site's devices and the latest peer packet (after the emulated network), and fills the
//! devices' commands and the packet to the peer. The daemon keeps everything else, the same
//! for every law: ports and their validation, the emulated network, the watchdog (the
//! commands ramped to zero with the safe damping, held, then ramped back up), the telemetry
//! header, events and stats. So a law cannot bypass the safe state: in it the daemon
//! sends zero commands with the watchdog's damping (per joint for a joint-torque device),
//! whatever the law.
//!
//! A law is chosen in the daemon file (`law = { kind = "..." }`, or `[patient] law` /
//! `[therapist] law` in a session file) by a [`SiteLawConfig`]; one variant, one file per law.

pub mod aan;
pub mod dfr;
pub mod lar_replay;
pub mod mirror;
pub mod pd_coupling;

use serde::{Deserialize, Serialize};

use crate::wire::{ControllerTelemetry, DeviceState, MAX_DOF, SitePacket};

/// The most devices one site drives (e.g. both limbs' robots at a mirror-therapy patient site).
pub const MAX_SITE_DEVICES: usize = 3;

/// What a site law sees in one iteration.
#[derive(Debug, Clone, Copy)]
pub struct LawInput<'a> {
    /// Site time (s).
    pub t: f64,
    /// Loop period (s).
    pub dt: f64,
    /// The daemon's `dof` (used slots of every vector).
    pub dof: usize,
    /// The latest state of each of the site's devices, in configuration order (a default
    /// state before a device's first).
    pub devices: &'a [DeviceState],
    /// The latest peer packet after the emulated network (a default packet before the first).
    pub peer: &'a SitePacket,
    /// Whether a peer packet has arrived since the start (or the last reset).
    pub peer_seen: bool,
}

/// What a site law commands in one iteration.
#[derive(Debug, Clone, Copy, Default)]
pub struct LawOutput {
    /// Command mode of every device of the site
    /// ([`command_mode`](crate::wire::command_mode)): `JOINT_TORQUE` or `CARTESIAN_FORCE`.
    pub mode: u32,
    /// Per device (configuration order), in `mode`'s unit (N m or N per joint, or N per
    /// Cartesian axis).
    pub commands: [[f64; MAX_DOF]; MAX_SITE_DEVICES],
    /// The packet to the peer: the law fills `channel`, `position`, `velocity`, `force`,
    /// `energy`, `command` and `command_seq` (the daemon sets `dof` and `site_time`).
    pub packet: SitePacket,
}

/// A site's controller, run by the daemon's loop.
pub trait SiteLaw: Send {
    /// The law's name, as in its `kind`.
    fn name(&self) -> &'static str;

    /// The command mode this law uses (`JOINT_TORQUE` or `CARTESIAN_FORCE`).
    fn mode(&self) -> u32;

    /// One iteration while the watchdog lets the law run: fill `out` (its `commands` and
    /// `packet` start zeroed) and the law's part of `tele` (`velocity`, `force_in`, `fault`
    /// and whatever else it has). No allocation, no blocking, never panics; non-finite
    /// input gives the law's safe output and a fault bit in `tele.fault`.
    fn step(&mut self, input: &LawInput<'_>, out: &mut LawOutput, tele: &mut ControllerTelemetry);

    /// Back to the state after construction: called after a watchdog trip, before the
    /// ramp-up.
    fn reset(&mut self);

    /// The law's counters for the daemon's stats (`law` object), e.g. commands clamped.
    fn stats(&self) -> serde_json::Value {
        serde_json::Value::Null
    }
}

/// The configuration of a site law (`kind` selects it); SI units, checked on load with the
/// key named.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum SiteLawConfig {
    /// Position-position coupling ([`pd_coupling`]).
    PdCoupling(pd_coupling::PdCouplingConfig),
    /// \[lar\] DFR teleoperator, therapist side ([`dfr`]).
    DfrMaster(dfr::DfrMasterConfig),
    /// \[lar\] DFR teleoperator, patient side ([`dfr`]).
    DfrSlave(dfr::DfrSlaveConfig),
    /// \[lar\] standalone replay of a learnt impedance, patient side ([`lar_replay`]).
    LarReplay(lar_replay::LarReplayConfig),
    /// \[mirror\] therapist's robot ([`mirror`]).
    MirrorTherapist(mirror::MirrorTherapistConfig),
    /// \[mirror\] patient's two robots, the mirror and the GVF ([`mirror`]).
    MirrorPatient(mirror::MirrorPatientConfig),
    /// \[aan\]'s master at the patient's site (planar2), [`aan::AanMasterLaw`].
    AanMaster(aan::AanMasterConfig),
    /// \[aan\]'s slave at the therapist's site (phantom3), [`aan::AanSlaveLaw`].
    AanSlave(aan::AanSlaveConfig),
}

impl SiteLawConfig {
    /// The `kind` of this configuration.
    pub fn kind(&self) -> &'static str {
        match self {
            SiteLawConfig::PdCoupling(_) => "pd_coupling",
            SiteLawConfig::DfrMaster(_) => "dfr_master",
            SiteLawConfig::DfrSlave(_) => "dfr_slave",
            SiteLawConfig::LarReplay(_) => "lar_replay",
            SiteLawConfig::MirrorTherapist(_) => "mirror_therapist",
            SiteLawConfig::MirrorPatient(_) => "mirror_patient",
            SiteLawConfig::AanMaster(_) => "aan_master",
            SiteLawConfig::AanSlave(_) => "aan_slave",
        }
    }

    /// Checks the parameters for a loop of period `dt` (s) on `dof` slots driving
    /// `devices` devices; errors name the key under `key` (e.g. `law` or `patient.law`).
    pub fn validate(&self, key: &str, dt: f64, dof: usize, devices: usize) -> Result<(), String> {
        match self {
            SiteLawConfig::PdCoupling(c) => c.validate(key, dt, dof, devices),
            SiteLawConfig::DfrMaster(c) => c.validate(key, dof, devices),
            SiteLawConfig::DfrSlave(c) => c.validate(key, dof, devices),
            SiteLawConfig::LarReplay(c) => c.validate(key, dt, dof, devices),
            SiteLawConfig::MirrorTherapist(c) => c.validate(key, dt, dof, devices),
            SiteLawConfig::MirrorPatient(c) => c.validate(key, dt, dof, devices),
            SiteLawConfig::AanMaster(c) => c.validate(key, dt, dof, devices),
            SiteLawConfig::AanSlave(c) => c.validate(key, dt, dof, devices),
        }
    }

    /// Reads the files the law's keys name, relative to `base` (the session file's
    /// directory), into its parameters (`lar_replay`'s `impedance_file`); errors name the key
    /// under `key` and the file. The other laws have none.
    pub fn resolve_files(&mut self, key: &str, base: &std::path::Path) -> Result<(), String> {
        match self {
            SiteLawConfig::LarReplay(c) => c.resolve(key, base),
            _ => Ok(()),
        }
    }

    /// Builds the law (after [`Self::validate`]).
    pub fn build(
        &self,
        key: &str,
        dt: f64,
        dof: usize,
        devices: usize,
    ) -> Result<Box<dyn SiteLaw>, String> {
        self.validate(key, dt, dof, devices)?;
        Ok(match self {
            SiteLawConfig::PdCoupling(c) => Box::new(pd_coupling::PdCoupling::new(c, dof)),
            SiteLawConfig::DfrMaster(c) => Box::new(dfr::DfrSite::master(c, dof)?),
            SiteLawConfig::DfrSlave(c) => Box::new(dfr::DfrSite::slave(c, dof)?),
            SiteLawConfig::LarReplay(c) => Box::new(lar_replay::LarReplay::new(c, key, dt)?),
            SiteLawConfig::MirrorTherapist(c) => Box::new(mirror::MirrorTherapist::new(c)?),
            SiteLawConfig::MirrorPatient(c) => Box::new(mirror::MirrorPatient::new(c)?),
            SiteLawConfig::AanMaster(c) => Box::new(aan::AanMasterLaw::new(c, key, dt)?),
            SiteLawConfig::AanSlave(c) => Box::new(aan::AanSlaveLaw::new(c, key, dt)?),
        })
    }

    /// The force or torque limit of the law's commands (N or N m), if it has one: the
    /// session gives it to the site's devices as their own limit (defence in depth).
    pub fn max_command(&self) -> Option<f64> {
        match self {
            SiteLawConfig::PdCoupling(c) => Some(c.max_force),
            SiteLawConfig::DfrMaster(c) => Some(c.max_torque),
            SiteLawConfig::DfrSlave(c) => Some(c.max_torque),
            SiteLawConfig::LarReplay(c) => Some(c.max_torque),
            SiteLawConfig::MirrorTherapist(c) => Some(c.max_force),
            SiteLawConfig::MirrorPatient(c) => Some(c.max_force),
            SiteLawConfig::AanMaster(c) => Some(c.max_torque),
            SiteLawConfig::AanSlave(c) => Some(c.max_torque),
        }
    }
}

/// Checks that parameter `name` of the law under `key` is in `[min, max]`; the error names
/// `key.name` (one wording for every law's keys).
pub fn check_key(key: &str, name: &'static str, v: f64, min: f64, max: f64) -> Result<(), String> {
    telerehab_core::error::check_range(name, v, min, max)
        .map(|_| ())
        .map_err(|e| format!("key `{key}.{name}`: {e}"))
}

/// Every slot of the first `n` entries is finite.
pub fn all_finite(v: &[f64; MAX_DOF], n: usize) -> bool {
    v[..n.min(MAX_DOF)].iter().all(|x| x.is_finite())
}

/// Scales the first `n` slots of `v` so that their Euclidean norm is at most `limit`;
/// returns whether it did.
pub fn saturate(v: &mut [f64; MAX_DOF], n: usize, limit: f64) -> bool {
    let n = n.min(MAX_DOF);
    let norm = v[..n].iter().map(|x| x * x).sum::<f64>().sqrt();
    if norm > limit && norm > 0.0 {
        let k = limit / norm;
        for x in &mut v[..n] {
            *x *= k;
        }
        true
    } else {
        false
    }
}
