//! The validated assist-as-needed scenario of \[aan\] sec. 6: experiment `"aan"`.
//!
//! One scenario holds the common set-up (target circle, spring patient, therapist, scaling,
//! disturbances, gains, metric windows) and a list of runs, each with its reference model
//! `(k, c, m)`, mapping and optional overrides (no disturbance, no adaptation, exact model,
//! safeguards off, the Lyapunov configuration). The session runs in `runner/aan.rs`; the
//! reports and acceptance lines are in `reproductions/aan.rs`. Every chosen value is commented
//! in the shipped files `crates/sim/scenarios/aan-*.toml`.

use serde::Deserialize;

use super::check;
use crate::SimError;

/// Which analysis a reproduction applies to the runs (`analysis` key).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AanAnalysis {
    /// Generic metrics of every run (`telerehab run`).
    Generic,
    /// `aan-levels`.
    Levels,
    /// `aan-nt-mapping`.
    NtMapping,
    /// `aan-tremor`.
    Tremor,
    /// `aan-adaptive-robustness`.
    AdaptiveRobustness,
}

/// How the slave shows the deviation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AanMapping {
    /// Cartesian (\[aan\] sec. 2.5.1).
    Cartesian,
    /// Normal-tangential (\[aan\] sec. 2.5.2).
    NormalTangential,
}

/// Direction of travel of the target.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AanDirection {
    /// Counter-clockwise.
    CounterClockwise,
    /// Clockwise.
    Clockwise,
}

/// The circle target (master frame).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AanTarget {
    /// Centre (m, planar2's base frame).
    pub centre: [f64; 2],
    /// Radius (m).
    pub radius: f64,
    /// Speed after the ramp (m/s).
    pub speed: f64,
    /// Start angle (rad).
    pub start_angle: f64,
    /// Direction.
    pub direction: AanDirection,
    /// Speed ramp (s).
    pub ramp: f64,
}

/// The spring patient (and optional tremor).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AanPatient {
    /// Total isotropic stiffness toward the circle's centre (N/m).
    pub stiffness: f64,
    /// Damping (N s/m).
    pub damping: f64,
    /// Number of zero-rest-length springs sharing the stiffness.
    pub springs: usize,
    /// Radius of the anchors' ring (m).
    pub anchor_radius: f64,
    /// Tremor force amplitude (N); used by the runs with `tremor = true`.
    pub tremor_amplitude: f64,
    /// Tremor frequency (Hz, 3-6).
    pub tremor_frequency: f64,
    /// Tremor direction (degrees from +x).
    pub tremor_angle_deg: f64,
}

/// The therapist's guiding hand on the slave.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AanTherapist {
    /// Time the therapist starts to act (s).
    pub start: f64,
    /// Ramp of the force (s).
    pub ramp: f64,
    /// Position gain toward the slave's origin (N/m).
    pub kp: f64,
    /// Integral gain (N/(m s)).
    pub ki: f64,
    /// Damping (N s/m).
    pub b: f64,
    /// First-order lag of the hand (s).
    pub lag: f64,
}

/// Gains of both controllers and the model error.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AanControl {
    /// Relative error of the controllers' initial parameter estimates (alternating signs).
    pub model_error: f64,
    /// Surface gain b1 (1/s), both robots.
    pub b1: f64,
    /// Surface integral gain b2 (1/s^2), both robots.
    pub b2: f64,
    /// b3 of the master (1/s).
    pub b3_master: f64,
    /// b3 of the slave (1/s).
    pub b3_slave: f64,
    /// Psi of the master (diagonal, every entry).
    pub psi_master: f64,
    /// Psi of the slave.
    pub psi_slave: f64,
    /// rho of the master (N s/m).
    pub rho_master: f64,
    /// rho of the slave.
    pub rho_slave: f64,
    /// gamma_0 of the master (N).
    pub gamma0_master: f64,
    /// gamma_0 of the slave (N).
    pub gamma0_slave: f64,
    /// Cap of the master's robust gain (N).
    pub gamma_max_master: f64,
    /// Cap of the slave's robust gain (N).
    pub gamma_max_slave: f64,
    /// Slope of tanh (s/m).
    pub beta_tanh: f64,
    /// Lower box ratio of the estimates.
    pub box_lo: f64,
    /// Upper box ratio.
    pub box_hi: f64,
}

/// Metric windows `[start, end)` (s).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AanWindows {
    /// Before the therapist.
    pub pre: [f64; 2],
    /// After the therapist acted.
    pub post: [f64; 2],
    /// Start of the run (tracking).
    pub early: [f64; 2],
    /// End of the run (tracking).
    pub late: [f64; 2],
    /// Tremor amplitude before the therapist.
    pub tremor_pre: [f64; 2],
    /// Tremor amplitude after.
    pub tremor_post: [f64; 2],
}

/// One run.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AanRun {
    /// Name (a report key).
    pub name: String,
    /// Reference stiffness k_des (N/m).
    pub k: f64,
    /// Reference damping c_des (N s/m).
    pub c: f64,
    /// Reference mass m_des (kg).
    pub m: f64,
    /// Mapping.
    pub mapping: AanMapping,
    /// Patient tremor on (default false).
    #[serde(default)]
    pub tremor: bool,
    /// Disturbances on (default true).
    #[serde(default = "yes")]
    pub disturbance: bool,
    /// Adaptation on (default true; false: Psi = 0, rho = 0).
    #[serde(default = "yes")]
    pub adaptation: bool,
    /// Safeguards on (default true).
    #[serde(default = "yes")]
    pub safeguards: bool,
    /// Model error override (default: the control table's).
    #[serde(default)]
    pub model_error: Option<f64>,
    /// Duration override (s).
    #[serde(default)]
    pub duration: Option<f64>,
    /// Therapist on (default true).
    #[serde(default = "yes")]
    pub therapist: bool,
    /// Lyapunov configuration: rho = 0 and no projection on both robots, no disturbance.
    #[serde(default)]
    pub lyapunov: bool,
    /// A named wrong implementation injected into this run (tests only; never read from a
    /// scenario file).
    #[serde(skip)]
    pub wrong: Option<AanWrong>,
}

/// The wrong implementations of \[aan\]'s specification's bug table, injected by the runner
/// (tests only) to show that the acceptance lines catch them.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AanWrong {
    /// `+alpha_f f_th` in eq. (2): the master gets the therapist's force negated.
    TherapistSign,
    /// No `-f_pa` feed-forward in eq. (9): the master's torque gets `J^T f_pa` back.
    NoPatientFeedForward,
    /// Eq. (20) with its sign flipped on both robots (needs telerehab-core's
    /// `wrong-implementations` feature, which the simulator's tests turn on).
    AdaptationSign,
    /// The N-T slave without the frame-rotation terms: its target frame has `Om = Om_dot = 0`.
    NoFrameRotation,
    /// The N-T force not mapped: the Cartesian `f_th` enters eq. (2) (the master gets
    /// `T^T f_th`, which its `T` turns back into `f_th`).
    UnmappedForce,
    /// No eq. (11): the slave's desired acceleration without the master's (`e_dd = 0`).
    NoMasterAcceleration,
}

fn yes() -> bool {
    true
}

/// A validated `aan` scenario.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AanScenario {
    /// `"aan"`.
    pub experiment: String,
    /// Name.
    pub name: String,
    /// One line.
    pub description: String,
    /// Which analysis.
    pub analysis: AanAnalysis,
    /// Physics and controller step (s).
    pub dt: f64,
    /// Run length (s).
    pub duration: f64,
    /// Seed (sensor noise).
    pub seed: u64,
    /// Seed of the disturbances' phases (optional; default none: the phases 0, 1, 0, 2 rad of
    /// the specification, the same in every run). With a seed, each of the four sinusoids of
    /// `u_m` and `u_s` gets its own phase, uniform in [0, 2 pi); amplitudes, offsets and
    /// frequencies stay as they are, so the bounds do not change. For studies of how a metric
    /// depends on the disturbance (crates/sim/tests/aan_level3_late_early.rs).
    #[serde(default)]
    pub disturbance_seed: Option<u64>,
    /// Force scale alpha_f (1).
    pub alpha_f: f64,
    /// Position scale alpha_x (1).
    pub alpha_x: f64,
    /// F/T sensor noise (N, 0 = ideal).
    pub sensor_noise: f64,
    /// Target.
    pub target: AanTarget,
    /// Patient.
    pub patient: AanPatient,
    /// Therapist.
    pub therapist: AanTherapist,
    /// Control.
    pub control: AanControl,
    /// Windows.
    pub windows: AanWindows,
    /// Runs.
    pub runs: Vec<AanRun>,
}

fn window(key: &str, w: [f64; 2], end: f64) -> Result<(), SimError> {
    check(&format!("{key}[0]"), w[0], 0.0, end)?;
    check(&format!("{key}[1]"), w[1], w[0], 1e6)?;
    Ok(())
}

impl AanScenario {
    /// Checks every value; errors name the key.
    pub fn validate(&self) -> Result<(), SimError> {
        check("dt", self.dt, 1e-5, 0.01)?;
        check("duration", self.duration, self.dt, 1e4)?;
        check("alpha_f", self.alpha_f, 1e-3, 1e3)?;
        check("alpha_x", self.alpha_x, 1e-3, 1e3)?;
        check("sensor_noise", self.sensor_noise, 0.0, 10.0)?;
        let t = &self.target;
        check("target.centre[0]", t.centre[0], -1.0, 1.0)?;
        check("target.centre[1]", t.centre[1], -1.0, 1.0)?;
        check("target.radius", t.radius, 1e-3, 0.3)?;
        check("target.speed", t.speed, 0.0, 1.0)?;
        check("target.start_angle", t.start_angle, -10.0, 10.0)?;
        check("target.ramp", t.ramp, 0.0, 100.0)?;
        let p = &self.patient;
        check("patient.stiffness", p.stiffness, 0.0, 1e4)?;
        check("patient.damping", p.damping, 0.0, 1e3)?;
        check("patient.springs", p.springs as f64, 2.0, 64.0)?;
        check("patient.anchor_radius", p.anchor_radius, 1e-3, 10.0)?;
        check("patient.tremor_amplitude", p.tremor_amplitude, 0.0, 50.0)?;
        check("patient.tremor_frequency", p.tremor_frequency, 3.0, 6.0)?;
        check(
            "patient.tremor_angle_deg",
            p.tremor_angle_deg,
            -360.0,
            360.0,
        )?;
        let h = &self.therapist;
        check("therapist.start", h.start, 0.0, 1e4)?;
        check("therapist.ramp", h.ramp, 0.0, 100.0)?;
        check("therapist.kp", h.kp, 0.0, 1e4)?;
        check("therapist.ki", h.ki, 0.0, 1e4)?;
        check("therapist.b", h.b, 0.0, 1e3)?;
        check("therapist.lag", h.lag, 1e-3, 10.0)?;
        check("control.model_error", self.control.model_error, 0.0, 0.9)?;
        let w = &self.windows;
        let end = self.duration;
        window("windows.pre", w.pre, end)?;
        window("windows.post", w.post, end)?;
        window("windows.early", w.early, end)?;
        window("windows.late", w.late, end)?;
        window("windows.tremor_pre", w.tremor_pre, end)?;
        window("windows.tremor_post", w.tremor_post, end)?;
        if self.runs.is_empty() {
            return Err(SimError::scenario("runs", "at least one run"));
        }
        super::check_unique_names(
            self.runs.iter().map(|r| r.name.as_str()),
            "runs",
            "duplicate run name",
        )?;
        for (i, r) in self.runs.iter().enumerate() {
            let k = format!("runs[{i}]");
            check(&format!("{k}.k"), r.k, 1e-3, 1e6)?;
            check(&format!("{k}.c"), r.c, 1e-3, 1e6)?;
            check(&format!("{k}.m"), r.m, 1e-4, 1e6)?;
            if let Some(e) = r.model_error {
                check(&format!("{k}.model_error"), e, 0.0, 0.9)?;
            }
            if let Some(d) = r.duration {
                check(&format!("{k}.duration"), d, self.dt, self.duration)?;
            }
        }
        // the gains are checked by the core's configurations when the run is built
        Ok(())
    }
}

/// Parses an `aan` scenario (`experiment = "aan"`) from its TOML value.
pub(crate) fn from_value(value: toml::Value) -> Result<AanScenario, SimError> {
    let s: AanScenario = super::deserialize(value)?;
    s.validate()?;
    Ok(s)
}
