//! `lar_replay` (patient site): the \[lar\] standalone phase. The patient's robot alone
//! replays a learnt impedance `M_d p'' + B_d p' + K_d p = f_p` (eq. 37, `p` the plate's travel
//! from home, `f_p` the patient's measured force) with the core's impedance controller
//! ([`ReplayImpedance`]: eqs. (38)-(43) with (43) corrected, `-J^T f_p`) and the nonlinear
//! disturbance observer in the discrete form of the \[lar\] spec sec. 6.4 (exact for a rigid
//! body under zero-order-held torque), which cancels the robot's stiction.
//!
//! The target comes from an identification result file (`impedance_file`, the JSON that
//! `telerehab ident impedance LOG --json` writes; its top-level `m`, `b`, `k` are the arm's
//! M, B, K) or from the keys `mass`, `damping`, `stiffness`. With a file, `impedance` says
//! what is replayed: `"displayed"` (default) the impedance the patient felt through the DFR
//! teleoperator of the shipped `lar-dfr` session (\[lar\] Table I, eq. 45 in the consistent
//! reading, fitted by (49): what the `lar-replay` reproduction replays), or `"identified"` the
//! arm's M, B, K as they are. The session loader ([`LarReplayConfig::resolve`]) reads the file
//! relative to the session file and writes the numbers into the daemon's configuration, so
//! the daemon never reads a file in its loop.
//!
//! The robot model is the 1-DOF rotary plate (`p = l sin theta`, model inertia `M^_s`,
//! \[lar\]'s 0.15 kg m^2). Commands are joint torques, saturated to `max_torque`.
//!
//! Safe state: the daemon's watchdog (device or peer silent) ramps the torque to zero within
//! `watchdog.ramp` and holds zero torque with the watchdog's `safe_damping` (per joint,
//! N m s/rad); the law is reset (observer state cleared) before the ramp back up. Non-finite
//! input (angle or force) gives the core's fallback `tau = -D theta'` (`fallback_damping`) with
//! the `NON_FINITE_INPUT` fault, never a torque from the bad sample. A device state the law has
//! already stepped on (same `device_time`: the device is late or stalled) holds the last
//! torque: stepping the observer on a frozen state would wind it up to `max_torque` before
//! the device watchdog trips. A state that skips device samples (the daemon missed one) is
//! bridged: the law steps over the missed samples on the interpolated angle and force, since
//! a skipped sample would look like a velocity step and kick the torque to the limit; a gap
//! of more than 10 samples restarts the law. The packet to the peer
//! carries the plate's state (`STATE`: angle, velocity, measured force); the law ignores the
//! peer's packets, whose arrival only keeps the watchdog satisfied (see the session file).

use std::path::{Path, PathBuf};

use nalgebra::{Matrix1, SVector, Vector1};
use serde::{Deserialize, Serialize};
use telerehab_core::control::hybrid::{Convention, DfrLinear, Mbk};
use telerehab_core::control::ndob::NdobConfig;
use telerehab_core::control::replay_impedance::{ReplayConfig, ReplayImpedance, ReplayInput};
use telerehab_core::robot::{Handle1, Handle1Params};
use telerehab_core::{Fault, Law};

use super::{LawInput, LawOutput, SiteLaw, check_key, saturate};
use crate::wire::{ControllerTelemetry, MAX_DOF, command_mode, packet_channel};

/// `impedance = "displayed"`: replay what the patient felt through the teleoperator.
pub const DISPLAYED: &str = "displayed";
/// `impedance = "identified"`: replay the identified arm's M, B, K as they are.
pub const IDENTIFIED: &str = "identified";

/// `law = { kind = "lar_replay", ... }`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LarReplayConfig {
    /// An identification result (`telerehab ident impedance LOG --json`), relative to the
    /// session file; exclusive with `mass`, `damping`, `stiffness`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub impedance_file: Option<PathBuf>,
    /// With `impedance_file`: `"displayed"` (default) or `"identified"` (module docs).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub impedance: Option<String>,
    /// Target inertia `M_d` (kg), in [0.01, 100].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mass: Option<f64>,
    /// Target damping `B_d` (N s/m), in [0, 1e4].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub damping: Option<f64>,
    /// Target stiffness `K_d` (N/m), in [0, 1e5].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stiffness: Option<f64>,
    /// Written by the session loader: the file the target came from (informational).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub source: Option<String>,
    /// Lever `l` (m): plate travel `l sin theta`, in [0.01, 2]. Default 0.2667 (\[lar\]).
    #[serde(default = "default_lever")]
    pub lever: f64,
    /// Model inertia `M^_s` (kg m^2), in [1e-4, 100]. Default 0.15 (\[lar\] sec. V.A).
    #[serde(default = "default_model_inertia")]
    pub model_inertia: f64,
    /// Observer convergence rate `beta` (1/s), in [1, 5000]; `observer = false` turns the
    /// observer off. Default 1050 (\[lar\] sec. V.A).
    #[serde(default = "default_beta")]
    pub beta: f64,
    /// Observer bound `zeta` on `|dM^/dt|`, in [0, 1e3]. Default 0.
    #[serde(default)]
    pub zeta: f64,
    /// Run the disturbance observer. Default true.
    #[serde(default = "default_true")]
    pub observer: bool,
    /// The law's fallback damping `D` (N m s/rad) on non-finite input, in [0, 100].
    #[serde(default = "default_fallback")]
    pub fallback_damping: f64,
    /// Torque limit (N m), in (0, 200].
    pub max_torque: f64,
}

fn default_lever() -> f64 {
    0.2667
}
fn default_model_inertia() -> f64 {
    0.15
}
fn default_beta() -> f64 {
    1050.0
}
fn default_true() -> bool {
    true
}
fn default_fallback() -> f64 {
    1.0
}

/// The target `(M_d, B_d, K_d)` (kg, N s/m, N/m) the law replays for the arm `(m, b, k)` of
/// an identification result: `displayed` the DFR teleoperator's displayed impedance (\[lar\]
/// Table I, eq. 45 consistent, fit (49)), else the arm's values.
pub fn target_of(arm: (f64, f64, f64), displayed: bool) -> Result<(f64, f64, f64), String> {
    if !displayed {
        return Ok(arm);
    }
    let th = Mbk::diagonal(
        SVector::<f64, 1>::new(arm.0),
        SVector::<f64, 1>::new(arm.1),
        SVector::<f64, 1>::new(arm.2),
    );
    let z = DfrLinear::lar_table1()
        .fit_low_frequency(&th, Convention::Consistent, 1.0)
        .map_err(|e| {
            format!(
                "the displayed impedance of M {}, B {}, K {}: {e:?}",
                arm.0, arm.1, arm.2
            )
        })?;
    Ok((z.m[(0, 0)], z.b[(0, 0)], z.k[(0, 0)]))
}

impl LarReplayConfig {
    /// Reads `impedance_file` (relative to `base`, the session file's directory) and writes
    /// its target into `mass`, `damping`, `stiffness` (clearing `impedance_file` and
    /// `impedance`, recording the file in `source`). Errors name `key.impedance_file` and the
    /// file. Without a file, nothing to do.
    pub fn resolve(&mut self, key: &str, base: &Path) -> Result<(), String> {
        let Some(file) = self.impedance_file.clone() else {
            return Ok(());
        };
        let k = format!("key `{key}.impedance_file`");
        if self.mass.is_some() || self.damping.is_some() || self.stiffness.is_some() {
            return Err(format!(
                "{k}: give either the file or `mass`, `damping`, `stiffness`, not both"
            ));
        }
        let displayed = match self.impedance.as_deref() {
            None | Some(DISPLAYED) => true,
            Some(IDENTIFIED) => false,
            Some(o) => {
                return Err(format!(
                    "key `{key}.impedance`: `{o}` is not `{DISPLAYED}` or `{IDENTIFIED}`"
                ));
            }
        };
        let path = if file.is_absolute() {
            file
        } else {
            base.join(file)
        };
        let shown = path.display();
        let text = std::fs::read_to_string(&path)
            .map_err(|e| format!("{k}: cannot read `{shown}`: {e}"))?;
        let v: serde_json::Value = serde_json::from_str(&text).map_err(|e| {
            format!(
                "{k}: `{shown}` is not JSON ({e}); give the output of `telerehab ident impedance \
                 LOG --json`"
            )
        })?;
        let get = |name: &str, what: &str, lo: f64, hi: f64| -> Result<f64, String> {
            let x = v
                .get(name)
                .and_then(serde_json::Value::as_f64)
                .ok_or_else(|| {
                    format!(
                        "{k}: `{shown}` has no number `{name}` ({what}); give the output of \
                     `telerehab ident impedance LOG --json`"
                    )
                })?;
            if !(x.is_finite() && (lo..=hi).contains(&x)) {
                return Err(format!(
                    "{k}: `{shown}`: `{name}` = {x} ({what}) is outside [{lo}, {hi}]"
                ));
            }
            Ok(x)
        };
        let arm = (
            get("m", "the identified mass, kg", 1e-3, 100.0)?,
            get("b", "the identified damping, N s/m", 0.0, 1e4)?,
            get("k", "the identified stiffness, N/m", 0.0, 1e5)?,
        );
        let (m, b, s) = target_of(arm, displayed).map_err(|e| format!("{k}: `{shown}`: {e}"))?;
        self.mass = Some(m);
        self.damping = Some(b);
        self.stiffness = Some(s);
        self.source = Some(format!(
            "{shown} ({}: arm M {} kg, B {} N s/m, K {} N/m)",
            if displayed { DISPLAYED } else { IDENTIFIED },
            arm.0,
            arm.1,
            arm.2
        ));
        self.impedance_file = None;
        self.impedance = None;
        Ok(())
    }

    /// Checks the parameters for a loop of period `dt` on `dof` slots driving `devices`
    /// devices; errors name `key.<parameter>`.
    pub fn validate(&self, key: &str, dt: f64, dof: usize, devices: usize) -> Result<(), String> {
        self.core(key, dt).map(|_| ())?;
        if dof != 1 {
            return Err(format!(
                "key `{key}`: the replay drives a 1-DOF robot, the site has dof {dof}"
            ));
        }
        if devices != 1 {
            return Err(format!(
                "key `{key}`: the replay drives exactly one device, the site has {devices}"
            ));
        }
        Ok(())
    }

    fn core(&self, key: &str, dt: f64) -> Result<(ReplayConfig<1>, Handle1), String> {
        if self.impedance_file.is_some() {
            return Err(format!(
                "key `{key}.impedance_file`: not read; `telerehab session` reads it relative to \
                 the session file (a daemon file takes `mass`, `damping`, `stiffness`)"
            ));
        }
        if self.impedance.is_some() {
            return Err(format!("key `{key}.impedance`: only with `impedance_file`"));
        }
        let need = |name: &'static str, v: Option<f64>| {
            v.ok_or_else(|| {
                format!(
                    "key `{key}.{name}`: missing (give `impedance_file` or all of `mass`, \
                     `damping`, `stiffness`)"
                )
            })
        };
        let m = need("mass", self.mass)?;
        let b = need("damping", self.damping)?;
        let k = need("stiffness", self.stiffness)?;
        check_key(key, "mass", m, 0.01, 100.0)?;
        check_key(key, "damping", b, 0.0, 1e4)?;
        check_key(key, "stiffness", k, 0.0, 1e5)?;
        check_key(key, "lever", self.lever, 0.01, 2.0)?;
        check_key(key, "model_inertia", self.model_inertia, 1e-4, 100.0)?;
        check_key(key, "beta", self.beta, 1.0, 5000.0)?;
        check_key(key, "zeta", self.zeta, 0.0, 1e3)?;
        check_key(key, "fallback_damping", self.fallback_damping, 0.0, 100.0)?;
        check_key(key, "max_torque", self.max_torque, 1e-9, 200.0)?;
        let dob = if self.observer {
            Some(
                NdobConfig::from_bounds(self.zeta, self.beta, self.model_inertia, dt)
                    .map_err(|e| format!("key `{key}.beta`: {e}"))?,
            )
        } else {
            None
        };
        let cfg = ReplayConfig::new(
            Matrix1::new(m),
            Matrix1::new(b),
            Matrix1::new(k),
            dt,
            self.fallback_damping,
            Vector1::zeros(),
            dob,
        )
        .map_err(|e| format!("key `{key}`: {e}"))?;
        let model = Handle1::new(Handle1Params {
            lever: self.lever,
            inertia: self.model_inertia,
            damping: 0.0,
            coulomb: 0.0,
            v_coulomb: 0.01,
            min_dexterity: 1e-3,
        })
        .map_err(|e| format!("key `{key}`: {e}"))?;
        Ok((cfg, model))
    }
}

/// The replay law.
pub struct LarReplay {
    law: ReplayImpedance<1, 3, Handle1>,
    max_torque: f64,
    saturated: u64,
    non_finite: u64,
    repeated: u64,
    skipped: u64,
    gaps: u64,
    dt: f64,
    /// The last state the law stepped on: device time (s), its torque (N m), angle (rad)
    /// and force (N).
    last: Option<Last>,
    target: (f64, f64, f64),
}

/// The last state the law stepped on.
#[derive(Debug, Clone, Copy)]
struct Last {
    t_dev: f64,
    tau: f64,
    theta: f64,
    f_p: f64,
}

/// The most device samples the law bridges by interpolation; a longer gap resets it.
const MAX_BRIDGED: f64 = 10.0;

impl LarReplay {
    /// The law (after [`LarReplayConfig::validate`]).
    pub fn new(cfg: &LarReplayConfig, key: &str, dt: f64) -> Result<Self, String> {
        let (core, model) = cfg.core(key, dt)?;
        Ok(Self {
            law: ReplayImpedance::new(core, model),
            max_torque: cfg.max_torque,
            saturated: 0,
            non_finite: 0,
            repeated: 0,
            skipped: 0,
            gaps: 0,
            dt,
            last: None,
            target: (
                cfg.mass.unwrap_or(f64::NAN),
                cfg.damping.unwrap_or(f64::NAN),
                cfg.stiffness.unwrap_or(f64::NAN),
            ),
        })
    }
}

impl SiteLaw for LarReplay {
    fn name(&self) -> &'static str {
        "lar_replay"
    }

    fn mode(&self) -> u32 {
        command_mode::JOINT_TORQUE
    }

    fn step(&mut self, input: &LawInput<'_>, out: &mut LawOutput, tele: &mut ControllerTelemetry) {
        let Some(dev) = input.devices.first() else {
            return;
        };
        out.mode = command_mode::JOINT_TORQUE;
        out.packet.channel = packet_channel::STATE;
        out.packet.position = dev.q;
        out.packet.velocity = dev.qdot;
        out.packet.force = dev.wrench;
        tele.velocity = dev.qdot;
        tele.force_in = dev.wrench;
        // A state the law has stepped on already (the device is late or stalled): hold the
        // torque. Stepping again would show the observer a body that does not move under
        // the applied torque, and it would wind up toward the torque limit while the device
        // watchdog waits for its timeout.
        if let Some(l) = self.last
            && dev.device_time == l.t_dev
        {
            self.repeated += 1;
            out.commands[0][0] = l.tau;
            return;
        }
        // A state that skips device samples (the daemon missed one): the law's velocity and
        // observer assume one sample per step, so a skipped one would look like a velocity
        // step (a torque spike to the limit). The law steps over the skipped samples on the
        // angle and force interpolated linearly, then on the new state; a gap longer than
        // MAX_BRIDGED samples restarts it.
        if let Some(l) = self.last {
            let n = ((dev.device_time - l.t_dev) / self.dt).round();
            let (th, f) = (dev.q[0], dev.wrench[0]);
            if n > MAX_BRIDGED {
                self.gaps += 1;
                self.law.reset();
            } else if n >= 2.0 && [th, f, l.theta, l.f_p].iter().all(|x| x.is_finite()) {
                for i in 1..n as usize {
                    let a = i as f64 / n;
                    self.law.step(&ReplayInput {
                        theta: Vector1::new(l.theta + a * (th - l.theta)),
                        f_p: Vector1::new(l.f_p + a * (f - l.f_p)),
                    });
                    self.skipped += 1;
                }
            }
        }
        // [lar] eqs. (38)-(43), NDOB of the spec's sec. 6.4; non-finite input: -D theta'.
        let tau = self.law.step(&ReplayInput {
            theta: Vector1::new(dev.q[0]),
            f_p: Vector1::new(dev.wrench[0]),
        });
        let mut fault = self.law.fault();
        if fault.contains(Fault::NON_FINITE_INPUT) {
            self.non_finite += 1;
        }
        let mut t = [0.0; MAX_DOF];
        t[0] = if tau[0].is_finite() { tau[0] } else { 0.0 };
        if saturate(&mut t, 1, self.max_torque) {
            self.saturated += 1;
            fault = fault.union(Fault::SATURATED);
        }
        tele.fault = u32::from(fault.bits());
        out.commands[0] = t;
        self.last = Some(Last {
            t_dev: dev.device_time,
            tau: t[0],
            theta: dev.q[0],
            f_p: dev.wrench[0],
        });
    }

    fn reset(&mut self) {
        self.law.reset();
        self.last = None;
    }

    fn stats(&self) -> serde_json::Value {
        serde_json::json!({
            "kind": self.name(),
            "mass": self.target.0,
            "damping": self.target.1,
            "stiffness": self.target.2,
            "saturated_steps": self.saturated,
            "non_finite_steps": self.non_finite,
            "repeated_states": self.repeated,
            "bridged_samples": self.skipped,
            "gap_resets": self.gaps,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wire::{DeviceState, SitePacket};

    fn cfg() -> LarReplayConfig {
        LarReplayConfig {
            impedance_file: None,
            impedance: None,
            mass: Some(4.18),
            damping: Some(108.0),
            stiffness: Some(2509.0),
            source: None,
            lever: 0.2667,
            model_inertia: 0.15,
            beta: 1050.0,
            zeta: 0.0,
            observer: true,
            fallback_damping: 1.0,
            max_torque: 20.0,
        }
    }

    fn step(law: &mut LarReplay, dev: &DeviceState) -> (LawOutput, ControllerTelemetry) {
        let (mut out, mut tele) = (LawOutput::default(), ControllerTelemetry::default());
        let devices = [*dev];
        let peer = SitePacket::default();
        let input = LawInput {
            t: 0.0,
            dt: 1e-3,
            dof: 1,
            devices: &devices,
            peer: &peer,
            peer_seen: false,
        };
        law.step(&input, &mut out, &mut tele);
        (out, tele)
    }

    #[test]
    fn at_rest_a_patient_force_is_passed_to_the_joint_against_the_target_inertia() {
        let c = cfg();
        c.validate("law", 1e-3, 1, 1).unwrap();
        let mut law = LarReplay::new(&c, "law", 1e-3).unwrap();
        let mut dev = DeviceState::default();
        dev.wrench[0] = 20.0;
        let (out, tele) = step(&mut law, &dev);
        // At rest, (42): a_p = f_p / M_d; (38)+(43): tau = M^ a_p / J - J f_p with J = l.
        let l = 0.2667;
        let expect = 0.15 * (20.0 / 4.18) / l - l * 20.0;
        assert!(
            (out.commands[0][0] - expect).abs() < 1e-9,
            "{} vs {expect}",
            out.commands[0][0]
        );
        assert_eq!(out.mode, command_mode::JOINT_TORQUE);
        assert_eq!(out.packet.channel, packet_channel::STATE);
        assert_eq!(tele.fault, 0);
    }

    #[test]
    fn a_non_finite_state_gives_the_fallback_damping_not_a_torque_and_says_so() {
        let c = cfg();
        let mut law = LarReplay::new(&c, "law", 1e-3).unwrap();
        let mut dev = DeviceState::default();
        // Moving at 0.5 rad/s.
        for k in 0..10 {
            dev.q[0] = 0.5e-3 * k as f64;
            dev.wrench[0] = 10.0;
            dev.device_time = 1e-3 * (k + 1) as f64;
            step(&mut law, &dev);
        }
        dev.device_time += 1e-3;
        dev.q[0] = f64::NAN;
        let (out, tele) = step(&mut law, &dev);
        // -D theta' = -1 N m s/rad * 0.5 rad/s.
        assert!(
            (out.commands[0][0] + 0.5).abs() < 1e-6,
            "{}",
            out.commands[0][0]
        );
        assert_ne!(tele.fault & u32::from(Fault::NON_FINITE_INPUT.bits()), 0);
        dev.q[0] = 0.0;
        dev.wrench[0] = f64::INFINITY;
        dev.device_time += 1e-3;
        let (out, _) = step(&mut law, &dev);
        assert!(out.commands[0][0].is_finite() && out.commands[0][0].abs() <= 1.0);
        assert_eq!(law.stats()["non_finite_steps"], 2);
    }

    #[test]
    fn a_repeated_device_state_holds_the_torque_and_does_not_wind_up_the_observer() {
        let c = cfg();
        let mut law = LarReplay::new(&c, "law", 1e-3).unwrap();
        let mut dev = DeviceState::default();
        dev.wrench[0] = 30.0;
        dev.device_time = 1e-3;
        let (first, _) = step(&mut law, &dev);
        // The device stalls: the same state for 200 iterations.
        for _ in 0..200 {
            let (out, _) = step(&mut law, &dev);
            assert_eq!(out.commands[0][0], first.commands[0][0]);
        }
        assert_eq!(law.stats()["repeated_states"], 200);
        assert_eq!(law.stats()["saturated_steps"], 0);
        // Stepping the law on the frozen state instead (the defect this guards against)
        // winds the observer up to the torque limit.
        let mut naive = LarReplay::new(&c, "law", 1e-3).unwrap();
        for k in 0..200 {
            dev.device_time = 1e-3 * (k + 1) as f64;
            step(&mut naive, &dev);
        }
        assert!(naive.stats()["saturated_steps"].as_u64().unwrap() > 0);
    }

    #[test]
    fn a_skipped_device_sample_is_bridged_instead_of_read_as_a_velocity_step() {
        let c = cfg();
        let states: Vec<DeviceState> = (0..40)
            .map(|k| {
                let t = 1e-3 * (k + 1) as f64;
                let mut d = DeviceState::default();
                d.q[0] = 2.0 * t * t;
                d.wrench[0] = 10.0 + 100.0 * t;
                d.device_time = t;
                d
            })
            .collect();
        let mut all = LarReplay::new(&c, "law", 1e-3).unwrap();
        let mut bridged = LarReplay::new(&c, "law", 1e-3).unwrap();
        let mut naive = LarReplay::new(&c, "law", 1e-3).unwrap();
        let (mut a, mut b, mut n) = (0.0, 0.0, 0.0);
        for (k, s) in states.iter().enumerate() {
            a = step(&mut all, s).0.commands[0][0];
            if k != 20 {
                b = step(&mut bridged, s).0.commands[0][0];
                // The defect this guards against: the core law stepped on the state as if it
                // were the next sample.
                n = naive.law.step(&ReplayInput {
                    theta: Vector1::new(s.q[0]),
                    f_p: Vector1::new(s.wrench[0]),
                })[0];
            }
            if k == 21 {
                break;
            }
        }
        assert_eq!(bridged.stats()["bridged_samples"], 1);
        assert!(
            (b - a).abs() < 0.05 * (n - a).abs(),
            "all {a} N m, bridged {b} N m, naive {n} N m"
        );
    }

    #[test]
    fn the_torque_is_saturated_at_the_limit() {
        let mut c = cfg();
        c.max_torque = 1.0;
        let mut law = LarReplay::new(&c, "law", 1e-3).unwrap();
        let mut dev = DeviceState::default();
        dev.wrench[0] = -300.0;
        let (out, tele) = step(&mut law, &dev);
        assert!((out.commands[0][0].abs() - 1.0).abs() < 1e-12);
        assert_ne!(tele.fault & u32::from(Fault::SATURATED.bits()), 0);
    }

    #[test]
    fn bad_or_missing_values_name_their_key() {
        for (edit, key) in [
            (
                (|c: &mut LarReplayConfig| c.mass = Some(0.0)) as fn(&mut LarReplayConfig),
                "patient.law.mass",
            ),
            (|c| c.damping = Some(f64::NAN), "patient.law.damping"),
            (|c| c.stiffness = Some(-1.0), "patient.law.stiffness"),
            (|c| c.stiffness = None, "patient.law.stiffness"),
            (|c| c.beta = 0.0, "patient.law.beta"),
            (|c| c.model_inertia = 1e9, "patient.law.model_inertia"),
            (|c| c.max_torque = 0.0, "patient.law.max_torque"),
            (|c| c.lever = -0.2, "patient.law.lever"),
            (
                |c| c.impedance_file = Some("x.json".into()),
                "patient.law.impedance_file",
            ),
            (
                |c| c.impedance = Some("displayed".into()),
                "patient.law.impedance",
            ),
        ] {
            let mut c = cfg();
            edit(&mut c);
            let e = c.validate("patient.law", 1e-3, 1, 1).unwrap_err();
            assert!(e.contains(&format!("`{key}")), "{key}: {e}");
        }
        let e = cfg().validate("patient.law", 1e-3, 2, 1).unwrap_err();
        assert!(e.contains("dof 2"), "{e}");
    }

    fn with_file(text: &str, impedance: Option<&str>) -> Result<LarReplayConfig, String> {
        let dir = std::env::temp_dir().join(format!("lar-replay-law-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        static N: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
        let n = N.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let name = format!("id-{n}.json");
        std::fs::write(dir.join(&name), text).unwrap();
        let mut c = cfg();
        c.mass = None;
        c.damping = None;
        c.stiffness = None;
        c.impedance_file = Some(name.into());
        c.impedance = impedance.map(String::from);
        c.resolve("patient.law", &dir).map(|_| c)
    }

    #[test]
    fn an_identification_file_gives_the_displayed_or_the_identified_target() {
        let ident = r#"{"m": 1.92, "b": 55.54, "k": 1454.52, "nb_pos": 20}"#;
        let c = with_file(ident, Some("identified")).unwrap();
        assert_eq!(
            (c.mass, c.damping, c.stiffness),
            (Some(1.92), Some(55.54), Some(1454.52))
        );
        assert!(c.impedance_file.is_none() && c.source.is_some());
        c.validate("patient.law", 1e-3, 1, 1).unwrap();
        // The displayed impedance of the Table-I teleoperator (K_f = 0.5): stiffer and heavier
        // than the arm (the lar-replay reproduction's Z_d of the identified arm: 4.18 kg,
        // 108 N s/m, 2509 N/m). The arm's values themselves would be the wrong target.
        let d = with_file(ident, None).unwrap();
        let (m, b, k) = (d.mass.unwrap(), d.damping.unwrap(), d.stiffness.unwrap());
        assert!((3.9..4.5).contains(&m), "{m}");
        assert!((100.0..115.0).contains(&b), "{b}");
        assert!((2400.0..2600.0).contains(&k), "{k}");
        assert_eq!(target_of((1.92, 55.54, 1454.52), true).unwrap(), (m, b, k));
    }

    #[test]
    fn a_bad_identification_file_is_refused_naming_the_key_and_the_file() {
        for (text, imp, what) in [
            ("not json", None, "is not JSON"),
            (r#"{"b": 1.0, "k": 2.0}"#, None, "no number `m`"),
            (r#"{"m": "1", "b": 1.0, "k": 2.0}"#, None, "no number `m`"),
            (r#"{"m": -1.0, "b": 1.0, "k": 2.0}"#, None, "`m` = -1"),
            (
                r#"{"m": 1.0, "b": 1.0, "k": 1e9}"#,
                None,
                "`k` = 1000000000",
            ),
            (
                r#"{"m": 1.0, "b": 1.0, "k": 2.0}"#,
                Some("felt"),
                "patient.law.impedance",
            ),
        ] {
            let e = with_file(text, imp).unwrap_err();
            assert!(e.contains(what), "{what}: {e}");
            if imp.is_none() {
                assert!(
                    e.contains("patient.law.impedance_file") && e.contains(".json"),
                    "{e}"
                );
            }
        }
        let mut c = cfg();
        c.mass = None;
        c.damping = None;
        c.stiffness = None;
        c.impedance_file = Some("no-such-file.json".into());
        let e = c
            .resolve("patient.law", Path::new("/nonexistent"))
            .unwrap_err();
        assert!(
            e.contains("patient.law.impedance_file") && e.contains("no-such-file.json"),
            "{e}"
        );
        // The file and the direct keys together are refused.
        let mut c = cfg();
        c.impedance_file = Some("x.json".into());
        let e = c.resolve("patient.law", Path::new("/")).unwrap_err();
        assert!(e.contains("not both"), "{e}");
    }

    #[test]
    fn the_shipped_session_reads_its_file_relative_to_itself_and_names_a_missing_one() {
        use crate::session::SessionConfig;
        let text = include_str!("../../../sessions/lar-replay.toml");
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("sessions");
        let c = SessionConfig::from_toml_in(text, &dir).unwrap();
        let Some(super::super::SiteLawConfig::LarReplay(l)) = &c.patient.law else {
            panic!("{:?}", c.patient.law);
        };
        assert!(l.impedance_file.is_none() && l.mass.is_some());
        assert!(
            l.source
                .as_deref()
                .unwrap()
                .contains("lar-replay-impedance.json")
        );
        // The daemon's file carries the numbers, not the path.
        let d = c.daemon(crate::daemon::config::Role::Patient, 0);
        let t = toml::to_string(&d).unwrap();
        assert!(
            t.contains("stiffness") && !t.contains("impedance_file"),
            "{t}"
        );
        let e = SessionConfig::from_toml_in(text, Path::new("/nonexistent")).unwrap_err();
        assert!(
            e.contains("patient.law.impedance_file") && e.contains("lar-replay-impedance.json"),
            "{e}"
        );
    }
}
