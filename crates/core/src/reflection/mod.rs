//! Projection-based force reflection for assistive and resistive tele-therapy (\[projection\],
//! secs. IV-V): the filter `f_v = H_s(s) v_p` of eq. (12), the projections (13), (14) and the
//! augmented laws (16), (17) with a local, delay-free virtual therapist of gain `beta`.
//!
//! Sign conventions (\[projection\], eqs. (1)-(10)):
//! - `v_p` is the patient's hand velocity (m/s), measured at the master robot.
//! - `f_r` is the force reflected to the master's motors (N); the patient's hand moves by
//!   `V_p = Z_p^{-1} (F_p^* - F_r)` (eq. 9), so `f_r . v_p > 0` *resists* the patient and
//!   `f_r . v_p < 0` assists. Direct reflection is `f_r = f_th_hat` (eq. 7 with transparency).
//! - `f_th_hat` is the therapist's force as received at the patient's side (eq. 6), in the
//!   same sign as `f_r`: an assistive therapist (`Z_th + K_th` negative real, eq. 11) sends
//!   `f_th_hat` against `v_p`.
//! - `f_v = H_s v_p` with `H_s` positive real (eq. 12) is "the maximum resistive force":
//!   `f_r = f_v` dissipates the patient's power. The laws scale `f_v` by a coefficient:
//!   resistive laws by a coefficient in `[0, 1]` (`f_r . f_v >= 0`), assistive laws by one in
//!   `[-1, 0]` (`f_r . f_v <= 0`), so `|f_r| <= |f_v|` always (also for the augmented laws,
//!   whose coefficient is `-beta` or `+beta` with `beta <= 1`, within the seed's
//!   `(1 + beta) |f_v|` bound).

/// The [`Law`](crate::law::Law) impl of a (stateless) reflection law with an inherent
/// `step(f_th_hat, f_v)` and a `telemetry` field: input [`ReflectionInput`], output `f_r` (N).
macro_rules! reflection_law {
    ($law:ident) => {
        impl<const N: usize> $crate::law::Law for $law<N> {
            type Input = $crate::reflection::ReflectionInput<N>;
            type Output = nalgebra::SVector<f64, N>;
            type Telemetry = $crate::reflection::ReflectionTelemetry;

            #[inline]
            fn step(&mut self, input: &Self::Input) -> Self::Output {
                $law::step(self, &input.f_th_hat, &input.f_v)
            }
            fn telemetry(&self) -> Self::Telemetry {
                self.telemetry
            }
            fn fault(&self) -> $crate::Fault {
                self.telemetry.fault
            }
            /// Stateless law: only the telemetry of the last step is cleared.
            fn reset(&mut self) {
                self.telemetry = Self::Telemetry::default();
            }
        }
    };
}
pub(crate) use reflection_law;

pub mod augmented;
pub mod positive_real_filter;
pub mod projection;

pub use augmented::{AugmentedConfig, AugmentedReflector};
pub use positive_real_filter::{
    HsError, MAX_FILTER_ORDER, PositiveRealFilter, PositiveRealFilterConfig,
};
pub use projection::{ProjectionConfig, ProjectionReflector, projection_ratio};

pub use crate::law::Law;

/// The type of therapy a law is built for (\[projection\], sec. III).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Therapy {
    /// The therapist resists the patient's motion: eq. (13), `Sat[0, 1]`; augmented eq. (16).
    Resistive,
    /// The therapist assists the patient's motion: eq. (14), `Sat[-1, 0]`; augmented eq. (17).
    Assistive,
}

/// What a reflection law exposes each sample for logging. `Copy`, no heap.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ReflectionTelemetry {
    /// Projection ratio `f_th_hat . f_v / max(|f_v|^2, epsilon)` before saturation
    /// (dimensionless; clamped to +-f64::MAX; zero when the input was refused).
    pub ratio: f64,
    /// Applied coefficient `c` of `f_r = c f_v` (saturated ratio plus the augmented term).
    pub coefficient: f64,
    /// True when the virtual-therapist term of eq. (16)/(17) acted this sample.
    pub augmented: bool,
    /// Fault flags of this sample (non-finite input: `f_r = 0`). [`Fault::SATURATED`] is
    /// set when the saturation changed the ratio (the unwanted component was cancelled or the
    /// magnitude was limited to `|f_v|`).
    ///
    /// [`Fault::SATURATED`]: crate::Fault::SATURATED
    pub fault: crate::Fault,
}

impl ReflectionTelemetry {
    /// True when the saturation changed the ratio (the [`crate::Fault::SATURATED`] bit).
    pub fn saturated(&self) -> bool {
        self.fault.contains(crate::Fault::SATURATED)
    }
}

/// One sample at a reflection law: the input of the projection laws'
/// [`Law::step`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReflectionInput<const N: usize> {
    /// Therapist force as received at the patient site, `f_th_hat` (N).
    pub f_th_hat: nalgebra::SVector<f64, N>,
    /// `f_v = H_s v_p` (N), eq. (12).
    pub f_v: nalgebra::SVector<f64, N>,
}
