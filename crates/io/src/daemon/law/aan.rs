//! The assist-as-needed laws of \[aan\] as site laws: the master at the patient's site
//! (planar2, the reference impedance model and the sliding-mode adaptive law) and the slave at
//! the therapist's site (phantom3, tracking the scaled deviation). Both are the core's
//! [`AanMaster`] and [`AanSlave`] on the analytic models' structure, with the initial
//! estimates off by `model_error` (signs +, -, +, ...), and both command joint torques.
//!
//! The packets, both on channel STATE:
//! - master to slave: `position` = `x_m` (m, planar2's base frame), `velocity` = `xd_m`
//!   (m/s), `force` = the model's acceleration `e_dd` (m/s^2, eq. 11, in the force slots).
//!   The slave evaluates the circle target at the packet's `site_time`.
//! - slave to master: `force` = `f_th = -F_h` (N, x-y), `position` = the slave's tip
//!   relative to its home (m).
//!
//! Both sites use the circle of `aan-levels` (centre (0.2, 0.3) m, r = 0.1 m, 0.05 m/s, 5 s
//! ramp, counter-clockwise). The torques are saturated to `max_torque` (N m, Euclidean norm).
//! In the watchdog's safe state the daemon sends zero torque with its joint damping
//! (`safe_damping`), whatever the law: zero assistance, a damped arm. `reset` (after a trip,
//! before the ramp-up) returns the law to its initial state: the model at rest, the
//! estimates at `delta_hat(0)` and the robust gain at `gamma_0`.

use nalgebra::{Vector2, Vector3};
use serde::{Deserialize, Serialize};
use telerehab_core::Law;
use telerehab_core::adaptive::{
    AanMaster, AanRobotConfig, AanRobotParams, AanSlave, MasterInput, MasterToSlave, SlaveInput,
    SlaveToMaster,
};
use telerehab_core::robot::{Phantom3, Planar2, RobotModel};
use telerehab_core::therapy::{
    CircleTarget, DeviationMap, ReferenceImpedanceConfig, TravelDirection,
};
use telerehab_sim::robot::{phantom3_model, planar2_model};
use telerehab_sim::runner::aan::off_by;

use super::{LawInput, LawOutput, SiteLaw, all_finite, check_key, saturate};
use crate::wire::{ControllerTelemetry, MAX_DOF, command_mode, packet_channel};

/// The mapping of the slave's desired trajectory (\[aan\] sec. 2.5).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AanMappingName {
    /// `x_des_s = alpha_x (x_m - x_tar)`.
    #[default]
    Cartesian,
    /// The target's normal-tangential frame.
    NormalTangential,
}

impl AanMappingName {
    fn map(self) -> DeviationMap {
        match self {
            AanMappingName::Cartesian => DeviationMap::Cartesian,
            AanMappingName::NormalTangential => DeviationMap::NormalTangential,
        }
    }
}

/// `law = { kind = "aan_master", ... }` (patient site, one planar2 device).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AanMasterConfig {
    /// Reference stiffness k_des (N/m; Table 1 level 1: 400).
    pub k: f64,
    /// Reference damping c_des (N s/m; 37.33).
    pub c: f64,
    /// Reference mass m_des (kg; 1.78).
    pub m: f64,
    /// Force scale alpha_f (4).
    pub alpha_f: f64,
    /// Mapping (must equal the slave's).
    pub mapping: AanMappingName,
    /// Relative error of the initial estimates, in [0, 0.9] (0.3).
    pub model_error: f64,
    /// Torque limit (N m, Euclidean norm), in (0, 200].
    pub max_torque: f64,
}

/// `law = { kind = "aan_slave", ... }` (therapist site, one phantom3 device).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AanSlaveConfig {
    /// Position scale alpha_x (3).
    pub alpha_x: f64,
    /// Mapping (must equal the master's).
    pub mapping: AanMappingName,
    /// Relative error of the initial estimates, in [0, 0.9] (0.3).
    pub model_error: f64,
    /// Robust-gain cap (N; 0.2, below phantom3's discrete limit).
    pub gamma_max: f64,
    /// Torque limit (N m, Euclidean norm), in (0, 200].
    pub max_torque: f64,
}

impl Default for AanMasterConfig {
    /// Table 1 level 1 of \[aan\], its scaling, the Cartesian mapping and the 30 % error.
    fn default() -> Self {
        Self {
            k: 400.0,
            c: 37.33,
            m: 1.78,
            alpha_f: 4.0,
            mapping: AanMappingName::Cartesian,
            model_error: 0.3,
            max_torque: 20.0,
        }
    }
}

impl Default for AanSlaveConfig {
    /// \[aan\]'s `alpha_x`, the Cartesian mapping, the 30 % error and phantom3's cap.
    fn default() -> Self {
        Self {
            alpha_x: 3.0,
            mapping: AanMappingName::Cartesian,
            model_error: 0.3,
            gamma_max: 0.2,
            max_torque: 5.0,
        }
    }
}

fn common(
    key: &str,
    dof: usize,
    want: usize,
    devices: usize,
    model_error: f64,
    max_torque: f64,
) -> Result<(), String> {
    check_key(key, "model_error", model_error, 0.0, 0.9)?;
    check_key(key, "max_torque", max_torque, 1e-9, 200.0)?;
    if devices != 1 || dof != want {
        return Err(format!(
            "key `{key}`: this law drives one {want}-DOF device, the site has {devices} of {dof} DOF"
        ));
    }
    Ok(())
}

/// The circle target of `aan-levels`.
fn circle() -> CircleTarget {
    CircleTarget::new(
        Vector2::new(0.2, 0.3),
        0.1,
        0.05,
        0.0,
        TravelDirection::CounterClockwise,
        5.0,
    )
    .expect("the shipped circle is valid")
}

impl AanMasterConfig {
    fn law(&self, key: &str, dt: f64) -> Result<AanMaster<Planar2, 10>, String> {
        let model = planar2_model().map_err(|e| format!("key `{key}`: planar2: {e}"))?;
        let mut p = AanRobotParams::paper_master(off_by(model.parameters(), self.model_error));
        p.dt = dt;
        let cfg = AanRobotConfig::new(p).map_err(|e| format!("key `{key}`: {e}"))?;
        let imp = ReferenceImpedanceConfig::new(dt, self.m, self.c, self.k, self.alpha_f)
            .map_err(|e| format!("key `{key}`: {e}"))?;
        Ok(AanMaster::new(model, cfg, imp, self.mapping.map()))
    }

    /// Checks the parameters; errors name `key.<parameter>`.
    pub fn validate(&self, key: &str, dt: f64, dof: usize, devices: usize) -> Result<(), String> {
        common(key, dof, 2, devices, self.model_error, self.max_torque)?;
        self.law(key, dt).map(|_| ())
    }
}

impl AanSlaveConfig {
    fn law(&self, key: &str, dt: f64) -> Result<AanSlave<Phantom3, 3, 15>, String> {
        let model = phantom3_model().map_err(|e| format!("key `{key}`: phantom3: {e}"))?;
        let mut p = AanRobotParams::paper_slave(off_by(model.parameters(), self.model_error));
        p.dt = dt;
        p.gamma_max = self.gamma_max;
        let cfg = AanRobotConfig::new(p).map_err(|e| format!("key `{key}`: {e}"))?;
        let origin = model.fk(&Vector3::zeros());
        AanSlave::new(model, cfg, origin, self.alpha_x, self.mapping.map())
            .map_err(|e| format!("key `{key}`: {e}"))
    }

    /// Checks the parameters; errors name `key.<parameter>`.
    pub fn validate(&self, key: &str, dt: f64, dof: usize, devices: usize) -> Result<(), String> {
        common(key, dof, 3, devices, self.model_error, self.max_torque)?;
        self.law(key, dt).map(|_| ())
    }
}

/// Counters for the stats JSON.
#[derive(Debug, Clone, Copy, Default)]
struct Counters {
    saturated: u64,
    faults: u64,
}

impl Counters {
    /// The stats JSON of a law `kind` with its robust gain (N) and whether its estimates are
    /// in their box.
    fn json(&self, kind: &str, gamma_hat: f64, in_box: bool) -> serde_json::Value {
        serde_json::json!({
            "kind": kind,
            "saturated_steps": self.saturated,
            "fault_steps": self.faults,
            "gamma_hat": gamma_hat,
            "estimates_in_box": in_box,
        })
    }
}

/// The master site law.
pub struct AanMasterLaw {
    law: AanMaster<Planar2, 10>,
    target: CircleTarget,
    max_torque: f64,
    n: Counters,
}

impl AanMasterLaw {
    /// From a validated configuration.
    pub fn new(cfg: &AanMasterConfig, key: &str, dt: f64) -> Result<Self, String> {
        Ok(Self {
            law: cfg.law(key, dt)?,
            target: circle(),
            max_torque: cfg.max_torque,
            n: Counters::default(),
        })
    }
}

/// The slave site law.
pub struct AanSlaveLaw {
    law: AanSlave<Phantom3, 3, 15>,
    target: CircleTarget,
    max_torque: f64,
    n: Counters,
}

impl AanSlaveLaw {
    /// From a validated configuration.
    pub fn new(cfg: &AanSlaveConfig, key: &str, dt: f64) -> Result<Self, String> {
        Ok(Self {
            law: cfg.law(key, dt)?,
            target: circle(),
            max_torque: cfg.max_torque,
            n: Counters::default(),
        })
    }
}

fn v2(v: &[f64; MAX_DOF]) -> Vector2<f64> {
    Vector2::new(v[0], v[1])
}

fn v3(v: &[f64; MAX_DOF]) -> Vector3<f64> {
    Vector3::new(v[0], v[1], v[2])
}

/// Saturates and stores the torques; counts a saturation or a fault.
fn command(out: &mut LawOutput, tau: &[f64], limit: f64, n: &mut Counters, fault: u8) -> u32 {
    let mut c = [0.0; MAX_DOF];
    c[..tau.len()].copy_from_slice(tau);
    let mut bits = u32::from(fault);
    if saturate(&mut c, tau.len(), limit) {
        n.saturated += 1;
        bits |= u32::from(telerehab_core::Fault::SATURATED.bits());
    }
    if fault != 0 {
        n.faults += 1;
    }
    out.mode = command_mode::JOINT_TORQUE;
    out.commands[0] = c;
    bits
}

impl SiteLaw for AanMasterLaw {
    fn name(&self) -> &'static str {
        "aan_master"
    }

    fn mode(&self) -> u32 {
        command_mode::JOINT_TORQUE
    }

    fn step(&mut self, input: &LawInput<'_>, out: &mut LawOutput, tele: &mut ControllerTelemetry) {
        let Some(dev) = input.devices.first() else {
            return;
        };
        let peer = input.peer;
        let f_th = if input.peer_seen
            && peer.channel == packet_channel::STATE
            && all_finite(&peer.force, 2)
        {
            v2(&peer.force)
        } else {
            Vector2::zeros()
        };
        let o = self.law.step(&MasterInput {
            q: v2(&dev.q),
            qd: v2(&dev.qdot),
            f_pa: v2(&dev.wrench),
            from_slave: SlaveToMaster { f_th },
            target: self.target.frame(input.t),
        });
        let fault = self.law.fault().bits();
        tele.fault = command(out, o.tau.as_slice(), self.max_torque, &mut self.n, fault);
        let m = o.to_slave;
        out.packet.channel = packet_channel::STATE;
        out.packet.position[..2].copy_from_slice(m.x_m.as_slice());
        out.packet.velocity[..2].copy_from_slice(m.xd_m.as_slice());
        out.packet.force[..2].copy_from_slice(m.e_dd.as_slice());
        tele.velocity[..2].copy_from_slice(m.xd_m.as_slice());
        tele.force_in[..2].copy_from_slice(&dev.wrench[..2]);
    }

    fn reset(&mut self) {
        self.law.reset();
    }

    fn stats(&self) -> serde_json::Value {
        let s = self.law.side();
        self.n.json(self.name(), s.gamma(), s.estimate().in_box())
    }
}

impl SiteLaw for AanSlaveLaw {
    fn name(&self) -> &'static str {
        "aan_slave"
    }

    fn mode(&self) -> u32 {
        command_mode::JOINT_TORQUE
    }

    fn step(&mut self, input: &LawInput<'_>, out: &mut LawOutput, tele: &mut ControllerTelemetry) {
        let Some(dev) = input.devices.first() else {
            return;
        };
        let peer = input.peer;
        let from_master = if input.peer_seen && peer.channel == packet_channel::STATE {
            MasterToSlave {
                x_m: v2(&peer.position),
                xd_m: v2(&peer.velocity),
                e_dd: v2(&peer.force),
                target: self.target.frame(peer.site_time),
            }
        } else {
            // no master yet: the deviation is zero and the slave holds its home
            MasterToSlave::at_rest(self.target.frame(input.t))
        };
        let o = self.law.step(&SlaveInput {
            q: v3(&dev.q),
            qd: v3(&dev.qdot),
            f_h: v3(&dev.wrench),
            from_master,
        });
        let fault = self.law.fault().bits();
        tele.fault = command(out, o.tau.as_slice(), self.max_torque, &mut self.n, fault);
        let t = self.law.telemetry();
        out.packet.channel = packet_channel::STATE;
        out.packet.force[..2].copy_from_slice(o.to_master.f_th.as_slice());
        out.packet.position[..3].copy_from_slice(t.robot.x.as_slice());
        tele.velocity[..3].copy_from_slice(&dev.xdot[..3]);
        tele.force_in[..3].copy_from_slice(&dev.wrench[..3]);
    }

    fn reset(&mut self) {
        self.law.reset();
    }

    fn stats(&self) -> serde_json::Value {
        let s = self.law.side();
        self.n.json(self.name(), s.gamma(), s.estimate().in_box())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wire::{DeviceState, SitePacket};
    use telerehab_sim::device::{SimulatedDevice, by_name};

    fn state(d: &dyn SimulatedDevice) -> DeviceState {
        let o = d.output();
        DeviceState {
            dof: d.dof() as u32,
            q: o.q,
            qdot: o.qdot,
            x: o.x,
            xdot: o.xdot,
            wrench: o.wrench,
            ..DeviceState::default()
        }
    }

    #[test]
    fn bad_parameters_are_refused_by_key() {
        let m: AanMasterConfig = toml::from_str("k = -1.0").unwrap();
        let e = m.validate("patient.law", 1e-3, 2, 1).unwrap_err();
        assert!(e.contains("patient.law") && e.contains("k_des"), "{e}");
        let s: AanSlaveConfig = toml::from_str("gamma_max = 0.01").unwrap();
        let e = s.validate("therapist.law", 1e-3, 3, 1).unwrap_err();
        assert!(e.contains("gamma_max"), "{e}");
        let e = s.validate("therapist.law", 1e-3, 2, 1).unwrap_err();
        assert!(e.contains("3-DOF"), "{e}");
        assert!(toml::from_str::<AanSlaveConfig>("alpha = 3.0").is_err());
    }

    #[test]
    fn the_two_site_laws_run_the_circle_on_the_simulated_devices() {
        // both sites at 1 kHz on the registry's devices, the packets passed without delay:
        // the patient deviates inward by about f / k and the slave shows alpha_x times it
        let dt = 1e-3;
        let mut master =
            AanMasterLaw::new(&toml::from_str("").unwrap(), "patient.law", dt).unwrap();
        let mut slave =
            AanSlaveLaw::new(&toml::from_str("").unwrap(), "therapist.law", dt).unwrap();
        let mut pd = by_name("aan_patient2").unwrap();
        let mut td = by_name("aan_therapist3").unwrap();
        let mut to_master = SitePacket::default();
        let mut dev_max: f64 = 0.0;
        let mut xs_over_dev = Vec::new();
        for k in 0..12_000 {
            let t = k as f64 * dt;
            let mut tele = ControllerTelemetry::default();
            let mut out = LawOutput::default();
            let sm = [state(pd.as_ref())];
            master.step(
                &LawInput {
                    t,
                    dt,
                    dof: 2,
                    devices: &sm,
                    peer: &to_master,
                    peer_seen: k > 0,
                },
                &mut out,
                &mut tele,
            );
            assert_eq!(out.mode, command_mode::JOINT_TORQUE);
            pd.step_joint(t, dt, &out.commands[0]);
            let to_slave = SitePacket {
                site_time: t,
                ..out.packet
            };
            let st = [state(td.as_ref())];
            let mut out = LawOutput::default();
            slave.step(
                &LawInput {
                    t,
                    dt,
                    dof: 3,
                    devices: &st,
                    peer: &to_slave,
                    peer_seen: true,
                },
                &mut out,
                &mut tele,
            );
            td.step_joint(t, dt, &out.commands[0]);
            to_master = out.packet;
            if t > 8.0 {
                let x = Vector2::new(sm[0].x[0], sm[0].x[1]);
                let d = (x - circle().frame(t).x).norm();
                dev_max = dev_max.max(d);
                xs_over_dev
                    .push(Vector2::new(out.packet.position[0], out.packet.position[1]).norm() / d);
            }
        }
        // 49.44 N/m x 89 mm / 400 N/m = 11 mm ([aan] level 1)
        assert!((0.0095..0.0125).contains(&dev_max), "{dev_max}");
        let g = xs_over_dev.iter().sum::<f64>() / xs_over_dev.len() as f64;
        assert!((2.8..3.2).contains(&g), "slave gain {g}");
        assert_eq!(master.stats()["estimates_in_box"], true);
    }
}
