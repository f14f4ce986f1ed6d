//! The trilateral mirror-therapy scenario of \[mirror\] (experiment `"mirror"`): three sites
//! (therapist, functional limb, impaired limb with its GVF) with ideal impedance rendering,
//! two constant delays, the therapist's square as a moving equilibrium point, and what the
//! analysis of each reproduction needs (`kind`: `"til"`, `"gvf"`, `"stability"`).
//!
//! Impedances are written `[M, B, K]` (kg, N s/m, N/m); every entry must be `> 0`
//! (\[mirror\] eq. 16). The session runs in `runner/mirror.rs`; reports and acceptance lines
//! are in `reproductions/mirror.rs`.

use nalgebra::{Matrix2, Vector2};
use serde::Deserialize;
use telerehab_core::therapy::{DeadZone, Impedance, MirrorMap};

use super::check;
use crate::SimError;

/// Which analysis the scenario feeds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MirrorKind {
    /// Scenario 1 of \[mirror\] (Figs. 8-10): two phases, the PFL relaxed then resisting.
    Til,
    /// Scenario 2 (Figs. 11-13): rising stiffness, spring-array impaired limb.
    Gvf,
    /// The stability conditions (sec. III) against simulation.
    Stability,
}

/// The impaired limb.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PilLimb {
    /// A passive arm `Z_PIL` about the origin.
    Arm(Impedance),
    /// A 2-DOF mass-spring array (spasticity): isotropic mass and damping, anisotropic
    /// stiffness, a rest point.
    SpringArray(SpringArray),
}

/// A 2-DOF mass-spring array: `M a = -B v - K_s (x - rest)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpringArray {
    /// Mass (kg).
    pub mass: f64,
    /// Damping (N s/m), isotropic.
    pub damping: f64,
    /// Eigen-stiffnesses `[k_major, k_minor]` (N/m).
    pub k_eigen: [f64; 2],
    /// Angle of the major axis from x (deg).
    pub angle: f64,
    /// Rest point (m).
    pub rest: Vector2<f64>,
}

impl SpringArray {
    /// `K_s = R(angle) diag(k_major, k_minor) R(angle)^T` (N/m).
    pub fn stiffness(&self) -> Matrix2<f64> {
        let (s, c) = self.angle.to_radians().sin_cos();
        let r = Matrix2::new(c, -s, s, c);
        r * Matrix2::new(self.k_eigen[0], 0.0, 0.0, self.k_eigen[1]) * r.transpose()
    }
}

/// How the GVF stiffness is requested over time (projected onto the bounds by the fixture).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StiffnessProfile {
    /// `mean + amplitude sin(2 pi t / period)` (N/m, s).
    Sine {
        /// Mean (N/m).
        mean: f64,
        /// Amplitude (N/m).
        amplitude: f64,
        /// Period (s).
        period: f64,
    },
    /// `start + (end - start) min(t / rise_time, 1)^2` (N/m, s).
    Rise {
        /// Initial value (N/m).
        start: f64,
        /// Final value (N/m).
        end: f64,
        /// Time to reach it (s).
        rise_time: f64,
    },
}

impl StiffnessProfile {
    /// The request at `t` (s), N/m.
    pub fn at(&self, t: f64) -> f64 {
        match *self {
            StiffnessProfile::Sine {
                mean,
                amplitude,
                period,
            } => mean + amplitude * (2.0 * std::f64::consts::PI * t / period).sin(),
            StiffnessProfile::Rise {
                start,
                end,
                rise_time,
            } => {
                let u = (t / rise_time).min(1.0);
                start + (end - start) * u * u
            }
        }
    }
}

/// The GVF.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GvfSpec {
    /// Dead-zone radius `R_GVF` (m).
    pub radius: f64,
    /// Dead-zone shape.
    pub dead_zone: DeadZone,
    /// Lower stiffness bound (N/m).
    pub kappa_min: f64,
    /// Upper stiffness bound (N/m).
    pub kappa_max: f64,
    /// The requested stiffness over time.
    pub profile: StiffnessProfile,
    /// Gain of the adaptive law for the second run of `mirror-gvf` (N m^-2 s^-1).
    pub adaptive_gamma: Option<f64>,
}

pub use crate::human2d::Square;

/// The stability reproduction's sets and runs.
#[derive(Debug, Clone, PartialEq)]
pub struct StabilitySpec {
    /// The low-damping sets: every local, feedback and coupling damping set to `b` (N s/m).
    pub lowdamp: Vec<f64>,
    /// Round-trip delays at which the roots are counted (s).
    pub rtts: Vec<f64>,
    /// Duration of the scenario-1 simulations (s).
    pub sim_duration: f64,
    /// The short round trip at which the `b = 2` set is simulated again (s).
    pub short_rtt: f64,
    /// Round trips of the reported (not asserted) sweep of the `b = 2` set (s).
    pub rtt_sweep: Vec<f64>,
    /// The spring array of scenario 2 (its eigen-channels are the `nominal_s2` sets).
    pub array: SpringArray,
    /// Stiffness bounds of scenario 2 (N/m).
    pub array_kappa: [f64; 2],
    /// Duration of the GVF-loop runs (s).
    pub gvf_loop_duration: f64,
    /// Initial distance from `x_des` of the GVF-loop runs (m).
    pub gvf_loop_offset: f64,
    /// Total dampings `B_Y` of the GVF-loop runs (N s/m).
    pub gvf_loop_b_y: Vec<f64>,
    /// Stiffness ranges of the GVF-loop runs (N/m).
    pub gvf_loop_kappa: Vec<[f64; 2]>,
    /// Window at the end of a GVF-loop run over which the peak error is taken (s).
    pub gvf_loop_last: f64,
}

/// A validated `mirror` scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct MirrorScenario {
    /// Name.
    pub name: String,
    /// One line.
    pub description: String,
    /// Analysis.
    pub kind: MirrorKind,
    /// Physics and controller step (s).
    pub dt: f64,
    /// Duration (s).
    pub duration: f64,
    /// Delay patient -> therapist (s).
    pub tau1: f64,
    /// Delay therapist -> patient (s).
    pub tau2: f64,
    /// The mirror `beta`.
    pub beta: MirrorMap<2>,
    /// Divergence threshold on `|x_PIL|_1 + |x_T|_1` (m).
    pub diverge_limit: f64,
    /// Therapist's arm `Z_T` about the intended point.
    pub therapist_arm: Impedance,
    /// `Z_th,T`.
    pub therapist_local: Impedance,
    /// `Z_phi,T`.
    pub feedback: Impedance,
    /// `Z_th,PFL`.
    pub pfl_local: Impedance,
    /// `Z_des,PFL`.
    pub pfl_coupling: Impedance,
    /// Functional arm (relaxed).
    pub pfl_arm: Impedance,
    /// Functional arm resisting, from the given time (s).
    pub pfl_resisting: Option<(f64, Impedance)>,
    /// `Z_th,PIL`.
    pub pil_local: Impedance,
    /// Impaired limb.
    pub pil_limb: PilLimb,
    /// The GVF.
    pub gvf: GvfSpec,
    /// The therapist's square.
    pub square: Square,
    /// Analysis windows `[start, end)` (s): the phases (`til`) or the loops (`gvf`).
    pub windows: Vec<[f64; 2]>,
    /// The stability sets and runs (`kind = "stability"`).
    pub stability: Option<StabilitySpec>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawTherapist {
    arm: [f64; 3],
    local: [f64; 3],
    feedback: [f64; 3],
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawFunctional {
    local: [f64; 3],
    coupling: [f64; 3],
    arm: [f64; 3],
    resisting_arm: Option<[f64; 3]>,
    resisting_from: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawArray {
    mass: f64,
    damping: f64,
    k_eigen: [f64; 2],
    angle: f64,
    rest: [f64; 2],
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub(crate) enum RawLimbKind {
    Arm,
    SpringArray,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawImpaired {
    local: [f64; 3],
    limb: RawLimbKind,
    arm: Option<[f64; 3]>,
    spring_array: Option<RawArray>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub(crate) enum RawDeadZone {
    Hard,
    Soft,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub(crate) enum RawProfile {
    Sine,
    Rise,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawGvf {
    radius: f64,
    dead_zone: RawDeadZone,
    kappa_min: f64,
    kappa_max: f64,
    profile: RawProfile,
    mean: Option<f64>,
    amplitude: Option<f64>,
    period: Option<f64>,
    start: Option<f64>,
    end: Option<f64>,
    rise_time: Option<f64>,
    adaptive_gamma: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawGvfLoop {
    duration: f64,
    offset: f64,
    b_y: Vec<f64>,
    kappa: Vec<[f64; 2]>,
    last: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawStability {
    lowdamp: Vec<f64>,
    rtts: Vec<f64>,
    sim_duration: f64,
    short_rtt: f64,
    rtt_sweep: Vec<f64>,
    array: RawArray,
    array_kappa: [f64; 2],
    gvf_loop: RawGvfLoop,
}

/// The `mirror` file schema exactly as written in TOML.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawMirror {
    #[allow(dead_code)]
    experiment: String,
    name: String,
    description: String,
    kind: MirrorKind,
    dt: f64,
    duration: f64,
    tau1: f64,
    tau2: f64,
    beta: [f64; 2],
    diverge_limit: f64,
    therapist: RawTherapist,
    functional: RawFunctional,
    impaired: RawImpaired,
    gvf: RawGvf,
    square: Square,
    windows: Vec<[f64; 2]>,
    stability: Option<RawStability>,
}

fn imp(key: &str, z: [f64; 3]) -> Result<Impedance, SimError> {
    Impedance::mbk(z[0], z[1], z[2]).map_err(SimError::config(key))
}

fn need(key: &str, v: Option<f64>) -> Result<f64, SimError> {
    v.ok_or_else(|| SimError::scenario(key, "missing"))
}

fn array(key: &str, a: &RawArray) -> Result<SpringArray, SimError> {
    check(&format!("{key}.mass"), a.mass, 1e-3, 1e3)?;
    check(&format!("{key}.damping"), a.damping, 0.0, 1e4)?;
    check(&format!("{key}.k_eigen[0]"), a.k_eigen[0], 0.0, 1e5)?;
    check(&format!("{key}.k_eigen[1]"), a.k_eigen[1], 0.0, 1e5)?;
    check(&format!("{key}.angle"), a.angle, -360.0, 360.0)?;
    check(&format!("{key}.rest[0]"), a.rest[0], -1.0, 1.0)?;
    check(&format!("{key}.rest[1]"), a.rest[1], -1.0, 1.0)?;
    Ok(SpringArray {
        mass: a.mass,
        damping: a.damping,
        k_eigen: a.k_eigen,
        angle: a.angle,
        rest: Vector2::new(a.rest[0], a.rest[1]),
    })
}

impl MirrorScenario {
    pub(crate) fn from_raw(raw: RawMirror) -> Result<Self, SimError> {
        check("dt", raw.dt, 1e-5, 0.01)?;
        check("duration", raw.duration, raw.dt, 1e5)?;
        check("tau1", raw.tau1, raw.dt, 10.0)?;
        check("tau2", raw.tau2, raw.dt, 10.0)?;
        check("diverge_limit", raw.diverge_limit, 1e-3, 1e3)?;
        let beta = MirrorMap::new(raw.beta).map_err(|e| {
            SimError::scenario(e.parameter(), "every entry must be exactly -1 or +1")
        })?;
        let f = &raw.functional;
        let pfl_resisting = match (f.resisting_arm, f.resisting_from) {
            (Some(z), Some(t)) => Some((
                check("functional.resisting_from", t, 0.0, raw.duration)?,
                imp("functional.resisting_arm", z)?,
            )),
            (None, None) => None,
            (Some(_), None) => {
                return Err(SimError::scenario("functional.resisting_from", "missing"));
            }
            (None, Some(_)) => {
                return Err(SimError::scenario("functional.resisting_arm", "missing"));
            }
        };
        let i = &raw.impaired;
        let pil_limb = match i.limb {
            RawLimbKind::Arm => PilLimb::Arm(imp(
                "impaired.arm",
                i.arm.ok_or_else(|| {
                    SimError::scenario("impaired.arm", "missing for limb = \"arm\"")
                })?,
            )?),
            RawLimbKind::SpringArray => PilLimb::SpringArray(array(
                "impaired.spring_array",
                i.spring_array.as_ref().ok_or_else(|| {
                    SimError::scenario(
                        "impaired.spring_array",
                        "missing for limb = \"spring_array\"",
                    )
                })?,
            )?),
        };
        let g = &raw.gvf;
        check("gvf.radius", g.radius, 0.0, 1.0)?;
        check("gvf.kappa_min", g.kappa_min, 1e-6, 1e7)?;
        check("gvf.kappa_max", g.kappa_max, g.kappa_min, 1e12)?;
        let profile = match g.profile {
            RawProfile::Sine => StiffnessProfile::Sine {
                mean: check("gvf.mean", need("gvf.mean", g.mean)?, 0.0, 1e12)?,
                amplitude: check(
                    "gvf.amplitude",
                    need("gvf.amplitude", g.amplitude)?,
                    -1e12,
                    1e12,
                )?,
                period: check("gvf.period", need("gvf.period", g.period)?, 1e-3, 1e6)?,
            },
            RawProfile::Rise => StiffnessProfile::Rise {
                start: check("gvf.start", need("gvf.start", g.start)?, 0.0, 1e12)?,
                end: check("gvf.end", need("gvf.end", g.end)?, 0.0, 1e12)?,
                rise_time: check(
                    "gvf.rise_time",
                    need("gvf.rise_time", g.rise_time)?,
                    1e-3,
                    1e6,
                )?,
            },
        };
        if let Some(gamma) = g.adaptive_gamma {
            check("gvf.adaptive_gamma", gamma, 0.0, 1e9)?;
        }
        let sq = raw.square;
        check("square.half_side", sq.half_side, 1e-4, 0.5)?;
        check("square.move_time", sq.move_time, 0.01, 100.0)?;
        check("square.hold_time", sq.hold_time, 0.0, 100.0)?;
        for (k, w) in raw.windows.iter().enumerate() {
            check(&format!("windows[{k}][0]"), w[0], 0.0, raw.duration)?;
            check(
                &format!("windows[{k}][1]"),
                w[1],
                w[0] + raw.dt,
                raw.duration + 1e-9,
            )?;
        }
        if raw.windows.is_empty() && raw.kind != MirrorKind::Stability {
            return Err(SimError::scenario("windows", "at least one window"));
        }
        let stability = match (&raw.stability, raw.kind) {
            (Some(s), _) => {
                for (k, b) in s.lowdamp.iter().enumerate() {
                    check(&format!("stability.lowdamp[{k}]"), *b, 1e-3, 1e4)?;
                }
                for (k, t) in s.rtts.iter().chain(&s.rtt_sweep).enumerate() {
                    check(&format!("stability.rtts[{k}]"), *t, 0.0, 10.0)?;
                }
                check("stability.sim_duration", s.sim_duration, 1.0, 1e4)?;
                check("stability.short_rtt", s.short_rtt, 2.0 * raw.dt, 10.0)?;
                check("stability.array_kappa[0]", s.array_kappa[0], 1e-6, 1e7)?;
                check(
                    "stability.array_kappa[1]",
                    s.array_kappa[1],
                    s.array_kappa[0],
                    1e7,
                )?;
                let l = &s.gvf_loop;
                check("stability.gvf_loop.duration", l.duration, 1.0, 1e4)?;
                check("stability.gvf_loop.offset", l.offset, 1e-4, 1.0)?;
                check("stability.gvf_loop.last", l.last, raw.dt, l.duration)?;
                for (k, b) in l.b_y.iter().enumerate() {
                    check(&format!("stability.gvf_loop.b_y[{k}]"), *b, 1e-3, 1e4)?;
                }
                for (k, r) in l.kappa.iter().enumerate() {
                    check(
                        &format!("stability.gvf_loop.kappa[{k}][0]"),
                        r[0],
                        1e-6,
                        1e7,
                    )?;
                    check(
                        &format!("stability.gvf_loop.kappa[{k}][1]"),
                        r[1],
                        r[0],
                        1e7,
                    )?;
                }
                Some(StabilitySpec {
                    lowdamp: s.lowdamp.clone(),
                    rtts: s.rtts.clone(),
                    sim_duration: s.sim_duration,
                    short_rtt: s.short_rtt,
                    rtt_sweep: s.rtt_sweep.clone(),
                    array: array("stability.array", &s.array)?,
                    array_kappa: s.array_kappa,
                    gvf_loop_duration: l.duration,
                    gvf_loop_offset: l.offset,
                    gvf_loop_b_y: l.b_y.clone(),
                    gvf_loop_kappa: l.kappa.clone(),
                    gvf_loop_last: l.last,
                })
            }
            (None, MirrorKind::Stability) => {
                return Err(SimError::scenario(
                    "stability",
                    "missing for kind = \"stability\"",
                ));
            }
            (None, _) => None,
        };
        Ok(Self {
            name: raw.name,
            description: raw.description,
            kind: raw.kind,
            dt: raw.dt,
            duration: raw.duration,
            tau1: raw.tau1,
            tau2: raw.tau2,
            beta,
            diverge_limit: raw.diverge_limit,
            therapist_arm: imp("therapist.arm", raw.therapist.arm)?,
            therapist_local: imp("therapist.local", raw.therapist.local)?,
            feedback: imp("therapist.feedback", raw.therapist.feedback)?,
            pfl_local: imp("functional.local", f.local)?,
            pfl_coupling: imp("functional.coupling", f.coupling)?,
            pfl_arm: imp("functional.arm", f.arm)?,
            pfl_resisting,
            pil_local: imp("impaired.local", i.local)?,
            pil_limb,
            gvf: GvfSpec {
                radius: g.radius,
                dead_zone: match g.dead_zone {
                    RawDeadZone::Hard => DeadZone::Hard,
                    RawDeadZone::Soft => DeadZone::Soft,
                },
                kappa_min: g.kappa_min,
                kappa_max: g.kappa_max,
                profile,
                adaptive_gamma: g.adaptive_gamma,
            },
            square: sq,
            windows: raw.windows,
            stability,
        })
    }
}
