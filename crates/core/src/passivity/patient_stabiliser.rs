//! The patient-side stabiliser: one enum over the laws that may sit between the received
//! therapist force and the patient's robot, built from one `Copy` configuration.
//!
//! The simulator's teleoperation runner, the daemon's site loop and the Python `MTDPC` /
//! `TDPC` classes all build a [`PatientStabiliser`] from a [`StabiliserConfig`]; a new
//! patient-side law is one arm in each of the two enums (see `docs/architecture.md`).

use nalgebra::SVector;

use super::mtdpc::{Mtdpc, MtdpcConfig};
use super::stabilizer::StabilizerLimits;
use super::tdpc::{Tdpc, TdpcConfig};
use super::{PassivityTelemetry, PortInput};
use crate::Fault;
use crate::error::{ConfigError, check_positive};
use crate::law::Law;
use crate::math::{check_input, saturate_norm};

/// Which patient-side law, with its validated parameters (the sample period is inside the
/// TDPC and M-TDPC configurations; the transparent law has none).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StabiliserConfig {
    /// No stabiliser: the received force is reflected as is, saturated in norm at
    /// `max_force` (N) when given.
    None {
        /// Force saturation (N); `None` = no limit.
        max_force: Option<f64>,
    },
    /// One-port TDPC (\[mtdpc\] sec. VII.B comparison law).
    Tdpc(TdpcConfig),
    /// Modulated TDPC (\[mtdpc\] sec. VI).
    Mtdpc(MtdpcConfig),
}

impl StabiliserConfig {
    /// The transparent law with an optional force saturation (N), validated (`max_force`).
    pub fn none(max_force: Option<f64>) -> Result<Self, ConfigError> {
        if let Some(f) = max_force {
            check_positive("max_force", f)?;
        }
        Ok(StabiliserConfig::None { max_force })
    }

    /// Sample period (s) of the law; `None` for the transparent law, which has no state.
    pub fn dt(&self) -> Option<f64> {
        match self {
            StabiliserConfig::None { .. } => None,
            StabiliserConfig::Tdpc(c) => Some(c.dt()),
            StabiliserConfig::Mtdpc(c) => Some(c.dt()),
        }
    }

    /// Force saturation (N), if any.
    pub fn max_force(&self) -> Option<f64> {
        match self {
            StabiliserConfig::None { max_force } => *max_force,
            StabiliserConfig::Tdpc(c) => c.limits().max_force,
            StabiliserConfig::Mtdpc(c) => c.limits().max_force,
        }
    }

    /// Short name: `none`, `tdpc` or `mtdpc`.
    pub fn name(&self) -> &'static str {
        match self {
            StabiliserConfig::None { .. } => "none",
            StabiliserConfig::Tdpc(_) => "tdpc",
            StabiliserConfig::Mtdpc(_) => "mtdpc",
        }
    }
}

/// The transparent law: `f_out = Sat(f_th_hat)`, no energy bookkeeping. Non-finite or
/// absurd input (beyond [`StabilizerLimits::default`]'s sanity limits) gives zero force.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transparent<const N: usize> {
    max_force: Option<f64>,
    fault: Fault,
}

impl<const N: usize> Transparent<N> {
    /// The law with an optional saturation (N); the value is taken as validated by
    /// [`StabiliserConfig::none`].
    pub const fn new(max_force: Option<f64>) -> Self {
        Self {
            max_force,
            fault: Fault::NONE,
        }
    }

    /// One sample: received force in, reflected force (N) out.
    #[inline]
    pub fn step(&mut self, v_p: &SVector<f64, N>, f_th_hat: &SVector<f64, N>) -> SVector<f64, N> {
        let limits = StabilizerLimits::default();
        let fault =
            check_input(v_p, limits.velocity_sanity) | check_input(f_th_hat, limits.force_sanity);
        if fault.input_refused() {
            self.fault = fault;
            return SVector::zeros();
        }
        match self.max_force {
            Some(limit) => {
                let (f, saturated) = saturate_norm(*f_th_hat, limit);
                self.fault = if saturated {
                    Fault::SATURATED
                } else {
                    Fault::NONE
                };
                f
            }
            None => {
                self.fault = Fault::NONE;
                *f_th_hat
            }
        }
    }
}

impl<const N: usize> Law for Transparent<N> {
    type Input = PortInput<N>;
    type Output = SVector<f64, N>;
    type Telemetry = PassivityTelemetry;

    #[inline]
    fn step(&mut self, input: &PortInput<N>) -> SVector<f64, N> {
        Transparent::step(self, &input.v_p, &input.f_th_hat)
    }
    /// No observer: every energy field is zero, only the fault is set.
    fn telemetry(&self) -> PassivityTelemetry {
        PassivityTelemetry {
            fault: self.fault,
            ..PassivityTelemetry::default()
        }
    }
    fn fault(&self) -> Fault {
        self.fault
    }
    fn reset(&mut self) {
        self.fault = Fault::NONE;
    }
}

/// The patient-side stabiliser on an N-DOF port.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PatientStabiliser<const N: usize> {
    /// No stabiliser.
    None(Transparent<N>),
    /// One-port TDPC.
    Tdpc(Tdpc<N>),
    /// M-TDPC.
    Mtdpc(Mtdpc<N>),
}

impl<const N: usize> PatientStabiliser<N> {
    /// Builds the law of `config`, at rest.
    pub fn new(config: StabiliserConfig) -> Self {
        match config {
            StabiliserConfig::None { max_force } => {
                PatientStabiliser::None(Transparent::new(max_force))
            }
            StabiliserConfig::Tdpc(c) => PatientStabiliser::Tdpc(Tdpc::new(c)),
            StabiliserConfig::Mtdpc(c) => PatientStabiliser::Mtdpc(Mtdpc::new(c)),
        }
    }
}

impl<const N: usize> Law for PatientStabiliser<N> {
    type Input = PortInput<N>;
    type Output = SVector<f64, N>;
    type Telemetry = PassivityTelemetry;

    #[inline]
    fn step(&mut self, input: &PortInput<N>) -> SVector<f64, N> {
        let (v_p, f_th_hat) = (&input.v_p, &input.f_th_hat);
        match self {
            PatientStabiliser::None(c) => c.step(v_p, f_th_hat),
            PatientStabiliser::Tdpc(c) => c.step(v_p, f_th_hat),
            PatientStabiliser::Mtdpc(c) => c.step(v_p, f_th_hat),
        }
    }
    fn telemetry(&self) -> PassivityTelemetry {
        match self {
            PatientStabiliser::None(c) => Law::telemetry(c),
            PatientStabiliser::Tdpc(c) => c.telemetry(),
            PatientStabiliser::Mtdpc(c) => c.telemetry(),
        }
    }
    fn fault(&self) -> Fault {
        Law::telemetry(self).fault
    }
    fn reset(&mut self) {
        match self {
            PatientStabiliser::None(c) => Law::reset(c),
            PatientStabiliser::Tdpc(c) => c.reset(),
            PatientStabiliser::Mtdpc(c) => c.reset(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Vector1, Vector2};

    fn port(v: f64, f: f64) -> PortInput<1> {
        PortInput::new(Vector1::new(v), Vector1::new(f))
    }

    #[test]
    fn each_arm_steps_exactly_like_its_law() {
        let m = MtdpcConfig::new(0.01, 3.0, 1.0, 0.7).unwrap();
        let t = TdpcConfig::new(0.01).unwrap();
        let samples = [
            (1.0, 5.0),
            (2.0, 2.0),
            (-1.0, 10.0),
            (1.0, 30.0),
            (0.3, -4.0),
        ];
        let mut direct_m = Mtdpc::<1>::new(m);
        let mut direct_t = Tdpc::<1>::new(t);
        let mut via_m = PatientStabiliser::<1>::new(StabiliserConfig::Mtdpc(m));
        let mut via_t = PatientStabiliser::<1>::new(StabiliserConfig::Tdpc(t));
        for (v, f) in samples {
            let x = port(v, f);
            assert_eq!(
                Law::step(&mut via_m, &x),
                direct_m.step(&x.v_p, &x.f_th_hat)
            );
            assert_eq!(Law::telemetry(&via_m), direct_m.telemetry());
            assert_eq!(
                Law::step(&mut via_t, &x),
                direct_t.step(&x.v_p, &x.f_th_hat)
            );
            assert_eq!(Law::telemetry(&via_t), direct_t.telemetry());
        }
    }

    #[test]
    fn block_run_equals_stepping_and_carries_state() {
        let m = MtdpcConfig::new(0.01, 3.0, 1.0, 1.0).unwrap();
        let inputs = [
            port(1.0, 5.0),
            port(2.0, 2.0),
            port(1.0, 30.0),
            port(0.5, 9.0),
        ];
        let mut stepped = PatientStabiliser::<1>::new(StabiliserConfig::Mtdpc(m));
        let expected: [Vector1<f64>; 4] =
            core::array::from_fn(|k| Law::step(&mut stepped, &inputs[k]));
        let mut blocked = PatientStabiliser::<1>::new(StabiliserConfig::Mtdpc(m));
        let mut out = [Vector1::zeros(); 4];
        assert_eq!(blocked.run(&inputs[..2], &mut out[..2]), 2);
        assert_eq!(blocked.run(&inputs[2..], &mut out[2..]), 2);
        assert_eq!(out, expected);
        // The shorter slice bounds the block.
        let mut short = [Vector1::zeros(); 1];
        assert_eq!(blocked.run(&inputs, &mut short), 1);
        // reset returns to the state after construction.
        Law::reset(&mut blocked);
        assert_eq!(Law::step(&mut blocked, &inputs[0]), expected[0]);
    }

    #[test]
    fn transparent_saturates_in_norm_and_flags_it() {
        let cfg = StabiliserConfig::none(Some(30.0)).unwrap();
        let mut s = PatientStabiliser::<2>::new(cfg);
        let out = Law::step(
            &mut s,
            &PortInput::new(Vector2::new(0.1, 0.0), Vector2::new(30.0, 40.0)),
        );
        assert!((out.norm() - 30.0).abs() < 1e-12);
        assert!((out[0] / out[1] - 0.75).abs() < 1e-12);
        assert!(Law::fault(&s).contains(Fault::SATURATED));
        let out = Law::step(
            &mut s,
            &PortInput::new(Vector2::new(0.1, 0.0), Vector2::new(3.0, 4.0)),
        );
        assert_eq!(out, Vector2::new(3.0, 4.0));
        assert!(Law::fault(&s).is_none());
    }

    #[test]
    fn transparent_gives_zero_force_for_non_finite_input() {
        let mut s = PatientStabiliser::<1>::new(StabiliserConfig::none(None).unwrap());
        assert_eq!(Law::step(&mut s, &port(0.1, f64::NAN))[0], 0.0);
        assert!(Law::fault(&s).contains(Fault::NON_FINITE_INPUT));
        assert_eq!(Law::step(&mut s, &port(0.1, 2.0))[0], 2.0);
    }

    #[test]
    fn a_bad_saturation_is_refused_by_name() {
        for bad in [0.0, -1.0, f64::NAN] {
            assert_eq!(
                StabiliserConfig::none(Some(bad)).unwrap_err().parameter(),
                "max_force"
            );
        }
    }

    #[test]
    fn configuration_reports_its_period_and_saturation() {
        let m = MtdpcConfig::new(0.01, 8.05, 1.05, 0.7)
            .unwrap()
            .with_max_force(30.0)
            .unwrap();
        let c = StabiliserConfig::Mtdpc(m);
        assert_eq!(c.dt(), Some(0.01));
        assert_eq!(c.max_force(), Some(30.0));
        assert_eq!(c.name(), "mtdpc");
        assert_eq!(StabiliserConfig::none(None).unwrap().dt(), None);
    }
}
