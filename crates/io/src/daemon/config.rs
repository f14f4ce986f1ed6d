//! The daemon's TOML configuration: role, loop rate, controller and its parameters (from
//! telerehab-core), the therapy phases, the watchdog and the network emulation. Checked on
//! load; errors name the key.

use serde::{Deserialize, Serialize};

use telerehab_core::passivity::{MtdpcConfig, StabiliserConfig, StabilizerLimits, TdpcConfig};

use super::axes::DAEMON_MAX_DOF;
use super::netem::NetworkConfig;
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

/// Patient-side controller.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ControllerKind {
    /// Modulated TDPC (seed 000, sec. VI).
    Mtdpc,
    /// One-port TDPC.
    Tdpc,
    /// No stabiliser: the received force passes (transparent two-channel).
    None,
}

/// Patient-side controller parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControllerConfig {
    /// Controller kind.
    pub kind: ControllerKind,
    /// EOP of the relaxed limb xi_p (N*s/m).
    pub xi_p: f64,
    /// Stability margin xi_r (N*s/m).
    pub xi_r: f64,
    /// Forgetting factor Gamma_w.
    pub gamma_w: f64,
    /// Force saturation (N); 0 = none.
    pub max_force: f64,
}

impl Default for ControllerConfig {
    fn default() -> Self {
        Self {
            kind: ControllerKind::Mtdpc,
            xi_p: 8.05,
            xi_r: 1.05,
            gamma_w: 0.7,
            max_force: 30.0,
        }
    }
}

impl ControllerConfig {
    /// The core configuration of this controller at loop rate `rate_hz` (the loop owns the
    /// sample period); errors name the key (`controller.xi_p: ...`).
    pub fn law(&self, rate_hz: f64) -> Result<StabiliserConfig, String> {
        if !self.max_force.is_finite() || self.max_force < 0.0 {
            return Err("controller.max_force must be finite and >= 0 (0 = none)".into());
        }
        let dt = 1.0 / rate_hz;
        let max_force = (self.max_force > 0.0).then_some(self.max_force);
        let named = |e: telerehab_core::ConfigError| format!("controller.{}: {e}", e.parameter());
        Ok(match self.kind {
            ControllerKind::Mtdpc => StabiliserConfig::Mtdpc(
                MtdpcConfig::new(dt, self.xi_p, self.xi_r, self.gamma_w)
                    .and_then(|m| m.with_limits(StabilizerLimits::new(max_force, None)?))
                    .map_err(named)?,
            ),
            ControllerKind::Tdpc => StabiliserConfig::Tdpc(
                TdpcConfig::new(dt)
                    .and_then(|t| t.with_gamma_w(self.gamma_w))
                    .and_then(|t| t.with_limits(StabilizerLimits::new(max_force, None)?))
                    .map_err(named)?,
            ),
            ControllerKind::None => StabiliserConfig::none(max_force).map_err(named)?,
        })
    }
}

/// Therapy of one phase.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PhaseMode {
    /// No therapy.
    None,
    /// Resistive therapy (gain <= 0).
    Resistive,
    /// Power-assistive therapy (gain >= 0).
    PowerAssistive,
}

/// One therapy phase, from `start_s` (session time) to the next phase.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Phase {
    /// Name in summaries.
    pub name: String,
    /// Start (s, session time).
    pub start_s: f64,
    /// Mode.
    pub mode: PhaseMode,
    /// Gain D_th (N*s/m).
    pub gain: f64,
}

/// Largest number of phases.
pub const MAX_PHASES: usize = 16;

/// The daemon configuration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DaemonConfig {
    /// Session name (services live under `telerehab/<session>/`).
    pub session: String,
    /// Role.
    pub role: Role,
    /// Loop rate (Hz).
    #[serde(default = "default_rate")]
    pub rate_hz: f64,
    /// Degrees of freedom used: Cartesian axes x (1), x, y (2) or x, y, z (3), at most
    /// [`DAEMON_MAX_DOF`]. Must equal the `dof` the device publishes: a device state with
    /// another `dof` stops the daemon with an error naming `dof` (see [`super::run`]).
    #[serde(default = "default_dof")]
    pub dof: u32,
    /// Session time origin (ns, `CLOCK_MONOTONIC`); 0 = the daemon's own start.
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
    /// Patient-side controller.
    #[serde(default)]
    pub controller: ControllerConfig,
    /// Therapy phases (both sites: the therapist runs them, the patient reports per phase).
    #[serde(default, rename = "phase")]
    pub phases: Vec<Phase>,
    /// Watchdog.
    #[serde(default)]
    pub watchdog: WatchdogConfig,
    /// Emulated network on the packets this site receives.
    #[serde(default)]
    pub network: NetworkConfig,
    /// Where to write the stats JSON on exit.
    #[serde(default)]
    pub stats_path: Option<String>,
}

/// A session or site name: non-empty `[A-Za-z0-9_-]` (it becomes part of service names).
fn check_name(key: &str, v: &str) -> Result<(), String> {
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

impl DaemonConfig {
    /// Parses and checks a TOML text; errors name the key.
    pub fn from_toml(text: &str) -> Result<Self, String> {
        let cfg: DaemonConfig = crate::toml_file::parse(text)?;
        cfg.validate()?;
        Ok(cfg)
    }

    /// Whether the site has a device (default: the patient has one, the therapist not).
    pub fn has_device(&self) -> bool {
        self.has_device.unwrap_or(self.role == Role::Patient)
    }

    /// Checks every field, naming the bad one.
    pub fn validate(&self) -> Result<(), String> {
        check_name("session", &self.session)?;
        if !self.rate_hz.is_finite() || !(10.0..=10_000.0).contains(&self.rate_hz) {
            return Err("rate_hz must be in [10, 10000]".into());
        }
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
        if self.phases.len() > MAX_PHASES {
            return Err(format!("phase: at most {MAX_PHASES} phases"));
        }
        for (i, p) in self.phases.iter().enumerate() {
            if !p.start_s.is_finite() {
                return Err(format!("phase[{i}].start_s must be finite"));
            }
            if i > 0 && p.start_s < self.phases[i - 1].start_s {
                return Err(format!(
                    "phase[{i}].start_s must not precede the previous phase"
                ));
            }
            let ok = match p.mode {
                PhaseMode::None => p.gain.is_finite(),
                PhaseMode::Resistive => p.gain.is_finite() && p.gain <= 0.0,
                PhaseMode::PowerAssistive => p.gain.is_finite() && p.gain >= 0.0,
            };
            if !ok {
                return Err(format!("phase[{i}].gain has the wrong sign for its mode"));
            }
        }
        self.controller.law(self.rate_hz)?;
        self.watchdog.validate()?;
        self.network.validate()?;
        Ok(())
    }

    /// The phase index at session time `t` (0 before the first phase).
    pub fn phase_at(&self, t: f64) -> usize {
        let mut idx = 0;
        for (i, p) in self.phases.iter().enumerate() {
            if t >= p.start_s {
                idx = i;
            }
        }
        idx
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_a_daemon_file_and_names_bad_keys() {
        let text = r#"
session = "t1"
role = "patient"
[controller]
kind = "mtdpc"
xi_p = 8.05
[[phase]]
name = "rest"
start_s = 0.0
mode = "none"
gain = 0.0
[[phase]]
name = "pat"
start_s = 2.0
mode = "power_assistive"
gain = 16.0
[network]
delay_ms = 80.0
delay_amplitude_ms = 10.0
"#;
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
        let bad = text.replace("delay_ms = 80.0", "delay_mss = 80.0");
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
                .contains("phase[1].gain")
        );
    }
}
