//! The trilateral mirror-therapy session of \[mirror\] with ideal impedance rendering: each
//! robot is exactly its target ODE (the core's site surfaces), coupled to its human's limb
//! (eq. 9), integrated by semi-implicit Euler at the controller rate:
//! `(M_r + M_h) a = F*_h - B_h v - K_h (x - x_0) + F_s(x, v, packet)`, `v += a dt`,
//! `x += v dt`. Packets `(x, v, a)` cross two constant delays (`tau2` therapist -> patient,
//! `tau1` patient -> therapist, rounded to whole samples); before the first packet arrives
//! the receiver holds the sender's initial state. The PFL and PIL are co-located.
//!
//! Humans: the therapist's intent is a moving equilibrium point on the square,
//! `F*_T = K_T x_ref(t) + B_T v_ref(t)` ([`MinimumJerk`](crate::human2d::MinimumJerk) sides, then a hold); the PFL arm is
//! passive (relaxed, or resisting from a given time: a stiffer co-contracted arm about the
//! rest posture); the PIL is a passive arm or a spring array.
//!
//! [`Rendering::Robot`] replaces the ideal plant by admittance control on each robot with
//! the handle force measured one sample late (optionally filtered); see its module.
//!
//! [`Wrong`] switches on deliberately wrong implementations for the tests that show each
//! acceptance line catches its error; the reproductions never set it.

use nalgebra::Vector2;
use telerehab_core::therapy::{
    DeadZone, FunctionalSite, FunctionalSiteConfig, GvfConfig, ImpairedSite, ImpairedSiteConfig,
    Impedance, MirrorMap, SitePacket, Surface, TherapistSite, TherapistSiteConfig,
};

use crate::SimError;

mod rendering;
use crate::scenario::{MirrorScenario, PilLimb, SpringArray, Square, StiffnessProfile};
use rendering::AdmittanceSite;
pub use rendering::{Rendering, RobotRendering};

type V2 = Vector2<f64>;

/// Deliberately wrong implementations (tests only).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Wrong {
    /// \[mirror\] eq. (6) as printed: the PFL's local terms act on the received, unmirrored
    /// therapist state `x_T(t - tau2)` instead of the PFL's own.
    pub eq6_as_printed: bool,
    /// The haptic feedback (7) with its sign reversed.
    pub feedback_sign_reversed: bool,
}

/// How the GVF stiffness is set.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Stiffness {
    /// A time profile, projected by the fixture.
    Profile(StiffnessProfile),
    /// The projected integral law of the core's fixture with this gain (N m^-2 s^-1).
    Adaptive(f64),
}

/// One fully resolved session (from a scenario, possibly modified by the reproduction).
#[derive(Debug, Clone, PartialEq)]
pub struct MirrorSim {
    /// Step (s).
    pub dt: f64,
    /// Duration (s).
    pub duration: f64,
    /// Delay patient -> therapist (s).
    pub tau1: f64,
    /// Delay therapist -> patient (s).
    pub tau2: f64,
    /// The mirror of the therapist's command at the PFL (`x*_T = beta x_T`).
    pub pfl_mirror: MirrorMap<2>,
    /// The mirror of eq. (1) at the PIL (`x_des = beta x_PFL`).
    pub pil_mirror: MirrorMap<2>,
    /// `Z_T`.
    pub therapist_arm: Impedance,
    /// `Z_th,T`.
    pub therapist_local: Impedance,
    /// `Z_phi,T`.
    pub feedback: Impedance,
    /// `Z_th,PFL`.
    pub pfl_local: Impedance,
    /// `Z_des,PFL`.
    pub pfl_coupling: Impedance,
    /// Relaxed functional arm.
    pub pfl_arm: Impedance,
    /// Resisting functional arm from a time (s).
    pub pfl_resisting: Option<(f64, Impedance)>,
    /// `Z_th,PIL`.
    pub pil_local: Impedance,
    /// Impaired limb.
    pub pil_limb: PilLimb,
    /// Dead-zone radius (m).
    pub radius: f64,
    /// Dead-zone shape.
    pub dead_zone: DeadZone,
    /// Stiffness bounds (N/m).
    pub kappa: [f64; 2],
    /// Stiffness source.
    pub stiffness: Stiffness,
    /// The square.
    pub square: Square,
    /// Divergence threshold on `|x_PIL|_1 + |x_T|_1` (m).
    pub diverge_limit: f64,
    /// Wrong implementations (tests only).
    pub wrong: Wrong,
    /// How the robots render their surfaces (the reproductions: [`Rendering::Ideal`]).
    pub rendering: Rendering,
}

impl MirrorSim {
    /// The session of a scenario as written.
    pub fn from_scenario(s: &MirrorScenario) -> Self {
        Self {
            dt: s.dt,
            duration: s.duration,
            tau1: s.tau1,
            tau2: s.tau2,
            pfl_mirror: s.beta,
            pil_mirror: s.beta,
            therapist_arm: s.therapist_arm,
            therapist_local: s.therapist_local,
            feedback: s.feedback,
            pfl_local: s.pfl_local,
            pfl_coupling: s.pfl_coupling,
            pfl_arm: s.pfl_arm,
            pfl_resisting: s.pfl_resisting,
            pil_local: s.pil_local,
            pil_limb: s.pil_limb,
            radius: s.gvf.radius,
            dead_zone: s.gvf.dead_zone,
            kappa: [s.gvf.kappa_min, s.gvf.kappa_max],
            stiffness: Stiffness::Profile(s.gvf.profile),
            square: s.square,
            diverge_limit: s.diverge_limit,
            wrong: Wrong::default(),
            rendering: Rendering::Ideal,
        }
    }

    fn gvf(&self) -> Result<GvfConfig, SimError> {
        let g = GvfConfig::new(self.radius, self.kappa[0], self.kappa[1])
            .map_err(SimError::config("gvf"))?
            .with_dead_zone(self.dead_zone);
        match self.stiffness {
            Stiffness::Profile(_) => Ok(g),
            Stiffness::Adaptive(gamma) => g
                .with_adaptation(gamma, self.dt)
                .map_err(SimError::config("gvf")),
        }
    }
}

pub use crate::human2d::square_reference;

/// The impaired limb's mass (kg) and its force on the handle without inertia (N).
fn pil_limb(limb: &PilLimb, x: &V2, v: &V2) -> (f64, V2) {
    match limb {
        PilLimb::Arm(z) => (z.m, -(v * z.b) - x * z.k),
        PilLimb::SpringArray(a) => (a.mass, -(v * a.damping) - a.stiffness() * (x - a.rest)),
    }
}

/// Everything a session records, one entry per sample (`t = k dt`).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct MirrorOutcome {
    /// Time (s).
    pub t: Vec<f64>,
    /// Therapist's handle (m).
    pub x_t: Vec<V2>,
    /// Functional limb's handle (m).
    pub x_pfl: Vec<V2>,
    /// Impaired limb's handle (m).
    pub x_pil: Vec<V2>,
    /// `x_des,PIL = beta x_PFL` (m).
    pub x_des: Vec<V2>,
    /// The therapist's position as received at the PFL, `x_T(t - tau2)` (m, unmirrored).
    pub x_t_recv: Vec<V2>,
    /// The PIL's position as received by the therapist, `x_PIL(t - tau1)` (m).
    pub x_pil_recv: Vec<V2>,
    /// `F_GVF` (N).
    pub f_gvf: Vec<V2>,
    /// Applied GVF stiffness (N/m).
    pub kappa: Vec<f64>,
    /// Whether the stiffness request was clamped.
    pub clamped: Vec<bool>,
    /// `|e| = |x_des - x_PIL|` (m).
    pub e_norm: Vec<f64>,
    /// Haptic feedback `F_phi,T` (N, with its inertial term).
    pub f_phi: Vec<V2>,
    /// First time `|x_PIL|_1 + |x_T|_1` exceeded the limit (s), `None` if bounded.
    pub diverged_at: Option<f64>,
}

/// A ring of past packets: the one sent `delay` samples ago, or the initial state.
struct DelayLine {
    buf: Vec<SitePacket<2>>,
    initial: SitePacket<2>,
    delay: usize,
}

impl DelayLine {
    fn new(delay: usize, initial: SitePacket<2>, capacity: usize) -> Self {
        Self {
            buf: Vec::with_capacity(capacity),
            initial,
            delay,
        }
    }
    /// The packet available at sample `k` (sent at `k - delay`).
    fn at(&self, k: usize) -> SitePacket<2> {
        if k >= self.delay {
            self.buf[k - self.delay]
        } else {
            self.initial
        }
    }
    fn push(&mut self, p: SitePacket<2>) {
        self.buf.push(p);
    }
}

/// Runs the session; the initial state is at rest with `x_T` on the square's first corner,
/// `x_PFL = beta x_T` and `x_PIL = x_T` (passive arm) or the array's rest point.
pub fn run_mirror(sim: &MirrorSim) -> Result<MirrorOutcome, SimError> {
    let n = (sim.duration / sim.dt).round() as usize;
    let d1 = ((sim.tau1 / sim.dt).round() as usize).max(1);
    let d2 = ((sim.tau2 / sim.dt).round() as usize).max(1);
    let (x_t0, _) = square_reference(&sim.square, 0.0);
    let x_pfl0 = sim.pfl_mirror.command(&x_t0);
    let x_pil0 = match &sim.pil_limb {
        PilLimb::Arm(_) => sim.pil_mirror.desired(&x_pfl0),
        PilLimb::SpringArray(a) => a.rest,
    };
    let gvf = sim.gvf()?;
    let therapist = TherapistSite::new(
        TherapistSiteConfig {
            local: sim.therapist_local,
            feedback: sim.feedback,
        },
        x_t0,
        SitePacket::at_rest(x_pil0),
    );
    let functional = FunctionalSite::new(
        FunctionalSiteConfig {
            local: sim.pfl_local,
            coupling: sim.pfl_coupling,
            mirror: sim.pfl_mirror,
        },
        x_pfl0,
        SitePacket::at_rest(x_t0),
    );
    let mut impaired = ImpairedSite::new(
        ImpairedSiteConfig {
            local: sim.pil_local,
            mirror: sim.pil_mirror,
            gvf,
        },
        x_pil0,
        SitePacket::at_rest(x_pfl0),
    );
    let mut to_patient = DelayLine::new(d2, SitePacket::at_rest(x_t0), n);
    let mut to_therapist = DelayLine::new(d1, SitePacket::at_rest(x_pil0), n);
    let (mut xt, mut vt) = (x_t0, V2::zeros());
    let (mut xf, mut vf) = (x_pfl0, V2::zeros());
    let (mut xp, mut vp) = (x_pil0, V2::zeros());
    let mut out = MirrorOutcome::default();
    for v in [
        &mut out.x_t,
        &mut out.x_pfl,
        &mut out.x_pil,
        &mut out.x_des,
        &mut out.x_t_recv,
        &mut out.x_pil_recv,
        &mut out.f_gvf,
        &mut out.f_phi,
    ] {
        v.reserve(n);
    }
    let z_t = sim.therapist_arm;
    let mut robots = match &sim.rendering {
        Rendering::Ideal => None,
        Rendering::Robot(r) => Some([AdmittanceSite::new(r, sim.dt); 3]),
    };
    for k in 0..n {
        let t = k as f64 * sim.dt;
        let pil_at_t = to_therapist.at(k);
        let t_at_p = to_patient.at(k);
        let kappa_req = match sim.stiffness {
            Stiffness::Profile(p) => p.at(t),
            Stiffness::Adaptive(_) => f64::NAN,
        };
        // Therapist site, eqs. (7)-(8), possibly with the feedback sign reversed.
        let mut s_t = therapist.surface(&xt, &vt, &pil_at_t);
        if sim.wrong.feedback_sign_reversed {
            s_t = Surface {
                mass: sim.therapist_local.m - sim.feedback.m,
                force: s_t.force - s_t.coupling * 2.0,
                coupling: -s_t.coupling,
                coupling_mass: -s_t.coupling_mass,
            };
        }
        // PFL site, eqs. (4), (6) (or (6) as printed).
        let mut s_f = functional.surface(&xf, &vf, &t_at_p);
        if sim.wrong.eq6_as_printed {
            let zl = sim.pfl_local;
            let own = -(vf * zl.b) - xf * zl.k;
            let remote = -(t_at_p.a * zl.m) - t_at_p.v * zl.b - t_at_p.x * zl.k;
            s_f = Surface {
                mass: sim.pfl_coupling.m,
                force: s_f.force - own + remote,
                ..s_f
            };
        }
        // PIL site, eqs. (1)-(3).
        let s_p = impaired.surface(&xp, &vp, &xf, kappa_req);
        let gt = impaired.gvf().telemetry();
        // The humans, eq. (9).
        let (x_ref, v_ref) = square_reference(&sim.square, t);
        let f_t = (x_ref - xt) * z_t.k + (v_ref - vt) * z_t.b;
        let z_f = match sim.pfl_resisting {
            Some((from, z)) if t >= from => z,
            _ => sim.pfl_arm,
        };
        let f_f = -(vf * z_f.b) - xf * z_f.k;
        let (m_p, f_p) = pil_limb(&sim.pil_limb, &xp, &vp);
        let (at, af, ap) = match &mut robots {
            // Ideal rendering: the robot and the limb share one acceleration.
            None => (
                (s_t.force + f_t) / (s_t.mass + z_t.m),
                (s_f.force + f_f) / (s_f.mass + z_f.m),
                (s_p.force + f_p) / (s_p.mass + m_p),
            ),
            // Admittance control on the measured handle force (rendering.rs).
            Some([rt, rf, rp]) => (
                rt.step(&s_t, z_t.m, f_t),
                rf.step(&s_f, z_f.m, f_f),
                rp.step(&s_p, m_p, f_p),
            ),
        };
        out.t.push(t);
        out.x_t.push(xt);
        out.x_pfl.push(xf);
        out.x_pil.push(xp);
        out.x_des.push(sim.pil_mirror.desired(&xf));
        out.x_t_recv.push(t_at_p.x);
        out.x_pil_recv.push(pil_at_t.x);
        out.f_gvf.push(s_p.coupling);
        out.kappa.push(gt.kappa);
        out.clamped.push(gt.clamped);
        out.e_norm.push(gt.error_norm);
        out.f_phi.push(s_t.coupling - at * s_t.coupling_mass);
        to_patient.push(SitePacket {
            x: xt,
            v: vt,
            a: at,
        });
        to_therapist.push(SitePacket {
            x: xp,
            v: vp,
            a: ap,
        });
        vt += at * sim.dt;
        xt += vt * sim.dt;
        vf += af * sim.dt;
        xf += vf * sim.dt;
        vp += ap * sim.dt;
        xp += vp * sim.dt;
        let size = xp.abs().sum() + xt.abs().sum();
        if size.is_nan() || size > sim.diverge_limit {
            out.diverged_at = Some(t + sim.dt);
            break;
        }
    }
    Ok(out)
}

/// How the GVF-loop run sets the stiffness.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LoopStiffness {
    /// `kappa_max` while `|e|` shrinks, `kappa_min` while it grows: admissible and pumping.
    Adversarial,
    /// A time profile (projected).
    Profile(StiffnessProfile),
}

/// The GVF loop alone (\[mirror\] sec. III, Fig. 5): the PIL robot (`pil_local`) with a
/// spring array about `x_des = 0` (its rest point moved there), starting `offset` m off along
/// x, for `duration` s. Returns the peak `|e|` over the last `last` s divided by `offset`
/// (infinite when the run diverges past `1 m`).
#[allow(clippy::too_many_arguments)]
pub fn run_gvf_loop(
    pil_local: Impedance,
    array: &SpringArray,
    radius: f64,
    kappa: [f64; 2],
    stiffness: LoopStiffness,
    duration: f64,
    offset: f64,
    last: f64,
    dt: f64,
) -> Result<f64, SimError> {
    let gvf = GvfConfig::new(radius, kappa[0], kappa[1]).map_err(SimError::config("gvf_loop"))?;
    let mut site = ImpairedSite::new(
        ImpairedSiteConfig {
            local: pil_local,
            mirror: MirrorMap::identity(),
            gvf,
        },
        V2::zeros(),
        SitePacket::at_rest(V2::zeros()),
    );
    let limb = PilLimb::SpringArray(SpringArray {
        rest: V2::zeros(),
        ..*array
    });
    let n = (duration / dt).round() as usize;
    let from = ((duration - last) / dt).round() as usize;
    let (mut x, mut v) = (V2::new(offset, 0.0), V2::zeros());
    let mut peak = 0.0_f64;
    let target = V2::zeros();
    for k in 0..n {
        let t = k as f64 * dt;
        let e = target - x;
        let req = match stiffness {
            // d|e|^2/dt = -2 e . v: shrinking when e . v > 0.
            LoopStiffness::Adversarial => {
                if e.dot(&v) > 0.0 {
                    kappa[1]
                } else {
                    kappa[0]
                }
            }
            LoopStiffness::Profile(p) => p.at(t),
        };
        let s = site.surface(&x, &v, &target, req);
        let (m, f) = pil_limb(&limb, &x, &v);
        let a = (s.force + f) / (s.mass + m);
        v += a * dt;
        x += v * dt;
        if x.norm().is_nan() || x.norm() > 1.0 {
            return Ok(f64::INFINITY);
        }
        if k >= from {
            peak = peak.max(x.norm());
        }
    }
    Ok(peak / offset)
}
