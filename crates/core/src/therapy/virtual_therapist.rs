//! Programmed virtual therapists, \[mtdpc\] eqs. (6)-(8).
//!
//! The therapist side receives the patient's velocity `v_th = v_p_hat` (m/s) and returns the
//! therapeutic force `f_th` (N):
//! - resistive (RT, eq. 6): `f_th = D_th v_th`, `D_th <= 0` (N s/m): a viscous resistance;
//! - power-assistive (PAT, eq. 7): `f_th = D_th v_th`, `D_th >= 0` (N s/m): amplified power;
//! - coordination-assistive (CAT, eq. 8): `f_th = D_th (x_goal - x_th)`, `D_th >= 0` (N/m),
//!   with `x_th` the integral of `v_th`.
//!
//! Mode and gain may change at run time (`set_mode`), as a therapist switches phases.

use nalgebra::SVector;

use crate::Fault;
use crate::error::{ConfigError, check_positive, check_range};
use crate::math::check_input;

/// Largest accepted gain magnitude (N s/m or N/m).
pub const MAX_THERAPIST_GAIN: f64 = 1.0e5;

/// Which therapy the virtual therapist delivers.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TherapyMode {
    /// No therapy: zero force.
    None,
    /// Resistive therapy, eq. (6).
    Resistive,
    /// Power-assistive therapy, eq. (7).
    PowerAssistive,
    /// Coordination-assistive therapy toward a goal trajectory, eq. (8).
    CoordinationAssistive,
}

impl TherapyMode {
    /// Checks the sign of `gain` for this mode, naming `gain` when it is wrong.
    pub fn check_gain(self, gain: f64) -> Result<f64, ConfigError> {
        match self {
            TherapyMode::None => check_range("gain", gain, -MAX_THERAPIST_GAIN, MAX_THERAPIST_GAIN),
            TherapyMode::Resistive => check_range("gain", gain, -MAX_THERAPIST_GAIN, 0.0),
            TherapyMode::PowerAssistive | TherapyMode::CoordinationAssistive => {
                check_range("gain", gain, 0.0, MAX_THERAPIST_GAIN)
            }
        }
    }
}

/// Validated virtual-therapist parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VirtualTherapistConfig {
    dt: f64,
    mode: TherapyMode,
    gain: f64,
    velocity_sanity: f64,
}

impl VirtualTherapistConfig {
    /// `dt` sample period (s), `mode` and its gain `D_th` (sign checked against the mode).
    pub fn new(dt: f64, mode: TherapyMode, gain: f64) -> Result<Self, ConfigError> {
        check_positive("dt", dt)?;
        let gain = mode.check_gain(gain)?;
        Ok(Self {
            dt,
            mode,
            gain,
            velocity_sanity: 100.0,
        })
    }
    /// Sample period (s).
    pub fn dt(&self) -> f64 {
        self.dt
    }
    /// Mode.
    pub fn mode(&self) -> TherapyMode {
        self.mode
    }
    /// Gain D_th.
    pub fn gain(&self) -> f64 {
        self.gain
    }
}

/// Telemetry of a virtual therapist.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TherapistTelemetry {
    /// Gain in force (N s/m or N/m).
    pub gain: f64,
    /// Integrated therapist-side position x_th (m), used by CAT.
    pub x_th: f64,
    /// Fault flags of the last step.
    pub fault: Fault,
}

/// A virtual therapist on N DOF.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VirtualTherapist<const N: usize> {
    config: VirtualTherapistConfig,
    x_th: SVector<f64, N>,
    fault: Fault,
}

impl<const N: usize> VirtualTherapist<N> {
    /// A therapist at rest (x_th = 0).
    pub fn new(config: VirtualTherapistConfig) -> Self {
        Self {
            config,
            x_th: SVector::zeros(),
            fault: Fault::NONE,
        }
    }

    /// Switches mode and gain (a phase switch). The integrated position is kept.
    pub fn set_mode(&mut self, mode: TherapyMode, gain: f64) -> Result<(), ConfigError> {
        self.config.gain = mode.check_gain(gain)?;
        self.config.mode = mode;
        Ok(())
    }

    /// One sample: received velocity `v_th` (m/s) and goal position `x_goal` (m, used by CAT
    /// only) in, therapeutic force `f_th` (N) out. Non-finite or absurd input gives zero.
    pub fn step(&mut self, v_th: &SVector<f64, N>, x_goal: &SVector<f64, N>) -> SVector<f64, N> {
        let mut fault = check_input(v_th, self.config.velocity_sanity);
        if self.config.mode == TherapyMode::CoordinationAssistive {
            fault |= check_input(x_goal, 1.0e3);
        }
        self.fault = fault;
        if fault.input_refused() {
            return SVector::zeros();
        }
        // eq. (8): x_th = int v_th dt, rectangle rule at the sample period.
        self.x_th += v_th * self.config.dt;
        let d = self.config.gain;
        match self.config.mode {
            TherapyMode::None => SVector::zeros(),
            // eqs. (6), (7)
            TherapyMode::Resistive | TherapyMode::PowerAssistive => v_th * d,
            // eq. (8)
            TherapyMode::CoordinationAssistive => (x_goal - self.x_th) * d,
        }
    }

    /// Telemetry of the last step (first component of x_th).
    pub fn telemetry(&self) -> TherapistTelemetry {
        TherapistTelemetry {
            gain: self.config.gain,
            x_th: if N > 0 { self.x_th[0] } else { 0.0 },
            fault: self.fault,
        }
    }

    /// The integrated therapist-side position x_th (m).
    pub fn position(&self) -> SVector<f64, N> {
        self.x_th
    }

    /// The configuration in force.
    pub fn config(&self) -> &VirtualTherapistConfig {
        &self.config
    }

    /// Back to rest.
    pub fn reset(&mut self) {
        self.x_th = SVector::zeros();
        self.fault = Fault::NONE;
    }
}

/// One sample at the therapist site: the input of [`VirtualTherapist`]'s law.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TherapistInput<const N: usize> {
    /// Velocity received from the patient site, `v_th = v_p_hat` (m/s).
    pub v_th: SVector<f64, N>,
    /// Goal position (m), used by coordination assistance only.
    pub x_goal: SVector<f64, N>,
}

impl<const N: usize> crate::law::Law for VirtualTherapist<N> {
    type Input = TherapistInput<N>;
    type Output = SVector<f64, N>;
    type Telemetry = TherapistTelemetry;

    #[inline]
    fn step(&mut self, input: &TherapistInput<N>) -> SVector<f64, N> {
        VirtualTherapist::step(self, &input.v_th, &input.x_goal)
    }
    fn telemetry(&self) -> TherapistTelemetry {
        VirtualTherapist::telemetry(self)
    }
    fn fault(&self) -> Fault {
        self.fault
    }
    fn reset(&mut self) {
        VirtualTherapist::reset(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Vector1, Vector2};

    #[test]
    fn resistive_is_passive_and_assistive_is_not() {
        let cfg = VirtualTherapistConfig::new(0.01, TherapyMode::Resistive, -16.0).unwrap();
        let mut t = VirtualTherapist::<1>::new(cfg);
        let v = Vector1::new(0.2);
        let f = t.step(&v, &Vector1::zeros());
        // Power into the terminal -f_th . v_th (eq. 14) is positive for RT ...
        assert!(-f.dot(&v) > 0.0);
        t.set_mode(TherapyMode::PowerAssistive, 16.0).unwrap();
        let f = t.step(&v, &Vector1::zeros());
        // ... and negative for PAT (eq. 15).
        assert!(-f.dot(&v) < 0.0);
        assert_eq!(f[0], 3.2);
    }

    #[test]
    fn coordination_assistance_pulls_toward_the_goal() {
        let cfg =
            VirtualTherapistConfig::new(0.1, TherapyMode::CoordinationAssistive, 10.0).unwrap();
        let mut t = VirtualTherapist::<2>::new(cfg);
        let goal = Vector2::new(1.0, 0.0);
        // x_th = 0.1 * (0.5, 0) = (0.05, 0): f = 10 * (0.95, 0)
        let f = t.step(&Vector2::new(0.5, 0.0), &goal);
        assert!((f[0] - 9.5).abs() < 1e-12 && f[1] == 0.0);
    }

    #[test]
    fn wrong_gain_sign_is_refused_by_name() {
        let e = VirtualTherapistConfig::new(0.01, TherapyMode::Resistive, 4.0).unwrap_err();
        assert_eq!(e.parameter(), "gain");
        let cfg = VirtualTherapistConfig::new(0.01, TherapyMode::None, 0.0).unwrap();
        let mut t = VirtualTherapist::<1>::new(cfg);
        assert!(t.set_mode(TherapyMode::PowerAssistive, -1.0).is_err());
        // A refused switch keeps the old mode.
        assert_eq!(t.config().mode(), TherapyMode::None);
    }

    #[test]
    fn nan_velocity_gives_zero_force() {
        let cfg = VirtualTherapistConfig::new(0.01, TherapyMode::PowerAssistive, 4.0).unwrap();
        let mut t = VirtualTherapist::<1>::new(cfg);
        let f = t.step(&Vector1::new(f64::NAN), &Vector1::zeros());
        assert_eq!(f[0], 0.0);
        assert!(t.telemetry().fault.contains(Fault::NON_FINITE_INPUT));
    }
}
