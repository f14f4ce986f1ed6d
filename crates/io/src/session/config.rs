//! The session file: what `telerehab session` runs. SI units without suffixes (`duration`
//! and `start` in s, `rate` in Hz); `[[phases]]` and `[network.forward]` /
//! `[network.backward]` are the teleoperation scenarios' pieces, checked by the same
//! functions. Checked on load; errors name the key.

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use telerehab_core::error::check_range;
use telerehab_sim::rng::Rng;
use telerehab_sim::scenario::raw::{RawController, RawNetwork, RawPhase};

use crate::daemon::config::{DaemonConfig, Role, daemon_phases, default_controller, link};
use crate::daemon::law::SiteLawConfig;
use crate::daemon::watchdog::WatchdogConfig;

/// The shipped default session (`telerehab session --sim`): the 1-DOF LTI plant of \[mtdpc\]
/// Table I under M-TDPC, a virtual therapist that rests, resists (D_th = -16) and assists
/// strongly (D_th = 16), and the paper's delay 80 + 10 sin(pi t / 4) ms each way.
pub const DEFAULT_SESSION: &str = r#"# telerehab session: simulated M-TDPC therapy ([mtdpc] Table I).
# SI units throughout (s, Hz, N, m), as in the scenario files.
[session]
name = "sim"
duration = 30.0        # s
# out_dir = "out/session"  # default: a new directory $TMPDIR/telerehab/session-<name>-<pid>
rate = 1000.0          # Hz: devices and daemons
robot = "lti1"         # lti1, handle1 (1 DOF), planar2 (2: x, y), phantom3 (3: x, y, z)
# dof = 1              # optional: the daemons' DOF, default (and must equal) the robot's
logger = true
seed = 0               # network emulation (forward stream first, as in the simulator)
# delay_from = "send_stamp"  # the emulated delay runs from the send stamp; "arrival" when
                             # the sites' clocks differ (two hosts without PTP)

[[phases]]
name = "rest"
start = 0.0
therapy = "none"
gain = 0.0

[[phases]]
name = "resistive"
start = 5.0
therapy = "resistive"
gain = -16.0

[[phases]]
name = "assistive"
start = 17.5
therapy = "power_assistive"
gain = 16.0

[patient.controller]
kind = "mtdpc"
xi_p = 8.05
xi_r = 1.05
gamma_w = 0.7
max_force = 30.0

[patient.watchdog]     # s
device_timeout = 0.005
peer_timeout = 0.05
ramp = 0.01

# tau(t) = 80 + 10 sin(pi t / 4) ms each way ([mtdpc] Table I).
[network.forward]      # patient to therapist (velocity), emulated at the therapist
delay = { kind = "sinusoidal", mean = 0.08, amplitude = 0.01, omega = 0.7853981633974483 }

[network.backward]     # therapist to patient (force), emulated at the patient
delay = { kind = "sinusoidal", mean = 0.08, amplitude = 0.01, omega = 0.7853981633974483 }
"#;

/// The seeds of the two sites' network streams `[forward (therapist), backward (patient)]`
/// from the session's `seed`: the first two draws of sim's RNG, as the simulator's runners
/// seed their two channels, each shifted right by one bit so that the daemon file written
/// for a site holds a TOML (signed 64-bit) integer.
pub fn site_seeds(seed: u64) -> [u64; 2] {
    let mut rng = Rng::new(seed);
    [rng.next_u64() >> 1, rng.next_u64() >> 1]
}

/// `[session]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SessionSection {
    /// Session name: services live under `telerehab/<name>/`.
    pub name: String,
    /// Duration (s), in (0, 86400]. A phase may not start at or after it (`--duration`
    /// may shorten a run later; phases after its end then never start).
    #[serde(default = "default_duration")]
    pub duration: f64,
    /// Output directory (log, stats, per-process configs and logs); relative to the
    /// working directory. Default (`None`): a new directory under the system's temporary
    /// directory, [`default_out_dir`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub out_dir: Option<PathBuf>,
    /// Loop rate of devices and daemons (Hz).
    #[serde(default = "default_rate")]
    pub rate: f64,
    /// Simulated patient-side robot: `lti1` (1 DOF), `handle1` (1), `planar2` (2: x, y) or
    /// `phantom3` (3: x, y, z). Both daemons run on the robot's `dof` Cartesian axes.
    #[serde(default = "default_robot")]
    pub robot: String,
    /// Degrees of freedom of the daemons; default: the robot's. When given it must equal
    /// the robot's (a daemon refuses a device of another `dof`).
    #[serde(default)]
    pub dof: Option<u32>,
    /// Run the MCAP logger.
    #[serde(default = "default_true")]
    pub logger: bool,
    /// Seed of the network emulation: the therapist's receive stream (`network.forward`)
    /// gets the first draw of sim's RNG of this seed, the patient's (`network.backward`) the
    /// second, as the simulator's runners seed their two channels (see [`site_seeds`]).
    #[serde(default)]
    pub seed: u64,
    /// Ask for real-time privileges for the device and both daemons (memory locking,
    /// `SCHED_FIFO`, when permitted; reported in the summary's `rt`); `--no-rt` turns it off.
    #[serde(default = "default_true")]
    pub rt: bool,
    /// Pin every real-time loop of the session (both sites' daemons and devices) to one
    /// CPU, the last this process may use, so that a device's state wakes its daemon, and
    /// the command its device, on the same core: a wake-up across cores costs an idle CPU's
    /// exit from halt (tens of us on a VM, most of the loop's round trip; measured in
    /// docs/loop-timing.md). Only with `rt` and when `SCHED_FIFO` is permitted, so that the
    /// pinned loops preempt whatever else runs there; the logger and the live view are not
    /// pinned.
    #[serde(default = "default_true")]
    pub pin_loops: bool,
    /// Hold a CPU wake-up latency request of this many us (0..=1000000) while the
    /// daemons run (PM QoS, `/dev/cpu_dma_latency`; root; reported in the summary's `rt`):
    /// idle CPUs wake within it, 0 makes them poll instead of halting, at full power. On a
    /// virtual machine a halted vCPU costs tens of us to wake, on every hand-over between
    /// the session's processes and, over the site link, the bridges' threads. Default:
    /// nothing asked. The same as `--cpu-latency-us`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cpu_latency_us: Option<u32>,
    /// The site link: `"local"` (default: both sites share this machine's iceoryx2) or
    /// `"zenoh"`: the sites in two network namespaces joined by a veth pair, each with its
    /// own iceoryx2 root, bridged over zenoh with mutual TLS (`telerehab-link session`; the
    /// same as `--link zenoh`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub link: Option<String>,
    /// Where each daemon's emulated delay runs from: `"send_stamp"` (default: both sites on
    /// one clock) or `"arrival"` (two hosts whose clocks differ; the emulated delay then
    /// adds to the real network's).
    #[serde(default)]
    pub delay_from: crate::daemon::netem::DelayFrom,
}

/// The site-link modes of `session.link` and `--link`.
pub const LINK_MODES: [&str; 3] = ["local", "zenoh", "zenoh-loopback"];

/// One site's part of a session run over the site link (`telerehab-link session` starts
/// one per site): only that site's devices and daemon (and its own logger), from a start
/// time shared by both parts. Not a file key.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct SitePart {
    /// Run only this site's processes (`None`: both sites, the default).
    pub only: Option<Role>,
    /// The start time t0 on CLOCK_MONOTONIC (ns), instead of 0.2 s after the logger is ready.
    pub t0_ns: Option<u64>,
    /// Take t0 from this file instead: once this part's logger is ready, the part writes
    /// `part.ready` in its output directory and waits (at most [`T0_FILE_WAIT_S`]) for the
    /// file, which the coordinator writes when both parts are ready. So no site publishes
    /// before the other site's logger listens.
    pub t0_file: Option<std::path::PathBuf>,
}

/// How long a site's part waits for its [`SitePart::t0_file`] (s).
pub const T0_FILE_WAIT_S: u64 = 120;

fn default_duration() -> f64 {
    30.0
}
/// The default output directory of session `name`: `<temp>/telerehab/session-<name>-<pid>`
/// under the system's temporary directory (`$TMPDIR`, else `/tmp`), so that a run never
/// writes into the source tree unless asked (`--out`, `out_dir`).
pub fn default_out_dir(name: &str) -> PathBuf {
    std::env::temp_dir()
        .join("telerehab")
        .join(format!("session-{name}-{}", std::process::id()))
}
fn default_rate() -> f64 {
    1000.0
}
fn default_robot() -> String {
    "lti1".into()
}
fn default_true() -> bool {
    true
}

/// One site's part of the session file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SiteSection {
    /// Controller (patient site; the therapist site runs none); without the table the
    /// daemon's [`default_controller`].
    #[serde(default = "default_controller")]
    pub controller: RawController,
    /// Watchdog.
    #[serde(default)]
    pub watchdog: WatchdogConfig,
    /// The site law (`law = { kind = "...", ... }`, [`SiteLawConfig`]); default: the
    /// role's built-in law (the stabiliser `controller` at the patient, the virtual
    /// therapist of the `phases` at the therapist).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub law: Option<SiteLawConfig>,
    /// The site's simulated devices (`[[patient.devices]]`), in the order its law sees
    /// them. Default: the patient has one, `session.robot`; the therapist none.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub devices: Vec<DeviceSpec>,
}

impl Default for SiteSection {
    fn default() -> Self {
        Self {
            controller: default_controller(),
            watchdog: WatchdogConfig::default(),
            law: None,
            devices: Vec::new(),
        }
    }
}

/// One simulated device of a site (`[[patient.devices]]`, `[[therapist.devices]]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DeviceSpec {
    /// Simulated robot: a name of sim's device registry (`telerehab device --help`).
    pub robot: String,
    /// Site name of the device's services (`telerehab/<session>/<site>/device/...`);
    /// default: the site's own name (`patient`, `therapist`). A site's second device needs
    /// its own (e.g. `impaired`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub site: Option<String>,
    /// When the simulated therapist of an `aan_therapist3` starts guiding (s of device
    /// time, in [0, 86400]); default 50 s, `aan-levels`' timeline. Refused on other robots.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub guide_start: Option<f64>,
    /// Fault injection for safety tests: windows of NaN in the device's published state
    /// (`[{ field = "q", start = 2.0, duration = 0.1 }]`, `crate::device::inject`).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub inject_non_finite: Vec<crate::device::inject::NonFiniteFault>,
}

/// A simulated device the session runs: the site whose daemon drives it, the site name of
/// its services, its robot and the robot's options.
#[derive(Debug, Clone, PartialEq)]
pub struct SessionDevice {
    /// The daemon that drives it.
    pub role: Role,
    /// Site name of its services.
    pub site: String,
    /// Simulated robot (sim's device registry).
    pub robot: String,
    /// `guide_start` of an `aan_therapist3` (s), when the file gives one.
    pub guide_start: Option<f64>,
    /// Injected faults (`inject_non_finite`).
    pub inject_non_finite: Vec<crate::device::inject::NonFiniteFault>,
}

/// A session file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SessionConfig {
    /// `[session]`.
    pub session: SessionSection,
    /// `[[phases]]`, as in a teleoperation scenario.
    #[serde(default)]
    pub phases: Vec<RawPhase>,
    /// `[patient]`.
    #[serde(default)]
    pub patient: SiteSection,
    /// `[therapist]`.
    #[serde(default)]
    pub therapist: SiteSection,
    /// `[network]`: `forward` (patient to therapist) and `backward` (therapist to
    /// patient), as in a teleoperation scenario; default no delay.
    #[serde(default)]
    pub network: RawNetwork,
    /// Which part of the session this process runs (the site link's hook; not a key).
    #[serde(skip)]
    pub part: SitePart,
}

impl SessionConfig {
    /// Parses and checks a session file; errors name the key. On top of
    /// [`Self::validate`], no phase may start at or after `session.duration`.
    pub fn from_toml(text: &str) -> Result<Self, String> {
        Self::from_toml_in(text, std::path::Path::new("."))
    }

    /// [`Self::from_toml`] for a session file in directory `base`: the files its keys name
    /// (a `lar_replay` law's `impedance_file`) are read relative to `base` first
    /// ([`SiteLawConfig::resolve_files`]).
    pub fn from_toml_in(text: &str, base: &std::path::Path) -> Result<Self, String> {
        let mut cfg: SessionConfig = crate::toml_file::parse(text)?;
        for (site, key) in [
            (&mut cfg.patient, "patient.law"),
            (&mut cfg.therapist, "therapist.law"),
        ] {
            if let Some(l) = site.law.as_mut() {
                l.resolve_files(key, base)?;
            }
        }
        cfg.validate()?;
        daemon_phases(&cfg.phases, "phases", Some(cfg.session.duration))?;
        Ok(cfg)
    }

    /// The shipped default.
    pub fn default_sim() -> Self {
        Self::from_toml(DEFAULT_SESSION).expect("the shipped session file is valid")
    }

    /// Checks the session (and both daemons' configurations).
    pub fn validate(&self) -> Result<(), String> {
        let s = &self.session;
        check_range("session.duration", s.duration, 1e-3, 86_400.0)
            .map_err(|e| format!("key `session.duration`: {e}"))?;
        if let Some(l) = &s.link
            && !LINK_MODES.contains(&l.as_str())
        {
            return Err(format!(
                "key `session.link`: `{l}`, expected one of {}",
                LINK_MODES.join(", ")
            ));
        }
        if let Some(us) = s.cpu_latency_us {
            crate::transport::cpu_latency::check(us)
                .map_err(|e| format!("key `session.cpu_latency_us`: {e}"))?;
        }
        // Keys named as written in this file (the daemons' checks would say `rate`).
        check_range("session.rate", s.rate, 10.0, 10_000.0)
            .map_err(|e| format!("key `session.rate`: {e}"))?;
        self.patient.watchdog.validate_at("patient.")?;
        self.therapist.watchdog.validate_at("therapist.")?;
        let robot_dof =
            crate::device::dof_of(&s.robot).map_err(|e| format!("session.robot: {e}"))?;
        self.validate_devices()?;
        if let Some(d) = s.dof
            && d != robot_dof
            && self.patient.devices.is_empty()
        {
            return Err(format!(
                "session.dof = {d} does not match session.robot = \"{}\" ({robot_dof} DOF); \
                 omit session.dof to use the robot's",
                s.robot
            ));
        }
        // The shared pieces first, so that errors name the keys as written here.
        daemon_phases(&self.phases, "phases", None)?;
        link(&self.network.forward, "network.forward")?;
        link(&self.network.backward, "network.backward")?;
        self.daemon(Role::Patient, 0)
            .validate()
            .map_err(|e| format!("patient: {e}"))?;
        self.daemon(Role::Therapist, 0)
            .validate()
            .map_err(|e| format!("therapist: {e}"))?;
        Ok(())
    }

    /// The output directory: `session.out_dir`, else [`default_out_dir`].
    pub fn out_dir(&self) -> PathBuf {
        self.session
            .out_dir
            .clone()
            .unwrap_or_else(|| default_out_dir(&self.session.name))
    }

    /// The phases that never start because they start at or after `session.duration`
    /// (possible after `--duration` shortened a valid file): `(name, start in s)`.
    pub fn cut_phases(&self) -> Vec<(String, f64)> {
        self.phases
            .iter()
            .filter(|p| p.start >= self.session.duration)
            .map(|p| (p.name.clone(), p.start))
            .collect()
    }

    /// The daemons' `dof`: `session.dof`, else the robot's (1 for an unknown robot, which
    /// [`Self::validate`] refuses).
    pub fn dof(&self) -> u32 {
        self.session
            .dof
            .unwrap_or_else(|| crate::device::dof_of(&self.session.robot).unwrap_or(1))
    }

    /// The simulated devices of the session, patient's first: `[[patient.devices]]`
    /// (default one, `session.robot`), then `[[therapist.devices]]`.
    pub fn devices(&self) -> Vec<SessionDevice> {
        let mut all = Vec::new();
        for (role, site) in [
            (Role::Patient, &self.patient),
            (Role::Therapist, &self.therapist),
        ] {
            if role == Role::Patient && site.devices.is_empty() {
                all.push(SessionDevice {
                    role,
                    site: "patient".into(),
                    robot: self.session.robot.clone(),
                    guide_start: None,
                    inject_non_finite: Vec::new(),
                });
            }
            for d in &site.devices {
                all.push(SessionDevice {
                    role,
                    site: d.site.clone().unwrap_or_else(|| role.site().to_string()),
                    robot: d.robot.clone(),
                    guide_start: d.guide_start,
                    inject_non_finite: d.inject_non_finite.clone(),
                });
            }
        }
        all
    }

    /// The `dof` of `role`'s daemon: its devices' (all equal), else `session.dof` or the
    /// session robot's.
    pub fn site_dof(&self, role: Role) -> u32 {
        self.devices()
            .iter()
            .find(|d| d.role == role)
            .and_then(|d| crate::device::dof_of(&d.robot).ok())
            .unwrap_or_else(|| self.dof())
    }

    /// Checks `[[patient.devices]]` and `[[therapist.devices]]`: known robots, valid and
    /// distinct service names, equal `dof` within a site, at most the daemon's number.
    fn validate_devices(&self) -> Result<(), String> {
        for (role, site) in [
            (Role::Patient, &self.patient),
            (Role::Therapist, &self.therapist),
        ] {
            let key = format!("{}.devices", role.site());
            if site.devices.len() > crate::daemon::law::MAX_SITE_DEVICES {
                return Err(format!(
                    "key `{key}`: at most {} devices per site",
                    crate::daemon::law::MAX_SITE_DEVICES
                ));
            }
            let mut dof = None;
            for (i, d) in site.devices.iter().enumerate() {
                let k = format!("{key}[{i}]");
                let n =
                    crate::device::dof_of(&d.robot).map_err(|e| format!("key `{k}.robot`: {e}"))?;
                if let Some(s) = &d.site {
                    crate::daemon::config::check_name(&format!("{k}.site"), s)?;
                }
                if let Some(t) = d.guide_start {
                    crate::device::check_guide_start(&format!("{k}.guide_start"), &d.robot, t)?;
                }
                for (j, f) in d.inject_non_finite.iter().enumerate() {
                    f.validate(&format!("{k}.inject_non_finite[{j}]"))?;
                }
                if *dof.get_or_insert(n) != n {
                    return Err(format!(
                        "key `{k}.robot`: `{}` has {n} DOF, the site's first device {} (a \
                         site's devices must have the same DOF)",
                        d.robot,
                        dof.unwrap_or(0)
                    ));
                }
            }
        }
        let dt = 1.0 / self.session.rate;
        for (role, site) in [
            (Role::Patient, &self.patient),
            (Role::Therapist, &self.therapist),
        ] {
            if let Some(l) = &site.law {
                let n = self.devices().iter().filter(|d| d.role == role).count();
                let key = format!("{}.law", role.site());
                l.validate(&key, dt, self.site_dof(role) as usize, n)?;
            }
        }
        let all = self.devices();
        for (i, d) in all.iter().enumerate() {
            if all[..i].iter().any(|o| o.site == d.site) {
                return Err(format!(
                    "key `{}.devices`: two devices use the site name `{}`; give each its own \
                     `site`",
                    d.role.site(),
                    d.site
                ));
            }
        }
        Ok(())
    }

    /// The daemon configuration of one site, with session time origin `t0_ns`
    /// (`CLOCK_MONOTONIC`, ns). A site emulates the direction it receives: the therapist
    /// `network.forward`, the patient `network.backward`.
    pub fn daemon(&self, role: Role, t0_ns: u64) -> DaemonConfig {
        let (site, network, stream) = match role {
            Role::Patient => (&self.patient, &self.network.backward, 1),
            Role::Therapist => (&self.therapist, &self.network.forward, 0),
        };
        let seeds = site_seeds(self.session.seed);
        let devices: Vec<String> = self
            .devices()
            .into_iter()
            .filter(|d| d.role == role)
            .map(|d| d.site)
            .collect();
        let custom = !site.devices.is_empty();
        DaemonConfig {
            session: self.session.name.clone(),
            role,
            rate: self.session.rate,
            dof: self.site_dof(role),
            t0_ns,
            has_device: if custom {
                None
            } else {
                Some(!devices.is_empty())
            },
            devices: if custom { devices } else { Vec::new() },
            law: site.law.clone(),
            device_site: None,
            peer_site: None,
            controller: site.controller,
            phases: self.phases.clone(),
            watchdog: site.watchdog,
            network: network.clone(),
            delay_from: self.session.delay_from,
            seed: seeds[stream],
            stats_path: None,
            rt: self.daemon_rt(),
        }
    }

    /// The real-time requests of both daemons: the privileges with `rt`, and the CPU latency
    /// request whether or not.
    fn daemon_rt(&self) -> crate::transport::rt::RtConfig {
        use crate::transport::rt::RtConfig;
        let mut rt = if self.session.rt {
            RtConfig {
                cpu: self.loops_cpu(),
                ..Default::default()
            }
        } else {
            RtConfig::off()
        };
        rt.cpu_latency_us = self.session.cpu_latency_us;
        rt
    }

    /// The CPU that every real-time loop of the session (both sites' daemons and devices) is
    /// pinned to (see `session.pin_loops`), or `None`: not pinned.
    pub fn loops_cpu(&self) -> Option<usize> {
        use crate::transport::rt;
        if !(self.session.rt && self.session.pin_loops && rt::fifo_permitted()) {
            return None;
        }
        rt::allowed_cpus().last().copied()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use telerehab_sim::network::DelayProfile;

    #[test]
    fn both_sites_loops_share_the_last_allowed_cpu_only_with_rt_and_pinning() {
        use crate::transport::rt;
        let on = SessionConfig::default_sim();
        assert!(on.session.pin_loops, "pinning is the default");
        let want = if rt::fifo_permitted() {
            rt::allowed_cpus().last().copied()
        } else {
            None
        };
        assert_eq!(on.loops_cpu(), want);
        // The daemons and the devices get the same CPU.
        assert_eq!(on.daemon(Role::Patient, 0).rt.cpu, want);
        assert_eq!(on.daemon(Role::Therapist, 0).rt.cpu, want);
        for off in ["pin_loops", "rt"] {
            let mut c = SessionConfig::default_sim();
            if off == "rt" {
                c.session.rt = false;
            } else {
                c.session.pin_loops = false;
            }
            assert_eq!(c.loops_cpu(), None, "{off}");
            assert_eq!(c.daemon(Role::Patient, 0).rt.cpu, None, "{off}");
        }
    }

    /// `session.cpu_latency_us` reaches both daemons, with and without `rt`; nothing is
    /// asked by default; a value above 1 s is refused by its key.
    #[test]
    fn the_cpu_latency_request_reaches_both_daemons_and_is_checked() {
        let d = SessionConfig::default_sim();
        assert_eq!(d.daemon(Role::Patient, 0).rt.cpu_latency_us, None);
        for rt in [true, false] {
            let mut c = SessionConfig::default_sim();
            c.session.rt = rt;
            c.session.cpu_latency_us = Some(0);
            for role in [Role::Patient, Role::Therapist] {
                assert_eq!(c.daemon(role, 0).rt.cpu_latency_us, Some(0), "rt {rt}");
            }
        }
        let text = DEFAULT_SESSION.replace("[session]\n", "[session]\ncpu_latency_us = 2000000\n");
        assert_ne!(text, DEFAULT_SESSION);
        let e = SessionConfig::from_toml(&text).unwrap_err();
        assert!(e.contains("session.cpu_latency_us`: 2000000"), "{e}");
    }

    #[test]
    fn every_shipped_session_file_is_valid() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("sessions");
        let mut n = 0;
        for e in std::fs::read_dir(&dir).unwrap() {
            let p = e.unwrap().path();
            if p.extension().is_some_and(|x| x == "toml") {
                let text = std::fs::read_to_string(&p).unwrap();
                SessionConfig::from_toml_in(&text, &dir)
                    .unwrap_or_else(|e| panic!("{}: {e}", p.display()));
                n += 1;
            }
        }
        assert!(n >= 1, "no session files in {}", dir.display());
    }

    #[test]
    fn site_laws_and_devices_are_checked_with_their_keys() {
        let text = include_str!("../../sessions/pd-coupling.toml");
        let c = SessionConfig::from_toml(text).unwrap();
        let devices = c.devices();
        assert_eq!(devices.len(), 2);
        assert_eq!(devices[1].site, "therapist");
        let th = c.daemon(Role::Therapist, 0);
        assert_eq!(th.device_sites(), vec!["therapist".to_string()]);
        assert_eq!(th.dof, 2);
        assert!(th.law.is_some());
        for (from, to, key) in [
            (
                "stiffness = 200.0",
                "stiffness = -1.0",
                "patient.law.stiffness",
            ),
            ("kind = \"pd_coupling\"", "kind = \"warp\"", "warp"),
            (
                "[[therapist.devices]]\nrobot = \"planar2\"",
                "[[therapist.devices]]\nrobot = \"planar9\"",
                "therapist.devices[0].robot",
            ),
            (
                "[[therapist.devices]]\nrobot = \"planar2\"",
                "[[therapist.devices]]\nrobot = \"planar2\"\nsite = \"patient\"",
                "site name `patient`",
            ),
            (
                "[[therapist.devices]]\nrobot = \"planar2\"",
                "[[therapist.devices]]\nrobot = \"planar2\"\n[[therapist.devices]]\nrobot = \"phantom3\"\nsite = \"b\"",
                "same DOF",
            ),
        ] {
            let bad = text.replacen(from, to, 1);
            assert_ne!(bad, text, "{from}");
            let e = SessionConfig::from_toml(&bad).unwrap_err();
            assert!(e.contains(key), "{key}: {e}");
        }
    }

    #[test]
    fn the_shipped_session_is_valid_and_bad_keys_are_named() {
        let c = SessionConfig::default_sim();
        assert_eq!(c.phases.len(), 3);
        let d = c.daemon(Role::Patient, 0).link().unwrap();
        assert_eq!(
            d.delay,
            DelayProfile::Sinusoidal {
                mean: 0.08,
                amplitude: 0.01,
                omega: std::f64::consts::FRAC_PI_4,
            }
        );
        let bad = DEFAULT_SESSION.replace("xi_r = 1.05", "xi_r = -1.05");
        assert!(SessionConfig::from_toml(&bad).unwrap_err().contains("xi_r"));
        let bad = DEFAULT_SESSION.replace("robot = \"lti1\"", "robot = \"nope\"");
        assert!(
            SessionConfig::from_toml(&bad)
                .unwrap_err()
                .contains("session.robot")
        );
        assert_eq!(c.dof(), 1);
        for (robot, dof) in [("planar2", 2), ("phantom3", 3), ("handle1", 1)] {
            let text = DEFAULT_SESSION.replace("robot = \"lti1\"", &format!("robot = \"{robot}\""));
            let c = SessionConfig::from_toml(&text).unwrap();
            assert_eq!(c.dof(), dof);
            assert_eq!(c.daemon(Role::Patient, 0).dof, dof);
            assert_eq!(c.daemon(Role::Therapist, 0).dof, dof);
            let explicit = text.replace("logger = true", &format!("logger = true\ndof = {dof}"));
            assert_eq!(SessionConfig::from_toml(&explicit).unwrap().dof(), dof);
        }
        let bad = DEFAULT_SESSION.replace("robot = \"lti1\"", "robot = \"planar2\"\ndof = 3");
        let err = SessionConfig::from_toml(&bad).unwrap_err();
        assert!(
            err.contains("session.dof") && err.contains("planar2"),
            "{err}"
        );
        // The old suffixed keys are unknown keys now.
        for old in ["duration_s = 30.0", "rate_hz = 1000.0"] {
            let key = old.split(" =").next().unwrap();
            let bad = DEFAULT_SESSION.replace("logger = true", &format!("logger = true\n{old}"));
            let err = SessionConfig::from_toml(&bad).unwrap_err();
            assert!(err.contains("session") && err.contains(key), "{err}");
        }
        let bad = DEFAULT_SESSION.replace("ramp = 0.01", "ramp_ms = 10.0");
        assert!(
            SessionConfig::from_toml(&bad)
                .unwrap_err()
                .contains("ramp_ms")
        );
        let bad = DEFAULT_SESSION.replacen("mean = 0.08", "mean = 0.005", 1);
        assert!(
            SessionConfig::from_toml(&bad)
                .unwrap_err()
                .contains("network.forward.delay.amplitude")
        );
    }

    /// The bug of issue 10: an "assistive" phase with gain 2e5 was accepted (the daemon
    /// checked only the sign), exited 0, and the therapist kept resisting. It is refused
    /// before anything starts, naming the key.
    #[test]
    fn a_phase_gain_beyond_the_core_limit_is_refused_before_anything_starts() {
        let bad = DEFAULT_SESSION.replace("gain = 16.0", "gain = 2e5");
        let e = SessionConfig::from_toml(&bad).unwrap_err();
        assert!(e.starts_with("key `phases[2].gain`"), "{e}");
        let nan = DEFAULT_SESSION.replace("gain = -16.0", "gain = nan");
        let e = SessionConfig::from_toml(&nan).unwrap_err();
        assert!(
            e.starts_with("key `phases[1].gain`") && e.contains("must be finite"),
            "{e}"
        );
        // The same refusal when a program builds the session (as `run` validates it).
        let mut c = SessionConfig::default_sim();
        c.phases[1].gain = -2e5;
        assert!(c.validate().unwrap_err().contains("phases[1].gain"));
    }

    #[test]
    fn phase_rules_are_the_scenarios() {
        let late = DEFAULT_SESSION.replace("start = 17.5", "start = 30.0");
        let e = SessionConfig::from_toml(&late).unwrap_err();
        assert!(
            e.contains("phases[2].start") && e.contains("duration"),
            "{e}"
        );
        let unsorted = DEFAULT_SESSION.replace("start = 17.5", "start = 4.0");
        assert!(
            SessionConfig::from_toml(&unsorted)
                .unwrap_err()
                .contains("phases[2].start")
        );
        let not_zero = DEFAULT_SESSION.replace("start = 0.0", "start = 1.0");
        assert!(
            SessionConfig::from_toml(&not_zero)
                .unwrap_err()
                .contains("phases[0].start")
        );
        // `--duration` may shorten a valid file's run: the later phases never start.
        let mut c = SessionConfig::default_sim();
        assert!(c.cut_phases().is_empty());
        c.session.duration = 3.0;
        c.validate().unwrap();
        assert_eq!(
            c.cut_phases(),
            [
                ("resistive".to_string(), 5.0),
                ("assistive".to_string(), 17.5)
            ]
        );
        c.session.duration = 5.0;
        assert_eq!(
            c.cut_phases().len(),
            2,
            "a phase starting at the end never runs"
        );
    }

    #[test]
    fn the_default_output_is_a_fresh_directory_under_the_temp_dir() {
        let c = SessionConfig::default_sim();
        assert_eq!(c.session.out_dir, None);
        let d = c.out_dir();
        assert!(d.starts_with(std::env::temp_dir()), "{}", d.display());
        assert!(
            d.ends_with(format!("telerehab/session-sim-{}", std::process::id())),
            "{}",
            d.display()
        );
        let text = DEFAULT_SESSION.replace("duration = 30.0", "duration = 30.0\nout_dir = \"x/y\"");
        let c = SessionConfig::from_toml(&text).unwrap();
        assert_eq!(c.out_dir(), PathBuf::from("x/y"));
    }

    #[test]
    fn the_two_sites_get_the_simulators_two_streams() {
        let c = SessionConfig::default_sim();
        let mut rng = Rng::new(0);
        let (fwd, bwd) = (rng.next_u64() >> 1, rng.next_u64() >> 1);
        assert_eq!(c.daemon(Role::Therapist, 0).seed, fwd);
        assert_eq!(c.daemon(Role::Patient, 0).seed, bwd);
        assert!(fwd <= i64::MAX as u64 && bwd <= i64::MAX as u64);
    }
}
