//! The \[lar\] direct-force-reflection (DFR) teleoperator as two site laws, on the core's
//! [`Dfr`] (its eqs. (11), (17), (18)), in joint space (joint-torque commands):
//!
//! - `dfr_master` (therapist site): `tau_m = J_m^T K_f f_p` with `f_p` the patient's force on
//!   the slave as the patient site measured and sent it (N), `J_m` the master's Jacobian at
//!   home (diagonal: `lever`, m/rad). It sends its joint angles and velocities.
//! - `dfr_slave` (patient site): `tau_s = K_v (Q theta_m' - theta_s') + K_p (Q theta_m -
//!   theta_s)` with the master's angles as received. It sends the patient's measured force
//!   (its device's `wrench`).
//!
//! Both saturate their torque to `max_torque` (N m, Euclidean norm; the session also gives it
//! to the site's device as the device's own limit) and command zero before the peer's first
//! packet. The session `crates/io/sessions/lar-dfr.toml` runs them on the simulated 1-DOF
//! handles of \[lar\] Table I; `telerehab ident impedance` then learns the therapist's
//! impedance from its log.

use nalgebra::{SMatrix, SVector};
use serde::{Deserialize, Serialize};
use telerehab_core::Fault;
use telerehab_core::control::dfr::{Dfr, DfrConfig};
use telerehab_core::error::check_range;

use super::{LawInput, LawOutput, SiteLaw, check_key, saturate};
use crate::daemon::axes::{self, Axes, DAEMON_MAX_DOF};
use crate::wire::{ControllerTelemetry, MAX_DOF, command_mode, packet_channel};

type Mat = SMatrix<f64, DAEMON_MAX_DOF, DAEMON_MAX_DOF>;

/// `law = { kind = "dfr_master", ... }`: the therapist site.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DfrMasterConfig {
    /// Force-reflection gains `K_f` per axis (dimensionless), each in [0, 10].
    pub k_f: Vec<f64>,
    /// The master's Jacobian at home, diagonal: handle metres per joint radian (m/rad), each
    /// in (0, 10].
    pub lever: Vec<f64>,
    /// Torque limit (N m, Euclidean norm), in (0, 200].
    pub max_torque: f64,
}

/// `law = { kind = "dfr_slave", ... }`: the patient site.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DfrSlaveConfig {
    /// Position gains `K_p` per joint (N m/rad), each in [0, 1e5].
    pub k_p: Vec<f64>,
    /// Velocity gains `K_v` per joint (N m s/rad), each in [0, 1e4].
    pub k_v: Vec<f64>,
    /// Joint map `Q` (rows; default the identity): the slave follows `Q theta_m`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub q: Option<Vec<Vec<f64>>>,
    /// Torque limit (N m, Euclidean norm), in (0, 200].
    pub max_torque: f64,
}

fn per_axis(
    key: &str,
    name: &'static str,
    v: &[f64],
    dof: usize,
    lo: f64,
    hi: f64,
) -> Result<Axes, String> {
    if v.len() != dof {
        return Err(format!(
            "key `{key}.{name}`: {} values for a site of dof {dof}",
            v.len()
        ));
    }
    let mut a = Axes::zeros();
    for (i, x) in v.iter().enumerate() {
        check_range(name, *x, lo, hi).map_err(|e| format!("key `{key}.{name}[{i}]`: {e}"))?;
        a[i] = *x;
    }
    Ok(a)
}

fn torque_limit(key: &str, t: f64) -> Result<(), String> {
    check_key(key, "max_torque", t, 1e-9, 200.0)
}

fn one_device(key: &str, devices: usize) -> Result<(), String> {
    if devices == 1 {
        Ok(())
    } else {
        Err(format!(
            "key `{key}`: a DFR site drives exactly one device, the site has {devices}"
        ))
    }
}

impl DfrMasterConfig {
    /// Checks the parameters; errors name `key.<parameter>`.
    pub fn validate(&self, key: &str, dof: usize, devices: usize) -> Result<(), String> {
        self.core(key, dof).map(|_| ())?;
        torque_limit(key, self.max_torque)?;
        one_device(key, devices)
    }

    fn core(&self, key: &str, dof: usize) -> Result<(DfrConfig<DAEMON_MAX_DOF>, Mat), String> {
        let k_f = per_axis(key, "k_f", &self.k_f, dof, 0.0, 10.0)?;
        let lever = per_axis(key, "lever", &self.lever, dof, 1e-9, 10.0)?;
        let cfg = DfrConfig::new(k_f, Axes::zeros(), Axes::zeros(), Mat::identity())
            .map_err(|e| format!("key `{key}`: {e}"))?;
        Ok((cfg, Mat::from_diagonal(&lever)))
    }
}

impl DfrSlaveConfig {
    /// Checks the parameters; errors name `key.<parameter>`.
    pub fn validate(&self, key: &str, dof: usize, devices: usize) -> Result<(), String> {
        self.core(key, dof).map(|_| ())?;
        torque_limit(key, self.max_torque)?;
        one_device(key, devices)
    }

    fn core(&self, key: &str, dof: usize) -> Result<DfrConfig<DAEMON_MAX_DOF>, String> {
        let k_p = per_axis(key, "k_p", &self.k_p, dof, 0.0, 1e5)?;
        let k_v = per_axis(key, "k_v", &self.k_v, dof, 0.0, 1e4)?;
        let mut q = Mat::zeros();
        match &self.q {
            None => {
                for i in 0..dof {
                    q[(i, i)] = 1.0;
                }
            }
            Some(rows) => {
                if rows.len() != dof || rows.iter().any(|r| r.len() != dof) {
                    return Err(format!("key `{key}.q`: must be {dof} rows of {dof} values"));
                }
                for (i, r) in rows.iter().enumerate() {
                    for (j, x) in r.iter().enumerate() {
                        check_range("q", *x, -100.0, 100.0)
                            .map_err(|e| format!("key `{key}.q[{i}][{j}]`: {e}"))?;
                        q[(i, j)] = *x;
                    }
                }
            }
        }
        DfrConfig::new(Axes::zeros(), k_p, k_v, q).map_err(|e| format!("key `{key}`: {e}"))
    }
}

/// Which side of the teleoperator a [`DfrSite`] is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Side {
    Master,
    Slave,
}

/// One side of the DFR teleoperator.
pub struct DfrSite {
    side: Side,
    dfr: Dfr<DAEMON_MAX_DOF>,
    j_m: Mat,
    dof: usize,
    max_torque: f64,
    saturated: u64,
    non_finite: u64,
}

impl DfrSite {
    /// The therapist side (after [`DfrMasterConfig::validate`]).
    pub fn master(cfg: &DfrMasterConfig, dof: usize) -> Result<Self, String> {
        let (core, j_m) = cfg.core("law", dof)?;
        Ok(Self::new(Side::Master, core, j_m, dof, cfg.max_torque))
    }

    /// The patient side (after [`DfrSlaveConfig::validate`]).
    pub fn slave(cfg: &DfrSlaveConfig, dof: usize) -> Result<Self, String> {
        let core = cfg.core("law", dof)?;
        Ok(Self::new(
            Side::Slave,
            core,
            Mat::zeros(),
            dof,
            cfg.max_torque,
        ))
    }

    fn new(
        side: Side,
        core: DfrConfig<DAEMON_MAX_DOF>,
        j_m: Mat,
        dof: usize,
        max_torque: f64,
    ) -> Self {
        Self {
            side,
            dfr: Dfr::new(core),
            j_m,
            dof,
            max_torque,
            saturated: 0,
            non_finite: 0,
        }
    }
}

impl SiteLaw for DfrSite {
    fn name(&self) -> &'static str {
        match self.side {
            Side::Master => "dfr_master",
            Side::Slave => "dfr_slave",
        }
    }

    fn mode(&self) -> u32 {
        command_mode::JOINT_TORQUE
    }

    fn step(&mut self, input: &LawInput<'_>, out: &mut LawOutput, tele: &mut ControllerTelemetry) {
        let n = self.dof;
        let Some(dev) = input.devices.first() else {
            return;
        };
        out.mode = command_mode::JOINT_TORQUE;
        out.packet.channel = packet_channel::STATE;
        out.packet.position = dev.q;
        out.packet.velocity = dev.qdot;
        out.packet.force = dev.wrench;
        tele.velocity = dev.qdot;
        let peer = input.peer;
        let tau: SVector<f64, DAEMON_MAX_DOF> = match self.side {
            Side::Master => {
                let f_p = axes::from_wire(&peer.force, n);
                tele.force_in = peer.force;
                // [lar] eq. (18)
                self.dfr.master_torque(&self.j_m, &f_p)
            }
            Side::Slave => {
                let (th_m, w_m) = (
                    axes::from_wire(&peer.position, n),
                    axes::from_wire(&peer.velocity, n),
                );
                let (th_s, w_s) = (axes::from_wire(&dev.q, n), axes::from_wire(&dev.qdot, n));
                tele.force_in = dev.wrench;
                // [lar] eqs. (11), (17)
                self.dfr.slave_torque(&th_m, &w_m, &th_s, &w_s)
            }
        };
        let mut fault = Fault::NONE;
        let mut t = axes::to_wire(&tau, n);
        if !input.peer_seen || peer.channel != packet_channel::STATE {
            // Nothing to follow or reflect yet.
            t = [0.0; MAX_DOF];
        }
        let inputs = [
            &dev.q,
            &dev.qdot,
            &peer.position,
            &peer.velocity,
            &peer.force,
        ];
        if !inputs.iter().all(|v| v[..n].iter().all(|x| x.is_finite())) {
            // The core law gave zero torque already; count it and say why.
            self.non_finite += 1;
            fault = fault.union(Fault::NON_FINITE_INPUT);
            t = [0.0; MAX_DOF];
        }
        if saturate(&mut t, n, self.max_torque) {
            self.saturated += 1;
            fault = fault.union(Fault::SATURATED);
        }
        tele.fault = u32::from(fault.bits());
        out.commands[0] = t;
    }

    fn reset(&mut self) {
        use telerehab_core::Law;
        self.dfr.reset();
    }

    fn stats(&self) -> serde_json::Value {
        serde_json::json!({
            "kind": self.name(),
            "saturated_steps": self.saturated,
            "non_finite_steps": self.non_finite,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wire::{DeviceState, SitePacket};

    fn step(
        law: &mut DfrSite,
        dev: &DeviceState,
        peer: &SitePacket,
        seen: bool,
    ) -> (LawOutput, ControllerTelemetry) {
        let (mut out, mut tele) = (LawOutput::default(), ControllerTelemetry::default());
        let devices = [*dev];
        let input = LawInput {
            t: 0.0,
            dt: 1e-3,
            dof: 1,
            devices: &devices,
            peer,
            peer_seen: seen,
        };
        law.step(&input, &mut out, &mut tele);
        (out, tele)
    }

    fn state_packet() -> SitePacket {
        SitePacket {
            channel: packet_channel::STATE,
            ..Default::default()
        }
    }

    #[test]
    fn the_master_reflects_j_transpose_k_f_times_the_patient_force() {
        let cfg = DfrMasterConfig {
            k_f: vec![0.5],
            lever: vec![0.2667],
            max_torque: 10.0,
        };
        cfg.validate("law", 1, 1).unwrap();
        let mut m = DfrSite::master(&cfg, 1).unwrap();
        let mut peer = state_packet();
        peer.force[0] = 20.0;
        let (out, _) = step(&mut m, &DeviceState::default(), &peer, true);
        // [lar] eq. (18): 0.2667 m/rad * 0.5 * 20 N, in the direction of the patient's push.
        assert!(
            (out.commands[0][0] - 0.2667 * 0.5 * 20.0).abs() < 1e-12,
            "{:?}",
            out.commands[0]
        );
        assert_eq!(out.mode, command_mode::JOINT_TORQUE);
        // No packet yet: no torque.
        let (out, _) = step(&mut m, &DeviceState::default(), &peer, false);
        assert_eq!(out.commands[0][0], 0.0);
        // Saturated at the limit, and said.
        peer.force[0] = 1000.0;
        let (out, tele) = step(&mut m, &DeviceState::default(), &peer, true);
        assert!((out.commands[0][0] - 10.0).abs() < 1e-9);
        assert_eq!(tele.fault, u32::from(Fault::SATURATED.bits()));
    }

    #[test]
    fn the_slave_pulls_toward_the_master_and_sends_the_patient_force() {
        let cfg = DfrSlaveConfig {
            k_p: vec![1285.03],
            k_v: vec![36.72],
            q: None,
            max_torque: 50.0,
        };
        cfg.validate("law", 1, 1).unwrap();
        let mut s = DfrSite::slave(&cfg, 1).unwrap();
        let mut dev = DeviceState::default();
        dev.q[0] = 0.01;
        dev.qdot[0] = 0.1;
        dev.wrench[0] = 7.0;
        let mut peer = state_packet();
        peer.position[0] = 0.02;
        let (out, _) = step(&mut s, &dev, &peer, true);
        // [lar] eq. (17): K_p (0.02 - 0.01) + K_v (0 - 0.1) = 12.85 - 3.672 N m.
        let expect = 1285.03 * 0.01 - 36.72 * 0.1;
        assert!(
            (out.commands[0][0] - expect).abs() < 1e-9,
            "{:?}",
            out.commands[0]
        );
        assert_eq!(out.packet.force[0], 7.0);
        assert_eq!(out.packet.position[0], 0.01);
        // A NaN from the peer: zero torque and the fault.
        peer.position[0] = f64::NAN;
        let (out, tele) = step(&mut s, &dev, &peer, true);
        assert_eq!(out.commands[0][0], 0.0);
        assert_eq!(tele.fault, u32::from(Fault::NON_FINITE_INPUT.bits()));
    }

    #[test]
    fn bad_gains_name_their_key() {
        let cfg = DfrSlaveConfig {
            k_p: vec![1.0, 2.0],
            k_v: vec![1.0],
            q: None,
            max_torque: 5.0,
        };
        let e = cfg.validate("patient.law", 1, 1).unwrap_err();
        assert!(e.contains("patient.law.k_p") && e.contains("dof 1"), "{e}");
        let cfg = DfrMasterConfig {
            k_f: vec![-1.0],
            lever: vec![0.2],
            max_torque: 5.0,
        };
        assert!(
            cfg.validate("law", 1, 1)
                .unwrap_err()
                .contains("law.k_f[0]")
        );
    }
}
