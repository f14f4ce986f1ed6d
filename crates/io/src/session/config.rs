//! The session file: what `telerehab session` runs. Checked on load; errors name the key.

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use crate::daemon::config::{ControllerConfig, DaemonConfig, Phase, Role};
use crate::daemon::netem::NetworkConfig;
use crate::daemon::watchdog::WatchdogConfig;

/// The shipped default session (`telerehab session --sim`): the 1-DOF LTI plant of seed
/// 000 Table I under M-TDPC, a virtual therapist that rests, resists (D_th = -16) and
/// assists strongly (D_th = 16), and the paper's delay 80 + 10 sin(pi t / 4) ms each way.
pub const DEFAULT_SESSION: &str = r#"# telerehab session: simulated M-TDPC therapy (seed 000, Table I).
[session]
name = "sim"
duration_s = 30.0
out_dir = "out/session"
rate_hz = 1000.0
robot = "lti1"         # lti1, handle1 (1 DOF), planar2 (2: x, y), phantom3 (3: x, y, z)
# dof = 1              # optional: the daemons' DOF, default (and must equal) the robot's
logger = true

[[phase]]
name = "rest"
start_s = 0.0
mode = "none"
gain = 0.0

[[phase]]
name = "resistive"
start_s = 5.0
mode = "resistive"
gain = -16.0

[[phase]]
name = "assistive"
start_s = 17.5
mode = "power_assistive"
gain = 16.0

[patient.controller]
kind = "mtdpc"
xi_p = 8.05
xi_r = 1.05
gamma_w = 0.7
max_force = 30.0

[patient.watchdog]
device_timeout_ms = 5.0
peer_timeout_ms = 50.0
ramp_ms = 10.0

[patient.network]
delay_ms = 80.0
delay_amplitude_ms = 10.0
delay_period_s = 8.0

[therapist.network]
delay_ms = 80.0
delay_amplitude_ms = 10.0
delay_period_s = 8.0
"#;

/// `[session]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SessionSection {
    /// Session name: services live under `telerehab/<name>/`.
    pub name: String,
    /// Duration (s).
    #[serde(default = "default_duration")]
    pub duration_s: f64,
    /// Output directory (log, stats, per-process configs and logs).
    #[serde(default = "default_out")]
    pub out_dir: PathBuf,
    /// Loop rate of devices and daemons (Hz).
    #[serde(default = "default_rate")]
    pub rate_hz: f64,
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
}

fn default_duration() -> f64 {
    30.0
}
fn default_out() -> PathBuf {
    PathBuf::from("out/session")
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
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SiteSection {
    /// Controller (patient site).
    #[serde(default)]
    pub controller: ControllerConfig,
    /// Watchdog.
    #[serde(default)]
    pub watchdog: WatchdogConfig,
    /// Network emulation on what this site receives.
    #[serde(default)]
    pub network: NetworkConfig,
}

/// A session file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SessionConfig {
    /// `[session]`.
    pub session: SessionSection,
    /// `[[phase]]`.
    #[serde(default, rename = "phase")]
    pub phases: Vec<Phase>,
    /// `[patient]`.
    #[serde(default)]
    pub patient: SiteSection,
    /// `[therapist]`.
    #[serde(default)]
    pub therapist: SiteSection,
}

impl SessionConfig {
    /// Parses and checks a session file; errors name the key.
    pub fn from_toml(text: &str) -> Result<Self, String> {
        let cfg: SessionConfig = crate::toml_file::parse(text)?;
        cfg.validate()?;
        Ok(cfg)
    }

    /// The shipped default.
    pub fn default_sim() -> Self {
        Self::from_toml(DEFAULT_SESSION).expect("the shipped session file is valid")
    }

    /// Checks the session (and both daemons' configurations).
    pub fn validate(&self) -> Result<(), String> {
        let s = &self.session;
        if !s.duration_s.is_finite() || s.duration_s <= 0.0 || s.duration_s > 86_400.0 {
            return Err("session.duration_s must be in (0, 86400]".into());
        }
        let robot_dof =
            crate::device::dof_of(&s.robot).map_err(|e| format!("session.robot: {e}"))?;
        if let Some(d) = s.dof
            && d != robot_dof
        {
            return Err(format!(
                "session.dof = {d} does not match session.robot = \"{}\" ({robot_dof} DOF); \
                 omit session.dof to use the robot's",
                s.robot
            ));
        }
        self.daemon(Role::Patient, 0)
            .validate()
            .map_err(|e| format!("patient: {e}"))?;
        self.daemon(Role::Therapist, 0)
            .validate()
            .map_err(|e| format!("therapist: {e}"))?;
        Ok(())
    }

    /// The daemons' `dof`: `session.dof`, else the robot's (1 for an unknown robot, which
    /// [`Self::validate`] refuses).
    pub fn dof(&self) -> u32 {
        self.session
            .dof
            .unwrap_or_else(|| crate::device::dof_of(&self.session.robot).unwrap_or(1))
    }

    /// The daemon configuration of one site, with session time origin `t0_ns`.
    pub fn daemon(&self, role: Role, t0_ns: u64) -> DaemonConfig {
        let site = match role {
            Role::Patient => &self.patient,
            Role::Therapist => &self.therapist,
        };
        DaemonConfig {
            session: self.session.name.clone(),
            role,
            rate_hz: self.session.rate_hz,
            dof: self.dof(),
            t0_ns,
            has_device: Some(role == Role::Patient),
            device_site: None,
            peer_site: None,
            controller: site.controller,
            phases: self.phases.clone(),
            watchdog: site.watchdog,
            network: site.network,
            stats_path: None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shipped_session_is_valid_and_bad_keys_are_named() {
        let c = SessionConfig::default_sim();
        assert_eq!(c.phases.len(), 3);
        assert_eq!(c.patient.network.delay_ms, 80.0);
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
        let bad = DEFAULT_SESSION.replace("duration_s = 30.0", "duration = 30.0");
        assert!(
            SessionConfig::from_toml(&bad)
                .unwrap_err()
                .contains("session")
        );
    }
}
