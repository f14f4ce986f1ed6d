//! The three-site mirror-therapy session of \[mirror\] as two daemon site laws: the
//! therapist's (`mirror_therapist`, one device) and the patient's (`mirror_patient`, the
//! functional limb's device first, the impaired limb's second).
//!
//! Each device renders its site's surface of `telerehab_core::therapy::trilateral` by
//! impedance control: the command is the surface force without the rendered inertia (the
//! couplings (4), (7) and the GVF (2) with the local terms of (3), (6 corrected), (8)), so
//! the robot's own mass stands in for the surface's `M_r` and the packets carry no
//! acceleration (the couplings' `M a_remote` terms are zero). Positions are relative to each
//! device's handle position at the law's first step (its workspace origin).
//!
//! Live stiffness: the therapist's law sends `command` = the requested GVF stiffness (N/m)
//! and `command_seq` = 1, 2, ... from its schedule `stiffness_commands` (`at` in s of site
//! time); the patient's law applies each new command (a new `command_seq`) as the
//! fixture's request, which the fixture projects onto `[kappa_min, kappa_max]`; a command
//! outside counts in `commands_clamped`. Telemetry of the patient's law: `therapist_gain` =
//! the applied stiffness (N/m), `credit` = commands clamped so far, `alpha` = 1 while the
//! held command is clamped (else 0), `force_in` = `F_GVF` (N), `velocity` = the PIL's.
//!
//! A session file (`crates/io/sessions/mirror.toml`):
//!
//! ```toml
//! [therapist.law]
//! kind = "mirror_therapist"
//! [[therapist.law.stiffness_commands]]
//! at = 5.0        # s of the therapist's site time
//! kappa = 360.0   # N/m, projected by the patient's fixture onto [kappa_min, kappa_max]
//! [patient.law]
//! kind = "mirror_patient"
//! kappa = 375.0   # N/m until the first command
//! ```

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};
use telerehab_core::Fault;
use telerehab_core::therapy::{
    FunctionalSite, FunctionalSiteConfig, GvfConfig, ImpairedSite, ImpairedSiteConfig, Impedance,
    MirrorMap, SitePacket as CorePacket, TherapistSite, TherapistSiteConfig,
};

use super::{LawInput, LawOutput, SiteLaw, all_finite, saturate};
use crate::wire::{
    ControllerTelemetry, DeviceState, MAX_DOF, SitePacket, command_mode, packet_channel,
};

type V2 = Vector2<f64>;

/// One stiffness command of the therapist's schedule.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StiffnessCommand {
    /// Site time from which it is sent (s), >= 0; the schedule must be increasing.
    pub at: f64,
    /// Requested GVF stiffness (N/m), finite (any value: the patient's fixture projects it).
    pub kappa: f64,
}

/// `law = { kind = "mirror_therapist", ... }`: the therapist's robot, \[mirror\] eqs. (7)-(8).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MirrorTherapistConfig {
    /// `Z_th,T` as `[M, B, K]` (kg, N s/m, N/m); `M` is not rendered (the robot's own).
    #[serde(default = "default_therapist_local")]
    pub local: [f64; 3],
    /// `Z_phi,T` as `[M, B, K]`.
    #[serde(default = "default_feedback")]
    pub feedback: [f64; 3],
    /// Force limit (N, Euclidean norm), in (0, 100].
    #[serde(default = "default_max_force")]
    pub max_force: f64,
    /// The live stiffness commands, in increasing `at`.
    #[serde(default)]
    pub stiffness_commands: Vec<StiffnessCommand>,
}

/// `law = { kind = "mirror_patient", ... }`: the functional limb's robot (device 0, eqs. (4),
/// (6 corrected)) and the impaired limb's (device 1, eqs. (1)-(3)).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MirrorPatientConfig {
    /// `Z_th,PFL` as `[M, B, K]`.
    #[serde(default = "default_pfl_local")]
    pub pfl_local: [f64; 3],
    /// `Z_des,PFL` as `[M, B, K]`.
    #[serde(default = "default_pfl_coupling")]
    pub pfl_coupling: [f64; 3],
    /// `Z_th,PIL` as `[M, B, K]`.
    #[serde(default = "default_pil_local")]
    pub pil_local: [f64; 3],
    /// The mirror, each entry +-1 (x lateral, y anterior).
    #[serde(default = "default_beta")]
    pub beta: [f64; 2],
    /// Dead-zone radius (m), >= 0.
    #[serde(default = "default_radius")]
    pub radius: f64,
    /// Stiffness bounds (N/m), `0 < kappa_min <= kappa_max`.
    #[serde(default = "default_kappa_min")]
    pub kappa_min: f64,
    /// Upper bound (N/m).
    #[serde(default = "default_kappa_max")]
    pub kappa_max: f64,
    /// Requested stiffness until the first command (N/m; projected like a command).
    #[serde(default = "default_kappa")]
    pub kappa: f64,
    /// Force limit per device (N, Euclidean norm), in (0, 100].
    #[serde(default = "default_max_force")]
    pub max_force: f64,
}

fn default_therapist_local() -> [f64; 3] {
    [0.5, 20.0, 20.0]
}
fn default_feedback() -> [f64; 3] {
    [0.1, 10.0, 150.0]
}
fn default_pfl_local() -> [f64; 3] {
    [0.5, 20.0, 10.0]
}
fn default_pfl_coupling() -> [f64; 3] {
    [0.1, 20.0, 250.0]
}
fn default_pil_local() -> [f64; 3] {
    [0.5, 45.0, 5.0]
}
fn default_beta() -> [f64; 2] {
    [-1.0, 1.0]
}
fn default_radius() -> f64 {
    0.005
}
fn default_kappa_min() -> f64 {
    350.0
}
fn default_kappa_max() -> f64 {
    400.0
}
fn default_kappa() -> f64 {
    375.0
}
fn default_max_force() -> f64 {
    40.0
}

fn impedance(key: &str, name: &str, z: [f64; 3]) -> Result<Impedance, String> {
    Impedance::mbk(z[0], z[1], z[2]).map_err(|e| format!("key `{key}.{name}`: {e}"))
}

use super::check_key as check;

fn sites(key: &str, dof: usize, devices: usize, want: usize, kind: &str) -> Result<(), String> {
    if dof != 2 {
        return Err(format!(
            "key `{key}`: {kind} runs on 2 Cartesian axes (x lateral, y anterior), the site has {dof}"
        ));
    }
    if devices != want {
        return Err(format!(
            "key `{key}`: {kind} drives {want} device(s), the site has {devices}"
        ));
    }
    Ok(())
}

impl MirrorTherapistConfig {
    /// Checks the parameters; errors name `key.<parameter>`.
    pub fn validate(&self, key: &str, _dt: f64, dof: usize, devices: usize) -> Result<(), String> {
        impedance(key, "local", self.local)?;
        impedance(key, "feedback", self.feedback)?;
        check(key, "max_force", self.max_force, 1e-9, 100.0)?;
        let mut last = f64::NEG_INFINITY;
        for (i, c) in self.stiffness_commands.iter().enumerate() {
            let k = format!("{key}.stiffness_commands[{i}]");
            check(&k, "at", c.at, 0.0, 86_400.0)?;
            if !c.kappa.is_finite() {
                return Err(format!("key `{k}.kappa`: must be finite, got {}", c.kappa));
            }
            if c.at <= last {
                return Err(format!(
                    "key `{k}.at`: the schedule must be increasing ({} after {last})",
                    c.at
                ));
            }
            last = c.at;
        }
        sites(key, dof, devices, 1, "mirror_therapist")
    }
}

impl MirrorPatientConfig {
    /// Checks the parameters; errors name `key.<parameter>`.
    pub fn validate(&self, key: &str, _dt: f64, dof: usize, devices: usize) -> Result<(), String> {
        impedance(key, "pfl_local", self.pfl_local)?;
        impedance(key, "pfl_coupling", self.pfl_coupling)?;
        impedance(key, "pil_local", self.pil_local)?;
        MirrorMap::<2>::new(self.beta).map_err(|e| format!("key `{key}.beta`: {e}"))?;
        GvfConfig::new(self.radius, self.kappa_min, self.kappa_max)
            .map_err(|e| format!("key `{key}` (radius, kappa_min, kappa_max): {e}"))?;
        if !self.kappa.is_finite() {
            return Err(format!(
                "key `{key}.kappa`: must be finite, got {}",
                self.kappa
            ));
        }
        check(key, "max_force", self.max_force, 1e-9, 100.0)?;
        sites(key, dof, devices, 2, "mirror_patient")
    }
}

/// Position relative to the origin, velocity, both finite.
fn own_state(d: &DeviceState, origin: &mut Option<V2>) -> Option<(V2, V2)> {
    let (x, v) = (V2::new(d.x[0], d.x[1]), V2::new(d.xdot[0], d.xdot[1]));
    if !(x.iter().chain(v.iter()).all(|c| c.is_finite())) {
        return None;
    }
    let o = *origin.get_or_insert(x);
    Some((x - o, v))
}

/// The peer's `(x, v)` as a core packet (the acceleration is not sent: zero), or the
/// initial rest at the origin before the first packet.
fn peer_state(input: &LawInput<'_>) -> Option<CorePacket<2>> {
    let p = input.peer;
    if !input.peer_seen || p.channel != packet_channel::STATE {
        return Some(CorePacket::at_rest(V2::zeros()));
    }
    if !all_finite(&p.position, 2) || !all_finite(&p.velocity, 2) {
        return None;
    }
    Some(CorePacket {
        x: V2::new(p.position[0], p.position[1]),
        v: V2::new(p.velocity[0], p.velocity[1]),
        a: V2::zeros(),
    })
}

fn slots(v: &V2) -> [f64; MAX_DOF] {
    let mut o = [0.0; MAX_DOF];
    o[0] = v[0];
    o[1] = v[1];
    o
}

fn state_packet(packet: &mut SitePacket, x: &V2, v: &V2, f: &V2) {
    packet.channel = packet_channel::STATE;
    packet.position = slots(x);
    packet.velocity = slots(v);
    packet.force = slots(f);
}

/// The therapist's site law.
pub struct MirrorTherapist {
    site: TherapistSite<2>,
    max_force: f64,
    /// The schedule (allocated once, at construction).
    commands: Vec<StiffnessCommand>,
    origin: Option<V2>,
    sent: usize,
    saturations: u64,
    faults: u64,
}

impl MirrorTherapist {
    /// The law of a validated configuration.
    pub fn new(c: &MirrorTherapistConfig) -> Result<Self, String> {
        let cfg = TherapistSiteConfig {
            local: impedance("law", "local", c.local)?,
            feedback: impedance("law", "feedback", c.feedback)?,
        };
        Ok(Self {
            site: TherapistSite::new(cfg, V2::zeros(), CorePacket::at_rest(V2::zeros())),
            max_force: c.max_force,
            commands: c.stiffness_commands.clone(),
            origin: None,
            sent: 0,
            saturations: 0,
            faults: 0,
        })
    }
}

impl SiteLaw for MirrorTherapist {
    fn name(&self) -> &'static str {
        "mirror_therapist"
    }

    fn mode(&self) -> u32 {
        command_mode::CARTESIAN_FORCE
    }

    fn step(&mut self, input: &LawInput<'_>, out: &mut LawOutput, tele: &mut ControllerTelemetry) {
        out.mode = command_mode::CARTESIAN_FORCE;
        // The schedule: the newest command due at this site time (seq = its index + 1).
        while self.sent < self.commands.len() && self.commands[self.sent].at <= input.t {
            self.sent += 1;
        }
        if self.sent > 0 {
            out.packet.command = self.commands[self.sent - 1].kappa;
            out.packet.command_seq = self.sent as u64;
        }
        let Some(dev) = input.devices.first() else {
            return;
        };
        let (Some((x, v)), Some(pil)) = (own_state(dev, &mut self.origin), peer_state(input))
        else {
            self.faults += 1;
            tele.fault = u32::from(Fault::NON_FINITE_INPUT.bits());
            out.packet.channel = packet_channel::STATE;
            return;
        };
        // [mirror] eqs. (7)-(8) on the delayed PIL state; the robot renders the surface force.
        let s = self.site.surface(&x, &v, &pil);
        let mut f = slots(&s.force);
        if saturate(&mut f, 2, self.max_force) {
            self.saturations += 1;
            tele.fault = u32::from(Fault::SATURATED.bits());
        }
        out.commands[0] = f;
        state_packet(
            &mut out.packet,
            &x,
            &v,
            &V2::new(dev.wrench[0], dev.wrench[1]),
        );
        tele.velocity = slots(&v);
        tele.force_in = slots(&s.coupling);
    }

    fn reset(&mut self) {}

    fn stats(&self) -> serde_json::Value {
        serde_json::json!({
            "kind": "mirror_therapist",
            "stiffness_commands_sent": self.sent,
            "last_command": if self.sent > 0 { serde_json::json!(self.commands[self.sent - 1].kappa) } else { serde_json::Value::Null },
            "saturated_steps": self.saturations,
            "non_finite_steps": self.faults,
        })
    }
}

/// The patient's site law: both limbs' robots, the mirror and the GVF.
pub struct MirrorPatient {
    functional: FunctionalSite<2>,
    impaired: ImpairedSite<2>,
    max_force: f64,
    origins: [Option<V2>; 2],
    request: f64,
    last_seq: u64,
    received: u64,
    clamped: u64,
    last_clamped: bool,
    saturations: u64,
    faults: u64,
}

impl MirrorPatient {
    /// The law of a validated configuration.
    pub fn new(c: &MirrorPatientConfig) -> Result<Self, String> {
        let beta = MirrorMap::new(c.beta).map_err(|e| format!("key `law.beta`: {e}"))?;
        let gvf = GvfConfig::new(c.radius, c.kappa_min, c.kappa_max)
            .map_err(|e| format!("key `law`: {e}"))?;
        let rest = CorePacket::at_rest(V2::zeros());
        Ok(Self {
            functional: FunctionalSite::new(
                FunctionalSiteConfig {
                    local: impedance("law", "pfl_local", c.pfl_local)?,
                    coupling: impedance("law", "pfl_coupling", c.pfl_coupling)?,
                    mirror: beta,
                },
                V2::zeros(),
                rest,
            ),
            impaired: ImpairedSite::new(
                ImpairedSiteConfig {
                    local: impedance("law", "pil_local", c.pil_local)?,
                    mirror: beta,
                    gvf,
                },
                V2::zeros(),
                rest,
            ),
            max_force: c.max_force,
            origins: [None; 2],
            request: c.kappa,
            last_seq: 0,
            received: 0,
            clamped: 0,
            last_clamped: false,
            saturations: 0,
            faults: 0,
        })
    }

    /// The GVF stiffness the next step applies (N/m).
    pub fn kappa(&self) -> f64 {
        self.impaired.gvf().kappa()
    }
}

impl SiteLaw for MirrorPatient {
    fn name(&self) -> &'static str {
        "mirror_patient"
    }

    fn mode(&self) -> u32 {
        command_mode::CARTESIAN_FORCE
    }

    fn step(&mut self, input: &LawInput<'_>, out: &mut LawOutput, tele: &mut ControllerTelemetry) {
        out.mode = command_mode::CARTESIAN_FORCE;
        out.packet.channel = packet_channel::STATE;
        let (Some(pfl_dev), Some(pil_dev)) = (input.devices.first(), input.devices.get(1)) else {
            return;
        };
        let [o_f, o_p] = &mut self.origins;
        let (Some((xf, vf)), Some((xp, vp)), Some(t)) = (
            own_state(pfl_dev, o_f),
            own_state(pil_dev, o_p),
            peer_state(input),
        ) else {
            self.faults += 1;
            tele.fault = u32::from(Fault::NON_FINITE_INPUT.bits());
            return;
        };
        // A new stiffness command from the therapist (finite: the daemon refuses others).
        let p = input.peer;
        let new_command = input.peer_seen && p.command_seq != 0 && p.command_seq != self.last_seq;
        if new_command {
            self.last_seq = p.command_seq;
            self.request = p.command;
            self.received += 1;
        }
        // [mirror] eqs. (4), (6 corrected): the PFL toward the mirrored therapist command.
        let s_f = self.functional.surface(&xf, &vf, &t);
        // [mirror] eqs. (1)-(3): the PIL toward beta x_PFL through the GVF, its stiffness
        // projected onto [kappa_min, kappa_max].
        let s_p = self.impaired.surface(&xp, &vp, &xf, self.request);
        let g = self.impaired.gvf().telemetry();
        if new_command && g.clamped {
            self.clamped += 1;
        }
        self.last_clamped = g.clamped && self.last_seq != 0;
        let mut fault = Fault::NONE;
        for (k, s) in [s_f.force, s_p.force].iter().enumerate() {
            let mut f = slots(s);
            if saturate(&mut f, 2, self.max_force) {
                self.saturations += 1;
                fault |= Fault::SATURATED;
            }
            out.commands[k] = f;
        }
        // The therapist feels the impaired limb: its state goes out.
        state_packet(
            &mut out.packet,
            &xp,
            &vp,
            &V2::new(pil_dev.wrench[0], pil_dev.wrench[1]),
        );
        tele.velocity = slots(&vp);
        tele.force_in = slots(&s_p.coupling);
        tele.fault = u32::from((fault | g.fault).bits());
        tele.therapist_gain = g.kappa;
        tele.credit = self.clamped as f64;
        tele.alpha = if self.last_clamped { 1.0 } else { 0.0 };
    }

    fn reset(&mut self) {
        // The fixture restarts from kappa_min and re-projects the held request at once.
        telerehab_core::Law::reset(&mut self.impaired);
    }

    fn stats(&self) -> serde_json::Value {
        serde_json::json!({
            "kind": "mirror_patient",
            "kappa": self.kappa(),
            "kappa_requested": self.request,
            "commands_received": self.received,
            "commands_clamped": self.clamped,
            "last_command_seq": self.last_seq,
            "saturated_steps": self.saturations,
            "non_finite_steps": self.faults,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn patient() -> MirrorPatient {
        let c: MirrorPatientConfig = toml::from_str("").unwrap();
        c.validate("patient.law", 1e-3, 2, 2).unwrap();
        MirrorPatient::new(&c).unwrap()
    }

    fn step_patient(
        law: &mut MirrorPatient,
        devices: &[DeviceState; 2],
        peer: &SitePacket,
    ) -> (LawOutput, ControllerTelemetry) {
        let (mut out, mut tele) = (LawOutput::default(), ControllerTelemetry::default());
        let input = LawInput {
            t: 0.0,
            dt: 1e-3,
            dof: 2,
            devices,
            peer,
            peer_seen: true,
        };
        law.step(&input, &mut out, &mut tele);
        (out, tele)
    }

    fn therapist_at(x: f64, y: f64) -> SitePacket {
        let mut p = SitePacket {
            channel: packet_channel::STATE,
            ..Default::default()
        };
        p.position[0] = x;
        p.position[1] = y;
        p
    }

    #[test]
    fn the_functional_limb_is_pulled_to_the_mirrored_therapist_and_the_impaired_to_its_mirror() {
        let mut law = patient();
        let mut devs = [DeviceState::default(); 2];
        // First step fixes the origins (both handles at their start).
        step_patient(&mut law, &devs, &therapist_at(0.0, 0.0));
        // Therapist 3 cm along +x, 1 cm along +y: the PFL is pulled to (-3, +1) cm.
        let (out, _) = step_patient(&mut law, &devs, &therapist_at(0.03, 0.01));
        assert!(
            out.commands[0][0] < 0.0 && out.commands[0][1] > 0.0,
            "{:?}",
            out.commands[0]
        );
        // PFL moved to (-2, +1) cm: the PIL's target is beta x_PFL = (+2, +1) cm.
        devs[0].x[0] = -0.02;
        devs[0].x[1] = 0.01;
        let (out, tele) = step_patient(&mut law, &devs, &therapist_at(0.03, 0.01));
        assert!(
            out.commands[1][0] > 0.0 && out.commands[1][1] > 0.0,
            "{:?}",
            out.commands[1]
        );
        assert_eq!(tele.therapist_gain, 375.0);
        // F_GVF = kappa e exactly (outside the dead zone).
        assert!((tele.force_in[0] - 375.0 * 0.02).abs() < 1e-12);
        assert_eq!(out.packet.channel, packet_channel::STATE);
    }

    #[test]
    fn stiffness_commands_are_projected_and_the_clamped_ones_counted_once() {
        let mut law = patient();
        let devs = [DeviceState::default(); 2];
        let mut peer = therapist_at(0.0, 0.0);
        peer.command = 360.0;
        peer.command_seq = 1;
        let (_, t) = step_patient(&mut law, &devs, &peer);
        assert_eq!((t.therapist_gain, t.credit), (360.0, 0.0));
        peer.command = 1000.0;
        peer.command_seq = 2;
        for _ in 0..5 {
            let (_, t) = step_patient(&mut law, &devs, &peer);
            assert_eq!((t.therapist_gain, t.credit, t.alpha), (400.0, 1.0, 1.0));
        }
        peer.command = -5.0;
        peer.command_seq = 3;
        let (_, t) = step_patient(&mut law, &devs, &peer);
        assert_eq!((t.therapist_gain, t.credit), (350.0, 2.0));
        let s = law.stats();
        assert_eq!(s["commands_received"], 3);
        assert_eq!(s["commands_clamped"], 2);
        // After a watchdog trip the held request is applied again at once.
        law.reset();
        let (_, t) = step_patient(&mut law, &devs, &peer);
        assert_eq!(t.therapist_gain, 350.0);
    }

    #[test]
    fn the_therapist_sends_its_schedule_and_is_pulled_toward_the_pil() {
        let c: MirrorTherapistConfig = toml::from_str(
            "[[stiffness_commands]]\nat = 1.0\nkappa = 360.0\n[[stiffness_commands]]\nat = 2.0\nkappa = 900.0\n",
        )
        .unwrap();
        c.validate("therapist.law", 1e-3, 2, 1).unwrap();
        let mut law = MirrorTherapist::new(&c).unwrap();
        let mut dev = [DeviceState::default()];
        let run = |law: &mut MirrorTherapist, dev: &[DeviceState; 1], t: f64, pil: &SitePacket| {
            let (mut out, mut tele) = (LawOutput::default(), ControllerTelemetry::default());
            let input = LawInput {
                t,
                dt: 1e-3,
                dof: 2,
                devices: dev,
                peer: pil,
                peer_seen: true,
            };
            law.step(&input, &mut out, &mut tele);
            (out, tele)
        };
        let (out, _) = run(&mut law, &dev, 0.5, &therapist_at(0.0, 0.0));
        assert_eq!(out.packet.command_seq, 0);
        // Therapist 4 cm along +x, the PIL at 2 cm: the feedback pulls back toward the PIL.
        dev[0].x[0] = 0.04;
        let (out, tele) = run(&mut law, &dev, 1.5, &therapist_at(0.02, 0.0));
        assert!(tele.force_in[0] < 0.0 && out.commands[0][0] < 0.0);
        assert_eq!((out.packet.command, out.packet.command_seq), (360.0, 1));
        assert_eq!(out.packet.position[0], 0.04);
        let (out, _) = run(&mut law, &dev, 2.5, &therapist_at(0.02, 0.0));
        assert_eq!((out.packet.command, out.packet.command_seq), (900.0, 2));
    }

    #[test]
    fn non_finite_input_gives_zero_commands_and_a_fault() {
        let mut law = patient();
        let mut devs = [DeviceState::default(); 2];
        devs[1].xdot[0] = f64::NAN;
        let (out, tele) = step_patient(&mut law, &devs, &therapist_at(0.03, 0.0));
        assert_eq!(out.commands[0], [0.0; MAX_DOF]);
        assert_eq!(out.commands[1], [0.0; MAX_DOF]);
        assert_eq!(tele.fault, u32::from(Fault::NON_FINITE_INPUT.bits()));
    }

    #[test]
    fn bad_parameters_name_their_key() {
        let c: MirrorPatientConfig = toml::from_str("beta = [-1.0, 0.5]").unwrap();
        assert!(
            c.validate("patient.law", 1e-3, 2, 2)
                .unwrap_err()
                .contains("patient.law.beta")
        );
        let c: MirrorPatientConfig = toml::from_str("kappa_min = 500.0").unwrap();
        assert!(
            c.validate("patient.law", 1e-3, 2, 2)
                .unwrap_err()
                .contains("kappa_max")
        );
        let c: MirrorPatientConfig = toml::from_str("").unwrap();
        assert!(
            c.validate("patient.law", 1e-3, 2, 1)
                .unwrap_err()
                .contains("2 device")
        );
        let c: MirrorTherapistConfig = toml::from_str(
            "[[stiffness_commands]]\nat = 2.0\nkappa = 360.0\n[[stiffness_commands]]\nat = 1.0\nkappa = 1.0\n",
        )
        .unwrap();
        let e = c.validate("therapist.law", 1e-3, 2, 1).unwrap_err();
        assert!(e.contains("therapist.law.stiffness_commands[1].at"), "{e}");
        assert!(toml::from_str::<MirrorPatientConfig>("kapa = 1.0").is_err());
    }
}
