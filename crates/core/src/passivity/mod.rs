//! The passivity family: energy observers and the controllers built on them.
//!
//! Sign conventions (\[mtdpc\], sec. III-V):
//! - `v_p` is the patient's hand velocity (m/s), measured at the master robot.
//! - `f_th_hat` is the therapist force received at the patient side (N): the force the
//!   master applies to the patient's hand. With the transparent two-channel architecture the
//!   force the patient applies to the master is `f_p = -f_th_hat` (eq. 11).
//! - Power flowing *into* the therapy terminal Sigma_1 is `f_p . v_p = -f_th_hat . v_p` (W);
//!   its time integral is the terminal's passivity integral (eqs. 14, 24). A passive terminal
//!   (resistive therapy) has a non-negative integral; assistive therapy makes it negative.
//! - The controllers add a variable damper on the patient side: the modified force is
//!   `f_th_mod = f_th_hat - alpha * v_p`. The minus sign is derived from energy (see
//!   docs/references.md): with `f_p = -f_th_mod` the damper adds `alpha |v_p|^2 >= 0`
//!   to the power into the terminal, i.e. it dissipates. Eq. (35) prints a plus because its
//!   sign convention for `f_th` differs; tests check the dissipation directly.

/// The [`Law`](crate::law::Law) impl of a port stabiliser with inherent `step(v_p, f_th_hat)`,
/// `telemetry()` and `reset()`: input [`PortInput`], output the force (N), telemetry
/// [`PassivityTelemetry`].
macro_rules! port_law {
    ($law:ident) => {
        impl<const N: usize> $crate::law::Law for $law<N> {
            type Input = $crate::passivity::PortInput<N>;
            type Output = nalgebra::SVector<f64, N>;
            type Telemetry = $crate::passivity::PassivityTelemetry;

            #[inline]
            fn step(&mut self, input: &Self::Input) -> Self::Output {
                $law::step(self, &input.v_p, &input.f_th_hat)
            }
            #[inline]
            fn telemetry(&self) -> Self::Telemetry {
                $law::telemetry(self)
            }
            fn fault(&self) -> $crate::Fault {
                $law::telemetry(self).fault
            }
            fn reset(&mut self) {
                $law::reset(self)
            }
        }
    };
}
pub(crate) use port_law;

pub mod condition;
pub mod eop;
pub mod mtdpc;
pub mod observer;
pub mod patient_stabiliser;
pub mod stabilizer;
pub mod tdpc;

pub use condition::{StrongPassivity, predicted_reflection_ratio, strong_passivity};
pub use eop::{EopEstimator, PassivityIntegrals, SopEstimator};
pub use mtdpc::{Mtdpc, MtdpcConfig};
pub use observer::WindowedEnergyObserver;
pub use patient_stabiliser::{PatientStabiliser, StabiliserConfig, Transparent};
pub use stabilizer::{PassivityStabilizer, StabilizerLimits};
pub use tdpc::{Tdpc, TdpcConfig};

/// What a passivity controller exposes each sample for logging. `Copy`, no heap.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PassivityTelemetry {
    /// Observer output LOP_obs(n) before this sample's damping (J); negative means a deficit.
    pub observed_energy: f64,
    /// Injected damping alpha(n) (N s/m); zero while the observed energy is non-negative.
    pub alpha: f64,
    /// Limb credit xi_p - xi_r (N s/m); zero for the one-port TDPC.
    pub credit: f64,
    /// Credited passivity integral of the stabilised port up to this sample (J), eq. (44)
    /// with the limb credit replacing the unknown reaction energy; never negative unless a
    /// deficit had to be carried.
    pub credited_energy: f64,
    /// Energy deficit left after this sample's damping (J, <= 0); zero normally.
    pub carried_deficit: f64,
    /// Fault flags of this sample.
    pub fault: crate::Fault,
}

/// One sample at a patient-side port: the input of every port stabiliser's
/// [`Law::step`](crate::law::Law::step).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PortInput<const N: usize> {
    /// Measured hand velocity `v_p` (m/s).
    pub v_p: nalgebra::SVector<f64, N>,
    /// Therapist force as received at the patient site, `f_th_hat` (N).
    pub f_th_hat: nalgebra::SVector<f64, N>,
}

impl<const N: usize> PortInput<N> {
    /// A port sample from its two vectors.
    pub const fn new(v_p: nalgebra::SVector<f64, N>, f_th_hat: nalgebra::SVector<f64, N>) -> Self {
        Self { v_p, f_th_hat }
    }
}

impl<const N: usize> Default for PortInput<N> {
    fn default() -> Self {
        Self::new(nalgebra::SVector::zeros(), nalgebra::SVector::zeros())
    }
}
