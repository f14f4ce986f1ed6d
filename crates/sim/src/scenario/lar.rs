//! The \[lar\] learn-and-replay scenarios (`experiment = "lar"`): the DFR teleoperator of
//! Table I (1-DOF) and sec. V.B (2-DOF), the simulated therapist and patient, the sensors and
//! network, the identifier, and the standalone replay on a robot with stiction.
//!
//! Every table has the values of the \[lar\] spec (sec. 7) as defaults, so a file states only
//! what it changes; the shipped files state them all, with their reasons. Unknown keys are
//! errors.

use serde::Deserialize;

use super::check;
use crate::SimError;

/// Which of the four reproductions the file describes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LarStudy {
    /// `lar-displayed-impedance`: Z_d in both readings against the simulated teleoperator.
    DisplayedImpedance,
    /// `lar-1dof`: interactive phase and identification.
    OneDof,
    /// `lar-replay`: standalone phase with the disturbance observer.
    Replay,
    /// `lar-2dof`: the 2-DOF peg-in-hole sessions, identification per axis and replay.
    TwoDof,
}

/// The 2-DOF study (sec. V.B): therapist per axis, peg-in-hole pushes, the NDOB gains.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LarTwoDof {
    /// Therapist X `[M, B, K]` (kg, N s/m, N/m).
    pub therapist_x: [f64; 3],
    /// Therapist Y `[M, B, K]`.
    pub therapist_y: [f64; 3],
    /// One seed per session.
    pub seeds: Vec<u64>,
    /// Session length (s).
    pub duration: f64,
    /// Task period (s): three Y wiggles 1.1 s apart, then an X push at `x_push_at`.
    pub task_period: f64,
    /// First task start (s).
    pub first: f64,
    /// Y wiggle peak force range (N); signs alternate.
    pub y_force: [f64; 2],
    /// Y wiggle hold range (s).
    pub y_hold: [f64; 2],
    /// Y wiggle fall range (s).
    pub y_fall: [f64; 2],
    /// Time of the X push within a task (s).
    pub x_push_at: f64,
    /// X push peak force range (N).
    pub x_force: [f64; 2],
    /// NDOB `(zeta, beta, sigma2)` of the replay.
    pub ndob: [f64; 3],
    /// Replay push seed.
    pub replay_seed: u64,
    /// Replay length (s).
    pub replay_duration: f64,
    /// Amplitude (N) of a tremor `a sin(2 pi f t)` added to the patient's force on both axes
    /// in the sessions and the replay (sec. V.C; 0: none).
    pub tremor_amplitude: f64,
    /// Tremor frequency `f` (Hz).
    pub tremor_hz: f64,
}

impl Default for LarTwoDof {
    fn default() -> Self {
        Self {
            therapist_x: [3.379, 25.15, 980.552],
            therapist_y: [0.518, 12.96, 112.617],
            seeds: vec![21, 22, 23],
            duration: 61.0,
            task_period: 5.5,
            first: 1.0,
            y_force: [5.0, 10.0],
            y_hold: [0.1, 0.3],
            y_fall: [0.15, 0.3],
            x_push_at: 3.2,
            x_force: [15.0, 30.0],
            ndob: [10.0, 50.0, 10.0],
            replay_seed: 31,
            replay_duration: 40.0,
            tremor_amplitude: 0.0,
            tremor_hz: 3.0,
        }
    }
}

/// The 1-DOF teleoperator (Table I; `K_p`, `K_v` with the units that name them).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LarTeleop {
    /// Master lever `l_m` (m).
    pub l_m: f64,
    /// Slave lever `l_s` (m).
    pub l_s: f64,
    /// Master inertia `M_m` (kg m^2).
    pub m_m: f64,
    /// Slave inertia `M_s` (kg m^2).
    pub m_s: f64,
    /// Slave damping `B_s` (N m s/rad).
    pub b_s: f64,
    /// Force-reflection gain `K_f`.
    pub k_f: f64,
    /// Slave position gain `K_p` (N m/rad).
    pub k_p: f64,
    /// Slave velocity gain `K_v` (N m s/rad).
    pub k_v: f64,
    /// Sample period of sensing, control and network (s).
    pub dt: f64,
    /// Network delay each way (samples).
    pub delay: usize,
    /// Physics substeps per sample.
    pub substeps: usize,
}

impl Default for LarTeleop {
    fn default() -> Self {
        Self {
            l_m: 0.2667,
            l_s: 0.2667,
            m_m: 0.052,
            m_s: 0.086,
            b_s: 7.92,
            k_f: 0.5,
            k_p: 1285.03,
            k_v: 36.72,
            dt: 1e-3,
            delay: 1,
            substeps: 10,
        }
    }
}

/// The simulated therapist's arm (diagonal, LTI, rigidly on the handle) and voluntary force.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LarTherapist {
    /// Mass (kg).
    pub m: f64,
    /// Damping (N s/m).
    pub b: f64,
    /// Stiffness (N/m).
    pub k: f64,
    /// RMS of the voluntary force (N): white noise through a 2nd-order low-pass.
    pub voluntary_rms: f64,
    /// Cut-off of that low-pass (Hz).
    pub voluntary_fc: f64,
}

impl Default for LarTherapist {
    fn default() -> Self {
        Self {
            m: 1.92,
            b: 55.54,
            k: 1454.52,
            voluntary_rms: 0.3,
            voluntary_fc: 0.5,
        }
    }
}

/// The patient's hand on the plate (outside the force sensor) and the push profile.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LarPatient {
    /// Hand mass (kg).
    pub m: f64,
    /// Hand damping (N s/m).
    pub b: f64,
    /// Raised-cosine rise time range (s).
    pub rise: [f64; 2],
    /// Hold time range (s).
    pub hold: [f64; 2],
    /// Fall time range (s).
    pub fall: [f64; 2],
    /// Peak force range (N).
    pub force: [f64; 2],
    /// Time between push onsets (s).
    pub gap: [f64; 2],
    /// First onset (s).
    pub first: [f64; 2],
}

impl Default for LarPatient {
    fn default() -> Self {
        Self {
            m: 0.5,
            b: 5.0,
            rise: [0.08, 0.20],
            hold: [0.2, 0.6],
            fall: [0.2, 0.4],
            force: [15.0, 35.0],
            gap: [2.1, 2.9],
            first: [1.0, 1.5],
        }
    }
}

/// Sensors.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LarSensors {
    /// White noise of both force sensors (N, SD).
    pub force_noise: f64,
    /// Encoder counts per revolution (both sides); 0: no quantisation.
    pub encoder_counts: f64,
}

impl Default for LarSensors {
    fn default() -> Self {
        Self {
            force_noise: 0.1,
            encoder_counts: 1048576.0,
        }
    }
}

/// The identifier (\[lar\] sec. III with the spec's choices).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LarIdent {
    /// Pre-filter cut-off (Hz); 0: none.
    pub fc: f64,
    /// Onset power threshold (W).
    pub p_on: f64,
    /// Onset minimum run energy (J).
    pub e_min: f64,
    /// Onset refractory time (s).
    pub t_ref: f64,
    /// Mean-VAF threshold (%).
    pub vaf_min: f64,
}

impl Default for LarIdent {
    fn default() -> Self {
        Self {
            fc: 20.0,
            p_on: 1e-3,
            e_min: 5e-3,
            t_ref: 1.0,
            vaf_min: 95.0,
        }
    }
}

/// The interactive sessions.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LarSessions {
    /// One seed per session.
    pub seeds: Vec<u64>,
    /// Session length (s).
    pub duration: f64,
}

impl Default for LarSessions {
    fn default() -> Self {
        Self {
            seeds: vec![1, 2, 3],
            duration: 60.0,
        }
    }
}

/// The standalone replay (sec. IV.A, V.A; spec sec. 6.5).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LarReplay {
    /// Seed of the push profile.
    pub seed: u64,
    /// Length (s).
    pub duration: f64,
    /// Model inertia `M^_s` of the law (kg m^2).
    pub m_hat: f64,
    /// NDOB convergence rate `beta` (1/s).
    pub beta: f64,
    /// NDOB `zeta` (bound of `||dM^/dt||`).
    pub zeta: f64,
    /// Stiction `F_s` (N m).
    pub f_s: f64,
    /// Coulomb friction `F_c` (N m).
    pub f_c: f64,
    /// Stribeck velocity (rad/s).
    pub v_s: f64,
    /// Physics substeps per 1 ms sample.
    pub substeps: usize,
    /// Fallback damping of the law (N m s/rad).
    pub fallback_damping: f64,
}

impl Default for LarReplay {
    fn default() -> Self {
        Self {
            seed: 11,
            duration: 40.0,
            m_hat: 0.15,
            beta: 1050.0,
            zeta: 0.0,
            f_s: 9.0,
            f_c: 6.0,
            v_s: 0.05,
            substeps: 5,
            fallback_damping: 1.0,
        }
    }
}

/// A validated \[lar\] scenario.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LarScenario {
    /// Always `"lar"`.
    pub experiment: String,
    /// Name.
    pub name: String,
    /// One line for listings.
    #[serde(default)]
    pub description: String,
    /// Which reproduction.
    pub study: LarStudy,
    /// Teleoperator.
    #[serde(default)]
    pub teleop: LarTeleop,
    /// Therapist.
    #[serde(default)]
    pub therapist: LarTherapist,
    /// Patient.
    #[serde(default)]
    pub patient: LarPatient,
    /// Sensors.
    #[serde(default)]
    pub sensors: LarSensors,
    /// Identifier.
    #[serde(default)]
    pub ident: LarIdent,
    /// Sessions.
    #[serde(default)]
    pub sessions: LarSessions,
    /// Replay.
    #[serde(default)]
    pub replay: LarReplay,
    /// The 2-DOF study.
    #[serde(default)]
    pub two_dof: LarTwoDof,
}

fn range(key: &str, r: [f64; 2], min: f64, max: f64) -> Result<(), SimError> {
    check(&format!("{key}[0]"), r[0], min, max)?;
    check(&format!("{key}[1]"), r[1], r[0], max)?;
    Ok(())
}

impl LarScenario {
    /// Checks every number; errors name the key.
    pub fn validated(self) -> Result<Self, SimError> {
        let t = &self.teleop;
        check("teleop.l_m", t.l_m, 1e-3, 10.0)?;
        check("teleop.l_s", t.l_s, 1e-3, 10.0)?;
        check("teleop.m_m", t.m_m, 1e-6, 1e3)?;
        check("teleop.m_s", t.m_s, 1e-6, 1e3)?;
        check("teleop.b_s", t.b_s, 0.0, 1e4)?;
        check("teleop.k_f", t.k_f, 0.0, 1e3)?;
        check("teleop.k_p", t.k_p, 0.0, 1e7)?;
        check("teleop.k_v", t.k_v, 0.0, 1e6)?;
        check("teleop.dt", t.dt, 1e-5, 0.1)?;
        check("teleop.delay", t.delay as f64, 0.0, 1000.0)?;
        check("teleop.substeps", t.substeps as f64, 1.0, 1000.0)?;
        let h = &self.therapist;
        check("therapist.m", h.m, 1e-3, 1e3)?;
        check("therapist.b", h.b, 0.0, 1e5)?;
        check("therapist.k", h.k, 0.0, 1e6)?;
        check("therapist.voluntary_rms", h.voluntary_rms, 0.0, 100.0)?;
        check("therapist.voluntary_fc", h.voluntary_fc, 1e-3, 100.0)?;
        let p = &self.patient;
        check("patient.m", p.m, 0.0, 100.0)?;
        check("patient.b", p.b, 0.0, 1e4)?;
        range("patient.rise", p.rise, 1e-3, 10.0)?;
        range("patient.hold", p.hold, 0.0, 10.0)?;
        range("patient.fall", p.fall, 1e-3, 10.0)?;
        range("patient.force", p.force, -1e3, 1e3)?;
        range("patient.gap", p.gap, 1e-2, 100.0)?;
        range("patient.first", p.first, 0.0, 100.0)?;
        check("sensors.force_noise", self.sensors.force_noise, 0.0, 100.0)?;
        check(
            "sensors.encoder_counts",
            self.sensors.encoder_counts,
            0.0,
            1e12,
        )?;
        let i = &self.ident;
        check("ident.fc", i.fc, 0.0, 0.5 / t.dt)?;
        check("ident.p_on", i.p_on, 0.0, 1e3)?;
        check("ident.e_min", i.e_min, 0.0, 1e3)?;
        check("ident.t_ref", i.t_ref, 0.0, 100.0)?;
        check("ident.vaf_min", i.vaf_min, -1e3, 100.0)?;
        if self.sessions.seeds.is_empty() {
            return Err(SimError::scenario(
                "sessions.seeds",
                "needs at least one seed",
            ));
        }
        check("sessions.duration", self.sessions.duration, 2.0, 3600.0)?;
        let r = &self.replay;
        check("replay.duration", r.duration, 1.0, 3600.0)?;
        check("replay.m_hat", r.m_hat, 1e-6, 1e3)?;
        check("replay.beta", r.beta, 1e-3, 1e6)?;
        check("replay.zeta", r.zeta, 0.0, 1e6)?;
        check("replay.f_s", r.f_s, 0.0, 1e3)?;
        check("replay.f_c", r.f_c, 0.0, r.f_s.max(0.0))?;
        check("replay.v_s", r.v_s, 1e-6, 100.0)?;
        check("replay.substeps", r.substeps as f64, 1.0, 1000.0)?;
        check("replay.fallback_damping", r.fallback_damping, 0.0, 1e6)?;
        let d = &self.two_dof;
        for (i, name) in ["m", "b", "k"].iter().enumerate() {
            check(
                &format!("two_dof.therapist_x.{name}"),
                d.therapist_x[i],
                0.0,
                1e6,
            )?;
            check(
                &format!("two_dof.therapist_y.{name}"),
                d.therapist_y[i],
                0.0,
                1e6,
            )?;
        }
        if d.seeds.is_empty() {
            return Err(SimError::scenario(
                "two_dof.seeds",
                "needs at least one seed",
            ));
        }
        check("two_dof.duration", d.duration, 2.0, 3600.0)?;
        check("two_dof.task_period", d.task_period, 0.5, 100.0)?;
        check("two_dof.first", d.first, 0.0, 100.0)?;
        range("two_dof.y_force", d.y_force, 0.0, 1e3)?;
        range("two_dof.y_hold", d.y_hold, 0.0, 10.0)?;
        range("two_dof.y_fall", d.y_fall, 1e-3, 10.0)?;
        check("two_dof.x_push_at", d.x_push_at, 0.0, d.task_period)?;
        range("two_dof.x_force", d.x_force, 0.0, 1e3)?;
        check("two_dof.ndob.zeta", d.ndob[0], 0.0, 1e6)?;
        check("two_dof.ndob.beta", d.ndob[1], 1e-3, 1e6)?;
        check("two_dof.ndob.sigma2", d.ndob[2], 1e-6, 1e6)?;
        check("two_dof.replay_duration", d.replay_duration, 1.0, 3600.0)?;
        check("two_dof.tremor_amplitude", d.tremor_amplitude, 0.0, 100.0)?;
        check("two_dof.tremor_hz", d.tremor_hz, 0.01, 100.0)?;
        Ok(self)
    }
}
