//! Position-position coupling: each site pulls its device's handle toward the peer's with a
//! virtual spring and damper, `f = K (x_peer - x) + B (v_peer - v)` per Cartesian axis (N),
//! saturated to `max_force` in Euclidean norm. Run at both sites, it is the textbook
//! position-exchange bilateral teleoperator.
//!
//! It has no passivity layer: under delay its energy balance is not guaranteed (the
//! stabilisers of the patient site are for that). The daemon's watchdog and the device's own
//! limits still bound it; use it for set-up checks, short-delay links and as the example
//! of a [`SiteLaw`].

use serde::{Deserialize, Serialize};
use telerehab_core::Fault;

use super::{LawInput, LawOutput, SiteLaw, all_finite, check_key, saturate};
use crate::wire::{ControllerTelemetry, command_mode, packet_channel};

/// `law = { kind = "pd_coupling", ... }`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PdCouplingConfig {
    /// Coupling stiffness K (N/m), in [0, 5000].
    pub stiffness: f64,
    /// Coupling damping B (N s/m), in [0, 200].
    #[serde(default)]
    pub damping: f64,
    /// Force limit (N, Euclidean norm), in (0, 100].
    #[serde(default = "default_max_force")]
    pub max_force: f64,
}

fn default_max_force() -> f64 {
    30.0
}

impl PdCouplingConfig {
    /// Checks the parameters; errors name `key.<parameter>`.
    pub fn validate(&self, key: &str, _dt: f64, _dof: usize, devices: usize) -> Result<(), String> {
        check_key(key, "stiffness", self.stiffness, 0.0, 5000.0)?;
        check_key(key, "damping", self.damping, 0.0, 200.0)?;
        check_key(key, "max_force", self.max_force, 1e-9, 100.0)?;
        if devices != 1 {
            return Err(format!(
                "key `{key}`: pd_coupling drives exactly one device, the site has {devices}"
            ));
        }
        Ok(())
    }
}

/// The coupling of one site.
pub struct PdCoupling {
    cfg: PdCouplingConfig,
    dof: usize,
    saturations: u64,
    faults: u64,
}

impl PdCoupling {
    /// A coupling on `dof` Cartesian axes.
    pub fn new(cfg: &PdCouplingConfig, dof: usize) -> Self {
        Self {
            cfg: *cfg,
            dof,
            saturations: 0,
            faults: 0,
        }
    }
}

impl SiteLaw for PdCoupling {
    fn name(&self) -> &'static str {
        "pd_coupling"
    }

    fn mode(&self) -> u32 {
        command_mode::CARTESIAN_FORCE
    }

    fn step(&mut self, input: &LawInput<'_>, out: &mut LawOutput, tele: &mut ControllerTelemetry) {
        let n = self.dof;
        let Some(dev) = input.devices.first() else {
            return;
        };
        let peer = input.peer;
        out.mode = command_mode::CARTESIAN_FORCE;
        out.packet.channel = packet_channel::STATE;
        out.packet.position = dev.x;
        out.packet.velocity = dev.xdot;
        tele.velocity = dev.xdot;
        let own_ok = all_finite(&dev.x, n) && all_finite(&dev.xdot, n);
        let peer_ok = all_finite(&peer.position, n) && all_finite(&peer.velocity, n);
        if !own_ok || !peer_ok {
            // Safe output: zero force, and say why.
            self.faults += 1;
            tele.fault = u32::from(Fault::NON_FINITE_INPUT.bits());
            return;
        }
        if !input.peer_seen || peer.channel != packet_channel::STATE {
            // Nothing to couple to yet.
            return;
        }
        let mut f = [0.0; crate::wire::MAX_DOF];
        for (i, fi) in f.iter_mut().enumerate().take(n) {
            *fi = self.cfg.stiffness * (peer.position[i] - dev.x[i])
                + self.cfg.damping * (peer.velocity[i] - dev.xdot[i]);
        }
        tele.force_in = f;
        if saturate(&mut f, n, self.cfg.max_force) {
            self.saturations += 1;
            tele.fault = u32::from(Fault::SATURATED.bits());
        }
        out.commands[0] = f;
        out.packet.force = f;
    }

    fn reset(&mut self) {}

    fn stats(&self) -> serde_json::Value {
        serde_json::json!({
            "kind": "pd_coupling",
            "saturated_steps": self.saturations,
            "non_finite_steps": self.faults,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wire::{DeviceState, SitePacket};

    fn law() -> PdCoupling {
        let cfg = PdCouplingConfig {
            stiffness: 100.0,
            damping: 2.0,
            max_force: 5.0,
        };
        cfg.validate("law", 1e-3, 2, 1).unwrap();
        PdCoupling::new(&cfg, 2)
    }

    fn run(
        law: &mut PdCoupling,
        dev: &DeviceState,
        peer: &SitePacket,
    ) -> (LawOutput, ControllerTelemetry) {
        let (mut out, mut tele) = (LawOutput::default(), ControllerTelemetry::default());
        let devices = [*dev];
        let input = LawInput {
            t: 0.0,
            dt: 1e-3,
            dof: 2,
            devices: &devices,
            peer,
            peer_seen: true,
        };
        law.step(&input, &mut out, &mut tele);
        (out, tele)
    }

    #[test]
    fn the_spring_pulls_toward_the_peer_and_saturates() {
        let mut l = law();
        let mut dev = DeviceState::default();
        dev.x[0] = 0.01;
        let mut peer = SitePacket {
            channel: packet_channel::STATE,
            ..Default::default()
        };
        peer.position[0] = 0.02;
        peer.position[1] = -0.01;
        let (out, _) = run(&mut l, &dev, &peer);
        // K (x_peer - x): toward the peer on both axes (a sign error pushes away).
        assert!((out.commands[0][0] - 1.0).abs() < 1e-12);
        assert!((out.commands[0][1] + 1.0).abs() < 1e-12);
        assert_eq!(out.packet.position, dev.x);
        peer.position[0] = 1.0;
        let (out, tele) = run(&mut l, &dev, &peer);
        let norm = out.commands[0][..2]
            .iter()
            .map(|x| x * x)
            .sum::<f64>()
            .sqrt();
        assert!((norm - 5.0).abs() < 1e-9, "{norm}");
        assert_eq!(tele.fault, u32::from(Fault::SATURATED.bits()));
    }

    #[test]
    fn non_finite_input_gives_zero_force_and_a_fault() {
        let mut l = law();
        let mut dev = DeviceState::default();
        dev.xdot[1] = f64::NAN;
        let mut peer = SitePacket {
            channel: packet_channel::STATE,
            ..Default::default()
        };
        peer.position[0] = 0.5;
        let (out, tele) = run(&mut l, &dev, &peer);
        assert_eq!(out.commands[0], [0.0; crate::wire::MAX_DOF]);
        assert_eq!(tele.fault, u32::from(Fault::NON_FINITE_INPUT.bits()));
    }

    #[test]
    fn bad_parameters_name_their_key() {
        let c = PdCouplingConfig {
            stiffness: -1.0,
            damping: 0.0,
            max_force: 5.0,
        };
        let e = c.validate("patient.law", 1e-3, 1, 1).unwrap_err();
        assert!(e.contains("patient.law.stiffness"), "{e}");
        let c = PdCouplingConfig {
            stiffness: 1.0,
            ..c
        };
        assert!(
            c.validate("law", 1e-3, 1, 2)
                .unwrap_err()
                .contains("exactly one device")
        );
    }
}
