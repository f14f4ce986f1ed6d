//! The daemon's TOML configuration: role, loop rate, controller, the therapy phases, the
//! watchdog and the network emulation. SI units without suffixes (`rate` in Hz, times in
//! s). The controller, `[[phases]]` and `[network]` are the scenario files' pieces
//! (`telerehab_sim::scenario::raw`), checked by the same functions (and through them the
//! core's checks). Checked on load; errors name the key.

use serde::{Deserialize, Serialize};

use telerehab_core::ConfigError;
use telerehab_core::error::check_range;
use telerehab_core::passivity::StabiliserConfig;
use telerehab_core::therapy::TherapyMode;
use telerehab_sim::SimError;
use telerehab_sim::network::ChannelConfig;
use telerehab_sim::scenario::raw::{
    PhaseSpec, RawChannel, RawController, RawPhase, channel, controller, phases,
};

use super::axes::DAEMON_MAX_DOF;
use super::law::{MAX_SITE_DEVICES, SiteLawConfig};
use super::watchdog::WatchdogConfig;

/// Which site a daemon runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Role {
    /// The patient site: device + patient-side stabiliser.
    Patient,
    /// The therapist site: here a programmed virtual therapist (no device).
    Therapist,
}

impl Role {
    /// `patient` / `therapist`, as used in service names.
    pub fn site(self) -> &'static str {
        match self {
            Role::Patient => "patient",
            Role::Therapist => "therapist",
        }
    }
    /// The other site.
    pub fn peer(self) -> Role {
        match self {
            Role::Patient => Role::Therapist,
            Role::Therapist => Role::Patient,
        }
    }
}

/// The controller of a daemon file without a `[controller]` table: the M-TDPC of \[mtdpc\]
/// Table I (`xi_p = 8.05`, `xi_r = 1.05` N s/m, `gamma_w = 0.7`) with `max_force = 30` N.
pub fn default_controller() -> RawController {
    RawController::Mtdpc {
        xi_p: 8.05,
        xi_r: 1.05,
        gamma_w: 0.7,
        max_force: Some(30.0),
        max_damping: None,
    }
}

/// Largest number of phases.
pub const MAX_PHASES: usize = 16;

/// The largest force limit (N) a daemon accepts for its controller (`controller.max_force`):
/// a rehabilitation device's limit, far above a therapy's forces, so that a typo (`3e3`)
/// cannot become the device's own limit too.
pub const MAX_COMMAND_LIMIT: f64 = 200.0;

/// Largest emulated one-way delay (s): `delay` maximum + `jitter` + `reorder_delay` must
/// stay below it, so the delay line (1 s at 1 kHz) never fills.
pub const MAX_EMULATED_DELAY: f64 = 0.9;

/// A simulator error as a daemon/session file error: ``key `phases[1].gain`: ...``.
pub fn named(e: SimError) -> String {
    match e {
        SimError::Scenario { key, message } => format!("key `{key}`: {message}"),
        SimError::Config { key, error } => format!("key `{key}.{}`: {error}", error.parameter()),
        other => other.to_string(),
    }
}

/// A core refusal of the top-level parameter `key`: `key `rate`: ...`.
fn core_named(key: &str) -> impl FnOnce(ConfigError) -> String + '_ {
    move |e| format!("key `{key}`: {e}")
}

/// The emulated link of one receive direction: sim's channel checks at `key`
/// (`network`, `network.forward`), then the daemon's bound [`MAX_EMULATED_DELAY`].
pub fn link(raw: &RawChannel, key: &str) -> Result<ChannelConfig, String> {
    let c = channel(raw, key).map_err(named)?;
    let worst = c.delay.max() + c.jitter + c.reorder_delay;
    if worst >= MAX_EMULATED_DELAY {
        return Err(format!(
            "key `{key}`: the largest delay + jitter + reorder_delay is {worst} s; the daemon \
             emulates less than {MAX_EMULATED_DELAY} s"
        ));
    }
    Ok(c)
}

/// The phases of a daemon file at `key`: sim's phase rules (the core's gain check: sign,
/// `|gain| <= 1e5`, finite), at most [`MAX_PHASES`], and no coordination assistance (the
/// daemon has no goal trajectory). `duration` (s): see [`phases()`].
pub fn daemon_phases(
    raw: &[RawPhase],
    key: &str,
    duration: Option<f64>,
) -> Result<Vec<PhaseSpec>, String> {
    if raw.len() > MAX_PHASES {
        return Err(format!("key `{key}`: at most {MAX_PHASES} phases"));
    }
    let specs = phases(raw, key, duration).map_err(named)?;
    if let Some(i) = specs
        .iter()
        .position(|p| p.mode == TherapyMode::CoordinationAssistive)
    {
        return Err(format!(
            "key `{key}[{i}].therapy`: coordination_assistive is not run by the daemon (none, \
             resistive or power_assistive)"
        ));
    }
    Ok(specs)
}

/// The daemon configuration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DaemonConfig {
    /// Session name (services live under `telerehab/<session>/`).
    pub session: String,
    /// Role.
    pub role: Role,
    /// Loop rate (Hz), in [10, 10000]; the sample period of every controller is `1 / rate`.
    #[serde(default = "default_rate")]
    pub rate: f64,
    /// Degrees of freedom used: Cartesian axes x (1), x, y (2) or x, y, z (3), at most
    /// [`DAEMON_MAX_DOF`]. Must equal the `dof` the device publishes: a device state with
    /// another `dof` stops the daemon with an error naming `dof` (see [`super::run`]).
    #[serde(default = "default_dof")]
    pub dof: u32,
    /// Session time origin: an exact `CLOCK_MONOTONIC` stamp in integer nanoseconds (written
    /// by `telerehab session`); 0 = the daemon's own start.
    #[serde(default)]
    pub t0_ns: u64,
    /// Whether this site has a device (the virtual therapist has none).
    #[serde(default)]
    pub has_device: Option<bool>,
    /// Site name of the device services (`telerehab/<session>/<device_site>/device/...`);
    /// default: this daemon's site. A vendor driver publishes there.
    #[serde(default)]
    pub device_site: Option<String>,
    /// Site name of the peer whose packets this daemon receives (`link/from_<peer_site>`);
    /// default: the other role.
    #[serde(default)]
    pub peer_site: Option<String>,
    /// Site names of this daemon's devices, in the order its law sees them (at most
    /// [`MAX_SITE_DEVICES`]); when given, `has_device` and `device_site` must be absent.
    /// Default: one device on `device_site` if `has_device`, else none.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub devices: Vec<String>,
    /// The site law ([`SiteLawConfig`]); default (absent): the built-in law of the role,
    /// the stabiliser `controller` at the patient, the virtual therapist of the `phases`
    /// at the therapist.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub law: Option<SiteLawConfig>,
    /// Patient-side controller (`[controller]`, as in a scenario's runs); without the table
    /// [`default_controller`].
    #[serde(default = "default_controller")]
    pub controller: RawController,
    /// Therapy phases `[[phases]]` (both sites: the therapist runs them, the patient reports
    /// per phase); none: no therapy throughout.
    #[serde(default)]
    pub phases: Vec<RawPhase>,
    /// Watchdog.
    #[serde(default)]
    pub watchdog: WatchdogConfig,
    /// Emulated network on the packets this site receives: one channel as in a scenario's
    /// `[network.forward]` (`delay = { kind = ... }`, `jitter`, `loss`, `reorder`,
    /// `reorder_delay`); default no delay.
    #[serde(default)]
    pub network: RawChannel,
    /// Where the emulated delay runs from: `"send_stamp"` (default; the sites share a clock)
    /// or `"arrival"` (the sites' clocks differ: the emulated delay adds to the network's).
    #[serde(default)]
    pub delay_from: crate::daemon::netem::DelayFrom,
    /// Seed of the network emulation's random stream (sim's RNG).
    #[serde(default = "default_seed")]
    pub seed: u64,
    /// Where to write the stats JSON on exit.
    #[serde(default)]
    pub stats_path: Option<String>,
    /// Real-time requests `[rt]`: memory locking, `SCHED_FIFO` priority, CPU affinity, CPU
    /// wake-up latency (`cpu_latency_us`)
    /// (each tried, reported in the stats; see [`crate::transport::rt`]).
    #[serde(default)]
    pub rt: crate::transport::rt::RtConfig,
}

/// A session or site name: non-empty `[A-Za-z0-9_-]` (it becomes part of service names).
pub(crate) fn check_name(key: &str, v: &str) -> Result<(), String> {
    let ok = !v.is_empty()
        && v.chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
    if ok {
        Ok(())
    } else {
        Err(format!("{key} must be non-empty [A-Za-z0-9_-]"))
    }
}

fn default_rate() -> f64 {
    1000.0
}
fn default_dof() -> u32 {
    1
}
fn default_seed() -> u64 {
    1
}

impl DaemonConfig {
    /// Parses and checks a TOML text; errors name the key.
    pub fn from_toml(text: &str) -> Result<Self, String> {
        let cfg: DaemonConfig = crate::toml_file::parse(text)?;
        cfg.validate()?;
        Ok(cfg)
    }

    /// The site names of this daemon's devices, in order: `devices`, else one on
    /// `device_site` (default this site) when [`Self::has_device`], else none.
    pub fn device_sites(&self) -> Vec<String> {
        if !self.devices.is_empty() {
            return self.devices.clone();
        }
        if self.has_device() {
            vec![
                self.device_site
                    .clone()
                    .unwrap_or_else(|| self.role.site().to_string()),
            ]
        } else {
            Vec::new()
        }
    }

    /// Whether the site has a device (default: the patient has one, the therapist not).
    pub fn has_device(&self) -> bool {
        if !self.devices.is_empty() {
            return true;
        }
        self.has_device.unwrap_or(self.role == Role::Patient)
    }

    /// The sample period (s) of the loop and its controllers.
    pub fn dt(&self) -> f64 {
        1.0 / self.rate
    }

    /// The patient-side stabiliser at the loop's sample period; errors name
    /// `controller.<parameter>`.
    pub fn stabiliser(&self) -> Result<StabiliserConfig, String> {
        controller(&self.controller, self.dt(), "controller").map_err(named)
    }

    /// The validated emulated channel of what this site receives.
    pub fn link(&self) -> Result<ChannelConfig, String> {
        link(&self.network, "network")
    }

    /// Checks every field, naming the bad one (phases, controller and network by the
    /// scenario files' functions, numbers by the core's checks).
    pub fn validate(&self) -> Result<(), String> {
        check_name("session", &self.session)?;
        check_range("rate", self.rate, 10.0, 10_000.0).map_err(core_named("rate"))?;
        for (key, v) in [
            ("device_site", &self.device_site),
            ("peer_site", &self.peer_site),
        ] {
            if let Some(v) = v {
                check_name(key, v)?;
            }
        }
        if self.dof == 0 || self.dof as usize > DAEMON_MAX_DOF {
            return Err(format!(
                "dof must be in 1..={DAEMON_MAX_DOF} (Cartesian x, y, z), got {}",
                self.dof
            ));
        }
        daemon_phases(&self.phases, "phases", None)?;
        self.stabiliser()?;
        if let Some(f) = super::site::controller_max_force(&self.controller)
            && f > MAX_COMMAND_LIMIT
        {
            return Err(format!(
                "key `controller.max_force`: {f} N is above the daemon's ceiling of \
                 {MAX_COMMAND_LIMIT} N (it is also the device's own limit)"
            ));
        }
        if !self.devices.is_empty() && (self.has_device.is_some() || self.device_site.is_some()) {
            return Err(
                "devices: give either `devices` or `has_device`/`device_site`, not both".into(),
            );
        }
        if self.devices.len() > MAX_SITE_DEVICES {
            return Err(format!(
                "devices: at most {MAX_SITE_DEVICES} devices per site, got {}",
                self.devices.len()
            ));
        }
        for (i, d) in self.devices.iter().enumerate() {
            check_name(&format!("devices[{i}]"), d)?;
            if self.devices[..i].contains(d) {
                return Err(format!("devices[{i}]: `{d}` is listed twice"));
            }
        }
        if let Some(law) = &self.law {
            law.validate(
                "law",
                self.dt(),
                self.dof as usize,
                self.device_sites().len(),
            )?;
        }
        self.watchdog.validate()?;
        self.link()?;
        self.rt.validate_at("rt.")?;
        Ok(())
    }

    /// The phase index at session time `t` (s; 0 before the first phase).
    pub fn phase_at(&self, t: f64) -> usize {
        let mut idx = 0;
        for (i, p) in self.phases.iter().enumerate() {
            if t >= p.start {
                idx = i;
            }
        }
        idx
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const TEXT: &str = r#"
session = "t1"
role = "patient"
[controller]
kind = "mtdpc"
xi_p = 8.05
xi_r = 1.05
gamma_w = 0.7
[[phases]]
name = "rest"
start = 0.0
therapy = "none"
[[phases]]
name = "pat"
start = 2.0
therapy = "power_assistive"
gain = 16.0
[network]
delay = { kind = "sinusoidal", mean = 0.08, amplitude = 0.01, omega = 0.7853981633974483 }
"#;

    #[test]
    fn an_absurd_force_limit_is_refused_with_its_key() {
        // Issue 16 (campaign finding): `max_force = 1e300` was accepted and passed on as the
        // device's own limit.
        let text = TEXT.replace("gamma_w = 0.7\n", "gamma_w = 0.7\nmax_force = 1e300\n");
        let e = DaemonConfig::from_toml(&text).unwrap_err();
        assert!(e.contains("controller.max_force"), "{e}");
        let ok = TEXT.replace("gamma_w = 0.7\n", "gamma_w = 0.7\nmax_force = 200.0\n");
        DaemonConfig::from_toml(&ok).unwrap();
    }

    #[test]
    fn parses_a_daemon_file_and_names_bad_keys() {
        let text = TEXT;
        let c = DaemonConfig::from_toml(text).unwrap();
        assert_eq!(c.phase_at(1.0), 0);
        assert_eq!(c.phase_at(3.0), 1);
        assert!(c.has_device());
        let bad = text.replace("xi_p = 8.05", "xi_p = -1.0");
        assert!(
            DaemonConfig::from_toml(&bad)
                .unwrap_err()
                .contains("controller.xi_p")
        );
        let bad = text.replace("[network]\ndelay", "[network]\nlatency = 1.0\ndelay");
        assert!(
            DaemonConfig::from_toml(&bad)
                .unwrap_err()
                .contains("network")
        );
        let three = text.replace("role = \"patient\"", "role = \"patient\"\ndof = 3");
        assert_eq!(DaemonConfig::from_toml(&three).unwrap().dof, 3);
        for bad_dof in ["dof = 0", "dof = 4"] {
            let bad = text.replace(
                "role = \"patient\"",
                &format!("role = \"patient\"\n{bad_dof}"),
            );
            assert!(
                DaemonConfig::from_toml(&bad)
                    .unwrap_err()
                    .starts_with("dof")
            );
        }
        let bad = text.replace("gain = 16.0", "gain = -16.0");
        assert!(
            DaemonConfig::from_toml(&bad)
                .unwrap_err()
                .contains("phases[1].gain")
        );
        let bad = text.replace(
            "mean = 0.08, amplitude = 0.01",
            "mean = 0.005, amplitude = 0.01",
        );
        assert!(
            DaemonConfig::from_toml(&bad)
                .unwrap_err()
                .contains("network.delay.amplitude")
        );
        let bad = text.replace("mean = 0.08", "mean = 0.95");
        assert!(DaemonConfig::from_toml(&bad).unwrap_err().contains("0.9 s"));
        let bad = text.replace("start = 2.0", "start = 0.0");
        assert!(
            DaemonConfig::from_toml(&bad)
                .unwrap_err()
                .contains("phases[1].start")
        );
        let bad = text.replace("start = 0.0", "start = 1.0");
        assert!(
            DaemonConfig::from_toml(&bad)
                .unwrap_err()
                .contains("phases[0].start")
        );
        let bad = text.replace("role = \"patient\"", "role = \"patient\"\nrate = 5.0");
        assert!(DaemonConfig::from_toml(&bad).unwrap_err().contains("rate"));
    }

    /// The bug of issue 10: the daemon checked a phase gain's sign by hand and skipped the
    /// core's `|gain| <= 1e5`, so a 2e5 assistive phase was accepted (and then silently not
    /// applied). It is refused on load, naming the key the user wrote.
    #[test]
    fn a_phase_gain_beyond_the_core_limit_is_refused_by_key() {
        let bad = TEXT.replace("gain = 16.0", "gain = 2e5");
        let e = DaemonConfig::from_toml(&bad).unwrap_err();
        assert!(e.contains("phases[1].gain"), "{e}");
        assert!(e.contains("100000"), "{e}");
        let nan = TEXT.replace("gain = 16.0", "gain = nan");
        let e = DaemonConfig::from_toml(&nan).unwrap_err();
        assert!(
            e.contains("phases[1].gain") && e.contains("must be finite"),
            "{e}"
        );
    }

    #[test]
    fn a_file_without_controller_or_network_gets_the_documented_defaults() {
        let c = DaemonConfig::from_toml("session = \"d\"\nrole = \"therapist\"\n").unwrap();
        assert_eq!(c.controller, default_controller());
        assert_eq!(c.rate, 1000.0);
        assert!(c.phases.is_empty());
        let link = c.link().unwrap();
        assert_eq!(link.delay.max(), 0.0);
        match c.stabiliser().unwrap() {
            StabiliserConfig::Mtdpc(m) => assert_eq!(m.dt(), 1e-3),
            other => panic!("{other:?}"),
        }
        // What `telerehab session` writes for a daemon reads back identically.
        let full = DaemonConfig::from_toml(TEXT).unwrap();
        let back = DaemonConfig::from_toml(&toml::to_string(&full).unwrap()).unwrap();
        assert_eq!(back, full);
    }
}
