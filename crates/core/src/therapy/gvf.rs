//! The guidance virtual fixture (GVF) of \[mirror\] eq. (2), with bounded stiffness.
//!
//! `e = x_des,PIL - x_PIL` (m). With the hard dead zone of the paper,
//! `F_GVF = K_GVF(t) e` when `|e| > R_GVF` (Euclidean norm: a sphere about `x_des,PIL`), else
//! 0: the force jumps from 0 to `K R_GVF` at the boundary. `DeadZone::Soft`,
//! `K (|e| - R) e/|e|`, is continuous; it is not the paper's and gives other numbers.
//! `F_GVF` is the force the robot applies to the impaired limb (N).
//!
//! Stiffness: `K_GVF(t)` is projected onto `[kappa_min, kappa_max]`, `0 < kappa_min <=
//! kappa_max` (N/m), whatever sets it: a schedule or a live command (the request of each
//! step), or the projected integral assist-as-needed law (not from the paper, which has no
//! adaptation law) `K_{k+1} = Proj(K_k + T_s gamma (|e_k| - R_GVF))`, `K_0 = kappa_min`,
//! `gamma >= 0` (N m^-2 s^-1). The telemetry says when a value was clamped.
//!
//! Invariants: `|F| <= kappa_max |e|`; `F = 0` whenever `|e| <= R` (hard and soft).
//! Non-finite position: zero force and [`Fault::NON_FINITE_INPUT`]; a non-finite stiffness
//! request keeps the last stiffness and raises the same flag.

use nalgebra::SVector;

use crate::Fault;
use crate::error::{ConfigError, check_positive, check_range};
use crate::law::Law;
use crate::math::{all_finite, norm};

/// Shape of the dead zone.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DeadZone {
    /// \[mirror\] eq. (2) as written: `F = K e` outside the sphere, 0 inside.
    Hard,
    /// Continuous variant (not the paper's): `F = K (|e| - R) e/|e|` outside, 0 inside.
    Soft,
}

/// Who sets the stiffness.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StiffnessSource {
    /// The request passed with each step (a schedule or a command), projected.
    Commanded,
    /// The projected integral law (not from \[mirror\]); `gamma` in N m^-2 s^-1, `dt` the
    /// sample period (s). The step's request is ignored.
    Adaptive {
        /// Adaptation gain `gamma >= 0` (N m^-2 s^-1).
        gamma: f64,
        /// Sample period `T_s` (s).
        dt: f64,
    },
}

/// Validated GVF parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GvfConfig {
    radius: f64,
    kappa_min: f64,
    kappa_max: f64,
    dead_zone: DeadZone,
    source: StiffnessSource,
}

impl GvfConfig {
    /// Dead-zone radius `R_GVF >= 0` (m) and stiffness bounds `0 < kappa_min <= kappa_max`
    /// (N/m); the hard dead zone and commanded stiffness.
    pub fn new(radius: f64, kappa_min: f64, kappa_max: f64) -> Result<Self, ConfigError> {
        check_range("radius", radius, 0.0, 1.0e3)?;
        check_positive("kappa_min", kappa_min)?;
        check_range("kappa_max", kappa_max, kappa_min, 1.0e12)?;
        Ok(Self {
            radius,
            kappa_min,
            kappa_max,
            dead_zone: DeadZone::Hard,
            source: StiffnessSource::Commanded,
        })
    }

    /// With another dead-zone shape.
    pub fn with_dead_zone(mut self, dead_zone: DeadZone) -> Self {
        self.dead_zone = dead_zone;
        self
    }

    /// With the projected integral adaptation law (`gamma >= 0` N m^-2 s^-1, `dt > 0` s).
    pub fn with_adaptation(mut self, gamma: f64, dt: f64) -> Result<Self, ConfigError> {
        check_range("gamma", gamma, 0.0, 1.0e12)?;
        check_positive("dt", dt)?;
        self.source = StiffnessSource::Adaptive { gamma, dt };
        Ok(self)
    }

    /// Dead-zone radius (m).
    pub fn radius(&self) -> f64 {
        self.radius
    }
    /// Lower stiffness bound (N/m).
    pub fn kappa_min(&self) -> f64 {
        self.kappa_min
    }
    /// Upper stiffness bound (N/m).
    pub fn kappa_max(&self) -> f64 {
        self.kappa_max
    }
    /// Dead-zone shape.
    pub fn dead_zone(&self) -> DeadZone {
        self.dead_zone
    }
    /// Stiffness source.
    pub fn source(&self) -> StiffnessSource {
        self.source
    }

    /// Projection onto `[kappa_min, kappa_max]`; `None` for a non-finite value.
    pub fn project(&self, kappa: f64) -> Option<f64> {
        if kappa.is_nan() {
            return None;
        }
        Some(kappa.clamp(self.kappa_min, self.kappa_max))
    }
}

/// Telemetry of the last step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct GvfTelemetry {
    /// Stiffness applied this step (N/m), always in `[kappa_min, kappa_max]`.
    pub kappa: f64,
    /// Stiffness requested (the step's request, or the adaptation law's unprojected update)
    /// (N/m); NaN when the request was not finite.
    pub kappa_requested: f64,
    /// True when the request lay outside `[kappa_min, kappa_max]` and was projected.
    pub clamped: bool,
    /// True when the limb was outside the dead zone (a force was applied).
    pub active: bool,
    /// `|e|` (m).
    pub error_norm: f64,
    /// Fault flags.
    pub fault: Fault,
}

/// One GVF sample in: desired and actual position of the impaired limb (m) and the stiffness
/// request (N/m, ignored by the adaptive source).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GvfInput<const N: usize> {
    /// `x_des,PIL` (m).
    pub x_des: SVector<f64, N>,
    /// `x_PIL` (m).
    pub x: SVector<f64, N>,
    /// Requested `K_GVF` (N/m).
    pub kappa_request: f64,
}

/// The guidance virtual fixture on N DOF.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GuidanceFixture<const N: usize> {
    config: GvfConfig,
    kappa: f64,
    telemetry: GvfTelemetry,
}

impl<const N: usize> GuidanceFixture<N> {
    /// A fixture at `K = kappa_min`.
    pub fn new(config: GvfConfig) -> Self {
        Self {
            config,
            kappa: config.kappa_min,
            telemetry: GvfTelemetry {
                kappa: config.kappa_min,
                kappa_requested: config.kappa_min,
                ..GvfTelemetry::default()
            },
        }
    }

    /// The configuration.
    pub fn config(&self) -> &GvfConfig {
        &self.config
    }

    /// The stiffness the next force will use (N/m).
    pub fn kappa(&self) -> f64 {
        self.kappa
    }

    /// \[mirror\] eq. (2): `F_GVF` (N) for desired position `x_des` (m), limb position `x` (m)
    /// and a stiffness request (N/m; projected; ignored by the adaptive law).
    #[inline]
    pub fn step(
        &mut self,
        x_des: &SVector<f64, N>,
        x: &SVector<f64, N>,
        kappa_request: f64,
    ) -> SVector<f64, N> {
        let mut fault = Fault::NONE;
        let cfg = &self.config;
        // The stiffness of this step: the projected request, or the law's current value.
        let mut requested = self.kappa;
        let mut clamped = false;
        if cfg.source == StiffnessSource::Commanded {
            requested = kappa_request;
            if kappa_request.is_finite() {
                let k = kappa_request.clamp(cfg.kappa_min, cfg.kappa_max);
                clamped = k != kappa_request;
                self.kappa = k;
            } else {
                // NaN or infinite: refused, the last stiffness is kept.
                fault |= Fault::NON_FINITE_INPUT;
            }
        }
        let kappa = self.kappa;
        let e = x_des - x;
        let en = norm(&e);
        // A finite |e| implies finite positions (a NaN or infinite component makes a
        // component of `e`, so its norm, NaN or infinite), so the component checks run only
        // when |e| is not finite (issue 17: off the usual sample's path); the same faults.
        if !en.is_finite() && (!all_finite(x_des) || !all_finite(x)) {
            self.telemetry = GvfTelemetry {
                kappa,
                kappa_requested: requested,
                clamped,
                active: false,
                error_norm: f64::NAN,
                fault: fault | Fault::NON_FINITE_INPUT,
            };
            return SVector::zeros();
        }
        let r = cfg.radius;
        let active = en > r;
        let force = if !active {
            SVector::zeros()
        } else {
            match cfg.dead_zone {
                DeadZone::Hard => e * kappa,
                DeadZone::Soft => e * (kappa * (en - r) / en),
            }
        };
        if let StiffnessSource::Adaptive { gamma, dt } = cfg.source {
            // K_{k+1} = Proj(K_k + T_s gamma (|e_k| - R)); not from [mirror].
            let next = kappa + dt * gamma * (en - r);
            requested = next;
            if let Some(k) = cfg.project(next) {
                clamped = k != next;
                self.kappa = k;
            }
        }
        self.telemetry = GvfTelemetry {
            kappa,
            kappa_requested: requested,
            clamped,
            active,
            error_norm: en,
            fault,
        };
        force
    }

    /// Telemetry of the last step.
    pub fn telemetry(&self) -> GvfTelemetry {
        self.telemetry
    }

    /// Back to `K = kappa_min`.
    pub fn reset(&mut self) {
        *self = Self::new(self.config);
    }
}

impl<const N: usize> Law for GuidanceFixture<N> {
    type Input = GvfInput<N>;
    type Output = SVector<f64, N>;
    type Telemetry = GvfTelemetry;

    #[inline]
    fn step(&mut self, input: &GvfInput<N>) -> SVector<f64, N> {
        GuidanceFixture::step(self, &input.x_des, &input.x, input.kappa_request)
    }
    fn telemetry(&self) -> GvfTelemetry {
        self.telemetry
    }
    fn fault(&self) -> Fault {
        self.telemetry.fault
    }
    fn reset(&mut self) {
        GuidanceFixture::reset(self)
    }
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use nalgebra::Vector2;
    use proptest::prelude::*;

    fn gvf(dz: DeadZone) -> GuidanceFixture<2> {
        GuidanceFixture::new(
            GvfConfig::new(0.005, 350.0, 400.0)
                .unwrap()
                .with_dead_zone(dz),
        )
    }

    #[test]
    fn refuses_bad_bounds_by_name() {
        assert_eq!(
            GvfConfig::new(-1.0, 1.0, 2.0).unwrap_err().parameter(),
            "radius"
        );
        assert_eq!(
            GvfConfig::new(0.0, 0.0, 2.0).unwrap_err().parameter(),
            "kappa_min"
        );
        assert_eq!(
            GvfConfig::new(0.0, 3.0, 2.0).unwrap_err().parameter(),
            "kappa_max"
        );
        let c = GvfConfig::new(0.0, 1.0, 2.0).unwrap();
        assert_eq!(
            c.with_adaptation(-1.0, 0.001).unwrap_err().parameter(),
            "gamma"
        );
    }

    #[test]
    fn zero_inside_exactly_k_e_outside_and_the_force_jumps_at_the_boundary() {
        let mut g = gvf(DeadZone::Hard);
        let x_des = Vector2::new(0.01, -0.02);
        // Inside (|e| = 4 mm) and on the boundary (|e| = R): no force.
        assert_eq!(
            g.step(&x_des, &(x_des - Vector2::new(0.004, 0.0)), 375.0),
            Vector2::zeros()
        );
        assert!(!g.telemetry().active);
        let origin = Vector2::zeros();
        assert_eq!(
            g.step(&origin, &Vector2::new(0.0, -0.005), 375.0),
            Vector2::zeros()
        );
        // Outside: exactly K e, pointing from the limb to the target.
        let x_out = x_des - Vector2::new(0.003, 0.0045);
        let e = x_des - x_out;
        let f = g.step(&x_des, &x_out, 375.0);
        assert_eq!(f, e * 375.0);
        assert!(f.dot(&e) > 0.0, "the fixture pulls toward x_des");
        assert!(g.telemetry().active);
        // The hard dead zone jumps to about K R at the boundary; the soft one starts at 0.
        let just_out = Vector2::new(0.005 + 1e-9, 0.0);
        let fh = g.step(&x_des, &(x_des - just_out), 400.0);
        assert!((fh.norm() - 400.0 * 0.005).abs() < 1e-5);
        let mut s = gvf(DeadZone::Soft);
        let fs = s.step(&x_des, &(x_des - just_out), 400.0);
        assert!(fs.norm() < 1e-5);
        let fs = s.step(&x_des, &x_out, 400.0);
        let en = e.norm();
        assert!((fs - e * (400.0 * (en - 0.005) / en)).norm() < 1e-12);
    }

    #[test]
    fn a_wrong_sign_or_a_missing_dead_zone_is_caught() {
        // Named wrong implementations: e = x - x_des (sign flipped), and no dead zone.
        let wrong_sign = |x_des: Vector2<f64>, x: Vector2<f64>, k: f64| (x - x_des) * k;
        let no_dead_zone = |x_des: Vector2<f64>, x: Vector2<f64>, k: f64| (x_des - x) * k;
        let mut g = gvf(DeadZone::Hard);
        let (xd, x) = (Vector2::new(0.0, 0.0), Vector2::new(0.01, 0.0));
        assert_ne!(g.step(&xd, &x, 375.0), wrong_sign(xd, x, 375.0));
        let x_in = Vector2::new(0.002, 0.0);
        assert_ne!(g.step(&xd, &x_in, 375.0), no_dead_zone(xd, x_in, 375.0));
    }

    #[test]
    fn requests_are_projected_and_reported_clamped() {
        let mut g = gvf(DeadZone::Hard);
        let (xd, x) = (Vector2::zeros(), Vector2::new(0.02, 0.0));
        g.step(&xd, &x, 1000.0);
        assert_eq!(g.telemetry().kappa, 400.0);
        assert!(g.telemetry().clamped);
        g.step(&xd, &x, 1.0);
        assert_eq!(g.telemetry().kappa, 350.0);
        assert!(g.telemetry().clamped);
        g.step(&xd, &x, 375.0);
        assert!(!g.telemetry().clamped);
        // A NaN or infinite request keeps the last stiffness and raises the flag.
        let f = g.step(&xd, &x, f64::NAN);
        assert_eq!(g.telemetry().kappa, 375.0);
        assert!(g.telemetry().fault.contains(Fault::NON_FINITE_INPUT));
        assert_eq!(f, (xd - x) * 375.0);
        g.step(&xd, &x, f64::INFINITY);
        assert_eq!(g.telemetry().kappa, 375.0);
        assert!(Law::fault(&g).contains(Fault::NON_FINITE_INPUT));
        // Non-finite position: zero force.
        let f = g.step(&xd, &Vector2::new(f64::NAN, 0.0), 375.0);
        assert_eq!(f, Vector2::zeros());
        assert!(g.telemetry().fault.contains(Fault::NON_FINITE_INPUT));
    }

    /// The finite-|e| shortcut of `step` (issue 17): a non-finite component of either
    /// position, next to any partner (also one that makes `e` overflow), refuses the sample;
    /// finite positions never do.
    #[test]
    fn every_non_finite_position_component_is_refused_whatever_its_partners() {
        let partners = [0.0, -0.0, 0.01, -1e300, f64::MAX, -f64::MAX];
        for b in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            for &p in &partners {
                for &q in &partners {
                    for i in 0..2 {
                        let good = Vector2::new(p, q);
                        let mut broken = good;
                        broken[i] = b;
                        for (xd, x) in [(broken, good), (good, broken), (broken, broken)] {
                            let mut g = GuidanceFixture::<2>::new(
                                GvfConfig::new(0.005, 350.0, 400.0).unwrap(),
                            );
                            assert_eq!(g.step(&xd, &x, 375.0), Vector2::zeros());
                            assert!(g.telemetry().fault.contains(Fault::NON_FINITE_INPUT));
                            assert!(g.telemetry().error_norm.is_nan());
                        }
                        let mut g =
                            GuidanceFixture::<2>::new(GvfConfig::new(0.005, 350.0, 400.0).unwrap());
                        g.step(&good, &Vector2::new(q, -p), 375.0);
                        assert!(!g.telemetry().fault.contains(Fault::NON_FINITE_INPUT));
                    }
                }
            }
        }
    }

    #[test]
    fn the_adaptive_law_rises_outside_relaxes_inside_and_stays_in_bounds() {
        let cfg = GvfConfig::new(0.005, 1.0, 400.0)
            .unwrap()
            .with_adaptation(5000.0, 0.001)
            .unwrap();
        let mut g = GuidanceFixture::<2>::new(cfg);
        assert_eq!(g.kappa(), 1.0);
        let xd = Vector2::zeros();
        // 2 cm outside: dK = 0.001 * 5000 * 0.015 = 0.075 per sample.
        g.step(&xd, &Vector2::new(0.02, 0.0), f64::NAN);
        assert!((g.kappa() - 1.075).abs() < 1e-12);
        assert!(g.telemetry().fault.is_none(), "the request is ignored");
        for _ in 0..100_000 {
            g.step(&xd, &Vector2::new(0.02, 0.0), 0.0);
        }
        assert_eq!(g.kappa(), 400.0);
        assert!(g.telemetry().clamped);
        // Inside the dead zone the stiffness relaxes, down to kappa_min.
        g.step(&xd, &Vector2::new(0.001, 0.0), 0.0);
        assert!(g.kappa() < 400.0);
        for _ in 0..1_000_000 {
            g.step(&xd, &Vector2::zeros(), 0.0);
        }
        assert_eq!(g.kappa(), 1.0);
    }

    proptest! {
        #[test]
        fn bounds_and_invariants_hold_for_any_request_sequence(
            reqs in proptest::collection::vec(
                prop_oneof![
                    -1e6..1e6f64,
                    Just(f64::NAN),
                    Just(f64::INFINITY),
                    Just(f64::NEG_INFINITY),
                    349.0..401.0f64,
                ],
                1..60),
            ex in -0.05..0.05f64, ey in -0.05..0.05f64,
            soft in any::<bool>(),
        ) {
            let dz = if soft { DeadZone::Soft } else { DeadZone::Hard };
            let mut g = gvf(dz);
            let x_des = Vector2::new(0.01, 0.02);
            let x = x_des - Vector2::new(ex, ey);
            let e = x_des - x;
            for r in reqs {
                let f = g.step(&x_des, &x, r);
                let t = g.telemetry();
                prop_assert!((350.0..=400.0).contains(&t.kappa));
                prop_assert!(f.norm() <= 400.0 * e.norm() * (1.0 + 1e-12));
                if e.norm() <= 0.005 {
                    prop_assert_eq!(f, Vector2::zeros());
                } else if !soft {
                    prop_assert_eq!(f, e * t.kappa);
                }
                if r.is_finite() {
                    prop_assert_eq!(t.clamped, !(350.0..=400.0).contains(&r));
                    prop_assert!(t.fault.is_none());
                } else {
                    prop_assert!(t.fault.contains(Fault::NON_FINITE_INPUT));
                }
            }
        }
    }
}
