//! The three robots' impedance surfaces of the trilateral mirror-therapy system of
//! \[mirror\] sec. II: the therapist's robot (T, eqs. 7-8), the robot of the patient's
//! functional limb (PFL, eqs. 4, 6 corrected) and that of the impaired limb (PIL, eqs. 2-3).
//!
//! Sign conventions: `F_h` is the force the human applies to the robot's handle (its
//! sensor); the couplings `F_phi,T`, `F_PFL,des`, `F_GVF` are forces the robot applies to the
//! human; power into the robot from its human is `F_h . v`. Each robot renders a target ODE
//! `M_r a = F_h + F_s(x, v, remote)` (the "surface"); its commanded acceleration is `a`. The
//! force it renders to the human is `-F_h` on the surface, i.e. the coupling force minus the
//! local impedance `Z_th x`:
//!
//! - T, eq. (8): `(M_th,T + M_phi) a = F_T + M_phi a_PIL,d + B_phi (v_PIL,d - v) + K_phi
//!   (x_PIL,d - x) - B_th,T v - K_th,T x`, with eq. (7) read on the delayed PIL state
//!   `(x, v, a)_PIL,d = (x, v, a)_PIL(t - tau1)` (the therapist has nothing newer);
//! - PFL, eqs. (4), (6): `(M_th,PFL + M_des) a = F_PFL + M_des a*_T + B_des (v*_T - v) +
//!   K_des (x*_T - x) - B_th,PFL v - K_th,PFL x`, `x*_T = beta x_T(t - tau2)`. The printed (6)
//!   has `K_th,PFL x_T`; the local terms act on the robot's own position as in (3), (8), and
//!   only this reading gives `Xi_1` of eq. (10);
//! - PIL, eq. (3): `M_th,PIL a = F_PIL + F_GVF - B_th,PIL v - K_th,PIL x`, with `F_GVF` of
//!   eq. (2) toward `x_des,PIL = beta x_PFL` (eq. 1, co-located, no delay).
//!
//! Packets carry `(x, v, a)` of the sender's rendered surface (m, m/s, m/s^2).
//! Non-finite own state or handle force: zero acceleration and force, the last good packet
//! is sent again, [`Fault::NON_FINITE_INPUT`]. A non-finite received packet is ignored (the
//! last good one is kept) with the same flag.

use nalgebra::SVector;

use super::gvf::{GuidanceFixture, GvfConfig, GvfTelemetry};
use super::impedance::Impedance;
use super::mirror::MirrorMap;
use crate::Fault;
use crate::law::Law;
use crate::math::all_finite;

/// The state a site sends: position (m), velocity (m/s), acceleration (m/s^2).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SitePacket<const N: usize> {
    /// Position (m).
    pub x: SVector<f64, N>,
    /// Velocity (m/s).
    pub v: SVector<f64, N>,
    /// Acceleration (m/s^2).
    pub a: SVector<f64, N>,
}

impl<const N: usize> SitePacket<N> {
    /// At rest at `x`.
    pub fn at_rest(x: SVector<f64, N>) -> Self {
        Self {
            x,
            v: SVector::zeros(),
            a: SVector::zeros(),
        }
    }

    fn finite(&self) -> bool {
        all_finite(&self.x) && all_finite(&self.v) && all_finite(&self.a)
    }
}

/// A site's target ODE at the current state: `mass a = F_h + force`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Surface<const N: usize> {
    /// Rendered mass `M_r` (kg).
    pub mass: f64,
    /// Surface force without the handle force and the inertia (N).
    pub force: SVector<f64, N>,
    /// The coupling force without its inertial term (N): `F_phi,T`, `F_PFL,des` or `F_GVF`
    /// with `a = 0` (the full coupling force is `coupling - M_c a`).
    pub coupling: SVector<f64, N>,
    /// Mass of the coupling `M_c` (kg), 0 for the GVF.
    pub coupling_mass: f64,
}

/// One sample at a site's handle: own position (m), velocity (m/s), measured handle force
/// `F_h` (N) and the newest packet of the remote site (for the PIL: of the co-located PFL).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SiteInput<const N: usize> {
    /// Own position (m).
    pub x: SVector<f64, N>,
    /// Own velocity (m/s).
    pub v: SVector<f64, N>,
    /// Force of the human on the handle (N).
    pub f_h: SVector<f64, N>,
    /// Newest state received from the remote site (T: the PIL; PFL: the therapist; PIL: the
    /// PFL, undelayed).
    pub remote: SitePacket<N>,
    /// Requested GVF stiffness (N/m), used by the PIL only.
    pub kappa_request: f64,
}

/// One sample out of a site.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SiteOutput<const N: usize> {
    /// Commanded acceleration of the target ODE (m/s^2).
    pub accel: SVector<f64, N>,
    /// Force the robot renders to the human, `-F_h` on the surface (N).
    pub force_to_human: SVector<f64, N>,
    /// The packet to send: own `(x, v, a)`.
    pub packet: SitePacket<N>,
}

/// Telemetry of a site.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SiteTelemetry {
    /// First component of the coupling force (`F_phi,T`, `F_PFL,des`, `F_GVF`) (N).
    pub coupling_x: f64,
    /// Euclidean norm of the coupling force (N).
    pub coupling_norm: f64,
    /// GVF telemetry (PIL only; default elsewhere).
    pub gvf: GvfTelemetry,
    /// Fault flags.
    pub fault: Fault,
}

/// `M_c a_r + B_c (v_r - v) + K_c (x_r - x)`: a coupling toward a reference without its
/// `- M_c a` term.
#[inline]
fn coupling<const N: usize>(
    z: &Impedance,
    x: &SVector<f64, N>,
    v: &SVector<f64, N>,
    r: &SitePacket<N>,
) -> SVector<f64, N> {
    r.a * z.m + (r.v - v) * z.b + (r.x - x) * z.k
}

/// `- B_th v - K_th x`: the local terms of a surface without the inertia.
#[inline]
fn local<const N: usize>(
    z: &Impedance,
    x: &SVector<f64, N>,
    v: &SVector<f64, N>,
) -> SVector<f64, N> {
    -(v * z.b) - x * z.k
}

/// State shared by the three sites: the last good remote packet, the last packet sent, the
/// telemetry.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Common<const N: usize> {
    remote: SitePacket<N>,
    last: SitePacket<N>,
    telemetry: SiteTelemetry,
    initial_remote: SitePacket<N>,
    initial_own: SitePacket<N>,
}

impl<const N: usize> Common<N> {
    fn new(own: SitePacket<N>, remote: SitePacket<N>) -> Self {
        Self {
            remote,
            last: own,
            telemetry: SiteTelemetry::default(),
            initial_remote: remote,
            initial_own: own,
        }
    }

    /// Checks the input: the fault so far and whether the own state is usable.
    fn accept(&mut self, input: &SiteInput<N>) -> (Fault, bool) {
        let mut fault = Fault::NONE;
        if input.remote.finite() {
            self.remote = input.remote;
        } else {
            fault |= Fault::NON_FINITE_INPUT;
        }
        let own_ok = all_finite(&input.x) && all_finite(&input.v) && all_finite(&input.f_h);
        if !own_ok {
            fault |= Fault::NON_FINITE_INPUT;
        }
        (fault, own_ok)
    }

    fn finish(
        &mut self,
        input: &SiteInput<N>,
        s: &Surface<N>,
        fault: Fault,
        gvf: GvfTelemetry,
    ) -> SiteOutput<N> {
        let accel = (input.f_h + s.force) / s.mass;
        let packet = SitePacket {
            x: input.x,
            v: input.v,
            a: accel,
        };
        // On the surface M_r a = F_h + F_s, so the robot's force on the human is
        // -F_h = F_s - M_r a (eqs. 3, 6, 8 solved for -F_h).
        let force_to_human = s.force - accel * s.mass;
        let full = s.coupling - accel * s.coupling_mass;
        self.last = packet;
        self.telemetry = SiteTelemetry {
            coupling_x: if N > 0 { full[0] } else { 0.0 },
            coupling_norm: full.norm(),
            gvf,
            fault: fault | gvf.fault,
        };
        SiteOutput {
            accel,
            force_to_human,
            packet,
        }
    }

    fn refuse(&mut self, fault: Fault, gvf: GvfTelemetry) -> SiteOutput<N> {
        self.telemetry = SiteTelemetry {
            coupling_x: 0.0,
            coupling_norm: 0.0,
            gvf,
            fault: fault | gvf.fault,
        };
        SiteOutput {
            accel: SVector::zeros(),
            force_to_human: SVector::zeros(),
            packet: self.last,
        }
    }
}

/// Validated parameters of the therapist's site: local impedance `Z_th,T` and haptic
/// feedback `Z_phi,T` (\[mirror\] eqs. 7-8).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TherapistSiteConfig {
    /// `Z_th,T` (kg, N s/m, N/m).
    pub local: Impedance,
    /// `Z_phi,T` (kg, N s/m, N/m).
    pub feedback: Impedance,
}

/// The therapist's robot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TherapistSite<const N: usize> {
    config: TherapistSiteConfig,
    common: Common<N>,
}

impl<const N: usize> TherapistSite<N> {
    /// A site at rest at `x0` that holds `pil0` (the PIL's initial state) until the first
    /// packet arrives.
    pub fn new(config: TherapistSiteConfig, x0: SVector<f64, N>, pil0: SitePacket<N>) -> Self {
        Self {
            config,
            common: Common::new(SitePacket::at_rest(x0), pil0),
        }
    }

    /// The configuration.
    pub fn config(&self) -> &TherapistSiteConfig {
        &self.config
    }

    /// \[mirror\] eq. (8) with (7) on the delayed PIL state `pil`.
    pub fn surface(
        &self,
        x: &SVector<f64, N>,
        v: &SVector<f64, N>,
        pil: &SitePacket<N>,
    ) -> Surface<N> {
        let (zl, zf) = (&self.config.local, &self.config.feedback);
        // [mirror] eq. (7): F_phi,T = M_phi (a_PIL,d - a) + B_phi (v_PIL,d - v) + K_phi (x_PIL,d - x)
        let c = coupling(zf, x, v, pil);
        Surface {
            mass: zl.m + zf.m,
            force: c + local(zl, x, v),
            coupling: c,
            coupling_mass: zf.m,
        }
    }
}

/// Validated parameters of the functional limb's site: local impedance `Z_th,PFL`, coupling
/// `Z_des,PFL` and the mirror `beta` (\[mirror\] eqs. 4, 6).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FunctionalSiteConfig<const N: usize> {
    /// `Z_th,PFL` (kg, N s/m, N/m).
    pub local: Impedance,
    /// `Z_des,PFL` (kg, N s/m, N/m).
    pub coupling: Impedance,
    /// The mirror applied to the therapist's command, `x*_T = beta x_T(t - tau2)`.
    pub mirror: MirrorMap<N>,
}

/// The functional limb's robot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FunctionalSite<const N: usize> {
    config: FunctionalSiteConfig<N>,
    common: Common<N>,
}

impl<const N: usize> FunctionalSite<N> {
    /// A site at rest at `x0` that holds `t0` (the therapist's initial state) until the first
    /// packet arrives.
    pub fn new(config: FunctionalSiteConfig<N>, x0: SVector<f64, N>, t0: SitePacket<N>) -> Self {
        Self {
            config,
            common: Common::new(SitePacket::at_rest(x0), t0),
        }
    }

    /// The configuration.
    pub fn config(&self) -> &FunctionalSiteConfig<N> {
        &self.config
    }

    /// \[mirror\] eq. (6, corrected) with (4) on the received therapist state `t`.
    pub fn surface(
        &self,
        x: &SVector<f64, N>,
        v: &SVector<f64, N>,
        t: &SitePacket<N>,
    ) -> Surface<N> {
        let (zl, zd, m) = (
            &self.config.local,
            &self.config.coupling,
            &self.config.mirror,
        );
        let star = SitePacket {
            x: m.command(&t.x),
            v: m.command(&t.v),
            a: m.command(&t.a),
        };
        // [mirror] eq. (4): F_PFL,des = M_des (a*_T - a) + B_des (v*_T - v) + K_des (x*_T - x)
        let c = coupling(zd, x, v, &star);
        Surface {
            mass: zl.m + zd.m,
            // [mirror] eq. (6) corrected: the local terms act on the PFL's own state.
            force: c + local(zl, x, v),
            coupling: c,
            coupling_mass: zd.m,
        }
    }
}

/// Validated parameters of the impaired limb's site: local impedance `Z_th,PIL`, the mirror
/// of eq. (1) and the GVF of eq. (2).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImpairedSiteConfig<const N: usize> {
    /// `Z_th,PIL` (kg, N s/m, N/m).
    pub local: Impedance,
    /// `x_des,PIL = beta x_PFL`.
    pub mirror: MirrorMap<N>,
    /// The guidance virtual fixture.
    pub gvf: GvfConfig,
}

/// The impaired limb's robot, with its GVF.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImpairedSite<const N: usize> {
    config: ImpairedSiteConfig<N>,
    gvf: GuidanceFixture<N>,
    common: Common<N>,
}

impl<const N: usize> ImpairedSite<N> {
    /// A site at rest at `x0`; `pfl0` is the functional limb's initial state.
    pub fn new(config: ImpairedSiteConfig<N>, x0: SVector<f64, N>, pfl0: SitePacket<N>) -> Self {
        Self {
            config,
            gvf: GuidanceFixture::new(config.gvf),
            common: Common::new(SitePacket::at_rest(x0), pfl0),
        }
    }

    /// The configuration.
    pub fn config(&self) -> &ImpairedSiteConfig<N> {
        &self.config
    }

    /// The fixture (its stiffness and telemetry).
    pub fn gvf(&self) -> &GuidanceFixture<N> {
        &self.gvf
    }

    /// \[mirror\] eq. (3) with the GVF (2) toward `beta x_PFL` (1). Steps the fixture (its
    /// stiffness law), so call it once per sample.
    pub fn surface(
        &mut self,
        x: &SVector<f64, N>,
        v: &SVector<f64, N>,
        x_pfl: &SVector<f64, N>,
        kappa_request: f64,
    ) -> Surface<N> {
        let zl = &self.config.local;
        let x_des = self.config.mirror.desired(x_pfl);
        let f_gvf = self.gvf.step(&x_des, x, kappa_request);
        Surface {
            mass: zl.m,
            force: f_gvf + local(zl, x, v),
            coupling: f_gvf,
            coupling_mass: 0.0,
        }
    }
}

/// What sets one site apart from the others: the surface it renders on the held remote
/// state. The sample itself (input checks, acceleration, force to the human, packet,
/// telemetry) is the same for the three sites: [`step_site`].
trait SiteSurface<const N: usize> {
    fn common_mut(&mut self) -> &mut Common<N>;
    /// The surface at the input's own state on the held `remote` packet (the PIL steps its
    /// fixture's stiffness law here, once per sample).
    fn render(&mut self, input: &SiteInput<N>, remote: &SitePacket<N>) -> Surface<N>;
    /// The fixture's telemetry (default: none).
    fn gvf_telemetry(&self) -> GvfTelemetry {
        GvfTelemetry::default()
    }
    /// Resets what the site holds besides [`Common`].
    fn reset_extra(&mut self) {}
}

impl<const N: usize> SiteSurface<N> for TherapistSite<N> {
    fn common_mut(&mut self) -> &mut Common<N> {
        &mut self.common
    }
    fn render(&mut self, input: &SiteInput<N>, remote: &SitePacket<N>) -> Surface<N> {
        self.surface(&input.x, &input.v, remote)
    }
}

impl<const N: usize> SiteSurface<N> for FunctionalSite<N> {
    fn common_mut(&mut self) -> &mut Common<N> {
        &mut self.common
    }
    fn render(&mut self, input: &SiteInput<N>, remote: &SitePacket<N>) -> Surface<N> {
        self.surface(&input.x, &input.v, remote)
    }
}

impl<const N: usize> SiteSurface<N> for ImpairedSite<N> {
    fn common_mut(&mut self) -> &mut Common<N> {
        &mut self.common
    }
    /// `remote.x` is the PFL's position.
    fn render(&mut self, input: &SiteInput<N>, remote: &SitePacket<N>) -> Surface<N> {
        self.surface(&input.x, &input.v, &remote.x, input.kappa_request)
    }
    fn gvf_telemetry(&self) -> GvfTelemetry {
        self.gvf.telemetry()
    }
    fn reset_extra(&mut self) {
        self.gvf.reset();
    }
}

/// One sample of any site (see the module docs): a non-finite own state refuses with the
/// safe output; otherwise the site's surface on the newest good remote packet.
fn step_site<const N: usize, S: SiteSurface<N>>(
    site: &mut S,
    input: &SiteInput<N>,
) -> SiteOutput<N> {
    let (fault, ok) = site.common_mut().accept(input);
    if !ok {
        let gvf = site.gvf_telemetry();
        return site.common_mut().refuse(fault, gvf);
    }
    let remote = site.common_mut().remote;
    let s = site.render(input, &remote);
    let gvf = site.gvf_telemetry();
    site.common_mut().finish(input, &s, fault, gvf)
}

macro_rules! site_law {
    ($t:ident) => {
        impl<const N: usize> $t<N> {
            /// One sample (see the module docs; for the PIL `input.remote` is the PFL's
            /// state).
            pub fn step(&mut self, input: &SiteInput<N>) -> SiteOutput<N> {
                step_site(self, input)
            }
        }

        impl<const N: usize> Law for $t<N> {
            type Input = SiteInput<N>;
            type Output = SiteOutput<N>;
            type Telemetry = SiteTelemetry;

            #[inline]
            fn step(&mut self, input: &SiteInput<N>) -> SiteOutput<N> {
                step_site(self, input)
            }
            fn telemetry(&self) -> SiteTelemetry {
                self.common.telemetry
            }
            fn fault(&self) -> Fault {
                self.common.telemetry.fault
            }
            fn reset(&mut self) {
                self.common = Common::new(self.common.initial_own, self.common.initial_remote);
                SiteSurface::reset_extra(self);
            }
        }
    };
}

site_law!(TherapistSite);
site_law!(FunctionalSite);
site_law!(ImpairedSite);

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector2;

    fn z(m: f64, b: f64, k: f64) -> Impedance {
        Impedance::mbk(m, b, k).unwrap()
    }
    fn beta() -> MirrorMap<2> {
        MirrorMap::new([-1.0, 1.0]).unwrap()
    }
    fn input(
        x: Vector2<f64>,
        v: Vector2<f64>,
        f_h: Vector2<f64>,
        remote: SitePacket<2>,
    ) -> SiteInput<2> {
        SiteInput {
            x,
            v,
            f_h,
            remote,
            kappa_request: 400.0,
        }
    }

    #[test]
    fn the_pfl_is_pulled_to_the_mirrored_command_and_its_local_terms_act_on_its_own_position() {
        let cfg = FunctionalSiteConfig {
            local: z(0.5, 20.0, 10.0),
            coupling: z(0.1, 20.0, 250.0),
            mirror: beta(),
        };
        let mut s =
            FunctionalSite::new(cfg, Vector2::zeros(), SitePacket::at_rest(Vector2::zeros()));
        // Therapist at (+3 cm, +1 cm), PFL at rest at the origin: x*_T = (-3, +1) cm.
        let t = SitePacket::at_rest(Vector2::new(0.03, 0.01));
        let out = s.step(&input(
            Vector2::zeros(),
            Vector2::zeros(),
            Vector2::zeros(),
            t,
        ));
        assert!(
            out.accel[0] < 0.0 && out.accel[1] > 0.0,
            "toward beta x_T: {:?}",
            out.accel
        );
        assert!((out.accel[0] - 250.0 * -0.03 / 0.6).abs() < 1e-12);
        // Static equilibrium of the surface alone: (K_th + K_des) x = K_des beta x_T. The
        // printed eq. (6) (K_th on x_T) would give (K_des beta - K_th) x_T / K_des instead.
        let xe = Vector2::new(-0.03, 0.01) * (250.0 / 260.0);
        let out = s.step(&input(xe, Vector2::zeros(), Vector2::zeros(), t));
        assert!(out.accel.norm() < 1e-12);
        // On the surface, the force to the human is -F_h: a handle force of 2 N in x.
        let f_h = Vector2::new(2.0, 0.0);
        let out = s.step(&input(xe, Vector2::zeros(), f_h, t));
        let back = s.surface(&xe, &Vector2::zeros(), &t);
        assert!((out.force_to_human + f_h).norm() < 1e-12);
        assert!((out.accel * back.mass - f_h - back.force).norm() < 1e-12);
    }

    #[test]
    fn the_therapist_is_pulled_toward_the_delayed_pil() {
        let cfg = TherapistSiteConfig {
            local: z(0.5, 20.0, 20.0),
            feedback: z(0.1, 10.0, 150.0),
        };
        let mut s =
            TherapistSite::new(cfg, Vector2::zeros(), SitePacket::at_rest(Vector2::zeros()));
        // The PIL lags at half the therapist's excursion: the feedback pulls back, toward it.
        let x = Vector2::new(0.04, 0.0);
        let pil = SitePacket::at_rest(Vector2::new(0.02, 0.0));
        let out = s.step(&input(x, Vector2::zeros(), Vector2::zeros(), pil));
        let t = Law::telemetry(&s);
        assert!((t.coupling_x - 150.0 * (0.02 - 0.04) - 0.1 * -out.accel[0]).abs() < 1e-12);
        assert!(t.coupling_x < 0.0, "reversed feedback sign would push away");
        // With the hand holding the handle still (F_h = -(F_s)), the robot's force on the
        // hand is the surface's, toward the PIL.
        let f_hold = -s.surface(&x, &Vector2::zeros(), &pil).force;
        let out = s.step(&input(x, Vector2::zeros(), f_hold, pil));
        assert!(out.accel.norm() < 1e-12);
        assert!(out.force_to_human[0] < 0.0);
    }

    #[test]
    fn the_pil_follows_the_mirror_of_the_pfl_through_the_gvf() {
        let cfg = ImpairedSiteConfig {
            local: z(0.5, 45.0, 5.0),
            mirror: beta(),
            gvf: GvfConfig::new(0.005, 350.0, 400.0).unwrap(),
        };
        let mut s = ImpairedSite::new(cfg, Vector2::zeros(), SitePacket::at_rest(Vector2::zeros()));
        let pfl = SitePacket::at_rest(Vector2::new(0.03, 0.02));
        let out = s.step(&input(
            Vector2::zeros(),
            Vector2::zeros(),
            Vector2::zeros(),
            pfl,
        ));
        // x_des = (-3, +2) cm: the GVF pulls -x, +y; F = K e exactly at the requested 400.
        let t = Law::telemetry(&s);
        assert_eq!(t.gvf.kappa, 400.0);
        assert!((t.coupling_x - 400.0 * -0.03).abs() < 1e-12);
        assert!((out.accel - Vector2::new(-0.03, 0.02) * (400.0 / 0.5)).norm() < 1e-9);
        // Inside the dead zone the surface is the local impedance alone.
        let near = Vector2::new(-0.03 + 0.001, 0.02);
        let out = s.step(&input(near, Vector2::zeros(), Vector2::zeros(), pfl));
        assert!((out.accel - near * (-5.0 / 0.5)).norm() < 1e-12);
    }

    #[test]
    fn every_site_steps_on_its_surface_and_sends_its_own_state() {
        // The one generic step: a = (F_h + F_s)/M_r, -F_h rendered, (x, v, a) sent, for the
        // three surfaces alike.
        let x = Vector2::new(0.012, -0.004);
        let v = Vector2::new(0.05, 0.02);
        let f_h = Vector2::new(0.7, -1.1);
        let remote = SitePacket {
            x: Vector2::new(-0.02, 0.03),
            v: Vector2::new(0.01, -0.04),
            a: Vector2::new(0.3, 0.2),
        };
        let check = |out: SiteOutput<2>, s: Surface<2>| {
            assert!((out.accel * s.mass - f_h - s.force).norm() < 1e-12);
            assert!((out.force_to_human + f_h).norm() < 1e-12);
            assert_eq!(out.packet.x, x);
            assert_eq!(out.packet.v, v);
            assert_eq!(out.packet.a, out.accel);
        };
        let rest = SitePacket::at_rest(Vector2::zeros());
        let mut t = TherapistSite::new(
            TherapistSiteConfig {
                local: z(0.5, 20.0, 20.0),
                feedback: z(0.1, 10.0, 150.0),
            },
            Vector2::zeros(),
            rest,
        );
        let out = t.step(&input(x, v, f_h, remote));
        check(out, t.surface(&x, &v, &remote));
        let mut f = FunctionalSite::new(
            FunctionalSiteConfig {
                local: z(0.5, 20.0, 10.0),
                coupling: z(0.1, 20.0, 250.0),
                mirror: beta(),
            },
            Vector2::zeros(),
            rest,
        );
        let out = f.step(&input(x, v, f_h, remote));
        check(out, f.surface(&x, &v, &remote));
        let cfg = ImpairedSiteConfig {
            local: z(0.5, 45.0, 5.0),
            mirror: beta(),
            gvf: GvfConfig::new(0.005, 350.0, 400.0).unwrap(),
        };
        let mut p = ImpairedSite::new(cfg, Vector2::zeros(), rest);
        let out = p.step(&input(x, v, f_h, remote));
        // A fresh twin renders the same surface (its fixture steps once, as the site's did).
        let mut twin = ImpairedSite::new(cfg, Vector2::zeros(), rest);
        check(out, twin.surface(&x, &v, &remote.x, 400.0));
        assert_eq!(Law::telemetry(&p).gvf, twin.gvf().telemetry());
        assert!(Law::telemetry(&p).gvf.active);
    }

    #[test]
    fn non_finite_input_gives_the_safe_output_and_a_fault() {
        let cfg = TherapistSiteConfig {
            local: z(0.5, 20.0, 20.0),
            feedback: z(0.1, 10.0, 150.0),
        };
        let mut s =
            TherapistSite::new(cfg, Vector2::zeros(), SitePacket::at_rest(Vector2::zeros()));
        let good = s.step(&input(
            Vector2::new(0.01, 0.0),
            Vector2::zeros(),
            Vector2::zeros(),
            SitePacket::at_rest(Vector2::zeros()),
        ));
        let out = s.step(&input(
            Vector2::new(f64::NAN, 0.0),
            Vector2::zeros(),
            Vector2::zeros(),
            SitePacket::at_rest(Vector2::zeros()),
        ));
        assert_eq!(out.accel, Vector2::zeros());
        assert_eq!(out.force_to_human, Vector2::zeros());
        assert_eq!(out.packet, good.packet);
        assert!(Law::fault(&s).contains(Fault::NON_FINITE_INPUT));
        // A bad packet is ignored: the last good one is used.
        let mut bad = SitePacket::at_rest(Vector2::zeros());
        bad.v[1] = f64::INFINITY;
        let out = s.step(&input(
            Vector2::new(0.01, 0.0),
            Vector2::zeros(),
            Vector2::zeros(),
            bad,
        ));
        assert_eq!(out.accel, good.accel);
        assert!(Law::fault(&s).contains(Fault::NON_FINITE_INPUT));
        Law::reset(&mut s);
        assert!(Law::fault(&s).is_none());
    }
}
