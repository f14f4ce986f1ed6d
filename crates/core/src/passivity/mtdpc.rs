//! Modulated time-domain passivity control (M-TDPC), \[mtdpc\] sec. VI, eqs. (28)-(40).
//!
//! The passivity differential `PD = E_p + E_th` (eqs. 28-29, 33) credits the patient's limb
//! with the energy `(xi_p - xi_r) int |v_p|^2` that its excess of passivity can absorb; only
//! the lack of passivity beyond it (eqs. 30, 32) is damped out, through the windowed
//! observer (eq. 40) and the variable damper (eqs. 38-39). See [`super::stabilizer`].

use nalgebra::SVector;

use super::PassivityTelemetry;
use super::observer::WindowedEnergyObserver;
use super::stabilizer::{PassivityStabilizer, StabilizerLimits};
use crate::error::{ConfigError, check_positive, check_range};

/// Largest accepted EOP or margin (N s/m): beyond this a value is a unit mistake.
pub const MAX_PASSIVITY_INDEX: f64 = 1.0e6;

/// Validated M-TDPC parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MtdpcConfig {
    dt: f64,
    xi_p: f64,
    xi_r: f64,
    gamma_w: f64,
    limits: StabilizerLimits,
}

impl MtdpcConfig {
    /// `dt` sample period (s); `xi_p` identified EOP of the relaxed limb (N s/m, eq. 31);
    /// `xi_r` stability margin (N s/m, eq. 27); `gamma_w` forgetting factor in [0, 1].
    pub fn new(dt: f64, xi_p: f64, xi_r: f64, gamma_w: f64) -> Result<Self, ConfigError> {
        check_positive("dt", dt)?;
        check_range("xi_p", xi_p, 0.0, MAX_PASSIVITY_INDEX)?;
        check_range("xi_r", xi_r, 0.0, MAX_PASSIVITY_INDEX)?;
        check_range("gamma_w", gamma_w, 0.0, 1.0)?;
        Ok(Self {
            dt,
            xi_p,
            xi_r,
            gamma_w,
            limits: StabilizerLimits::default(),
        })
    }

    /// Replaces the limits (force saturation, damping bound, input sanity limits).
    pub fn with_limits(mut self, limits: StabilizerLimits) -> Result<Self, ConfigError> {
        limits.validate()?;
        self.limits = limits;
        Ok(self)
    }

    /// Adds a force saturation (N) applied after modulation.
    pub fn with_max_force(self, max_force: f64) -> Result<Self, ConfigError> {
        let limits = StabilizerLimits {
            max_force: Some(max_force),
            ..self.limits
        };
        self.with_limits(limits)
    }

    /// Sample period (s).
    pub fn dt(&self) -> f64 {
        self.dt
    }
    /// EOP of the relaxed limb (N s/m).
    pub fn xi_p(&self) -> f64 {
        self.xi_p
    }
    /// Stability margin (N s/m).
    pub fn xi_r(&self) -> f64 {
        self.xi_r
    }
    /// Forgetting factor.
    pub fn gamma_w(&self) -> f64 {
        self.gamma_w
    }
    /// Limits.
    pub fn limits(&self) -> StabilizerLimits {
        self.limits
    }
}

/// The M-TDPC on an N-DOF port.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mtdpc<const N: usize> {
    config: MtdpcConfig,
    port: PassivityStabilizer<N>,
}

impl<const N: usize> Mtdpc<N> {
    /// Builds the controller at rest.
    pub fn new(config: MtdpcConfig) -> Self {
        let observer = WindowedEnergyObserver::from_validated(config.dt, config.gamma_w);
        let port =
            PassivityStabilizer::from_validated(config.xi_p - config.xi_r, observer, config.limits);
        Self { config, port }
    }

    /// One sample: hand velocity `v_p` (m/s) and received therapist force `f_th_hat` (N)
    /// in, modulated force `f_th_mod` (N) out, eq. (38).
    #[inline]
    pub fn step(&mut self, v_p: &SVector<f64, N>, f_th_hat: &SVector<f64, N>) -> SVector<f64, N> {
        self.port.step(v_p, f_th_hat)
    }

    /// Telemetry of the last step.
    #[inline]
    pub fn telemetry(&self) -> PassivityTelemetry {
        self.port.telemetry()
    }

    /// The configuration.
    pub fn config(&self) -> &MtdpcConfig {
        &self.config
    }

    /// Back to rest.
    pub fn reset(&mut self) {
        self.port.reset();
    }
}

super::port_law!(Mtdpc);

#[cfg(test)]
mod tests {
    use super::*;
    use crate::passivity::stabilizer::MIN_DAMPED_SPEED;
    use nalgebra::Vector1;

    fn v1(x: f64) -> Vector1<f64> {
        Vector1::new(x)
    }

    #[test]
    fn passes_the_force_unchanged_while_the_limb_credit_covers_the_deficit() {
        // credit = 8.05 - 1.05 = 7; assistive force 5 v with v = 1: P_L = 7 - 5 = 2 > 0.
        let cfg = MtdpcConfig::new(0.01, 8.05, 1.05, 0.7).unwrap();
        let mut c = Mtdpc::<1>::new(cfg);
        for _ in 0..100 {
            let f = c.step(&v1(1.0), &v1(5.0));
            assert_eq!(f[0], 5.0);
            assert_eq!(c.telemetry().alpha, 0.0);
        }
    }

    #[test]
    fn hand_computed_sequence_energy_domain() {
        // credit 2, G_w = 1, dT = 0.1. Samples (v, f_hat):
        // n=0: (1, 5): P_L = 2 - 5 = -3, LOP = -0.3, alpha = 0.3/(0.1*1) = 3, f = 5 - 3 = 2
        // n=1: (2, 2): P_L = 8 - 4 = 4, LOP = -0.3 + (4 + 3*1)*0.1 = 0.4, alpha = 0, f = 2
        // n=2: (-1, 10): P_L = 2 + 10 = 12, LOP = 0.4 + 1.2 = 1.6, f = 10
        // n=3: (1, 30): P_L = 2 - 30 = -28, LOP = 1.6 - 2.8 = -1.2, alpha = 12, f = 30 - 12 = 18
        let cfg = MtdpcConfig::new(0.1, 3.0, 1.0, 1.0).unwrap();
        let mut c = Mtdpc::<1>::new(cfg);
        let seq = [
            (1.0, 5.0, -0.3, 3.0, 2.0),
            (2.0, 2.0, 0.4, 0.0, 2.0),
            (-1.0, 10.0, 1.6, 0.0, 10.0),
            (1.0, 30.0, -1.2, 12.0, 18.0),
        ];
        for (v, fh, lop, alpha, f) in seq {
            let out = c.step(&v1(v), &v1(fh));
            let t = c.telemetry();
            assert!(
                (t.observed_energy - lop).abs() < 1e-12,
                "lop {}",
                t.observed_energy
            );
            assert!((t.alpha - alpha).abs() < 1e-9, "alpha {}", t.alpha);
            assert!((out[0] - f).abs() < 1e-9, "f {}", out[0]);
            assert!(t.credited_energy >= -1e-12);
        }
    }

    #[test]
    fn injected_damping_dissipates_energy() {
        // A strongly assistive force in phase with v: the damper must reduce the power the
        // patient receives (-f_p . v = f_out . v) and raise the port's passivity integral.
        let cfg = MtdpcConfig::new(0.01, 2.0, 1.0, 1.0).unwrap();
        let mut c = Mtdpc::<2>::new(cfg);
        let v = nalgebra::Vector2::new(0.3, -0.4);
        let f_hat = v * 20.0;
        let out = c.step(&v, &f_hat);
        let t = c.telemetry();
        assert!(t.alpha > 0.0);
        // Power delivered to the hand drops, and by exactly alpha |v|^2.
        let delivered_before = f_hat.dot(&v);
        let delivered_after = out.dot(&v);
        assert!(delivered_after < delivered_before);
        assert!((delivered_before - delivered_after - t.alpha * v.dot(&v)).abs() < 1e-12);
        // And the credited integral of the stabilised port is restored to zero, not below.
        assert!(t.credited_energy.abs() < 1e-12);
    }

    #[test]
    fn non_finite_input_gives_zero_force_and_a_fault() {
        let cfg = MtdpcConfig::new(0.01, 8.05, 1.05, 0.7).unwrap();
        let mut c = Mtdpc::<1>::new(cfg);
        let out = c.step(&v1(f64::NAN), &v1(1.0));
        assert_eq!(out[0], 0.0);
        assert!(c.telemetry().fault.contains(crate::Fault::NON_FINITE_INPUT));
        let out = c.step(&v1(0.1), &v1(f64::INFINITY));
        assert_eq!(out[0], 0.0);
        let out = c.step(&v1(1e9), &v1(1.0));
        assert_eq!(out[0], 0.0);
        assert!(
            c.telemetry()
                .fault
                .contains(crate::Fault::INPUT_OUT_OF_RANGE)
        );
        // The next good sample works normally.
        let out = c.step(&v1(0.1), &v1(0.1));
        assert_eq!(out[0], 0.1);
        assert!(c.telemetry().fault.is_none());
    }

    #[test]
    fn saturation_is_applied_after_modulation_and_a_cut_deficit_is_carried() {
        let cfg = MtdpcConfig::new(0.01, 1.0, 1.0, 1.0)
            .unwrap()
            .with_max_force(30.0)
            .unwrap();
        let mut c = Mtdpc::<1>::new(cfg);
        // f_hat = 100 in phase with v = 1: alpha = 100 -> f_mod = 0, no saturation.
        let out = c.step(&v1(1.0), &v1(100.0));
        assert!(out[0].abs() < 1e-9);
        // Now a huge opposing force: saturated to -30, no deficit (passive).
        let out = c.step(&v1(1.0), &v1(-100.0));
        assert_eq!(out[0], -30.0);
        assert!(c.telemetry().fault.contains(crate::Fault::SATURATED));
        // A tiny velocity after a big deficit: the damper would need a force beyond 30 N.
        let mut c = Mtdpc::<1>::new(cfg);
        c.step(&v1(1.0), &v1(50.0)); // alpha = 50, f = 0
        let out = c.step(&v1(0.01), &v1(1.0e4)); // needs f_mod = 0 but 1e4 - alpha*0.01..
        assert!(out[0].abs() <= 30.0 + 1e-9);
    }

    #[test]
    fn refuses_bad_parameters_by_name() {
        assert_eq!(
            MtdpcConfig::new(0.01, -1.0, 1.0, 0.7)
                .unwrap_err()
                .parameter(),
            "xi_p"
        );
        assert_eq!(
            MtdpcConfig::new(0.01, 8.0, f64::NAN, 0.7)
                .unwrap_err()
                .parameter(),
            "xi_r"
        );
        assert_eq!(
            MtdpcConfig::new(0.01, 8.0, 1.0, -0.1)
                .unwrap_err()
                .parameter(),
            "gamma_w"
        );
        assert_eq!(
            MtdpcConfig::new(-0.01, 8.0, 1.0, 0.7)
                .unwrap_err()
                .parameter(),
            "dt"
        );
        let cfg = MtdpcConfig::new(0.01, 8.0, 1.0, 0.7).unwrap();
        assert_eq!(
            cfg.with_max_force(0.0).unwrap_err().parameter(),
            "max_force"
        );
    }

    /// Issue 16, defect 7: in a session the M-TDPC once let the full received force (1.77 N)
    /// through for one 1 ms sample right after a zero crossing of the hand velocity, its
    /// damping going from ~3e4 N s/m to 0 and back. This is the law, not the daemon (which
    /// commands the law's output times the watchdog's scale): with an unbounded damper each
    /// sample dissipates its whole deficit (eq. 39), so eq. (40) restarts from `P_L dt`; at the
    /// crossing the force opposes the new velocity, `P_L > 0`, the observation is not in
    /// deficit and eq. (39) injects no damping. The sample is passive (it absorbs energy),
    /// which is why the law passes it. The numbers of the issue, reproduced:
    #[test]
    fn at_a_crossing_the_force_passes_only_in_a_passive_sample() {
        let cfg = MtdpcConfig::new(1e-3, 8.05, 1.05, 0.7).unwrap();
        let mut c = Mtdpc::<1>::new(cfg);
        let f = 1.77;
        for v in [6e-5, 5e-5, 4e-5] {
            let out = c.step(&v1(v), &v1(f));
            // Damped down to the limb credit's share, (xi_p - xi_r) v: ~0.
            assert!(out[0].abs() < 1e-3, "damped to ~0: {}", out[0]);
            assert!(c.telemetry().alpha > 2e4);
        }
        let out = c.step(&v1(-3e-5), &v1(f));
        let t = c.telemetry();
        assert_eq!((out[0], t.alpha), (f, 0.0));
        assert!(t.observed_energy >= 0.0, "no deficit in the window");
        assert!(
            out[0] * -3e-5 < 0.0,
            "the force opposes the motion: passive"
        );
    }

    /// Issue 16, defect 7, with a deficit pending: in the daemons' configuration (1 DOF,
    /// no damping bound, `max_force` 30 N, a received force within it) the damper
    /// dissipates each sample's whole deficit, so eq. (40) restarts from `P_L dt`: at a
    /// sample with `|v| <= MIN_DAMPED_SPEED` (also exactly 0) `P_L = 0` and the window holds
    /// `LOP = G_w max(LOP(n-1), 0) >= 0`, no deficit. A deficit can be pending there only
    /// once one was carried (the damping bound or the saturation cut the damper): then the
    /// received force passes while the deficit waits for motion (named below).
    #[test]
    fn with_the_daemons_configuration_no_deficit_is_pending_at_rest_or_at_a_crossing() {
        let cfg = MtdpcConfig::new(1e-3, 8.05, 1.05, 0.7)
            .unwrap()
            .with_max_force(30.0)
            .unwrap();
        let mut c = Mtdpc::<1>::new(cfg);
        for v in [6e-5, 5e-5, 4e-5, 1e-6, 2e-9] {
            let out = c.step(&v1(v), &v1(1.77));
            assert!(out[0].abs() < 1e-3, "damped: {}", out[0]);
            // Nothing carried beyond round-off (the law's own threshold of a carried
            // deficit, `DEFICIT_CARRIED`, is 1e-12 J).
            assert!(c.telemetry().carried_deficit > -1e-12);
            assert!(!c.telemetry().fault.contains(crate::Fault::DEFICIT_CARRIED));
        }
        for v in [0.0, 5e-10, -5e-10, 0.0] {
            let out = c.step(&v1(v), &v1(1.77));
            let t = c.telemetry();
            assert_eq!(out[0], 1.77);
            assert!(
                t.observed_energy > -1e-12,
                "a deficit at rest: {}",
                t.observed_energy
            );
        }
    }

    /// The one case where the received force passes with a deficit pending: a deficit
    /// carried by a damping bound (or a saturation that cut the damper), then a sample with
    /// the hand at rest (`|v| <= MIN_DAMPED_SPEED`). No damper can act on a hand at rest; the
    /// power exchanged in that sample is `|f| |v| <= 1.77 N x 1e-9 m/s`, and the deficit is
    /// kept (not forgotten) and damped at the next motion.
    #[test]
    fn a_carried_deficit_waits_for_motion_while_the_hand_is_at_rest() {
        let limits = StabilizerLimits {
            max_damping: Some(100.0),
            ..StabilizerLimits::default()
        };
        let cfg = MtdpcConfig::new(1e-3, 8.05, 1.05, 1.0)
            .unwrap()
            .with_limits(limits)
            .unwrap();
        let mut c = Mtdpc::<1>::new(cfg);
        c.step(&v1(1e-3), &v1(1.77));
        assert!(
            c.telemetry().carried_deficit < 0.0,
            "the bound cut the damper"
        );
        let out = c.step(&v1(0.0), &v1(1.77));
        let t = c.telemetry();
        assert_eq!(out[0], 1.77);
        assert!(t.observed_energy < 0.0, "the deficit is pending");
        assert_eq!(t.alpha, 0.0);
        // At the next motion the damper works on the kept deficit.
        c.step(&v1(1e-3), &v1(1.77));
        assert!(c.telemetry().alpha > 0.0);
    }

    use proptest::prelude::*;

    /// Cases of the passivity property tests: `PASSIVITY_CASES` (the long run, e.g.
    /// `PASSIVITY_CASES=10000`), else 2000 (CI).
    fn passivity_cases() -> u32 {
        extern crate std;
        std::env::var("PASSIVITY_CASES")
            .ok()
            .and_then(|s| s.parse().ok())
            .unwrap_or(2000)
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(passivity_cases()))]
        /// Velocity sign changes near zero (exact zeros and speeds below the damper's floor
        /// included) after a deficit built by a force along a slow motion, in the daemons'
        /// configuration (no damping bound, `max_force` 30 N, the received force within it):
        /// - above the floor the received force passes unmodulated along the motion only
        ///   with no deficit in the window (beyond round-off, the law's 1e-12 J threshold of
        ///   `DEFICIT_CARRIED`): the spike is a sample without a deficit;
        /// - a deficit is pending (and the force passes, no damper acting) only from samples
        ///   below the floor, `|v| <= MIN_DAMPED_SPEED`, and is bounded by their energy
        ///   `sum |f v| dT` (at most 30 N x 1e-9 m/s x 1 ms = 3e-11 J per sample).
        #[test]
        fn in_the_daemons_configuration_a_deficit_is_pending_only_from_motion_below_the_floor(
            f_hat in -29.0..29.0f64,
            build in 1usize..20,
            mags in proptest::collection::vec(prop_oneof![Just(0.0), 0.0..2e-9f64, 1e-8..1e-3f64], 2..40),
            signs in proptest::collection::vec(any::<bool>(), 40),
            gamma_w in 0.0..=1.0f64,
        ) {
            let dt = 1e-3;
            let cfg = MtdpcConfig::new(dt, 8.05, 1.05, gamma_w)
                .unwrap()
                .with_max_force(30.0)
                .unwrap();
            let mut c = Mtdpc::<1>::new(cfg);
            let s = f_hat.signum();
            for _ in 0..build {
                c.step(&v1(1e-3 * s), &v1(f_hat));
            }
            // Energy the port exchanged below the damper's floor since the last sample
            // that left no deficit.
            let mut budget = 0.0;
            let tol = 1e-12;
            for (k, m) in mags.iter().enumerate() {
                let v = if signs[k] { *m } else { -*m };
                let below = v * v <= MIN_DAMPED_SPEED * MIN_DAMPED_SPEED;
                if below {
                    budget += (f_hat * v).abs() * dt;
                }
                let out = c.step(&v1(v), &v1(f_hat));
                let t = c.telemetry();
                prop_assert!(out[0].is_finite() && out[0].abs() <= 30.0);
                if below {
                    prop_assert!(t.observed_energy > -(budget + tol), "LOP {} beyond the floor's {}", t.observed_energy, budget);
                }
                prop_assert!(t.carried_deficit > -(budget + tol), "carried {} beyond {}", t.carried_deficit, budget);
                if out[0] == f_hat && f_hat * v > 0.0 && !below {
                    prop_assert!(t.observed_energy > -tol, "full force with LOP {} at v {}", t.observed_energy, v);
                }
                if t.carried_deficit > -tol {
                    budget = 0.0;
                }
            }
        }

        /// Velocity sign changes near zero with a deficit pending: the received force passes
        /// unmodulated only when the windowed observation shows no deficit (or the speed is
        /// below the damper's floor), the output is finite, the injected damping always
        /// opposes the motion, and the credited passivity integral never goes negative.
        #[test]
        fn sign_changes_near_zero_never_pass_the_force_with_a_deficit_in_the_window(
            f_hat in 0.1..10.0f64,
            build in 1usize..20,
            mags in proptest::collection::vec(1e-8..1e-3f64, 2..40),
            signs in proptest::collection::vec(any::<bool>(), 40),
            gamma_w in 0.0..=1.0f64,
            max_damping in proptest::option::of(10.0..1e5f64),
        ) {
            let limits = StabilizerLimits {
                max_damping,
                ..StabilizerLimits::default()
            };
            let cfg = MtdpcConfig::new(1e-3, 8.05, 1.05, gamma_w)
                .unwrap()
                .with_limits(limits)
                .unwrap();
            let mut c = Mtdpc::<1>::new(cfg);
            // A deficit: a strong force along a slow motion.
            for _ in 0..build {
                c.step(&v1(1e-3), &v1(f_hat));
            }
            for (k, m) in mags.iter().enumerate() {
                let v = if signs[k] { *m } else { -*m };
                let out = c.step(&v1(v), &v1(f_hat));
                let t = c.telemetry();
                prop_assert!(out[0].is_finite());
                if out[0] == f_hat {
                    prop_assert!(
                        t.observed_energy >= 0.0 || v * v <= MIN_DAMPED_SPEED * MIN_DAMPED_SPEED,
                        "full force with LOP {} at v {}", t.observed_energy, v
                    );
                }
                // The damper's share opposes v: (f_hat - out) v >= 0.
                prop_assert!((f_hat - out[0]) * v >= -1e-15);
                if max_damping.is_none() {
                    prop_assert!(t.credited_energy >= -1e-12, "{}", t.credited_energy);
                }
            }
        }
    }
}
