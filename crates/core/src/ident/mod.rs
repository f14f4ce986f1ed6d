//! Identification of a therapist's arm impedance from a teleoperation session (\[lar\] sec. III).
//!
//! Conventions (\[lar\] eqs. 13, 26-28; every function of this family):
//! - `p` (m) is the measured therapist-side handle position along one Cartesian axis, measured
//!   from the home pose; `f` (N) is the force the therapist's hand applies **to** the handle,
//!   as its force sensor measures it, positive along the same axis.
//! - The arm: `f = f* - (M p'' + B p' + K p)`, `Z_th = M s + B + K/s` (eq. 13, 46).
//! - Absorbed power (eq. 26): `P_abs = -f p'` (W), positive when the robot moves the arm.
//! - Per onset `k_p` and window `T_w` (eq. 27): `M dp'' + B dp' + K dp = -df`, `dx = x - x(t_p)`.
//!
//! Everything here runs over caller-provided slices: no heap, no panic. The pipeline is
//! [`prefilter`] (zero-phase Butterworth + central differences), [`onset`] (debounced onsets of
//! absorbed power), [`least_squares`] (streaming 3-parameter fit), [`vaf`](mod@vaf) (eq. 28) and
//! [`window_search`] (Fig. 4: the window length by VAF and positivity; N-DOF per axis).

pub mod least_squares;
pub mod onset;
pub mod prefilter;
#[cfg(test)]
pub(crate) mod test_arm;
pub mod vaf;
pub mod window_search;

pub use least_squares::{MbkAccumulator, MbkFit};
pub use onset::{OnsetConfig, absorbed_power, detect_onsets};
pub use prefilter::{Butterworth2, central_difference, filtfilt};
pub use vaf::vaf;
pub use window_search::{
    AxisIdentification, IdentConfig, IdentError, IdentScratch, MAX_WINDOWS, WindowRow, fit_window,
    identify_axis,
};
